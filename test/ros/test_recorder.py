"""The MCAP flight recorder: messages written from DDS and read back, message by message."""

import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from helpers import Graph
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from nav_msgs.msg import Odometry
from rclpy.node import Node
from std_msgs.msg import Int32, String
from trajectory_msgs.msg import MultiDOFJointTrajectory

from dmp_otsa_ros.core.diagnostics import WARN, Status
from dmp_otsa_ros.core.frames import yaw_to_quat_xyzw
from dmp_otsa_ros.ros import qos
from dmp_otsa_ros.ros.convert import odometry_to_msg, setpoint_to_msg
from dmp_otsa_ros.ros.diagnostics import DIAGNOSTICS_QOS, diagnostic_array
from dmp_otsa_ros.ros.recorder import FlightRecorder, message_definition


@pytest.fixture
def graph():
    with Graph() as g:
        yield g


class Source(Node):
    """Publishes the kinds of message the graph has: odometry, setpoints, states, diagnostics."""

    def __init__(self, **kwargs):
        super().__init__('source', **kwargs)
        self.odom = self.create_publisher(Odometry, 'vehicle/odometry', qos.SENSOR_QOS)
        self.sp = self.create_publisher(MultiDOFJointTrajectory, 'planner/setpoint',
                                        qos.SETPOINT_QOS)
        self.state = self.create_publisher(String, 'planner/state', qos.STATE_PUB_QOS)
        self.diag = self.create_publisher(DiagnosticArray, '/diagnostics', DIAGNOSTICS_QOS)
        self.extra = self.create_publisher(Int32, 'not_a_package_topic', 10)


