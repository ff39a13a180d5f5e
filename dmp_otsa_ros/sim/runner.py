"""
Closed-loop runs without ROS: the planner's Supervisor -> ArduPilot-like controller -> dynamics.

:func:`run_scenario` flies one scenario with one planner mode and seed, in the loop
``planner_node`` and ``dynamics_node`` fly over DDS (:mod:`.loop` describes it), with
function calls in place of topics. Every ``1 / rate_hz`` s of simulated time:

1. the vehicle's state and the pad's go to the
   :class:`~dmp_otsa_ros.core.supervisor.Supervisor` (``on_vehicle``, ``on_goal``):
   the true pad state by default (as in the paper's simulation: "the goal position
   and velocity are updated at every iteration"), or with ``tracker=True`` the
   estimate of :class:`~dmp_otsa_ros.core.tracking.GoalTracker` fed by the scenario's
   pad sensor, as ``goal_tracker_node`` makes it;
2. ``Supervisor.tick``; its setpoint goes to the controller as ``dynamics_node``
   takes it: the disturbance clock starts when the state turns LANDING, the phase
   starts the phase-triggered pushes, and at DONE the vehicle descends as
   ArduPilot's LAND mode would (``on_done: land``) from the last setpoint;
3. the world advances one tick (:meth:`~.world.SimWorld.tick`, physics at
   ``physics_hz``) and :class:`~.loop.RunRules` judges it: it calls
   ``Supervisor.start`` when the scenario's trigger holds and ends the run.

The figures (:meth:`RunResult.metrics`) are those of :mod:`.loop`, computed from the
same ground-truth and setpoint rows as the ROS graph's: ``final_error_m`` /
``final_error_xy_m`` (vehicle to pad centre when the maneuver ended),
``touchdown_error_m`` / ``touchdown_error_xy_m`` (at first contact), ``duration_s``,
``max_tracking_error_m`` (largest ``|y_s - y|`` between vehicle and setpoint),
``landed`` (touched down on the pad), ``outcome`` (a :class:`~.loop.RunOutcome`).
"""

from __future__ import annotations

import dataclasses
import math
import time as _time
from dataclasses import dataclass, field

import numpy as np

from ..core.supervisor import State, Supervisor, SupervisorParams
from ..core.tracking import GoalTracker, TrackerParams
from .controller import ArduCopterGains
from .loop import (RunOutcome, RunRules, landing_figures, maneuver_figures, maneuver_window,
                   truth_row)
from .quadrotor import QuadrotorParams
from .world import SimWorld

__all__ = ['RunResult', 'run_scenario']

#: goal_tracker_node's default publish_rate_hz (Hz): how often the estimate goes out.
TRACKER_RATE_HZ = 50.0


@dataclass
class RunResult:
    """Everything one closed-loop run produced."""

    scenario: str
    mode: str
    seed: int
    outcome: RunOutcome
    reason: str                      # why, in words
    landed: bool                     # touched down on the pad
    landed_on: str | None            # 'pad' | 'ground' | None (never touched down)
    final_error_m: float
    final_error_xy_m: float
    touchdown_error_m: float         # nan without a touchdown
    touchdown_error_xy_m: float
    touchdown_time_s: float          # after the maneuver start; nan without one
    duration_s: float                # maneuver start to end
    max_tracking_error_m: float
    max_tau_s: float
    wait_s: float                    # hover before the start
    sim_time_s: float                # simulated time, wait included
    wall_time_s: float
    windows: list = field(default_factory=list)   # impulse (start, end) after start (s)
    wind: list = field(default_factory=list)      # (v_mag m/s, phi_mean rad, F/mg)
    pad: tuple = ()                               # (length m, width m, yaw rad)
    series: dict = field(default_factory=dict)
    planner_outcome: str = ''                     # the planner's own outcome at the end
    nominal_s: float = math.nan      # the maneuver's duration without error, from its start

    @property
    def speedup(self) -> float:
        """Simulated seconds per wall-clock second."""
        return self.sim_time_s / self.wall_time_s if self.wall_time_s > 0 else math.inf

    def metrics(self) -> dict:
        """JSON-friendly summary (floats, bools, strings; nan as None)."""
        def num(x):
            return None if x is None or not math.isfinite(x) else round(float(x), 6)
        return {
            'scenario': self.scenario, 'mode': self.mode, 'seed': self.seed,
            'outcome': self.outcome.value, 'reason': self.reason, 'landed': self.landed,
            'landed_on': self.landed_on,
            'final_error_m': num(self.final_error_m),
            'final_error_xy_m': num(self.final_error_xy_m),
            'touchdown_error_m': num(self.touchdown_error_m),
            'touchdown_error_xy_m': num(self.touchdown_error_xy_m),
            'touchdown_time_s': num(self.touchdown_time_s),
            'duration_s': num(self.duration_s),
            'max_tracking_error_m': num(self.max_tracking_error_m),
            'max_tau_s': num(self.max_tau_s), 'wait_s': num(self.wait_s),
            'sim_time_s': num(self.sim_time_s), 'wall_time_s': num(self.wall_time_s),
            'windows': [[num(a), num(b)] for a, b in self.windows],
            'planner_outcome': self.planner_outcome, 'nominal_s': num(self.nominal_s),
        }


