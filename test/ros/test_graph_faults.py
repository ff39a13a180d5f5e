"""
Fault-matrix rows at topic level (docs/fault_matrix.md, the ROS graph section).

Bad input, clock jumps, every parameter out of range. Each row ends in a named
error or a safe hold.
"""

import math

import numpy as np
import pytest
from helpers import ClockSource, Graph, Recorder, World, wall_now
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.parameter import Parameter
from std_msgs.msg import Float64, String
from trajectory_msgs.msg import MultiDOFJointTrajectory

from dmp_otsa_ros.core.frames import yaw_to_quat_xyzw
from dmp_otsa_ros.nodes import dynamics_node, goal_tracker_node, planner_node
from dmp_otsa_ros.nodes.dynamics_node import DynamicsNode
from dmp_otsa_ros.nodes.goal_tracker_node import GoalTrackerNode
from dmp_otsa_ros.nodes.planner_node import PlannerNode
from dmp_otsa_ros.ros import qos
from dmp_otsa_ros.ros.convert import odometry_to_msg, setpoint_to_msg

FAST = [Parameter('demo_duration', value=3.0),       # tau ~ 4 s: time to inject a fault
        Parameter('vehicle_timeout', value=1.0), Parameter('goal_timeout', value=1.0)]
NODES = {'planner_node': (PlannerNode, planner_node.SPECS),
         'goal_tracker_node': (GoalTrackerNode, goal_tracker_node.SPECS),
         'dynamics_node': (DynamicsNode, dynamics_node.SPECS)}


@pytest.fixture
def graph():
    with Graph() as g:
        yield g


# -- parameters ---------------------------------------------------------------------------

def _bad(spec):
    """Return a value outside the spec's range (or of the wrong type for a bool)."""
    if spec.kind == 'float':
        return float(spec.high) * 2.0 + 1.0
    if spec.kind == 'int':
        return int(spec.high) * 2 + 1
    if spec.kind == 'vector3':
        return [float(spec.high) * 2.0 + 1.0, 0.0, 0.0]
    if spec.kind == 'bool':
        return 'yes'
    if spec.kind == 'choice':
        return 'no_such_choice'
    return ''                        # a string that must not be empty


def _refusable(specs):
    return [s for s in specs if not (s.kind == 'string' and s.default == '' and not s.choices)]


@pytest.mark.parametrize('node_name', sorted(NODES))
def test_every_parameter_out_of_range_at_start_up_is_a_named_refusal(graph, node_name):
    cls, specs = NODES[node_name]
    for spec in _refusable(specs):
        bad = _bad(spec)
        with pytest.raises(ValueError) as err:
            cls(context=graph.context, parameter_overrides=[Parameter(spec.name, value=bad)])
        text = str(err.value)
        assert f"'{spec.name}'" in text and 'allowed' in text, text      # name and range
        shown = (repr(bad), str(bad), f'{bad:g}' if isinstance(bad, float) else str(bad))
        assert any(f"'{spec.name}' = {v}" in text for v in shown), text   # name = value


@pytest.mark.parametrize('node_name', sorted(NODES))
def test_every_parameter_out_of_range_at_runtime_is_refused_and_kept(graph, node_name):
    cls, specs = NODES[node_name]
    node = graph.add(cls(context=graph.context))
    for spec in _refusable(specs):
        before = node.get_parameter(spec.name).value
        result = node.set_parameters([Parameter(spec.name, value=_bad(spec))])[0]
        assert not result.successful, spec.name
        if spec.kind == 'bool':      # rclpy refuses the type before our check sees it
            assert 'Wrong parameter type' in result.reason, result.reason
        else:
            assert spec.name in result.reason, result.reason
        after = node.get_parameter(spec.name).value
        assert after == before or (isinstance(after, (list, tuple)) and
                                   list(after) == list(before)), spec.name
    assert node.context.ok()                                  # the node lives on


# -- planner_node inputs ------------------------------------------------------------------

def _nan(msg):
    msg.pose.pose.position.x = math.nan


def _inf(msg):
    msg.twist.twist.linear.y = math.inf


def _wrong_frame(msg):
    msg.header.frame_id = 'odom'


def _absurd(msg):
    msg.pose.pose.position.y = 1.0e6


def _zero_quaternion(msg):
    q = msg.pose.pose.orientation
    q.x = q.y = q.z = q.w = 0.0


FAULTS = {'nan': (_nan, 'not finite'), 'inf': (_inf, 'not finite'),
          'wrong_frame': (_wrong_frame, "'odom'"), 'absurd': (_absurd, 'implausible'),
          'zero_quaternion': (_zero_quaternion, 'unit quaternion')}


