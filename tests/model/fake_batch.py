"""Random, padded ``FeatureBatch`` objects with PLUTO's layout (the collate's padding)."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import torch

from cafe_ad.features.containers import (
    AgentBatch,
    BatchMeta,
    CausalBatch,
    FeatureBatch,
    MapBatch,
    ReferenceLineBatch,
    StaticBatch,
)

HISTORY, FUTURE, POINTS, LINE_POINTS, PROJECTIONS = 21, 80, 20, 30, 8


def _present(b: int, n: int, g: torch.Generator, at_least: int = 0) -> torch.Tensor:
    """(B, n) rows present as a prefix of random length (the collate pads at the end)."""
    counts = torch.randint(min(at_least, n), n + 1, (b,), generator=g)
    counts[0] = n  # one sample fills the padded size
    return torch.arange(n)[None] < counts[:, None]


def make_batch(
    b: int = 4, a: int = 9, m: int = 12, s: int = 3, r: int = 3, seed: int = 0, cost_map: int | None = None
) -> FeatureBatch:
    """A batch of B samples padded to A agents (incl. ego), M polygons, S statics, R lines."""
    g = torch.Generator().manual_seed(seed)
    t = HISTORY + FUTURE

    def rnd(*shape: int, scale: float = 1.0) -> torch.Tensor:
        return torch.randn(*shape, generator=g) * scale

    ag_present = _present(b, a, g, at_least=1)
    ag_valid = ag_present[..., None] & (torch.rand(b, a, t, generator=g) > 0.1)
    ag_valid[:, 0] = True
    category = torch.randint(1, 4, (b, a), generator=g)
    category[:, 0] = 0
    agents = AgentBatch(
        position=rnd(b, a, t, 2, scale=20.0) * ag_valid[..., None],
        heading=rnd(b, a, t) * ag_valid,
        velocity=rnd(b, a, t, 2, scale=5.0) * ag_valid[..., None],
        shape=(torch.rand(b, a, t, 2, generator=g) * 4 + 1) * ag_valid[..., None],
        category=category * ag_present,
        valid_mask=ag_valid,
        target=rnd(b, a, FUTURE, 3, scale=10.0) * ag_valid[:, :, HISTORY:, None],
        present=ag_present,
    )
    mp_present = _present(b, m, g, at_least=1)
    mp_valid = mp_present[..., None] & (torch.rand(b, m, POINTS, generator=g) > 0.2)
    mp_valid[:, :, 0] &= mp_present
    mp_valid[:, :, 0] |= mp_present
    map_batch = MapBatch(
        point_position=rnd(b, m, 3, POINTS, 2, scale=30.0),
        point_vector=rnd(b, m, 3, POINTS, 2),
        point_orientation=rnd(b, m, 3, POINTS),
        polygon_center=rnd(b, m, 3, scale=30.0),
        polygon_type=torch.randint(0, 3, (b, m), generator=g),
        polygon_on_route=torch.rand(b, m, generator=g) > 0.5,
        polygon_tl_status=torch.randint(0, 4, (b, m), generator=g),
        polygon_has_speed_limit=torch.rand(b, m, generator=g) > 0.5,
        polygon_speed_limit=torch.rand(b, m, generator=g) * 20,
        valid_mask=mp_valid,
        polygon_id=torch.arange(m).expand(b, m).clone(),
        present=mp_present,
    )
    st_present = _present(b, s, g)
    static = StaticBatch(
        position=rnd(b, s, 2, scale=20.0),
        heading=rnd(b, s),
        shape=torch.rand(b, s, 2, generator=g) + 0.5,
        category=torch.randint(0, 4, (b, s), generator=g),
        valid_mask=st_present.clone(),
        present=st_present,
    )
    rl_present = _present(b, r, g, at_least=1)
    rl_valid = rl_present[..., None] & (torch.arange(LINE_POINTS) < LINE_POINTS - 3)
    proj = torch.stack([torch.rand(b, r, PROJECTIONS, generator=g) * 120, rnd(b, r, PROJECTIONS, scale=2.0)], dim=-1)
    lines = ReferenceLineBatch(
        position=rnd(b, r, LINE_POINTS, 2, scale=10.0),
        vector=rnd(b, r, LINE_POINTS, 2),
        orientation=rnd(b, r, LINE_POINTS),
        valid_mask=rl_valid,
        future_projection=proj,
        present=rl_present,
    )
    causal = CausalBatch(
        leading_agent_mask=torch.zeros(b, a, dtype=torch.bool),
        leading_distance=torch.zeros(b, a),
        ego_care_red_light_mask=torch.zeros(b, m, dtype=torch.bool),
        interaction_label=torch.zeros(b, a, dtype=torch.long),
        free_path_points=torch.zeros(b, 1, 3),
        free_path_valid_mask=torch.zeros(b, 1, dtype=torch.bool),
    )
    type_id = torch.randint(0, 5, (b,), generator=g)
    meta = BatchMeta(
        token=[f"{i:016x}" for i in range(b)],
        log_name=["log"] * b,
        scenario_type=[str(int(x)) for x in type_id],
        split=["train"] * b,
        type_id=type_id,
        dominant=type_id < 2,
        origin=torch.zeros(b, 3, dtype=torch.float64),
    )
    state = torch.zeros(b, 7)
    state[:, 3:] = rnd(b, 4)
    cmap = None if cost_map is None else rnd(b, cost_map, cost_map, scale=3.0)
    return FeatureBatch(meta, state, agents, map_batch, static, lines, causal, cmap)


EMPTIABLE = ("agents", "map", "static_objects", "reference_lines")  # groups ``without`` can blank


def without(batch: FeatureBatch, group: str, samples: Sequence[int]) -> FeatureBatch:
    """``batch`` where ``samples`` have no row of ``group`` (as the collate pads: values 0, masks
    False); for ``agents`` the ego row 0 stays."""
    if group not in EMPTIABLE:
        raise ValueError(f"group {group!r} not in {EMPTIABLE}")
    rows = slice(1, None) if group == "agents" else slice(None)
    idx = torch.tensor(list(samples), dtype=torch.long)
    container = getattr(batch, group)
    changes = {}
    for f in dataclasses.fields(container):
        value = getattr(container, f.name).clone()
        value[idx, rows] = 0  # False for the bool masks
        changes[f.name] = value
    return dataclasses.replace(batch, **{group: dataclasses.replace(container, **changes)})
