"""
convert's serialized-message paths against rclpy's own serializer.

Each ``*_to_cdr`` must give bytes that rclpy deserializes into the message its
``*_to_msg`` twin builds, and each ``*_from_cdr`` must read what rclpy serialized
exactly as its ``*_from_msg`` twin reads the message: the same values, and the same
error for every bad message.
"""

import math

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped, Transform, Twist
from hypothesis import given, settings
from hypothesis import strategies as st
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message, serialize_message
from rclpy.time import Time
from std_msgs.msg import Float64
from trajectory_msgs.msg import MultiDOFJointTrajectory

from dmp_otsa_ros.core.frames import yaw_to_quat_xyzw
from dmp_otsa_ros.ros import cdr
from dmp_otsa_ros.ros import convert as cv

finite = st.floats(-1e3, 1e3, allow_nan=False)
vec3 = st.tuples(finite, finite, finite)
frames = st.sampled_from(['map', 'm', 'odom', 'world_ned', 'a_long_frame_name_x', ''])
stamps = st.integers(0, 2 ** 31 - 1).flatmap(
    lambda s: st.integers(0, 999_999_999).map(lambda n: Time(seconds=s, nanoseconds=n)))
SETTINGS = settings(max_examples=60, deadline=None, derandomize=True)


def _same(a, b) -> None:
    """Two results of a reader: equal dataclasses, their arrays compared exactly."""
    assert type(a) is type(b)
    for name in a.__dataclass_fields__:
        x, y = getattr(a, name), getattr(b, name)
        if isinstance(x, np.ndarray):
            assert np.array_equal(x, y), name
        else:
            assert x == y, name


def _error(fn, *args, **kwargs) -> str:
    with pytest.raises(ValueError) as info:
        fn(*args, **kwargs)
    return str(info.value)


# ------------------------------------------------------------------------ builders

@SETTINGS
@given(stamp=stamps, p=vec3, v=vec3, a=vec3, yaw=st.floats(-7.0, 7.0), frame=frames)
def test_setpoint_bytes_are_what_rclpy_makes_of_the_message(stamp, p, v, a, yaw, frame):
    raw = cv.setpoint_to_cdr(stamp, p, v, a, yaw, frame_id=frame)
    expected = cv.setpoint_to_msg(stamp, p, v, a, yaw, frame_id=frame)
    assert deserialize_message(raw, MultiDOFJointTrajectory) == expected
    assert len(raw) == len(serialize_message(expected))


@SETTINGS
@given(stamp=st.one_of(stamps, st.floats(0.0, 1e9)), p=vec3, v=vec3, w=vec3,
       yaw=st.floats(-3.2, 3.2), tilt=st.floats(-0.5, 0.5), frame=frames, child=frames,
       covariances=st.booleans())
def test_odometry_bytes_are_what_rclpy_makes_of_the_message(stamp, p, v, w, yaw, tilt, frame,
                                                            child, covariances):
    q = yaw_to_quat_xyzw(yaw) * math.cos(tilt) + np.array([math.sin(tilt), 0, 0, 0])
    extra = {}
    if covariances:
        rng = np.random.default_rng(len(frame) + 7 * len(child))
        extra = dict(pose_covariance=rng.normal(size=(6, 6)), twist_covariance=rng.normal(size=36))
    args = (stamp, p, q, v, w)
    raw = cv.odometry_to_cdr(*args, frame_id=frame, child_frame_id=child, **extra)
    expected = cv.odometry_to_msg(*args, frame_id=frame, child_frame_id=child, **extra)
    back = deserialize_message(raw, Odometry)
    assert back.header == expected.header and back.child_frame_id == expected.child_frame_id
    assert back.pose.pose == expected.pose.pose and back.twist.twist == expected.twist.twist
    assert np.array_equal(back.pose.covariance, expected.pose.covariance)
    assert np.array_equal(back.twist.covariance, expected.twist.covariance)


