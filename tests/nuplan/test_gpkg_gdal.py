"""Our GeoPackages open in GDAL, which is how the devkit reads maps (pyogrio, fid as index).

GDAL comes with pyogrio's wheel (a development dependency); the package itself never needs it.
"""

from __future__ import annotations

import numpy as np
import pytest

from cafe_ad.nuplan.map_io import map_gpkg_path, write_map_root
from cafe_ad.nuplan.map_layers import LOCATIONS, META_PROJECTED_CRS_KEY

from .test_map_io import small_map

raw = pytest.importorskip("pyogrio.raw")
pyogrio = pytest.importorskip("pyogrio")


def test_gdal_reads_every_layer_fid_crs_and_meta(tmp_path):
    write_map_root(tmp_path, [small_map(loc) for loc in LOCATIONS])
    for location, loc in LOCATIONS.items():
        path = map_gpkg_path(tmp_path, location, loc.version)
        want = small_map(location)
        listed = {name for name, _ in pyogrio.list_layers(path)}
        assert set(want.layers) | {"meta"} <= listed
        for name, layer in want.layers.items():
            meta, fids, geom, fields = raw.read(path, layer=name, return_fids=True)
            assert meta["crs"] == f"EPSG:{loc.epsg}", (location, name)
            np.testing.assert_array_equal(fids, layer.fid)
            assert len(geom) == len(layer.fid)
            for column, values in zip(meta["fields"], fields):
                expected = layer.columns[column]
                if expected.dtype.kind == "f":
                    np.testing.assert_allclose(values.astype(float), expected, equal_nan=True)
                else:
                    assert list(values) == list(expected), (name, column)
        meta, _, _, fields = raw.read(path, layer="meta", read_geometry=False, return_fids=True)
        table = dict(zip(*fields))
        assert table[META_PROJECTED_CRS_KEY] == f"EPSG:{loc.epsg}"
