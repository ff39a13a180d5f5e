"""Encode/decode without sockets: frames, type_mask, limits, time mapping, commands, link."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from dmp_otsa_ros.core.frames import quat_xyzw_to_rotation
from dmp_otsa_ros.mavlink import setpoint as spm
from dmp_otsa_ros.mavlink.config import BridgeConfig
from dmp_otsa_ros.mavlink.link import CommandManager, LinkMonitor
from dmp_otsa_ros.mavlink.protocol import (GUIDED, load_signing_key, mav, mode_name,
                                           parse_fcu_url, result_name)
from dmp_otsa_ros.mavlink.setpoint import Setpoint, SetpointLimits, apply_limits
from dmp_otsa_ros.mavlink.telemetry import (BootTimeMapper, decode_attitude,
                                            decode_local_position, euler_from_quat_xyzw,
                                            odometry_sample, vision_position_estimate)

# (ENU vector, NED vector): x_ned = y_enu, y_ned = x_enu, z_ned = -z_enu
VECTOR_PAIRS = [
    ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0)),      # east
    ((0.0, 1.0, 0.0), (1.0, 0.0, 0.0)),      # north
    ((0.0, 0.0, 1.0), (0.0, 0.0, -1.0)),     # up
    ((1.0, 2.0, 3.0), (2.0, 1.0, -3.0)),
    ((-2.0, 2.0, 0.0), (2.0, -2.0, 0.0)),    # the paper's stationary goal
    ((1.5, -0.25, 2.0), (-0.25, 1.5, -2.0)),
]
# (yaw ENU, yaw NED) in rad: yaw_ned = pi/2 - yaw_enu, wrapped
YAW_PAIRS = [
    (0.0, math.pi / 2),             # facing east
    (math.pi / 2, 0.0),             # facing north
    (math.pi, -math.pi / 2),        # facing west
    (-math.pi / 2, -math.pi),       # facing south (= +pi)
    (math.pi / 4, math.pi / 4),     # north-east
    (3 * math.pi / 4, -math.pi / 4),  # north-west
    (-3 * math.pi / 4, -3 * math.pi / 4),  # south-west
]


def angle_diff(a, b):
    return math.remainder(a - b, 2 * math.pi)


def _sp(pos=(0, 0, 1), vel=(0, 0, 0), acc=(0, 0, 0), yaw=0.0):
    return Setpoint(np.array(pos, float), np.array(vel, float), np.array(acc, float), yaw)


@pytest.mark.parametrize('enu, ned', VECTOR_PAIRS)
def test_setpoint_vectors_enu_to_ned_exact(enu, ned):
    msg = spm.position_target(_sp(enu, enu, enu), 0, 1, 1)
    assert (msg.x, msg.y, msg.z) == pytest.approx(ned, abs=1e-6)
    assert (msg.vx, msg.vy, msg.vz) == pytest.approx(ned, abs=1e-6)
    assert (msg.afx, msg.afy, msg.afz) == pytest.approx(ned, abs=1e-6)


@pytest.mark.parametrize('enu, ned', VECTOR_PAIRS)
def test_local_position_ned_to_enu_exact(enu, ned):
    msg = mav.MAVLink_local_position_ned_message(0, *ned, *ned)
    pos, vel = decode_local_position(msg)
    assert_allclose(pos, enu, atol=1e-6)
    assert_allclose(vel, enu, atol=1e-6)


@pytest.mark.parametrize('yaw_enu, yaw_ned', YAW_PAIRS)
def test_setpoint_yaw_enu_to_ned_exact(yaw_enu, yaw_ned):
    msg = spm.position_target(_sp(yaw=yaw_enu), 0, 1, 1)
    assert abs(angle_diff(msg.yaw, yaw_ned)) < 1e-6
    assert -math.pi <= msg.yaw < math.pi     # wrapped


@pytest.mark.parametrize('yaw_enu, yaw_ned', YAW_PAIRS)
def test_attitude_yaw_ned_to_enu_exact(yaw_enu, yaw_ned):
    q_wxyz = (math.cos(yaw_ned / 2), 0.0, 0.0, math.sin(yaw_ned / 2))
    q, _ = decode_attitude(mav.MAVLink_attitude_quaternion_message(0, *q_wxyz, 0, 0, 0,
                                                                   [0.0] * 4))
    roll, pitch, yaw = euler_from_quat_xyzw(q)
    assert abs(angle_diff(yaw, yaw_enu)) < 1e-6 and abs(roll) < 1e-9 and abs(pitch) < 1e-9


@pytest.mark.parametrize('roll, pitch, yaw_ned', [(0.2, 0.0, 0.0), (0.0, 0.3, 0.0),
                                                  (0.1, -0.2, 1.0), (-0.3, 0.25, -2.5)])
def test_attitude_roll_pitch_flu_vs_frd(roll, pitch, yaw_ned):
    """FRD -> FLU keeps roll, negates pitch; yaw becomes pi/2 - yaw."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp_ = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw_ned / 2), math.sin(yaw_ned / 2)
    q_wxyz = (cr * cp * cy + sr * sp_ * sy, sr * cp * cy - cr * sp_ * sy,
              cr * sp_ * cy + sr * cp * sy, cr * cp * sy - sr * sp_ * cy)
    q, _ = decode_attitude(mav.MAVLink_attitude_quaternion_message(0, *q_wxyz, 0, 0, 0,
                                                                   [0.0] * 4))
    r, p, y = euler_from_quat_xyzw(q)
    assert r == pytest.approx(roll, abs=1e-6)
    assert p == pytest.approx(-pitch, abs=1e-6)
    assert abs(angle_diff(y, math.pi / 2 - yaw_ned)) < 1e-6


