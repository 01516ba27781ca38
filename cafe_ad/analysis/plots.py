"""Figures of the analyses (matplotlib Agg, written atomically, no timestamps in the PNG metadata)."""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import matplotlib

matplotlib.use("Agg")  # files only, no display
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from cafe_ad.io import atomic_path  # noqa: E402
from cafe_ad.outputs import SCENARIO_TYPE

DPI = 120
INCH_PER_ROW = 0.22  # heatmaps grow with the number of types so labels stay legible
MIN_SIDE_IN, WIDTH_IN, HEIGHT_IN = 4.0, 7.0, 4.5
DOMINANT_COLOUR, RARE_COLOUR = "#d62728", "#1f77b4"
VARIANT_MARKERS = ("o", "s", "^", "D", "v", "P")


def save(fig, path: Path) -> Path:
    fig.tight_layout()
    with atomic_path(Path(path)) as tmp:
        fig.savefig(tmp, dpi=DPI, format="png", metadata={"Software": None})
    plt.close(fig)
    return Path(path)


def _type_labels(types: Sequence[str], dominant: Sequence[bool]) -> list[str]:
    return [f"{t} *" if d else t for t, d in zip(types, dominant)]


def contribution_heatmap(channels: pd.DataFrame, quantile: float, path: Path, title: str) -> Path:
    """Types x channels: the mean contribution C, relevant channels at ``quantile`` outlined by dots."""
    t = channels[np.isclose(channels["quantile"], quantile)].sort_values(["type_id", "channel"])
    types = t.drop_duplicates("type_id")
    k, d = len(types), int(t["channel"].max()) + 1 if len(t) else 0
    fig, ax = plt.subplots(figsize=(WIDTH_IN, max(MIN_SIDE_IN, INCH_PER_ROW * k + 1.5)))
    if k:
        c = t["contribution"].to_numpy().reshape(k, d)
        lim = float(np.nanmax(np.abs(c))) or 1.0
        im = ax.imshow(c, aspect="auto", cmap="RdBu_r", vmin=-lim, vmax=lim, interpolation="nearest")
        rel = t["relevant"].to_numpy(bool).reshape(k, d)
        yy, xx = np.nonzero(rel)
        ax.scatter(xx, yy, s=2, c="black", marker=".")
        fig.colorbar(im, ax=ax, label="C (mean over samples)")
        ax.set_yticks(range(k))
        ax.set_yticklabels(_type_labels(types[SCENARIO_TYPE], types["dominant"]), fontsize=6)
    ax.set_xlabel(f"channel (dots: relevant at pi_o = {quantile:g})")
    ax.set_title(title, fontsize=9)
    return save(fig, path)


def jaccard_heatmap(jaccard: pd.DataFrame, quantile: float, path: Path, title: str) -> Path:
    """Types x types Jaccard overlap of the relevant sets at ``quantile`` (* = dominant)."""
    t = jaccard[np.isclose(jaccard["quantile"], quantile)]
    types = list(dict.fromkeys(t["type_a"]))
    dom = t.drop_duplicates("type_a").set_index("type_a")["dominant_a"].reindex(types).to_numpy(bool)
    k = len(types)
    side = max(MIN_SIDE_IN, INCH_PER_ROW * k + 2.0)
    fig, ax = plt.subplots(figsize=(side + 1.0, side))
    if k:
        m = t.pivot(index="type_a", columns="type_b", values="jaccard").reindex(index=types, columns=types)
        im = ax.imshow(m.to_numpy(), vmin=0.0, vmax=1.0, cmap="viridis", interpolation="nearest")
        fig.colorbar(im, ax=ax, label="Jaccard")
        labels = _type_labels(types, dom)
        ax.set_xticks(range(k))
        ax.set_xticklabels(labels, rotation=90, fontsize=6)
        ax.set_yticks(range(k))
        ax.set_yticklabels(labels, fontsize=6)
    ax.set_title(title, fontsize=9)
    return save(fig, path)


