"""
Helpers for topic-level tests: a graph per test, spin-until, recorders, stand-ins.

Every test gets its own ``rclpy.Context`` (``Graph``), builds its nodes with
``context=graph.context`` and spins them in one executor until a predicate holds
or a monotonic deadline passes (never a bare sleep). DDS stays on this machine
and on the test run's domain (test/conftest.py).
"""

from __future__ import annotations

from typing import List, Optional

import numpy as np
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from std_msgs.msg import String
from trajectory_msgs.msg import MultiDOFJointTrajectory

from dmp_otsa_ros.core.frames import yaw_to_quat_xyzw
from dmp_otsa_ros.ros import qos
from dmp_otsa_ros.ros.convert import ns_to_time, odometry_to_msg, pose_to_msg, setpoint_from_msg

from graph_support import Graph, wall_now  # noqa: F401  (re-exported to the tests)

NS_ARGS = ['--ros-args', '-r', '__ns:=/uav1']


def assert_no_jump(setpoints, max_gap: float = 0.05) -> None:
    """
    Check that no setpoint steps further than the stream's own velocities carry it.

    Pairs at most ``max_gap`` apart: each position step is what the velocity
    setpoints integrate to (trapezoid), within 5 mm + 3 m/s^2 * dt^2 (the
    trapezoid's error on a maneuver of a few m/s^2). Longer gaps (a late tick on a
    loaded machine, integrated by the planner in sub-steps, at most ``max_step``):
    the step is at most the stream's top speed (+10 %) times the gap, + 5 mm. A
    jump of the path is centimetres to metres in one tick; no assertion here
    depends on how often the machine was late.
    """
    pairs = list(zip(setpoints, setpoints[1:]))
    top = max((float(np.linalg.norm(sp.velocity)) for sp in setpoints), default=0.0)
    for a, b in pairs:
        dt = b.stamp - a.stamp
        step = b.position - a.position
        if dt <= max_gap:
            misfit = np.linalg.norm(step - 0.5 * (a.velocity + b.velocity) * dt)
            limit = 0.005 + 3.0 * dt ** 2
        else:
            misfit, limit = np.linalg.norm(step), 0.005 + 1.1 * top * dt
        assert misfit < limit, (
            f'setpoint jump of {misfit:.4f} m over {dt:.3f} s at {a.position} -> {b.position}')


class Recorder(Node):
    """Subscribes the planner's outputs and goal/odometry; keeps every message."""

    def __init__(self, **kwargs):
        super().__init__('recorder', **kwargs)
        self.setpoints: list = []      # (arrival wall time, Setpoint, frame_id)
        self.states: List[str] = []
        self.goal: list = []           # (arrival wall time, Odometry)
        self.create_subscription(MultiDOFJointTrajectory, 'planner/setpoint', self._sp,
                                 qos.SETPOINT_QOS)
        self.create_subscription(String, 'planner/state', lambda m: self.states.append(m.data),
                                 qos.STATE_SUB_QOS)
        self.create_subscription(Odometry, 'goal/odometry',
                                 lambda m: self.goal.append((wall_now(), m)), qos.SENSOR_QOS)

    def _sp(self, msg: MultiDOFJointTrajectory) -> None:
        self.setpoints.append((wall_now(), setpoint_from_msg(msg, frame_id=None),
                               msg.header.frame_id))

    @property
    def state(self) -> Optional[str]:
        return self.states[-1] if self.states else None