def test_body_rates_and_twist_in_child_frame():
    # facing east (NED yaw pi/2), moving north at 1 m/s: north is the body's left
    q_wxyz = (math.cos(math.pi / 4), 0.0, 0.0, math.sin(math.pi / 4))
    q, rates = decode_attitude(mav.MAVLink_attitude_quaternion_message(
        0, *q_wxyz, 0.1, 0.2, 0.5, [0.0] * 4))
    assert_allclose(rates, [0.1, -0.2, -0.5])          # FRD -> FLU
    pos, vel = decode_local_position(mav.MAVLink_local_position_ned_message(
        0, 0.0, 0.0, -1.0, 1.0, 0.0, 0.0))
    sample = odometry_sample(0.0, pos, vel, q, rates)
    assert_allclose(sample.velocity, [0.0, 1.0, 0.0], atol=1e-12)
    assert_allclose(sample.linear_body, [0.0, 1.0, 0.0], atol=1e-12)
    assert_allclose(quat_xyzw_to_rotation(q) @ sample.linear_body, vel, atol=1e-12)


def test_vision_position_estimate_is_ned_frd():
    yaw_enu = 0.3
    q = np.array([0.0, 0.0, math.sin(yaw_enu / 2), math.cos(yaw_enu / 2)])
    msg = vision_position_estimate(1_234_567, (1.0, 2.0, 3.0), q)
    assert (msg.x, msg.y, msg.z) == pytest.approx((2.0, 1.0, -3.0))
    assert msg.yaw == pytest.approx(math.pi / 2 - yaw_enu)
    assert msg.roll == pytest.approx(0.0, abs=1e-9) and msg.pitch == pytest.approx(0.0, abs=1e-9)
    assert msg.usec == 1_234_567 and math.isnan(msg.covariance[0])
    with pytest.raises(ValueError, match='mocap position'):
        vision_position_estimate(1, (math.nan, 0, 0), q)


