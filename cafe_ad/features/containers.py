"""PLUTO-style scene features: the typed per-sample containers and the padded torch batch.

One sample is one scenario token (the frame the scenario is tagged at, "t = 20" in PLUTO's
indexing). Every array is in the **ego rear-axle frame at the current frame**: x forward, y left,
headings counter-clockwise from +x, radians wrapped to [-pi, pi). Positions are metres, speeds
m/s, accelerations m/s^2. Sample arrays are numpy float32 (bool for masks, int8 for enums),
struct-of-arrays; the global pose of the frame is kept in ``SampleMeta`` (float64) so a sample can
be mapped back to UTM.

Symbols used in the shapes below (the values come from ``cache:`` in params.yaml):

- ``T = H + 1 + F`` frames per agent track: ``H`` history frames, the current frame at index
  ``H`` (``SampleLayout.current_index``), ``F`` future frames (PLUTO: H = 20, F = 80, T = 101).
- ``A = 1 + N`` agents: row 0 is the ego (rear axle), then ``N <= max_agents`` others sorted by
  current distance to the ego (box centres).
- ``M`` map polygons (lanes, lane connectors, crosswalks); ``P`` points per side (PLUTO: 20);
  three sides indexed by ``MapSide``.
- ``S`` static objects; ``R`` reference lines of ``L`` points (PLUTO: 120); ``K`` future
  projection times (1..8 s); ``Q`` free-path points.
- ``G x G`` optional cost-map pixels (PLUTO: 600 x 600 at 0.2 m/px).

The batch (``FeatureBatch``) is the same tree with a leading batch axis ``B``, padded to the batch
maximum of every variable axis (``A``, ``M``, ``S``, ``R``, ``Q``); padded rows have every valid
mask False and a ``present`` mask False, and their values are 0.
"""

from __future__ import annotations

import dataclasses
import enum
from dataclasses import dataclass
from typing import Any, Optional, TypeVar

import numpy as np

# --------------------------------------------------------------------------------------------
# Named indices
# --------------------------------------------------------------------------------------------


class AgentCategory(enum.IntEnum):
    """``agents.category``: PLUTO's agent type index (feeds an embedding, not one-hot)."""

    EGO = 0
    VEHICLE = 1
    PEDESTRIAN = 2
    BICYCLE = 3


class PolygonType(enum.IntEnum):
    """``map.polygon_type``."""

    LANE = 0
    LANE_CONNECTOR = 1
    CROSSWALK = 2


class StaticCategory(enum.IntEnum):
    """``static_objects.category`` (PLUTO's static-object type order)."""

    CZONE_SIGN = 0
    BARRIER = 1
    TRAFFIC_CONE = 2
    GENERIC_OBJECT = 3


class StateIndex(enum.IntEnum):
    """Columns of ``current_state`` (7,). The model uses the first 6 (``MODEL_STATE_DIM``)."""

    X = 0  # m, 0 after normalisation
    Y = 1  # m, 0 after normalisation
    YAW = 2  # rad, 0 after normalisation
    V_LONG = 3  # m/s, longitudinal rear-axle speed
    A_LONG = 4  # m/s^2, longitudinal acceleration
    STEERING = 5  # rad, atan(yaw_rate * wheelbase / |v|), 0 if |v| < min speed
    YAW_RATE = 6  # rad/s, dpsi / dt, 0 if |v| < min speed


STATE_DIM = len(StateIndex)
MODEL_STATE_DIM = 6  # PLUTO's StateAttentionEncoder reads current_state[:6]


class MapSide(enum.IntEnum):
    """Second axis of the map point arrays."""

    CENTER = 0
    LEFT = 1
    RIGHT = 2


class PoseIndex(enum.IntEnum):
    """Last axis of 3-vectors that are poses: ``map.polygon_center``, ``agents.target``."""

    X = 0
    Y = 1
    HEADING = 2


class ProjectionIndex(enum.IntEnum):
    """Last axis of ``reference_lines.future_projection``."""

    ARC_LENGTH = 0  # m along the line from its first point
    LATERAL = 1  # m, signed, left of the line positive


