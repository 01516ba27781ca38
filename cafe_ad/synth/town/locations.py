"""Where each synthetic town lies: a UTM origin near the real nuPlan city, and the traffic side."""

from __future__ import annotations

from dataclasses import dataclass

from cafe_ad.nuplan.map_layers import LOCATIONS, MapLocation


@dataclass(frozen=True)
class TownSite:
    """A town's placement.

    Attributes:
        map: the nuPlan location (name, map version, EPSG code of its UTM zone).
        origin_xy: (x, y) UTM metres of the grid's first junction, in ``map.epsg``.
        left_hand_traffic: True where vehicles drive on the left (Singapore).
    """

    map: MapLocation
    origin_xy: tuple[float, float]
    left_hand_traffic: bool


# Origins: pyproj EPSG:4326 -> the zone's EPSG, rounded to the metre, of these points:
#   las vegas strip 36.1147 N, 115.1728 W -> EPSG:32611 (664 451, 3 998 216)
#   boston seaport  42.3467 N,  71.0420 W -> EPSG:32619 (331 804, 4 690 291)
#   pittsburgh hazelwood 40.4087 N, 79.9449 W -> EPSG:32617 (589 525, 4 473 655)
#   singapore one-north   1.2995 N, 103.7872 E -> EPSG:32648 (365 070, 143 666)
SITES: dict[str, TownSite] = {
    "us-nv-las-vegas-strip": TownSite(LOCATIONS["us-nv-las-vegas-strip"], (664451.0, 3998216.0), False),
    "us-ma-boston": TownSite(LOCATIONS["us-ma-boston"], (331804.0, 4690291.0), False),
    "us-pa-pittsburgh-hazelwood": TownSite(LOCATIONS["us-pa-pittsburgh-hazelwood"], (589525.0, 4473655.0), False),
    "sg-one-north": TownSite(LOCATIONS["sg-one-north"], (365070.0, 143666.0), True),
}


def site(location: str) -> TownSite:
    """The site of a nuPlan location name; ValueError naming the known ones otherwise."""
    try:
        return SITES[location]
    except KeyError:
        raise ValueError(f"unknown location {location!r} (known: {', '.join(sorted(SITES))})") from None
