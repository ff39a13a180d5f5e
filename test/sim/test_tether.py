"""The rope (tether) stand-in for the paper's V-D/V-E pull: force law, bound, draws, YAML."""

import math
import os

import numpy as np
import pytest
import yaml
from numpy.testing import assert_allclose

from dmp_otsa_ros.sim.disturbances import DisturbanceModel, ImpulseForce, Tether
from dmp_otsa_ros.sim.quadrotor import QuadrotorParams
from dmp_otsa_ros.sim.scenario import ScenarioError, load_scenario, scenario_dir
from dmp_otsa_ros.sim.world import SimWorld

ANCHOR = (3.0, 0.0, 2.0)          # the hand, level with a vehicle at the origin's +2 m
K, C, SLACK, V_HAUL, HAUL = 1000.0, 10.0, 0.1, 1.0, 0.4


def _rope(pull=20.0, **kw):
    args = dict(anchor=ANCHOR, pull_force=pull, duration=2.0, stiffness=K, damping=C,
                slack=SLACK, haul_speed=V_HAUL, haul_length=HAUL, start_time=1.0)
    args.update(kw)
    return Tether(**args)


def _start(rope, position=(0.0, 0.0, 2.0)):
    """Open the window at t = 1 s with the vehicle at ``position`` (fixes d0)."""
    rope.force_at(1.0, (0.0, 0.0, 0.0), position)
    return math.dist(ANCHOR, position)


def test_slack_rope_gives_exactly_zero_force():
    rope = _rope()
    far = (-50.0, 0.0, 2.0)                      # 53 m from the hand
    assert rope.force_at(0.99, (0.0, 0.0, 0.0), far) == (0.0, 0.0, 0.0)   # before
    d0 = _start(rope)
    assert rope.start_distance == d0 == 3.0
    # inside the window, the rope is L = d0 + slack - v t long: closer than that is slack
    for t in (1.0, 1.05, 1.099):
        length = d0 + SLACK - V_HAUL * (t - 1.0)
        x = ANCHOR[0] - (length - 1e-6)
        assert rope.force_at(t, (0.5, -0.3, 0.2), (x, 0.0, 2.0)) == (0.0, 0.0, 0.0)
        assert rope.tension(t, (0.0, 0.0, 0.0), (ANCHOR[0] - 0.5, 0.0, 2.0)) == 0.0
    # after the window the demonstrator has let go, however far away the vehicle is
    assert rope.force_at(3.0, (-9.0, 0.0, 0.0), far) == (0.0, 0.0, 0.0)
    assert rope.force_at(1e3, (0.0, 0.0, 0.0), far) == (0.0, 0.0, 0.0)
    assert rope.window() == (1.0, 3.0)


def test_taut_rope_pulls_along_itself_towards_the_hand_with_the_spring_damper_tension():
    rope = _rope(pull=25.0)
    d0 = _start(rope)
    rng = np.random.default_rng(1)
    for t in (1.15, 1.25, 1.39, 1.5, 2.9):
        hauled = min(V_HAUL * (t - 1.0), HAUL)
        length_rate = -V_HAUL if V_HAUL * (t - 1.0) < HAUL else 0.0
        length = d0 + SLACK - hauled
        for _ in range(20):
            u = rng.normal(size=3)
            u /= np.linalg.norm(u)                    # hand -> vehicle direction
            stretch = rng.uniform(0.001, 0.02)       # k e = 1 .. 20 N < 25 N
            p = np.array(ANCHOR) + (length + stretch) * u
            v = rng.normal(0.0, 0.3, 3)
            d_rate = float(v @ u)                    # moving away from the hand: d' > 0
            expected = K * stretch + C * (d_rate - length_rate)
            f = np.array(rope.force_at(t, v, p))
            if expected <= 0.0:
                assert not f.any()
                continue
            assert_allclose(np.linalg.norm(f), expected, rtol=1e-9)
            assert_allclose(f / np.linalg.norm(f), -u, atol=1e-12)     # towards the hand
    # stretched beyond the pull force the rope slips through the hand: the spring part
    # stays at pull_force, the damper adds to it
    t, length = 2.0, d0 + SLACK - HAUL
    f = rope.force_at(t, (-0.2, 0.0, 0.0), (ANCHOR[0] - length - 0.5, 0.0, 2.0))
    assert_allclose(f, (25.0 + C * 0.2, 0.0, 0.0), rtol=1e-12)


