"""
Landing-pad tracking: a constant-velocity Kalman filter (filterpy) with gating.

The paper (Section V-C) estimates the moving platform's position and velocity
from motion-capture poses with a linear Kalman filter and a constant-velocity
model. :class:`GoalTracker` is that filter, hardened for real data streams.

Model
-----
State ``x = [p (3,), v (3,)]`` (m, m/s, ENU). Between two measurements ``dt``
seconds apart (dt from the measurement stamps)::

    F = [[I, dt I], [0, I]]
    Q = q [[dt^3/3 I, dt^2/2 I], [dt^2/2 I, dt I]]     (white-noise acceleration)

with ``q = process_noise^2`` (``process_noise`` in m/s^2/sqrt(Hz)); measurement
``z = p + noise``, ``R = measurement_noise^2 I``. The pad heading is tracked by
a second filter ``[yaw, yaw_rate]`` of the same form (``yaw_process_noise``,
``yaw_measurement_noise``), whose innovation is wrapped to ``[-pi, pi)``.

Rejections (a rejected pose changes nothing but the counters)
------------------------------------------------------------
* ``non-finite``: NaN or inf in the position or the yaw;
* ``duplicate``: the same stamp as the last pose in order; ``out of order``: an
  older one;
* ``stale``: older than ``timeout`` with respect to ``now``; ``future``: more
  than ``max_stamp_lead`` ahead of ``now`` (clock trouble upstream);
* ``outlier``: squared Mahalanobis distance of the position innovation
  ``y^T S^-1 y`` above ``gate^2`` (``gate`` in standard deviations, 3 DOF).

Starting and re-initialising
----------------------------
A track is only believed after ``reinit_count`` consecutive poses that agree
with each other (each within the gate of a *candidate* filter seeded at the
first): at start-up, after a timeout (verdict ``tentative`` until then), and
when the pad genuinely jumps (re-placed by hand, a mocap re-identification),
which the track itself would reject forever. So the first outlier seeds a
candidate; each further outlier that agrees with the candidate counts a hit,
one that does not re-seeds it; at ``reinit_count`` hits the candidate becomes
the track. A pose the track accepts drops the candidate. Poses that agree with
nothing never take over: they are rejected until the track times out, and
then they cannot start a new one either.

Timeout
-------
The estimate is valid while ``now - stamp of the last accepted pose <=
timeout`` (and ``now`` is not more than ``max_stamp_lead`` before it: a clock
that went back). After that :meth:`GoalTracker.predict` returns None; the old
stamps no longer count for the order check (a restarted clock recovers).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping, Optional

import numpy as np
from filterpy.kalman import KalmanFilter

from .frames import wrap_pi
from .params import ParamSpec

__all__ = ['TRACKER_PARAM_SPECS', 'TrackerParams', 'GoalEstimate', 'Verdict', 'GoalTracker']

_SPECS = (
    ParamSpec('process_noise', 0.2, 'float',
              'white-noise acceleration density of the pad (constant-velocity model)',
              1e-4, 100.0, unit='m/s^2/sqrt(Hz)'),
    ParamSpec('measurement_noise', 0.01, 'float', 'standard deviation of a pose position',
              1e-5, 10.0, unit='m'),
    ParamSpec('yaw_process_noise', 0.5, 'float',
              'white-noise angular acceleration density of the pad heading',
              1e-4, 100.0, unit='rad/s^2/sqrt(Hz)'),
    ParamSpec('yaw_measurement_noise', 0.05, 'float', 'standard deviation of a pose yaw',
              1e-5, 3.0, unit='rad'),
    ParamSpec('initial_velocity_std', 1.0, 'float',
              'standard deviation of the velocity when the track starts', 1e-3, 100.0,
              unit='m/s'),
    ParamSpec('gate', 5.0, 'float',
              'Mahalanobis gate on the position innovation, in standard deviations',
              1.0, 1000.0),
    ParamSpec('reinit_count', 5, 'int',
              'consecutive mutually consistent poses that start a track, or re-initialise it '
              'after a jump',
              1, 1000),
    ParamSpec('timeout', 0.5, 'float',
              'the estimate is invalid this long after the last accepted pose', 0.01, 60.0,
              unit='s'),
    ParamSpec('max_stamp_lead', 0.2, 'float',
              'poses stamped further than this ahead of the clock are refused', 0.0, 60.0,
              unit='s'),
)

#: name -> ParamSpec of the filter's parameters (the goal tracker node declares them).
TRACKER_PARAM_SPECS: Mapping[str, ParamSpec] = {spec.name: spec for spec in _SPECS}


@dataclass(frozen=True)
class TrackerParams:
    """Validated tracker parameters (see :data:`TRACKER_PARAM_SPECS` for units)."""

    process_noise: float = 0.2
    measurement_noise: float = 0.01
    yaw_process_noise: float = 0.5
    yaw_measurement_noise: float = 0.05
    initial_velocity_std: float = 1.0
    gate: float = 5.0
    reinit_count: int = 5
    timeout: float = 0.5
    max_stamp_lead: float = 0.2

    def __post_init__(self):
        for spec in _SPECS:
            object.__setattr__(self, spec.name, spec.validate(getattr(self, spec.name)))

    @classmethod
    def from_mapping(cls, values: Mapping) -> 'TrackerParams':
        """Build from ``{name: value}``, ignoring names that are not the tracker's."""
        return cls(**{k: v for k, v in values.items() if k in TRACKER_PARAM_SPECS})


