"""
The ArduPilot-like position controller: gains, limits, and step responses.

The step responses are checked against a linear model written here from the
gains alone (ArduPilot's loop structure, filters as first-order lags at their
cut-off, the airframe's lean and thrust time constants); its rise time and
overshoot must match the simulated ones.
"""

import dataclasses
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from dmp_otsa_ros.sim.controller import (GAIN_SOURCES, ArduCopterGains, PositionController,
                                         sqrt_controller)
from dmp_otsa_ros.sim.quadrotor import QuadrotorParams
from dmp_otsa_ros.sim.world import SimWorld

DT = 0.002
T_END = 10.0


def _expm(a: np.ndarray) -> np.ndarray:
    """Matrix exponential by scaling and squaring of a Taylor series."""
    n = max(0, int(math.ceil(math.log2(max(np.abs(a).sum(axis=1).max(), 1e-12)))) + 4)
    a = a / 2.0 ** n
    out = term = np.eye(len(a))
    for k in range(1, 20):
        term = term @ a / k
        out = out + term
    for _ in range(n):
        out = out @ out
    return out


def _step_response(a: np.ndarray, b: np.ndarray):
    """Return the unit step response of the first state of x' = A x + b (ZOH, step DT)."""
    ad = _expm(a * DT)
    bd = np.linalg.solve(a, (ad - np.eye(len(a))) @ b)
    x = np.zeros(len(a))
    out = []
    for _ in range(int(T_END / DT)):
        x = ad @ x + bd
        out.append(x[0])
    return np.array(out)


def _rise_overshoot(y: np.ndarray, final: float):
    y = y / final
    t = np.arange(1, len(y) + 1) * DT
    rise = t[np.argmax(y >= 0.9)] - t[np.argmax(y >= 0.1)]
    return rise, (y.max() - 1.0) * 100.0


def _horizontal_model(g: ArduCopterGains, p: QuadrotorParams):
    # states: x, v, lean q, filtered velocity error e, D-term filter d, integrator i
    we = 2 * math.pi * g.vel_xy_filt_hz
    wd = 2 * math.pi * g.vel_xy_filt_d_hz
    grav, ta = p.gravity, p.tau_attitude
    a = np.zeros((6, 6))
    b = np.zeros(6)
    a[0, 1] = 1.0                                   # x' = v
    a[1, 2] = grav                                  # v' = g q
    e_row = np.array([-we * g.pos_xy_p, -we, 0, -we, 0, 0])  # e' = we (Kp (xt-x) - v - e)
    a[3], b[3] = e_row, we * g.pos_xy_p
    a[4], b[4] = wd * e_row, wd * we * g.pos_xy_p   # d' = wd (e' - d)
    a[4, 4] -= wd
    a[5, 3] = g.vel_xy_i                            # i' = Ki e
    # q' = (a_t / g - q) / tau, a_t = Kv e + i + Kd d
    a[2, 2] = -1.0 / ta
    a[2, 3] = g.vel_xy_p / grav / ta
    a[2, 4] = g.vel_xy_d / grav / ta
    a[2, 5] = 1.0 / grav / ta
    return a, b


def _vertical_model(g: ArduCopterGains, p: QuadrotorParams):
    # states: z, vz, thrust excess dT (N), velocity error e, accel error ea, integrator i
    wv = 2 * math.pi * g.vel_z_filt_hz
    wa = 2 * math.pi * g.acc_z_filt_hz
    m, tt, tmax = p.mass, p.tau_thrust, p.thrust_max
    a = np.zeros((6, 6))
    b = np.zeros(6)
    a[0, 1] = 1.0
    a[1, 2] = 1.0 / m
    a[3], b[3] = [-wv * g.pos_z_p, -wv, 0, -wv, 0, 0], wv * g.pos_z_p
    a[4] = [0, 0, -wa / m, wa * g.vel_z_p, -wa, 0]  # ea' = wa (Kv e - dT / m - ea)
    # throttle = hover + 0.001 (P * 100 ea) + i, i' = 0.001 I 100 ea (ArduPilot cm units)
    a[5, 4] = 0.1 * g.acc_z_i
    a[2] = [0, 0, -1.0 / tt, 0, 0.1 * g.acc_z_p * tmax / tt, tmax / tt]
    return a, b


def _simulated_step(axis: int, size: float) -> np.ndarray:
    world = SimWorld((0.0, 0.0, 2.0))
    world.advance(1.0, DT)
    target = [0.0, 0.0, 2.0]
    target[axis] += size
    world.set_setpoint(target)
    out = []
    for _ in range(int(T_END / DT)):
        world.step(DT)
        out.append(world.position[axis] - (2.0 if axis == 2 else 0.0))
    return np.array(out)