# --------------------------------------------------------------------------------------------
# Per-sample containers (numpy)
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class SampleMeta:
    """Who the sample is. Stored as plain Parquet columns that DuckDB reads directly.

    Attributes:
        token: 16-char lowercase hex scenario (lidar_pc) token.
        log_name: the log database stem.
        scenario_type: nuPlan scenario type name.
        type_id: the split stage's integer id of ``scenario_type`` (classifier label).
        dominant: True if the type is one of the dominant (above-average count) types.
        split: 'train' | 'val' | 'test' | ... as written by the split stage.
        timestamp_us: the frame's timestamp (microseconds, int).
        origin_x, origin_y, origin_yaw: the global (UTM, float64) rear-axle pose of the ego
            frame: global = R(origin_yaw) @ local + origin.
    """

    token: str
    log_name: str
    scenario_type: str
    type_id: int
    dominant: bool
    split: str
    timestamp_us: int
    origin_x: float
    origin_y: float
    origin_yaw: float


@dataclass(frozen=True)
class AgentFeatures:
    """Ego (row 0) and the nearest agents, T frames each.

    Attributes:
        position: (A, T, 2) float32 m, box centre (ego: rear axle).
        heading: (A, T) float32 rad.
        velocity: (A, T, 2) float32 m/s, vector in ego axes.
        shape: (A, T, 2) float32 m, (width, length).
        category: (A,) int8 ``AgentCategory``.
        valid_mask: (A, T) bool, the agent is observed at that frame.
        target: (A, F, 3) float32, (dx, dy, dpsi) of future frames relative to the agent's own
            current pose (translation only, ego axes; dpsi wrapped); 0 where invalid.
    """

    position: np.ndarray
    heading: np.ndarray
    velocity: np.ndarray
    shape: np.ndarray
    category: np.ndarray
    valid_mask: np.ndarray
    target: np.ndarray


@dataclass(frozen=True)
class MapFeatures:
    """Map polygons within the radius: lanes, lane connectors and crosswalks.

    Attributes:
        point_position: (M, 3, P, 2) float32 m, sides ``MapSide``; the first P of P+1
            arclength-resampled points.
        point_vector: (M, 3, P, 2) float32 m, point[i+1] - point[i] of the P+1 resampled points.
        point_orientation: (M, 3, P) float32 rad, heading of ``point_vector``.
        polygon_center: (M, 3) float32, centerline point P//2 and its orientation.
        polygon_type: (M,) int8 ``PolygonType``.
        polygon_on_route: (M,) bool, the polygon's roadblock is in the route.
        polygon_tl_status: (M,) int8 ``nuplan.schema.TrafficLightStatusType`` (UNKNOWN without a light).
        polygon_has_speed_limit: (M,) bool.
        polygon_speed_limit: (M,) float32 m/s, 0 where unknown.
        valid_mask: (M, P) bool, centerline point inside |x|, |y| < radius.
        polygon_id: (M,) int64 map object id (lane / connector / crosswalk fid), for debugging
            and the augmentations' red-light edits.
    """

    point_position: np.ndarray
    point_vector: np.ndarray
    point_orientation: np.ndarray
    polygon_center: np.ndarray
    polygon_type: np.ndarray
    polygon_on_route: np.ndarray
    polygon_tl_status: np.ndarray
    polygon_has_speed_limit: np.ndarray
    polygon_speed_limit: np.ndarray
    valid_mask: np.ndarray
    polygon_id: np.ndarray


@dataclass(frozen=True)
class StaticFeatures:
    """Static objects (czone sign, barrier, cone, generic) within the radius and drivable area.

    Attributes:
        position: (S, 2) float32 m, box centre.
        heading: (S,) float32 rad.
        shape: (S, 2) float32 m, (width, length).
        category: (S,) int8 ``StaticCategory``.
        valid_mask: (S,) bool.
    """

    position: np.ndarray
    heading: np.ndarray
    shape: np.ndarray
    category: np.ndarray
    valid_mask: np.ndarray


@dataclass(frozen=True)
class ReferenceLineFeatures:
    """Route centerlines from the ego, ~1 m spacing, and the expert's projection onto them.

    Attributes:
        position: (R, L, 2) float32 m.
        vector: (R, L, 2) float32 m, position[i+1] - position[i] (last repeats the previous).
        orientation: (R, L) float32 rad.
        valid_mask: (R, L) bool.
        future_projection: (R, K, 2) float32, ``ProjectionIndex`` of the expert ego position at
            t = 1..K s on each line.
    """

    position: np.ndarray
    vector: np.ndarray
    orientation: np.ndarray
    valid_mask: np.ndarray
    future_projection: np.ndarray


