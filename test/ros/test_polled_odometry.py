"""
planner_node takes its odometry at the tick (ros/polled.py): every message is still checked.

The odometry subscriptions wake no executor; the tick hands the supervisor every
message queued since the last one, oldest first, with its arrival time. These
tests put several messages in the queue at once (no spin between them) and check
that each safety rule sees each message: a bad one among good ones still aborts
with its name, an out-of-order one is still dropped, a message taken late is
aged from its arrival, and a source that stops is still lost after its timeout.
"""

import math
import time

import numpy as np
import pytest
from helpers import ClockSource, Graph, Recorder, World, wall_now
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import ReliabilityPolicy

from dmp_otsa_ros.core.frames import yaw_to_quat_xyzw
from dmp_otsa_ros.nodes.planner_node import PlannerNode
from dmp_otsa_ros.ros import qos
from dmp_otsa_ros.ros.convert import odometry_to_msg
from dmp_otsa_ros.ros.polled import PolledSubscription

FAST = [Parameter('demo_duration', value=3.0),       # tau ~ 4 s: time to inject a fault
        Parameter('vehicle_timeout', value=1.0), Parameter('goal_timeout', value=1.0)]
TOPICS = ('vehicle/odometry', 'goal/odometry')


@pytest.fixture
def graph():
    with Graph() as g:
        yield g


def _good(topic, world, stamp=None):
    stamp = wall_now() if stamp is None else stamp
    if topic == 'vehicle/odometry':
        return odometry_to_msg(stamp, world.vehicle, yaw_to_quat_xyzw(0.3), np.zeros(3))
    return odometry_to_msg(stamp, world.pad0, (0.0, 0.0, 0.0, 1.0), np.zeros(3),
                           child_frame_id='landing_pad')


def _landing(graph):
    planner = graph.add(PlannerNode(context=graph.context, parameter_overrides=FAST))
    world = graph.add(World(context=graph.context))
    rec = graph.add(Recorder(context=graph.context))
    injector = graph.add(Node('injector', context=graph.context))
    pubs = {t: injector.create_publisher(Odometry, t, qos.SENSOR_QOS) for t in TOPICS}
    assert graph.spin_until(lambda: rec.state == 'WAITING')
    assert graph.call(rec, 'planner/start').success
    assert graph.spin_until(lambda: len(rec.setpoints) >= 20)
    assert graph.spin_until(lambda: all(p.get_subscription_count() > 0 for p in pubs.values()))
    return planner, world, rec, pubs


def test_the_planner_subscriptions_are_in_the_graph_and_wake_no_executor(graph):
    planner = graph.add(PlannerNode(context=graph.context))
    probe = graph.add(Node('probe', context=graph.context))
    for topic in TOPICS:
        pub = probe.create_publisher(Odometry, topic, qos.SENSOR_QOS)
        assert graph.spin_until(lambda: pub.get_subscription_count() == 1)
        info = probe.get_subscriptions_info_by_topic('/' + topic)
        assert [i.node_name for i in info] == ['planner_node']
        assert info[0].qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT
    # no executor entity: only the mode and guided subscriptions are the node's own
    assert sorted(s.topic_name for s in planner.subscriptions) == [
        '/vehicle/guided', '/vehicle/mode']


@pytest.mark.parametrize('topic', TOPICS)
def test_a_bad_message_between_good_ones_in_one_tick_still_aborts_with_its_name(graph, topic):
    planner, world, rec, pubs = _landing(graph)
    bad = _good(topic, world)
    bad.pose.pose.position.x = math.nan
    for msg in (_good(topic, world), bad, _good(topic, world)):   # no spin in between:
        pubs[topic].publish(msg)                                  # one queue, one take
    assert graph.spin_until(lambda: planner.state.value == 'ABORTED', 5.0)
    reason = planner.supervisor.reason
    assert reason.startswith(f'bad input: {topic}') and 'not finite' in reason, reason
    assert graph.spin_until(lambda: rec.state == 'ABORTED', 5.0)


@pytest.mark.parametrize('topic', TOPICS)
def test_an_out_of_order_message_in_a_burst_is_dropped_and_the_landing_goes_on(graph, topic):
    planner, world, rec, pubs = _landing(graph)
    now = wall_now()
    old = _good(topic, world, now - 1.0)                         # stamped 1 s in the past
    old.pose.pose.position.x += 0.4                              # and it would move things
    for msg in (_good(topic, world, now), old):
        pubs[topic].publish(msg)
    assert graph.spin_until(lambda: planner.supervisor.dropped[topic] >= 1, 5.0)
    assert planner.state.value == 'LANDING'
    assert graph.spin_until(lambda: rec.state == 'DONE', 15.0)
    assert planner.supervisor.goal_jumps == 0


