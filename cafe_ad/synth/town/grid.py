"""The road layout of a town: junction nodes and two-way road edges, before any lane geometry.

A ``nodes_x`` x ``nodes_y`` grid of junctions (the perimeter is a ring road, so every lane has a
way on), rotated and placed at the site's UTM origin. Some blocks get a car park: the road edge
beside it is split by a driveway junction, and a driveway edge leads to a dead end in the car park.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np

from cafe_ad.synth.roadnet import Control
from cafe_ad.synth.town.config import TownConfig


class NodeKind(enum.IntEnum):
    JUNCTION = 0  # a grid crossing, T-junction or ring-road corner
    DRIVEWAY_JUNCTION = 1  # where a driveway leaves a road, mid-block
    DEAD_END = 2  # the driveway's end inside a car park (vehicles turn around)


class RoadClass(enum.IntEnum):
    LOCAL = 0
    ARTERIAL = 1
    DRIVEWAY = 2


@dataclass(frozen=True)
class Layout:
    """Nodes and edges of a town (struct of arrays; N nodes, E edges).

    Attributes:
        node_xy: (N, 2) float64 UTM metres.
        node_kind: (N,) int64 ``NodeKind``.
        node_control: (N,) int64 ``Control``.
        node_protected: (N,) bool, a signalised node with protected far-side turn phases.
        edge_nodes: (E, 2) int64 node indices (a, b); lanes run both ways.
        edge_class: (E,) int64 ``RoadClass``.
        edge_lanes: (E,) int64 lanes per direction.
        edge_speed_mps: (E,) float64 speed limit.
        edge_plain: (E,) bool, an unsplit grid road section (may carry mid-block areas).
        carparks: (C, 2) int64 (driveway edge, dead-end node) per car park.
        rotation_rad: grid rotation, counter-clockwise.
    """

    node_xy: np.ndarray
    node_kind: np.ndarray
    node_control: np.ndarray
    node_protected: np.ndarray
    edge_nodes: np.ndarray
    edge_class: np.ndarray
    edge_lanes: np.ndarray
    edge_speed_mps: np.ndarray
    edge_plain: np.ndarray
    carparks: np.ndarray
    rotation_rad: float

    def half_width(self, cfg: TownConfig) -> np.ndarray:
        """(E,) road half width (lanes per direction x lane width), metres."""
        return self.edge_lanes * cfg.lane_width_m


def _line_classes(n: int, cfg: TownConfig) -> np.ndarray:
    i = np.arange(n)
    return np.where(i % cfg.arterial_period == cfg.arterial_period // 2, RoadClass.ARTERIAL, RoadClass.LOCAL)


def build_layout(cfg: TownConfig, origin_xy: tuple[float, float], rng: np.random.Generator) -> Layout:
    """Draw a town's layout: grid spacing, rotation, road classes, speed limits, control, car parks."""
    nx, ny = cfg.nodes_x, cfg.nodes_y
    gx = np.concatenate([[0.0], np.cumsum(rng.uniform(*cfg.block_length_m, nx - 1))])
    gy = np.concatenate([[0.0], np.cumsum(rng.uniform(*cfg.block_length_m, ny - 1))])
    rot = float(np.deg2rad(rng.uniform(-cfg.max_rotation_deg, cfg.max_rotation_deg)))
    c, s = np.cos(rot), np.sin(rot)
    ix, iy = np.meshgrid(np.arange(nx), np.arange(ny), indexing="xy")
    local = np.stack([gx[ix.ravel()], gy[iy.ravel()]], axis=1)  # node k = iy * nx + ix
    node_xy = np.asarray(origin_xy) + local @ np.array([[c, s], [-s, c]])

    row_class, col_class = _line_classes(ny, cfg), _line_classes(nx, cfg)
    speeds = {RoadClass.ARTERIAL: cfg.arterial_speed_limits_mps, RoadClass.LOCAL: cfg.local_speed_limits_mps}
    row_speed = np.array([rng.choice(speeds[RoadClass(k)]) for k in row_class])
    col_speed = np.array([rng.choice(speeds[RoadClass(k)]) for k in col_class])

    # Horizontal edges (along x, grid row j) then vertical ones (along y, grid column i).
    h = [(j * nx + i, j * nx + i + 1, row_class[j], row_speed[j]) for j in range(ny) for i in range(nx - 1)]
    v = [(j * nx + i, (j + 1) * nx + i, col_class[i], col_speed[i]) for i in range(nx) for j in range(ny - 1)]
    edges = h + v
    edge_nodes = np.array([(a, b) for a, b, _, _ in edges], np.int64)
    edge_class = np.array([k for _, _, k, _ in edges], np.int64)
    edge_speed = np.array([sp for _, _, _, sp in edges], np.float64)

    control, protected = _draw_control(edge_nodes, edge_class, len(node_xy), cfg, rng)
    grid = Layout(
        node_xy,
        np.full(len(node_xy), NodeKind.JUNCTION, np.int64),
        control,
        protected,
        edge_nodes,
        edge_class,
        np.where(edge_class == RoadClass.ARTERIAL, cfg.arterial_lanes, cfg.local_lanes),
        edge_speed,
        np.ones(len(edges), bool),
        np.zeros((0, 2), np.int64),
        rot,
    )
    return _add_carparks(grid, nx, ny, cfg, rng)


