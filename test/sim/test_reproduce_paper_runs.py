"""
reproduce_paper's seeded runs: modes, seeds, the pool, the statistics of a row.

Tiny sets only (a few landings each): the full default set is what the docs measure.
"""

import dataclasses
import json
import math
import os
from types import SimpleNamespace

import numpy as np
import pytest

from dmp_otsa_ros.cli import reproduce_paper as rp
from dmp_otsa_ros.core.params import PLANNER_PARAM_SPECS
from dmp_otsa_ros.sim.loop import RunOutcome
from dmp_otsa_ros.sim.scenario import load_scenario, scenario_dir


def _load(stem):
    return load_scenario(os.path.join(scenario_dir(), stem + '.yaml'))


def _run(outcome, final_cm, touchdown_cm=math.nan, landed=False, duration=10.0, nominal=8.0):
    return SimpleNamespace(outcome=RunOutcome(outcome), final_error_m=final_cm / 100.0,
                           touchdown_error_m=touchdown_cm / 100.0, landed=landed,
                           duration_s=duration, max_tau_s=12.0, nominal_s=nominal)


def test_longest_maneuver_over_its_nominal_duration():
    runs = [_run('done', 1.0, duration=10.0, nominal=8.0),
            _run('done', 1.0, duration=20.0, nominal=8.0),
            _run('done', 1.0, duration=5.0, nominal=math.nan)]     # never started: left out
    assert rp._stats(runs, 'final')['longest_x_nominal'] == pytest.approx(2.5)
    assert rp._stats(runs[2:], 'final')['longest_x_nominal'] is None


def test_error_distribution_of_known_values():
    d = rp.error_distribution([float(v) for v in range(1, 11)] + [math.nan])
    assert d['n'] == 10 and d['missing'] == 1
    assert d['median_cm'] == 5.5
    assert d['p90_cm'] == pytest.approx(9.1)           # linear interpolation, 0.9 * 9 + 1
    assert d['worst_cm'] == 10.0
    assert d['mean_cm'] == 5.5 and d['std_cm'] == pytest.approx(np.std(np.arange(1, 11)))
    empty = rp.error_distribution([math.nan])
    assert empty['median_cm'] is None and empty['worst_cm'] is None and empty['missing'] == 1


def test_row_stats_keep_the_runs_that_did_not_land():
    # three landings on the pad, one ceiling abort without a touchdown (200 cm off when
    # the maneuver ended), one touchdown off the pad
    runs = [_run('done', 2.0, 1.0, True), _run('done', 4.0, 3.0, True),
            _run('done', 6.0, 5.0, True), _run('ceiling', 200.0),
            _run('done', 80.0, 70.0, False)]
    st = rp._stats(runs, 'touchdown')
    assert st['runs'] == 5 and st['landed_on_pad'] == 3 and st['landing_rate'] == 0.6
    assert st['outcomes'] == {'done': 4, 'ceiling': 1}
    assert st['errors_cm'] == [1.0, 3.0, 5.0, 200.0, 70.0]   # the abort counts, at its end
    assert st['error_sources'] == {'touchdown': 4, 'end': 1}
    assert st['median_cm'] == 5.0 and st['worst_cm'] == 200.0
    assert st['p90_cm'] == pytest.approx(70.0 + 0.6 * 130.0)
    assert st['done_mean_cm'] == pytest.approx(np.mean([1.0, 3.0, 5.0, 70.0]))
    # an end-of-maneuver row counts every run with its end-of-maneuver error
    end = rp._stats(runs, 'final')
    assert end['errors_cm'] == [2.0, 4.0, 6.0, 200.0, 80.0]
    assert end['error_sources'] == {'end': 5}
    # and the table says how the errors were counted, and the outcomes
    row = {'experiment': 'x', 'metric': 'm', 'paper': {'otsa': '-'}, 'otsa': st}
    table = rp._table([row], ('otsa',))
    assert 'errors from' in table.splitlines()[0]
    assert '4 td + 1 end' in table and '4 done, 1 ceiling' in table and '3/5' in table
    assert 'end-of-maneuver error' in rp.TABLE_NOTE