def test_type_mask_bits():
    assert spm.X_IGNORE == 1 and spm.Y_IGNORE == 2 and spm.Z_IGNORE == 4
    assert spm.VX_IGNORE == 8 and spm.VY_IGNORE == 16 and spm.VZ_IGNORE == 32
    assert spm.AX_IGNORE == 64 and spm.AY_IGNORE == 128 and spm.AZ_IGNORE == 256
    assert spm.FORCE_SET == 512 and spm.YAW_IGNORE == 1024 and spm.YAW_RATE_IGNORE == 2048
    # the same bits as the MAVLink enum
    for name in ('X', 'Y', 'Z', 'VX', 'VY', 'VZ', 'AX', 'AY', 'AZ', 'YAW', 'YAW_RATE'):
        assert getattr(spm, f'{name}_IGNORE') == \
            getattr(mav, f'POSITION_TARGET_TYPEMASK_{name}_IGNORE')
    assert spm.MASK_POS_VEL_ACC_YAW == 0b1000_0000_0000 == 0x0800
    assert spm.MASK_POS_VEL_YAW == 0b1001_1100_0000 == 0x09C0
    assert spm.MASK_VEL_YAW == 0b1001_1100_0111 == 0x09C7


def test_position_target_fields():
    msg = spm.position_target(_sp((1, 2, 3), (0.1, 0.2, 0.3), (0.01, 0.02, 0.03), 0.0),
                              4242, 7, 9)
    assert msg.get_type() == 'SET_POSITION_TARGET_LOCAL_NED'
    assert (msg.time_boot_ms, msg.target_system, msg.target_component) == (4242, 7, 9)
    assert msg.coordinate_frame == mav.MAV_FRAME_LOCAL_NED
    assert msg.type_mask == 0x0800
    assert (msg.vx, msg.vy, msg.vz) == pytest.approx((0.2, 0.1, -0.3))
    assert msg.yaw_rate == 0.0
    no_acc = spm.position_target(_sp(acc=(1, 1, 1)), 0, 1, 1, spm.MASK_POS_VEL_YAW)
    assert (no_acc.afx, no_acc.afy, no_acc.afz) == (0.0, 0.0, 0.0)


@pytest.mark.parametrize('mask, match', [
    (spm.VELOCITY_IGNORE | spm.YAW_RATE_IGNORE, 'position and acceleration without velocity'),
    (spm.X_IGNORE, 'only part of the position'),
    (spm.FORCE_SET, 'FORCE_SET'),
    (spm.POSITION_IGNORE | spm.VELOCITY_IGNORE | spm.ACCEL_IGNORE, 'commands nothing'),
])
def test_type_mask_ardupilot_rejects_are_refused(mask, match):
    with pytest.raises(ValueError, match=match):
        spm.check_type_mask(mask)
    with pytest.raises(ValueError):
        spm.position_target(_sp(), 0, 1, 1, mask)


def test_non_finite_setpoint_never_encoded():
    with pytest.raises(ValueError, match='non-finite velocity'):
        spm.position_target(_sp(vel=(0, math.nan, 0)), 0, 1, 1)
    out, why = apply_limits(_sp(pos=(math.inf, 0, 1)), SetpointLimits())
    assert out is None and 'non-finite position' in why[0]


def test_limits_clamp_keeps_direction_and_fence():
    lim = SetpointLimits(max_speed_xy=1.0, max_speed_z=0.5, max_accel=2.0,
                         fence_min=(-1, -1, 0), fence_max=(1, 1, 2), action='clamp',
                         max_distance=0.0)
    out, why = apply_limits(_sp(pos=(0.5, 0, 1), vel=(3, 4, -2), acc=(0, 6, 8)), lim)
    assert_allclose(out.velocity, [0.6, 0.8, -0.5])
    assert_allclose(out.acceleration, [0.0, 1.2, 1.6])
    assert len(why) == 3
    out, why = apply_limits(_sp(pos=(1.5, 0, -0.2), vel=(0.5, 0.1, -0.3), acc=(1, 0, -1)), lim)
    assert_allclose(out.position, [1.0, 0.0, 0.0])
    assert_allclose(out.velocity, [0.0, 0.1, 0.0])   # outward parts zeroed
    assert_allclose(out.acceleration, [0.0, 0.0, 0.0])
    assert 'outside the fence' in why[0]
    ok, why = apply_limits(_sp(pos=(0, 0, 1), vel=(0.1, 0, 0)), lim)
    assert why == [] and ok.velocity[0] == 0.1