class World(Node):
    """
    Stand-in for the airframe and the pad, at ``rate_hz`` on a timer.

    The vehicle tracks the setpoints perfectly (its position is the last setpoint
    position). The pad is ``pad_position + pad_velocity * (t - t0)``. Publishes
    ``vehicle/odometry`` and either ``goal/odometry`` directly (``goal='odometry'``,
    for planner-only tests) or raw ``goal/pose`` (``goal='pose'``, through the
    tracker), each switchable with ``send_vehicle`` / ``send_goal``.
    """

    def __init__(self, vehicle=(0.0, 0.0, 2.0), pad=(-1.0, 1.0, 0.0), pad_velocity=(0, 0, 0),
                 goal: str = 'odometry', rate_hz: float = 100.0, pose_latency: float = 0.0,
                 pose_noise: float = 0.0, **kwargs):
        super().__init__('world', **kwargs)
        self.vehicle = np.array(vehicle, dtype=float)
        self.vehicle_yaw = 0.3
        self.pad0 = np.array(pad, dtype=float)
        self.pad_velocity = np.array(pad_velocity, dtype=float)
        self.goal_kind = goal
        self.pose_latency, self.pose_noise = pose_latency, pose_noise
        self.rng = np.random.default_rng(7)
        self.send_vehicle = self.send_goal = True
        self.follow = True
        self.t0 = wall_now()
        self.last_pose_time = None
        self.pub_vehicle = self.create_publisher(Odometry, 'vehicle/odometry', qos.SENSOR_QOS)
        self.pub_goal_odom = self.create_publisher(Odometry, 'goal/odometry', qos.SENSOR_QOS)
        self.pub_pose = self.create_publisher(PoseStamped, 'goal/pose', qos.SENSOR_QOS)
        self.pub_mode = self.create_publisher(String, 'vehicle/mode', qos.STATE_PUB_QOS)
        self.create_subscription(MultiDOFJointTrajectory, 'planner/setpoint', self._on_setpoint,
                                 qos.SETPOINT_QOS)
        self.create_timer(1.0 / rate_hz, self._tick)

    def pad(self, t: float) -> np.ndarray:
        return self.pad0 + self.pad_velocity * (t - self.t0)

    def _on_setpoint(self, msg) -> None:
        if self.follow:
            self.vehicle = setpoint_from_msg(msg).position

    def _tick(self) -> None:
        now = self.get_clock().now()
        t = now.nanoseconds * 1e-9
        if self.send_vehicle:
            self.pub_vehicle.publish(odometry_to_msg(
                now.to_msg(), self.vehicle, yaw_to_quat_xyzw(self.vehicle_yaw), np.zeros(3)))
        if not self.send_goal:
            return
        if self.goal_kind == 'odometry':
            self.pub_goal_odom.publish(odometry_to_msg(
                now.to_msg(), self.pad(t), (0.0, 0.0, 0.0, 1.0), self.pad_velocity,
                child_frame_id='landing_pad'))
        else:
            stamp = t - self.pose_latency
            noise = self.rng.normal(0.0, self.pose_noise, 3) if self.pose_noise else 0.0
            self.pub_pose.publish(pose_to_msg(stamp, self.pad(stamp) + noise))
            self.last_pose_time = t

    def send_mode(self, mode: str) -> None:
        self.pub_mode.publish(String(data=mode))


class ClockSource(Node):
    """Publishes /clock on demand: the test owns simulated time."""

    def __init__(self, **kwargs):
        super().__init__('clock_source', **kwargs)
        self.pub = self.create_publisher(Clock, '/clock', 10)
        self.ns = 1000 * 10 ** 9

    def advance(self, graph, nodes, ns: int, wait=None):
        """Move the clock on by ``ns`` and spin until every node's clock has it."""
        self.ns += ns
        self.pub.publish(Clock(clock=ns_to_time(self.ns)))
        assert graph.spin_until(
            lambda: all(n.get_clock().now().nanoseconds == self.ns for n in nodes), 10.0)
        if wait is not None:
            assert graph.spin_until(wait, 10.0), f'nothing at t = {self.ns * 1e-9:.3f} s'

    def advance_until(self, graph, nodes, ns: int, predicate, limit: int = 100) -> None:
        """Advance in steps of ``ns`` until ``predicate()`` (at most ``limit`` steps)."""
        assert graph.spin_until(lambda: all(n.get_clock().ros_time_is_active for n in nodes))
        for _ in range(limit):
            if predicate():
                return
            self.advance(graph, nodes, ns)
        assert graph.spin_until(predicate, 5.0)
