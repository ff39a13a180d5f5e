"""landing_sim as a user runs it: a subprocess, its JSON line, its files, its exit status."""

import csv
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

ROOT = Path(__file__).resolve().parents[2]
KEYS = {'scenario', 'mode', 'landed', 'final_error_m', 'final_error_xy_m', 'duration_s',
        'max_tracking_error_m'}


def _landing_sim(*args, timeout=120):
    env = dict(os.environ)
    env['PYTHONPATH'] = os.pathsep.join([str(ROOT)] + [p for p in [env.get('PYTHONPATH')] if p])
    # a domain of its own, next to the test run's (test/conftest.py)
    env['ROS_DOMAIN_ID'] = str(1 + (int(env.get('ROS_DOMAIN_ID', '0')) + 50) % 100)
    return subprocess.run([sys.executable, '-m', 'dmp_otsa_ros.cli.landing_sim', *args],
                          capture_output=True, text=True, timeout=timeout, env=env)


def test_short_scenario_json_files_and_exit_status(tmp_path):
    scenario = tmp_path / 'short.yaml'
    scenario.write_text(yaml.safe_dump({
        'name': 'short', 'description': 'a quick stationary landing with a small push',
        'vehicle': {'start': [0.0, 0.0, 1.5]}, 'pad': {'start': [0.5, -0.5, 0.1]},
        'disturbances': [{'type': 'impulse', 'force': [0.0, 1.0, 0.0], 'duration': 0.5,
                          'start_phase': 0.5}],
        'limits': {'hold_after_done': 2.0}, 'planner': {'demo_duration': 2.5}}))
    out = tmp_path / 'out'
    proc = _landing_sim('--scenario', str(scenario), '--mode', 'noa', '--json', '--out',
                        str(out))
    assert proc.returncode == 0, proc.stderr[-2000:]
    lines = proc.stdout.strip().splitlines()
    result = json.loads(lines[-1])
    assert KEYS <= set(result)
    assert result['scenario'] == 'short' and result['mode'] == 'noa'
    assert result['outcome'] == 'done' and result['landed'] is True
    assert 0.0 <= result['final_error_xy_m'] <= result['final_error_m'] < 0.15
    assert 1.0 < result['duration_s'] < 10.0
    assert 0.0 < result['max_tracking_error_m'] < 1.0
    assert len(result['pushes']) == 1
    assert any(line.startswith('t=') and 'LANDING' in line for line in lines)  # progress
    assert any(line.startswith('outcome: DONE') for line in lines)
    assert json.loads((out / 'result.json').read_text()) == result
    assert (out / 'landing_sim.png').stat().st_size > 10_000
    with open(out / 'topics' / 'planner_setpoint.csv', newline='') as f:
        rows = list(csv.reader(f))
    assert rows[0][:3] == ['t_rx', 'stamp', 'x'] and len(rows) > 100
    for name in ('vehicle_odometry', 'goal_pose', 'goal_odometry', 'planner_state',
                 'planner_phase', 'planner_tau', 'clock'):
        assert (out / 'topics' / f'{name}.csv').exists()
    assert (out / 'truth.csv').exists()
    # run.mcap: every topic of the graph, the setpoints as in the CSV
    with open(out / 'run.mcap', 'rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        topics = {c.topic for c in reader.get_summary().channels.values()}
        setpoints = [m for _, c, _, m in reader.iter_decoded_messages(
            topics=['/planner/setpoint'], log_time_order=True)]
    assert {'/clock', '/diagnostics', '/vehicle/odometry', '/goal/pose', '/goal/odometry',
            '/planner/setpoint', '/planner/state', '/planner/phase', '/planner/tau'} <= topics
    # the same messages as the CSV's, field for field (the two subscriptions may each miss
    # the last one or two, in flight when the run ended)
    csv_rows = {round(float(r[1]) * 1e9): [float(v) for v in r[2:5]] for r in rows[1:]}
    common = 0
    for m in setpoints:
        t = m.points[0].transforms[0].translation
        key = m.header.stamp.sec * 10 ** 9 + m.header.stamp.nanosec
        if key in csv_rows:
            common += 1
            assert [t.x, t.y, t.z] == pytest.approx(csv_rows[key], abs=1e-12)
    assert common >= len(csv_rows) - 3 and len(setpoints) <= len(csv_rows) + 3


def test_bad_scenario_is_an_error_naming_it(tmp_path):
    proc = _landing_sim('--scenario', 'no_such_scenario', '--out', str(tmp_path), timeout=60)
    assert proc.returncode == 1
    assert "'scenario' = 'no_such_scenario'" in proc.stderr


def test_no_mcap_flag_skips_the_recording():
    from dmp_otsa_ros.cli.landing_sim import _mcap_path, _parser
    assert _mcap_path(_parser().parse_args(['--out', 'o'])) == os.path.join('o', 'run.mcap')
    assert _mcap_path(_parser().parse_args(['--out', 'o', '--no-mcap'])) is None
