"""
What each node reports on ``/diagnostics``, without ROS: statuses with levels and figures.

A node's 1 Hz diagnostics timer calls its builder's ``statuses(now)`` and
:mod:`dmp_otsa_ros.ros.diagnostics` turns the :class:`Status` list into one
``diagnostic_msgs/DiagnosticArray``. One :class:`Status` per concern, named
``<node>: <concern>``; its level is the worst thing wrong with that concern now:

=====================================  ================================================
status                                 level
=====================================  ================================================
``planner_node: state``                ERROR: ABORTED by a fault (data lost, bad input,
                                       ceiling, internal error); WARN: ABORTED by
                                       ``planner/abort`` or a pilot take-over; else OK
``planner_node: inputs``               the ages of ``vehicle/odometry`` and
                                       ``goal/odometry`` against their timeouts: while
                                       LANDING, lost (older than the timeout, or never
                                       heard) is ERROR and older than half of it WARN;
                                       after DONE or ABORTED lost is WARN; IDLE and
                                       WAITING are OK (not ready is not a fault)
``planner_node: loop``                 WARN when ticks came late (longer than
                                       ``max_step``) since the last report or the tick
                                       rate fell below 80 % of ``rate_hz``
``planner_node: maneuver``             OK; s, tau, tau_g, e_t while a maneuver ran
``goal_tracker_node: track``           WARN with no valid track or when more than 20 %
                                       of the poses since the last report were rejected
``dynamics_node: simulation``          WARN when setpoints were refused or lockstep
                                       waits timed out since the last report
=====================================  ================================================

The bridge's statuses are :mod:`dmp_otsa_ros.mavlink.diagnostics`'. Figures are
text (``diagnostic_msgs/KeyValue``), numbers with their unit in the key.
Rates are measured between two reports on the node's clock (:class:`Delta`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterable, List, Optional, Tuple

import numpy as np

__all__ = ['OK', 'WARN', 'ERROR', 'STALE', 'LEVEL_NAMES', 'Status', 'Delta', 'Findings',
           'fmt', 'figures', 'PlannerDiagnostics', 'TrackerDiagnostics', 'DynamicsDiagnostics']

OK, WARN, ERROR, STALE = 0, 1, 2, 3     #: diagnostic_msgs/DiagnosticStatus levels
LEVEL_NAMES = {OK: 'OK', WARN: 'WARN', ERROR: 'ERROR', STALE: 'STALE'}

#: planner aborts that an operator or pilot asked for (WARN, not ERROR)
_INTENDED_ABORTS = ('planner/abort', 'pilot take-over', 'the bridge stopped forwarding')


@dataclass(frozen=True)
class Status:
    """One ``DiagnosticStatus``: name, level, message and ``(key, value)`` figures."""

    name: str
    level: int
    message: str
    values: Tuple[Tuple[str, str], ...] = ()

    def value(self, key: str) -> str:
        """Return the figure named ``key`` (KeyError if there is none)."""
        for k, v in self.values:
            if k == key:
                return v
        raise KeyError(key)


def fmt(value, digits: int = 3) -> str:
    """Return a figure as text: numbers rounded, None as ``-``."""
    if value is None:
        return '-'
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        return f'{float(value):.{digits}g}' if math.isfinite(value) else str(float(value))
    return str(value)


def figures(pairs: Iterable[Tuple[str, object]]) -> Tuple[Tuple[str, str], ...]:
    """Return ``(key, value)`` pairs with the values as text (:func:`fmt`)."""
    return tuple((k, fmt(v)) for k, v in pairs)


class Findings:
    """What is wrong with one concern: the worst level found and a phrase per finding."""

    def __init__(self):
        self.level, self.words = OK, []

    def add(self, level: int, text: str, when: bool = True) -> None:
        """Note ``text`` at ``level`` if ``when``."""
        if when:
            self.level = max(self.level, level)
            self.words.append(text)

    def message(self, default: str) -> str:
        """Return the findings joined, or ``default`` when nothing is wrong."""
        return ', '.join(self.words) or default


class Delta:
    """
    Change of a counter between two readings on one clock, and its rate.

    ``read(now, count)`` returns ``(increase, rate per s)`` since the previous
    reading; the first reading (or a clock that did not advance) gives rate None.
    """

    def __init__(self):
        self._last: Optional[Tuple[float, float]] = None

    def read(self, now: float, count: float) -> Tuple[float, Optional[float]]:
        last, self._last = self._last, (now, count)
        if last is None:
            return 0, None
        increase = count - last[1]
        return increase, (increase / (now - last[0]) if now > last[0] else None)


class PlannerDiagnostics:
    """planner_node's statuses from its :class:`~dmp_otsa_ros.core.supervisor.Supervisor`."""

    def __init__(self, supervisor, node: str = 'planner_node'):
        self.supervisor = supervisor
        self.node = node
        self._ticks, self._late = Delta(), Delta()

    def statuses(self, now: float) -> List[Status]:
        """Return the state, inputs, loop and maneuver statuses at clock time ``now`` (s)."""
        return [self._state(), self._inputs(now), self._loop(now), self._maneuver()]

    def _state(self) -> Status:
        sup = self.supervisor
        state = sup.state.value
        level = OK
        if state == 'ABORTED':
            level = WARN if sup.reason.startswith(_INTENDED_ABORTS) else ERROR
        return Status(f'{self.node}: state', level, f'{state}: {sup.reason}', figures((
            ('state', state), ('reason', sup.reason), ('vehicle mode', sup.mode),
            ('vehicle/guided', sup.guided), ('forwarding', sup.forwarding),
            ('goal jumps', sup.goal_jumps),
            ('dropped out of order', sum(sup.dropped.values())))))

    def _inputs(self, now: float) -> Status:
        sup = self.supervisor
        state = sup.state.value
        ages = sup.data_ages(now)
        timeouts = {'vehicle/odometry': sup.params.vehicle_timeout,
                    'goal/odometry': sup.params.goal_timeout}
        level, words, pairs = OK, [], []
        for topic, age in ages.items():
            timeout = timeouts[topic]
            pairs += [(f'{topic} age (s)', age), (f'{topic} timeout (s)', timeout)]
            if age is None or age > timeout:
                bad = ERROR if state == 'LANDING' else WARN if state in ('DONE', 'ABORTED') \
                    else OK
                words.append(f'{topic} ' + ('never received' if age is None else
                                            f'lost ({age:.2f} s old)'))
            elif age > 0.5 * timeout:
                bad = WARN if state == 'LANDING' else OK
                words.append(f'{topic} late ({age:.2f} s old)')
            else:
                bad = OK
            level = max(level, bad)
        message = ', '.join(words) or 'vehicle and pad data fresh'
        if words and state in ('IDLE', 'WAITING'):
            message += f' ({state}: not ready)'
        return Status(f'{self.node}: inputs', level, message, figures(pairs))

    def _loop(self, now: float) -> Status:
        sup = self.supervisor
        _, rate = self._ticks.read(now, sup.ticks)
        late, _ = self._late.read(now, sup.late_steps)
        nominal = sup.planner_params.rate_hz
        level, words = OK, []
        if late:
            level = WARN
            words.append(f'{late:g} late ticks since the last report')
        if rate is not None and rate < 0.8 * nominal:
            level = WARN
            words.append(f'tick rate {rate:.1f} Hz, below 80 % of {nominal:g} Hz')
        return Status(f'{self.node}: loop', level, ', '.join(words) or 'ticking on time',
                      figures((('tick rate (Hz)', rate), ('rate_hz (Hz)', nominal),
                               ('late ticks', sup.late_steps),
                               ('late ticks since the last report', late))))

    def _maneuver(self) -> Status:
        sup = self.supervisor
        pl = sup.planner
        if pl.outcome is None:
            return Status(f'{self.node}: maneuver', OK, 'no maneuver yet',
                          figures((('mode', sup.planner_params.mode),)))
        return Status(f'{self.node}: maneuver', OK,
                      f'{pl.outcome.value}: s = {pl.s:.3f}, tau = {pl.tau:.2f} s',
                      figures((('mode', sup.planner_params.mode), ('s', pl.s),
                               ('tau (s)', pl.tau), ('tau_g (s)', pl.tau_g),
                               ('e_t (m)', pl.error), ('time (s)', pl.time),
                               ('outcome', pl.outcome.value))))


