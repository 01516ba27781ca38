"""A tiny hand-built RoadNetwork for traffic tests: lane A -> connector C -> lane B along +x,
through one intersection (signalised or all-way stop), with a crosswalk across lane B."""

from __future__ import annotations

import numpy as np
import shapely

from cafe_ad.synth.roadnet import Area, Control, Intersection, Lane, RoadNetwork, SignalPlan

HALF_W = 1.75


def _lane(fid, x0, x1, *, conn=False, succ=(), pred=(), inter=None, group=None, rb=0):
    x = np.arange(x0, x1 + 1e-9, 1.0)
    cl = np.stack([x, np.zeros_like(x)], 1)
    return Lane(
        fid,
        conn,
        cl,
        cl + [0, HALF_W],
        cl - [0, HALF_W],
        12.0,
        rb,
        0,
        None,
        None,
        tuple(succ),
        tuple(pred),
        intersection_id=inter,
        signal_group=group,
    )


def toy_network(control: Control, plan: SignalPlan | None = None, crosswalk_x: float | None = None) -> RoadNetwork:
    lanes = {
        1: _lane(1, 0.0, 150.0, succ=(3,), rb=10),
        3: _lane(
            3,
            150.0,
            170.0,
            conn=True,
            succ=(2,),
            pred=(1,),
            inter=100,
            rb=30,
            group=0 if control == Control.TRAFFIC_LIGHT else None,
        ),
        2: _lane(2, 170.0, 400.0, pred=(3,), rb=20),
    }
    inter = {100: Intersection(100, shapely.box(150, -5, 170, 5), control, plan)}
    areas = {}
    if crosswalk_x is not None:
        areas["crosswalk"] = [Area(200, shapely.box(crosswalk_x, -8.0, crosswalk_x + 4.0, 8.0), "crosswalk")]
    return RoadNetwork(
        "us-nv-las-vegas-strip",
        32611,
        False,
        lanes,
        {10: (1,), 30: (3,), 20: (2,)},
        {10: (30,), 30: (20,)},
        inter,
        areas,
    )
