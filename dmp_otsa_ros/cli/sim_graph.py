"""
The whole simulated graph in one process: planner, goal tracker, airframe, a topic log.

:class:`SimGraph` builds ``planner_node``, ``goal_tracker_node`` and ``dynamics_node``
in one ``rclpy.Context`` on one executor, each with its parameters from the
package's config files (``config/planner.yaml``, ``config/tracker.yaml`` when it
exists, ``config/dynamics.yaml``) plus what the scenario and the mode say, and a
:class:`TopicLog` that subscribes every topic of the graph. It starts the
maneuver the way the scenario says, flies until the maneuver is over and
computes the result (:meth:`SimGraph.result`). ``landing_sim`` is its command
line; the topic-level tests use it too.

Why one process: on a small machine (2 cores here) three Python processes and
their DDS discovery cost more than they give; one executor makes simulated time
lock-step (``dynamics_node`` waits for the setpoint of every tick), so the run
is repeatable and every planner tick is simulated; and the harness can read the
simulator's ground truth (the true pad, touchdown) without extra topics. The
nodes still talk only through DDS topics and services.

Time: ``speed=None`` runs every node on the system clock (real time, the
airframe integrates the elapsed time); ``speed=K`` gives every node
``use_sim_time`` and lets ``dynamics_node`` publish ``/clock`` at up to K times
real time, in lock-step with the planner.
"""

from __future__ import annotations

import csv
import math
import os
import time
from typing import Callable, Dict, List, Optional

import numpy as np
import yaml
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock as ClockMsg
from std_msgs.msg import Float64, String
from std_srvs.srv import Trigger
from trajectory_msgs.msg import MultiDOFJointTrajectory

from dmp_otsa_ros.core.params import PLANNER_PARAM_SPECS
from dmp_otsa_ros.nodes.dynamics_config import resolve_scenario
from dmp_otsa_ros.nodes.dynamics_node import DynamicsNode
from dmp_otsa_ros.nodes.goal_tracker_node import GoalTrackerNode
from dmp_otsa_ros.nodes.planner_node import PlannerNode
from dmp_otsa_ros.ros import qos
from dmp_otsa_ros.ros.recorder import recorders
from dmp_otsa_ros.ros.convert import (odometry_from_msg, pose_from_msg, setpoint_from_msg,
                                      time_to_sec)
from dmp_otsa_ros.sim.scenario import load_scenario, scenario_dir

__all__ = ['config_path', 'params_from_file', 'TopicLog', 'SimGraph', 'maneuver_window',
           'maneuver_figures', 'plot_landing']


def config_path(name: str) -> Optional[str]:
    """``config/<name>`` of the source tree or the installed share directory, or None."""
    path = os.path.join(os.path.dirname(scenario_dir()), name)
    return path if os.path.isfile(path) else None


def params_from_file(path: Optional[str], node_name: str) -> Dict[str, object]:
    """
    ``{name: value}`` under ``<node_name>: ros__parameters:`` (or ``/**``) of a YAML file.

    Read here rather than passed as ``--params-file`` so that the values apply
    under any namespace (a ``planner_node:`` key matches only ``/planner_node``).
    """
    if path is None:
        return {}
    with open(path, encoding='utf-8') as f:
        data = yaml.safe_load(f) or {}
    out: Dict[str, object] = {}
    for key in ('/**', node_name, '/' + node_name, '/**/' + node_name):
        out.update((data.get(key) or {}).get('ros__parameters') or {})
    return out


def _parameters(values: Dict[str, object]) -> List[Parameter]:
    return [Parameter(k, value=v) for k, v in values.items()]


def _planner_value(name: str, value):
    """Convert a scenario's planner override to the ROS parameter type of its spec."""
    kind = PLANNER_PARAM_SPECS[name].kind
    if kind == 'float':
        return float(value)
    if kind == 'vector3':
        return [float(v) for v in value]
    return int(value) if kind == 'int' else value


