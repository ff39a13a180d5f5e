"""
The setpoint gate and limits: whether and how ``planner/setpoint`` goes to the autopilot.

No I/O and no clock in :class:`SetpointGate`: the bridge feeds it events and
it answers with its state; every transition is reported through ``on_transition``
(the bridge logs it on ``vehicle/event``). docs/setpoint_gate.md is the user's
description; :data:`TRANSITIONS` is the table it shows.

States (:class:`GateState`)
---------------------------
``BLOCKED``      no maneuver of ours is interrupted, but the vehicle cannot take setpoints
                 (no link, not GUIDED or not armed).
``READY``        the vehicle takes setpoints and nothing is interrupted: the next maneuver
                 (``planner/state`` entering LANDING) will be forwarded.
``FORWARDING``   a maneuver that began while READY is being forwarded (also its DONE hold
                 and its own ABORTED hold, as long as nothing interrupted it).
``HOLDING``      the setpoint watchdog stopped the stream; the bridge sends its own hold.
``PROCEDURE``    take-off, land, ``on_done`` or a watchdog mode switch commands the vehicle.
``INTERRUPTED``  a maneuver was interrupted (pilot mode change, disarm, link loss, a
                 procedure, the watchdog), or the bridge has just started and does not
                 know the running maneuver. Its stream -- LANDING, DONE or ABORTED --
                 is never forwarded again.

The rule: after an interruption setpoints are forwarded again only for a *new*
maneuver (``planner/state`` entering LANDING from another known state: every
planner start plans from where the vehicle is) or after a successful take-off;
``planner/state`` entering IDLE or WAITING (no maneuver running) makes the
gate READY for the next one, and so does the interrupted maneuver's end (DONE or
ABORTED heard while INTERRUPTED): its stream stays refused (READY forwards nothing
until a new LANDING), but the planner may start a new one without a new take-off.
``vehicle/guided`` is true in READY and
FORWARDING only. :class:`SetpointForwarder` applies the gate, the stamp checks
and the limits to each setpoint.
"""

from __future__ import annotations

import math
from enum import Enum
from typing import Callable

from dmp_otsa_ros.mavlink.setpoint import (MASK_POS_VEL_ACC_YAW, MASK_POS_VEL_YAW, Setpoint,
                                           apply_limits, position_target)

__all__ = ['GateState', 'GateEvent', 'TRANSITIONS', 'SetpointGate', 'GUIDED_STATES',
           'SetpointForwarder']


class GateState(str, Enum):
    """The states of the setpoint gate (module docstring)."""

    BLOCKED = 'BLOCKED'
    READY = 'READY'
    FORWARDING = 'FORWARDING'
    HOLDING = 'HOLDING'
    PROCEDURE = 'PROCEDURE'
    INTERRUPTED = 'INTERRUPTED'


class GateEvent(str, Enum):
    """What the bridge tells the gate."""

    VEHICLE_OK = 'vehicle ok'                  # link up, GUIDED and armed (again)
    VEHICLE_LOST = 'vehicle lost'              # link lost, mode change or disarm
    NEW_MANEUVER = 'new maneuver'              # planner/state entered LANDING from a known state
    NO_MANEUVER = 'no maneuver'                # planner/state entered IDLE or WAITING
    MANEUVER_ENDED = 'maneuver ended'          # planner/state entered DONE or ABORTED
    WATCHDOG_HOLD = 'watchdog hold'            # setpoints stopped; the bridge holds
    PROCEDURE_START = 'procedure start'        # take-off, land, on_done, watchdog mode switch
    TAKEOFF_DONE = 'takeoff done'              # a take-off procedure succeeded
    PROCEDURE_END = 'procedure end'            # any other procedure ended (or take-off failed)


S, E = GateState, GateEvent
#: Pseudo-targets resolved by the vehicle's condition: READY if it takes setpoints, else ...
CLEAR = 'CLEAR'          # ... BLOCKED
MANEUVER = 'MANEUVER'    # ... INTERRUPTED (a maneuver begun while the vehicle is not ready)

