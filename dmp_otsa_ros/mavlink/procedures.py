"""
Procedures: take-off, land, the ``on_done`` touchdown, a mode switch -- multi-step, by the tick.

A :class:`Procedure` is a generator of steps that the bridge's tick advances
once per tick (it never blocks); when it ends, ``ok`` and ``message`` tell the
result and its done-callbacks run (the node resolves its service's rclpy Future
there). One procedure runs at a time; while it does, the setpoint gate is in
PROCEDURE and no planner setpoint is forwarded. Every step has a deadline
(``command_timeout`` x retries, ``takeoff_timeout``, ``touchdown_timeout``,
3 s for a mode or arming to show in the heartbeat), so every procedure ends.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Callable

import numpy as np

from dmp_otsa_ros.mavlink import protocol
from dmp_otsa_ros.mavlink.gate import GateEvent
from dmp_otsa_ros.mavlink.protocol import GUIDED, LAND, mav, mode_number
from dmp_otsa_ros.mavlink.setpoint import MASK_VEL_YAW, Setpoint, apply_limits, position_target

__all__ = ['Procedure', 'ProcedureError', 'Procedures', 'TOUCHDOWN_SEND_PERIOD']

TOUCHDOWN_SEND_PERIOD = 0.1     # s: descent setpoints (GUID_TIMEOUT is 3 s)


class ProcedureError(Exception):
    """A step of a procedure failed; the message says which and why."""


class _Flag:
    """Set once when the procedure is over (``done.is_set()``)."""

    def __init__(self):
        self._set = False

    def is_set(self) -> bool:
        return self._set

    def set(self):
        self._set = True


class Procedure:
    """A multi-step operation run by the tick; ``ok`` / ``message`` once ``done.is_set()``."""

    def __init__(self, name: str, steps):
        self.name = name
        self._steps = steps
        self.ok: bool | None = None
        self.message = ''
        self.done = _Flag()
        self._callbacks: list[Callable] = []

    def add_done_callback(self, callback: Callable[['Procedure'], None]):
        """Call ``callback(self)`` when the procedure is over (at once if it is)."""
        if self.done.is_set():
            callback(self)
        else:
            self._callbacks.append(callback)

    def step(self):
        """Advance by one tick of the bridge."""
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
        """End the procedure with this result (later calls change nothing)."""
        if self.done.is_set():
            return
        self.ok, self.message = ok, message
        self._steps.close()
        self.done.set()
        for callback in self._callbacks:
            callback(self)
        self._callbacks.clear()


class Procedures:
    """The bridge's procedures (module docstring); ``bridge`` is the shared context."""

    def __init__(self, bridge):
        self.b = bridge
        self.current: Procedure | None = None

    # ------------------------------------------------------------------ running
    def start(self, procedure: Procedure, force: bool = False) -> Procedure:
        """Run ``procedure``; ``force`` cancels a running one, else ``procedure`` is refused."""
        b = self.b
        if self.current is not None:
            if not force:
                procedure.finish(False, f'{procedure.name} refused: {self.current.name} is '
                                 'still running')
                return procedure
            self.current.finish(False, f'{self.current.name} cancelled by {procedure.name}')
            b.event('warn', self.current.message)
        self.current = procedure
        b.gate.feed(GateEvent.PROCEDURE_START, f'{procedure.name} commands the vehicle')
        self.step()
        return procedure

    def step(self):
        """Advance the running procedure; report and hand the gate back when it ends."""
        proc = self.current
        if proc is None:
            return
        proc.step()
        if not proc.done.is_set():
            return
        self.current = None
        b = self.b
        b.event('info' if proc.ok else 'error', proc.message)
        if proc.ok and proc.name == 'takeoff':
            b.gate.feed(GateEvent.TAKEOFF_DONE, proc.message)
        else:
            b.gate.feed(GateEvent.PROCEDURE_END, proc.message)

    def cancel(self, reason: str):
        """Fail the running procedure (the bridge closes)."""
        if self.current is not None:
            self.current.finish(False, f'{self.current.name} failed: {reason}')
            self.current = None

    # ------------------------------------------------------------------ the procedures
    def takeoff(self, height: float) -> Procedure:
        return self.start(Procedure('takeoff', self._takeoff_steps(height)))

    def land(self) -> Procedure:
        return self.start(Procedure('land', self._set_mode_steps(LAND)), force=True)

    def switch_mode(self, mode: str) -> Procedure:
        return self.start(Procedure(f'switch to {mode}', self._set_mode_steps(mode_number(mode))),
                          force=True)

    def on_done(self):
        """planner/state DONE while forwarding: ``on_done`` (land, disarm or none)."""
        action = self.b.config.on_done
        if action == 'land':
            self.start(Procedure('on_done land', self._set_mode_steps(LAND)), force=True)
        elif action == 'disarm':
            self.start(Procedure('on_done touchdown and disarm', self._touchdown_steps()),
                       force=True)
        else:
            self.b.event('info', 'planner DONE; on_done is none: the vehicle keeps following '
                         'the planner\'s DONE hold')

    # ------------------------------------------------------------------ steps
    def _command(self, command: int, params, what: str, supersede: bool = False):
        b = self.b
        if b.target is None:
            raise ProcedureError(f'{what}: no autopilot heard yet')
        handle = b.commands.send(command, params, b.target, b.now, supersede)
        while handle.pending:
            yield
        if not handle.ok:
            raise ProcedureError(f'{what}: {handle.message}')

    def _until(self, predicate, timeout: float, what: str, guard=None):
        deadline = self.b.now + timeout
        while not predicate():
            if guard is not None:
                guard()
            if self.b.now > deadline:
                raise ProcedureError(f'{what}: not done after {timeout:g} s')
            yield

    def _require_link(self):
        if not self.b.link.up:
            raise ProcedureError('no link to the autopilot')

    def _guided_guard(self):
        self._require_link()
        if self.b.link.custom_mode != GUIDED:
            raise ProcedureError(f'mode changed to {self.b.link.mode}')

    def _set_mode_steps(self, mode: int):
        b = self.b
        self._require_link()
        name = protocol.mode_name(mode)
        if b.link.custom_mode != mode:
            yield from self._command(mav.MAV_CMD_DO_SET_MODE,
                                     (mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, mode),
                                     f'set mode {name}', supersede=True)
            yield from self._until(lambda: b.link.custom_mode == mode,
                                   max(3.0, 2.0 / b.config.heartbeat_rate_hz),
                                   f'heartbeat to report {name}')
        return f'mode {name}'

    def _takeoff_steps(self, height: float):
        b, s = self.b, self.b.streams
        self._require_link()
        if b.link.armed and s.landed_state == mav.MAV_LANDED_STATE_IN_AIR:
            raise ProcedureError('the vehicle is already flying')
        if not s.fresh_position():
            raise ProcedureError('no fresh LOCAL_POSITION_NED: the EKF has no position')
        yield from self._set_mode_steps(GUIDED)
        if not b.link.armed:
            yield from self._command(mav.MAV_CMD_COMPONENT_ARM_DISARM, (1,), 'arm')
            yield from self._until(lambda: b.link.armed, 3.0, 'heartbeat to report armed',
                                   self._guided_guard)
        z0 = float(s.position[2])
        yield from self._command(mav.MAV_CMD_NAV_TAKEOFF, (0, 0, 0, 0, 0, 0, height),
                                 f'take-off to {height:g} m')
        margin = max(0.1, 0.05 * height)      # m: "there" when this close and settling
        yield from self._until(lambda: s.fresh_position()
                               and s.position[2] - z0 >= height - margin
                               and abs(s.velocity[2]) < 0.2,
                               b.config.takeoff_timeout, f'climb to {height:g} m',
                               self._guided_guard)
        return f'takeoff done: hovering at {s.position[2]:.2f} m'

    def _touchdown_steps(self):
        b, s = self.b, self.b.streams
        self._require_link()
        speed = b.config.touchdown_speed
        last = b.forwarder.last_setpoint
        horizontal = np.zeros(3) if last is None else np.array([*last.velocity[:2], 0.0])
        yaw = s.current_yaw()
        yaw = yaw if yaw is not None else (last.yaw if last is not None else 0.0)
        descent = Setpoint(np.zeros(3), horizontal + np.array([0.0, 0.0, -speed]),
                           np.zeros(3), yaw)
        descent, _ = apply_limits(descent, dataclasses.replace(
            b.limits, max_distance=0.0, fence_min=(-1e9,) * 3, fence_max=(1e9,) * 3,
            action='clamp'))
        deadline = b.now + b.config.touchdown_timeout
        last_sent = -math.inf
        while s.landed_state != mav.MAV_LANDED_STATE_ON_GROUND:
            self._guided_guard()
            if b.now > deadline:
                b.event('error', 'touchdown not detected after '
                        f'{b.config.touchdown_timeout:g} s: switching to LAND')
                yield from self._set_mode_steps(LAND)
                raise ProcedureError('touchdown not detected; LAND mode instead')
            if b.now - last_sent >= TOUCHDOWN_SEND_PERIOD:
                last_sent = b.now
                b.send(position_target(descent, b.time_boot_ms(), *b.target, MASK_VEL_YAW))
            yield
        yield from self._command(mav.MAV_CMD_COMPONENT_ARM_DISARM, (0,), 'disarm')
        yield from self._until(lambda: not b.link.armed, 3.0, 'heartbeat to report disarmed')
        return 'touchdown: on the ground and disarmed'
