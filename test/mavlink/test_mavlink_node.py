"""
mavlink_bridge_node on the real middleware, flying the fake ArduCopter over UDP.

The whole loop: planner_node -> planner/setpoint -> bridge -> SET_POSITION_TARGET_LOCAL_NED
-> simulated vehicle -> LOCAL_POSITION_NED / ATTITUDE_QUATERNION -> bridge ->
vehicle/odometry -> planner_node. The pad is stationary and published directly as
goal/odometry. Nodes spin in one SingleThreadedExecutor (the bridge's services are
coroutines, so waiting for a take-off does not stop the graph).
"""

import math

import numpy as np
import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter
from std_msgs.msg import Bool, String
from trajectory_msgs.msg import (MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint)
from geometry_msgs.msg import Transform, Twist
from graph_support import Graph
from nav_msgs.msg import Odometry

from dmp_otsa_ros.nodes.mavlink_bridge_node import MavlinkBridgeNode
from dmp_otsa_ros.nodes.planner_node import PlannerNode
from dmp_otsa_ros.ros import qos
from dmp_otsa_ros.ros.convert import odometry_from_msg, odometry_to_msg

PAD = np.array([0.8, -0.6, 0.0])       # ENU m, on the ground
# Data timeouts of the planner, loosened from 0.3 s: the test shares 2 cores with others.
PLANNER = [Parameter('vehicle_timeout', value=1.0), Parameter('goal_timeout', value=1.0)]


class Harness(Node):
    """Publishes the pad's goal/odometry; records the bridge's and planner's topics."""

    def __init__(self, **kwargs):
        super().__init__('mavlink_test_harness', **kwargs)
        self.pad = PAD
        self.status = {}
        self.events = []
        self.odometry = []
        self.planner_states = []
        self._goal = self.create_publisher(Odometry, 'goal/odometry', qos.SENSOR_QOS)
        self.setpoints = self.create_publisher(MultiDOFJointTrajectory, 'planner/setpoint',
                                               qos.SETPOINT_QOS)
        self.state = None       # a stand-in planner/state publisher, for tests without planner
        for topic, kind in (('vehicle/mode', String), ('vehicle/armed', Bool),
                            ('vehicle/landed_state', String), ('vehicle/link', Bool),
                            ('vehicle/guided', Bool)):
            self.create_subscription(kind, topic, self._store(topic), qos.STATE_SUB_QOS)
        self.create_subscription(String, 'vehicle/event', lambda m: self.events.append(m.data),
                                 qos.TELEMETRY_QOS)
        self.create_subscription(String, 'planner/state',
                                 lambda m: self.planner_states.append(m.data), qos.STATE_SUB_QOS)
        self.create_subscription(Odometry, 'vehicle/odometry',
                                 lambda m: self.odometry.append(odometry_from_msg(m)),
                                 qos.SENSOR_QOS)
        self.create_timer(0.02, self._publish_goal)

    def publish_state(self, state: str):
        """Publish planner/state as a planner would (transient local)."""
        if self.state is None:
            self.state = self.create_publisher(String, 'planner/state', qos.STATE_PUB_QOS)
        self.state.publish(String(data=state))

    def _store(self, topic):
        def store(msg):
            self.status[topic] = msg.data
        return store

    def _publish_goal(self):
        self._goal.publish(odometry_to_msg(self.get_clock().now(), self.pad, (0, 0, 0, 1),
                                           (0, 0, 0), child_frame_id='landing_pad'))


@pytest.fixture
def graph():
    g = Graph()
    yield g
    g.close()


def bridge_node(graph, peer, **params):
    overrides = [Parameter('fcu_url', value=peer.url)]
    overrides += [Parameter(k, value=v) for k, v in params.items()]
    return graph.add(MavlinkBridgeNode(context=graph.context, parameter_overrides=overrides))


def test_whole_landing_ends_on_the_pad(graph, peer):
    """Fly the takeoff service -> planner/start -> DMP-OTSA landing -> on_done LAND -> disarmed."""
    # setpoint_timeout loosened from 0.3 s like the planner's timeouts (a shared CPU)
    bridge = bridge_node(graph, peer, takeoff_height=1.5, setpoint_timeout=1.0)
    planner = graph.add(PlannerNode(context=graph.context, parameter_overrides=PLANNER))
    harness = graph.add(Harness(context=graph.context))
    assert graph.spin_until(lambda: harness.status.get('vehicle/link') is True
                            and harness.odometry, 5.0)
    response = graph.call(harness, 'vehicle/takeoff', timeout=30.0)
    assert response.success, response.message
    assert harness.odometry[-1].position[2] > 1.3
    assert graph.spin_until(lambda: harness.planner_states[-1:] == ['WAITING'], 5.0)
    response = graph.call(harness, 'planner/start', timeout=30.0)
    assert response.success, response.message
    assert graph.spin_until(lambda: harness.planner_states[-1:] == ['DONE'], 20.0), \
        (harness.planner_states, harness.events)
    assert graph.spin_until(lambda: not peer.armed, 8.0), harness.events   # LAND disarmed
    final = peer.enu_position()
    assert np.linalg.norm(final[:2] - PAD[:2]) < 0.05, final     # m
    assert abs(final[2] - PAD[2]) < 0.02
    # the maneuver went through the gate: opened by LANDING, closed by on_done (no counts
    # per wall second: > 200 forwarded failed on a loaded machine)
    assert bridge.bridge.counters.values.get('forwarded', 0) > 0
    assert any('READY -> FORWARDING' in e and 'WAITING -> LANDING' in e for e in harness.events)
    assert any('FORWARDING -> PROCEDURE' in e and 'on_done land' in e for e in harness.events)
    assert peer.rejected == []
    assert graph.spin_until(lambda: harness.status.get('vehicle/landed_state') == 'ON_GROUND'
                            and harness.status.get('vehicle/armed') is False, 3.0)
    assert planner.state.value == 'DONE'


