"""
SET_POSITION_TARGET_LOCAL_NED: the type_mask bit by bit, the builder, the limits.

The planner's setpoint (ENU ``map``, SI) becomes one SET_POSITION_TARGET_LOCAL_NED
in ``MAV_FRAME_LOCAL_NED`` (ArduPilot: relative to the EKF origin) through
:mod:`dmp_otsa_ros.core.frames`: ``x_ned = y_enu``, ``y_ned = x_enu``,
``z_ned = -z_enu`` for position, velocity and acceleration, and
``yaw_ned = pi/2 - yaw_enu`` wrapped to [-pi, pi).

type_mask (MAVLink POSITION_TARGET_TYPEMASK; a set bit means *ignore*)::

    bit  value  field            position+velocity+   position+velocity   velocity only
                                 acceleration+yaw     +yaw (no accel)     (+yaw), touchdown
    0      1    x                0                    0                   1
    1      2    y                0                    0                   1
    2      4    z                0                    0                   1
    3      8    vx               0                    0                   0
    4     16    vy               0                    0                   0
    5     32    vz               0                    0                   0
    6     64    afx              0                    1                   1
    7    128    afy              0                    1                   1
    8    256    afz              0                    1                   1
    9    512    force (not accel) 0                   0                   0
    10  1024    yaw              0                    0                   0
    11  2048    yaw_rate         1                    1                   1
                                 = 2048 (0x0800)      = 2496 (0x09C0)     = 2503 (0x09C7)

ArduPilot Copter accepts position+velocity(+acceleration), velocity(+acceleration),
acceleration alone and position alone; position with acceleration but without
velocity is rejected (and the vehicle stops), so :func:`check_type_mask` refuses it
before anything is sent.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from dmp_otsa_ros.core.frames import enu_to_ned, yaw_enu_to_ned
from dmp_otsa_ros.mavlink.protocol import mav

__all__ = [
    'X_IGNORE', 'Y_IGNORE', 'Z_IGNORE', 'VX_IGNORE', 'VY_IGNORE', 'VZ_IGNORE',
    'AX_IGNORE', 'AY_IGNORE', 'AZ_IGNORE', 'FORCE_SET', 'YAW_IGNORE', 'YAW_RATE_IGNORE',
    'POSITION_IGNORE', 'VELOCITY_IGNORE', 'ACCEL_IGNORE',
    'MASK_POS_VEL_ACC_YAW', 'MASK_POS_VEL_YAW', 'MASK_VEL_YAW',
    'check_type_mask', 'Setpoint', 'SetpointLimits', 'apply_limits', 'position_target',
]

X_IGNORE = 1 << 0
Y_IGNORE = 1 << 1
Z_IGNORE = 1 << 2
VX_IGNORE = 1 << 3
VY_IGNORE = 1 << 4
VZ_IGNORE = 1 << 5
AX_IGNORE = 1 << 6
AY_IGNORE = 1 << 7
AZ_IGNORE = 1 << 8
FORCE_SET = 1 << 9
YAW_IGNORE = 1 << 10
YAW_RATE_IGNORE = 1 << 11
POSITION_IGNORE = X_IGNORE | Y_IGNORE | Z_IGNORE
VELOCITY_IGNORE = VX_IGNORE | VY_IGNORE | VZ_IGNORE
ACCEL_IGNORE = AX_IGNORE | AY_IGNORE | AZ_IGNORE

#: The planner's full setpoint: position, velocity, acceleration and yaw.
MASK_POS_VEL_ACC_YAW = YAW_RATE_IGNORE
#: Position, velocity and yaw (``send_acceleration: false``) and the hold command.
MASK_POS_VEL_YAW = ACCEL_IGNORE | YAW_RATE_IGNORE
#: Velocity and yaw only: the slow descent of ``on_done: disarm``.
MASK_VEL_YAW = POSITION_IGNORE | ACCEL_IGNORE | YAW_RATE_IGNORE


def check_type_mask(mask: int) -> int:
    """
    Return ``mask`` if ArduPilot Copter's guided mode takes it; else raise ValueError.

    Each vector is used whole or ignored whole; acceleration is not a force;
    position with acceleration needs velocity; something must be commanded.
    """
    mask = int(mask)
    if mask & ~0xFFF:
        raise ValueError(f'type_mask 0x{mask:04X} has bits above bit 11')
    if mask & FORCE_SET:
        raise ValueError(f'type_mask 0x{mask:04X} sets FORCE_SET (bit 9): '
                         'acceleration would be read as force')
    for name, group in (('position', POSITION_IGNORE), ('velocity', VELOCITY_IGNORE),
                        ('acceleration', ACCEL_IGNORE)):
        if mask & group not in (0, group):
            raise ValueError(f'type_mask 0x{mask:04X} ignores only part of the {name}')
    use_pos = not mask & POSITION_IGNORE
    use_vel = not mask & VELOCITY_IGNORE
    use_acc = not mask & ACCEL_IGNORE
    if use_pos and use_acc and not use_vel:
        raise ValueError(f'type_mask 0x{mask:04X} has position and acceleration without '
                         'velocity: ArduPilot rejects it and stops the vehicle')
    if not (use_pos or use_vel or use_acc):
        raise ValueError(f'type_mask 0x{mask:04X} commands nothing')
    return mask


@dataclass(frozen=True)
class Setpoint:
    """
    One planner setpoint, ENU ``map``.

    position (m), velocity (m/s), acceleration (m/s^2): (3,) arrays; yaw: rad,
    counter-clockwise from east.
    """

    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    yaw: float

    def __post_init__(self):
        for name in ('position', 'velocity', 'acceleration'):
            value = np.array(getattr(self, name), dtype=float).reshape(-1)
            if value.shape != (3,):
                raise ValueError(f'setpoint {name} has shape {value.shape}, expected (3,)')
            value.setflags(write=False)
            object.__setattr__(self, name, value)
        object.__setattr__(self, 'yaw', float(self.yaw))

    def non_finite(self) -> list[str]:
        """Names of the fields that hold NaN or infinity."""
        bad = [name for name in ('position', 'velocity', 'acceleration')
               if not np.all(np.isfinite(getattr(self, name)))]
        if not math.isfinite(self.yaw):
            bad.append('yaw')
        return bad


@dataclass(frozen=True)
class SetpointLimits:
    """
    Limits on forwarded setpoints.

    max_speed_xy : float, m/s     horizontal speed (norm of vx, vy)
    max_speed_z : float, m/s      vertical speed (|vz|)
    max_accel : float, m/s^2      norm of the acceleration
    fence_min, fence_max : (3,)   geofence box, ENU ``map``, m
    action : str                  ``'clamp'`` (scale/clip and forward) or ``'refuse'``
    max_distance : float, m       refuse a position this far from the vehicle (0: off)
    """

    max_speed_xy: float = 2.0
    max_speed_z: float = 1.0
    max_accel: float = 3.0
    fence_min: tuple = (-5.0, -5.0, -0.5)
    fence_max: tuple = (5.0, 5.0, 4.0)
    action: str = 'clamp'
    max_distance: float = 2.0

    def __post_init__(self):
        for name in ('max_speed_xy', 'max_speed_z', 'max_accel'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f'parameter {name!r} = {value!r} is out of range: allowed > 0')
        if not (math.isfinite(self.max_distance) and self.max_distance >= 0.0):
            raise ValueError(f'parameter max_setpoint_distance = {self.max_distance!r} is out '
                             'of range: allowed >= 0 (0 switches the check off)')
        lo = np.asarray(self.fence_min, dtype=float)
        hi = np.asarray(self.fence_max, dtype=float)
        if lo.shape != (3,) or hi.shape != (3,) or not np.all(np.isfinite(lo)) \
                or not np.all(np.isfinite(hi)) or np.any(lo >= hi):
            raise ValueError(f'parameters fence_min = {list(self.fence_min)!r} and fence_max = '
                             f'{list(self.fence_max)!r} are invalid: expected 3 finite numbers '
                             'each, fence_min < fence_max on every axis')
        if self.action not in ('clamp', 'refuse'):
            raise ValueError(f"parameter limit_action = {self.action!r} is invalid: allowed "
                             "'clamp' or 'refuse'")


def _fmt(v) -> str:
    return '[' + ', '.join(f'{x:.3f}' for x in np.asarray(v, dtype=float)) + ']'


def apply_limits(sp: Setpoint, limits: SetpointLimits,
                 vehicle_position=None) -> tuple[Setpoint | None, list[str]]:
    """
    Check ``sp`` against ``limits``; return ``(setpoint or None, violations)``.

    A non-finite setpoint, or one whose position lies more than
    ``limits.max_distance`` from ``vehicle_position`` (ENU, m), is always refused
    (``None``). Otherwise each violation is described; with ``action='refuse'``
    any violation refuses the setpoint, with ``'clamp'`` the velocity is scaled
    down to the speed limits (direction kept), the acceleration to its norm limit,
    the position clipped into the fence box, and on a clipped axis the velocity
    and acceleration that point further out are zeroed.
    """
    bad = sp.non_finite()
    if bad:
        return None, [f'non-finite {", ".join(bad)}']
    violations = []
    if vehicle_position is not None and limits.max_distance > 0.0:
        dist = float(np.linalg.norm(sp.position - np.asarray(vehicle_position, dtype=float)))
        if dist > limits.max_distance:
            return None, [f'position {_fmt(sp.position)} is {dist:.2f} m from the vehicle '
                          f'(max_setpoint_distance {limits.max_distance:g} m)']
    pos, vel, acc = sp.position.copy(), sp.velocity.copy(), sp.acceleration.copy()
    speed_xy = float(np.hypot(vel[0], vel[1]))
    if speed_xy > limits.max_speed_xy:
        violations.append(f'horizontal speed {speed_xy:.3f} m/s > max_speed_xy '
                          f'{limits.max_speed_xy:g}')
        vel[:2] *= limits.max_speed_xy / speed_xy
    if abs(vel[2]) > limits.max_speed_z:
        violations.append(f'vertical speed {abs(vel[2]):.3f} m/s > max_speed_z '
                          f'{limits.max_speed_z:g}')
        vel[2] = math.copysign(limits.max_speed_z, vel[2])
    accel = float(np.linalg.norm(acc))
    if accel > limits.max_accel:
        violations.append(f'acceleration {accel:.3f} m/s^2 > max_accel {limits.max_accel:g}')
        acc *= limits.max_accel / accel
    lo = np.asarray(limits.fence_min, dtype=float)
    hi = np.asarray(limits.fence_max, dtype=float)
    below, above = pos < lo, pos > hi
    if np.any(below | above):
        violations.append(f'position {_fmt(pos)} outside the fence {_fmt(lo)}..{_fmt(hi)}')
        pos = np.clip(pos, lo, hi)
        vel = np.where(below, np.maximum(vel, 0.0), np.where(above, np.minimum(vel, 0.0), vel))
        acc = np.where(below, np.maximum(acc, 0.0), np.where(above, np.minimum(acc, 0.0), acc))
    if not violations:
        return sp, []
    if limits.action == 'refuse':
        return None, violations
    return Setpoint(pos, vel, acc, sp.yaw), violations


def position_target(sp: Setpoint, time_boot_ms: int, target_system: int,
                    target_component: int, type_mask: int = MASK_POS_VEL_ACC_YAW):
    """
    Build the SET_POSITION_TARGET_LOCAL_NED of ``sp`` (ENU) in MAV_FRAME_LOCAL_NED.

    Fields a set bit of ``type_mask`` ignores are sent as 0. Raises ValueError
    for a non-finite setpoint or a type_mask ArduPilot would reject.
    """
    check_type_mask(type_mask)
    bad = sp.non_finite()
    if bad:
        raise ValueError(f'refusing to encode a setpoint with non-finite {", ".join(bad)}')
    pos = enu_to_ned(sp.position) if not type_mask & POSITION_IGNORE else np.zeros(3)
    vel = enu_to_ned(sp.velocity) if not type_mask & VELOCITY_IGNORE else np.zeros(3)
    acc = enu_to_ned(sp.acceleration) if not type_mask & ACCEL_IGNORE else np.zeros(3)
    yaw = yaw_enu_to_ned(sp.yaw) if not type_mask & YAW_IGNORE else 0.0
    return mav.MAVLink_set_position_target_local_ned_message(
        int(time_boot_ms) & 0xFFFFFFFF, int(target_system), int(target_component),
        mav.MAV_FRAME_LOCAL_NED, int(type_mask),
        float(pos[0]), float(pos[1]), float(pos[2]),
        float(vel[0]), float(vel[1]), float(vel[2]),
        float(acc[0]), float(acc[1]), float(acc[2]),
        float(yaw), 0.0)