def long_tail_scatter(table: pd.DataFrame, path: Path, title: str = "Long tail vs score (red: dominant types)") -> Path:
    """Per-type score (x100) against training count (log), one marker per variant."""
    fig, ax = plt.subplots(figsize=(WIDTH_IN, HEIGHT_IN))
    for i, (variant, g) in enumerate(table.groupby("variant", sort=True)):
        colours = np.where(g["dominant"], DOMINANT_COLOUR, RARE_COLOUR)
        ax.scatter(
            np.maximum(g["train_count"], 1),
            100 * g["score"],
            c=colours,
            alpha=0.75,
            marker=VARIANT_MARKERS[i % len(VARIANT_MARKERS)],
            label=variant,
            edgecolors="black",
            linewidths=0.3,
        )
    ax.set_xscale("log")
    ax.set_xlabel("training scenarios of the type (log; 0 drawn at 1)")
    ax.set_ylabel("closed-loop score of the type (x100)")
    ax.set_title(title, fontsize=9)
    if len(table):
        ax.legend(fontsize=7)
    return save(fig, path)


def score_heatmap(scores: pd.DataFrame, dominant: Sequence[bool], path: Path, title: str) -> Path:
    """Types (rows, * = dominant) x columns (e.g. strategies): a score x100 per cell, NaN blank."""
    k, m = scores.shape
    fig, ax = plt.subplots(figsize=(max(MIN_SIDE_IN, 1.1 * m + 3.5), max(MIN_SIDE_IN, INCH_PER_ROW * k + 1.5)))
    im = ax.imshow(
        scores.to_numpy(np.float64), aspect="auto", cmap="viridis", vmin=0, vmax=100, interpolation="nearest"
    )
    for (i, j), v in np.ndenumerate(scores.to_numpy(np.float64)):
        if np.isfinite(v):
            ax.text(j, i, f"{v:.0f}", ha="center", va="center", fontsize=6, color="white" if v < 60 else "black")
    fig.colorbar(im, ax=ax, label="score (x100)")
    ax.set_yticks(range(k))
    ax.set_yticklabels(_type_labels(list(scores.index), dominant), fontsize=6)
    ax.set_xticks(range(m))
    ax.set_xticklabels(list(scores.columns), fontsize=7, rotation=30, ha="right")
    ax.set_title(title, fontsize=9)
    return save(fig, path)


def kept_fraction_bars(fractions: pd.DataFrame, path: Path, title: str) -> Path:
    """Mean kept fraction of valid tokens per layer and group (all types)."""
    t = fractions[fractions[SCENARIO_TYPE] == "all"]
    fig, ax = plt.subplots(figsize=(WIDTH_IN * 0.7, HEIGHT_IN * 0.8))
    groups = sorted(t["group"].unique()) if len(t) else []
    layers = sorted(t["layer"].unique()) if len(t) else []
    width = 0.8 / max(len(layers), 1)
    for j, layer in enumerate(layers):
        vals = t[t["layer"] == layer].set_index("group")["kept_fraction_valid"].reindex(groups)
        ax.bar(np.arange(len(groups)) + j * width, vals.to_numpy(), width, label=f"pruning layer {layer}")
    ax.set_xticks(np.arange(len(groups)) + width * (len(layers) - 1) / 2)
    ax.set_xticklabels(groups)
    ax.set_ylim(0, 1.05)
    ax.set_ylabel("kept fraction of valid tokens")
    ax.set_title(title, fontsize=9)
    if layers:
        ax.legend(fontsize=7)
    return save(fig, path)


def kept_pruned_distance(agents: pd.DataFrame, bins: Sequence[float], path: Path, title: str) -> Path:
    """Distance-to-ego histograms of the agents kept vs pruned at each pruning layer."""
    alive = agents[agents["rank"] >= 0] if len(agents) else agents
    layers = sorted(alive["layer"].unique()) if len(alive) else [0]
    fig, axes = plt.subplots(1, len(layers), figsize=(WIDTH_IN, HEIGHT_IN * 0.8), squeeze=False)
    for ax, layer in zip(axes[0], layers):
        g = alive[alive["layer"] == layer] if len(alive) else alive
        for flag, colour, label in ((True, RARE_COLOUR, "kept"), (False, DOMINANT_COLOUR, "pruned")):
            d = g.loc[g["kept"] == flag, "distance_m"] if len(g) else []
            if len(d):  # an empty density histogram divides by zero
                ax.hist(d, bins=list(bins), color=colour, alpha=0.6, density=True, label=f"{label} ({len(d)})")
        ax.set_xlabel("distance to the ego (m)")
        ax.set_title(f"pruning layer {layer}", fontsize=8)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7)
    fig.suptitle(title, fontsize=9)
    return save(fig, path)