#: (state, event) -> next state (a GateState or CLEAR / MANEUVER). Missing pairs: no change.
TRANSITIONS: dict = {
    (S.BLOCKED, E.VEHICLE_OK): S.READY,
    (S.BLOCKED, E.NEW_MANEUVER): S.INTERRUPTED,
    (S.BLOCKED, E.PROCEDURE_START): S.PROCEDURE,
    (S.BLOCKED, E.WATCHDOG_HOLD): S.HOLDING,
    (S.READY, E.VEHICLE_LOST): S.BLOCKED,
    (S.READY, E.NEW_MANEUVER): S.FORWARDING,
    (S.READY, E.PROCEDURE_START): S.PROCEDURE,
    (S.READY, E.WATCHDOG_HOLD): S.HOLDING,
    (S.FORWARDING, E.VEHICLE_LOST): S.INTERRUPTED,
    (S.FORWARDING, E.NO_MANEUVER): S.READY,
    (S.FORWARDING, E.WATCHDOG_HOLD): S.HOLDING,
    (S.FORWARDING, E.PROCEDURE_START): S.PROCEDURE,
    (S.HOLDING, E.VEHICLE_LOST): S.INTERRUPTED,
    (S.HOLDING, E.NEW_MANEUVER): MANEUVER,
    (S.HOLDING, E.NO_MANEUVER): CLEAR,
    (S.HOLDING, E.PROCEDURE_START): S.PROCEDURE,
    (S.PROCEDURE, E.TAKEOFF_DONE): CLEAR,
    (S.PROCEDURE, E.PROCEDURE_END): S.INTERRUPTED,
    (S.INTERRUPTED, E.NEW_MANEUVER): MANEUVER,
    (S.INTERRUPTED, E.NO_MANEUVER): CLEAR,
    (S.INTERRUPTED, E.MANEUVER_ENDED): CLEAR,
    (S.INTERRUPTED, E.WATCHDOG_HOLD): S.HOLDING,
    (S.INTERRUPTED, E.PROCEDURE_START): S.PROCEDURE,
}

#: The states in which ``vehicle/guided`` is true.
GUIDED_STATES = frozenset({S.READY, S.FORWARDING})


class SetpointGate:
    """
    The gate's state and its transitions (module docstring).

    Parameters
    ----------
    on_transition : callable(old, new, event, reason), optional
        Called on every change of state.
    vehicle_ok : callable() -> bool
        Whether the vehicle takes setpoints now (link up, GUIDED, armed); resolves
        the table's CLEAR and MANEUVER targets.

    """

    def __init__(self, vehicle_ok: Callable[[], bool],
                 on_transition: Callable | None = None):
        self._vehicle_ok = vehicle_ok
        self._on_transition = on_transition or (lambda old, new, event, reason: None)
        self.state = GateState.INTERRUPTED
        self.reason = 'bridge started: waiting for a new maneuver (planner/state entering ' \
            'LANDING) or a take-off'

    @property
    def forwarding(self) -> bool:
        """Setpoints are forwarded now."""
        return self.state is GateState.FORWARDING

    @property
    def guided(self) -> bool:
        """What ``vehicle/guided`` says: READY or FORWARDING."""
        return self.state in GUIDED_STATES

    @property
    def interrupted(self) -> str:
        """Why setpoints are refused until a new maneuver ('' when not interrupted)."""
        return self.reason if self.state in (GateState.INTERRUPTED, GateState.HOLDING) else ''

    def next_state(self, event: GateEvent) -> GateState | None:
        """Return the state ``event`` leads to now (None: no transition)."""
        target = TRANSITIONS.get((self.state, event))
        if target == CLEAR:
            return GateState.READY if self._vehicle_ok() else GateState.BLOCKED
        if target == MANEUVER:
            return GateState.FORWARDING if self._vehicle_ok() else GateState.INTERRUPTED
        return target

    def feed(self, event: GateEvent, reason: str) -> bool:
        """Apply ``event`` (``reason`` says why, for the log); return whether the state changed."""
        new = self.next_state(event)
        if new is None or new is self.state:
            return False
        old, self.state, self.reason = self.state, new, reason
        self._on_transition(old, new, event, reason)
        return True


