"""Scenario taggers: nuPlan scenario types for the frames of a simulated drive.

Rule-based like nuPlan's miners: per-frame quantities from the recorded states and the map
(``context``), one vectorized predicate family per group of types (``predicates``,
``predicates_map``), then the labelling frequency (``emit``).

    tags = tag_drive(recording, network, load_tagger_config())
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from cafe_ad.config import DEFAULT_PARAMS, ParamsError, from_mapping, read_yaml
from cafe_ad.synth.recording import Recording, Tags
from cafe_ad.synth.roadnet import RoadNetwork
from cafe_ad.synth.taggers import predicates_map  # noqa: F401  (registers the map families)
from cafe_ad.synth.taggers.config import TaggerConfig
from cafe_ad.synth.taggers.context import build_agent_context, build_ego_context
from cafe_ad.synth.taggers.emit import tag_histogram, tags_from_masks
from cafe_ad.synth.taggers.mapindex import MapIndex, build_map_index
from cafe_ad.synth.taggers.predicates import FAMILIES, TypeMask

ALL_TYPES: tuple[str, ...] = tuple(t for _, types in FAMILIES for t in types)


def load_tagger_config(path: Path = DEFAULT_PARAMS) -> TaggerConfig:
    """``synth.tags`` of a params file, checked against the known type names."""
    data = read_yaml(Path(path))
    try:
        section = data["synth"]["tags"]
    except (KeyError, TypeError):
        raise ParamsError(f"{path}: missing section 'synth.tags'") from None
    cfg = from_mapping(TaggerConfig, section, source=str(path), prefix="synth.tags.")
    check_type_names(cfg, source=str(path))
    return cfg


def check_type_names(cfg: TaggerConfig, source: str = "<params>") -> None:
    """Every type named in the emission settings must be one the taggers produce."""
    named = set(cfg.emit.interval_s) | set(cfg.emit.rising_edge_types)
    unknown = sorted(named - set(ALL_TYPES))
    if unknown:
        raise ParamsError(f"{source}: 'synth.tags.emit' names unknown scenario types: {', '.join(unknown)}")


def type_masks(rec: Recording, net: RoadNetwork | MapIndex, cfg: TaggerConfig) -> dict[str, TypeMask]:
    """(T,) condition mask and interacting track of every type, before the labelling frequency."""
    idx = net if isinstance(net, MapIndex) else build_map_index(net, cfg.lead.lane_path_depth)
    ego = build_ego_context(rec, idx, cfg)
    T, step = rec.num_frames, cfg.emit.chunk_frames
    blocks: dict[str, list[TypeMask]] = {t: [] for t in ALL_TYPES}
    for a in range(0, T, step):  # blocks of frames bound the (t, N) memory
        b = min(T, a + step)
        ag = build_agent_context(rec, ego, idx, cfg, a, b)
        ego_ab = ego.slice(a, b)
        for fn, types in FAMILIES:
            out = fn(ego_ab, ag, cfg, idx)
            if set(out) != set(types):
                raise RuntimeError(f"predicate family {fn.__name__} returned {sorted(out)}, declared {types}")
            for name in types:
                blocks[name].append(out[name])
    return {
        name: TypeMask(
            np.concatenate([p.mask for p in parts]) if parts else np.zeros(0, bool),
            np.concatenate([p.agent for p in parts]) if parts else np.zeros(0, np.int64),
        )
        for name, parts in blocks.items()
    }


def tag_drive(rec: Recording, net: RoadNetwork | MapIndex, cfg: TaggerConfig) -> Tags:
    """Scenario tags of one drive: several per frame allowed, sparse in time (``emit``).

    ``net`` may be a prebuilt ``MapIndex`` to share the map tables across drives of one town.
    """
    check_type_names(cfg)
    return tags_from_masks(type_masks(rec, net, cfg), cfg.emit)


__all__ = [
    "ALL_TYPES",
    "TaggerConfig",
    "TypeMask",
    "MapIndex",
    "build_map_index",
    "check_type_names",
    "load_tagger_config",
    "tag_drive",
    "tag_histogram",
    "type_masks",
]
