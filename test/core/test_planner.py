"""The landing planner: reproduction, generalisation, OTSA vs NOA, safety."""

import itertools
import math
import sys

import numpy as np
import pytest
from hypothesis import example, given, settings, strategies as st
from numpy.testing import assert_allclose

from dmp_otsa_ros.core.params import PlannerParams
from dmp_otsa_ros.core.planner import LandingPlanner, Outcome
from dmp_otsa_ros.core.scaling import TemporalScaling
from dmp_otsa_ros.core.trajectory import LandingTrajectory

DT = 0.01
START = np.array([0.0, 0.0, 2.0])
GOAL = np.array([-2.0, 2.0, 0.0])
ZERO = np.zeros(3)
TAU_MIN = 1.732 / math.sqrt(3.0) * 4.83   # tau_g_min (m) scaled by tau_d / ||g_d - y0_d||


@pytest.fixture(scope='module')
def otsa():
    return LandingPlanner(PlannerParams(mode='otsa'))


@pytest.fixture(scope='module')
def noa():
    return LandingPlanner(PlannerParams(mode='noa'))


def fly(planner, start, goal, goal_vel=ZERO, offset=lambda t: ZERO, max_steps=20000):
    """Step a planner whose vehicle sits at reference + offset(t); return the history."""
    planner.start(start, goal, goal_vel)
    hist = []
    for _ in range(max_steps):
        if not planner.running:
            break
        g = goal + goal_vel * planner.time
        hist.append(planner.step(DT, planner.reference + offset(planner.time), g, goal_vel))
    return hist


def test_reproduces_the_demonstration_at_tau_d(otsa):
    hist = fly(otsa, [0, 0, 0], np.array([1.0, 1.0, 1.0]))
    assert hist[0].tau == pytest.approx(4.83)
    t = np.array([h.time for h in hist])
    y = np.array([h.position for h in hist])
    ref = LandingTrajectory.demonstration(otsa.params).evaluate(t)[0]
    assert np.sqrt(np.mean(np.sum((y - ref) ** 2, axis=1))) <= 2e-3


def test_generalises_to_the_paper_start_and_goal(otsa):
    hist = fly(otsa, START, GOAL)
    assert hist[-1].outcome is Outcome.DONE
    assert hist[-1].s <= 0.01 < hist[-2].s
    assert hist[0].tau == pytest.approx(9.66, abs=1e-3)    # the paper's initial tau
    assert np.linalg.norm(hist[-1].position - GOAL) <= 0.01
    assert hist[-1].time == pytest.approx(9.66, abs=0.02)


IRREGULAR_TICKS = (0.01, 0.03, 0.02, 0.04)   # late ticks of 2-4 nominal periods mixed in


def fly_ticks(planner, start, goal, offset=lambda t: ZERO, ticks=IRREGULAR_TICKS):
    """Like :func:`fly`, with tick lengths cycling through ``ticks``; return history, dts."""
    planner.start(start, goal)
    hist, dts = [], []
    for dt in itertools.cycle(ticks):
        if not planner.running:
            break
        hist.append(planner.step(dt, planner.reference + offset(planner.time), goal, ZERO))
        dts.append(dt)
    return hist, np.array(dts)


def test_acceleration_is_the_derivative_of_the_velocity_output(otsa):
    # Against an independent truth: at the demonstration's own start and goal the
    # setpoints must be the min-jerk path's derivatives (eq. 24-27), whatever the
    # tick lengths. The acceleration is the velocity's change over the tick, so it
    # is compared at the middle of each tick.
    hist, dts = fly_ticks(otsa, [0, 0, 0], np.array([1.0, 1.0, 1.0]))
    t = np.array([h.time for h in hist])
    demo = LandingTrajectory.demonstration(otsa.params)
    _, v_true, _ = demo.evaluate(t)
    _, _, a_true = demo.evaluate(t - dts / 2)
    assert np.abs(a_true).max() > 0.9                     # a path that really accelerates
    assert np.abs(np.array([h.velocity for h in hist]) - v_true).max() < 0.01
    assert np.abs(np.array([h.acceleration for h in hist]) - a_true).max() < 0.1

    # With tau changing (a smooth 0.3 m tracking error for 2 s), the three setpoints
    # must still agree as derivatives of each other (trapezoid rule over each tick).
    def offset(t):
        return np.array([0.3 * math.sin(math.pi * (t - 2.0) / 2.0) ** 2, 0, 0]) \
            if 2.0 < t < 4.0 else ZERO
    hist, dts = fly_ticks(otsa, START, GOAL, offset)
    p, v, a = (np.array([getattr(h, k) for h in hist])
               for k in ('position', 'velocity', 'acceleration'))
    assert np.ptp([h.tau for h in hist]) > 5.0           # tau really changed in this run
    dt = dts[1:, None]
    assert np.abs((p[1:] - p[:-1]) / dt - (v[1:] + v[:-1]) / 2).max() < 0.01
    assert np.abs((v[1:] - v[:-1]) / dt - (a[1:] + a[:-1]) / 2).max() < 0.1


