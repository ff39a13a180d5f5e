"""
The planner node's state machine, without ROS: when to land, when to stop, what to hold.

:class:`Supervisor` owns a :class:`~dmp_otsa_ros.core.planner.LandingPlanner` and
the latest vehicle and pad data; the node feeds it messages and calls
:meth:`Supervisor.tick` at ``rate_hz`` with its clock's time. All times are
float seconds on the node's clock; data are *fresh* while the time since their
last arrival is within ``vehicle_timeout`` / ``goal_timeout``.

States
------
``IDLE``
    Not ready: vehicle odometry or the goal estimate has never arrived or is
    not fresh. No setpoints are published.
``WAITING``
    Ready: both are fresh. No setpoints yet. The maneuver starts on
    :meth:`Supervisor.start` (``planner/start``) or, with ``trigger == 'radius'``,
    by itself when the pad's horizontal distance to the vehicle is within
    ``trigger_radius`` (the paper's moving-goal runs, Section IV-C).
``LANDING``
    The DMP runs from the vehicle position at the start; every tick steps it by
    the real elapsed time and publishes its setpoint (eq. 17-23).
``DONE``
    The phase reached ``s_end``. The final hold follows the pad: position =
    the pad's (extrapolated to now), velocity = the pad's, acceleration 0, yaw
    held. If the pad estimate (or the vehicle odometry) is lost, or the pad
    estimate jumps by more than ``max_goal_jump``, the hold freezes at the last
    setpoint with zero velocity (and stays frozen until the next maneuver).
``ABORTED``
    Stopped by :meth:`Supervisor.abort` (``planner/abort``), stale or lost
    vehicle or goal data, a pad estimate that jumps by more than
    ``max_goal_jump``, the planner's CEILING outcome, a non-finite input, a
    refused planner step, or the pilot taking over (the vehicle mode leaving
    ``guided_mode``, or the MAVLink bridge reporting that it no longer forwards
    the setpoints: ``vehicle/guided`` false). When a setpoint was being
    published, it becomes a hold:
    ``hold == 'position'``: the vehicle's position at the abort, velocity 0;
    ``hold == 'above_pad'``: ``hold_height`` above the pad's last position,
    reached from the vehicle's position on a minimum-jerk path (eq. 27) whose
    peak speed is ``hold_speed`` -- never a jump. An abort while IDLE or WAITING
    only disarms the trigger (nothing was commanded, nothing is published). After
    a take-over (mode, ``vehicle/guided``) the hold is released: nothing is
    published (see the setpoint gate below).

Data count as lost when :meth:`tick` finds them older than the timeout on two
consecutive ticks. Their age is measured in *running time*: the time between
ticks, each gap counted at most ``max(max_step, 1 / rate_hz)``. A stalled machine
or a forward jump of the clock therefore never makes data look lost by itself
(the executor runs the overdue timer before the messages waiting in its queue,
perhaps on several ticks when the clock advances by one tick per message); a
source that really stopped is lost after ``timeout`` of running ticks without it.

Pad jumps (a new pad estimate further than ``max_goal_jump`` from the
extrapolation of the previous one), state by state: IDLE, WAITING -- nothing is
commanded, the new estimate is taken (a maneuver starts from the vehicle, so no
setpoint steps); LANDING -- abort; DONE while following the pad -- freeze the hold
at the last setpoint (state stays DONE); DONE frozen, ABORTED -- the hold does not
depend on the pad (the ``above_pad`` target is fixed at the abort): nothing
changes. :attr:`Supervisor.goal_jumps` counts them all.

Setpoint gate: no setpoint is published while ``vehicle/guided`` is false (the
MAVLink bridge does not forward them). A graph without a ``vehicle/guided``
publisher (the simulated one) is never gated: until the first message the
value is unknown and counts as guided. With ``abort_on_mode_change`` (default),
``vehicle/guided`` false or ``vehicle/mode`` leaving ``guided_mode`` also aborts a
LANDING and *releases* the hold of a DONE or ABORTED maneuver: its setpoints stop
for good and come back only with a new :meth:`Supervisor.start`, so a pilot
take-over is never undone by the old maneuver's hold. With it false, a LANDING
goes on (unpublished while not guided) and resumes publishing when guided again.

Time. One rule for stalls: a gap between ticks counts at most
``max(max_step, 1 / rate_hz)`` s, both for the data ages above and for the
maneuver: one tick integrates at most that much of the DMP, so after a stall the
maneuver pauses instead of jumping (the ``above_pad`` hold path obeys the same
bound). So a stall never aborts by itself, whatever its length and the
timeouts; data that stop are lost after their timeout of running time. The
clock going back aborts a LANDING (and counts as no running time). Out of
order: a message stamped before the last accepted one of its topic is dropped
(:attr:`Supervisor.dropped`), unless the last one is already stale (a restarted
source) or the clock went back since (the stamps start again). Implausible
values (a position beyond :data:`MAX_ABS_POSITION` from the map origin, a speed
above :data:`MAX_SPEED`) are bad input like non-finite ones.

DONE and ABORTED stay until :meth:`Supervisor.start` begins a new maneuver
(from fresh data). The radius trigger fires only from WAITING; after DONE or
ABORTED, :meth:`configure` with ``'trigger'`` among the changed names re-arms
it (the state returns to IDLE).

Parameter changes (:meth:`configure`) while LANDING are deferred to the next
maneuver and applied as soon as it ends; otherwise they apply at once.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum
from typing import Iterable, Mapping, Optional, Tuple

import numpy as np

from .params import ParamSpec, PlannerParams
from .planner import LandingPlanner, Outcome
from .trajectory import min_jerk

__all__ = ['State', 'SUPERVISOR_PARAM_SPECS', 'SupervisorParams', 'Command', 'Tick',
           'Supervisor', 'MAX_ABS_POSITION', 'MAX_SPEED']

#: A vehicle or pad position further than this from the map origin (m, any axis) is
#: not a measurement of a landing: refused as bad input.
MAX_ABS_POSITION = 1.0e4
#: A vehicle or pad speed above this (m/s) is refused as bad input.
MAX_SPEED = 100.0


class State(str, Enum):
    """The planner states of docs/interface.md (``planner/state``)."""

    IDLE = 'IDLE'
    WAITING = 'WAITING'
    LANDING = 'LANDING'
    DONE = 'DONE'
    ABORTED = 'ABORTED'


_SPECS = (
    ParamSpec('trigger', 'service', 'choice',
              "'service': start on planner/start only; 'radius': also start by itself when "
              'the pad comes within trigger_radius (horizontally)', choices=('service', 'radius')),
    ParamSpec('trigger_radius', 1.0, 'float',
              "horizontal vehicle-pad distance that starts the maneuver when trigger = 'radius'",
              0.01, 1000.0, unit='m'),
    ParamSpec('vehicle_timeout', 0.3, 'float',
              'vehicle/odometry older than this is stale (abort while landing)', 0.01, 60.0,
              unit='s'),
    ParamSpec('goal_timeout', 0.3, 'float',
              'goal/odometry older than this is stale (abort while landing)', 0.01, 60.0,
              unit='s'),
    ParamSpec('max_goal_jump', 0.5, 'float',
              'a pad estimate further than this from the extrapolation of the last one aborts '
              'a landing and freezes the hold after DONE', 0.01, 1000.0, unit='m'),
    ParamSpec('hold', 'position', 'choice',
              "setpoint after an abort: 'position' = where the vehicle is; 'above_pad' = "
              'hold_height above the pad', choices=('position', 'above_pad')),
    ParamSpec('hold_height', 1.0, 'float', "height above the pad of the 'above_pad' hold",
              0.0, 100.0, unit='m'),
    ParamSpec('hold_speed', 0.5, 'float', "peak speed of the path to the 'above_pad' hold",
              0.01, 10.0, unit='m/s'),
    ParamSpec('abort_on_mode_change', True, 'bool',
              'abort when vehicle/mode leaves guided_mode or vehicle/guided turns false while '
              'landing (pilot take-over, link loss), release the hold then, and refuse to '
              'start; false: neither (setpoints are still not sent while vehicle/guided is '
              'false)'),
    ParamSpec('guided_mode', 'GUIDED', 'string',
              'the flight mode in which the planner may command the vehicle'),
)

#: name -> ParamSpec of the supervisor's own parameters (planner_node declares them).
SUPERVISOR_PARAM_SPECS: Mapping[str, ParamSpec] = {spec.name: spec for spec in _SPECS}


@dataclass(frozen=True)
class SupervisorParams:
    """Validated supervisor parameters (see :data:`SUPERVISOR_PARAM_SPECS`)."""

    trigger: str = 'service'
    trigger_radius: float = 1.0
    vehicle_timeout: float = 0.3
    goal_timeout: float = 0.3
    max_goal_jump: float = 0.5
    hold: str = 'position'
    hold_height: float = 1.0
    hold_speed: float = 0.5
    abort_on_mode_change: bool = True
    guided_mode: str = 'GUIDED'

    def __post_init__(self):
        for spec in _SPECS:
            value = spec.validate(getattr(self, spec.name))
            if spec.kind == 'string':          # flight mode names: compared upper-case
                value = value.strip().upper()
            object.__setattr__(self, spec.name, value)

    @classmethod
    def from_mapping(cls, values: Mapping) -> 'SupervisorParams':
        """Build from ``{name: value}``, ignoring names that are not the supervisor's."""
        return cls(**{k: v for k, v in values.items() if k in SUPERVISOR_PARAM_SPECS})