def test_messages_written_and_read_back_field_by_field(graph, tmp_path):
    src = graph.add(Source(context=graph.context))
    src.state.publish(String(data='WAITING'))      # before the recorder: transient-local
    path = tmp_path / 'logs' / 'run.mcap'
    rec = graph.add(FlightRecorder(str(path), context=graph.context))
    assert graph.spin_until(lambda: rec.counts['/planner/state'] == 1, 5.0)
    # wait until the best-effort and reliable subscriptions are matched
    assert graph.spin_until(lambda: all(
        rec.count_publishers(t) and rec.count_subscribers(t) >= 1
        for t in ('vehicle/odometry', 'planner/setpoint', '/diagnostics')), 5.0)
    assert graph.spin_until(lambda: '/not_a_package_topic' in rec.topics, 5.0)   # discovered
    graph.spin_for(0.3)
    sent_odom, sent_sp = [], []
    for k in range(5):
        p = np.array([0.1 * k, -0.2 * k, 1.5])
        sent_odom.append((p, 0.1 * k))
        src.odom.publish(odometry_to_msg(10.0 + 0.01 * k, p, yaw_to_quat_xyzw(0.1 * k),
                                         np.array([0.5, 0.0, -0.1])))
        sent_sp.append(p + 0.01)
        src.sp.publish(setpoint_to_msg(10.0 + 0.01 * k, p + 0.01, np.zeros(3), np.zeros(3),
                                       0.2))
        graph.spin_for(0.02)
    src.state.publish(String(data='LANDING'))
    src.diag.publish(diagnostic_array(12.5, [Status('planner_node: inputs', WARN, 'late',
                                                    (('goal/odometry age (s)', '0.2'),))]))
    src.extra.publish(Int32(data=42))
    assert graph.spin_until(lambda: rec.counts['/planner/setpoint'] == 5
                            and rec.counts['/planner/state'] == 2
                            and rec.counts['/diagnostics'] == 1
                            and rec.counts['/not_a_package_topic'] == 1
                            and rec.counts['/vehicle/odometry'] >= 4, 5.0), rec.counts
    graph.nodes.remove(rec)
    graph.executor.remove_node(rec)
    rec.destroy_node()                             # finishes the file

    with open(path, 'rb') as f:
        reader = make_reader(f)
        assert reader.get_header().profile == 'ros2'
        summary = reader.get_summary()
    schemas = {s.name: s for s in summary.schemas.values()}
    assert schemas['nav_msgs/msg/Odometry'].encoding == 'ros2msg'
    assert schemas['nav_msgs/msg/Odometry'].data.decode() == \
        message_definition('nav_msgs/msg/Odometry')
    assert {c.message_encoding for c in summary.channels.values()} == {'cdr'}
    stats = summary.statistics               # what ros2 bag info prints
    assert stats.message_count == sum(rec.counts.values())
    by_topic = {c.topic: stats.channel_message_counts.get(i, 0)
                for i, c in summary.channels.items()}
    assert by_topic['/planner/setpoint'] == 5 and by_topic['/planner/state'] == 2

    got = {}
    with open(path, 'rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, channel, _, msg in reader.iter_decoded_messages(log_time_order=True):
            got.setdefault(channel.topic, []).append(msg)
    states = [m.data for m in got['/planner/state']]
    assert states == ['WAITING', 'LANDING']
    odom = got['/vehicle/odometry']
    for msg in odom:                     # best effort: every one that came, in order, intact
        k = round(msg.header.stamp.nanosec * 1e-7)
        p, yaw = sent_odom[k]
        assert msg.header.frame_id == 'map' and msg.child_frame_id == 'base_link'
        pos = msg.pose.pose.position
        assert (pos.x, pos.y, pos.z) == pytest.approx(tuple(p))
        q = msg.pose.pose.orientation
        assert (q.x, q.y, q.z, q.w) == pytest.approx(tuple(yaw_to_quat_xyzw(yaw)))
        assert len(msg.pose.covariance) == 36
    sps = got['/planner/setpoint']
    assert len(sps) == 5
    for msg, p in zip(sps, sent_sp):
        t = msg.points[0].transforms[0].translation
        assert (t.x, t.y, t.z) == pytest.approx(tuple(p))
        assert msg.header.stamp.sec == 10
    (diag,) = got['/diagnostics']
    (status,) = diag.status
    assert status.name == 'planner_node: inputs' and status.level == WARN
    assert [(kv.key, kv.value) for kv in status.values] == [('goal/odometry age (s)', '0.2')]
    assert [m.data for m in got['/not_a_package_topic']] == [42]


def test_flight_recorder_executable_records_until_ctrl_c(graph, tmp_path):
    root = Path(__file__).resolve().parents[2]
    env = dict(os.environ, PYTHONPATH=str(root) + os.pathsep + os.environ.get('PYTHONPATH', ''))
    out = tmp_path / 'flight.mcap'
    proc = subprocess.Popen([sys.executable, '-m', 'dmp_otsa_ros.ros.recorder', '--out', str(out),
                             '--ros-args', '-r', '__ns:=/uav1'], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        ns = ['--ros-args', '-r', '__ns:=/uav1']
        src = graph.add(Source(context=graph.context, cli_args=ns))
        assert graph.spin_until(lambda: src.state.get_subscription_count() >= 1
                                and src.odom.get_subscription_count() >= 1, 30.0)
        src.state.publish(String(data='IDLE'))
        # best effort: a message sent before the recorder's side of the match is complete
        # is lost for good (seen on a busy machine), so send 20 over a second
        for k in range(20):
            src.odom.publish(odometry_to_msg(5.0 + 0.1 * k, np.array([k, 0.0, 1.0]),
                                             (0.0, 0.0, 0.0, 1.0), np.zeros(3)))
            graph.spin_for(0.05)
        graph.spin_for(0.5)
    finally:
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=30)
    assert proc.returncode == 0, err[-2000:]
    assert 'flight_recorder:' in err and str(out) in err
    got = {}
    with open(out, 'rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, channel, _, msg in reader.iter_decoded_messages():
            got.setdefault(channel.topic, []).append(msg)
    assert [m.data for m in got['/uav1/planner/state']] == ['IDLE']
    assert 1 <= len(got['/uav1/vehicle/odometry']) <= 20     # best effort: most of them
    assert all(m.header.stamp.sec in (5, 6) for m in got['/uav1/vehicle/odometry'])
