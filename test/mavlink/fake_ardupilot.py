"""
A MAVLink peer that behaves as ArduPilot Copter does for everything the bridge uses.

Over a real UDP socket on 127.0.0.1 (bound to port 0; read ``peer.port``), in
its own thread, with a simulated vehicle:

* HEARTBEAT at 1 Hz from system 1 component 1: MAV_TYPE_QUADROTOR,
  MAV_AUTOPILOT_ARDUPILOTMEGA, custom_mode = the Copter mode number (GUIDED = 4),
  MAV_MODE_FLAG_SAFETY_ARMED when armed;
* COMMAND_LONG -> COMMAND_ACK (to the sender's ids): MAV_CMD_DO_SET_MODE,
  MAV_CMD_COMPONENT_ARM_DISARM (arming on the ground only; disarming in the air
  refused without the force code), MAV_CMD_NAV_TAKEOFF (GUIDED, armed, landed),
  MAV_CMD_SET_MESSAGE_INTERVAL (nothing but the heartbeat is streamed until
  asked, EXTENDED_SYS_STATE included); any command can be made to fail with a
  chosen MAV_RESULT through ``refuse``;
* SET_POSITION_TARGET_LOCAL_NED taken in GUIDED only, in MAV_FRAME_LOCAL_NED:
  position+velocity(+acceleration), velocity(+acceleration), acceleration or
  position alone; position with acceleration but without velocity (or a
  partial vector, force, or another frame) is rejected and the vehicle stops and
  holds; velocity and acceleration are zeroed when not renewed for GUID_TIMEOUT
  (3 s);
* a land detector that needs ``LAND_DETECT_TIME`` (1 s) on the ground with the
  thrust demand at its lower limit, so a setpoint at the pad's height is not yet
  landed; LAND mode descends and disarms on detection; DISARM_DELAY (10 s)
  disarms a vehicle left landed;
* MAVLink 2 signing: with a key, only signed messages are accepted (unsigned
  RADIO_STATUS and RADIO excepted, as ArduPilot does on every port but USB) and
  everything sent is signed;
* VISION_POSITION_ESTIMATE and ODOMETRY recorded (``vision``, ``odometry``);
* as the real SITL does (docs/sitl.md), with ``ekf_delay`` > 0: no
  LOCAL_POSITION_NED at all and arming refused (MAV_RESULT_FAILED and a
  "PreArm: Need Position Estimate" STATUSTEXT) until EKF3 has a position,
  ``ekf_delay`` s after the start (about 40 s on ArduPilot SITL; 0 by default).

The vehicle is the project's simulator (:mod:`dmp_otsa_ros.sim`): the
:class:`~dmp_otsa_ros.sim.quadrotor.Quadrotor` airframe under the
:class:`~dmp_otsa_ros.sim.controller.PositionController` model of ArduPilot's
AC_PosControl with default gains, in ENU (ground at z = 0). The peer converts
between it and MAVLink's NED/FRD with :mod:`dmp_otsa_ros.core.frames`, as the
bridge does: both ends agreeing would hide a shared mistake, so the encoding
tests check the conversions against a table of known pairs instead.
"""

from __future__ import annotations

import math
import threading
import time

import numpy as np

from dmp_otsa_ros.core.frames import (enu_to_ned, flu_to_frd, ned_to_enu,
                                      quat_enu_flu_to_ned_frd, quat_multiply, xyzw_to_wxyz,
                                      yaw_ned_to_enu)
from dmp_otsa_ros.mavlink.protocol import (COPTER_MODE_NUMBERS, FcuUrl, mav, mavutil,
                                           open_connection)
from dmp_otsa_ros.sim.controller import PositionController
from dmp_otsa_ros.sim.quadrotor import Quadrotor, QuadrotorParams

