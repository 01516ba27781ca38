"""Running a table of scenarios through an evaluated planner: what the mine, evaluate, analyze
and report stages share (they never import each other).

Planner names (``EVAL_PLANNERS``): the rule-based ``log_replay``, ``idm``, ``pdm_closed``; per
trained variant V (pluto, apt, csfi, cafe) ``V`` = the learned planner without post-processing
and ``V_hybrid`` = with PLUTO's post-processing. Both load ``<train.out_dir>/V/model.pt`` and
build their features from the configuration stored in it; a missing checkpoint fails before any
simulation, naming the file.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import Optional

import pandas as pd

from cafe_ad import outputs
from cafe_ad.config import load_section
from cafe_ad.model.variants import VARIANTS
from cafe_ad.nuplan.roots import DataConfig, resolve_roots
from cafe_ad.nuplan.scenario import load_scenario_config
from cafe_ad.sim.config import load_sim_config
from cafe_ad.sim.metrics.config import MetricsConfig
from cafe_ad.sim.results import MetricsEvaluator, results_table

RULE_BASED = ("log_replay", "idm", "pdm_closed")  # registry names, used as-is
HYBRID_SUFFIX = "_hybrid"
BENCHMARK = {"nonreactive": "CLS-NR", "reactive": "CLS-R", outputs.OPEN_LOOP: "OLS"}


@dataclass(frozen=True)
class EvalPlanner:
    """One evaluated planner.

    Attributes:
        name: the stage's name (output file stem part). kind: the planner registry name
            (``cafe_ad.sim.planners.REGISTRY``). variant: the trained model variant whose
            checkpoint it loads, None for rule-based planners.
    """

    name: str
    kind: str
    variant: Optional[str]


def _planner_table() -> dict[str, EvalPlanner]:
    table = {n: EvalPlanner(n, n, None) for n in RULE_BASED}
    for v in VARIANTS:
        table[v] = EvalPlanner(v, "learned", v)
        table[v + HYBRID_SUFFIX] = EvalPlanner(v + HYBRID_SUFFIX, "hybrid", v)
    return table


EVAL_PLANNERS: dict[str, EvalPlanner] = _planner_table()


class CheckpointMissing(FileNotFoundError):
    """A learned planner's checkpoint is not on disk."""


def build_planner_factory(name: str, params: Path, out_root: Path = Path("."), model_dir: Optional[Path] = None):
    """The runner's ``SimScenario -> Planner`` factory of evaluated planner ``name``; a learned
    planner loads ``<model_dir>/<variant>/model.pt`` when ``model_dir`` is given (a curated run).

    Raises ValueError for an unknown name and CheckpointMissing when a learned planner's
    checkpoint does not exist.
    """
    from cafe_ad.sim.planners import planner_factory
    from cafe_ad.sim.planners.config import load_planner_config

    if name not in EVAL_PLANNERS:
        raise ValueError(f"unknown planner {name!r}; known: {', '.join(EVAL_PLANNERS)}")
    spec = EVAL_PLANNERS[name]
    pcfg = load_planner_config(params)
    if spec.variant is not None:
        ckpt = (
            outputs.model_path(spec.variant, params, out_root)
            if model_dir is None
            else Path(model_dir) / spec.variant / outputs.MODEL_FILE
        )
        if not ckpt.is_file():
            raise CheckpointMissing(
                f"planner {name!r}: checkpoint {ckpt} not found (run `cafe-ad train --variant {spec.variant}` first)"
            )
        pcfg = replace(pcfg, learned=replace(pcfg.learned, checkpoint=str(ckpt)))
    return planner_factory(spec.kind, pcfg, load_sim_config(params))


def read_scenario_table(src: Path) -> pd.DataFrame:
    """The ``SCENARIO_KEY`` rows of a scenario table (a mined split); FileNotFoundError or
    ValueError naming the file when it is absent or lacks a column."""
    if not Path(src).exists():
        raise FileNotFoundError(f"{src}: not found (run the mine stage)")
    table = pd.read_parquet(src)
    absent = [c for c in outputs.SCENARIO_KEY if c not in table.columns]
    if absent:
        raise ValueError(f"{src}: missing column(s) {absent}")
    return table[list(outputs.SCENARIO_KEY)]


def simulate_table(
    table: pd.DataFrame,
    planner: str,
    observation: str,
    split: str,
    workers: int,
    params: Path,
    progress: bool = True,
    out_root: Path = Path("."),
    keep_histories: bool = False,
    ledger: Optional[Path] = None,
    model_dir: Optional[Path] = None,
) -> pd.DataFrame:
    """Simulate and score every (token, log_name, scenario_type) row on params.yaml's executor;
    the results table (``cafe_ad.sim.results.results_table``, one row per input row, failures
    included). ``keep_histories``: also write each compact history (``cafe_ad.sim.history_store``).
    ``ledger``: where the failure ledger goes. ``model_dir``: see ``build_planner_factory``. Raises cafe_ad.execution.TaskFailuresError when more
    scenario tasks failed (after their retries) than ``executor.max_failure_share`` allows."""
    from cafe_ad.execution import load_executor_config
    from cafe_ad.sim.history_store import HistoryRecorder, load_history_config
    from cafe_ad.sim.runner import ScenarioRef, run_scenarios

    factory = build_planner_factory(planner, params, out_root, model_dir)
    data_cfg = load_section(DataConfig, "data", params)
    data = resolve_roots(data_cfg)
    dbs = {p.stem: p for p in data.db_files}
    missing = sorted(set(table[outputs.LOG_NAME]) - set(dbs))
    if missing:
        raise FileNotFoundError(f"{len(missing)} log(s) of the split are not under {data.data_root}: {missing[:5]}")
    metrics_cfg = load_section(MetricsConfig, "metrics", params)
    on_history = MetricsEvaluator(metrics_cfg, open_loop=observation == outputs.OPEN_LOOP)
    if keep_histories:
        hcfg = load_history_config(params)
        on_history = HistoryRecorder(on_history, out_root / hcfg.out_dir, planner, hcfg)
    refs = [
        ScenarioRef(dbs[log], tok, typ)
        for tok, log, typ in zip(table[outputs.TOKEN], table[outputs.LOG_NAME], table[outputs.SCENARIO_TYPE])
    ]
    results = run_scenarios(
        refs,
        factory,
        observation,
        workers,
        progress,
        config=load_sim_config(params),
        scenario_cfg=load_scenario_config(params),
        maps_root=data.maps_root,
        maps_version=data_cfg.maps_version,
        on_history=on_history,
        keep_history=False,
        open_loop_cfg=metrics_cfg.open_loop,
        executor=load_executor_config(params),
        ledger=ledger,
    )
    return results_table(results, list(table[outputs.LOG_NAME]), planner, observation, split)
