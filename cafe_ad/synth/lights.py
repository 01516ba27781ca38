"""Fixed-time signal plans -> traffic-light status per lane connector and time (vectorized)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cafe_ad.synth.recording import LightStatus
from cafe_ad.synth.roadnet import Control, RoadNetwork


def plan_status(
    t: np.ndarray | float, cycle: np.ndarray, offset: np.ndarray, green: np.ndarray, yellow: np.ndarray
) -> np.ndarray:
    """LightStatus (int8) at times ``t`` (s) of groups with the given plan arrays (broadcast).

    A group is green during [offset, offset + green) modulo the cycle, yellow for the next
    ``yellow`` seconds and red otherwise (``roadnet.SignalPlan``).
    """
    phase = np.mod(np.asarray(t, dtype=np.float64) - offset, cycle)
    out = np.full(np.broadcast(phase, green, yellow).shape, LightStatus.RED, np.int8)
    out[phase < green + yellow] = LightStatus.YELLOW
    out[phase < green] = LightStatus.GREEN
    return out


@dataclass(frozen=True)
class SignalTable:
    """Every signalised connector of a town with its group's plan.

    Attributes (all (C,)): ``connector_ids`` int64 fids (sorted), ``cycle``, ``offset``, ``green``,
    ``yellow`` seconds, ``xy`` (C, 2) the connector's entry point (to decide what the ego sees).
    """

    connector_ids: np.ndarray
    cycle: np.ndarray
    offset: np.ndarray
    green: np.ndarray
    yellow: np.ndarray
    xy: np.ndarray

    @classmethod
    def from_network(cls, net: RoadNetwork) -> "SignalTable":
        rows = []
        for fid in sorted(net.lanes):
            lane = net.lanes[fid]
            inter = net.intersections.get(lane.intersection_id) if lane.intersection_id is not None else None
            if (
                not lane.is_connector
                or lane.signal_group is None
                or inter is None
                or inter.control != Control.TRAFFIC_LIGHT
                or inter.signal is None
            ):
                continue
            plan, g = inter.signal, lane.signal_group
            rows.append(
                (
                    fid,
                    plan.cycle_s,
                    plan.offsets_s[g],
                    plan.green_s[g],
                    plan.yellow_s,
                    *np.asarray(lane.centerline[0], dtype=np.float64),
                )
            )
        arr = np.array(rows, dtype=np.float64).reshape(-1, 7)
        return cls(arr[:, 0].astype(np.int64), arr[:, 1], arr[:, 2], arr[:, 3], arr[:, 4], arr[:, 5:7])

    def status(self, t: float) -> np.ndarray:
        """(C,) int8 LightStatus of every connector at time ``t`` (s)."""
        return plan_status(t, self.cycle, self.offset, self.green, self.yellow)
