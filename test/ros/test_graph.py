"""planner_node + goal_tracker_node + a perfect-tracking vehicle stand-in, over real DDS."""

import math

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped
from helpers import NS_ARGS, Graph, Recorder, World, assert_no_jump, wall_now
from rclpy.node import Node
from rclpy.parameter import Parameter

from dmp_otsa_ros.nodes.goal_tracker_node import GoalTrackerNode
from dmp_otsa_ros.nodes.planner_node import PlannerNode
from dmp_otsa_ros.ros import qos
from dmp_otsa_ros.ros.convert import pose_to_msg

TRACKER_TIMEOUT = 0.3   # s
GOAL_TIMEOUT = 0.2      # s


@pytest.fixture
def graph():
    with Graph() as g:
        yield g


def _graph(graph, cli_args=None, **world):
    planner = graph.add(PlannerNode(context=graph.context, cli_args=cli_args, parameter_overrides=[
        Parameter('demo_duration', value=1.0), Parameter('goal_timeout', value=GOAL_TIMEOUT)]))
    tracker = graph.add(GoalTrackerNode(context=graph.context, cli_args=cli_args,
                                        parameter_overrides=[
                                            Parameter('timeout', value=TRACKER_TIMEOUT)]))
    w = graph.add(World(context=graph.context, goal='pose', cli_args=cli_args, **world))
    rec = graph.add(Recorder(context=graph.context, cli_args=cli_args))
    assert graph.spin_until(lambda: rec.state == 'WAITING', 10.0)
    response = graph.call(rec, 'planner/start')
    assert response.success, response.message
    return planner, tracker, w, rec


def test_stationary_landing_through_the_tracker_ends_done_within_5cm(graph):
    planner, tracker, world, rec = _graph(graph, pad=(-1.0, 1.5, 0.2), pose_latency=0.02,
                                          pose_noise=0.002)
    assert graph.spin_until(lambda: rec.state == 'DONE', 10.0)
    assert np.linalg.norm(world.vehicle - world.pad0) < 0.05
    assert tracker.tracker.rejected == 0


def test_goal_poses_that_stop_arriving_abort_within_the_timeout(graph):
    planner, tracker, world, rec = _graph(graph)
    assert graph.spin_until(lambda: planner.supervisor.planner.s < 0.7, 10.0)
    world.send_goal = False
    t_last_pose = world.last_pose_time
    assert graph.spin_until(lambda: rec.state == 'ABORTED', 5.0)
    assert 'goal/odometry lost' in planner.supervisor.reason
    first_hold = next(sp for _, sp, _ in rec.setpoints
                      if sp.stamp > t_last_pose and np.allclose(sp.velocity, 0.0))
    # the tracker stops after its timeout, the planner aborts after its own (two ticks
    # of its own, plus slack for a loaded machine)
    assert first_hold.stamp - t_last_pose < TRACKER_TIMEOUT + GOAL_TIMEOUT + 0.3
    n = len(rec.setpoints)
    assert graph.spin_until(lambda: len(rec.setpoints) > n + 10)   # holding at rate


def test_nan_pose_rejected_without_disturbing_the_setpoint_stream(graph):
    planner, tracker, world, rec = _graph(graph)
    source = graph.add(Node('nan_source', context=graph.context))
    pub = source.create_publisher(PoseStamped, 'goal/pose', qos.SENSOR_QOS)
    assert graph.spin_until(lambda: planner.supervisor.planner.s < 0.7, 10.0)
    for _ in range(3):
        bad = pose_to_msg(wall_now(), world.pad0)
        bad.pose.position.x = math.nan
        pub.publish(bad)
        graph.spin_for(0.03)
    assert graph.spin_until(lambda: tracker.refused >= 3, 5.0)
    assert rec.state == 'LANDING'
    assert graph.spin_until(lambda: rec.state == 'DONE', 10.0)
    sps = [sp for _, sp, _ in rec.setpoints]
    assert all(np.all(np.isfinite(sp.position)) for sp in sps)
    assert_no_jump(sps)                          # the stream went on, smooth
    assert np.linalg.norm(world.vehicle - world.pad0) < 0.05


def test_whole_graph_under_a_namespace(graph):
    planner, tracker, world, rec = _graph(graph, cli_args=NS_ARGS)
    assert tracker.get_namespace() == '/uav1'
    names = dict(rec.get_topic_names_and_types())
    for topic in ('goal/pose', 'goal/odometry', 'vehicle/odometry', 'planner/setpoint',
                  'planner/state'):
        assert '/uav1/' + topic in names and '/' + topic not in names
    assert graph.spin_until(lambda: rec.state == 'DONE', 10.0)
    assert np.linalg.norm(world.vehicle - world.pad0) < 0.05
