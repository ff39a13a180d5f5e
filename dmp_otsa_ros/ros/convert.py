"""
Every ROS message <-> numpy conversion of the package, in one place.

Conventions (REP-103/105, docs/interface.md): positions, velocities and
accelerations are ENU in frame ``map``; quaternions are ``(x, y, z, w)``; time
stamps on the numpy side are float seconds (``stamp``) plus exact integer
nanoseconds (``stamp_ns``) for ordering and duplicate checks.

nav_msgs/Odometry puts the pose in ``header.frame_id`` and the twist in
``child_frame_id``. On the numpy side (:class:`OdometryData`) the linear
velocity is always in the world frame (``frame_id``), so the conversions rotate
it with the attitude ``q`` (which maps child-frame vectors into the world):
``v_world = R(q) v_child`` and ``v_child = R(q)^T v_world``. The angular velocity
stays in the child frame, as in the message. The twist covariance is rotated
like the twist (its linear rows/columns are world-frame on the numpy side).

* ``vehicle/odometry``: child frame ``base_link`` (FLU body), orientation = the
  vehicle attitude.
* ``goal/odometry``: child frame ``landing_pad`` (:data:`GOAL_CHILD_FRAME`), the
  pad frame: origin at the pad centre, z up, x along the pad heading, so its
  orientation is the pure-yaw quaternion of the pad heading and its twist is the
  pad velocity rotated by minus that yaw (angular z = yaw rate). Consumers that
  use :func:`odometry_from_msg` get the world velocity back whatever the yaw.

Everything that reads a message validates it: non-finite numbers, a wrong
``frame_id``, a quaternion that is not a unit one or a malformed setpoint raise
``ValueError`` naming what was wrong. Builders refuse non-finite input too, so a
NaN never goes out on a topic.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any, Optional

import numpy as np
from builtin_interfaces.msg import Time as TimeMsg
from geometry_msgs.msg import Point, PoseStamped, Transform, Twist
from nav_msgs.msg import Odometry, Path
from std_msgs.msg import Float64, Header, String
from trajectory_msgs.msg import MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint
from visualization_msgs.msg import Marker, MarkerArray

from dmp_otsa_ros.core.frames import (BODY_FRAME, GOAL_CHILD_FRAME, WORLD_FRAME,
                                      quat_xyzw_to_rotation, quat_xyzw_to_yaw,
                                      yaw_to_quat_xyzw)
from dmp_otsa_ros.ros import cdr

__all__ = [
    'WORLD_FRAME', 'BODY_FRAME', 'GOAL_CHILD_FRAME',
    'time_to_ns', 'time_to_sec', 'ns_to_time', 'sec_to_time', 'to_time_msg',
    'OdometryData', 'odometry_to_msg', 'odometry_from_msg', 'OdometryState',
    'odometry_state_from_msg',
    'PoseData', 'pose_to_msg', 'pose_from_msg',
    'Setpoint', 'setpoint_to_msg', 'setpoint_from_msg',
    'float64_msg', 'string_msg',
    'odometry_state_from_cdr', 'pose_from_cdr', 'setpoint_from_cdr', 'setpoint_to_cdr',
    'odometry_to_cdr', 'pose_to_cdr', 'float64_to_cdr',
    'finite_vector', 'path_to_msg', 'plan_markers_to_msg',
]

_NS = 1_000_000_000
_INT32_MAX = 2 ** 31 - 1
_QUAT_NORM_TOL = 0.1  # a quaternion whose norm is off 1 by more than this is refused


# --------------------------------------------------------------------------- time

def time_to_ns(stamp: TimeMsg) -> int:
    """builtin_interfaces/Time to integer nanoseconds."""
    return int(stamp.sec) * _NS + int(stamp.nanosec)


def time_to_sec(stamp: TimeMsg) -> float:
    """builtin_interfaces/Time to float seconds."""
    return int(stamp.sec) + int(stamp.nanosec) * 1e-9


def ns_to_time(ns: int) -> TimeMsg:
    """Integer nanoseconds (>= 0, below 2**31 s) to builtin_interfaces/Time."""
    ns = int(ns)
    if ns < 0 or ns // _NS > _INT32_MAX:
        raise ValueError(f'time stamp {ns} ns is out of range: allowed [0, 2**31) s')
    return TimeMsg(sec=ns // _NS, nanosec=ns % _NS)


def sec_to_time(seconds: float) -> TimeMsg:
    """Float seconds (finite, >= 0) to builtin_interfaces/Time, rounded to 1 ns."""
    if not math.isfinite(seconds):
        raise ValueError(f'time stamp {seconds!r} s is not finite')
    return ns_to_time(round(seconds * _NS))


def to_time_msg(stamp: Any) -> TimeMsg:
    """Convert a builtin_interfaces/Time, an rclpy Time or float seconds to a Time."""
    if isinstance(stamp, TimeMsg):
        return stamp
    if hasattr(stamp, 'to_msg'):
        return stamp.to_msg()
    if isinstance(stamp, bool) or not isinstance(stamp, (int, float, np.floating, np.integer)):
        raise ValueError(f'time stamp {stamp!r} is invalid: expected a Time or float seconds')
    return sec_to_time(float(stamp))


# ------------------------------------------------------------------ validation

def finite_vector(name: str, value, size: int = 3) -> np.ndarray:
    """``value`` as a float array of shape ``(size,)``; ValueError naming ``name`` if not."""
    arr = np.asarray(value, dtype=float)
    if arr.shape != (size,):
        raise ValueError(f'{name} has shape {arr.shape}: expected ({size},)')
    if not np.all(np.isfinite(arr)):
        raise ValueError(f'{name} = {arr.tolist()} is not finite')
    return arr


def _unit_quaternion(name: str, value) -> np.ndarray:
    q = finite_vector(name, value, 4)
    norm = float(np.linalg.norm(q))
    if abs(norm - 1.0) > _QUAT_NORM_TOL:
        raise ValueError(f'{name} = {q.tolist()} is not a unit quaternion (norm {norm:.3g})')
    return q / norm


def _covariance(name: str, value) -> np.ndarray:
    if value is None:
        return np.zeros((6, 6))
    cov = np.asarray(value, dtype=float)
    if cov.shape == (36,):
        cov = cov.reshape(6, 6)
    if cov.shape != (6, 6):
        raise ValueError(f'{name} has shape {cov.shape}: expected (6, 6) or (36,)')
    if not np.all(np.isfinite(cov)):
        raise ValueError(f'{name} is not finite')
    return cov


def _check_frame(what: str, frame_id: str, expected: Optional[str]) -> None:
    if expected is not None and frame_id != expected:
        raise ValueError(f'{what} has frame_id {frame_id!r}: expected {expected!r}')


def _xyz(v) -> np.ndarray:
    return np.array([v.x, v.y, v.z], dtype=float)


def _set_xyz(target, v) -> None:
    target.x, target.y, target.z = float(v[0]), float(v[1]), float(v[2])


def _twist_rotation(rot: np.ndarray) -> np.ndarray:
    """6x6 block diag(R, I): child-frame twist -> (world linear, child angular)."""
    j = np.eye(6)
    j[:3, :3] = rot
    return j


# ------------------------------------------------------------------- odometry

@dataclass(frozen=True)
class OdometryData:
    """
    A nav_msgs/Odometry on the numpy side (velocity in the world frame).

    Attributes
    ----------
    stamp, stamp_ns : float s, int ns
    frame_id, child_frame_id : str
    position : (3,) m, in ``frame_id``
    orientation : (4,) unit quaternion xyzw, child frame in ``frame_id``
    velocity : (3,) m/s, in ``frame_id`` (rotated from the message's child frame)
    angular_velocity : (3,) rad/s, in ``child_frame_id`` (as in the message)
    pose_covariance : (6, 6), in ``frame_id`` (x, y, z, rot x, rot y, rot z)
    twist_covariance : (6, 6), linear rows/columns in ``frame_id``, angular ones in
        ``child_frame_id``

    """

    stamp: float
    stamp_ns: int
    frame_id: str
    child_frame_id: str
    position: np.ndarray
    orientation: np.ndarray
    velocity: np.ndarray
    angular_velocity: np.ndarray
    pose_covariance: np.ndarray
    twist_covariance: np.ndarray

    @property
    def yaw(self) -> float:
        """Yaw of ``orientation`` (rad, ENU, counter-clockwise from east)."""
        return quat_xyzw_to_yaw(self.orientation)

    @property
    def position_covariance(self) -> np.ndarray:
        """(3, 3) m^2, world frame."""
        return self.pose_covariance[:3, :3]

    @property
    def velocity_covariance(self) -> np.ndarray:
        """(3, 3) (m/s)^2, world frame."""
        return self.twist_covariance[:3, :3]


def odometry_to_msg(stamp, position, orientation, velocity, angular_velocity=(0.0, 0.0, 0.0),
                    *, pose_covariance=None, twist_covariance=None,
                    frame_id: str = WORLD_FRAME, child_frame_id: str = BODY_FRAME,
                    out: Optional[Odometry] = None) -> Odometry:
    """
    Build a nav_msgs/Odometry; ``velocity`` is given in the world frame.

    Parameters
    ----------
    stamp : Time, rclpy Time or float
        Header stamp (s when a float).
    position : (3,) sequence
        Position (m), ENU in ``frame_id``.
    orientation : (4,) sequence
        Quaternion xyzw, attitude of ``child_frame_id`` in ``frame_id``.
    velocity : (3,) sequence
        Velocity (m/s) in the world frame; written as ``R(q)^T velocity`` (child frame).
    angular_velocity : (3,) sequence
        Angular velocity (rad/s) in the child frame.
    pose_covariance : (6, 6) or (36,) array, optional
        Pose covariance (zeros when not given).
    twist_covariance : (6, 6) or (36,) array, optional
        Twist covariance (zeros when not given); linear block in the world frame,
        rotated into the child frame like the twist.
    frame_id, child_frame_id : str
        Header and child frames.
    out : Odometry, optional
        A message to fill again instead of a new one (a publisher serialises at
        ``publish()``, so reusing it is safe); every field is written.

    """
    p, q, lin, ang, pose_cov, twist_cov = _odometry_fields(
        position, orientation, velocity, angular_velocity, pose_covariance, twist_covariance)
    msg = out if out is not None else Odometry()
    _set_stamp(msg.header, stamp)
    if msg.header.frame_id != frame_id:
        msg.header.frame_id = frame_id
    if msg.child_frame_id != child_frame_id:
        msg.child_frame_id = child_frame_id
    pose, twist = msg.pose, msg.twist
    t = pose.pose.position
    t.x, t.y, t.z = p
    o = pose.pose.orientation
    o.x, o.y, o.z, o.w = q
    v = twist.twist.linear
    v.x, v.y, v.z = lin
    a = twist.twist.angular
    a.x, a.y, a.z = ang
    if pose_cov is not None:
        pose.covariance[:] = pose_cov
    elif out is not None:                 # else the new message's own zeros
        pose.covariance.fill(0.0)
    if twist_cov is not None:
        twist.covariance[:] = twist_cov
    elif out is not None:
        twist.covariance.fill(0.0)
    return msg


def _odometry_fields(position, orientation, velocity, angular_velocity, pose_covariance,
                     twist_covariance) -> tuple:
    """
    Check and convert what :func:`odometry_to_msg` writes (its ValueErrors name the field).

    Return the position, the unit quaternion and the child-frame twist ``R(q)^T v`` and
    angular velocity as float tuples, and the two covariances as (36,) arrays (the
    twist's rotated like the twist) or None when not given.
    """
    p = _floats('odometry position', position)
    x, y, z, w = _unit_floats('odometry orientation', orientation)
    vx, vy, vz = _floats('odometry velocity', velocity)
    ang = _floats('odometry angular_velocity', angular_velocity)
    pose_cov = None if pose_covariance is None else \
        _covariance('odometry pose_covariance', pose_covariance).ravel()
    twist_cov = None if twist_covariance is None else \
        _covariance('odometry twist_covariance', twist_covariance)
    # R(q) (frames.quat_xyzw_to_rotation) in floats; the twist is R^T v
    r00, r01, r02 = 1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)
    r10, r11, r12 = 2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)
    r20, r21, r22 = 2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)
    lin = (r00 * vx + r10 * vy + r20 * vz, r01 * vx + r11 * vy + r21 * vz,
           r02 * vx + r12 * vy + r22 * vz)
    if twist_cov is not None:
        j = _twist_rotation(np.array([[r00, r10, r20], [r01, r11, r21], [r02, r12, r22]]))
        twist_cov = (j @ twist_cov @ j.T).ravel()
    return p, (x, y, z, w), lin, ang, pose_cov, twist_cov


def _floats(name: str, value, size: int = 3) -> tuple:
    """:func:`finite_vector` as a tuple of floats, without numpy for a plain 3- or 4-vector."""
    if isinstance(value, np.ndarray):
        items = value.tolist() if value.shape == (size,) else None
    else:
        items = value if isinstance(value, (tuple, list)) and len(value) == size else None
    if items is not None:
        try:
            items = tuple(float(c) for c in items)
        except (TypeError, ValueError):
            items = None
        if items is not None and all(map(math.isfinite, items)):
            return items
    return tuple(finite_vector(name, value, size).tolist())   # its named error, or converted


def _unit_floats(name: str, value) -> tuple:
    """:func:`_unit_quaternion` as four floats."""
    q = _floats(name, value, 4)
    norm = math.sqrt(sum(c * c for c in q))
    if abs(norm - 1.0) > _QUAT_NORM_TOL:
        raise ValueError(f'{name} = {list(q)} is not a unit quaternion (norm {norm:.3g})')
    return tuple(c / norm for c in q)


def odometry_from_msg(msg: Odometry, *, frame_id: Optional[str] = WORLD_FRAME,
                      child_frame_id: Optional[str] = None) -> OdometryData:
    """
    Read a nav_msgs/Odometry; the twist is rotated into the world frame.

    ``frame_id`` / ``child_frame_id`` are the expected frames (None: any).
    Raises ValueError for a wrong frame, non-finite numbers or a non-unit quaternion.
    """
    _check_frame('odometry header', msg.header.frame_id, frame_id)
    _check_frame('odometry child frame', msg.child_frame_id, child_frame_id)
    pose = msg.pose.pose
    p = finite_vector('odometry position', _xyz(pose.position))
    o = pose.orientation
    q = _unit_quaternion('odometry orientation', (o.x, o.y, o.z, o.w))
    v_child = finite_vector('odometry twist linear', _xyz(msg.twist.twist.linear))
    w = finite_vector('odometry twist angular', _xyz(msg.twist.twist.angular))
    pose_cov = _covariance('odometry pose covariance', msg.pose.covariance)
    twist_cov = _covariance('odometry twist covariance', msg.twist.covariance)
    rot = quat_xyzw_to_rotation(q)
    j = _twist_rotation(rot)
    return OdometryData(
        stamp=time_to_sec(msg.header.stamp), stamp_ns=time_to_ns(msg.header.stamp),
        frame_id=msg.header.frame_id, child_frame_id=msg.child_frame_id,
        position=p, orientation=q, velocity=rot @ v_child, angular_velocity=w,
        pose_covariance=pose_cov, twist_covariance=j @ twist_cov @ j.T)


@dataclass(frozen=True)
class OdometryState:
    """What a consumer of the state needs from a nav_msgs/Odometry (velocity world frame)."""

    stamp: float
    position: tuple           # m, in the message's frame_id
    velocity: tuple           # m/s, world frame
    yaw: float                # rad, ENU


def odometry_state_from_msg(msg: Odometry, *,
                            frame_id: Optional[str] = WORLD_FRAME) -> OdometryState:
    """
    Read the stamp, position, world velocity and yaw of a nav_msgs/Odometry, fast.

    The same checks and error texts as :func:`odometry_from_msg` (frame, finite
    numbers covariances included, unit quaternion) in plain floats, without
    building the rotated covariances. :func:`odometry_state_from_cdr` reads the
    same from the message's bytes.
    """
    _check_frame('odometry header', msg.header.frame_id, frame_id)
    pose, twist = msg.pose.pose, msg.twist.twist
    p, o, lin, ang = pose.position, pose.orientation, twist.linear, twist.angular
    return _odometry_state(
        msg.header.stamp.sec, msg.header.stamp.nanosec, (p.x, p.y, p.z),
        (o.x, o.y, o.z, o.w), (lin.x, lin.y, lin.z), (ang.x, ang.y, ang.z),
        float(np.sum(msg.pose.covariance)), float(np.sum(msg.twist.covariance)))


def _odometry_state(sec: int, nanosec: int, p: tuple, q: tuple, lin: tuple, ang: tuple,
                    pose_cov_sum: float, twist_cov_sum: float) -> OdometryState:
    """Check and convert the fields of :func:`odometry_state_from_msg`, as floats."""
    p = _finite_floats('odometry position', p)
    x, y, z, w = q
    norm = math.sqrt(x * x + y * y + z * z + w * w)
    if not math.isfinite(norm):
        raise ValueError(f'odometry orientation = {[x, y, z, w]} is not finite')
    if abs(norm - 1.0) > _QUAT_NORM_TOL:
        raise ValueError(f'odometry orientation = {[x, y, z, w]} is not a unit quaternion '
                         f'(norm {norm:.3g})')
    x, y, z, w = x / norm, y / norm, z / norm, w / norm
    vx, vy, vz = _finite_floats('odometry twist linear', lin)
    _finite_floats('odometry twist angular', ang)
    for name, total in (('pose', pose_cov_sum), ('twist', twist_cov_sum)):
        if not math.isfinite(total):       # a sum is finite only if every term is (or huge)
            raise ValueError(f'odometry {name} covariance is not finite')
    velocity = ((1 - 2 * (y * y + z * z)) * vx + 2 * (x * y - z * w) * vy
                + 2 * (x * z + y * w) * vz,
                2 * (x * y + z * w) * vx + (1 - 2 * (x * x + z * z)) * vy
                + 2 * (y * z - x * w) * vz,
                2 * (x * z - y * w) * vx + 2 * (y * z + x * w) * vy
                + (1 - 2 * (x * x + y * y)) * vz)
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return OdometryState(sec + nanosec * 1e-9, p, velocity, yaw)


def _finite_floats(name: str, v: tuple) -> tuple:
    x, y, z = v
    if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z)):
        raise ValueError(f'{name} = {[x, y, z]} is not finite')
    return v


# ----------------------------------------------------------------------- pose

@dataclass(frozen=True)
class PoseData:
    """
    A geometry_msgs/PoseStamped on the numpy side.

    ``position`` (3,) m in ``frame_id``; ``orientation`` (4,) unit quaternion xyzw.
    """

    stamp: float
    stamp_ns: int
    frame_id: str
    position: np.ndarray
    orientation: np.ndarray

    @property
    def yaw(self) -> float:
        """Yaw of ``orientation`` (rad, ENU)."""
        return quat_xyzw_to_yaw(self.orientation)


def pose_to_msg(stamp, position, orientation=(0.0, 0.0, 0.0, 1.0), *,
                frame_id: str = WORLD_FRAME) -> PoseStamped:
    """Build a geometry_msgs/PoseStamped (position m, orientation xyzw)."""
    p = finite_vector('pose position', position)
    q = _unit_quaternion('pose orientation', orientation)
    msg = PoseStamped()
    msg.header.stamp = to_time_msg(stamp)
    msg.header.frame_id = frame_id
    _set_xyz(msg.pose.position, p)
    o = msg.pose.orientation
    o.x, o.y, o.z, o.w = (float(c) for c in q)
    return msg


def pose_from_msg(msg: PoseStamped, *, frame_id: Optional[str] = WORLD_FRAME) -> PoseData:
    """Read a geometry_msgs/PoseStamped; ValueError for a wrong frame or bad numbers."""
    _check_frame('pose header', msg.header.frame_id, frame_id)
    p, o = msg.pose.position, msg.pose.orientation
    return _pose_data(msg.header.stamp.sec, msg.header.stamp.nanosec, msg.header.frame_id,
                      (p.x, p.y, p.z), (o.x, o.y, o.z, o.w))


def _pose_data(sec: int, nanosec: int, frame_id: str, p, q) -> PoseData:
    """Check the values of :func:`pose_from_msg` in floats (the numpy checks' texts)."""
    p = _floats('pose position', p)
    q = _unit_floats('pose orientation', q)
    return PoseData(stamp=sec + nanosec * 1e-9, stamp_ns=sec * _NS + nanosec, frame_id=frame_id,
                    position=np.array(p), orientation=np.array(q))


# ------------------------------------------------------------------- setpoint

@dataclass(frozen=True)
class Setpoint:
    """One planner setpoint: (3,) ENU arrays in ``map`` and a yaw (rad, ENU)."""

    stamp: float
    stamp_ns: int
    position: np.ndarray      # m
    velocity: np.ndarray      # m/s
    acceleration: np.ndarray  # m/s^2
    yaw: float                # rad, counter-clockwise from east


def _stamp_parts(stamp) -> tuple:
    """``(sec, nanosec)`` of ``stamp`` (anything :func:`to_time_msg` takes)."""
    if hasattr(stamp, 'seconds_nanoseconds'):          # an rclpy Time: no message built
        sec, nanosec = stamp.seconds_nanoseconds()
        if sec < 0 or sec > _INT32_MAX:
            raise ValueError(f'time stamp {stamp!r} is out of range: allowed [0, 2**31) s')
        return sec, nanosec
    t = to_time_msg(stamp)
    return t.sec, t.nanosec


def _set_stamp(header, stamp) -> None:
    """Write ``stamp`` (anything :func:`to_time_msg` takes) into ``header.stamp`` in place."""
    header.stamp.sec, header.stamp.nanosec = _stamp_parts(stamp)


def _empty_setpoint() -> MultiDOFJointTrajectory:
    msg = MultiDOFJointTrajectory()
    msg.joint_names = [BODY_FRAME]
    msg.points = [MultiDOFJointTrajectoryPoint(
        transforms=[Transform()], velocities=[Twist()], accelerations=[Twist()])]
    return msg


def _setpoint_values(position, velocity, acceleration, yaw) -> tuple:
    """Check a setpoint to build and return its floats; ValueError names a non-finite one."""
    p = _floats('setpoint position', position)
    v = _floats('setpoint velocity', velocity)
    a = _floats('setpoint acceleration', acceleration)
    yaw = float(yaw)
    if not math.isfinite(yaw):
        raise ValueError(f'setpoint yaw = {yaw!r} is not finite')
    return p, v, a, yaw


def setpoint_to_msg(stamp, position, velocity, acceleration, yaw: float, *,
                    frame_id: str = WORLD_FRAME,
                    out: Optional[MultiDOFJointTrajectory] = None) -> MultiDOFJointTrajectory:
    """
    Build the one-point MultiDOFJointTrajectory of ``planner/setpoint``.

    ``transforms[0].translation`` = position (m), ``transforms[0].rotation`` = the
    yaw quaternion, ``velocities[0].linear`` = velocity (m/s),
    ``accelerations[0].linear`` = acceleration (m/s^2); ``time_from_start`` 0.
    ``out``: a message made by this function to fill again instead of a new one
    (a publisher serialises at ``publish()``, so reusing it is safe and faster).
    Raises ValueError for non-finite input, so no NaN setpoint is ever built.
    """
    p, v, a, yaw = _setpoint_values(position, velocity, acceleration, yaw)
    msg = out if out is not None else _empty_setpoint()
    _set_stamp(msg.header, stamp)
    if msg.header.frame_id != frame_id:
        msg.header.frame_id = frame_id
    point = msg.points[0]
    tf = point.transforms[0]
    t, r = tf.translation, tf.rotation
    t.x, t.y, t.z = p
    r.x = r.y = 0.0                               # the pure-yaw quaternion (frames.py)
    r.z, r.w = math.sin(yaw / 2.0), math.cos(yaw / 2.0)
    lv, la = point.velocities[0].linear, point.accelerations[0].linear
    lv.x, lv.y, lv.z = v
    la.x, la.y, la.z = a
    return msg


def setpoint_from_msg(msg: MultiDOFJointTrajectory, *,
                      frame_id: Optional[str] = WORLD_FRAME) -> Setpoint:
    """
    Read a ``planner/setpoint``; ValueError names what is malformed.

    Requires exactly one point with exactly one transform, velocity and
    acceleration, finite numbers, a unit pure-yaw rotation and the frame ``map``.
    """
    _check_frame('setpoint header', msg.header.frame_id, frame_id)
    if len(msg.points) != 1:
        raise ValueError(f'setpoint has {len(msg.points)} points: expected exactly 1')
    point = msg.points[0]
    for field in ('transforms', 'velocities', 'accelerations'):
        n = len(getattr(point, field))
        if n != 1:
            raise ValueError(f'setpoint point has {n} {field}: expected exactly 1')
    tf = point.transforms[0]
    t, r = tf.translation, tf.rotation
    v, a = point.velocities[0].linear, point.accelerations[0].linear
    return _setpoint_data(msg.header.stamp.sec, msg.header.stamp.nanosec,
                          (t.x, t.y, t.z), (r.x, r.y, r.z, r.w), (v.x, v.y, v.z),
                          (a.x, a.y, a.z))


def _setpoint_data(sec: int, nanosec: int, p, q, v, a) -> Setpoint:
    """Check the values of :func:`setpoint_from_msg` (after its shape checks), in floats."""
    p = _floats('setpoint position', p)
    x, y, z, w = _unit_floats('setpoint rotation', q)
    if abs(x) > 1e-3 or abs(y) > 1e-3:
        raise ValueError(f'setpoint rotation = {[x, y, z, w]} is not a pure yaw rotation')
    v = _floats('setpoint velocity', v)
    a = _floats('setpoint acceleration', a)
    return Setpoint(stamp=sec + nanosec * 1e-9, stamp_ns=sec * _NS + nanosec,
                    position=np.array(p), velocity=np.array(v), acceleration=np.array(a),
                    yaw=math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z)))


# ---------------------------------------------------------------- std_msgs

def float64_msg(value: float, out: Optional[Float64] = None) -> Float64:
    """std_msgs/Float64 of a finite float (``out``: a message to fill again instead)."""
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f'Float64 value {value!r} is not finite')
    if out is None:
        return Float64(data=value)
    out.data = value
    return out


