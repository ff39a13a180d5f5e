"""
The prescribed landing trajectory of the paper (Section III-B, eq. 24-27).

x and y move from the start to the goal on a minimum-jerk profile during
``[0, T_m]``; z holds until ``T_s`` and then descends on a minimum-jerk profile
during ``[T_s, T]``, with ``T > T_m > T_s > 0``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .params import PlannerParams, check_finite_vector

__all__ = ['min_jerk', 'LandingTrajectory']


def min_jerk(u):
    """
    Minimum-jerk profile ``q(u) = 10u^3 - 15u^4 + 6u^5`` (eq. 27) and its derivatives.

    Parameters
    ----------
    u : array_like
        Normalised time; clipped to ``[0, 1]`` (the profile is flat outside).

    Returns
    -------
    q, dq, ddq : np.ndarray
        The profile and its first and second derivatives with respect to ``u``
        (zero outside ``[0, 1]``).

    """
    u = np.asarray(u, dtype=float)
    inside = (u >= 0.0) & (u <= 1.0)
    u = np.clip(u, 0.0, 1.0)
    q = u ** 3 * (10.0 - 15.0 * u + 6.0 * u * u)
    dq = np.where(inside, 30.0 * u * u * (1.0 - u) ** 2, 0.0)
    ddq = np.where(inside, 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u), 0.0)
    return q, dq, ddq


@dataclass(frozen=True)
class LandingTrajectory:
    """
    The landing path of eq. 24-26 from ``start`` to ``goal`` (3-vectors, m).

    ``duration`` is T, ``t_m`` the time at which x and y arrive, ``t_s`` the time
    at which z starts to move (s). Raises ValueError unless ``T > T_m > T_s > 0``.
    """

    start: tuple
    goal: tuple
    duration: float
    t_m: float
    t_s: float

    def __post_init__(self):
        object.__setattr__(self, 'start', check_finite_vector('start', self.start))
        object.__setattr__(self, 'goal', check_finite_vector('goal', self.goal))
        times = {'T': self.duration, 'T_m': self.t_m, 'T_s': self.t_s}
        for name, value in times.items():
            if not np.isfinite(value) or value <= 0.0:
                raise ValueError(f'{name} = {value!r} s is invalid: all times must be > 0 '
                                 f'(T = {self.duration!r}, T_m = {self.t_m!r}, '
                                 f'T_s = {self.t_s!r})')
        if not self.duration > self.t_m > self.t_s:
            raise ValueError(f'times are invalid: need T > T_m > T_s, got T = {self.duration!r}'
                             f', T_m = {self.t_m!r}, T_s = {self.t_s!r}')

    @classmethod
    def demonstration(cls, params: PlannerParams) -> 'LandingTrajectory':
        """Return the demonstration: ``demo_start`` to ``demo_goal`` in ``demo_duration``."""
        T = params.demo_duration
        return cls(params.demo_start, params.demo_goal, T,
                   params.demo_tm_ratio * T, params.demo_ts_ratio * T)

    def evaluate(self, t):
        """
        Position, velocity and acceleration at times ``t`` (s).

        Returns three arrays of shape ``t.shape + (3,)``.
        """
        t = np.asarray(t, dtype=float)
        start = np.asarray(self.start)
        delta = np.asarray(self.goal) - start
        qh, dqh, ddqh = min_jerk(t / self.t_m)
        span_z = self.duration - self.t_s
        qz, dqz, ddqz = min_jerk((t - self.t_s) / span_z)
        q = np.stack([qh, qh, qz], axis=-1)
        dq = np.stack([dqh / self.t_m, dqh / self.t_m, dqz / span_z], axis=-1)
        ddq = np.stack([ddqh / self.t_m ** 2, ddqh / self.t_m ** 2, ddqz / span_z ** 2],
                       axis=-1)
        return start + delta * q, delta * dq, delta * ddq

    def sample(self, dt: float):
        """Sample times ``0, dt, ..., T`` and the positions there: ``(t (n,), y (n, 3))``."""
        if not np.isfinite(dt) or dt <= 0.0 or dt > self.duration:
            raise ValueError(f'dt = {dt!r} s is invalid: allowed (0, T = {self.duration!r}]')
        n = int(round(self.duration / dt)) + 1
        t = np.arange(n) * dt
        return t, self.evaluate(t)[0]
