"""nuPlan map layers in memory: the layer schemas the devkit reads, and the typed containers.

A map is a set of vector layers (one GeoPackage feature table each). Every layer is held as a
struct of arrays: ``fid`` (int64 GeoPackage feature ids, which are the map object ids; the devkit
casts them to ``str``), one numpy array per attribute column, and an object array of shapely
geometries. Coordinates are float64 metres in the location's projected UTM CRS.

Column conventions (the same as pandas/pyogrio would give the devkit):

- ``INTEGER`` not nullable: ``int64`` array.
- ``INTEGER`` nullable: ``float64`` array, NaN = NULL (pyogrio reads nullable ints this way).
- ``REAL``: ``float64`` array, NaN = NULL.
- ``TEXT``: ``object`` array of ``str`` or ``None``.

Source of the layer and column names: nuplan-devkit 1.2.2 ``NuPlanMap`` (see
``shared/reference/nuplan-format.md`` §2).
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

import numpy as np
import shapely

# --------------------------------------------------------------------------------------------
# Layer names
# --------------------------------------------------------------------------------------------


class Layer(str, enum.Enum):
    """GeoPackage vector layer names (``str`` values, so ``Layer.LANES == "lanes_polygons"``)."""

    LANES = "lanes_polygons"
    LANE_CONNECTORS = "lane_connectors"
    LANE_CONNECTOR_POLYGONS = "gen_lane_connectors_scaled_width_polygons"
    BASELINE_PATHS = "baseline_paths"
    BOUNDARIES = "boundaries"
    LANE_GROUPS = "lane_groups_polygons"  # the devkit's ROADBLOCK
    LANE_GROUP_CONNECTORS = "lane_group_connectors"  # the devkit's ROADBLOCK_CONNECTOR
    INTERSECTIONS = "intersections"
    STOP_POLYGONS = "stop_polygons"  # the devkit's STOP_LINE
    CROSSWALKS = "crosswalks"
    WALKWAYS = "walkways"
    CARPARK_AREAS = "carpark_areas"
    ROAD_SEGMENTS = "road_segments"
    GENERIC_DRIVABLE_AREAS = "generic_drivable_areas"
    # Pickup/drop-off areas. This layer name is the project's choice: the reference does not
    # confirm the name of the PUDO layer in the real nuPlan map files.
    PUDO = "pudo"

    def __str__(self) -> str:  # so f-strings and SQL identifiers get the plain name
        return self.value


META_TABLE = "meta"
"""The non-spatial key/value table; ``key == 'projectedCoordSystem'`` gives the CRS."""
META_PROJECTED_CRS_KEY = "projectedCoordSystem"
META_GEOGRAPHIC_CRS_KEY = "geographicCoordSystem"

DRIVABLE_AREA_LAYERS: tuple[Layer, ...] = (
    Layer.ROAD_SEGMENTS,
    Layer.INTERSECTIONS,
    Layer.GENERIC_DRIVABLE_AREAS,
    Layer.CARPARK_AREAS,
)
"""The devkit's vector DRIVABLE_AREA is the union of these layers."""


class StopPolygonType(enum.IntEnum):
    """``stop_polygons.stop_polygon_type_fid`` (devkit ``StopLineType``)."""

    PED_CROSSING = 0
    STOP_SIGN = 1
    TRAFFIC_LIGHT = 2
    TURN_STOP = 3
    YIELD = 4
    UNKNOWN = 5


# --------------------------------------------------------------------------------------------
# Schemas
# --------------------------------------------------------------------------------------------


class ColumnType(str, enum.Enum):
    """SQL type of an attribute column (GeoPackage 1.2 data types)."""

    INTEGER = "INTEGER"
    REAL = "REAL"
    TEXT = "TEXT"


class GeometryType(str, enum.Enum):
    """``gpkg_geometry_columns.geometry_type_name`` of a layer."""

    POLYGON = "POLYGON"
    LINESTRING = "LINESTRING"


