"""Supervisor: the planner node's state machine, stepped by hand without ROS."""

import numpy as np
import pytest

from dmp_otsa_ros.core.params import PlannerParams
from dmp_otsa_ros.core.supervisor import (SUPERVISOR_PARAM_SPECS, State, Supervisor,
                                          SupervisorParams)

DT = 0.01                      # s, the 100 Hz tick
Y0 = np.array([0.0, 0.0, 2.0])
PAD = np.array([-1.0, 1.0, 0.0])
FAST = PlannerParams(demo_duration=1.0)


class Sim:
    """A perfect-tracking vehicle, a pad, and a supervisor ticked every ``DT``."""

    def __init__(self, planner=FAST, pad=PAD, pad_velocity=(0.0, 0.0, 0.0), **params):
        self.sup = Supervisor(planner, SupervisorParams(**params))
        self.t = 100.0
        self.vehicle = Y0.copy()
        self.pad0, self.pad_velocity = np.array(pad, float), np.array(pad_velocity, float)
        self.send_vehicle = self.send_goal = True
        self.commands, self.events = [], []
        self.reported = None        # the vehicle position last sent to the supervisor

    def pad(self):
        return self.pad0 + self.pad_velocity * (self.t - 100.0)

    def step(self, n=1, dt=DT):
        for _ in range(n):
            self.t += dt
            if self.send_vehicle:
                self.sup.on_vehicle(self.t, self.vehicle, np.zeros(3), 0.25)
                self.reported = self.vehicle.copy()
            if self.send_goal:
                self.sup.on_goal(self.t, self.pad(), self.pad_velocity, 0.0)
            tick = self.sup.tick(self.t)
            self.events += tick.events
            self.commands.append(tick.command)
            if tick.command is not None:
                self.vehicle = tick.command.position.copy()
        return tick

    def until(self, state, limit=3000):
        for _ in range(limit):
            if self.step().state is state:
                return True
        return False

    def started(self):
        self.step(2)
        assert self.sup.state is State.WAITING
        ok, message = self.sup.start(self.t)
        assert ok, message
        return self


def _is_hold(c):
    return np.allclose(c.velocity, 0.0) and np.allclose(c.acceleration, 0.0)


def test_idle_waiting_landing_done_within_5cm_then_hold_at_the_pad():
    sim = Sim()
    assert sim.sup.tick(sim.t).state is State.IDLE
    ok, message = sim.sup.start(sim.t)
    assert not ok and 'no vehicle/odometry' in message
    sim.started()
    assert sim.until(State.DONE)
    assert np.linalg.norm(sim.vehicle - PAD) < 0.05
    sim.step(50)
    assert all(c is not None for c in sim.commands[-50:])        # the final hold goes on
    assert np.allclose(sim.commands[-1].position, PAD)
    assert sim.commands[-1].yaw == pytest.approx(0.25)          # yaw held from the start
    assert [e.split(':')[0] for e in sim.events] == [
        'IDLE -> WAITING', 'WAITING -> LANDING', 'LANDING -> DONE']


def test_done_hold_follows_a_moving_pad_and_freezes_when_it_is_lost():
    sim = Sim(pad=(-1.0, -0.5, 0.0), pad_velocity=(0.0, 0.3, 0.0)).started()
    assert sim.until(State.DONE)
    assert np.linalg.norm(sim.vehicle - sim.pad()) < 0.05
    sim.step(20)
    assert np.allclose(sim.commands[-1].velocity, (0.0, 0.3, 0.0))
    assert np.allclose(sim.commands[-1].position, sim.pad(), atol=1e-9)
    sim.send_goal = False
    sim.step(40)
    assert _is_hold(sim.commands[-1])
    assert np.allclose(sim.commands[-1].position, sim.commands[-2].position)


def test_start_refused_while_landing_and_when_not_guided():
    sim = Sim().started()
    sim.step()
    ok, message = sim.sup.start(sim.t)
    assert not ok and 'already running' in message
    other = Sim()
    other.step(2)
    other.sup.on_mode(other.t, 'loiter')
    ok, message = other.sup.start(other.t)
    assert not ok and 'LOITER' in message


