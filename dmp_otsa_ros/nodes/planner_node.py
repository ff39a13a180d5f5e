"""
planner_node: DMP-OTSA landing planner on ROS 2 (a thin shell around core.supervisor).

Every ``1 / rate_hz`` s of the node clock it steps the core planner by the real
elapsed time and publishes the setpoint. The states (IDLE, WAITING, LANDING,
DONE, ABORTED), the triggers, the aborts and the holds are those of
:class:`dmp_otsa_ros.core.supervisor.Supervisor` (read its module docstring).

Topics (QoS from :mod:`dmp_otsa_ros.ros.qos`)
    in:  ``vehicle/odometry``, ``goal/odometry`` (nav_msgs/Odometry, best effort,
         POLLED_SENSOR_QOS), ``vehicle/mode`` (std_msgs/String), ``vehicle/guided``
         (std_msgs/Bool), both STATE_SUB_QOS and optional (mavlink_bridge_node
         publishes them)
    out: ``planner/setpoint`` (MultiDOFJointTrajectory, SETPOINT_QOS) every tick in
         LANDING, DONE and ABORTED-with-hold, never while ``vehicle/guided`` is false
         (no ``vehicle/guided`` publisher: never gated); ``planner/state`` (String,
         STATE_PUB_QOS) on every change and at 1 Hz; ``planner/phase``,
         ``planner/tau`` (Float64, TELEMETRY_QOS) every LANDING tick; with
         ``publish_plan``, ``planner/path`` and ``planner/markers`` at ``plan_rate_hz``
         (:mod:`dmp_otsa_ros.ros.plan_publisher`); ``/diagnostics`` at 1 Hz.
Services: ``planner/start``, ``planner/abort`` (std_srvs/Trigger).
Parameters: every planner parameter of docs/interface.md (PLANNER_PARAM_SPECS) and the
supervisor's (SUPERVISOR_PARAM_SPECS), with descriptors and ranges; an
out-of-range value is refused at start-up (ValueError naming it) and at runtime;
accepted changes while LANDING are deferred to the next maneuver (logged).

Odometry is read when the planner needs it, not per message: the two odometry
subscriptions are :class:`~dmp_otsa_ros.ros.polled.PolledSubscription` s that wake
no executor. Every tick, and every start, abort, ``vehicle/mode`` and
``vehicle/guided`` callback, first hands the supervisor each message queued since
the last time, oldest first, with its arrival time (the middleware's reception
time on the system clock): the same checks, in the same order, as a callback per
message, one wake-up fewer per odometry message (100 a second at the default
rates).

The hot messages cross rclpy as their serialized bytes: the odometry is taken raw
and read by :func:`~dmp_otsa_ros.ros.convert.odometry_state_from_cdr`, and the
setpoint, phase and tau are published as the bytes of
:func:`~dmp_otsa_ros.ros.convert.setpoint_to_cdr` and ``float64_to_cdr``, the same
bytes rclpy would make of the messages. This skips building the Python messages
and converting them to C (benchmarks/README.md).

Failure: an exception in the tick (or, under :func:`~dmp_otsa_ros.ros.spin.run_node`,
in any callback) stops the setpoints for good, publishes ABORTED and refuses
``planner/start``; run_node logs the traceback at FATAL and exits with status 2.
"""

from __future__ import annotations

import sys

from nav_msgs.msg import Odometry
from rclpy.node import Node
from std_msgs.msg import Bool, Float64, String
from std_srvs.srv import Trigger
from trajectory_msgs.msg import MultiDOFJointTrajectory

from dmp_otsa_ros.core.diagnostics import PlannerDiagnostics
from dmp_otsa_ros.core.params import PLANNER_PARAM_SPECS, PlannerParams
from dmp_otsa_ros.core.plan_view import PLAN_VIEW_SPECS
from dmp_otsa_ros.core.supervisor import (SUPERVISOR_PARAM_SPECS, State, Supervisor,
                                          SupervisorParams)
from dmp_otsa_ros.ros import qos
from dmp_otsa_ros.ros.convert import (float64_to_cdr, odometry_state_from_cdr, setpoint_to_cdr,
                                      string_msg)