def test_otsa_equals_noa_without_tracking_error(otsa, noa):
    a = fly(otsa, START, GOAL)
    b = fly(noa, START, GOAL)
    assert len(a) == len(b)
    assert_allclose([h.position for h in a], [h.position for h in b], atol=1e-12)
    assert all(h.error == 0.0 for h in a)


def test_error_slows_the_phase_and_tau_recovers(otsa, noa):
    push = np.array([0.3, -0.2, 0.0])

    def offset(t):
        return push if 2.0 <= t < 4.0 else ZERO
    a = fly(otsa, START, GOAL, offset=offset)
    b = fly(noa, START, GOAL, offset=offset)
    tau_a = {round(h.time, 2): h.tau for h in a}
    s_a = {round(h.time, 2): h.s for h in a}
    s_b = {round(h.time, 2): h.s for h in b}
    assert tau_a[3.99] > tau_a[1.99] + 3.0          # tau grew while the error lasted
    assert s_a[3.99] > s_b[3.99]                    # OTSA's phase is behind NOA's
    assert all(h.tau == pytest.approx(9.66) for h in b)
    assert a[-1].tau < 9.7                          # and tau came back once it ended
    assert a[-1].outcome is Outcome.DONE and a[-1].time > b[-1].time


def test_error_filter_low_pass_form_settles_at_the_error():
    # Eq. 23 as the low-pass filter the text describes, seen through the scaling law
    # OTSA runs: a constant 0.2 m tracking error at the paper's start distance. The
    # printed minus sign would instead give a sequence alternating in sign that
    # settles near 0.01 x the error, so OTSA would behave as NOA.
    scaling = TemporalScaling(4.83, math.sqrt(3), 10.0, 150.0, 0.98, 1.732, 8.0, 100.0)
    distance = float(np.linalg.norm(GOAL - START))
    assert scaling.reset(distance) == pytest.approx(9.66, abs=1e-3)   # the paper's tau
    errors, taus = [], []
    for _ in range(1000):                                # 10 s of 10 ms ticks
        taus.append(scaling.update(0.01, distance, 0.0, 0.2))
        errors.append(scaling.error)
    assert all(0.0 <= a <= b <= 0.2 for a, b in zip(errors, errors[1:]))  # rises, never rings
    # first order with time constant 1 / ((1 - alpha_e) rate_hz) = 0.5 s: 63 % at 0.5 s
    assert errors[49] == pytest.approx(0.2 * (1 - math.exp(-1)), rel=0.02)
    assert errors[-1] == pytest.approx(0.2, rel=1e-6)
    assert taus[-1] == pytest.approx(9.66 + 150.0 * 0.2 ** 2, abs=1e-3)  # eq. 22: + k_c e^2


def test_error_filter_does_not_depend_on_tick_length():
    a = TemporalScaling(4.83, math.sqrt(3), 10.0, 150.0, 0.98, 1.732, 8.0, 100.0)
    b = TemporalScaling(4.83, math.sqrt(3), 10.0, 150.0, 0.98, 1.732, 8.0, 100.0)
    a.reset(3.0), b.reset(3.0)
    for _ in range(100):
        a.update(0.01, 3.0, 0.0, 0.2)
    for _ in range(25):
        b.update(0.04, 3.0, 0.0, 0.2)
    assert a.error == pytest.approx(b.error, rel=1e-12)


