"""The map root: write_map_root / open_map_root / load_map and their errors."""

from __future__ import annotations

import json
import sqlite3

import numpy as np
import pytest
import shapely
from shapely.geometry import LineString, box

from cafe_ad.nuplan.errors import NuPlanFormatError
from cafe_ad.nuplan.gpkg import read_gpkg_layer, reproject, write_gpkg
from cafe_ad.nuplan.map_io import json_path, load_map, map_gpkg_path, open_map_root, write_map_root
from cafe_ad.nuplan.map_layers import LOCATIONS, Layer, MapData, MapLayer, layers_from

# Local UTM origins (metres) well inside each zone, so a 4326 round trip is accurate.
ORIGIN = {
    "sg-one-north": (365_000.0, 143_000.0),
    "us-ma-boston": (330_000.0, 4_690_000.0),
    "us-nv-las-vegas-strip": (664_000.0, 3_997_000.0),
    "us-pa-pittsburgh-hazelwood": (588_000.0, 4_474_000.0),
}


def small_map(location: str, drop: tuple[str, ...] = ()) -> MapData:
    """Lane 1 -> connector 10 -> lane 2 along +x, plus a crosswalk over lane 2."""
    loc = LOCATIONS[location]
    ox, oy = ORIGIN[location]
    line = lambda x0, x1: LineString([(ox + x0, oy + 1.75), (ox + x1, oy + 1.75)])  # noqa: E731
    rect = lambda x0, y0, x1, y1: box(ox + x0, oy + y0, ox + x1, oy + y1)  # noqa: E731
    layers = layers_from(
        MapLayer.build(
            Layer.LANES,
            [1, 2],
            [rect(0, 0, 20, 3.5), rect(30, 0, 50, 3.5)],
            lane_fid=[1, 2],
            lane_group_fid=[100, 200],
            lane_index=[0, 0],
            left_boundary_fid=[5, 7],
            right_boundary_fid=[6, 8],
            speed_limit_mps=[12.0, None],
        ),
        MapLayer.build(
            Layer.LANE_CONNECTORS,
            [10],
            [line(20, 30)],
            exit_lane_fid=[1],
            entry_lane_fid=[2],
            lane_group_connector_fid=[300],
            speed_limit_mps=[8.0],
            traffic_light_stop_line_fids=[None],
            intersection_fid=[None],
        ),
        MapLayer.build(
            Layer.LANE_CONNECTOR_POLYGONS,
            [11],
            [rect(20, 0, 30, 3.5)],
            lane_connector_fid=[10],
            left_boundary_fid=[5],
            right_boundary_fid=[6],
        ),
        MapLayer.build(
            Layer.BASELINE_PATHS,
            [21, 22, 23],
            [line(0, 20), line(30, 50), line(20, 30)],
            lane_fid=[1, 2, None],
            lane_connector_fid=[None, None, 10],
        ),
        MapLayer.build(
            Layer.BOUNDARIES,
            [5, 6, 7, 8],
            [LineString([(ox + a, oy + y), (ox + b, oy + y)]) for a, b in ((0, 20), (30, 50)) for y in (3.5, 0.0)],
            boundary_type_fid=[1, 1, 1, 1],
        ),
        MapLayer.build(Layer.LANE_GROUPS, [100, 200], [rect(0, 0, 20, 3.5), rect(30, 0, 50, 3.5)]),
        MapLayer.build(
            Layer.LANE_GROUP_CONNECTORS,
            [300],
            [rect(20, 0, 30, 3.5)],
            from_lane_group_fid=[100],
            to_lane_group_fid=[200],
            intersection_fid=[None],
        ),
        MapLayer.build(Layer.CROSSWALKS, [40], [rect(40, -1, 43, 4.5)]),
    )
    return MapData(location, loc.version, loc.epsg, {k: v for k, v in layers.items() if k not in drop})


@pytest.fixture
def root(tmp_path):
    write_map_root(tmp_path, [small_map(loc) for loc in LOCATIONS])
    return tmp_path


def test_round_trip_all_locations(root):
    doc = json.loads(json_path(root).read_text())
    assert doc == {loc.name: {"version": loc.version, "layers": {}} for loc in LOCATIONS.values()}
    paths = open_map_root(root)
    assert set(paths) == set(LOCATIONS)
    for location, loc in LOCATIONS.items():
        assert paths[location] == root / location / loc.version / "map.gpkg"
        want = small_map(location)
        api = load_map(root, location)
        assert (api.location, api.version, api.epsg) == (location, loc.version, loc.epsg)
        for name, layer in want.layers.items():
            got = api.data.layers[name]
            np.testing.assert_array_equal(got.fid, layer.fid)
            assert shapely.equals_exact(got.geometry, layer.geometry, tolerance=0).all()
            for key, arr in layer.columns.items():
                assert got.columns[key].dtype == arr.dtype, (name, key)
                np.testing.assert_array_equal(got.columns[key], arr, err_msg=f"{name}.{key}")
        assert api.successors("1") == ("10",) and api.predecessors("2") == ("10",)
        assert api.speed_limit("2") is None and api.check_graph() == []
        ox, oy = ORIGIN[location]
        assert api.objects_within(ox + 41, oy + 1, 0.5, [Layer.CROSSWALKS])[Layer.CROSSWALKS] == ("40",)