@dataclass(frozen=True)
class Command:
    """A setpoint to publish (ENU, SI): position m, velocity m/s, acceleration m/s^2, yaw rad."""

    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    yaw: float


@dataclass(frozen=True)
class Tick:
    """What one :meth:`Supervisor.tick` decided."""

    state: State
    command: Optional[Command]   # None: publish no setpoint
    s: Optional[float]           # phase, while LANDING
    tau: Optional[float]         # tau (s), while LANDING
    events: Tuple[str, ...]      # transitions and notes, for the log


_ZERO = np.zeros(3)


class _Hold:
    """
    A static hold, or a minimum-jerk path from ``start`` to ``target`` then a hold.

    The path runs on its own clock: each call advances it by the elapsed time,
    at most ``max_step`` and never backwards, so a clock jump pauses it.
    """

    def __init__(self, t0: float, start, target, yaw: float, speed: float,
                 max_step: float = 0.1):
        self.yaw, self.max_step = yaw, max_step
        self._now, self._elapsed = t0, 0.0
        self.start = np.array(start, dtype=float)
        self.delta = np.array(target, dtype=float) - self.start
        distance = float(np.linalg.norm(self.delta))
        self.duration = 1.875 * distance / speed if distance > 1e-6 else 0.0  # max q' = 1.875

    def at(self, now: float) -> Command:
        self._elapsed += min(max(now - self._now, 0.0), self.max_step)
        self._now = now
        if self.duration <= 0.0:
            return Command(self.start + self.delta, _ZERO.copy(), _ZERO.copy(), self.yaw)
        q, dq, ddq = min_jerk(self._elapsed / self.duration)
        t = self.duration
        return Command(self.start + self.delta * float(q), self.delta * float(dq) / t,
                       self.delta * float(ddq) / t ** 2, self.yaw)