class _Recorder:
    """The time series of the maneuver for the figures (not for the metrics)."""

    def __init__(self, enabled: bool):
        self.enabled = enabled
        self.rows = {k: [] for k in ('t', 'position', 'velocity', 'sp_position', 'sp_velocity',
                                     's', 'tau', 'tau_g', 'error', 'pad', 'pad_velocity',
                                     'force', 'planning', 'reference', 'lag')}

    def add(self, t, world, planner, planning):
        if not self.enabled:
            return
        r, target = self.rows, world.controller
        r['t'].append(t)
        r['position'].append(world.quad._p[:])
        r['velocity'].append(world.quad._v[:])
        r['sp_position'].append(list(target.target_position))
        r['sp_velocity'].append(list(target.target_velocity))
        r['s'].append(planner.s)
        r['tau'].append(planner.tau)
        r['tau_g'].append(planner.tau_g)
        r['error'].append(planner.error)
        r['pad'].append(world.pad_position().tolist())
        r['pad_velocity'].append(world.pad_velocity().tolist())
        r['force'].append(list(world.external_force))
        r['planning'].append(planning)
        r['reference'].append(planner.reference.tolist() if planner.outcome is not None
                              else [math.nan] * 3)
        r['lag'].append(planner.lag.tolist())

    def arrays(self) -> dict:
        if not self.enabled:
            return {}
        return {k: np.array(v, dtype=float) for k, v in self.rows.items()}


class _TruePad:
    """The pad's true state to the supervisor every tick (the paper's simulation)."""

    def __init__(self, world):
        self.world = world

    def measure(self, now: float) -> None:
        pass

    def feed(self, now: float, supervisor: Supervisor) -> None:
        w = self.world
        supervisor.on_goal(now, w.pad_position(), w.pad_velocity(), w.pad.yaw, stamp=now)


class _TrackedPad:
    """
    The pad as the ROS graph sees it: sensor poses -> GoalTracker -> the supervisor.

    Poses at the scenario's measurement rate with its noise and dropouts (as
    dynamics_node publishes ``goal/pose``); the estimate predicted to now at
    :data:`TRACKER_RATE_HZ` (as goal_tracker_node publishes ``goal/odometry``).
    """

    def __init__(self, scenario, world, seed, params: TrackerParams | None = None):
        self.world = world
        self.sensor = scenario.make_sensor(world.pad, seed)
        self.tracker = GoalTracker(params if params is not None else TrackerParams())
        self.pose_period = 1.0 / scenario.measurement.rate_hz
        self.pose_due = world.time
        self.feed_period = 1.0 / TRACKER_RATE_HZ
        self.feed_due = 0.0

    def measure(self, now: float) -> None:
        w = self.world
        if w.time + 1e-9 >= self.pose_due:
            self.pose_due += self.pose_period
            m = self.sensor.measure(w.time)
            if m is not None:
                self.tracker.update(now, m.position, m.yaw, now=now)

    def feed(self, now: float, supervisor: Supervisor) -> None:
        if now + 1e-9 < self.feed_due:
            return
        self.feed_due += self.feed_period
        est = self.tracker.predict(now)
        if est is not None:
            supervisor.on_goal(now, est.position, est.velocity, est.yaw, stamp=now)


