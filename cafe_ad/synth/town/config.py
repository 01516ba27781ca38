"""Town knobs: the ``synth.town`` section of params.yaml as a frozen dataclass (values live there)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from cafe_ad.config import DEFAULT_PARAMS, ParamsError, from_mapping, read_yaml


@dataclass(frozen=True)
class TownConfig:
    """Layout, lanes, control and area parameters of a synthetic town (see params.yaml for units).

    Pairs ``(lo, hi)`` are ranges that a value is drawn from uniformly; tuples of choices are
    drawn from with equal probability. Shares are probabilities in [0, 1].
    """

    nodes_x: int
    nodes_y: int
    block_length_m: tuple[float, float]
    max_rotation_deg: float
    lane_width_m: float
    arterial_period: int
    arterial_lanes: int
    local_lanes: int
    arterial_speed_limits_mps: tuple[float, ...]
    local_speed_limits_mps: tuple[float, ...]
    turn_speed_limit_mps: float
    sample_spacing_m: float
    corner_setback_m: float
    arterial_crossings_signalised: bool
    signal_share: float
    stop_sign_share: float
    protected_turn_share: float
    signal_cycle_s: tuple[float, float]
    protected_turn_green_s: float
    yellow_s: float
    all_red_s: float
    uturn_share: float
    uturn_reach_m: float
    stop_line_depth_m: float
    crosswalk_width_m: float
    crosswalk_gap_m: float
    crosswalk_share: float
    midblock_crosswalk_share: float
    walkway_width_m: float
    curb_gap_m: float
    gutter_m: float
    pudo_share: float
    pudo_length_m: float
    carpark_share: float
    carpark_size_m: tuple[float, float]
    driveway_length_m: float
    driveway_setback_m: float
    driveway_speed_limit_mps: float

    def validate(self) -> None:
        if self.nodes_x < 2 or self.nodes_y < 2:
            raise ValueError("nodes_x and nodes_y must be at least 2")
        if not 0 < self.block_length_m[0] <= self.block_length_m[1]:
            raise ValueError("block_length_m must be (lo, hi) with 0 < lo <= hi")
        if not self.signal_cycle_s[0] <= self.signal_cycle_s[1]:
            raise ValueError("signal_cycle_s must be (lo, hi) with lo <= hi")
        if self.signal_share + self.stop_sign_share > 1.0:
            raise ValueError("signal_share + stop_sign_share must not exceed 1")
        if self.corner_setback_m <= self.crosswalk_gap_m + self.crosswalk_width_m:
            # the crosswalk sits between the mouth and the crossing road's edge
            raise ValueError("corner_setback_m must exceed crosswalk_gap_m + crosswalk_width_m")
        if not 0.0 <= self.gutter_m <= self.curb_gap_m:
            # the drivable gutter lies in the gap between the road edge and the sidewalk
            raise ValueError("gutter_m must be in [0, curb_gap_m]")
        if min(self.arterial_lanes, self.local_lanes, self.arterial_period) < 1:
            raise ValueError("lane counts and arterial_period must be at least 1")
        if not self.arterial_speed_limits_mps or not self.local_speed_limits_mps:
            raise ValueError("speed limit choices must not be empty")
        depth_needed = 2 * (self.carpark_size_m[1] + self.driveway_length_m)
        if depth_needed >= self.block_length_m[0]:
            raise ValueError("a car park and its driveway must fit in half the shortest block")


def load_town_config(path: Path = DEFAULT_PARAMS) -> TownConfig:
    """Read ``synth.town`` of a params file."""
    data = read_yaml(Path(path))
    town = (data.get("synth") or {}).get("town")
    if town is None:
        raise ParamsError(f"{path}: missing section 'synth.town'")
    return from_mapping(TownConfig, town, source=str(path), prefix="synth.town.")