_SHAPELY_TYPE_ID = {GeometryType.POLYGON: 3, GeometryType.LINESTRING: 1}  # shapely.get_type_id


@dataclass(frozen=True)
class LayerColumn:
    """One attribute column: name, SQL type, whether NULL is allowed."""

    name: str
    type: ColumnType
    nullable: bool = False

    @property
    def dtype(self) -> np.dtype:
        """The numpy dtype of the in-memory array (see the module docstring)."""
        if self.type is ColumnType.TEXT:
            return np.dtype(object)
        if self.type is ColumnType.INTEGER and not self.nullable:
            return np.dtype(np.int64)
        return np.dtype(np.float64)


@dataclass(frozen=True)
class LayerSchema:
    """A layer's geometry type and attribute columns (besides ``fid`` and ``geometry``)."""

    name: Layer
    geometry_type: GeometryType
    columns: tuple[LayerColumn, ...] = ()

    def column(self, name: str) -> LayerColumn:
        for c in self.columns:
            if c.name == name:
                return c
        raise KeyError(f"layer {self.name.value} has no column {name!r}")


_I, _R, _T = ColumnType.INTEGER, ColumnType.REAL, ColumnType.TEXT
_POLY, _LINE = GeometryType.POLYGON, GeometryType.LINESTRING


def _schema(name: Layer, geom: GeometryType, *cols: LayerColumn) -> tuple[str, LayerSchema]:
    return name.value, LayerSchema(name, geom, tuple(cols))


LAYER_SCHEMAS: dict[str, LayerSchema] = dict(
    [
        _schema(
            Layer.LANES,
            _POLY,
            LayerColumn("lane_fid", _I),
            LayerColumn("lane_group_fid", _I),
            LayerColumn("lane_index", _I),
            LayerColumn("left_boundary_fid", _I),
            LayerColumn("right_boundary_fid", _I),
            LayerColumn("speed_limit_mps", _R, nullable=True),
        ),
        _schema(
            Layer.LANE_CONNECTORS,
            _LINE,
            LayerColumn("exit_lane_fid", _I),  # the predecessor lane
            LayerColumn("entry_lane_fid", _I),  # the successor lane
            LayerColumn("lane_group_connector_fid", _I),
            LayerColumn("speed_limit_mps", _R, nullable=True),
            LayerColumn("traffic_light_stop_line_fids", _T, nullable=True),  # "3,7" stop_polygons fids
            LayerColumn("intersection_fid", _I, nullable=True),
        ),
        _schema(
            Layer.LANE_CONNECTOR_POLYGONS,
            _POLY,
            LayerColumn("lane_connector_fid", _I),
            LayerColumn("left_boundary_fid", _I),
            LayerColumn("right_boundary_fid", _I),
        ),
        _schema(
            Layer.BASELINE_PATHS,
            _LINE,
            # exactly one of the two is set (nullable REAL in the real files)
            LayerColumn("lane_fid", _R, nullable=True),
            LayerColumn("lane_connector_fid", _R, nullable=True),
        ),
        _schema(Layer.BOUNDARIES, _LINE, LayerColumn("boundary_type_fid", _I)),
        _schema(Layer.LANE_GROUPS, _POLY),
        _schema(
            Layer.LANE_GROUP_CONNECTORS,
            _POLY,
            LayerColumn("from_lane_group_fid", _I),
            LayerColumn("to_lane_group_fid", _I),
            LayerColumn("intersection_fid", _I, nullable=True),
        ),
        _schema(Layer.INTERSECTIONS, _POLY, LayerColumn("intersection_type_fid", _I)),
        _schema(Layer.STOP_POLYGONS, _POLY, LayerColumn("stop_polygon_type_fid", _I)),
        _schema(Layer.CROSSWALKS, _POLY),
        _schema(Layer.WALKWAYS, _POLY),
        _schema(Layer.CARPARK_AREAS, _POLY),
        _schema(Layer.ROAD_SEGMENTS, _POLY),
        _schema(Layer.GENERIC_DRIVABLE_AREAS, _POLY),
        _schema(Layer.PUDO, _POLY),
    ]
)
"""Every vector layer the project reads or writes, keyed by its GeoPackage table name."""

