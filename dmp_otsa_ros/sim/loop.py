"""
The parts every simulated landing run shares: outcome, start, end, figures.

Three harnesses fly a scenario: the ROS-free runner (:func:`.runner.run_scenario`,
what ``reproduce_paper`` flies), the simulated ROS graph
(:class:`dmp_otsa_ros.graph.sim_graph.SimGraph`, ``landing_sim``) and the ArduPilot
SITL graph (:class:`dmp_otsa_ros.sitl.graph.SitlGraph`). The first two run the same
loop, tick by tick: the vehicle and pad data go to the planner's
:class:`~dmp_otsa_ros.core.supervisor.Supervisor` (in the runner directly, in the graph
through ``planner_node``), its setpoint to :class:`~.world.SimWorld`, which advances
one tick (:meth:`~.world.SimWorld.tick`), and then :class:`RunRules` judges the tick.
The pluggable parts are how the data travel (function calls or DDS topics) and where
the pad estimate comes from (the true pad, or the goal tracker's filter).

One place each for:

* the outcome: :class:`RunOutcome`;
* the start trigger: :class:`RunRules` calls ``planner/start`` when the scenario's
  trigger holds; the horizontal one (``pad_within``) is the supervisor's own
  ``trigger: radius`` (:meth:`RunRules.supervisor_values`);
* the end conditions: :meth:`RunRules.update`;
* the figures: :func:`maneuver_window`, :func:`maneuver_figures` and
  :func:`landing_figures`, from the ground-truth rows (:data:`TRUTH_COLUMNS`) and
  the rows of the planner's topics (``{topic: [[t_rx, *fields], ...]}``).
"""

from __future__ import annotations

import math
from enum import Enum
from typing import Optional

import numpy as np

from ..core.planner import Outcome as PlannerOutcome

__all__ = ['RunOutcome', 'RunRules', 'ended_outcome', 'CONTACT_TOLERANCE', 'ABORT_SETTLE',
           'START_RETRY', 'TRUTH_COLUMNS', 'truth_row', 'contact', 'maneuver_window',
           'maneuver_figures', 'landing_figures', 'plot_landing']


class RunOutcome(str, Enum):
    """How a simulated run ended (the ``outcome`` of every harness's result)."""

    DONE = 'done'              # the phase reached s_end (then the vehicle set down)
    CEILING = 'ceiling'        # the planner's tau or duration ceiling: it aborted
    OFF_TRACK = 'off_track'    # mode 'robust': the vehicle left its reference by max_residual
    ABORTED = 'aborted'        # any other abort; trigger timeout; limits.max_time
    TIMEOUT = 'timeout'        # the harness's wall-clock budget ran out (ROS graphs)
    UNFINISHED = 'unfinished'  # not over (yet)

    def __str__(self) -> str:
        return self.value

    def __format__(self, spec: str) -> str:
        return format(self.value, spec)


#: s a run goes on after an abort (the hold is flown) before it ends.
ABORT_SETTLE = 1.0
#: s between two planner/start requests when the first was refused.
START_RETRY = 0.5
#: A vehicle at most this high above the pad's top, over the pad and not moving
#: vertically (< 0.1 m/s) after DONE rests on its landing gear: landed (with
#: dynamics_node's ``on_done: none``, where no LAND descent ends in a touchdown).
CONTACT_TOLERANCE = 0.01   # m

TRUTH_COLUMNS = ['stamp', 'sim_time', 'x', 'y', 'z', 'vx', 'vy', 'vz', 'pad_x', 'pad_y',
                 'pad_z', 'pad_vx', 'pad_vy', 'pad_vz', 'fx', 'fy', 'fz', 'landed']


def truth_row(stamp: float, world) -> list:
    """Return the :data:`TRUTH_COLUMNS` row of ``world`` (a SimWorld) at clock ``stamp``."""
    q = world.quad
    return [stamp, world.time, *q._p, *q._v, *world.pad_position().tolist(),
            *world.pad_velocity().tolist(), *world.external_force,
            1.0 if q.landed_on == 'pad' else 0.0]


def _resting_on_pad(world) -> bool:
    x, y, z = world.quad._p
    height = z - world.pad.height
    return (world.pad.contains(x, y, world.time) and -1e-9 <= height <= CONTACT_TOLERANCE
            and abs(world.quad._v[2] - world.pad_velocity()[2]) < 0.1)


