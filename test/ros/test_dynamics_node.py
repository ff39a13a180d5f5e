"""dynamics_node on the real middleware: simulated time, odometry and poses, setpoints, pushes."""

import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from geometry_msgs.msg import PoseStamped
from helpers import Graph
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64, String
from std_srvs.srv import Trigger
from trajectory_msgs.msg import MultiDOFJointTrajectory

from dmp_otsa_ros.nodes.dynamics_node import SPECS, DynamicsNode
from dmp_otsa_ros.ros import qos
from dmp_otsa_ros.ros.convert import odometry_from_msg, pose_from_msg, setpoint_to_msg

ROOT = Path(__file__).resolve().parents[2]
START = [0.5, -0.5, 1.5]
PAD = [-1.0, 1.0, 0.2]
# best-effort like the publishers, but a deep reader queue: no sample is lost in the test
DEEP = QoSProfile(depth=1000, reliability=ReliabilityPolicy.BEST_EFFORT)


@pytest.fixture
def graph():
    with Graph() as g:
        yield g


def _dynamics(graph, *extra, clock=True):
    params = [Parameter('scenario', value='none'), Parameter('vehicle_start', value=START),
              Parameter('pad_start', value=PAD), Parameter('publish_clock', value=clock),
              Parameter('real_time_factor', value=10.0)]
    return graph.add(DynamicsNode(context=graph.context, parameter_overrides=params + list(extra)))


class Probe(Node):
    """Keeps every odometry, pose and /clock message; publishes planner outputs."""

    def __init__(self, **kwargs):
        super().__init__('probe', **kwargs)
        self.odom, self.poses, self.clock = [], [], []
        self.create_subscription(Odometry, 'vehicle/odometry', self.odom.append, DEEP)
        self.create_subscription(PoseStamped, 'goal/pose', self.poses.append, DEEP)
        self.create_subscription(Clock, '/clock', self.clock.append, DEEP)
        self.pub_sp = self.create_publisher(MultiDOFJointTrajectory, 'planner/setpoint',
                                            qos.SETPOINT_QOS)
        self.pub_state = self.create_publisher(String, 'planner/state', qos.STATE_PUB_QOS)
        self.pub_phase = self.create_publisher(Float64, 'planner/phase', qos.TELEMETRY_QOS)

    @property
    def sim_time(self) -> float:
        c = self.clock[-1].clock if self.clock else None
        return -1.0 if c is None else c.sec + c.nanosec * 1e-9


def _probe(graph):
    probe = graph.add(Probe(context=graph.context))
    assert graph.spin_until(lambda: probe.pub_sp.get_subscription_count() > 0, 5.0)
    return probe


def test_simulated_time_hover_odometry_and_pad_poses_at_100_hz(graph):
    dyn = _dynamics(graph)
    probe = _probe(graph)
    assert graph.spin_until(lambda: probe.sim_time >= 1.5, 20.0)
    stamps = np.array([o.header.stamp.sec + o.header.stamp.nanosec * 1e-9 for o in probe.odom])
    assert np.allclose(np.diff(stamps), 0.01, atol=1e-9)      # one per 10 ms of sim time
    clocks = np.array([c.clock.sec + c.clock.nanosec * 1e-9 for c in probe.clock])
    assert np.allclose(np.diff(clocks), 0.01, atol=1e-9)
    odom = [odometry_from_msg(o, frame_id='map', child_frame_id='base_link')
            for o in probe.odom]
    assert all(np.linalg.norm(o.position - START) < 0.01 for o in odom)   # holds its start
    poses = [pose_from_msg(p, frame_id='map') for p in probe.poses]
    assert len(poses) >= 100 and all(np.allclose(p.position, PAD) for p in poses)
    assert dyn.world.maneuver_start_time is None     # no disturbance before LANDING


def test_setpoint_is_flown_then_held_after_the_setpoint_timeout(graph):
    dyn = _dynamics(graph, Parameter('setpoint_timeout', value=0.5))
    probe = _probe(graph)
    target = np.array([0.0, 0.0, 1.0])
    probe.pub_sp.publish(setpoint_to_msg(0.0, target, [0.05, 0.0, 0.0], [0.0, 0.0, 0.0], 0.3))
    assert graph.spin_until(lambda: dyn._sp_rx is not None, 5.0)
    t_sent = dyn.world.time
    assert dyn.world.controller.target_velocity == [0.05, 0.0, 0.0]
    assert graph.spin_until(lambda: dyn.world.time > t_sent + 0.6, 20.0)
    ctl = dyn.world.controller
    assert ctl.target_velocity == [0.0, 0.0, 0.0]          # the hold: no feed-forward
    held = np.array(ctl.target_position)    # the target the velocity had carried on to
    assert np.linalg.norm(held - target) < 0.05
    assert graph.spin_until(lambda: np.linalg.norm(dyn.world.position - held) < 0.05, 20.0)
    assert np.allclose(ctl.target_position, held)          # and it stays put
    assert dyn.lockstep_misses == 1     # the stream stopped: one lockstep wait, then free