# Every topic of the graph: name -> (type, QoS of a subscription, row builder, columns).
def _odom_row(m):
    d = odometry_from_msg(m, frame_id=None)
    return [d.stamp, *d.position, *d.orientation, *d.velocity, *d.angular_velocity,
            *np.diag(d.pose_covariance)[:3], *np.diag(d.twist_covariance)[:3]]


_ODOM = ['stamp', 'x', 'y', 'z', 'qx', 'qy', 'qz', 'qw', 'vx', 'vy', 'vz', 'wx', 'wy', 'wz',
         'var_x', 'var_y', 'var_z', 'var_vx', 'var_vy', 'var_vz']


def _pose_row(m):
    d = pose_from_msg(m, frame_id=None)
    return [d.stamp, *d.position, d.yaw]


def _setpoint_row(m):
    d = setpoint_from_msg(m, frame_id=None)
    return [d.stamp, *d.position, *d.velocity, *d.acceleration, d.yaw]


TOPICS = {
    '/clock': (ClockMsg, qos.SENSOR_QOS, lambda m: [time_to_sec(m.clock)], ['clock']),
    'vehicle/odometry': (Odometry, qos.SENSOR_QOS, _odom_row, _ODOM),
    'goal/pose': (PoseStamped, qos.POSE_SUB_QOS, _pose_row, ['stamp', 'x', 'y', 'z', 'yaw']),
    'goal/odometry': (Odometry, qos.SENSOR_QOS, _odom_row, _ODOM),
    'planner/setpoint': (MultiDOFJointTrajectory, qos.SETPOINT_QOS, _setpoint_row,
                         ['stamp', 'x', 'y', 'z', 'vx', 'vy', 'vz', 'ax', 'ay', 'az', 'yaw']),
    'planner/state': (String, qos.STATE_SUB_QOS, lambda m: [m.data], ['state']),
    'planner/phase': (Float64, qos.TELEMETRY_QOS, lambda m: [m.data], ['s']),
    'planner/tau': (Float64, qos.TELEMETRY_QOS, lambda m: [m.data], ['tau']),
}


class TopicLog(Node):
    """
    Subscribes every topic of ``topics`` (default :data:`TOPICS`); keeps ``[t_rx, *row]``.

    ``t_rx`` is the node clock at arrival (simulated time with ``use_sim_time``).
    """

    def __init__(self, topics: Optional[dict] = None, **kwargs):
        kwargs.setdefault('start_parameter_services', False)    # a harness node: keep the
        super().__init__('landing_sim_log', **kwargs)            # executor's wait set small
        quiet = SubscriptionEventCallbacks(use_default_callbacks=False)
        self.topics = TOPICS if topics is None else topics
        self.rows: Dict[str, list] = {name: [] for name in self.topics}
        self.state: Optional[str] = None
        self.on_state: Optional[Callable[[str, float], None]] = None
        for name, (msg_type, profile, build, _) in self.topics.items():
            self.create_subscription(msg_type, name, self._sink(name, build), profile,
                                     event_callbacks=quiet)
        self.start_client = self.create_client(Trigger, 'planner/start')

    def _sink(self, name, build):
        rows = self.rows[name]

        def callback(msg):
            t = self.get_clock().now().nanoseconds * 1e-9
            rows.append([t] + build(msg))
            if name == 'planner/state' and msg.data != self.state:
                self.state = msg.data
                if self.on_state is not None:
                    self.on_state(msg.data, t)
        return callback

    def write_csv(self, directory: str) -> List[str]:
        """One CSV per topic (``planner/setpoint`` -> ``planner_setpoint.csv``)."""
        os.makedirs(directory, exist_ok=True)
        paths = []
        for name, (_, _, _, columns) in self.topics.items():
            path = os.path.join(directory, name.strip('/').replace('/', '_') + '.csv')
            with open(path, 'w', newline='', encoding='utf-8') as f:
                w = csv.writer(f)
                w.writerow(['t_rx'] + columns)
                w.writerows(self.rows[name])
            paths.append(path)
        return paths


