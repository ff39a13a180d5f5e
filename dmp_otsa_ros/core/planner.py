"""
The landing maneuver: a DMP-OTSA (or DMP-NOA) planner stepped with explicit dt.

:class:`LandingPlanner` learns the forcing term once from the paper's prescribed
landing (Section III-B, IV-B) and then, every step, takes the measured vehicle
position and the goal's position and velocity and returns the position, velocity,
acceleration and yaw setpoints (ENU, SI units).

One step of length ``dt`` (split into sub-steps of at most ``1 / rate_hz``, so a
late tick integrates the real elapsed time accurately) does, in this order:

1. the tracking error ``|y_s - y|`` between the measured position and the
   reference ``y`` the vehicle was asked to track, filtered by eq. 23;
2. ``tau_g`` by eq. 22 (eq. 16 for NOA) and ``tau`` by eq. 21;
3. the transformation system eq. 17 with the new tau (semi-implicit Euler: the
   new ``z`` moves ``y``), then the phase by eq. 20, exactly over the sub-step.

The velocity setpoint is ``z / tau`` and the acceleration setpoint is the change
of that velocity over the step divided by the integrated time: the true time
derivative of the velocity output, including the ``-z tau' / tau^2`` part when tau
changes.

Stalls. Any ``dt > 0`` is accepted, but one step integrates at most
``max(max_step, 1 / rate_hz)`` seconds of the maneuver (:attr:`LandingPlanner.max_step`);
the rest of a longer gap is not flown: the maneuver pauses. A tick that comes
2 s late therefore moves the setpoint by what the DMP does in ``max_step``, never
by two seconds of flight in one jump, and whether a stall is a fault is decided
by the data timeouts of :mod:`dmp_otsa_ros.core.supervisor`, not here.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from enum import Enum

import numpy as np

from .dmp import fit_forcing, moving_goal_tau_zdot
from .frames import wrap_pi
from .params import PlannerParams
from .robust import LagCompensator, TransientError
from .scaling import TemporalScaling
from .trajectory import LandingTrajectory

__all__ = ['Outcome', 'PlannerStep', 'LandingPlanner']


class Outcome(str, Enum):
    """How a maneuver stands."""

    RUNNING = 'running'
    DONE = 'done'          # the phase reached s_end
    CEILING = 'ceiling'    # tau or the duration crossed its ceiling: abort
    OFF_TRACK = 'off_track'  # mode 'robust': the residual exceeded max_residual: abort


@dataclass(frozen=True)
class PlannerStep:
    """What one :meth:`LandingPlanner.step` returns (ENU, SI)."""

    position: np.ndarray      # (3,) m
    velocity: np.ndarray      # (3,) m/s
    acceleration: np.ndarray  # (3,) m/s^2
    yaw: float                # rad, counter-clockwise from east
    s: float                  # phase
    tau: float                # temporal scaling (s)
    tau_g: float              # its target (s)
    error: float              # filtered tracking error e_t (m)
    time: float               # since start (s): the integrated maneuver time
    outcome: Outcome
    integrated: float = 0.0   # s of this step's dt integrated (dt, or max_step if shorter)
    residual: float = 0.0     # m, horizontal |y_s - y| after the step (vehicle to reference)


def _vec3(name: str, value) -> list:
    """``value`` as a list of 3 finite floats, or a ValueError naming ``name``."""
    try:
        items = value.tolist() if isinstance(value, np.ndarray) else list(value)
        if len(items) != 3:
            raise ValueError
        a, b, c = float(items[0]), float(items[1]), float(items[2])
    except (TypeError, ValueError):
        raise ValueError(f'{name} = {value!r} is invalid: expected 3 finite numbers') from None
    if not (math.isfinite(a) and math.isfinite(b) and math.isfinite(c)):
        raise ValueError(f'{name} = {value!r} is invalid: expected 3 finite numbers')
    return [a, b, c]


class LandingPlanner:
    """
    DMP-OTSA landing planner (``mode='otsa'``) or the DMP-NOA baseline (``'noa'``).

    Parameters
    ----------
    params : PlannerParams, optional
        Table I defaults when omitted.
    demonstration : tuple (positions (m, 3), dt), optional
        Any demonstrated path to learn instead of the prescribed landing of
        eq. 24-27; its duration ``(m - 1) dt`` is tau_d.

    """

    def __init__(self, params: PlannerParams | None = None, demonstration=None):
        p = self.params = params if params is not None else PlannerParams()
        if demonstration is None:
            demo = LandingTrajectory.demonstration(p)
            n = int(round(demo.duration * p.rate_hz)) + 1
            dt_demo = demo.duration / (n - 1)
            positions = demo.evaluate(np.arange(n) * dt_demo)[0]
        else:
            positions, dt_demo = demonstration
            positions = np.asarray(positions, dtype=float)
        self.forcing = fit_forcing(positions, dt_demo, p.n_basis, 'otsa', p.alpha_y, p.beta_y,
                                   p.alpha_x)
        self.tau_d = (len(positions) - 1) * dt_demo
        demo_distance = float(np.linalg.norm(positions[-1] - positions[0]))
        if demo_distance <= 0.0:
            raise ValueError('the demonstration starts and ends at the same point')
        self.scaling = TemporalScaling(self.tau_d, demo_distance, p.kappa_tau, p.k_c,
                                       p.alpha_e, p.tau_g_min, p.tau_g_max, p.rate_hz,
                                       error_adaptation=p.mode in ('otsa', 'robust'),
                                       growth_max=(p.tau_growth_max if p.mode == 'robust'
                                                   else math.inf))
        # mode 'robust': the lag compensation and the transient error (core/robust.py)
        self._lag = self._transient = None
        if p.mode == 'robust':
            self._lag = LagCompensator(p.lag_time, p.lag_gain, p.lag_max, p.lag_error_max)
            self._transient = TransientError(p.transient_time)
        self._offset = (0.0, 0.0)
        self._substep = 1.0 / p.rate_hz
        #: the longest time one step integrates (s): max_step, at least one period
        self.max_step = max(p.max_step, self._substep)
        self.outcome = None
        self.running = False
        self.s = self.tau = self.time = 0.0

    # -- the maneuver ----------------------------------------------------------------

    def start(self, y0, goal, goal_velocity=(0.0, 0.0, 0.0), yaw: float = 0.0) -> None:
        """Begin a maneuver at ``y0`` towards ``goal`` (3-vectors, m); s = 1, z = 0."""
        self._y0 = _vec3('y0', y0)
        goal = _vec3('goal', goal)
        _vec3('goal_velocity', goal_velocity)
        if not math.isfinite(yaw):
            raise ValueError(f'yaw = {yaw!r} is invalid: expected a finite angle (rad)')
        self._y = list(self._y0)
        self._z = [0.0, 0.0, 0.0]
        self._v = [0.0, 0.0, 0.0]
        self._offset = (0.0, 0.0)
        if self._lag is not None:
            self._lag.reset()
            self._transient.reset()
        self._yaw0 = float(yaw)
        self.s = 1.0
        self.time = 0.0
        self.tau = self.scaling.reset(math.dist(goal, self._y0))
        self.outcome = Outcome.RUNNING
        self.running = True

    @property
    def tau_g(self) -> float:
        return self.scaling.tau_g

    @property
    def error(self) -> float:
        return self.scaling.error

    @property
    def reference(self) -> np.ndarray:
        """The current DMP reference y (3,); the setpoint is y minus :attr:`lag`."""
        return np.array(self._y)

    @property
    def lag(self) -> np.ndarray:
        """The lag compensation c (3,; z is 0): the setpoint is y - c (mode 'robust')."""
        return np.array([self._offset[0], self._offset[1], 0.0])

    def step(self, dt: float, measured_position, goal, goal_velocity,
             goal_yaw: float | None = None) -> PlannerStep:
        """
        Advance the maneuver by ``dt`` seconds and return the setpoint.

        ``measured_position`` is the vehicle's position y_s, ``goal`` and
        ``goal_velocity`` the pad's (3-vectors, ENU); ``goal_yaw`` the pad's heading
        (rad), used when ``yaw_mode == 'pad'``.
        """
        if self.outcome is None:
            raise RuntimeError('step() before start(): no maneuver is running')
        if not (isinstance(dt, (int, float)) and 0.0 < dt < math.inf):
            raise ValueError(f'dt = {dt!r} s is out of range: allowed a finite dt > 0')
        dt = min(float(dt), self.max_step)     # a longer gap pauses the maneuver (module doc)
        ys = _vec3('measured_position', measured_position)
        g = _vec3('goal', goal)
        gd = _vec3('goal_velocity', goal_velocity)
        p = self.params
        alpha_y, beta_y, alpha_x = p.alpha_y, p.beta_y, p.alpha_x
        y, z, y0 = self._y, self._z, self._y0
        dg = [g[0] - y0[0], g[1] - y0[1], g[2] - y0[2]]
        distance = math.hypot(dg[0], dg[1], dg[2])
        rate = ((dg[0] * gd[0] + dg[1] * gd[1] + dg[2] * gd[2]) / distance
                if distance > 1e-9 else 0.0)
        n = max(1, math.ceil(dt / self._substep - 1e-9))
        h = dt / n
        s = self.s
        lag, transient = self._lag, self._transient
        for _ in range(n):     # (rx, ry) after it: the last sub-step's residual, used below
            rx, ry, rz = ys[0] - y[0], ys[1] - y[1], ys[2] - y[2]
            if transient is None:
                err = math.hypot(rx, ry, rz)
            else:                          # mode 'robust' (core/robust.py)
                err = transient.update(h, rx, ry, rz)
                lag.integrate(h, rx, ry)
            tau = self.scaling.update(h, distance, rate, err)
            f = self.forcing.at(s)
            for i in range(3):
                tzd = moving_goal_tau_zdot(y[i], z[i], g[i], gd[i], y0[i], f[i], s, tau,
                                           alpha_y, beta_y)
                z[i] += tzd / tau * h
                y[i] += z[i] / tau * h
            s *= math.exp(-alpha_x * h / tau)
        self.s = s
        self.tau = tau
        self.time += dt
        v_old = self._v
        v = self._v = [z[0] / tau, z[1] / tau, z[2] / tau]
        acc = [(v[0] - v_old[0]) / dt, (v[1] - v_old[1]) / dt, (v[2] - v_old[2]) / dt]
        if self.outcome is Outcome.RUNNING:
            if s <= p.s_end:
                self.outcome = Outcome.DONE
            elif tau > p.tau_max or self.time > p.duration_max:
                self.outcome = Outcome.CEILING
            elif lag is not None and math.hypot(rx, ry) > p.max_residual:
                self.outcome = Outcome.OFF_TRACK
            self.running = self.outcome is Outcome.RUNNING
        cx, cy = self._offset = lag.offset(rx, ry) if lag is not None else (0.0, 0.0)
        return PlannerStep(np.array([y[0] - cx, y[1] - cy, y[2]]), np.array(v),
                           np.array(acc), self._yaw(goal_yaw), s,
                           tau, self.scaling.tau_g, self.scaling.error, self.time,
                           self.outcome, dt, math.hypot(rx, ry))

    def rollout(self, goal, goal_velocity, goal_yaw: float | None = None, step: float = 0.02,
                max_points: int = 5000) -> tuple[np.ndarray, np.ndarray]:
        """
        Return the rest of the maneuver as it would fly if nothing disturbed it.

        From the current state (y, z, s, tau, tau_g, e_t) a copy of the planner is
        stepped by ``step`` s with the vehicle on its reference (no tracking error:
        e_t decays by eq. 23 and tau follows eq. 21) and the pad moving on from
        ``goal`` at ``goal_velocity``, until the phase reaches ``s_end``, a ceiling
        is crossed or ``max_points`` are made. The live planner is not changed.
        Returns ``(positions (n, 3), yaws (n,))``, the first row the current setpoint.
        """
        if self.outcome is None:
            raise RuntimeError('rollout() before start(): no maneuver is running')
        if not (isinstance(step, (int, float)) and 0.0 < step < math.inf):
            raise ValueError(f'step = {step!r} s is out of range: allowed a finite step > 0')
        goal = np.array(_vec3('goal', goal))
        goal_velocity = np.array(_vec3('goal_velocity', goal_velocity))
        twin = copy.copy(self)
        twin.scaling = copy.copy(self.scaling)
        twin._y, twin._z, twin._v = list(self._y), list(self._z), list(self._v)
        if self._lag is not None:
            twin._lag, twin._transient = copy.deepcopy(self._lag), copy.deepcopy(self._transient)
        twin._substep = twin.max_step = float(step)    # one sub-step per step: no error
        yaw = self._yaw(goal_yaw)
        cx, cy = self._offset
        positions, yaws = [[self._y[0] - cx, self._y[1] - cy, self._y[2]]], [yaw]
        t = 0.0
        while twin.outcome is Outcome.RUNNING and len(positions) < max_points:
            t += step
            out = twin.step(step, twin._y, goal + goal_velocity * t, goal_velocity, goal_yaw)
            positions.append(out.position.tolist())
            yaws.append(out.yaw)
        return np.array(positions), np.array(yaws)

    def _yaw(self, goal_yaw) -> float:
        """Hold the start yaw, or turn with the phase to the pad's heading."""
        if self.params.yaw_mode != 'pad' or goal_yaw is None or not math.isfinite(goal_yaw):
            return self._yaw0
        progress = min(1.0, (1.0 - self.s) / (1.0 - self.params.s_end))
        return wrap_pi(self._yaw0 + wrap_pi(goal_yaw - self._yaw0) * progress)