@SETTINGS
@given(stamp=st.one_of(stamps, st.floats(0.0, 1e9)), p=vec3, yaw=st.floats(-3.2, 3.2),
       frame=frames)
def test_pose_bytes_are_what_rclpy_makes_of_the_message(stamp, p, yaw, frame):
    q = yaw_to_quat_xyzw(yaw)
    raw = cv.pose_to_cdr(stamp, p, q, frame_id=frame)
    assert deserialize_message(raw, PoseStamped) == cv.pose_to_msg(stamp, p, q, frame_id=frame)


def test_float64_bytes_are_what_rclpy_makes_of_the_message():
    for value in (0.0, -1.5, 1e300, 0.123456789):
        assert cv.float64_to_cdr(value) == serialize_message(cv.float64_msg(value))


@pytest.mark.parametrize('bad', [
    dict(position=(math.nan, 0, 0)), dict(velocity=(0, math.inf, 0)),
    dict(acceleration=(0, 0, -math.inf)), dict(yaw=math.nan), dict(position=(1, 2))])
def test_the_setpoint_builders_refuse_the_same_input_with_the_same_words(bad):
    args = dict(stamp=1.0, position=(1, 2, 3), velocity=(0, 0, 0), acceleration=(0, 0, 0),
                yaw=0.0)
    args.update(bad)
    assert _error(cv.setpoint_to_cdr, **args) == _error(cv.setpoint_to_msg, **args)


@pytest.mark.parametrize('bad', [dict(position=(0, math.nan, 0)), dict(orientation=(0, 0, 0, 0)),
                                 dict(stamp=2.0 ** 40)])
def test_the_pose_builders_refuse_the_same_input_with_the_same_words(bad):
    args = dict(stamp=1.0, position=(1, 2, 3), orientation=(0, 0, 0, 1))
    args.update(bad)
    assert _error(cv.pose_to_cdr, **args) == _error(cv.pose_to_msg, **args)


@pytest.mark.parametrize('bad', [
    dict(position=(math.nan, 0, 0)), dict(orientation=(0, 0, 0, 2.0)),
    dict(velocity=(0, math.inf, 0)), dict(angular_velocity=(math.nan, 0, 0)),
    dict(pose_covariance=np.full(36, math.nan)), dict(twist_covariance=np.zeros(5)),
    dict(stamp=-1.0)])
def test_the_odometry_builders_refuse_the_same_input_with_the_same_words(bad):
    args = dict(stamp=1.0, position=(1, 2, 3), orientation=(0, 0, 0, 1), velocity=(0, 0, 0))
    args.update(bad)
    assert _error(cv.odometry_to_cdr, **args) == _error(cv.odometry_to_msg, **args)


def test_float64_bytes_refuse_a_non_finite_value():
    assert _error(cv.float64_to_cdr, math.nan) == _error(cv.float64_msg, math.nan)


# ------------------------------------------------------------------------- readers

@SETTINGS
@given(stamp=stamps, p=vec3, v=vec3, w=vec3, yaw=st.floats(-3.2, 3.2),
       tilt=st.floats(-0.5, 0.5), child=frames, scale=st.floats(0.95, 1.05))
def test_odometry_state_read_from_bytes_is_the_one_read_from_the_message(stamp, p, v, w, yaw,
                                                                         tilt, child, scale):
    q = (yaw_to_quat_xyzw(yaw) * math.cos(tilt) + np.array([0, math.sin(tilt), 0, 0])) * scale
    msg = cv.odometry_to_msg(stamp, p, q / scale, v, w, child_frame_id=child,
                             pose_covariance=np.eye(6))
    o = msg.pose.pose.orientation
    o.x, o.y, o.z, o.w = (float(c) for c in q)          # a not quite unit quaternion
    _same(cv.odometry_state_from_cdr(serialize_message(msg)), cv.odometry_state_from_msg(msg))


