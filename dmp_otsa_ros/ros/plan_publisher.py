"""
planner_node's ``planner/path`` and ``planner/markers``, on a timer of their own.

With ``publish_plan`` (off by default) every ``1 / plan_rate_hz`` s of the node
clock: ``planner/path`` (nav_msgs/Path in ``map``) is the rest of the maneuver as
it would fly if nothing disturbed it, pose ``i`` stamped ``now + i plan_step``
(empty outside LANDING, so an old path does not stay on the screen);
``planner/markers`` (visualization_msgs/MarkerArray, namespace ``planner``) holds
the pad (``pad_size`` wide), the setpoint and the vehicle's error circle (radius
e_t). Both TELEMETRY_QOS (reliable, volatile): RViz's and Foxglove's defaults
connect. The rollout runs here, never in the 100 Hz tick (:mod:`..core.plan_view`).
"""

from __future__ import annotations

import time
from typing import Callable

from nav_msgs.msg import Path
from visualization_msgs.msg import MarkerArray

from dmp_otsa_ros.core.frames import WORLD_FRAME
from dmp_otsa_ros.core.plan_view import plan_view
from dmp_otsa_ros.ros import qos
from dmp_otsa_ros.ros.convert import path_to_msg, plan_markers_to_msg, to_time_msg

__all__ = ['PlanPublisher']


class PlanPublisher:
    """
    Publish the plan of ``supervisor`` (module docstring).

    ``values()`` returns the node's current parameter values (``publish_plan``,
    ``plan_rate_hz``, ``plan_step``, ``pad_size``); a new rate applies at the next
    publication. ``cost`` is the wall time (s) the last publication took.
    """

    def __init__(self, node, supervisor, values: Callable[[], dict]):
        self.node, self.supervisor, self.values = node, supervisor, values
        self.pub_path = node.create_publisher(Path, 'planner/path', qos.TELEMETRY_QOS)
        self.pub_markers = node.create_publisher(MarkerArray, 'planner/markers',
                                                 qos.TELEMETRY_QOS)
        self.cost = 0.0
        self._rate = values()['plan_rate_hz']
        self._timer = node.create_timer(1.0 / self._rate, self.publish)

    def publish(self) -> None:
        """Publish the path and the markers now (nothing if ``publish_plan`` is false)."""
        v = self.values()
        if v['plan_rate_hz'] != self._rate:
            self.node.destroy_timer(self._timer)
            self._rate = v['plan_rate_hz']
            self._timer = self.node.create_timer(1.0 / self._rate, self.publish)
        if not v['publish_plan']:
            return
        t0 = time.perf_counter()
        now = self.node.get_clock().now()
        stamp = to_time_msg(now)
        view = plan_view(self.supervisor, now.nanoseconds * 1e-9, v['plan_step'])
        try:
            if view.path is None:
                path = Path()
                path.header.stamp, path.header.frame_id = stamp, WORLD_FRAME
            else:
                path = path_to_msg(stamp, view.path, view.path_yaw, v['plan_step'])
            markers = plan_markers_to_msg(stamp, view.pad, view.pad_yaw, v['pad_size'],
                                          view.setpoint, view.vehicle, view.error)
        except ValueError as exc:          # never draw a NaN: say so and skip this one
            self.node.get_logger().warning(f'planner/path not published: {exc}',
                                           throttle_duration_sec=5.0)
            return
        self.pub_path.publish(path)
        self.pub_markers.publish(markers)
        self.cost = time.perf_counter() - t0
