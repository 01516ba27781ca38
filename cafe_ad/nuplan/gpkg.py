"""OGC GeoPackage 1.2 vector layers on plain sqlite3 (no GDAL), in nuPlan's map layout.

What a file holds (GeoPackage 1.2.1, OGC 12-128r15):

- ``PRAGMA application_id = 0x47504B47`` ('GPKG') and ``PRAGMA user_version = 10200`` (§1.1.1.1).
- ``gpkg_spatial_ref_sys`` with the three required rows (4326, -1, 0) plus the map's CRS (§1.1.2).
- ``gpkg_contents``: one row per feature table (``data_type='features'``) and one for the
  non-spatial ``meta`` table (``data_type='attributes'``) (§1.1.3, §2.4).
- ``gpkg_geometry_columns``: each feature table's geometry column, type and srs_id (§2.1.5).
- feature tables ``(fid INTEGER PRIMARY KEY, geom <TYPE>, <attributes...>)`` whose ``geom`` is a
  GeoPackage binary: header 'GP', version 0, flags, int32 srs_id, envelope, then ISO WKB (§2.1.3).

Geometry read from a layer stored in a CRS other than the map's projected CRS (``meta`` key
``projectedCoordSystem``) is reprojected into it, as the devkit's ``.to_crs`` does.
Writes are atomic and deterministic: equal input gives equal bytes (fixed ``last_change``).
"""

from __future__ import annotations

import sqlite3
import struct
from pathlib import Path
from typing import Iterable, Mapping

import numpy as np
import pyproj
import shapely

from cafe_ad.io import atomic_path
from cafe_ad.nuplan.errors import NuPlanFormatError
from cafe_ad.nuplan.map_layers import (
    LAYER_SCHEMAS,
    META_PROJECTED_CRS_KEY,
    META_TABLE,
    ColumnType,
    GeometryType,
    MapLayer,
)

APPLICATION_ID = 0x47504B47  # 'GPKG', GeoPackage 1.2 §1.1.1.1.1
USER_VERSION = 10200  # GeoPackage 1.2.0 (Req 2)
GEOMETRY_COLUMN = "geom"  # GDAL's default name; readers take the name from gpkg_geometry_columns
FID_COLUMN = "fid"
PAGE_SIZE = 4096
# Deterministic bytes: gpkg_contents.last_change is informative, so a fixed instant is written.
FIXED_LAST_CHANGE = "2000-01-01T00:00:00.000Z"

# GeoPackage binary header (§2.1.3.1.1): magic, version, flags, srs_id, then the envelope.
GP_MAGIC = b"GP"
GP_VERSION = 0
FLAG_LITTLE_ENDIAN = 0b0000_0001
FLAG_ENVELOPE_XY = 0b0000_0010  # envelope contents indicator 1: [minx, maxx, miny, maxy]
FLAG_EMPTY = 0b0001_0000
ENVELOPE_DOUBLES = {0: 0, 1: 4, 2: 6, 3: 6, 4: 8}  # indicator -> number of float64 values
_HEADER_DTYPE = np.dtype(
    [("magic", "S2"), ("version", "u1"), ("flags", "u1"), ("srs_id", "<i4"), ("env", "<f8", (4,))]
)

# The three spatial reference systems every GeoPackage must define (§1.1.2.1.2, Req 11).
_UNDEFINED_SRS = (
    ("Undefined cartesian SRS", -1, "NONE", -1, "undefined", "undefined cartesian coordinate reference system"),
    ("Undefined geographic SRS", 0, "NONE", 0, "undefined", "undefined geographic coordinate reference system"),
)
WGS84_EPSG = 4326

_DDL = (
    """CREATE TABLE gpkg_spatial_ref_sys (
  srs_name TEXT NOT NULL,
  srs_id INTEGER NOT NULL PRIMARY KEY,
  organization TEXT NOT NULL,
  organization_coordsys_id INTEGER NOT NULL,
  definition TEXT NOT NULL,
  description TEXT)""",
    """CREATE TABLE gpkg_contents (
  table_name TEXT NOT NULL PRIMARY KEY,
  data_type TEXT NOT NULL,
  identifier TEXT UNIQUE,
  description TEXT DEFAULT '',
  last_change DATETIME NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ','now')),
  min_x DOUBLE, min_y DOUBLE, max_x DOUBLE, max_y DOUBLE,
  srs_id INTEGER,
  CONSTRAINT fk_gc_r_srs_id FOREIGN KEY (srs_id) REFERENCES gpkg_spatial_ref_sys(srs_id))""",
    """CREATE TABLE gpkg_geometry_columns (
  table_name TEXT NOT NULL,
  column_name TEXT NOT NULL,
  geometry_type_name TEXT NOT NULL,
  srs_id INTEGER NOT NULL,
  z TINYINT NOT NULL,
  m TINYINT NOT NULL,
  CONSTRAINT pk_geom_cols PRIMARY KEY (table_name, column_name),
  CONSTRAINT uk_gc_table_name UNIQUE (table_name),
  CONSTRAINT fk_gc_tn FOREIGN KEY (table_name) REFERENCES gpkg_contents(table_name),
  CONSTRAINT fk_gc_srs FOREIGN KEY (srs_id) REFERENCES gpkg_spatial_ref_sys (srs_id))""",
)

