"""
The setpoint watchdog and the hold: stop the vehicle when a forwarded stream stops.

While the gate is FORWARDING, a gap of more than ``setpoint_timeout`` s since
the last forwarded setpoint (the planner died, hung or lost its data) stops the
vehicle by ``watchdog_action``:

``'hold'``
    a GUIDED position target at the stopping point ``p + v |v| / (2 a)``
    (``a`` = ``max_accel``; ArduPilot's own brake target has this form), clipped
    into the fence box, with zero velocity, repeated every :data:`HOLD_RESEND_PERIOD`
    s (gate HOLDING). Without a fresh vehicle position: LAND mode instead.
``'brake'``, ``'loiter'``, ``'land'``
    a switch to that mode (gate PROCEDURE).

Either way the stream counts as interrupted: its later setpoints are refused.

The gap is counted in the bridge's *running time*: each gap between two of its own
ticks counts at most :func:`counted_gap` (5 tick periods, at least 50 ms). A
planner that stops while the bridge ticks on trips the watchdog after
``setpoint_timeout`` as before; a stall of the whole process (which stalls the
planner's setpoints in the same executor, or on a machine busy for a moment) is
not taken for a dead planner.
"""

from __future__ import annotations

import math

import numpy as np

from dmp_otsa_ros.mavlink.gate import GateEvent, GateState
from dmp_otsa_ros.mavlink.setpoint import MASK_POS_VEL_YAW, Setpoint, position_target

__all__ = ['Watchdog', 'HOLD_RESEND_PERIOD']

HOLD_RESEND_PERIOD = 0.5        # s: the hold target is repeated while holding


def counted_gap(tick_rate_hz: float) -> float:
    """Return the most one gap between bridge ticks counts towards the watchdog (s)."""
    return max(0.05, 5.0 / tick_rate_hz)


class Watchdog:
    """Setpoint timeout and hold (module docstring); ``bridge`` is the shared context."""

    def __init__(self, bridge):
        self.b = bridge
        self.target: Setpoint | None = None        # the hold target, ENU
        self._last_sent = -math.inf
        self._last_update: float | None = None     # bridge clock of the last update, s
        self._seen_forward = -math.inf             # the last forward time seen
        self.silent = 0.0                          # running time since it, s

    @property
    def holding(self) -> bool:
        """The bridge's own hold is being sent."""
        return self.b.gate.state is GateState.HOLDING

    def update(self):
        """Resend the hold; stop a stream whose setpoints stopped."""
        b = self.b
        if self.holding and b.gating_ok and self.target is not None \
                and b.now - self._last_sent >= HOLD_RESEND_PERIOD:
            self._send()
        dt = 0.0 if self._last_update is None else max(0.0, b.now - self._last_update)
        self._last_update = b.now
        if not b.gate.forwarding:
            return
        forwarded = b.forwarder.last_forward_time
        if forwarded != self._seen_forward:
            self._seen_forward = forwarded
            self.silent = max(0.0, b.now - forwarded)
        else:
            self.silent += min(dt, counted_gap(b.config.tick_rate_hz))
        if self.silent <= b.config.setpoint_timeout:
            return
        gap = self.silent
        self.hold(f'setpoint watchdog: no setpoint for {gap:.2f} s (setpoint_timeout '
                  f'{b.config.setpoint_timeout:g} s, {b.config.watchdog_action})')

    def hold(self, reason: str):
        """Stop the vehicle where it is, by ``watchdog_action`` (module docstring)."""
        b = self.b
        action = b.config.watchdog_action
        if action == 'hold' and b.streams.fresh_position():
            yaw = b.streams.current_yaw()
            if yaw is None:
                last = b.forwarder.last_setpoint
                yaw = last.yaw if last is not None else 0.0
            p, v = b.streams.position, b.streams.velocity
            stop = p + v * float(np.linalg.norm(v)) / (2.0 * b.limits.max_accel)
            stop = np.clip(stop, b.limits.fence_min, b.limits.fence_max)
            self.target = Setpoint(stop, np.zeros(3), np.zeros(3), yaw)
            pos = ', '.join(f'{c:.2f}' for c in stop)
            b.gate.feed(GateEvent.WATCHDOG_HOLD, f'{reason}: holding at [{pos}] m ENU')
            self._send()
            b.event('warn', f'{reason}: holding at [{pos}] m ENU')
            return
        mode = 'LAND' if action == 'hold' else action.upper()
        if action == 'hold':
            b.event('error', f'{reason}: no fresh vehicle position to hold at; switching to '
                    'LAND')
        else:
            b.event('warn', f'{reason}: switching to {mode}')
        b.procedures.switch_mode(mode)

    def _send(self):
        b = self.b
        self._last_sent = b.now
        if b.target is not None:
            b.send(position_target(self.target, b.time_boot_ms(), *b.target, MASK_POS_VEL_YAW))
