"""The nuPlan map root on disk: ``<version_name>.json`` plus ``<location>/<version>/map.gpkg``.

Layout (devkit ``GPKGMapsDB``)::

    map_root/nuplan-maps-v1.0.json     {"<location>": {"version": "9.15.1915", "layers": {}}}
    map_root/<location>/<version>/map.gpkg

The json's ``layers`` lists raster layers only; none are written (the vector API does not need
them). The devkit opens the ``lane_connectors`` layer and ``meta`` of all four locations when it
opens a map root, so ``open_map_root`` insists on all four. The devkit also writes caches under
``map_root`` (``.maplocks/``), so a root meant for the real devkit must be writable.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Iterable

from cafe_ad.io import write_json
from cafe_ad.nuplan.errors import NuPlanFormatError
from cafe_ad.nuplan.gpkg import list_layers, read_gpkg_layer, read_projected_epsg, write_gpkg
from cafe_ad.nuplan.map_layers import (
    DEFAULT_MAPS_VERSION,
    LAYER_SCHEMAS,
    LOCATIONS,
    META_GEOGRAPHIC_CRS_KEY,
    META_TABLE,
    REQUIRED_LAYERS,
    MapData,
)

if TYPE_CHECKING:
    from cafe_ad.nuplan.map_api import MapAPI

MAP_FILE_NAME = "map.gpkg"
GEOGRAPHIC_CRS = "EPSG:4326"  # third-party readers see meta.geographicCoordSystem = epsg:4326


def json_path(map_root: Path, version_name: str = DEFAULT_MAPS_VERSION) -> Path:
    """``map_root/<version_name>.json``."""
    return Path(map_root) / f"{version_name}.json"


def map_gpkg_path(map_root: Path, location: str, version: str) -> Path:
    """``map_root/<location>/<version>/map.gpkg``."""
    return Path(map_root) / location / version / MAP_FILE_NAME


def write_map_root(map_root: Path, maps: Iterable[MapData], version_name: str = DEFAULT_MAPS_VERSION) -> Path:
    """Write every map's GeoPackage, then the json naming them; returns the json path.

    The json is written last, so a root whose json exists has all its map files.
    """
    entries: dict[str, dict] = {}
    for data in maps:
        data.validate()
        if data.location in entries:
            raise ValueError(f"location {data.location} given twice")
        write_gpkg(
            map_gpkg_path(map_root, data.location, data.version),
            data.layers.values(),
            epsg=data.epsg,
            meta={META_GEOGRAPHIC_CRS_KEY: GEOGRAPHIC_CRS},
        )
        entries[data.location] = {"version": data.version, "layers": {}}
    path = json_path(map_root, version_name)
    write_json(path, entries)
    return path


def _read_json(path: Path) -> dict:
    if not path.is_file():
        raise NuPlanFormatError(path, "map root json not found")
    try:
        doc = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise NuPlanFormatError(path, f"map root json is unreadable ({e})") from None
    if not isinstance(doc, dict):
        raise NuPlanFormatError(path, "map root json is not an object of locations")
    return doc


def _location_gpkg(map_root: Path, jpath: Path, doc: dict, location: str) -> Path:
    """Validate one location of a map root's json ``doc``; its ``map.gpkg`` path."""
    if location not in doc:
        raise NuPlanFormatError(jpath, f"location {location} is missing")
    entry = doc[location]
    version = entry.get("version") if isinstance(entry, dict) else None
    if not isinstance(version, str) or not version:
        raise NuPlanFormatError(jpath, f"location {location} has no 'version' string")
    gpkg = map_gpkg_path(map_root, location, version)
    if not gpkg.is_file():
        raise NuPlanFormatError(gpkg, f"location {location}: map.gpkg not found")
    present = set(list_layers(gpkg))
    if META_TABLE not in present:
        raise NuPlanFormatError(gpkg, f"location {location}: missing the '{META_TABLE}' table")
    for layer in REQUIRED_LAYERS:
        if layer.value not in present:
            raise NuPlanFormatError(gpkg, f"location {location}: missing layer '{layer.value}'")
    read_projected_epsg(gpkg)  # meta must name a usable projected CRS
    return gpkg


def open_location(map_root: Path, location: str, version_name: str = DEFAULT_MAPS_VERSION) -> Path:
    """Validate one location of a map root and return its ``map.gpkg`` path.

    Only that location is checked, so a root with another location missing or broken still
    serves this one (users often have some of the four maps). Raises NuPlanFormatError (naming
    the file, location and layer) where the json is missing or malformed, the location is not in
    it, its ``map.gpkg`` is missing or is not a GeoPackage, or lacks ``meta`` or a needed layer.
    """
    jpath = json_path(map_root, version_name)
    return _location_gpkg(map_root, jpath, _read_json(jpath), location)


def open_map_root(map_root: Path, version_name: str = DEFAULT_MAPS_VERSION) -> dict[str, Path]:
    """Validate a whole map root and return location -> ``map.gpkg`` path for every location in it.

    Raises NuPlanFormatError (naming the file, location and layer) where the json is missing or
    malformed, one of the four devkit locations is missing from it, or any location fails
    ``open_location``'s checks. The stages load maps per location (``load_map``), not with this.
    """
    jpath = json_path(map_root, version_name)
    doc = _read_json(jpath)
    for location in LOCATIONS:
        if location not in doc:
            raise NuPlanFormatError(jpath, f"location {location} is missing (the devkit loads all four)")
    return {location: _location_gpkg(map_root, jpath, doc, location) for location in sorted(doc)}


def read_map_data(gpkg: Path, location: str, version: str) -> MapData:
    """Every known layer present in ``gpkg`` (in its projected CRS) as ``MapData``."""
    present = set(list_layers(gpkg))
    epsg = read_projected_epsg(gpkg)
    layers = {name: read_gpkg_layer(gpkg, name) for name in LAYER_SCHEMAS if name in present}
    return MapData(location=location, version=version, epsg=epsg, layers=layers)


def load_map_data(map_root: Path, location: str, version_name: str = DEFAULT_MAPS_VERSION) -> MapData:
    """Validate one location of the root (``open_location``), then read its map."""
    gpkg = open_location(map_root, location, version_name)
    return read_map_data(gpkg, location, gpkg.parent.name)


def load_map(map_root: Path, location: str, version_name: str = DEFAULT_MAPS_VERSION) -> "MapAPI":
    """The map API of one location of a map root (validated first)."""
    from cafe_ad.nuplan.map_api import MapAPI

    return MapAPI(load_map_data(map_root, location, version_name))


__all__ = [
    "json_path",
    "map_gpkg_path",
    "write_map_root",
    "open_map_root",
    "open_location",
    "read_map_data",
    "load_map_data",
    "load_map",
]