def test_pilot_takeover_aborts_and_land_service(graph, peer):
    bridge = bridge_node(graph, peer, setpoint_timeout=0.5)
    graph.add(PlannerNode(context=graph.context, parameter_overrides=PLANNER))
    harness = graph.add(Harness(context=graph.context))
    peer.hover_guided((0.0, 0.0, 1.5))
    assert graph.spin_until(lambda: harness.status.get('vehicle/guided') is True, 5.0)
    assert graph.spin_until(lambda: harness.planner_states[-1:] == ['WAITING'], 5.0)
    assert graph.call(harness, 'planner/start', timeout=30.0).success
    gate = bridge.bridge.gate
    assert graph.spin_until(lambda: gate.state.value == 'FORWARDING' and peer.setpoints, 10.0)
    peer.pilot_set_mode('LOITER')                    # the pilot's mode switch
    assert graph.spin_until(lambda: harness.planner_states[-1:] == ['ABORTED'], 5.0)
    assert harness.status['vehicle/mode'] == 'LOITER'
    assert graph.spin_until(lambda: harness.status['vehicle/guided'] is False, 3.0)
    assert graph.spin_until(lambda: any('FORWARDING -> INTERRUPTED' in e and 'LOITER' in e
                                        for e in harness.events), 3.0), harness.events
    # still INTERRUPTED, or already BLOCKED if the planner's ABORTED (the interrupted
    # maneuver's end) reached the bridge first: either way its stream stays refused
    assert gate.state.value == 'INTERRUPTED' and 'LOITER' in gate.reason or \
        gate.state.value == 'BLOCKED' and 'interrupted maneuver is over' in gate.reason, \
        (gate.state, gate.reason)
    # nothing forwarded once the bridge heard the mode change. Counted at the bridge, not
    # on the wire: datagrams sent before it may reach the loaded fake late.
    forwarded = bridge.bridge.counters.values['forwarded']
    graph.spin_for(0.5)
    assert bridge.bridge.counters.values['forwarded'] == forwarded
    response = graph.call(harness, 'vehicle/land', timeout=30.0)
    assert response.success and 'LAND' in response.message
    assert peer.mode == 9
    assert bridge.bridge.status().mode == 'LAND'


def test_malformed_setpoints_refused_and_parameters_checked(graph, peer):
    bridge = bridge_node(graph, peer)
    harness = graph.add(Harness(context=graph.context))
    peer.hover_guided((0.0, 0.0, 1.5))
    harness.publish_state('WAITING')          # no planner here: the gate needs a new maneuver
    assert graph.spin_until(lambda: harness.status.get('vehicle/guided') is True, 5.0)
    harness.publish_state('LANDING')
    assert graph.spin_until(lambda: bridge.bridge.gate.state.value == 'FORWARDING', 5.0)
    tf = Transform()
    tf.translation.x, tf.translation.y, tf.translation.z = 0.0, math.nan, 1.5
    tf.rotation.w = 1.0
    msg = MultiDOFJointTrajectory()
    msg.header.frame_id = 'map'
    msg.points = [MultiDOFJointTrajectoryPoint(transforms=[tf], velocities=[Twist()],
                                               accelerations=[Twist()])]
    harness.setpoints.publish(msg)
    assert graph.spin_until(
        lambda: bridge.bridge.counters.values.get('refused_malformed', 0) >= 1, 3.0)
    assert peer.setpoints == []
    result = bridge.set_parameters([Parameter('max_speed_xy', value=100.0)])[0]
    assert not result.successful and 'max_speed_xy' in result.reason
    result = bridge.set_parameters([Parameter('fcu_url', value='udpin:127.0.0.1:1')])[0]
    assert not result.successful and 'restart' in result.reason
    result = bridge.set_parameters([Parameter('max_speed_xy', value=1.5)])[0]
    assert result.successful and bridge.bridge.limits.max_speed_xy == 1.5
    with pytest.raises(ValueError, match="'setpoint_timeout'"):
        MavlinkBridgeNode(context=graph.context, parameter_overrides=[
            Parameter('fcu_url', value=peer.url), Parameter('setpoint_timeout', value=50.0)])