def _draw_control(edge_nodes, edge_class, n_nodes, cfg: TownConfig, rng):
    degree = np.bincount(edge_nodes.ravel(), minlength=n_nodes)
    arterial_deg = np.bincount(edge_nodes[edge_class == RoadClass.ARTERIAL].ravel(), minlength=n_nodes)
    u = rng.uniform(size=n_nodes)
    drawn = np.where(
        u < cfg.signal_share,
        Control.TRAFFIC_LIGHT,
        np.where(u < cfg.signal_share + cfg.stop_sign_share, Control.STOP_SIGN, Control.NONE),
    )
    # Two arterials crossing = four arterial legs.
    both_arterial = (arterial_deg >= 4) & cfg.arterial_crossings_signalised
    control = np.where(both_arterial, Control.TRAFFIC_LIGHT, drawn)
    control = np.where(degree >= 3, control, Control.NONE).astype(np.int64)  # ring corners
    protected = (control == Control.TRAFFIC_LIGHT) & (rng.uniform(size=n_nodes) < cfg.protected_turn_share)
    return control, protected


def _add_carparks(grid: Layout, nx: int, ny: int, cfg: TownConfig, rng) -> Layout:
    """Split one side of some blocks with a driveway junction leading to a car-park dead end."""
    edge_index = {tuple(e): k for k, e in enumerate(grid.edge_nodes.tolist())}
    used: set[int] = set()
    picks: list[tuple[int, int]] = []  # (edge, sign of the block side: +1 left of a->b)
    for j in range(ny - 1):
        for i in range(nx - 1):
            if rng.uniform() >= cfg.carpark_share:
                continue
            k0, k1, k2, k3 = j * nx + i, j * nx + i + 1, (j + 1) * nx + i + 1, (j + 1) * nx + i
            # the block's sides as edges, with the side of the edge the block lies on
            sides = [
                (edge_index[(k0, k1)], 1),
                (edge_index[(k1, k2)], 1),
                (edge_index[(k3, k2)], -1),
                (edge_index[(k0, k3)], -1),
            ]
            free = [sd for sd in sides if sd[0] not in used]
            if not free:
                continue
            e, side = free[rng.integers(len(free))]
            used.add(e)
            picks.append((e, side))

    node_xy, kind = list(grid.node_xy), list(grid.node_kind)
    control, protected = list(grid.node_control), list(grid.node_protected)
    en, ec, el = list(map(tuple, grid.edge_nodes)), list(grid.edge_class), list(grid.edge_lanes)
    es, plain = list(grid.edge_speed_mps), list(grid.edge_plain)
    carparks = []
    for e, side in sorted(picks):
        a, b = en[e]
        pa, pb = grid.node_xy[a], grid.node_xy[b]
        u = (pb - pa) / np.linalg.norm(pb - pa)
        normal = side * np.array([-u[1], u[0]])
        m = len(node_xy)
        node_xy.append(0.5 * (pa + pb))
        dead = m + 1
        depth = el[e] * cfg.lane_width_m + cfg.driveway_length_m + 0.5 * cfg.carpark_size_m[1]
        node_xy.append(node_xy[m] + depth * normal)
        kind += [NodeKind.DRIVEWAY_JUNCTION, NodeKind.DEAD_END]
        control += [Control.NONE, Control.NONE]
        protected += [False, False]
        en[e], plain[e] = (a, m), False
        for ends, road_class, lanes, speed in (
            ((m, b), ec[e], el[e], es[e]),
            ((m, dead), RoadClass.DRIVEWAY, 1, cfg.driveway_speed_limit_mps),
        ):
            en.append(ends)
            ec.append(road_class)
            el.append(lanes)
            es.append(speed)
            plain.append(False)
        carparks.append((len(en) - 1, dead))
    return Layout(
        np.array(node_xy),
        np.array(kind, np.int64),
        np.array(control, np.int64),
        np.array(protected, bool),
        np.array(en, np.int64),
        np.array(ec, np.int64),
        np.array(el, np.int64),
        np.array(es, np.float64),
        np.array(plain, bool),
        np.array(carparks, np.int64).reshape(-1, 2),
        grid.rotation_rad,
    )
