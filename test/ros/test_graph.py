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
from dmp_otsa_ros.ros.convert import odometry_from_msg, pose_to_msg

# Generous timeouts: a stall of the loaded test machine must not look like a lost
# pad or vehicle; the tests that cut a stream check the order of events, not how soon.
TRACKER_TIMEOUT = 1.0   # s
GOAL_TIMEOUT = 1.0      # s
VEHICLE_TIMEOUT = 2.0   # s


@pytest.fixture
def graph():
    with Graph() as g:
        yield g


def _graph(graph, cli_args=None, demo_duration=1.0, **world):
    planner = graph.add(PlannerNode(context=graph.context, cli_args=cli_args, parameter_overrides=[
        Parameter('demo_duration', value=float(demo_duration)),
        Parameter('goal_timeout', value=GOAL_TIMEOUT),
        Parameter('vehicle_timeout', value=VEHICLE_TIMEOUT)]))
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


def test_goal_poses_that_stop_arriving_abort_after_both_timeouts_then_hold(graph):
    planner, tracker, world, rec = _graph(graph, demo_duration=6.0)   # tau ~ 8 s
    assert graph.spin_until(lambda: planner.supervisor.planner.s < 0.9, 10.0)
    assert planner.state.value == 'LANDING'
    world.send_goal = False
    t_last_pose = world.last_pose_time              # the stamp of the last pose sent
    assert graph.spin_until(lambda: rec.state == 'ABORTED', 15.0)
    assert 'goal/odometry lost' in planner.supervisor.reason
    assert not tracker.publishing                   # the tracker had stopped first ...
    estimates = [odometry_from_msg(m).stamp for _, m in rec.goal]
    assert max(estimates) <= t_last_pose + TRACKER_TIMEOUT + 1e-6   # ... by its own rule
    t_abort = planner.supervisor.aborted_at - 1e-6  # and the planner only after its own
    assert t_abort - planner.supervisor._goal[0] > GOAL_TIMEOUT
    assert graph.spin_until(lambda: sum(sp.stamp >= t_abort for _, sp, _ in rec.setpoints)
                            >= 10, 10.0)            # then it holds (from the aborting tick)
    after = [sp for _, sp, _ in rec.setpoints if sp.stamp >= t_abort]
    assert all(np.allclose(sp.velocity, 0.0) and np.allclose(sp.position, after[0].position)
               for sp in after)                     # at one place: where the vehicle was
    assert_no_jump([sp for _, sp, _ in rec.setpoints if sp.stamp < t_abort])
    last = [sp.position for _, sp, _ in rec.setpoints if sp.stamp < t_abort][-10:]
    assert min(np.linalg.norm(after[0].position - p) for p in last) < 1e-9   # one of those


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
    assert tracker.tracker.rejected == 0         # refused before the filter, never used
    assert graph.spin_until(lambda: rec.state == 'DONE', 15.0)
    assert planner.supervisor.goal_jumps == 0 and 'LANDING' in rec.states
    assert all(np.linalg.norm(odometry_from_msg(m).position - world.pad0) < 0.02
               for _, m in rec.goal)             # the estimate never moved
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
