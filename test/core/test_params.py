"""Planner parameters: defaults, validation, and config/planner.yaml agreeing with them."""

import math
from pathlib import Path

import pytest
import yaml

from dmp_otsa_ros.core.params import PLANNER_PARAM_SPECS, PlannerParams

CONFIG = Path(__file__).resolve().parents[2] / 'config' / 'planner.yaml'

TABLE_I = {'alpha_y': 25.0, 'beta_y': 6.25, 'alpha_x': 4.6052, 'n_basis': 300,
           'kappa_tau': 10.0, 'k_c': 150.0, 'alpha_e': 0.98, 'tau_g_max': 8.0,
           'tau_g_min': 1.732, 'rate_hz': 100.0, 's_end': 0.01, 'mode': 'otsa',
           'demo_start': [0.0, 0.0, 0.0], 'demo_goal': [1.0, 1.0, 1.0],
           'demo_duration': 4.83, 'demo_tm_ratio': 0.5, 'demo_ts_ratio': 0.1}


def test_defaults_are_table_one():
    d = PlannerParams().as_dict()
    for name, value in TABLE_I.items():
        assert d[name] == value, name


def test_config_file_holds_the_same_defaults():
    doc = yaml.safe_load(CONFIG.read_text())
    values = doc['planner_node']['ros__parameters']
    defaults = PlannerParams().as_dict()
    for name in PLANNER_PARAM_SPECS:
        assert name in values, f'{name} missing from {CONFIG.name}'
        assert values[name] == defaults[name], name
    assert PlannerParams.from_mapping({k: values[k] for k in PLANNER_PARAM_SPECS})


def test_config_file_holds_the_supervisor_defaults_and_nothing_unknown():
    from dmp_otsa_ros.core.supervisor import SUPERVISOR_PARAM_SPECS
    values = yaml.safe_load(CONFIG.read_text())['planner_node']['ros__parameters']
    for name, spec in SUPERVISOR_PARAM_SPECS.items():
        assert values.get(name) == spec.default, name
    assert set(values) <= set(PLANNER_PARAM_SPECS) | set(SUPERVISOR_PARAM_SPECS)


def test_every_spec_default_is_inside_its_range():
    for spec in PLANNER_PARAM_SPECS.values():
        assert spec.validate(spec.default) is not None
        assert spec.description


@pytest.mark.parametrize('name', [n for n, s in PLANNER_PARAM_SPECS.items()
                                  if s.kind in ('float', 'int')])
def test_out_of_range_values_name_parameter_value_and_range(name):
    spec = PLANNER_PARAM_SPECS[name]
    for bad in (spec.high * 2 + 1, spec.low - 1.0, math.nan):
        with pytest.raises(ValueError, match=rf"'{name}' = nan|'{name}' = -?[0-9.e+]+ is out "
                                             rf'of range: allowed \[.*\]') as err:
            PlannerParams(**{name: bad})
        assert name in str(err.value)


def test_other_validation_errors():
    with pytest.raises(ValueError, match=r"'mode' = 'fast' is invalid: allowed one of 'otsa'"):
        PlannerParams(mode='fast')
    with pytest.raises(ValueError, match=r"'n_basis' = 2\.5 is invalid: allowed an integer"):
        PlannerParams(n_basis=2.5)
    with pytest.raises(ValueError, match=r"'alpha_y' = True is invalid"):
        PlannerParams(alpha_y=True)
    with pytest.raises(ValueError, match=r"'demo_goal' = .* expected 3 finite numbers"):
        PlannerParams(demo_goal=(1.0, 1.0))
    with pytest.raises(ValueError, match=r"'demo_start' = .* expected 3 finite numbers"):
        PlannerParams(demo_start=(0.0, math.inf, 0.0))
    with pytest.raises(ValueError, match='tau_g_min = 9.0 is out of range: allowed at most '
                                         'tau_g_max = 8.0'):
        PlannerParams(tau_g_min=9.0)
    with pytest.raises(ValueError, match='demo_ts_ratio = 0.6 .* below demo_tm_ratio = 0.5'):
        PlannerParams(demo_ts_ratio=0.6)
    with pytest.raises(ValueError, match='demo_goal .* must differ from demo_start'):
        PlannerParams(demo_goal=(0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match=r"unknown planner parameter\(s\) \['alpha'\]"):
        PlannerParams.from_mapping({'alpha': 1.0})


def test_mode_is_case_insensitive_and_replace_validates():
    assert PlannerParams(mode='NOA').mode == 'noa'
    with pytest.raises(ValueError, match='k_c'):
        PlannerParams().replace(k_c=-1.0)