def test_bad_setpoints_are_refused_and_the_target_kept(graph):
    dyn = _dynamics(graph)
    probe = _probe(graph)
    wrong_frame = setpoint_to_msg(0.0, [3.0, 3.0, 3.0], [0.0] * 3, [0.0] * 3, 0.0,
                                  frame_id='odom')
    nan = setpoint_to_msg(0.0, [3.0, 3.0, 3.0], [0.0] * 3, [0.0] * 3, 0.0)
    nan.points[0].transforms[0].translation.y = math.nan
    for msg in (wrong_frame, nan):
        probe.pub_sp.publish(msg)
    t0 = dyn.world.time
    assert graph.spin_until(lambda: dyn.world.time > t0 + 0.5, 20.0)
    assert dyn._sp_rx is None
    assert np.allclose(dyn.world.controller.target_position, START)


def test_phase_triggered_push_starts_with_the_planner_phase(graph):
    dyn = _dynamics(graph, Parameter('push_force', value=[1.5, 0.0, 0.0]),
                    Parameter('push_start_phase', value=0.5),
                    Parameter('push_duration', value=1.0))
    probe = _probe(graph)
    probe.pub_state.publish(String(data='LANDING'))
    assert graph.spin_until(lambda: dyn.world.maneuver_start_time is not None, 5.0)
    probe.pub_phase.publish(Float64(data=0.7))
    t0 = dyn.world.time
    assert graph.spin_until(lambda: dyn.world.time > t0 + 0.2, 10.0)
    assert dyn.world.external_force == (0.0, 0.0, 0.0)         # s = 0.7 > 0.5: not yet
    probe.pub_phase.publish(Float64(data=0.45))
    assert graph.spin_until(lambda: dyn.world.external_force == (1.5, 0.0, 0.0), 5.0)
    started = dyn.world.time
    assert graph.spin_until(lambda: dyn.world.external_force == (0.0, 0.0, 0.0), 20.0)
    assert dyn.world.time - started == pytest.approx(1.0, abs=0.02)   # lasts push_duration


def test_node_clock_mode_integrates_the_elapsed_time(graph):
    dyn = _dynamics(graph, clock=False)
    probe = _probe(graph)
    assert graph.spin_until(lambda: len(probe.odom) >= 20, 10.0)
    first, last = probe.odom[0].header.stamp, probe.odom[-1].header.stamp
    elapsed = (last.sec - first.sec) + (last.nanosec - first.nanosec) * 1e-9
    assert probe.clock == []
    assert dyn.world.time >= elapsed - 1e-6          # the physics kept up with the clock


def test_scenario_by_name_and_refusals_naming_the_parameter(graph):
    dyn = graph.add(DynamicsNode(context=graph.context, parameter_overrides=[
        Parameter('scenario', value='ivc_moving_goal')]))
    assert dyn.scenario.name == 'ivc_moving_goal'
    assert np.allclose(dyn.world.pad_velocity(), [0.0, 0.4, 0.0])
    with pytest.raises(ValueError, match="'scenario' = 'no_such_scenario'"):
        DynamicsNode(context=graph.context,
                     parameter_overrides=[Parameter('scenario', value='no_such_scenario')])
    with pytest.raises(ValueError, match="'rate_hz' = 5.0 is out of range"):
        DynamicsNode(context=graph.context, parameter_overrides=[Parameter('rate_hz', value=5.0)])
    result = dyn.set_parameters([Parameter('real_time_factor', value=0.0)])[0]
    assert not result.successful and 'real_time_factor' in result.reason


def test_config_dynamics_yaml_starts_the_node_and_lists_every_parameter(graph):
    path = ROOT / 'config' / 'dynamics.yaml'
    values = yaml.safe_load(path.read_text())['dynamics_node']['ros__parameters']
    assert set(values) == {spec.name for spec in SPECS}
    for spec in SPECS:
        if spec.name != 'scenario':      # the file picks a scenario; the code default is none
            expected = list(spec.default) if spec.kind == 'vector3' else spec.default
            assert values[spec.name] == expected, spec.name
    dyn = graph.add(DynamicsNode(context=graph.context,
                                 cli_args=['--ros-args', '--params-file', str(path)]))
    assert dyn.scenario.name == values['scenario']
    descriptor = dyn.describe_parameter('real_time_factor')
    assert descriptor.floating_point_range[0].to_value == 100.0


def test_runtime_changes_pacing_now_world_at_reset(graph):
    dyn = _dynamics(graph)
    assert dyn.set_parameters([Parameter('real_time_factor', value=4.0),
                               Parameter('pad_start', value=[2.0, 2.0, 0.0])])[0].successful
    assert dyn.cfg['real_time_factor'] == 4.0
    assert dyn._timer.timer_period_ns == 2_500_000          # 1 / (100 Hz x 4), now
    assert np.allclose(dyn.world.pad_position(), PAD)        # the world: not yet
    probe = _probe(graph)
    client = probe.create_client(Trigger, 'sim/reset')
    assert graph.spin_until(client.service_is_ready, 5.0)
    future = client.call_async(Trigger.Request())
    assert graph.spin_until(future.done, 5.0) and future.result().success
    assert np.allclose(dyn.world.pad_position(), [2.0, 2.0, 0.0])
