"""The prescribed landing trajectory (eq. 24-27)."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from dmp_otsa_ros.core.params import PlannerParams
from dmp_otsa_ros.core.trajectory import LandingTrajectory, min_jerk


def test_min_jerk_boundary_values_and_derivatives():
    q, dq, ddq = min_jerk([0.0, 0.5, 1.0])
    assert_allclose(q, [0.0, 0.5, 1.0])
    assert_allclose(dq[[0, 2]], 0.0)
    assert_allclose(ddq, 0.0, atol=1e-12)
    u = np.linspace(0.05, 0.95, 50)
    h = 1e-6
    assert_allclose(min_jerk(u)[1], (min_jerk(u + h)[0] - min_jerk(u - h)[0]) / (2 * h),
                    rtol=1e-6)
    assert_allclose(min_jerk(u)[2], (min_jerk(u + h)[1] - min_jerk(u - h)[1]) / (2 * h),
                    rtol=1e-5, atol=1e-6)


def test_demonstration_shape_follows_the_paper():
    p = PlannerParams()
    tr = LandingTrajectory.demonstration(p)
    assert tr.t_m == pytest.approx(4.83 / 2) and tr.t_s == pytest.approx(0.483)
    pos, vel, acc = tr.evaluate([0.0, tr.t_s * 0.99, tr.t_m, tr.duration])
    assert_allclose(pos[0], [0, 0, 0])
    assert_allclose(pos[1, 2], 0.0)            # z has not started before T_s
    assert_allclose(pos[2, :2], [1, 1])        # x, y arrive at T_m
    assert pos[2, 2] < 1.0                     # z still descending then
    assert_allclose(pos[3], [1, 1, 1])
    assert_allclose(vel[[0, 3]], 0.0, atol=1e-12)
    assert_allclose(acc[[0, 3]], 0.0, atol=1e-12)


def test_velocity_is_derivative_of_position():
    tr = LandingTrajectory((0, 0, 2), (-2, 2, 0), 9.66, 4.83, 0.966)
    t = np.linspace(0.01, 9.6, 300)
    h = 1e-6
    num = (tr.evaluate(t + h)[0] - tr.evaluate(t - h)[0]) / (2 * h)
    assert_allclose(tr.evaluate(t)[1], num, atol=1e-5)


@pytest.mark.parametrize('T, tm, ts', [(4.0, 4.0, 1.0), (4.0, 1.0, 1.0), (4.0, 1.0, 2.0),
                                       (4.0, 5.0, 1.0)])
def test_refuses_wrong_order_of_times(T, tm, ts):
    with pytest.raises(ValueError, match=r'T > T_m > T_s.*T = 4\.0'):
        LandingTrajectory((0, 0, 0), (1, 1, 1), T, tm, ts)


@pytest.mark.parametrize('T, tm, ts, name', [(-1.0, 0.5, 0.1, 'T'), (4.0, 0.0, -1.0, 'T_m'),
                                             (4.0, 2.0, 0.0, 'T_s'),
                                             (float('nan'), 2.0, 1.0, 'T')])
def test_refuses_non_positive_times(T, tm, ts, name):
    with pytest.raises(ValueError, match=rf'^{name} = .* must be > 0'):
        LandingTrajectory((0, 0, 0), (1, 1, 1), T, tm, ts)
