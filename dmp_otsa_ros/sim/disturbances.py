"""
External disturbances: force impulses and the paper's wind model (numpy only).

Impulses are timed from the start of the landing maneuver (``t_rel``) and act
only during it, as the paper's pushes do. A wind blows either from the maneuver
start (``clock='maneuver'``) or from the start of the simulation
(``clock='simulation'``), so that the vehicle can hover in it before the landing
starts ("throughout the flight", Section IV-B); its eq. 28-29 time is then the
simulation time.

* :class:`ImpulseForce` — a constant force for a duration, started when the DMP
  phase first falls to ``start_phase`` (Section IV-B: s = 0.2, IV-C: s = 0.05) or at
  ``start_time`` after the maneuver start.
* :class:`Wind` — Appendix A: eq. 28-29 give the wind velocity

      v_w(t) = (v_mag + A_v v_mag sin(2 pi t / T)) [cos phi, sin phi, 0]
      phi(t) = phi_mean + A_phi sin(2 pi t / T)

  and eq. 30 the force ``F = m C_f (v_w - v_obj)`` with ``v_obj`` the vehicle's
  (3-D) velocity, so the model also damps vertical motion. ``v_mag`` can be set
  from the force-to-weight ratio of a vehicle at rest, ``F/mg = C_f v_mag / g``.
"""

from __future__ import annotations

import math

import numpy as np

from ..core.params import check_finite_vector, check_number
from .quadrotor import GRAVITY

__all__ = ['ImpulseForce', 'Wind', 'DisturbanceModel']


class ImpulseForce:
    """
    A constant force ``force`` (N, ENU) lasting ``duration`` (s).

    Exactly one of ``start_phase`` (the first planner phase ``s <= start_phase``
    starts it) and ``start_time`` (s after the maneuver start) is given.
    """

    kind = 'impulse'
    clock = 'maneuver'

    def __init__(self, force, duration: float, start_phase: float | None = None,
                 start_time: float | None = None):
        self.force = tuple(check_finite_vector('impulse force', force))
        self.duration = check_number('impulse duration', duration, 0.0, 1e4)
        if (start_phase is None) == (start_time is None):
            raise ValueError('impulse: give exactly one of start_phase and start_time')
        if start_phase is not None:
            check_number('impulse start_phase', start_phase, 0.0, 1.0)
        if start_time is not None:
            check_number('impulse start_time', start_time, 0.0, 1e4)
        self.start_phase = start_phase
        self.start_time = start_time
        self.reset()

    def reset(self) -> None:
        """Forget a start (a new maneuver)."""
        self.started_at = self.start_time

    def update(self, t_rel: float, phase: float | None) -> None:
        """Note the planner phase at ``t_rel``; starts a phase-triggered impulse."""
        if self.started_at is None and phase is not None and phase <= self.start_phase:
            self.started_at = t_rel

    def window(self) -> tuple[float, float] | None:
        """(start, end) in s after the maneuver start, once known."""
        if self.started_at is None:
            return None
        return self.started_at, self.started_at + self.duration

    def force_at(self, t_rel: float, velocity=None) -> tuple[float, float, float]:
        t0 = self.started_at
        if t0 is not None and t0 <= t_rel < t0 + self.duration:
            return self.force
        return (0.0, 0.0, 0.0)


