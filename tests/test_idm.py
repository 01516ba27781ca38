"""The one IDM law (cafe_ad/idm.py): the devkit's explicit-Euler step, by hand-computed values."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cafe_ad.idm import devkit_law, idm_acceleration, idm_step
from cafe_ad.synth.traffic.idm import idm_accel
from tests.sim.planner_world import planner_cfg


def _planner_law():
    """The IDM planner's law of params.yaml: s0 1 m, T 1.5 s, a 1, b 3 m/s^2, delta 4 (devkit)."""
    return planner_cfg().idm.idm.law()


def test_law_free_road_and_close_gap():
    law = _planner_law()
    assert idm_acceleration(0.0, 10.0, 1e6, 0.0, law) == pytest.approx(1.0)
    assert idm_acceleration(10.0, 10.0, 1e6, 0.0, law) == pytest.approx(0.0, abs=1e-6)
    assert idm_acceleration(10.0, 10.0, 5.0, 0.0, law) < -3.0  # too close: brakes beyond b
    _, v, a = idm_step(0.0, 10.0, 10.0, 5.0, 0.0, 0.5, law)
    assert a == pytest.approx(-3.0) and v == pytest.approx(8.5)
    _, v, _ = idm_step(0.0, 0.5, 10.0, 1.0, 0.0, 0.5, law)
    assert v == 0.0  # clip_negative_speed


@settings(max_examples=50, deadline=None)
@given(v=st.floats(0.0, 20.0), gap=st.floats(0.5, 200.0), lead=st.floats(0.0, 20.0))
def test_law_monotone_in_gap(v, gap, lead):
    law = _planner_law()
    assert idm_acceleration(v, 10.0, gap + 1.0, lead, law) >= idm_acceleration(v, 10.0, gap, lead, law) - 1e-12


def test_one_step_advances_with_the_speed_before_the_update():
    """Devkit IDMPolicy: progress += v dt with the old speed, then v += clip(a) dt.

    From v = 8 m/s on a free road (gap 1e6), v0 = 10, dt = 0.5: a = 1 - (8/10)^4 = 0.5904 (unclipped),
    so progress = 0 + 8 * 0.5 = 4.0 m (not 8.2952 * 0.5 = 4.1476 m) and v = 8 + 0.2952 = 8.2952 m/s."""
    progress, v, a = idm_step(0.0, 8.0, 10.0, 1e6, 0.0, 0.5, _planner_law())
    assert a == pytest.approx(0.5904, abs=1e-9)
    assert progress == pytest.approx(4.0, abs=1e-12)
    assert v == pytest.approx(8.2952, abs=1e-9)


def test_ego_behind_stopped_lead_stops_where_the_devkit_does():
    """10 m/s, 20 m behind a stopped lead, dt 0.5 s: s*/s stays > 2 all the way down, so every step
    brakes at the clip b = 3 (v: 10, 8.5, 7, 5.5, 4, 2.5, 1, 0) and the devkit's ego stops after
    0.5 * (10 + 8.5 + 7 + 5.5 + 4 + 2.5 + 1) = 19.25 m, 0.75 m behind the lead (the new-speed
    rule would stop after 14.25 m)."""
    law = _planner_law()
    progress, v, lead_at = 0.0, 10.0, 20.0
    for _ in range(12):
        moving = v > 0.0
        progress, v, a = idm_step(progress, v, 10.0, lead_at - progress, 0.0, 0.5, law)
        if moving:
            assert a == pytest.approx(-3.0)
    assert v == 0.0
    assert progress == pytest.approx(19.25, abs=1e-12)


def test_devkit_and_treiber_forms_differ_only_where_the_interaction_term_is_negative():
    """s* = s0 + vT + v dv / (2 sqrt(ab)) in the devkit; the synthetic traffic clamps the last two
    terms at 0 (Treiber): a faster lead (dv < 0) gives the same value only while vT + v dv/.. >= 0."""
    devkit = devkit_law(2.0, 1.4, 1.4, 2.0, 4.0, True)
    v, v0, gap = np.array([5.0, 1.0]), 10.0, 30.0
    lead = np.array([6.0, 20.0])  # vT + v dv/(2 sqrt(2.8)): 7 - 1.494 > 0 ; 1.4 - 5.678 < 0
    synth = idm_accel(
        v, v0, gap, lead, max_accel=1.4, comfort_decel=2.0, min_gap=2.0, headway=1.4, delta=4.0, max_decel=6.0
    )
    dev = idm_acceleration(v, v0, gap, lead, devkit)
    assert synth[0] == pytest.approx(dev[0], abs=1e-12)
    # clamped: s* = s0 = 2 -> a = 1.4 (1 - 0.1^4 - (2/30)^2)
    assert synth[1] == pytest.approx(1.4 * (1.0 - 1e-4 - (2.0 / 30.0) ** 2), abs=1e-12)
    # devkit: s* = 2 + 1.4 - 19 / (2 sqrt(2.8)) < 0, squared as it is
    s_star = 2.0 + 1.4 - 19.0 / (2.0 * np.sqrt(2.8))
    assert dev[1] == pytest.approx(1.4 * (1.0 - 1e-4 - (s_star / 30.0) ** 2), abs=1e-12)


def test_desired_gap_is_treibers_and_floors_the_speed_term_when_asked():
    from cafe_ad.idm import desired_gap

    # s0 = 2, T = 1.5, a = 1, b = 4: 2 sqrt(ab) = 4
    assert desired_gap(10.0, 0.0, 2.0, 1.5, 1.0, 4.0, False) == pytest.approx(2.0 + 15.0 + 100.0 / 4.0)
    assert desired_gap(10.0, 10.0, 2.0, 1.5, 1.0, 4.0, False) == pytest.approx(17.0)  # same speed: s0 + vT
    # a lead pulling away fast: the speed term goes negative, floored at 0 only when asked
    assert desired_gap(2.0, 20.0, 2.0, 1.5, 1.0, 4.0, False) == pytest.approx(2.0 + 3.0 - 9.0)
    assert desired_gap(2.0, 20.0, 2.0, 1.5, 1.0, 4.0, True) == pytest.approx(2.0)