REQUIRED_LAYERS: tuple[Layer, ...] = (
    Layer.LANES,
    Layer.LANE_CONNECTORS,
    Layer.LANE_CONNECTOR_POLYGONS,
    Layer.BASELINE_PATHS,
    Layer.BOUNDARIES,
    Layer.LANE_GROUPS,
    Layer.LANE_GROUP_CONNECTORS,
)
"""Layers the map API cannot do without (the lane graph); the others may be absent."""


# --------------------------------------------------------------------------------------------
# Locations
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class MapLocation:
    """One nuPlan map location.

    Attributes:
        name: location name (= ``log.map_version`` in the log DBs).
        version: map version folder, e.g. ``9.15.1915``.
        epsg: projected UTM CRS of the map (EPSG code).
        raster_shape: the devkit's hard-coded ``MAP_DIMENSIONS`` (height, width) in pixels.
    """

    name: str
    version: str
    epsg: int
    raster_shape: tuple[int, int]


LOCATIONS: dict[str, MapLocation] = {
    loc.name: loc
    for loc in (
        MapLocation("sg-one-north", "9.17.1964", 32648, (21070, 28060)),
        MapLocation("us-ma-boston", "9.12.1817", 32619, (20380, 28730)),
        MapLocation("us-nv-las-vegas-strip", "9.15.1915", 32611, (69820, 30120)),
        MapLocation("us-pa-pittsburgh-hazelwood", "9.17.1937", 32617, (22760, 23090)),
    )
}
"""The four locations the devkit loads (all four must be present in a map root)."""

MAP_DIMENSIONS: dict[str, tuple[int, int]] = {n: loc.raster_shape for n, loc in LOCATIONS.items()}
"""Devkit ``MAP_DIMENSIONS``: raster (height, width) per location."""

DEFAULT_MAPS_VERSION = "nuplan-maps-v1.0"


# --------------------------------------------------------------------------------------------
# Containers
# --------------------------------------------------------------------------------------------


