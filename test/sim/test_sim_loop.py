"""
The ROS-free runner flies the planner node's own loop: Supervisor, trigger, end rules.

(The ROS graph against this runner, same scenario and seed: test/ros/test_sim_graph.py.)
"""

import dataclasses
import math
import os

import numpy as np
import pytest

from dmp_otsa_ros.sim.loop import ABORT_SETTLE, RunOutcome
from dmp_otsa_ros.sim.pad import MeasurementNoise
from dmp_otsa_ros.sim.runner import run_scenario
from dmp_otsa_ros.sim.scenario import load_scenario, scenario_dir, scenario_from_mapping


def _load(stem):
    return load_scenario(os.path.join(scenario_dir(), stem + '.yaml'))


def test_the_horizontal_trigger_is_the_supervisors_radius():
    # ve_moving: pad_within 1.5 m. The runner leaves it to the Supervisor (trigger:
    # radius), as landing_sim does: the maneuver starts at the first tick the pad is
    # within 1.5 m horizontally (the vehicle hovers 1.5 m above it, so 3-D it is not).
    sc = _load('ve_moving')
    r = run_scenario(sc, 'otsa')
    assert r.outcome is RunOutcome.DONE and r.landed
    pad, vehicle = r.series['pad'][0], r.series['position'][0]
    speed = float(np.linalg.norm(r.series['pad_velocity'][0]))
    horizontal = math.hypot(*(pad - vehicle)[:2])
    assert sc.trigger.distance - 2 * speed * 0.01 < horizontal <= sc.trigger.distance
    assert np.linalg.norm(pad - vehicle) > sc.trigger.distance
    assert r.wait_s > 1.0


def test_the_planner_ceiling_is_the_ceiling_outcome_and_the_vehicle_is_held():
    # vd_pull with its former stand-in: a constant 20 N for 2 s, beyond the 8.5 N the
    # 30 deg tilt limit resists, drags the vehicle away: OTSA's tau hits its ceiling
    sc = _load('vd_pull')
    push = scenario_from_mapping({'name': 'x', 'description': 'y',
                                  'vehicle': {'start': list(sc.vehicle_start)},
                                  'pad': {'start': list(sc.pad_start)},
                                  'disturbances': [{'type': 'impulse', 'force': [20.0, 0, 0],
                                                    'duration': 2.0, 'start_phase': 0.5}]})
    sc = dataclasses.replace(sc, disturbances=push.disturbances)
    r = run_scenario(sc, 'otsa', sc.seed, record=False)
    assert r.outcome is RunOutcome.CEILING and r.outcome == 'ceiling'
    assert r.reason.startswith('ceiling: tau = ') and r.max_tau_s > 60.0
    assert not r.landed and r.landed_on is None
    # the run flew the supervisor's hold for ABORT_SETTLE s after the abort
    assert r.sim_time_s - (r.wait_s + r.duration_s) == pytest.approx(ABORT_SETTLE, abs=0.02)
    assert r.metrics()['outcome'] == 'ceiling'


def test_with_tracker_the_planner_flies_on_the_filtered_sensor():
    sc = _load('ivb_impulse')
    noisy = dataclasses.replace(sc, measurement=MeasurementNoise(rate_hz=50.0,
                                                                 position_std=0.01))
    truth = run_scenario(noisy, 'otsa', record=False)
    tracked = run_scenario(noisy, 'otsa', record=False, tracker=True)
    assert truth.outcome is tracked.outcome is RunOutcome.DONE and tracked.landed
    assert tracked.final_error_m != truth.final_error_m          # the noise got in ...
    assert abs(tracked.final_error_m - truth.final_error_m) < 0.02   # ... filtered
    # a pad sensor that drops out for 1 s: the tracker times out, the planner loses the
    # goal and aborts (the true pad never drops out)
    lossy = dataclasses.replace(sc, measurement=MeasurementNoise(
        rate_hz=50.0, dropout_probability=0.05, dropout_duration=1.0))
    lost = run_scenario(lossy, 'otsa', record=False, tracker=True)
    assert lost.outcome is RunOutcome.ABORTED and 'goal/odometry lost' in lost.reason
    assert run_scenario(lossy, 'otsa', record=False).outcome is RunOutcome.DONE


def test_a_trigger_that_never_fires_aborts_after_its_timeout():
    sc = _load('ivc_moving_goal')
    sc = dataclasses.replace(sc, trigger=dataclasses.replace(sc.trigger, position=(5.0, 0, 0),
                                                             timeout=1.0))
    r = run_scenario(sc, 'otsa', record=False)
    assert r.outcome is RunOutcome.ABORTED and not r.landed
    assert r.reason == "trigger 'pad_reaches' did not fire within 1 s"
    assert r.sim_time_s == pytest.approx(1.0, abs=0.02)


def test_the_pad_reaches_trigger_waits_until_the_pad_is_there_not_just_near():
    # ivc_moving_goal: the pad moves +y at 0.4 m/s to [-1, 0, 0] (tolerance 2 cm). While
    # it still approaches, 2 cm short is not yet "reached"; at the point or just past it is.
    trig = _load('ivc_moving_goal').trigger
    vehicle, v = (0.0, 0.0, 2.0), (0.0, 0.4, 0.0)
    assert not trig.fired(7.45, (-1.0, -0.019, 0.0), vehicle, v)    # near, still coming
    assert trig.fired(7.5, (-1.0, 0.0, 0.0), vehicle, v)            # there
    assert trig.fired(7.55, (-1.0, 0.019, 0.0), vehicle, v)         # just past
    assert not trig.fired(7.6, (-1.0, 0.021, 0.0), vehicle, v)      # beyond the tolerance
    # the horizontal trigger is not judged here but by the supervisor (trigger: radius)
    within = dataclasses.replace(trig, type='pad_within', distance=5.0)
    assert not within.fired(0.0, (-1.0, 0.0, 0.0), vehicle, v)
    r = run_scenario(_load('ivc_moving_goal'), 'otsa', record=True)
    assert -1e-9 <= r.series['pad'][0, 1] <= 0.4 * 0.01 + 1e-9       # started at the point
