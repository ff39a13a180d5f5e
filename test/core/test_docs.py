"""
docs/nodes.md: the generated parameter tables match the ParamSpec tables in the code.

Runs without ROS (the spec tables are ROS-free). The bridge's table needs
pymavlink, which the ROS-free CI stage does not install: that one block is
checked in the full suite.
"""

import importlib.util
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from dmp_otsa_ros.core.params import ParamSpec
from dmp_otsa_ros.tools import gen_docs

ROOT = Path(__file__).resolve().parents[2]
NODES_MD = ROOT / 'docs' / 'nodes.md'


def _needs(node):
    if node == 'mavlink_bridge_node' and importlib.util.find_spec('pymavlink') is None:
        pytest.skip('the bridge parameter table imports pymavlink, not installed here')


def test_every_node_has_exactly_one_generated_table():
    assert sorted(gen_docs.blocks(NODES_MD.read_text())) == sorted(gen_docs.NODE_TABLES)


@pytest.mark.parametrize('node', sorted(gen_docs.NODE_TABLES))
def test_generated_table_is_up_to_date(node):
    _needs(node)
    text = NODES_MD.read_text()
    assert gen_docs.render(text, [node]) == text, (
        f'docs/nodes.md: the {node} parameter table is stale; '
        'run python -m dmp_otsa_ros.tools.gen_docs')


def test_a_changed_spec_makes_the_docs_stale(monkeypatch):
    text = NODES_MD.read_text()
    specs = list(gen_docs.specs_of('dynamics_node'))
    specs[0] = ParamSpec(specs[0].name, 'elsewhere', 'string', 'changed in the code')
    monkeypatch.setitem(gen_docs.NODE_TABLES, 'dynamics_node', lambda: specs)
    new = gen_docs.render(text, ['dynamics_node'])
    assert new != text and '`"elsewhere"`' in new and 'changed in the code' in new
    assert gen_docs.render(new, ['planner_node']) == new   # other blocks are left alone


def test_table_cells():
    spec = ParamSpec('fence', (-5.0, 0.0, 1.5), 'vector3', 'a | b', -10.0, 10.0, unit='m')
    row = gen_docs.table([spec]).splitlines()[2]
    assert row == ('| `fence` | `[-5.0, 0.0, 1.5]` | 3 finite numbers, each in [-10, 10] | m | '
                   'a \\| b |')


def test_check_mode_reports_stale_file_without_writing(tmp_path):
    doc = tmp_path / 'nodes.md'
    stale = ('x\n<!-- BEGIN GENERATED parameters: dynamics_node -->\nold\n'
             '<!-- END GENERATED parameters: dynamics_node -->\n')
    doc.write_text(stale)
    cmd = [sys.executable, '-m', 'dmp_otsa_ros.tools.gen_docs', '--file', str(doc)]
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    assert subprocess.run(cmd + ['--check'], env=env, capture_output=True).returncode == 1
    assert doc.read_text() == stale
    assert subprocess.run(cmd, env=env, capture_output=True).returncode == 0
    assert '| `scenario` |' in doc.read_text()
    assert subprocess.run(cmd + ['--check'], env=env, capture_output=True).returncode == 0


def test_the_spec_tables_import_without_ros():
    code = ('import sys, dmp_otsa_ros.tools.gen_docs as g\n'
            'for n in ("planner_node", "goal_tracker_node", "dynamics_node"): g.specs_of(n)\n'
            'bad = [m for m in sys.modules if m.split(".")[0] in '
            '("rclpy", "rclpy_message", "nav_msgs", "std_msgs", "geometry_msgs")]\n'
            'assert not bad, bad\n')
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    subprocess.run([sys.executable, '-c', code], env=env, check=True)


def test_interface_planner_defaults_are_the_code_defaults():
    from dmp_otsa_ros.core.params import PLANNER_PARAM_SPECS
    text = (ROOT / 'docs' / 'interface.md').read_text()
    section = text.split('## Planner parameters', 1)[1].split('\n## ', 1)[0]
    listed = dict(re.findall(r'`(\w+)` (\[[^\]]*\]|"\w+"|`"\w+"`|-?\d+(?:\.\d+)?)', section))
    assert len(listed) >= 17 and set(listed) <= set(PLANNER_PARAM_SPECS)
    for name, value in listed.items():
        expected = PLANNER_PARAM_SPECS[name].default
        got = json.loads(value.strip('`'))
        if isinstance(expected, tuple):
            expected = list(expected)
        assert got == expected, f'docs/interface.md: {name} = {value}, the code says {expected!r}'