def test_abort_mid_flight_holds_at_the_vehicle_position_on_the_next_tick():
    sim = Sim().started()
    sim.step(60)
    here = sim.reported
    ok, _ = sim.sup.abort(sim.t, 'test')
    assert ok and sim.sup.state is State.ABORTED
    tick = sim.step()
    assert tick.state is State.ABORTED and _is_hold(tick.command)
    assert np.allclose(tick.command.position, here)
    sim.step(30)
    assert all(_is_hold(c) and np.allclose(c.position, here) for c in sim.commands[-30:])


def test_abort_above_pad_climbs_on_a_smooth_path_without_a_jump():
    sim = Sim(hold='above_pad', hold_height=1.5, hold_speed=0.5).started()
    sim.step(80)
    here = sim.reported
    sim.sup.abort(sim.t, 'test')
    sim.step(800)
    path = [c for c in sim.commands[-800:]]
    assert np.linalg.norm(path[0].position - here) < 1e-3        # starts where the vehicle is
    speeds = [np.linalg.norm(c.velocity) for c in path]
    assert max(speeds) <= 0.5 + 1e-9 and max(speeds) > 0.4
    steps = [np.linalg.norm(b.position - a.position) for a, b in zip(path, path[1:])]
    assert max(steps) <= 0.5 * DT + 1e-9
    assert np.allclose(path[-1].position, PAD + (0.0, 0.0, 1.5))
    assert _is_hold(path[-1])


def test_abort_while_waiting_disarms_the_trigger_and_commands_nothing():
    sim = Sim(trigger='radius', trigger_radius=0.5, pad=(2.0, 0.0, 0.0),
              pad_velocity=(-1.0, 0.0, 0.0))
    sim.step(2)
    ok, message = sim.sup.abort(sim.t)
    assert ok and 'nothing was commanded' in message
    sim.step(300)                                # the pad passes under the vehicle
    assert sim.sup.state is State.ABORTED and all(c is None for c in sim.commands)


def test_radius_trigger_starts_only_within_the_radius():
    sim = Sim(trigger='radius', trigger_radius=1.0, pad=(-0.5, -3.0, 0.0),
              pad_velocity=(0.0, 1.0, 0.0))
    sim.step(100)
    assert sim.sup.state is State.WAITING
    assert sim.until(State.LANDING)
    distance = np.hypot(*(sim.pad() - Y0)[:2])
    assert 0.95 < distance <= 1.0 + 0.02


def test_lost_vehicle_or_goal_data_abort_but_a_single_late_tick_does_not():
    sim = Sim(vehicle_timeout=0.1, goal_timeout=0.1).started()
    sim.step(10)
    sim.step(1, dt=0.15)            # one stalled tick: the data are 0.15 s old, once
    assert sim.sup.state is State.LANDING
    sim.send_goal = False
    sim.step(15)
    assert sim.sup.state is State.ABORTED and 'goal/odometry lost' in sim.sup.reason
    again = Sim(vehicle_timeout=0.1).started()
    again.send_vehicle = False
    again.step(15)
    assert again.sup.state is State.ABORTED and 'vehicle/odometry lost' in again.sup.reason


def test_non_finite_input_aborts_while_landing_and_is_ignored_otherwise():
    sim = Sim()
    sim.step(2)
    sim.sup.on_vehicle(sim.t, (np.nan, 0.0, 0.0), np.zeros(3), 0.0)
    assert sim.sup.state is State.WAITING
    sim.sup.start(sim.t)
    sim.step(5)
    sim.sup.on_goal(sim.t, PAD, (0.0, np.inf, 0.0), 0.0)
    assert sim.sup.state is State.ABORTED and 'not finite' in sim.sup.reason


def test_goal_jump_while_landing_aborts():
    sim = Sim(max_goal_jump=0.3).started()
    sim.step(20)
    sim.pad0 = PAD + (0.5, 0.0, 0.0)
    sim.step()
    assert sim.sup.state is State.ABORTED and 'jumped' in sim.sup.reason


