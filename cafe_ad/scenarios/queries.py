"""The README's DuckDB queries over the stage outputs (``cafe-ad sql``), kept in one place so the
tests run exactly what the documentation shows (docs/queries.md shows them with their output)."""

from __future__ import annotations

from dataclasses import dataclass

STATIC_TYPES_SQL = (
    "'stationary', 'stationary_in_traffic', 'stationary_at_traffic_light_with_lead', "
    "'stationary_at_traffic_light_without_lead', 'stationary_at_crosswalk'"
)


@dataclass(frozen=True)
class Query:
    name: str
    title: str
    sql: str


QUERIES: tuple[Query, ...] = (
    Query(
        "type_counts",
        "Scenarios per type (long tail), with shares",
        "SELECT scenario_type, count(*) AS n, round(100.0 * count(*) / sum(count(*)) OVER (), 2) AS pct "
        "FROM scenarios GROUP BY scenario_type ORDER BY n DESC, scenario_type",
    ),
    Query(
        "dominant",
        "Dominant types of the training split (train count > mean per type)",
        "SELECT scenario_type, train_count, round(mean_count_per_type, 1) AS mean_per_type "
        "FROM dominant WHERE dominant ORDER BY train_count DESC, scenario_type",
    ),
    Query(
        "per_log",
        "Per-log distribution: scenarios, distinct types and the most frequent type",
        "SELECT log_name, count(*) AS n, count(DISTINCT scenario_type) AS types, "
        "mode(scenario_type) AS top_type FROM scenarios GROUP BY log_name ORDER BY log_name",
    ),
    Query(
        "static_speed",
        "Ego speed histogram (1 m/s bins) of the static scenario types",
        f"SELECT floor(ego_speed_mps)::INTEGER AS speed_bin_mps, count(*) AS n FROM scenarios "
        f"WHERE scenario_type IN ({STATIC_TYPES_SQL}) GROUP BY speed_bin_mps ORDER BY speed_bin_mps",
    ),
    Query(
        "many_pedestrians",
        "Scenarios with many pedestrians within 50 m of the ego",
        "SELECT token, log_name, scenario_type, num_pedestrians, round(ego_speed_mps, 2) AS speed_mps "
        "FROM scenarios WHERE is_max_type AND num_pedestrians >= 5 "
        "ORDER BY num_pedestrians DESC, token LIMIT 10",
    ),
    Query(
        "split_sizes",
        "Split sizes per type",
        "SELECT scenario_type, count(*) FILTER (WHERE split = 'train') AS train, "
        "count(*) FILTER (WHERE split = 'val') AS val, count(*) FILTER (WHERE split = 'test') AS test "
        "FROM split GROUP BY scenario_type ORDER BY train DESC, scenario_type",
    ),
)
