"""ego_lane_change (unscored): lane changes counted from the corners' common-lane states.

A lane change is a run of frames whose corners are in different, unconnected lanes
(CornerState None), preceded and followed by frames in common/connected objects that share no
object and are not connected by a successor edge (cf. devkit ``ego_lane_change.py``).
"""

from __future__ import annotations

from cafe_ad.sim.metrics.lanes import CornerState
from cafe_ad.sim.metrics.registry import MetricValue, register


def count_lane_changes(states: list[CornerState], successors: dict[str, tuple[str, ...]]) -> int:
    changes, k, n = 0, 0, len(states)
    while k < n:
        if states[k] is not None:
            k += 1
            continue
        start = k
        while k < n and states[k] is None:
            k += 1
        before = states[start - 1] if start > 0 else None
        after = states[k] if k < n else None
        if before and after and not (before & after):
            linked = any(s in after for o in before for s in successors.get(o, ())) or any(
                s in before for o in after for s in successors.get(o, ())
            )
            changes += not linked
    return changes


@register("ego_lane_change", scored=False)
def ego_lane_change(ctx) -> MetricValue:
    n = count_lane_changes(ctx.lanes.corner_state, ctx.index.successors)
    return MetricValue(None, True, {"n_lane_changes": float(n)})
