"""SimWorld's LAND descent (ArduPilot LAND mode after the planner's DONE)."""

import numpy as np
import pytest

from dmp_otsa_ros.sim.pad import LandingPad, PadPath
from dmp_otsa_ros.sim.world import LAND_SPEED, SimWorld


@pytest.mark.parametrize('pad_velocity', [(0.0, 0.0, 0.0), (0.0, 0.2, 0.0)])
def test_land_descends_at_land_speed_and_touches_down_where_it_was_over_the_pad(pad_velocity):
    pad = LandingPad(PadPath.constant((1.0, 0.0, 0.0), pad_velocity))
    start = np.array([1.1, 0.05, 0.5])
    world = SimWorld(start=start, pad=pad)
    world.advance(1.0, 0.002)                         # hover (the pad may drive away)
    offset = np.array([0.1, 0.05, 0.0])
    target = world.pad_position() + offset + [0.0, 0.0, 0.5]
    world.set_setpoint(target, world.pad_velocity())
    world.advance(3.0, 0.002)
    world.land(world.pad_position() + offset + [0.0, 0.0, 0.5], yaw=0.0)
    assert world.landing
    t0, zs = world.time, []
    while not world.landed and world.time - t0 < 5.0:
        sp, vel = world.land_tick(0.01)
        assert vel[2] == -LAND_SPEED
        world.advance(0.01, 0.002)
        zs.append(world.position[2])
    assert world.landed and world.quad.landed_on == 'pad'
    assert 0.5 / LAND_SPEED * 0.8 < world.time - t0 < 0.5 / LAND_SPEED + 1.5
    landed_offset = world.quad.touchdown_position - world.pad.position(world.quad.touchdown_time)
    assert np.linalg.norm(landed_offset[:2] - offset[:2]) < 0.03
    world.cancel_land()
    assert not world.landing