@dataclass(frozen=True)
class CausalFeatures:
    """Labels PLUTO derives for its contrastive augmentation (training only).

    Attributes:
        leading_agent_mask: (A,) bool, the agent's current box touches the ego path buffered
            by half the ego width (ego row False).
        leading_distance: (A,) float32 m, arc length along the ego path to the agent; 0 if not
            leading.
        ego_care_red_light_mask: (M,) bool, a RED lane connector on the ego path ahead.
        interaction_label: (A,) int16, t_ego - t_agent in frames at the closest future
            approach if it is < the interaction distance, else 0 (ego row 0).
        free_path_points: (Q, 3) float32 (x, y, heading) on the ego path between braking
            distance + margin and the leader - margin.
        free_path_valid_mask: (Q,) bool.
    """

    leading_agent_mask: np.ndarray
    leading_distance: np.ndarray
    ego_care_red_light_mask: np.ndarray
    interaction_label: np.ndarray
    free_path_points: np.ndarray
    free_path_valid_mask: np.ndarray


@dataclass(frozen=True)
class FeatureSample:
    """Everything the model consumes for one scenario token.

    Attributes:
        meta: identity and global pose.
        current_state: (7,) float32, ``StateIndex`` columns.
        agents, map, static_objects, reference_lines, causal: see their classes.
        cost_map: (G, G) float32 signed distance (m) to the edge of lanes + connectors with
            static objects and parked agents carved out: positive on them, negative off them;
            row = y, column = x (pixel layout in ``cost_map.py``); None when switched off.
    """

    meta: SampleMeta
    current_state: np.ndarray
    agents: AgentFeatures
    map: MapFeatures
    static_objects: StaticFeatures
    reference_lines: ReferenceLineFeatures
    causal: CausalFeatures
    cost_map: Optional[np.ndarray]

    def validate(self) -> None:
        """Raise ValueError if shapes or dtypes disagree with the layout above."""
        validate_sample(self)


# The array groups of a sample, in storage order: (attribute name, class).
ARRAY_GROUPS: tuple[tuple[str, type], ...] = (
    ("agents", AgentFeatures),
    ("map", MapFeatures),
    ("static_objects", StaticFeatures),
    ("reference_lines", ReferenceLineFeatures),
    ("causal", CausalFeatures),
)

# dtype and number of dims of every array field, keyed "group.field" (the storage column name).
FIELD_SPECS: dict[str, tuple[np.dtype, int]] = {
    "current_state": (np.dtype(np.float32), 1),
    "agents.position": (np.dtype(np.float32), 3),
    "agents.heading": (np.dtype(np.float32), 2),
    "agents.velocity": (np.dtype(np.float32), 3),
    "agents.shape": (np.dtype(np.float32), 3),
    "agents.category": (np.dtype(np.int8), 1),
    "agents.valid_mask": (np.dtype(np.bool_), 2),
    "agents.target": (np.dtype(np.float32), 3),
    "map.point_position": (np.dtype(np.float32), 4),
    "map.point_vector": (np.dtype(np.float32), 4),
    "map.point_orientation": (np.dtype(np.float32), 3),
    "map.polygon_center": (np.dtype(np.float32), 2),
    "map.polygon_type": (np.dtype(np.int8), 1),
    "map.polygon_on_route": (np.dtype(np.bool_), 1),
    "map.polygon_tl_status": (np.dtype(np.int8), 1),
    "map.polygon_has_speed_limit": (np.dtype(np.bool_), 1),
    "map.polygon_speed_limit": (np.dtype(np.float32), 1),
    "map.valid_mask": (np.dtype(np.bool_), 2),
    "map.polygon_id": (np.dtype(np.int64), 1),
    "static_objects.position": (np.dtype(np.float32), 2),
    "static_objects.heading": (np.dtype(np.float32), 1),
    "static_objects.shape": (np.dtype(np.float32), 2),
    "static_objects.category": (np.dtype(np.int8), 1),
    "static_objects.valid_mask": (np.dtype(np.bool_), 1),
    "reference_lines.position": (np.dtype(np.float32), 3),
    "reference_lines.vector": (np.dtype(np.float32), 3),
    "reference_lines.orientation": (np.dtype(np.float32), 2),
    "reference_lines.valid_mask": (np.dtype(np.bool_), 2),
    "reference_lines.future_projection": (np.dtype(np.float32), 3),
    "causal.leading_agent_mask": (np.dtype(np.bool_), 1),
    "causal.leading_distance": (np.dtype(np.float32), 1),
    "causal.ego_care_red_light_mask": (np.dtype(np.bool_), 1),
    "causal.interaction_label": (np.dtype(np.int16), 1),
    "causal.free_path_points": (np.dtype(np.float32), 2),
    "causal.free_path_valid_mask": (np.dtype(np.bool_), 1),
    "cost_map": (np.dtype(np.float32), 2),
}

