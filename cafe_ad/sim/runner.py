"""Run many scenarios in closed loop, in parallel, without letting one failure stop the run.

Each scenario is read, simulated and (optionally) post-processed by ``on_history`` inside a worker
process (fork), one scenario per task; maps are loaded once per worker and location. A scenario
whose reading, planner or simulation raises is returned with ``status='failed'`` and the
traceback. Results come back in the order of ``scenarios`` whatever the worker count, and the
simulation itself is deterministic, so the same inputs give the same results.
"""

from __future__ import annotations

import multiprocessing as mp
import sys
import time
import traceback
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Callable, Optional, Sequence

from tqdm import tqdm

from cafe_ad.nuplan.log_reader import LogDB
from cafe_ad.nuplan.map_api import MapAPI
from cafe_ad.nuplan.map_io import load_map
from cafe_ad.nuplan.scenario import ScenarioConfig
from cafe_ad.sim.config import SimConfig
from cafe_ad.sim.controller import TwoStageController
from cafe_ad.sim.history import SimulationHistory
from cafe_ad.sim.log_playback import OPEN_LOOP, OPEN_LOOP_OBSERVATION, LogPlaybackController
from cafe_ad.sim.observations import make_observation_model
from cafe_ad.sim.planner import Planner
from cafe_ad.sim.scenario import SimScenario
from cafe_ad.sim.simulator import simulate

STATUS_OK, STATUS_FAILED = "ok", "failed"
PlannerFactory = Callable[[SimScenario], Planner]


@dataclass(frozen=True)
class ScenarioRef:
    """db_path: the log. token: anchor lidar_pc token (hex). scenario_type: its type ('unknown')."""

    db_path: Path
    token: str
    scenario_type: str


@dataclass(frozen=True)
class SimulationResult:
    """Outcome of one scenario.

    Attributes:
        ref: which scenario. status: 'ok' or 'failed'.
        history: the simulation (None when failed or when ``keep_history`` was False).
        output: what ``on_history`` returned (None without it or when failed).
        error: the formatted traceback when failed, else None. wall_s: seconds spent.
    """

    ref: ScenarioRef
    status: str
    history: Optional[SimulationHistory]
    output: Any
    error: Optional[str]
    wall_s: float


@dataclass(frozen=True)
class _Job:
    planner_factory: PlannerFactory
    observation: str
    config: SimConfig
    scenario_cfg: ScenarioConfig
    maps_root: Path
    maps_version: str
    on_history: Optional[Callable[[SimulationHistory], Any]]
    keep_history: bool


_MAPS: dict[tuple[str, str, str], MapAPI] = {}  # per process: (maps_root, version, location) -> map
_JOB: Optional[_Job] = None


def _map(root: Path, version: str, location: str) -> MapAPI:
    key = (str(root), version, location)
    if key not in _MAPS:
        _MAPS[key] = load_map(Path(root), location, version)
    return _MAPS[key]


def run_one(ref: ScenarioRef, job: _Job) -> SimulationResult:
    """Simulate one scenario; any exception becomes a 'failed' result with its traceback."""
    start = time.perf_counter()
    try:
        with LogDB(Path(ref.db_path)) as db:
            location = db.map_name
        map_api = _map(job.maps_root, job.maps_version, location)
        scenario = SimScenario.from_log(ref.db_path, ref.token, map_api, job.scenario_cfg,
                                        job.config.history_buffer_duration_s, ref.scenario_type)
        planner = job.planner_factory(scenario)
        if job.observation == OPEN_LOOP:  # the ego replays the log; the plans are only recorded
            controller = LogPlaybackController(scenario.expert)
            obs = make_observation_model(OPEN_LOOP_OBSERVATION, scenario, job.config.idm_agents)
        else:
            controller = TwoStageController(job.config.lqr, job.config.bicycle)
            obs = make_observation_model(job.observation, scenario, job.config.idm_agents)
        history = replace(simulate(scenario, planner, obs, controller), expert_future=scenario.expert_after())
        output = job.on_history(history) if job.on_history is not None else None
        return SimulationResult(ref, STATUS_OK, history if job.keep_history else None, output, None,
                                time.perf_counter() - start)
    except Exception:  # noqa: BLE001 - a failing scenario is recorded, never fatal
        return SimulationResult(ref, STATUS_FAILED, None, None, traceback.format_exc(), time.perf_counter() - start)


def _init_worker(job: _Job) -> None:
    global _JOB
    _JOB = job
    if "torch" in sys.modules:  # learned planners: one intra-op thread per worker, no oversubscription
        sys.modules["torch"].set_num_threads(1)


def _run_indexed(item: tuple[int, ScenarioRef]) -> tuple[int, SimulationResult]:
    index, ref = item
    result = run_one(ref, _JOB)
    if result.history is not None:  # maps are not shipped back: re-attached in the parent
        result = replace(result, history=replace(result.history, map_api=None))
    return index, result


def run_scenarios(scenarios: Sequence[ScenarioRef], planner_factory: PlannerFactory, observation: str,
                  workers: int, progress: bool = True, *, config: SimConfig, scenario_cfg: ScenarioConfig,
                  maps_root: Path, maps_version: str,
                  on_history: Optional[Callable[[SimulationHistory], Any]] = None,
                  keep_history: bool = True) -> list[SimulationResult]:
    """Simulate ``scenarios`` with planners from ``planner_factory(scenario)``.

    Args:
        observation: 'nonreactive' (CLS-NR), 'reactive' (CLS-R) or 'open_loop' (OLS: the ego
            replays the log among the logged objects).
        workers: processes; <= 1 runs in this process.
        on_history: run on each history inside the worker (e.g. the metrics); its return value
            is ``SimulationResult.output`` (must be picklable).
        keep_history: return the histories (set False to ship back only ``output``).
    Returns: one result per scenario, in input order.
    """
    job = _Job(planner_factory, observation, config, scenario_cfg, Path(maps_root), maps_version,
               on_history, keep_history)
    bar = tqdm(total=len(scenarios), desc=f"simulate ({observation})", unit="scenario", disable=not progress)
    results: list[Optional[SimulationResult]] = [None] * len(scenarios)
    try:
        if workers <= 1 or len(scenarios) <= 1:
            for i, ref in enumerate(scenarios):
                results[i] = run_one(ref, job)
                bar.update(1)
        else:
            with mp.get_context("fork").Pool(workers, initializer=_init_worker, initargs=(job,)) as pool:
                for i, res in pool.imap_unordered(_run_indexed, list(enumerate(scenarios))):
                    if res.history is not None:
                        res = replace(res, history=replace(res.history, map_api=_map_for(res, job)))
                    results[i] = res
                    bar.update(1)
    finally:
        bar.close()
    return [r for r in results if r is not None]


def _map_for(result: SimulationResult, job: _Job) -> MapAPI:
    return _map(job.maps_root, job.maps_version, result.history.meta.map_name)