#: With dynamics_node's ``on_done: none``, a vehicle at most this high above the
#: pad's top, over the pad and not moving vertically (< 0.1 m/s) after DONE rests on
#: its landing gear: landed. (The planner's DONE hold follows the pad at its own
#: height, which the simulated contact, reached only at z <= the top, approaches but
#: never quite touches.) With ``on_done: land`` (the default) the LAND descent ends
#: in a real touchdown instead.
CONTACT_TOLERANCE = 0.01   # m

TRUTH_COLUMNS = ['stamp', 'sim_time', 'x', 'y', 'z', 'vx', 'vy', 'vz', 'pad_x', 'pad_y',
                 'pad_z', 'pad_vx', 'pad_vy', 'pad_vz', 'fx', 'fy', 'fz', 'landed']


class SimGraph:
    """
    planner + goal tracker + airframe + log in one context and executor.

    Parameters
    ----------
    scenario : str
        A scenario name (``config/scenarios/<name>.yaml``) or a path.
    mode : {'otsa', 'noa'}
    speed : float or None
        None: real time on the system clock; K: simulated time at up to K x real time.
    context : rclpy.Context
        An initialised context (the caller owns init and shutdown).
    namespace : str, optional
        Put the whole graph under it (``__ns:=``).
    seed : int, optional
        Seed of the random draws (default: the scenario's).
    planner_overrides, dynamics_overrides : dict, optional
        Extra parameter values for those nodes.
    progress : callable(dict), optional
        Called once per simulated second with the current figures.
    executor : {'single', 'events'}
        rclpy's SingleThreadedExecutor (what ``rclpy.spin`` and the nodes' ``main()``
        use) or ``rclpy.experimental.EventsExecutor`` (about 1.6 x faster here).
    record : str, optional
        Record every topic into this MCAP file (:mod:`dmp_otsa_ros.ros.recorder`),
        finished by :meth:`close`.

    """

    def __init__(self, scenario: str, mode: str = 'otsa', speed: Optional[float] = 8.0, *,
                 context, namespace: Optional[str] = None, seed: Optional[int] = None,
                 planner_overrides: Optional[dict] = None,
                 dynamics_overrides: Optional[dict] = None,
                 progress: Optional[Callable[[dict], None]] = None, executor: str = 'single',
                 record: Optional[str] = None):
        self.path = resolve_scenario(scenario)
        self.scenario = load_scenario(self.path)
        self.mode, self.speed, self.progress = mode, speed, progress
        sim_time = speed is not None
        cli = ['--ros-args', '-r', f'__ns:={namespace}'] if namespace else None
        common = {'use_sim_time': sim_time}
        planner = {**params_from_file(config_path('planner.yaml'), 'planner_node'), **common,
                   **{k: _planner_value(k, v) for k, v in self.scenario.planner.items()},
                   'mode': mode}
        trig = self.scenario.trigger
        if trig.type == 'pad_within':       # the planner's own trigger (Section V-E)
            planner.update(trigger='radius', trigger_radius=max(trig.distance, 0.01))
        planner.update(planner_overrides or {})
        tracker = {**params_from_file(config_path('tracker.yaml'), 'goal_tracker_node'),
                   **common}
        dynamics = {**params_from_file(config_path('dynamics.yaml'), 'dynamics_node'),
                    'scenario': self.path, 'publish_clock': sim_time,
                    'real_time_factor': float(speed) if sim_time else 1.0, 'lockstep': True,
                    # in one process a late setpoint means a stalled machine, not a lost
                    # planner: wait longer than dynamics_node's default before skipping
                    'lockstep_timeout': 1.0}
        if seed is not None:
            dynamics['seed'] = int(seed)
        dynamics.update(dynamics_overrides or {})
        kw = dict(context=context, cli_args=cli)
        if executor == 'events':
            from rclpy.experimental import EventsExecutor
            self.executor = EventsExecutor(context=context)
        elif executor == 'single':
            self.executor = SingleThreadedExecutor(context=context)
        else:
            raise ValueError(f"executor = {executor!r} is invalid: expected 'single' or "
                             "'events'")
        self.dynamics = DynamicsNode(parameter_overrides=_parameters(dynamics), **kw)
        self.planner = PlannerNode(parameter_overrides=_parameters(planner), **kw)
        self.tracker = GoalTrackerNode(parameter_overrides=_parameters(tracker), **kw)
        self.log = TopicLog(parameter_overrides=_parameters(common), **kw)
        self.nodes = [self.dynamics, self.planner, self.tracker, self.log] + recorders(
            record, parameter_overrides=_parameters(common), **kw)   # MCAP of every topic
        for node in self.nodes:
            self.executor.add_node(node)
        self.truth: list = []
        self.dynamics.on_tick = self._on_tick
        self.log.on_state = self._on_state
        self.events: list = []          # (stamp, state)
        self.outcome: Optional[str] = None
        self.reason = ''
        self._t0 = self._start_call = self._end_world = None
        self._next_progress = 0.0
        self._start_requested = 0.0
        self._contact = None            # (world time, position) of the touchdown or rest

    # -- running --------------------------------------------------------------------------

    @property
    def world(self):
        """The simulator's :class:`~dmp_otsa_ros.sim.world.SimWorld` (ground truth)."""
        return self.dynamics.world

    def run(self, timeout: float = 120.0) -> dict:
        """Spin until the maneuver is over (or ``timeout`` wall s); return :meth:`result`."""
        self.wall0 = time.monotonic()
        deadline = self.wall0 + timeout
        while self.outcome is None:
            if time.monotonic() > deadline:
                self.outcome, self.reason = 'timeout', f'not finished within {timeout:g} s ' \
                    '(wall clock)'
                break
            self.executor.spin_once(timeout_sec=0.1)
        self.wall = time.monotonic() - self.wall0
        return self.result()

    def _on_state(self, state: str, t_rx: float) -> None:
        self.events.append((t_rx, state))

    def _on_tick(self, node, stamp: float) -> None:
        """After every airframe tick: ground truth, start trigger, end conditions, progress."""
        w = self.world
        p, v = w.quad._p, w.quad._v
        pad, pad_v = w.pad_position(), w.pad_velocity()
        self.truth.append([stamp, w.time, *p, *v, *pad, *pad_v, *w.external_force,
                           1.0 if w.quad.landed_on == 'pad' else 0.0])
        if self._t0 is None:
            self._t0 = stamp
        state = self.log.state
        sc = self.scenario
        if self._start_call is None and state in ('LANDING', 'DONE', 'ABORTED'):
            self._start_call = w.time
        if self._start_call is None:
            if w.time > sc.trigger.timeout:
                self._finish('aborted', f'trigger {sc.trigger.type!r} did not fire within '
                             f'{sc.trigger.timeout:g} s')
            elif sc.trigger.type != 'pad_within' and state == 'WAITING' and \
                    sc.trigger.fired(w.time, pad, p, w.pad_velocity()) and \
                    w.time >= self._start_requested:
                self._start_requested = w.time + 0.5    # retry a refused start after 0.5 s
                node.paused = True      # simulated time waits for the answer: repeatable runs
                future = self.log.start_client.call_async(Trigger.Request())
                future.add_done_callback(self._started)
        elif self._end_world is None:
            if state in ('DONE', 'ABORTED'):
                self._end_world = w.time
            elif w.time - self._start_call > sc.max_time:
                self._finish('aborted', f'the maneuver outlasted limits.max_time = '
                             f'{sc.max_time:g} s')
        elif state == 'ABORTED' and w.time - self._end_world >= 1.0:
            self._finish('aborted', self.planner.supervisor.reason)
        elif state == 'DONE':
            # With dynamics_node's on_done: land the descent ends in a real touchdown;
            # with on_done: none the vehicle rests in the planner's hold at the pad.
            resting = not w.landing and self._resting_on_pad()
            if self._contact is None and (w.landed or resting):
                q = w.quad
                self._contact = ((q.touchdown_time, q.touchdown_position) if w.landed else
                                 (w.time, w.position))
            if self._contact is not None or w.time - self._end_world >= sc.hold_after_done:
                self._finish('done', self.planner.supervisor.reason)
        if self.progress is not None and stamp - self._t0 >= self._next_progress - 1e-9:
            self._next_progress += 1.0
            self.progress(self._figures(stamp, state))

    def _started(self, future) -> None:
        self.dynamics.paused = False
        response = future.result()
        if response is not None and not response.success:
            self.events.append((None, f'planner/start refused: {response.message}'))

    def _resting_on_pad(self) -> bool:
        w = self.world
        x, y, z = w.quad._p
        height = z - w.pad.height
        return (w.pad.contains(x, y, w.time) and -1e-9 <= height <= CONTACT_TOLERANCE
                and abs(w.quad._v[2] - w.pad_velocity()[2]) < 0.1)

    def _finish(self, outcome: str, reason: str) -> None:
        if self.outcome is None:
            self.outcome, self.reason = outcome, reason

    def _figures(self, stamp: float, state: Optional[str]) -> dict:
        w = self.world
        out = {'t': stamp - self._t0, 'state': state or '-', 's': None, 'tau': None,
               'error': None, 'pad_distance': float(np.linalg.norm(w.position -
                                                                   w.pad_position()))}
        rows = self.log.rows
        if state == 'LANDING' and rows['planner/phase']:
            out['s'], out['tau'] = rows['planner/phase'][-1][1], rows['planner/tau'][-1][1]
        if state in ('LANDING', 'DONE', 'ABORTED') and rows['planner/setpoint']:
            sp = rows['planner/setpoint'][-1]
            out['error'] = float(np.linalg.norm(w.position - np.array(sp[2:5])))
        return out

    def close(self) -> None:
        """Destroy the nodes and the executor (the context stays the caller's)."""
        for node in self.nodes:
            self.executor.remove_node(node)
            node.destroy_node()
        self.executor.shutdown()

    # -- the result -----------------------------------------------------------------------

    def _maneuver_window(self):
        """(start, end) stamps of the maneuver from the setpoint stream and the states."""
        return maneuver_window(self.events, self.log.rows['planner/setpoint'])

    def result(self) -> dict:
        """Return the outcome in figures (docs/interface.md's keys and more); nan -> None."""
        truth = np.array(self.truth) if self.truth else np.zeros((0, len(TRUTH_COLUMNS)))
        t_start, t_end = self._maneuver_window()
        q = self.world.quad
        on_pad = q.landed_on == 'pad' or (q.landed_on is None and self._contact is not None)
        res = {'scenario': self.scenario.name, 'mode': self.mode,
               'outcome': self.outcome or 'unfinished', 'reason': self.reason,
               'landed': on_pad, 'landed_on': 'pad' if on_pad else q.landed_on,
               'contact': None if self._contact is None else
               ('touchdown' if q.landed_on else f'resting <= {CONTACT_TOLERANCE:g} m above'),
               'final_error_m': None, 'final_error_xy_m': None, 'touchdown_error_m': None,
               'touchdown_error_xy_m': None, 'duration_s': None, 'max_tracking_error_m': None,
               'max_tau_s': None, 'wait_s': None}
        res.update(maneuver_figures(truth, self.log.rows, (t_start, t_end)))
        contact = self._contact or ((q.touchdown_time, q.touchdown_position) if q.landed_on
                                    else None)
        if contact is not None:
            d = np.asarray(contact[1]) - self.world.pad.position(contact[0])
            res['touchdown_error_m'] = float(np.linalg.norm(d))
            res['touchdown_error_xy_m'] = float(math.hypot(d[0], d[1]))
        sim = float(truth[-1, 0] - truth[0, 0]) if len(truth) else 0.0
        wall = getattr(self, 'wall', None)
        res.update(sim_time_s=sim, wall_time_s=wall,
                   speedup=sim / wall if wall else None,
                   lockstep_misses=self.dynamics.lockstep_misses,
                   pushes=[[round(a, 6), round(b, 6)]
                           for a, b in self.world.disturbances.windows()])
        return {k: (round(v, 6) if isinstance(v, float) and math.isfinite(v) else
                    (None if isinstance(v, float) else v)) for k, v in res.items()}

    def write(self, out_dir: str) -> List[str]:
        """Write the topic CSVs, ``truth.csv`` and ``landing_sim.png`` to ``out_dir``."""
        os.makedirs(out_dir, exist_ok=True)
        paths = self.log.write_csv(os.path.join(out_dir, 'topics'))
        path = os.path.join(out_dir, 'truth.csv')
        with open(path, 'w', newline='', encoding='utf-8') as f:
            w = csv.writer(f)
            w.writerow(TRUTH_COLUMNS)
            w.writerows(self.truth)
        paths.append(path)
        paths.append(self.plot(os.path.join(out_dir, 'landing_sim.png')))
        return paths

    def plot(self, path: str) -> str:
        """3-D path with the pad path and setpoints; positions, phase and tau over time."""
        truth = np.array(self.truth)
        offset = truth[-1, 0] - truth[-1, 1]           # stamp - world time
        start_world = self.world.maneuver_start_time
        pushes = [] if start_world is None else [
            (start_world + a + offset, start_world + b + offset)
            for a, b in self.world.disturbances.windows()]
        res = self.result()
        title = (f"{self.scenario.name} ({self.mode}): {res['outcome']}, "
                 f"landed {'yes' if res['landed'] else 'no'}, final error "
                 + (f"{100 * res['final_error_m']:.1f} cm" if res['final_error_m']
                    is not None else '-'))
        return plot_landing(path, truth, self.log.rows, self._maneuver_window(), pushes,
                            self.world.pad.corners(self.world.time), title)


