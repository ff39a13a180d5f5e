"""
Messages in: heartbeats, vehicle state, command answers; our heartbeat, stream requests.

:class:`MessageStreams` reads everything the autopilot sends (through the bridge's
:class:`~dmp_otsa_ros.mavlink.connection.Connection`), keeps the vehicle state the
other jobs use (position, velocity, attitude, landed state: ENU / FLU, SI) and
asks for the message rates of :data:`STREAMS` on every link (re)gain.

Positions are taken in ``time_boot_ms`` order: one older than the last (by less
than 1 s) was reordered on the way and is dropped. An autopilot that reboots
mid-flight restarts its boot clock; :data:`REBOOT_AFTER` such "older" positions
in a row, a jump back of more than 1 s, or a link loss re-anchor the order and the
boot-time mapper, so positions keep flowing after a reboot.
"""

from __future__ import annotations

import math
import time

from dmp_otsa_ros.core.frames import quat_xyzw_to_yaw
from dmp_otsa_ros.mavlink.link import CommandHandle
from dmp_otsa_ros.mavlink.protocol import landed_state_name, mav
from dmp_otsa_ros.mavlink.telemetry import (BootTimeMapper, decode_attitude,
                                            decode_local_position, odometry_sample)

__all__ = ['MessageStreams', 'STREAMS', 'STREAM_CHECK_PERIOD', 'REBOOT_AFTER']

#: Streams requested on every link (re)gain: config attribute -> MAVLink message id.
STREAMS = {
    'position_rate_hz': mav.MAVLINK_MSG_ID_LOCAL_POSITION_NED,
    'attitude_rate_hz': mav.MAVLINK_MSG_ID_ATTITUDE_QUATERNION,
    'extended_sys_state_rate_hz': mav.MAVLINK_MSG_ID_EXTENDED_SYS_STATE,
}
STREAM_CHECK_PERIOD = 5.0       # s: re-request streams that went quiet this long
REBOOT_AFTER = 5                # "older" positions in a row that mean the boot clock restarted


