"""
Test-sized runs of the paper's experiments through the closed loop, and the CLI.

The orderings asserted are the ones the paper (and the issue) expect and that
hold on this simulator: in IV-B OTSA's end-of-maneuver error is at most 5 cm and
at least 3x smaller than NOA's; at F/mg = 0.2 OTSA's mean touchdown error over
the sweep's seeds is below NOA's; in IV-C OTSA lands on the moving pad.
"""

import dataclasses
import json
import math
import os

import numpy as np
import pytest

from dmp_otsa_ros.cli import reproduce_paper
from dmp_otsa_ros.sim.runner import run_scenario
from dmp_otsa_ros.sim.scenario import load_scenario, scenario_dir
from dmp_otsa_ros.sim.world import SimWorld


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
    # pushed from the tick after the first s <= the drawn start phase (0.2 +- 0.02):
    # the phase reaches the airframe after that tick's step (as planner/phase does in
    # the lock-stepped graph)
    phase = reproduce_paper.push_phase(_load('ivb_impulse'), r.seed)
    assert 0.18 <= phase <= 0.22
    assert s['s'][i - 1] <= phase < s['s'][i - 2]
    inside = (s['t'] > start + 0.02) & (s['t'] < end - 0.02)
    assert np.allclose(s['force'][inside], [-1.0, 1.0, 0.0])


@pytest.mark.parametrize('mode', ['otsa', 'noa'])
def test_the_push_shows_in_the_tracking_error(ivb, mode):
    # The 1.4 N push for 3 s must knock the vehicle well off its setpoint, compared
    # with the same flight without it; and the runner's metric must agree with the
    # error the planner itself filtered (eq. 23: a low-pass of the same |y_s - y|,
    # against the setpoint of the tick before, so never above the metric's maximum
    # by more than a tick's travel, and near it after a push much longer than the
    # filter's 0.5 s).
    pushed = ivb[mode]
    calm = run_scenario(dataclasses.replace(_load('ivb_impulse'), disturbances=()), mode,
                        record=False)
    assert calm.outcome == 'done' and calm.max_tracking_error_m < 0.1
    assert pushed.max_tracking_error_m > max(0.2, 2.0 * calm.max_tracking_error_m)
    filtered = float(np.max(pushed.series['error']))
    assert 0.7 * pushed.max_tracking_error_m < filtered < pushed.max_tracking_error_m + 0.01


def test_a_landed_vehicle_stays_put_in_the_run():
    # The run ends at touchdown, so check it in the run's own world: IV-B's world
    # (its pad, its push), the LAND descent the runner flies after DONE, then the
    # push and a setpoint far away. A touched-down vehicle must not move at all.
    world = SimWorld.from_scenario(_load('ivb_impulse'))
    above = world.pad_position() + [0.1, -0.1, 0.5]
    world.set_setpoint(above)
    world.advance(8.0, 0.002)
    world.start_maneuver()
    world.land(world.position, yaw=0.0)
    while not world.landed and world.time < 20.0:
        world.land_tick(0.01)
        world.advance(0.01, 0.002)
    assert world.landed and world.quad.landed_on == 'pad'
    where = world.position
    world.set_phase(0.1)                                 # IV-B's push starts at s = 0.2
    world.set_setpoint((0.0, 0.0, 2.0))                  # and the controller pulls away
    pushed = []
    for _ in range(200):                                 # 2 s of the 3 s push
        world.advance(0.01, 0.002)
        pushed.append(np.linalg.norm(world.external_force))
    assert min(pushed) > 1.0                             # the 1.4 N push acted throughout
    np.testing.assert_array_equal(world.position, where)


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


def test_reproduce_paper_quick_json(tmp_path, capsys):
    out = tmp_path / 'figs'
    assert reproduce_paper.main(['--quick', '--runs', '1', '--json', '--out', str(out)]) == 0
    captured = capsys.readouterr()
    lines = captured.out.strip().splitlines()
    summary = json.loads(lines[-1])
    assert summary['quick'] is True
    assert summary['landings'] == len(summary['runs']) > 10
    assert summary['speedup'] > 1.0
    scenarios = {row['scenario'] for row in summary['rows']}
    assert scenarios == {e[0] for e in reproduce_paper.EXPERIMENTS}
    # The paper's column shows the figures each scenario file records from the paper
    # (two independent copies: the table's and the files' must agree).
    checked = 0
    for row in summary['rows']:
        paper = _load(row['scenario']).paper.get('final_error_cm')
        if paper:
            assert (float(row['paper_noa']), float(row['paper_otsa'])) == \
                (paper['noa'], paper['otsa']), row['scenario']
            checked += 1
    assert checked == 3                       # IV-B impulse, V-D wind, V-D pull
    ivb = next(r for r in summary['rows'] if r['scenario'] == 'ivb_impulse')
    assert ivb['otsa']['mean_cm'] < ivb['noa']['mean_cm']
    assert 'speed-up' in captured.out and 'IV-B impulse' in captured.out
    assert captured.err.count('/') >= summary['landings']     # progress on stderr
    names = sorted(os.listdir(out))
    for png in ('fig3_ivb_impulse.png', 'fig4_wind_sweep.png', 'fig5_ivc_otsa.png',
                'fig6_ivc_noa.png', 'fig_error_distributions.png'):
        assert png in names and (out / png).stat().st_size > 10000
    assert json.loads((out / 'results.json').read_text())['landings'] == summary['landings']


def test_reproduce_paper_refuses_a_bad_scenario_dir(tmp_path, capsys):
    (tmp_path / 'ivb_impulse.yaml').write_text('name: x\n')
    assert reproduce_paper.main(['--no-figures', '--scenario-dir', str(tmp_path)]) == 2
    assert 'ivb_impulse.yaml' in capsys.readouterr().err