def test_pilot_take_over_aborts_unless_ignored():
    sim = Sim().started()
    sim.step(5)
    sim.sup.on_mode(sim.t, 'GUIDED')
    assert sim.sup.state is State.LANDING
    sim.sup.on_mode(sim.t, 'LOITER')
    assert sim.sup.state is State.ABORTED and 'pilot take-over' in sim.sup.reason
    bridge = Sim()
    bridge.step(2)
    bridge.sup.on_guided(bridge.t, False)
    ok, message = bridge.sup.start(bridge.t)
    assert not ok and 'vehicle/guided false' in message
    bridge.sup.on_guided(bridge.t, True)
    bridge.started()
    bridge.sup.on_guided(bridge.t, False)
    assert bridge.sup.state is State.ABORTED and 'forwarding' in bridge.sup.reason
    ignored = Sim(abort_on_mode_change=False).started()
    ignored.sup.on_mode(ignored.t, 'LOITER')
    assert ignored.until(State.DONE)


def test_ceiling_aborts():
    sim = Sim(planner=PlannerParams(demo_duration=1.0, duration_max=0.5)).started()
    assert sim.until(State.ABORTED, 200)
    assert sim.sup.reason.startswith('ceiling')


def test_a_step_the_planner_refuses_aborts():
    sim = Sim(vehicle_timeout=5.0, goal_timeout=5.0).started()
    sim.step(5)
    sim.step(1, dt=1.5)                          # longer than the planner's MAX_DT
    assert sim.sup.state is State.ABORTED and 'refused the step' in sim.sup.reason


def test_a_paused_clock_repeats_and_a_clock_going_back_aborts():
    sim = Sim().started()
    sim.step(10)
    s = sim.sup.planner.s
    tick = sim.step(1, dt=0.0)
    assert tick.state is State.LANDING and sim.sup.planner.s == s
    assert np.array_equal(tick.command.position, sim.commands[-2].position)
    sim.step(1, dt=-0.5)
    assert sim.sup.state is State.ABORTED and 'clock went back' in sim.sup.reason


def test_late_and_irregular_ticks_do_not_change_the_maneuver_duration():
    regular = Sim().started()
    t0 = regular.t
    assert regular.until(State.DONE)
    duration = regular.t - t0
    jitter = Sim().started()
    rng = np.random.default_rng(5)
    t0 = jitter.t
    while jitter.sup.state is State.LANDING:
        jitter.step(1, dt=float(rng.choice([0.005, 0.01, 0.01, 0.03])))
    assert jitter.sup.state is State.DONE
    assert abs((jitter.t - t0) - duration) < 0.05


def test_changes_while_landing_are_deferred_and_trigger_rearms_after_done():
    sim = Sim().started()
    sim.step(5)
    message = sim.sup.configure(FAST.replace(k_c=42.0), SupervisorParams(), {'k_c'})
    assert 'deferred' in message and sim.sup.planner_params.k_c == 150.0
    assert sim.until(State.DONE)
    assert sim.sup.planner_params.k_c == 42.0
    message = sim.sup.configure(sim.sup.planner_params, SupervisorParams(trigger='radius'),
                                {'trigger'})
    assert 'applied' in message and sim.sup.state is State.IDLE
    sim.step(2)                                  # re-armed: the pad is within the radius
    assert sim.events[-2:] == ['IDLE -> WAITING: vehicle odometry and goal estimate are fresh',
                               sim.events[-1]] and 'WAITING -> LANDING' in sim.events[-1]


@pytest.mark.parametrize('name, value', [('trigger', 'maybe'), ('trigger_radius', 0.0),
                                         ('vehicle_timeout', -1.0), ('hold', 'land'),
                                         ('abort_on_mode_change', 'yes'), ('guided_mode', '')])
def test_params_out_of_range_are_refused_with_their_name(name, value):
    with pytest.raises(ValueError, match=name):
        SupervisorParams(**{name: value})


def test_param_specs_match_the_dataclass_defaults():
    defaults = SupervisorParams()
    for name, spec in SUPERVISOR_PARAM_SPECS.items():
        assert getattr(defaults, name) == spec.default
