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

import array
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
from rclpy.parameter import Parameter, parameter_dict_from_yaml_file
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
from dmp_otsa_ros.sim.loop import (CONTACT_TOLERANCE, TRUTH_COLUMNS, RunOutcome, RunRules,
                                   landing_figures, maneuver_figures, maneuver_window,
                                   plot_landing, truth_row)
from dmp_otsa_ros.sim.scenario import load_scenario, scenario_dir

__all__ = ['config_path', 'params_from_file', 'TopicLog', 'SimGraph', 'CONTACT_TOLERANCE',
           'TRUTH_COLUMNS']


def config_path(name: str) -> Optional[str]:
    """``config/<name>`` of the source tree or the installed share directory, or None."""
    path = os.path.join(os.path.dirname(scenario_dir()), name)
    return path if os.path.isfile(path) else None


def params_from_file(path: Optional[str], node_name: str) -> Dict[str, object]:
    """
    Return ``{name: value}`` that a ROS parameter file sets for ``node_name``.

    rclpy parses the file (:func:`rclpy.parameter.parameter_dict_from_yaml_file`:
    ROS's value types, the ``/**`` wildcard first, then the node's own entry). The
    values are given to the node as parameter overrides rather than as
    ``--params-file`` so that they apply under any namespace: rcl matches a
    ``planner_node:`` key to ``/planner_node`` only, not to ``/uav1/planner_node``.
    """
    if path is None:
        return {}
    with open(path, encoding='utf-8') as f:
        keys = set(yaml.safe_load(f) or {})
    targets = [k for k in (node_name, '/' + node_name, '/**/' + node_name) if k in keys]
    if targets:
        msgs = parameter_dict_from_yaml_file(path, use_wildcard=True, target_nodes=targets)
    elif '/**' in keys:
        msgs = parameter_dict_from_yaml_file(path, target_nodes=['/**'])
    else:
        return {}
    out: Dict[str, object] = {}
    for name, msg in msgs.items():
        value = Parameter.from_parameter_msg(msg).value
        out[name] = list(value) if isinstance(value, (array.array, tuple)) else value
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
        planner.update(RunRules.supervisor_values(self.scenario))   # pad_within: radius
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
        self.rules = RunRules(self.scenario)
        self.outcome: Optional[RunOutcome] = None
        self.reason = ''
        self._t0 = None
        self._next_progress = 0.0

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
                self.outcome, self.reason = RunOutcome.TIMEOUT, f'not finished within ' \
                    f'{timeout:g} s (wall clock)'
                break
            self.executor.spin_once(timeout_sec=0.1)
        self.wall = time.monotonic() - self.wall0
        return self.result()

    def _on_state(self, state: str, t_rx: float) -> None:
        self.events.append((t_rx, state))

    def _on_tick(self, node, stamp: float) -> None:
        """After every airframe tick: ground truth, the run's rules (sim.loop), progress."""
        w = self.world
        self.truth.append(truth_row(stamp, w))
        if self._t0 is None:
            self._t0 = stamp
        state = self.log.state
        if self.rules.update(w, state, self.planner.supervisor):
            node.paused = True      # simulated time waits for the answer: repeatable runs
            future = self.log.start_client.call_async(Trigger.Request())
            future.add_done_callback(self._started)
        if self.rules.outcome is not None and self.outcome is None:
            self.outcome, self.reason = self.rules.outcome, self.rules.reason
        if self.progress is not None and stamp - self._t0 >= self._next_progress - 1e-9:
            self._next_progress += 1.0
            self.progress(self._figures(stamp, state))

    def _started(self, future) -> None:
        self.dynamics.paused = False
        response = future.result()
        if response is not None and not response.success:
            self.events.append((None, f'planner/start refused: {response.message}'))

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
        res = {'scenario': self.scenario.name, 'mode': self.mode,
               'outcome': (self.outcome or RunOutcome.UNFINISHED).value, 'reason': self.reason}
        down = landing_figures(self.world, self.rules.contact)
        down.pop('touchdown_time')
        res.update(down)
        res.update(maneuver_figures(truth, self.log.rows, self._maneuver_window()))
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