# Fields whose first axis is the same per-sample count (checked by validate_sample).
_SHARED_FIRST_AXIS = {
    "agents": ("agents.", "causal.leading_agent_mask", "causal.leading_distance", "causal.interaction_label"),
    "map": ("map.", "causal.ego_care_red_light_mask"),
    "static_objects": ("static_objects.",),
    "reference_lines": ("reference_lines.",),
    "free_path": ("causal.free_path_",),
}


def sample_arrays(sample: FeatureSample) -> dict[str, np.ndarray]:
    """Flatten a sample's arrays to ``{"group.field": array}`` (cost_map omitted when None)."""
    out: dict[str, np.ndarray] = {"current_state": sample.current_state}
    for group, _cls in ARRAY_GROUPS:
        obj = getattr(sample, group)
        for f in dataclasses.fields(obj):
            out[f"{group}.{f.name}"] = getattr(obj, f.name)
    if sample.cost_map is not None:
        out["cost_map"] = sample.cost_map
    return out


def sample_from_arrays(meta: SampleMeta, arrays: dict[str, np.ndarray]) -> FeatureSample:
    """Inverse of ``sample_arrays``."""
    groups = {}
    for group, cls in ARRAY_GROUPS:
        groups[group] = cls(**{f.name: arrays[f"{group}.{f.name}"] for f in dataclasses.fields(cls)})
    return FeatureSample(meta=meta, current_state=arrays["current_state"], cost_map=arrays.get("cost_map"), **groups)


def validate_sample(sample: FeatureSample) -> None:
    """Check every array's dtype and rank, and that grouped arrays agree on their row count."""
    arrays = sample_arrays(sample)
    for name, arr in arrays.items():
        dtype, ndim = FIELD_SPECS[name]
        if not isinstance(arr, np.ndarray) or arr.dtype != dtype or arr.ndim != ndim:
            got = f"{getattr(arr, 'dtype', type(arr))}{getattr(arr, 'shape', '')}"
            raise ValueError(f"{sample.meta.token}: {name} should be {dtype} with {ndim} dims, got {got}")
    if arrays["current_state"].shape != (STATE_DIM,):
        raise ValueError(f"{sample.meta.token}: current_state should have shape ({STATE_DIM},)")
    for key, prefixes in _SHARED_FIRST_AXIS.items():
        rows = {n: a.shape[0] for n, a in arrays.items() if n.startswith(prefixes)}
        if len(set(rows.values())) > 1:
            raise ValueError(f"{sample.meta.token}: {key} arrays disagree on their row count: {rows}")
    a = sample.agents
    if a.position.shape[0] < 1 or a.category[0] != AgentCategory.EGO:
        raise ValueError(f"{sample.meta.token}: agents row 0 must be the ego")


# --------------------------------------------------------------------------------------------
# Batch containers (torch)
# --------------------------------------------------------------------------------------------

_B = TypeVar("_B")


class _TensorTree:
    """Mixin: ``.to(device)`` maps every tensor field (recursively) and keeps the rest."""

    def to(self: _B, device: Any, non_blocking: bool = False) -> _B:
        changes = {}
        for f in dataclasses.fields(self):  # type: ignore[arg-type]
            value = getattr(self, f.name)
            if hasattr(value, "to") and not isinstance(value, (str, bytes)):
                changes[f.name] = value.to(device, non_blocking=non_blocking)
        return dataclasses.replace(self, **changes)  # type: ignore[type-var]


