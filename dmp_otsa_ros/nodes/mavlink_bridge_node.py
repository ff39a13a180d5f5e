"""
mavlink_bridge_node: pymavlink link to ArduPilot Copter (a thin shell around mavlink.bridge).

Every ``1 / tick_rate_hz`` s it reads the link and runs the bridge's timers
(:class:`dmp_otsa_ros.mavlink.bridge.Bridge`: heartbeat, link state, streams,
command retries, procedures, setpoint watchdog).

Topics (QoS from :mod:`dmp_otsa_ros.ros.qos`)
    in:  ``planner/setpoint`` (MultiDOFJointTrajectory, SETPOINT_QOS),
         ``planner/state`` (String, STATE_SUB_QOS),
         ``vehicle/mocap_pose`` (PoseStamped ENU ``map``, SENSOR_QOS)
    out: ``vehicle/odometry`` (nav_msgs/Odometry, SENSOR_QOS) on every LOCAL_POSITION_NED,
         the status topics of :mod:`dmp_otsa_ros.ros.vehicle_status` (``vehicle/mode``,
         ``vehicle/armed``, ``vehicle/landed_state``, ``vehicle/link``, ``vehicle/guided``)
         on change and at 1 Hz, ``vehicle/event`` (String) per event, ``/diagnostics``
         at 1 Hz (:mod:`dmp_otsa_ros.mavlink.diagnostics`).
Services (std_srvs/Trigger, answered when the procedure is over: the callback is a
coroutine that awaits an rclpy Future which the procedure resolves when it ends, so the
executor keeps ticking the link and forwarding mocap poses meanwhile; every procedure has
its own deadlines, so every call is answered):
    ``vehicle/takeoff``: GUIDED, arm, MAV_CMD_NAV_TAKEOFF to ``takeoff_height``;
    ``vehicle/land``: LAND mode.
Parameters: :data:`dmp_otsa_ros.mavlink.config.BRIDGE_PARAM_SPECS`, with descriptors and
ranges; the connection ones (:data:`Bridge.RESTART_ONLY`) are fixed at start-up.

``planner/setpoint``, ``vehicle/mocap_pose`` and ``vehicle/odometry`` cross rclpy as
serialized bytes (``raw=True``, ``publish(bytes)``), read and written by
:mod:`dmp_otsa_ros.ros.convert`'s ``*_cdr`` functions: the same messages and the
same checks, without building them in Python.
"""

from __future__ import annotations

import sys

from geometry_msgs.msg import PoseStamped
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.node import Node
from rclpy.task import Future
from std_msgs.msg import String
from std_srvs.srv import Trigger
from nav_msgs.msg import Odometry
from trajectory_msgs.msg import MultiDOFJointTrajectory

from dmp_otsa_ros.mavlink.bridge import Bridge
from dmp_otsa_ros.mavlink.config import BRIDGE_PARAM_SPECS, BridgeConfig
from dmp_otsa_ros.mavlink.diagnostics import BridgeDiagnostics
from dmp_otsa_ros.mavlink.setpoint import Setpoint
from dmp_otsa_ros.ros import qos
from dmp_otsa_ros.ros.convert import odometry_to_cdr, pose_from_cdr, setpoint_from_cdr
from dmp_otsa_ros.ros.diagnostics import attach_diagnostics
from dmp_otsa_ros.ros.parameters import NodeParameters, descriptor_from_spec
from dmp_otsa_ros.ros.vehicle_status import (EVENT_QOS, EVENT_TOPIC, STATUS_TOPICS,
                                             event_message, status_messages)
from dmp_otsa_ros.ros.spin import run_node

KEY_SPEC = BRIDGE_PARAM_SPECS['signing_key_file']   # may be '' (NodeParameters wants text)
SPECS = tuple(s for s in BRIDGE_PARAM_SPECS.values() if s is not KEY_SPEC)


