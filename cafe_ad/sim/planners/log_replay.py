"""The expert planner (devkit ``LogFuturePlanner``): returns the logged future of the scenario.

At iteration i it returns the *logged* ego pose at i followed by ``num_poses`` logged poses over
``horizon_s`` (0.5 s apart with the devkit's 8 s / 16), read from the 20 Hz log rows, so the
future may reach past the scenario's end. Near the log's end fewer poses remain; with fewer than
one the previous trajectory is reused (the devkit's fallback).
"""

from __future__ import annotations

from typing import Optional

import numpy as np

from cafe_ad.constants import LOG_ROW_INTERVAL_S, US_PER_S
from cafe_ad.sim.config import LogReplayConfig
from cafe_ad.sim.planner import Planner, PlannerInitialization, PlannerInput
from cafe_ad.sim.scenario import SimScenario
from cafe_ad.sim.state import Trajectory


class LogReplayPlanner(Planner):
    """Replays the expert. Build it per scenario: ``LogReplayPlanner(scenario, cfg)``."""

    name = "log_replay"

    def __init__(self, scenario: SimScenario, cfg: LogReplayConfig):
        self._scenario = scenario
        # devkit sample_indices_with_time_horizon: every (horizon / num_poses / row interval) rows
        self._row_step = int(round(cfg.horizon_s / cfg.num_poses / LOG_ROW_INTERVAL_S))
        self._num_poses = cfg.num_poses
        self._last: Optional[Trajectory] = None

    def initialize(self, init: PlannerInitialization) -> None:
        self._last = None

    def compute_trajectory(self, inp: PlannerInput) -> Trajectory:
        log = self._scenario.log_ego
        row = int(self._scenario.iteration_rows[inp.iteration.index])
        rows = row + self._row_step * np.arange(self._num_poses + 1)
        rows = rows[rows < len(log)]
        if len(rows) < 2:
            if self._last is None:
                raise RuntimeError("the log has no future ego pose to replay")
            return self._last
        t = (np.asarray(log.time_us)[rows] - int(log.time_us[row])) / US_PER_S
        self._last = Trajectory.from_arrays(t, log.x[rows], log.y[rows], log.heading[rows], log.vx[rows])
        return self._last


def log_replay_factory(cfg: LogReplayConfig):
    """A picklable ``planner_factory`` for the runner: scenario -> LogReplayPlanner."""
    return _LogReplayFactory(cfg)


class _LogReplayFactory:
    def __init__(self, cfg: LogReplayConfig):
        self.cfg = cfg

    def __call__(self, scenario: SimScenario) -> LogReplayPlanner:
        return LogReplayPlanner(scenario, self.cfg)
