"""GeoPackage writer/reader: round trips, the binary header, determinism, the required tables."""

from __future__ import annotations

import sqlite3
import struct

import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from shapely.geometry import LineString, Polygon, box

from cafe_ad.nuplan.errors import NuPlanFormatError
from cafe_ad.nuplan.gpkg import (
    APPLICATION_ID,
    USER_VERSION,
    decode_geometries,
    encode_geometries,
    list_layers,
    parse_header,
    read_gpkg_layer,
    read_meta,
    write_gpkg,
)
from cafe_ad.nuplan.map_layers import Layer, MapLayer

EPSG = 32611
coord = st.floats(-1e6, 1e6, allow_nan=False, allow_infinity=False)
opt_float = st.one_of(st.none(), st.floats(-1e3, 1e3, allow_nan=False, allow_infinity=False))
opt_int = st.one_of(st.none(), st.integers(-(2**40), 2**40))
opt_text = st.one_of(st.none(), st.text(max_size=12))


@st.composite
def polygons(draw):
    x, y = draw(coord), draw(coord)
    n = draw(st.integers(3, 8))
    angles = np.sort(draw(st.lists(st.floats(0, 2 * np.pi, exclude_max=True), min_size=n, max_size=n, unique=True)))
    radii = draw(st.lists(st.floats(0.5, 100), min_size=n, max_size=n))
    ring = [(x + r * np.cos(a), y + r * np.sin(a)) for a, r in zip(angles, radii)]
    return Polygon(ring)


@st.composite
def linestrings(draw):
    pts = draw(st.lists(st.tuples(coord, coord), min_size=2, max_size=6, unique=True))
    return LineString(pts)


@st.composite
def connector_layers(draw):
    n = draw(st.integers(0, 12))
    fid = draw(st.lists(st.integers(0, 2**40), min_size=n, max_size=n, unique=True))
    return MapLayer.build(
        Layer.LANE_CONNECTORS,
        fid,
        draw(st.lists(linestrings(), min_size=n, max_size=n)),
        exit_lane_fid=draw(st.lists(st.integers(-(2**40), 2**40), min_size=n, max_size=n)),
        entry_lane_fid=draw(st.lists(st.integers(0, 10**6), min_size=n, max_size=n)),
        lane_group_connector_fid=draw(st.lists(st.integers(0, 10**6), min_size=n, max_size=n)),
        speed_limit_mps=draw(st.lists(opt_float, min_size=n, max_size=n)),
        traffic_light_stop_line_fids=draw(st.lists(opt_text, min_size=n, max_size=n)),
        intersection_fid=draw(st.lists(opt_int, min_size=n, max_size=n)),
    )


@st.composite
def lane_layers(draw):
    n = draw(st.integers(1, 8))
    fid = draw(st.lists(st.integers(1, 10**9), min_size=n, max_size=n, unique=True))
    ints = lambda: draw(st.lists(st.integers(0, 10**6), min_size=n, max_size=n))  # noqa: E731
    layer = MapLayer.build(
        Layer.LANES,
        fid,
        draw(st.lists(polygons(), min_size=n, max_size=n)),
        lane_fid=fid,
        lane_group_fid=ints(),
        lane_index=ints(),
        left_boundary_fid=ints(),
        right_boundary_fid=ints(),
        speed_limit_mps=draw(st.lists(opt_float, min_size=n, max_size=n)),
    )
    layer.columns["extra_note"] = np.array(draw(st.lists(opt_text, min_size=n, max_size=n)) or [], dtype=object)
    return layer


def assert_layers_equal(got: MapLayer, want: MapLayer) -> None:
    order = np.argsort(want.fid)
    np.testing.assert_array_equal(got.fid, want.fid[order])
    assert list(got.columns) == list(want.columns)
    for key, arr in want.columns.items():
        assert got.columns[key].dtype == arr.dtype, key
        if arr.dtype == object:
            assert got.columns[key].tolist() == arr[order].tolist(), key
        else:
            np.testing.assert_array_equal(got.columns[key], arr[order], err_msg=key)
    if len(want):
        assert shapely.equals_exact(got.geometry, want.geometry[order], tolerance=0).all()


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(conns=connector_layers(), lanes=lane_layers())
def test_round_trip(tmp_path, conns, lanes):
    path = tmp_path / "map.gpkg"
    write_gpkg(path, [conns, lanes], EPSG, {"k": "v"})
    assert_layers_equal(read_gpkg_layer(path, Layer.LANE_CONNECTORS), conns)
    assert_layers_equal(read_gpkg_layer(path, Layer.LANES), lanes)
    assert list_layers(path) == ["lane_connectors", "lanes_polygons", "meta"]


