"""
The bridge core: one MAVLink link to ArduPilot Copter, driven by :meth:`Bridge.tick`.

No ROS here. The node calls :meth:`Bridge.tick` at ``tick_rate_hz`` and feeds
setpoints, planner states and mocap poses in; the bridge calls back with
odometry samples, status changes and log events. Everything is non-blocking
and guarded by one lock, so services may wait on a :class:`Procedure` from
another thread while the tick goes on.

Safety rules, in the order :meth:`Bridge.on_setpoint` applies them:

1. a setpoint is forwarded only while the link is up, the mode is GUIDED and
   the vehicle is armed (*gating*), and no procedure of the bridge (take-off,
   land, ``on_done``, a watchdog mode switch) is commanding the vehicle;
2. a setpoint stream that loses the gating (the pilot takes over, the link is
   lost, the vehicle disarms), or that stops for ``setpoint_timeout`` (the
   watchdog; the vehicle is then held by ``watchdog_action``), is
   *interrupted*: later setpoints are refused until ``planner/state`` changes
   (or a take-off), so a maneuver never resumes from a stale state; a
   ``LANDING`` begun while the gating is missing is interrupted at once;
3. non-finite setpoints are never forwarded; setpoints beyond the limits
   (speed, acceleration, geofence box, distance from the vehicle) are clamped
   or refused, and logged (:func:`dmp_otsa_ros.mavlink.setpoint.apply_limits`).
"""

from __future__ import annotations

import dataclasses
import math
import threading
import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from dmp_otsa_ros.core.frames import quat_xyzw_to_yaw
from dmp_otsa_ros.mavlink import protocol
from dmp_otsa_ros.mavlink.config import BridgeConfig
from dmp_otsa_ros.mavlink.link import CommandHandle, CommandManager, LinkMonitor
from dmp_otsa_ros.mavlink.protocol import GUIDED, LAND, landed_state_name, mav, mode_number
from dmp_otsa_ros.mavlink.setpoint import (MASK_POS_VEL_ACC_YAW, MASK_POS_VEL_YAW,
                                           MASK_VEL_YAW, Setpoint, apply_limits,
                                           position_target)
from dmp_otsa_ros.mavlink.telemetry import (BootTimeMapper, decode_attitude,
                                            decode_local_position, odometry_sample,
                                            vision_position_estimate)

__all__ = ['Bridge', 'Procedure', 'ProcedureError', 'VehicleStatus', 'PLANNER_STATES']

PLANNER_STATES = ('IDLE', 'WAITING', 'LANDING', 'DONE', 'ABORTED')
#: Streams requested on every link (re)gain: config attribute -> MAVLink message id.
STREAMS = {
    'position_rate_hz': mav.MAVLINK_MSG_ID_LOCAL_POSITION_NED,
    'attitude_rate_hz': mav.MAVLINK_MSG_ID_ATTITUDE_QUATERNION,
    'extended_sys_state_rate_hz': mav.MAVLINK_MSG_ID_EXTENDED_SYS_STATE,
}
STREAM_CHECK_PERIOD = 5.0       # s: re-request streams that went quiet this long
HOLD_RESEND_PERIOD = 0.5        # s: the hold target is repeated while holding
TOUCHDOWN_SEND_PERIOD = 0.1     # s: descent setpoints (GUID_TIMEOUT is 3 s)
WARN_PERIOD = 2.0               # s: repeated warnings of one kind are logged this often
FORCE_DISARM_MAGIC = 21196      # MAV_CMD_COMPONENT_ARM_DISARM param2: force (never sent)


class ProcedureError(Exception):
    """A step of a procedure failed; the message says which and why."""


class Procedure:
    """
    A multi-step operation (take-off, land, touchdown) run by the tick.

    ``wait(timeout)`` blocks the caller (another thread) until it is over;
    then ``ok`` and ``message`` tell the result.
    """

    def __init__(self, name: str, steps):
        self.name = name
        self._steps = steps
        self.ok: bool | None = None
        self.message = ''
        self.done = threading.Event()

    def step(self):
        if self.done.is_set():
            return
        try:
            next(self._steps)
        except StopIteration as stop:
            self.finish(True, stop.value or f'{self.name} done')
        except ProcedureError as exc:
            self.finish(False, f'{self.name} failed: {exc}')
        except Exception as exc:  # a bug must not stop the tick: report it
            self.finish(False, f'{self.name} failed: unexpected {exc!r}')

    def finish(self, ok: bool, message: str):
        if not self.done.is_set():
            self.ok, self.message = ok, message
            self._steps.close()
            self.done.set()

    def wait(self, timeout: float | None = None) -> bool:
        return self.done.wait(timeout)


