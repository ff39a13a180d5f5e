"""
dynamics_node: the simulated airframe and landing pad (a thin shell around sim.world).

It flies :class:`dmp_otsa_ros.sim.world.SimWorld` (quadrotor under an
ArduPilot-like position controller, the pad, wind and pushes) from a scenario
file (``scenario``: a path, or a name in ``config/scenarios/``) or, with
``scenario: none``, from the ``vehicle_*``/``pad_*``/``push_*``/``wind_*``/``pose_*``
parameters. Every tick (``rate_hz``) it steps the physics at ``physics_hz`` and
publishes ``vehicle/odometry`` (pose in ``map``, twist in ``base_link``; angular
velocity not modelled: 0) and, at the scenario's measurement rate, the pad's
``goal/pose`` with the scenario's noise and dropouts (stamped at the sample time).

Setpoints (``planner/setpoint``) go to the position controller; one that is not
finite, not in ``frame_id``, implausible (beyond the planner's
``MAX_ABS_POSITION`` / ``MAX_SPEED``) or stamped before the last one is refused
(warned, counted in ``refused_setpoints``). A ``planner/phase`` outside [0, 1]
is ignored. Like ArduCopter's
guided mode it holds the start position until a setpoint arrives, and holds the
last setpoint position (velocity and acceleration 0) once none came for
``setpoint_timeout`` s (ArduCopter's GUID_TIMEOUT, 3 s by default). The
disturbance clock starts when ``planner/state`` turns LANDING; ``planner/phase``
starts the phase-triggered pushes. When it turns DONE, ``on_done: land`` flies the
descent of ArduPilot's LAND mode to touchdown (as mavlink_bridge_node's ``on_done``
asks the real autopilot to) and the planner's setpoints are ignored until the next
LANDING. ``sim/reset`` (std_srvs/Trigger) rebuilds the
world from the current parameters (the clock goes on). ``/diagnostics`` at 1 Hz:
refused setpoints and lockstep misses.

Time. ``publish_clock: false``: ticks follow the node clock and the physics
integrates the elapsed time. ``publish_clock: true``: the node owns simulated
time: a wall-clock timer at ``rate_hz * real_time_factor`` advances ``/clock`` by
exactly one tick (1 / rate_hz) per callback, so nodes with ``use_sim_time`` see a
100 Hz clock k times faster. With ``lockstep`` it also waits (at most
``lockstep_timeout`` wall seconds) for the setpoint the planner owes for the
current time before advancing, so a planner on sim time gets every tick even
when the machine cannot keep up with ``real_time_factor``.

Why the airframe also paces ``/clock`` (one node, two jobs, on purpose): in lock-step
the clock may only advance once the planner's setpoint for the current tick is in,
and the physics of that tick must run exactly as the clock advances. Both are one
step of one state (:meth:`~dmp_otsa_ros.sim.world.SimWorld.tick`); a separate clock
node would need a second handshake per tick (the clock waiting for the setpoint
and for the airframe's step) and could let the two drift apart. Simulators do the
same (Gazebo publishes ``/clock`` too). The clock job is off unless
``publish_clock`` is true; then nothing else may publish ``/clock``.
"""

from __future__ import annotations

import sys
import time

from geometry_msgs.msg import PoseStamped
import numpy as np
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock as ClockMsg
from std_msgs.msg import Float64, String
from std_srvs.srv import Trigger
from trajectory_msgs.msg import MultiDOFJointTrajectory

from dmp_otsa_ros.core.diagnostics import DynamicsDiagnostics
from dmp_otsa_ros.core.frames import yaw_to_quat_xyzw
from dmp_otsa_ros.core.supervisor import MAX_ABS_POSITION, MAX_SPEED
from dmp_otsa_ros.nodes.dynamics_config import SPECS, config
from dmp_otsa_ros.ros import qos
from dmp_otsa_ros.ros.convert import ns_to_time, odometry_to_cdr, pose_to_cdr, setpoint_from_cdr
from dmp_otsa_ros.ros.diagnostics import attach_diagnostics
from dmp_otsa_ros.ros.parameters import NodeParameters
from dmp_otsa_ros.sim.world import SimWorld
from dmp_otsa_ros.ros.spin import run_node

__all__ = ['SPECS', 'DynamicsNode', 'main']

CLOCK_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE)
#: Parameters a runtime change applies to at once; the others at the next sim/reset.
LIVE = frozenset({'real_time_factor', 'lockstep', 'lockstep_timeout', 'setpoint_timeout',
                  'on_done'})


def _plausible(sp) -> None:
    """Refuse a setpoint no landing planner sends (the autopilot would fly it)."""
    if float(np.max(np.abs(sp.position))) > MAX_ABS_POSITION or \
            float(np.linalg.norm(sp.velocity)) > MAX_SPEED:
        raise ValueError(f'implausible: position {sp.position.tolist()} m, velocity '
                         f'{sp.velocity.tolist()} m/s (allowed |x|, |y|, |z| <= '
                         f'{MAX_ABS_POSITION:g} m, speed <= {MAX_SPEED:g} m/s)')