from dmp_otsa_ros.ros.diagnostics import attach_diagnostics
from dmp_otsa_ros.ros.parameters import NodeParameters
from dmp_otsa_ros.ros.plan_publisher import PlanPublisher
from dmp_otsa_ros.ros.polled import PolledSubscription
from dmp_otsa_ros.ros.spin import run_node

SPECS = tuple(PLANNER_PARAM_SPECS.values()) + tuple(SUPERVISOR_PARAM_SPECS.values()) + \
    tuple(PLAN_VIEW_SPECS.values())


def _config(values: dict):
    """(PlannerParams, SupervisorParams) from all parameter values; ValueError if invalid."""
    planner = PlannerParams(**{k: v for k, v in values.items() if k in PLANNER_PARAM_SPECS})
    return planner, SupervisorParams.from_mapping(values)


class PlannerNode(Node):
    """The ``planner_node`` executable (see the module docstring)."""

    def __init__(self, **kwargs):
        super().__init__('planner_node', **kwargs)
        self._params = NodeParameters(self, SPECS, factory=_config, on_change=self._on_params)
        self.supervisor = Supervisor(*self._params.value)
        self._pub_setpoint = self.create_publisher(
            MultiDOFJointTrajectory, 'planner/setpoint', qos.SETPOINT_QOS)
        self._pub_state = self.create_publisher(String, 'planner/state', qos.STATE_PUB_QOS)
        self._pub_phase = self.create_publisher(Float64, 'planner/phase', qos.TELEMETRY_QOS)
        self._pub_tau = self.create_publisher(Float64, 'planner/tau', qos.TELEMETRY_QOS)
        self._odometry_in = (
            (PolledSubscription(self, Odometry, 'vehicle/odometry', qos.POLLED_SENSOR_QOS,
                                raw=True), self._on_vehicle),
            (PolledSubscription(self, Odometry, 'goal/odometry', qos.POLLED_SENSOR_QOS,
                                raw=True), self._on_goal))
        self.create_subscription(String, 'vehicle/mode', self._on_mode, qos.STATE_SUB_QOS)
        self.create_subscription(Bool, 'vehicle/guided', self._on_guided, qos.STATE_SUB_QOS)
        self.create_service(Trigger, 'planner/start', self._on_start)
        self.create_service(Trigger, 'planner/abort', self._on_abort)
        self._state_sent = None
        self.failed = None            # why the tick raised (no more setpoints), or None
        self._rate = self.supervisor.planner_params.rate_hz
        self._timer = self.create_timer(1.0 / self._rate, self._tick)
        self.create_timer(1.0, self._publish_state)
        attach_diagnostics(self, PlannerDiagnostics(self.supervisor).statuses)
        self.plan = PlanPublisher(self, self.supervisor, lambda: self._params.values)
        self._publish_state()
        self.get_logger().info(
            f'ready: {self._rate:g} Hz, mode {self.supervisor.planner_params.mode}, trigger '
            f'{self.supervisor.params.trigger}, hold {self.supervisor.params.hold}')

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    # -- inputs ---------------------------------------------------------------------------

    def _take_odometry(self, now=None) -> None:
        """Hand the supervisor every odometry message queued since the last call (doc)."""
        clock = self.get_clock()
        now_ns = (now if now is not None else clock.now()).nanoseconds
        received = not clock.ros_time_is_active
        taken = False
        for subscription, handler in self._odometry_in:
            for msg, arrival_ns in subscription.take(now_ns, received):
                handler(msg, arrival_ns * 1e-9)
                taken = True
        if taken:
            self._sync()

    def _on_vehicle(self, raw: bytes, now: float) -> None:
        self._odometry(raw, now, 'vehicle/odometry', self.supervisor.on_vehicle)

    def _on_goal(self, raw: bytes, now: float) -> None:
        self._odometry(raw, now, 'goal/odometry', self.supervisor.on_goal)

    def _odometry(self, raw: bytes, now: float, topic: str, sink) -> None:
        try:
            data = odometry_state_from_cdr(raw)
        except ValueError as exc:
            self.get_logger().warning(f'{topic} refused: {exc}', throttle_duration_sec=1.0)
            self.supervisor.on_bad_input(now, f'{topic}: {exc}')
            return
        sink(now, data.position, data.velocity, data.yaw, stamp=data.stamp)

    def _on_mode(self, msg: String) -> None:
        self._take_odometry()
        self.supervisor.on_mode(self._now(), msg.data)
        self._sync()

    def _on_guided(self, msg: Bool) -> None:
        self._take_odometry()
        self.supervisor.on_guided(self._now(), msg.data)
        self._sync()

    def _on_start(self, request, response):
        self._take_odometry()
        if self.failed is not None:
            response.success, response.message = False, f'refused: the planner failed ' \
                f'({self.failed}); restart planner_node'
        else:
            response.success, response.message = self.supervisor.start(self._now())
        self.get_logger().info(f'planner/start: {response.message}')
        self._sync()
        return response

    def _on_abort(self, request, response):
        self._take_odometry()
        response.success, response.message = self.supervisor.abort(self._now())
        self.get_logger().warning(f'planner/abort: {response.message}')
        self._sync()
        return response

    def _on_params(self, config, changed: set) -> None:
        self.get_logger().info('parameters ' + self.supervisor.configure(*config, changed))
        self._sync()

    # -- outputs --------------------------------------------------------------------------

    def _tick(self) -> None:
        """
        One planner tick; an exception leaves the vehicle safe, then propagates.

        Safe: the supervisor is ABORTED with no hold (nothing more is published, the
        autopilot's own timeout holds the vehicle), ABORTED goes out on
        ``planner/state`` if the middleware still works, and :func:`run_node` logs
        the traceback and exits non-zero.
        """
        if self.failed is not None:
            return
        try:
            self._tick_once()
        except Exception as exc:
            self._fail(f'{type(exc).__name__} in the planner tick: {exc}')
            raise

    def on_fatal(self, exc: BaseException) -> None:
        """run_node's hook when any callback raised: the same safe state as a failed tick."""
        if self.failed is None:
            self._fail(f'{type(exc).__name__}: {exc}')

    def _fail(self, reason: str) -> None:
        self.failed = reason
        self.destroy_timer(self._timer)
        self.supervisor.fail(self._now(), reason)
        try:
            self._sync()
        except Exception as exc:        # the middleware itself may be what failed
            self.get_logger().error(f'could not publish ABORTED after the failure: {exc}')

    def _tick_once(self) -> None:
        now = self.get_clock().now()          # the take and the tick share this time
        self._take_odometry(now)
        tick = self.supervisor.tick(now.nanoseconds * 1e-9)
        self._log(tick.events)
        self._sync()
        try:
            if tick.command is not None:
                c = tick.command
                self._pub_setpoint.publish(setpoint_to_cdr(now, c.position, c.velocity,
                                                           c.acceleration, c.yaw))
            if tick.s is not None:
                self._pub_phase.publish(float64_to_cdr(tick.s))
                self._pub_tau.publish(float64_to_cdr(tick.tau))
        except ValueError as exc:   # never publish a non-finite number: hold instead
            self.supervisor.abort(now.nanoseconds * 1e-9, f'refused to publish: {exc}')
            self._sync()

    def _sync(self) -> None:
        """Log new events, publish a changed state, follow a changed rate_hz."""
        self._log(self.supervisor.pop_events())
        if self.supervisor.state is not self._state_sent:
            self._publish_state()
        rate = self.supervisor.planner_params.rate_hz
        if rate != self._rate and self.failed is None:
            self.destroy_timer(self._timer)
            self._rate = rate
            self._timer = self.create_timer(1.0 / rate, self._tick)
            self.get_logger().info(f'rate_hz now {rate:g} Hz')

    def _log(self, events) -> None:
        for event in events:
            if '-> ABORTED' in event:
                self.get_logger().warning(event)
            else:
                self.get_logger().info(event)

    def _publish_state(self) -> None:
        self._state_sent = self.supervisor.state
        self._pub_state.publish(string_msg(self._state_sent.value))

    @property
    def state(self) -> State:
        """The supervisor's current state."""
        return self.supervisor.state

    def destroy_node(self):
        """Destroy the odometry subscriptions, then the node."""
        for subscription, _ in getattr(self, '_odometry_in', ()):
            subscription.destroy()
        self._odometry_in = ()
        return super().destroy_node()


def main(args=None):
    """Run planner_node until shutdown; exit status 1 on a refused parameter, 2 on a crash."""
    return run_node(PlannerNode, 'planner_node', args)


if __name__ == '__main__':
    sys.exit(main())