@dataclass(frozen=True)
class AgentBatch(_TensorTree):
    """``AgentFeatures`` batched: (B, A, ...) tensors, float32 / bool / int64 for category.

    ``present`` (B, A) bool is True for real rows (row 0, the ego, is always present).
    """

    position: Any  # (B, A, T, 2)
    heading: Any  # (B, A, T)
    velocity: Any  # (B, A, T, 2)
    shape: Any  # (B, A, T, 2)
    category: Any  # (B, A) int64
    valid_mask: Any  # (B, A, T) bool
    target: Any  # (B, A, F, 3)
    present: Any  # (B, A) bool


@dataclass(frozen=True)
class MapBatch(_TensorTree):
    """``MapFeatures`` batched: (B, M, ...); enums as int64; ``present`` (B, M) bool."""

    point_position: Any  # (B, M, 3, P, 2)
    point_vector: Any  # (B, M, 3, P, 2)
    point_orientation: Any  # (B, M, 3, P)
    polygon_center: Any  # (B, M, 3)
    polygon_type: Any  # (B, M) int64
    polygon_on_route: Any  # (B, M) bool
    polygon_tl_status: Any  # (B, M) int64
    polygon_has_speed_limit: Any  # (B, M) bool
    polygon_speed_limit: Any  # (B, M)
    valid_mask: Any  # (B, M, P) bool
    polygon_id: Any  # (B, M) int64
    present: Any  # (B, M) bool


@dataclass(frozen=True)
class StaticBatch(_TensorTree):
    """``StaticFeatures`` batched: (B, S, ...); ``present`` (B, S) bool."""

    position: Any  # (B, S, 2)
    heading: Any  # (B, S)
    shape: Any  # (B, S, 2)
    category: Any  # (B, S) int64
    valid_mask: Any  # (B, S) bool
    present: Any  # (B, S) bool


@dataclass(frozen=True)
class ReferenceLineBatch(_TensorTree):
    """``ReferenceLineFeatures`` batched: (B, R, ...); ``present`` (B, R) bool."""

    position: Any  # (B, R, L, 2)
    vector: Any  # (B, R, L, 2)
    orientation: Any  # (B, R, L)
    valid_mask: Any  # (B, R, L) bool
    future_projection: Any  # (B, R, K, 2)
    present: Any  # (B, R) bool


@dataclass(frozen=True)
class CausalBatch(_TensorTree):
    """``CausalFeatures`` batched (agent axes padded like ``AgentBatch``, map like ``MapBatch``)."""

    leading_agent_mask: Any  # (B, A) bool
    leading_distance: Any  # (B, A)
    ego_care_red_light_mask: Any  # (B, M) bool
    interaction_label: Any  # (B, A) int64
    free_path_points: Any  # (B, Q, 3)
    free_path_valid_mask: Any  # (B, Q) bool


@dataclass(frozen=True)
class BatchMeta:
    """Per-sample identity in a batch: python lists of strings plus tensors for the labels."""

    token: list[str]
    log_name: list[str]
    scenario_type: list[str]
    split: list[str]
    type_id: Any  # (B,) int64
    dominant: Any  # (B,) bool
    origin: Any  # (B, 3) float64: origin_x, origin_y, origin_yaw (stays on the CPU)

    def to(self, device: Any, non_blocking: bool = False) -> "BatchMeta":
        return dataclasses.replace(
            self,
            type_id=self.type_id.to(device, non_blocking=non_blocking),
            dominant=self.dominant.to(device, non_blocking=non_blocking),
        )


@dataclass(frozen=True)
class FeatureBatch(_TensorTree):
    """A collated batch of ``FeatureSample``: torch tensors padded to the batch maxima.

    Attributes:
        meta: identity and labels.
        current_state: (B, 7) float32, ``StateIndex`` columns.
        agents, map, static_objects, reference_lines, causal: padded groups with ``present``.
        cost_map: (B, G, G) float32 or None when the cache was built without cost maps.
    """

    meta: BatchMeta
    current_state: Any
    agents: AgentBatch
    map: MapBatch
    static_objects: StaticBatch
    reference_lines: ReferenceLineBatch
    causal: CausalBatch
    cost_map: Optional[Any]

    @property
    def batch_size(self) -> int:
        return int(self.current_state.shape[0])
