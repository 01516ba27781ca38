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
_HEADER_DTYPE = np.dtype([("magic", "S2"), ("version", "u1"), ("flags", "u1"), ("srs_id", "<i4"), ("env", "<f8", (4,))])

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


def _dtype_sql_type(arr: np.ndarray) -> str:
    """SQL type of a column outside the schema, from its numpy dtype."""
    if arr.dtype == object:
        return ColumnType.TEXT.value
    return ColumnType.INTEGER.value if arr.dtype.kind in "iub" else ColumnType.REAL.value


def _column_sql_types(layer: MapLayer) -> dict[str, str]:
    """Column name -> SQL type: the schema's type, else inferred; in the layer's column order."""
    schema = layer.schema
    known = {c.name: c.type.value for c in schema.columns} if schema else {}
    return {k: known.get(k) or _dtype_sql_type(v) for k, v in layer.columns.items()}


def _to_sql_values(arr: np.ndarray, sql_type: str) -> list:
    """Python values for sqlite3: NaN -> NULL; float-held nullable integers -> int."""
    if arr.dtype == object:
        return [None if v is None else str(v) for v in arr]
    if arr.dtype.kind != "f":
        return arr.tolist()
    nan = np.isnan(arr)
    if sql_type == ColumnType.INTEGER.value:
        values = np.where(nan, 0, arr).astype(np.int64).tolist()
    else:
        values = arr.tolist()
    return [None if m else v for v, m in zip(values, nan.tolist())]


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
    con.execute(f'CREATE TABLE "{META_TABLE}" ("{FID_COLUMN}" INTEGER PRIMARY KEY NOT NULL, "key" TEXT, "value" TEXT)')
    con.executemany(f'INSERT INTO "{META_TABLE}" (key, value) VALUES (?, ?)', sorted(meta.items()))
    con.execute(
        "INSERT INTO gpkg_contents (table_name, data_type, identifier, description, last_change) "
        "VALUES (?, 'attributes', ?, '', ?)",
        (META_TABLE, META_TABLE, FIXED_LAST_CHANGE),
    )


# --------------------------------------------------------------------------------------------
# Reading
# --------------------------------------------------------------------------------------------


def _connect(path: Path) -> sqlite3.Connection:
    """Open read-only; a missing file or a non-SQLite file is a NuPlanFormatError."""
    path = Path(path)
    if not path.is_file():
        raise NuPlanFormatError(path, "GeoPackage file not found")
    con = sqlite3.connect(f"{path.resolve().as_uri()}?mode=ro", uri=True)
    try:
        con.execute("SELECT count(*) FROM sqlite_master").fetchone()
    except sqlite3.DatabaseError as e:
        con.close()
        raise NuPlanFormatError(path, f"not a SQLite/GeoPackage database ({e})") from None
    tables = {r[0] for r in con.execute("SELECT name FROM sqlite_master WHERE type='table'")}
    missing = {"gpkg_contents", "gpkg_geometry_columns", "gpkg_spatial_ref_sys"} - tables
    if missing:
        con.close()
        raise NuPlanFormatError(path, f"not a GeoPackage: missing table(s) {sorted(missing)}")
    return con


def list_layers(path: Path) -> list[str]:
    """Names of every table registered in ``gpkg_contents`` (features and attributes), sorted."""
    con = _connect(path)
    try:
        return [r[0] for r in con.execute("SELECT table_name FROM gpkg_contents ORDER BY table_name")]
    finally:
        con.close()


def read_meta(path: Path) -> dict[str, str]:
    """The ``meta`` table as key -> value; its absence is a NuPlanFormatError."""
    con = _connect(path)
    try:
        return _read_meta(con, Path(path))
    finally:
        con.close()


def _read_meta(con: sqlite3.Connection, path: Path) -> dict[str, str]:
    if not _has_table(con, META_TABLE):
        raise NuPlanFormatError(path, f"missing the non-spatial '{META_TABLE}' table")
    try:
        rows = con.execute(f'SELECT "key", "value" FROM "{META_TABLE}"').fetchall()
    except sqlite3.DatabaseError as e:
        raise NuPlanFormatError(path, f"'{META_TABLE}' table has no key/value columns ({e})") from None
    return {str(k): str(v) for k, v in rows}


def read_projected_epsg(path: Path) -> int:
    """The EPSG code of ``meta.projectedCoordSystem``."""
    return _projected_epsg(read_meta(path), Path(path))


def _projected_epsg(meta: Mapping[str, str], path: Path) -> int:
    value = meta.get(META_PROJECTED_CRS_KEY)
    if value is None:
        raise NuPlanFormatError(path, f"'{META_TABLE}' has no {META_PROJECTED_CRS_KEY} entry")
    try:
        code = pyproj.CRS.from_user_input(value).to_epsg()
    except pyproj.exceptions.CRSError as e:
        raise NuPlanFormatError(path, f"{META_PROJECTED_CRS_KEY}={value!r} is not a CRS ({e})") from None
    if code is None:
        raise NuPlanFormatError(path, f"{META_PROJECTED_CRS_KEY}={value!r} has no EPSG code")
    return int(code)