@dataclass(frozen=True)
class GoalEstimate:
    """The pad's state predicted to ``stamp`` (ENU, SI)."""

    stamp: float                # s, the time predicted to
    age: float                  # s, stamp - stamp of the last accepted pose (>= 0)
    position: np.ndarray        # (3,) m
    velocity: np.ndarray        # (3,) m/s
    position_cov: np.ndarray    # (3, 3) m^2
    velocity_cov: np.ndarray    # (3, 3) (m/s)^2
    yaw: float                  # rad, wrapped to [-pi, pi)
    yaw_rate: float             # rad/s
    yaw_var: float              # rad^2
    yaw_rate_var: float         # (rad/s)^2


@dataclass(frozen=True)
class Verdict:
    """What :meth:`GoalTracker.update` did with a pose."""

    accepted: bool
    #: '', 'non-finite', 'duplicate', 'out of order', 'stale', 'future', 'outlier' or
    #: 'tentative' (no track yet: a candidate is being confirmed; not counted as rejected)
    reason: str = ''
    detail: str = ''            # a sentence for the log
    reinitialised: bool = False


def _cv_matrices(dt: float, q: float, dim: int):
    """F and Q (continuous white-noise acceleration) of a ``dim``-axis CV model."""
    n = 2 * dim
    f = np.eye(n)
    qm = np.zeros((n, n))
    for i in range(dim):     # filled in place: np.block costs more than the filter here
        f[i, dim + i] = dt
        qm[i, i] = q * (dt ** 3 / 3.0)
        qm[i, dim + i] = qm[dim + i, i] = q * (dt ** 2 / 2.0)
        qm[dim + i, dim + i] = q * dt
    return f, qm


def _prediction(kf: KalmanFilter, f: np.ndarray, q: np.ndarray):
    """``(F x, F P F^T + Q)`` without changing ``kf`` (as filterpy's predict() would set)."""
    return f @ kf.x, f @ kf.P @ f.T + q


def _new_filter(dim: int, z: np.ndarray, meas_var: float, rate_var: float) -> KalmanFilter:
    kf = KalmanFilter(dim_x=2 * dim, dim_z=dim)
    kf.x = np.concatenate([z, np.zeros(dim)]).reshape(-1, 1)
    kf.P = np.diag([meas_var] * dim + [rate_var] * dim)
    kf.H = np.hstack([np.eye(dim), np.zeros((dim, dim))])
    kf.R = meas_var * np.eye(dim)
    return kf


