"""dmp_otsa_ros.ros.convert and .parameters: message <-> numpy, validation, descriptors."""

import math

import numpy as np
import pytest
from builtin_interfaces.msg import Time
from hypothesis import given, settings
from hypothesis import strategies as st
from rcl_interfaces.msg import ParameterType

from dmp_otsa_ros.core.frames import quat_multiply, yaw_to_quat_xyzw
from dmp_otsa_ros.core.params import PLANNER_PARAM_SPECS, ParamSpec
from dmp_otsa_ros.ros import convert as cv
from dmp_otsa_ros.ros.parameters import descriptor_from_spec, planner_descriptors, validate_value

finite = st.floats(-100.0, 100.0, allow_nan=False)
vec3 = st.tuples(finite, finite, finite)


def _attitude(roll, pitch, yaw):
    qx = np.array([math.sin(roll / 2), 0.0, 0.0, math.cos(roll / 2)])
    qy = np.array([0.0, math.sin(pitch / 2), 0.0, math.cos(pitch / 2)])
    return quat_multiply(yaw_to_quat_xyzw(yaw), quat_multiply(qy, qx))


@settings(max_examples=50, deadline=None, derandomize=True)
@given(p=vec3, v=vec3, w=vec3, rpy=st.tuples(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0),
                                             st.floats(-3.1, 3.1)))
def test_odometry_round_trip_keeps_the_world_velocity(p, v, w, rpy):
    q = _attitude(*rpy)
    cov = np.diag(np.arange(1.0, 7.0))
    msg = cv.odometry_to_msg(12.25, p, q, v, w, twist_covariance=cov)
    back = cv.odometry_from_msg(msg, child_frame_id='base_link')
    assert np.allclose(back.position, p) and np.allclose(back.velocity, v, atol=1e-9)
    assert np.allclose(back.angular_velocity, w)
    assert np.allclose(back.twist_covariance, cov, atol=1e-9)
    assert back.stamp == 12.25 and back.stamp_ns == 12_250_000_000


def test_odometry_twist_is_in_the_child_frame():
    """A vehicle yawed 90 deg flying east has forward velocity 0, lateral -1 (FLU)."""
    msg = cv.odometry_to_msg(1.0, (0, 0, 0), yaw_to_quat_xyzw(math.pi / 2), (1.0, 0.0, 0.0))
    body = msg.twist.twist.linear
    assert (body.x, body.y, body.z) == pytest.approx((0.0, -1.0, 0.0), abs=1e-12)
    assert msg.header.frame_id == 'map' and msg.child_frame_id == 'base_link'


def test_odometry_validation_names_what_is_wrong():
    good = cv.odometry_to_msg(1.0, (0, 0, 0), (0, 0, 0, 1), (0, 0, 0))
    good.header.frame_id = 'odom'
    with pytest.raises(ValueError, match="frame_id 'odom'"):
        cv.odometry_from_msg(good)
    good.header.frame_id = 'map'
    good.twist.twist.linear.z = math.inf
    with pytest.raises(ValueError, match='twist linear'):
        cv.odometry_from_msg(good)
    good.twist.twist.linear.z = 0.0
    good.pose.pose.orientation.w = 0.0
    with pytest.raises(ValueError, match='not a unit quaternion'):
        cv.odometry_from_msg(good)
    with pytest.raises(ValueError, match='odometry velocity'):
        cv.odometry_to_msg(1.0, (0, 0, 0), (0, 0, 0, 1), (math.nan, 0, 0))


def test_a_refilled_odometry_message_equals_a_new_one_and_keeps_no_old_field():
    rclpy_time = pytest.importorskip('rclpy.time')
    q = _attitude(0.1, -0.2, 0.7)
    cov = np.diag(np.arange(1.0, 7.0))
    out = cv.odometry_to_msg(3.5, (1, 2, 3), q, (0.5, -0.25, 0.1), (0.0, 0.1, 0.2),
                             pose_covariance=cov, twist_covariance=cov,
                             child_frame_id='landing_pad')
    stamp = rclpy_time.Time(seconds=7, nanoseconds=250)
    again = cv.odometry_to_msg(stamp, (4, 5, 6), (0, 0, 0, 1), (1, 0, 0), out=out)
    fresh = cv.odometry_to_msg(stamp, (4, 5, 6), (0, 0, 0, 1), (1, 0, 0))
    assert again is out and again == fresh          # covariances back to zeros, frames too
    with pytest.raises(ValueError, match='odometry position has shape'):
        cv.odometry_to_msg(1.0, (0, 0), (0, 0, 0, 1), (0, 0, 0), out=out)
    with pytest.raises(ValueError, match=r'odometry orientation = \[0.0, 0.0, 0.0, 0.5\] is '
                       'not a unit quaternion'):
        cv.odometry_to_msg(1.0, (0, 0, 0), (0, 0, 0, 0.5), (0, 0, 0), out=out)
    assert out == fresh                             # a refused input leaves it untouched
    sp = cv.setpoint_to_msg(stamp, np.ones(3), np.zeros(3), np.zeros(3), 0.4)
    assert sp.header.stamp == stamp.to_msg()
    assert cv.setpoint_from_msg(sp).yaw == pytest.approx(0.4)


