"""One feature-assembly path: the closed-loop planner's features of a scenario's first simulation
step equal the cache's features of the same lidar_pc frame, array for array.

The log has a future and the simulation does not: the future frames of the agent tracks, the
targets derived from them, the reference lines' future projection and the interaction labels
are training labels; those the simulated sample must leave empty. Everything else is compared
exactly (no tolerance).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from cafe_ad.features.builder import build_log_samples
from cafe_ad.nuplan.scenario import load_scenario_config
from cafe_ad.sim.config import load_sim_config
from cafe_ad.sim.planner import SimulationIteration
from cafe_ad.sim.planners.learned import SIM_LABEL, SimFeatureBuilder
from cafe_ad.sim.scenario import SimScenario
from cafe_ad.sim.simulator import HistoryBuffer
from tests.support.feature_world import PARAMS
from tests.support.feature_world import feature_config as fw_feature_config
from tests.support.feature_world import split_rows as fw_split_rows
from tests.support.feature_world import write_log as fw_write_log

ANCHOR = 140  # 20 Hz log frame the scenario is anchored at; its window starts scenario.offset_s before
LABEL_META = ("token", "log_name", "scenario_type", "type_id", "dominant", "split")


def _first_step_input(db, token, api):
    scenario = SimScenario.from_log(
        db, token, api, load_scenario_config(PARAMS), load_sim_config(PARAMS).history_buffer_duration_s, "unknown"
    )
    buffer = HistoryBuffer(scenario)
    buffer.append(scenario.expert[0], scenario.observations[0])  # what simulate() does before step 0
    inp = buffer.planner_input(SimulationIteration(0, int(scenario.time_us[0])), scenario.traffic_lights[0])
    return scenario, inp


@pytest.fixture(scope="module")
def both(tmp_path_factory, world_map):
    db = tmp_path_factory.mktemp("logs") / "log-s.db"
    tokens = fw_write_log(db)
    cfg = fw_feature_config()
    scenario, inp = _first_step_input(db, tokens[ANCHOR], world_map.api)
    first = int(scenario.iteration_rows[0])  # the log frame of the first simulation step
    assert first - cfg.history_steps * 2 >= 0, "the cache's sample needs its whole history in the log"
    cached, failures = build_log_samples(db, fw_split_rows("log-s", [tokens[first]]), lambda _: world_map, cfg)
    assert failures == []
    simulated, _ = SimFeatureBuilder(world_map.api, scenario.route_roadblock_ids, cfg).build(inp)
    return cached[0], simulated, cfg


def _fields(obj, prefix=""):
    """(dotted name, array) of every array of a features container, nested ones included."""
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        if dataclasses.is_dataclass(value):
            yield from _fields(value, f"{prefix}{f.name}.")
        else:
            yield f"{prefix}{f.name}", value


def test_the_first_step_has_a_full_history_and_a_scene(both):
    _, simulated, cfg = both
    h = cfg.history_steps
    assert simulated.agents.valid_mask[:, : h + 1].all()  # ego and the three agents in range, every frame
    assert simulated.agents.position.shape[0] > 1 and simulated.map.valid_mask.any()
    assert simulated.reference_lines.position.shape[0] > 0 and simulated.static_objects.position.shape[0] > 0


def test_simulated_features_equal_the_cache_s_exactly(both):
    cached, simulated, cfg = both
    h = cfg.history_steps
    label_only = {"agents.target", "reference_lines.future_projection", "causal.interaction_label"}
    track_fields = {"agents.position", "agents.heading", "agents.velocity", "agents.shape", "agents.valid_mask"}
    compared = 0
    for (name, a), (_, b) in zip(_fields(cached), _fields(simulated)):
        if name.startswith("meta."):
            key = name.removeprefix("meta.")
            assert (b == SIM_LABEL[key]) if key in LABEL_META else (a == b), name
            continue
        if name in label_only:
            assert not np.any(b), f"{name}: a simulated sample has no future to label"
            continue
        if name in track_fields:
            assert not simulated.agents.valid_mask[:, h + 1 :].any()  # no future frame in closed loop
            a, b = a[:, : h + 1], b[:, : h + 1]
        if a is None or b is None:
            assert a is None and b is None, name
            continue
        assert a.dtype == b.dtype and a.shape == b.shape, name
        np.testing.assert_array_equal(a, b, err_msg=name)
        compared += 1
    assert compared >= 20  # the comparison did cover the containers
