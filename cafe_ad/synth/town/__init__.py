"""Synthetic towns of the four nuPlan locations, as ``RoadNetwork`` lane graphs.

``build_town(location, seed)`` draws a road grid near the real city (its UTM zone), lanes on the
location's side of the road, junctions with lights, all-way stops or no control, and the areas
(crosswalks, walkways, car parks, pickup/drop-off zones, road surfaces). ``to_map`` turns the
network into nuPlan map layers.
"""

from __future__ import annotations

import zlib
from pathlib import Path

import numpy as np

from cafe_ad.config import DEFAULT_PARAMS
from cafe_ad.synth.roadnet import RoadNetwork
from cafe_ad.synth.town.config import TownConfig, load_town_config
from cafe_ad.synth.town.locations import SITES, site

__all__ = ["SITES", "TownConfig", "build_town", "load_town_config", "town_rng"]


def town_rng(location: str, seed: int) -> np.random.Generator:
    """The town's random stream: one per (location, seed), independent across locations."""
    return np.random.default_rng([int(seed), zlib.crc32(location.encode())])


def build_town(
    location: str, seed: int, config: TownConfig | None = None, params_path: Path = DEFAULT_PARAMS
) -> RoadNetwork:
    """Build the synthetic town of ``location`` (a nuPlan location name) for ``seed``.

    ``config`` defaults to ``synth.town`` of ``params_path``. Deterministic for
    (location, seed, config).
    """
    from cafe_ad.synth.town.areas import build_areas
    from cafe_ad.synth.town.draft import TownDraft
    from cafe_ad.synth.town.grid import build_layout
    from cafe_ad.synth.town.intersections import build_junction
    from cafe_ad.synth.town.lanes import build_road_lanes

    cfg = config if config is not None else load_town_config(params_path)
    where = site(location)
    rng = town_rng(location, seed)
    layout = build_layout(cfg, where.origin_xy, rng)
    draft = TownDraft(location, where.map.epsg, where.left_hand_traffic)
    build_road_lanes(draft, layout, cfg)
    for node in range(len(layout.node_xy)):
        build_junction(draft, layout, cfg, node, rng)
    build_areas(draft, layout, cfg, rng)
    return draft.freeze()