def test_the_rope_never_pushes():
    rope = _rope(pull=15.0)
    _start(rope)
    rng = np.random.default_rng(2)
    for _ in range(2000):
        t = rng.uniform(0.5, 3.5)
        p = np.array(ANCHOR) + rng.normal(0.0, 2.0, 3)
        v = rng.normal(0.0, 3.0, 3)                  # fast, often towards the hand
        f = np.array(rope.force_at(t, v, p))
        tension = rope.tension(t, v, p)
        assert tension >= 0.0 and np.linalg.norm(f) == pytest.approx(tension)
        assert float(f @ (np.array(ANCHOR) - p)) >= 0.0          # never away from the hand
    # taut but moving towards the hand faster than it hauls: the damper would push
    assert rope.tension(1.5, (1.0 + 5.0, 0.0, 0.0), (ANCHOR[0] - 2.701, 0.0, 2.0)) == 0.0


def test_the_model_needs_the_vehicle_position():
    model = DisturbanceModel([_rope()])
    with pytest.raises(ValueError, match='position'):
        model.force(1.5, (0.0, 0.0, 0.0))
    assert model.force(0.5, (0.0, 0.0, 0.0), position=(0.0, 0.0, 2.0)) == (0.0, 0.0, 0.0)


@pytest.mark.parametrize('pull', [15.0, 25.0])
@pytest.mark.parametrize('anchor', [(2.0, 0.0, 1.0), (-1.5, 1.5, 0.0), (0.0, -3.0, 3.0)])
def test_a_hovering_vehicle_is_drawn_in_a_bounded_distance(pull, anchor):
    # The rope pulls only while d > L(t) >= d0 + slack - haul_length, so it draws the
    # vehicle at most haul_length - slack = 0.3 m closer to the hand, plus its stretch
    # (at most pull / k). Then the vehicle coasts: at most at the haul speed plus the
    # spring's recoil speed pull / sqrt(k m), for the ~0.3 s the lean takes to build
    # (two ATC_INPUT_TC), then braking at the tilt limit g tan 30 deg.
    vehicle = QuadrotorParams()
    v_max = V_HAUL + pull / math.sqrt(K * vehicle.mass)
    bound = (HAUL - SLACK) + pull / K + 2 * vehicle.tau_attitude * v_max \
        + v_max ** 2 / (2 * vehicle.gravity * vehicle.lean_max)
    assert bound < 1.1
    rope = Tether(anchor, pull, 2.0, K, C, SLACK, V_HAUL, HAUL, start_time=0.5)
    world = SimWorld((0.0, 0.0, 2.0), disturbances=DisturbanceModel([rope]))
    world.start_maneuver()
    p0, tensions, moved = world.position.copy(), [], 0.0
    for _ in range(5000):                       # 10 s: the window is 0.5 .. 2.5 s
        t_rel = world.time
        world.step(0.002)
        moved = max(moved, float(np.linalg.norm(world.position - p0)))
        tensions.append((t_rel, float(np.linalg.norm(world.external_force))))
    assert 0.1 < moved < bound          # a tug (and the rebound after it), not tens of m
    inside = [f for t, f in tensions if 0.5 <= t < 2.5]
    assert all(f == 0.0 for t, f in tensions if not 0.5 <= t < 2.5)   # slack outside
    # the tug reaches the pull force (the damper may add to it)
    assert pull <= max(inside) <= pull + C * (V_HAUL + v_max)
    assert float(np.linalg.norm(world.position - p0)) < 0.05         # and it returns


def test_the_same_force_as_an_impulse_drags_the_vehicle_away():
    # The former stand-in, for scale: 25 N for 2 s is 3x what the tilt limit resists
    world = SimWorld((0.0, 0.0, 2.0), disturbances=DisturbanceModel(
        [ImpulseForce((25.0, 0.0, 0.0), 2.0, start_time=0.5)]))
    world.start_maneuver()
    world.advance(5.0, 0.002)
    assert np.linalg.norm(world.position - (0.0, 0.0, 2.0)) > 5.0


def _scenario(name):
    return load_scenario(os.path.join(scenario_dir(), name + '.yaml'))


