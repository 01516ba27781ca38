"""Open-loop simulation: the ego follows the log (devkit ``log_play_back_controller``).

The planner is called at every iteration with the logged ego and the logged objects, and its
trajectory is recorded but never executed: what the open-loop score (OLS) compares with the
expert's future.
"""

from __future__ import annotations

import numpy as np

from cafe_ad.outputs import OPEN_LOOP  # noqa: F401  (the evaluate stage's observation name of an open-loop run)
from cafe_ad.sim.state import EgoStateArray, Trajectory

OPEN_LOOP_OBSERVATION = "nonreactive"  # the objects of an open-loop run: the log's


class LogPlaybackController:
    """``TwoStageController``'s interface; ``step`` returns the logged state of the next iteration."""

    def __init__(self, expert: EgoStateArray):
        self._expert = expert
        self._time_us = np.asarray(expert.time_us, dtype=np.int64)

    def step(self, state: EgoStateArray, trajectory: Trajectory, dt_s: float) -> EgoStateArray:
        """The logged ego at the iteration after ``state``'s (the trajectory is ignored)."""
        now = int(np.asarray(state.time_us))
        i = int(np.searchsorted(self._time_us, now, side="right"))
        if i >= len(self._time_us):
            raise IndexError(f"log playback: no logged iteration after {now} us")
        return self._expert[i]