@dataclass
class MapLayer:
    """One vector layer as a struct of arrays.

    Attributes:
        name: the layer (table) name, one of ``Layer``.
        fid: (N,) int64 feature ids, unique.
        columns: attribute name -> (N,) array (dtypes per the module docstring). The schema's
            columns are required; extra columns (a real map has more) are kept as read.
        geometry: (N,) object array of shapely geometries (Polygon / LineString per schema).
    """

    name: str
    fid: np.ndarray
    columns: dict[str, np.ndarray]
    geometry: np.ndarray

    @property
    def schema(self) -> LayerSchema | None:
        return LAYER_SCHEMAS.get(str(self.name))

    def __len__(self) -> int:
        return int(self.fid.shape[0])

    @classmethod
    def build(cls, name: str | Layer, fid, geometry, **columns) -> "MapLayer":
        """Build a layer, coercing each schema column to its dtype (None -> NaN for numbers)."""
        name = str(name)
        schema = LAYER_SCHEMAS.get(name)
        fid = np.asarray(fid, dtype=np.int64).reshape(-1)
        geom = np.empty(len(fid), dtype=object)
        geom[:] = list(geometry)
        cols: dict[str, np.ndarray] = {}
        for key, values in columns.items():
            dtype = schema.column(key).dtype if schema and key in _names(schema) else None
            cols[key] = _coerce(values, dtype, len(fid))
        layer = cls(name, fid, cols, geom)
        layer.validate()
        return layer

    @classmethod
    def empty(cls, name: str | Layer) -> "MapLayer":
        """A layer with no features and every schema column, correctly typed."""
        schema = LAYER_SCHEMAS[str(name)]
        return cls(
            str(name),
            np.zeros(0, np.int64),
            {c.name: np.zeros(0, c.dtype) for c in schema.columns},
            np.zeros(0, object),
        )

    def validate(self) -> None:
        """Raise ValueError if shapes, dtypes, fids or geometry types disagree with the schema."""
        n = len(self)
        where = f"layer {self.name}"
        if self.fid.dtype != np.int64 or self.fid.ndim != 1:
            raise ValueError(f"{where}: fid must be a 1-D int64 array, got {self.fid.dtype}")
        if np.unique(self.fid).shape[0] != n:
            raise ValueError(f"{where}: fids are not unique")
        if self.geometry.shape != (n,):
            raise ValueError(f"{where}: geometry has shape {self.geometry.shape}, expected ({n},)")
        for key, arr in self.columns.items():
            if arr.shape != (n,):
                raise ValueError(f"{where}: column {key} has shape {arr.shape}, expected ({n},)")
        schema = self.schema
        if schema is None:
            return
        for col in schema.columns:
            if col.name not in self.columns:
                raise ValueError(f"{where}: missing column {col.name}")
            arr = self.columns[col.name]
            if arr.dtype != col.dtype:
                raise ValueError(f"{where}: column {col.name} is {arr.dtype}, expected {col.dtype}")
            if not col.nullable and col.type is ColumnType.TEXT and any(v is None for v in arr):
                raise ValueError(f"{where}: column {col.name} has NULLs but is not nullable")
            if not col.nullable and col.type is ColumnType.REAL and np.isnan(arr).any():
                raise ValueError(f"{where}: column {col.name} has NULLs but is not nullable")
        if n:
            if not all(isinstance(g, shapely.Geometry) for g in self.geometry):
                raise ValueError(f"{where}: geometry holds non-shapely values")
            bad = shapely.get_type_id(self.geometry) != _SHAPELY_TYPE_ID[schema.geometry_type]
            if bad.any():
                raise ValueError(
                    f"{where}: geometry of fid {int(self.fid[bad][0])} is not a {schema.geometry_type.value}"
                )

    def take(self, index: np.ndarray) -> "MapLayer":
        """The rows at ``index`` (int positions or a bool mask), as a new layer."""
        return MapLayer(
            self.name,
            self.fid[index],
            {k: v[index] for k, v in self.columns.items()},
            self.geometry[index],
        )


@dataclass
class MapData:
    """A whole map of one location: its version, CRS and vector layers.

    Attributes:
        location: location name, a key of ``LOCATIONS`` (for a real root) or any name.
        version: map version folder name, e.g. ``9.15.1915``.
        epsg: projected CRS of every layer's coordinates (EPSG code).
        layers: layer name -> ``MapLayer``; a missing optional layer counts as empty.
    """

    location: str
    version: str
    epsg: int
    layers: dict[str, MapLayer] = field(default_factory=dict)

    def layer(self, name: str | Layer) -> MapLayer:
        """The layer, or an empty one of that schema when the map lacks it."""
        found = self.layers.get(str(name))
        return found if found is not None else MapLayer.empty(name)

    def validate(self) -> None:
        for key, layer in self.layers.items():
            if key != str(layer.name):
                raise ValueError(f"map {self.location}: layer keyed {key!r} is named {layer.name}")
            layer.validate()


def _names(schema: LayerSchema) -> set[str]:
    return {c.name for c in schema.columns}


def _coerce(values, dtype: np.dtype | None, n: int) -> np.ndarray:
    if dtype is None:
        arr = np.asarray(values)
    elif dtype == np.dtype(object):
        arr = np.empty(n, dtype=object)
        arr[:] = [None if v is None else str(v) for v in values]
    elif dtype == np.dtype(np.float64):
        if isinstance(values, np.ndarray) and values.dtype != object:
            arr = values.astype(np.float64)
        else:
            arr = np.array([np.nan if v is None else v for v in values], dtype=np.float64)
    else:
        arr = np.asarray(values, dtype=dtype)
    return arr.reshape(n) if arr.size == n else arr


def layers_from(*layers: MapLayer) -> dict[str, MapLayer]:
    """Key a list of layers by name (convenience for building ``MapData``)."""
    return {str(l.name): l for l in layers}
