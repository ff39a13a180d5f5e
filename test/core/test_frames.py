"""Frame conversions: involutions, known pairs, yaw and quaternions."""

import math

import numpy as np
from hypothesis import given, strategies as st
from numpy.testing import assert_allclose

from dmp_otsa_ros.core import frames

finite = st.floats(-1e3, 1e3)
angles = st.floats(-10.0, 10.0)


def test_known_pairs():
    assert_allclose(frames.enu_to_ned([1.0, 2.0, 3.0]), [2.0, 1.0, -3.0])
    assert_allclose(frames.flu_to_frd([1.0, 2.0, 3.0]), [1.0, -2.0, -3.0])
    assert frames.yaw_enu_to_ned(0.0) == math.pi / 2           # east
    assert frames.yaw_enu_to_ned(math.pi / 2) == 0.0           # north
    assert_allclose(frames.yaw_enu_to_ned(math.pi), -math.pi / 2)  # west


@given(st.tuples(finite, finite, finite))
def test_vector_conversions_round_trip(v):
    assert_allclose(frames.ned_to_enu(frames.enu_to_ned(v)), v)
    assert_allclose(frames.frd_to_flu(frames.flu_to_frd(v)), v)


def _random_quat(rng):
    q = rng.normal(size=4)
    return q / np.linalg.norm(q)


def test_attitude_conversion_matches_rotation_matrices():
    rng = np.random.default_rng(3)
    m = np.array([[0, 1, 0], [1, 0, 0], [0, 0, -1.0]])
    b = np.diag([1.0, -1.0, -1.0])
    for _ in range(50):
        q = _random_quat(rng)
        q_ned = frames.quat_enu_flu_to_ned_frd(q)
        assert_allclose(frames.quat_xyzw_to_rotation(q_ned),
                        m @ frames.quat_xyzw_to_rotation(q) @ b, atol=1e-12)
        back = frames.quat_ned_frd_to_enu_flu(q_ned)
        assert_allclose(abs(np.dot(back, q)), 1.0, atol=1e-12)


@given(angles)
def test_yaw_quaternion_and_ned_yaw(yaw):
    q = frames.yaw_to_quat_xyzw(yaw)
    assert_allclose(math.cos(frames.quat_xyzw_to_yaw(q) - yaw), 1.0, atol=1e-12)
    # A level attitude with ENU yaw y has NED yaw pi/2 - y.
    q_ned = frames.quat_enu_flu_to_ned_frd(q)
    expected = frames.yaw_enu_to_ned(yaw)
    assert_allclose(math.cos(frames.quat_xyzw_to_yaw(q_ned) - expected), 1.0, atol=1e-9)
    assert -math.pi <= frames.wrap_pi(yaw) < math.pi
    assert_allclose(frames.yaw_ned_to_enu(frames.yaw_enu_to_ned(yaw)), frames.wrap_pi(yaw),
                    atol=1e-12)


def test_quaternion_orders():
    assert_allclose(frames.xyzw_to_wxyz([1, 2, 3, 4]), [4, 1, 2, 3])
    assert_allclose(frames.wxyz_to_xyzw([4, 1, 2, 3]), [1, 2, 3, 4])
