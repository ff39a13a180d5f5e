"""
The landing graph on a real ArduPilot: SITL + mavlink_bridge_node + planner + tracker.

:class:`SitlGraph` is what ``landing_sim --autopilot sitl`` flies and what the tests
in ``test/sitl/`` build on. In one ``rclpy.Context`` and one executor it runs
``mavlink_bridge_node`` (connected to the SITL's SERIAL0 over TCP on 127.0.0.1),
``planner_node``, ``goal_tracker_node``, a motion-capture stand-in for the pad
(:class:`PadPublisher`, ``goal/pose`` of the scenario's pad at its measurement rate)
and a topic log. Disturbances go to the SITL through a ground-station link
(:class:`~.gcs.GroundStation` on SERIAL1): the scenario's pushes as ``SIM_SHOVE_*``,
its wind as ``SIM_WIND_*``.

A run (:meth:`SitlGraph.run`): wait for the link and the EKF's position (progress
lines while it settles), take off through ``vehicle/takeoff`` to the scenario's
start height, hover, start the maneuver through ``planner/start``, push when the
phase says so, and after DONE let the bridge's ``on_done`` land or touch down and
disarm; the result has the fields of the simulated run (``landed``,
``final_error_m``, ...). Positions are the EKF's (LOCAL_POSITION_NED, what the
planner flies on); the pad is where the scenario puts it.

Only stationary pads at ground level: the SITL's ground does not move, so it cannot
carry a vehicle that lands on a moving pad (:func:`check_scenario`).
"""

from __future__ import annotations

import math
import queue
import threading
import time
from typing import Callable, Dict, List, Optional

import numpy as np
from geometry_msgs.msg import PoseStamped
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from std_msgs.msg import Bool, String
from std_srvs.srv import Trigger

from dmp_otsa_ros.core.frames import quat_xyzw_to_yaw, yaw_to_quat_xyzw
from dmp_otsa_ros.graph.sim_graph import (TOPICS, TopicLog, _parameters, _planner_value,
                                          config_path, params_from_file)
from dmp_otsa_ros.nodes.dynamics_config import resolve_scenario
from dmp_otsa_ros.nodes.goal_tracker_node import GoalTrackerNode
from dmp_otsa_ros.nodes.mavlink_bridge_node import MavlinkBridgeNode
from dmp_otsa_ros.nodes.planner_node import PlannerNode
from dmp_otsa_ros.ros import qos
from dmp_otsa_ros.ros.convert import pose_to_msg
from dmp_otsa_ros.ros.recorder import recorders
from dmp_otsa_ros.sim.loop import (TRUTH_COLUMNS, RunOutcome, ended_outcome, maneuver_figures,
                                   maneuver_window, plot_landing)
from dmp_otsa_ros.sim.scenario import Scenario, load_scenario
from dmp_otsa_ros.sitl.gcs import PAPER_MASS, GroundStation

__all__ = ['SITL_TOPICS', 'PadPublisher', 'SitlGraph', 'check_scenario', 'GroundStation']

#: The simulated graph's topics and the bridge's status topics.
SITL_TOPICS = dict(TOPICS)
SITL_TOPICS.pop('/clock')
SITL_TOPICS.update({
    name: (kind, qos.STATE_SUB_QOS, (lambda m: [m.data]), [column])
    for name, kind, column in (('vehicle/mode', String, 'mode'),
                               ('vehicle/guided', Bool, 'guided'),
                               ('vehicle/armed', Bool, 'armed'),
                               ('vehicle/landed_state', String, 'landed_state'),
                               ('vehicle/link', Bool, 'link'))})
SITL_TOPICS['vehicle/event'] = (String, qos.TELEMETRY_QOS, lambda m: [m.data], ['event'])

EKF_TIMEOUT = 150.0        # s: the EKF reports a position after ~40-55 s
TAKEOFF_TIMEOUT = 90.0     # s: retries while arming is refused (EKF still settling)
SETTLE_TIME = 2.0          # s of hover before the maneuver
REPOSITION_TIMEOUT = 40.0  # s to fly to the scenario's start after the take-off
AFTER_DONE_TIMEOUT = 40.0  # s for the on_done landing to end disarmed
WIND_UPDATE_PERIOD = 1.0   # s between SIM_WIND_SPD / SIM_WIND_DIR updates (eq. 28-29)


