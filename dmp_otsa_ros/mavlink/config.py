"""
Bridge parameters: the one source of names, defaults, ranges, units and meanings.

``config/bridge.yaml`` repeats the defaults for ROS users and the node builds its
parameter descriptors from :data:`BRIDGE_PARAM_SPECS`. Kinds are those of
:class:`dmp_otsa_ros.core.params.ParamSpec` plus ``'string'`` (may be empty) and ``'bool'``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any, Mapping

from dmp_otsa_ros.core.params import ParamSpec, check_known
from dmp_otsa_ros.mavlink.setpoint import SetpointLimits

__all__ = ['BRIDGE_PARAM_SPECS', 'BridgeConfig', 'validate_param']

_S = ParamSpec
_SPECS = (
    _S('fcu_url', 'udpin:127.0.0.1:14550', 'string',
       'autopilot link: udpin:HOST:PORT (listen), udpout:HOST:PORT, tcp:HOST:PORT, '
       'tcpin:HOST:PORT, or a serial port /dev/ttyACM0:921600'),
    _S('fcu_baud', 921600, 'int', 'serial baud rate when fcu_url names no baud', 1200, 12000000,
       unit='bit/s'),
    _S('system_id', 1, 'int', 'our MAVLink system id (normally the vehicle\'s own)', 1, 255),
    _S('component_id', 191, 'int',
       'our MAVLink component id (191 = MAV_COMP_ID_ONBOARD_COMPUTER)', 1, 255),
    _S('target_system', 0, 'int',
       'autopilot system id to fly; 0 = the first autopilot heartbeat heard', 0, 255),
    _S('heartbeat_rate_hz', 1.0, 'float', 'rate of our HEARTBEAT (onboard controller)',
       0.2, 10.0, unit='Hz'),
    _S('link_timeout', 3.0, 'float', 'the link is lost after this long without an autopilot '
       'heartbeat', 0.5, 60.0, unit='s'),
    _S('tick_rate_hz', 100.0, 'float', 'rate at which the link is read and timers run',
       10.0, 1000.0, unit='Hz'),
    _S('position_rate_hz', 50.0, 'float', 'LOCAL_POSITION_NED rate requested with '
       'MAV_CMD_SET_MESSAGE_INTERVAL (0: leave as is)', 0.0, 400.0, unit='Hz'),
    _S('attitude_rate_hz', 50.0, 'float', 'ATTITUDE_QUATERNION rate requested (0: leave as is)',
       0.0, 400.0, unit='Hz'),
    _S('extended_sys_state_rate_hz', 5.0, 'float', 'EXTENDED_SYS_STATE rate requested (landed '
       'state; ArduPilot does not stream it by default; 0: leave as is)', 0.0, 50.0, unit='Hz'),
    _S('command_timeout', 1.0, 'float', 'wait this long for a COMMAND_ACK before resending',
       0.05, 30.0, unit='s'),
    _S('command_retries', 3, 'int', 'resend a COMMAND_LONG this many times before failing',
       0, 20),
    _S('signing_key_file', '', 'string', 'MAVLink 2 signing key file (64 hex characters or 32 '
       'bytes); empty: no signing. With a key, unsigned or wrongly signed messages are dropped'),
    _S('map_frame', 'map', 'string',
       'frame of vehicle/odometry poses and of accepted mocap poses'),
    _S('base_frame', 'base_link', 'string', 'child frame of vehicle/odometry (FLU body)'),
    _S('state_timeout', 0.5, 'float', 'vehicle position or attitude older than this is not '
       'used (odometry, hold position, distance check)', 0.05, 10.0, unit='s'),
    _S('send_acceleration', True, 'bool',
       'send the planner\'s acceleration as feed-forward (type_mask 0x0800 instead of 0x09C0)'),
    _S('setpoint_timeout', 0.3, 'float', 'watchdog: a running maneuver whose setpoints stop '
       'for this long is stopped by watchdog_action', 0.02, 5.0, unit='s'),
    _S('watchdog_action', 'hold', 'choice', "'hold': a GUIDED position target where the vehicle "
       "is, zero velocity; 'brake', 'loiter', 'land': switch to that mode",
       choices=('hold', 'brake', 'loiter', 'land')),
    _S('limit_action', 'clamp', 'choice', "setpoints beyond the limits: 'clamp' them (logged) "
       "or 'refuse' them (logged)", choices=('clamp', 'refuse')),
    _S('max_speed_xy', 2.0, 'float', 'limit on the horizontal setpoint speed', 0.05, 20.0,
       unit='m/s'),
    _S('max_speed_z', 1.0, 'float', 'limit on the vertical setpoint speed', 0.05, 10.0,
       unit='m/s'),
    _S('max_accel', 3.0, 'float', 'limit on the setpoint acceleration (norm)', 0.05, 30.0,
       unit='m/s^2'),
    _S('fence_min', (-5.0, -5.0, -0.5), 'vector3', 'geofence box lower corner, ENU map',
       -10000.0, 10000.0, unit='m'),
    _S('fence_max', (5.0, 5.0, 4.0), 'vector3', 'geofence box upper corner, ENU map',
       -10000.0, 10000.0, unit='m'),
    _S('max_setpoint_distance', 2.0, 'float', 'refuse a setpoint position this far from the '
       'vehicle (0: no check)', 0.0, 1000.0, unit='m'),
    _S('takeoff_height', 1.5, 'float', 'takeoff service: climb this high (MAV_CMD_NAV_TAKEOFF '
       'param7; ArduPilot: above home)', 0.2, 100.0, unit='m'),
    _S('takeoff_timeout', 20.0, 'float', 'takeoff service: fail if the height is not reached '
       'in this time', 1.0, 600.0, unit='s'),
    _S('on_done', 'land', 'choice', "when planner/state turns DONE: 'land' (LAND mode, which "
       "disarms on touchdown), 'disarm' (descend at touchdown_speed in GUIDED, disarm once "
       "EXTENDED_SYS_STATE says ON_GROUND), 'none'", choices=('land', 'disarm', 'none')),
    _S('touchdown_speed', 0.3, 'float', "on_done 'disarm': descent speed", 0.05, 1.5,
       unit='m/s'),
    _S('touchdown_timeout', 10.0, 'float', "on_done 'disarm': switch to LAND if not on the "
       'ground by then', 1.0, 120.0, unit='s'),
    _S('mocap_message', 'vision_position_estimate', 'choice', 'how vehicle/mocap_pose goes to '
       "the autopilot's EKF3: 'vision_position_estimate', 'odometry' (ODOMETRY, the message "
       "ArduPilot's non-GPS guide prefers: pose and velocity, the velocity from consecutive "
       "poses) or 'none'", choices=('vision_position_estimate', 'odometry', 'none')),
    _S('mocap_quality', 0, 'int', "mocap_message 'odometry': the ODOMETRY quality field (0 = "
       'unknown, 1 worst .. 100 best); ArduPilot fuses poses with quality >= VISO_QUAL_MIN',
       0, 100),
    _S('mocap_max_rate_hz', 50.0, 'float', 'send at most this many mocap poses per second '
       '(0: every pose)', 0.0, 1000.0, unit='Hz'),
    _S('set_ekf_origin', False, 'bool', 'send SET_GPS_GLOBAL_ORIGIN (ekf_origin) when the link '
       'comes up: EKF3 needs an origin to navigate on external vision without GPS'),
    _S('ekf_origin', (0.0, 0.0, 0.0), 'vector3', 'EKF origin: latitude (deg), longitude (deg), '
       'altitude AMSL (m)', -10000.0, 10000.0),
)

BRIDGE_PARAM_SPECS: Mapping[str, ParamSpec] = {spec.name: spec for spec in _SPECS}


def validate_param(spec: ParamSpec, value: Any) -> Any:
    """Return ``value`` normalised to ``spec``'s kind, or raise ValueError naming it."""
    return spec.validate(value)