def test_limits_refuse_and_distance():
    lim = SetpointLimits(action='refuse', max_distance=1.0)
    out, why = apply_limits(_sp(vel=(5, 0, 0)), lim, vehicle_position=(0, 0, 1))
    assert out is None and 'max_speed_xy' in why[0]
    out, why = apply_limits(_sp(pos=(0, 0, 3)), lim, vehicle_position=(0, 0, 1))
    assert out is None and 'max_setpoint_distance' in why[0]
    out, why = apply_limits(_sp(pos=(0, 0, 1.5)), lim, vehicle_position=(0, 0, 1))
    assert out is not None and why == []


def test_boot_time_mapper_min_filter_and_reboot():
    rng = np.random.default_rng(7)
    mapper = BootTimeMapper()
    offset = 1000.0
    stamps = []
    for k in range(200):
        boot = 5.0 + 0.02 * k
        latency = 0.002 + rng.exponential(0.01)
        stamp = mapper.stamp(boot, boot + offset + latency)
        assert stamp <= boot + offset + latency + 1e-12     # never after reception
        stamps.append(stamp - (boot + offset))
    assert 0.0 <= stamps[-1] < 0.01                        # near the smallest latency
    mapper.stamp(0.5, 5.0 + 0.02 * 200 + offset)           # autopilot rebooted
    assert mapper.resets == 1


def test_command_manager_retry_timeout_and_names():
    sent = []
    cm = CommandManager(sent.append, timeout=0.5, retries=2, own_ids=(1, 191))
    h = cm.send(mav.MAV_CMD_COMPONENT_ARM_DISARM, (1,), (1, 1), now=0.0)
    assert len(sent) == 1 and sent[0].confirmation == 0 and sent[0].param1 == 1.0
    cm.update(0.6)
    cm.update(1.2)
    assert [m.confirmation for m in sent] == [0, 1, 2] and h.pending
    failed = cm.update(1.8)
    assert failed == [h] and not h.ok and 'no COMMAND_ACK after 3 tries' in h.message
    h2 = cm.send(mav.MAV_CMD_COMPONENT_ARM_DISARM, (1,), (1, 1), now=2.0)
    ack = mav.MAVLink_command_ack_message(mav.MAV_CMD_COMPONENT_ARM_DISARM,
                                          mav.MAV_RESULT_TEMPORARILY_REJECTED, 0, 0, 1, 191)
    assert cm.on_ack(ack, 2.1) is h2
    assert h2.message.endswith('MAV_RESULT_TEMPORARILY_REJECTED') and not h2.ok
    assert result_name(mav.MAV_RESULT_DENIED) == 'MAV_RESULT_DENIED'


def test_command_manager_queues_same_command():
    sent = []
    cm = CommandManager(sent.append, timeout=1.0, retries=0, own_ids=(1, 191))
    a = cm.send(mav.MAV_CMD_SET_MESSAGE_INTERVAL, (32, 2e4), (1, 1), 0.0)
    b = cm.send(mav.MAV_CMD_SET_MESSAGE_INTERVAL, (31, 2e4), (1, 1), 0.0)
    assert len(sent) == 1 and b.pending
    other = mav.MAVLink_command_ack_message(mav.MAV_CMD_SET_MESSAGE_INTERVAL, 0, 0, 0, 255, 190)
    assert cm.on_ack(other, 0.1) is None            # another GCS's answer
    ok = mav.MAVLink_command_ack_message(mav.MAV_CMD_SET_MESSAGE_INTERVAL, 0, 0, 0, 1, 191)
    assert cm.on_ack(ok, 0.1) is a and a.ok
    assert len(sent) == 2 and sent[1].param1 == 31.0
    c = cm.send(mav.MAV_CMD_SET_MESSAGE_INTERVAL, (245, 2e5), (1, 1), 0.2, supersede=True)
    assert not b.pending and 'superseded' in b.message and c.pending