class Supervisor:
    """IDLE -> WAITING -> LANDING -> DONE | ABORTED around a LandingPlanner (module doc)."""

    def __init__(self, planner_params: Optional[PlannerParams] = None,
                 params: Optional[SupervisorParams] = None):
        self.planner_params = planner_params if planner_params is not None else PlannerParams()
        self.params = params if params is not None else SupervisorParams()
        self.planner = LandingPlanner(self.planner_params)
        self.state = State.IDLE
        self.reason = 'no vehicle odometry or goal estimate yet'
        self._refusal = ''                    # last refused automatic start, logged once
        self._strikes = 0                     # consecutive ticks that found the data stale
        self.aborted_at: Optional[float] = None   # time (s) of the last abort
        self._pending: Optional[Tuple[PlannerParams, SupervisorParams, frozenset]] = None
        self._vehicle = self._goal = None     # (rx time, position, velocity, yaw)
        self._run = 0.0                       # running time (s) at the last tick (module doc)
        self._tick_now: Optional[float] = None  # clock time of the last tick
        self._rx_run = {}                     # topic -> running time of the last arrival
        self.mode: Optional[str] = None       # vehicle/mode, None until heard
        self.guided: Optional[bool] = None    # vehicle/guided, None until heard
        self._last_step = 0.0
        self._last = None                     # last Command published
        self._hold: Optional[_Hold] = None
        self._follow_pad = False
        self._events: list = []
        self._stamps = {}                     # topic -> header stamp (s) of the last accepted
        self._dropping = set()                # topics whose last message was dropped
        #: topic -> messages dropped as out of order (stamped before the last accepted)
        self.dropped = {'vehicle/odometry': 0, 'goal/odometry': 0}
        self.goal_jumps = 0                   # pad estimate jumps > max_goal_jump, any state
        self.late_steps = 0                   # ticks whose gap exceeded the planner's max_step
        self.ticks = 0                        # tick() calls (diagnostics: the tick rate)

    # -- inputs ---------------------------------------------------------------------------

    def on_vehicle(self, now: float, position, velocity, yaw: float,
                   stamp: Optional[float] = None) -> None:
        """
        Take vehicle odometry (position m, velocity m/s world, yaw rad) arrived at ``now``.

        ``stamp`` (s, the message's header) orders the messages (module doc).
        """
        data = self._checked(now, 'vehicle/odometry', position, velocity, yaw, stamp,
                             self._vehicle, self.params.vehicle_timeout)
        if data is not None:
            self._vehicle = (now,) + data
            self._rx_run['vehicle/odometry'] = self._run_at(now)

    def on_goal(self, now: float, position, velocity, yaw: float,
                stamp: Optional[float] = None) -> None:
        """Take the pad estimate (position m, velocity m/s, yaw rad) that arrived at ``now``."""
        data = self._checked(now, 'goal/odometry', position, velocity, yaw, stamp, self._goal,
                             self.params.goal_timeout)
        if data is None:
            return
        if self._goal is not None:
            jump = float(np.linalg.norm(data[0] - self._goal_now(now)[0]))
            if jump > self.params.max_goal_jump:
                self._goal_jump(now, f'goal/odometry jumped {jump:.2f} m (max_goal_jump '
                                f'{self.params.max_goal_jump:g} m)')
        self._goal = (now,) + data
        self._rx_run['goal/odometry'] = self._run_at(now)

    def _goal_jump(self, now: float, what: str) -> None:
        """Return a pad estimate jump: what it does depends on the state (module doc)."""
        self.goal_jumps += 1
        if self.state is State.LANDING:
            self._abort(now, what)
        elif self.state is State.DONE and self._follow_pad:
            self._freeze(now, what)

    def on_mode(self, now: float, mode: str) -> None:
        """Take the vehicle's flight mode; leaving ``guided_mode`` aborts or releases (doc)."""
        self.mode = str(mode).strip().upper()
        p = self.params
        if p.abort_on_mode_change and self.mode != p.guided_mode:
            self._taken_over(now, f'pilot take-over: vehicle mode is {self.mode}, not '
                             f'{p.guided_mode}')

    def on_guided(self, now: float, guided: bool) -> None:
        """Take ``vehicle/guided`` (the bridge forwards our setpoints); false gates them (doc)."""
        self.guided = bool(guided)
        if self.params.abort_on_mode_change and not self.guided:
            self._taken_over(now, 'the bridge stopped forwarding setpoints (vehicle/guided '
                             'false)')

    def _taken_over(self, now: float, why: str) -> None:
        """Someone else commands the vehicle: abort a LANDING, release any hold for good."""
        if self.state is State.LANDING:
            self._abort(now, why)
        if self.state in (State.DONE, State.ABORTED) and (self._hold is not None
                                                          or self._follow_pad):
            self._hold, self._follow_pad = None, False
            self._events.append(f'{self.state.value}: {why}; hold released, no setpoints '
                                'until a new maneuver')

    @property
    def forwarding(self) -> bool:
        """False while vehicle/guided says the bridge does not forward setpoints."""
        return self.guided is not False

    def fail(self, now: float, reason: str) -> None:
        """Return an internal error: ABORTED with no hold (nothing more is published)."""
        self.aborted_at = now
        self._hold, self._follow_pad, self._pending = None, False, None
        self._set(State.ABORTED, f'internal error: {reason}')

    def on_bad_input(self, now: float, what: str) -> None:
        """Note a message that could not be used (non-finite, wrong frame): abort if LANDING."""
        if self.state is State.LANDING:
            self._abort(now, f'bad input: {what}')

    def _checked(self, now, topic, position, velocity, yaw, stamp, last, timeout):
        """(position, velocity, yaw) if usable; else None (bad input noted, or dropped)."""
        p = np.asarray(position, dtype=float)
        v = np.asarray(velocity, dtype=float)
        pl, vl = p.tolist(), v.tolist()     # plain floats: 3-vector checks without numpy calls
        finite = p.shape == (3,) and v.shape == (3,) and all(map(math.isfinite, pl + vl)) \
            and math.isfinite(yaw)
        if not finite:
            self.on_bad_input(now, f'{topic} is not finite or not 3-D '
                              f'({p.tolist()}, {v.tolist()}, {yaw!r})')
            return None
        if max(map(abs, pl)) > MAX_ABS_POSITION or math.hypot(*vl) > MAX_SPEED:
            self.on_bad_input(now, f'{topic} is implausible: position {p.tolist()} m, velocity '
                              f'{v.tolist()} m/s (allowed |x|, |y|, |z| <= {MAX_ABS_POSITION:g}'
                              f' m, speed <= {MAX_SPEED:g} m/s)')
            return None
        if stamp is not None:
            before = self._stamps.get(topic)
            fresh = last is not None and self._age(topic, now) <= timeout
            if before is not None and stamp < before and fresh:
                if topic not in self._dropping:     # one note per run of dropped messages
                    self._events.append(f'{topic} out of order: stamp {stamp:.6f} s before '
                                        f'the last accepted {before:.6f} s; dropped')
                self._dropping.add(topic)
                self.dropped[topic] += 1
                return None
            self._stamps[topic] = stamp
            self._dropping.discard(topic)
        return p, v, float(yaw)

    # -- freshness ----------------------------------------------------------------------

    def _run_at(self, now: float) -> float:
        """Return the running time at clock time ``now``: the last tick's, plus the gap, capped."""
        if self._tick_now is None:
            return self._run
        return self._run + min(max(now - self._tick_now, 0.0), self.planner.max_step)

    def _age(self, topic: str, now: float) -> float:
        """Return the running time since the last ``topic`` message arrived (s)."""
        return self._run_at(now) - self._rx_run.get(topic, -math.inf)

    def pad_estimate(self, now: float):
        """Return the pad's (position, velocity, yaw) extrapolated to ``now``, or None."""
        return None if self._goal is None else self._goal_now(now)

    @property
    def vehicle_position(self) -> Optional[np.ndarray]:
        """Return the last accepted vehicle position (m), or None."""
        return None if self._vehicle is None else self._vehicle[1].copy()

    @property
    def last_command(self) -> Optional[Command]:
        """Return the last setpoint decided (published unless gated), or None."""
        return self._last

    def remaining_path(self, now: float, step: float = 0.02):
        """
        Return the rest of the maneuver from now, ``(positions (n, 3), yaws (n,))``.

        None unless LANDING. The planner's :meth:`~.planner.LandingPlanner.rollout`
        with the pad extrapolated to ``now``; the live maneuver is not changed.
        """
        if self.state is not State.LANDING or self._goal is None:
            return None
        goal, goal_velocity, goal_yaw = self._goal_now(now)
        return self.planner.rollout(goal, goal_velocity, goal_yaw, step)

    def data_ages(self, now: float) -> dict:
        """Return ``{topic: running time since its last message (s), or None if never}``."""
        return {topic: (self._age(topic, now) if topic in self._rx_run else None)
                for topic in ('vehicle/odometry', 'goal/odometry')}

    def _stale(self, now: float) -> Optional[str]:
        """Why the vehicle or goal data are not usable now, or None."""
        inputs = (('vehicle/odometry', self._vehicle, self.params.vehicle_timeout),
                  ('goal/odometry', self._goal, self.params.goal_timeout))
        for name, data, timeout in inputs:
            if data is None:
                return f'no {name} yet'
            age = self._age(name, now)
            if age > timeout:
                return f'{name} lost: none for {age:.2f} s (timeout {timeout:g} s)'
        return None

    def _goal_now(self, now: float) -> Tuple[np.ndarray, np.ndarray, float]:
        """Return the pad position extrapolated from its last estimate to ``now``."""
        rx, g, gv, gyaw = self._goal
        return g + gv * min(max(now - rx, 0.0), self.params.goal_timeout), gv, gyaw

    def _mode_refusal(self) -> Optional[str]:
        p = self.params
        if not p.abort_on_mode_change:
            return None
        if self.mode is not None and self.mode != p.guided_mode:
            return f'vehicle mode is {self.mode}, not {p.guided_mode}'
        if self.guided is False:
            return 'the bridge does not forward setpoints (vehicle/guided false)'
        return None

    # -- commands -----------------------------------------------------------------------

    def start(self, now: float) -> Tuple[bool, str]:
        """Begin a maneuver now from the vehicle position; (accepted, message)."""
        if self.state is State.LANDING:
            return False, 'refused: a maneuver is already running'
        why = self._stale(now) or self._mode_refusal()
        if why:
            return False, f'refused: {why}'
        self._apply_pending(rearm=False)
        _, y0, _, yaw = self._vehicle
        goal, goal_velocity, _ = self._goal_now(now)
        try:
            self.planner.start(y0, goal, goal_velocity, yaw=yaw)
        except ValueError as exc:
            return False, f'refused: {exc}'
        self._last_step = now
        self._hold, self._follow_pad, self._last = None, False, None
        self._set(State.LANDING, f'maneuver started from {np.round(y0, 3).tolist()} to the '
                  f'pad at {np.round(goal, 3).tolist()}')
        return True, f'landing started (tau = {self.planner.tau:.3f} s)'

    def abort(self, now: float, reason: str = 'planner/abort called') -> Tuple[bool, str]:
        """Stop the maneuver (module doc); (accepted, message)."""
        if self.state is State.ABORTED:
            return True, f'already aborted ({self.reason})'
        self._abort(now, reason)
        held = self._hold is not None
        return True, 'aborted: ' + ('holding' if held else 'nothing was commanded')

    def _abort(self, now: float, reason: str) -> None:
        self.aborted_at = now
        commanding = self.state is State.LANDING or (
            self.state is State.DONE and (self._follow_pad or self._hold is not None))
        self._follow_pad = False
        if commanding:
            yaw = self._last.yaw if self._last is not None else self._vehicle[3]
            here = self._vehicle[1]
            if self.params.hold == 'above_pad' and self._goal is not None:
                target = self._goal_now(now)[0] + np.array([0.0, 0.0, self.params.hold_height])
                self._hold = _Hold(now, here, target, yaw, self.params.hold_speed,
                                   self.planner.max_step)
            else:
                self._hold = _Hold(now, here, here, yaw, 1.0)
        else:
            self._hold = None
        self._set(State.ABORTED, reason)
        self._apply_pending(rearm=False)

    def configure(self, planner_params: PlannerParams, params: SupervisorParams,
                  changed: Iterable[str] = ()) -> str:
        """Take new parameters: deferred while LANDING, else applied now; return a log line."""
        changed = frozenset(changed)
        names = ', '.join(sorted(changed)) or 'parameters'
        if self.state is State.LANDING:
            self._pending = (planner_params, params, changed)
            return f'{names}: deferred to the next maneuver (a maneuver is running)'
        self._pending = (planner_params, params, changed)
        self._apply_pending(rearm=True)
        return f'{names}: applied'

    def _apply_pending(self, rearm: bool) -> None:
        if self._pending is None:
            return
        planner_params, params, changed = self._pending
        self._pending = None
        if planner_params != self.planner_params:
            self.planner = LandingPlanner(planner_params)
            self.planner_params = planner_params
        self.params = params
        if rearm and 'trigger' in changed and self.state in (State.DONE, State.ABORTED):
            self._hold, self._follow_pad = None, False
            self._set(State.IDLE, 'trigger re-armed')

    def _set(self, state: State, reason: str) -> None:
        if state is not self.state:
            self._events.append(f'{self.state.value} -> {state.value}: {reason}')
        self.state, self.reason = state, reason

    def pop_events(self) -> Tuple[str, ...]:
        """Transitions and notes since the last call (tick() returns them too)."""
        events, self._events = tuple(self._events), []
        return events

    # -- the tick -----------------------------------------------------------------------

    def tick(self, now: float) -> Tick:
        """Advance the state machine to ``now`` (s); return what to publish."""
        if self._tick_now is not None and now < self._tick_now:
            self._stamps.clear()        # a clock reset: stamps start again (no ordering)
        self.ticks += 1
        self._run = self._run_at(now)
        self._tick_now = now
        raw = self._stale(now)
        self._strikes = self._strikes + 1 if raw is not None else 0
        stale = raw if self._strikes >= 2 else None     # lost: stale on two ticks in a row
        s = tau = None
        if self.state is State.IDLE and raw is None:
            self._set(State.WAITING, 'vehicle odometry and goal estimate are fresh')
        elif self.state is State.WAITING and stale is not None:
            self._set(State.IDLE, stale)
        if self.state is State.WAITING and self.params.trigger == 'radius':
            self._auto_start(now)
        if self.state is State.LANDING:
            if stale is not None:
                self._abort(now, stale)
            else:
                s, tau = self._step(now)
        command = None
        if self.state is State.LANDING:
            command = self._last
        elif self.state is State.DONE and (self._follow_pad or self._hold is not None):
            command = self._done_hold(now, stale)
        elif self.state is State.ABORTED and self._hold is not None:
            command = self._last = self._hold.at(now)
        if not self.forwarding:          # the bridge does not forward: publish nothing
            command = None
        return Tick(self.state, command, s, tau, self.pop_events())

    def _auto_start(self, now: float) -> None:
        if self._mode_refusal() is not None:
            return
        distance = float(np.hypot(*(self._goal_now(now)[0] - self._vehicle[1])[:2]))
        if distance <= self.params.trigger_radius:
            ok, message = self.start(now)
            if not ok and message != self._refusal:
                self._events.append(f'trigger radius reached but start {message}')
            self._refusal = '' if ok else message

    def _done_hold(self, now: float, lost: Optional[str]) -> Command:
        """After DONE: follow the pad while the data are fresh, then hold still."""
        if self._follow_pad:
            if lost is None:
                g, gv, _ = self._goal_now(now)
                self._last = Command(g, gv.copy(), _ZERO.copy(), self._last.yaw)
                return self._last
            self._freeze(now, lost)
        self._last = self._hold.at(now)
        return self._last

    def _freeze(self, now: float, why: str) -> None:
        """DONE: stop following the pad; hold still at the last setpoint."""
        self._follow_pad = False
        self._hold = _Hold(now, self._last.position, self._last.position, self._last.yaw, 1.0)
        self._events.append(f'DONE: {why}; holding at the last setpoint')

    def _step(self, now: float):
        dt = now - self._last_step
        planner = self.planner
        if dt < 0.0:
            self._abort(now, f'the clock went back by {-dt:.3f} s')
            return None, None
        if dt == 0.0:  # the clock did not advance (simulated time paused): repeat
            return planner.s, planner.tau
        _, ys, _, _ = self._vehicle
        g, gv, gyaw = self._goal_now(now)
        try:
            out = planner.step(dt, ys, g, gv, goal_yaw=gyaw)
        except ValueError as exc:
            self._abort(now, f'planner refused the step: {exc}')
            return None, None
        self._last_step = now
        if out.integrated < dt:
            self.late_steps += 1
            self._events.append(f'tick {dt:.3f} s after the last: integrated {out.integrated:g}'
                                ' s of it (max_step); the maneuver paused for the rest')
        self._last = Command(out.position, out.velocity, out.acceleration, out.yaw)
        if out.outcome is Outcome.DONE:
            self._follow_pad = True
            self._set(State.DONE, f's = {out.s:.4f} <= s_end after {out.time:.2f} s, '
                      f'tracking error {out.error:.3f} m')
            self._apply_pending(rearm=False)
        elif out.outcome is Outcome.CEILING:
            self._abort(now, f'ceiling: tau = {out.tau:.2f} s (max '
                        f'{self.planner_params.tau_max:g}), duration {out.time:.2f} s (max '
                        f'{self.planner_params.duration_max:g})')
        elif out.outcome is Outcome.OFF_TRACK:
            self._abort(now, f'off track: the vehicle is {out.residual:.2f} m from the '
                        f'reference (max_residual {self.planner_params.max_residual:g} m)')
        return out.s, out.tau