_SQL_INT_TYPES = ("INT", "BOOLEAN")  # substrings of declared integer types (SQLite affinity rule)
_SQL_REAL_TYPES = ("REAL", "FLOA", "DOUB")


# --------------------------------------------------------------------------------------------
# Geometry encoding
# --------------------------------------------------------------------------------------------


def encode_geometries(geometry: np.ndarray, srs_id: int) -> list[bytes | None]:
    """GeoPackage binary blobs for an array of shapely geometries (None -> SQL NULL)."""
    geometry = np.asarray(geometry, dtype=object)
    out: list[bytes | None] = [None] * len(geometry)
    present = ~shapely.is_missing(geometry)
    empty = present & shapely.is_empty(geometry)
    full = present & ~empty
    wkb = shapely.to_wkb(geometry, byte_order=1, flavor="iso", output_dimension=2)
    if full.any():
        head = np.zeros(int(full.sum()), _HEADER_DTYPE)
        head["magic"] = GP_MAGIC
        head["version"] = GP_VERSION
        head["flags"] = FLAG_LITTLE_ENDIAN | FLAG_ENVELOPE_XY
        head["srs_id"] = srs_id
        b = shapely.bounds(geometry[full])  # minx, miny, maxx, maxy
        head["env"] = b[:, [0, 2, 1, 3]]  # header order: minx, maxx, miny, maxy
        raw = head.tobytes()
        size = _HEADER_DTYPE.itemsize
        for k, i in enumerate(np.flatnonzero(full)):
            out[i] = raw[k * size : (k + 1) * size] + wkb[i]
    empty_head = struct.pack("<2sBBi", GP_MAGIC, GP_VERSION, FLAG_LITTLE_ENDIAN | FLAG_EMPTY, srs_id)
    for i in np.flatnonzero(empty):
        out[i] = empty_head + wkb[i]
    return out


@dataclass_free_header := None  # placeholder removed below (keeps the name space clean)


def parse_header(blob: bytes) -> tuple[int, int, tuple[float, ...], int]:
    """Parse a GeoPackage binary header: (flags, srs_id, envelope, offset of the WKB).

    Raises ValueError if the magic, version or envelope indicator is not per the spec.
    """
    if len(blob) < 8 or blob[:2] != GP_MAGIC:
        raise ValueError("geometry blob does not start with the 'GP' magic")
    if blob[2] != GP_VERSION:
        raise ValueError(f"unsupported GeoPackage binary version {blob[2]}")
    flags = blob[3]
    endian = "<" if flags & FLAG_LITTLE_ENDIAN else ">"
    indicator = (flags >> 1) & 0b111
    if indicator not in ENVELOPE_DOUBLES:
        raise ValueError(f"invalid envelope contents indicator {indicator}")
    (srs_id,) = struct.unpack(endian + "i", blob[4:8])
    n = ENVELOPE_DOUBLES[indicator]
    envelope = struct.unpack(f"{endian}{n}d", blob[8 : 8 + 8 * n])
    return flags, srs_id, envelope, 8 + 8 * n


def decode_geometries(blobs: Iterable[bytes | None]) -> np.ndarray:
    """Shapely geometries (object array) from GeoPackage binary blobs (NULL -> None)."""
    wkb = [None if b is None else bytes(b)[parse_header(b)[3] :] for b in blobs]
    out = np.empty(len(wkb), dtype=object)
    out[:] = shapely.from_wkb(np.array(wkb, dtype=object)) if wkb else []
    return out


# --------------------------------------------------------------------------------------------
# Writing
# --------------------------------------------------------------------------------------------


def write_gpkg(
    path: Path,
    layers: Iterable[MapLayer],
    epsg: int,
    meta: Mapping[str, str],
    layer_epsg: Mapping[str, int] | None = None,
) -> None:
    """Write vector layers and the ``meta`` table as a GeoPackage, atomically.

    Args:
        path: target ``.gpkg`` file (replaced whole).
        layers: the feature tables; each is validated first.
        epsg: the projected CRS, written to ``meta.projectedCoordSystem`` as ``EPSG:<code>``.
        meta: further ``meta`` rows (key -> value); a conflicting projectedCoordSystem is an error.
        layer_epsg: layer name -> the CRS its coordinates are in (default: ``epsg``).
    """
    layers = list(layers)
    layer_epsg = dict(layer_epsg or {})
    crs_value = f"EPSG:{int(epsg)}"
    meta = {str(k): str(v) for k, v in meta.items()}
    if meta.setdefault(META_PROJECTED_CRS_KEY, crs_value) != crs_value:
        raise ValueError(f"meta {META_PROJECTED_CRS_KEY}={meta[META_PROJECTED_CRS_KEY]} != {crs_value}")
    for layer in layers:
        layer.validate()
    srs_ids = sorted({int(epsg), WGS84_EPSG, *map(int, layer_epsg.values())})
    with atomic_path(Path(path)) as tmp:
        con = sqlite3.connect(tmp)
        try:
            con.execute(f"PRAGMA page_size = {PAGE_SIZE}")
            con.execute(f"PRAGMA application_id = {APPLICATION_ID}")
            con.execute(f"PRAGMA user_version = {USER_VERSION}")
            with con:
                for ddl in _DDL:
                    con.execute(ddl)
                _write_srs(con, srs_ids)
                for layer in sorted(layers, key=lambda l: str(l.name)):
                    _write_layer(con, layer, layer_epsg.get(str(layer.name), int(epsg)))
                _write_meta(con, meta)
        finally:
            con.close()