def test_missing_json(tmp_path):
    with pytest.raises(NuPlanFormatError, match="json not found") as err:
        open_map_root(tmp_path)
    assert err.value.path == tmp_path / "nuplan-maps-v1.0.json"


def test_missing_location(tmp_path):
    """A root with three of the four maps: open_map_root (the whole root) refuses it, each of the
    three loads on its own, the fourth fails with its own error."""
    write_map_root(tmp_path, [small_map(loc) for loc in LOCATIONS if loc != "us-ma-boston"])
    with pytest.raises(NuPlanFormatError, match="us-ma-boston is missing"):
        open_map_root(tmp_path)
    assert load_map(tmp_path, "sg-one-north").location == "sg-one-north"
    with pytest.raises(NuPlanFormatError, match="us-ma-boston is missing"):
        load_map(tmp_path, "us-ma-boston")


def _same_map(a, b):
    assert set(a.data.layers) == set(b.data.layers)
    for name, layer in a.data.layers.items():
        np.testing.assert_array_equal(layer.fid, b.data.layers[name].fid)
        assert shapely.equals_exact(layer.geometry, b.data.layers[name].geometry, tolerance=0).all()


def test_one_location_broken_leaves_the_others_loading(tmp_path):
    full, gone, dropped = tmp_path / "full", tmp_path / "gone", tmp_path / "dropped"
    for root in (full, gone):
        write_map_root(root, [small_map(loc) for loc in LOCATIONS])
    map_gpkg_path(gone, "us-ma-boston", LOCATIONS["us-ma-boston"].version).unlink()
    write_map_root(
        dropped, [small_map(loc, drop=(Layer.LANES.value,) if loc == "us-ma-boston" else ()) for loc in LOCATIONS]
    )
    with pytest.raises(NuPlanFormatError, match="us-ma-boston: map.gpkg not found"):
        load_map(gone, "us-ma-boston")
    with pytest.raises(NuPlanFormatError, match="us-ma-boston: missing layer 'lanes_polygons'"):
        load_map(dropped, "us-ma-boston")
    for location in LOCATIONS:
        if location != "us-ma-boston":
            _same_map(load_map(gone, location), load_map(full, location))
            _same_map(load_map(dropped, location), load_map(full, location))


def test_missing_gpkg(root):
    path = map_gpkg_path(root, "us-pa-pittsburgh-hazelwood", "9.17.1937")
    path.unlink()
    with pytest.raises(NuPlanFormatError, match="us-pa-pittsburgh-hazelwood: map.gpkg not found") as err:
        open_map_root(root)
    assert err.value.path == path


@pytest.mark.parametrize("layer", [Layer.LANE_CONNECTORS, Layer.BASELINE_PATHS, Layer.LANE_GROUPS])
def test_missing_layer(tmp_path, layer):
    maps = [small_map(loc, drop=(layer.value,) if loc == "sg-one-north" else ()) for loc in LOCATIONS]
    write_map_root(tmp_path, maps)
    with pytest.raises(NuPlanFormatError, match=f"sg-one-north: missing layer '{layer.value}'") as err:
        open_map_root(tmp_path)
    assert err.value.path.name == "map.gpkg" and "sg-one-north" in str(err.value.path)


def test_missing_meta(root):
    path = map_gpkg_path(root, "us-nv-las-vegas-strip", "9.15.1915")
    with sqlite3.connect(path) as con:
        con.execute("DROP TABLE meta")
        con.execute("DELETE FROM gpkg_contents WHERE table_name = 'meta'")
    with pytest.raises(NuPlanFormatError, match="us-nv-las-vegas-strip: missing the 'meta' table") as err:
        open_map_root(root)
    assert err.value.path == path


def test_not_a_sqlite_gpkg(root):
    path = map_gpkg_path(root, "us-ma-boston", "9.12.1817")
    path.write_bytes(b"\x00garbage" * 512)
    with pytest.raises(NuPlanFormatError, match="not a SQLite") as err:
        open_map_root(root)
    assert err.value.path == path


def test_layer_in_wgs84_is_reprojected(tmp_path):
    data = small_map("us-nv-las-vegas-strip")
    lanes = data.layers[Layer.LANES.value]
    stored = MapLayer(lanes.name, lanes.fid, lanes.columns, reproject(lanes.geometry, data.epsg, 4326))
    assert shapely.bounds(stored.geometry)[0, 0] < 0  # degrees west: really stored as lon/lat
    path = tmp_path / "map.gpkg"
    write_gpkg(path, [stored], data.epsg, {}, layer_epsg={Layer.LANES.value: 4326})
    with sqlite3.connect(path) as con:
        assert con.execute("SELECT srs_id FROM gpkg_geometry_columns").fetchone() == (4326,)
    back = read_gpkg_layer(path, Layer.LANES)
    np.testing.assert_allclose(
        shapely.get_coordinates(back.geometry), shapely.get_coordinates(lanes.geometry), atol=1e-4
    )