def check_scenario(sc: Scenario) -> None:
    """Raise ValueError when the SITL cannot fly ``sc`` (moving/raised pad, trigger, rope)."""
    if sc.pad_segments and any(any(abs(c) > 0.0 for c in v) for _, v in sc.pad_segments):
        raise ValueError(f'scenario {sc.name}: its pad moves; the SITL\'s ground does not, so '
                         'a touchdown on a moving pad cannot be flown there (use --autopilot '
                         'sim)')
    if abs(sc.pad_start[2]) > 1e-6:
        raise ValueError(f'scenario {sc.name}: its pad top is {sc.pad_start[2]:g} m above the '
                         'ground; the SITL can only land on the ground (z = 0)')
    if sc.trigger.type not in ('immediate', 'time'):
        raise ValueError(f'scenario {sc.name}: trigger {sc.trigger.type!r} needs a moving pad; '
                         "the SITL flies 'immediate' and 'time' triggers")
    if any(d['type'] == 'tether' for d in sc.disturbances):
        raise ValueError(f'scenario {sc.name}: its rope (type: tether) pulls with a force that '
                         "depends on the vehicle's position at every physics step; the SITL's "
                         'SIM_SHOVE pushes cannot fly it (use --autopilot sim)')


class PadPublisher(Node):
    """
    ``goal/pose`` of a scenario's (stationary) pad at its measurement rate, wall clock.

    ``ground`` (m) is added to the pad's height: the ground's height in the EKF's
    frame (its altitude estimate on the ground drifts by a few cm between flights).
    """

    def __init__(self, scenario: Scenario, seed: Optional[int] = None, **kwargs):
        kwargs.setdefault('start_parameter_services', False)
        super().__init__('pad_mocap', **kwargs)
        self.pad = scenario.make_pad()
        self.sensor = scenario.make_sensor(self.pad, seed)
        self._pub = self.create_publisher(PoseStamped, 'goal/pose', qos.SENSOR_QOS)
        self._t0 = time.monotonic()
        self.ground = 0.0
        self.create_timer(1.0 / scenario.measurement.rate_hz, self._tick)

    def position(self) -> np.ndarray:
        """Return the pad's true position in the EKF's frame (ENU, m)."""
        return self.pad.position(0.0) + np.array([0.0, 0.0, self.ground])

    def _tick(self) -> None:
        m = self.sensor.measure(time.monotonic() - self._t0)
        if m is not None:
            self._pub.publish(pose_to_msg(self.get_clock().now(),
                                          m.position + np.array([0.0, 0.0, self.ground]),
                                          yaw_to_quat_xyzw(m.yaw)))


class _GcsWorker:
    """Runs ground-station calls (which wait for echoes) off the executor's thread."""

    def __init__(self, gcs: GroundStation, on_error: Callable[[str], None]):
        self.gcs, self.on_error = gcs, on_error
        self._jobs: queue.Queue = queue.Queue()
        self._thread = threading.Thread(target=self._run, daemon=True, name='sitl-gcs-jobs')
        self._thread.start()

    def submit(self, what: str, fn, *args) -> None:
        self._jobs.put((what, fn, args))

    def _run(self) -> None:
        while True:
            job = self._jobs.get()
            if job is None:
                return
            what, fn, args = job
            try:
                fn(*args)
            except Exception as exc:     # reported, the run goes on (its result says so)
                self.on_error(f'{what}: {exc}')

    def close(self) -> None:
        self._jobs.put(None)
        self._thread.join(5.0)