def _bad_odometry(case: str) -> Odometry:
    msg = cv.odometry_to_msg(3.5, (1, 2, 3), (0, 0, 0, 1), (0.1, 0.2, 0.3))
    if case == 'frame':
        msg.header.frame_id = 'odom'
    elif case == 'position':
        msg.pose.pose.position.y = math.nan
    elif case == 'quaternion':
        msg.pose.pose.orientation.w = 3.0
    elif case == 'quaternion nan':
        msg.pose.pose.orientation.x = math.nan
    elif case == 'linear':
        msg.twist.twist.linear.z = math.inf
    elif case == 'angular':
        msg.twist.twist.angular.x = -math.inf
    elif case == 'pose covariance':
        msg.pose.covariance[17] = math.nan
    elif case == 'twist covariance':
        msg.twist.covariance[0], msg.twist.covariance[1] = math.inf, -math.inf
    return msg


@pytest.mark.parametrize('case', ['frame', 'position', 'quaternion', 'quaternion nan',
                                  'linear', 'angular', 'pose covariance', 'twist covariance'])
def test_a_bad_odometry_is_refused_from_bytes_with_the_message_words(case):
    msg = _bad_odometry(case)
    text = _error(cv.odometry_state_from_cdr, serialize_message(msg))
    assert text == _error(cv.odometry_state_from_msg, msg)
    assert text.startswith('odometry')


def test_an_odometry_read_from_bytes_of_any_frame_when_none_is_expected():
    msg = _bad_odometry('frame')
    state = cv.odometry_state_from_cdr(serialize_message(msg), frame_id=None)
    _same(state, cv.odometry_state_from_msg(msg, frame_id=None))


@SETTINGS
@given(stamp=stamps, p=vec3, yaw=st.floats(-3.2, 3.2), frame=frames)
def test_a_pose_read_from_bytes_is_the_one_read_from_the_message(stamp, p, yaw, frame):
    msg = cv.pose_to_msg(stamp, p, yaw_to_quat_xyzw(yaw), frame_id=frame)
    raw = serialize_message(msg)
    _same(cv.pose_from_cdr(raw, frame_id=frame), cv.pose_from_msg(msg, frame_id=frame))
    _same(cv.pose_from_cdr(raw, frame_id=None), cv.pose_from_msg(msg, frame_id=None))


@pytest.mark.parametrize('case', ['frame', 'nan', 'quaternion'])
def test_a_bad_pose_is_refused_from_bytes_with_the_message_words(case):
    msg = cv.pose_to_msg(1.0, (1, 2, 3))
    if case == 'frame':
        msg.header.frame_id = 'odom'
    elif case == 'nan':
        msg.pose.position.x = math.nan
    else:
        msg.pose.orientation.w = 0.0
    assert _error(cv.pose_from_cdr, serialize_message(msg)) == _error(cv.pose_from_msg, msg)


@SETTINGS
@given(stamp=stamps, p=vec3, v=vec3, a=vec3, yaw=st.floats(-3.2, 3.2), frame=frames)
def test_a_setpoint_read_from_bytes_is_the_one_read_from_the_message(stamp, p, v, a, yaw, frame):
    msg = cv.setpoint_to_msg(stamp, p, v, a, yaw, frame_id=frame)
    _same(cv.setpoint_from_cdr(serialize_message(msg), frame_id=frame),
          cv.setpoint_from_msg(msg, frame_id=frame))


