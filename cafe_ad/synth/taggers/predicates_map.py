"""Scenario-type predicates tied to map elements: intersections, stop lines, crosswalks, areas.

Same contract as ``predicates``: pure vectorized families ``(ego, agents, cfg, idx) ->
{type: TypeMask}`` over a block of frames, registered with ``@family``.
"""

from __future__ import annotations

from cafe_ad.synth.roadnet import Control, Turn
from cafe_ad.synth.taggers.config import TaggerConfig
from cafe_ad.synth.taggers.context import AgentContext, EgoContext
from cafe_ad.synth.taggers.mapindex import MapIndex
from cafe_ad.synth.taggers.predicates import TypeMask, family, plain


@family(
    "starting_left_turn",
    "starting_right_turn",
    "starting_u_turn",
    "starting_straight_traffic_light_intersection_traversal",
    "starting_straight_stop_sign_intersection_traversal",
    "starting_high_speed_turn",
    "starting_low_speed_turn",
    "starting_protected_cross_turn",
    "starting_protected_noncross_turn",
    "starting_unprotected_cross_turn",
    "starting_unprotected_noncross_turn",
    "on_intersection",
    "on_traffic_light_intersection",
    "on_all_way_stop_intersection",
    "traversing_intersection",
    "traversing_traffic_light_intersection",
)
def intersection_types(ego: EgoContext, ag: AgentContext, cfg: TaggerConfig, idx: MapIndex) -> dict[str, TypeMask]:
    moving = ego.speed > cfg.motion.stationary_speed
    # "At the start of a traversal ... while not stopped" [C]: the first metres on a connector.
    start = ego.on_connector & (ego.connector_travel < cfg.map.turn_start_window) & moving
    # a bend of the road (MapIndex.bend) is no turn
    left, right = start & ego.turning & (ego.turn == Turn.LEFT), start & ego.turning & (ego.turn == Turn.RIGHT)
    straight = start & (ego.turn == Turn.STRAIGHT)
    turn = left | right
    # Crossing opposing traffic: left under right-hand traffic, right under left-hand (INF).
    cross = right if idx.left_hand_traffic else left
    protected = ego.connector_control == Control.TRAFFIC_LIGHT
    fast = ego.speed > cfg.map.high_speed_turn
    return {
        "starting_left_turn": plain(left),
        "starting_right_turn": plain(right),
        "starting_u_turn": plain(start & ego.turning & (ego.turn == Turn.UTURN)),
        "starting_straight_traffic_light_intersection_traversal": plain(
            straight & (ego.connector_control == Control.TRAFFIC_LIGHT)
        ),
        "starting_straight_stop_sign_intersection_traversal": plain(
            straight & (ego.connector_control == Control.STOP_SIGN)
        ),
        "starting_high_speed_turn": plain(turn & fast),
        "starting_low_speed_turn": plain(turn & ~fast),
        "starting_protected_cross_turn": plain(cross & protected),
        "starting_protected_noncross_turn": plain(turn & ~cross & protected),
        "starting_unprotected_cross_turn": plain(cross & ~protected),
        "starting_unprotected_noncross_turn": plain(turn & ~cross & ~protected),
        "on_intersection": plain(ego.on_intersection),
        "on_traffic_light_intersection": plain(ego.on_tl_intersection),
        "on_all_way_stop_intersection": plain(ego.on_stop_intersection),
        "traversing_intersection": plain(ego.on_intersection & moving),
        "traversing_traffic_light_intersection": plain(ego.on_tl_intersection & moving),
    }


def _stop_zone(ego: EgoContext, ag: AgentContext, cfg: TaggerConfig, control: Control):
    """Near-line, queued-with-lead and just-crossed masks for stop lines of ``control``."""
    approach = ego.stop_control == control
    near = approach & (ego.stop_dist < cfg.map.stop_line_near)
    with_lead = ag.lead_gap < cfg.lead.queue_gap
    queued = approach & (ego.stop_dist < cfg.map.stop_line_queue) & with_lead
    crossed = ego.on_connector & (ego.connector_control == control) & (ego.connector_travel < cfg.map.turn_start_window)
    return near, queued, crossed, with_lead