def _write_srs(con: sqlite3.Connection, epsgs: list[int]) -> None:
    rows = list(_UNDEFINED_SRS)
    for code in epsgs:
        crs = pyproj.CRS.from_epsg(code)
        rows.append((crs.name, code, "EPSG", code, crs.to_wkt("WKT1_GDAL"), crs.name))
    con.executemany("INSERT INTO gpkg_spatial_ref_sys VALUES (?, ?, ?, ?, ?, ?)", rows)


def _sql_type(name: str, arr: np.ndarray) -> str:
    schema = LAYER_SCHEMAS.get(name)
    return "TEXT" if arr.dtype == object else "INTEGER" if arr.dtype.kind in "iub" else "REAL"


def _column_sql_types(layer: MapLayer) -> dict[str, str]:
    schema = layer.schema
    known = {c.name: c.type.value for c in schema.columns} if schema else {}
    return {k: known.get(k) or _sql_type(layer.name, v) for k, v in layer.columns.items()}


def _to_sql_values(arr: np.ndarray, sql_type: str) -> list:
    if arr.dtype == object:
        return [None if v is None else str(v) for v in arr]
    if arr.dtype.kind == "f":
        nan = np.isnan(arr)
        vals = arr.astype(np.int64, copy=False) if sql_type == "INTEGER" and not nan.all() else arr
        values = np.where(nan, 0, arr).astype(np.int64).tolist() if sql_type == "INTEGER" else arr.tolist()
        del vals
        return [None if m else v for v, m in zip(values, nan.tolist())]
    return arr.tolist()


def _write_layer(con: sqlite3.Connection, layer: MapLayer, srs_id: int) -> None:
    name = str(layer.name)
    schema = layer.schema
    geom_type = schema.geometry_type.value if schema else "GEOMETRY"
    types = _column_sql_types(layer)
    cols = ", ".join(f'"{k}" {t}' for k, t in types.items())
    con.execute(
        f'CREATE TABLE "{name}" ("{FID_COLUMN}" INTEGER PRIMARY KEY NOT NULL, '
        f'"{GEOMETRY_COLUMN}" {geom_type}' + (f", {cols}" if cols else "") + ")"
    )
    order = np.argsort(layer.fid, kind="stable")
    rows = zip(
        layer.fid[order].tolist(),
        encode_geometries(layer.geometry[order], srs_id),
        *(_to_sql_values(layer.columns[k][order], t) for k, t in types.items()),
    )
    marks = ", ".join("?" * (2 + len(types)))
    con.executemany(f'INSERT INTO "{name}" VALUES ({marks})', rows)
    bounds = _extent(layer.geometry)
    con.execute(
        "INSERT INTO gpkg_contents VALUES (?, 'features', ?, '', ?, ?, ?, ?, ?, ?)",
        (name, name, FIXED_LAST_CHANGE, *bounds, srs_id),
    )
    con.execute(
        "INSERT INTO gpkg_geometry_columns VALUES (?, ?, ?, ?, 0, 0)",
        (name, GEOMETRY_COLUMN, geom_type, srs_id),
    )


def _extent(geometry: np.ndarray) -> tuple[float | None, ...]:
    if len(geometry) == 0 or shapely.is_missing(geometry).all():
        return (None, None, None, None)
    return tuple(float(v) for v in shapely.total_bounds(geometry))


def _write_meta(con: sqlite3.Connection, meta: Mapping[str, str]) -> None:
    con.execute(
        f'CREATE TABLE "{META_TABLE}" ("{FID_COLUMN}" INTEGER PRIMARY KEY NOT NULL, '
        '"key" TEXT, "value" TEXT)'
    )
    con.executemany(
        f'INSERT INTO "{META_TABLE}" (key, value) VALUES (?, ?)', sorted(meta.items())
    )
    con.execute(
        "INSERT INTO gpkg_contents (table_name, data_type, identifier, description, last_change) "
        "VALUES (?, 'attributes', ?, '', ?)",
        (META_TABLE, META_TABLE, FIXED_LAST_CHANGE),
    )