@dataclass(frozen=True)
class VehicleStatus:
    """What the graph is told about the vehicle (see the node's status topics)."""

    link: bool
    mode: str
    armed: bool
    landed_state: str
    guided: bool      # GUIDED, armed, link up, not interrupted, no procedure: setpoints go out
    interrupted: str = ''


@dataclass
class _Counters:
    values: dict = field(default_factory=dict)

    def add(self, key: str, n: int = 1):
        self.values[key] = self.values.get(key, 0) + n


class Bridge:
    """
    The MAVLink side of ``mavlink_bridge_node``.

    Parameters
    ----------
    config : BridgeConfig
    on_odometry : callable(OdometrySample), optional
    on_status : callable(VehicleStatus), optional   called on every change
    on_event : callable(level, text), optional      level 'info', 'warn' or 'error'
    connection : pymavlink mavfile, optional        opened from ``config`` if None
    clock : callable() -> float, optional           monotonic seconds (tests pass their own)

    """

    def __init__(self, config: BridgeConfig, on_odometry: Callable | None = None,
                 on_status: Callable | None = None, on_event: Callable | None = None,
                 connection=None, clock: Callable[[], float] = time.monotonic):
        self.config = config
        self.clock = clock
        self.limits = config.limits()
        self._on_odometry = on_odometry or (lambda sample: None)
        self._on_status = on_status or (lambda status: None)
        self._on_event = on_event or (lambda level, text: None)
        self.lock = threading.RLock()
        self.counters = _Counters()
        self._warned: dict[str, float] = {}
        key = None
        if config.signing_key_file:
            key, warnings = protocol.load_signing_key(config.signing_key_file)
            for text in warnings:
                self._event('warn', text)
        self.signing = key is not None
        self.conn = connection or protocol.open_connection(
            protocol.parse_fcu_url(config.fcu_url, config.fcu_baud), config.system_id,
            config.component_id, signing_key=key)
        self.link = LinkMonitor(config.link_timeout, config.target_system)
        self.commands = CommandManager(self._send, config.command_timeout,
                                       config.command_retries,
                                       (config.system_id, config.component_id))
        self.time_mapper = BootTimeMapper()
        self._t0 = self.now = clock()
        self.landed_state = mav.MAV_LANDED_STATE_UNDEFINED
        self.position = self.velocity = None      # ENU, m and m/s
        self.position_time = -math.inf            # monotonic s of the last good position
        self.attitude = self.rates = None         # xyzw FLU in ENU, rad/s FLU
        self.attitude_time = -math.inf
        self._last_boot_ms = None
        self._last_heartbeat_sent = -math.inf
        self._stream_handles: dict[int, CommandHandle] = {}
        self._last_stream_request = -math.inf
        self.procedure: Procedure | None = None
        self.planner_state = ''
        self.streaming = False                   # setpoints are being forwarded
        self.interrupted = ''                    # why setpoints are refused until a new state
        self.last_setpoint: Setpoint | None = None
        self.last_forward_time = -math.inf
        self.holding = False
        self._last_hold_sent = -math.inf
        self._hold_target: Setpoint | None = None
        self._last_mocap_sent = -math.inf
        self._last_mocap_usec = -1
        self._status: VehicleStatus | None = None

    # ------------------------------------------------------------------ plumbing
    def _send(self, msg):
        try:
            self.conn.mav.send(msg)
        except OSError as exc:
            self._warn('send', f'MAVLink send failed: {exc}')

    def _event(self, level: str, text: str):
        self._on_event(level, text)

    def _warn(self, key: str, text: str, level: str = 'warn'):
        """Log ``text`` at most every WARN_PERIOD s per ``key`` (counts are in ``counters``)."""
        last = self._warned.get(key, -math.inf)
        if self.now - last >= WARN_PERIOD:
            self._warned[key] = self.now
            self._event(level, text)

    @property
    def target(self) -> tuple[int, int] | None:
        if self.link.target_system is None:
            return None
        return self.link.target_system, self.link.target_component

    def time_boot_ms(self) -> int:
        return int((self.clock() - self._t0) * 1000.0)

    #: Parameters that need a new connection: :meth:`reconfigure` refuses to change them.
    RESTART_ONLY = ('fcu_url', 'fcu_baud', 'system_id', 'component_id', 'target_system',
                    'signing_key_file', 'tick_rate_hz')

    def reconfigure(self, config: BridgeConfig):
        """Apply new parameters at runtime; ValueError for one of :data:`RESTART_ONLY`."""
        with self.lock:
            fixed = [n for n in self.RESTART_ONLY
                     if getattr(config, n) != getattr(self.config, n)]
            if fixed:
                raise ValueError(f'parameter(s) {fixed} cannot change at runtime: restart the '
                                 'node')
            streams = any(getattr(config, n) != getattr(self.config, n) for n in STREAMS)
            self.config, self.limits = config, config.limits()
            self.link.timeout = config.link_timeout
            self.commands.timeout = config.command_timeout
            self.commands.retries = config.command_retries
            if streams:
                self._stream_handles.clear()
                self._last_stream_request = -math.inf

    def close(self):
        with self.lock:
            self.commands.cancel_all('bridge closed')
            if self.procedure is not None:
                self.procedure.finish(False, f'{self.procedure.name} failed: bridge closed')
            try:
                self.conn.close()
            except OSError:
                pass

    # ------------------------------------------------------------------ state
    @property
    def gating_ok(self) -> bool:
        """Link up, GUIDED and armed: the autopilot takes our setpoints."""
        return self.link.up and self.link.custom_mode == GUIDED and self.link.armed

    def status(self) -> VehicleStatus:
        return VehicleStatus(self.link.up, self.link.mode if self.link.up else 'NO_LINK',
                             self.link.armed,
                             landed_state_name(self.landed_state),
                             self.gating_ok and not self.interrupted
                             and self.procedure is None, self.interrupted)

    def _fresh_position(self) -> bool:
        return self.now - self.position_time <= self.config.state_timeout

    def _current_yaw(self) -> float | None:
        fresh = self.now - self.attitude_time <= self.config.state_timeout
        if self.attitude is not None and fresh:
            return quat_xyzw_to_yaw(self.attitude)
        return None

    # ------------------------------------------------------------------ tick
    def tick(self, ros_now: float | None = None):
        """
        Read the link, run timers, procedures and the watchdog.

        ``ros_now``: receiver time for odometry stamps, s (default ``time.time()``).
        """
        with self.lock:
            self.now = self.clock()
            ros_now = time.time() if ros_now is None else float(ros_now)
            for _ in range(2000):
                try:
                    msg = self.conn.recv_msg()
                except (OSError, ValueError) as exc:
                    self._warn('recv', f'MAVLink receive failed: {exc}', 'error')
                    break
                if msg is None:
                    break
                self._handle(msg, ros_now)
            for text in self.link.update(self.now):
                self._event('error', text)
                self._interrupt('link lost')
            if self.now - self._last_heartbeat_sent >= 1.0 / self.config.heartbeat_rate_hz:
                self._last_heartbeat_sent = self.now
                self._send(mav.MAVLink_heartbeat_message(
                    mav.MAV_TYPE_ONBOARD_CONTROLLER, mav.MAV_AUTOPILOT_INVALID, 0, 0,
                    mav.MAV_STATE_ACTIVE, 3))
            for handle in self.commands.update(self.now):
                self._event('error', handle.message)
            self._maintain_streams()
            if self.procedure is not None:
                self.procedure.step()
                if self.procedure.done.is_set():
                    self._event('info' if self.procedure.ok else 'error', self.procedure.message)
                    self.procedure = None
            self._watchdog()
            self._publish_status()

    def _publish_status(self):
        status = self.status()
        if status != self._status:
            self._status = status
            self._on_status(status)

    def _handle(self, msg, ros_now: float):
        mtype = msg.get_type()
        if mtype == 'BAD_DATA':
            reason = str(getattr(msg, 'reason', ''))
            if 'signature' in reason:
                self.counters.add('rejected_signature')
                self._warn('signature', 'dropped a MAVLink message with a missing or wrong '
                           f'signature ({self.counters.values["rejected_signature"]} so far)')
            else:
                self.counters.add('bad_data')
            return
        if mtype == 'HEARTBEAT':
            was_up = self.link.up
            left_guided = self.link.custom_mode == GUIDED
            for text in self.link.on_heartbeat(msg, self.now):
                self._event('warn' if left_guided and text.startswith('mode') else 'info', text)
            if self.link.up and not was_up:
                self._on_link_up()
            if self.streaming and not self.gating_ok:
                self._interrupt(f'mode {self.link.mode}' if self.link.custom_mode != GUIDED
                                else 'vehicle disarmed')
            return
        if not self.link.is_target(msg):
            self.counters.add('foreign_messages')
            return
        if mtype == 'LOCAL_POSITION_NED':
            self._on_local_position(msg, ros_now)
        elif mtype == 'ATTITUDE_QUATERNION':
            try:
                self.attitude, self.rates = decode_attitude(msg)
                self.attitude_time = self.now
            except ValueError as exc:
                self.counters.add('dropped_attitude')
                self._warn('attitude', f'dropped ATTITUDE_QUATERNION: {exc} '
                           f'({self.counters.values["dropped_attitude"]} so far)')
        elif mtype == 'EXTENDED_SYS_STATE':
            if msg.landed_state != self.landed_state:
                self._event('info', f'landed state {landed_state_name(self.landed_state)} -> '
                            f'{landed_state_name(msg.landed_state)}')
            self.landed_state = int(msg.landed_state)
        elif mtype == 'COMMAND_ACK':
            handle = self.commands.on_ack(msg, self.now)
            if handle is not None and not handle.ok:
                self._event('error', handle.message)
        elif mtype == 'STATUSTEXT':
            self._event('info', f'autopilot: {msg.text}')

    def _on_local_position(self, msg, ros_now: float):
        boot_ms = int(msg.time_boot_ms)
        if self._last_boot_ms is not None and self._last_boot_ms - 1000 < boot_ms \
                < self._last_boot_ms:
            self.counters.add('dropped_position')
            return   # older than the last one: reordered on the way
        try:
            pos, vel = decode_local_position(msg)
        except ValueError as exc:
            self.counters.add('dropped_position')
            self._warn('position', f'dropped LOCAL_POSITION_NED: {exc} '
                       f'({self.counters.values["dropped_position"]} so far)')
            return
        self._last_boot_ms = boot_ms
        self.position, self.velocity, self.position_time = pos, vel, self.now
        stamp = self.time_mapper.stamp(boot_ms / 1000.0, ros_now)
        if self.attitude is None or self.now - self.attitude_time > self.config.state_timeout:
            self.counters.add('odometry_without_attitude')
            if self.attitude is not None:      # stale, not merely not yet received
                self._warn('no_attitude', 'LOCAL_POSITION_NED without a fresh '
                           'ATTITUDE_QUATERNION: no odometry published')
            return
        sample = odometry_sample(stamp, pos, vel, self.attitude, self.rates)
        self._on_odometry(sample)

    def _on_link_up(self):
        self._stream_handles.clear()
        self._last_stream_request = -math.inf
        if self.config.set_ekf_origin:
            lat, lon, alt = self.config.ekf_origin
            self._send(mav.MAVLink_set_gps_global_origin_message(
                self.link.target_system, int(round(lat * 1e7)), int(round(lon * 1e7)),
                int(round(alt * 1000.0)), int(time.time() * 1e6)))
            self._event('info', f'sent SET_GPS_GLOBAL_ORIGIN {lat:.7f}, {lon:.7f}, {alt:.1f} m')

    def _maintain_streams(self):
        """Request the configured message intervals; again when a stream goes quiet."""
        if not self.link.up or self.now - self._last_stream_request < STREAM_CHECK_PERIOD:
            return
        quiet = self.now - self.position_time > STREAM_CHECK_PERIOD
        if self._stream_handles and not quiet and all(h.ok for h in self._stream_handles.values()):
            return
        if any(h.pending for h in self._stream_handles.values()):
            return
        self._last_stream_request = self.now
        for attr, msg_id in STREAMS.items():
            rate = getattr(self.config, attr)
            if rate > 0.0:
                self._stream_handles[msg_id] = self.commands.send(
                    mav.MAV_CMD_SET_MESSAGE_INTERVAL, (msg_id, 1.0e6 / rate), self.target,
                    self.now)

    # ------------------------------------------------------------------ setpoints
    def on_setpoint(self, sp: Setpoint) -> tuple[bool, str]:
        """Forward a planner setpoint if every rule allows it; return (sent, why not)."""
        with self.lock:
            self.now = self.clock()
            if self.interrupted:
                self.counters.add('refused_interrupted')
                return self._refuse('interrupted', f'setpoint refused: interrupted '
                                    f'({self.interrupted}); waiting for planner/state to change')
            if self.procedure is not None:
                self.counters.add('refused_procedure')
                return self._refuse('procedure', f'setpoint refused: {self.procedure.name} is '
                                    'commanding the vehicle')
            if not self.gating_ok:
                self.counters.add('refused_gating')
                return self._refuse('gating', f'setpoint not forwarded: {self._gating_text()}')
            fresh = self._fresh_position()
            vehicle = self.position if fresh else None
            if not fresh and self.limits.max_distance > 0.0:
                self.counters.add('refused_no_position')
                return self._refuse('no_position', 'setpoint refused: no fresh vehicle position '
                                    'to check max_setpoint_distance against')
            limited, violations = apply_limits(sp, self.limits, vehicle)
            if limited is None:
                self.counters.add('refused_limits')
                return self._refuse('limits', 'setpoint refused: ' + '; '.join(violations))
            if violations:
                self.counters.add('clamped')
                self._warn('clamp', 'setpoint clamped: ' + '; '.join(violations))
            mask = MASK_POS_VEL_ACC_YAW if self.config.send_acceleration else MASK_POS_VEL_YAW
            self._send(position_target(limited, self.time_boot_ms(), *self.target, mask))
            self.counters.add('forwarded')
            self.last_setpoint = limited
            self.last_forward_time = self.now
            self.streaming = True
            self.holding = False
            return True, ''

    def _refuse(self, key: str, text: str) -> tuple[bool, str]:
        self._warn('refuse_' + key, text)
        return False, text

    def _gating_text(self) -> str:
        if not self.link.up:
            return 'no link to the autopilot'
        if self.link.custom_mode != GUIDED:
            return f'mode is {self.link.mode}, not GUIDED'
        return 'vehicle is not armed'

    def _interrupt(self, reason: str, force: bool = False):
        """End a setpoint stream: refuse setpoints until planner/state changes."""
        if not (self.streaming or force) or self.interrupted:
            return
        self.interrupted = reason
        self.streaming = False
        self._event('error', f'setpoints interrupted: {reason}; refused until planner/state '
                    'changes')

    def _watchdog(self):
        if self.holding and self.gating_ok and self._hold_target is not None \
                and self.now - self._last_hold_sent >= HOLD_RESEND_PERIOD:
            self._send_hold()
        if not self.streaming or self.now - self.last_forward_time <= \
                self.config.setpoint_timeout:
            return
        gap = self.now - self.last_forward_time
        self._interrupt(f'setpoint watchdog: no setpoint for {gap:.2f} s '
                        f'(setpoint_timeout {self.config.setpoint_timeout:g} s)')
        self.hold(f'setpoint watchdog ({self.config.watchdog_action})')

    def hold(self, reason: str):
        """
        Stop the vehicle where it is, by ``watchdog_action``.

        ``'hold'``: a GUIDED position target at the stopping point ``p + v |v| / (2 a)``
        (``a`` = ``max_accel``; ArduPilot's own brake target has this form), clipped
        into the fence box, with zero velocity.
        """
        with self.lock:
            action = self.config.watchdog_action
            if action == 'hold' and self._fresh_position():
                yaw = self._current_yaw()
                if yaw is None:
                    yaw = self.last_setpoint.yaw if self.last_setpoint is not None else 0.0
                v = self.velocity
                stop = self.position + v * float(np.linalg.norm(v)) / (2.0 * self.limits.max_accel)
                stop = np.clip(stop, self.limits.fence_min, self.limits.fence_max)
                self._hold_target = Setpoint(stop, np.zeros(3), np.zeros(3), yaw)
                self.holding = True
                self._send_hold()
                pos = ', '.join(f'{c:.2f}' for c in stop)
                self._event('warn', f'{reason}: holding at [{pos}] m ENU')
                return
            mode = 'LAND' if action == 'hold' else action.upper()
            if action == 'hold':
                self._event('error', f'{reason}: no fresh vehicle position to hold at; '
                            'switching to LAND')
            else:
                self._event('warn', f'{reason}: switching to {mode}')
            self._start(Procedure(f'switch to {mode}', self._set_mode_steps(mode_number(mode))),
                        force=True)

    def _send_hold(self):
        self._last_hold_sent = self.now
        if self.target is not None:
            self._send(position_target(self._hold_target, self.time_boot_ms(), *self.target,
                                       MASK_POS_VEL_YAW))

    def on_planner_state(self, state: str):
        """Feed ``planner/state``: a change clears an interruption; DONE runs ``on_done``."""
        with self.lock:
            self.now = self.clock()
            state = str(state).strip().upper()
            previous, self.planner_state = self.planner_state, state
            if state == previous:
                return
            if self.interrupted:
                self._event('info', f'planner/state {previous or "-"} -> {state}: '
                            'interruption cleared')
                self.interrupted = ''
            if state == 'LANDING' and not self.gating_ok:
                self._interrupt(f'LANDING began while {self._gating_text()}', force=True)
            elif state == 'DONE' and self.streaming and self.gating_ok:
                self.streaming = False
                self._on_done()

    def _on_done(self):
        action = self.config.on_done
        if action == 'land':
            self._start(Procedure('on_done land', self._set_mode_steps(LAND)), force=True)
        elif action == 'disarm':
            self._start(Procedure('on_done touchdown and disarm', self._touchdown_steps()),
                        force=True)
        else:
            self._event('info', 'planner DONE; on_done is none: the vehicle keeps its last '
                        'setpoint')

    # ------------------------------------------------------------------ mocap
    def on_mocap(self, stamp: float, position, orientation, frame_id: str) -> tuple[bool, str]:
        """Forward a motion-capture pose (ENU, xyzw) as VISION_POSITION_ESTIMATE."""
        with self.lock:
            if self.config.mocap_message == 'none':
                return False, 'mocap_message is none'
            if frame_id != self.config.map_frame:
                self.counters.add('dropped_mocap')
                return self._refuse('mocap_frame', f'mocap pose dropped: frame_id {frame_id!r}, '
                                    f'expected {self.config.map_frame!r}')
            now = self.now = self.clock()
            rate = self.config.mocap_max_rate_hz
            if rate > 0.0 and now - self._last_mocap_sent < 0.999 / rate:
                return False, 'rate limited'
            usec = int(round(stamp * 1e6))
            if usec <= self._last_mocap_usec:
                self.counters.add('dropped_mocap')
                return self._refuse('mocap_order', 'mocap pose dropped: stamp not newer than '
                                    'the previous one')
            try:
                msg = vision_position_estimate(usec, position, orientation)
            except ValueError as exc:
                self.counters.add('dropped_mocap')
                return self._refuse('mocap_bad', f'mocap pose dropped: {exc}')
            self._send(msg)
            self._last_mocap_sent, self._last_mocap_usec = now, usec
            self.counters.add('mocap_sent')
            return True, ''

    # ------------------------------------------------------------------ procedures
    def _start(self, procedure: Procedure, force: bool = False) -> Procedure:
        if self.procedure is not None:
            if not force:
                procedure.finish(False, f'{procedure.name} refused: {self.procedure.name} is '
                                 'still running')
                return procedure
            self.procedure.finish(False, f'{self.procedure.name} cancelled by {procedure.name}')
            self._event('warn', self.procedure.message)
        self.procedure = procedure
        self.streaming = self.holding = False
        procedure.step()
        if procedure.done.is_set():
            self._event('info' if procedure.ok else 'error', procedure.message)
            self.procedure = None
        return procedure

    def takeoff(self, height: float | None = None) -> Procedure:
        """GUIDED, arm, MAV_CMD_NAV_TAKEOFF to ``height`` (m, default takeoff_height)."""
        with self.lock:
            self.now = self.clock()
            height = self.config.takeoff_height if height is None else float(height)
            self.interrupted = ''
            self.streaming = False
            return self._start(Procedure('takeoff', self._takeoff_steps(height)))

    def land(self) -> Procedure:
        """Switch to LAND (cancels any other procedure)."""
        with self.lock:
            self.now = self.clock()
            self.streaming = False
            return self._start(Procedure('land', self._set_mode_steps(LAND)), force=True)

    def _command(self, command: int, params, what: str, supersede: bool = False):
        if self.target is None:
            raise ProcedureError(f'{what}: no autopilot heard yet')
        handle = self.commands.send(command, params, self.target, self.now, supersede)
        while handle.pending:
            yield
        if not handle.ok:
            raise ProcedureError(f'{what}: {handle.message}')

    def _until(self, predicate, timeout: float, what: str, guard=None):
        deadline = self.now + timeout
        while not predicate():
            if guard is not None:
                guard()
            if self.now > deadline:
                raise ProcedureError(f'{what}: not done after {timeout:g} s')
            yield

    def _require_link(self):
        if not self.link.up:
            raise ProcedureError('no link to the autopilot')

    def _set_mode_steps(self, mode: int):
        self._require_link()
        name = protocol.mode_name(mode)
        if self.link.custom_mode != mode:
            yield from self._command(mav.MAV_CMD_DO_SET_MODE,
                                     (mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, mode),
                                     f'set mode {name}', supersede=True)
            yield from self._until(lambda: self.link.custom_mode == mode,
                                   max(3.0, 2.0 / self.config.heartbeat_rate_hz),
                                   f'heartbeat to report {name}')
        return f'mode {name}'

    def _guided_guard(self):
        self._require_link()
        if self.link.custom_mode != GUIDED:
            raise ProcedureError(f'mode changed to {self.link.mode}')

    def _takeoff_steps(self, height: float):
        self._require_link()
        if self.link.armed and self.landed_state == mav.MAV_LANDED_STATE_IN_AIR:
            raise ProcedureError('the vehicle is already flying')
        if not self._fresh_position():
            raise ProcedureError('no fresh LOCAL_POSITION_NED: the EKF has no position')
        yield from self._set_mode_steps(GUIDED)
        if not self.link.armed:
            yield from self._command(mav.MAV_CMD_COMPONENT_ARM_DISARM, (1,), 'arm')
            yield from self._until(lambda: self.link.armed, 3.0, 'heartbeat to report armed',
                                   self._guided_guard)
        z0 = float(self.position[2])
        yield from self._command(mav.MAV_CMD_NAV_TAKEOFF, (0, 0, 0, 0, 0, 0, height),
                                 f'take-off to {height:g} m')
        margin = max(0.1, 0.05 * height)      # m: "there" when this close and settling
        yield from self._until(lambda: self._fresh_position()
                               and self.position[2] - z0 >= height - margin
                               and abs(self.velocity[2]) < 0.2,
                               self.config.takeoff_timeout, f'climb to {height:g} m',
                               self._guided_guard)
        return f'takeoff done: hovering at {self.position[2]:.2f} m'

    def _touchdown_steps(self):
        self._require_link()
        speed = self.config.touchdown_speed
        last = self.last_setpoint
        horizontal = np.zeros(3) if last is None else np.array([*last.velocity[:2], 0.0])
        yaw = self._current_yaw()
        yaw = yaw if yaw is not None else (last.yaw if last is not None else 0.0)
        descent = Setpoint(np.zeros(3), horizontal + np.array([0.0, 0.0, -speed]),
                           np.zeros(3), yaw)
        descent, _ = apply_limits(descent, dataclasses.replace(
            self.limits, max_distance=0.0, fence_min=(-1e9,) * 3, fence_max=(1e9,) * 3,
            action='clamp'))
        deadline = self.now + self.config.touchdown_timeout
        last_sent = -math.inf
        while self.landed_state != mav.MAV_LANDED_STATE_ON_GROUND:
            self._guided_guard()
            if self.now > deadline:
                self._event('error', 'touchdown not detected after '
                            f'{self.config.touchdown_timeout:g} s: switching to LAND')
                yield from self._set_mode_steps(LAND)
                raise ProcedureError('touchdown not detected; LAND mode instead')
            if self.now - last_sent >= TOUCHDOWN_SEND_PERIOD:
                last_sent = self.now
                self._send(position_target(descent, self.time_boot_ms(), *self.target,
                                           MASK_VEL_YAW))
            yield
        yield from self._command(mav.MAV_CMD_COMPONENT_ARM_DISARM, (0,), 'disarm')
        yield from self._until(lambda: not self.link.armed, 3.0, 'heartbeat to report disarmed')
        return 'touchdown: on the ground and disarmed'