@family(
    "stationary_at_traffic_light_with_lead",
    "stationary_at_traffic_light_without_lead",
    "stopping_at_traffic_light_with_lead",
    "stopping_at_traffic_light_without_lead",
    "accelerating_at_traffic_light",
    "accelerating_at_traffic_light_with_lead",
    "accelerating_at_traffic_light_without_lead",
    "stopping_at_stop_sign_with_lead",
    "stopping_at_stop_sign_without_lead",
    "stopping_at_stop_sign_no_crosswalk",
    "accelerating_at_stop_sign",
    "accelerating_at_stop_sign_no_crosswalk",
    "stationary_at_crosswalk",
    "stopping_at_crosswalk",
    "accelerating_at_crosswalk",
    "on_stopline_traffic_light",
    "on_stopline_stop_sign",
    "on_stopline_crosswalk",
)
def stop_line_types(ego: EgoContext, ag: AgentContext, cfg: TaggerConfig, idx: MapIndex) -> dict[str, TypeMask]:
    m, v, lead = cfg.motion, ego.speed, ag.lead
    stationary = v < m.stationary_speed
    stopping = (ego.ax < m.stop_decel) & (v < m.stop_speed)
    pulling = (ego.ax > m.pull_away_accel) & (v > m.stationary_speed) & (v < m.pull_away_max_speed)
    tl_near, tl_queue, tl_crossed, with_lead = _stop_zone(ego, ag, cfg, Control.TRAFFIC_LIGHT)
    ss_near, ss_queue, ss_crossed, _ = _stop_zone(ego, ag, cfg, Control.STOP_SIGN)
    tl_pull = pulling & (tl_near | tl_crossed)
    ss_pull = pulling & (ss_near | ss_crossed | ss_queue)
    no_cw = ~ego.crosswalk_ahead & ~ego.on_crosswalk
    return {
        "stationary_at_traffic_light_with_lead": TypeMask(stationary & tl_queue, lead),
        "stationary_at_traffic_light_without_lead": plain(stationary & tl_near & ~with_lead),
        "stopping_at_traffic_light_with_lead": TypeMask(stopping & tl_queue, lead),
        "stopping_at_traffic_light_without_lead": plain(stopping & tl_near & ~with_lead),
        "accelerating_at_traffic_light": plain(tl_pull | (pulling & tl_queue)),
        "accelerating_at_traffic_light_with_lead": TypeMask(pulling & tl_queue, lead),
        "accelerating_at_traffic_light_without_lead": plain(tl_pull & ~with_lead),
        "stopping_at_stop_sign_with_lead": TypeMask(stopping & ss_queue, lead),
        "stopping_at_stop_sign_without_lead": plain(stopping & ss_near & ~with_lead),
        "stopping_at_stop_sign_no_crosswalk": plain(stopping & ss_near & no_cw),
        "accelerating_at_stop_sign": plain(ss_pull),
        "accelerating_at_stop_sign_no_crosswalk": plain(ss_pull & no_cw),
        "stationary_at_crosswalk": plain(stationary & ego.crosswalk_ahead),
        "stopping_at_crosswalk": plain(stopping & ego.crosswalk_ahead),
        "accelerating_at_crosswalk": plain(pulling & (ego.crosswalk_ahead | ego.on_crosswalk)),
        "on_stopline_traffic_light": plain(ego.on_stopline_light),
        "on_stopline_stop_sign": plain(ego.on_stopline_stop_sign),
        "on_stopline_crosswalk": plain(ego.on_stopline_ped),
    }


@family(
    "on_pickup_dropoff",
    "traversing_pickup_dropoff",
    "on_carpark",
    "traversing_crosswalk",
    "traversing_narrow_lane",
)
def area_types(ego: EgoContext, ag: AgentContext, cfg: TaggerConfig, idx: MapIndex) -> dict[str, TypeMask]:
    moving = ego.speed > cfg.motion.stationary_speed
    narrow = (ego.lane >= 0) & (ego.lane_width > 0.0) & (ego.lane_width < cfg.map.narrow_lane_width)
    return {
        "on_pickup_dropoff": plain(ego.on_pudo),
        "traversing_pickup_dropoff": plain(ego.on_pudo & moving),
        "on_carpark": plain(ego.on_carpark),
        "traversing_crosswalk": plain(ego.on_crosswalk & moving),
        "traversing_narrow_lane": plain(narrow & moving),
    }
