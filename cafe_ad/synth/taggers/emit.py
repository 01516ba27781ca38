"""Labelling frequency: (T,) type masks -> sparse tag rows, and the type histogram.

nuPlan's miners tag "the point in time when a scenario miner was triggered", a few to a dozen
times per type and log, not every frame. Here a type is tagged at the first frame of each run of
its condition and then once per interval while it lasts, never twice within one interval;
rising-edge types (``starting_*``, ``changing_lane*``, ``stopping_*``) only at the start of a run.
"""

from __future__ import annotations

from collections import Counter

import numpy as np

from cafe_ad.synth.recording import FRAME_RATE_HZ, Tags
from cafe_ad.synth.taggers.config import EmitConfig
from cafe_ad.synth.taggers.predicates import TypeMask


def runs(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Half-open [start, stop) frame ranges of the runs of True in a (T,) bool mask."""
    edges = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)


def emission_frames(mask: np.ndarray, interval: int, rising_edge: bool) -> np.ndarray:
    """Frames to tag: run starts, then every ``interval`` frames within a run (unless
    ``rising_edge``), keeping every two tags at least ``interval`` frames apart.

    The loop runs over runs of the condition (few), never over frames.
    """
    out: list[np.ndarray] = []
    last = -interval
    for s, e in zip(*runs(mask)):
        first = max(int(s), last + interval)
        if first >= e or (rising_edge and first != s):
            continue
        frames = np.array([first]) if rising_edge else np.arange(first, e, interval)
        out.append(frames)
        last = int(frames[-1])
    return np.concatenate(out).astype(np.int64) if out else np.zeros(0, np.int64)


def interval_frames(cfg: EmitConfig, type_name: str) -> int:
    """Minimum number of frames between two tags of ``type_name`` (at least 1)."""
    seconds = cfg.interval_s.get(type_name, cfg.default_interval_s)
    return max(1, int(round(seconds * FRAME_RATE_HZ)))


def tags_from_masks(masks: dict[str, TypeMask], cfg: EmitConfig) -> Tags:
    """Tag rows of every type, sorted by (frame, type); agent = the mask's agent at that frame."""
    parts = []
    for name, tm in masks.items():  # a loop over types, each vectorized over frames
        frames = emission_frames(tm.mask, interval_frames(cfg, name), name in cfg.rising_edge_types)
        if len(frames):
            parts.append(Tags(frames, (name,) * len(frames), tm.agent[frames].astype(np.int64)))
    return Tags.concat(parts)


def tag_histogram(tags: Tags) -> dict[str, int]:
    """Number of tag rows per type, most frequent first (ties by name)."""
    counts = Counter(tags.type)
    return dict(sorted(counts.items(), key=lambda kv: (-kv[1], kv[0])))