def test_pose_round_trip_and_validation():
    q = yaw_to_quat_xyzw(0.4)
    pose = cv.pose_from_msg(cv.pose_to_msg(3.5, (1.0, 2.0, 3.0), q))
    assert np.allclose(pose.position, (1, 2, 3)) and pose.yaw == pytest.approx(0.4)
    msg = cv.pose_to_msg(3.5, (1.0, 2.0, 3.0))
    msg.pose.position.x = math.nan
    with pytest.raises(ValueError, match='pose position'):
        cv.pose_from_msg(msg)


@settings(max_examples=50, deadline=None, derandomize=True)
@given(p=vec3, v=vec3, a=vec3, yaw=st.floats(-3.14, 3.14))
def test_setpoint_round_trip(p, v, a, yaw):
    msg = cv.setpoint_to_msg(cv.sec_to_time(7.0), p, v, a, yaw)
    sp = cv.setpoint_from_msg(msg)
    assert np.allclose(sp.position, p) and np.allclose(sp.velocity, v)
    assert np.allclose(sp.acceleration, a) and sp.yaw == pytest.approx(yaw, abs=1e-9)
    assert msg.header.frame_id == 'map' and len(msg.points) == 1


def test_malformed_setpoints_are_refused_with_the_reason():
    msg = cv.setpoint_to_msg(1.0, (0, 0, 1), (0, 0, 0), (0, 0, 0), 0.0)
    msg.points[0].velocities.append(msg.points[0].velocities[0])
    with pytest.raises(ValueError, match='2 velocities'):
        cv.setpoint_from_msg(msg)
    msg.points = []
    with pytest.raises(ValueError, match='0 points'):
        cv.setpoint_from_msg(msg)
    msg = cv.setpoint_to_msg(1.0, (0, 0, 1), (0, 0, 0), (0, 0, 0), 0.0)
    msg.header.frame_id = 'base_link'
    with pytest.raises(ValueError, match="frame_id 'base_link'"):
        cv.setpoint_from_msg(msg)
    msg.header.frame_id = 'map'
    r = msg.points[0].transforms[0].rotation
    r.x, r.w = math.sqrt(0.5), math.sqrt(0.5)               # a roll: not a yaw setpoint
    with pytest.raises(ValueError, match='pure yaw'):
        cv.setpoint_from_msg(msg)
    with pytest.raises(ValueError, match='setpoint yaw'):
        cv.setpoint_to_msg(1.0, (0, 0, 1), (0, 0, 0), (0, 0, 0), math.nan)


def test_time_conversions():
    assert cv.time_to_ns(Time(sec=3, nanosec=5)) == 3_000_000_005
    assert cv.time_to_sec(cv.ns_to_time(1_500_000_000)) == 1.5
    assert cv.sec_to_time(2.25) == Time(sec=2, nanosec=250_000_000)
    with pytest.raises(ValueError, match='not finite'):
        cv.sec_to_time(math.inf)
    with pytest.raises(ValueError, match='out of range'):
        cv.ns_to_time(-1)
    assert cv.float64_msg(0.5).data == 0.5
    with pytest.raises(ValueError, match='not finite'):
        cv.float64_msg(math.nan)


def test_planner_descriptors_have_types_ranges_and_descriptions():
    descriptors = planner_descriptors()
    assert set(descriptors) == set(PLANNER_PARAM_SPECS)
    for name, d in descriptors.items():
        spec = PLANNER_PARAM_SPECS[name]
        assert d.description and d.additional_constraints
        if spec.kind == 'float':
            assert d.type == ParameterType.PARAMETER_DOUBLE
            assert (d.floating_point_range[0].from_value,
                    d.floating_point_range[0].to_value) == (spec.low, spec.high)
        elif spec.kind == 'int':
            assert d.type == ParameterType.PARAMETER_INTEGER and d.integer_range
        elif spec.kind == 'vector3':
            assert d.type == ParameterType.PARAMETER_DOUBLE_ARRAY
    assert descriptors['rate_hz'].description.endswith('[Hz]')