def string_msg(text: str) -> String:
    """std_msgs/String."""
    return String(data=str(text))


# ------------------------------------------------------------- the plan, visible

_PLAN_NS = 'planner'
_MARKER_IDS = {'pad': 0, 'setpoint': 1, 'error circle': 2}


def path_to_msg(stamp, positions, yaws, step: float, *, frame_id: str = WORLD_FRAME) -> Path:
    """
    Build the nav_msgs/Path of a rolled-out plan: pose ``i`` stamped ``stamp + i step``.

    ``positions`` (n, 3) m and ``yaws`` (n,) rad; ValueError if any is not finite.
    """
    pts = np.asarray(positions, dtype=float)
    yaw = np.asarray(yaws, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 3 or yaw.shape != (len(pts),):
        raise ValueError(f'path has shapes {pts.shape} and {yaw.shape}: expected (n, 3), (n,)')
    if not (np.all(np.isfinite(pts)) and np.all(np.isfinite(yaw))):
        raise ValueError('path has non-finite points')
    t0 = time_to_ns(to_time_msg(stamp))
    step_ns = round(float(step) * _NS)
    msg = Path()
    msg.header.stamp = ns_to_time(t0)
    msg.header.frame_id = frame_id
    qz, qw = np.sin(0.5 * yaw).tolist(), np.cos(0.5 * yaw).tolist()   # pure-yaw quaternions
    for i, (x, y, z) in enumerate(pts.tolist()):
        pose = PoseStamped()
        pose.header.stamp = ns_to_time(t0 + i * step_ns)
        pose.header.frame_id = frame_id
        pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = x, y, z
        pose.pose.orientation.z, pose.pose.orientation.w = qz[i], qw[i]
        msg.poses.append(pose)
    return msg


def _marker(header, key: str, kind: int, rgba) -> Marker:
    m = Marker(header=header, ns=_PLAN_NS, id=_MARKER_IDS[key], type=kind, action=Marker.ADD)
    m.color.r, m.color.g, m.color.b, m.color.a = (float(c) for c in rgba)
    m.pose.orientation.w = 1.0
    return m


def _deleted(header, key: str) -> Marker:
    return Marker(header=header, ns=_PLAN_NS, id=_MARKER_IDS[key], action=Marker.DELETE)


def plan_markers_to_msg(stamp, pad, pad_yaw: float, pad_size: float, setpoint, vehicle,
                        error: float, *, frame_id: str = WORLD_FRAME,
                        circle_points: int = 36) -> MarkerArray:
    """
    Build planner/markers: the pad (a flat box ``pad_size`` wide), the setpoint, the error circle.

    The error circle is a horizontal ring of radius ``error`` (m) around the vehicle.
    An item that is None (not known yet) is sent as a DELETE of its marker, so an
    old one does not stay on the screen.
    """
    header = Header(stamp=to_time_msg(stamp), frame_id=frame_id)
    out = MarkerArray()
    if pad is None:
        out.markers.append(_deleted(header, 'pad'))
    else:
        m = _marker(header, 'pad', Marker.CUBE, (0.1, 0.7, 0.2, 0.6))
        _set_xyz(m.pose.position, finite_vector('pad position', pad))
        q = yaw_to_quat_xyzw(float(pad_yaw))
        o = m.pose.orientation
        o.x, o.y, o.z, o.w = (float(c) for c in q)
        m.scale.x = m.scale.y = float(pad_size)
        m.scale.z = 0.02
        out.markers.append(m)
    if setpoint is None:
        out.markers.append(_deleted(header, 'setpoint'))
    else:
        m = _marker(header, 'setpoint', Marker.SPHERE, (0.1, 0.3, 1.0, 0.9))
        _set_xyz(m.pose.position, finite_vector('setpoint position', setpoint))
        m.scale.x = m.scale.y = m.scale.z = 0.08
        out.markers.append(m)
    if vehicle is None:
        out.markers.append(_deleted(header, 'error circle'))
    else:
        centre = finite_vector('vehicle position', vehicle)
        radius = float(error)
        if not math.isfinite(radius) or radius < 0.0:
            raise ValueError(f'error circle radius {radius!r} is invalid: expected >= 0 m')
        m = _marker(header, 'error circle', Marker.LINE_STRIP, (1.0, 0.4, 0.0, 0.9))
        m.scale.x = 0.01                                    # line width
        angles = np.linspace(0.0, 2.0 * math.pi, circle_points + 1)
        m.points = [Point(x=float(centre[0] + radius * math.cos(a)),
                          y=float(centre[1] + radius * math.sin(a)), z=float(centre[2]))
                    for a in angles]
        out.markers.append(m)
    return out


# -------------------------------------------------- serialized messages (bytes)
#
# The hot topics as their CDR bytes (cdr.py): a subscription with ``raw=True``
# hands the callback ``bytes``, ``Publisher.publish`` takes them. Each reader makes
# the same checks with the same error texts as its ``*_from_msg`` twin (they share
# the code after the fields are read), each builder the bytes that rclpy would
# serialize from its ``*_to_msg`` twin (test/ros/test_convert_cdr.py compares both
# ways, on rclpy's own serializer).

def _malformed(what: str, exc: Exception) -> ValueError:
    return ValueError(f'{what} message is malformed: {exc}')


def odometry_state_from_cdr(data: bytes, *,
                            frame_id: Optional[str] = WORLD_FRAME) -> OdometryState:
    """Read a serialized nav_msgs/Odometry as :func:`odometry_state_from_msg` reads one."""
    try:
        r = cdr.Reader(data)
        sec, nanosec = r.stamp()
        frame = r.string()
        r.skip_string()                                  # child_frame_id
        f = r.doubles(85)                                # pose, its covariance, twist, its
    except cdr.Malformed as exc:                         # covariance
        raise _malformed('odometry', exc) from None
    _check_frame('odometry header', frame, frame_id)
    return _odometry_state(sec, nanosec, f[0:3], f[3:7], f[43:46], f[46:49],
                           sum(f[7:43]), sum(f[49:85]))


def pose_from_cdr(data: bytes, *, frame_id: Optional[str] = WORLD_FRAME) -> PoseData:
    """Read a serialized geometry_msgs/PoseStamped as :func:`pose_from_msg` reads one."""
    try:
        r = cdr.Reader(data)
        sec, nanosec = r.stamp()
        frame = r.string()
        f = r.doubles(7)
    except cdr.Malformed as exc:
        raise _malformed('pose', exc) from None
    _check_frame('pose header', frame, frame_id)
    return _pose_data(sec, nanosec, frame, f[0:3], f[3:7])


def setpoint_from_cdr(data: bytes, *, frame_id: Optional[str] = WORLD_FRAME) -> Setpoint:
    """Read a serialized MultiDOFJointTrajectory as :func:`setpoint_from_msg` reads one."""
    try:
        r = cdr.Reader(data)
        sec, nanosec = r.stamp()
        frame = r.string()
        for _ in range(r.u32()):                         # joint_names
            r.skip_string()
        _check_frame('setpoint header', frame, frame_id)
        points = r.u32()
        if points != 1:
            raise ValueError(f'setpoint has {points} points: expected exactly 1')
        fields = {}
        for field, size in (('transforms', 7), ('velocities', 6), ('accelerations', 6)):
            n = r.u32()
            if n != 1:
                raise ValueError(f'setpoint point has {n} {field}: expected exactly 1')
            fields[field] = r.doubles(size)
        r.stamp()                                        # time_from_start: not used
    except cdr.Malformed as exc:
        raise _malformed('setpoint', exc) from None
    tf, v, a = fields['transforms'], fields['velocities'], fields['accelerations']
    return _setpoint_data(sec, nanosec, tf[0:3], tf[3:7], v[0:3], a[0:3])


_ZEROS_36 = (0.0,) * 36
_FLOAT64 = cdr.Layout().doubles(1).compile()


@functools.lru_cache(maxsize=None)
def _setpoint_layout(frame_id: str) -> cdr.Layout:
    return (cdr.Layout().stamp().string(frame_id)
            .count(1).string(BODY_FRAME)                 # joint_names
            .count(1)                                    # points
            .count(1).doubles(3).doubles(2, 0.0).doubles(2)       # transforms: yaw rotation
            .count(1).doubles(3).doubles(3, 0.0)         # velocities
            .count(1).doubles(3).doubles(3, 0.0)         # accelerations
            .count(0).count(0)                           # time_from_start
            .compile())


@functools.lru_cache(maxsize=None)
def _odometry_layout(frame_id: str, child_frame_id: str) -> cdr.Layout:
    return (cdr.Layout().stamp().string(frame_id).string(child_frame_id)
            .doubles(3 + 4 + 36 + 3 + 3 + 36).compile())    # pose, cov, twist, cov


@functools.lru_cache(maxsize=None)
def _pose_layout(frame_id: str) -> cdr.Layout:
    return cdr.Layout().stamp().string(frame_id).doubles(7).compile()


def setpoint_to_cdr(stamp, position, velocity, acceleration, yaw: float, *,
                    frame_id: str = WORLD_FRAME) -> bytes:
    """Serialize what :func:`setpoint_to_msg` builds from the same arguments (same checks)."""
    p, v, a, yaw = _setpoint_values(position, velocity, acceleration, yaw)
    sec, nanosec = _stamp_parts(stamp)
    return _setpoint_layout(frame_id).pack(
        sec, nanosec, *p, math.sin(yaw / 2.0), math.cos(yaw / 2.0), *v, *a)


def odometry_to_cdr(stamp, position, orientation, velocity, angular_velocity=(0.0, 0.0, 0.0),
                    *, pose_covariance=None, twist_covariance=None,
                    frame_id: str = WORLD_FRAME, child_frame_id: str = BODY_FRAME) -> bytes:
    """Serialize what :func:`odometry_to_msg` builds from the same arguments (same checks)."""
    p, q, lin, ang, pose_cov, twist_cov = _odometry_fields(
        position, orientation, velocity, angular_velocity, pose_covariance, twist_covariance)
    return _odometry_layout(frame_id, child_frame_id).pack(
        *_stamp_parts(stamp), *p, *q,
        *(_ZEROS_36 if pose_cov is None else pose_cov.tolist()), *lin, *ang,
        *(_ZEROS_36 if twist_cov is None else twist_cov.tolist()))


def pose_to_cdr(stamp, position, orientation=(0.0, 0.0, 0.0, 1.0), *,
                frame_id: str = WORLD_FRAME) -> bytes:
    """Serialize what :func:`pose_to_msg` builds from the same arguments (same checks)."""
    p = finite_vector('pose position', position)
    q = _unit_quaternion('pose orientation', orientation)
    return _pose_layout(frame_id).pack(*_stamp_parts(stamp), *p.tolist(), *q.tolist())


def float64_to_cdr(value: float) -> bytes:
    """Serialize the std_msgs/Float64 of :func:`float64_msg` (a finite float)."""
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f'Float64 value {value!r} is not finite')
    return _FLOAT64.pack(value)