class MavlinkBridgeNode(Node):
    """The ``mavlink_bridge_node`` executable (see the module docstring)."""

    def __init__(self, **kwargs):
        super().__init__('mavlink_bridge_node', **kwargs)
        self._key_file = self.declare_parameter(
            KEY_SPEC.name, '', descriptor_from_spec(KEY_SPEC, read_only=True)).value
        self.bridge = None
        self._params = NodeParameters(self, SPECS, factory=self._config,
                                      on_change=self._on_params)
        cfg = self._params.value
        self._pub_odom = self.create_publisher(Odometry, 'vehicle/odometry', qos.SENSOR_QOS)
        self._pub_status = {topic: self.create_publisher(kind, topic, qos.STATE_PUB_QOS)
                            for topic, kind in STATUS_TOPICS.items()}
        self._pub_event = self.create_publisher(String, EVENT_TOPIC, EVENT_QOS)
        self.bridge = Bridge(cfg, on_odometry=self._publish_odometry,
                             on_status=self._publish_status, on_event=self._log_event)
        self.create_subscription(MultiDOFJointTrajectory, 'planner/setpoint', self._on_setpoint,
                                 qos.SETPOINT_QOS, raw=True)
        self.create_subscription(String, 'planner/state', self._on_state, qos.STATE_SUB_QOS)
        self.create_subscription(PoseStamped, 'vehicle/mocap_pose', self._on_mocap,
                                 qos.SENSOR_QOS, raw=True)
        # A coroutine callback holds its group until it returns: in a group of their own the
        # waiting services do not hold up the tick (default group); reentrant, so vehicle/land
        # gets through while a take-off waits (it cancels the take-off).
        services = ReentrantCallbackGroup()
        self.create_service(Trigger, 'vehicle/takeoff', self._on_takeoff, callback_group=services)
        self.create_service(Trigger, 'vehicle/land', self._on_land, callback_group=services)
        self.create_timer(1.0 / cfg.tick_rate_hz, self._tick)
        self.create_timer(1.0, lambda: self._publish_status(self.bridge.status()))
        attach_diagnostics(self, BridgeDiagnostics(self.bridge).statuses)
        self.get_logger().info(
            f'ready: {cfg.fcu_url} as {cfg.system_id}/{cfg.component_id}, signing '
            f'{"on" if self.bridge.signing else "off"}, watchdog {cfg.setpoint_timeout:g} s '
            f'-> {cfg.watchdog_action}, on_done {cfg.on_done}')

    def _config(self, values: dict) -> BridgeConfig:
        cfg = BridgeConfig(signing_key_file=self._key_file, **values)
        if self.bridge is not None:
            fixed = [n for n in Bridge.RESTART_ONLY
                     if getattr(cfg, n) != getattr(self.bridge.config, n)]
            if fixed:
                raise ValueError(f'parameter(s) {fixed} cannot change at runtime: restart')
        return cfg

    def _on_params(self, cfg: BridgeConfig, changed: set) -> None:
        self.bridge.reconfigure(cfg)
        self.get_logger().info(f'parameters changed: {sorted(changed)}')

    # -- MAVLink side ---------------------------------------------------------------------

    def _ros_now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _tick(self) -> None:
        self.bridge.tick(self._ros_now())

    def _publish_odometry(self, sample) -> None:
        cfg = self.bridge.config
        try:
            self._pub_odom.publish(odometry_to_cdr(
                sample.stamp, sample.position, sample.orientation, sample.velocity,
                sample.angular_body, frame_id=cfg.map_frame, child_frame_id=cfg.base_frame))
        except ValueError as exc:
            self.get_logger().warning(f'vehicle/odometry not published: {exc}',
                                      throttle_duration_sec=1.0)

    def _publish_status(self, status) -> None:
        for topic, msg in status_messages(status).items():
            self._pub_status[topic].publish(msg)

    def _log_event(self, level: str, text: str) -> None:
        log = self.get_logger()   # one call site per severity (rclpy requires it)
        if level == 'info':
            log.info(text)
        elif level == 'warn':
            log.warning(text)
        else:
            log.error(text)
        self._pub_event.publish(event_message(level, text))

    # -- ROS side -------------------------------------------------------------------------

    def _on_setpoint(self, raw: bytes) -> None:
        try:
            sp = setpoint_from_cdr(raw, frame_id=self.bridge.config.map_frame)
        except ValueError as exc:
            self.bridge.counters.add('refused_malformed')
            self.get_logger().error(f'planner/setpoint refused: {exc}',
                                    throttle_duration_sec=1.0)
            return
        self.bridge.on_setpoint(Setpoint(sp.position, sp.velocity, sp.acceleration, sp.yaw),
                                stamp=sp.stamp, ros_now=self._ros_now())

    def _on_state(self, msg: String) -> None:
        self.bridge.on_planner_state(msg.data)

    def _on_mocap(self, raw: bytes) -> None:
        try:
            pose = pose_from_cdr(raw, frame_id=None)
        except ValueError as exc:
            self.bridge.counters.add('dropped_mocap')
            self.get_logger().error(f'vehicle/mocap_pose dropped: {exc}',
                                    throttle_duration_sec=1.0)
            return
        self.bridge.on_mocap(pose.stamp, pose.position, pose.orientation, pose.frame_id,
                             ros_now=self._ros_now())

    async def _on_takeoff(self, request, response):
        return await self._answer(self.bridge.takeoff(), response)

    async def _on_land(self, request, response):
        return await self._answer(self.bridge.land(), response)

    @staticmethod
    async def _answer(procedure, response):
        """Answer a Trigger with the procedure's result, once it is over."""
        finished = Future()
        procedure.add_done_callback(finished.set_result)
        await finished
        response.success = bool(procedure.ok)
        response.message = procedure.message
        return response

    def destroy_node(self):
        if self.bridge is not None:
            self.bridge.close()
        return super().destroy_node()


def main(args=None):
    """Run mavlink_bridge_node until shutdown; exit status 1 if it cannot start."""
    return run_node(MavlinkBridgeNode, 'mavlink_bridge_node', args,
                    refusals=(ValueError, RuntimeError, OSError))


if __name__ == '__main__':
    sys.exit(main())