def run_scenario(scenario, mode: str = 'otsa', seed: int | None = None, *,
                 physics_hz: float = 500.0, record: bool = True,
                 vehicle: QuadrotorParams | None = None,
                 gains: ArduCopterGains | None = None, tracker: bool = False,
                 supervisor: SupervisorParams | None = None) -> RunResult:
    """
    Fly ``scenario`` once with planner ``mode`` ('otsa' or 'noa') and ``seed``.

    ``seed`` (default: the scenario's) draws the random parts (wind direction,
    push size, direction and moment, sensor noise); one seed gives both modes the
    same draws. ``tracker``: the planner flies on the goal tracker's estimate of the
    sensed pad instead of the true pad. ``supervisor``: the planner node's other
    parameters (default: docs/nodes.md's defaults; the scenario's trigger is added).
    Returns a :class:`RunResult`; ``record=False`` skips the time series.
    """
    wall0 = _time.perf_counter()
    seed = scenario.seed if seed is None else int(seed)
    params = scenario.planner_params(mode)
    base = supervisor if supervisor is not None else SupervisorParams()
    sup = Supervisor(params, SupervisorParams.from_mapping(
        {**dataclasses.asdict(base), **RunRules.supervisor_values(scenario)}))
    world = SimWorld.from_scenario(scenario, seed, vehicle, gains)
    pad = _TrackedPad(scenario, world, seed) if tracker else _TruePad(world)
    rules = RunRules(scenario)
    dt = 1.0 / params.rate_hz
    rec = _Recorder(record)
    truth = [truth_row(0.0, world)]
    rows = {'planner/setpoint': [], 'planner/tau': [], 'planner/phase': []}
    events = []
    state = None
    applied = None                   # the last setpoint dynamics_node would have taken
    t_start = None                   # world time of the maneuver start
    nominal = math.nan               # the maneuver's duration without error (s)
    k = 0
    while rules.outcome is None:
        now = k * dt
        sup.on_vehicle(now, world.position, world.velocity, world.yaw, stamp=now)
        pad.feed(now, sup)
        tick = sup.tick(now)
        if tick.state.value != state:
            state = tick.state.value
            events.append((now, state))
            if tick.state is State.LANDING:
                world.cancel_land()
                world.start_maneuver()
                t_start = world.time
                # tau at the start; s = exp(-alpha_x t / tau) reaches s_end at this t
                nominal = sup.planner.tau * math.log(1.0 / params.s_end) / params.alpha_x
            elif tick.state is State.DONE and applied is not None:
                world.land(applied.position, applied.yaw)
        c = tick.command
        if c is not None:
            rows['planner/setpoint'].append([now, now, *c.position.tolist(),
                                             *c.velocity.tolist(), *c.acceleration.tolist(),
                                             c.yaw])
            if not world.landing:   # in LAND mode the autopilot ignores guided targets
                world.set_setpoint(c.position, c.velocity, c.acceleration, c.yaw)
            applied = c
        if tick.s is not None:
            rows['planner/tau'].append([now, tick.tau])
            rows['planner/phase'].append([now, tick.s])
        if t_start is not None:
            rec.add(world.time - t_start, world, sup.planner,
                    1.0 if sup.state is State.LANDING else 0.0)
        world.tick(dt, physics_hz)
        if tick.s is not None:      # in lock-step planner/phase arrives after the step
            world.set_phase(tick.s)
        k += 1
        pad.measure(k * dt)
        truth.append(truth_row(k * dt, world))
        if rules.update(world, state, sup):
            sup.start(k * dt)

    figures = maneuver_figures(np.array(truth), rows, maneuver_window(events,
                                                                      rows['planner/setpoint']))
    down = landing_figures(world, rules.contact)

    def num(value):
        return math.nan if value is None else value
    touchdown_time = (down['touchdown_time'] - t_start
                      if down['touchdown_time'] is not None and t_start is not None else math.nan)
    winds = [(w.v_mag, w.phi_mean, w.force_ratio(world.vehicle_params.gravity))
             for w in world.disturbances.winds]
    return RunResult(
        scenario.name, mode, seed, rules.outcome, rules.reason, down['landed'],
        down['landed_on'], num(figures['final_error_m']), num(figures['final_error_xy_m']),
        num(down['touchdown_error_m']), num(down['touchdown_error_xy_m']), touchdown_time,
        figures['duration_s'] or 0.0, num(figures['max_tracking_error_m']),
        num(figures['max_tau_s']), t_start if t_start is not None else world.time, world.time,
        _time.perf_counter() - wall0, world.disturbances.windows(), winds,
        (world.pad.length, world.pad.width, world.pad.yaw), rec.arrays(),
        str(getattr(sup.planner.outcome, 'value', sup.planner.outcome)), nominal)
