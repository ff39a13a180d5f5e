"""
Vehicle state in (LOCAL_POSITION_NED, ATTITUDE_QUATERNION), motion capture out, time.

Motion capture goes out as VISION_POSITION_ESTIMATE or ODOMETRY (:func:`odometry_estimate`).

Conversions go through :mod:`dmp_otsa_ros.core.frames`: NED -> ENU for position
and velocity, FRD-in-NED -> FLU-in-ENU for the attitude, FRD -> FLU for body
rates, MAVLink ``(w, x, y, z)`` -> ROS ``(x, y, z, w)``. No ROS here.

Stamps: the autopilot stamps its messages with ``time_boot_ms`` (its own clock
since boot). :class:`BootTimeMapper` maps that to the receiver's clock (ROS time)
with a minimum filter on ``t_rx - t_boot``: each message arrives at
``t_rx = t_boot + offset + latency`` with latency >= 0, so the smallest
``t_rx - t_boot`` seen is the best estimate of ``offset``. The estimate may
rise by ``drift_rate`` seconds per second (clock skew between the two clocks)
and is re-anchored when the autopilot reboots (its boot time goes backwards)
or the receiver's clock jumps (the two disagree by more than ``reset_jump`` s).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from dmp_otsa_ros.core.frames import (enu_to_ned, frd_to_flu, ned_to_enu,
                                      quat_enu_flu_to_ned_frd, quat_ned_frd_to_enu_flu,
                                      quat_xyzw_to_rotation, wxyz_to_xyzw)
from dmp_otsa_ros.mavlink.protocol import mav

__all__ = [
    'MAX_POSITION_M', 'MAX_SPEED_MPS', 'MAX_RATE_RADPS', 'QUAT_NORM_TOLERANCE',
    'BootTimeMapper', 'OdometrySample', 'decode_local_position', 'decode_attitude',
    'odometry_sample', 'vision_position_estimate', 'odometry_estimate', 'euler_from_quat_xyzw',
]

#: A LOCAL_POSITION_NED farther than this from the EKF origin is implausible (m).
MAX_POSITION_M = 10000.0
#: A velocity faster than this is implausible for a quadrotor (m/s).
MAX_SPEED_MPS = 60.0
#: A body rate faster than this is implausible (rad/s), about 1150 deg/s.
MAX_RATE_RADPS = 20.0
#: |norm(q) - 1| above this is not an attitude quaternion (dimensionless).
QUAT_NORM_TOLERANCE = 0.05


class BootTimeMapper:
    """
    Map autopilot boot time (s) to receiver time (s) with a minimum filter.

    Parameters
    ----------
    drift_rate : float, s/s
        How fast the offset estimate may rise without new minima (clock skew).
    reset_jump : float, s
        Re-anchor when a new offset candidate exceeds the estimate by more than this.

    """

    def __init__(self, drift_rate: float = 1.0e-3, reset_jump: float = 1.0):
        self.drift_rate = float(drift_rate)
        self.reset_jump = float(reset_jump)
        self.offset: float | None = None
        self.resets = 0
        self._last_boot = -math.inf
        self._last_rx = 0.0

    def reset(self):
        """Forget the offset: the next message anchors it again (an autopilot reboot)."""
        if self.offset is not None:
            self.resets += 1
        self.offset = None
        self._last_boot = -math.inf

    def stamp(self, boot_s: float, rx_s: float) -> float:
        """Receiver time of an event the autopilot stamped ``boot_s``, received at ``rx_s``."""
        candidate = rx_s - boot_s
        if self.offset is None:
            self.offset = candidate
        elif boot_s < self._last_boot - 1.0 or candidate - self.offset > self.reset_jump:
            self.offset = candidate
            self.resets += 1
        else:
            risen = self.offset + self.drift_rate * max(0.0, rx_s - self._last_rx)
            self.offset = min(candidate, risen)
        self._last_boot = boot_s
        self._last_rx = rx_s
        return boot_s + self.offset


def _check_finite(name: str, values) -> np.ndarray:
    arr = np.asarray(values, dtype=float)
    if not np.all(np.isfinite(arr)):
        raise ValueError(f'{name} has non-finite values {arr.tolist()}')
    return arr


def decode_local_position(msg) -> tuple[np.ndarray, np.ndarray]:
    """LOCAL_POSITION_NED -> (position ENU m, velocity ENU m/s); ValueError if bad."""
    pos = _check_finite('LOCAL_POSITION_NED position', (msg.x, msg.y, msg.z))
    vel = _check_finite('LOCAL_POSITION_NED velocity', (msg.vx, msg.vy, msg.vz))
    if np.max(np.abs(pos)) > MAX_POSITION_M:
        raise ValueError(f'LOCAL_POSITION_NED position {pos.tolist()} is implausible '
                         f'(beyond {MAX_POSITION_M:g} m)')
    if np.linalg.norm(vel) > MAX_SPEED_MPS:
        raise ValueError(f'LOCAL_POSITION_NED velocity {vel.tolist()} is implausible '
                         f'(faster than {MAX_SPEED_MPS:g} m/s)')
    return ned_to_enu(pos), ned_to_enu(vel)


def decode_attitude(msg) -> tuple[np.ndarray, np.ndarray]:
    """ATTITUDE_QUATERNION -> (attitude FLU in ENU as xyzw, body rates FLU rad/s)."""
    q_wxyz = _check_finite('ATTITUDE_QUATERNION q', (msg.q1, msg.q2, msg.q3, msg.q4))
    rates = _check_finite('ATTITUDE_QUATERNION rates',
                          (msg.rollspeed, msg.pitchspeed, msg.yawspeed))
    norm = float(np.linalg.norm(q_wxyz))
    if abs(norm - 1.0) > QUAT_NORM_TOLERANCE:
        raise ValueError(f'ATTITUDE_QUATERNION q {q_wxyz.tolist()} has norm {norm:.3f}, '
                         'not a unit quaternion')
    if np.max(np.abs(rates)) > MAX_RATE_RADPS:
        raise ValueError(f'ATTITUDE_QUATERNION rates {rates.tolist()} are implausible '
                         f'(beyond {MAX_RATE_RADPS:g} rad/s)')
    q_enu_flu = quat_ned_frd_to_enu_flu(wxyz_to_xyzw(q_wxyz))
    return q_enu_flu, frd_to_flu(rates)


@dataclass(frozen=True)
class OdometrySample:
    """
    One vehicle state for ``vehicle/odometry``.

    stamp : float, s (receiver / ROS time)
    position : (3,) ENU ``map``, m
    orientation : (4,) xyzw, FLU ``base_link`` in ENU ``map``
    velocity : (3,) ENU ``map``, m/s (the world-frame velocity)
    linear_body : (3,) FLU ``base_link``, m/s (nav_msgs twist: in the child frame)
    angular_body : (3,) FLU ``base_link``, rad/s
    """

    stamp: float
    position: np.ndarray
    orientation: np.ndarray
    velocity: np.ndarray
    linear_body: np.ndarray
    angular_body: np.ndarray


def odometry_sample(stamp: float, position, velocity, q_enu_flu, rates_flu) -> OdometrySample:
    """Combine position/velocity (ENU) and attitude; the twist is rotated into FLU body."""
    rot = quat_xyzw_to_rotation(q_enu_flu)   # FLU -> ENU
    velocity = np.asarray(velocity, dtype=float)
    return OdometrySample(float(stamp), np.asarray(position, dtype=float),
                          np.asarray(q_enu_flu, dtype=float), velocity,
                          rot.T @ velocity, np.asarray(rates_flu, dtype=float))


def euler_from_quat_xyzw(q) -> tuple[float, float, float]:
    """Roll, pitch, yaw (rad, ZYX Tait-Bryan) of a unit quaternion in xyzw order."""
    r = quat_xyzw_to_rotation(q)
    roll = math.atan2(r[2, 1], r[2, 2])
    pitch = -math.asin(max(-1.0, min(1.0, r[2, 0])))
    yaw = math.atan2(r[1, 0], r[0, 0])
    return roll, pitch, yaw


def _mocap_pose(position_enu, q_enu_flu) -> tuple[np.ndarray, np.ndarray]:
    """Return a checked mocap pose as (position NED, quaternion FRD-in-NED xyzw)."""
    pos = _check_finite('mocap position', position_enu)
    q = _check_finite('mocap orientation', q_enu_flu)
    if pos.shape != (3,) or q.shape != (4,):
        raise ValueError(f'mocap pose has shapes {pos.shape} and {q.shape}, expected (3,), (4,)')
    norm = float(np.linalg.norm(q))
    if abs(norm - 1.0) > QUAT_NORM_TOLERANCE:
        raise ValueError(f'mocap orientation {q.tolist()} has norm {norm:.3f}, '
                         'not a unit quaternion')
    return enu_to_ned(pos), quat_enu_flu_to_ned_frd(q / norm)


def vision_position_estimate(usec: int, position_enu, q_enu_flu, reset_counter: int = 0):
    """
    VISION_POSITION_ESTIMATE of a motion-capture pose (ENU ``map``, FLU body).

    Position NED (m), attitude as roll/pitch/yaw of FRD in NED (rad); the
    covariance is sent as unknown (first element NaN, as the message defines).
    Raises ValueError for a non-finite pose or a quaternion that is not unit.
    """
    ned, q_ned_frd = _mocap_pose(position_enu, q_enu_flu)
    roll, pitch, yaw = euler_from_quat_xyzw(q_ned_frd)
    covariance = [math.nan] + [0.0] * 20
    return mav.MAVLink_vision_position_estimate_message(
        int(usec), float(ned[0]), float(ned[1]), float(ned[2]), roll, pitch, yaw,
        covariance, int(reset_counter) & 0xFF)


def odometry_estimate(usec: int, position_enu, q_enu_flu, velocity_enu, quality: int = 0,
                      reset_counter: int = 0):
    """
    ODOMETRY of a motion-capture pose and velocity (ENU ``map``, FLU body), as ArduPilot wants.

    ArduPilot (``GCS_MAVLINK::handle_odometry``, the non-GPS position estimation guide)
    takes ODOMETRY only with ``frame_id`` MAV_FRAME_LOCAL_FRD and ``child_frame_id``
    MAV_FRAME_BODY_FRD: the position is NED of the map origin (m), ``q`` the FRD body
    in it (w, x, y, z), the velocity in the body FRD frame (ArduPilot rotates it by
    ``q`` into NED and fuses it). Unknown is NaN: the angular rates, and the first
    element of both covariances (ArduPilot then uses its VISO_POS_M_NSE /
    VISO_VEL_M_NSE noise). ``quality`` (0 = unknown, 1 worst .. 100 best) is compared
    with VISO_QUAL_MIN; ``estimator_type`` is MAV_ESTIMATOR_TYPE_MOCAP. The velocity
    is required: ArduPilot does not check it for NaN. ValueError for bad numbers.
    """
    ned, q_ned_frd = _mocap_pose(position_enu, q_enu_flu)
    vel_ned = enu_to_ned(_check_finite('mocap velocity', velocity_enu))
    if np.linalg.norm(vel_ned) > MAX_SPEED_MPS:
        raise ValueError(f'mocap velocity {vel_ned.tolist()} m/s is implausible (faster than '
                         f'{MAX_SPEED_MPS:g} m/s)')
    vel_frd = quat_xyzw_to_rotation(q_ned_frd).T @ vel_ned       # NED -> body FRD
    quality = int(quality)
    if not 0 <= quality <= 100:
        raise ValueError(f'ODOMETRY quality {quality} is out of range: allowed [0, 100]')
    w = float(q_ned_frd[3])
    unknown = [math.nan] + [0.0] * 20
    return mav.MAVLink_odometry_message(
        int(usec), mav.MAV_FRAME_LOCAL_FRD, mav.MAV_FRAME_BODY_FRD,
        float(ned[0]), float(ned[1]), float(ned[2]),
        [w, float(q_ned_frd[0]), float(q_ned_frd[1]), float(q_ned_frd[2])],
        float(vel_frd[0]), float(vel_frd[1]), float(vel_frd[2]),
        math.nan, math.nan, math.nan, unknown, list(unknown),
        int(reset_counter) & 0xFF, mav.MAV_ESTIMATOR_TYPE_MOCAP, quality)
