"""
External disturbances: force impulses, a rope pull and the paper's wind (numpy only).

Impulses are timed from the start of the landing maneuver (``t_rel``) and act
only during it, as the paper's pushes do. A wind blows either from the maneuver
start (``clock='maneuver'``) or from the start of the simulation
(``clock='simulation'``), so that the vehicle can hover in it before the landing
starts ("throughout the flight", Section IV-B); its eq. 28-29 time is then the
simulation time.

* :class:`ImpulseForce` — a constant force for a duration, started when the DMP
  phase first falls to ``start_phase`` (Section IV-B: s = 0.2, IV-C: s = 0.05) or at
  ``start_time`` after the maneuver start.
* :class:`Tether` — the demonstrator's rope of Section V-D/V-E: a spring-damper
  rope to a hand off the pad, slack except during a 2 s pull that hauls in a
  bounded length of it, with the tension capped by the pull force. It needs the
  vehicle's position: :meth:`DisturbanceModel.force` takes it.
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

__all__ = ['ImpulseForce', 'Tether', 'TETHER_MAX_STIFFNESS', 'Wind', 'DisturbanceModel']

#: Stiffest rope (N/m) the 500 Hz physics step integrates well: on the 1.5 kg
#: airframe sqrt(k/m) dt = 0.16 at 10 kN/m.
TETHER_MAX_STIFFNESS = 1e4


class _Timed:
    """
    A disturbance acting for ``duration`` s once started (the impulse, the rope pull).

    Exactly one of ``start_phase`` (the first planner phase ``s <= start_phase``
    starts it) and ``start_time`` (s after the maneuver start) is given.
    """

    clock = 'maneuver'

    def __init__(self, duration: float, start_phase: float | None, start_time: float | None):
        self.duration = check_number(f'{self.kind} duration', duration, 0.0, 1e4)
        if (start_phase is None) == (start_time is None):
            raise ValueError(f'{self.kind}: give exactly one of start_phase and start_time')
        if start_phase is not None:
            check_number(f'{self.kind} start_phase', start_phase, 0.0, 1.0)
        if start_time is not None:
            check_number(f'{self.kind} start_time', start_time, 0.0, 1e4)
        self.start_phase = start_phase
        self.start_time = start_time
        self.reset()

    def reset(self) -> None:
        """Forget a start (a new maneuver)."""
        self.started_at = self.start_time

    def update(self, t_rel: float, phase: float | None) -> None:
        """Note the planner phase at ``t_rel``; starts a phase-triggered disturbance."""
        if self.started_at is None and phase is not None and phase <= self.start_phase:
            self.started_at = t_rel

    def window(self) -> tuple[float, float] | None:
        """(start, end) in s after the maneuver start, once known."""
        if self.started_at is None:
            return None
        return self.started_at, self.started_at + self.duration

    def active(self, t_rel: float) -> bool:
        """Tell whether ``t_rel`` (s after the maneuver start) is inside the window."""
        t0 = self.started_at
        return t0 is not None and t0 <= t_rel < t0 + self.duration


class ImpulseForce(_Timed):
    """
    A constant force ``force`` (N, ENU) lasting ``duration`` (s).

    Exactly one of ``start_phase`` (the first planner phase ``s <= start_phase``
    starts it) and ``start_time`` (s after the maneuver start) is given.
    """

    kind = 'impulse'

    def __init__(self, force, duration: float, start_phase: float | None = None,
                 start_time: float | None = None):
        self.force = tuple(check_finite_vector('impulse force', force))
        super().__init__(duration, start_phase, start_time)

    def force_at(self, t_rel: float, velocity=None) -> tuple[float, float, float]:
        """Return the force (N) at ``t_rel``: ``force`` inside the window, else zero."""
        return self.force if self.active(t_rel) else (0.0, 0.0, 0.0)


class Tether(_Timed):
    """
    A rope from the vehicle to a demonstrator's hand at ``anchor``, pulled once.

    Outside the pull window the demonstrator keeps the rope slack: no force. When
    the window opens (at ``start_phase`` or ``start_time``, like an impulse) the rope
    has ``slack`` m more than the vehicle-hand distance ``d0``; the demonstrator
    hauls it in at ``haul_speed`` until ``haul_length`` m are in, then holds it, and
    lets go at the end of the window. So the rope's length is

        L(t) = d0 + slack - min(haul_speed (t - t0), haul_length)

    With ``d`` the vehicle-hand distance, the stretch ``e = d - L`` and its rate
    ``e' = d' - L'``, the tension is, when taut (``e > 0``),

        T = max(0, min(k e, pull_force) + c e')

    and zero when slack: the hand never pulls harder than ``pull_force`` with the
    spring (the rope slips through it), the damper adds to that, and a rope never
    pushes. The force is ``T`` along the rope, towards the hand.

    Bound: the rope pulls only while ``d > L(t) >= d0 + slack - haul_length``, so it
    draws the vehicle at most ``haul_length - slack`` closer to the hand (plus what
    the vehicle coasts on), however hard the pull.

    Parameters
    ----------
    anchor : (3,) sequence
        The hand's position (m, ENU, world frame).
    pull_force : float
        Largest spring tension the demonstrator pulls with (N; paper: 15-25 N).
    duration : float
        Length of the pull window (s; paper: 2 s).
    stiffness, damping : float
        ``k`` (N/m) and ``c`` (N s/m) of the rope and the arm holding it.
    slack : float
        Rope beyond the vehicle-hand distance when the pull starts (m).
    haul_speed : float
        How fast the demonstrator hauls the rope in (m/s).
    haul_length : float
        How much rope the demonstrator hauls in at most (m), more than ``slack``.
    start_phase, start_time : float, optional
        When the pull starts, as for :class:`ImpulseForce`.

    """

    kind = 'tether'
    needs_position = True

    def __init__(self, anchor, pull_force: float, duration: float, stiffness: float,
                 damping: float, slack: float, haul_speed: float, haul_length: float,
                 start_phase: float | None = None, start_time: float | None = None):
        self.anchor = tuple(check_finite_vector('tether anchor', anchor))
        self.pull_force = check_number('tether pull_force', pull_force, 0.0, 1e4)
        self.stiffness = check_number('tether stiffness', stiffness, 1e-3, TETHER_MAX_STIFFNESS)
        self.damping = check_number('tether damping', damping, 0.0, 1e4)
        self.slack = check_number('tether slack', slack, 0.0, 1e3)
        self.haul_speed = check_number('tether haul_speed', haul_speed, 1e-3, 100.0)
        self.haul_length = check_number('tether haul_length', haul_length, 0.0, 1e3)
        if self.haul_length <= self.slack:
            raise ValueError(f'parameter \'tether haul_length\' = {haul_length!r} is out of '
                             f'range: allowed > slack = {slack!r} (else the rope never goes '
                             'taut)')
        super().__init__(duration, start_phase, start_time)

    def reset(self) -> None:
        """Forget a start (a new maneuver): the rope is slack again."""
        super().reset()
        self.start_distance = None     # d0, vehicle-hand distance at the window start (m)

    def rope_length(self, t_rel: float) -> tuple[float, float] | None:
        """Return (L, L') of the rope at ``t_rel`` (m, m/s), None while it is slack."""
        if self.start_distance is None or not self.active(t_rel):
            return None
        hauled = self.haul_speed * (t_rel - self.started_at)
        if hauled < self.haul_length:
            return self.start_distance + self.slack - hauled, -self.haul_speed
        return self.start_distance + self.slack - self.haul_length, 0.0

    def tension(self, t_rel: float, velocity, position) -> float:
        """Return the rope tension T (N, >= 0) on a vehicle at ``position``, ``velocity``."""
        return self._pull(t_rel, velocity, position)[0]

    def force_at(self, t_rel: float, velocity, position=None) -> tuple[float, float, float]:
        """Return the rope's force (N, ENU) on a vehicle at ``position`` moving at ``velocity``."""
        tension, (ux, uy, uz) = self._pull(t_rel, velocity, position)
        return tension * ux, tension * uy, tension * uz

    def _pull(self, t_rel, velocity, position):
        if position is None:
            raise ValueError('tether: force_at needs the vehicle position (position=None)')
        if not self.active(t_rel):
            return 0.0, (0.0, 0.0, 0.0)
        rx, ry, rz = (self.anchor[i] - position[i] for i in range(3))
        d = math.sqrt(rx * rx + ry * ry + rz * rz)
        if self.start_distance is None:
            self.start_distance = d
        length, length_rate = self.rope_length(t_rel)
        stretch = d - length
        if stretch <= 0.0 or d <= 0.0:
            return 0.0, (0.0, 0.0, 0.0)
        u = (rx / d, ry / d, rz / d)              # unit vector vehicle -> hand
        d_rate = -(velocity[0] * u[0] + velocity[1] * u[1] + velocity[2] * u[2])
        spring = min(self.stiffness * stretch, self.pull_force)
        tension = max(0.0, spring + self.damping * (d_rate - length_rate))
        return tension, u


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
    """The sum of a list of disturbances (:class:`ImpulseForce`, :class:`Tether`, ...)."""

    def __init__(self, items=()):
        self.items = list(items)

    def reset(self) -> None:
        for item in self.items:
            item.reset()

    def update(self, t_rel: float, phase: float | None) -> None:
        """Give every item the current planner phase (starts phase-triggered ones)."""
        for item in self.items:
            item.update(t_rel, phase)

    def force(self, t_rel: float | None, velocity, t_sim: float | None = None,
              position=None) -> tuple[float, float, float]:
        """
        Return the summed force in N (ENU) on a vehicle moving at ``velocity`` (m/s).

        ``t_rel`` is the time since the maneuver start (None before it), ``t_sim``
        the simulation time (for winds on the simulation clock; default ``t_rel``),
        ``position`` the vehicle's (m, ENU), which a :class:`Tether` needs.
        """
        fx = fy = fz = 0.0
        for item in self.items:
            if item.clock == 'simulation':
                t = t_rel if t_sim is None else t_sim
            else:
                t = t_rel
            if t is None:
                continue
            if getattr(item, 'needs_position', False):
                a, b, c = item.force_at(t, velocity, position)
            else:
                a, b, c = item.force_at(t, velocity)
            fx += a
            fy += b
            fz += c
        return fx, fy, fz

    def windows(self) -> list[tuple[float, float]]:
        """(start, end) of the impulses and rope pulls started so far (s after the start)."""
        return [w for w in (item.window() for item in self.items) if w is not None]

    @property
    def winds(self) -> list[Wind]:
        return [item for item in self.items if isinstance(item, Wind)]
