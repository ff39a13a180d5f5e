"""
The bridge: one MAVLink link to ArduPilot Copter, driven by :meth:`Bridge.tick`.

No ROS here. The node calls :meth:`Bridge.tick` at ``tick_rate_hz`` and feeds
setpoints, planner states and mocap poses in; the bridge calls back with
odometry samples, status changes and log events. Nothing blocks; everything
runs on the caller's (the node's single-threaded executor's) thread.

:class:`Bridge` is the facade over one object per job, as mavros has one plugin
per job; each file of this package is one of them:

==========================  ===========================================================
``connection.py``           the byte link: open ``fcu_url``, reopen with back-off
``link.py``                 heartbeats -> link up/lost, mode, arming; COMMAND_LONG / ACK
``streams.py``              messages in (vehicle state), our heartbeat, stream requests
``gate.py``                 the setpoint gate (a state machine) and the limits
``watchdog.py``             the setpoint watchdog and the hold
``procedures.py``           take-off, land, ``on_done`` touchdown, mode switches
``mocap.py``                motion capture -> VISION_POSITION_ESTIMATE or ODOMETRY
``setpoint.py``             SET_POSITION_TARGET_LOCAL_NED encoding and limits
``telemetry.py``            message decoding, frames, boot-time mapping
==========================  ===========================================================

Safety rules (docs/setpoint_gate.md):

1. a setpoint is forwarded only while the link is up, the mode is GUIDED, the
   vehicle is armed, no procedure of the bridge commands the vehicle, and the
   gate is FORWARDING -- a maneuver that began (``planner/state`` entering
   LANDING) while the gate was READY;
2. any interruption (pilot mode change, disarm, link loss, the watchdog, a
   procedure) ends the stream for good: its later setpoints -- LANDING, DONE
   or ABORTED holds -- are refused until a new maneuver or a take-off;
3. non-finite, stale, out-of-order setpoints are never forwarded; setpoints
   beyond the limits (speed, acceleration, geofence box, distance from the
   vehicle) are clamped or refused, and logged.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Callable

from dmp_otsa_ros.mavlink import protocol
from dmp_otsa_ros.mavlink.config import BridgeConfig
from dmp_otsa_ros.mavlink.connection import Connection
from dmp_otsa_ros.mavlink.gate import GateEvent, GateState, SetpointForwarder, SetpointGate
from dmp_otsa_ros.mavlink.link import CommandManager, LinkMonitor
from dmp_otsa_ros.mavlink.mocap import MocapForwarder
from dmp_otsa_ros.mavlink.procedures import Procedure, ProcedureError, Procedures
from dmp_otsa_ros.mavlink.protocol import GUIDED, landed_state_name
from dmp_otsa_ros.mavlink.setpoint import Setpoint
from dmp_otsa_ros.mavlink.streams import STREAMS, MessageStreams
from dmp_otsa_ros.mavlink.watchdog import Watchdog

__all__ = ['Bridge', 'Procedure', 'ProcedureError', 'VehicleStatus', 'PLANNER_STATES']

PLANNER_STATES = ('IDLE', 'WAITING', 'LANDING', 'DONE', 'ABORTED')
WARN_PERIOD = 2.0               # s: repeated warnings of one kind are logged this often
MAX_MESSAGES_PER_TICK = 2000    # a flood cannot stall the tick


@dataclass(frozen=True)
class VehicleStatus:
    """What the graph is told about the vehicle (see the node's status topics)."""

    link: bool
    mode: str
    armed: bool
    landed_state: str
    guided: bool      # the gate is READY or FORWARDING: setpoints (of a new maneuver) go out
    interrupted: str = ''
    gate: str = ''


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

    #: Parameters that need a new connection: :meth:`reconfigure` refuses to change them.
    RESTART_ONLY = ('fcu_url', 'fcu_baud', 'system_id', 'component_id', 'target_system',
                    'signing_key_file', 'tick_rate_hz')

    def __init__(self, config: BridgeConfig, on_odometry: Callable | None = None,
                 on_status: Callable | None = None, on_event: Callable | None = None,
                 connection=None, clock: Callable[[], float] = time.monotonic):
        self.config = config
        self.clock = clock
        self.limits = config.limits()
        self._on_odometry = on_odometry or (lambda sample: None)
        self._on_status = on_status or (lambda status: None)
        self._on_event = on_event or (lambda level, text: None)
        self.counters = _Counters()
        self._warned: dict[str, float] = {}
        self._t0 = self.now = clock()
        key = None
        if config.signing_key_file:
            key, warnings = protocol.load_signing_key(config.signing_key_file)
            for text in warnings:
                self.event('warn', text)
        self.signing = key is not None
        self.connection = Connection(protocol.parse_fcu_url(config.fcu_url, config.fcu_baud),
                                     config.system_id, config.component_id, key,
                                     on_event=self.event, mavfile=connection)
        self.link = LinkMonitor(config.link_timeout, config.target_system)
        self.commands = CommandManager(self.send, config.command_timeout,
                                       config.command_retries,
                                       (config.system_id, config.component_id))
        self.planner_state = ''
        self._vehicle_ok = False
        self.gate = SetpointGate(lambda: self.gating_ok, self._on_transition)
        self.streams = MessageStreams(self)
        self.forwarder = SetpointForwarder(self)
        self.watchdog = Watchdog(self)
        self.procedures = Procedures(self)
        self.mocap = MocapForwarder(self)
        self._status: VehicleStatus | None = None
        self.event('info', f'setpoint gate {self.gate.state.value}: {self.gate.reason}')

    # ------------------------------------------------------------------ shared plumbing
    @property
    def conn(self):
        """The pymavlink connection now open (None between a drop and its reopen)."""
        return self.connection.mavfile

    def send(self, msg):
        """Send one message (dropped while the connection is closed)."""
        try:
            self.connection.send(msg, self.now)
        except OSError as exc:
            self.warn('send', f'MAVLink send failed: {exc}')

    def event(self, level: str, text: str):
        """Report one event: a ``vehicle/event`` line."""
        self._on_event(level, text)

    def warn(self, key: str, text: str, level: str = 'warn'):
        """Log ``text`` at most every WARN_PERIOD s per ``key`` (counts are in ``counters``)."""
        last = self._warned.get(key, -math.inf)
        if self.now - last >= WARN_PERIOD:
            self._warned[key] = self.now
            self.event(level, text)

    def refuse(self, key: str, text: str) -> tuple[bool, str]:
        """Log a refusal (rate-limited) and return ``(False, text)``."""
        self.warn('refuse_' + key, text)
        return False, text

    def publish_odometry(self, sample):
        self._on_odometry(sample)

    @property
    def target(self) -> tuple[int, int] | None:
        if self.link.target_system is None:
            return None
        return self.link.target_system, self.link.target_component

    def time_boot_ms(self) -> int:
        return int((self.clock() - self._t0) * 1000.0)

    # ------------------------------------------------------------------ vehicle state
    time_mapper = property(lambda self: self.streams.time_mapper)
    position = property(lambda self: self.streams.position)
    velocity = property(lambda self: self.streams.velocity)
    attitude = property(lambda self: self.streams.attitude)
    landed_state = property(lambda self: self.streams.landed_state)
    procedure = property(lambda self: self.procedures.current,
                         doc='The running procedure, or None.')
    last_setpoint = property(lambda self: self.forwarder.last_setpoint)
    streaming = property(lambda self: self.gate.forwarding,
                         doc='Setpoints are being forwarded (gate FORWARDING).')
    holding = property(lambda self: self.watchdog.holding,
                       doc="The bridge's own hold is being sent (gate HOLDING).")
    interrupted = property(lambda self: self.gate.interrupted)

    @property
    def gating_ok(self) -> bool:
        """Link up, GUIDED and armed: the autopilot takes our setpoints."""
        return self.link.up and self.link.custom_mode == GUIDED and self.link.armed

    def gating_text(self) -> str:
        """Why the vehicle does not take setpoints now."""
        if not self.link.up:
            return 'no link to the autopilot'
        if self.link.custom_mode != GUIDED:
            return f'mode is {self.link.mode}, not GUIDED'
        return 'vehicle is not armed'

    def status(self) -> VehicleStatus:
        return VehicleStatus(self.link.up, self.link.mode if self.link.up else 'NO_LINK',
                             self.link.armed, landed_state_name(self.landed_state),
                             self.gate.guided and self.gating_ok, self.gate.interrupted,
                             self.gate.state.value)

    def _publish_status(self):
        status = self.status()
        if status != self._status:
            self._status = status
            self._on_status(status)

    # ------------------------------------------------------------------ the gate
    def _on_transition(self, old: GateState, new: GateState, event: GateEvent, reason: str):
        if new is GateState.FORWARDING:
            self.forwarder.last_forward_time = self.now     # the watchdog starts now
        # the end of the bridge's own procedure (on_done land) is expected: info; any other
        # interruption (a pilot, a disarm, a lost link) and a hold are worth a warning
        level = 'info' if event is GateEvent.PROCEDURE_END else \
            'warn' if new in (GateState.INTERRUPTED, GateState.HOLDING) else 'info'
        self.event(level, f'setpoint gate {old.value} -> {new.value} ({event.value}): {reason}')

    def _check_vehicle(self, reason: str | None = None):
        """Tell the gate when the vehicle starts or stops taking setpoints."""
        ok = self.gating_ok
        if ok == self._vehicle_ok:
            return
        self._vehicle_ok = ok
        if ok:
            self.gate.feed(GateEvent.VEHICLE_OK, 'link up, GUIDED and armed')
            return
        if reason is None:
            reason = 'link lost' if not self.link.up else \
                f'mode {self.link.mode}' if self.link.custom_mode != GUIDED else \
                'vehicle disarmed'
        self.gate.feed(GateEvent.VEHICLE_LOST, reason)

    def on_heartbeat(self, msg):
        """Take a HEARTBEAT (from any system): link state, mode and arming."""
        was_up = self.link.up
        left_guided = self.link.custom_mode == GUIDED
        for text in self.link.on_heartbeat(msg, self.now):
            self.event('warn' if left_guided and text.startswith('mode') else 'info', text)
        if self.link.up and not was_up:
            self.streams.on_link_up()
        self._check_vehicle()

    # ------------------------------------------------------------------ tick
    def tick(self, ros_now: float | None = None):
        """
        Read the link, run timers, procedures and the watchdog.

        ``ros_now``: receiver time for odometry stamps, s (default ``time.time()``).
        """
        self.now = self.clock()
        ros_now = time.time() if ros_now is None else float(ros_now)
        was_open = self.connection.is_open
        for _ in range(MAX_MESSAGES_PER_TICK):
            try:
                msg = self.connection.recv_msg(self.now)
            except (OSError, ValueError) as exc:
                self.warn('recv', f'MAVLink receive failed: {exc}', 'error')
                break
            if msg is None:
                break
            self.streams.handle(msg, ros_now)
        if was_open and not self.connection.is_open and self.link.up:
            self.link.up = False
            self.link.losses += 1
            self.event('error', 'link lost: the MAVLink connection dropped')
        for text in self.link.update(self.now):
            self.event('error', text)
        self._check_vehicle()
        self.streams.update()
        for handle in self.commands.update(self.now):
            self.event('error', handle.message)
        self.procedures.step()
        self.watchdog.update()
        self._publish_status()

    # ------------------------------------------------------------------ inputs
    def on_setpoint(self, sp: Setpoint, stamp: float | None = None,
                    ros_now: float | None = None) -> tuple[bool, str]:
        """
        Forward a planner setpoint if every rule allows it; return (sent, why not).

        ``stamp`` (its header stamp, s) and ``ros_now`` (the receiver's clock, s),
        when given, refuse out-of-order and stale setpoints.
        """
        self.now = self.clock()
        return self.forwarder.on_setpoint(sp, stamp, ros_now)

    def on_planner_state(self, state: str):
        """Feed ``planner/state``: a new maneuver opens the gate; DONE runs ``on_done``."""
        self.now = self.clock()
        state = str(state).strip().upper()
        previous = self.planner_state
        if state == previous:
            return
        if state not in PLANNER_STATES:
            self.warn('planner_state', f'planner/state {state!r} is not one of '
                      f'{PLANNER_STATES}: ignored')
            return
        self.planner_state = state
        change = f'planner/state {previous or "(none yet)"} -> {state}'
        if state == 'LANDING':
            if previous not in PLANNER_STATES:
                self.event('warn', f'{change}: a maneuver this bridge did not see begin; its '
                           'setpoints are not forwarded')
                return
            reason = f'{change}: a new maneuver' if self.gating_ok else \
                f'{change}: LANDING began while {self.gating_text()}'
            self.gate.feed(GateEvent.NEW_MANEUVER, reason)
        elif state in ('IDLE', 'WAITING'):
            self.gate.feed(GateEvent.NO_MANEUVER, f'{change}: no maneuver running')
        elif state == 'DONE' and self.gate.forwarding:
            self.procedures.on_done()
        elif self.gate.state is GateState.INTERRUPTED:
            self.gate.feed(GateEvent.MANEUVER_ENDED, f'{change}: the interrupted maneuver is '
                           'over; its stream stays refused, a new one may start')
        elif self.gate.interrupted:
            self.event('info', f'{change}: still interrupted ({self.gate.interrupted}); '
                       'not forwarded')
        self._publish_status()

    def on_mocap(self, stamp: float, position, orientation, frame_id: str,
                 ros_now: float | None = None) -> tuple[bool, str]:
        """Forward a motion-capture pose (ENU, xyzw) as ``mocap_message`` says."""
        self.now = self.clock()
        return self.mocap.on_pose(stamp, position, orientation, frame_id, ros_now)

    # ------------------------------------------------------------------ commands
    def hold(self, reason: str):
        """Stop the vehicle where it is, by ``watchdog_action`` (see watchdog.py)."""
        self.now = self.clock()
        self.watchdog.hold(reason)

    def takeoff(self, height: float | None = None) -> Procedure:
        """GUIDED, arm, MAV_CMD_NAV_TAKEOFF to ``height`` (m, default takeoff_height)."""
        self.now = self.clock()
        height = self.config.takeoff_height if height is None else float(height)
        return self.procedures.takeoff(height)

    def land(self) -> Procedure:
        """Switch to LAND (cancels any other procedure)."""
        self.now = self.clock()
        return self.procedures.land()

    # ------------------------------------------------------------------ life cycle
    def reconfigure(self, config: BridgeConfig):
        """Apply new parameters at runtime; ValueError for one of :data:`RESTART_ONLY`."""
        fixed = [n for n in self.RESTART_ONLY if getattr(config, n) != getattr(self.config, n)]
        if fixed:
            raise ValueError(f'parameter(s) {fixed} cannot change at runtime: restart the node')
        streams = any(getattr(config, n) != getattr(self.config, n) for n in STREAMS)
        self.config, self.limits = config, config.limits()
        self.link.timeout = config.link_timeout
        self.commands.timeout = config.command_timeout
        self.commands.retries = config.command_retries
        if streams:
            self.streams.rates_changed()

    def close(self):
        self.commands.cancel_all('bridge closed')
        self.procedures.cancel('bridge closed')
        self.connection.close()