def test_a_message_taken_late_is_aged_from_its_arrival(graph):
    """The pad estimate is extrapolated from when the message arrived, not from the take."""
    planner = graph.add(PlannerNode(context=graph.context, parameter_overrides=[
        Parameter('goal_timeout', value=5.0)]))
    probe = graph.add(Node('probe', context=graph.context))
    pub = probe.create_publisher(Odometry, 'goal/odometry', qos.SENSOR_QOS)
    assert graph.spin_until(lambda: pub.get_subscription_count() == 1)
    before = wall_now()
    pub.publish(odometry_to_msg(before, (1.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0), (1.0, 0.0, 0.0),
                                child_frame_id='landing_pad'))
    time.sleep(0.5)                     # no spin: the message waits in the queue
    planner._take_odometry()           # what the next tick, start or abort does first
    taken = wall_now()
    x = planner.supervisor.pad_estimate(taken)[0][0]
    # moved 1 m/s since it arrived (after `before`, at least 0.25 s before the take)
    assert 1.0 + 0.25 < x <= 1.0 + (taken - before) + 1e-6, x


def test_take_returns_the_queue_oldest_first_with_arrivals_in_order(graph):
    node = graph.add(Node('taker', context=graph.context))
    sub = PolledSubscription(node, Odometry, 'vehicle/odometry', qos.POLLED_SENSOR_QOS)
    pub = node.create_publisher(Odometry, 'vehicle/odometry', qos.SENSOR_QOS)
    try:
        assert graph.spin_until(lambda: sub.get_publisher_count() == 1)
        assert sub.topic == '/vehicle/odometry'
        t0 = time.time_ns()
        for i in range(qos.POLLED_SENSOR_QOS.depth + 3):       # 3 more than the queue holds
            pub.publish(odometry_to_msg(1.0 + i, (float(i), 0.0, 0.0), (0.0, 0.0, 0.0, 1.0),
                                        (0.0, 0.0, 0.0)))
        now = time.time_ns()
        taken = sub.take(now)
        xs = [msg.pose.pose.position.x for msg, _ in taken]
        assert xs == [float(i) for i in range(3, qos.POLLED_SENSOR_QOS.depth + 3)]
        arrivals = [a for _, a in taken]
        assert all(t0 <= a <= now for a in arrivals) and arrivals == sorted(arrivals)
        assert sub.take(time.time_ns()) == []
        pub.publish(odometry_to_msg(50.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0),
                                    (0.0, 0.0, 0.0)))
        sim_now = 7_000_000_000                                   # a simulated clock
        (msg, arrival), = sub.take(sim_now, received=False)
        assert arrival == sim_now and msg.header.stamp.sec == 50   # arrived: at the take
    finally:
        sub.destroy()


def test_goal_lost_fires_after_its_timeout_of_ticks_on_simulated_time(graph):
    """Drained at the tick, the pad is lost after goal_timeout of running ticks, not before."""
    sim = Parameter('use_sim_time', value=True)
    clock = graph.add(ClockSource(context=graph.context))
    planner = graph.add(PlannerNode(context=graph.context, parameter_overrides=[
        sim, Parameter('goal_timeout', value=0.3)]))
    world = graph.add(World(context=graph.context, parameter_overrides=[sim]))
    rec = graph.add(Recorder(context=graph.context))
    nodes, tick = [planner, world], 10_000_000

    def step():
        """One 10 ms tick: the planner's tick and the stand-in's data of this time."""
        ticks = planner.supervisor.ticks
        clock.advance(graph, nodes, tick, wait=lambda: planner.supervisor.ticks > ticks)

    clock.advance_until(graph, nodes, tick, lambda: rec.state == 'WAITING')
    for _ in range(20):
        step()
        assert planner.state.value == 'WAITING', planner.supervisor.reason
    world.send_goal = False
    steps = 0
    while planner.state.value == 'WAITING' and steps < 100:
        step()
        steps += 1
    assert planner.state.value == 'IDLE'
    assert 'goal/odometry lost' in planner.supervisor.reason
    # 0.3 s of 10 ms ticks, the two-tick rule, and at most one tick for the last take
    assert 30 <= steps <= 34, steps
