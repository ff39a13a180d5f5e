"""Basis, forcing term and the LWR fit (eq. 3-5, 17)."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from dmp_otsa_ros.core.dmp import (GaussianBasis, classical_tau_zdot, fit_forcing,
                                   forcing_target, moving_goal_tau_zdot)
from dmp_otsa_ros.core.trajectory import LandingTrajectory

ALPHA_X = 4.6052


def rollout(forcing, system, y0, g, tau, dt, n):
    """Euler rollout of a stationary-goal DMP with the given transformation system."""
    y, z, s = np.array(y0, float), np.zeros(len(y0)), 1.0
    out = []
    for _ in range(n):
        f = forcing(s)[0]
        if system == 'classical':
            tzd = classical_tau_zdot(y, z, g, y0, f, 25.0, 6.25)
        else:
            tzd = moving_goal_tau_zdot(y, z, g, 0.0, y0, f, s, tau, 25.0, 6.25)
        z = z + tzd / tau * dt
        y = y + z / tau * dt
        s *= math.exp(-ALPHA_X * dt / tau)
        out.append(y.copy())
    return np.array(out)


def demo(n=484):
    tr = LandingTrajectory((0, 0, 0), (1, 1, 1), 4.83, 2.415, 0.483)
    dt = 4.83 / (n - 1)
    return tr.evaluate(np.arange(n) * dt)[0], dt


def rmse(a, b):
    return float(np.sqrt(np.mean(np.sum((a - b) ** 2, axis=1))))


def test_basis_centres_span_one_movement_and_window_matches_full_sum():
    b = GaussianBasis(300, ALPHA_X)
    assert b.centres[0] == 1.0 and b.centres[-1] == pytest.approx(0.01, rel=1e-4)
    y, dt = demo()
    f = fit_forcing(y, dt)
    for s in np.geomspace(1.0, 0.012, 57):
        assert_allclose(f.at(float(s)), f(s)[0], rtol=1e-9, atol=1e-9)


def test_normalisation_never_underflows_past_the_last_kernel():
    y, dt = demo()
    f = fit_forcing(y, dt, n_basis=300)
    for s in (1e-3, 1e-10, 1e-100, 0.0):
        assert np.all(np.isfinite(f(s))) and np.all(np.isfinite(f.at(s)))
    # The naive eq. 4 does underflow there: this is what the relative form avoids.
    with np.errstate(invalid='ignore'):
        psi = GaussianBasis(300, ALPHA_X).activations(1e-10)
        assert psi.sum() == 0.0


def test_consistent_fit_reproduces_the_demo_and_inconsistent_one_does_not():
    y, dt = demo()
    tau = 4.83
    n = len(y) - 1
    consistent = fit_forcing(y, dt, system='otsa')
    classical = fit_forcing(y, dt, system='classical')
    good = rmse(rollout(consistent, 'otsa', y[0], y[-1], tau, dt, n), y[1:])
    mixed = rmse(rollout(classical, 'otsa', y[0], y[-1], tau, dt, n), y[1:])
    plain = rmse(rollout(classical, 'classical', y[0], y[-1], tau, dt, n), y[1:])
    assert good <= 2e-3
    assert plain <= 2e-3
    assert mixed > 0.1            # learned with eq. 1, rolled out with eq. 17


def test_fit_learns_any_demonstration():
    # Starts and ends at rest (a DMP starts with z = 0), but is not minimum-jerk.
    t = np.linspace(0, 3.0, 301)
    u = np.pi * t / 3.0
    bump = np.sin(u) ** 2
    y = np.stack([0.5 * (1 - np.cos(u)) + 0.2 * bump * np.sin(4 * u),
                  -1.5 * (1 - np.cos(u)) / 2, 2.0 - (1 - np.cos(u)) / 2 + 0.3 * bump],
                 axis=1)
    f = fit_forcing(y, 0.01, system='otsa')
    out = rollout(f, 'otsa', y[0], y[-1], 3.0, 0.01, 300)
    assert rmse(out, y[1:]) < 5e-3


def test_axis_without_motion_gets_zero_forcing():
    y, dt = demo()
    y[:, 1] = 0.5
    s, f = forcing_target(y, np.gradient(y, dt, axis=0), np.gradient(
        np.gradient(y, dt, axis=0), dt, axis=0), 4.83)
    assert np.all(f[:, 1] == 0.0) and np.all(np.isfinite(f))


@pytest.mark.parametrize('kwargs, match', [
    (dict(positions=np.zeros((2, 3)), dt=0.01), r'expected \(m >= 3, d\)'),
    (dict(positions=np.full((10, 3), np.nan), dt=0.01), 'finite'),
    (dict(positions=np.zeros((10, 3)), dt=0.0), r'dt = 0.0 s is invalid'),
    (dict(positions=np.ones((10, 3)), dt=0.01, n_basis=1), 'n_basis = 1 is out of range'),
])
def test_fit_validation(kwargs, match):
    with pytest.raises(ValueError, match=match):
        fit_forcing(**kwargs)


def test_unknown_system_is_refused():
    y, dt = demo()
    with pytest.raises(ValueError, match="system = 'x' is invalid"):
        fit_forcing(y, dt, system='x')
