"""
The ``companion`` executable as a user runs it: a subprocess flying the fake ArduCopter.

One process, three nodes (mavlink_bridge_node, planner_node, goal_tracker_node) on one
executor, with the installed parameter files plus one of the test's: each node-name
keyed file must reach its node only. Run once per ``--executor`` choice.
"""

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from geometry_msgs.msg import PoseStamped
from graph_support import Graph
from nav_msgs.msg import Odometry
from rcl_interfaces.srv import GetParameters
from rclpy.node import Node
from std_msgs.msg import Bool, String

from dmp_otsa_ros.ros import qos
from dmp_otsa_ros.ros.convert import pose_to_msg
from dmp_otsa_ros.ros.spin import EXECUTORS

ROOT = Path(__file__).resolve().parents[2]
PAD = (0.8, -0.6, 0.0)


class Probe(Node):
    """Publishes the pad's goal/pose (mocap); records what the companion publishes."""

    def __init__(self, **kwargs):
        super().__init__('companion_probe', **kwargs)
        self.states, self.goal, self.odometry, self.guided = [], [], [], None
        self.create_subscription(String, 'planner/state',
                                 lambda m: self.states.append(m.data), qos.STATE_SUB_QOS)
        self.create_subscription(Odometry, 'goal/odometry', self.goal.append, qos.SENSOR_QOS)
        self.create_subscription(Odometry, 'vehicle/odometry', self.odometry.append,
                                 qos.SENSOR_QOS)
        self.create_subscription(Bool, 'vehicle/guided',
                                 lambda m: setattr(self, 'guided', m.data), qos.STATE_SUB_QOS)
        self._pose = self.create_publisher(PoseStamped, 'goal/pose', qos.SENSOR_QOS)
        self.create_timer(0.02, lambda: self._pose.publish(
            pose_to_msg(self.get_clock().now(), PAD)))

    def parameters(self, graph, node: str, names) -> list:
        """Return the values of ``names`` on ``node``, through its get_parameters service."""
        client = self.create_client(GetParameters, f'/{node}/get_parameters')
        # the first answer waits for the process to start: 60 s on a busy machine
        assert graph.spin_until(client.service_is_ready, 60.0), f"{node} has no parameters"
        future = client.call_async(GetParameters.Request(names=list(names)))
        assert graph.spin_until(future.done, 10.0), f'{node} did not answer'
        self.destroy_client(client)
        return [v.double_value if v.type == 3 else v.string_value
                for v in future.result().values]


@pytest.mark.parametrize('executor', EXECUTORS)
def test_companion_runs_the_three_nodes_with_their_parameter_files(executor, peer, tmp_path):
    extra = tmp_path / 'site.yaml'             # what a user's own file would change
    extra.write_text(yaml.safe_dump({
        'mavlink_bridge_node': {'ros__parameters': {'fcu_url': peer.url,
                                                    'setpoint_timeout': 1.0}},
        'planner_node': {'ros__parameters': {'vehicle_timeout': 1.0, 'goal_timeout': 1.0}},
        'goal_tracker_node': {'ros__parameters': {'publish_rate_hz': 40.0}}}))
    cmd = [sys.executable, '-m', 'dmp_otsa_ros.nodes.companion', '--executor', executor,
           '--ros-args']
    for name in ('planner.yaml', 'tracker.yaml', 'bridge.yaml'):
        cmd += ['--params-file', str(ROOT / 'config' / name)]
    cmd += ['--params-file', str(extra)]
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        [str(ROOT)] + [p for p in [os.environ.get('PYTHONPATH')] if p]))
    peer.hover_guided((0.0, 0.0, 1.5))
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    try:
        with Graph() as graph:
            probe = graph.add(Probe(context=graph.context))
            # the three nodes, each with its own files' values (and nothing of the others')
            assert probe.parameters(graph, 'planner_node', ['vehicle_timeout', 'rate_hz',
                                                            'trigger']) == [1.0, 100.0,
                                                                            'service']
            assert probe.parameters(graph, 'goal_tracker_node',
                                    ['publish_rate_hz', 'gate']) == [40.0, 5.0]
            assert probe.parameters(graph, 'mavlink_bridge_node',
                                    ['fcu_url', 'setpoint_timeout', 'position_rate_hz']) == \
                [peer.url, 1.0, 50.0]
            three = {'planner_node', 'goal_tracker_node', 'mavlink_bridge_node'}

            def names():          # the graph cache fills a little after the services answer
                return {n for n, _ in probe.get_node_names_and_namespaces()}
            assert graph.spin_until(lambda: three <= names(), 20.0), names()
            # their topics: the bridge's odometry, the tracker's pad, the planner's state
            assert graph.spin_until(lambda: probe.odometry and probe.goal and probe.guided
                                    and probe.states[-1:] == ['WAITING'], 30.0), \
                (probe.states, len(probe.odometry), len(probe.goal), probe.guided)
            assert probe.goal[-1].child_frame_id == 'landing_pad'
            # and they work together: the maneuver's setpoints reach the autopilot
            # the planner hears vehicle/guided on its own subscription, maybe after the probe
            for _ in range(50):
                response = graph.call(probe, 'planner/start', timeout=20.0)
                if response.success or 'vehicle/guided false' not in response.message:
                    break
                graph.spin_for(0.2)
            assert response.success, response.message
            assert graph.spin_until(lambda: 'LANDING' in probe.states and len(peer.setpoints)
                                    >= 10, 20.0), (probe.states, len(peer.setpoints))
            assert peer.rejected == []
        assert proc.poll() is None, 'companion exited'
        proc.send_signal(signal.SIGINT)
        status = proc.wait(timeout=20.0)
        assert status == 0, proc.stdout.read().decode(errors='replace')[-3000:]
    finally:
        if proc.poll() is None:
            proc.kill()
        out = proc.communicate(timeout=10.0)[0].decode(errors='replace')
    assert 'Traceback' not in out, out[-3000:]


def test_companion_refuses_a_bad_executor_name(tmp_path):
    run = subprocess.run([sys.executable, '-m', 'dmp_otsa_ros.nodes.companion', '--executor',
                          'fastest'], capture_output=True, text=True, timeout=60.0,
                         env=dict(os.environ, PYTHONPATH=str(ROOT)))
    assert run.returncode == 1
    assert "executor 'fastest' is unknown" in run.stderr and 'events' in run.stderr
