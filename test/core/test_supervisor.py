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


def test_a_step_the_planner_refuses_aborts(monkeypatch):
    sim = Sim().started()
    sim.step(5)

    def refuse(*args, **kwargs):
        raise ValueError('measured_position = [nan] is invalid')
    monkeypatch.setattr(sim.sup.planner, 'step', refuse)
    tick = sim.step()
    assert sim.sup.state is State.ABORTED and 'refused the step' in sim.sup.reason
    assert _is_hold(tick.command)


def _stall(sim, seconds):
    """Return the executor stalls: the overdue tick runs before the queued messages."""
    sim.t += seconds
    tick = sim.sup.tick(sim.t)
    sim.events += tick.events
    sim.commands.append(tick.command)
    return tick


def test_a_stall_shorter_than_vehicle_timeout_does_not_abort_and_pauses_the_maneuver():
    """Hole 3: a 2 s stall with 5 s timeouts used to abort (the planner's MAX_DT = 1 s)."""
    sim = Sim(vehicle_timeout=5.0, goal_timeout=5.0).started()
    sim.step(60)
    before = sim.commands[-1]
    tick = _stall(sim, 2.0)
    assert tick.state is State.LANDING, sim.sup.reason
    speed = max(np.linalg.norm(before.velocity), np.linalg.norm(tick.command.velocity))
    max_step = sim.sup.planner.max_step
    assert np.linalg.norm(tick.command.position - before.position) <= speed * max_step + 1e-6
    assert sim.sup.late_steps == 1 and any('paused' in e for e in sim.events)
    assert sim.until(State.DONE)
    assert np.linalg.norm(sim.vehicle - PAD) < 0.05


def test_a_stall_longer_than_the_timeout_is_no_loss_but_a_source_that_stopped_is():
    sim = Sim(vehicle_timeout=0.5, goal_timeout=0.5).started()
    sim.step(30)
    for _ in range(3):                                  # the executor runs ticks first ...
        assert _stall(sim, 2.0).state is State.LANDING, sim.sup.reason
    sim.step(5)                                         # ... then the queued messages
    assert sim.sup.state is State.LANDING
    sim.send_vehicle = False                            # now the odometry really stops
    _stall(sim, 2.0)                                    # (and the machine stalls again)
    sim.step(30)                                        # 0.1 + 0.3 s of running time: not yet
    assert sim.sup.state is State.LANDING
    sim.step(20)                                        # past 0.5 s of running time: lost
    assert sim.sup.state is State.ABORTED and 'vehicle/odometry lost' in sim.sup.reason


def test_pad_jump_after_done_freezes_the_hold_instead_of_stepping_the_setpoint():
    """Hole 2: after DONE a 1.5 m jump of the pad estimate was a 1.5 m setpoint step."""
    sim = Sim(max_goal_jump=0.5).started()
    assert sim.until(State.DONE)
    sim.step(10)
    held = sim.commands[-1].position.copy()
    sim.pad0 = PAD + (1.5, 0.0, 0.0)
    sim.step(50)
    assert sim.sup.state is State.DONE
    after = sim.commands[-50:]
    assert all(_is_hold(c) and np.allclose(c.position, held, atol=1e-12) for c in after)
    assert sim.sup.goal_jumps == 1
    assert any(e.startswith('DONE: goal/odometry jumped 1.50 m') for e in sim.events)
    small = Sim(max_goal_jump=0.5).started()            # a move within the bound is followed
    assert small.until(State.DONE)
    small.pad0 = PAD + (0.05, 0.0, 0.0)
    small.step(5)
    assert np.allclose(small.commands[-1].position, small.pad0)


