"""
Test-sized runs of the paper's experiments through the closed loop, and the CLI.

The orderings asserted are the ones the paper (and the issue) expect and that
hold on this simulator: in IV-B OTSA's end-of-maneuver error is at most 5 cm and
at least 3x smaller than NOA's; at F/mg = 0.2 OTSA's mean touchdown error over
the sweep's seeds is below NOA's; in IV-C OTSA lands on the moving pad.
"""

import json
import math
import os

import numpy as np
import pytest

from dmp_otsa_ros.cli import reproduce_paper
from dmp_otsa_ros.sim.runner import run_scenario
from dmp_otsa_ros.sim.scenario import load_scenario, scenario_dir


def _load(stem):
    return load_scenario(os.path.join(scenario_dir(), stem + '.yaml'))


@pytest.fixture(scope='module')
def ivb():
    sc = _load('ivb_impulse')
    return {mode: run_scenario(sc, mode) for mode in ('otsa', 'noa')}


def test_ivb_impulse_otsa_beats_noa(ivb):
    otsa, noa = ivb['otsa'], ivb['noa']
    assert otsa.outcome == noa.outcome == 'done'
    assert otsa.final_error_m <= 0.05
    assert otsa.final_error_m * 3.0 <= noa.final_error_m
    assert otsa.duration_s > noa.duration_s      # OTSA slows down to recover
    assert otsa.max_tau_s > noa.max_tau_s
    assert otsa.landed and noa.landed


def test_ivb_push_window_and_series(ivb):
    r = ivb['otsa']
    s = r.series
    (start, end), = r.windows
    assert end - start == pytest.approx(3.0)
    i = int(np.searchsorted(s['t'], start))
    assert s['s'][i] <= 0.2 < s['s'][i - 1]      # pushed from the first s <= 0.2
    inside = (s['t'] > start + 0.02) & (s['t'] < end - 0.02)
    assert np.allclose(s['force'][inside], [-1.0, 1.0, 0.0])
    assert len(s['t']) == len(s['position']) == len(s['tau'])
    assert r.max_tracking_error_m == pytest.approx(
        np.max(np.linalg.norm(s['position'] - s['sp_position'], axis=1)[s['planning'] > 0]),
        rel=1e-9)


def test_a_landed_vehicle_stays_put_in_the_run(ivb):
    r = ivb['noa']
    s = r.series
    after = s['t'] > r.touchdown_time_s + 1e-9
    assert after.any() or r.touchdown_time_s >= s['t'][-1] - 0.02
    if after.any():
        assert np.ptp(s['position'][after], axis=0).max() == 0.0


def test_wind_otsa_better_than_noa_at_a_nonzero_level():
    sweep = _load('ivb_wind_sweep')
    sc = sweep.with_force_ratio(0.2)
    errors = {mode: [run_scenario(sc, mode, seed, record=False).touchdown_error_m
                     for seed in sweep.run_seeds()] for mode in ('otsa', 'noa')}
    assert all(math.isfinite(e) for e in errors['otsa'] + errors['noa'])
    assert np.mean(errors['otsa']) < np.mean(errors['noa'])


def test_ivc_otsa_lands_on_the_moving_pad():
    sc = _load('ivc_moving_goal')
    r = run_scenario(sc, 'otsa')
    assert r.outcome == 'done' and r.landed and r.landed_on == 'pad'
    assert r.wait_s == pytest.approx(3.0 / 0.4, abs=0.02)   # pad from y = -3 to 0 at 0.4 m/s
    s = r.series
    assert abs(s['pad'][0, 1]) <= 0.02                        # started at [-1, 0, 0]
    assert r.touchdown_error_xy_m < 0.5 * sc.pad_width


def test_trigger_timeout_aborts():
    sc = _load('ivc_moving_goal')
    import dataclasses
    sc = dataclasses.replace(sc, trigger=dataclasses.replace(sc.trigger, position=(5.0, 0, 0),
                                                             timeout=1.0))
    r = run_scenario(sc, 'otsa', record=False)
    assert r.outcome == 'aborted' and 'did not fire' in r.reason and not r.landed


def test_reproduce_paper_quick_json(tmp_path, capsys):
    out = tmp_path / 'figs'
    assert reproduce_paper.main(['--quick', '--json', '--out', str(out)]) == 0
    captured = capsys.readouterr()
    lines = captured.out.strip().splitlines()
    summary = json.loads(lines[-1])
    assert summary['quick'] is True
    assert summary['landings'] == len(summary['runs']) > 10
    assert summary['speedup'] > 1.0
    scenarios = {row['scenario'] for row in summary['rows']}
    assert scenarios == {e[0] for e in reproduce_paper.EXPERIMENTS}
    ivb = next(r for r in summary['rows'] if r['scenario'] == 'ivb_impulse')
    assert ivb['paper_noa'] == '17.55' and ivb['paper_otsa'] == '3.48'
    assert ivb['otsa']['mean_cm'] < ivb['noa']['mean_cm']
    assert 'speed-up' in captured.out and 'IV-B impulse' in captured.out
    assert captured.err.count('/') >= summary['landings']     # progress on stderr
    names = sorted(os.listdir(out))
    for png in ('fig3_ivb_impulse.png', 'fig4_wind_sweep.png', 'fig5_ivc_otsa.png',
                'fig6_ivc_noa.png'):
        assert png in names and (out / png).stat().st_size > 10000
    assert json.loads((out / 'results.json').read_text())['landings'] == summary['landings']


def test_reproduce_paper_refuses_a_bad_scenario_dir(tmp_path, capsys):
    (tmp_path / 'ivb_impulse.yaml').write_text('name: x\n')
    assert reproduce_paper.main(['--no-figures', '--scenario-dir', str(tmp_path)]) == 2
    assert 'ivb_impulse.yaml' in capsys.readouterr().err