def test_late_tick_integrates_the_real_elapsed_time(otsa):
    fly(otsa, START, GOAL, max_steps=100)
    ref = otsa.reference
    otsa.start(START, GOAL)
    for _ in range(10):                      # 10 x 0.1 s instead of 100 x 0.01 s
        otsa.step(0.1, otsa.reference, GOAL, ZERO)
    assert otsa.time == pytest.approx(1.0)
    assert np.linalg.norm(otsa.reference - ref) < 1e-3


def test_a_long_gap_integrates_at_most_max_step_and_the_maneuver_pauses():
    p = LandingPlanner(PlannerParams(max_step=0.1))
    p.start(START, GOAL)
    for _ in range(300):
        last = p.step(DT, p.reference, GOAL, ZERO)
    late = p.step(5.0, p.reference, GOAL, ZERO)              # a 5 s stall: 0.1 s of it flown
    assert late.integrated == pytest.approx(0.1) and late.time == pytest.approx(3.1)
    speed = max(np.linalg.norm(last.velocity), np.linalg.norm(late.velocity))
    assert np.linalg.norm(late.position - last.position) <= speed * 0.1 + 1e-6
    assert np.all(np.isfinite(late.acceleration))
    while p.running:                                         # and it still lands
        out = p.step(DT, p.reference, GOAL, ZERO)
    assert out.outcome is Outcome.DONE and np.linalg.norm(out.position - GOAL) < 0.01
    slow = LandingPlanner(PlannerParams(rate_hz=5.0, max_step=0.1))
    slow.start(START, GOAL)
    assert slow.max_step == pytest.approx(0.2)               # never less than one period
    assert slow.step(0.2, START, GOAL, ZERO).integrated == pytest.approx(0.2)


def test_distance_bounds_keep_tau_finite_when_pad_is_under_the_vehicle(otsa):
    hist = fly(otsa, START, START)
    assert hist[0].tau == pytest.approx(TAU_MIN)  # tau_g_min = ||g_d - y0_d||: tau >= tau_d
    assert np.all(np.isfinite([h.position for h in hist]))
    assert np.linalg.norm(hist[-1].position - START) < 1e-6
    far = fly(otsa, START, START + [30.0, 0, -2], max_steps=1)
    assert far[0].tau == pytest.approx(8.0 / math.sqrt(3) * 4.83, rel=1e-4)


@pytest.mark.parametrize('speed', [0.2, 0.4])
def test_moving_goal_final_setpoint_matches_position_and_velocity(otsa, speed):
    goal_vel = np.array([0.0, speed, 0.0])
    hist = fly(otsa, START, np.array([-1.0, 0.0, 0.0]), goal_vel)
    last = hist[-1]
    pad = np.array([-1.0, 0.0, 0.0]) + goal_vel * last.time
    assert last.outcome is Outcome.DONE
    assert np.linalg.norm(last.position - pad) <= 0.02
    assert np.linalg.norm(last.velocity - goal_vel) <= 0.02


def test_goal_component_changing_sign_stays_bounded(otsa):
    # The pad crosses under the start in x: g - y0 changes sign on that axis.
    goal_vel = np.array([0.3, 0.0, 0.0])
    hist = fly(otsa, START, np.array([-1.0, 1.0, 0.0]), goal_vel)
    pad = np.array([-1.0, 1.0, 0.0]) + goal_vel * hist[-1].time
    assert pad[0] > START[0]
    assert np.linalg.norm(hist[-1].position - pad) < 0.03
    speeds = [np.linalg.norm(h.velocity) for h in hist]
    assert max(speeds) < 1.5


def test_outputs_stay_finite_ten_tau_past_the_end(otsa):
    otsa.start(START, GOAL)
    n = int(11 * 9.66 / DT)
    for _ in range(n):
        out = otsa.step(DT, otsa.reference, GOAL, ZERO)
        assert math.isfinite(out.s) and math.isfinite(out.tau)
    assert out.outcome is Outcome.DONE and out.s < 1e-20
    for v in (out.position, out.velocity, out.acceleration):
        assert np.all(np.isfinite(v))
    assert np.linalg.norm(out.position - GOAL) < 1e-6


