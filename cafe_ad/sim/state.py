"""Typed containers of the closed-loop simulator: ego states, observations, lights, trajectories.

All coordinates are global (the map's UTM frame), float64 metres / radians; headings are CCW from
+x. Ego poses are the Pacifica's **rear axle** (as in every nuPlan log); velocities and
accelerations of the ego are in the ego-local rear-axle frame (x forward, y left), as the devkit's
``DynamicCarState.rear_axle_velocity_2d``. Times are int64 microseconds (log timestamps) unless a
name ends in ``_s``.

Contract between ``cafe_ad.sim`` (writes), ``cafe_ad.sim.planners`` and ``cafe_ad.sim.metrics``
(read). Keep it stable.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace
from typing import Optional, Sequence

import numpy as np

from cafe_ad.constants import US_PER_S
from cafe_ad.geometry import box_corners, corner_polygons, wrap_angle
from cafe_ad.nuplan.schema import AGENT_TYPES, TrackedObjectType, TrafficLightStatusType
from cafe_ad.nuplan.vehicle import PACIFICA, VehicleParameters


@dataclass(frozen=True)
class EgoStateArray:
    """Ego states, struct-of-arrays; every field has the same shape S (usually (N,) over time, or
    (B, N) for a batch of simulated proposals).

    Attributes:
        time_us: int64, timestamp, µs.
        x, y: float64, rear-axle position, global m.
        heading: float64, rear-axle heading, rad in [-pi, pi).
        vx, vy: float64, rear-axle velocity, ego-local m/s (vy is 0 for simulated states).
        ax, ay: float64, rear-axle acceleration, ego-local m/s² (ay is 0 for simulated states).
        steering_angle: float64, front tire steering angle, rad (0 for logged states: the devkit's
            ego queries build every logged state with tire_steering_angle=0).
        steering_rate: float64, rad/s.
        yaw_rate: float64, heading rate, rad/s (0 for logged states: the queries do not read it).
        yaw_accel: float64, heading acceleration, rad/s² (needed for the centre acceleration).
    """

    time_us: np.ndarray
    x: np.ndarray
    y: np.ndarray
    heading: np.ndarray
    vx: np.ndarray
    vy: np.ndarray
    ax: np.ndarray
    ay: np.ndarray
    steering_angle: np.ndarray
    steering_rate: np.ndarray
    yaw_rate: np.ndarray
    yaw_accel: np.ndarray

    def __post_init__(self) -> None:
        shapes = {f.name: np.shape(getattr(self, f.name)) for f in fields(self)}
        if len(set(shapes.values())) > 1:
            raise ValueError(f"EgoStateArray: fields differ in shape: {shapes}")

    # -- construction --------------------------------------------------------------------------
    @classmethod
    def build(
        cls,
        time_us,
        x,
        y,
        heading,
        vx,
        vy=0.0,
        ax=0.0,
        ay=0.0,
        steering_angle=0.0,
        steering_rate=0.0,
        yaw_rate=0.0,
        yaw_accel=0.0,
    ) -> "EgoStateArray":
        """Broadcast the inputs to one shape (scalars allowed) and cast to the documented dtypes."""
        arrays = np.broadcast_arrays(
            *(
                np.asarray(a, dtype=np.float64)
                for a in (x, y, heading, vx, vy, ax, ay, steering_angle, steering_rate, yaw_rate, yaw_accel)
            )
        )
        t = np.broadcast_to(np.asarray(time_us, dtype=np.int64), arrays[0].shape).copy()
        return cls(t, *(a.copy() for a in arrays))

    @classmethod
    def concat(cls, parts: Sequence["EgoStateArray"], axis: int = 0) -> "EgoStateArray":
        """Concatenate along ``axis`` (0-d parts are treated as length 1)."""
        return cls(
            *(np.concatenate([np.atleast_1d(getattr(p, f.name)) for p in parts], axis=axis) for f in fields(cls))
        )

    def __len__(self) -> int:
        return len(self.x)

    def __getitem__(self, index) -> "EgoStateArray":
        """Index every field (int, slice, mask or index array)."""
        return EgoStateArray(*(np.asarray(getattr(self, f.name))[index] for f in fields(self)))

    @property
    def shape(self) -> tuple[int, ...]:
        return np.shape(self.x)

    def with_(self, **changes) -> "EgoStateArray":
        return replace(self, **changes)

    # -- derived quantities --------------------------------------------------------------------
    @property
    def time_s(self) -> np.ndarray:
        return np.asarray(self.time_us, dtype=np.float64) / US_PER_S

    @property
    def speed(self) -> np.ndarray:
        """|rear-axle velocity|, m/s."""
        return np.hypot(self.vx, self.vy)

    def center(self, vehicle: VehicleParameters = PACIFICA) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Box-centre pose (x, y, heading): the rear axle moved ``rear_axle_to_center`` forward."""
        d = vehicle.rear_axle_to_center
        return self.x + d * np.cos(self.heading), self.y + d * np.sin(self.heading), np.asarray(self.heading)

    def center_velocity(self, vehicle: VehicleParameters = PACIFICA) -> tuple[np.ndarray, np.ndarray]:
        """Box-centre velocity, ego-local m/s: v + ω × r with r = (d, 0) (devkit get_velocity_shifted)."""
        return np.asarray(self.vx, dtype=np.float64), self.vy + vehicle.rear_axle_to_center * self.yaw_rate

    def center_acceleration(self, vehicle: VehicleParameters = PACIFICA) -> tuple[np.ndarray, np.ndarray]:
        """Box-centre acceleration, ego-local m/s², as the devkit's ``get_acceleration_shifted``:
        it adds d·(ω² + α) to the **x** component only (closed-loop pitfall 1: the simulated
        lateral acceleration stays 0)."""
        d = vehicle.rear_axle_to_center
        return self.ax + d * (self.yaw_rate**2 + self.yaw_accel), np.asarray(self.ay, dtype=np.float64)

    def corners(self, vehicle: VehicleParameters = PACIFICA) -> np.ndarray:
        """(*S, 4, 2) footprint corners in ``cafe_ad.geometry.Corner`` order."""
        return box_corners(self.x, self.y, self.heading, vehicle.front_length, vehicle.rear_length, vehicle.half_width)

    def footprints(self, vehicle: VehicleParameters = PACIFICA) -> np.ndarray:
        """(*S,) shapely Polygons of the ego box."""
        return corner_polygons(self.corners(vehicle))


