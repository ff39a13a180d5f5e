"""
Temporal scaling laws: the tracking-error filter and tau (eq. 15-16, 21-23).

One :class:`TemporalScaling` serves both planners of the paper:

* DMP-NOA (the baseline, [19]): ``tau_g`` from the goal distance only (eq. 16);
* DMP-OTSA: ``tau_g`` from the distance plus ``k_c e_t^2`` (eq. 22).

In both, ``tau`` follows ``tau_g`` by eq. 15 / 21,
``tau' = -kappa_tau (tau - tau_g) + tau_g'``.

Choices where the paper is ambiguous (see docs/design.md, "Implementation notes"):

* eq. 23 is implemented as the low-pass filter the text describes,
  ``e_t = (1 - alpha_e) |y_s - y| + alpha_e e_{t-1}`` (the printed minus sign gives
  an oscillating sequence that settles near ``(1 - alpha_e) / (1 + alpha_e) |error|``);
* ``alpha_e`` is per nominal step ``1 / rate_hz``; a step of ``dt`` uses
  ``alpha_e ** (dt * rate_hz)`` so that a late tick filters the same as two ticks;
* ``tau_g_min`` / ``tau_g_max`` bound the *distance* ``||g - y0||`` (m) entering
  eq. 16, i.e. ``tau_g`` stays within ``[tau_g_min, tau_g_max] * tau_d / ||g_d - y0_d||``
  plus the error term;
* ``tau_g'`` in eq. 21 is the derivative of eq. 22 taken term by term: the
  distance term from the goal *velocity*, ``(g - y0) . g' / ||g - y0||`` (zero
  while the distance is clamped), the error term as its change over the step
  (the filter output is continuous). A jump in the measured goal *position* so
  changes tau_g at once but not tau: tau follows it with the time constant
  ``1 / kappa_tau`` instead of jumping (and with it the velocity setpoint);
* eq. 21 is integrated with the kappa part exact over a step,
  ``tau_new = tau_g_new + (tau + tau_g' dt - tau_g_new) exp(-kappa_tau dt)``,
  stable for any dt.
"""

from __future__ import annotations

import math

__all__ = ['TemporalScaling', 'low_pass_error']


def low_pass_error(previous: float, error_abs: float, alpha: float) -> float:
    """One step of the error filter of eq. 23 in its low-pass form (see module doc)."""
    return (1.0 - alpha) * error_abs + alpha * previous


class TemporalScaling:
    """
    State ``(tau, tau_g, e_t)`` of the temporal scaling of one maneuver.

    Parameters
    ----------
    tau_d : float
        Duration of the demonstration (s).
    demo_distance : float
        ``||g_d - y0_d||`` of the demonstration (m).
    kappa_tau, k_c, alpha_e, distance_min, distance_max, rate_hz : float
        Table I parameters (``distance_*`` are ``tau_g_min`` / ``tau_g_max``).
    error_adaptation : bool
        True for DMP-OTSA, False for DMP-NOA (``k_c`` is then not used; ``e_t``
        is still filtered and reported).

    """

    def __init__(self, tau_d, demo_distance, kappa_tau, k_c, alpha_e, distance_min,
                 distance_max, rate_hz, error_adaptation=True, growth_max=math.inf):
        self.tau_per_metre = tau_d / demo_distance
        self.kappa_tau = kappa_tau
        self.k_c = k_c if error_adaptation else 0.0
        self.alpha_e = alpha_e
        self.distance_min = distance_min
        self.distance_max = distance_max
        self.rate_hz = rate_hz
        self.growth_max = growth_max
        self.tau = self.tau_g = self.error = 0.0

    def distance_tau(self, distance: float) -> float:
        """Return the distance term of eq. 16 / 22 (s), with the distance clamped."""
        d = min(max(distance, self.distance_min), self.distance_max)
        return d * self.tau_per_metre

    def reset(self, distance: float) -> float:
        """Start a maneuver: ``e_t = 0`` and ``tau = tau_g`` of the start distance."""
        self.error = 0.0
        self.tau = self.tau_g = self.distance_tau(distance)
        return self.tau

    def update(self, dt: float, distance: float, distance_rate: float,
               error_abs: float) -> float:
        """
        Advance by ``dt`` (s); return the new tau (s).

        ``distance`` is ``||g - y0||`` (m), ``distance_rate`` its time derivative
        from the goal velocity (m/s), ``error_abs`` is ``|y_s - y|`` (m).
        """
        e_old = self.error
        e = self.error = low_pass_error(e_old, error_abs, self.alpha_e ** (dt * self.rate_hz))
        if not self.distance_min < distance < self.distance_max:
            distance_rate = 0.0
        base = self.distance_tau(distance)
        cap = (self.growth_max - 1.0) * base
        error_term = min(self.k_c * e * e, cap)
        tau_g_rate = (self.tau_per_metre * distance_rate
                      + (error_term - min(self.k_c * e_old * e_old, cap)) / dt)
        tau_g = self.tau_g = base + error_term
        self.tau = tau_g + (self.tau + tau_g_rate * dt - tau_g) * math.exp(-self.kappa_tau * dt)
        return self.tau
