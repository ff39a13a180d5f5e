"""
The landing pad (60 x 90 cm, moving or not) and a noisy pad-pose sensor (numpy only).

The paper's real pad (Section V-B) is an acrylic plate of 60 x 90 cm dragged by a
TurtleBot3 at up to 0.2 m/s, steered by joystick; in simulation (Section IV-C) the
goal moves at a constant 0.4 m/s. :class:`PadPath` covers both: a start point and a
list of constant-velocity segments (a joystick drive is a few of them); after the
last segment the pad either stops or keeps its last velocity.

The pad's *position* is the centre of its top surface, which is the landing goal
g handed to the planner. Its rectangle is ``length`` (along the pad's own x axis,
turned by ``yaw`` from east) by ``width``.

:class:`PadPoseSensor` turns the true pose into the measurements a motion-capture
system would give (OptiTrack at 100 Hz, Section V-C): Gaussian position and yaw
noise and dropouts (single lost samples or bursts), all from a seeded generator.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass

import numpy as np

from ..core.frames import wrap_pi
from ..core.params import check_finite_vector, check_number

__all__ = ['PadPath', 'LandingPad', 'PadMeasurement', 'MeasurementNoise', 'PadPoseSensor',
           'PAD_LENGTH', 'PAD_WIDTH']

PAD_LENGTH = 0.9   # m, the paper's pad (Section V-B)
PAD_WIDTH = 0.6    # m


class PadPath:
    """
    Piecewise constant-velocity path of the pad centre.

    Parameters
    ----------
    start : (3,) sequence
        Position at t = 0 (m, ENU); its z is the pad's top height.
    segments : sequence of (duration, velocity)
        Each segment moves at ``velocity`` (3,) m/s for ``duration`` s (``inf``
        allowed for the last one). Empty: a stationary pad.
    after : {'stop', 'continue'}
        What the pad does after the last segment.

    """

    def __init__(self, start, segments=(), after: str = 'stop'):
        self.start = np.array(check_finite_vector('pad start', start))
        if after not in ('stop', 'continue'):
            raise ValueError(f"after = {after!r} is invalid: expected 'stop' or 'continue'")
        self.after = after
        self._t0 = []     # segment start times
        self._p0 = []     # segment start positions
        self._vel = []
        t = 0.0
        p = self.start.copy()
        for i, (duration, velocity) in enumerate(segments):
            if not (isinstance(duration, (int, float)) and duration > 0.0):
                raise ValueError(f'segment {i} duration = {duration!r} is invalid: expected '
                                 'a positive number of seconds')
            v = np.array(check_finite_vector(f'segment {i} velocity', velocity))
            if not math.isfinite(t):
                raise ValueError(f'segment {i} follows a segment of infinite duration')
            self._t0.append(t)
            self._p0.append(p.copy())
            self._vel.append(v)
            if math.isfinite(duration):
                p = p + v * duration
            t += duration
        self._t_end = t
        self._p_end = p
        self._v_after = self._vel[-1].copy() if (self._vel and after == 'continue') \
            else np.zeros(3)

    @classmethod
    def constant(cls, start, velocity) -> 'PadPath':
        """Make a path moving for ever at ``velocity`` (zero: stationary)."""
        velocity = check_finite_vector('pad velocity', velocity)
        if not any(velocity):
            return cls(start)
        return cls(start, [(math.inf, velocity)])

    @property
    def max_speed(self) -> float:
        """Largest horizontal speed on the path (m/s)."""
        speeds = [math.hypot(v[0], v[1]) for v in self._vel]
        return max(speeds, default=0.0)

    def _segment(self, t: float) -> int:
        return bisect.bisect_right(self._t0, t) - 1

    def position(self, t: float) -> np.ndarray:
        """Pad centre at time ``t`` (s) (m, ENU); before t = 0 it is at its start."""
        if t <= 0.0 or not self._t0:
            return self.start.copy()
        if t >= self._t_end:
            return self._p_end + self._v_after * (t - self._t_end)
        i = self._segment(t)
        return self._p0[i] + self._vel[i] * (t - self._t0[i])

    def velocity(self, t: float) -> np.ndarray:
        """Pad velocity at time ``t`` (m/s)."""
        if t < 0.0 or not self._t0:
            return np.zeros(3)
        if t >= self._t_end:
            return self._v_after.copy()
        return self._vel[self._segment(t)].copy()


class LandingPad:
    """
    A rectangular landing pad moving along a :class:`PadPath`.

    Parameters
    ----------
    path : PadPath
    length, width : float
        Size (m) along the pad's own x and y axes (default 0.9 x 0.6 m).
    yaw : float
        Heading of the pad's x axis (rad, ENU), fixed.

    """

    def __init__(self, path: PadPath, length: float = PAD_LENGTH, width: float = PAD_WIDTH,
                 yaw: float = 0.0):
        self.path = path
        self.length = check_number('pad length', length, 0.01, 100.0)
        self.width = check_number('pad width', width, 0.01, 100.0)
        self.yaw = wrap_pi(check_number('pad yaw', yaw, -100.0, 100.0))
        self._c, self._s = math.cos(self.yaw), math.sin(self.yaw)

    @property
    def height(self) -> float:
        """Height of the pad's top surface (m)."""
        return float(self.path.start[2])

    def position(self, t: float) -> np.ndarray:
        return self.path.position(t)

    def velocity(self, t: float) -> np.ndarray:
        return self.path.velocity(t)

    def local(self, x: float, y: float, t: float) -> tuple[float, float]:
        """(x, y) in the pad's own frame (m): along its length and its width."""
        c = self.path.position(t)
        dx, dy = x - c[0], y - c[1]
        return self._c * dx + self._s * dy, -self._s * dx + self._c * dy

    def contains(self, x: float, y: float, t: float) -> bool:
        """Tell whether the point (x, y) is over the pad at time t (edges included)."""
        u, w = self.local(x, y, t)
        return abs(u) <= 0.5 * self.length and abs(w) <= 0.5 * self.width

    def corners(self, t: float) -> np.ndarray:
        """Return the four corner points at time t, shape (4, 3), counter-clockwise."""
        c = self.path.position(t)
        half = [(0.5, 0.5), (-0.5, 0.5), (-0.5, -0.5), (0.5, -0.5)]
        out = []
        for a, b in half:
            u, w = a * self.length, b * self.width
            out.append([c[0] + self._c * u - self._s * w, c[1] + self._s * u + self._c * w,
                        c[2]])
        return np.array(out)


