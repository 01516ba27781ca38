"""The episode mix: which situation the ego drives into next, and for how long.

A log is a sequence of episodes drawn by weight (params ``synth.episodes``). Each kind scales the
background (traffic density and speed, parked cars, pedestrians) and may script what the ego
meets (``cafe_ad.synth.world`` implements the set-up of each kind):
  cruise                 light traffic, straight through (high speeds on arterials)
  urban                  ordinary traffic, turns, pedestrians on the walkways
  congestion             dense, slow traffic in every lane (stationary_in_traffic, near_multiple_vehicles)
  red_light_queue        denser traffic ahead so the ego queues at lights
  pickup_dropoff         the ego pulls over at the curb (a PUDO zone where there is one) and waits
  crossing_pedestrians   pedestrians cross at the next crosswalk on the route; the ego yields
  long_vehicle           a crawling bus/truck appears ahead in the ego's lane, on the ego's route; the
                         ego follows it (no discretionary lane change)
  construction           cones, barriers and a czone sign at the curb side of the ego's lane ahead
  lane_change            the ego changes to a neighbour lane (rare)
  waiting                the ego stands at the curb for a while (stationary)
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, fields

import numpy as np

from cafe_ad.synth.config import EpisodeKindConfig, EpisodeMixConfig


class EpisodeKind(enum.IntEnum):
    CRUISE = 0
    URBAN = 1
    CONGESTION = 2
    RED_LIGHT_QUEUE = 3
    PICKUP_DROPOFF = 4
    CROSSING_PEDESTRIANS = 5
    LONG_VEHICLE = 6
    CONSTRUCTION = 7
    LANE_CHANGE = 8
    WAITING = 9


EPISODE_NAMES: tuple[str, ...] = tuple(k.name.lower() for k in EpisodeKind)


@dataclass(frozen=True)
class Episode:
    kind: EpisodeKind
    start_s: float
    end_s: float
    cfg: EpisodeKindConfig


def kind_configs(mix: EpisodeMixConfig) -> list[EpisodeKindConfig]:
    """Configs indexed by EpisodeKind (the config's field names are the lower-case kind names)."""
    by_name = {f.name: getattr(mix, f.name) for f in fields(mix)}
    return [by_name[name] for name in EPISODE_NAMES]


def schedule(mix: EpisodeMixConfig, duration_s: float, rng: np.random.Generator) -> list[Episode]:
    """Episodes covering [0, duration_s), kinds drawn by weight, durations uniform in their range;
    then ``required_kinds`` puts each kind's ``min_per_log`` into the sequence."""
    cfgs = kind_configs(mix)
    w = np.array([c.weight for c in cfgs], dtype=np.float64)
    kinds, t = [], 0.0
    while t < duration_s:
        kinds.append(EpisodeKind(int(rng.choice(len(cfgs), p=w / w.sum()))))
        t += float(rng.uniform(*cfgs[kinds[-1]].duration_s))
    kinds = required_kinds(kinds, np.array([c.min_per_log for c in cfgs], np.int64), rng)
    out, t = [], 0.0
    while t < duration_s:  # the replaced kinds may be shorter: draw on by weight to the end
        k = kinds[len(out)] if len(out) < len(kinds) else EpisodeKind(int(rng.choice(len(cfgs), p=w / w.sum())))
        d = float(rng.uniform(*cfgs[k].duration_s))
        out.append(Episode(k, t, min(t + d, duration_s), cfgs[k]))
        t += d
    return out


def required_kinds(kinds: list[EpisodeKind], min_count: np.ndarray, rng: np.random.Generator) -> list[EpisodeKind]:
    """``kinds`` with each kind k present at least ``min_count[k]`` times: a missing one replaces a
    random episode other than the first and the last (the devkit drops a log's first and last
    scenes) of a kind that has more than its minimum. Kinds that do not fit (too short a log) stay
    missing."""
    out = list(kinds)
    for k in np.flatnonzero(min_count):
        while sum(int(x) == k for x in out) < min_count[k]:
            have = np.bincount(np.asarray(out, np.int64), minlength=len(min_count))
            spare = [i for i in range(1, len(out) - 1) if have[out[i]] > min_count[out[i]]]
            if not spare:
                break
            out[spare[int(rng.integers(len(spare)))]] = EpisodeKind(int(k))
    return out
