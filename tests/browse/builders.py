"""A small real browser site: two planners simulated on the simulator tests' world, scored,
their compact histories kept as the evaluate stage keeps them, and the site built from that."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import pandas as pd

from cafe_ad.browse.build import build_browser
from cafe_ad.browse.config import load_browse_config
from cafe_ad.config import load_section
from cafe_ad.io import write_parquet
from cafe_ad.nuplan.map_io import load_map
from cafe_ad.nuplan.scenario import load_scenario_config
from cafe_ad.sim.config import load_sim_config
from cafe_ad.sim.history_store import HistoryConfig, HistoryRecorder
from cafe_ad.sim.metrics.config import MetricsConfig
from cafe_ad.sim.planners import planner_factory
from cafe_ad.sim.planners.config import load_planner_config
from cafe_ad.sim.results import MetricsEvaluator, results_table, scored_metric_names_by_observation
from cafe_ad.sim.runner import ScenarioRef, run_scenarios
from tests.sim import world
from tests.support.feature_world import PARAMS

N_FRAMES, ANCHOR = 400, 100  # as in tests/sim/test_simulator.py: 151 iterations
PLANNERS = ("log_replay", "idm")
SPLITS = ("hard", "random")  # the same runs under two split names: two index rows, one page
OBSERVATION = "nonreactive"
EVAL_DIR, HISTORIES = "data/eval", "data/histories"
LIGHT_CONNECTOR = 10  # the world's connector with a traffic light (red throughout)


def write_site(root: Path, max_pages: int = 5):
    """Simulate, score and record under ``root``, then build ``root/reports/browser``.

    Returns (the BrowseConfig used, the SiteSummary, the concatenated results tables).
    """
    maps_root = world.write_root(root / "maps")
    spec = world.curvy_expert(N_FRAMES)
    spec.tracks += [
        world.moving(N_FRAMES, 40.0, 0.5 * world.W, 5.0),
        world.moving(N_FRAMES, 80.0, 1.5 * world.W, 0.0, category="pedestrian", length=0.6, width=0.6),
    ]
    spec.lights = {LIGHT_CONNECTOR: "red"}
    tokens = world.write_log(root / "curvy.db", spec)
    refs = [
        ScenarioRef(root / "curvy.db", tokens[ANCHOR], "changing_lane"),
        ScenarioRef(root / "curvy.db", tokens[ANCHOR + 20], "following_lane"),
    ]
    sim_cfg = load_sim_config(PARAMS)
    evaluator = MetricsEvaluator(load_section(MetricsConfig, "metrics", PARAMS))
    tables = []
    for planner in PLANNERS:
        factory = planner_factory(planner, load_planner_config(PARAMS), sim_cfg)
        recorder = HistoryRecorder(evaluator, root / HISTORIES, planner, HistoryConfig(HISTORIES, 5))
        results = run_scenarios(
            refs,
            factory,
            OBSERVATION,
            1,
            progress=False,
            config=sim_cfg,
            scenario_cfg=load_scenario_config(PARAMS),
            maps_root=maps_root,
            maps_version="nuplan-maps-v1.0",
            on_history=recorder,
            keep_history=False,
        )
        for split in SPLITS:
            table = results_table(results, ["curvy"] * len(refs), planner, OBSERVATION, split)
            write_parquet(root / EVAL_DIR / f"{planner}_{OBSERVATION}_{split}.parquet", table)
            tables.append(table)
    cfg = replace(load_browse_config(PARAMS), eval_dir=EVAL_DIR, out_dir="reports/browser", max_pages=max_pages)
    summary = build_browser(
        root,
        cfg,
        root / HISTORIES,
        lambda name: load_map(maps_root, name),
        scored_metric_names_by_observation(load_section(MetricsConfig, "metrics", PARAMS)),
    )
    return cfg, summary, pd.concat(tables, ignore_index=True)
