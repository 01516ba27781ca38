"""The planner interface of the closed-loop simulator (devkit ``AbstractPlanner``).

A planner is built once per scenario (by the runner's ``planner_factory``), initialised once with
the map and the route, then called at every iteration (10 Hz) with the rolling history buffer.
It returns a ``Trajectory`` of global rear-axle poses starting at the current time; the simulator
tracks it with the two-stage controller (``cafe_ad.sim.controller``).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Optional

from cafe_ad.nuplan.map_api import MapAPI
from cafe_ad.sim.state import EgoStateArray, Observation, TrafficLightFrame, Trajectory


@dataclass(frozen=True)
class PlannerInitialization:
    """Given once, before the first call.

    Attributes:
        map_api: the scenario's map.
        route_roadblock_ids: ROADBLOCK / ROADBLOCK_CONNECTOR ids of the expert's route (scene
            ``roadblock_ids``, in order; may extend beyond the scenario).
        mission_goal: (x, y, heading) global, often far away; None when the scene has none.
    """

    map_api: MapAPI
    route_roadblock_ids: tuple[str, ...]
    mission_goal: Optional[tuple[float, float, float]]


@dataclass(frozen=True)
class SimulationIteration:
    """index: 0-based iteration. time_us: its (log) timestamp, µs."""

    index: int
    time_us: int

    @property
    def time_s(self) -> float:
        return self.time_us * 1e-6


@dataclass(frozen=True)
class PlannerInput:
    """Given at every iteration.

    Attributes:
        iteration: the current iteration.
        ego_history: (H,) EgoStateArray, oldest first; ``ego_history[-1]`` is the current state.
            H = the buffer size (22 frames = 2.1 s at 0.1 s, fewer near a log's start).
        observation_history: H Observations aligned with ``ego_history`` (last = now).
        traffic_lights: the lights at the current iteration (from the log).
    """

    iteration: SimulationIteration
    ego_history: EgoStateArray
    observation_history: tuple[Observation, ...]
    traffic_lights: TrafficLightFrame

    @property
    def ego_state(self) -> EgoStateArray:
        """The current ego state (0-d fields)."""
        return self.ego_history[-1]

    @property
    def observation(self) -> Observation:
        return self.observation_history[-1]


class Planner(ABC):
    """A closed-loop planner. Subclasses set ``name`` and implement the two methods."""

    name: str = "planner"

    @abstractmethod
    def initialize(self, init: PlannerInitialization) -> None:
        """Called once per scenario before the first ``compute_trajectory``."""

    @abstractmethod
    def compute_trajectory(self, inp: PlannerInput) -> Trajectory:
        """The trajectory to follow from now (global rear-axle poses, ``time_s[0]`` = 0)."""
