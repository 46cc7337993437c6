"""Head kinematics (ptzcal.geometry.kinematics): slew times, the state-space model, sampled moves."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ptzcal.errors import InputError
from ptzcal.geometry.kinematics import axis_move_time, head_state_space, plan_move, simulate_head, slew_time
from ptzcal.geometry.rotations import wrap_angle
from tests.strategies import pan_tilt


def test_axis_move_time_closed_form():
    # v = 100 deg/s, a = 100 deg/s^2: bang-bang below d = v^2 / a = 100 deg, trapezoid above
    np.testing.assert_allclose(axis_move_time([0.0, 25.0, 100.0, 300.0, -300.0], 100.0, 100.0),
                               [0.0, 1.0, 2.0, 4.0, 4.0], rtol=1e-15)
    # continuous at the switch
    d = 100.0
    np.testing.assert_allclose(axis_move_time(d * (1 + 1e-12), 100.0, 100.0), 2.0, rtol=1e-9)


def test_slew_time_per_axis_limits_and_wrap():
    t = slew_time(np.radians(350), np.radians(40), np.radians([100, 50]), np.radians([100, 100]))
    # pan goes -10 deg the short way: 2 sqrt(10 / 100); tilt 40 deg > 50^2 / 100, so 40/50 + 50/100 = 1.3
    np.testing.assert_allclose([t.pan_s, t.tilt_s, t.total_s], [2 * np.sqrt(0.1), 1.3, 1.3], rtol=1e-12)
    with pytest.raises(InputError, match="max rate"):
        slew_time(1.0, 1.0, -1.0, 1.0)
    with pytest.raises(InputError, match="max acceleration"):
        slew_time(1.0, 1.0, 1.0, [1.0, 2.0, 3.0])


def test_simulate_head_is_the_state_space_recurrence(rng):
    dt, b = 0.02, np.array([0.7, 1.3])
    A, B = head_state_space(dt, b)
    u = rng.uniform(-1, 1, (50, 2))
    s0 = np.array([0.3, -0.2, 0.5, -0.1])
    s = [s0]
    for uk in u:  # the model exactly as written, step by step
        s.append(A @ s[-1] + B @ uk)
    np.testing.assert_allclose(simulate_head(s0, u, dt, b), np.array(s), rtol=0, atol=1e-12)


@settings(deadline=None)
@given(start=pan_tilt(80.0), target=pan_tilt(80.0),
       rate=st.tuples(st.floats(0.2, 3.0), st.floats(0.2, 3.0)),
       accel=st.tuples(st.floats(0.2, 6.0), st.floats(0.2, 6.0)),
       dt=st.sampled_from([0.005, 0.02, 0.1]))
def test_trajectory_lands_on_target_within_limits(start, target, rate, accel, dt):
    tr = plan_move(start, target, rate, accel, dt)
    A, B = head_state_space(dt, np.asarray(accel) * dt)
    # every step obeys s(k+1) = A s(k) + B u(k) with |u| <= 1 and the rate limits
    S = np.column_stack([tr.pan, tr.tilt, tr.pan_rate, tr.tilt_rate])
    np.testing.assert_allclose(S[1:], S[:-1] @ A.T + tr.inputs[:-1] @ B.T, rtol=0, atol=1e-12)
    assert np.all(np.abs(tr.inputs) <= 1.0)
    assert np.all(np.abs(tr.pan_rate) <= rate[0] * (1 + 1e-9))
    assert np.all(np.abs(tr.tilt_rate) <= rate[1] * (1 + 1e-9))
    # ends on the target, at rest
    assert abs(wrap_angle(tr.pan[-1] - target[0])) < 1e-9 and abs(tr.tilt[-1] - target[1]) < 1e-9
    assert abs(tr.pan_rate[-1]) < 1e-9 and abs(tr.tilt_rate[-1]) < 1e-9
    # never faster than the continuous optimum, and at most 2 steps slower (whole steps; any move takes >= 2)
    T = float(slew_time(target[0] - start[0], target[1] - start[1], rate, accel).total_s)
    assert T - 1e-9 <= tr.duration_s <= T + 2 * dt + 1e-12


def test_trajectory_wraps_across_180():
    tr = plan_move((np.radians(170), 0.0), (np.radians(-170), 0.0), 1.0, 1.0, 0.01)
    assert np.all(tr.pan_rate >= -1e-12)  # +20 deg through 180, not -340
    np.testing.assert_allclose(np.degrees(tr.pan[-1]), 190.0, atol=1e-9)
    np.testing.assert_allclose(tr.duration_s, 2 * np.sqrt(np.radians(20)), atol=0.02)


def test_plan_move_rejects_bad_dt():
    with pytest.raises(InputError, match="dt"):
        plan_move((0, 0), (1, 0), 1.0, 1.0, 0.0)
    with pytest.raises(InputError, match="larger --dt"):
        plan_move((0, 0), (1, 0), 1.0, 1.0, 1e-9)


@pytest.mark.parametrize("call, message", [
    (lambda: axis_move_time(1.0, 1.0, 0.0), "max acceleration must be a positive number"),
    (lambda: axis_move_time(1.0, np.nan, 1.0), "max rate must be a positive number"),
    (lambda: head_state_space(-0.1, (1.0, 1.0)), "time step dt must be a positive number"),
    (lambda: simulate_head([0.0, 0.0, 0.0], np.zeros((3, 2)), 0.1, (1.0, 1.0)), "initial state must be 4"),
    (lambda: simulate_head(np.zeros(4), np.zeros((3, 2)), 0.0, (1.0, 1.0)), "time step dt"),
    (lambda: simulate_head(np.zeros(4), [[np.nan, 0.0]], 0.1, (1.0, 1.0)), "non-finite"),
])
def test_kinematics_checks_say_what_they_got(call, message):
    with pytest.raises(InputError, match=message):
        call()


def test_degrees_passed_as_radians_are_refused():
    # a tilt change beyond straight down to straight up, or a target tilt beyond +-pi/2, is degrees in disguise
    with pytest.raises(InputError, match=r"delta tilt must be within \+-pi rad.*radians"):
        slew_time(0.1, 40.0, 1.0, 1.0)
    with pytest.raises(InputError, match=r"target pose tilt must be within \+-pi/2 rad.*radians"):
        plan_move((0.0, 0.0), (0.5, 30.0), 1.0, 1.0, 0.01)
    assert slew_time(0.0, np.pi, 1.0, 1.0).tilt_s > 0  # straight down to straight up is a move
