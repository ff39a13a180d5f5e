"""
The launch files, read as source (launch/launch_ros are not installable here).

Each ``Node(...)`` of each launch file must name a console script of setup.py, be
named like its executable (the key of its parameter file), read parameter files
that exist in config/ and are keyed by that node name, and override only
parameters the node declares.
"""

import ast
import importlib
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[2]
EXPECTED = {
    'companion.launch.py': {'planner_node': 'planner.yaml', 'goal_tracker_node': 'tracker.yaml',
                            'mavlink_bridge_node': 'bridge.yaml'},
    'sim.launch.py': {'planner_node': 'planner.yaml', 'goal_tracker_node': 'tracker.yaml',
                      'dynamics_node': 'dynamics.yaml'},
}
MODULES = {'planner_node': 'planner_node', 'goal_tracker_node': 'goal_tracker_node',
           'mavlink_bridge_node': 'mavlink_bridge_node', 'dynamics_node': 'dynamics_node'}


def _console_scripts():
    tree = ast.parse((ROOT / 'setup.py').read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Assign) and getattr(node.targets[0], 'id', '') == \
                'CONSOLE_SCRIPTS':
            entries = [ast.literal_eval(e) for e in node.value.elts]
            return {e.split('=')[0].strip(): e.split('=')[1].strip() for e in entries}
    raise AssertionError('setup.py has no CONSOLE_SCRIPTS list')


def _strings(node):
    return [n.value for n in ast.walk(node) if isinstance(n, ast.Constant)
            and isinstance(n.value, str)]


def _nodes(path: Path):
    """[{package, executable, name, files, overrides}] of every Node(...) call."""
    tree = ast.parse(path.read_text(), filename=str(path))
    consts = {t.id: a.value.value for a in tree.body if isinstance(a, ast.Assign)
              and isinstance(a.value, ast.Constant) for t in a.targets if isinstance(t, ast.Name)}

    def value(node):
        if isinstance(node, ast.Constant):
            return node.value
        return consts.get(node.id) if isinstance(node, ast.Name) else None

    found = []
    for call in ast.walk(tree):
        func = getattr(call, 'func', None)
        if not (isinstance(call, ast.Call) and getattr(func, 'id', getattr(func, 'attr', None))
                == 'Node'):
            continue
        kw = {k.arg: k.value for k in call.keywords}
        entry = {k: value(kw[k]) if k in kw else None for k in ('package', 'executable', 'name')}
        params = kw.get('parameters')
        entry['files'] = [s for s in _strings(params) if s.endswith('.yaml')] if params else []
        entry['overrides'] = [ast.literal_eval(key) for d in ast.walk(params)
                              if isinstance(d, ast.Dict) for key in d.keys] if params else []
        found.append(entry)
    return found


@pytest.mark.parametrize('launch_file', sorted(EXPECTED))
def test_launch_file_nodes_match_setup_py_and_config(launch_file):
    path = ROOT / 'launch' / launch_file
    tree = ast.parse(path.read_text())
    assert any(isinstance(f, ast.FunctionDef) and f.name == 'generate_launch_description'
               for f in tree.body)
    nodes = _nodes(path)
    assert {n['executable'] for n in nodes} == set(EXPECTED[launch_file])
    scripts = _console_scripts()
    for node in nodes:
        exe = node['executable']
        assert node['package'] == 'dmp_otsa_ros'
        assert exe in scripts, f'setup.py CONSOLE_SCRIPTS lacks {exe!r}'
        assert scripts[exe] == f'dmp_otsa_ros.nodes.{MODULES[exe]}:main'
        assert node['name'] == exe
        assert node['files'] == [EXPECTED[launch_file][exe]]
        config = ROOT / 'config' / node['files'][0]
        assert config.exists(), f'{config} is missing'
        assert exe in yaml.safe_load(config.read_text()), f'{config} is not keyed by {exe}'
        module = importlib.import_module(f'dmp_otsa_ros.nodes.{MODULES[exe]}')
        declared = {spec.name for spec in module.SPECS} | {'use_sim_time'}
        assert set(node['overrides']) <= declared, f'{exe}: unknown overrides'


def _setup_kwargs(monkeypatch):
    """Run setup.py as the build does, with ``setuptools.setup`` capturing its arguments."""
    import runpy

    import setuptools
    captured = {}
    monkeypatch.setattr(setuptools, 'setup', lambda **kw: captured.update(kw))
    monkeypatch.chdir(ROOT)
    runpy.run_path(str(ROOT / 'setup.py'), run_name='__main__')
    return captured


def test_setup_py_installs_the_launch_and_config_files(monkeypatch):
    # Where each file lands in the install tree (ros2 launch / the nodes look there).
    installed = {}
    for dest, files in _setup_kwargs(monkeypatch)['data_files']:
        for f in files:
            installed[f] = dest
    share = 'share/dmp_otsa_ros'
    expected = {'package.xml': share,
                'resource/dmp_otsa_ros': 'share/ament_index/resource_index/packages'}
    for pattern, dest in (('launch/*.launch.py', share + '/launch'),
                          ('config/*.yaml', share + '/config'),
                          ('config/scenarios/*.yaml', share + '/config/scenarios')):
        found = sorted(ROOT.glob(pattern))
        assert found, pattern
        expected.update({f.relative_to(ROOT).as_posix(): dest for f in found})
    assert {f: installed.get(f) for f in expected} == expected


def test_the_one_process_launch_file_runs_companion_with_the_three_files():
    nodes = _nodes(ROOT / 'launch' / 'companion_process.launch.py')
    assert len(nodes) == 1
    node = nodes[0]
    assert node['package'] == 'dmp_otsa_ros' and node['executable'] == 'companion'
    assert _console_scripts()['companion'] == 'dmp_otsa_ros.nodes.companion:main'
    assert node['name'] is None                 # a name would rename all three nodes alike
    # the same files as companion.launch.py, each keyed by the node it is for
    assert sorted(node['files']) == sorted(EXPECTED['companion.launch.py'].values())
    for exe, name in EXPECTED['companion.launch.py'].items():
        assert exe in yaml.safe_load((ROOT / 'config' / name).read_text())
    from dmp_otsa_ros.nodes import companion
    assert {cls.__name__ for cls in companion.NODES} == {
        'PlannerNode', 'GoalTrackerNode', 'MavlinkBridgeNode'}