def test_a_planner_named_abort_is_counted_under_its_name():
    named = _run('aborted', 150.0)
    named.planner_outcome = 'retries_exhausted'         # e.g. a new mode's own outcome
    plain = _run('aborted', 120.0)
    plain.planner_outcome = 'running'                    # a trigger timeout, say
    ceiling = _run('ceiling', 250.0)
    ceiling.planner_outcome = 'ceiling'
    st = rp._stats([named, plain, ceiling], 'final')
    assert st['outcomes'] == {'retries_exhausted': 1, 'aborted': 1, 'ceiling': 1}
    assert st['run_outcomes'] == ['retries_exhausted', 'aborted', 'ceiling']


def test_every_mode_of_the_spec_is_flown_and_named(monkeypatch):
    assert rp.available_modes() == ('noa', 'otsa') or 'robust' in rp.available_modes()
    spec = PLANNER_PARAM_SPECS['mode']
    monkeypatch.setitem(PLANNER_PARAM_SPECS, 'mode', dataclasses.replace(
        spec, choices=('otsa', 'noa', 'robust', 'other')))
    assert rp.available_modes() == ('noa', 'otsa', 'robust', 'other')
    assert rp.mode_name('robust') == 'DMP-OTSA-R' and rp.mode_colour('robust') == 'tab:green'
    assert rp.mode_name('other') == 'DMP-OTHER'
    assert rp.mode_colour('other') not in rp.MODE_COLOURS.values()
    assert rp._modes_arg('robust,noa') == ('robust', 'noa')


def test_modes_and_runs_are_honoured(capsys):
    assert rp.main(['--quick', '--runs', '1', '--modes', 'otsa', '--jobs', '1',
                    '--no-figures', '--json']) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary['modes'] == ['otsa'] and summary['runs_per_row'] == 1
    assert summary['landings'] == len(summary['rows']) == len(summary['runs'])
    assert {r['mode'] for r in summary['runs']} == {'otsa'}
    for row in summary['rows']:
        assert row['otsa']['runs'] == 1 and 'noa' not in row
        assert len(row['otsa']['errors_cm']) == 1


def test_an_unknown_mode_is_refused_by_name(capsys):
    with pytest.raises(SystemExit) as exc:
        rp.main(['--modes', 'otsa,bogus', '--no-figures'])
    assert exc.value.code == 2
    assert "unknown planner mode(s) bogus" in capsys.readouterr().err


def test_the_job_count_does_not_change_the_results():
    sc = _load('ivb_impulse').with_runs(2)
    plan = [(rp.EXPERIMENTS[0], None, sc)]
    tasks = rp._tasks(plan, ('otsa', 'noa'))
    assert [(t[3], t[4]) for t in tasks] == [('otsa', 0), ('otsa', 1), ('noa', 0), ('noa', 1)]
    shown = []
    progress = SimpleNamespace(show=lambda label, r: shown.append(label))
    one = rp.fly(tasks, 1)
    two = rp.fly(tasks, 2, progress)
    assert len(shown) == 4                              # one progress line per landing
    for (a, _), (b, _) in zip(one, two):
        ma, mb = a.metrics(), b.metrics()
        ma.pop('wall_time_s')
        mb.pop('wall_time_s')
        assert ma == mb
    assert one[0][0].series and not one[1][0].series    # the first seed recorded only
    np.testing.assert_array_equal(one[0][0].series['position'], two[0][0].series['position'])


def test_seeds_vary_the_push_timing_and_the_pad_noise():
    ivb, ivc = _load('ivb_impulse'), _load('ivc_moving_goal')
    phases = [rp.push_phase(ivb, seed) for seed in ivb.with_runs(20).run_seeds()]
    assert len(set(phases)) == 20 and all(0.18 <= p <= 0.22 for p in phases)
    assert abs(np.mean(phases) - 0.2) < 0.01                 # around the paper's s = 0.2
    a, b = rp.push_phase(ivc, 0), rp.push_phase(ivc, 1)
    assert a != b and 0.04 <= a <= 0.06 and 0.04 <= b <= 0.06
    # the moving pads fly on the goal tracker fed by a seeded noisy sensor
    assert rp.uses_tracker(ivc) and rp.uses_tracker(_load('ve_moving'))
    assert not rp.uses_tracker(ivb)
    pad = ivc.make_pad()
    first = [ivc.make_sensor(pad, seed).measure(0.0) for seed in (0, 1)]
    assert not np.array_equal(first[0].position, first[1].position)
    tasks = rp._tasks([(rp.EXPERIMENTS[2], None, ivc.with_runs(2))], ('otsa',))
    assert all(t[6] for t in tasks)                          # the tracker flag goes along
