"""The airframe: hover, free fall, thrust and tilt limits, first-order responses, contact."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from dmp_otsa_ros.sim.disturbances import DisturbanceModel, ImpulseForce, Wind
from dmp_otsa_ros.sim.pad import LandingPad, PadPath
from dmp_otsa_ros.sim.quadrotor import GRAVITY, Quadrotor, QuadrotorParams
from dmp_otsa_ros.sim.world import SimWorld

DT = 0.002


def test_hover_holds_position_at_rest():
    world = SimWorld((0.3, -0.2, 2.0), yaw=0.4)
    world.advance(10.0, DT)
    assert_allclose(world.position, [0.3, -0.2, 2.0], atol=1e-9)
    assert_allclose(world.velocity, 0.0, atol=1e-9)
    assert not world.landed
    assert world.yaw == pytest.approx(0.4)


def test_zero_thrust_is_free_fall():
    quad = Quadrotor(position=(1.0, 2.0, 100.0), velocity=(0.5, 0.0, 0.0), hover=False)
    n = 1000
    for _ in range(n):
        quad.step(DT, (0.0, 0.0), 0.0)
    t = n * DT
    assert_allclose(quad.position, [1.0 + 0.5 * t, 2.0, 100.0 - 0.5 * GRAVITY * t * t],
                    rtol=0, atol=1e-9)
    assert_allclose(quad.velocity, [0.5, 0.0, -GRAVITY * t], atol=1e-9)


def test_full_throttle_gives_thrust_to_weight_and_first_order_lag():
    p = QuadrotorParams()
    quad = Quadrotor(p, position=(0.0, 0.0, 5.0), hover=False)
    steps = int(round(p.tau_thrust / DT))
    for _ in range(steps):
        quad.step(DT, (0.0, 0.0), 1.0)
    # one time constant: 1 - 1/e of the way from 0 to T_max
    assert quad.thrust == pytest.approx(p.thrust_max * (1 - math.exp(-1)), rel=1e-9)
    for _ in range(2000):
        quad.step(DT, (0.0, 0.0), 1.0)
    assert quad.acceleration[2] == pytest.approx((p.thrust_to_weight - 1.0) * GRAVITY,
                                                 rel=1e-6)


def test_tilt_is_limited_and_follows_its_time_constant():
    p = QuadrotorParams()
    quad = Quadrotor(p, position=(0.0, 0.0, 50.0))
    steps = int(round(p.tau_attitude / DT))
    for _ in range(steps):
        quad.step(DT, (0.1, 0.0), p.hover_throttle)
    assert quad.lean[0] == pytest.approx(0.1 * (1 - math.exp(-1)), rel=1e-9)
    for _ in range(3000):
        quad.step(DT, (5.0, 5.0), p.hover_throttle)   # far beyond ANGLE_MAX
    assert math.degrees(quad.tilt) == pytest.approx(p.angle_max_deg, abs=1e-6)


def test_attitude_quaternion_points_body_z_along_thrust():
    quad = Quadrotor(position=(0.0, 0.0, 10.0), yaw=0.7)
    for _ in range(2000):
        quad.step(DT, (0.3, -0.2), 0.5, yaw_cmd=0.7)
    x, y, z, w = quad.attitude_xyzw()
    # third column of the rotation matrix of (x, y, z, w)
    body_z = np.array([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)])
    q = quad.lean
    assert_allclose(body_z, np.array([q[0], q[1], 1.0]) / math.sqrt(1 + q @ q), atol=1e-12)


def test_bad_commands_are_refused():
    quad = Quadrotor(position=(0.0, 0.0, 1.0))
    with pytest.raises(ValueError, match='throttle'):
        quad.step(DT, (0.0, 0.0), math.nan)
    with pytest.raises(ValueError, match='external_force'):
        quad.step(DT, (0.0, 0.0), 0.5, (0.0, math.inf, 0.0))
    with pytest.raises(ValueError, match='dt'):
        quad.step(0.0, (0.0, 0.0), 0.5)
    with pytest.raises(ValueError, match='below the surface'):
        Quadrotor(position=(0.0, 0.0, -0.1))


def test_landed_vehicle_stays_on_the_ground_in_wind():
    # a strong wind from t = 0 and a push: once down, nothing moves the vehicle
    wind = Wind.from_force_ratio(0.5, 0.3, clock='simulation')
    push = ImpulseForce((30.0, 0.0, 25.0), 5.0, start_time=0.0)
    pad = LandingPad(PadPath((5.0, 5.0, 0.0)))
    world = SimWorld((0.0, 0.0, 0.5), pad=pad, disturbances=DisturbanceModel([wind]))
    world.set_setpoint((0.0, 0.0, -1.0))         # descend into the ground
    while not world.landed:
        world.step(DT)
    assert world.quad.landed_on == 'ground'
    where = world.position
    assert where[2] == 0.0
    world.disturbances.items.append(push)
    world.start_maneuver()
    world.set_setpoint((3.0, 3.0, 2.0))           # and ask it to fly away
    world.advance(10.0, DT)
    assert_allclose(world.position, where, atol=0.0)
    assert_allclose(world.velocity, 0.0, atol=0.0)


def test_landed_vehicle_rides_a_moving_pad():
    pad = LandingPad(PadPath.constant((0.0, 0.0, 0.0), (0.0, 0.4, 0.0)), yaw=math.pi / 2)
    quad = Quadrotor(position=(0.1, 0.0, 0.2), pad=pad, hover=False)
    while not quad.landed:
        quad.step(DT, (0.0, 0.0), 0.0)
    assert quad.landed_on == 'pad'
    offset = quad.position - pad.position(quad.time)
    for _ in range(2500):
        quad.step(DT, (0.5, 0.5), 1.0, external_force=(20.0, -20.0, 0.0))
    assert_allclose(quad.position - pad.position(quad.time), offset, atol=1e-12)
    assert_allclose(quad.velocity, [0.0, 0.4, 0.0], atol=1e-12)


def test_touchdown_beside_the_pad_is_on_the_ground():
    pad = LandingPad(PadPath((0.0, 0.0, 0.0)), length=0.9, width=0.6)
    quad = Quadrotor(position=(0.0, 0.31, 0.1), pad=pad, hover=False)
    while not quad.landed:
        quad.step(DT, (0.0, 0.0), 0.0)
    assert quad.landed_on == 'ground'
    quad = Quadrotor(position=(0.44, 0.29, 0.1), pad=pad, hover=False)
    while not quad.landed:
        quad.step(DT, (0.0, 0.0), 0.0)
    assert quad.landed_on == 'pad'


def test_a_raised_pad_is_a_surface():
    pad = LandingPad(PadPath((0.0, 0.0, 0.25)))
    quad = Quadrotor(position=(0.0, 0.0, 1.0), pad=pad, hover=False)
    while not quad.landed:
        quad.step(DT, (0.0, 0.0), 0.0)
    assert quad.landed_on == 'pad'
    assert quad.position[2] == pytest.approx(0.25)


def test_lift_off_only_when_allowed():
    p = QuadrotorParams(latch_on_touchdown=False)
    quad = Quadrotor(p, position=(0.0, 0.0, 0.0))
    assert quad.landed
    for _ in range(500):
        quad.step(DT, (0.0, 0.0), 1.0)
    assert not quad.landed and quad.position[2] > 0.0
