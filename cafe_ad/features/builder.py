"""Build the feature samples of one log from its bulk arrays.

``LogFeatureBuilder`` reads a log once (ego at every frame, every box, every light, the scenes'
routes) and then builds any of its samples from those arrays. ``build_log_samples`` wraps it for
the cache stage: a sample that fails is returned as a ``SampleFailure`` (token + reason) and the
others go on.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Sequence

import numpy as np
import pandas as pd

from cafe_ad.features.agents import LogFrames, build_agents, ego_current_state
from cafe_ad.features.causal import build_causal
from cafe_ad.features.config import FeatureConfig
from cafe_ad.features.containers import FeatureSample, SampleMeta, StateIndex
from cafe_ad.features.cost_map import build_cost_map
from cafe_ad.features.map_features import (
    MapPolylines,
    build_map_features,
    build_static_objects,
)
from cafe_ad.features.reference_lines import ReferencePaths, build_reference_lines
from cafe_ad.features.store import SampleFailure
from cafe_ad.nuplan.log_reader import LogDB
from cafe_ad.nuplan.map_api import MapAPI
from cafe_ad.outputs import SCENARIO_TYPE

# The split table's columns that label a sample (cafe_ad.outputs.SPLIT_TABLE_COLUMNS).
LABEL_FIELDS = ("token", "log_name", SCENARIO_TYPE, "type_id", "dominant", "split")


@dataclass(frozen=True)
class MapContext:
    """A location's map API and its once-resampled polylines."""

    api: MapAPI
    polylines: MapPolylines


MapProvider = Callable[[str], MapContext]  # location (log.map_version) -> its map


class LogFeatureBuilder:
    """Builds samples of one open log against its map.

    Args:
        db: the open log. ctx: its map. cfg: the ``cache`` params.
    """

    def __init__(self, db: LogDB, ctx: MapContext, cfg: FeatureConfig):
        self.cfg, self.ctx = cfg, ctx
        ego = db.ego_poses_all()
        tokens = list(ego.token)
        self.frames = LogFrames.build(ego, db.tracked_objects_for(tokens), cfg.sample_rate_hz)
        self.frame_of = pd.Index(ego.token)
        lights = db.traffic_lights_for(tokens)
        self._tl = lights
        self._tl_offsets = np.searchsorted(lights.frame, np.arange(len(ego) + 1)).astype(np.int64)
        route_of_scene = {s.token: np.array([int(r) for r in s.roadblock_ids], dtype=np.int64) for s in db.scenes()}
        empty = np.zeros(0, np.int64)
        scene = ego.scene_token if ego.scene_token is not None else np.full(len(ego), None, object)
        self._route = [route_of_scene.get(s, empty) for s in scene]  # per frame (shared arrays)

    def build(self, meta_row: dict) -> FeatureSample:
        """One sample; raises KeyError for a token the log does not hold."""
        token = str(meta_row["token"])
        cur = int(self.frame_of.get_indexer([token])[0])
        if cur < 0:
            raise KeyError(f"token {token} is not a MergedPointCloud frame of the log")
        lo, hi = self._tl_offsets[cur], self._tl_offsets[cur + 1]
        label = {k: meta_row[k] for k in LABEL_FIELDS}
        sample, _ = assemble_sample(
            self.frames,
            cur,
            self.ctx,
            self._route[cur],
            self._tl.lane_connector_id[lo:hi],
            self._tl.status[lo:hi],
            self.cfg,
            label,
        )
        return sample


