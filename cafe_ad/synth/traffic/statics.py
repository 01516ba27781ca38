"""Static objects: parked cars and generic objects at the curb, construction zones on a lane.

They never move; the world generates a lane's curb objects the first time the lane comes near
the ego (so they persist when the ego drives past again) and records those within range.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from cafe_ad.synth.config import StaticsConfig, VehicleConfig
from cafe_ad.synth.recording import Category
from cafe_ad.synth.traffic.lanegeom import LaneTable

END_CLEARANCE_M = 12.0  # nothing is parked this close to a lane's ends (intersections, driveways)
PARKED_GAP_M = 1.5  # bumper gap between parked cars


@dataclass
class StaticBoxes:
    """Boxes (n,): x, y, heading, width, length, height, category (Category), is_parked."""

    x: np.ndarray
    y: np.ndarray
    heading: np.ndarray
    width: np.ndarray
    length: np.ndarray
    height: np.ndarray
    category: np.ndarray
    is_parked: np.ndarray

    @staticmethod
    def concat(parts: list["StaticBoxes"]) -> "StaticBoxes":
        if not parts:
            z = np.zeros(0)
            return StaticBoxes(z, z, z, z, z, z, np.zeros(0, np.int8), np.zeros(0, bool))
        return StaticBoxes(*(np.concatenate([getattr(p, f) for p in parts]) for f in StaticBoxes.__dataclass_fields__))


def _along(
    table: LaneTable,
    lane: int,
    s: np.ndarray,
    lat: float | np.ndarray,
    size: tuple[float, float, float],
    category: Category,
    parked: bool,
) -> StaticBoxes:
    x, y, h = table.pose(np.full(len(s), lane), s, lat)
    n = len(s)
    w, l, hh = (np.full(n, v) for v in size)
    return StaticBoxes(x, y, h, w, l, hh, np.full(n, category, np.int8), np.full(n, parked))


def curb_objects(
    table: LaneTable,
    lane: int,
    rng: np.random.Generator,
    vcfg: VehicleConfig,
    scfg: StaticsConfig,
    parked_per_100m: float,
) -> StaticBoxes:
    """Parked cars (in a row at the curb, random gaps) and generic objects along an outer lane."""
    usable = table.length[lane] - 2 * END_CLEARANCE_M
    parts = []
    if usable > 0 and parked_per_100m > 0:
        n = rng.poisson(parked_per_100m * usable / 100.0)
        lengths = rng.uniform(*vcfg.car_length_m, size=n)
        slots = np.sort(rng.uniform(0, usable, size=n))
        # push apart so that cars never overlap
        s = END_CLEARANCE_M + slots
        for i in range(1, n):
            s[i] = max(s[i], s[i - 1] + 0.5 * (lengths[i] + lengths[i - 1]) + PARKED_GAP_M)
        keep = s < table.length[lane] - END_CLEARANCE_M
        s, lengths = s[keep], lengths[keep]
        lat = table.curb_sign * vcfg.parked_curb_offset_m
        x, y, h = table.pose(np.full(len(s), lane), s, lat)
        w = rng.uniform(*vcfg.car_width_m, size=len(s))
        hh = rng.uniform(*vcfg.car_height_m, size=len(s))
        parts.append(
            StaticBoxes(x, y, h, w, lengths, hh, np.full(len(s), Category.VEHICLE, np.int8), np.ones(len(s), bool))
        )
    if usable > 0 and scfg.generic_per_100m > 0:
        n = rng.poisson(scfg.generic_per_100m * usable / 100.0)
        s = END_CLEARANCE_M + rng.uniform(0, usable, size=n)
        parts.append(
            _along(
                table,
                lane,
                s,
                table.curb_sign * scfg.generic_curb_offset_m,
                scfg.generic_size_m,
                Category.GENERIC_OBJECT,
                False,
            )
        )
    return StaticBoxes.concat(parts)


def construction_zone(
    table: LaneTable, lane: int, s0: float, rng: np.random.Generator, cfg: StaticsConfig
) -> StaticBoxes:
    """Cones along the curb side of a lane from ``s0``, a barrier at each end, a czone sign before."""
    length = min(rng.uniform(*cfg.zone_length_m), table.length[lane] - s0 - 1.0)
    s_cones = s0 + np.arange(0.0, max(length, 0.0), cfg.cone_spacing_m)
    lat = table.curb_sign * cfg.zone_lateral_m
    sign_s = np.array([max(s0 - 2.0 * cfg.cone_spacing_m, 0.0)])
    ends = np.array([s0, s0 + max(length, 0.0)])
    return StaticBoxes.concat(
        [
            _along(table, lane, s_cones, lat, cfg.cone_size_m, Category.TRAFFIC_CONE, False),
            _along(
                table,
                lane,
                ends,
                table.curb_sign * (cfg.zone_lateral_m + 0.5 * cfg.barrier_size_m[0]),
                cfg.barrier_size_m,
                Category.BARRIER,
                False,
            ),
            _along(table, lane, sign_s, lat, cfg.sign_size_m, Category.CZONE_SIGN, False),
        ]
    )


@dataclass
class StaticStore:
    """Every static object created so far, with its recording track index."""

    batches: list[StaticBoxes] = field(default_factory=list)
    tracks: list[np.ndarray] = field(default_factory=list)
    _cache: StaticBoxes | None = None
    _cache_tracks: np.ndarray | None = None

    def add(self, batch: StaticBoxes, first_track: int) -> int:
        """Store ``batch`` with tracks first_track.. ; returns the next free track index."""
        n = len(batch.x)
        self.batches.append(batch)
        self.tracks.append(np.arange(first_track, first_track + n, dtype=np.int64))
        self._cache = None
        return first_track + n

    def all(self) -> tuple[StaticBoxes, np.ndarray]:
        if self._cache is None:
            self._cache = StaticBoxes.concat(self.batches)
            self._cache_tracks = np.concatenate(self.tracks) if self.tracks else np.zeros(0, np.int64)
        return self._cache, self._cache_tracks