def test_ceiling_ends_a_maneuver_whose_error_never_falls():
    p = LandingPlanner(PlannerParams(tau_max=40.0, duration_max=1000.0))
    hist = fly(p, START, GOAL, offset=lambda t: np.array([0.8, 0.0, 0.0]))
    assert hist[-1].outcome is Outcome.CEILING and hist[-1].tau > 40.0
    assert all(h.outcome is Outcome.RUNNING for h in hist[:-1])
    q = LandingPlanner(PlannerParams(tau_max=1e5, duration_max=20.0))
    hist = fly(q, START, GOAL, offset=lambda t: np.array([0.8, 0.0, 0.0]))
    assert hist[-1].outcome is Outcome.CEILING and hist[-1].time > 20.0
    assert not q.running
    out = q.step(DT, q.reference, GOAL, ZERO)     # still steps, outcome sticks
    assert out.outcome is Outcome.CEILING


def test_yaw_holds_or_turns_to_the_pad():
    hold = LandingPlanner()
    hold.start(START, GOAL, yaw=0.5)
    assert hold.step(DT, START, GOAL, ZERO, goal_yaw=2.0).yaw == 0.5
    pad = LandingPlanner(PlannerParams(yaw_mode='pad'))
    hist = []
    pad.start(START, GOAL, yaw=3.0)
    while pad.running:
        hist.append(pad.step(DT, pad.reference, GOAL, ZERO, goal_yaw=-3.0))
    yaws = np.unwrap([h.yaw for h in hist])
    assert yaws[0] == pytest.approx(3.0, abs=0.01)
    assert math.cos(hist[-1].yaw + 3.0) == pytest.approx(1.0)
    assert np.max(np.abs(np.diff(yaws))) < 0.01          # smooth, the short way round
    assert np.all(np.diff(yaws) >= 0)


@pytest.mark.parametrize('args, match', [
    ((0.0, START, GOAL, ZERO), r'dt = 0.0 s is out of range: allowed a finite dt > 0'),
    ((math.inf, START, GOAL, ZERO), r'dt = inf s is out of range'),
    ((math.nan, START, GOAL, ZERO), r'dt = nan s'),
    ((DT, [0, math.nan, 2], GOAL, ZERO), r'measured_position = .* expected 3 finite'),
    ((DT, START, [1, 2], ZERO), r'goal = \[1, 2\] is invalid'),
    ((DT, START, GOAL, [0, 0, math.inf]), r'goal_velocity = .* expected 3 finite'),
    ((DT, START, GOAL, 'abc'), r'goal_velocity'),
])
def test_step_validation(otsa, args, match):
    otsa.start(START, GOAL)
    with pytest.raises(ValueError, match=match):
        otsa.step(*args)


def test_start_validation_and_step_before_start():
    p = LandingPlanner()
    with pytest.raises(RuntimeError, match='before start'):
        p.step(DT, START, GOAL, ZERO)
    with pytest.raises(ValueError, match='y0 = '):
        p.start([0, 0], GOAL)
    with pytest.raises(ValueError, match='yaw = nan'):
        p.start(START, GOAL, yaw=math.nan)


def test_core_imports_no_ros():
    import subprocess
    code = ('import sys, dmp_otsa_ros.core.planner, dmp_otsa_ros.core.frames, '
            'dmp_otsa_ros.core.trajectory; '
            'bad = [m for m in sys.modules if m.split(".")[0] in ("rclpy", "pymavlink") '
            'or "_msgs" in m]; print(bad); sys.exit(1 if bad else 0)')
    assert subprocess.run([sys.executable, '-c', code]).returncode == 0


coords = st.floats(-5.0, 5.0)
vec = st.tuples(coords, coords, st.floats(0.0, 3.0)).map(np.array)


@settings(max_examples=25, deadline=None)
@given(start=vec, goal=vec, push=st.tuples(st.floats(-1, 1), st.floats(-1, 1),
                                           st.floats(-1, 1)).map(np.array),
       mode=st.sampled_from(['otsa', 'noa']))
