"""Bird's-eye view of one feature sample (ego frame): map, agents, ego, expert future, plan, pruning.

Everything is drawn in the sample's ego rear-axle frame (x forward, to the right of the picture;
y left, up). With ``kept`` indices, kept agents / polygons / statics are drawn in the kept colour
and the pruned ones in the pruned colour, so a picture shows what the APT-Encoder dropped.
The PNG has exactly ``size_px`` pixels (no tight bounding box).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import matplotlib

matplotlib.use("Agg")  # files only, no display
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection, PolyCollection  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402

from cafe_ad.analysis.config import RenderConfig  # noqa: E402
from cafe_ad.features.containers import FeatureSample, MapSide, PolygonType  # noqa: E402
from cafe_ad.io import atomic_path  # noqa: E402
from cafe_ad.nuplan.vehicle import PACIFICA, VehicleParameters  # noqa: E402

COLOURS = {
    "lane": "#9e9e9e",
    "connector": "#bdbdbd",
    "crosswalk": "#e0e0e0",
    "route": "#c5e1a5",
    "kept": "#1f77b4",
    "pruned": "#d62728",
    "static": "#8c564b",
    "ego": "#ff7f0e",
    "expert": "#2ca02c",
    "plan": "#9467bd",
}
PRUNED_ALPHA = 0.45  # pruned tokens fade a little so kept ones stand out
TITLE_AXES_FRACTION = 0.93  # the axes leave the top 7 % of the picture to the title
BOX_CORNERS = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]], np.float64)  # (x, y) signs, CCW


@dataclass(frozen=True)
class KeptIndices:
    """Original indices that survive pruning; None for a group means "not pruned / not shown".

    Attributes:
        agent: indices among the non-ego agents (agent row = index + 1).
        map: polygon indices. static: static-object indices.
    """

    agent: Optional[np.ndarray] = None
    map: Optional[np.ndarray] = None
    static: Optional[np.ndarray] = None


def box_corners(center: np.ndarray, heading: np.ndarray, length: np.ndarray, width: np.ndarray) -> np.ndarray:
    """(N, 4, 2) corners of oriented boxes: centres (N, 2), headings (N,), lengths and widths (N,)."""
    half = np.stack([length, width], axis=-1)[:, None, :] / 2.0 * BOX_CORNERS[None]
    c, s = np.cos(heading)[:, None], np.sin(heading)[:, None]
    x = half[..., 0] * c - half[..., 1] * s
    y = half[..., 0] * s + half[..., 1] * c
    return np.stack([x, y], axis=-1) + center[:, None, :]


def _kept_mask(n: int, kept: Optional[np.ndarray]) -> np.ndarray:
    mask = np.ones(n, bool)
    if kept is not None:
        mask[:] = False
        mask[np.asarray(kept, np.int64)] = True
    return mask


def _draw_map(ax, sample: FeatureSample, kept: Optional[np.ndarray]) -> None:
    mp = sample.map
    n = mp.polygon_type.shape[0]
    keep = _kept_mask(n, kept)
    valid = mp.valid_mask
    cross = mp.polygon_type == PolygonType.CROSSWALK
    sides = mp.point_position
    # crosswalks: the polygon left side + reversed right side
    polys = [np.concatenate([sides[i, MapSide.LEFT], sides[i, MapSide.RIGHT][::-1]]) for i in np.flatnonzero(cross)]
    if polys:
        ax.add_collection(PolyCollection(polys, facecolors=COLOURS["crosswalk"], edgecolors="none", zorder=1))
    lanes = np.flatnonzero(~cross)
    for side in (MapSide.LEFT, MapSide.RIGHT):
        segs = [sides[i, side][valid[i]] for i in lanes if valid[i].sum() >= 2]
        ax.add_collection(LineCollection(segs, colors=COLOURS["lane"], linewidths=0.6, zorder=2))
    on_route = lanes[mp.polygon_on_route[lanes]]
    if len(on_route):
        segs = [sides[i, MapSide.CENTER][valid[i]] for i in on_route if valid[i].sum() >= 2]
        ax.add_collection(LineCollection(segs, colors=COLOURS["route"], linewidths=3.0, alpha=0.7, zorder=1))
    if kept is not None:  # centerlines coloured by the pruning decision
        for flag, colour, alpha in ((True, COLOURS["kept"], 0.5), (False, COLOURS["pruned"], PRUNED_ALPHA)):
            sel = [i for i in np.flatnonzero(keep == flag) if valid[i].sum() >= 2]
            segs = [sides[i, MapSide.CENTER][valid[i]] for i in sel]
            ax.add_collection(
                LineCollection(segs, colors=colour, linewidths=0.8, alpha=alpha, linestyles="dashed", zorder=3)
            )


def _draw_boxes(
    ax,
    corners: np.ndarray,
    centre: np.ndarray,
    heading: np.ndarray,
    length: np.ndarray,
    colour: str,
    alpha: float,
    zorder: int,
) -> None:
    if not len(corners):
        return
    ax.add_collection(
        PolyCollection(list(corners), facecolors=colour, edgecolors="black", linewidths=0.4, alpha=alpha, zorder=zorder)
    )
    tip = centre + (length / 2.0)[:, None] * np.stack([np.cos(heading), np.sin(heading)], axis=-1)
    ax.add_collection(
        LineCollection(list(np.stack([centre, tip], axis=1)), colors="black", linewidths=0.6, zorder=zorder + 1)
    )


def _draw_agents(ax, sample: FeatureSample, current_index: int, kept: Optional[np.ndarray]) -> None:
    ag = sample.agents
    now = ag.valid_mask[1:, current_index]
    keep = _kept_mask(len(now), kept)
    pos = ag.position[1:, current_index].astype(np.float64)
    head = ag.heading[1:, current_index].astype(np.float64)
    width, length = ag.shape[1:, current_index, 0].astype(np.float64), ag.shape[1:, current_index, 1].astype(np.float64)
    for flag, colour, alpha in ((True, COLOURS["kept"], 0.8), (False, COLOURS["pruned"], PRUNED_ALPHA)):
        sel = now & (keep == flag)
        _draw_boxes(
            ax,
            box_corners(pos[sel], head[sel], length[sel], width[sel]),
            pos[sel],
            head[sel],
            length[sel],
            colour,
            alpha,
            zorder=5,
        )


def _draw_static(ax, sample: FeatureSample, kept: Optional[np.ndarray]) -> None:
    st = sample.static_objects
    keep = _kept_mask(len(st.valid_mask), kept)
    pos, head = st.position.astype(np.float64), st.heading.astype(np.float64)
    width, length = st.shape[:, 0].astype(np.float64), st.shape[:, 1].astype(np.float64)
    for flag, alpha in ((True, 0.9), (False, PRUNED_ALPHA)):
        sel = st.valid_mask & (keep == flag)
        colour = COLOURS["static"] if flag else COLOURS["pruned"]
        _draw_boxes(
            ax,
            box_corners(pos[sel], head[sel], length[sel], width[sel]),
            pos[sel],
            head[sel],
            length[sel],
            colour,
            alpha,
            zorder=4,
        )


def _draw_ego(ax, vehicle: VehicleParameters) -> None:
    c = np.array([[vehicle.rear_axle_to_center, 0.0]])
    zero = np.zeros(1)
    corners = box_corners(c, zero, np.array([vehicle.length]), np.array([vehicle.width]))
    _draw_boxes(ax, corners, c, zero, np.array([vehicle.length]), COLOURS["ego"], 0.95, zorder=7)


def render_bev(
    sample: FeatureSample,
    path: Path,
    cfg: RenderConfig,
    current_index: int,
    plan: Optional[np.ndarray] = None,
    kept: Optional[KeptIndices] = None,
    title: Optional[str] = None,
    vehicle: VehicleParameters = PACIFICA,
) -> Path:
    """Write the PNG of ``sample`` at its current frame (``current_index`` = H).

    Args:
        plan: (T, >= 2) planned ego poses (x, y, ...) in the ego frame, or None.
        kept: indices kept by pruning (None: nothing is marked pruned).
    """
    kept = kept or KeptIndices()
    w, h = cfg.size_px
    fig = plt.figure(figsize=(w / cfg.dpi, h / cfg.dpi), dpi=cfg.dpi)
    frac = TITLE_AXES_FRACTION if title else 1.0
    ax = fig.add_axes((0.0, 0.0, 1.0, frac))
    _draw_map(ax, sample, kept.map)
    _draw_static(ax, sample, kept.static)
    _draw_agents(ax, sample, current_index, kept.agent)
    _draw_ego(ax, vehicle)
    ego = sample.agents
    fut = ego.position[0, current_index + 1 :][ego.valid_mask[0, current_index + 1 :]]
    if len(fut):
        ax.plot(fut[:, 0], fut[:, 1], color=COLOURS["expert"], linewidth=2.0, zorder=8)
    if plan is not None and len(plan):
        p = np.asarray(plan, np.float64)
        ax.plot(p[:, 0], p[:, 1], color=COLOURS["plan"], linewidth=2.0, linestyle="--", zorder=9)
    half_y = cfg.view_m * h * frac / w  # equal scale on both axes
    ax.set_xlim(-cfg.view_m, cfg.view_m)
    ax.set_ylim(-half_y, half_y)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xticks([])
    ax.set_yticks([])
    handles = [
        Patch(color=COLOURS["ego"], label="ego"),
        Patch(color=COLOURS["kept"], label="agent (kept)"),
        Line2D([], [], color=COLOURS["expert"], label="expert future"),
    ]
    if plan is not None:
        handles.append(Line2D([], [], color=COLOURS["plan"], linestyle="--", label="plan"))
    if any(k is not None for k in (kept.agent, kept.map, kept.static)):
        handles.append(Patch(color=COLOURS["pruned"], alpha=PRUNED_ALPHA, label="pruned"))
    ax.legend(handles=handles, loc="lower left", fontsize=6, framealpha=0.8)
    if title:
        fig.suptitle(title, fontsize=8)
    with atomic_path(Path(path)) as tmp:
        fig.savefig(tmp, dpi=cfg.dpi, format="png", metadata={"Software": None})
    plt.close(fig)
    return Path(path)
