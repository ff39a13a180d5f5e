"""Wind (Appendix A, eq. 28-30), impulses, the pad and its noisy sensor."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from dmp_otsa_ros.sim.disturbances import DisturbanceModel, ImpulseForce, Wind
from dmp_otsa_ros.sim.pad import LandingPad, MeasurementNoise, PadPath, PadPoseSensor
from dmp_otsa_ros.sim.quadrotor import GRAVITY


def test_wind_force_equals_eq_30():
    rng = np.random.default_rng(5)
    m, c_f, a_v, a_phi, period = 1.5, 1.0, 0.1, math.radians(30.0), 30.0
    v_mag, phi_mean = 3.7, 0.9
    wind = Wind(v_mag, phi_mean, a_v, a_phi, period, m, c_f)
    for _ in range(50):
        t = rng.uniform(0, 100)
        v_obj = rng.normal(0, 2, 3)
        # eq. 28-30 written out
        phi = phi_mean + a_phi * math.sin(2 * math.pi * t / period)
        speed = v_mag + a_v * v_mag * math.sin(2 * math.pi * t / period)
        v_w = speed * np.array([math.cos(phi), math.sin(phi), 0.0])
        assert_allclose(wind.velocity(t), v_w, atol=1e-12)
        assert_allclose(wind.force_at(t, v_obj), m * c_f * (v_w - v_obj), atol=1e-12)


def test_force_ratio_sets_the_mean_force_on_a_vehicle_at_rest():
    wind = Wind.from_force_ratio(0.4, 1.0, mass=1.5)
    ts = np.linspace(0.0, 30.0, 3001)[:-1]
    magnitude = [np.linalg.norm(wind.force_at(t, (0.0, 0.0, 0.0))) for t in ts]
    assert np.mean(magnitude) == pytest.approx(0.4 * 1.5 * GRAVITY, rel=1e-9)
    assert wind.force_ratio() == pytest.approx(0.4)


def test_impulse_started_by_phase_lasts_its_duration():
    push = ImpulseForce((-1.0, 1.0, 0.0), 3.0, start_phase=0.2)
    model = DisturbanceModel([push])
    model.update(1.0, 0.5)
    assert model.force(1.0, (0, 0, 0)) == (0.0, 0.0, 0.0)
    model.update(2.5, 0.19)                # the first phase at or below 0.2
    model.update(3.0, 0.15)                # later phases do not restart it
    assert model.force(2.49, (0, 0, 0)) == (0.0, 0.0, 0.0)
    assert model.force(2.5, (0, 0, 0)) == (-1.0, 1.0, 0.0)
    assert model.force(5.49, (0, 0, 0)) == (-1.0, 1.0, 0.0)
    assert model.force(5.5, (0, 0, 0)) == (0.0, 0.0, 0.0)
    assert model.windows() == [(2.5, 5.5)]
    model.reset()
    assert model.windows() == []


def test_clocks_before_the_maneuver():
    push = ImpulseForce((1.0, 0.0, 0.0), 2.0, start_time=0.0)
    wind = Wind(2.0, 0.0, a_v=0.0, a_phi=0.0, clock='simulation')
    model = DisturbanceModel([push, wind])
    fx, _, _ = model.force(None, (0.0, 0.0, 0.0), t_sim=5.0)   # before the start: wind only
    assert fx == pytest.approx(1.5 * 2.0)
    fx, _, _ = model.force(0.5, (0.0, 0.0, 0.0), t_sim=5.5)
    assert fx == pytest.approx(1.5 * 2.0 + 1.0)
    with pytest.raises(ValueError, match='start_phase'):
        ImpulseForce((1, 0, 0), 1.0)


def test_pad_paths():
    path = PadPath((0.0, 0.0, 0.0), [(2.0, (0.1, 0.0, 0.0)), (4.0, (0.2, 0.1, 0.0))])
    assert_allclose(path.position(1.0), [0.1, 0.0, 0.0])
    assert_allclose(path.position(3.0), [0.4, 0.1, 0.0])
    assert_allclose(path.position(10.0), [1.0, 0.4, 0.0])        # stopped at the end
    assert_allclose(path.velocity(10.0), 0.0)
    assert path.max_speed == pytest.approx(math.hypot(0.2, 0.1))
    moving = PadPath.constant((-1.0, -3.0, 0.0), (0.0, 0.4, 0.0))
    assert_allclose(moving.position(7.5), [-1.0, 0.0, 0.0])
    assert_allclose(moving.velocity(7.5), [0.0, 0.4, 0.0])
    with pytest.raises(ValueError, match='duration'):
        PadPath((0, 0, 0), [(-1.0, (0, 0, 0))])


def test_pad_rectangle_turns_with_its_yaw():
    pad = LandingPad(PadPath((1.0, 2.0, 0.0)), length=0.9, width=0.6, yaw=math.pi / 2)
    assert pad.contains(1.0, 2.44, 0.0) and not pad.contains(1.0, 2.46, 0.0)
    assert pad.contains(1.29, 2.0, 0.0) and not pad.contains(1.31, 2.0, 0.0)
    assert pad.corners(0.0).shape == (4, 3)


def test_pad_sensor_noise_and_dropouts_are_seeded():
    pad = LandingPad(PadPath((1.0, 2.0, 0.0)))
    noise = MeasurementNoise(position_std=0.01, yaw_std=0.02, dropout_probability=0.05,
                             dropout_duration=0.05)
    sensor = PadPoseSensor(pad, noise, seed=3)
    samples = [sensor.measure(k * 0.01) for k in range(20000)]
    got = [s for s in samples if s is not None]
    errors = np.array([s.position - pad.position(0.0) for s in got])
    assert errors.std(axis=0) == pytest.approx([0.01] * 3, rel=0.05)
    assert abs(errors.mean()) < 0.001
    lost = 1.0 - len(got) / len(samples)
    # each dropout loses its own sample and the 4 after it (0.05 s at 100 Hz)
    assert 0.15 < lost < 0.25
    again = PadPoseSensor(pad, noise, seed=3)
    first = [again.measure(k * 0.01) for k in range(100)]
    assert all((a is None) == (b is None) for a, b in zip(first, samples[:100]))
    clean = PadPoseSensor(pad, MeasurementNoise(), seed=0).measure(1.0)
    assert_allclose(clean.position, [1.0, 2.0, 0.0]) and clean.yaw == 0.0
