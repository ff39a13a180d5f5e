"""/diagnostics over the middleware: the planner's status goes ERROR when the pad's data stop."""

import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from helpers import NS_ARGS, Graph, Recorder, World
from rclpy.node import Node
from rclpy.parameter import Parameter

from dmp_otsa_ros.nodes.goal_tracker_node import GoalTrackerNode
from dmp_otsa_ros.nodes.planner_node import PlannerNode
from dmp_otsa_ros.ros.diagnostics import DIAGNOSTICS_QOS


class Monitor(Node):
    """Keeps every DiagnosticStatus heard on /diagnostics, with its array's hardware id."""

    def __init__(self, **kwargs):
        super().__init__('monitor', **kwargs)
        self.statuses = []
        self.create_subscription(DiagnosticArray, '/diagnostics',
                                 lambda m: self.statuses.extend(m.status), DIAGNOSTICS_QOS)

    def find(self, name: str, level: bytes, text: str = ''):
        return [s for s in self.statuses
                if s.name == name and s.level == level and text in s.message]


@pytest.fixture
def graph():
    with Graph() as g:
        yield g


def test_pad_data_pulled_mid_landing_turns_the_planner_status_error(graph):
    planner = graph.add(PlannerNode(context=graph.context, cli_args=NS_ARGS))
    world = graph.add(World(context=graph.context, cli_args=NS_ARGS))
    rec = graph.add(Recorder(context=graph.context, cli_args=NS_ARGS))
    mon = graph.add(Monitor(context=graph.context))
    assert graph.spin_until(lambda: rec.state == 'WAITING')
    assert graph.spin_until(lambda: mon.find('planner_node: inputs', DiagnosticStatus.OK), 5.0)
    assert not mon.find('planner_node: state', DiagnosticStatus.ERROR)
    response = graph.call(rec, 'planner/start')
    assert response.success, response.message
    assert graph.spin_until(lambda: mon.find('planner_node: maneuver', DiagnosticStatus.OK,
                                             'running'), 5.0)
    assert rec.state == 'LANDING'
    world.send_goal = False                    # the pad's data stop mid-maneuver
    assert graph.spin_until(lambda: mon.find('planner_node: state', DiagnosticStatus.ERROR,
                                             'goal/odometry lost'), 5.0)
    assert planner.state.value == 'ABORTED'
    error = mon.find('planner_node: state', DiagnosticStatus.ERROR)[-1]
    assert error.hardware_id == '/uav1/planner_node'
    assert {kv.key: kv.value for kv in error.values}['state'] == 'ABORTED'
    inputs = [s for s in mon.statuses if s.name == 'planner_node: inputs'][-1]
    ages = {kv.key: kv.value for kv in inputs.values}
    assert float(ages['goal/odometry age (s)']) > float(ages['goal/odometry timeout (s)'])


def test_tracker_status_reports_the_track(graph):
    graph.add(GoalTrackerNode(context=graph.context,
                              parameter_overrides=[Parameter('publish_rate_hz', value=20.0)]))
    world = graph.add(World(context=graph.context, goal='pose', rate_hz=50.0))
    mon = graph.add(Monitor(context=graph.context))
    assert graph.spin_until(lambda: mon.find('goal_tracker_node: track', DiagnosticStatus.OK,
                                             'pad tracked'), 8.0)
    world.send_goal = False
    assert graph.spin_until(lambda: mon.find('goal_tracker_node: track', DiagnosticStatus.WARN,
                                             'track lost'), 8.0)