def test_validate_value_covers_bool_and_string_kinds():
    flag = ParamSpec('flag', True, 'bool', 'a flag')
    name = ParamSpec('frame', 'map', 'string', 'a frame')
    assert validate_value(flag, False) is False
    with pytest.raises(ValueError, match="'flag'"):
        validate_value(flag, 1)
    with pytest.raises(ValueError, match="'frame'"):
        validate_value(name, '')
    assert descriptor_from_spec(flag).type == ParameterType.PARAMETER_BOOL


@settings(max_examples=50, deadline=None, derandomize=True)
@given(p=vec3, v=vec3, rpy=st.tuples(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0),
                                     st.floats(-3.1, 3.1)))
def test_the_fast_odometry_state_reads_what_odometry_from_msg_reads(p, v, rpy):
    msg = cv.odometry_to_msg(3.5, p, _attitude(*rpy), v, (0.1, 0.2, 0.3),
                             pose_covariance=np.eye(6))
    full, fast = cv.odometry_from_msg(msg), cv.odometry_state_from_msg(msg)
    assert fast.stamp == full.stamp == 3.5
    assert np.allclose(fast.position, full.position)
    assert np.allclose(fast.velocity, full.velocity, atol=1e-9)
    assert fast.yaw == pytest.approx(full.yaw, abs=1e-12)


@pytest.mark.parametrize('spoil, match', [
    (lambda m: setattr(m.header, 'frame_id', 'odom'), "frame_id 'odom'"),
    (lambda m: setattr(m.pose.pose.position, 'y', math.nan), 'odometry position'),
    (lambda m: setattr(m.twist.twist.linear, 'z', math.inf), 'twist linear'),
    (lambda m: setattr(m.twist.twist.angular, 'x', math.nan), 'twist angular'),
    (lambda m: setattr(m.pose.pose.orientation, 'w', 0.0), 'not a unit quaternion'),
    (lambda m: setattr(m.pose.pose.orientation, 'x', math.nan), 'orientation'),
    (lambda m: m.pose.covariance.__setitem__(7, math.nan), 'covariance'),
    (lambda m: m.twist.covariance.__setitem__(0, math.inf), 'covariance'),
])
def test_the_fast_odometry_state_refuses_what_odometry_from_msg_refuses(spoil, match):
    msg = cv.odometry_to_msg(1.0, (0, 0, 0), (0, 0, 0, 1), (0, 0, 0))
    spoil(msg)
    with pytest.raises(ValueError, match=match):
        cv.odometry_from_msg(msg)
    with pytest.raises(ValueError, match=match):
        cv.odometry_state_from_msg(msg)


def test_plan_path_and_markers_refuse_nan_and_delete_what_is_unknown():
    from visualization_msgs.msg import Marker

    from dmp_otsa_ros.ros.convert import path_to_msg, plan_markers_to_msg
    path = path_to_msg(2.0, [[0.0, 0.0, 1.0], [0.5, 0.0, 0.5]], [0.0, math.pi / 2], 0.05)
    assert [p.header.stamp.nanosec for p in path.poses] == [0, 50_000_000]
    q = path.poses[1].pose.orientation
    assert (q.z, q.w) == pytest.approx((math.sin(math.pi / 4), math.cos(math.pi / 4)))
    with pytest.raises(ValueError, match='non-finite'):
        path_to_msg(2.0, [[0.0, math.nan, 1.0]], [0.0], 0.05)
    markers = plan_markers_to_msg(2.0, None, 0.0, 1.0, None, (0.0, 0.0, 1.0), 0.1)
    actions = {m.id: m.action for m in markers.markers}
    assert actions == {0: Marker.DELETE, 1: Marker.DELETE, 2: Marker.ADD}
    ring = markers.markers[2].points
    assert all(math.hypot(p.x, p.y) == pytest.approx(0.1) and p.z == 1.0 for p in ring)
    with pytest.raises(ValueError, match='radius'):
        plan_markers_to_msg(2.0, None, 0.0, 1.0, None, (0.0, 0.0, 1.0), math.nan)
