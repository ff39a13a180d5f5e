"""mocap_message: odometry -- ODOMETRY as ArduPilot's non-GPS guide wants it, against the fake."""

import math

import numpy as np
import pytest

from dmp_otsa_ros.mavlink.protocol import mav
from dmp_otsa_ros.mavlink.telemetry import odometry_estimate


def _q_yaw(yaw):
    return (0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2))


def test_odometry_fields_frames_quality_nan_and_velocity_in_body_frd(peer, make_bridge):
    rec = make_bridge(peer, mocap_message='odometry', mocap_max_rate_hz=0.0, mocap_quality=80,
                      state_timeout=0.5)
    rec.connect()
    q = _q_yaw(0.5)                                    # ENU yaw 0.5 rad
    ok, why = rec.bridge.on_mocap(10.0, (1.0, 2.0, 0.5), q, 'map')
    assert not ok and 'primes' in why                  # no velocity yet: nothing sent
    ok, why = rec.bridge.on_mocap(10.1, (1.1, 2.0, 0.5), q, 'map')   # 1 m/s east
    assert ok, why
    assert rec.run_until(lambda: peer.odometry, 2.0)
    assert peer.vision == []
    msg = peer.odometry[-1][1]
    assert msg.frame_id == mav.MAV_FRAME_LOCAL_FRD and msg.child_frame_id == mav.MAV_FRAME_BODY_FRD
    assert msg.time_usec == 10_100_000
    assert (msg.x, msg.y, msg.z) == pytest.approx((2.0, 1.1, -0.5))      # NED
    psi = math.pi / 2 - 0.5                                                # NED yaw
    assert list(msg.q) == pytest.approx([math.cos(psi / 2), 0.0, 0.0, math.sin(psi / 2)],
                                        abs=1e-6)
    # east at 1 m/s in the body FRD of a vehicle heading psi: forward cos(0.5), right sin(0.5)
    assert (msg.vx, msg.vy, msg.vz) == pytest.approx((math.cos(0.5), math.sin(0.5), 0.0),
                                                     abs=1e-5)
    # what ArduPilot does with it: q * v_body is the NED velocity (north 0, east 1)
    c, s = math.cos(psi), math.sin(psi)
    assert (c * msg.vx - s * msg.vy, s * msg.vx + c * msg.vy) == pytest.approx((0.0, 1.0),
                                                                               abs=1e-5)
    assert all(math.isnan(v) for v in (msg.rollspeed, msg.pitchspeed, msg.yawspeed))
    assert math.isnan(msg.pose_covariance[0]) and math.isnan(msg.velocity_covariance[0])
    assert msg.quality == 80 and msg.estimator_type == mav.MAV_ESTIMATOR_TYPE_MOCAP
    # a gap longer than state_timeout: the next pose primes the difference again
    ok, why = rec.bridge.on_mocap(11.0, (1.2, 2.0, 0.5), q, 'map')
    assert not ok and 'primes' in why
    assert rec.bridge.counters.values['mocap_priming'] == 2
    ok, why = rec.bridge.on_mocap(10.9, (1.2, 2.0, 0.5), q, 'map')
    assert not ok and 'not newer' in why


def test_odometry_encoding_refuses_bad_numbers():
    q = _q_yaw(0.0)
    with pytest.raises(ValueError, match='velocity'):
        odometry_estimate(1, (0.0, 0.0, 1.0), q, (math.nan, 0.0, 0.0))
    with pytest.raises(ValueError, match='implausible'):
        odometry_estimate(1, (0.0, 0.0, 1.0), q, (500.0, 0.0, 0.0))
    with pytest.raises(ValueError, match='unit quaternion'):
        odometry_estimate(1, (0.0, 0.0, 1.0), (0.0, 0.0, 0.0, 2.0), np.zeros(3))
    with pytest.raises(ValueError, match='quality'):
        odometry_estimate(1, (0.0, 0.0, 1.0), q, np.zeros(3), quality=101)