class MessageStreams:
    """
    The vehicle state from the autopilot's messages (module docstring).

    ``bridge`` gives the clock (``now``), the config, the link monitor, the
    command manager, ``send``, ``event``, ``warn`` and ``counters``.
    """

    def __init__(self, bridge):
        self.b = bridge
        self.time_mapper = BootTimeMapper()
        self.landed_state = mav.MAV_LANDED_STATE_UNDEFINED
        self.position = self.velocity = None      # ENU, m and m/s
        self.position_time = -math.inf            # monotonic s of the last good position
        self.attitude = self.rates = None         # xyzw FLU in ENU, rad/s FLU
        self.attitude_time = -math.inf
        self._last_boot_ms: int | None = None
        self._older_in_a_row = 0
        self._last_heartbeat_sent = -math.inf
        self.handles: dict[int, CommandHandle] = {}
        self._last_request = -math.inf

    # ------------------------------------------------------------------ vehicle state
    def fresh_position(self) -> bool:
        """Tell whether a LOCAL_POSITION_NED arrived within ``state_timeout``."""
        return self.b.now - self.position_time <= self.b.config.state_timeout

    def current_yaw(self) -> float | None:
        """Return the vehicle's yaw (ENU, rad) from a fresh attitude, else None."""
        fresh = self.b.now - self.attitude_time <= self.b.config.state_timeout
        if self.attitude is not None and fresh:
            return quat_xyzw_to_yaw(self.attitude)
        return None

    # ------------------------------------------------------------------ in
    def handle(self, msg, ros_now: float):
        """Take one received message (a BAD_DATA too)."""
        b = self.b
        mtype = msg.get_type()
        if mtype == 'BAD_DATA':
            reason = str(getattr(msg, 'reason', ''))
            if 'signature' in reason:
                b.counters.add('rejected_signature')
                b.warn('signature', 'dropped a MAVLink message with a missing or wrong '
                       f'signature ({b.counters.values["rejected_signature"]} so far)')
            else:
                b.counters.add('bad_data')
            return
        if mtype == 'HEARTBEAT':
            b.on_heartbeat(msg)
            return
        if not b.link.is_target(msg):
            b.counters.add('foreign_messages')
            return
        if mtype == 'LOCAL_POSITION_NED':
            self._on_local_position(msg, ros_now)
        elif mtype == 'ATTITUDE_QUATERNION':
            try:
                self.attitude, self.rates = decode_attitude(msg)
                self.attitude_time = b.now
            except ValueError as exc:
                b.counters.add('dropped_attitude')
                b.warn('attitude', f'dropped ATTITUDE_QUATERNION: {exc} '
                       f'({b.counters.values["dropped_attitude"]} so far)')
        elif mtype == 'EXTENDED_SYS_STATE':
            if msg.landed_state != self.landed_state:
                b.event('info', f'landed state {landed_state_name(self.landed_state)} -> '
                        f'{landed_state_name(msg.landed_state)}')
            self.landed_state = int(msg.landed_state)
        elif mtype == 'COMMAND_ACK':
            handle = b.commands.on_ack(msg, b.now)
            if handle is not None and not handle.ok:
                b.event('error', handle.message)
        elif mtype == 'STATUSTEXT':
            b.event('info', f'autopilot: {msg.text}')

    def _in_order(self, boot_ms: int) -> bool:
        last = self._last_boot_ms
        if last is None or not last - 1000 < boot_ms < last:
            if last is not None and boot_ms < last - 1000:
                self.restart_order('boot time went back '
                                   f'{(last - boot_ms) / 1000.0:.1f} s: autopilot rebooted?')
            self._older_in_a_row = 0
            return True
        self._older_in_a_row += 1
        if self._older_in_a_row >= REBOOT_AFTER:      # not reordering: a new boot clock
            self.restart_order(f'{self._older_in_a_row} LOCAL_POSITION_NED in a row older '
                               'than the last: autopilot rebooted?')
            return True
        return False

    def restart_order(self, why: str):
        """Forget the boot-time order (an autopilot reboot, a new link)."""
        if self._last_boot_ms is not None:
            self.b.event('warn', f'position time order restarted: {why}')
        self._last_boot_ms = None
        self._older_in_a_row = 0
        self.time_mapper.reset()

    def _on_local_position(self, msg, ros_now: float):
        b = self.b
        boot_ms = int(msg.time_boot_ms)
        if not self._in_order(boot_ms):
            b.counters.add('dropped_position')
            return   # older than the last one: reordered on the way
        try:
            pos, vel = decode_local_position(msg)
        except ValueError as exc:
            b.counters.add('dropped_position')
            b.warn('position', f'dropped LOCAL_POSITION_NED: {exc} '
                   f'({b.counters.values["dropped_position"]} so far)')
            return
        self._last_boot_ms = boot_ms
        self.position, self.velocity, self.position_time = pos, vel, b.now
        stamp = self.time_mapper.stamp(boot_ms / 1000.0, ros_now)
        if self.attitude is None or b.now - self.attitude_time > b.config.state_timeout:
            b.counters.add('odometry_without_attitude')
            if self.attitude is not None:      # stale, not merely not yet received
                b.warn('no_attitude', 'LOCAL_POSITION_NED without a fresh '
                       'ATTITUDE_QUATERNION: no odometry published')
            return
        b.publish_odometry(odometry_sample(stamp, pos, vel, self.attitude, self.rates))

    # ------------------------------------------------------------------ out
    def on_link_up(self):
        """Handle a (new) autopilot link: ask for the streams again, send the EKF origin."""
        b = self.b
        self.handles.clear()
        self._last_request = -math.inf
        self.restart_order('link (re)gained')
        if b.config.set_ekf_origin:
            lat, lon, alt = b.config.ekf_origin
            b.send(mav.MAVLink_set_gps_global_origin_message(
                b.link.target_system, int(round(lat * 1e7)), int(round(lon * 1e7)),
                int(round(alt * 1000.0)), int(time.time() * 1e6)))
            b.event('info', f'sent SET_GPS_GLOBAL_ORIGIN {lat:.7f}, {lon:.7f}, {alt:.1f} m')

    def rates_changed(self):
        """Handle changed stream rates: request them again."""
        self.handles.clear()
        self._last_request = -math.inf

    def update(self):
        """Our heartbeat, and the stream requests (again when a stream went quiet)."""
        b = self.b
        if b.now - self._last_heartbeat_sent >= 1.0 / b.config.heartbeat_rate_hz:
            self._last_heartbeat_sent = b.now
            b.send(mav.MAVLink_heartbeat_message(
                mav.MAV_TYPE_ONBOARD_CONTROLLER, mav.MAV_AUTOPILOT_INVALID, 0, 0,
                mav.MAV_STATE_ACTIVE, 3))
        if not b.link.up or b.now - self._last_request < STREAM_CHECK_PERIOD:
            return
        quiet = b.now - self.position_time > STREAM_CHECK_PERIOD
        if self.handles and not quiet and all(h.ok for h in self.handles.values()):
            return
        if any(h.pending for h in self.handles.values()):
            return
        self._last_request = b.now
        for attr, msg_id in STREAMS.items():
            rate = getattr(b.config, attr)
            if rate > 0.0:
                self.handles[msg_id] = b.commands.send(
                    mav.MAV_CMD_SET_MESSAGE_INTERVAL, (msg_id, 1.0e6 / rate), b.target, b.now)
