"""DMP-OTSA-R (mode 'robust'): lag compensation, adaptation to transients, bounds."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from dmp_otsa_ros.core.params import PlannerParams
from dmp_otsa_ros.core.planner import LandingPlanner, Outcome
from dmp_otsa_ros.core.robust import LagCompensator, TransientError

DT = 0.01
START = np.array([0.0, 0.0, 2.0])
GOAL = np.array([-2.0, 2.0, 0.0])
ZERO = np.zeros(3)
NOMINAL = 9.66          # s: tau at the paper's start distance (the NOA duration)


def planner(mode, **changes):
    return LandingPlanner(PlannerParams(mode=mode, **changes))


def fly(p, lag=lambda t: ZERO, max_steps=30000):
    """
    Fly a vehicle that sits at the *setpoint* plus ``lag(t)`` (the autopilot's error).

    The setpoint is what the planner commands (y - c in mode 'robust'), so the
    compensation acts on this vehicle as it would on a real one.
    """
    p.start(START, GOAL, ZERO)
    hist, setpoint = [], START.copy()
    for _ in range(max_steps):
        if not p.running:
            break
        out = p.step(DT, setpoint + lag(p.time), GOAL, ZERO)
        setpoint = out.position
        hist.append(out)
    return hist


def test_without_error_robust_flies_the_noa_path():
    a, b = fly(planner('robust')), fly(planner('noa'))
    assert len(a) == len(b)
    assert_allclose([h.position for h in a], [h.position for h in b], atol=1e-12)
    assert a[-1].outcome is Outcome.DONE


def test_a_steady_lag_is_compensated_and_does_not_slow_the_phase():
    lag = np.array([0.3, -0.2, 0.0])          # the autopilot's steady error in wind
    robust = fly(planner('robust'), lambda t: lag)
    otsa = fly(planner('otsa'), lambda t: lag)
    noa = fly(planner('noa'), lambda t: lag)

    def miss(hist):             # where this vehicle ends, horizontally from the goal (m)
        return np.linalg.norm((hist[-1].position + lag - GOAL)[:2])
    # robust: the compensation takes the lag over (c -> lag, the residual -> 0) ...
    assert robust[-1].outcome is Outcome.DONE
    assert robust[-1].residual < 0.05 and miss(robust) < 0.05
    assert np.linalg.norm(robust[-1].position[:2] - (GOAL[:2] - lag[:2])) < 0.05
    # ... while NOA and OTSA land the whole lag (0.36 m) off; OTSA takes longer for it
    assert miss(noa) > 0.3 and miss(otsa) > 0.3
    assert otsa[-1].time > robust[-1].time or otsa[-1].outcome is Outcome.CEILING


def test_a_push_slows_the_phase_like_otsa():
    push = np.array([0.3, -0.2, 0.0])

    def lag(t):
        return push if 2.0 <= t < 4.0 else ZERO
    robust = fly(planner('robust'), lag)
    noa = fly(planner('noa'), lag)
    tau = {round(h.time, 2): h.tau for h in robust}
    assert tau[2.5] > tau[1.99] + 1.5            # slowed at the push's onset
    assert robust[-1].time > noa[-1].time + 0.5
    assert robust[-1].outcome is Outcome.DONE
    assert tau[round(robust[-1].time, 2)] < 12.0    # and tau recovered


def test_compensation_is_horizontal_and_bounded():
    p = planner('robust', lag_max=0.2)
    lag = np.array([0.4, 0.0, 0.3])           # more than lag_max, and vertical
    p.start(START, GOAL, ZERO)
    setpoint, offsets = START.copy(), []
    while p.running:
        out = p.step(DT, setpoint + lag, GOAL, ZERO)
        setpoint = out.position
        offsets.append(np.linalg.norm(p.lag[:2]))
        assert p.lag[2] == 0.0
        assert out.position[2] == p.reference[2]      # z is never shifted
        assert_allclose(out.position[:2], p.reference[:2] - p.lag[:2], atol=1e-12)
    assert max(offsets) == pytest.approx(0.2)       # reached, never exceeded


def test_tau_growth_is_bounded_so_the_maneuver_is():
    # a transient that never settles (a 0.45 m shake at 0.5 Hz) would keep OTSA slow
    def lag(t):
        return np.array([0.45 * math.sin(math.pi * t), 0.0, 0.0])
    p = planner('robust', lag_gain=0.0, lag_max=0.0)
    hist = fly(p, lag)
    assert hist[-1].outcome is Outcome.DONE
    assert max(h.tau for h in hist) <= 3.0 * NOMINAL + 1e-6
    assert hist[-1].time <= 3.0 * NOMINAL


def test_a_residual_above_max_residual_ends_the_maneuver_off_track():
    def lag(t):
        return np.array([0.0, 1.5 * min(1.0, max(0.0, t - 2.0)), 0.0])
    p = planner('robust', lag_max=0.0, lag_gain=0.0)
    hist = fly(p, lag)
    assert hist[-1].outcome is Outcome.OFF_TRACK and not p.running
    assert hist[-1].residual > 1.0 >= hist[-2].residual
    assert all(h.outcome is Outcome.RUNNING for h in hist[:-1])
    # the paper's OTSA has no such rule (its tau ceiling ends it instead)
    assert all(h.outcome is not Outcome.OFF_TRACK for h in fly(planner('otsa'), lag))


def test_lag_compensator_pi_and_anti_windup():
    c = LagCompensator(lag_time=2.0, lag_gain=1.0, lag_max=0.5, lag_error_max=0.3)
    c.integrate(1.0, 0.2, 0.0)
    assert c.b == pytest.approx([0.1, 0.0])
    assert c.offset(0.2, 0.0) == pytest.approx((0.3, 0.0))
    c.integrate(1.0, 0.0, 0.4)                 # above lag_error_max: a push, not integrated
    assert c.b == pytest.approx([0.1, 0.0])
    assert math.hypot(*c.offset(0.0, 0.6)) == pytest.approx(0.5)    # clamped to lag_max
    c.reset()
    assert c.b == [0.0, 0.0]


def test_transient_error_is_the_residual_less_its_low_pass():
    t = TransientError(transient_time=1.0)
    assert t.update(0.01, 0.3, 0.0, 0.0) == pytest.approx(0.3, rel=0.02)   # a step: all of it
    for _ in range(1000):                      # 10 s of the same residual: none of it
        e = t.update(0.01, 0.3, 0.0, 0.0)
    assert e < 1e-4
    t.reset()
    assert t.r_bar == [0.0, 0.0, 0.0]


def test_the_paper_otsa_is_unchanged_by_the_new_parameters():
    lag = np.array([0.2, 0.0, 0.0])
    a = fly(planner('otsa'), lambda t: lag)
    b = fly(planner('otsa', lag_time=0.5, lag_gain=3.0, tau_growth_max=1.0, max_residual=0.1,
                    transient_time=0.2), lambda t: lag)
    assert_allclose([h.position for h in a], [h.position for h in b], atol=0.0)
    assert [h.tau for h in a] == [h.tau for h in b]


def test_the_plan_path_starts_at_the_compensated_setpoint():
    p = planner('robust')
    hist = fly(p, lambda t: np.array([0.3, 0.0, 0.0]), max_steps=300)
    positions, _ = p.rollout(GOAL, ZERO)
    assert_allclose(positions[0], hist[-1].position, atol=1e-12)
    # with the vehicle on its reference, the rest of the plan keeps the integral part b
    b = np.array([*p._lag.b, 0.0])
    assert np.linalg.norm(positions[-1] - (GOAL - b)) < 0.03