def test_pad_jumps_in_every_other_state():
    jump = np.array([2.0, 0.0, 0.0])
    idle = Sim()
    idle.send_vehicle = False                           # IDLE: no vehicle odometry
    idle.step(3)
    idle.pad0 = PAD + jump
    idle.step(3)
    assert idle.sup.state is State.IDLE and idle.sup.goal_jumps == 1
    assert all(c is None for c in idle.commands)
    waiting = Sim()
    waiting.step(3)
    waiting.pad0 = PAD + jump
    waiting.step(3)
    assert waiting.sup.state is State.WAITING and waiting.sup.goal_jumps == 1
    assert all(c is None for c in waiting.commands)
    waiting.sup.start(waiting.t)                        # the new estimate is the goal
    assert waiting.until(State.DONE)
    assert np.linalg.norm(waiting.vehicle - (PAD + jump)) < 0.05
    aborted = Sim(hold='above_pad', hold_height=1.0).started()
    aborted.step(50)
    aborted.sup.abort(aborted.t, 'test')
    aborted.step(10)
    aborted.pad0 = PAD + jump
    aborted.step(1500)
    assert aborted.sup.state is State.ABORTED and aborted.sup.goal_jumps == 1
    assert np.allclose(aborted.commands[-1].position, PAD + (0.0, 0.0, 1.0))  # old target
    frozen = Sim().started()                            # DONE, the hold already frozen
    assert frozen.until(State.DONE)
    frozen.send_goal = False
    frozen.step(40)
    held = frozen.commands[-1].position.copy()
    frozen.pad0, frozen.send_goal = PAD + jump, True
    frozen.step(20)
    assert all(np.allclose(c.position, held) for c in frozen.commands[-20:])


def test_clock_jumps_forward_pause_and_backward_never_step_the_setpoint():
    sim = Sim(vehicle_timeout=0.5, goal_timeout=0.5).started()
    sim.step(40)
    before = sim.commands[-1]
    tick = _stall(sim, 100.0)                           # sim time jumps 100 s forwards
    assert tick.state is State.LANDING
    speed = max(np.linalg.norm(before.velocity), np.linalg.norm(tick.command.velocity))
    step = np.linalg.norm(tick.command.position - before.position)
    assert step <= speed * sim.sup.planner.max_step + 1e-6     # 0.1 s of flight, not 100 s
    sim.step(3)                                         # the others' data on the new time
    assert sim.sup.state is State.LANDING
    assert sim.until(State.DONE)
    # DONE, the clock goes back 10 s: no running time passes, the hold does not move
    sim.step(5)
    held = sim.commands[-1].position.copy()
    _stall(sim, -10.0)
    _stall(sim, DT)
    sim.step(5)
    assert sim.sup.state is State.DONE
    assert all(np.allclose(c.position, held) for c in sim.commands[-7:])
    # ABORTED above_pad path: a clock jump back pauses it, one forwards advances it by
    # at most max_step, never jumps to its end
    up = Sim(hold='above_pad', hold_height=2.0, hold_speed=0.5).started()
    up.step(50)
    up.sup.abort(up.t, 'test')
    up.step(100)
    for jump in (-5.0, DT, 50.0, DT):
        a = up.commands[-1].position
        b = _stall(up, jump).command.position
        assert np.linalg.norm(b - a) <= 0.5 * up.sup.planner.max_step + 1e-9


def test_guided_false_stops_setpoints_and_a_released_hold_never_comes_back():
    sim = Sim().started()
    sim.step(30)
    sim.sup.on_guided(sim.t, False)
    assert sim.sup.state is State.ABORTED and 'vehicle/guided false' in sim.sup.reason
    sim.step(20)
    sim.sup.on_guided(sim.t, True)                      # the pilot gives it back
    sim.step(20)
    assert all(c is None for c in sim.commands[-40:])   # the old hold is not resumed
    ok, _ = sim.sup.start(sim.t)                        # a new maneuver publishes again
    assert ok and sim.step().command is not None
    done = Sim().started()
    assert done.until(State.DONE)
    done.sup.on_guided(done.t, False)                   # e.g. the bridge's LAND after DONE
    done.step(10)
    done.sup.on_guided(done.t, True)
    done.step(10)
    assert done.sup.state is State.DONE and all(c is None for c in done.commands[-20:])
    assert any('hold released' in e for e in done.events)
    mode = Sim().started()
    assert mode.until(State.DONE)
    mode.sup.on_mode(mode.t, 'LOITER')
    mode.step(5)
    mode.sup.on_mode(mode.t, 'GUIDED')
    mode.step(5)
    assert all(c is None for c in mode.commands[-10:])


