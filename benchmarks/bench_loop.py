"""
Benchmark of the 100 Hz loop with the graph running, beside a bare rclpy floor.

Run: ``python benchmarks/bench_loop.py [--seconds 60] [--scenario ivb_impulse]``.
Prints figures and the issue's targets; asserts nothing.

Three processes on the system clock (real time, as on the companion computer):

* ``planner``: planner_node, its timer callback (``PlannerNode._tick``), its
  odometry handlers (run inside the tick since the odometry is taken there) and
  its setpoint publisher wrapped from here -- planner_node itself is not edited --
  to time every tick;
* ``sim``: dynamics_node + goal_tracker_node + a driver that starts a maneuver
  whenever the planner waits and, 1 s after each DONE, resets the world and
  starts again, so the planner lands all the time;
* ``bare``: a node whose 100 Hz timer only publishes a MultiDOFJointTrajectory
  (built by the same ``setpoint_to_msg``): the floor this machine and rclpy allow.

Figures, over the same ``--seconds`` window of CLOCK_MONOTONIC (system-wide):

* timer period error: (interval between consecutive callback starts) - period;
  median, p99 and max of its absolute value; ticks later than 1.5 periods;
* callback duration (median, p99), all ticks and LANDING ticks;
* latency from a ``vehicle/odometry`` message (its stamp, set by dynamics_node
  on the system clock just before publishing) to the end of the first planner
  tick that used it and published a setpoint;
* CPU share of one core of each process (user + system time / wall time);
* how late ticks were absorbed: the DMP's own time advanced by the real elapsed
  time (the largest difference between the two, over all LANDING ticks).
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import subprocess
import sys
import tempfile
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PERIOD_NS = 10_000_000            # 100 Hz
WARMUP = 8.0                      # s before the window: start-up, discovery, first start


def _cpu_seconds() -> float:
    t = os.times()
    return t.user + t.system


def _wait_until(t_mono: float) -> None:
    while time.monotonic() < t_mono:
        time.sleep(min(0.1, max(0.0, t_mono - time.monotonic())))


def _executor(kind: str):
    """Return a role's executor: rclpy.spin()'s SingleThreadedExecutor, or the EventsExecutor."""
    if kind == 'events':
        from rclpy.experimental import EventsExecutor
        return EventsExecutor()
    from rclpy.executors import SingleThreadedExecutor
    return SingleThreadedExecutor()


def _spin_window(executor, begin: float, end: float) -> tuple:
    """Spin until ``end`` (monotonic s); CPU seconds used between ``begin`` and ``end``."""
    cpu0 = None
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=0.05)
        if cpu0 is None and time.monotonic() >= begin:
            cpu0 = _cpu_seconds()
    return cpu0, _cpu_seconds()


# ---------------------------------------------------------------------------- roles

def role_planner(args) -> dict:
    import rclpy

    from dmp_otsa_ros.nodes import planner_node
    from dmp_otsa_ros.ros import cdr

    # (start mono ns, duration ns, state, DMP time before, after, thread CPU ns, node clock ns)
    ticks = []
    latencies = []      # ns, odometry stamp -> end of the first tick that used it
    odom = {'stamp': None, 'used': True}
    # (start mono ns, thread CPU ns, 1 if inside a tick else 0)
    inputs = {'vehicle/odometry': [], 'goal/odometry': []}
    in_tick = [0]
    cls = planner_node.PlannerNode
    tick, on_vehicle, on_goal = cls._tick, cls._on_vehicle, cls._on_goal

    def timed_tick(self):
        t0, c0 = time.monotonic_ns(), time.thread_time_ns()
        before = self.supervisor.planner.time
        published = self._published = []
        clock_ns = self.get_clock().now().nanoseconds     # what tick() reads next
        in_tick[0] = 1
        tick(self)
        in_tick[0] = 0
        t1 = time.monotonic_ns()
        if published and not odom['used']:
            latencies.append(published[0] - odom['stamp'])
            odom['used'] = True
        ticks.append((t0, t1 - t0, self.supervisor.state.value, before,
                      self.supervisor.planner.time, time.thread_time_ns() - c0, clock_ns))

    def stamped_vehicle(self, msg, *rest):
        t0, c0 = time.monotonic_ns(), time.thread_time_ns()
        on_vehicle(self, msg, *rest)
        sec, nanosec = cdr.Reader(msg).stamp()          # the planner takes the bytes
        odom['stamp'] = sec * 1_000_000_000 + nanosec
        odom['used'] = False
        inputs['vehicle/odometry'].append((t0, time.thread_time_ns() - c0, in_tick[0]))

    def timed_goal(self, msg, *rest):
        t0, c0 = time.monotonic_ns(), time.thread_time_ns()
        on_goal(self, msg, *rest)
        inputs['goal/odometry'].append((t0, time.thread_time_ns() - c0, in_tick[0]))

    cls._tick, cls._on_vehicle, cls._on_goal = timed_tick, stamped_vehicle, timed_goal
    rclpy.init()
    node = cls()
    pub = node._pub_setpoint
    publish = pub.publish

    def publish_and_note(msg):
        publish(msg)
        node._published.append(time.time_ns())

    pub.publish = publish_and_note
    executor = _executor(args.executor)
    executor.add_node(node)
    cpu0, cpu1 = _spin_window(executor, args.begin, args.end)
    node.destroy_node()
    rclpy.try_shutdown()
    return {'ticks': ticks, 'latencies': latencies, 'cpu': [cpu0, cpu1], 'inputs': inputs}


def role_bare(args) -> dict:
    import rclpy
    from rclpy.node import Node
    from trajectory_msgs.msg import MultiDOFJointTrajectory

    from dmp_otsa_ros.ros import qos
    from dmp_otsa_ros.ros.convert import setpoint_to_msg

    rclpy.init()
    node = Node('bare_timer')
    pub = node.create_publisher(MultiDOFJointTrajectory, 'bench/bare_setpoint',
                                qos.SETPOINT_QOS)
    ticks = []
    zero = (0.0, 0.0, 0.0)

    def callback():
        t0, c0 = time.monotonic_ns(), time.thread_time_ns()
        pub.publish(setpoint_to_msg(node.get_clock().now().to_msg(), zero, zero, zero, 0.0))
        ticks.append((t0, time.monotonic_ns() - t0, 'BARE', 0.0, 0.0,
                      time.thread_time_ns() - c0, 0))

    node.create_timer(PERIOD_NS * 1e-9, callback)
    executor = _executor(args.executor)
    executor.add_node(node)
    cpu0, cpu1 = _spin_window(executor, args.begin, args.end)
    node.destroy_node()
    rclpy.try_shutdown()
    return {'ticks': ticks, 'latencies': [], 'cpu': [cpu0, cpu1]}


def role_sim(args) -> dict:
    import rclpy
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from std_msgs.msg import String
    from std_srvs.srv import Trigger
    from trajectory_msgs.msg import MultiDOFJointTrajectory

    from dmp_otsa_ros.nodes.dynamics_node import DynamicsNode
    from dmp_otsa_ros.nodes.goal_tracker_node import GoalTrackerNode
    from dmp_otsa_ros.ros import qos

    rclpy.init()
    dyn = DynamicsNode(parameter_overrides=[Parameter('scenario', value=args.scenario)])
    tracker = GoalTrackerNode()
    driver = Node('bench_driver')
    start = driver.create_client(Trigger, 'planner/start')
    state = {'value': None, 'done_at': None, 'reset_at': None, 'maneuvers': 0}
    driver.create_subscription(MultiDOFJointTrajectory, 'bench/bare_setpoint', lambda m: None,
                               qos.SETPOINT_QOS)

    def on_state(msg):
        if msg.data == 'LANDING' and state['value'] != 'LANDING':
            state['maneuvers'] += 1
        if msg.data == state['value'] or (state['value'] in ('STARTING', 'RESET')
                                          and msg.data in ('DONE', 'ABORTED', 'WAITING')):
            return                               # the 1 Hz repeat, or a stale DONE
        state['value'] = msg.data
        if msg.data in ('DONE', 'ABORTED'):
            state['done_at'] = time.monotonic()

    driver.create_subscription(String, 'planner/state', on_state, qos.STATE_SUB_QOS)

    def answered(future):
        response = future.result()
        if response is not None and not response.success and state['value'] == 'STARTING':
            state.update(value='RESET', reset_at=time.monotonic())     # try again

    def call_start():
        state['value'] = 'STARTING'
        start.call_async(Trigger.Request()).add_done_callback(answered)

    def drive():
        now, s = time.monotonic(), state['value']
        if s == 'WAITING' and start.service_is_ready():
            call_start()
        elif s in ('DONE', 'ABORTED') and state['done_at'] and now - state['done_at'] > 1.0:
            dyn.reset()                          # back to the hover start
            state.update(done_at=None, reset_at=now, value='RESET')
        elif s == 'RESET' and now - state['reset_at'] > 0.3:   # fresh odometry first
            call_start()

    driver.create_timer(0.05, drive)
    executor = _executor(args.executor)
    for node in (dyn, tracker, driver):
        executor.add_node(node)
    cpu0, cpu1 = _spin_window(executor, args.begin, args.end)
    for node in (dyn, tracker, driver):
        node.destroy_node()
    rclpy.try_shutdown()
    return {'ticks': [], 'latencies': [], 'cpu': [cpu0, cpu1], 'maneuvers': state['maneuvers']}


ROLES = {'planner': role_planner, 'bare': role_bare, 'sim': role_sim}


# -------------------------------------------------------------------------- figures

def timer_figures(ticks, begin_ns: int, end_ns: int) -> dict:
    t = np.array([row[0] for row in ticks if begin_ns <= row[0] <= end_ns], dtype=np.int64)
    dur = np.array([row[1] for row in ticks if begin_ns <= row[0] <= end_ns]) / 1e3
    cpu = np.array([row[5] for row in ticks if begin_ns <= row[0] <= end_ns]) / 1e3
    err = np.abs(np.diff(t) - PERIOD_NS) / 1e3
    late = int(np.sum(np.diff(t) > 1.5 * PERIOD_NS))
    landing = np.array([row[1] for row in ticks if begin_ns <= row[0] <= end_ns
                        and row[2] == 'LANDING']) / 1e3
    landing_cpu = np.array([row[5] for row in ticks if begin_ns <= row[0] <= end_ns
                            and row[2] == 'LANDING']) / 1e3
    out = {'ticks': int(len(t)), 'err_median_us': float(np.median(err)),
           'err_p99_us': float(np.percentile(err, 99)), 'err_max_us': float(np.max(err)),
           'late': late, 'late_worst_ms': float(np.max(np.diff(t)) / 1e6),
           'cb_median_us': float(np.median(dur)), 'cb_p99_us': float(np.percentile(dur, 99)),
           'cpu_median_us': float(np.median(cpu)), 'cpu_p99_us': float(np.percentile(cpu, 99))}
    if len(landing):
        out.update(cb_landing_median_us=float(np.median(landing)),
                   cb_landing_p99_us=float(np.percentile(landing, 99)),
                   cpu_landing_median_us=float(np.median(landing_cpu)),
                   cpu_landing_p99_us=float(np.percentile(landing_cpu, 99)),
                   landing_ticks=int(len(landing)))
    # late ticks absorbed: in a LANDING tick after a late one, the DMP advanced by the
    # real gap (the node clock's elapsed time, read just before each tick)
    rows = [r for r in ticks if begin_ns <= r[0] <= end_ns]
    absorbed = [((b[6] - a[6]) * 1e-9, b[4] - b[3]) for a, b in zip(rows, rows[1:])
                if b[2] == 'LANDING' and a[2] == 'LANDING' and b[0] - a[0] > 1.5 * PERIOD_NS]
    if absorbed:
        out['absorbed'] = absorbed
    out['cpu_sum_s'] = float(np.sum(cpu) / 1e6)
    return out


def _input_cpu(rows, begin_ns, end_ns, nested: int) -> float:
    """CPU s of the odometry handlers in the window, inside ticks (nested 1) or not (0)."""
    return float(sum(row[1] for row in rows if begin_ns <= row[0] <= end_ns
                     and (row[2] if len(row) > 2 else 0) == nested) / 1e9)


def _machine() -> str:
    model = platform.processor() or 'unknown CPU'
    try:
        with open('/proc/cpuinfo', encoding='utf-8') as f:
            model = next(line.split(':', 1)[1].strip() for line in f
                         if line.startswith('model name'))
    except (OSError, StopIteration):
        pass
    return f'{model}, {os.cpu_count()} cores, {platform.system()} {platform.release()}'


def _load() -> str:
    try:
        with open('/proc/loadavg', encoding='utf-8') as f:
            return ' '.join(f.read().split()[:3])
    except OSError:
        return '?'


def report(results: dict, seconds: float, load0: str, load1: str, executor: str) -> None:
    p = timer_figures(results['planner']['ticks'], *results['window'])
    b = timer_figures(results['bare']['ticks'], *results['window'])
    cpu = {k: (v['cpu'][1] - v['cpu'][0]) / seconds * 100.0 for k, v in results.items()
           if k != 'window' and v['cpu'][0] is not None}
    lat = np.array([x for x in results['planner']['latencies']]) / 1e6
    per_min = 60.0 / seconds
    print(f'bench_loop: {datetime.date.today().isoformat()}, {seconds:g} s window, '
          f'{_machine()}')
    print(f'  Python {platform.python_version()}, RMW '
          f"{os.environ.get('RMW_IMPLEMENTATION', 'default (rmw_fastrtps_cpp)')}, "
          f'{executor} executor, load average {load0} before, {load1} after; '
          f"{results['sim'].get('maneuvers', 0)} maneuvers started")
    rows = [
        ('timer period error median', f"{p['err_median_us']:.0f} us",
         f"{b['err_median_us']:.0f} us", ''),
        ('timer period error p99', f"{p['err_p99_us']:.0f} us", f"{b['err_p99_us']:.0f} us",
         f"<= 1.2 x bare = {1.2 * b['err_p99_us']:.0f} us"),
        ('timer period error max', f"{p['err_max_us'] / 1e3:.1f} ms",
         f"{b['err_max_us'] / 1e3:.1f} ms", ''),
        ('ticks later than 1.5 periods', f"{p['late']} ({p['late'] * per_min:.1f}/min)",
         f"{b['late']} ({b['late'] * per_min:.1f}/min)", '<= bare'),
        ('callback duration median', f"{p['cb_median_us']:.0f} us", f"{b['cb_median_us']:.0f} us",
         '<= 200 us'),
        ('callback duration p99', f"{p['cb_p99_us']:.0f} us", f"{b['cb_p99_us']:.0f} us",
         '<= 1000 us'),
        ('  LANDING ticks only: median', f"{p.get('cb_landing_median_us', float('nan')):.0f} us",
         '', '<= 200 us'),
        ('  LANDING ticks only: p99', f"{p.get('cb_landing_p99_us', float('nan')):.0f} us", '',
         '<= 1000 us'),
        ('callback thread CPU time median', f"{p['cpu_median_us']:.0f} us",
         f"{b['cpu_median_us']:.0f} us", ''),
        ('callback thread CPU time p99', f"{p['cpu_p99_us']:.0f} us", f"{b['cpu_p99_us']:.0f} us",
         ''),
        ('  LANDING ticks only: median', f"{p.get('cpu_landing_median_us', float('nan')):.0f} us",
         '', ''),
        ('CPU share of one core', f"{cpu.get('planner', float('nan')):.1f} %",
         f"{cpu.get('bare', float('nan')):.1f} %", '<= 10 %'),
    ]
    print(f"  {'':34s} {'planner_node':>18s} {'bare node':>14s}   target")
    for name, a, c, target in rows:
        print(f'  {name:34s} {a:>18s} {c:>14s}   {target}')
    if len(lat):
        print(f'  odometry -> setpoint latency: median {np.median(lat):.2f} ms, p99 '
              f'{np.percentile(lat, 99):.2f} ms, max {np.max(lat):.2f} ms ({len(lat)} samples)')
    print(f"  ticks: planner {p['ticks']} ({p.get('landing_ticks', 0)} LANDING), bare "
          f"{b['ticks']}; worst interval planner {p['late_worst_ms']:.1f} ms, bare "
          f"{b['late_worst_ms']:.1f} ms")
    if 'absorbed' in p:
        gaps = np.array(p['absorbed'])
        worst = int(np.argmax(gaps[:, 0]))
        miss = np.abs(gaps[:, 1] - gaps[:, 0]) * 1e6
        print(f'  late LANDING ticks: {len(gaps)}; each stepped the DMP by the real gap: '
              f'|DMP dt - gap| median {np.median(miss):.0f} us, max {np.max(miss):.0f} us; '
              f'worst gap {1e3 * gaps[worst, 0]:.1f} ms -> DMP dt {1e3 * gaps[worst, 1]:.1f} ms')
    window = results['window']
    inputs = results['planner'].get('inputs', {})
    shares = {name: _input_cpu(rows, *window, 0) / seconds * 100.0
              for name, rows in inputs.items()}
    inside = {name: _input_cpu(rows, *window, 1) / seconds * 100.0
              for name, rows in inputs.items()}
    tick_share = p['cpu_sum_s'] / seconds * 100.0
    rest = cpu.get('planner', float('nan')) - tick_share - sum(shares.values())
    parts = ' + '.join(f'{k} callbacks {v:.1f} %' for k, v in shares.items())
    held = ', '.join(f'{k} {v:.1f} %' for k, v in inside.items())
    print(f"  planner process CPU {cpu.get('planner', float('nan')):.1f} % = timer callbacks "
          f'{tick_share:.1f} % (odometry taken in the tick: {held}) + {parts} + executor, DDS '
          f'and the rest {rest:.1f} %')
    print(f"  sim process (dynamics_node + goal_tracker_node): {cpu.get('sim', float('nan')):.1f}"
          ' % of one core')
    verdicts = {
        'callback median <= 200 us': p.get('cb_landing_median_us', p['cb_median_us']) <= 200.0,
        'callback p99 <= 1 ms': p.get('cb_landing_p99_us', p['cb_p99_us']) <= 1000.0,
        'period error p99 <= 1.2 x bare': p['err_p99_us'] <= 1.2 * b['err_p99_us'],
        'CPU <= 10 % of a core': cpu.get('planner', 100.0) <= 10.0,
        'late ticks <= bare': p['late'] <= b['late'],
    }
    print('  targets: ' + '; '.join(f"{k}: {'met' if v else 'NOT met'}"
                                    for k, v in verdicts.items()))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.strip().split('\n')[0])
    parser.add_argument('--seconds', type=float, default=60.0, help='measured window (s)')
    parser.add_argument('--scenario', default='ivb_impulse',
                        help='scenario of dynamics_node (a stationary pad lands repeatably)')
    parser.add_argument('--executor', choices=('single', 'events'), default='single',
                        help="every process's executor: 'single' (rclpy.spin's, what the "
                        "nodes' main() use) or 'events' (rclpy.experimental.EventsExecutor)")
    parser.add_argument('--role', choices=sorted(ROLES), help=argparse.SUPPRESS)
    parser.add_argument('--begin', type=float, help=argparse.SUPPRESS)
    parser.add_argument('--end', type=float, help=argparse.SUPPRESS)
    parser.add_argument('--result', help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    os.environ.setdefault('ROS_DOMAIN_ID', str(1 + os.getpid() % 100))
    if args.role:
        out = ROLES[args.role](args)
        with open(args.result, 'w', encoding='utf-8') as f:
            json.dump(out, f)
        return 0
    env = dict(os.environ)
    env['PYTHONPATH'] = os.pathsep.join([ROOT] + [p for p in [env.get('PYTHONPATH')] if p])
    begin = time.monotonic() + WARMUP
    end = begin + args.seconds
    load0 = _load()
    print(f'bench_loop: warming up {WARMUP:g} s, then measuring {args.seconds:g} s '
          f"(ROS_DOMAIN_ID {env['ROS_DOMAIN_ID']}) ...", flush=True)
    with tempfile.TemporaryDirectory() as tmp:
        procs = {}
        for role in ('sim', 'planner', 'bare'):
            path = os.path.join(tmp, role + '.json')
            procs[role] = (subprocess.Popen(
                [sys.executable, os.path.abspath(__file__), '--role', role, '--begin',
                 repr(begin), '--end', repr(end), '--scenario', args.scenario, '--result',
                 path, '--executor', args.executor], env=env, stdout=subprocess.DEVNULL,
                stderr=subprocess.PIPE), path)
        results = {}
        failed = False
        for role, (proc, path) in procs.items():
            try:
                _, err = proc.communicate(timeout=end - time.monotonic() + 30.0)
            except subprocess.TimeoutExpired:
                proc.kill()
                _, err = proc.communicate()
            if proc.returncode != 0 or not os.path.exists(path):
                failed = True
                print(f'bench_loop: the {role} process failed ({proc.returncode}):\n'
                      + err.decode(errors='replace')[-2000:], file=sys.stderr)
                continue
            with open(path, encoding='utf-8') as f:
                results[role] = json.load(f)
    if failed:
        return 1
    results['window'] = (int(begin * 1e9), int(end * 1e9))
    report(results, args.seconds, load0, _load(), args.executor)
    return 0


if __name__ == '__main__':
    sys.exit(main())