class Wind:
    """
    The wind of Appendix A (eq. 28-30), parameters of Table I (right).

    Parameters
    ----------
    v_mag : float
        Mean wind speed (m/s).
    phi_mean : float
        Mean direction the wind blows towards (rad, ENU, from east).
    a_v : float
        Relative amplitude of the speed oscillation (Table I: 0.1).
    a_phi : float
        Amplitude of the direction oscillation (rad; Table I: 30 deg).
    period : float
        Period T of both oscillations (s; Table I: 30 s).
    mass : float
        m of eq. 30 (kg; Table I: 1.5).
    c_f : float
        Force coefficient C_f (Table I: 1).
    clock : {'maneuver', 'simulation'}
        Whether the wind starts with the maneuver or blows from the simulation start.
    time_offset : float
        Added to the clock's time in eq. 28-29 (s): the oscillation's phase.

    """

    kind = 'wind'

    def __init__(self, v_mag: float, phi_mean: float, a_v: float = 0.1,
                 a_phi: float = math.radians(30.0), period: float = 30.0, mass: float = 1.5,
                 c_f: float = 1.0, clock: str = 'maneuver', time_offset: float = 0.0):
        if clock not in ('maneuver', 'simulation'):
            raise ValueError(f"wind clock = {clock!r} is invalid: expected 'maneuver' or "
                             "'simulation'")
        self.clock = clock
        self.v_mag = check_number('wind v_mag', v_mag, 0.0, 100.0)
        self.phi_mean = check_number('wind phi_mean', phi_mean, -100.0, 100.0)
        self.a_v = check_number('wind a_v', a_v, 0.0, 10.0)
        self.a_phi = check_number('wind a_phi', a_phi, 0.0, 10.0)
        self.period = check_number('wind period', period, 1e-3, 1e6)
        self.mass = check_number('wind mass', mass, 1e-3, 1e4)
        self.c_f = check_number('wind c_f', c_f, 0.0, 1e3)
        self.time_offset = check_number('wind time_offset', time_offset, -1e6, 1e6)

    @classmethod
    def from_force_ratio(cls, ratio: float, phi_mean: float, gravity: float = GRAVITY,
                         **kwargs) -> 'Wind':
        """Wind whose mean force on a vehicle at rest is ``ratio`` times its weight."""
        check_number('wind force_ratio', ratio, 0.0, 10.0)
        c_f = kwargs.get('c_f', 1.0)
        if c_f <= 0.0:
            raise ValueError(f'wind c_f = {c_f!r} is out of range: allowed > 0 with a '
                             'force_ratio')
        return cls(ratio * gravity / c_f, phi_mean, **kwargs)

    def force_ratio(self, gravity: float = GRAVITY) -> float:
        """Mean force-to-weight ratio F/mg on a vehicle at rest."""
        return self.c_f * self.v_mag / gravity

    def reset(self) -> None:
        pass

    def update(self, t_rel: float, phase: float | None) -> None:
        pass

    def window(self):
        return None

    def velocity(self, t_rel: float) -> np.ndarray:
        """Wind velocity v_w(t) of eq. 28-29 (m/s)."""
        return np.array(self._velocity(t_rel))

    def _velocity(self, t: float):
        w = math.sin(2.0 * math.pi * (t + self.time_offset) / self.period)
        speed = self.v_mag * (1.0 + self.a_v * w)
        phi = self.phi_mean + self.a_phi * w
        return speed * math.cos(phi), speed * math.sin(phi), 0.0

    def force_at(self, t_rel: float, velocity) -> tuple[float, float, float]:
        """Eq. 30: ``m C_f (v_w - v_obj)`` (N) for a vehicle moving at ``velocity``."""
        wx, wy, wz = self._velocity(t_rel)
        k = self.mass * self.c_f
        return (k * (wx - velocity[0]), k * (wy - velocity[1]), k * (wz - velocity[2]))


class DisturbanceModel:
    """The sum of a list of disturbances (:class:`ImpulseForce`, :class:`Wind`)."""

    def __init__(self, items=()):
        self.items = list(items)

    def reset(self) -> None:
        for item in self.items:
            item.reset()

    def update(self, t_rel: float, phase: float | None) -> None:
        """Give every item the current planner phase (starts phase-triggered ones)."""
        for item in self.items:
            item.update(t_rel, phase)

    def force(self, t_rel: float | None, velocity,
              t_sim: float | None = None) -> tuple[float, float, float]:
        """
        Return the summed force in N (ENU) on a vehicle moving at ``velocity`` (m/s).

        ``t_rel`` is the time since the maneuver start (None before it), ``t_sim``
        the simulation time (for winds on the simulation clock; default ``t_rel``).
        """
        fx = fy = fz = 0.0
        for item in self.items:
            if item.clock == 'simulation':
                t = t_rel if t_sim is None else t_sim
            else:
                t = t_rel
            if t is None:
                continue
            a, b, c = item.force_at(t, velocity)
            fx += a
            fy += b
            fz += c
        return fx, fy, fz

    def windows(self) -> list[tuple[float, float]]:
        """(start, end) of the impulses started so far (s after the maneuver start)."""
        return [w for w in (item.window() for item in self.items) if w is not None]

    @property
    def winds(self) -> list[Wind]:
        return [item for item in self.items if isinstance(item, Wind)]
