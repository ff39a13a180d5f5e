"""
Soak: the whole simulated graph landing again and again; prints figures, not a test.

::

    python benchmarks/soak.py --minutes 10 [--scenario ivb_impulse] [--json]

Starts ``dynamics_node``, ``goal_tracker_node`` and ``planner_node`` as three
processes (``python -m dmp_otsa_ros.nodes.<node>`` with the package's config files),
on the system clock in real time, plus a driver node in this process. The driver
plays the part of the MAVLink bridge's ``vehicle/guided`` and loops: ``vehicle/guided``
false (as when the bridge's LAND takes over after DONE: the planner releases its
hold), ``sim/reset`` (the world back to the scenario's start, hovering),
``vehicle/guided`` true (as after a take-off), ``planner/start`` once the planner
has fresh data, wait for DONE or ABORTED, let the simulated autopilot finish its
LAND descent (DONE) or the hold settle (ABORTED), and again, for ``--minutes``.
It prints:

* landings done, aborts and their reasons (the planner's own log line, taken
  from ``/rosout``), starts refused;
* the planner's tick regularity from the header stamps of ``planner/setpoint``
  (the planner's clock at each tick): ticks, late ticks (a gap over 1.5 periods),
  the worst period error max |gap - 1/rate_hz| and the 99th percentile gap;
* memory: RSS (``VmRSS`` of ``/proc/<pid>/status``) of every process, sampled every
  ``--sample`` s, at start and end, and its least-squares slope in MB/min over the
  whole run and over its second half (after the warm-up).

DDS stays on this machine (``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``) on a
domain of its own (``ROS_DOMAIN_ID``, random unless set), and the whole graph runs
under a namespace of its own (``/soak_<pid>``): on a machine where other test runs
may happen to pick the same domain, their topics and services never meet ours.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import signal
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
NODES = ('dynamics_node', 'goal_tracker_node', 'planner_node')


def _environment() -> dict:
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    os.environ.setdefault('ROS_DOMAIN_ID', str(random.randint(5, 94)))
    env = dict(os.environ)
    env['PYTHONPATH'] = os.pathsep.join([str(ROOT)] + [p for p in [env.get('PYTHONPATH')]
                                                       if p])
    return env


def rss_mb(pid: int) -> float | None:
    """Resident set size of ``pid`` in MB (from /proc), or None once it is gone."""
    try:
        with open(f'/proc/{pid}/status', encoding='ascii') as f:
            for line in f:
                if line.startswith('VmRSS:'):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        return None
    return None


def slope_mb_per_min(samples) -> float | None:
    """Least-squares slope of [(t s, MB)] in MB/min (None with fewer than 3 samples)."""
    if len(samples) < 3:
        return None
    n = len(samples)
    mt = sum(t for t, _ in samples) / n
    mv = sum(v for _, v in samples) / n
    var = sum((t - mt) ** 2 for t, _ in samples)
    if var <= 0.0:
        return None
    return 60.0 * sum((t - mt) * (v - mv) for t, v in samples) / var


def _start_nodes(env: dict, scenario: str, log_dir: Path, namespace: str):
    procs = {}
    for name in NODES:
        config = {'dynamics_node': 'dynamics.yaml', 'goal_tracker_node': 'tracker.yaml',
                  'planner_node': 'planner.yaml'}[name]
        cmd = [sys.executable, '-m', f'dmp_otsa_ros.nodes.{name}', '--ros-args',
               '--params-file', str(ROOT / 'config' / config), '--log-level', 'warn',
               '-r', f'__ns:={namespace}']
        if name == 'dynamics_node':
            cmd += ['-p', f'scenario:={scenario}', '-p', 'publish_clock:=false']
        out = open(log_dir / f'{name}.log', 'w', encoding='utf-8')
        procs[name] = (subprocess.Popen(cmd, env=env, stdout=out, stderr=subprocess.STDOUT),
                       out)
    return procs


class Driver:
    """The soak's own node: resets, starts, watches; keeps the figures."""

    def __init__(self, rate_hz: float, namespace: str):
        import rclpy
        from nav_msgs.msg import Odometry
        from rcl_interfaces.msg import Log
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from std_msgs.msg import Bool, String
        from std_srvs.srv import Trigger
        from trajectory_msgs.msg import MultiDOFJointTrajectory

        from dmp_otsa_ros.ros import qos

        self.rclpy, self.Trigger = rclpy, Trigger
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = Node('soak_driver', context=self.context, namespace=namespace)
        self.logger_name = namespace.strip('/').replace('/', '.') + '.planner_node'
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.period = 1.0 / rate_hz
        self.state = None
        self.vz = []                # (wall time, vertical speed) of the vehicle, recent
        self.stamps_last = None
        self.gaps = Counter()       # LANDING setpoint stamp gaps, in 0.1 ms bins (no growth)
        self.abort_reasons = []
        n = self.node
        n.create_subscription(String, 'planner/state', self._on_state, qos.STATE_SUB_QOS)
        n.create_subscription(MultiDOFJointTrajectory, 'planner/setpoint', self._on_setpoint,
                              qos.SETPOINT_QOS)
        n.create_subscription(Odometry, 'vehicle/odometry', self._on_odom, qos.SENSOR_QOS)
        n.create_subscription(Log, '/rosout', self._on_log, QoSProfile(
            depth=100, reliability=ReliabilityPolicy.RELIABLE))
        self.pub_guided = n.create_publisher(Bool, 'vehicle/guided', qos.STATE_PUB_QOS)
        self.Bool = Bool
        self.start = n.create_client(Trigger, 'planner/start')
        self.reset = n.create_client(Trigger, 'sim/reset')

    def _on_state(self, msg) -> None:
        self.state = msg.data

    def _on_setpoint(self, msg) -> None:
        """Gaps between the setpoints of one maneuver (LANDING), by the planner's stamps."""
        if self.state != 'LANDING':
            self.stamps_last = None
            return
        t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        if self.stamps_last is not None:
            self.gaps[round((t - self.stamps_last) * 1e4)] += 1
        self.stamps_last = t

    def _on_odom(self, msg) -> None:
        self.vz.append((time.monotonic(), msg.twist.twist.linear.z))
        if len(self.vz) > 400:
            del self.vz[:200]

    def _on_log(self, msg) -> None:
        if msg.name == self.logger_name and '-> ABORTED' in msg.msg:
            self.abort_reasons.append(msg.msg.split(': ', 1)[-1])

    def spin(self, seconds: float, until=lambda: False) -> bool:
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            if until():
                return True
            self.executor.spin_once(timeout_sec=0.02)
        return until()

    def call(self, client, timeout: float = 10.0):
        if not self.spin(timeout, client.service_is_ready):
            return None
        future = client.call_async(self.Trigger.Request())
        self.spin(timeout, future.done)
        return future.result() if future.done() else None

    def guided(self, value: bool) -> None:
        """Publish vehicle/guided and give the planner a moment to take it."""
        self.pub_guided.publish(self.Bool(data=value))
        self.spin(0.3)

    def settled(self, seconds: float = 1.0) -> bool:
        """Return the vehicle's vertical speed stayed below 0.05 m/s for ``seconds``."""
        now = time.monotonic()
        recent = [v for t, v in self.vz if t >= now - seconds]
        return len(recent) > 10 and max(abs(v) for v in recent) < 0.05 and \
            self.vz[0][0] < now - seconds

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        self.rclpy.try_shutdown(context=self.context)


