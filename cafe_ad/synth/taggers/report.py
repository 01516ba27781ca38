"""Summaries of a tag distribution, for comparing the synthetic world's long tail with nuPlan's."""

from __future__ import annotations

from dataclasses import dataclass

# The 14 nuPlan-challenge types (devkit docs/competition.md).
CHALLENGE_TYPES: tuple[str, ...] = (
    "starting_straight_traffic_light_intersection_traversal",
    "starting_left_turn",
    "starting_right_turn",
    "high_lateral_acceleration",
    "changing_lane",
    "high_magnitude_speed",
    "low_magnitude_speed",
    "stopping_with_lead",
    "following_lane_with_lead",
    "near_multiple_vehicles",
    "traversing_pickup_dropoff",
    "behind_long_vehicle",
    "waiting_for_pedestrian_to_cross",
    "stationary_in_traffic",
)
# CAFE-AD's above-average ("dominant") types of its 100k training set (above_avg_types.json).
DOMINANT_TYPES: tuple[str, ...] = (
    "traversing_traffic_light_intersection",
    "traversing_pickup_dropoff",
    "stationary",
    "high_magnitude_speed",
    "traversing_intersection",
    "medium_magnitude_speed",
    "stationary_in_traffic",
    "stationary_at_traffic_light_without_lead",
)
# Types describing a stationary ego (the project's grouping for the "static share").
STATIC_TYPES: tuple[str, ...] = (
    "stationary",
    "stationary_in_traffic",
    "stationary_at_traffic_light_with_lead",
    "stationary_at_traffic_light_without_lead",
    "stationary_at_crosswalk",
)


@dataclass(frozen=True)
class DistributionSummary:
    """total: tag rows; static_share: fraction of rows of STATIC_TYPES; top: (type, count) most
    frequent first; challenge_counts: rows per challenge type (0 if absent); dominant_above_mean:
    the DOMINANT_TYPES whose count exceeds the mean count over the types present."""

    total: int
    static_share: float
    top: tuple[tuple[str, int], ...]
    challenge_counts: dict[str, int]
    dominant_above_mean: tuple[str, ...]


def summarize(hist: dict[str, int], top_k: int) -> DistributionSummary:
    """Summary of a ``tag_histogram``."""
    total = sum(hist.values())
    mean = total / len(hist) if hist else 0.0
    ranked = sorted(hist.items(), key=lambda kv: (-kv[1], kv[0]))
    return DistributionSummary(
        total=total,
        static_share=sum(hist.get(t, 0) for t in STATIC_TYPES) / total if total else 0.0,
        top=tuple(ranked[:top_k]),
        challenge_counts={t: hist.get(t, 0) for t in CHALLENGE_TYPES},
        dominant_above_mean=tuple(t for t in DOMINANT_TYPES if hist.get(t, 0) > mean),
    )
