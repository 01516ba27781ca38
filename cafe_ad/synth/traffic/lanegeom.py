"""Every lane of a town packed into flat arrays, for vectorized (lane, s) -> pose lookups.

Agents are positioned by a lane *index* (row of this table, not the fid) and an arclength ``s``
along its centerline; ``pose`` turns thousands of (lane, s) pairs into (x, y, heading) with one
``searchsorted``. All lanes share one key axis: ``key = base[lane] + s`` with a gap between lanes.
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass

import numpy as np
import shapely

from cafe_ad.synth.roadnet import Control, RoadNetwork, Turn

NONE = -1  # "no lane" in index arrays
_KEY_GAP_M = 1.0  # spacing between lanes on the shared key axis (any positive value works)
MAX_SUCCESSORS = 6


@dataclass(frozen=True)
class LaneTable:
    """All lanes and connectors of a network, indexed 0..L-1 in ascending fid order.

    Per lane (L,): ``ids`` int64 fid, ``length`` m, ``speed_limit`` m/s, ``is_connector`` bool,
    ``roadblock`` int64 fid, ``left``/``right`` neighbour index (NONE), ``turn`` int8 Turn,
    ``control`` int8 Control of the connector's intersection (NONE for lanes),
    ``signal`` bool connector has a traffic light, ``half_width`` m, ``is_outer`` bool (no
    neighbour on the curb side), ``succ`` (L, MAX_SUCCESSORS) successor indices padded NONE,
    ``pred_count`` (L,) int, ``base`` key offset.
    Points (P,): ``pts`` (P, 2) centerline vertices of all lanes, ``key`` their key values,
    ``hdg`` unwrapped vertex headings; ``first``/``last`` (L,) first and last vertex index.
    ``curb_sign``: +1 if the curb is on the left (left-hand traffic), -1 otherwise.
    """

    ids: np.ndarray
    length: np.ndarray
    speed_limit: np.ndarray
    is_connector: np.ndarray
    roadblock: np.ndarray
    left: np.ndarray
    right: np.ndarray
    turn: np.ndarray
    control: np.ndarray
    signal: np.ndarray
    half_width: np.ndarray
    is_outer: np.ndarray
    succ: np.ndarray
    pred_count: np.ndarray
    base: np.ndarray
    pts: np.ndarray
    key: np.ndarray
    hdg: np.ndarray
    first: np.ndarray
    last: np.ndarray
    curb_sign: float

    @classmethod
    def from_network(cls, net: RoadNetwork) -> "LaneTable":
        ids = np.array(sorted(net.lanes), dtype=np.int64)
        index = {int(fid): i for i, fid in enumerate(ids)}
        lanes = [net.lanes[int(f)] for f in ids]
        n = len(lanes)
        pts, keys, hdgs, first, last = [], [], [], np.zeros(n, np.int64), np.zeros(n, np.int64)
        length, base = np.zeros(n), np.zeros(n)
        offset, cursor = 0.0, 0
        for i, lane in enumerate(lanes):
            xy = np.asarray(lane.centerline, dtype=np.float64)
            d = np.diff(xy, axis=0)
            seg = np.hypot(d[:, 0], d[:, 1])
            s = np.concatenate([[0.0], np.cumsum(seg)])
            h = np.unwrap(np.arctan2(d[:, 1], d[:, 0]))
            # vertex headings: mean of the adjacent segments (smooth box yaw along curves)
            vh = np.concatenate([[h[0]], 0.5 * (h[:-1] + h[1:]), [h[-1]]])
            length[i], base[i] = s[-1], offset
            pts.append(xy), keys.append(offset + s), hdgs.append(vh)
            first[i], last[i] = cursor, cursor + len(xy) - 1
            cursor += len(xy)
            offset += s[-1] + _KEY_GAP_M
        succ = np.full((n, MAX_SUCCESSORS), NONE, np.int64)
        pred_count = np.zeros(n, np.int64)
        for i, lane in enumerate(lanes):
            nxt = [index[s] for s in lane.successors if s in index][:MAX_SUCCESSORS]
            succ[i, : len(nxt)] = nxt
            pred_count[i] = len(lane.predecessors)

        def nb(v):
            return index.get(v, NONE) if v is not None else NONE

        left = np.array([nb(l.left_neighbor) for l in lanes], np.int64)
        right = np.array([nb(l.right_neighbor) for l in lanes], np.int64)
        control = np.array(
            [
                int(net.intersections[l.intersection_id].control)
                if l.is_connector and l.intersection_id in net.intersections
                else NONE
                for l in lanes
            ],
            np.int64,
        )
        signal = np.array(
            [l.signal_group is not None and c == Control.TRAFFIC_LIGHT for l, c in zip(lanes, control)], bool
        )
        half_width = np.array(
            [0.5 * float(np.median(np.hypot(*(l.left_boundary[[0, -1]] - l.right_boundary[[0, -1]]).T))) for l in lanes]
        )
        curb_sign = 1.0 if net.left_hand_traffic else -1.0
        curb_nb = left if net.left_hand_traffic else right
        return cls(
            ids=ids,
            length=length,
            speed_limit=np.array([l.speed_limit_mps for l in lanes]),
            is_connector=np.array([l.is_connector for l in lanes], bool),
            roadblock=np.array([l.roadblock_id for l in lanes], np.int64),
            left=left,
            right=right,
            turn=np.array([int(l.turn) for l in lanes], np.int8),
            control=control,
            signal=signal,
            half_width=half_width,
            is_outer=(curb_nb == NONE) & ~np.array([l.is_connector for l in lanes]),
            succ=succ,
            pred_count=pred_count,
            base=base,
            pts=np.concatenate(pts),
            key=np.concatenate(keys),
            hdg=np.concatenate(hdgs),
            first=first,
            last=last,
            curb_sign=curb_sign,
        )

    @property
    def num_lanes(self) -> int:
        return int(self.ids.shape[0])

    def index_of(self, fids: np.ndarray) -> np.ndarray:
        """Lane fids -> row indices (fids must exist)."""
        return np.searchsorted(self.ids, np.asarray(fids, dtype=np.int64))

    def pose(
        self, lane: np.ndarray, s: np.ndarray, lateral: np.ndarray | float = 0.0
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(x, y, heading) at arclength ``s`` along lanes ``lane`` (indices), shifted ``lateral``
        metres to the left of the driving direction; any equal shapes, s clamped to the lane."""
        lane = np.asarray(lane, dtype=np.int64)
        s = np.clip(np.asarray(s, dtype=np.float64), 0.0, self.length[lane])
        k = self.base[lane] + s
        i = np.clip(np.searchsorted(self.key, k, side="right") - 1, self.first[lane], self.last[lane] - 1)
        t = (k - self.key[i]) / np.maximum(self.key[i + 1] - self.key[i], 1e-9)
        p0, p1 = self.pts[i], self.pts[i + 1]
        x = p0[..., 0] + t * (p1[..., 0] - p0[..., 0])
        y = p0[..., 1] + t * (p1[..., 1] - p0[..., 1])
        h = self.hdg[i] + t * (self.hdg[i + 1] - self.hdg[i])
        lat = np.asarray(lateral, dtype=np.float64)
        x, y = x - lat * np.sin(h), y + lat * np.cos(h)
        return x, y, np.angle(np.exp(1j * h))

    def centerline(self, lane: int) -> np.ndarray:
        """(n, 2) centerline of lane index ``lane``."""
        return self.pts[self.first[lane] : self.last[lane] + 1]

    def near_lanes(self, xy: np.ndarray, radius: float) -> np.ndarray:
        """Sorted indices of lanes with a vertex within ``radius`` of point ``xy``."""
        d2 = (self.pts[:, 0] - xy[0]) ** 2 + (self.pts[:, 1] - xy[1]) ** 2
        hit = np.flatnonzero(d2 < radius * radius)
        owner = np.searchsorted(self.first, hit, side="right") - 1
        return np.unique(owner)

    def sibling_or_crossing(self, conflict_distance_m: float) -> np.ndarray:
        """(L, L) bool conflict matrix of connectors: in one intersection and their centerlines
        pass closer than ``conflict_distance_m`` (crossing, merging or diverging), never self."""
        conn = np.flatnonzero(self.is_connector)
        out = np.zeros((self.num_lanes, self.num_lanes), bool)
        lines = np.array([shapely.LineString(self.centerline(int(c))) for c in conn], dtype=object)
        if not len(conn):
            return out
        tree = shapely.STRtree(lines)
        a, b = tree.query(lines, predicate="dwithin", distance=conflict_distance_m)
        keep = a != b
        out[conn[a[keep]], conn[b[keep]]] = True
        return out

    def swept_area(self, lane: int, box_length_m: float, box_width_m: float, spacing_m: float = 1.0):
        """The area a ``box_length_m`` x ``box_width_m`` box centred on the centerline covers driving
        it (a pose every ``spacing_m``), as one shapely geometry."""
        s = np.append(np.arange(0.0, self.length[lane], spacing_m), self.length[lane])
        x, y, h = self.pose(np.full(len(s), lane), s)
        u, n = np.stack([np.cos(h), np.sin(h)], -1), np.stack([-np.sin(h), np.cos(h)], -1)
        xy = np.stack([x, y], -1)
        hl, hw = 0.5 * box_length_m, 0.5 * box_width_m
        corners = np.stack([xy + a * hl * u + b * hw * n for a, b in ((1, 1), (1, -1), (-1, -1), (-1, 1))], 1)
        return shapely.union_all(shapely.polygons(corners))

    def swept_conflicts(self, box_m: tuple[float, float], other_box_m: tuple[float, float] | None = None) -> np.ndarray:
        """(L, L) bool, [a, b]: connector a driven by a ``box_m`` (length, width) box and connector b
        by an ``other_box_m`` one (default the same) overlap somewhere, never a == b. Catches what the
        centerline distance misses: a left and a right turn whose centerlines stay 3.5 m apart still
        touch corners where their headings differ (and a bus's rear swings out further)."""
        conn = np.flatnonzero(self.is_connector)
        out = np.zeros((self.num_lanes, self.num_lanes), bool)
        if not len(conn):
            return out
        mine = np.array([self.swept_area(int(c), *box_m) for c in conn], dtype=object)
        theirs = (
            mine
            if other_box_m is None
            else np.array([self.swept_area(int(c), *other_box_m) for c in conn], dtype=object)
        )
        b, a = shapely.STRtree(theirs).query(mine, predicate="intersects")
        keep = a != b
        out[conn[b[keep]], conn[a[keep]]] = True
        return out