@pytest.mark.parametrize('name, around', [('vd_pull', 'pad'), ('ve_moving_pull', 'vehicle')])
def test_the_seed_draws_the_rope_reproducibly(name, around):
    sc = _scenario(name)
    centre = sc.pad_start if around == 'pad' else sc.vehicle_start
    ropes = [sc.make_disturbances(seed).items[0] for seed in range(10)]
    again = [sc.make_disturbances(seed).items[0] for seed in range(10)]
    for a, b in zip(ropes, again):      # one seed, one rope: OTSA and NOA meet the same
        assert (a.anchor, a.pull_force, a.start_phase) == (b.anchor, b.pull_force,
                                                           b.start_phase)
    for r in ropes:
        assert isinstance(r, Tether) and r.kind == 'tether' and r.duration == 2.0
        assert 15.0 <= r.pull_force <= 25.0 and 0.1 <= r.start_phase <= 0.8
        assert 2.0 <= math.hypot(r.anchor[0] - centre[0], r.anchor[1] - centre[1]) <= 3.0
        assert r.anchor[2] == 1.0
    assert len({r.anchor for r in ropes}) == len({r.pull_force for r in ropes}) == 10
    assert len({r.start_phase for r in ropes}) == 10
    bearings = [math.atan2(r.anchor[1] - centre[1], r.anchor[0] - centre[0]) for r in ropes]
    assert max(bearings) - min(bearings) > math.pi       # all around, not one side


def _with_tether(**fields):
    entry = {'type': 'tether', 'pull_force': [15.0, 25.0], 'anchor_distance': 2.5,
             'start_phase': 0.5}
    entry.update(fields)
    return {'name': 'x', 'description': 'y', 'vehicle': {'start': [0.0, 0.0, 2.0]},
            'pad': {'start': [1.0, 0.0, 0.0]},
            'disturbances': [{k: v for k, v in entry.items() if v is not None}]}


def test_a_fixed_anchor_is_relative_to_the_pad_start(tmp_path):
    path = tmp_path / 'rope.yaml'
    path.write_text(yaml.safe_dump(_with_tether(anchor=[0.5, 2.0, 1.2], anchor_distance=None,
                                                pull_force=20.0, start_phase=None,
                                                start_time=1.5)))
    (rope,) = load_scenario(path).make_disturbances(3).items
    assert rope.anchor == (1.5, 2.0, 1.2) and rope.pull_force == 20.0
    assert rope.start_time == 1.5 and rope.window() == (1.5, 3.5)
    # the defaults are the scenario files' values
    assert (rope.stiffness, rope.damping, rope.slack, rope.haul_speed, rope.haul_length) \
        == (K, C, SLACK, V_HAUL, HAUL)


@pytest.mark.parametrize('fields, field, expected', [
    ({'pull_force': None}, 'disturbances[0].pull_force', 'required'),
    ({'pull_force': [25.0, 15.0]}, 'disturbances[0].pull_force[1]', 'in [25, 1000]'),
    ({'anchor_distance': None}, 'disturbances[0].anchor', "or 'anchor_distance'"),
    ({'anchor': [1.0, 0.0, 1.0]}, 'disturbances[0].anchor_distance', "no value with 'anchor'"),
    ({'anchor_distance': 0.0}, 'disturbances[0].anchor_distance', 'in [0.1, 100]'),
    ({'anchor_around': 'pilot'}, 'disturbances[0].anchor_around', "one of 'pad_start'"),
    ({'anchor_height': -1.0}, 'disturbances[0].anchor_height', 'in [0, 100]'),
    ({'stiffness': 1e6}, 'disturbances[0].stiffness', 'in [1, 10000]'),
    ({'damping': -1.0}, 'disturbances[0].damping', 'in [0, 1000]'),
    ({'haul_length': 0.05}, 'disturbances[0].haul_length', 'more than slack = 0.1 m'),
    ({'haul_speed': 'fast'}, 'disturbances[0].haul_speed', 'a finite number'),
    ({'start_time': 1.0}, 'disturbances[0].start_phase', 'exactly one'),
    ({'lenght': 3.0}, 'disturbances[0].lenght', 'no such field'),
])
def test_bad_tether_fields_are_refused_naming_the_field(tmp_path, fields, field, expected):
    path = tmp_path / 'bad_rope.yaml'
    path.write_text(yaml.safe_dump(_with_tether(**fields)))
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    message = str(info.value)
    assert message.startswith(f'{path}: field {field!r}: expected ')
    assert expected in message


def test_the_rope_class_checks_its_own_parameters():
    with pytest.raises(ValueError, match='haul_length'):
        _rope(haul_length=0.1)
    with pytest.raises(ValueError, match='stiffness'):
        _rope(stiffness=-5.0)
    with pytest.raises(ValueError, match='exactly one of start_phase and start_time'):
        _rope(start_phase=0.5)
    with pytest.raises(ValueError, match='anchor'):
        _rope(anchor=(0.0, math.nan, 1.0))
