"""Execute the analysis notebooks on a run's outputs and render each to HTML, figures included.

The report stage calls ``render_notebooks``: a reader of ``reports/notebooks/<name>.html`` sees the
tables and figures without running anything. The kernel runs in the run's root with
``CAFE_AD_ROOT`` pointing at it (the notebooks read their inputs from there); a cell that raises
stops the render with the notebook's name, never a half-written page.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from pathlib import Path

from cafe_ad.config import DEFAULT_PARAMS, load_section
from cafe_ad.io import write_text

NOTEBOOKS_DIR = Path("notebooks")
# nbconvert's full templates embed ~260 kB of JupyterLab CSS in every page; the "basic" template
# and these few rules keep a rendered notebook to its content (mostly the figures)
TEMPLATE = "basic"
STYLE = """body { font: 14px/1.45 system-ui, sans-serif; max-width: 70em; margin: 1em auto; padding: 0 1em; }
pre { background: #f6f6f6; padding: 0.5em; overflow-x: auto; font-size: 12px; }
table { border-collapse: collapse; font-size: 12px; margin: 0.5em 0; }
th, td { border-bottom: 1px solid #ddd; padding: 2px 6px; text-align: right; }
.jp-InputPrompt, .jp-OutputPrompt, .prompt { display: none; }
img { max-width: 100%; }"""
ROOT_ENV = "CAFE_AD_ROOT"  # the variable the notebooks read their root from


@dataclass(frozen=True)
class NotebooksConfig:
    """``notebooks`` section: names (``notebooks/<name>.ipynb``), out_dir (``<name>.html``),
    cell_timeout_s (per cell while executing), kernel (the Jupyter kernel name)."""

    names: tuple[str, ...]
    out_dir: str
    cell_timeout_s: int
    kernel: str


def load_notebooks_config(params: Path = DEFAULT_PARAMS) -> NotebooksConfig:
    return load_section(NotebooksConfig, "notebooks", params)


@dataclass(frozen=True)
class RenderedNotebook:
    """name, the HTML written, its size in bytes and the seconds executing + rendering took."""

    name: str
    path: Path
    bytes: int
    seconds: float


def execute_notebook(path: Path, root: Path, cfg: NotebooksConfig):
    """The notebook at ``path`` executed in ``root`` (an nbformat node with its outputs)."""
    import nbclient
    import nbformat

    nb = nbformat.read(path, as_version=4)
    previous = os.environ.get(ROOT_ENV)
    os.environ[ROOT_ENV] = str(Path(root).resolve())  # the kernel inherits this process's environment
    try:
        nbclient.NotebookClient(
            nb, timeout=cfg.cell_timeout_s, kernel_name=cfg.kernel, resources={"metadata": {"path": str(root)}}
        ).execute()
    finally:
        if previous is None:
            os.environ.pop(ROOT_ENV, None)
        else:
            os.environ[ROOT_ENV] = previous
    return nb


def to_html(nb, title: str) -> str:
    """Standalone HTML of an executed notebook (figures embedded as images)."""
    import html

    from nbconvert import HTMLExporter

    body, _ = HTMLExporter(template_name=TEMPLATE).from_notebook_node(nb)
    return (
        f'<!doctype html>\n<html lang="en"><head><meta charset="utf-8"><title>{html.escape(title)}</title>'
        f"<style>{STYLE}</style></head><body>\n{body}\n</body></html>\n"
    )


def render_notebooks(root: Path, cfg: NotebooksConfig, source_dir: Path = NOTEBOOKS_DIR) -> list[RenderedNotebook]:
    """Execute every ``cfg.names`` notebook of ``source_dir`` in ``root``; write ``<out_dir>/<name>.html``."""
    out = []
    for name in cfg.names:
        start = time.perf_counter()
        nb = execute_notebook(Path(source_dir) / f"{name}.ipynb", root, cfg)
        path = Path(root) / cfg.out_dir / f"{name}.html"
        text = to_html(nb, name)
        write_text(path, text)
        out.append(RenderedNotebook(name, path, len(text.encode("utf-8")), time.perf_counter() - start))
    return out
