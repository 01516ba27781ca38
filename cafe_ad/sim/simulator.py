"""The closed-loop loop (devkit ``Simulation`` + ``StepSimulationTimeController``).

While ``index < N - 1``: build the planner input from the rolling history buffer, call the
planner, record (ego, observation, lights, trajectory) of this iteration, then — unless the next
iteration is the last — propagate the ego with the two-stage controller over the actual log time
difference and advance the observation. The history therefore holds iterations 0 ... N-2.

``plan_every = s > 1`` calls the planner at iterations 0, s, 2s, ... only and records, at the
others, the plan in force (the last one, unchanged). Only open-loop runs use it: the ego replays
the log whatever the plan, and the open-loop score compares the plans of those iterations alone,
so the score is the same as with a call at every iteration, at 1/s of the planner's cost.
"""

from __future__ import annotations

from collections import deque

import numpy as np

from cafe_ad.constants import US_PER_S
from cafe_ad.sim.controller import TwoStageController
from cafe_ad.sim.history import SimulationHistory
from cafe_ad.sim.observations import ObservationModel
from cafe_ad.sim.planner import Planner, PlannerInitialization, PlannerInput, SimulationIteration
from cafe_ad.sim.scenario import SimScenario
from cafe_ad.sim.state import EgoStateArray, Trajectory


class HistoryBuffer:
    """Rolling (ego, observation) buffer of ``size`` frames, pre-filled from the log's past.

    The stacked ego history handed to the planner is kept up to date incrementally (drop the
    oldest row, append the new one) instead of re-concatenating every frame at every iteration;
    the same array either way.
    """

    def __init__(self, scenario: SimScenario):
        self.ego: deque[EgoStateArray] = deque(
            (scenario.past_ego[i] for i in range(len(scenario.past_ego))), maxlen=scenario.buffer_size
        )
        self.observations = deque(scenario.past_observations, maxlen=scenario.buffer_size)
        self._ego_array: EgoStateArray | None = None

    def append(self, ego: EgoStateArray, observation) -> None:
        full = self.ego.maxlen is not None and len(self.ego) == self.ego.maxlen
        self.ego.append(ego)
        self.observations.append(observation)
        if self._ego_array is not None:
            kept = self._ego_array[1:] if full else self._ego_array
            self._ego_array = EgoStateArray.concat([kept, ego])

    def planner_input(self, iteration: SimulationIteration, lights) -> PlannerInput:
        if self._ego_array is None:
            self._ego_array = EgoStateArray.concat(list(self.ego))
        return PlannerInput(iteration, self._ego_array, tuple(self.observations), lights)


def step_ego(
    controller: TwoStageController, ego: EgoStateArray, trajectory: Trajectory, time_us: int, next_time_us: int
) -> EgoStateArray:
    """Pure: the ego state at ``next_time_us`` after tracking ``trajectory`` from ``ego``."""
    nxt = controller.step(ego, trajectory, (next_time_us - time_us) / US_PER_S)
    return nxt.with_(time_us=np.asarray(next_time_us, dtype=np.int64))


def simulate(
    scenario: SimScenario,
    planner: Planner,
    observation: ObservationModel,
    controller: TwoStageController,
    plan_every: int = 1,
) -> SimulationHistory:
    """Run one scenario in closed loop and return its history (``plan_every``: see the module)."""
    if plan_every < 1:
        raise ValueError(f"simulate: plan_every must be >= 1, got {plan_every}")
    times = scenario.time_us
    n = scenario.num_iterations
    buffer = HistoryBuffer(scenario)
    ego = scenario.expert[0]
    buffer.append(ego, observation.observation())
    planner.initialize(PlannerInitialization(scenario.map_api, scenario.route_roadblock_ids, scenario.mission_goal))
    egos, observations, lights, trajectories = [], [], [], []
    trajectory = None
    for i in range(n - 1):
        if i % plan_every == 0:
            iteration = SimulationIteration(i, int(times[i]))
            trajectory = planner.compute_trajectory(buffer.planner_input(iteration, scenario.traffic_lights[i]))
            if not isinstance(trajectory, Trajectory):
                raise TypeError(f"planner {planner.name} returned {type(trajectory).__name__}, not a Trajectory")
        egos.append(ego)
        observations.append(buffer.observations[-1])
        lights.append(scenario.traffic_lights[i])
        trajectories.append(trajectory)
        if i + 1 >= n - 1:  # the time controller has reached the end: no last propagation
            break
        nxt = step_ego(controller, ego, trajectory, int(times[i]), int(times[i + 1]))
        observation.update(i, i + 1, ego, (times[i + 1] - times[i]) / US_PER_S)
        ego = nxt
        buffer.append(ego, observation.observation())
    return SimulationHistory(
        meta=scenario.meta,
        planner_name=planner.name,
        observation_kind=observation.kind,
        ego=EgoStateArray.concat(egos),
        observations=tuple(observations),
        traffic_lights=tuple(lights),
        trajectories=tuple(trajectories),
        expert=scenario.expert,
        map_api=scenario.map_api,
        route_roadblock_ids=scenario.route_roadblock_ids,
        mission_goal=scenario.mission_goal,
    )
