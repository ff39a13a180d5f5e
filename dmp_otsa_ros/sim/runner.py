"""
Closed-loop runs: core planner at 100 Hz -> ArduPilot-like controller -> dynamics.

:func:`run_scenario` flies one scenario with one planner mode and seed:

1. **wait** — the vehicle hovers at its start until the scenario's trigger fires
   (at once, at a time, or when the pad reaches a point / comes close);
2. **maneuver** — the planner is started from the vehicle's position (as
   ``planner/start`` does) and stepped every ``1 / rate_hz`` s with the measured
   vehicle position and the pad's position, velocity and heading (the true pad
   state, as in the paper's simulation: "the goal position and velocity are
   updated at every iteration"); its setpoint goes to the controller, which with
   the dynamics runs at ``physics_hz`` (500 Hz) in between;
3. **end** — on ``DONE`` (phase at s_end, the setpoint a few mm above the pad)
   the vehicle settles as ArduPilot's LAND mode would: it descends at LAND_SPEED
   (0.5 m/s) keeping the final setpoint's place relative to the pad, until
   touchdown or ``limits.hold_after_done`` s; on ``CEILING`` the vehicle is
   told to hold where it is (``planner/abort``) and the run ends.

The run is ``aborted`` if the trigger never fires within ``trigger.timeout``, the
maneuver outlasts ``limits.max_time`` or the state becomes non-finite.

Metrics (:meth:`RunResult.metrics`): ``final_error_m`` / ``final_error_xy_m``
(vehicle to pad centre when the maneuver ended), ``touchdown_error_m`` /
``touchdown_error_xy_m`` (at first contact), ``duration_s`` (planner time),
``max_tracking_error_m`` (largest ``|y_s - y|`` between vehicle and setpoint),
``landed`` (touched down on the pad), ``outcome`` (done / ceiling / aborted).
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass, field

import numpy as np

from ..core.planner import LandingPlanner, Outcome
from .controller import ArduCopterGains
from .quadrotor import QuadrotorParams
from .world import SimWorld

__all__ = ['RunResult', 'run_scenario', 'planner_for']

_PLANNERS: dict = {}


def planner_for(params) -> LandingPlanner:
    """Return a (cached) planner for ``params``: the DMP is fitted once per parameter set."""
    planner = _PLANNERS.get(params)
    if planner is None:
        planner = _PLANNERS[params] = LandingPlanner(params)
    return planner


@dataclass
class RunResult:
    """Everything one closed-loop run produced."""

    scenario: str
    mode: str
    seed: int
    outcome: str                     # 'done' | 'ceiling' | 'aborted'
    reason: str                      # why, in words
    landed: bool                     # touched down on the pad
    landed_on: str | None            # 'pad' | 'ground' | None (never touched down)
    final_error_m: float
    final_error_xy_m: float
    touchdown_error_m: float         # nan without a touchdown
    touchdown_error_xy_m: float
    touchdown_time_s: float          # after the maneuver start; nan without one
    duration_s: float                # planner time at the end of the maneuver
    max_tracking_error_m: float
    max_tau_s: float
    wait_s: float                    # hover before the trigger fired
    sim_time_s: float                # simulated time, wait included
    wall_time_s: float
    windows: list = field(default_factory=list)   # impulse (start, end) after start (s)
    wind: list = field(default_factory=list)      # (v_mag m/s, phi_mean rad, F/mg)
    pad: tuple = ()                               # (length m, width m, yaw rad)
    series: dict = field(default_factory=dict)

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
            'outcome': self.outcome, 'reason': self.reason, 'landed': self.landed,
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
        }


class _Recorder:
    def __init__(self, enabled: bool):
        self.enabled = enabled
        self.rows = {k: [] for k in ('t', 'position', 'velocity', 'sp_position', 'sp_velocity',
                                     's', 'tau', 'tau_g', 'error', 'pad', 'pad_velocity',
                                     'force', 'planning')}

    def add(self, t, world, sp_pos, sp_vel, s, tau, tau_g, err, planning):
        if not self.enabled:
            return
        r = self.rows
        r['t'].append(t)
        r['position'].append(world.quad._p[:])
        r['velocity'].append(world.quad._v[:])
        r['sp_position'].append(list(sp_pos))
        r['sp_velocity'].append(list(sp_vel))
        r['s'].append(s)
        r['tau'].append(tau)
        r['tau_g'].append(tau_g)
        r['error'].append(err)
        r['pad'].append(world.pad_position().tolist())
        r['pad_velocity'].append(world.pad_velocity().tolist())
        r['force'].append(list(world.external_force))
        r['planning'].append(planning)

    def arrays(self) -> dict:
        if not self.enabled:
            return {}
        return {k: np.array(v, dtype=float) for k, v in self.rows.items()}


def run_scenario(scenario, mode: str = 'otsa', seed: int | None = None, *,
                 physics_hz: float = 500.0, record: bool = True,
                 vehicle: QuadrotorParams | None = None,
                 gains: ArduCopterGains | None = None) -> RunResult:
    """
    Fly ``scenario`` once with planner ``mode`` ('otsa' or 'noa') and ``seed``.

    ``seed`` (default: the scenario's) draws the random parts (wind direction,
    push size, direction and moment); one seed gives both modes the same draws.
    Returns a :class:`RunResult`; ``record=False`` skips the time series.
    """
    wall0 = _time.perf_counter()
    seed = scenario.seed if seed is None else int(seed)
    params = scenario.planner_params(mode)
    planner = planner_for(params)
    world = SimWorld.from_scenario(scenario, seed, vehicle, gains)
    dt_plan = 1.0 / params.rate_hz
    n_sub = max(1, int(round(physics_hz / params.rate_hz)))
    h = dt_plan / n_sub
    rec = _Recorder(record)
    trigger = scenario.trigger

    def finish(outcome, reason, t_start, end_time, final_err, final_err_xy, duration,
               max_track, max_tau):
        q = world.quad
        if q.touchdown_time is not None and t_start is not None:
            pad_c = world.pad.position(q.touchdown_time)
            d = q.touchdown_position - pad_c
            td_err, td_err_xy = float(np.linalg.norm(d)), float(math.hypot(d[0], d[1]))
            td_time = q.touchdown_time - t_start
        else:
            td_err = td_err_xy = td_time = math.nan
        winds = [(w.v_mag, w.phi_mean, w.force_ratio(world.vehicle_params.gravity))
                 for w in world.disturbances.winds]
        return RunResult(
            scenario.name, mode, seed, outcome, reason, q.landed_on == 'pad', q.landed_on,
            final_err, final_err_xy, td_err, td_err_xy, td_time, duration, max_track,
            max_tau, (t_start if t_start is not None else world.time), world.time,
            _time.perf_counter() - wall0, world.disturbances.windows(), winds,
            (world.pad.length, world.pad.width, world.pad.yaw), rec.arrays())

    nan = math.nan
    # 1. wait for the trigger, hovering at the start
    while not trigger.fired(world.time, world.pad_position(), world.quad._p,
                            world.pad_velocity()):
        if world.time >= trigger.timeout:
            return finish('aborted', f'trigger {trigger.type!r} did not fire within '
                          f'{trigger.timeout:g} s', None, world.time, nan, nan, 0.0, nan, nan)
        for _ in range(n_sub):
            world.step(h)

    # 2. the maneuver
    t_start = world.time
    y0 = world.position
    planner.start(y0, world.pad_position(), world.pad_velocity(), yaw=world.yaw)
    world.start_maneuver()
    max_track = 0.0
    max_tau = planner.tau
    outcome = Outcome.RUNNING
    reason = ''
    while True:
        out = planner.step(dt_plan, world.position, world.pad_position(), world.pad_velocity(),
                           world.pad.yaw)
        world.set_phase(out.s)
        world.set_setpoint(out.position, out.velocity, out.acceleration, out.yaw)
        track = math.dist(world.quad._p, out.position)
        max_track = max(max_track, track)
        max_tau = max(max_tau, out.tau)
        rec.add(world.time - t_start, world, out.position, out.velocity, out.s, out.tau,
                out.tau_g, out.error, 1.0)
        outcome = out.outcome
        if outcome is not Outcome.RUNNING:
            break
        for _ in range(n_sub):
            world.step(h)
        if not world.finite():
            return finish('aborted', 'the simulated state became non-finite', t_start,
                          world.time, nan, nan, planner.time, max_track, max_tau)
        if world.time - t_start > scenario.max_time:
            reason = f'the maneuver outlasted limits.max_time = {scenario.max_time:g} s'
            outcome = None
            break
    end_time = world.time
    d = world.position - world.pad_position()
    final_err, final_err_xy = float(np.linalg.norm(d)), float(math.hypot(d[0], d[1]))
    duration = planner.time

    # 3. after the maneuver
    if outcome is Outcome.DONE:
        # The final setpoint is a few mm above the pad (s_end > 0): settle it as
        # ArduPilot's LAND mode would, descending at LAND_SPEED while keeping the
        # final setpoint's place relative to the (possibly moving) pad.
        reason = f'phase reached s_end = {params.s_end:g}'
        world.land(out.position, out.yaw)
        hold_end = world.time + scenario.hold_after_done
        while not world.landed and world.time < hold_end:
            sp, vel = world.land_tick(dt_plan)
            for _ in range(n_sub):
                world.step(h)
            rec.add(world.time - t_start, world, sp, vel, out.s, out.tau, out.tau_g,
                    out.error, 0.0)
        name = 'done'
    elif outcome is Outcome.CEILING:
        reason = (f'ceiling: tau = {out.tau:.3g} s (tau_max {params.tau_max:g}) or duration '
                  f'{out.time:.3g} s (duration_max {params.duration_max:g})')
        world.hold()
        name = 'ceiling'
    else:
        world.hold()
        name = 'aborted'
    return finish(name, reason, t_start, end_time, final_err, final_err_xy, duration,
                  max_track, max_tau)