def maneuver_window(events, setpoint_rows):
    """
    (start, end) stamps of the maneuver from ``(t_rx, state)`` events and setpoint rows.

    The planner publishes the new state before that tick's setpoint: the first
    setpoint received after DONE / ABORTED carries the exact end time.
    """
    landing = [t for t, s in events if s == 'LANDING' and t is not None]
    ended = [t for t, s in events if s in ('DONE', 'ABORTED') and t is not None]
    if not landing:
        return None, None
    t_start = landing[0]
    t_end = None
    if ended:
        for row in setpoint_rows:
            if row[0] >= ended[0] - 1e-9:
                t_end = row[1]
                break
        t_end = ended[0] if t_end is None else t_end
    return t_start, t_end


def maneuver_figures(truth: np.ndarray, rows: dict, window) -> dict:
    """
    Compute the maneuver's figures from ``truth`` (TRUTH_COLUMNS rows) and TopicLog ``rows``.

    ``final_error_m`` / ``final_error_xy_m``: vehicle - pad at the end of ``window``
    (the last row when it has not ended); ``duration_s``, ``wait_s`` (from the first
    row to the start), ``max_tracking_error_m`` (vehicle - setpoint, at each setpoint's
    stamp), ``max_tau_s``. All None before a start.
    """
    out = dict.fromkeys(('final_error_m', 'final_error_xy_m', 'duration_s', 'wait_s',
                         'max_tracking_error_m', 'max_tau_s'))
    t_start, t_end = window
    if t_start is None or not len(truth):
        return out
    t_end_eff = t_end if t_end is not None else truth[-1, 0]
    at = _interp(truth, t_end_eff)
    d = at[2:5] - at[8:11]
    out['final_error_m'] = float(np.linalg.norm(d))
    out['final_error_xy_m'] = float(math.hypot(d[0], d[1]))
    out['duration_s'] = float(t_end_eff - t_start)
    out['wait_s'] = float(t_start - truth[0, 0])
    sp = np.array([r[1:5] for r in rows['planner/setpoint']
                   if t_start <= r[1] <= t_end_eff + 1e-9]).reshape(-1, 4)
    if len(sp):
        veh = np.column_stack([np.interp(sp[:, 0], truth[:, 0], truth[:, i]) for i in (2, 3, 4)])
        out['max_tracking_error_m'] = float(np.max(np.linalg.norm(veh - sp[:, 1:], axis=1)))
    taus = [r[1] for r in rows['planner/tau']]
    out['max_tau_s'] = float(max(taus)) if taus else None
    return out


