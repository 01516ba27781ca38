"""Scene routes the devkit's planners accept: at least two roadblocks.

The devkit's IDM planner asserts a route of at least two roadblocks (``AbstractIDMPlanner``
``_initialize_route_plan``) and its runner then records the scenario as failed. A scene whose ego
stays in one roadblock (waiting, queueing, a short scene) would write a one-roadblock route; it is
extended with the next roadblocks on the ego's way: those of its planned lane path after its last
lane, then, past the plan's end, the first successors in the map.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from cafe_ad.synth.traffic.lanegeom import NONE, LaneTable

MIN_ROUTE_ROADBLOCKS = 2  # the devkit IDM planner's assertion


def _add(out: list[int], block: int) -> None:
    if block not in out:
        out.append(block)


def extend_route(
    driven: Sequence[int], last_lane: int | None, planned_lanes: np.ndarray, table: LaneTable
) -> tuple[int, ...]:
    """``driven`` (roadblock fids, in order) extended to MIN_ROUTE_ROADBLOCKS where the ego's way allows.

    Args:
        driven: the roadblocks the ego drives through in the scene (and the next), no repeats.
        last_lane: fid of the last lane the ego is on in that window (None: no lane at all).
        planned_lanes: (R,) int64 lane fids of the ego's planned path over the whole drive.
        table: the network's lanes (successors, roadblocks).
    Returns:
        the route; shorter than MIN_ROUTE_ROADBLOCKS only when the map has nothing after the lane.
    """
    out = list(driven)
    if len(out) >= MIN_ROUTE_ROADBLOCKS or last_lane is None:
        return tuple(out)
    index = int(np.searchsorted(table.ids, last_lane))  # ids ascend (LaneTable)
    at = np.flatnonzero(np.asarray(planned_lanes) == last_lane)
    for fid in np.asarray(planned_lanes)[at[0] + 1 :] if len(at) else ():
        if len(out) >= MIN_ROUTE_ROADBLOCKS:
            break
        index = int(np.searchsorted(table.ids, int(fid)))
        _add(out, int(table.roadblock[index]))
    for _ in range(len(table.ids)):  # past the plan: first successors (bounded: no endless cycle)
        if len(out) >= MIN_ROUTE_ROADBLOCKS:
            break
        succ = table.succ[index][table.succ[index] != NONE]
        if not len(succ):
            break
        index = int(succ[0])
        _add(out, int(table.roadblock[index]))
    return tuple(out)