def _has_table(con: sqlite3.Connection, name: str) -> bool:
    row = con.execute("SELECT 1 FROM gpkg_contents WHERE table_name = ?", (name,)).fetchone()
    return row is not None


def read_gpkg_layer(path: Path, layer: str) -> MapLayer:
    """Read one feature table as a ``MapLayer`` in the map's projected CRS.

    Schema columns are coerced to their in-memory dtypes; other columns are kept with a dtype
    inferred from their SQL type. Rows come in fid order.
    Raises NuPlanFormatError naming the file and layer for a missing layer or bad content.
    """
    path = Path(path)
    layer = str(layer)
    con = _connect(path)
    try:
        target = _projected_epsg(_read_meta(con, path), path)
        geo = con.execute(
            "SELECT column_name, srs_id FROM gpkg_geometry_columns WHERE table_name = ?", (layer,)
        ).fetchone()
        if geo is None:
            raise NuPlanFormatError(path, f"missing feature layer '{layer}'")
        geom_col, srs_id = geo
        info = con.execute(f'PRAGMA table_info("{layer}")').fetchall()  # cid, name, type, _, _, pk
        fid_col = next((r[1] for r in info if r[5] == 1), None)
        if fid_col is None:
            raise NuPlanFormatError(path, f"layer '{layer}' has no INTEGER PRIMARY KEY fid")
        attrs = [(r[1], r[2].upper()) for r in info if r[1] not in (fid_col, geom_col)]
        select = ", ".join(f'"{c}"' for c in [fid_col, geom_col, *(a for a, _ in attrs)])
        rows = con.execute(f'SELECT {select} FROM "{layer}" ORDER BY "{fid_col}"').fetchall()
        source_epsg = _srs_epsg(con, srs_id, path, layer)
    finally:
        con.close()
    data = list(zip(*rows)) if rows else [()] * (2 + len(attrs))
    fid = np.asarray(data[0], dtype=np.int64)
    try:
        geometry = decode_geometries(data[1])
    except (ValueError, shapely.errors.GEOSException) as e:
        raise NuPlanFormatError(path, f"layer '{layer}': bad geometry blob ({e})") from None
    if source_epsg is not None and source_epsg != target:
        geometry = reproject(geometry, source_epsg, target)
    schema = LAYER_SCHEMAS.get(layer)
    columns = {}
    for (name, sql_type), values in zip(attrs, data[2:]):
        col = next((c for c in schema.columns if c.name == name), None) if schema else None
        dtype = col.dtype if col else _dtype_for_sql(sql_type, values)
        try:
            columns[name] = _column_array(values, dtype)
        except (TypeError, ValueError) as e:
            raise NuPlanFormatError(path, f"layer '{layer}' column '{name}': not {dtype} ({e})") from None
    result = MapLayer(layer, fid, columns, geometry)
    try:
        result.validate()
    except ValueError as e:
        raise NuPlanFormatError(path, str(e)) from None
    return result


def _srs_epsg(con: sqlite3.Connection, srs_id: int, path: Path, layer: str) -> int | None:
    """EPSG code of a gpkg srs_id; None for the undefined systems (no reprojection)."""
    row = con.execute(
        "SELECT organization, organization_coordsys_id FROM gpkg_spatial_ref_sys WHERE srs_id = ?",
        (srs_id,),
    ).fetchone()
    if row is None:
        raise NuPlanFormatError(path, f"layer '{layer}': srs_id {srs_id} not in gpkg_spatial_ref_sys")
    org, code = row
    if str(org).upper() != "EPSG" or int(code) <= 0:
        return None
    return int(code)


def reproject(geometry: np.ndarray, source_epsg: int, target_epsg: int) -> np.ndarray:
    """Transform shapely geometries between EPSG CRSs (x = easting/longitude, always_xy)."""
    tf = pyproj.Transformer.from_crs(source_epsg, target_epsg, always_xy=True)

    def fn(coords: np.ndarray) -> np.ndarray:
        x, y = tf.transform(coords[:, 0], coords[:, 1])
        return np.column_stack([x, y])

    out = np.empty(len(geometry), dtype=object)
    out[:] = shapely.transform(geometry, fn) if len(geometry) else []
    return out


def _dtype_for_sql(sql_type: str, values: tuple) -> np.dtype:
    """In-memory dtype of a column outside the schema (nullable integers become float64)."""
    if any(t in sql_type for t in _SQL_INT_TYPES):
        return np.dtype(np.float64 if any(v is None for v in values) else np.int64)
    if any(t in sql_type for t in _SQL_REAL_TYPES):
        return np.dtype(np.float64)
    return np.dtype(object)


def _column_array(values: tuple, dtype: np.dtype) -> np.ndarray:
    if dtype == np.dtype(object):
        arr = np.empty(len(values), dtype=object)
        arr[:] = [None if v is None else str(v) for v in values]
        return arr
    if dtype == np.dtype(np.float64):
        return np.array([np.nan if v is None else v for v in values], dtype=np.float64)
    return np.array(values, dtype=dtype)