GUIDED = COPTER_MODE_NUMBERS['GUIDED']
LAND = COPTER_MODE_NUMBERS['LAND']
HOLD_MODES = {COPTER_MODE_NUMBERS[m] for m in ('LOITER', 'BRAKE', 'POSHOLD', 'ALT_HOLD')}
ACCEPTED_MODES = HOLD_MODES | {GUIDED, LAND, COPTER_MODE_NUMBERS['STABILIZE']}
GUID_TIMEOUT = 3.0          # s
LAND_DETECT_TIME = 1.0      # s on the ground with the throttle at its lower limit
THROTTLE_LOWER = 0.01       # throttle fraction counted as "at the lower limit"
DISARM_DELAY = 10.0         # s
LAND_SPEED = 0.5            # m/s, LAND mode descent (LAND_SPEED 50 cm/s)
PHYSICS_DT = 0.004          # s, largest physics sub-step
STREAMABLE = {mav.MAVLINK_MSG_ID_LOCAL_POSITION_NED, mav.MAVLINK_MSG_ID_ATTITUDE_QUATERNION,
              mav.MAVLINK_MSG_ID_EXTENDED_SYS_STATE}
LOCAL_FRAMES = {mav.MAV_FRAME_LOCAL_NED, mav.MAV_FRAME_LOCAL_OFFSET_NED,
                mav.MAV_FRAME_BODY_NED, mav.MAV_FRAME_BODY_OFFSET_NED}
ZERO = (0.0, 0.0, 0.0)


def _radio_status_only(_mav, msg_id: int) -> bool:
    """
    Accept what ArduPilot accepts unsigned on a signed link (other than USB).

    RADIO_STATUS and RADIO, from telemetry radios that cannot sign.
    """
    return msg_id in (mav.MAVLINK_MSG_ID_RADIO_STATUS, mav.MAVLINK_MSG_ID_RADIO)


class SimVehicle:
    """The simulator's airframe and ArduPilot position controller (ENU, SI)."""

    def __init__(self, position=(0.0, 0.0, 0.0), yaw: float = 0.0):
        self.params = QuadrotorParams(latch_on_touchdown=False)
        self.ctrl = PositionController(vehicle=self.params)
        self.teleport(position, yaw, hover=False)

    def teleport(self, position, yaw: float = 0.0, hover: bool = True):
        self.quad = Quadrotor(self.params, position, yaw=yaw, hover=hover)
        self.ctrl.reset()
        self.ctrl.set_target(position, yaw=yaw)
        self._q_prev = self.quad.attitude_xyzw()
        self.rates = np.zeros(3)          # FLU, rad/s

    @property
    def position(self) -> np.ndarray:
        return self.quad.position

    @property
    def velocity(self) -> np.ndarray:
        return self.quad.velocity

    @property
    def yaw(self) -> float:
        return self.quad.yaw

    @property
    def on_ground(self) -> bool:
        return self.quad.landed

    @property
    def throttle_low(self) -> bool:
        return self.ctrl.throttle <= THROTTLE_LOWER

    def set_target(self, position=None, velocity=None, acceleration=None, yaw=None):
        """Take a new target (ENU); no position means the vehicle's own (velocity control)."""
        pos = self.quad.position if position is None else position
        self.ctrl.set_target(pos, ZERO if velocity is None else velocity,
                             ZERO if acceleration is None else acceleration,
                             self.ctrl.target_yaw if yaw is None else yaw)

    def step(self, dt: float, motors_on: bool = True):
        q, ctl = self.quad, self.ctrl
        if motors_on:
            lx, ly, thr = ctl.update(dt, q._p, q._v, q._a[2], q.cos_tilt)
            q.step(dt, (lx, ly), thr, yaw_cmd=ctl.target_yaw)
        else:
            ctl.reset()
            ctl.throttle = 0.0
            q.step(dt, (0.0, 0.0), 0.0)
        q_now = q.attitude_xyzw()
        inv = np.array([-self._q_prev[0], -self._q_prev[1], -self._q_prev[2], self._q_prev[3]])
        dq = quat_multiply(inv, q_now)
        self.rates = 2.0 * np.sign(dq[3] or 1.0) * dq[:3] / dt
        self._q_prev = q_now