class GoalTracker:
    """
    Constant-velocity Kalman filter of the pad position and heading.

    Parameters
    ----------
    params : TrackerParams, optional

    Notes
    -----
    Times are float seconds on one clock (the pose stamps' and ``now``'s).

    """

    def __init__(self, params: Optional[TrackerParams] = None):
        self.params = params if params is not None else TrackerParams()
        self._kf: Optional[KalmanFilter] = None
        self._yaw_kf: Optional[KalmanFilter] = None
        self._stamp = -math.inf          # stamp of the state (last accepted pose)
        self._last_in_order = -math.inf  # newest stamp that passed the order check
        self._candidate: Optional[KalmanFilter] = None
        self._candidate_stamp = -math.inf
        self._candidate_hits = 0
        self.accepted = 0                # counters, for logs and tests
        self.rejected = 0
        self.rejections: dict = {}       # reason -> poses rejected for it
        self.reinitialisations = 0

    # -- state --------------------------------------------------------------------------

    @property
    def initialised(self) -> bool:
        """True once a pose was accepted (the track may have timed out since)."""
        return self._kf is not None

    @property
    def last_stamp(self) -> float:
        """Stamp of the last accepted pose (s), -inf before the first."""
        return self._stamp

    def is_valid(self, now: float) -> bool:
        """
        Tell whether the estimate is valid at ``now`` (s).

        True while ``now - last accepted stamp <= timeout`` and the clock did not
        go back by more than ``max_stamp_lead``.
        """
        p = self.params
        return self._kf is not None and -p.max_stamp_lead <= now - self._stamp <= p.timeout

    # -- measurements -------------------------------------------------------------------

    def update(self, stamp: float, position, yaw: float = 0.0,
               now: Optional[float] = None) -> Verdict:
        """
        Feed one pad pose (stamp s, position (3,) m ENU, yaw rad); return the verdict.

        ``now`` (s, same clock as the stamps) enables the stale/future checks and
        the timeout rule; without it the newest stamp seen stands for now.
        """
        p = self.params
        z = np.asarray(position, dtype=float).reshape(-1)
        if z.shape != (3,) or not np.all(np.isfinite(z)) or not math.isfinite(yaw) \
                or not math.isfinite(stamp):
            return self._reject('non-finite',
                                f'pose position {z.tolist()} / yaw {yaw!r} / stamp {stamp!r} '
                                'is not finite')
        ref = max(stamp, self._last_in_order) if now is None else now
        if now is not None:
            if stamp > now + p.max_stamp_lead:
                return self._reject('future', f'pose stamp {stamp:.6f} s is {stamp - now:.3f} s '
                                    f'ahead of the clock (allowed {p.max_stamp_lead:g} s)')
            if now - stamp > p.timeout:
                return self._reject('stale', f'pose stamp {stamp:.6f} s is {now - stamp:.3f} s '
                                    f'old (timeout {p.timeout:g} s)')
        if not self.is_valid(ref):
            self._kf = None                      # no valid track: confirm a new one first
            return self._candidate_pose(stamp, z, yaw, None)
        if stamp == self._last_in_order:
            return self._reject('duplicate', f'pose stamp {stamp:.9f} s repeats the last one')
        if stamp < self._last_in_order:
            return self._reject('out of order', f'pose stamp {stamp:.9f} s is older than the '
                                f'last one ({self._last_in_order:.9f} s)')
        self._last_in_order = stamp
        dt = stamp - self._stamp
        f, q = _cv_matrices(dt, p.process_noise ** 2, 3)
        d2 = self._mahalanobis2(self._kf, f, q, z)
        if d2 > p.gate ** 2:
            return self._candidate_pose(stamp, z, yaw, d2)
        self._kf.predict(F=f, Q=q)
        self._kf.update(z.reshape(3, 1))
        self._update_yaw(dt, yaw)
        self._stamp = stamp
        self._candidate = None
        self.accepted += 1
        return Verdict(True)

    def _mahalanobis2(self, kf: KalmanFilter, f, q, z) -> float:
        x, pm = _prediction(kf, f, q)
        s = kf.H @ pm @ kf.H.T + kf.R
        y = z.reshape(3, 1) - kf.H @ x
        return float((y.T @ np.linalg.solve(s, y))[0, 0])

    def _candidate_pose(self, stamp: float, z: np.ndarray, yaw: float,
                        d2: Optional[float]) -> Verdict:
        """
        Handle a pose the track cannot take (an outlier, ``d2`` its Mahalanobis^2, or no track).

        Feed it to the candidate if it agrees with it, else seed a new candidate
        there; promote the candidate to the track at ``reinit_count`` poses.
        """
        p = self.params
        cand = self._candidate
        if cand is not None and stamp <= self._candidate_stamp:
            return self._reject('duplicate' if stamp == self._candidate_stamp else
                                'out of order', f'pose stamp {stamp:.9f} s is not newer than '
                                f'the last one ({self._candidate_stamp:.9f} s)')
        agrees = False
        if cand is not None and stamp - self._candidate_stamp <= p.timeout:
            f, q = _cv_matrices(stamp - self._candidate_stamp, p.process_noise ** 2, 3)
            agrees = self._mahalanobis2(cand, f, q, z) <= p.gate ** 2
        if agrees:
            cand.predict(F=f, Q=q)
            cand.update(z.reshape(3, 1))
            self._candidate_hits += 1
        else:
            self._candidate = _new_filter(3, z, p.measurement_noise ** 2,
                                          p.initial_velocity_std ** 2)
            self._candidate_hits = 1
        self._candidate_stamp = stamp
        hits = self._candidate_hits
        if hits >= p.reinit_count:
            restarted = self._kf is None
            self._kf, self._candidate = self._candidate, None
            self._yaw_kf = _new_filter(1, np.array([yaw]), p.yaw_measurement_noise ** 2, 1.0)
            self._stamp = self._last_in_order = stamp
            self.reinitialisations += 1
            self.accepted += 1
            why = 'no valid track before' if restarted else 'away from the old track'
            return Verdict(True, reinitialised=True,
                           detail=f'track started after {hits} consistent pose(s) ({why})')
        if d2 is None:
            return Verdict(False, 'tentative', f'{hits} of {p.reinit_count} consistent poses '
                           'to start the track')
        return self._reject('outlier', f'pose {np.round(z, 4).tolist()} is {math.sqrt(d2):.1f} '
                            f'sigma from the track (gate {p.gate:g}); {hits} consistent '
                            'outlier(s) in a row')

    def _update_yaw(self, dt: float, yaw: float) -> None:
        p = self.params
        kf = self._yaw_kf
        f, q = _cv_matrices(dt, p.yaw_process_noise ** 2, 1)
        kf.predict(F=f, Q=q)
        pred = float(kf.x[0, 0])
        kf.update(np.array([[pred + wrap_pi(yaw - pred)]]))  # innovation wrapped to [-pi, pi)
        kf.x[0, 0] = wrap_pi(float(kf.x[0, 0]))

    def _reject(self, reason: str, detail: str) -> Verdict:
        self.rejected += 1
        self.rejections[reason] = self.rejections.get(reason, 0) + 1
        return Verdict(False, reason, detail)

    # -- output -------------------------------------------------------------------------

    def predict(self, now: float) -> Optional[GoalEstimate]:
        """
        Return the estimate predicted to ``now`` (s), or None if there is no valid track.

        The state is not changed. A ``now`` before the last accepted stamp (clock
        skew) gives the state at that stamp (no backward prediction).
        """
        if not self.is_valid(now):
            return None
        p = self.params
        dt = max(0.0, now - self._stamp)
        f, q = _cv_matrices(dt, p.process_noise ** 2, 3)
        x, pm = _prediction(self._kf, f, q)
        fy, qy = _cv_matrices(dt, p.yaw_process_noise ** 2, 1)
        xy, py = _prediction(self._yaw_kf, fy, qy)
        x = x.reshape(-1)
        return GoalEstimate(
            stamp=max(now, self._stamp), age=dt, position=x[:3].copy(), velocity=x[3:].copy(),
            position_cov=pm[:3, :3].copy(), velocity_cov=pm[3:, 3:].copy(),
            yaw=wrap_pi(float(xy[0, 0])), yaw_rate=float(xy[1, 0]),
            yaw_var=float(py[0, 0]), yaw_rate_var=float(py[1, 1]))