def assemble_sample(
    log: LogFrames,
    cur: int,
    ctx: MapContext,
    route: np.ndarray,
    light_ids: np.ndarray,
    light_status: np.ndarray,
    cfg: FeatureConfig,
    label: dict,
) -> tuple[FeatureSample, ReferencePaths]:
    """The one feature-assembly sequence, for the cache (a log's frames) and the closed-loop
    planner (the simulation's history as frames, ``cafe_ad.sim.planners.learned``).

    Args:
        log: the frames; ``cur`` the current one. ctx: the map. route: (R,) int64 roadblock ids.
        light_ids / light_status: the lane connectors' traffic lights now.
        label: the sample's ``LABEL_FIELDS`` (token, log_name, scenario_type, type_id, dominant, split).
    Returns:
        the validated sample and its reference paths (lane ids of each kept line). Frames past
        the end of ``log`` are invalid: a simulated sample has no future, so its targets and
        projections are zero.
    """
    H, F = cfg.history_steps, cfg.future_steps
    frames, ok = log.window(cur, H, F)
    ego = log.ego
    origin, yaw = np.array([ego.x[cur], ego.y[cur]]), float(ego.heading[cur])

    agents, _ = build_agents(log, frames, ok, H, cfg.radius_m, cfg.max_agents)
    state = ego_current_state(ego, frames, ok, H, cfg.dt_s, cfg.min_speed_for_yaw_rate_mps)
    map_feats = build_map_features(ctx.polylines, origin, yaw, route, light_ids, light_status, cfg.radius_m)
    now_rows = np.arange(log.row_offsets[cur], log.row_offsets[cur + 1])
    static = build_static_objects(log.boxes, now_rows, origin, yaw, cfg.radius_m, ctx.api)

    per_s = int(round(cfg.reference_line.projection_interval_s * cfg.sample_rate_hz))
    fut_idx = H + per_s * np.arange(1, cfg.num_projections + 1)
    future_xy = agents.position[0, fut_idx].astype(np.float64)
    ref = build_reference_lines(
        ctx.api, ctx.polylines, origin, yaw, route, future_xy, agents.valid_mask[0, fut_idx], cfg.reference_line
    )
    causal = build_causal(agents, map_feats, ref, float(state[StateIndex.V_LONG]), H, cfg.causal)
    cost = build_cost_map(ctx.api, origin, yaw, agents, static, H, cfg.cost_map) if cfg.cost_map.enabled else None
    meta = SampleMeta(
        token=str(label["token"]),
        log_name=str(label["log_name"]),
        scenario_type=str(label[SCENARIO_TYPE]),
        type_id=int(label["type_id"]),
        dominant=bool(label["dominant"]),
        split=str(label["split"]),
        timestamp_us=int(ego.timestamp_us[cur]),
        origin_x=float(origin[0]),
        origin_y=float(origin[1]),
        origin_yaw=yaw,
    )
    sample = FeatureSample(
        meta=meta,
        current_state=state.astype(np.float32),
        agents=agents,
        map=map_feats,
        static_objects=static,
        reference_lines=ref.features,
        causal=causal,
        cost_map=cost,
    )
    sample.validate()
    return sample, ref


def _reason(err: BaseException) -> str:
    return f"{type(err).__name__}: {err}"


def build_log_samples(
    db_path: Path,
    requests: pd.DataFrame,
    maps: MapProvider,
    cfg: FeatureConfig,
    on_sample: Callable[[], None] | None = None,
) -> tuple[list[FeatureSample], list[SampleFailure]]:
    """Build every requested sample of one log (rows of the split table, in order).

    A log that cannot be opened or read fails all its samples with the same reason; a sample
    that raises fails alone. Never raises for bad data.
    """
    rows = requests.loc[:, list(LABEL_FIELDS)].to_dict("records")
    samples: list[FeatureSample] = []
    failures: list[SampleFailure] = []
    try:
        with LogDB(db_path) as db:
            builder = LogFeatureBuilder(db, maps(db.map_name), cfg)
    except Exception as err:  # a bad log fails its samples; the stage goes on
        return [], [SampleFailure(str(r["token"]), _reason(err)) for r in rows]
    built: dict[str, FeatureSample] = {}
    for row in rows:
        try:
            token = str(row["token"])
            if token in built:  # the same frame under another label: reuse the arrays
                old = built[token]
                meta = dataclasses.replace(
                    old.meta,
                    **{k: row[k] for k in (SCENARIO_TYPE, "split")},
                    type_id=int(row["type_id"]),
                    dominant=bool(row["dominant"]),
                )
                samples.append(dataclasses.replace(old, meta=meta))
            else:
                built[token] = builder.build(row)
                samples.append(built[token])
        except Exception as err:  # per-sample isolation: logged with token and reason
            failures.append(SampleFailure(str(row["token"]), _reason(err)))
        if on_sample is not None:
            on_sample()
    return samples, failures


def requests_by_log(table: pd.DataFrame) -> dict[str, pd.DataFrame]:
    """Split-table rows grouped by log, each sorted by (timestamp_us if present, token)."""
    keys = [c for c in ("timestamp_us", "token") if c in table.columns]
    out = {}
    for log, group in table.groupby("log_name", sort=True):
        out[str(log)] = group.sort_values(keys, kind="stable").reset_index(drop=True)
    return out


__all__: Sequence[str] = ("LogFeatureBuilder", "MapContext", "assemble_sample", "build_log_samples", "requests_by_log")