@pytest.mark.parametrize('axis, model', [(0, _horizontal_model), (1, _horizontal_model),
                                         (2, _vertical_model)])
def test_step_response_matches_the_gains(axis, model):
    a, b = model(ArduCopterGains(), QuadrotorParams())
    rise_lin, over_lin = _rise_overshoot(_step_response(a, b), 1.0)
    rise_sim, over_sim = _rise_overshoot(_simulated_step(axis, 0.1), 0.1)
    assert rise_sim == pytest.approx(rise_lin, rel=0.02)
    assert over_sim == pytest.approx(over_lin, abs=0.3)
    if axis < 2:
        assert 5.0 < over_lin < 12.0     # the defaults' horizontal loop overshoots a little
    else:
        assert over_lin < 0.5            # the vertical one does not


def test_model_distinguishes_gains():
    """The comparison above would notice a wrong gain: D changes the overshoot."""
    p = QuadrotorParams()
    a, b = _horizontal_model(ArduCopterGains(), p)
    a2, b2 = _horizontal_model(ArduCopterGains(vel_xy_d=0.0), p)
    _, over = _rise_overshoot(_step_response(a, b), 1.0)
    _, over2 = _rise_overshoot(_step_response(a2, b2), 1.0)
    assert abs(over - over2) > 1.0


def test_defaults_and_their_sources():
    g = ArduCopterGains()
    assert (g.pos_xy_p, g.vel_xy_p, g.vel_xy_i, g.vel_xy_d) == (1.0, 2.0, 1.0, 0.25)
    assert (g.pos_z_p, g.vel_z_p, g.acc_z_p, g.acc_z_i) == (1.0, 5.0, 0.5, 1.0)
    assert g.vel_xy_filt_hz == 5.0 and g.angle_max_deg == 30.0
    assert set(GAIN_SOURCES) == {f.name for f in dataclasses.fields(ArduCopterGains)}
    with pytest.raises(ValueError, match='vel_xy_p'):
        ArduCopterGains(vel_xy_p=-1.0)


def test_sqrt_controller_is_linear_near_zero_and_continuous():
    p, acc = 1.0, 2.5
    assert sqrt_controller(0.3, p, acc, 0.0) == pytest.approx(0.3)
    d = acc / p ** 2
    below = sqrt_controller(d - 1e-9, p, acc, 0.0)
    above = sqrt_controller(d + 1e-9, p, acc, 0.0)
    assert below == pytest.approx(above, abs=1e-6)
    assert sqrt_controller(-10.0, p, acc, 0.0) == pytest.approx(-math.sqrt(2 * acc * 8.75))
    assert sqrt_controller(0.01, 100.0, 0.0, 0.01) == pytest.approx(1.0)   # one step's worth


def test_lean_and_speed_limits_hold_for_a_far_target():
    ctl = PositionController()
    lean_max = math.tan(math.radians(30.0))
    ctl.set_target((100.0, -50.0, 2.0))
    for _ in range(50):
        lx, ly, thr = ctl.update(DT, (0.0, 0.0, 2.0), (0.0, 0.0, 0.0), 0.0)
    assert math.hypot(lx, ly) == pytest.approx(lean_max)
    assert math.hypot(*ctl.velocity_target[:2]) <= ctl.gains.speed_xy + 1e-9
    assert 0.0 <= thr <= 1.0


def test_hover_throttle_and_angle_boost():
    ctl = PositionController()
    ctl.set_target((0.0, 0.0, 2.0))
    _, _, thr = ctl.update(DT, (0.0, 0.0, 2.0), (0.0, 0.0, 0.0), 0.0, cos_tilt=1.0)
    assert thr == pytest.approx(0.5)
    ctl.reset()
    _, _, thr = ctl.update(DT, (0.0, 0.0, 2.0), (0.0, 0.0, 0.0), 0.0, cos_tilt=0.8)
    assert thr == pytest.approx(0.5 / 0.8)


def test_feed_forward_tracks_a_moving_setpoint():
    # a constant-velocity setpoint, propagated between updates as Guided mode does
    world = SimWorld((0.0, 0.0, 2.0))
    for k in range(3000):
        t = k * DT
        if k % 5 == 0:
            world.set_setpoint((0.5 * t, 0.0, 2.0), (0.5, 0.0, 0.0))
        world.step(DT)
    assert world.position[0] == pytest.approx(0.5 * 3000 * DT, abs=0.01)
    assert_allclose(world.velocity, [0.5, 0.0, 0.0], atol=0.01)
