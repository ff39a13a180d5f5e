"""
DMP-OTSA-R (mode 'robust') on the simulated airframe: the claims of docs/robust.md.

Each is a small set of the scenario's own seeds (the full 20-seed figures are
reproduce_paper's); the assertions are orderings and named outcomes.
"""

import os

import numpy as np
import pytest

from dmp_otsa_ros.sim.loop import RunOutcome
from dmp_otsa_ros.sim.runner import run_scenario
from dmp_otsa_ros.sim.scenario import load_scenario, scenario_dir

NOMINAL = 9.66     # s: the maneuver's duration without error at the IV-B start distance


def _load(stem):
    return load_scenario(os.path.join(scenario_dir(), stem + '.yaml'))


def _wind(level):
    return dict(_load('ivb_wind_sweep').variants())[level]


def test_robust_lands_the_impulse_within_the_papers_otsa_error():
    r = run_scenario(_load('ivb_impulse'), 'robust', record=False)
    assert r.outcome == RunOutcome.DONE and r.landed
    assert r.final_error_m * 100.0 <= 3.48            # the paper's OTSA, Fig. 3
    assert r.duration_s <= 3.0 * NOMINAL


@pytest.mark.parametrize('level', [0.2, 0.4])
def test_robust_beats_noa_and_otsa_in_wind(level):
    sc = _wind(level)
    seeds = sc.run_seeds()[:3]
    td = {mode: [run_scenario(sc, mode, seed, record=False).touchdown_error_m
                 for seed in seeds] for mode in ('robust', 'noa', 'otsa')}
    assert all(np.isfinite(td['robust']))
    assert np.median(td['robust']) < np.median(td['noa'])     # more accurate than NOA
    assert max(td['robust']) < max(td['otsa'])                # and never as far off as OTSA


def test_robust_ends_a_wind_it_cannot_hold_against_with_a_named_outcome():
    r = run_scenario(_wind(0.6), 'robust', record=False)
    assert r.outcome == RunOutcome.OFF_TRACK, r.reason
    assert 'off track' in r.reason and 'max_residual' in r.reason
    assert r.duration_s <= 3.0 * NOMINAL
    assert not r.landed