@dataclass(frozen=True)
class PadMeasurement:
    """One pad-pose sample as a motion-capture system would give it."""

    stamp: float             # s, sim time of the sample
    position: np.ndarray     # (3,) m, ENU
    yaw: float               # rad, ENU


@dataclass(frozen=True)
class MeasurementNoise:
    """Noise and dropouts of the pad-pose measurement."""

    rate_hz: float = 100.0              # Hz, OptiTrack rate of Section V-C
    position_std: float = 0.0           # m, per axis
    yaw_std: float = 0.0                # rad
    dropout_probability: float = 0.0    # chance that a sample starts a dropout
    dropout_duration: float = 0.0       # s; 0 loses that one sample only

    def __post_init__(self):
        check_number('rate_hz', self.rate_hz, 1.0, 1000.0)
        check_number('position_std', self.position_std, 0.0, 10.0)
        check_number('yaw_std', self.yaw_std, 0.0, 10.0)
        check_number('dropout_probability', self.dropout_probability, 0.0, 1.0)
        check_number('dropout_duration', self.dropout_duration, 0.0, 1000.0)


class PadPoseSensor:
    """
    Seeded noisy, lossy measurements of a :class:`LandingPad`'s pose.

    Call :meth:`measure` once per sample time (every ``1 / rate_hz`` s); it returns a
    :class:`PadMeasurement`, or None while the measurement is lost.
    """

    def __init__(self, pad: LandingPad, noise: MeasurementNoise | None = None,
                 seed: int | None = 0):
        self.pad = pad
        self.noise = noise if noise is not None else MeasurementNoise()
        self.rng = np.random.default_rng(seed)
        self._lost_until = -math.inf

    def measure(self, t: float) -> PadMeasurement | None:
        n = self.noise
        if t < self._lost_until:
            return None
        if n.dropout_probability > 0.0 and self.rng.random() < n.dropout_probability:
            self._lost_until = t + n.dropout_duration
            return None
        position = self.pad.position(t)
        if n.position_std > 0.0:
            position = position + self.rng.normal(0.0, n.position_std, 3)
        yaw = self.pad.yaw
        if n.yaw_std > 0.0:
            yaw = wrap_pi(yaw + float(self.rng.normal(0.0, n.yaw_std)))
        return PadMeasurement(float(t), position, yaw)