class SetpointForwarder:
    """
    ``planner/setpoint`` -> SET_POSITION_TARGET_LOCAL_NED, through the gate and the limits.

    A setpoint is forwarded only while the vehicle takes setpoints and the gate
    is FORWARDING; when the node gives its stamp, only if it is newer than the
    last one and not older (or newer) than ``setpoint_timeout`` against the
    receiver's clock; never non-finite; clamped or refused by the limits
    (:func:`dmp_otsa_ros.mavlink.setpoint.apply_limits`), and refused without a
    fresh vehicle position to check ``max_setpoint_distance`` against.
    ``bridge`` is the shared context.
    """

    def __init__(self, bridge):
        self.b = bridge
        self.last_setpoint = None                 # the last forwarded (limited) Setpoint
        self.last_forward_time = -math.inf        # bridge clock, s
        self._last_stamp = -math.inf              # receiver clock, s

    def _refuse(self, key: str, text: str) -> tuple[bool, str]:
        self.b.counters.add('refused_' + key)
        return self.b.refuse(key, text)

    def _stamp_refusal(self, stamp: float, ros_now: float | None) -> tuple[str, str] | None:
        timeout = self.b.config.setpoint_timeout
        if not math.isfinite(stamp):
            return 'stale', f'setpoint refused: stamp {stamp!r} is not finite'
        if stamp <= self._last_stamp:
            return 'order', (f'setpoint refused: stamp {stamp:.3f} s is not newer than the '
                             f'last one ({self._last_stamp:.3f} s): out of order')
        if ros_now is not None:
            age = float(ros_now) - stamp
            if age > timeout:
                return 'stale', (f'setpoint refused: stale, stamped {age:.2f} s ago '
                                 f'(setpoint_timeout {timeout:g} s)')
            if -age > timeout:
                return 'stale', f'setpoint refused: stamped {-age:.2f} s in the future'
        return None

    def on_setpoint(self, sp: Setpoint, stamp: float | None = None,
                    ros_now: float | None = None) -> tuple[bool, str]:
        """Forward ``sp`` if every rule allows it; return (sent, why not)."""
        b = self.b
        if not b.gating_ok:
            return self._refuse('gating', f'setpoint not forwarded: {b.gating_text()}')
        state = b.gate.state
        if state is GateState.PROCEDURE:
            name = b.procedures.current.name if b.procedures.current else 'a procedure'
            return self._refuse('procedure', f'setpoint refused: {name} is commanding the '
                                'vehicle')
        if state is GateState.READY:
            return self._refuse('no_maneuver', 'setpoint refused: no maneuver running; '
                                'forwarded once planner/state enters LANDING')
        if state is not GateState.FORWARDING:
            return self._refuse('interrupted', f'setpoint refused: interrupted '
                                f'({b.gate.reason}); only a new maneuver (planner/state '
                                'entering LANDING) or a take-off is forwarded again')
        if stamp is not None:
            why = self._stamp_refusal(float(stamp), ros_now)
            if why is not None:
                return self._refuse(*why)
        fresh = b.streams.fresh_position()
        if not fresh and b.limits.max_distance > 0.0:
            return self._refuse('no_position', 'setpoint refused: no fresh vehicle position '
                                'to check max_setpoint_distance against')
        limited, violations = apply_limits(sp, b.limits, b.streams.position if fresh else None)
        if limited is None:
            return self._refuse('limits', 'setpoint refused: ' + '; '.join(violations))
        if violations:
            b.counters.add('clamped')
            b.warn('clamp', 'setpoint clamped: ' + '; '.join(violations))
        mask = MASK_POS_VEL_ACC_YAW if b.config.send_acceleration else MASK_POS_VEL_YAW
        b.send(position_target(limited, b.time_boot_ms(), *b.target, mask))
        b.counters.add('forwarded')
        self.last_setpoint = limited
        self.last_forward_time = b.now
        if stamp is not None:
            self._last_stamp = float(stamp)
        return True, ''
