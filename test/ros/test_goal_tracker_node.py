"""goal_tracker_node on the real middleware: convergence, prediction, rejections, timeout."""

import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from geometry_msgs.msg import PoseStamped
from helpers import Graph, Recorder, World, wall_now
from rclpy.node import Node
from rclpy.parameter import Parameter

from dmp_otsa_ros.nodes.goal_tracker_node import GoalTrackerNode
from dmp_otsa_ros.ros import qos
from dmp_otsa_ros.ros.convert import odometry_from_msg, pose_to_msg

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture
def graph():
    with Graph() as g:
        yield g


def _estimates(rec, since=0.0):
    return [odometry_from_msg(m, child_frame_id='landing_pad') for t, m in rec.goal if t > since]


def test_converges_and_predicts_through_the_latency(graph):
    """A pad at 1 m/s seen 0.1 s late: the estimate is where the pad is *now*."""
    graph.add(GoalTrackerNode(context=graph.context))
    world = graph.add(World(context=graph.context, goal='pose', pad=(0.0, -1.0, 0.0),
                            pad_velocity=(0.3, 1.0, 0.0), pose_latency=0.1, pose_noise=0.005))
    world.send_vehicle = False
    rec = graph.add(Recorder(context=graph.context))
    assert graph.spin_until(lambda: len(rec.goal) > 100, 10.0)
    recent = _estimates(rec)[-20:]
    errors = [np.linalg.norm(e.position - world.pad(e.stamp)) for e in recent]
    lag = np.linalg.norm(world.pad_velocity) * world.pose_latency       # 10 cm unpredicted
    assert max(errors) < 0.3 * lag
    for e in recent:
        assert np.allclose(e.velocity, world.pad_velocity, atol=0.1)    # world frame back
        assert e.frame_id == 'map' and e.child_frame_id == 'landing_pad'
        assert np.all(np.diag(e.position_covariance) > 0)
        assert np.all(np.diag(e.velocity_covariance) > 0)


def _tracking(graph):
    """Return a tracker locked on a still pad, and a second goal/pose publisher for bad poses."""
    tracker = graph.add(GoalTrackerNode(context=graph.context))
    world = graph.add(World(context=graph.context, goal='pose', pad=(2.0, 1.0, 0.5)))
    world.send_vehicle = False
    rec = graph.add(Recorder(context=graph.context))
    assert graph.spin_until(lambda: len(rec.goal) > 30, 10.0)
    source = graph.add(Node('bad_source', context=graph.context))
    pub = source.create_publisher(PoseStamped, 'goal/pose', qos.SENSOR_QOS)
    assert graph.spin_until(lambda: pub.get_subscription_count() > 0)
    return tracker, world, rec, pub


def test_rejects_nan_wrong_frame_out_of_order_and_outliers(graph):
    tracker, world, rec, pub = _tracking(graph)

    nan = pose_to_msg(wall_now(), (0.0, 0.0, 0.0))
    nan.pose.position.y = math.nan
    wrong_frame = pose_to_msg(wall_now(), (9.0, 9.0, 9.0))
    wrong_frame.header.frame_id = 'odom'
    old = pose_to_msg(wall_now() - 0.2, (9.0, 9.0, 9.0))          # older than the last
    outlier = pose_to_msg(wall_now(), (7.0, -3.0, 0.5))           # one wild pose
    t_bad = wall_now()
    refused, rejected = tracker.refused, tracker.tracker.rejected
    for msg in (nan, wrong_frame, old, outlier):
        pub.publish(msg)
        graph.spin_for(0.02)
    assert graph.spin_until(lambda: tracker.refused >= refused + 2
                            and tracker.tracker.rejected >= rejected + 2, 5.0)
    graph.spin_for(0.2)
    after = _estimates(rec, since=t_bad)
    assert after and all(np.linalg.norm(e.position - world.pad0) < 0.02 for e in after)


def test_goal_pose_inf_absurd_stale_and_future_are_rejected_and_the_estimate_kept(graph):
    tracker, world, rec, pub = _tracking(graph)
    inf = pose_to_msg(wall_now(), (0.0, 0.0, 0.0))
    inf.pose.position.z = math.inf
    absurd = pose_to_msg(wall_now(), (1.0e9, 0.0, 0.5))
    stale = pose_to_msg(wall_now() - 5.0, (2.0, 1.0, 0.5))
    future = pose_to_msg(wall_now() + 5.0, (2.0, 1.0, 0.5))
    refused, rejected = tracker.refused, tracker.tracker.rejected
    t_bad = wall_now()
    for msg in (inf, absurd, stale, future):
        pub.publish(msg)
        graph.spin_for(0.02)
    assert graph.spin_until(lambda: tracker.refused >= refused + 1 and
                            tracker.tracker.rejected >= rejected + 3, 5.0)
    graph.spin_for(0.2)
    after = _estimates(rec, since=t_bad)
    assert after and all(np.linalg.norm(e.position - world.pad0) < 0.02 for e in after)
    assert tracker.publishing


def test_stops_publishing_after_the_timeout(graph):
    tracker = graph.add(GoalTrackerNode(context=graph.context, parameter_overrides=[
        Parameter('timeout', value=0.3)]))
    world = graph.add(World(context=graph.context, goal='pose'))
    world.send_vehicle = False
    rec = graph.add(Recorder(context=graph.context))
    assert graph.spin_until(lambda: tracker.publishing and len(rec.goal) > 10, 10.0)
    world.send_goal = False
    t_last_pose = world.last_pose_time
    assert graph.spin_until(lambda: not tracker.publishing, 5.0)
    n = len(rec.goal)
    graph.spin_for(0.3)
    assert len(rec.goal) == n                    # silent: the planner sees the goal lost
    last_stamp = odometry_from_msg(rec.goal[-1][1]).stamp
    assert last_stamp - t_last_pose <= 0.3 + 1e-6
    world.send_goal = True                       # a good pose restarts the track
    assert graph.spin_until(lambda: tracker.publishing, 5.0)


def test_out_of_range_parameter_refused_with_its_name(graph):
    with pytest.raises(ValueError, match="'gate' = 0.5 is out of range"):
        GoalTrackerNode(context=graph.context, parameter_overrides=[Parameter('gate', value=0.5)])
    with pytest.raises(ValueError, match="'reinit_count'"):
        GoalTrackerNode(context=graph.context,
                        parameter_overrides=[Parameter('reinit_count', value=0)])
    tracker = graph.add(GoalTrackerNode(context=graph.context))
    result = tracker.set_parameters([Parameter('publish_rate_hz', value=0.0)])[0]
    assert not result.successful and 'publish_rate_hz' in result.reason
    result = tracker.set_parameters([Parameter('frame_id', value='')])[0]
    assert not result.successful and 'frame_id' in result.reason
    assert tracker.set_parameters([Parameter('process_noise', value=1.0)])[0].successful
    assert tracker.tracker.params.process_noise == 1.0


def test_config_tracker_yaml_holds_every_parameter_at_its_default(graph):
    from dmp_otsa_ros.nodes.goal_tracker_node import SPECS
    path = ROOT / 'config' / 'tracker.yaml'
    values = yaml.safe_load(path.read_text())['goal_tracker_node']['ros__parameters']
    assert values == {spec.name: spec.default for spec in SPECS}
    node = graph.add(GoalTrackerNode(context=graph.context,
                                     cli_args=['--ros-args', '--params-file', str(path)]))
    assert node.get_parameter('gate').value == values['gate']
