"""
A subscription that no executor wakes for: its owner takes the queued messages when it needs them.

planner_node reads ``vehicle/odometry`` and ``goal/odometry`` (50 Hz each from
the bridge and the tracker by default) only at its 100 Hz tick. With an ordinary
subscription the executor wakes up, takes and calls back for every message (100
wake-ups a second more than the tick's 100); a :class:`PolledSubscription` is a
plain rcl subscription that is in no node's list, so no executor waits on it,
and :meth:`PolledSubscription.take` returns everything queued since the last
call, oldest first, each with the time it arrived. It is a real subscription in
the ROS graph (``ros2 topic info`` and a publisher's ``get_subscription_count()``
see it) with the QoS it is given; its queue depth must cover the messages that
arrive between two takes (``KEEP_LAST`` drops the oldest beyond it).

The arrival time is the middleware's reception time (``received_timestamp`` of the
message info, system clock), so a message taken a tick late is still aged from
when it arrived. It is never before the previous arrival on this subscription,
nor after now. It is used only when the owner's clock is the system clock; on simulated
time (``use_sim_time``) or when the middleware gives no reception time, the
arrival is the time of the take.

rclpy (Jazzy, 7.1) has no public call for this: the subscription object is
``rclpy.impl.implementation_singleton.rclpy_implementation.Subscription`` and its
``take_message`` (what ``Node.create_subscription`` and the executors use).
"""

from __future__ import annotations

from typing import List, Tuple

from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rclpy.type_support import check_is_valid_msg_type

__all__ = ['PolledSubscription']


class PolledSubscription:
    """A subscription of ``node`` read by :meth:`take` only (see the module docstring)."""

    def __init__(self, node: Node, msg_type, topic: str, qos_profile: QoSProfile, *,
                 raw: bool = False):
        check_is_valid_msg_type(msg_type)      # also loads the type support
        self.msg_type = msg_type
        self.raw = raw                         # take the serialized bytes, not the message
        self.depth = max(int(qos_profile.depth), 1)
        with node.handle:
            self._handle = _rclpy.Subscription(node.handle, msg_type, topic,
                                               qos_profile.get_c_qos_profile())
        self.topic = self._handle.get_topic_name()
        self._last_ns = None                    # arrival of the last message taken

    def take(self, now_ns: int, received: bool = True) -> List[Tuple[object, int]]:
        """
        Return the queued messages, oldest first, as ``(message, arrival ns)``.

        A message is its serialized ``bytes`` when the subscription is ``raw``.
        ``now_ns``: the node clock now. ``received``: the node clock is the system
        clock, so the middleware's reception time is the arrival (module
        docstring); else the arrival is ``now_ns``. At most ``depth`` messages
        (more that arrive meanwhile wait for the next call).
        """
        out = []
        with self._handle:
            for _ in range(self.depth):
                taken = self._handle.take_message(self.msg_type, self.raw)
                if taken is None:
                    break
                msg, info = taken
                arrival = info.get('received_timestamp') if received else None
                if not arrival or arrival <= 0:
                    arrival = now_ns
                if self._last_ns is not None and arrival < self._last_ns:
                    arrival = self._last_ns
                arrival = min(arrival, now_ns)     # never in the future (a clock reset)
                self._last_ns = arrival
                out.append((msg, arrival))
        return out

    def get_publisher_count(self) -> int:
        """Return the number of publishers matched with this subscription."""
        with self._handle:
            return self._handle.get_publisher_count()

    def destroy(self) -> None:
        """Destroy the rcl subscription (before its node is destroyed)."""
        self._handle.destroy_when_not_in_use()