def _runtime_bad(spec):
    if spec.kind in ('float', 'int'):
        kind = float if spec.kind == 'float' else int
        return [kind(spec.high) + kind(1), kind(spec.low) - kind(1)]
    if spec.kind == 'vector3':
        return [[spec.high * 2.0] * 3]
    if spec.kind == 'choice':
        return ['nonsense']
    return []


def test_every_parameter_out_of_range_at_runtime_is_named(graph, peer):
    from dmp_otsa_ros.mavlink.config import BRIDGE_PARAM_SPECS
    bridge = bridge_node(graph, peer)
    before = bridge.bridge.config
    tried = 0
    for name, spec in BRIDGE_PARAM_SPECS.items():
        for value in _runtime_bad(spec):
            result = bridge.set_parameters([Parameter(name, value=value)])[0]
            assert not result.successful, (name, value)
            assert name in result.reason, (name, result.reason)
            tried += 1
    assert tried > 30 and bridge.bridge.config == before


def test_wrong_frame_setpoint_and_mocap_refused(graph, peer):
    from geometry_msgs.msg import PoseStamped
    bridge = bridge_node(graph, peer, mocap_max_rate_hz=0.0)
    harness = graph.add(Harness(context=graph.context))
    peer.hover_guided((0.0, 0.0, 1.5))
    harness.publish_state('WAITING')
    assert graph.spin_until(lambda: harness.status.get('vehicle/guided') is True, 5.0)
    harness.publish_state('LANDING')
    assert graph.spin_until(lambda: bridge.bridge.gate.state.value == 'FORWARDING', 5.0)
    tf = Transform()
    tf.translation.z, tf.rotation.w = 1.5, 1.0
    msg = MultiDOFJointTrajectory()
    msg.header.frame_id = 'odom'
    msg.header.stamp = bridge.get_clock().now().to_msg()
    msg.points = [MultiDOFJointTrajectoryPoint(transforms=[tf], velocities=[Twist()],
                                               accelerations=[Twist()])]
    harness.setpoints.publish(msg)
    pose = PoseStamped()
    pose.header.frame_id = 'odom'
    pose.header.stamp = bridge.get_clock().now().to_msg()
    pose.pose.orientation.w = 1.0
    mocap = harness.create_publisher(PoseStamped, 'vehicle/mocap_pose', qos.SENSOR_QOS)
    values = bridge.bridge.counters.values
    assert graph.spin_until(lambda: (mocap.publish(pose), values.get('dropped_mocap', 0))[1]
                            and values.get('refused_malformed', 0) >= 1, 5.0)
    graph.spin_for(0.2)
    assert peer.setpoints == [] and peer.vision == []


def test_planner_process_killed_mid_maneuver_watchdog_holds(graph, peer):
    """planner_node in its own process, SIGKILLed mid-landing: the bridge holds the vehicle."""
    import os
    import signal
    import subprocess
    import sys
    bridge = bridge_node(graph, peer, setpoint_timeout=0.5)
    harness = graph.add(Harness(context=graph.context))
    peer.hover_guided((0.0, 0.0, 1.5))
    planner = subprocess.Popen(
        [sys.executable, '-m', 'dmp_otsa_ros.nodes.planner_node', '--ros-args',
         '-p', 'vehicle_timeout:=1.0', '-p', 'goal_timeout:=1.0'],
        env=dict(os.environ), stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    try:
        assert graph.spin_until(lambda: harness.planner_states[-1:] == ['WAITING']
                                and harness.status.get('vehicle/guided') is True, 30.0), \
            (harness.planner_states, harness.events)
        assert graph.call(harness, 'planner/start', timeout=30.0).success
        gate = bridge.bridge.gate
        assert graph.spin_until(lambda: gate.state.value == 'FORWARDING'
                                and bridge.bridge.counters.values.get('forwarded', 0) >= 10,
                                10.0), harness.events
        planner.send_signal(signal.SIGKILL)
        planner.wait(timeout=10.0)
        killed_at = peer.enu_position()
        assert graph.spin_until(lambda: gate.state.value == 'HOLDING', 5.0), harness.events
        assert graph.spin_until(lambda: any('setpoint watchdog' in e for e in harness.events),
                                3.0)
        assert graph.spin_until(lambda: np.linalg.norm(peer.vehicle.velocity) < 0.05, 8.0)
        assert np.linalg.norm(peer.enu_position() - killed_at) < 1.5
        assert graph.spin_until(lambda: harness.status.get('vehicle/guided') is False, 3.0)
    finally:
        if planner.poll() is None:
            planner.kill()
            planner.wait(timeout=10.0)