def _bad_setpoint(case: str) -> MultiDOFJointTrajectory:
    msg = cv.setpoint_to_msg(2.0, (1, 2, 3), (0, 0, 0), (0, 0, 0), 0.5)
    point = msg.points[0]
    if case == 'frame':
        msg.header.frame_id = 'odom'
    elif case == 'no points':
        msg.points = []
    elif case == 'two points':
        msg.points = [point, point]
    elif case == 'two transforms':
        point.transforms = [Transform(), Transform()]
    elif case == 'no velocities':
        point.velocities = []
    elif case == 'two accelerations':
        point.accelerations = [Twist(), Twist()]
    elif case == 'nan position':
        point.transforms[0].translation.x = math.nan
    elif case == 'tilted':
        r = point.transforms[0].rotation
        r.x, r.y, r.z, r.w = 0.3, 0.0, 0.0, math.sqrt(1 - 0.09)
    elif case == 'zero rotation':
        point.transforms[0].rotation.w = 0.0
        point.transforms[0].rotation.z = 0.0
    elif case == 'nan velocity':
        point.velocities[0].linear.y = math.nan
    elif case == 'inf acceleration':
        point.accelerations[0].linear.z = math.inf
    elif case == 'no joint names':                      # fine: the names are not read
        msg.joint_names = []
    elif case == 'three joint names':
        msg.joint_names = ['a', 'bc', 'def']
    return msg


@pytest.mark.parametrize('case', [
    'frame', 'no points', 'two points', 'two transforms', 'no velocities',
    'two accelerations', 'nan position', 'tilted', 'zero rotation', 'nan velocity',
    'inf acceleration'])
def test_a_bad_setpoint_is_refused_from_bytes_with_the_message_words(case):
    msg = _bad_setpoint(case)
    text = _error(cv.setpoint_from_cdr, serialize_message(msg))
    assert text == _error(cv.setpoint_from_msg, msg)
    assert text.startswith('setpoint')


@pytest.mark.parametrize('case', ['no joint names', 'three joint names'])
def test_the_joint_names_of_a_setpoint_do_not_matter_in_bytes_either(case):
    msg = _bad_setpoint(case)
    _same(cv.setpoint_from_cdr(serialize_message(msg)), cv.setpoint_from_msg(msg))


# ----------------------------------------------------------------- malformed bytes

@pytest.mark.parametrize('reader, what, msg', [
    (cv.odometry_state_from_cdr, 'odometry', cv.odometry_to_msg(1.0, (0, 0, 0), (0, 0, 0, 1),
                                                                (0, 0, 0))),
    (cv.pose_from_cdr, 'pose', cv.pose_to_msg(1.0, (0, 0, 0))),
    (cv.setpoint_from_cdr, 'setpoint', cv.setpoint_to_msg(1.0, (0, 0, 0), (0, 0, 0),
                                                          (0, 0, 0), 0.0))])
def test_truncated_or_foreign_bytes_are_refused_by_name(reader, what, msg):
    raw = serialize_message(msg)
    for cut in (0, 3, 4, 9, 13, len(raw) // 2, len(raw) - 8):
        text = _error(reader, raw[:cut])
        assert text.startswith(f'{what} message is malformed'), text
    text = _error(reader, b'\x01\x00' + raw[2:])         # big-endian CDR: not ours
    assert 'not a little-endian CDR' in text
    # another type on the topic: a Float64 is far too short for any of them
    assert _error(reader, serialize_message(Float64(data=1.0))).startswith(what)


def test_a_string_that_is_not_utf8_is_refused():
    raw = bytearray(serialize_message(cv.pose_to_msg(1.0, (0, 0, 0))))
    raw[16] = 0xff                       # first byte of frame_id 'map' (after its length)
    assert 'not UTF-8' in _error(cv.pose_from_cdr, bytes(raw))


def test_a_layout_packs_padding_as_zeros_and_counts_its_values():
    layout = cdr.Layout().stamp().string('ab').doubles(1).compile()
    raw = layout.pack(5, 6, 1.5)
    assert raw == cdr.HEADER + bytes([5, 0, 0, 0, 6, 0, 0, 0, 3, 0, 0, 0]) + b'ab\x00' \
        + b'\x00' + np.float64(1.5).tobytes()         # padded to 16 bytes after the header
    assert layout.size == len(raw)
    with pytest.raises(TypeError):
        layout.pack(1, 2)