def plot_landing(path: str, truth: np.ndarray, rows: dict, window, pushes, pad_corners,
                 title: str) -> str:
    """
    Write the landing figure: 3-D path, positions, phase and tau over time.

    ``truth``: rows of :data:`TRUTH_COLUMNS`; ``rows``: a :class:`TopicLog`'s rows;
    ``window``: (start, end) stamps of the maneuver; ``pushes``: [(start, end)] stamps;
    ``pad_corners``: (4, 3) m, the pad's outline at the end.
    """
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator

    sp = np.array([r[1:] for r in rows['planner/setpoint']]).reshape(-1, 11)
    t0 = truth[0, 0]
    t_start, t_end = window
    fig = plt.figure(figsize=(13, 8.5))
    ax = fig.add_subplot(1, 2, 1, projection='3d')
    ax.plot(*truth[:, 2:5].T, color='tab:red', label='vehicle')
    if len(sp):
        ax.plot(*sp[:, 1:4].T, '--', color='black', lw=1, label='setpoint')
    during = truth[truth[:, 0] >= (t_start if t_start is not None else t0) - 1.0]
    ax.plot(*during[:, 8:11].T, color='tab:green', lw=2,
            label='pad centre (from 1 s before the start)')
    for k, (a, b) in enumerate(pushes):
        seg = truth[(truth[:, 0] >= a) & (truth[:, 0] <= b)]
        if len(seg):
            ax.plot(*seg[:, 2:5].T, color='gold', lw=4, alpha=0.8,
                    label='under the push' if k == 0 else None)
    corners = np.asarray(pad_corners)
    ax.plot(*np.vstack([corners, corners[:1]]).T, color='tab:green', lw=1)
    ax.scatter(*truth[0, 2:5], color='tab:red', marker='o')
    ax.text(*truth[0, 2:5], '  start', fontsize=8)
    ax.scatter(*truth[-1, 2:5], color='tab:red', marker='x')
    span = np.ptp(np.vstack([truth[:, 2:5], during[:, 8:11]]), axis=0)
    ax.set_box_aspect(np.maximum(span, 0.5 * span.max()))   # near true scale, readable
    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
        axis.set_major_locator(MaxNLocator(5))
    ax.set_xlabel('x east (m)')
    ax.set_ylabel('y north (m)')
    ax.set_zlabel('z up (m)')
    ax.legend(loc='upper left', fontsize=8)
    ax.set_title(title)
    axes = [fig.add_subplot(3, 2, 2)]
    axes += [fig.add_subplot(3, 2, k, sharex=axes[0]) for k in (4, 6)]
    for i, c in enumerate('xyz'):
        color = ('tab:blue', 'tab:orange', 'tab:purple')[i]
        axes[0].plot(truth[:, 0] - t0, truth[:, 2 + i], color=color, label=f'vehicle {c}')
        if len(sp):
            axes[0].plot(sp[:, 0] - t0, sp[:, 1 + i], '--', color=color, lw=1)
        axes[0].plot(truth[:, 0] - t0, truth[:, 8 + i], ':', color=color, lw=1)
    axes[0].set_ylabel('position (m)\nsolid vehicle,\n-- setpoint, : pad')
    axes[0].legend(loc='upper right', fontsize=7, ncol=3)
    for name, axis, label in (('planner/phase', axes[1], 'phase s'),
                              ('planner/tau', axes[2], 'tau (s)')):
        data = np.array([r[:2] for r in rows[name]]).reshape(-1, 2)
        axis.plot(data[:, 0] - t0, data[:, 1], color='tab:red')
        axis.set_ylabel(label)
    axes[2].set_xlabel('time since the simulation start (s); grey: pushes, dashed: '
                       'maneuver start and end')
    for axis in axes:
        for a, b in pushes:
            axis.axvspan(a - t0, b - t0, color='0.85', zorder=0)
        for t in (t_start, t_end):
            if t is not None:
                axis.axvline(t - t0, color='0.5', lw=0.8, ls='--')
        axis.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _interp(table: np.ndarray, t: float) -> np.ndarray:
    """Interpolate the row of ``table`` (stamp in column 0) at stamp ``t``."""
    return np.array([np.interp(t, table[:, 0], table[:, i]) for i in range(table.shape[1])])
