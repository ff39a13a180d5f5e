"""planner/path and planner/markers over the middleware: the remaining maneuver, off by default."""

import numpy as np
import pytest
from helpers import Graph, Recorder, World
from nav_msgs.msg import Path
from rclpy.node import Node
from rclpy.parameter import Parameter
from visualization_msgs.msg import Marker, MarkerArray

from dmp_otsa_ros.nodes.planner_node import PlannerNode
from dmp_otsa_ros.ros import qos


class Viewer(Node):
    """What RViz would get: every Path and MarkerArray."""

    def __init__(self, **kwargs):
        super().__init__('viewer', **kwargs)
        self.paths, self.markers = [], []
        self.create_subscription(Path, 'planner/path', self.paths.append, qos.TELEMETRY_QOS)
        self.create_subscription(MarkerArray, 'planner/markers', self.markers.append,
                                 qos.TELEMETRY_QOS)


@pytest.fixture
def graph():
    with Graph() as g:
        yield g


def _start(graph, *params):
    planner = graph.add(PlannerNode(context=graph.context, parameter_overrides=list(params)))
    world = graph.add(World(context=graph.context))
    rec = graph.add(Recorder(context=graph.context))
    viewer = graph.add(Viewer(context=graph.context))
    assert graph.spin_until(lambda: rec.state == 'WAITING')
    assert graph.call(rec, 'planner/start').success
    assert graph.spin_until(lambda: rec.state == 'LANDING')
    return planner, world, rec, viewer


def _xyz(pose):
    p = pose.pose.position
    return np.array([p.x, p.y, p.z])


def test_path_starts_at_the_setpoint_and_ends_at_the_pad(graph):
    planner, world, rec, viewer = _start(graph, Parameter('publish_plan', value=True),
                                         Parameter('plan_rate_hz', value=5.0))
    assert graph.spin_until(lambda: any(len(p.poses) > 10 for p in viewer.paths), 5.0)
    path = next(p for p in viewer.paths if len(p.poses) > 10)
    assert path.header.frame_id == 'map'
    start = _xyz(path.poses[0])
    sent = [sp.position for _, sp, _ in rec.setpoints]
    # it starts at a setpoint the planner sent: the nearest one received (a loaded machine
    # may deliver that very tick's setpoint late, after the path) is within one tick's
    # travel, < 2 cm at this maneuver's speeds
    assert min(np.linalg.norm(start - s) for s in sent) < 0.02
    pad = world.pad0
    assert np.linalg.norm(_xyz(path.poses[-1]) - pad) < 0.02
    step = planner.plan.values()['plan_step']
    t = [pp.header.stamp.sec + pp.header.stamp.nanosec * 1e-9 for pp in path.poses]
    assert np.allclose(np.diff(t), step, atol=1e-6)
    # the markers: the pad with its size, the setpoint, the error circle around the vehicle
    # (an item not known at that moment -- the pad estimate stale on a busy machine -- is
    # sent as a DELETE of its marker: take the newest array that draws all three)

    def drawn():
        return next((a for a in reversed(viewer.markers)
                     if all(m.action == Marker.ADD for m in a.markers)), None)
    assert graph.spin_until(lambda: drawn() is not None, 5.0)
    by_id = {m.id: m for m in drawn().markers}
    assert by_id[0].type == Marker.CUBE and by_id[0].scale.x == pytest.approx(1.0)
    assert np.allclose(_xyz(by_id[0]), pad, atol=1e-6)
    assert by_id[1].type == Marker.SPHERE and by_id[1].action == Marker.ADD
    assert by_id[2].type == Marker.LINE_STRIP and len(by_id[2].points) == 37
    assert planner.plan.cost > 0.0
    assert graph.spin_until(lambda: rec.state == 'DONE', 15.0)
    n = len(viewer.paths)
    assert graph.spin_until(lambda: len(viewer.paths) > n, 2.0)
    assert viewer.paths[-1].poses == []          # no maneuver: the path is cleared


def test_off_by_default_and_switched_on_at_runtime(graph):
    planner, world, rec, viewer = _start(graph)
    graph.spin_for(1.5)                          # 3 periods at the default 2 Hz
    assert rec.state == 'LANDING'
    assert viewer.paths == [] and viewer.markers == []
    result = planner.set_parameters([Parameter('publish_plan', value=True)])[0]
    assert result.successful
    assert graph.spin_until(lambda: viewer.paths and viewer.markers, 3.0)
