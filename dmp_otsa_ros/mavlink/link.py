"""
The link state machine (heartbeats in) and COMMAND_LONG / COMMAND_ACK handling.

No I/O here: both classes are fed messages and the time (``now``, seconds of a
monotonic clock) and say what to send through a callback, so they are tested
without sockets and driven by :class:`dmp_otsa_ros.mavlink.bridge.Bridge`.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass, field
from typing import Callable, Sequence

from dmp_otsa_ros.mavlink.protocol import NON_VEHICLE_TYPES, mav, mode_name, result_name

__all__ = ['LinkMonitor', 'CommandHandle', 'CommandManager']


class LinkMonitor:
    """
    Track the autopilot's heartbeats: who it is, whether it is heard, its mode and arming.

    The target is the source ``(system, component)`` of the first autopilot
    heartbeat (a heartbeat whose type is a vehicle and whose autopilot is not
    MAV_AUTOPILOT_INVALID), restricted to ``target_system`` when that is not 0.
    Both ids come from the message header, not from pymavlink's
    ``target_component``, which can stay 0 after ``wait_heartbeat``.

    The link is *up* from a target heartbeat until ``timeout`` seconds pass
    without one (*lost*); the next one *recovers* it.
    """

    def __init__(self, timeout: float = 3.0, target_system: int = 0):
        self.timeout = float(timeout)
        self.wanted_system = int(target_system)
        self.target_system: int | None = None
        self.target_component: int | None = None
        self.up = False
        self.ever_up = False
        self.last_heartbeat: float | None = None
        self.custom_mode: int | None = None
        self.armed = False
        self.system_status: int | None = None
        self.losses = 0

    @property
    def mode(self) -> str:
        """Copter mode name, ``'UNKNOWN'`` before the first heartbeat."""
        return 'UNKNOWN' if self.custom_mode is None else mode_name(self.custom_mode)

    def is_target(self, msg) -> bool:
        """Tell whether ``msg`` comes from the autopilot we fly."""
        return (self.target_system is not None and msg.get_srcSystem() == self.target_system
                and msg.get_srcComponent() == self.target_component)

    def on_heartbeat(self, msg, now: float) -> list[str]:
        """Feed a HEARTBEAT; return what changed, as sentences for the log."""
        if msg.type in NON_VEHICLE_TYPES or msg.autopilot == mav.MAV_AUTOPILOT_INVALID:
            return []
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        if self.target_system is None:
            if self.wanted_system and src[0] != self.wanted_system:
                return []
            self.target_system, self.target_component = src
        elif src != (self.target_system, self.target_component):
            return []
        events = []
        if not self.up:
            events.append(f'link recovered: autopilot {src[0]}/{src[1]} heard again'
                          if self.ever_up else
                          f'link up: autopilot system {src[0]} component {src[1]}')
        self.up = self.ever_up = True
        self.last_heartbeat = now
        armed = bool(msg.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED)
        if self.custom_mode is not None and msg.custom_mode != self.custom_mode:
            events.append(f'mode {mode_name(self.custom_mode)} -> {mode_name(msg.custom_mode)}')
        if armed != self.armed:
            events.append('armed' if armed else 'disarmed')
        self.custom_mode = int(msg.custom_mode)
        self.armed = armed
        self.system_status = int(msg.system_status)
        return events

    def update(self, now: float) -> list[str]:
        """Declare the link lost after ``timeout`` s of silence."""
        if self.up and now - self.last_heartbeat > self.timeout:
            self.up = False
            self.losses += 1
            silence = now - self.last_heartbeat
            return [f'link lost: no heartbeat from the autopilot for {silence:.1f} s '
                    f'(link_timeout {self.timeout:g} s)']
        return []


@dataclass
class CommandHandle:
    """
    One COMMAND_LONG and its outcome.

    ``state`` is ``'pending'``, ``'accepted'`` or ``'failed'``; ``message`` says
    why (the MAV_RESULT name, or that no COMMAND_ACK came).
    """

    command: int
    name: str
    params: tuple
    target: tuple
    deadline: float
    tries: int = 1
    state: str = 'pending'
    result: int | None = None
    message: str = ''
    done: threading.Event = field(default_factory=threading.Event, repr=False)

    @property
    def pending(self) -> bool:
        return self.state == 'pending'

    @property
    def ok(self) -> bool:
        return self.state == 'accepted'

    def finish(self, ok: bool, message: str, result: int | None = None):
        self.state = 'accepted' if ok else 'failed'
        self.result = result
        self.message = message
        self.done.set()

    def wait(self, timeout: float | None = None) -> bool:
        """Block until the command finished (True) or ``timeout`` s passed (False)."""
        return self.done.wait(timeout)


def command_name(command: int) -> str:
    """Name of a MAV_CMD value, e.g. ``400 -> 'MAV_CMD_COMPONENT_ARM_DISARM'``."""
    entry = mav.enums['MAV_CMD'].get(int(command))
    return entry.name if entry is not None else f'MAV_CMD({int(command)})'


class CommandManager:
    """
    Send COMMAND_LONG, await its COMMAND_ACK, retry on silence, report by name.

    A command is resent (``confirmation`` counting the retries) when no ACK came
    within ``timeout`` s, up to ``retries`` times; MAV_RESULT_IN_PROGRESS extends
    the wait; any other result ends it. An ACK names only the command id, so one
    command of each id is in flight at a time: a second one waits in a queue
    behind it, or with ``supersede=True`` replaces it (and everything queued).
    """

    def __init__(self, send: Callable[[object], None], timeout: float = 1.0,
                 retries: int = 3, own_ids: tuple[int, int] = (0, 0)):
        self._send = send
        self.timeout = float(timeout)
        self.retries = int(retries)
        self.own_ids = own_ids
        self.pending: dict[int, CommandHandle] = {}      # in flight, by command id
        self.queued: dict[int, list[CommandHandle]] = {}
        self.last_refused: CommandHandle | None = None   # refused or unanswered, latest

    def _transmit(self, handle: CommandHandle, now: float):
        handle.deadline = now + self.timeout
        p = list(handle.params) + [0.0] * (7 - len(handle.params))
        self._send(mav.MAVLink_command_long_message(
            handle.target[0], handle.target[1], handle.command, handle.tries - 1, *p[:7]))

    def send(self, command: int, params: Sequence[float], target: tuple[int, int],
             now: float, supersede: bool = False) -> CommandHandle:
        """Send ``command`` with up to 7 ``params`` to ``target`` (system, component)."""
        if len(params) > 7 or not all(isinstance(v, (int, float)) for v in params):
            raise ValueError(f'{command_name(command)}: expected up to 7 numbers, got {params!r}')
        handle = CommandHandle(int(command), command_name(command),
                               tuple(float(v) for v in params),
                               (int(target[0]), int(target[1])), now + self.timeout)
        if supersede:
            for old in [self.pending.pop(handle.command, None)] + \
                    self.queued.pop(handle.command, []):
                if old is not None:
                    old.finish(False, f'{old.name}: superseded by a newer {old.name}')
        if handle.command in self.pending:
            self.queued.setdefault(handle.command, []).append(handle)
        else:
            self.pending[handle.command] = handle
            self._transmit(handle, now)
        return handle

    def _next(self, command: int, now: float):
        queue = self.queued.get(command)
        if queue:
            handle = queue.pop(0)
            self.pending[command] = handle
            self._transmit(handle, now)

    def on_ack(self, msg, now: float) -> CommandHandle | None:
        """Feed a COMMAND_ACK from the autopilot; return the handle it finished, if any."""
        handle = self.pending.get(int(msg.command))
        if handle is None:
            return None
        ack_target = (getattr(msg, 'target_system', 0), getattr(msg, 'target_component', 0))
        if ack_target != (0, 0) and ack_target != self.own_ids:
            return None    # the answer to somebody else's command
        if msg.result == mav.MAV_RESULT_IN_PROGRESS:
            handle.deadline = now + self.timeout
            return None
        del self.pending[handle.command]
        if msg.result == mav.MAV_RESULT_ACCEPTED:
            handle.finish(True, f'{handle.name}: MAV_RESULT_ACCEPTED', msg.result)
        else:
            handle.finish(False, f'{handle.name} refused: {result_name(msg.result)}', msg.result)
            self.last_refused = handle
        self._next(handle.command, now)
        return handle

    def update(self, now: float) -> list[CommandHandle]:
        """Retry or fail commands whose ACK is overdue; return the ones that failed now."""
        failed = []
        for command, handle in list(self.pending.items()):
            if now <= handle.deadline:
                continue
            if handle.tries <= self.retries:
                handle.tries += 1
                self._transmit(handle, now)
            else:
                del self.pending[command]
                handle.finish(False, f'{handle.name}: no COMMAND_ACK after {handle.tries} '
                                     f'tries of {self.timeout:g} s (timeout)')
                self.last_refused = handle
                failed.append(handle)
                self._next(command, now)
        return failed

    def cancel_all(self, reason: str):
        """Fail every pending and queued command with ``reason`` (the link closed)."""
        for handle in list(self.pending.values()) + \
                [h for queue in self.queued.values() for h in queue]:
            handle.finish(False, f'{handle.name}: {reason}')
        self.pending.clear()
        self.queued.clear()