def _landing(graph, *extra):
    planner = graph.add(PlannerNode(context=graph.context, parameter_overrides=FAST
                                    + list(extra)))
    world = graph.add(World(context=graph.context))
    rec = graph.add(Recorder(context=graph.context))
    injector = graph.add(Node('injector', context=graph.context))
    pubs = {topic: injector.create_publisher(Odometry, topic, qos.SENSOR_QOS)
            for topic in ('vehicle/odometry', 'goal/odometry')}
    assert graph.spin_until(lambda: rec.state == 'WAITING')
    assert graph.call(rec, 'planner/start').success
    assert graph.spin_until(lambda: len(rec.setpoints) >= 20)
    assert graph.spin_until(lambda: all(p.get_subscription_count() > 0 for p in pubs.values()))
    return planner, world, rec, pubs


def _inject(graph, world, pub, topic, msg, done) -> bool:
    """
    Publish ``msg`` on ``topic`` with the stand-in's stream paused until ``done()``.

    Paused because the planner's depth-1 best-effort queue would drop it for a newer one.
    """
    attr = 'send_vehicle' if topic == 'vehicle/odometry' else 'send_goal'
    setattr(world, attr, False)
    try:
        for _ in range(20):
            pub.publish(msg)
            if graph.spin_until(done, 0.05):
                return True
        return False
    finally:
        setattr(world, attr, True)


def _good(topic, world):
    if topic == 'vehicle/odometry':
        return odometry_to_msg(wall_now(), world.vehicle, yaw_to_quat_xyzw(0.3), np.zeros(3))
    return odometry_to_msg(wall_now(), world.pad0, (0.0, 0.0, 0.0, 1.0), np.zeros(3),
                           child_frame_id='landing_pad')


def _assert_safe_hold(rec, t_abort):
    assert rec.setpoints and rec.setpoints[-1][1].stamp >= t_abort
    before = [sp for _, sp, _ in rec.setpoints if sp.stamp < t_abort - 1e-6]
    after = [sp for _, sp, _ in rec.setpoints if sp.stamp >= t_abort - 1e-6]
    assert after, 'no hold after the abort'
    for sp in after:
        assert np.allclose(sp.velocity, 0.0) and np.allclose(sp.position, after[0].position)
    assert np.linalg.norm(after[0].position - before[-1].position) < 0.2   # where it was


@pytest.mark.parametrize('topic', ['vehicle/odometry', 'goal/odometry'])
@pytest.mark.parametrize('fault', sorted(FAULTS))
def test_a_bad_planner_input_aborts_with_its_name_into_a_hold(graph, topic, fault):
    planner, world, rec, pubs = _landing(graph)
    mutate, words = FAULTS[fault]
    msg = _good(topic, world)
    mutate(msg)
    assert _inject(graph, world, pubs[topic], topic, msg,
                   lambda: planner.state.value == 'ABORTED')
    assert graph.spin_until(lambda: rec.state == 'ABORTED', 5.0)
    reason = planner.supervisor.reason
    assert reason.startswith(f'bad input: {topic}') and words in reason, reason
    t_abort = planner.supervisor.aborted_at
    assert graph.spin_until(lambda: sum(sp.stamp > t_abort for _, sp, _ in rec.setpoints) >= 5)
    _assert_safe_hold(rec, t_abort)


@pytest.mark.parametrize('topic', ['vehicle/odometry', 'goal/odometry'])
def test_an_out_of_order_planner_input_is_dropped_and_the_landing_goes_on(graph, topic):
    planner, world, rec, pubs = _landing(graph)
    msg = _good(topic, world)
    msg.pose.pose.position.x += 0.4                          # and it would move things
    msg.header.stamp.sec -= 1                                # stamped 1 s in the past
    assert _inject(graph, world, pubs[topic], topic, msg,
                   lambda: planner.supervisor.dropped[topic] >= 1)
    assert graph.spin_until(lambda: rec.state == 'DONE', 15.0)
    assert planner.supervisor.goal_jumps == 0
    assert np.linalg.norm(world.vehicle - world.pad0) < 0.05


def test_vehicle_mode_nonsense_is_a_take_over_and_the_setpoints_stop(graph):
    planner, world, rec, pubs = _landing(graph)
    assert graph.spin_until(lambda: world.pub_mode.get_subscription_count() > 0)
    world.send_mode('')
    assert graph.spin_until(lambda: rec.state == 'ABORTED', 5.0)
    assert 'pilot take-over: vehicle mode is ' in planner.supervisor.reason
    t_abort = planner.supervisor.aborted_at
    graph.spin_for(0.3)                 # the pilot has it: the hold is released, not sent
    assert [sp for _, sp, _ in rec.setpoints if sp.stamp > t_abort] == []


