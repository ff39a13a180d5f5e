"""Scenario files load, say what the paper says, and bad ones are refused clearly."""

import math
import os

import pytest
import yaml

from dmp_otsa_ros.sim.disturbances import ImpulseForce, Wind
from dmp_otsa_ros.sim.scenario import (ScenarioError, list_scenarios, load_scenario,
                                       scenario_dir, scenario_from_mapping)

EXPECTED = {'ivb_impulse', 'ivb_wind_sweep', 'ivc_moving_goal', 'vd_wind', 'vd_pull',
            've_moving', 've_moving_pull'}


def test_every_scenario_file_loads():
    files = list_scenarios()
    assert EXPECTED <= set(files)
    for stem, path in files.items():
        sc = load_scenario(path)
        assert sc.name == stem
        assert sc.source == path
        pad = sc.make_pad()
        sc.make_disturbances()
        sc.make_sensor(pad)
        sc.planner_params('otsa')


def test_paper_values_in_the_files():
    d = scenario_dir()
    ivb = load_scenario(os.path.join(d, 'ivb_impulse.yaml'))
    assert ivb.vehicle_start == (0.0, 0.0, 2.0) and ivb.pad_start == (-2.0, 2.0, 0.0)
    (push,) = ivb.make_disturbances().items
    assert isinstance(push, ImpulseForce)
    assert push.force == (-1.0, 1.0, 0.0) and push.duration == 3.0
    # the paper's s = 0.2 is the centre of the per-seed timing jitter
    low, high = ivb.disturbances[0]['start_phase']
    assert (low + high) / 2 == pytest.approx(0.2) and high - low == pytest.approx(0.04)
    assert low <= push.start_phase <= high
    ivc = load_scenario(os.path.join(d, 'ivc_moving_goal.yaml'))
    pad = ivc.make_pad()
    assert tuple(pad.position(0.0)) == (-1.0, -3.0, 0.0)
    assert tuple(pad.velocity(1.0)) == (0.0, 0.4, 0.0)
    assert ivc.trigger.type == 'pad_reaches' and ivc.trigger.position == (-1.0, 0.0, 0.0)
    assert (pad.length, pad.width) == (0.9, 0.6)
    sweep = load_scenario(os.path.join(d, 'ivb_wind_sweep.yaml'))
    assert sweep.sweep_values == (0.0, 0.2, 0.4, 0.6, 0.8, 1.0) and sweep.runs == 5
    levels = [v for v, _ in sweep.variants()]
    assert levels == list(sweep.sweep_values)
    _, v = sweep.variants()[2]
    (wind,) = v.make_disturbances(sweep.seed).items
    assert isinstance(wind, Wind)
    assert wind.force_ratio() == pytest.approx(0.4)
    assert (wind.a_v, math.degrees(wind.a_phi), wind.period, wind.c_f, wind.mass) == \
        pytest.approx((0.1, 30.0, 30.0, 1.0, 1.5))
    ve = load_scenario(os.path.join(d, 've_moving.yaml'))
    assert ve.make_pad().path.max_speed <= 0.2
    assert ve.vehicle_start == (1.5, 1.0, 2.0)


def test_random_draws_follow_the_seed():
    sc = scenario_from_mapping({**_good(), 'disturbances': [
        {'type': 'impulse', 'magnitude': [15.0, 25.0], 'direction': 'random_horizontal',
         'duration': 2.0, 'start_phase': [0.1, 0.8]}]})
    a = sc.make_disturbances(7).items[0]
    b = sc.make_disturbances(7).items[0]
    c = sc.make_disturbances(8).items[0]
    assert a.force == b.force and a.start_phase == b.start_phase
    assert a.force != c.force
    assert 15.0 <= math.hypot(*a.force) <= 25.0 and a.force[2] == 0.0
    assert 0.1 <= a.start_phase <= 0.8


def _good():
    return {'name': 'x', 'description': 'y', 'vehicle': {'start': [0.0, 0.0, 2.0]},
            'pad': {'start': [1.0, 0.0, 0.0]}}


@pytest.mark.parametrize('change, field, expected', [
    (lambda d: d.pop('pad'), 'pad', 'required'),
    (lambda d: d['vehicle'].update(start=[0.0, 'a', 2.0]), 'vehicle.start', '3 finite numbers'),
    (lambda d: d['vehicle'].update(start=[0.0, 0.0]), 'vehicle.start', '3 finite numbers'),
    (lambda d: d['pad'].update(sise=1.0), 'pad.sise', 'no such field'),
    (lambda d: d.update(trigger={'type': 'pad_reaches'}), 'trigger.position', 'required'),
    (lambda d: d.update(trigger={'type': 'soon'}), 'trigger.type', "one of 'immediate'"),
    (lambda d: d['pad'].update(velocity=[0.5, 0.0, 0.0], max_speed=0.2), 'pad.velocity',
     'at most pad.max_speed'),
    (lambda d: d.update(disturbances=[{'type': 'impulse', 'force': [1, 0, 0], 'duration': 1}]),
     'disturbances[0].start_phase', 'exactly one'),
    (lambda d: d.update(disturbances=[{'type': 'wind', 'force_ratio': -1}]),
     'disturbances[0].force_ratio', 'in [0, 10]'),
    (lambda d: d.update(disturbances=[{'type': 'gust'}]), 'disturbances[0].type',
     "one of 'impulse', 'tether', 'wind'"),
    (lambda d: d.update(runs=0), 'runs', 'an integer in [1, 1000]'),
    (lambda d: d.update(sweep={'field': 'wind.force_ratio', 'values': [0.2]}), 'sweep.field',
     "'type: wind'"),
    (lambda d: d.update(planner={'k_c': -5.0}), 'planner', 'k_c'),
    (lambda d: d.update(planner={'mode': 'noa'}), 'planner.mode', 'other than mode'),
    (lambda d: d.update(measurement={'position_std': 'big'}), 'measurement.position_std',
     'a finite number'),
])
def test_bad_files_are_refused_naming_file_field_and_expectation(
        tmp_path, change, field, expected):
    data = _good()
    change(data)
    path = tmp_path / 'bad.yaml'
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    message = str(info.value)
    assert message.startswith(str(path) + ':')
    assert repr(field) in message or field in message
    assert expected in message


def test_unreadable_and_invalid_yaml(tmp_path):
    with pytest.raises(ScenarioError, match='cannot read'):
        load_scenario(tmp_path / 'missing.yaml')
    bad = tmp_path / 'broken.yaml'
    bad.write_text('name: [unclosed\n')
    with pytest.raises(ScenarioError, match='broken.yaml: not valid YAML'):
        load_scenario(bad)
    bad.write_text('- just\n- a list\n')
    with pytest.raises(ScenarioError, match='a mapping'):
        load_scenario(bad)


def test_a_good_mapping_builds():
    sc = scenario_from_mapping(_good(), 'inline')
    assert sc.trigger.type == 'immediate' and sc.runs == 1 and sc.disturbances == ()