#: The planner's data timeouts and the bridge's setpoint watchdog in this harness (s).
#: Six nodes share one executor here, beside a real-time autopilot, on whatever else
#: the machine runs: on a busy machine a callback can wait longer than the 0.3 s a
#: dedicated companion computer is given (config/planner.yaml, config/bridge.yaml),
#: and a lost-data abort or a watchdog hold would be the harness's, not the planner's
#: (docs/sitl.md, "Known problems": 2 of 37 flights saw a 0.58 s gap in the forwarded
#: setpoints while the bridge ticked on). The pad is stationary on SITL
#: (check_scenario), so 1 s is still safe; the watchdog still holds a vehicle whose
#: planner died (test_planner_killed_mid_maneuver_the_watchdog_stops_the_vehicle).
HARNESS_TIMEOUTS = {'vehicle_timeout': 1.0, 'goal_timeout': 1.0}
HARNESS_SETPOINT_TIMEOUT = 1.0


class SitlGraph:
    """
    bridge + planner + tracker + pad mocap + log on a running SITL (module docstring).

    Parameters
    ----------
    sitl_url : str
        pymavlink URL of the SITL's SERIAL0 (the bridge's link).
    gcs : GroundStation
        The ground-station link on SERIAL1 (disturbances, a pilot); its owner (the one
        who started the SITL) keeps it open across graphs and closes it.
    scenario : str
        A scenario name of ``config/scenarios/`` or a path (see :func:`check_scenario`).
    mode : {'otsa', 'noa', 'robust'}
    context : rclpy.Context
        An initialised context (the caller owns init and shutdown).
    planner : bool
        False: no planner_node in this process (a test runs its own).
    on_done : str, optional
        The bridge's ``on_done`` (default: config/bridge.yaml's).
    yaw : float, optional
        Heading of the maneuver's start (rad, ENU); default: the take-off heading.
    say : callable(str)
        Progress lines.

    """

    def __init__(self, sitl_url: str, gcs: GroundStation, scenario: str, mode: str = 'otsa', *,
                 context, seed: Optional[int] = None, planner: bool = True,
                 on_done: Optional[str] = None, planner_overrides: Optional[dict] = None,
                 bridge_overrides: Optional[dict] = None, yaw: Optional[float] = None,
                 record: Optional[str] = None,
                 say: Callable[[str], None] = lambda text: None):
        self.path = resolve_scenario(scenario)
        self.scenario = sc = load_scenario(self.path)
        check_scenario(sc)
        self.mode, self.say, self.seed, self.yaw = mode, say, seed, yaw
        self.executor = SingleThreadedExecutor(context=context)
        bridge = {**params_from_file(config_path('bridge.yaml'), 'mavlink_bridge_node'),
                  'fcu_url': sitl_url, 'mocap_message': 'none',
                  'takeoff_height': float(sc.vehicle_start[2])}
        if on_done is not None:
            bridge['on_done'] = on_done
        bridge['setpoint_timeout'] = HARNESS_SETPOINT_TIMEOUT
        bridge.update(bridge_overrides or {})
        self.bridge = MavlinkBridgeNode(parameter_overrides=_parameters(bridge),
                                        context=context)
        self.tracker = GoalTrackerNode(parameter_overrides=_parameters(
            params_from_file(config_path('tracker.yaml'), 'goal_tracker_node')),
            context=context)
        self.pad = PadPublisher(sc, seed, context=context)
        self.log = TopicLog(topics=SITL_TOPICS, context=context)
        self.nodes: List[Node] = [self.bridge, self.tracker, self.pad, self.log] + recorders(
            record, context=context)    # MCAP of every topic (ros/recorder.py)
        self.planner = None
        if planner:
            values = {**params_from_file(config_path('planner.yaml'), 'planner_node'),
                      **{k: _planner_value(k, v) for k, v in sc.planner.items()},
                      **HARNESS_TIMEOUTS, 'mode': mode, **(planner_overrides or {})}
            self.planner = PlannerNode(parameter_overrides=_parameters(values), context=context)
            self.nodes.append(self.planner)
        for node in self.nodes:
            self.executor.add_node(node)
        self.clients = {name: self.log.create_client(Trigger, name) for name in
                        ('planner/start', 'planner/abort', 'vehicle/takeoff', 'vehicle/land')}
        self.log.on_state = lambda state, t: self.events.append((t, state))
        self.events: list = []               # (t_rx, planner state)
        self.pushes: list = []               # (start, end) stamps of the SIM_SHOVE pushes
        self.notes: list = []                # what went wrong on the way (result 'notes')
        self.gcs = gcs
        self._gcs_jobs = _GcsWorker(self.gcs, self._note)
        self.disturbances = sc.make_disturbances(seed)
        self._sent: list = []                # the impulses pushed so far, in order
        self.outcome: Optional[RunOutcome] = None
        self.reason = ''
        self.t_start = self.t_done = self.touchdown = None
        self.wall0 = time.monotonic()
        self.closed = False

    # -- helpers ----------------------------------------------------------------------------
    def _note(self, text: str) -> None:
        self.notes.append(text)
        self.say(f'sitl: {text}')

    def now(self) -> float:
        """Return the graph's clock (ROS time of the log node, = wall time here), s."""
        return self.log.get_clock().now().nanoseconds * 1e-9

    def spin_until(self, predicate: Callable[[], bool], timeout: float,
                   every: Optional[Callable[[], None]] = None) -> bool:
        """Spin the executor until ``predicate()`` or ``timeout`` s (monotonic) pass."""
        deadline = time.monotonic() + timeout
        while not predicate():
            if time.monotonic() > deadline:
                return False
            self.executor.spin_once(timeout_sec=0.02)
            if every is not None:
                every()
        return True

    def spin_for(self, seconds: float, every: Optional[Callable[[], None]] = None) -> None:
        """Spin ``seconds`` of wall time."""
        self.spin_until(lambda: False, seconds, every)

    def call(self, service: str, timeout: float = 60.0):
        """Call a Trigger service of the graph; (success, message)."""
        client = self.clients[service]
        if not self.spin_until(client.service_is_ready, 10.0):
            return False, f'{service}: service not available'
        future = client.call_async(Trigger.Request())
        if not self.spin_until(future.done, timeout):
            return False, f'{service}: no answer within {timeout:g} s'
        response = future.result()
        return bool(response.success), response.message

    def latest(self, topic: str):
        """Return the last logged row of ``topic`` (without t_rx), or None."""
        rows = self.log.rows[topic]
        return rows[-1][1:] if rows else None

    def bridge_position(self) -> Optional[np.ndarray]:
        """Return the EKF position the bridge last published (ENU, m), or None."""
        row = self.latest('vehicle/odometry')
        return None if row is None else np.array(row[1:4])

    def state(self, topic: str):
        row = self.latest(topic)
        return None if row is None else row[0]

    @property
    def planner_state(self) -> Optional[str]:
        return self.log.state

    # -- the run ----------------------------------------------------------------------------
    def wait_for_position(self, timeout: float = EKF_TIMEOUT) -> None:
        """Spin until the bridge publishes odometry (RuntimeError after ``timeout`` s)."""
        t0 = time.monotonic()
        marks = {'next': 5.0}

        def progress():
            waited = time.monotonic() - t0
            if waited >= marks['next']:
                marks['next'] += 5.0
                what = 'autopilot link' if not self.state('vehicle/link') else 'EKF position'
                self.say(f'waiting for {what}: {waited:.0f} s')
        if not self.spin_until(lambda: self.latest('vehicle/odometry') is not None, timeout,
                               progress):
            raise RuntimeError(f'no vehicle/odometry from the autopilot within {timeout:g} s '
                               '(link up: ' + str(bool(self.state('vehicle/link'))) + ')')
        self.say(f'EKF position after {time.monotonic() - t0:.0f} s')

    def takeoff(self, timeout: float = TAKEOFF_TIMEOUT) -> str:
        """
        Take off (vehicle/takeoff), retried while the autopilot refuses; return the answer.

        The EKF's height on the ground before the take-off is the pad's ground level.
        """
        self.spin_until(lambda: self.state('vehicle/landed_state') is not None, 5.0)
        if self.state('vehicle/landed_state') == 'ON_GROUND':
            self.pad.ground = float(self.bridge_position()[2])
            self.say(f'ground level in the EKF frame: {self.pad.ground:+.3f} m')
        deadline = time.monotonic() + timeout
        while True:
            ok, message = self.call('vehicle/takeoff', 60.0)
            if ok:
                self.say(f'take-off: {message}')
                return message
            if time.monotonic() > deadline:
                raise RuntimeError(f'take-off refused for {timeout:g} s: {message}')
            self.say(f'take-off refused ({message}); retrying')
            self.spin_for(3.0)

    def reposition(self, timeout: float = REPOSITION_TIMEOUT) -> None:
        """
        Fly to the scenario's start (a GCS target in GUIDED) and settle there.

        A second flight takes off where the first landed: without this it would start
        its maneuver from above the pad. The heading is ``self.yaw`` (rad, ENU) when
        given, else the one the vehicle took off with (ArduPilot SITL's home heading,
        353 deg: ENU 1.69 rad). RuntimeError if not there within ``timeout``.
        """
        sc = self.scenario
        goal = np.asarray(sc.vehicle_start, dtype=float) + np.array([0.0, 0.0, self.pad.ground])
        yaw = self.yaw if self.yaw is not None else \
            quat_xyzw_to_yaw(self.latest('vehicle/odometry')[4:8])
        marks = {'next': 0.0}

        def send():
            if time.monotonic() >= marks['next']:
                marks['next'] = time.monotonic() + 0.5
                self.gcs.goto(goal, yaw)

        def there():
            row = self.latest('vehicle/odometry')
            return row is not None and np.linalg.norm(np.array(row[1:4]) - goal) < 0.05 \
                and np.linalg.norm(row[8:11]) < 0.05 and abs(math.remainder(
                    quat_xyzw_to_yaw(row[4:8]) - yaw, 2.0 * math.pi)) < 0.05
        self.say(f'flying to the start {np.round(goal, 2).tolist()} m')
        if not self.spin_until(there, timeout, send):
            raise RuntimeError(f'did not reach the start {goal.tolist()} within {timeout:g} s '
                               f'(at {np.round(self.bridge_position(), 2).tolist()})')

    def start_maneuver(self, tries: int = 3) -> tuple:
        """planner/start; a refusal (e.g. data stale after a stall) is retried after 1 s."""
        for k in range(tries):
            ok, message = self.call('planner/start', 10.0)
            if ok or k == tries - 1:
                return ok, message
            self.say(f'planner/start refused ({message}); retrying')
            self.spin_for(1.0)
        return False, 'not tried'

    def wait_on_ground(self, timeout: float = AFTER_DONE_TIMEOUT) -> bool:
        """Spin until the vehicle is disarmed (True) or ``timeout`` s pass."""
        return self.spin_until(lambda: self.state('vehicle/armed') is False, timeout,
                               self._watch_touchdown)

    def land_and_wait(self, timeout: float = AFTER_DONE_TIMEOUT) -> bool:
        """vehicle/land, then wait disarmed (ArduPilot disarms after a LAND touchdown)."""
        if self.state('vehicle/armed') is False:
            return True
        ok, message = self.call('vehicle/land', 30.0)
        if not ok:
            self._note(f'vehicle/land: {message}')
        return self.wait_on_ground(timeout)

    def _watch_touchdown(self) -> None:
        if self.touchdown is None and self.t_done is not None and \
                self.state('vehicle/landed_state') == 'ON_GROUND':
            self.touchdown = (self.now(), self.bridge_position())

    def _apply_wind(self, t_rel: float) -> None:
        for wind in self.disturbances.winds:
            v = wind.velocity(t_rel)
            speed = float(math.hypot(v[0], v[1]))
            towards = math.atan2(v[1], v[0])
            self._gcs_jobs.submit('wind', self.gcs.wind, speed, towards)

    def _disturb(self, t_man: Optional[float], phase: Optional[float]) -> None:
        """Start the pushes whose time or phase has come (each once)."""
        if t_man is None:
            return
        for item in self.disturbances.items:
            if item.kind != 'impulse' or item in self._sent:
                continue
            item.update(t_man, phase)
            window = item.window()
            if window is not None and window[0] <= t_man:
                self._sent.append(item)
                accel = np.asarray(item.force) / PAPER_MASS
                yaw = quat_xyzw_to_yaw(self.log.rows['vehicle/odometry'][-1][5:9])
                now = self.now()
                self.pushes.append((now, now + item.duration))
                self._gcs_jobs.submit('push', self.gcs.shove, accel, item.duration, yaw)
                self.say(f'push: {np.round(item.force, 2).tolist()} N -> '
                         f'{np.round(accel, 3).tolist()} m/s^2 for {item.duration:g} s')

    def run(self) -> dict:
        """Fly the scenario once (see the module docstring); return :meth:`result`."""
        sc = self.scenario
        self.wall0 = time.monotonic()
        self.wait_for_position()
        clock0 = time.monotonic()
        winds = self.disturbances.winds
        if winds:
            self._apply_wind(0.0)
        self.takeoff()
        self.reposition()
        self.spin_for(SETTLE_TIME)
        if sc.trigger.type == 'time':
            self.say(f'hovering {sc.trigger.time:g} s before the start (scenario trigger)')
        next_wind = [time.monotonic() + WIND_UPDATE_PERIOD]

        def wind_clock():
            if winds and time.monotonic() >= next_wind[0]:
                next_wind[0] += WIND_UPDATE_PERIOD
                base = self.t_start if winds[0].clock == 'maneuver' and self.t_start else None
                t_rel = (self.now() - base) if base is not None else time.monotonic() - clock0
                self._apply_wind(t_rel)
        if sc.trigger.type == 'time':
            self.spin_until(lambda: time.monotonic() - clock0 >= sc.trigger.time,
                            sc.trigger.time + 5.0, wind_clock)
        ok, message = self.start_maneuver()
        if not ok:
            self.outcome, self.reason = RunOutcome.ABORTED, f'planner/start refused: {message}'
            self.land_and_wait()
            return self.result()
        self.t_start = self.now()
        self.say(f'maneuver started: {message}')
        marks = {'next': self.t_start + 1.0}

        def during():
            wind_clock()
            t = self.now()
            phase = self.latest('planner/phase')
            self._disturb(t - self.t_start, None if phase is None else phase[0])
            if t >= marks['next']:
                marks['next'] += 1.0
                self.say(self._progress_line(t))
        ended = self.spin_until(lambda: self.planner_state in ('DONE', 'ABORTED'),
                                sc.max_time, during)
        self.t_done = self.now()
        if not ended:
            self.outcome, self.reason = RunOutcome.ABORTED, 'the maneuver outlasted ' \
                f'limits.max_time = {sc.max_time:g} s'
            self.call('planner/abort', 5.0)
        else:
            self.outcome, self.reason = ended_outcome(
                self.planner_state, self.planner.supervisor if self.planner is not None else None)
        self.say(f'planner {self.planner_state}: {self.reason}')
        if self.outcome is RunOutcome.DONE and self.bridge.bridge.config.on_done != 'none':
            on_ground = self.wait_on_ground()
        else:
            on_ground = self.land_and_wait()
        if not on_ground:
            self._note(f'still armed {AFTER_DONE_TIMEOUT:g} s after the maneuver')
        if winds:
            self._gcs_jobs.submit('wind off', self.gcs.set_param, 'SIM_WIND_SPD', 0.0)
        self.wall = time.monotonic() - self.wall0
        return self.result()

    def _progress_line(self, t: float) -> str:
        phase, tau = self.latest('planner/phase'), self.latest('planner/tau')
        p, sp = self.bridge_position(), self.latest('planner/setpoint')
        err = None if p is None or sp is None else float(np.linalg.norm(p - np.array(sp[1:4])))
        pad = float(np.linalg.norm(p - self.pad.position())) if p is not None else math.nan

        def fmt(value, spec):
            return '-' if value is None else format(value, spec)
        state = self.planner_state or '-'
        return (f't={t - self.t_start:6.1f} s  {state:8s}  '
                f's={fmt(phase and phase[0], ".3f"):>5s}  tau={fmt(tau and tau[0], ".2f")} s  '
                f'error={fmt(err, ".3f")} m  pad {pad:.2f} m')

    # -- the result -------------------------------------------------------------------------
    def truth(self) -> np.ndarray:
        """Rows of TRUTH_COLUMNS from the EKF odometry (what the planner flew on)."""
        rows = self.log.rows['vehicle/odometry']
        if not rows:
            return np.zeros((0, len(TRUTH_COLUMNS)))
        pad = self.pad.position()
        out = []
        t0 = rows[0][0]
        for r in rows:
            t = r[0]
            force = np.zeros(3)
            for (a, b), item in zip(self.pushes, self._sent):
                if a <= t < b:
                    force = np.asarray(item.force)
            out.append([t, t - t0, *r[2:5], *r[9:12], *pad, 0.0, 0.0, 0.0, *force, 0.0])
        return np.array(out)

    def result(self) -> dict:
        """Return the outcome in the simulated run's figures (docs/interface.md keys, more)."""
        truth = self.truth()
        t_start, t_end = maneuver_window(self.events, self.log.rows['planner/setpoint'])
        res: Dict[str, object] = {
            'scenario': self.scenario.name, 'mode': self.mode, 'autopilot': 'sitl',
            'outcome': (self.outcome or RunOutcome.UNFINISHED).value, 'reason': self.reason,
            'landed': False, 'landed_on': None, 'disarmed': self.state('vehicle/armed') is False,
            'final_error_m': None, 'final_error_xy_m': None, 'touchdown_error_m': None,
            'touchdown_error_xy_m': None, 'duration_s': None, 'max_tracking_error_m': None,
            'max_tau_s': None, 'wait_s': None, 'ground_z_m': self.pad.ground,
            'notes': list(self.notes),
            'pushes': [[round(a - (t_start or a), 3), round(b - (t_start or a), 3)]
                       for a, b in self.pushes]}
        pad = self.pad.pad
        res.update(maneuver_figures(truth, self.log.rows, (t_start, t_end)))
        if self.touchdown is not None and self.touchdown[1] is not None:
            d = self.touchdown[1] - self.pad.position()
            res['touchdown_error_m'] = float(np.linalg.norm(d))
            res['touchdown_error_xy_m'] = float(math.hypot(d[0], d[1]))
            on_pad = pad.contains(self.touchdown[1][0], self.touchdown[1][1], 0.0)
            res['landed_on'] = 'pad' if on_pad else 'ground'
            res['landed'] = bool(on_pad and res['disarmed'])
        wall = getattr(self, 'wall', None)
        res['wall_time_s'] = wall
        return {k: (round(v, 6) if isinstance(v, float) and math.isfinite(v) else
                    (None if isinstance(v, float) else v)) for k, v in res.items()}

    def write(self, out_dir: str) -> List[str]:
        """Write the topic CSVs, ``truth.csv`` (EKF odometry) and ``landing_sim.png``."""
        import csv
        import os
        os.makedirs(out_dir, exist_ok=True)
        paths = self.log.write_csv(os.path.join(out_dir, 'topics'))
        truth = self.truth()
        path = os.path.join(out_dir, 'truth.csv')
        with open(path, 'w', newline='', encoding='utf-8') as f:
            w = csv.writer(f)
            w.writerow(TRUTH_COLUMNS)
            w.writerows(truth.tolist())
        paths.append(path)
        if len(truth):
            res = self.result()
            title = (f"{self.scenario.name} ({self.mode}, ArduPilot SITL): {res['outcome']}, "
                     f"landed {'yes' if res['landed'] else 'no'}, final error "
                     + (f"{100 * res['final_error_m']:.1f} cm" if res['final_error_m']
                        is not None else '-'))
            window = maneuver_window(self.events, self.log.rows['planner/setpoint'])
            paths.append(plot_landing(os.path.join(out_dir, 'landing_sim.png'), truth,
                                      self.log.rows, window, self.pushes,
                                      self.pad.pad.corners(0.0), title))
        return paths

    def close(self) -> None:
        """Destroy the nodes and the executor (the ground-station link is the caller's)."""
        if self.closed:
            return
        self.closed = True
        self._gcs_jobs.close()
        for node in self.nodes:
            self.executor.remove_node(node)
            node.destroy_node()
        self.executor.shutdown()