def test_property_lands_finitely_for_any_start_goal_and_error(start, goal, push, mode):
    # Errors up to 1.7 m: OTSA may end at its ceiling, NOA (no error term) never does.
    p = LandingPlanner(PlannerParams(mode=mode))
    hist = fly(p, start, goal, offset=lambda t: push if 1.0 < t < 2.0 else ZERO)
    last = hist[-1]
    assert last.outcome is Outcome.DONE or (mode == 'otsa' and last.outcome is Outcome.CEILING)
    arr = np.array([np.r_[h.position, h.velocity, h.acceleration, h.tau, h.s] for h in hist])
    assert np.all(np.isfinite(arr))
    assert np.all(arr[:, 9] >= TAU_MIN - 1e-9)                # tau never below tau_d


moderate = st.floats(-0.25, 0.25)


@settings(max_examples=25, deadline=None)
@example(start=np.array([-5.0, -5.0, 3.0]), goal=np.array([5.0, 5.0, 0.0]),
         push=np.array([0.25, 0.25, 0.25]), mode='otsa')    # the slowest case: tau ~ 43 s
@given(start=vec, goal=vec, push=st.tuples(moderate, moderate, moderate).map(np.array),
       mode=st.sampled_from(['otsa', 'noa']))
def test_property_lands_on_the_goal_after_a_moderate_error(start, goal, push, mode):
    # A 1 s error of at most 0.43 m filters to e_t < 0.38 m, so k_c e_t^2 < 22 s: tau
    # stays below 45 s, under tau_max = 60 s, and every maneuver must end DONE on the
    # goal (the ceiling itself: test_ceiling_ends_a_maneuver_whose_error_never_falls).
    p = LandingPlanner(PlannerParams(mode=mode))
    hist = fly(p, start, goal, offset=lambda t: push if 1.0 < t < 2.0 else ZERO)
    assert hist[-1].outcome is Outcome.DONE
    assert max(h.tau for h in hist) < 45.0
    assert np.linalg.norm(hist[-1].position - goal) < 0.02 + 0.01 * np.linalg.norm(goal - start)


def test_rollout_starts_at_the_setpoint_ends_at_the_goal_and_leaves_the_planner_alone():
    p = LandingPlanner(PlannerParams())
    goal = np.array([1.0, -1.0, 0.1])
    p.start(np.array([0.0, 0.0, 1.5]), goal)
    for _ in range(60):                        # some way in, with a tracking error
        p.step(0.01, p.reference + [0.05, 0.0, 0.0], goal, np.zeros(3))
    state = (p.s, p.tau, p.tau_g, p.error, p.time, p.reference.tolist(), p.outcome)
    path, yaws = p.rollout(goal, np.zeros(3), step=0.01)
    assert state == (p.s, p.tau, p.tau_g, p.error, p.time, p.reference.tolist(), p.outcome)
    assert np.array_equal(path[0], p.reference)
    assert np.linalg.norm(path[-1] - goal) < 0.005
    assert yaws.shape == (len(path),)
    # undisturbed flight at the planner's own rate is the rollout, point for point
    flown = [p.reference]
    while p.outcome is Outcome.RUNNING:
        p.step(0.01, p.reference, goal, np.zeros(3))
        flown.append(p.reference)
    assert len(flown) == len(path)
    assert np.allclose(np.array(flown), path, atol=1e-12)


def test_rollout_follows_a_moving_goal_and_refuses_a_bad_step():
    p = LandingPlanner(PlannerParams())
    with pytest.raises(RuntimeError):
        p.rollout(np.zeros(3), np.zeros(3))
    goal, gv = np.array([1.0, 0.0, 0.1]), np.array([0.3, 0.0, 0.0])
    p.start(np.array([0.0, 0.0, 1.5]), goal, gv)
    path, _ = p.rollout(goal, gv, step=0.02)
    duration = 0.02 * (len(path) - 1)
    assert np.linalg.norm(path[-1] - (goal + gv * duration)) < 0.05
    with pytest.raises(ValueError, match='step'):
        p.rollout(goal, gv, step=0.0)