def test_guided_false_with_abort_on_mode_change_off_gates_but_does_not_abort():
    sim = Sim(abort_on_mode_change=False).started()
    sim.step(30)
    sim.sup.on_guided(sim.t, False)
    sim.step(10)
    assert sim.sup.state is State.LANDING and all(c is None for c in sim.commands[-10:])
    sim.sup.on_guided(sim.t, True)
    assert sim.step().command is not None
    assert sim.until(State.DONE)


def test_out_of_order_stamps_are_dropped_unless_the_last_message_is_stale():
    sup = Supervisor(FAST, SupervisorParams(vehicle_timeout=0.2))
    sup.on_vehicle(10.0, Y0, np.zeros(3), 0.0, stamp=50.0)
    sup.on_vehicle(10.01, Y0 + 1.0, np.zeros(3), 0.0, stamp=49.9)     # older: dropped
    assert sup.dropped['vehicle/odometry'] == 1 and np.allclose(sup._vehicle[1], Y0)
    sup.on_vehicle(10.02, Y0 + 1.0, np.zeros(3), 0.0, stamp=49.8)
    assert sup.dropped['vehicle/odometry'] == 2
    assert len([e for e in sup.pop_events() if 'out of order' in e]) == 1   # one note
    sup.on_vehicle(10.03, Y0 + 2.0, np.zeros(3), 0.0, stamp=50.0)     # same stamp: taken
    assert np.allclose(sup._vehicle[1], Y0 + 2.0)
    for k in range(100):                                      # 1 s of ticks without odometry
        sup.tick(10.03 + 0.01 * (k + 1))
    sup.on_vehicle(11.04, Y0, np.zeros(3), 0.0, stamp=1.0)    # after the timeout: a restart
    assert np.allclose(sup._vehicle[1], Y0) and sup.dropped['vehicle/odometry'] == 2


@pytest.mark.parametrize('topic, position, velocity', [
    ('vehicle', (1e6, 0.0, 2.0), (0.0, 0.0, 0.0)),
    ('vehicle', (0.0, 0.0, 2.0), (0.0, 500.0, 0.0)),
    ('goal', (-1.0, 1.0, -2e4), (0.0, 0.0, 0.0)),
    ('goal', (-1.0, 1.0, 0.0), (1e3, 0.0, 0.0)),
])
def test_implausible_values_are_bad_input(topic, position, velocity):
    sim = Sim().started()
    sim.step(20)
    feed = sim.sup.on_vehicle if topic == 'vehicle' else sim.sup.on_goal
    feed(sim.t, position, velocity, 0.0)
    assert sim.sup.state is State.ABORTED and 'implausible' in sim.sup.reason
    tick = sim.step()
    assert np.max(np.abs(tick.command.position)) < 10.0          # the hold: where it was
    idle = Sim()
    feed = idle.sup.on_vehicle if topic == 'vehicle' else idle.sup.on_goal
    feed(idle.t, position, velocity, 0.0)
    assert (idle.sup._vehicle if topic == 'vehicle' else idle.sup._goal) is None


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
    radius = SupervisorParams(trigger='radius')
    message = sim.sup.configure(sim.sup.planner_params, radius, {'hold'})
    assert 'applied' in message and sim.sup.state is State.DONE   # not a trigger change
    message = sim.sup.configure(sim.sup.planner_params, radius, {'trigger'})
    assert 'applied' in message and sim.sup.state is State.IDLE
    sim.step(2)                                  # re-armed: the pad is within the radius
    assert sim.sup.state is State.LANDING
    waiting, landing = sim.events[-2:]
    assert waiting == 'IDLE -> WAITING: vehicle odometry and goal estimate are fresh'
    assert landing.startswith('WAITING -> LANDING: maneuver started from ')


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