def soak(minutes: float, scenario: str, sample: float, log_dir: Path) -> dict:
    env = _environment()
    from dmp_otsa_ros.core.params import PlannerParams
    rate = PlannerParams().rate_hz
    log_dir.mkdir(parents=True, exist_ok=True)
    namespace = f'/soak_{os.getpid()}'
    procs = _start_nodes(env, scenario, log_dir, namespace)
    pids = {name: p.pid for name, (p, _) in procs.items()}
    pids['soak_driver'] = os.getpid()
    memory = {name: [] for name in pids}
    t0 = time.monotonic()
    figures = {'landings': 0, 'aborts': 0, 'start_refused': Counter(), 'cycles': 0,
               'stuck': 0}
    driver = Driver(rate, namespace)
    next_sample = t0

    def sample_memory():
        nonlocal next_sample
        if time.monotonic() >= next_sample:
            next_sample += sample
            for name, pid in pids.items():
                value = rss_mb(pid)
                if value is not None:
                    memory[name].append((time.monotonic() - t0, value))
        return False

    try:
        end = t0 + 60.0 * minutes
        while time.monotonic() < end:
            dead = [n for n, (p, _) in procs.items() if p.poll() is not None]
            if dead:
                figures['dead'] = {n: procs[n][0].returncode for n in dead}
                break
            figures['cycles'] += 1
            driver.guided(False)
            if driver.call(driver.reset) is None:
                figures['stuck'] += 1
                continue
            driver.spin(1.0, sample_memory)          # the tracker re-locks on the reset pad
            driver.guided(True)
            started = False
            for _ in range(20):
                response = driver.call(driver.start)
                if response is not None and response.success:
                    started = True
                    break
                figures['start_refused'][response.message if response else 'no answer'] += 1
                driver.spin(0.5, sample_memory)
            if not started:
                figures['stuck'] += 1
                continue
            driver.spin(5.0, lambda: driver.state == 'LANDING')
            ended = driver.spin(120.0, lambda: sample_memory() or driver.state in (
                'DONE', 'ABORTED'))
            if not ended:
                figures['stuck'] += 1
                continue
            if driver.state == 'DONE':
                figures['landings'] += 1
            else:
                figures['aborts'] += 1
            driver.spin(30.0, lambda: sample_memory() or driver.settled())
        sample_memory()
        next_sample = 0.0
        sample_memory()
    finally:
        aborts = Counter(driver.abort_reasons)
        gaps = sorted(driver.gaps.items())          # (gap in 0.1 ms, count)
        driver.close()
        for name, (p, out) in procs.items():
            p.terminate()
        for name, (p, out) in procs.items():
            try:
                p.wait(10.0)
            except subprocess.TimeoutExpired:
                p.kill()
            out.close()
    period = 1.0 / rate
    figures['minutes'] = (time.monotonic() - t0) / 60.0
    figures['abort_reasons'] = dict(aborts)
    figures['start_refused'] = dict(figures['start_refused'])
    total = sum(n for _, n in gaps)
    figures['ticks'] = total
    figures['late_ticks'] = sum(n for g, n in gaps if g * 1e-4 > 1.5 * period)
    figures['worst_period_error_s'] = max((abs(g * 1e-4 - period) for g, _ in gaps),
                                          default=None)
    figures['p99_gap_s'] = None
    seen = 0
    for g, n in gaps:
        seen += n
        if seen >= 0.99 * total:
            figures['p99_gap_s'] = g * 1e-4
            break
    figures['memory'] = {}
    for name, samples in memory.items():
        if not samples:
            continue
        half = [s for s in samples if s[0] >= samples[-1][0] / 2.0]
        figures['memory'][name] = {
            'rss_start_mb': samples[0][1], 'rss_end_mb': samples[-1][1],
            'rss_max_mb': max(v for _, v in samples), 'samples': len(samples),
            'slope_mb_per_min': slope_mb_per_min(samples),
            'slope_second_half_mb_per_min': slope_mb_per_min(half)}
    return figures


