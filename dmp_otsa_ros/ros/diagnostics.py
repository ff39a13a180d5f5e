"""
``/diagnostics``: Status lists to ``diagnostic_msgs/DiagnosticArray``, in one place.

Every node builds its statuses without ROS (:mod:`dmp_otsa_ros.core.diagnostics`,
:mod:`dmp_otsa_ros.mavlink.diagnostics`); :func:`attach_diagnostics` gives it the
publisher and the 1 Hz timer (the node clock: 1 Hz of simulated time under
``use_sim_time``). The topic is absolute (``/diagnostics``, what
``diagnostic_aggregator``, ``rqt_robot_monitor`` and Foxglove's diagnostics panel
read) even inside a namespace; each status's ``hardware_id`` is the node's fully
qualified name, so two vehicles' statuses stay apart.
"""

from __future__ import annotations

from typing import Callable, Iterable, List

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from dmp_otsa_ros.core.diagnostics import Status
from dmp_otsa_ros.ros.convert import to_time_msg

__all__ = ['DIAGNOSTICS_TOPIC', 'DIAGNOSTICS_QOS', 'PERIOD', 'status_to_msg',
           'diagnostic_array', 'attach_diagnostics']

DIAGNOSTICS_TOPIC = '/diagnostics'
#: reliable, volatile, keep last 10 (diagnostic_updater's profile).
DIAGNOSTICS_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE,
                             history=HistoryPolicy.KEEP_LAST, depth=10,
                             durability=DurabilityPolicy.VOLATILE)
PERIOD = 1.0    #: s between two reports


def status_to_msg(status: Status, hardware_id: str = '') -> DiagnosticStatus:
    """Build one DiagnosticStatus (level as the message's byte) from a Status."""
    if status.level not in (0, 1, 2, 3):
        raise ValueError(f'diagnostic level {status.level!r} is invalid: expected 0-3')
    return DiagnosticStatus(level=bytes([status.level]), name=status.name,
                            message=status.message, hardware_id=hardware_id,
                            values=[KeyValue(key=k, value=v) for k, v in status.values])


def diagnostic_array(stamp, statuses: Iterable[Status], hardware_id: str = '') -> DiagnosticArray:
    """Build the DiagnosticArray of ``statuses`` stamped ``stamp`` (a Time or float s)."""
    msg = DiagnosticArray()
    msg.header.stamp = to_time_msg(stamp)
    msg.status = [status_to_msg(s, hardware_id) for s in statuses]
    return msg


def attach_diagnostics(node, build: Callable[[float], List[Status]]):
    """
    Publish ``build(now)`` on ``/diagnostics`` every second of ``node``'s clock.

    ``now`` is the node clock in float seconds. Returns the timer.
    """
    pub = node.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, DIAGNOSTICS_QOS)
    hardware_id = node.get_fully_qualified_name()

    def report():
        now = node.get_clock().now()
        pub.publish(diagnostic_array(now.to_msg(), build(now.nanoseconds * 1e-9), hardware_id))

    return node.create_timer(PERIOD, report)