def contact(world):
    """Return (world time, position) of the touchdown, or of resting on the pad; else None."""
    q = world.quad
    if world.landed:
        return q.touchdown_time, np.asarray(q.touchdown_position, dtype=float)
    if not world.landing and _resting_on_pad(world):
        return world.time, world.position
    return None


def ended_outcome(state: str, supervisor=None):
    """Return (RunOutcome, reason) of a maneuver the planner ended in ``state``."""
    reason = supervisor.reason if supervisor is not None else state
    if state == 'DONE':
        return RunOutcome.DONE, reason
    if supervisor is not None and supervisor.planner.outcome in _PLANNER_ABORTS:
        return _PLANNER_ABORTS[supervisor.planner.outcome], reason
    return RunOutcome.ABORTED, reason


#: The planner's own abort outcomes, each a RunOutcome of the same name.
_PLANNER_ABORTS = {PlannerOutcome.CEILING: RunOutcome.CEILING,
                   PlannerOutcome.OFF_TRACK: RunOutcome.OFF_TRACK}


class RunRules:
    """
    When a run starts its maneuver and when it is over, judged after every tick.

    :meth:`update` takes the world after the tick and the planner's state (as the
    harness knows it: the supervisor's, or the last ``planner/state`` message):

    * before the start: abort when the trigger has not fired within
      ``trigger.timeout``; while WAITING, return True (call ``planner/start`` now)
      when the trigger holds on the ground truth, again ``START_RETRY`` s later if the
      planner refused. ``pad_within`` is left to the supervisor (``trigger: radius``);
    * the start is the first tick in LANDING, DONE or ABORTED;
    * during the maneuver: abort after ``limits.max_time``; the maneuver ends at
      DONE or ABORTED;
    * after ABORTED: the run ends ``ABORT_SETTLE`` s later (CEILING when the planner's
      ceiling was why);
    * after DONE: the run ends at the touchdown (or the rest on the pad, see
      :data:`CONTACT_TOLERANCE`), or after ``limits.hold_after_done``;
    * a non-finite simulated state aborts at once.
    """

    def __init__(self, scenario):
        self.scenario = scenario
        self.outcome: Optional[RunOutcome] = None
        self.reason = ''
        self.started: Optional[float] = None     # world time of the maneuver's start
        self.ended: Optional[float] = None       # world time of DONE / ABORTED
        self.contact = None                      # see :func:`contact`
        self._next_start = 0.0

    @staticmethod
    def supervisor_values(scenario) -> dict:
        """Supervisor parameters the scenario's trigger asks for (``pad_within``: radius)."""
        trig = scenario.trigger
        if trig.type == 'pad_within':
            return {'trigger': 'radius', 'trigger_radius': max(trig.distance, 0.01)}
        return {}

    def _finish(self, outcome: RunOutcome, reason: str) -> None:
        self.outcome, self.reason = outcome, reason

    def update(self, world, state: Optional[str], supervisor=None) -> bool:
        """Judge the run after a tick (class doc); True: request ``planner/start`` now."""
        if self.outcome is not None:
            return False
        if not world.finite():
            self._finish(RunOutcome.ABORTED, 'the simulated state became non-finite')
            return False
        sc = self.scenario
        if self.started is None and state in ('LANDING', 'DONE', 'ABORTED'):
            self.started = world.time
        if self.started is None:
            trig = sc.trigger
            if world.time > trig.timeout:
                self._finish(RunOutcome.ABORTED, f'trigger {trig.type!r} did not fire within '
                             f'{trig.timeout:g} s')
            elif trig.type != 'pad_within' and state == 'WAITING' and \
                    world.time >= self._next_start and \
                    trig.fired(world.time, world.pad_position(), world.quad._p,
                               world.pad_velocity()):
                self._next_start = world.time + START_RETRY
                return True
            return False
        if self.ended is None:
            if state in ('DONE', 'ABORTED'):
                self.ended = world.time
            elif world.time - self.started > sc.max_time:
                self._finish(RunOutcome.ABORTED, 'the maneuver outlasted limits.max_time = '
                             f'{sc.max_time:g} s')
            return False
        if state == 'ABORTED':
            if world.time - self.ended >= ABORT_SETTLE:
                self._finish(*ended_outcome(state, supervisor))
        elif state == 'DONE':
            if self.contact is None:
                self.contact = contact(world)
            if self.contact is not None or world.time - self.ended >= sc.hold_after_done:
                self._finish(*ended_outcome(state, supervisor))
        return False


