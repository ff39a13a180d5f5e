"""
goal_tracker_node: constant-velocity Kalman filter over raw landing-pad poses.

Subscribes ``goal/pose`` (geometry_msgs/PoseStamped in ``frame_id``, POSE_SUB_QOS:
best-effort, depth 10) and publishes ``goal/odometry`` (nav_msgs/Odometry with
covariance, SENSOR_QOS) every ``1 / publish_rate_hz`` s of the node clock, the
filter state predicted to the node's "now" (the pose is older by the mocap and
network latency). The filter, its rejections (non-finite, duplicate, out of
order, stale, future, Mahalanobis outliers; a wrong frame_id is refused here)
and its timeout are :class:`dmp_otsa_ros.core.tracking.GoalTracker`'s. After the
timeout without an accepted pose the node stops publishing and logs why, so the
planner sees the goal as lost; the next good pose restarts the track. ``/diagnostics``
at 1 Hz: the track, its update rate, the rejections, the position covariance.

``goal/odometry``: header.frame_id = ``frame_id`` (``map``), child_frame_id =
``child_frame_id`` (``landing_pad``: the pad frame, z up, x along the tracked pad
heading); pose = the pad position and heading; twist = the pad velocity expressed
in the pad frame (nav_msgs rule) and the yaw rate; covariances: position (m^2)
and yaw (rad^2), velocity ((m/s)^2, rotated into the pad frame) and yaw rate.
Roll and pitch are not estimated (the pad is taken as level): their variances are 0.

Both topics cross rclpy as serialized bytes (``raw=True``, ``publish(bytes)``), read
and written by :mod:`dmp_otsa_ros.ros.convert`'s ``*_cdr`` functions: the same
messages on the wire, without building them in Python.
"""

from __future__ import annotations

import sys

import numpy as np
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node

from dmp_otsa_ros.core.diagnostics import TrackerDiagnostics
from dmp_otsa_ros.core.frames import yaw_to_quat_xyzw
from dmp_otsa_ros.core.tracking import GoalTracker, TrackerParams
from dmp_otsa_ros.nodes.goal_tracker_config import NODE_SPECS, SPECS
from dmp_otsa_ros.ros import qos
from dmp_otsa_ros.ros.convert import odometry_to_cdr, pose_from_cdr
from dmp_otsa_ros.ros.diagnostics import attach_diagnostics
from dmp_otsa_ros.ros.parameters import NodeParameters
from dmp_otsa_ros.ros.spin import run_node

__all__ = ['NODE_SPECS', 'SPECS', 'GoalTrackerNode', 'main']


def _config(values: dict):
    """(TrackerParams, node values) from all parameter values; ValueError if invalid."""
    return TrackerParams.from_mapping(values), {s.name: values[s.name] for s in NODE_SPECS}


def _block(a3: np.ndarray, zz: float, out: np.ndarray) -> np.ndarray:
    """Fill the 6x6 ``out``: (3, 3) linear block, 0 for roll and pitch, ``zz`` for z rotation."""
    out[:3, :3] = a3
    out[5, 5] = zz
    return out


class GoalTrackerNode(Node):
    """The ``goal_tracker_node`` executable (see the module docstring)."""

    def __init__(self, **kwargs):
        super().__init__('goal_tracker_node', **kwargs)
        self._params = NodeParameters(self, SPECS, factory=_config, on_change=self._on_params)
        tracker_params, self._cfg = self._params.value
        self.tracker = GoalTracker(tracker_params)
        self._pub = self.create_publisher(Odometry, 'goal/odometry', qos.SENSOR_QOS)
        self.create_subscription(PoseStamped, 'goal/pose', self._on_pose, qos.POSE_SUB_QOS,
                                 raw=True)
        self.refused = 0          # poses refused before the filter (wrong frame, bad numbers)
        self._warned = {}         # reason -> (time of the last warning, poses since), >= 1 s
        self._publishing = False
        self._pose_cov, self._twist_cov = np.zeros((6, 6)), np.zeros((6, 6))
        self._timer = self.create_timer(1.0 / self._cfg['publish_rate_hz'], self._publish)
        diagnostics = TrackerDiagnostics(self.tracker)
        attach_diagnostics(self, lambda now: diagnostics.statuses(now, self.refused))
        self.get_logger().info(f"ready: goal/pose in {self._cfg['frame_id']!r} -> "
                               f"goal/odometry at {self._cfg['publish_rate_hz']:g} Hz")

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _on_pose(self, raw: bytes) -> None:
        try:
            pose = pose_from_cdr(raw, frame_id=self._cfg['frame_id'])
        except ValueError as exc:
            self.refused += 1
            self._warn('refused ' + ' '.join(str(exc).split()[:2]), f'goal/pose refused: {exc}')
            return
        verdict = self.tracker.update(pose.stamp, pose.position, pose.yaw, now=self._now())
        if verdict.reason == 'tentative':
            self.get_logger().debug(verdict.detail)
        elif not verdict.accepted:
            self._warn(verdict.reason, f'goal/pose rejected ({verdict.reason}): {verdict.detail}')
        elif verdict.reinitialised:
            self.get_logger().info(verdict.detail)

    def _warn(self, key: str, text: str) -> None:
        """Warn at most once a second per kind of rejection, counting the ones not logged."""
        now = self._now()
        last, count = self._warned.get(key, (-1e18, 0))
        if now - last >= 1.0:
            more = f' (+{count} more like it in the last second)' if count else ''
            self.get_logger().warning(text + more)
            self._warned[key] = (now, 0)
        else:
            self._warned[key] = (last, count + 1)

    def _publish(self) -> None:
        now = self.get_clock().now()
        now_s = now.nanoseconds * 1e-9
        est = self.tracker.predict(now_s)
        if est is None:
            if self._publishing:
                age = now_s - self.tracker.last_stamp
                self.get_logger().warning(
                    f'goal/odometry stopped: no accepted goal/pose for {age:.2f} s (timeout '
                    f'{self.tracker.params.timeout:g} s); the goal is lost')
                self._publishing = False
            return
        if not self._publishing:
            self.get_logger().info('goal/odometry publishing: the pad is tracked')
            self._publishing = True
        self._pub.publish(odometry_to_cdr(
            now if now_s >= est.stamp else est.stamp, est.position,
            yaw_to_quat_xyzw(est.yaw), est.velocity, (0.0, 0.0, est.yaw_rate),
            pose_covariance=_block(est.position_cov, est.yaw_var, self._pose_cov),
            twist_covariance=_block(est.velocity_cov, est.yaw_rate_var, self._twist_cov),
            frame_id=self._cfg['frame_id'], child_frame_id=self._cfg['child_frame_id']))

    def _on_params(self, config, changed: set) -> None:
        self.tracker.params, cfg = config
        if cfg['publish_rate_hz'] != self._cfg['publish_rate_hz']:
            self.destroy_timer(self._timer)
            self._timer = self.create_timer(1.0 / cfg['publish_rate_hz'], self._publish)
        self._cfg = cfg
        self.get_logger().info(f"parameters {', '.join(sorted(changed))}: applied")

    @property
    def publishing(self) -> bool:
        """True while goal/odometry goes out (a valid track)."""
        return self._publishing


def main(args=None):
    """Run goal_tracker_node until shutdown; exit status 1 on a refused parameter."""
    return run_node(GoalTrackerNode, 'goal_tracker_node', args)


if __name__ == '__main__':
    sys.exit(main())
