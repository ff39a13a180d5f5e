"""
DMP-OTSA-R (``mode: robust``): what of the tracking error is a push and what is a lag.

The paper's OTSA slows the phase by ``k_c e_t^2`` (eq. 22) for *any* tracking error
``|y_s - y|``. Two kinds of error reach it (docs/robust.md has the study):

* a **transient** -- a push, a pull, a gust: the error grows within a second and the
  vehicle recovers from it when the force goes. Slowing down until it has recovered
  is what makes OTSA land where NOA does not;
* a **lag** -- the low-level loop's steady error in a slowly turning wind (a ramp of
  force gives a type-2 position loop a constant offset, about
  ``(dF/dt) / (m K_p K_i)``): it does not go away by waiting. Slowing down for it
  only keeps the vehicle longer in the wind, and it lands off by the lag.

DMP-OTSA-R splits the residual ``r = y_s - y`` (vehicle minus DMP reference):

1. **Lag compensation** (horizontal only: nothing ever pushes the setpoint into the
   ground). A PI estimate of the lag,

       b' = r_xy / T_b            (while |r_xy| <= lag_error_max: a large error is a
                                    push, not a lag, and is not integrated)
       c  = b + K_b r_xy,  |c| <= lag_max

   and the position setpoint is ``y - c``: the vehicle is asked to stand ``c`` upwind
   of the reference so that it *is* on the reference. ``K_b`` is the proportional part
   that damps the outer loop (an integral alone, ``K_b = 0``, oscillates with the
   autopilot's position loop at ``T_b`` of a second or two).
2. **Adaptation to the transient only**: ``r_bar`` is ``r`` low-passed with time
   constant ``T_r`` (``transient_time``), and eq. 22-23 take ``|r - r_bar|`` in place of
   ``|y_s - y|``. A slowly varying lag is in ``r_bar`` and does not slow the phase; a
   push is not (yet) and does.
3. **A bounded maneuver**: the error term of eq. 22 is at most
   ``(tau_growth_max - 1)`` times the distance term, so tau -- and with it the
   maneuver -- stays within about ``tau_growth_max`` times the nominal; and a
   horizontal residual above ``max_residual`` ends the maneuver as ``OFF_TRACK`` (the
   supervisor aborts to its hold) instead of landing wherever the vehicle is.

Everything here is plain arithmetic on floats (it runs in the 100 Hz sub-step loop).
"""

from __future__ import annotations

import math

__all__ = ['LagCompensator', 'TransientError']


class LagCompensator:
    """The PI lag estimate ``c = b + K_b r_xy`` of the module doc (m, horizontal)."""

    def __init__(self, lag_time: float, lag_gain: float, lag_max: float,
                 lag_error_max: float):
        self.ki = 1.0 / lag_time
        self.kp = lag_gain
        self.lag_max = lag_max
        self.lag_error_max = lag_error_max
        self.b = [0.0, 0.0]

    def reset(self) -> None:
        """Start a maneuver with no lag."""
        self.b = [0.0, 0.0]

    def integrate(self, h: float, rx: float, ry: float) -> None:
        """Advance ``b`` by ``h`` s with the horizontal residual (rx, ry) (m)."""
        if math.hypot(rx, ry) > self.lag_error_max:
            return
        b = self.b
        b[0] += self.ki * h * rx
        b[1] += self.ki * h * ry
        self._clamp(b)

    def offset(self, rx: float, ry: float) -> tuple[float, float]:
        """Return ``c`` for the residual (rx, ry): the setpoint is ``y - c``."""
        c = [self.b[0] + self.kp * rx, self.b[1] + self.kp * ry]
        self._clamp(c)
        return c[0], c[1]

    def _clamp(self, v: list) -> None:
        norm = math.hypot(v[0], v[1])
        if norm > self.lag_max:
            v[0] *= self.lag_max / norm
            v[1] *= self.lag_max / norm


class TransientError:
    """``|r - r_bar|``: the residual less its low-pass of time constant ``T_r`` (m)."""

    def __init__(self, transient_time: float):
        self.transient_time = transient_time
        self.r_bar = [0.0, 0.0, 0.0]
        self._h = self._k = None          # the last step length and its filter gain

    def reset(self) -> None:
        """Start a maneuver: the slow part is zero (the vehicle starts on y0)."""
        self.r_bar = [0.0, 0.0, 0.0]

    def update(self, h: float, rx: float, ry: float, rz: float) -> float:
        """Advance the low-pass by ``h`` s; return the transient part's norm (m)."""
        if h != self._h:                  # the sub-step is nearly always 1 / rate_hz
            self._h, self._k = h, 1.0 - math.exp(-h / self.transient_time)
        k = self._k
        rb = self.r_bar
        rb[0] += k * (rx - rb[0])
        rb[1] += k * (ry - rb[1])
        rb[2] += k * (rz - rb[2])
        return math.hypot(rx - rb[0], ry - rb[1], rz - rb[2])