# -- figures ----------------------------------------------------------------------------

def maneuver_window(events, setpoint_rows):
    """
    (start, end) stamps of the maneuver from ``(t_rx, state)`` events and setpoint rows.

    The planner publishes the new state before that tick's setpoint: the first
    setpoint received after DONE / ABORTED carries the exact end time.
    """
    landing = [t for t, s in events if s == 'LANDING' and t is not None]
    ended = [t for t, s in events if s in ('DONE', 'ABORTED') and t is not None]
    if not landing:
        return None, None
    t_start = landing[0]
    t_end = None
    if ended:
        for row in setpoint_rows:
            if row[0] >= ended[0] - 1e-9:
                t_end = row[1]
                break
        t_end = ended[0] if t_end is None else t_end
    return t_start, t_end


def maneuver_figures(truth: np.ndarray, rows: dict, window) -> dict:
    """
    Compute the maneuver's figures from ``truth`` (TRUTH_COLUMNS rows) and topic ``rows``.

    ``final_error_m`` / ``final_error_xy_m``: vehicle - pad at the end of ``window``
    (the last row when it has not ended); ``duration_s``, ``wait_s`` (from the first
    row to the start), ``max_tracking_error_m`` (vehicle - setpoint, at each setpoint's
    stamp), ``max_tau_s``. All None before a start.
    """
    out = dict.fromkeys(('final_error_m', 'final_error_xy_m', 'duration_s', 'wait_s',
                         'max_tracking_error_m', 'max_tau_s'))
    t_start, t_end = window
    if t_start is None or not len(truth):
        return out
    t_end_eff = t_end if t_end is not None else truth[-1, 0]
    at = _interp(truth, t_end_eff)
    d = at[2:5] - at[8:11]
    out['final_error_m'] = float(np.linalg.norm(d))
    out['final_error_xy_m'] = float(math.hypot(d[0], d[1]))
    out['duration_s'] = float(t_end_eff - t_start)
    out['wait_s'] = float(t_start - truth[0, 0])
    sp = np.array([r[1:5] for r in rows['planner/setpoint']
                   if t_start <= r[1] <= t_end_eff + 1e-9]).reshape(-1, 4)
    if len(sp):
        veh = np.column_stack([np.interp(sp[:, 0], truth[:, 0], truth[:, i]) for i in (2, 3, 4)])
        out['max_tracking_error_m'] = float(np.max(np.linalg.norm(veh - sp[:, 1:], axis=1)))
    taus = [r[1] for r in rows['planner/tau']]
    out['max_tau_s'] = float(max(taus)) if taus else None
    return out


def landing_figures(world, touched) -> dict:
    """
    Return where the vehicle came down: ``landed`` (on the pad), ``landed_on``, ``contact``.

    Also ``touchdown_error_m`` / ``touchdown_error_xy_m`` (vehicle - pad centre at the
    contact) and ``touchdown_time`` (world time); ``touched`` is :attr:`RunRules.contact`.
    """
    q = world.quad
    on_pad = q.landed_on == 'pad' or (q.landed_on is None and touched is not None)
    out = {'landed': on_pad, 'landed_on': 'pad' if on_pad else q.landed_on,
           'contact': None if touched is None else
           ('touchdown' if q.landed_on else f'resting <= {CONTACT_TOLERANCE:g} m above'),
           'touchdown_error_m': None, 'touchdown_error_xy_m': None, 'touchdown_time': None}
    if touched is None and q.landed_on:
        touched = (q.touchdown_time, q.touchdown_position)
    if touched is not None:
        d = np.asarray(touched[1], dtype=float) - world.pad.position(touched[0])
        out['touchdown_error_m'] = float(np.linalg.norm(d))
        out['touchdown_error_xy_m'] = float(math.hypot(d[0], d[1]))
        out['touchdown_time'] = float(touched[0])
    return out


