"""What an executed analysis notebook must show: every figure cell an image, every table cell a
non-empty table, no error. Cells say what they show with a Jupyter tag ("figure" / "table"), and
a cell that draws with matplotlib must be tagged "figure"."""

from __future__ import annotations

FIGURE, TABLE = "figure", "table"
PLOTTING = ("plt.subplots", "plt.figure", ".plot(", ".hist(", ".scatter(", ".errorbar(")


def _tags(cell) -> set[str]:
    return set(cell.get("metadata", {}).get("tags", []))


def _data(cell) -> list[dict]:
    return [o.get("data", {}) for o in cell.get("outputs", []) if o.output_type in ("execute_result", "display_data")]


def problems(nb) -> list[str]:
    """Every way the executed notebook falls short, one line each (empty: it shows everything)."""
    out = []
    for i, cell in enumerate(c for c in nb.cells if c.cell_type == "code"):
        tags, data = _tags(cell), _data(cell)
        errors = [o for o in cell.get("outputs", []) if o.output_type == "error"]
        if errors:
            out.append(f"code cell {i}: error {errors[0].get('ename')}: {errors[0].get('evalue')}")
        if "matplotlib.use" in cell.source:
            out.append(f"code cell {i}: overrides the matplotlib backend (figures would not show inline)")
        if any(p in cell.source for p in PLOTTING) and FIGURE not in tags:
            out.append(f"code cell {i}: draws but is not tagged {FIGURE!r}")
        if FIGURE in tags and not any("image/png" in d for d in data):
            out.append(f"code cell {i}: tagged {FIGURE!r} but shows no image")
        if TABLE in tags and not any("<td" in d.get("text/html", "") for d in data):
            out.append(f"code cell {i}: tagged {TABLE!r} but shows no non-empty table")
    return out


def counts(nb) -> tuple[int, int]:
    """(figure cells, table cells) of a notebook."""
    cells = [c for c in nb.cells if c.cell_type == "code"]
    return sum(FIGURE in _tags(c) for c in cells), sum(TABLE in _tags(c) for c in cells)
