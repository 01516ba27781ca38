"""The CLS aggregation: multipliers x weighted mean (denominator 16); plain mean over scenarios."""

from __future__ import annotations

import pandas as pd
import pytest

from cafe_ad.sim.metrics.aggregate import scenario_score, score_column, summarize
from tests.sim.metric_fixtures import metrics_config

PERFECT = {
    "no_ego_at_fault_collisions": 1.0,
    "drivable_area_compliance": 1.0,
    "driving_direction_compliance": 1.0,
    "ego_is_making_progress": 1.0,
    "ego_progress_along_expert_route": 1.0,
    "time_to_collision_within_bound": 1.0,
    "speed_limit_compliance": 1.0,
    "ego_is_comfortable": 1.0,
}


def test_weights_and_multipliers():
    cfg = metrics_config()
    assert scenario_score(PERFECT, cfg) == 1.0
    assert scenario_score({**PERFECT, "time_to_collision_within_bound": 0.0}, cfg) == pytest.approx(11 / 16)
    assert scenario_score({**PERFECT, "ego_is_comfortable": 0.0}, cfg) == pytest.approx(14 / 16)
    assert scenario_score({**PERFECT, "speed_limit_compliance": 0.5}, cfg) == pytest.approx(14 / 16)
    assert scenario_score(
        {**PERFECT, "no_ego_at_fault_collisions": 0.5, "ego_is_comfortable": 0.0}, cfg
    ) == pytest.approx(0.5 * 14 / 16)
    assert scenario_score({**PERFECT, "drivable_area_compliance": 0.0}, cfg) == 0.0


def test_final_score_is_plain_mean_not_mean_of_type_means():
    cfg = metrics_config()
    rows = [{**PERFECT, "scenario_type": "a"}] * 3 + [
        {**PERFECT, "scenario_type": "b", "drivable_area_compliance": 0.0}
    ]
    table = pd.DataFrame(rows)
    table["score"] = score_column(table, cfg)
    doc = summarize(table, cfg, list(PERFECT))
    assert doc["score"] == pytest.approx(0.75)  # (1 + 1 + 1 + 0) / 4
    assert doc["mean_of_type_means"] == pytest.approx(0.5)  # (1 + 0) / 2: not the CLS
    assert doc["per_type"]["a"]["score"] == 1.0 and doc["per_type"]["b"]["num_scenarios"] == 1


def test_unknown_metric_fails_loudly():
    from dataclasses import replace

    from cafe_ad.sim.metrics import get_metric, register

    with pytest.raises(KeyError, match="unknown metric"):
        get_metric("no_such_metric")
    with pytest.raises(ValueError, match="twice"):
        register("ego_is_comfortable")(lambda ctx: None)
    with pytest.raises(KeyError):
        scenario_score(PERFECT, replace(metrics_config(), multipliers=("typo_metric",)))