def _heartbeat(src=(1, 1), mode=GUIDED, armed=True, mav_type=mav.MAV_TYPE_QUADROTOR):
    msg = mav.MAVLink_heartbeat_message(
        mav_type, mav.MAV_AUTOPILOT_ARDUPILOTMEGA,
        mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (mav.MAV_MODE_FLAG_SAFETY_ARMED if armed else 0),
        mode, mav.MAV_STATE_ACTIVE, 3)
    msg.get_srcSystem = lambda: src[0]
    msg.get_srcComponent = lambda: src[1]
    return msg


def test_link_monitor_targets_from_heartbeat_source():
    link = LinkMonitor(timeout=3.0)
    assert link.on_heartbeat(_heartbeat((255, 190), mav_type=mav.MAV_TYPE_GCS), 0.0) == []
    events = link.on_heartbeat(_heartbeat((1, 1)), 0.0)
    assert (link.target_system, link.target_component) == (1, 1) and link.up
    assert 'link up' in events[0] and link.mode == 'GUIDED' and link.armed
    link.on_heartbeat(_heartbeat((2, 1), mode=5), 0.5)   # another vehicle: ignored
    assert link.mode == 'GUIDED'
    assert link.update(2.9) == [] and link.up
    lost = link.update(3.1)
    assert not link.up and 'link lost' in lost[0]
    events = link.on_heartbeat(_heartbeat((1, 1), mode=5), 4.0)
    assert link.up and 'link recovered' in events[0] and 'mode GUIDED -> LOITER' in events
    only2 = LinkMonitor(target_system=2)
    only2.on_heartbeat(_heartbeat((1, 1)), 0.0)
    assert only2.target_system is None


def test_protocol_names_and_urls(tmp_path):
    assert mode_name(4) == 'GUIDED' and mode_name(9) == 'LAND' and mode_name(99) == 'MODE(99)'
    assert parse_fcu_url('/dev/ttyACM0:921600').baud == 921600
    assert parse_fcu_url('/dev/ttyUSB0', 57600).device == '/dev/ttyUSB0'
    assert parse_fcu_url('tcp:127.0.0.1:5760').kind == 'tcp'
    with pytest.raises(ValueError, match='fcu_url'):
        parse_fcu_url('udpin:127.0.0.1')
    key_file = tmp_path / 'key'
    key_file.write_text('ab' * 32 + '\n')
    key_file.chmod(0o600)
    key, warnings = load_signing_key(str(key_file))
    assert key == bytes([0xAB] * 32) and warnings == []
    key_file.chmod(0o644)
    assert 'readable by other users' in load_signing_key(str(key_file))[1][0]
    key_file.write_text('short')
    with pytest.raises(ValueError, match='signing_key_file'):
        load_signing_key(str(key_file))


def test_config_validation_names_parameter():
    with pytest.raises(ValueError, match="'setpoint_timeout'"):
        BridgeConfig(setpoint_timeout=0.0)
    with pytest.raises(ValueError, match="'watchdog_action'"):
        BridgeConfig(watchdog_action='panic')
    with pytest.raises(ValueError, match='fence_min'):
        BridgeConfig(fence_min=(0.0, 0.0, 5.0), fence_max=(1.0, 1.0, 4.0))
    with pytest.raises(ValueError, match='unknown bridge parameter'):
        BridgeConfig.from_mapping({'max_sped': 1.0})