def _print(f: dict) -> None:
    print(f"soak: {f['minutes']:.1f} min, {f['cycles']} cycles: {f['landings']} landings "
          f"done, {f['aborts']} aborted, {f['stuck']} stuck")
    for reason, n in f['abort_reasons'].items():
        print(f'  abort x{n}: {reason}')
    for reason, n in f['start_refused'].items():
        print(f'  start refused x{n}: {reason}')
    if 'dead' in f:
        print(f"  a node process ended: {f['dead']}")
    worst = f['worst_period_error_s']
    p99 = f['p99_gap_s']
    ms = (lambda v: '-' if v is None else f'{1000 * v:.1f} ms')
    print(f"planner LANDING tick gaps {f['ticks']}, late (gap > 1.5 periods) "
          f"{f['late_ticks']}, worst period error {ms(worst)}, 99th percentile gap {ms(p99)}")
    print('memory (RSS MB): process, start, end, max, slope MB/min (all, second half)')
    for name, m in f['memory'].items():
        s1, s2 = m['slope_mb_per_min'], m['slope_second_half_mb_per_min']
        print(f"  {name:18s} {m['rss_start_mb']:7.1f} {m['rss_end_mb']:7.1f} "
              f"{m['rss_max_mb']:7.1f}  {'-' if s1 is None else f'{s1:+.3f}'}  "
              f"{'-' if s2 is None else f'{s2:+.3f}'}  ({m['samples']} samples)")


def main(argv=None) -> int:
    """Run the soak; exit status 1 when a node process died or no landing succeeded."""
    p = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    p.add_argument('--minutes', type=float, default=10.0)
    p.add_argument('--scenario', default='ivb_impulse')
    p.add_argument('--sample', type=float, default=10.0, help='RSS sample period (s)')
    p.add_argument('--logs', default=str(ROOT / 'out' / 'soak'),
                   help='directory for the node logs')
    p.add_argument('--json', action='store_true', help='end with one JSON line')
    args = p.parse_args(argv)
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))   # clean up the node processes
    figures = soak(args.minutes, args.scenario, args.sample, Path(args.logs))
    _print(figures)
    if args.json:
        print(json.dumps(figures))
    return 1 if 'dead' in figures or figures['landings'] == 0 else 0


if __name__ == '__main__':
    sys.exit(main())
