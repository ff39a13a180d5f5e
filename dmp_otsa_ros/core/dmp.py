"""
Discrete DMP pieces: canonical system, Gaussian basis, LWR fit, transformation systems.

Equations are those of the paper (numbers in brackets):

* canonical system ``tau s' = -alpha_x s`` (3, 11, 20);
* forcing term ``f(s) = sum(w_i psi_i(s)) / sum(psi_i(s)) * s`` (4) with
  ``psi_i(s) = exp(-h_i (s - c_i)^2)`` (5);
* transformation systems, written as the right-hand side ``tau z'``:
  classical (1), moving-goal (12) and DMP-OTSA (17), which share the moving-goal
  form; ``tau y' = z`` (2, 14, 19). The disturbance-coupled system of [16] (eq. 6-11)
  is the paper's background, not a planner mode: it adapts a stationary-goal DMP
  (eq. 1), and the planner offers OTSA and its baseline NOA on the moving-goal form.

The basis is evaluated in a way that never underflows: the normalised weights
``psi_i / sum(psi)`` are computed relative to the nearest kernel, so the phase may
run far past the last centre (the classic ``sum(psi) -> 0`` NaN cannot happen).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = [
    'SYSTEMS',
    'GaussianBasis',
    'ForcingTerm',
    'classical_tau_zdot',
    'moving_goal_tau_zdot',
    'forcing_target',
    'fit_forcing',
]

#: Transformation systems the fit and the rollout know.
SYSTEMS = ('classical', 'moving_goal', 'otsa')

# Kernels further than this many centre spacings from the phase weigh less than
# exp(-WINDOW^2) of the nearest one and are skipped (exp(-25) ~ 1e-11).
_WINDOW = 5


def classical_tau_zdot(y, z, g, y0, f, alpha_y, beta_y):
    """
    Right-hand side of eq. 1: ``alpha_y (beta_y (g - y) - z) + diag(g - y0) f``.

    Works on floats (one axis) and on arrays alike.
    """
    return alpha_y * (beta_y * (g - y) - z) + (g - y0) * f


def moving_goal_tau_zdot(y, z, g, g_dot, y0, f, s, tau, alpha_y, beta_y):
    """
    Right-hand side of eq. 12 / 17.

    ``(1 - s) alpha_y (beta_y (g - y) + tau (g' - y')) + diag(g - y0) f(s)`` with
    ``y' = z / tau``, so ``tau (g' - y') = tau g' - z``. Floats or arrays.
    """
    return (1.0 - s) * alpha_y * (beta_y * (g - y) + tau * g_dot - z) + (g - y0) * f


@dataclass(frozen=True)
class GaussianBasis:
    """
    ``n`` Gaussian kernels over the phase (eq. 5).

    Centres ``c_i = exp(-alpha_x i / (n - 1))`` are evenly spaced in time over one
    movement (from s = 1 to s = exp(-alpha_x)); widths ``h_i = 1 / (c_i - c_{i+1})^2``
    so that neighbouring kernels cross at ``exp(-1/4)`` of their peak.
    """

    n: int
    alpha_x: float

    def __post_init__(self):
        if self.n < 2:
            raise ValueError(f'n_basis = {self.n!r} is out of range: allowed >= 2')
        i = np.arange(self.n)
        ratio = math.exp(-self.alpha_x / (self.n - 1))
        centres = np.exp(-self.alpha_x * i / (self.n - 1))
        object.__setattr__(self, 'centres', centres)
        object.__setattr__(self, 'widths', 1.0 / (centres * (1.0 - ratio)) ** 2)
        object.__setattr__(self, '_log_step', self.alpha_x / (self.n - 1))

    def nearest(self, s: float) -> int:
        """Index of the kernel whose centre is nearest in log-phase (O(1))."""
        if s <= 0.0:
            return self.n - 1
        k = int(round(-math.log(s) / self._log_step))
        return min(max(k, 0), self.n - 1)

    def normalised(self, s) -> np.ndarray:
        """``psi_i(s) / sum_j psi_j(s)`` for phases ``s`` (m,), shape (m, n); never NaN."""
        s = np.atleast_1d(np.asarray(s, dtype=float))
        expo = self.widths * (s[:, None] - self.centres) ** 2
        expo -= expo.min(axis=1, keepdims=True)
        psi = np.exp(-expo)
        return psi / psi.sum(axis=1, keepdims=True)

    def activations(self, s) -> np.ndarray:
        """Raw ``psi_i(s)`` (m, n), as eq. 5 prints it (for the fit)."""
        s = np.atleast_1d(np.asarray(s, dtype=float))
        return np.exp(-self.widths * (s[:, None] - self.centres) ** 2)


class ForcingTerm:
    """
    The learned forcing term ``f(s)`` of eq. 4 for ``d`` degrees of freedom.

    ``weights`` has shape (n_basis, d). :meth:`__call__` evaluates all kernels
    (arrays of phases); :meth:`at` evaluates one phase using only the kernels
    within the window that matters, in plain Python (the 100 Hz path).
    """

    def __init__(self, basis: GaussianBasis, weights: np.ndarray):
        weights = np.asarray(weights, dtype=float)
        if weights.ndim != 2 or weights.shape[0] != basis.n:
            raise ValueError(f'weights have shape {weights.shape}: expected ({basis.n}, d)')
        if not np.all(np.isfinite(weights)):
            raise ValueError('weights contain non-finite values')
        self.basis = basis
        self.weights = weights
        self.dof = weights.shape[1]
        # One row (c_i, h_i, w_i...) a kernel, for the plain-Python path of at().
        self._rows = [tuple(row) for row in
                      np.column_stack([basis.centres, basis.widths, weights]).tolist()]
        self._c = basis.centres.tolist()
        self._h = basis.widths.tolist()

    def __call__(self, s) -> np.ndarray:
        """``f(s)`` for phases ``s`` (m,): shape (m, d)."""
        s = np.atleast_1d(np.asarray(s, dtype=float))
        return (self.basis.normalised(s) @ self.weights) * s[:, None]

    def at(self, s: float) -> list:
        """``f(s)`` at one phase, as a list of ``d`` floats (only nearby kernels)."""
        k = self.basis.nearest(s)
        rows = self._rows[max(k - _WINDOW, 0):k + _WINDOW + 1]
        d = s - self._c[k]
        ref = self._h[k] * d * d
        exp = math.exp
        if self.dof == 3:
            den = n0 = n1 = n2 = 0.0
            for c, h, w0, w1, w2 in rows:
                d = s - c
                p = exp(ref - h * d * d)
                den += p
                n0 += w0 * p
                n1 += w1 * p
                n2 += w2 * p
            scale = s / den
            return [n0 * scale, n1 * scale, n2 * scale]
        den = 0.0
        num = [0.0] * self.dof
        for c, h, *w in rows:
            d = s - c
            p = exp(ref - h * d * d)
            den += p
            for j, wj in enumerate(w):
                num[j] += wj * p
        scale = s / den
        return [v * scale for v in num]


def forcing_target(y, dy, ddy, tau, system='otsa', alpha_y=25.0, beta_y=6.25,
                   alpha_x=4.6052):
    """
    Return the forcing values a demonstration needs, through the rollout's own system.

    Solves the chosen transformation system for ``diag(g - y0) f`` along the demo
    (stationary goal ``g = y[-1]``, start ``y0 = y[0]``, ``tau = tau_d``):

    * classical (1): ``tau^2 y'' - alpha_y (beta_y (g - y) - tau y')``;
    * moving_goal / otsa (12, 17): ``tau^2 y'' - (1 - s) alpha_y (beta_y (g - y) - tau y')``
      — learning with eq. 1 but rolling out with eq. 17's ``(1 - s)`` factor does
      not reproduce the demonstration.

    Returns ``(s (m,), f (m, d))``; an axis with ``g = y0`` gets ``f = 0`` (its
    forcing is multiplied by zero anyway).
    """
    y, dy, ddy = (np.asarray(a, dtype=float) for a in (y, dy, ddy))
    t = np.arange(len(y)) * (tau / (len(y) - 1))
    s = np.exp(-alpha_x * t / tau)
    g, y0 = y[-1], y[0]
    spring = alpha_y * (beta_y * (g - y) - tau * dy)
    if system in ('moving_goal', 'otsa'):
        spring = (1.0 - s)[:, None] * spring
    elif system != 'classical':
        raise ValueError(f'system = {system!r} is invalid: allowed one of {SYSTEMS}')
    amplitude = g - y0
    safe = np.where(np.abs(amplitude) > 1e-12, amplitude, 1.0)
    f = (tau * tau * ddy - spring) / safe
    f[:, np.abs(amplitude) <= 1e-12] = 0.0
    return s, f


def fit_forcing(positions, dt, n_basis=300, system='otsa', alpha_y=25.0, beta_y=6.25,
                alpha_x=4.6052, velocities=None, accelerations=None) -> ForcingTerm:
    """
    Learn the forcing term from a demonstration by locally weighted regression.

    Parameters
    ----------
    positions : array_like, shape (m, d)
        Demonstrated positions sampled every ``dt`` seconds (any path).
    dt : float
        Sample period (s); the demonstration lasts ``tau_d = (m - 1) dt``.
    n_basis : int
        Number N of Gaussian kernels.
    system : str
        The transformation system the rollout uses, one of :data:`SYSTEMS` (see
        :func:`forcing_target`).
    alpha_y, beta_y, alpha_x : float
        Gains of the transformation and canonical systems (Table I).
    velocities, accelerations : array_like, optional
        Exact derivatives; by default second-order finite differences.

    Returns
    -------
    ForcingTerm
        With weights ``w_i = sum(s psi_i f) / sum(s^2 psi_i)`` per degree of freedom.

    """
    y = np.asarray(positions, dtype=float)
    if y.ndim != 2 or y.shape[0] < 3 or not np.all(np.isfinite(y)):
        raise ValueError(f'positions have shape {y.shape}: expected (m >= 3, d), finite')
    if not np.isfinite(dt) or dt <= 0.0:
        raise ValueError(f'dt = {dt!r} s is invalid: allowed > 0')
    dy = np.gradient(y, dt, axis=0, edge_order=2) if velocities is None else velocities
    ddy = (np.gradient(dy, dt, axis=0, edge_order=2) if accelerations is None
           else accelerations)
    tau = (len(y) - 1) * dt
    s, f = forcing_target(y, dy, ddy, tau, system, alpha_y, beta_y, alpha_x)
    basis = GaussianBasis(int(n_basis), alpha_x)
    psi = basis.activations(s)                        # (m, n)
    num = (psi * s[:, None]).T @ f                    # (n, d)
    den = (psi * (s * s)[:, None]).sum(axis=0)        # (n,)
    weights = num / np.maximum(den, 1e-300)[:, None]
    return ForcingTerm(basis, weights)
