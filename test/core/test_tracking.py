"""GoalTracker: the constant-velocity Kalman filter of the pad, without ROS."""

import math

import numpy as np
import pytest

from dmp_otsa_ros.core.tracking import TRACKER_PARAM_SPECS, GoalTracker, TrackerParams

DT = 0.01  # s, 100 Hz poses


def _feed(tracker, p0, v, n, noise=0.0, t0=0.0, yaw=0.0, yaw_rate=0.0, seed=3):
    rng = np.random.default_rng(seed)
    p0, v = np.asarray(p0, float), np.asarray(v, float)
    for k in range(n):
        t = t0 + k * DT
        z = p0 + v * (t - t0) + (rng.normal(0.0, noise, 3) if noise else 0.0)
        verdict = tracker.update(t, z, math.remainder(yaw + yaw_rate * (t - t0), 2 * math.pi))
        confirming = k < tracker.params.reinit_count - 1
        assert verdict.accepted != confirming, verdict
    return t0 + (n - 1) * DT


def test_converges_to_position_and_velocity_of_a_moving_pad():
    tracker = GoalTracker(TrackerParams(measurement_noise=0.01))
    p0, v = np.array([-1.0, -3.0, 0.0]), np.array([0.0, 0.4, 0.0])
    t = _feed(tracker, p0, v, 400, noise=0.01)
    est = tracker.predict(t)
    assert np.linalg.norm(est.position - (p0 + v * t)) < 0.01
    assert np.linalg.norm(est.velocity - v) < 0.05
    sigma = np.sqrt(np.diag(est.position_cov))
    assert np.all(sigma < 0.01) and np.all(sigma > 0)     # better than one raw pose


def test_predicts_ahead_without_changing_the_state():
    tracker = GoalTracker()
    p0, v = np.array([1.0, 2.0, 0.5]), np.array([0.5, -0.2, 0.0])
    t = _feed(tracker, p0, v, 200)
    ahead = tracker.predict(t + 0.2)
    assert np.allclose(ahead.position, p0 + v * (t + 0.2), atol=2e-3)
    assert ahead.age == pytest.approx(0.2)
    assert np.all(np.diag(ahead.position_cov) > np.diag(tracker.predict(t).position_cov))
    again = tracker.predict(t + 0.2)
    assert np.array_equal(again.position, ahead.position)
    behind = tracker.predict(t - 0.05)                    # clock skew: no backward prediction
    assert behind.age == 0.0 and behind.stamp == t


@pytest.mark.parametrize('position, yaw, stamp', [
    ((math.nan, 0.0, 0.0), 0.0, 2.0),
    ((0.0, math.inf, 0.0), 0.0, 2.0),
    ((0.0, 0.0, 0.0), math.nan, 2.0),
    ((0.0, 0.0, 0.0), 0.0, math.nan),
])
def test_rejects_non_finite_poses(position, yaw, stamp):
    tracker = GoalTracker()
    t = _feed(tracker, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 50)
    before = tracker.predict(t)
    verdict = tracker.update(stamp, position, yaw)
    assert not verdict.accepted and verdict.reason == 'non-finite'
    assert np.array_equal(tracker.predict(t).position, before.position)


def test_rejects_duplicate_and_out_of_order_stamps():
    tracker = GoalTracker()
    t = _feed(tracker, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 50)
    before = tracker.predict(t).position
    assert tracker.update(t, (0.0, 0.0, 0.001)).reason == 'duplicate'
    assert tracker.update(t - 0.02, (0.0, 0.0, 0.0)).reason == 'out of order'
    assert tracker.update(t - 0.4, (0.0, 0.0, 0.0)).reason == 'out of order'
    assert np.array_equal(tracker.predict(t).position, before)
    assert tracker.rejected == 3


def test_rejects_an_outlier_by_the_mahalanobis_gate():
    tracker = GoalTracker()
    t = _feed(tracker, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 100, noise=0.005)
    before = tracker.predict(t).position
    verdict = tracker.update(t + DT, (0.5, 0.0, 0.0))
    assert not verdict.accepted and verdict.reason == 'outlier' and 'sigma' in verdict.detail
    assert np.array_equal(tracker.predict(t).position, before)
    assert tracker.update(t + 2 * DT, (0.001, 0.0, 0.0)).accepted   # the track goes on


