"""config/bridge.yaml agrees with BRIDGE_PARAM_SPECS; every spec is complete."""

from pathlib import Path

import yaml

from dmp_otsa_ros.mavlink.config import BRIDGE_PARAM_SPECS, BridgeConfig

CONFIG = Path(__file__).resolve().parents[2] / 'config' / 'bridge.yaml'


def test_yaml_matches_specs():
    values = yaml.safe_load(CONFIG.read_text())['mavlink_bridge_node']['ros__parameters']
    assert set(values) == set(BRIDGE_PARAM_SPECS)
    for name, spec in BRIDGE_PARAM_SPECS.items():
        default = list(spec.default) if spec.kind == 'vector3' else spec.default
        assert values[name] == default, name
        if spec.kind in ('float', 'vector3'):      # doubles written as 2.0, not 2
            items = values[name] if spec.kind == 'vector3' else [values[name]]
            assert all(isinstance(v, float) for v in items), name
    BridgeConfig.from_mapping(values)


def test_every_spec_has_a_description_and_range():
    for name, spec in BRIDGE_PARAM_SPECS.items():
        assert len(spec.description) > 10, name
        if spec.kind in ('float', 'int', 'vector3'):
            assert spec.low is not None and spec.high is not None and spec.low < spec.high
            if spec.kind != 'vector3':
                assert spec.low <= spec.default <= spec.high, name
        if spec.kind == 'choice':
            assert spec.default in spec.choices, name
