"""Constructed inputs of the analysis tests: feature samples, a feature cache, checkpoints,
evaluation tables, scenario metadata and the dominant-type document, all built in tmp folders.

``build_world(root)`` writes a complete miniature of the upstream outputs under ``root`` (used by
the stage tests and the notebook test).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import torch

from cafe_ad.features.containers import (
    AgentCategory,
    AgentFeatures,
    CausalFeatures,
    FeatureSample,
    MapFeatures,
    PolygonType,
    ReferenceLineFeatures,
    SampleMeta,
    StaticFeatures,
)
from cafe_ad.features.store import FeatureStore, write_shard
from cafe_ad.sim.results import ID_COLUMNS

H, F, P, L, K = 20, 80, 20, 30, 8  # history, future, points per side, line points, projections
T = H + 1 + F
TYPES = ("following_lane_with_lead", "stationary", "stationary_in_traffic", "starting_left_turn")
DOMINANT = ("following_lane_with_lead", "stationary")
TRAIN_COUNTS = {
    "following_lane_with_lead": 300,
    "stationary": 200,
    "stationary_in_traffic": 20,
    "starting_left_turn": 10,
}
METRIC_COLUMNS = (
    "no_ego_at_fault_collisions",
    "drivable_area_compliance",
    "driving_direction_compliance",
    "ego_is_making_progress",
    "ego_progress_along_expert_route",
    "time_to_collision_within_bound",
    "speed_limit_compliance",
    "ego_is_comfortable",
    "planner_expert_average_l2_error_within_bound",
    "planner_expert_final_l2_error_within_bound",
    "planner_expert_average_heading_error_within_bound",
    "planner_expert_final_heading_error_within_bound",
    "planner_miss_rate_within_bound",
)


def make_sample(
    token: str,
    scenario_type: str,
    type_id: int,
    seed: int,
    agents: int = 6,
    polygons: int = 8,
    statics: int = 2,
    split: str = "test",
) -> FeatureSample:
    """A random but well-formed sample: the ego drives +x, agents ahead, lanes along x."""
    rng = np.random.default_rng(seed)
    a = 1 + agents
    t = np.arange(T, dtype=np.float32) - H
    pos = np.zeros((a, T, 2), np.float32)
    pos[0, :, 0] = 5.0 * t * 0.1
    pos[1:, :, 0] = rng.uniform(5, 60, (agents, 1)) + 3.0 * t[None] * 0.1
    pos[1:, :, 1] = rng.uniform(-8, 8, (agents, 1))
    cat = np.r_[AgentCategory.EGO, rng.integers(1, 4, agents)].astype(np.int8)
    valid = np.ones((a, T), bool)
    target = np.zeros((a, F, 3), np.float32)
    target[..., :2] = pos[:, H + 1 :] - pos[:, H : H + 1]
    ag = AgentFeatures(
        pos,
        np.zeros((a, T), np.float32),
        np.full((a, T, 2), [3.0, 0.0], np.float32),
        np.full((a, T, 2), [2.0, 4.5], np.float32),
        cat,
        valid,
        target,
    )
    xs = np.linspace(0, 40, P, dtype=np.float32)
    pts = np.zeros((polygons, 3, P, 2), np.float32)
    offsets = (np.arange(polygons) - polygons // 2) * 3.5
    pts[..., 0] = xs - 20.0
    pts[:, 0, :, 1] = offsets[:, None]
    pts[:, 1, :, 1] = offsets[:, None] + 1.75
    pts[:, 2, :, 1] = offsets[:, None] - 1.75
    vec = np.zeros_like(pts)
    vec[..., 0] = xs[1] - xs[0]
    ptype = np.full(polygons, PolygonType.LANE, np.int8)
    ptype[-1] = PolygonType.CROSSWALK
    mp = MapFeatures(
        pts,
        vec,
        np.zeros((polygons, 3, P), np.float32),
        np.stack([np.zeros(polygons), offsets, np.zeros(polygons)], 1).astype(np.float32),
        ptype,
        np.arange(polygons) % 2 == 0,
        np.full(polygons, 3, np.int8),
        np.ones(polygons, bool),
        np.full(polygons, 15.0, np.float32),
        np.ones((polygons, P), bool),
        np.arange(polygons, dtype=np.int64),
    )
    st = StaticFeatures(
        rng.uniform(-20, 20, (statics, 2)).astype(np.float32),
        np.zeros(statics, np.float32),
        np.full((statics, 2), 0.5, np.float32),
        np.zeros(statics, np.int8),
        np.ones(statics, bool),
    )
    line = np.zeros((2, L, 2), np.float32)
    line[..., 0] = np.arange(L)
    rl = ReferenceLineFeatures(
        line,
        np.tile(np.array([1.0, 0.0], np.float32), (2, L, 1)),
        np.zeros((2, L), np.float32),
        np.ones((2, L), bool),
        np.zeros((2, K, 2), np.float32),
    )
    lead = np.zeros(a, bool)
    lead[1] = True
    inter = np.zeros(a, np.int16)
    inter[2] = 3
    causal = CausalFeatures(
        lead,
        np.where(lead, 10.0, 0.0).astype(np.float32),
        np.zeros(polygons, bool),
        inter,
        np.zeros((0, 3), np.float32),
        np.zeros(0, bool),
    )
    state = np.zeros(7, np.float32)
    state[3] = 5.0
    meta = SampleMeta(
        token, "log_a", scenario_type, type_id, scenario_type in DOMINANT, split, 1_000_000 + seed, 0.0, 0.0, 0.0
    )
    s = FeatureSample(meta, state, ag, mp, st, rl, causal, None)
    s.validate()
    return s


def token(i: int) -> str:
    return f"{i:016x}"


def write_cache(cache_dir: Path, per_type: int = 3) -> list[FeatureSample]:
    """A one-shard cache: ``per_type`` test samples of each of TYPES (type ids by sorted name)."""
    ids = {t: i for i, t in enumerate(sorted(TYPES))}
    samples = [
        make_sample(token(100 * ids[ty] + k), ty, ids[ty], seed=100 * ids[ty] + k, agents=10 + 4 * k)
        for ty in TYPES
        for k in range(per_type)
    ]
    store = FeatureStore(cache_dir)
    store.shards_dir.mkdir(parents=True, exist_ok=True)
    write_shard(store.shards_dir / "log_a-0000.parquet", samples, [], row_group_size=4)
    store.write_index()
    return samples


def write_checkpoint(train_dir: Path, variant: str, epochs: tuple[int, ...] = ()) -> None:
    """Exported untrained CafeModels: ``model.pt`` and ``epoch=N.ckpt`` per epoch (distinct seeds)."""
    from cafe_ad.config import load_section
    from cafe_ad.features.config import FeatureConfig
    from cafe_ad.model.config import load_model_config
    from cafe_ad.model.export import export_model
    from cafe_ad.model.planner_model import CafeModel
    from cafe_ad.model.variants import get_variant
    from cafe_ad.training.config import load_train_config

    params = Path(__file__).resolve().parents[2] / "params.yaml"
    cfg = load_model_config(params)
    folder = train_dir / variant
    folder.mkdir(parents=True, exist_ok=True)
    for name, seed in [("model.pt", 0), *((f"epoch={e}.ckpt", e + 1) for e in epochs)]:
        torch.manual_seed(seed)
        export_model(
            folder / name,
            CafeModel(cfg, len(TYPES), get_variant(variant)),
            cfg,
            load_section(FeatureConfig, "cache", params),
            load_train_config(params),
            variant,
            list(TYPES),
        )


def eval_table(
    planner: str,
    scores: dict[str, float],
    progress: dict[str, float] | None = None,
    making: dict[str, float] | None = None,
    observation: str = "nonreactive",
    split: str = "hard",
    failed: tuple[str, ...] = (),
) -> pd.DataFrame:
    """An evaluation table: one scenario per token key of ``scores`` (token -> score); metrics
    all 1 except progress / making progress where given; ``failed`` tokens have status 'failed'."""
    rows = []
    for tok, score in scores.items():
        ty = sorted(TYPES)[int(tok, 16) // 100 % len(TYPES)]  # write_cache's token scheme
        row = {c: None for c in ID_COLUMNS}
        row.update(
            token=tok,
            log_name="log_a",
            scenario_type=ty,
            split=split,
            planner=planner,
            observation=observation,
            status="failed" if tok in failed else "ok",
            wall_s=0.1,
            score=score,
        )
        row.update({m: 1.0 for m in METRIC_COLUMNS})
        if progress is not None:
            row["ego_progress_along_expert_route"] = progress[tok]
        if making is not None:
            row["ego_is_making_progress"] = making[tok]
        if tok in failed:
            row.update({m: np.nan for m in METRIC_COLUMNS}, score=np.nan)
        rows.append(row)
    return pd.DataFrame(rows)


def write_world(root: Path, variants: tuple[str, ...] = ("pluto", "cafe", "csfi", "apt")) -> list[FeatureSample]:
    """Every upstream output the analyze and report stages read, under ``root``."""
    samples = write_cache(root / "data/cache")
    for v in variants:
        write_checkpoint(root / "data/train", v, epochs=(0, 1) if v in ("csfi", "cafe") else ())
    ids = {t: i for i, t in enumerate(sorted(TYPES))}
    toks = [s.meta.token for s in samples]
    (root / "data/split").mkdir(parents=True, exist_ok=True)
    (root / "data/split/dominant_types.json").write_text(
        json.dumps(
            {
                "train_counts": TRAIN_COUNTS,
                "dominant_types": sorted(DOMINANT),
                "mean_count_per_type": 132.5,
                "dominant_type_ids": sorted(ids[t] for t in DOMINANT),
                "rule": "test",
            }
        )
    )
    (root / "data/scenarios").mkdir(parents=True, exist_ok=True)
    pd.DataFrame(
        {
            "token": toks,
            "scenario_type": [s.meta.scenario_type for s in samples],
            "expert_moves": [i % 3 != 2 for i in range(len(toks))],
        }
    ).to_parquet(root / "data/scenarios/scenarios.parquet")
    (root / "data/eval").mkdir(parents=True, exist_ok=True)
    for k, planner in enumerate(("pluto", "cafe", "apt", "csfi", "log_replay", "idm")):
        for obs in ("nonreactive", "reactive"):
            score = {t: 0.5 + 0.05 * k + 0.01 * (i % 4) for i, t in enumerate(toks)}
            prog = {t: min(1.0, 0.3 + 0.1 * k + 0.02 * i) for i, t in enumerate(toks)}
            making = {t: float(p >= 0.2) for t, p in prog.items()}
            for split in ("hard", "stationary"):  # Test14-hard and the mine stage's stationary set
                eval_table(planner, score, prog, making, obs, split).to_parquet(
                    root / f"data/eval/{planner}_{obs}_{split}.parquet"
                )
    return samples