def _default(name: str):
    return field(default=BRIDGE_PARAM_SPECS[name].default)


@dataclass(frozen=True)
class BridgeConfig:
    """Validated bridge parameters (see :data:`BRIDGE_PARAM_SPECS`)."""

    fcu_url: str = _default('fcu_url')
    fcu_baud: int = _default('fcu_baud')
    system_id: int = _default('system_id')
    component_id: int = _default('component_id')
    target_system: int = _default('target_system')
    heartbeat_rate_hz: float = _default('heartbeat_rate_hz')
    link_timeout: float = _default('link_timeout')
    tick_rate_hz: float = _default('tick_rate_hz')
    position_rate_hz: float = _default('position_rate_hz')
    attitude_rate_hz: float = _default('attitude_rate_hz')
    extended_sys_state_rate_hz: float = _default('extended_sys_state_rate_hz')
    command_timeout: float = _default('command_timeout')
    command_retries: int = _default('command_retries')
    signing_key_file: str = _default('signing_key_file')
    map_frame: str = _default('map_frame')
    base_frame: str = _default('base_frame')
    state_timeout: float = _default('state_timeout')
    send_acceleration: bool = _default('send_acceleration')
    setpoint_timeout: float = _default('setpoint_timeout')
    watchdog_action: str = _default('watchdog_action')
    limit_action: str = _default('limit_action')
    max_speed_xy: float = _default('max_speed_xy')
    max_speed_z: float = _default('max_speed_z')
    max_accel: float = _default('max_accel')
    fence_min: tuple = _default('fence_min')
    fence_max: tuple = _default('fence_max')
    max_setpoint_distance: float = _default('max_setpoint_distance')
    takeoff_height: float = _default('takeoff_height')
    takeoff_timeout: float = _default('takeoff_timeout')
    on_done: str = _default('on_done')
    touchdown_speed: float = _default('touchdown_speed')
    touchdown_timeout: float = _default('touchdown_timeout')
    mocap_message: str = _default('mocap_message')
    mocap_max_rate_hz: float = _default('mocap_max_rate_hz')
    mocap_quality: int = _default('mocap_quality')
    set_ekf_origin: bool = _default('set_ekf_origin')
    ekf_origin: tuple = _default('ekf_origin')

    def __post_init__(self):
        for spec in _SPECS:
            object.__setattr__(self, spec.name, validate_param(spec, getattr(self, spec.name)))
        self.limits()   # cross-field checks (fence box) raise here

    def limits(self) -> SetpointLimits:
        """Return the setpoint limits these parameters describe."""
        return SetpointLimits(self.max_speed_xy, self.max_speed_z, self.max_accel,
                              tuple(self.fence_min), tuple(self.fence_max), self.limit_action,
                              self.max_setpoint_distance)

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any]) -> 'BridgeConfig':
        """Build from a mapping (a YAML dict); unknown names raise ValueError."""
        check_known('bridge', values, BRIDGE_PARAM_SPECS)
        return cls(**dict(values))

    def replace(self, **changes) -> 'BridgeConfig':
        """Return a validated copy with ``changes`` applied."""
        return dataclasses.replace(self, **changes)