@dataclass(frozen=True)
class Observation:
    """Tracked objects at one frame, struct-of-arrays over M objects.

    Attributes:
        time_us: int, the frame's timestamp, µs.
        track_token: (M,) object str, stable track id (IDM agents keep their log track token).
        category: (M,) int8, ``TrackedObjectType``.
        x, y: (M,) float64, box centre, global m. heading: (M,) float64, box yaw, rad.
        length, width, height: (M,) float64, box size, m.
        vx, vy: (M,) float64, velocity, global m/s (0 for static objects).
    """

    time_us: int
    track_token: np.ndarray
    category: np.ndarray
    x: np.ndarray
    y: np.ndarray
    heading: np.ndarray
    length: np.ndarray
    width: np.ndarray
    height: np.ndarray
    vx: np.ndarray
    vy: np.ndarray

    def __post_init__(self) -> None:
        lengths = {f.name: len(getattr(self, f.name)) for f in fields(self) if f.name != "time_us"}
        if len(set(lengths.values())) > 1:
            raise ValueError(f"Observation: fields differ in length: {lengths}")

    @classmethod
    def empty(cls, time_us: int) -> "Observation":
        f = np.zeros(0)
        return cls(int(time_us), np.zeros(0, dtype=object), np.zeros(0, dtype=np.int8), f, f, f, f, f, f, f, f)

    def __len__(self) -> int:
        return len(self.track_token)

    def select(self, mask_or_index: np.ndarray) -> "Observation":
        """The subset of objects at a boolean mask or index array (order kept)."""
        return Observation(
            self.time_us, *(getattr(self, f.name)[mask_or_index] for f in fields(self) if f.name != "time_us")
        )

    @property
    def is_agent(self) -> np.ndarray:
        """(M,) bool: VEHICLE, PEDESTRIAN or BICYCLE (devkit ``Agent``); the rest are static objects."""
        return np.isin(self.category, [int(t) for t in AGENT_TYPES])

    def of_type(self, *types: TrackedObjectType) -> np.ndarray:
        """(M,) bool mask of the given types."""
        return np.isin(self.category, [int(t) for t in types])

    @property
    def speed(self) -> np.ndarray:
        return np.hypot(self.vx, self.vy)

    def corners(self) -> np.ndarray:
        """(M, 4, 2) box corners in ``cafe_ad.geometry.Corner`` order."""
        half = 0.5 * self.length
        return box_corners(self.x, self.y, self.heading, half, half, 0.5 * self.width)

    def polygons(self) -> np.ndarray:
        """(M,) shapely Polygons of the boxes."""
        return corner_polygons(self.corners())


