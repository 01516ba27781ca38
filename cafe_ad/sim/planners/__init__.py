"""Closed-loop planners and their registry.

``planner_factory(name, planners_cfg, sim_cfg, model=None, feature_cfg=None)`` returns the
runner's ``PlannerFactory`` (``SimScenario -> Planner``) for a registered name; an unknown name
raises ``KeyError`` listing the known ones. Names: log_replay, idm, pdm_closed, learned, hybrid
(the last two need ``model``, a ``CafeModel`` in eval mode, with the ``feature_cfg`` it was
trained on, or ``planners.learned.checkpoint``: an exported model carrying both).
"""

from __future__ import annotations

from typing import Any, Callable

from cafe_ad.sim.config import SimConfig
from cafe_ad.sim.planners.config import PlannerConfig

# name -> builder(planners_cfg, sim_cfg, model, feature_cfg) -> (scenario -> Planner)
Builder = Callable[[PlannerConfig, SimConfig, Any, Any], Callable[[Any], Any]]


def _log_replay(pc: PlannerConfig, sc: SimConfig, model: Any, feature_cfg: Any):
    from cafe_ad.sim.planners.log_replay import LogReplayPlanner

    return lambda scenario: LogReplayPlanner(scenario, sc.log_replay)


def _idm(pc: PlannerConfig, sc: SimConfig, model: Any, feature_cfg: Any):
    from cafe_ad.sim.planners.idm import IdmPlanner

    return lambda scenario: IdmPlanner(pc.idm)


def _pdm(pc: PlannerConfig, sc: SimConfig, model: Any, feature_cfg: Any):
    from cafe_ad.sim.controller import TwoStageController
    from cafe_ad.sim.planners.pdm.planner import PdmClosedPlanner

    return lambda scenario: PdmClosedPlanner(pc.pdm, TwoStageController(sc.lqr, sc.bicycle))


def _learned(pc: PlannerConfig, sc: SimConfig, model: Any, feature_cfg: Any):
    from cafe_ad.sim.planners.learned import LearnedPlanner, resolve_model

    m, features = resolve_model(model, pc.learned, feature_cfg)
    return lambda scenario: LearnedPlanner(m, pc.learned, features)


def _hybrid(pc: PlannerConfig, sc: SimConfig, model: Any, feature_cfg: Any):
    from cafe_ad.sim.controller import TwoStageController
    from cafe_ad.sim.planners.hybrid import HybridPlanner
    from cafe_ad.sim.planners.learned import resolve_model

    m, features = resolve_model(model, pc.learned, feature_cfg)
    return lambda scenario: HybridPlanner(m, pc, TwoStageController(sc.lqr, sc.bicycle), features)


REGISTRY: dict[str, Builder] = {
    "log_replay": _log_replay,
    "idm": _idm,
    "pdm_closed": _pdm,
    "learned": _learned,
    "hybrid": _hybrid,
}


def planner_factory(
    name: str, planners_cfg: PlannerConfig, sim_cfg: SimConfig, model: Any = None, feature_cfg: Any = None
):
    """The runner's ``SimScenario -> Planner`` factory for ``name`` (KeyError if unknown)."""
    if name not in REGISTRY:
        raise KeyError(f"unknown planner {name!r}; known: {', '.join(sorted(REGISTRY))}")
    return REGISTRY[name](planners_cfg, sim_cfg, model, feature_cfg)


__all__ = ("REGISTRY", "planner_factory")
