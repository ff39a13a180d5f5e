"""Diagnostics statuses (ROS-free): the levels follow what is wrong, in which state."""

import numpy as np
import pytest

from dmp_otsa_ros.core.diagnostics import (ERROR, OK, WARN, Delta, DynamicsDiagnostics,
                                           PlannerDiagnostics, TrackerDiagnostics, fmt)
from dmp_otsa_ros.core.params import PlannerParams
from dmp_otsa_ros.core.supervisor import State, Supervisor, SupervisorParams
from dmp_otsa_ros.core.tracking import GoalTracker

RATE = 100.0


def _feed(sup, now, vehicle=True, goal=True):
    if vehicle:
        sup.on_vehicle(now, np.array([0.0, 0.0, 2.0]), np.zeros(3), 0.0)
    if goal:
        sup.on_goal(now, np.array([1.0, 0.0, 0.0]), np.zeros(3), 0.0)


def _by_name(statuses):
    return {s.name.split(': ')[1]: s for s in statuses}


def _run(sup, diag, t0, seconds, **feed):
    """Tick (and feed) at 100 Hz for ``seconds``; return the statuses at the end."""
    t = t0
    for _ in range(int(round(seconds * RATE))):
        t += 1.0 / RATE
        _feed(sup, t, **feed)
        sup.tick(t)
    return t, _by_name(diag.statuses(t))


def test_delta_counts_and_rates_between_readings():
    d = Delta()
    assert d.read(10.0, 5) == (0, None)
    assert d.read(12.0, 9) == (4, 2.0)
    assert d.read(12.0, 9) == (0, None)        # the clock did not advance
    assert fmt(None) == '-' and fmt(True) == 'true' and fmt(0.123456) == '0.123'


def test_stale_pad_is_ok_while_idle_and_error_while_landing():
    sup = Supervisor(PlannerParams(), SupervisorParams(goal_timeout=0.3))
    diag = PlannerDiagnostics(sup)
    t, st = _run(sup, diag, 100.0, 0.5, goal=False)           # no pad yet: IDLE
    assert sup.state is State.IDLE
    assert st['inputs'].level == OK and 'goal/odometry never received' in st['inputs'].message
    assert st['state'].level == OK
    t, st = _run(sup, diag, t, 0.5)                           # both fresh: WAITING
    assert sup.state is State.WAITING and st['inputs'].level == OK
    assert sup.start(t)[0]
    t, st = _run(sup, diag, t, 0.2)
    assert sup.state is State.LANDING and st['inputs'].level == OK
    assert float(st['maneuver'].value('tau (s)')) > 0.0
    assert st['maneuver'].value('e_t (m)') != '-'
    # the pad stops: late (> half the timeout) is WARN while LANDING ...
    t, st = _run(sup, diag, t, 0.2, goal=False)
    assert sup.state is State.LANDING
    assert st['inputs'].level == WARN and 'goal/odometry late' in st['inputs'].message
    assert float(st['inputs'].value('goal/odometry age (s)')) == pytest.approx(0.2, abs=0.02)
    # ... lost aborts the maneuver: a fault, ERROR
    t, st = _run(sup, diag, t, 0.3, goal=False)
    assert sup.state is State.ABORTED
    assert st['state'].level == ERROR and 'goal/odometry lost' in st['state'].message
    assert st['inputs'].level == WARN          # lost after the maneuver: the hold goes on


def test_operator_abort_is_a_warning_and_late_ticks_warn():
    sup = Supervisor(PlannerParams(), SupervisorParams())
    diag = PlannerDiagnostics(sup)
    t, st = _run(sup, diag, 0.0, 0.3)
    assert sup.start(t)[0]
    t, st = _run(sup, diag, t, 1.0)
    assert st['loop'].level == OK
    assert float(st['loop'].value('tick rate (Hz)')) == pytest.approx(RATE, rel=0.02)
    _feed(sup, t + 0.5)
    sup.tick(t + 0.5)                          # a stalled tick: longer than max_step
    st = _by_name(diag.statuses(t + 0.5))
    assert st['loop'].level == WARN and 'late ticks' in st['loop'].message
    assert sup.abort(t + 0.5)[0]
    t, st = _run(sup, diag, t + 0.5, 0.5)
    assert st['state'].level == WARN and 'planner/abort' in st['state'].message
    assert st['loop'].level == OK              # no new late tick since the last report


def test_tracker_status_track_lost_and_gated_outliers():
    tracker = GoalTracker()
    diag = TrackerDiagnostics(tracker)
    (st,) = diag.statuses(0.0)
    assert st.level == WARN and 'no goal/pose accepted yet' in st.message
    t = 0.0
    for _ in range(100):
        t += 0.02
        tracker.update(t, np.array([1.0, 2.0, 0.0]), 0.0, now=t)
    (st,) = diag.statuses(t)
    assert st.level == OK and st.value('tracked') == 'true'
    assert 0.0 < float(st.value('sigma x (m)')) < 0.1
    for k in range(10):                        # 3 poses 5 m away: rejected by the gate
        t += 0.02
        tracker.update(t, np.array([6.0 if k % 3 == 0 and k < 9 else 1.0, 2.0, 0.0]), 0.0,
                       now=t)
    (st,) = diag.statuses(t)
    assert st.level == WARN and '3 of 10 poses rejected' in st.message
    assert int(st.value('rejected by the gate (outliers)')) == 3
    (st,) = diag.statuses(t + 5.0)
    assert st.level == WARN and 'track lost' in st.message
    assert st.value('sigma x (m)') == '-'


def test_dynamics_warns_on_refused_setpoints_since_the_last_report():
    diag = DynamicsDiagnostics()
    (st,) = diag.statuses(0.0, 1.0, 0, 0)
    assert st.level == OK
    (st,) = diag.statuses(1.0, 2.0, 3, 0)
    assert st.level == WARN and '3 setpoints refused' in st.message
    (st,) = diag.statuses(2.0, 3.0, 3, 0)
    assert st.level == OK and st.value('refused setpoints') == '3'