class DynamicsNode(Node):
    """The ``dynamics_node`` executable (see the module docstring)."""

    def __init__(self, **kwargs):
        super().__init__('dynamics_node', **kwargs)
        self._params = NodeParameters(self, SPECS, factory=config, on_change=self._on_params)
        self._pub_odom = self.create_publisher(Odometry, 'vehicle/odometry', qos.SENSOR_QOS)
        self._pub_pose = self.create_publisher(PoseStamped, 'goal/pose', qos.SENSOR_QOS)
        self._pub_clock = self.create_publisher(ClockMsg, '/clock', CLOCK_QOS)
        self.create_subscription(MultiDOFJointTrajectory, 'planner/setpoint', self._on_setpoint,
                                 qos.SETPOINT_QOS, raw=True)
        self.create_subscription(Float64, 'planner/phase', self._on_phase, qos.TELEMETRY_QOS)
        self.create_subscription(String, 'planner/state', self._on_state, qos.STATE_SUB_QOS)
        self.create_service(Trigger, 'sim/reset', self._on_reset)
        self.on_tick = None            # optional hook(node, stamp s) after every tick
        self.lockstep_misses = 0
        self.refused_setpoints = 0     # non-finite, wrong frame, implausible, out of order
        self.paused = False            # with publish_clock: True stops simulated time
        self.sim_ns = 0                # simulated time (publish_clock) in ns
        self._timer = None
        self.reset()
        diagnostics = DynamicsDiagnostics()
        attach_diagnostics(self, lambda now: diagnostics.statuses(
            now, self.world.time, self.refused_setpoints, self.lockstep_misses))
        self.get_logger().info(
            f"ready: scenario {self.scenario.name!r}, {self.cfg['rate_hz']:g} Hz, "
            + (f"publishing /clock at x{self.cfg['real_time_factor']:g}"
               + (' (lockstep)' if self.cfg['lockstep'] else '')
               if self.cfg['publish_clock'] else 'on the node clock'))

    # -- set-up ---------------------------------------------------------------------------

    def reset(self) -> None:
        """(Re)build the world and the tick timer from the current parameters."""
        values, self.scenario = self._params.value
        c = self.cfg = dict(values)
        seed = None if c['seed'] < 0 else c['seed']
        self.world = SimWorld.from_scenario(self.scenario, seed)
        self.sensor = self.scenario.make_sensor(self.world.pad, seed)
        self.state = None
        self._sp_ns = self._sp_rx = self._last_sp = None
        self._sp_dead = False
        self._sp_period = round(1e9 / c['setpoint_rate_hz'])
        self._blocked_since = None
        self._hold = False
        self._pose_due = self.world.time
        self._tick_ns = round(1e9 / c['rate_hz'])
        self._last_ns = self.get_clock().now().nanoseconds
        self._make_timer()

    def _make_timer(self) -> None:
        c = self.cfg
        if self._timer is not None:
            self.destroy_timer(self._timer)
        if c['publish_clock']:
            period = 1.0 / (c['rate_hz'] * c['real_time_factor'])
            self._timer = self.create_timer(period, self._pace, clock=Clock(
                clock_type=ClockType.STEADY_TIME))
        else:
            self._timer = self.create_timer(1.0 / c['rate_hz'], self._tick_node_clock)

    def _on_params(self, config, changed: set) -> None:
        values, _ = config
        for name in changed & LIVE:
            self.cfg[name] = values[name]
        if 'real_time_factor' in changed and self.cfg['publish_clock']:
            self._make_timer()
        for names, when in ((changed & LIVE, 'applied'),
                            (changed - LIVE, 'applied at the next sim/reset')):
            if names:
                self.get_logger().info(f"parameters {', '.join(sorted(names))}: {when}")

    def _on_reset(self, request, response):
        self.reset()
        response.success, response.message = True, f'world reset: {self.scenario.name}'
        return response

    # -- inputs ---------------------------------------------------------------------------

    def _on_setpoint(self, raw: bytes) -> None:
        try:
            sp = setpoint_from_cdr(raw, frame_id=self.cfg['frame_id'])
            _plausible(sp)
            if self._last_sp is not None and sp.stamp_ns < self._last_sp.stamp_ns:
                raise ValueError(f'stamped {sp.stamp:.6f} s, before the last setpoint '
                                 f'({self._last_sp.stamp:.6f} s): out of order')
        except ValueError as exc:
            self.refused_setpoints += 1
            self.get_logger().warning(f'planner/setpoint refused: {exc}',
                                      throttle_duration_sec=1.0)
            return
        self._last_sp = sp
        if not self.world.landing:       # in LAND mode the autopilot ignores guided targets
            self.world.set_setpoint(sp.position, sp.velocity, sp.acceleration, sp.yaw)
        self._sp_ns = max(sp.stamp_ns, self._sp_ns or 0)
        self._sp_rx, self._hold, self._sp_dead = self.world.time, False, False
        if self._blocked_since is not None and not self._owed():
            self._advance()

    def _on_phase(self, msg: Float64) -> None:
        if 0.0 <= msg.data <= 1.0:                # a phase; NaN, inf, absurd: ignored
            if self.world.maneuver_start_time is None:
                self.world.start_maneuver()
            self.world.set_phase(msg.data)

    def _on_state(self, msg: String) -> None:
        if msg.data == 'LANDING' and self.state != 'LANDING':
            self.world.cancel_land()
            self.world.start_maneuver()
            # setpoints are due from the planner's next tick on (lockstep)
            self._sp_ns, self._sp_dead = max(self.sim_ns, self._sp_ns or 0), False
        if msg.data == 'DONE' and self.state != 'DONE' and self.cfg['on_done'] == 'land' \
                and self._last_sp is not None:
            self.world.land(self._last_sp.position, self._last_sp.yaw)
            self.get_logger().info('planner DONE: descending as ArduPilot LAND mode')
        self.state = msg.data

    # -- ticks ----------------------------------------------------------------------------

    def _owed(self) -> bool:
        """
        Lockstep: the setpoint stream is live and the one for the current time is missing.

        A stream is live from the first setpoint (or the LANDING state) until a
        wait for it times out; so a stream that stops costs one ``lockstep_timeout``.
        """
        return (self._sp_ns is not None and not self._sp_dead
                and self.sim_ns >= self._sp_ns + self._sp_period)

    def _pace(self) -> None:
        """Wall-clock timer with publish_clock: advance one tick unless lockstep waits."""
        if self.paused:
            return
        if self.cfg['lockstep'] and self._owed():
            now = time.monotonic()
            if self._blocked_since is None:
                self._blocked_since = now
            if now - self._blocked_since < self.cfg['lockstep_timeout']:
                return
            self.lockstep_misses += 1
            self._sp_dead = True
            self.get_logger().warning(
                f"lockstep: no setpoint for t = {self.sim_ns * 1e-9:.3f} s within "
                f"{self.cfg['lockstep_timeout']:g} s; advancing ({self.lockstep_misses} so far)",
                throttle_duration_sec=5.0)
        self._advance()

    def _advance(self) -> None:
        self._blocked_since = None
        self.sim_ns += self._tick_ns
        self._pub_clock.publish(ClockMsg(clock=ns_to_time(self.sim_ns)))
        self._step(self._tick_ns * 1e-9, ns_to_time(self.sim_ns), self.sim_ns * 1e-9)

    def _tick_node_clock(self) -> None:
        now = self.get_clock().now()
        dt = (now.nanoseconds - self._last_ns) * 1e-9
        self._last_ns = now.nanoseconds
        if dt <= 0.0:
            return
        if dt > 0.5:
            self.get_logger().warning(f'tick {dt:.2f} s late; simulating 0.5 s of it')
        self._step(min(dt, 0.5), now.to_msg(), now.nanoseconds * 1e-9)

    def _step(self, dt: float, stamp, now_s: float) -> None:
        w, c = self.world, self.cfg
        w.tick(dt, c['physics_hz'])
        if not w.finite():
            raise RuntimeError(f'the simulated state became non-finite at t = {w.time:.3f} s')
        if self._sp_rx is not None and not self._hold and w.time - self._sp_rx > \
                c['setpoint_timeout']:
            self._hold = True
            w.set_setpoint(w.controller.target_position, yaw=w.controller.target_yaw)
            self.get_logger().warning(f"no planner/setpoint for {c['setpoint_timeout']:g} s: "
                                      'holding the last setpoint position')
        self._pub_odom.publish(odometry_to_cdr(
            stamp, w.position, w.attitude_xyzw(), w.velocity, frame_id=c['frame_id'],
            child_frame_id=c['child_frame_id']))
        if w.time + 1e-9 >= self._pose_due:
            self._pose_due += 1.0 / self.scenario.measurement.rate_hz
            m = self.sensor.measure(w.time)
            if m is not None:
                self._pub_pose.publish(pose_to_cdr(
                    stamp, m.position, yaw_to_quat_xyzw(m.yaw), frame_id=c['frame_id']))
        if self.on_tick is not None:
            self.on_tick(self, now_s)


def main(args=None):
    """Run dynamics_node until shutdown; exit status 1 on a refused parameter or scenario."""
    return run_node(DynamicsNode, 'dynamics_node', args)


if __name__ == '__main__':
    sys.exit(main())