class TrackerDiagnostics:
    """goal_tracker_node's status from its :class:`~dmp_otsa_ros.core.tracking.GoalTracker`."""

    REJECTED_WARN = 0.2    #: share of rejected poses since the last report that warns

    def __init__(self, tracker, node: str = 'goal_tracker_node'):
        self.tracker = tracker
        self.node = node
        self._accepted, self._rejected, self._refused = Delta(), Delta(), Delta()
        self._by_reason = {}

    def statuses(self, now: float, refused: int = 0) -> List[Status]:
        """
        Return the track status at ``now`` (s).

        ``refused``: poses the node refused before the filter (wrong frame, bad numbers).
        """
        t = self.tracker
        accepted, rate = self._accepted.read(now, t.accepted)
        rejected, _ = self._rejected.read(now, t.rejected)
        refused_now, _ = self._refused.read(now, refused)
        est = t.predict(now)
        sigma = (None,) * 3 if est is None else tuple(np.sqrt(np.diag(est.position_cov)))
        level, words = OK, []
        if est is None:
            level = WARN
            words.append('no goal/pose accepted yet' if not t.initialised else
                         f'track lost: no accepted goal/pose for {now - t.last_stamp:.2f} s')
        seen = accepted + rejected + refused_now
        if seen and (rejected + refused_now) / seen > self.REJECTED_WARN:
            level = WARN
            words.append(f'{rejected + refused_now:g} of {seen:g} poses rejected since the '
                         'last report')
        gated = t.rejections.get('outlier', 0)
        pairs = [('tracked', est is not None), ('update rate (Hz)', rate),
                 ('accepted', t.accepted), ('rejected', t.rejected),
                 ('rejected by the gate (outliers)', gated), ('refused (frame, numbers)', refused),
                 ('reinitialisations', t.reinitialisations),
                 ('sigma x (m)', sigma[0]), ('sigma y (m)', sigma[1]), ('sigma z (m)', sigma[2])]
        pairs += [(f'rejected: {reason}', n) for reason, n in sorted(t.rejections.items())]
        return [Status(f'{self.node}: track', level, ', '.join(words) or 'pad tracked',
                       figures(pairs))]


class DynamicsDiagnostics:
    """dynamics_node's status: WARN when setpoints were refused or lockstep timed out."""

    def __init__(self, node: str = 'dynamics_node'):
        self.node = node
        self._refused, self._misses = Delta(), Delta()

    def statuses(self, now: float, sim_time: float, refused_setpoints: int,
                 lockstep_misses: int) -> List[Status]:
        """Return the simulation status at ``now`` (s) from the node's counters."""
        refused, _ = self._refused.read(now, refused_setpoints)
        misses, _ = self._misses.read(now, lockstep_misses)
        words = []
        if refused:
            words.append(f'{refused:g} setpoints refused since the last report')
        if misses:
            words.append(f'{misses:g} lockstep waits timed out since the last report')
        return [Status(f'{self.node}: simulation', WARN if words else OK,
                       ', '.join(words) or 'simulating',
                       figures((('sim time (s)', sim_time),
                                ('refused setpoints', refused_setpoints),
                                ('lockstep misses', lockstep_misses))))]