def plot_landing(path: str, truth: np.ndarray, rows: dict, window, pushes, pad_corners,
                 title: str) -> str:
    """
    Write the landing figure: 3-D path, positions, phase and tau over time.

    ``truth``: rows of :data:`TRUTH_COLUMNS`; ``rows``: topic rows (a TopicLog's);
    ``window``: (start, end) stamps of the maneuver; ``pushes``: [(start, end)] stamps;
    ``pad_corners``: (4, 3) m, the pad's outline at the end.
    """
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator

    sp = np.array([r[1:] for r in rows['planner/setpoint']]).reshape(-1, 11)
    t0 = truth[0, 0]
    t_start, t_end = window
    fig = plt.figure(figsize=(13, 8.5))
    ax = fig.add_subplot(1, 2, 1, projection='3d')
    ax.plot(*truth[:, 2:5].T, color='tab:red', label='vehicle')
    if len(sp):
        ax.plot(*sp[:, 1:4].T, '--', color='black', lw=1, label='setpoint')
    during = truth[truth[:, 0] >= (t_start if t_start is not None else t0) - 1.0]
    ax.plot(*during[:, 8:11].T, color='tab:green', lw=2,
            label='pad centre (from 1 s before the start)')
    for k, (a, b) in enumerate(pushes):
        seg = truth[(truth[:, 0] >= a) & (truth[:, 0] <= b)]
        if len(seg):
            ax.plot(*seg[:, 2:5].T, color='gold', lw=4, alpha=0.8,
                    label='under the push' if k == 0 else None)
    corners = np.asarray(pad_corners)
    ax.plot(*np.vstack([corners, corners[:1]]).T, color='tab:green', lw=1)
    ax.scatter(*truth[0, 2:5], color='tab:red', marker='o')
    ax.text(*truth[0, 2:5], '  start', fontsize=8)
    ax.scatter(*truth[-1, 2:5], color='tab:red', marker='x')
    span = np.ptp(np.vstack([truth[:, 2:5], during[:, 8:11]]), axis=0)
    ax.set_box_aspect(np.maximum(span, 0.5 * span.max()))   # near true scale, readable
    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
        axis.set_major_locator(MaxNLocator(5))
    ax.set_xlabel('x east (m)')
    ax.set_ylabel('y north (m)')
    ax.set_zlabel('z up (m)')
    ax.legend(loc='upper left', fontsize=8)
    ax.set_title(title)
    axes = [fig.add_subplot(3, 2, 2)]
    axes += [fig.add_subplot(3, 2, k, sharex=axes[0]) for k in (4, 6)]
    for i, c in enumerate('xyz'):
        color = ('tab:blue', 'tab:orange', 'tab:purple')[i]
        axes[0].plot(truth[:, 0] - t0, truth[:, 2 + i], color=color, label=f'vehicle {c}')
        if len(sp):
            axes[0].plot(sp[:, 0] - t0, sp[:, 1 + i], '--', color=color, lw=1)
        axes[0].plot(truth[:, 0] - t0, truth[:, 8 + i], ':', color=color, lw=1)
    axes[0].set_ylabel('position (m)\nsolid vehicle,\n-- setpoint, : pad')
    axes[0].legend(loc='upper right', fontsize=7, ncol=3)
    for name, axis, label in (('planner/phase', axes[1], 'phase s'),
                              ('planner/tau', axes[2], 'tau (s)')):
        data = np.array([r[:2] for r in rows[name]]).reshape(-1, 2)
        axis.plot(data[:, 0] - t0, data[:, 1], color='tab:red')
        axis.set_ylabel(label)
    axes[2].set_xlabel('time since the simulation start (s); grey: pushes, dashed: '
                       'maneuver start and end')
    for axis in axes:
        for a, b in pushes:
            axis.axvspan(a - t0, b - t0, color='0.85', zorder=0)
        for t in (t_start, t_end):
            if t is not None:
                axis.axvline(t - t0, color='0.5', lw=0.8, ls='--')
        axis.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _interp(table: np.ndarray, t: float) -> np.ndarray:
    """Interpolate the row of ``table`` (stamp in column 0) at stamp ``t``."""
    return np.array([np.interp(t, table[:, 0], table[:, i]) for i in range(table.shape[1])])