class FakeArduCopter:
    """
    ArduPilot Copter as seen over MAVLink (see the module docstring).

    ``position`` (m) and ``yaw`` (rad) of the start are ENU; the vehicle starts
    disarmed on the ground in STABILIZE.
    """

    def __init__(self, key: bytes | None = None, position=(0.0, 0.0, 0.0), yaw=0.0,
                 rate_hz: float = 250.0, system_id: int = 1, component_id: int = 1,
                 ekf_delay: float = 0.0):
        self.conn = open_connection(FcuUrl('udpin:127.0.0.1:0', 0, 'udpin'), system_id,
                                    component_id)
        if key is not None:
            self.conn.setup_signing(key, sign_outgoing=True, link_id=0,
                                    allow_unsigned_callback=_radio_status_only)
        self.port = self.conn.port.getsockname()[1]
        self.vehicle = SimVehicle(position, yaw)
        self.dt = 1.0 / rate_hz
        self.lock = threading.RLock()
        self.mode = COPTER_MODE_NUMBERS['STABILIZE']
        self.armed = False
        self.landed = True                    # the land detector's verdict
        self.taking_off = False
        self.takeoff_z = None
        self.refuse: dict[int, int] = {}      # MAV_CMD -> MAV_RESULT to answer instead
        self.ignore_commands = False          # swallow COMMAND_LONG without an ACK
        self.link_down = False                # neither send nor receive (a cut cable)
        self.intervals: dict[int, float] = {}  # msg id -> period s
        self._next_send: dict[int, float] = {}
        self.target_kind = 'pos'              # what the last target commands
        self.target_time = 0.0
        self._timed_out = False
        self.setpoints: list = []             # (time, message) of every target taken in GUIDED
        self.rejected: list = []              # (time, message, reason)
        self.ignored_setpoints = 0            # targets outside GUIDED
        self.commands: list = []              # (time, COMMAND_LONG)
        self.vision: list = []
        self.odometry: list = []
        self._landed_since = None
        self._disarm_timer_start = None
        self._clients_seen = 0
        self._t0 = time.monotonic()
        self.ekf_delay = float(ekf_delay)     # s until EKF3 reports a position
        self._running = True
        self._thread = threading.Thread(target=self._run, name='fake-ardupilot', daemon=True)
        self._thread.start()

    # -------------------------------------------------------------- test hooks
    @property
    def url(self) -> str:
        """The bridge's ``fcu_url`` for this peer."""
        return f'udpout:127.0.0.1:{self.port}'

    def close(self):
        self._running = False
        self._thread.join(timeout=2.0)
        self.conn.close()

    def pilot_set_mode(self, name: str):
        """Change mode as the pilot's mode switch does (no MAVLink involved)."""
        with self.lock:
            self._enter_mode(COPTER_MODE_NUMBERS[name])

    def hover_guided(self, position=(0.0, 0.0, 1.5), yaw=0.0):
        """Test shortcut: armed in GUIDED, hovering at ``position`` (ENU m, yaw rad)."""
        with self.lock:
            self.vehicle.teleport(position, yaw)
            self.armed, self.landed, self._landed_since = True, False, None
            self._enter_mode(GUIDED)
            self._next_send.pop(0, None)      # heartbeat now

    def send(self, msg):
        """Send any message as the autopilot (e.g. a NaN LOCAL_POSITION_NED)."""
        with self.lock:
            self.conn.mav.send(msg)

    def reboot(self, boot_ms: int = 0):
        """Restart the boot clock (a reboot): time_boot_ms continues from ``boot_ms``."""
        with self.lock:
            self._t0 = time.monotonic() - boot_ms / 1000.0

    def boot_ms(self) -> int:
        return int((time.monotonic() - self._t0) * 1000.0)

    def enu_position(self) -> np.ndarray:
        with self.lock:
            return self.vehicle.position

    def wait(self, predicate, timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            with self.lock:
                if predicate():
                    return True
            time.sleep(0.01)
        with self.lock:
            return bool(predicate())

    # -------------------------------------------------------------- loop
    def _run(self):
        last = time.monotonic()
        while self._running:
            time.sleep(self.dt)
            now = time.monotonic()
            with self.lock:
                while True:
                    try:
                        msg = self.conn.recv_msg()
                    except OSError:
                        break
                    if msg is None:
                        break
                    if not self.link_down:
                        if len(self.conn.clients) != self._clients_seen:
                            self._clients_seen = len(self.conn.clients)
                            self._next_send.pop(0, None)   # greet a new client at once
                        self._handle(msg, now)
                elapsed = min(now - last, 0.1)
                steps = max(1, int(math.ceil(elapsed / PHYSICS_DT)))
                for _ in range(steps):
                    self._physics(elapsed / steps, now)
                if not self.link_down:
                    self._stream(now)
            last = now

    def _ack(self, msg, result):
        self.conn.mav.send(mav.MAVLink_command_ack_message(
            msg.command, result, 0, 0, msg.get_srcSystem(), msg.get_srcComponent()))

    def _handle(self, msg, now):
        mtype = msg.get_type()
        if mtype == 'COMMAND_LONG':
            if msg.target_system != self.conn.mav.srcSystem:
                return
            self.commands.append((now, msg))
            if self.ignore_commands:
                return
            if msg.command in self.refuse:
                self._ack(msg, self.refuse[msg.command])
                return
            self._ack(msg, self._command(msg, now))
        elif mtype == 'SET_POSITION_TARGET_LOCAL_NED':
            if msg.target_system == self.conn.mav.srcSystem:
                self._position_target(msg, now)
        elif mtype == 'VISION_POSITION_ESTIMATE':
            self.vision.append((now, msg))
        elif mtype == 'ODOMETRY':
            self.odometry.append((now, msg))

    def _command(self, msg, now) -> int:
        cmd = msg.command
        if cmd == mav.MAV_CMD_DO_SET_MODE:
            mode = int(msg.param2)
            if not int(msg.param1) & mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED \
                    or mode not in ACCEPTED_MODES:
                return mav.MAV_RESULT_FAILED
            self._enter_mode(mode)
            return mav.MAV_RESULT_ACCEPTED
        if cmd == mav.MAV_CMD_COMPONENT_ARM_DISARM:
            if msg.param1 == 1.0:
                if self.armed:
                    return mav.MAV_RESULT_ACCEPTED
                if not self.landed:
                    return mav.MAV_RESULT_FAILED
                if not self.ekf_ready:
                    self.conn.mav.send(mav.MAVLink_statustext_message(
                        mav.MAV_SEVERITY_CRITICAL, b'PreArm: Need Position Estimate'))
                    return mav.MAV_RESULT_FAILED
                self.armed = True
                self._disarm_timer_start = now
                self.vehicle.set_target()          # hold where it stands
                return mav.MAV_RESULT_ACCEPTED
            if msg.param1 == 0.0:
                if not self.landed and int(msg.param2) != 21196:
                    return mav.MAV_RESULT_FAILED
                self.armed = False
                return mav.MAV_RESULT_ACCEPTED
            return mav.MAV_RESULT_DENIED
        if cmd == mav.MAV_CMD_NAV_TAKEOFF:
            if self.mode != GUIDED or not self.armed or not self.landed or msg.param7 <= 0.0:
                return mav.MAV_RESULT_FAILED
            p = self.vehicle.position
            self.takeoff_z = float(msg.param7)      # above home, here the origin
            self.vehicle.set_target((p[0], p[1], self.takeoff_z))
            self.target_kind, self.target_time = 'pos', now
            self.taking_off = True
            self.landed = False
            self._landed_since = None
            return mav.MAV_RESULT_ACCEPTED
        if cmd == mav.MAV_CMD_SET_MESSAGE_INTERVAL:
            msg_id, interval = int(msg.param1), msg.param2
            if msg_id not in STREAMABLE:
                return mav.MAV_RESULT_FAILED
            if interval <= 0:                        # -1 stops; 0 is "default", here off
                self.intervals.pop(msg_id, None)
            else:
                self.intervals[msg_id] = interval * 1e-6
            return mav.MAV_RESULT_ACCEPTED
        return mav.MAV_RESULT_UNSUPPORTED

    def _enter_mode(self, mode):
        self.mode = mode
        self.taking_off = False
        v = self.vehicle
        if mode == LAND:
            p = v.position
            v.set_target((p[0], p[1], p[2]), (0.0, 0.0, -LAND_SPEED), yaw=v.yaw)
            self.target_kind = 'land'
        else:                                        # GUIDED and the hold modes: stop here
            v.set_target(v.position, yaw=v.yaw)
            self.target_kind = 'pos'
        self.target_time = time.monotonic()

    def _reject(self, msg, now, reason):
        self.rejected.append((now, msg, reason))
        self.vehicle.set_target(self.vehicle.position)     # stop and hold
        self.target_kind, self.target_time = 'pos', now

    def _position_target(self, msg, now):
        if self.mode != GUIDED:
            self.ignored_setpoints += 1
            return
        self.setpoints.append((now, msg))
        if msg.coordinate_frame not in LOCAL_FRAMES:
            return self._reject(msg, now, 'frame')
        if msg.coordinate_frame != mav.MAV_FRAME_LOCAL_NED:
            return self._reject(msg, now, 'frame not simulated here')
        mask = msg.type_mask
        groups = []
        for bits in (0b111, 0b111000, 0b111000000):
            if mask & bits not in (0, bits):
                return self._reject(msg, now, 'partial vector')
            groups.append(not mask & bits)
        use_pos, use_vel, use_acc = groups
        if mask & 512:
            return self._reject(msg, now, 'force')
        if use_pos and use_acc and not use_vel:
            return self._reject(msg, now, 'position+acceleration without velocity')
        if not (use_pos or use_vel or use_acc):
            return self._reject(msg, now, 'nothing commanded')
        pos = ned_to_enu((msg.x, msg.y, msg.z)) if use_pos else None
        vel = ned_to_enu((msg.vx, msg.vy, msg.vz)) if use_vel else None
        acc = ned_to_enu((msg.afx, msg.afy, msg.afz)) if use_acc else None
        yaw = None if mask & 1024 else yaw_ned_to_enu(msg.yaw)
        if self.landed and (pos is None or pos[2] <= self.vehicle.position[2] + 0.05) \
                and (vel is None or vel[2] <= 0.0):
            return       # landed: ArduPilot keeps the motors at ground idle
        self.landed = False
        self.vehicle.set_target(pos, vel, acc, yaw)
        self.target_kind = ('pos' if use_pos else '') + ('vel' if use_vel else '') + \
            ('acc' if use_acc else '')
        self.target_time, self._timed_out = now, False
        self.taking_off = False

    # -------------------------------------------------------------- vehicle
    def _physics(self, dt, now):
        v = self.vehicle
        if dt <= 0.0:
            return
        kind = self.target_kind
        if self.mode == GUIDED and not self._timed_out and ('vel' in kind or 'acc' in kind) \
                and now - self.target_time > GUID_TIMEOUT:
            self._timed_out = True                   # GUID_TIMEOUT: stop, keep the position
            c = v.ctrl
            v.set_target(c.target_position if 'pos' in kind else v.position, yaw=c.target_yaw)
        motors = self.armed and not (self.landed and not self.taking_off)
        v.step(dt, motors_on=motors)
        self._land_detector(now)

    def _land_detector(self, now):
        v = self.vehicle
        idle = not self.armed or (self.landed and not self.taking_off)
        if v.on_ground and (idle or v.throttle_low) and not self.taking_off:
            if self._landed_since is None:
                self._landed_since = now
            if not self.landed and now - self._landed_since >= LAND_DETECT_TIME:
                self.landed = True
                self._disarm_timer_start = now
                if self.mode == LAND and self.armed:
                    self.armed = False
        else:
            self._landed_since = None
            if not v.on_ground:
                self.landed = False
        if self.armed and self.landed and self._disarm_timer_start is not None \
                and now - self._disarm_timer_start > DISARM_DELAY:
            self.armed = False
        if not self.landed:
            self._disarm_timer_start = None
        if self.taking_off and abs(v.position[2] - self.takeoff_z) < 0.1:
            self.taking_off = False

    def landed_state(self) -> int:
        if self.landed:
            return mav.MAV_LANDED_STATE_ON_GROUND
        if self.taking_off:
            return mav.MAV_LANDED_STATE_TAKEOFF
        if self.mode == LAND:
            return mav.MAV_LANDED_STATE_LANDING
        return mav.MAV_LANDED_STATE_IN_AIR

    @property
    def ekf_ready(self) -> bool:
        """Tell whether EKF3 has a position yet (``ekf_delay`` s after the start)."""
        return time.monotonic() - self._t0 >= self.ekf_delay

    def _stream(self, now):
        due = {0: 1.0}
        due.update(self.intervals)
        if not self.ekf_ready:
            due.pop(mav.MAVLINK_MSG_ID_LOCAL_POSITION_NED, None)
        for msg_id, period in due.items():
            if now < self._next_send.get(msg_id, 0.0):
                continue
            self._next_send[msg_id] = now + period
            self.conn.mav.send(self._message(msg_id))

    def _message(self, msg_id):
        v = self.vehicle
        boot = self.boot_ms()
        if msg_id == 0:
            base = mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | mav.MAV_MODE_FLAG_STABILIZE_ENABLED
            if self.mode == GUIDED or self.mode in HOLD_MODES:
                base |= mav.MAV_MODE_FLAG_GUIDED_ENABLED
            if self.armed:
                base |= mav.MAV_MODE_FLAG_SAFETY_ARMED
            status = mav.MAV_STATE_STANDBY if self.landed else mav.MAV_STATE_ACTIVE
            return mav.MAVLink_heartbeat_message(mav.MAV_TYPE_QUADROTOR,
                                                 mav.MAV_AUTOPILOT_ARDUPILOTMEGA, base,
                                                 self.mode, status, 3)
        if msg_id == mav.MAVLINK_MSG_ID_LOCAL_POSITION_NED:
            return mav.MAVLink_local_position_ned_message(
                boot, *enu_to_ned(v.position), *enu_to_ned(v.velocity))
        if msg_id == mav.MAVLINK_MSG_ID_ATTITUDE_QUATERNION:
            q = xyzw_to_wxyz(quat_enu_flu_to_ned_frd(v.quad.attitude_xyzw()))
            return mav.MAVLink_attitude_quaternion_message(boot, *q, *flu_to_frd(v.rates),
                                                           [0.0] * 4)
        return mav.MAVLink_extended_sys_state_message(mav.MAV_VTOL_STATE_UNDEFINED,
                                                      self.landed_state())


def rogue_connection(port: int, system_id: int = 1, component_id: int = 1):
    """Open an unsigned sender that claims the autopilot's ids, aimed at a bridge's port."""
    return mavutil.mavlink_connection(f'udpout:127.0.0.1:{port}', source_system=system_id,
                                      source_component=component_id, dialect='ardupilotmega')
