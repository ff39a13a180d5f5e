"""
After `colcon build`: check the installed layout, and that each executable starts.

Usage: python .ci/check_installed.py INSTALL_BASE SOURCE_DIR

Nodes are started from ``lib/dmp_otsa_ros/`` with ``--ros-args --params-file`` of
their installed config and must answer a parameter-service request within a
deadline; command-line programs must answer ``--help``. Needs the environment of
``install/setup.bash`` (PYTHONPATH, AMENT_PREFIX_PATH).
"""

import ast
import os
import subprocess
import sys
import time
from pathlib import Path

NODES = {  # executable: (node name, parameter file)
    'planner_node': ('planner_node', 'planner.yaml'),
    'goal_tracker_node': ('goal_tracker_node', 'tracker.yaml'),
    'mavlink_bridge_node': ('mavlink_bridge_node', 'bridge.yaml'),
    'dynamics_node': ('dynamics_node', 'dynamics.yaml'),
}
# executables running several nodes: executable: ((node name, parameter file), ...)
MULTI_NODES = {
    'companion': (NODES['mavlink_bridge_node'], NODES['planner_node'],
                  NODES['goal_tracker_node']),
}


def console_scripts(setup_py: Path):
    tree = ast.parse(setup_py.read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Assign) and getattr(node.targets[0], 'id', '') == \
                'CONSOLE_SCRIPTS':
            return [ast.literal_eval(e).split('=')[0].strip() for e in node.value.elts]
    raise SystemExit('setup.py has no CONSOLE_SCRIPTS list')


def fail(msg):
    print(f'check_installed: FAIL: {msg}')
    sys.exit(1)


def node_answers(exe: Path, node: str, params: Path) -> None:
    nodes_answer(exe, [(node, params)])


def nodes_answer(exe: Path, nodes) -> None:
    """Start ``exe`` with every (node, parameter file); each node must answer."""
    import rclpy
    from rcl_interfaces.srv import ListParameters

    cmd = [str(exe), '--ros-args']
    for _, params in nodes:
        cmd += ['--params-file', str(params)]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    probe = rclpy.create_node('install_probe', context=ctx)
    try:
        for node, _ in nodes:
            _list_parameters(proc, exe, probe, ctx, node, ListParameters)
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
        probe.destroy_node()
        rclpy.try_shutdown(context=ctx)


def _list_parameters(proc, exe: Path, probe, ctx, node: str, srv) -> None:
    import rclpy

    client = probe.create_client(srv, f'/{node}/list_parameters')
    deadline = time.monotonic() + 30.0
    while not client.wait_for_service(timeout_sec=0.5):
        if proc.poll() is not None or time.monotonic() > deadline:
            out = proc.communicate(timeout=5)[0] if proc.poll() is not None else ''
            fail(f'{exe.name} did not come up (exit {proc.poll()}):\n{out}')
    executor = rclpy.executors.SingleThreadedExecutor(context=ctx)
    executor.add_node(probe)
    # A service can be discovered before its reply writer has matched ours, and that
    # first reply is then lost (DDS discovery is not atomic): ask again, 3 times.
    for _ in range(3):
        future = client.call_async(srv.Request())
        executor.spin_until_future_complete(future, timeout_sec=10.0)
        if future.done():
            break
        client.remove_pending_request(future)
    executor.remove_node(probe)
    if not future.done():
        fail(f'{exe.name} did not answer list_parameters for {node} (3 requests, 10 s each)')
    names = future.result().result.names
    print(f'  {exe.name}: {node} up, {len(names)} parameters')


def main():
    base, src = Path(sys.argv[1]) / 'dmp_otsa_ros', Path(sys.argv[2])
    share = base / 'share' / 'dmp_otsa_ros'
    for path in (base / 'share/ament_index/resource_index/packages/dmp_otsa_ros',
                 share / 'package.xml', share / 'config' / 'planner.yaml'):
        if not path.exists():
            fail(f'{path} is missing')
    for cfg in (src / 'config').glob('*.yaml'):
        if not (share / 'config' / cfg.name).exists():
            fail(f'config/{cfg.name} is not installed')
    for scen in (src / 'config' / 'scenarios').glob('*.yaml'):
        if not (share / 'config' / 'scenarios' / scen.name).exists():
            fail(f'config/scenarios/{scen.name} is not installed')
    scripts = console_scripts(src / 'setup.py')
    print(f'installed layout ok; executables: {scripts}')
    for name in scripts:
        exe = base / 'lib' / 'dmp_otsa_ros' / name
        if not os.access(exe, os.X_OK):
            fail(f'{exe} is missing or not executable')
        if name in NODES:
            node, params = NODES[name]
            node_answers(exe, node, share / 'config' / params)
        elif name in MULTI_NODES:
            nodes_answer(exe, [(node, share / 'config' / params)
                               for node, params in MULTI_NODES[name]])
        else:
            res = subprocess.run([str(exe), '--help'], capture_output=True, text=True,
                                 timeout=60)
            if res.returncode != 0:
                fail(f'{name} --help exited {res.returncode}:\n{res.stdout}{res.stderr}')
            print(f'  {name} --help: ok')
    print('check_installed: ok')


if __name__ == '__main__':
    main()
