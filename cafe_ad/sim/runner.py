"""Run many scenarios in closed loop, in parallel, without letting one failure stop the run.

Each scenario is read, simulated and (optionally) post-processed by ``on_history`` inside a task
of the configured executor (``cafe_ad.execution``: this process, forked local workers or Ray),
one scenario per task; maps are loaded once per worker and location. A scenario
whose reading, planner or simulation raises is returned with ``status='failed'`` and the
traceback. Results come back in the order of ``scenarios`` whatever the worker count, and the
simulation itself is deterministic, so the same inputs give the same results. A task that fails
outside ``run_one`` (its worker died) is retried, then returned as failed too and ledgered.
"""

from __future__ import annotations

import time
import traceback
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Callable, Optional, Sequence

import numpy as np

from cafe_ad.constants import US_PER_S
from cafe_ad.execution import ExecutorConfig, run_tasks, unchecked_local
from cafe_ad.nuplan.log_reader import LogDB
from cafe_ad.nuplan.map_api import MapAPI
from cafe_ad.nuplan.map_io import load_map
from cafe_ad.nuplan.scenario import ScenarioConfig
from cafe_ad.sim.config import SimConfig
from cafe_ad.sim.controller import TwoStageController
from cafe_ad.sim.history import SimulationHistory
from cafe_ad.sim.log_playback import OPEN_LOOP, OPEN_LOOP_OBSERVATION, LogPlaybackController
from cafe_ad.sim.metrics.config import OpenLoopConfig
from cafe_ad.sim.metrics.open_loop import frame_stride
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
    open_loop_cfg: Optional[OpenLoopConfig]


_MAPS: dict[tuple[str, str, str], MapAPI] = {}  # per process: (maps_root, version, location) -> map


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
        scenario = SimScenario.from_log(
            ref.db_path, ref.token, map_api, job.scenario_cfg, job.config.history_buffer_duration_s, ref.scenario_type
        )
        planner = job.planner_factory(scenario)
        plan_every = 1
        if job.observation == OPEN_LOOP:  # the ego replays the log; the plans are only recorded
            controller = LogPlaybackController(scenario.expert)
            obs = make_observation_model(OPEN_LOOP_OBSERVATION, scenario, job.config.idm_agents)
            if job.open_loop_cfg is not None:
                plan_every = open_loop_plan_every(scenario, job.open_loop_cfg)
        else:
            controller = TwoStageController(job.config.lqr, job.config.bicycle)
            obs = make_observation_model(job.observation, scenario, job.config.idm_agents)
        history = replace(
            simulate(scenario, planner, obs, controller, plan_every), expert_future=scenario.expert_after()
        )
        output = job.on_history(history) if job.on_history is not None else None
        return SimulationResult(
            ref, STATUS_OK, history if job.keep_history else None, output, None, time.perf_counter() - start
        )
    except Exception:  # noqa: BLE001 - a failing scenario is recorded, never fatal
        return SimulationResult(ref, STATUS_FAILED, None, None, traceback.format_exc(), time.perf_counter() - start)


def open_loop_plan_every(scenario: SimScenario, cfg: OpenLoopConfig) -> int:
    """The open-loop score's frame stride on this scenario's simulated iterations (0 ... N-2,
    the frames the metric sees): the planner is needed at those frames only."""
    frame_dt_s = float(np.mean(np.diff(np.asarray(scenario.time_us[: scenario.num_iterations - 1])))) / US_PER_S
    return frame_stride(frame_dt_s, cfg)


def _simulate(job: _Job, ref: ScenarioRef) -> SimulationResult:
    """Task: one scenario; maps are not shipped back, the parent re-attaches them."""
    result = run_one(ref, job)
    if result.history is not None:
        result = replace(result, history=replace(result.history, map_api=None))
    return result


def run_scenarios(
    scenarios: Sequence[ScenarioRef],
    planner_factory: PlannerFactory,
    observation: str,
    workers: int,
    progress: bool = True,
    *,
    config: SimConfig,
    scenario_cfg: ScenarioConfig,
    maps_root: Path,
    maps_version: str,
    on_history: Optional[Callable[[SimulationHistory], Any]] = None,
    keep_history: bool = True,
    open_loop_cfg: Optional[OpenLoopConfig] = None,
    executor: Optional[ExecutorConfig] = None,
    ledger: Optional[Path] = None,
) -> list[SimulationResult]:
    """Simulate ``scenarios`` with planners from ``planner_factory(scenario)``.

    Args:
        observation: 'nonreactive' (CLS-NR), 'reactive' (CLS-R) or 'open_loop' (OLS: the ego
            replays the log among the logged objects).
        workers: processes; <= 1 runs in this process.
        on_history: run on each history inside the worker (e.g. the metrics); its return value
            is ``SimulationResult.output`` (must be picklable).
        keep_history: return the histories (set False to ship back only ``output``).
        open_loop_cfg: with 'open_loop', call the planner only at the frames this open-loop score
            compares (``simulate``'s ``plan_every``); None calls it at every frame.
        executor: the engine, its retries and failure share (None: this process or a local
            pool, no retries, every failure tolerated). ledger: the failure ledger's path.
    Returns: one result per scenario, in input order.
    Raises: cafe_ad.execution.TaskFailuresError past the executor's failure share.
    """
    job = _Job(
        planner_factory,
        observation,
        config,
        scenario_cfg,
        Path(maps_root),
        maps_version,
        on_history,
        keep_history,
        open_loop_cfg,
    )
    outcome = run_tasks(
        _simulate,
        scenarios,
        executor or unchecked_local(),
        workers,
        f"simulate ({observation})",
        context=job,
        keys=[f"{Path(r.db_path).stem}/{r.token}/{r.scenario_type}" for r in scenarios],
        ledger=ledger,
        progress=progress,
        unit="scenario",
    )
    ledgered = iter(outcome.failures)  # in input order, like the None results they stand for
    results = []
    for ref, res in zip(scenarios, outcome.results):
        if res is None:
            f = next(ledgered)
            res = SimulationResult(ref, STATUS_FAILED, None, None, f"{f.error_type}: {f.message}\n{f.traceback}", 0.0)
        elif res.history is not None:
            res = replace(res, history=replace(res.history, map_api=_map_for(res, job)))
        results.append(res)
    return results


def _map_for(result: SimulationResult, job: _Job) -> MapAPI:
    return _map(job.maps_root, job.maps_version, result.history.meta.map_name)