def test_a_genuine_jump_reinitialises_after_reinit_count_consistent_poses():
    params = TrackerParams(reinit_count=5)
    tracker = GoalTracker(params)
    t = _feed(tracker, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 100)
    jumped = np.array([3.0, -1.0, 0.0])
    verdicts = [tracker.update(t + k * DT, jumped) for k in range(1, 6)]
    assert [v.accepted for v in verdicts] == [False] * 4 + [True]
    assert verdicts[-1].reinitialised
    assert np.allclose(tracker.predict(t + 5 * DT).position, jumped, atol=1e-6)


def test_inconsistent_outliers_never_take_over_and_the_track_times_out():
    params = TrackerParams(reinit_count=3, timeout=0.3)
    tracker = GoalTracker(params)
    t = _feed(tracker, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 100)
    rng = np.random.default_rng(11)
    for k in range(1, 40):   # wild poses that agree with nothing, not even each other
        verdict = tracker.update(t + k * DT, rng.uniform(-20.0, 20.0, 3))
        assert not verdict.accepted
        if k == 25:
            assert tracker.predict(t + 0.29) is not None  # still the old track
    assert tracker.predict(t + 0.31) is None              # no accepted pose for > timeout
    assert not tracker.is_valid(t + 0.31)
    assert tracker.predict(t + 40 * DT) is None           # and the garbage started nothing


def test_a_track_starts_only_after_reinit_count_consistent_poses():
    tracker = GoalTracker(TrackerParams(reinit_count=4))
    verdicts = [tracker.update(k * DT, (1.0, 2.0, 0.0)) for k in range(4)]
    assert [v.reason for v in verdicts[:3]] == ['tentative'] * 3
    assert verdicts[3].accepted and tracker.predict(3 * DT) is not None
    assert tracker.rejected == 0


def test_after_the_timeout_a_good_pose_restarts_the_track_even_with_an_older_clock():
    tracker = GoalTracker(TrackerParams(timeout=0.5))
    t = _feed(tracker, (1.0, 1.0, 0.0), (0.0, 0.0, 0.0), 20, t0=100.0)
    assert tracker.predict(t + 1.0) is None
    n = tracker.params.reinit_count                      # the source's clock restarted at 5 s
    verdicts = [tracker.update(5.0 + k * DT, (2.0, 2.0, 0.0), now=5.0 + k * DT)
                for k in range(n)]
    assert verdicts[-1].accepted and verdicts[-1].reinitialised
    assert np.allclose(tracker.predict(5.0 + n * DT).position, (2.0, 2.0, 0.0))


def test_stale_and_future_stamps_are_refused_against_now():
    tracker = GoalTracker(TrackerParams(timeout=0.5, max_stamp_lead=0.1))
    assert tracker.update(10.0, (0.0, 0.0, 0.0), now=10.6).reason == 'stale'
    assert tracker.update(10.0, (0.0, 0.0, 0.0), now=9.8).reason == 'future'
    assert tracker.update(10.0, (0.0, 0.0, 0.0), now=10.05).reason == 'tentative'
    assert tracker.rejected == 2


def test_tracks_the_pad_yaw_across_the_wrap():
    tracker = GoalTracker()
    yaw0, rate = 3.0, 0.5    # rad, rad/s: crosses +pi after 0.28 s
    t = _feed(tracker, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 300, yaw=yaw0, yaw_rate=rate)
    est = tracker.predict(t)
    expected = math.remainder(yaw0 + rate * t, 2 * math.pi)
    assert abs(math.remainder(est.yaw - expected, 2 * math.pi)) < 0.02
    assert -math.pi <= est.yaw < math.pi
    assert est.yaw_rate == pytest.approx(rate, abs=0.05)


@pytest.mark.parametrize('name, value', [('gate', 0.5), ('timeout', 0.0), ('reinit_count', 0),
                                         ('measurement_noise', math.nan)])
def test_params_out_of_range_are_refused_with_their_name(name, value):
    with pytest.raises(ValueError, match=name):
        TrackerParams(**{name: value})


def test_param_specs_match_the_dataclass_defaults():
    defaults = TrackerParams()
    for name, spec in TRACKER_PARAM_SPECS.items():
        assert getattr(defaults, name) == spec.default