@dataclass(frozen=True)
class TrafficLightFrame:
    """Traffic-light statuses at one frame (from the log).

    Attributes:
        time_us: int, the frame's timestamp, µs.
        lane_connector_id: (L,) object str, map lane-connector ids (GPKG ``lane_connectors`` fid).
        status: (L,) int8, ``TrafficLightStatusType`` (GREEN 0, YELLOW 1, RED 2, UNKNOWN 3).
    """

    time_us: int
    lane_connector_id: np.ndarray
    status: np.ndarray

    def __post_init__(self) -> None:
        if len(self.lane_connector_id) != len(self.status):
            raise ValueError("TrafficLightFrame: lane_connector_id and status differ in length")

    @classmethod
    def empty(cls, time_us: int) -> "TrafficLightFrame":
        return cls(int(time_us), np.zeros(0, dtype=object), np.zeros(0, dtype=np.int8))

    def __len__(self) -> int:
        return len(self.status)

    def ids_with(self, status: TrafficLightStatusType) -> frozenset[str]:
        """Connector ids whose light has ``status``."""
        return frozenset(self.lane_connector_id[self.status == int(status)].tolist())

    @property
    def red(self) -> frozenset[str]:
        return self.ids_with(TrafficLightStatusType.RED)

    @property
    def green(self) -> frozenset[str]:
        return self.ids_with(TrafficLightStatusType.GREEN)


@dataclass(frozen=True)
class Trajectory:
    """A planner's output: rear-axle poses in GLOBAL coordinates over K future times.

    Attributes:
        time_s: (K,) float64, strictly increasing, seconds relative to the iteration at which the
            planner was called (0 = now; the first pose should be the current one, as the devkit's
            trajectories start at the current time). Planners normally use 0.1 s steps.
        x, y: (K,) float64, rear-axle position, global m. heading: (K,) float64, rad.
        velocity: (K,) float64 longitudinal speed m/s, or None. The two-stage controller ignores
            it (it fits speeds to the poses, closed-loop §3); kept for planners and metrics.
    """

    time_s: np.ndarray
    x: np.ndarray
    y: np.ndarray
    heading: np.ndarray
    velocity: Optional[np.ndarray] = None

    def __post_init__(self) -> None:
        n = len(self.time_s)
        for name in ("x", "y", "heading") + (("velocity",) if self.velocity is not None else ()):
            if len(getattr(self, name)) != n:
                raise ValueError(f"Trajectory: '{name}' has {len(getattr(self, name))} entries, time_s has {n}")
        if n < 2:
            raise ValueError(f"Trajectory: needs at least 2 poses, got {n}")
        if not np.all(np.diff(self.time_s) > 0):
            raise ValueError("Trajectory: time_s must be strictly increasing")
        if not all(np.all(np.isfinite(getattr(self, k))) for k in ("time_s", "x", "y", "heading")):
            raise ValueError("Trajectory: non-finite time or pose")

    @classmethod
    def from_arrays(cls, time_s, x, y, heading, velocity=None) -> "Trajectory":
        as64 = lambda a: np.array(a, dtype=np.float64).reshape(-1)  # noqa: E731
        return cls(as64(time_s), as64(x), as64(y), as64(heading), None if velocity is None else as64(velocity))

    def __len__(self) -> int:
        return len(self.time_s)

    @property
    def duration_s(self) -> float:
        return float(self.time_s[-1] - self.time_s[0])

    def interpolate(self, t_s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Poses at relative times ``t_s`` (clamped to the ends); heading interpolated unwrapped."""
        t = np.asarray(t_s, dtype=np.float64)
        heading = np.unwrap(self.heading)
        return (
            np.interp(t, self.time_s, self.x),
            np.interp(t, self.time_s, self.y),
            wrap_angle(np.interp(t, self.time_s, heading)),
        )
