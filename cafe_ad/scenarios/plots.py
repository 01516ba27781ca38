"""The long-tail bar chart: scenario count per type, sorted, log scale, dominant types highlighted."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only, no display
import matplotlib.pyplot as plt  # noqa: E402

from cafe_ad.io import atomic_path  # noqa: E402
from cafe_ad.scenarios.stats import TypeCounts  # noqa: E402

DOMINANT_COLOUR = "#d62728"
TAIL_COLOUR = "#1f77b4"
INCH_PER_TYPE = 0.18  # figure width grows with the number of types so labels stay legible
MIN_WIDTH_IN, HEIGHT_IN, DPI = 6.0, 4.5, 120


def long_tail_plot(tc: TypeCounts, path: Path) -> None:
    """Write the PNG (atomically); an empty distribution gives an empty, labelled chart."""
    fig, ax = plt.subplots(figsize=(max(MIN_WIDTH_IN, INCH_PER_TYPE * len(tc.types) + 2), HEIGHT_IN))
    colours = [DOMINANT_COLOUR if d else TAIL_COLOUR for d in tc.dominant]
    ax.bar(range(len(tc.types)), tc.counts, color=colours)
    if len(tc.types):
        ax.set_yscale("log")
        ax.axhline(tc.mean, color="grey", linestyle="--", linewidth=1, label=f"mean per type = {tc.mean:.1f}")
        ax.bar([0], [0], color=DOMINANT_COLOUR, label="dominant (count > mean)")
        ax.legend(loc="upper right", fontsize=8)
    ax.set_xticks(range(len(tc.types)))
    ax.set_xticklabels(tc.types, rotation=90, fontsize=6)
    ax.set_ylabel("scenarios (log scale)")
    ax.set_title(f"Scenario types: {tc.total} scenarios, {len(tc.types)} types")
    fig.tight_layout()
    with atomic_path(Path(path)) as tmp:
        fig.savefig(tmp, dpi=DPI, format="png", metadata={"Software": None})
    plt.close(fig)