def turn_choice(table: LaneTable, succ: np.ndarray, weights: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Pick one successor per row: ``succ`` (M, S) indices (NONE padded), Turn ``weights`` (4,),
    uniforms ``u`` (M,). Rows without successors give NONE."""
    valid = succ != NONE
    w = np.where(valid, weights[np.clip(table.turn[np.where(valid, succ, 0)], 0, len(Turn) - 1)], 0.0)
    # a row whose successors all have zero weight still moves on (uniform among them)
    w = np.where((w.sum(1, keepdims=True) <= 0) & valid, 1.0, w)
    tot = w.sum(1, keepdims=True)
    cdf = np.cumsum(w, axis=1) / np.where(tot > 0, tot, 1.0)
    pick = np.minimum((cdf < u[:, None]).sum(1), succ.shape[1] - 1)
    out = succ[np.arange(len(succ)), pick]
    return np.where(tot[:, 0] > 0, out, NONE)


def nearest_lane_path(table: LaneTable, start: int, targets: np.ndarray, max_length_m: float) -> list[int] | None:
    """Shortest lane path (by centerline length, over successors) from lane index ``start`` to the
    nearest lane of the bool mask ``targets`` (L,), ``start`` excluded as a target; None when no
    target lies within ``max_length_m``. Returns the indices from ``start`` to the target."""
    dist, prev = {start: 0.0}, {}
    heap = [(0.0, start)]
    while heap:
        d, lane = heapq.heappop(heap)
        if d > dist[lane] or d > max_length_m:
            continue
        if lane != start and targets[lane]:
            path = [lane]
            while path[-1] != start:
                path.append(prev[path[-1]])
            return path[::-1]
        for nxt in table.succ[lane][table.succ[lane] != NONE]:
            nd = d + float(table.length[lane])
            if nd < dist.get(int(nxt), np.inf):
                dist[int(nxt)], prev[int(nxt)] = nd, lane
                heapq.heappush(heap, (nd, int(nxt)))
    return None


def arterial_lanes(table: LaneTable) -> np.ndarray:
    """(L,) bool: lanes of multi-lane roadblocks (the town's arterials), and the connectors into them."""
    multi = ~table.is_connector & ((table.left != NONE) | (table.right != NONE))
    into = (table.succ != NONE) & multi[np.maximum(table.succ, 0)]
    return multi | (table.is_connector & into.any(axis=1))