def test_header_bytes_follow_the_spec(tmp_path):
    poly = box(664_000, 3_997_000, 664_010, 3_997_005)
    layer = MapLayer.build(Layer.CROSSWALKS, [7], [poly])
    path = tmp_path / "m.gpkg"
    write_gpkg(path, [layer], EPSG, {})
    with sqlite3.connect(path) as con:
        (blob,) = con.execute("SELECT geom FROM crosswalks WHERE fid = 7").fetchone()
    magic, version, flags, srs_id = struct.unpack("<2sBBi", blob[:8])
    assert (magic, version) == (b"GP", 0)
    assert flags & 0b1 == 1  # little endian
    assert (flags >> 1) & 0b111 == 1  # envelope [minx, maxx, miny, maxy]
    assert flags & 0b0001_0000 == 0 and flags & 0b0010_0000 == 0  # not empty, standard type
    assert srs_id == EPSG
    assert struct.unpack("<4d", blob[8:40]) == (664_000, 664_010, 3_997_000, 3_997_005)
    assert blob[40:] == shapely.to_wkb(poly, byte_order=1)
    assert parse_header(blob) == (flags, EPSG, (664_000.0, 664_010.0, 3_997_000.0, 3_997_005.0), 40)


def test_empty_and_null_geometry_encoding():
    blobs = encode_geometries(np.array([Polygon(), None, LineString([(0, 0), (1, 1)])], dtype=object), 4326)
    assert blobs[1] is None
    flags, srs, env, offset = parse_header(blobs[0])
    assert flags & 0b0001_0000 and env == () and offset == 8 and srs == 4326
    back = decode_geometries(blobs)
    assert back[0].is_empty and back[1] is None and back[2].equals(LineString([(0, 0), (1, 1)]))
    with pytest.raises(ValueError, match="magic"):
        parse_header(b"XX" + blobs[2][2:])


def test_equal_input_gives_equal_bytes(tmp_path):
    layer = MapLayer.build(
        Layer.BOUNDARIES, [3, 1], [LineString([(0, 0), (1, 2)]), LineString([(5, 5), (6, 6)])], boundary_type_fid=[2, 1]
    )
    same = MapLayer.build(
        Layer.BOUNDARIES, [3, 1], [LineString([(0, 0), (1, 2)]), LineString([(5, 5), (6, 6)])], boundary_type_fid=[2, 1]
    )
    write_gpkg(tmp_path / "a.gpkg", [layer], EPSG, {"a": "1", "b": "2"})
    write_gpkg(tmp_path / "b.gpkg", [same], EPSG, {"b": "2", "a": "1"})
    assert (tmp_path / "a.gpkg").read_bytes() == (tmp_path / "b.gpkg").read_bytes()
    write_gpkg(tmp_path / "c.gpkg", [layer], EPSG, {"a": "1", "b": "3"})
    assert (tmp_path / "a.gpkg").read_bytes() != (tmp_path / "c.gpkg").read_bytes()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.gpkg", "b.gpkg", "c.gpkg"]  # no temp left


def test_required_tables_and_meta(tmp_path):
    path = tmp_path / "m.gpkg"
    write_gpkg(
        path, [MapLayer.build(Layer.WALKWAYS, [1], [box(0, 0, 1, 1)])], EPSG, {"geographicCoordSystem": "EPSG:4326"}
    )
    assert read_meta(path) == {"projectedCoordSystem": "EPSG:32611", "geographicCoordSystem": "EPSG:4326"}
    with sqlite3.connect(path) as con:
        assert con.execute("PRAGMA application_id").fetchone()[0] == APPLICATION_ID == 0x47504B47
        assert con.execute("PRAGMA user_version").fetchone()[0] == USER_VERSION
        assert con.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
        assert con.execute("PRAGMA foreign_key_check").fetchall() == []
        srs = {r[0]: r[1] for r in con.execute("SELECT srs_id, organization FROM gpkg_spatial_ref_sys")}
        assert srs == {-1: "NONE", 0: "NONE", 4326: "EPSG", EPSG: "EPSG"}
        contents = {r[0]: r[1:] for r in con.execute("SELECT table_name, data_type, srs_id FROM gpkg_contents")}
        assert contents == {"meta": ("attributes", None), "walkways": ("features", EPSG)}
        geo = con.execute("SELECT * FROM gpkg_geometry_columns").fetchall()
        assert geo == [("walkways", "geom", "POLYGON", EPSG, 0, 0)]
        pk = [r for r in con.execute("PRAGMA table_info(walkways)") if r[5] == 1]
        assert [(r[1], r[2]) for r in pk] == [("fid", "INTEGER")]
        rows = con.execute("SELECT key, value FROM meta ORDER BY key").fetchall()
    assert rows == [("geographicCoordSystem", "EPSG:4326"), ("projectedCoordSystem", "EPSG:32611")]
    with pytest.raises(ValueError, match="projectedCoordSystem"):
        write_gpkg(tmp_path / "x.gpkg", [], EPSG, {"projectedCoordSystem": "EPSG:32617"})


def test_reader_errors(tmp_path):
    path = tmp_path / "m.gpkg"
    write_gpkg(path, [], EPSG, {})
    with pytest.raises(NuPlanFormatError, match="missing feature layer 'lanes_polygons'"):
        read_gpkg_layer(path, Layer.LANES)
    bad = tmp_path / "bad.gpkg"
    bad.write_bytes(b"this is not sqlite" * 100)
    with pytest.raises(NuPlanFormatError, match="not a SQLite") as err:
        list_layers(bad)
    assert err.value.path == bad
    with pytest.raises(NuPlanFormatError, match="not found"):
        read_meta(tmp_path / "nope.gpkg")
