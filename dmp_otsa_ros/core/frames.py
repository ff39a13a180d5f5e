"""
Frame conventions, in one place (numpy only).

ROS side (REP-103): world ENU (x east, y north, z up), body FLU (x forward,
y left, z up), quaternions ordered ``(x, y, z, w)``, yaw counter-clockwise from
east. MAVLink / ArduPilot side: world NED (x north, y east, z down), body FRD
(x forward, y right, z down), quaternions ordered ``(w, x, y, z)``, yaw
clockwise from north.

Both changes of axes are proper rotations by pi, so each conversion is its own
inverse:

* ENU <-> NED: ``(x, y, z) -> (y, x, -z)`` (rotation by pi about (1, 1, 0)/sqrt 2);
* FLU <-> FRD: ``(x, y, z) -> (x, -y, -z)`` (rotation by pi about body x).

An attitude ``q_enu_flu`` (rotates FLU vectors into ENU) becomes
``q_ned_frd = q_M * q_enu_flu * q_B`` with ``q_M`` the ENU<->NED rotation and
``q_B`` the FLU<->FRD one.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    'WORLD_FRAME', 'BODY_FRAME', 'GOAL_CHILD_FRAME',
    'enu_to_ned', 'ned_to_enu', 'flu_to_frd', 'frd_to_flu',
    'quat_multiply', 'xyzw_to_wxyz', 'wxyz_to_xyzw',
    'quat_enu_flu_to_ned_frd', 'quat_ned_frd_to_enu_flu',
    'yaw_enu_to_ned', 'yaw_ned_to_enu', 'wrap_pi',
    'yaw_to_quat_xyzw', 'quat_xyzw_to_yaw', 'quat_xyzw_to_rotation',
]

WORLD_FRAME = 'map'            #: the world frame of every topic (ENU)
BODY_FRAME = 'base_link'       #: the vehicle body frame (FLU), child of vehicle/odometry
GOAL_CHILD_FRAME = 'landing_pad'  #: child frame of goal/odometry (pad centre, z up, x heading)

_S = math.sqrt(0.5)
_Q_ENU_NED = np.array([_S, _S, 0.0, 0.0])   # xyzw: pi about (1, 1, 0)/sqrt(2)
_Q_FLU_FRD = np.array([1.0, 0.0, 0.0, 0.0])  # xyzw: pi about body x


def enu_to_ned(v) -> np.ndarray:
    """ENU vector(s) ``(..., 3)`` to NED: ``(y, x, -z)``."""
    v = np.asarray(v, dtype=float)
    return np.stack([v[..., 1], v[..., 0], -v[..., 2]], axis=-1)


ned_to_enu = enu_to_ned  # the same involution


def flu_to_frd(v) -> np.ndarray:
    """FLU body vector(s) ``(..., 3)`` to FRD: ``(x, -y, -z)``."""
    v = np.asarray(v, dtype=float)
    return np.stack([v[..., 0], -v[..., 1], -v[..., 2]], axis=-1)


frd_to_flu = flu_to_frd  # the same involution


def quat_multiply(a, b) -> np.ndarray:
    """Hamilton product ``a * b`` of quaternions in ``(x, y, z, w)`` order."""
    ax, ay, az, aw = np.asarray(a, dtype=float)
    bx, by, bz, bw = np.asarray(b, dtype=float)
    return np.array([
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    ])


def xyzw_to_wxyz(q) -> np.ndarray:
    """ROS order ``(x, y, z, w)`` to MAVLink order ``(w, x, y, z)``."""
    q = np.asarray(q, dtype=float)
    return np.array([q[3], q[0], q[1], q[2]])


def wxyz_to_xyzw(q) -> np.ndarray:
    """Reorder a quaternion from MAVLink ``(w, x, y, z)`` to ROS ``(x, y, z, w)``."""
    q = np.asarray(q, dtype=float)
    return np.array([q[1], q[2], q[3], q[0]])


def _canonical(q: np.ndarray) -> np.ndarray:
    q = q / np.linalg.norm(q)
    return -q if q[3] < 0 else q


def quat_enu_flu_to_ned_frd(q_xyzw) -> np.ndarray:
    """Attitude of FLU in ENU (xyzw) to attitude of FRD in NED (xyzw), w >= 0."""
    return _canonical(quat_multiply(quat_multiply(_Q_ENU_NED, q_xyzw), _Q_FLU_FRD))


quat_ned_frd_to_enu_flu = quat_enu_flu_to_ned_frd  # the same involution


def wrap_pi(angle: float) -> float:
    """Wrap an angle to ``[-pi, pi)``."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def yaw_enu_to_ned(yaw_enu: float) -> float:
    """ENU yaw (CCW from east) to NED yaw (CW from north): ``pi/2 - yaw``, wrapped."""
    return wrap_pi(math.pi / 2.0 - yaw_enu)


yaw_ned_to_enu = yaw_enu_to_ned  # the same involution


def yaw_to_quat_xyzw(yaw: float) -> np.ndarray:
    """Quaternion (xyzw) of a pure rotation by ``yaw`` about z."""
    return np.array([0.0, 0.0, math.sin(yaw / 2.0), math.cos(yaw / 2.0)])


def quat_xyzw_to_yaw(q) -> float:
    """Yaw (rotation about z, ZYX convention) of a quaternion in xyzw order."""
    x, y, z, w = np.asarray(q, dtype=float)
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def quat_xyzw_to_rotation(q) -> np.ndarray:
    """Rotation matrix (3, 3) of a unit quaternion in xyzw order."""
    x, y, z, w = np.asarray(q, dtype=float) / np.linalg.norm(q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])