def route_pruned_bars(route: pd.DataFrame, path: Path, title: str) -> Path:
    """Pruned share of on-route vs off-route map polygons per pruning layer (all types)."""
    t = route[route[SCENARIO_TYPE] == "all"]
    fig, ax = plt.subplots(figsize=(WIDTH_IN * 0.7, HEIGHT_IN * 0.8))
    for k, (on, colour) in enumerate(((True, DOMINANT_COLOUR), (False, RARE_COLOUR))):
        g = t[t["on_route"] == on]
        ax.bar(
            g["layer"].to_numpy() + 0.4 * k,
            g["pruned_rate"].to_numpy(),
            0.4,
            color=colour,
            label="on route" if on else "off route",
        )
    ax.set_xlabel("pruning layer")
    ax.set_ylabel("pruned share of polygons alive at the layer")
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=7)
    return save(fig, path)


def progress_bars(summary: pd.DataFrame, metric: str, path: Path, title: str) -> Path:
    """Mean of ``metric`` per planner over all stationary scenarios, with the bootstrap interval."""
    t = summary[(summary[SCENARIO_TYPE] == "all") & (summary["metric"] == metric)]
    fig, ax = plt.subplots(figsize=(WIDTH_IN * 0.6, HEIGHT_IN * 0.8))
    x = np.arange(len(t))
    est = t["estimate"].to_numpy()
    err = np.vstack([est - t["low"].to_numpy(), t["high"].to_numpy() - est])
    ax.bar(x, est, yerr=err, capsize=4, color=RARE_COLOUR)
    ax.set_xticks(x)
    ax.set_xticklabels([f"{p}\n(n={n})" for p, n in zip(t["planner"], t["n"])])
    ax.set_ylim(0, 1.05)
    ax.set_ylabel(metric)
    ax.set_title(title, fontsize=9)
    return save(fig, path)


def per_type_dots(table: pd.DataFrame, path: Path, title: str) -> Path:
    """Per-type score (x100) of each planner, one panel per split (planners in table order), with
    the bootstrap interval over the type's scenarios; n (the type's scenarios) at the right."""
    splits = list(dict.fromkeys(table["split"]))
    types = list(dict.fromkeys(table[SCENARIO_TYPE]))
    planners = list(dict.fromkeys(table["planner"]))
    height = max(MIN_SIDE_IN, INCH_PER_ROW * 1.6 * len(types) + 1.5)
    fig, axes = plt.subplots(
        1, max(len(splits), 1), figsize=(WIDTH_IN * 1.4, height), sharex=True, sharey=True, squeeze=False
    )
    offsets = np.linspace(-0.3, 0.3, len(planners)) if len(planners) > 1 else np.zeros(1)
    y0 = np.arange(len(types))
    for ax, split in zip(axes[0], splits):
        g = table[table["split"] == split]
        for k, planner in enumerate(planners):
            p = g[g["planner"] == planner].set_index(SCENARIO_TYPE).reindex(types)
            est = 100 * p["estimate"].to_numpy(np.float64)
            err = 100 * np.abs(np.stack([p["estimate"] - p["low"], p["high"] - p["estimate"]]).astype(np.float64))
            marker = VARIANT_MARKERS[k % len(VARIANT_MARKERS)]
            ax.errorbar(est, y0 + offsets[k], xerr=err, fmt=marker, ms=4, capsize=2, lw=0.8, label=planner)
        n = g.groupby(SCENARIO_TYPE, sort=False)["n"].max().reindex(types).fillna(0).astype(int)
        for y, c in zip(y0, n):
            ax.text(1.01, y, f"n={c}", transform=ax.get_yaxis_transform(), va="center", fontsize=7)
        ax.set_xlim(-5, 105)
        ax.set_xlabel("score of the type (x100)")
        ax.set_title(str(split), fontsize=9)
        ax.grid(axis="x", lw=0.3)
    axes[0][0].set_yticks(y0)
    axes[0][0].set_yticklabels(types, fontsize=7)
    axes[0][0].invert_yaxis()
    axes[0][-1].legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.12, 1.0))
    fig.suptitle(title, fontsize=9)
    return save(fig, path)