def test_a_ros_clock_jump_forwards_pauses_and_backwards_aborts_into_a_hold(graph):
    sim = Parameter('use_sim_time', value=True)
    clock = graph.add(ClockSource(context=graph.context))
    planner = graph.add(PlannerNode(context=graph.context, parameter_overrides=FAST + [sim]))
    world = graph.add(World(context=graph.context, parameter_overrides=[sim]))
    rec = graph.add(Recorder(context=graph.context))
    nodes, tick = [planner, world], 10_000_000

    def run(n):
        """Run n ticks, each: the setpoint out and the stand-in's data of this time taken."""
        for _ in range(n):
            count = len(rec.setpoints)
            now = (clock.ns + tick) * 1e-9 - 1e-9
            clock.advance(graph, nodes, tick, wait=lambda: len(rec.setpoints) > count and all(
                d is not None and d[0] >= now for d in (planner.supervisor._vehicle,
                                                        planner.supervisor._goal)))

    clock.advance_until(graph, nodes, tick, lambda: rec.state == 'WAITING')
    assert graph.call(rec, 'planner/start').success
    run(50)
    before = rec.setpoints[-1][1]
    clock.advance(graph, nodes, 100 * 10 ** 9)               # 100 s forwards in one message
    run(20)
    assert planner.state.value == 'LANDING', planner.supervisor.reason
    jumped = [sp for _, sp, _ in rec.setpoints if sp.stamp > before.stamp]
    top = max(np.linalg.norm(sp.velocity) for _, sp, _ in rec.setpoints)
    assert np.linalg.norm(jumped[0].position - before.position) <= top * 0.1 + 1e-3
    assert planner.supervisor.late_steps == 1
    clock.advance(graph, nodes, -10 * 10 ** 9)               # and 10 s back
    clock.advance_until(graph, nodes, tick, lambda: planner.state.value == 'ABORTED', 20)
    assert 'clock went back' in planner.supervisor.reason
    assert graph.spin_until(lambda: rec.state == 'ABORTED', 5.0)
    n = len(rec.setpoints)
    run(10)
    holds = [sp for _, sp, _ in rec.setpoints[n:]]
    assert holds and all(np.allclose(sp.velocity, 0.0) and
                         np.allclose(sp.position, holds[0].position) for sp in holds)


# -- dynamics_node inputs (goal_tracker_node: test_goal_tracker_node.py) ------------------

def test_dynamics_refuses_inf_absurd_and_out_of_order_setpoints_and_nonsense_phase(graph):
    dyn = graph.add(DynamicsNode(context=graph.context, parameter_overrides=[
        Parameter('scenario', value='none'), Parameter('vehicle_start', value=[0.0, 0.0, 2.0]),
        Parameter('push_force', value=[1.0, 0.0, 0.0]),
        Parameter('push_start_phase', value=0.5)]))
    probe = graph.add(Node('probe', context=graph.context))
    pub = probe.create_publisher(MultiDOFJointTrajectory, 'planner/setpoint', qos.SETPOINT_QOS)
    phase = probe.create_publisher(Float64, 'planner/phase', qos.TELEMETRY_QOS)
    state = probe.create_publisher(String, 'planner/state', qos.STATE_PUB_QOS)
    assert graph.spin_until(lambda: pub.get_subscription_count() > 0, 5.0)
    zero = [0.0, 0.0, 0.0]
    good = setpoint_to_msg(100.0, [0.1, 0.0, 2.0], zero, zero, 0.0)
    inf = setpoint_to_msg(101.0, [0.2, 0.0, 2.0], zero, zero, 0.0)
    inf.points[0].velocities[0].linear.x = math.inf
    absurd = setpoint_to_msg(102.0, [5.0e4, 0.0, 2.0], zero, zero, 0.0)
    old = setpoint_to_msg(50.0, [3.0, 3.0, 3.0], zero, zero, 0.0)      # before the good one
    for msg in (good, inf, absurd, old):
        pub.publish(msg)
    assert graph.spin_until(lambda: dyn.refused_setpoints >= 3, 5.0)
    assert np.allclose(dyn.world.controller.target_position, [0.1, 0.0, 2.0])
    state.publish(String(data='NONSENSE'))
    for value in (math.nan, math.inf, 5.0, -1.0):
        phase.publish(Float64(data=value))
    t0 = dyn.world.time
    assert graph.spin_until(lambda: dyn.world.time > t0 + 0.3, 10.0)
    assert dyn.world.maneuver_start_time is None            # nothing started the push
    assert dyn.world.external_force == (0.0, 0.0, 0.0)
