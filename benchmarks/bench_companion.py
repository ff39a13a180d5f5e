"""
What the companion computer pays: the graph as a user runs it, against a bare 100 Hz node.

Run: ``python benchmarks/bench_companion.py [--seconds 30] [--executor single|events]
[--graph processes|companion|both] [--cap 0.333]``. Prints figures; asserts nothing.

Each phase starts, on the system clock and a ROS domain of its own:

* the stand-ins for the outside world (never capped, not counted): the fake
  ArduCopter of test/mavlink/fake_ardupilot.py on a UDP port of 127.0.0.1, hovering
  in GUIDED and streaming LOCAL_POSITION_NED and ATTITUDE_QUATERNION at the 50 Hz
  the bridge asks for; a mocap process publishing the pad's ``goal/pose`` at 100 Hz
  that also drives the planner (``planner/start`` when WAITING, again 1 s after
  DONE, so it lands all the time; the pad is 0.5 m up, so the vehicle never
  touches down and the autopilot never disarms);
* the graph, by the user's own entry points (each node's ``main()``, the installed
  config files, ``--executor``): ``processes``: mavlink_bridge_node, planner_node,
  goal_tracker_node, three processes; ``companion``: the one-process executable;
* the floor: a bare node whose 100 Hz timer only publishes a setpoint message
  (the same ``setpoint_to_msg``) to a subscriber in the mocap process, run by the
  same ``run_node`` and executor.

The planner's and the bare node's timer callbacks are timed by a wrapper that only
appends the callback's start time (CLOCK_MONOTONIC, system-wide) to a list. CPU of
each process is read from /proc/<pid>/stat over the window. ``--cap F`` puts the
graph's processes together in one cgroup (v1 ``cpu.cfs_quota_us``, or v2 ``cpu.max``)
limited to F of one core and the bare node in another with the same limit.
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import signal
import subprocess
import sys
import tempfile
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PERIOD_NS = 10_000_000
WARMUP = 10.0                         # s: start-up, discovery, link up, first maneuver
PAD = (0.8, -0.6, 0.5)                # ENU m: in the air, so the vehicle never lands
CONFIGS = ('planner.yaml', 'tracker.yaml', 'bridge.yaml')
GRAPHS = {'processes': ('mavlink_bridge_node', 'planner_node', 'goal_tracker_node'),
          'companion': ('companion',)}
CLK_TCK = os.sysconf('SC_CLK_TCK')


# ---------------------------------------------------------------------------- roles

def _record_ticks(cls, name: str, ticks: list) -> None:
    """Wrap ``cls.<name>`` to note the start (monotonic ns) of every call."""
    original = getattr(cls, name)

    def timed(self, *args):
        ticks.append(time.monotonic_ns())
        return original(self, *args)
    setattr(cls, name, timed)


def role_node(args, rest) -> int:
    """Run one executable's ``main()`` (the user's code path); write its planner ticks."""
    import importlib

    from dmp_otsa_ros.nodes import planner_node
    ticks = []
    _record_ticks(planner_node.PlannerNode, '_tick', ticks)
    module = importlib.import_module(f'dmp_otsa_ros.nodes.{args.module}')
    out = os.environ.get('BENCH_CPROFILE')
    if out:                 # --cprofile: the whole run under cProfile (slower: relative only)
        import cProfile
        profiler = cProfile.Profile(time.thread_time)     # CPU of this (the executor) thread
        status = profiler.runcall(module.main, [args.module] + rest)
        profiler.dump_stats(os.path.join(out, f'{args.module}.prof'))
    else:
        status = module.main([args.module] + rest)
    with open(args.result, 'w', encoding='utf-8') as f:
        json.dump({'ticks': ticks, 'status': status}, f)
    return status


def role_bare(args, rest) -> int:
    """Run the floor: a 100 Hz timer publishing a setpoint message, under run_node."""
    from rclpy.node import Node
    from trajectory_msgs.msg import MultiDOFJointTrajectory

    from dmp_otsa_ros.ros import qos
    from dmp_otsa_ros.ros.convert import setpoint_to_msg
    from dmp_otsa_ros.ros.spin import run_node
    ticks = []
    zero = (0.0, 0.0, 0.0)

    def factory():
        node = Node('bare_timer')
        pub = node.create_publisher(MultiDOFJointTrajectory, 'bench/bare_setpoint',
                                    qos.SETPOINT_QOS)

        def callback():
            ticks.append(time.monotonic_ns())
            pub.publish(setpoint_to_msg(node.get_clock().now().to_msg(), zero, zero, zero,
                                        0.0))
        node.create_timer(PERIOD_NS * 1e-9, callback)
        return node

    status = run_node(factory, 'bare_timer', ['bare'] + rest)
    with open(args.result, 'w', encoding='utf-8') as f:
        json.dump({'ticks': ticks, 'status': status}, f)
    return status


def role_autopilot(args, rest) -> int:
    """Run the fake ArduCopter hovering in GUIDED; print its UDP port; stop on SIGTERM."""
    sys.path.insert(0, os.path.join(ROOT, 'test', 'mavlink'))
    from fake_ardupilot import FakeArduCopter
    peer = FakeArduCopter()
    peer.hover_guided((0.0, 0.0, 1.5))
    print(peer.port, flush=True)
    stop = []
    signal.signal(signal.SIGTERM, lambda *a: stop.append(1))
    while not stop:
        time.sleep(0.1)
        with peer.lock:                       # an endless hover: never disarm
            peer.armed, peer._disarm_timer_start = True, None
    peer.close()
    with open(args.result, 'w', encoding='utf-8') as f:
        json.dump({'setpoints': len(peer.setpoints), 'rejected': len(peer.rejected)}, f)
    return 0


def role_mocap(args, rest) -> int:
    """goal/pose at 100 Hz; starts the maneuver when WAITING and again 1 s after DONE."""
    import rclpy
    from geometry_msgs.msg import PoseStamped
    from rclpy.node import Node
    from std_msgs.msg import String
    from std_srvs.srv import Trigger
    from trajectory_msgs.msg import MultiDOFJointTrajectory

    from dmp_otsa_ros.ros import qos
    from dmp_otsa_ros.ros.convert import pose_to_msg
    rclpy.init()
    node = Node('bench_mocap')
    pub = node.create_publisher(PoseStamped, 'goal/pose', qos.SENSOR_QOS)
    node.create_timer(0.01, lambda: pub.publish(pose_to_msg(node.get_clock().now(), PAD)))
    start = node.create_client(Trigger, 'planner/start')
    seen = {'state': None, 'since': time.monotonic(), 'maneuvers': 0, 'pending': False,
            'states': []}

    def on_state(msg):
        if msg.data != seen['state']:
            seen.update(state=msg.data, since=time.monotonic())
            seen['states'].append(msg.data)
            if msg.data == 'LANDING':
                seen['maneuvers'] += 1

    node.create_subscription(String, 'planner/state', on_state, qos.STATE_SUB_QOS)
    # the floor's setpoints go to a subscriber too, as the planner's go to the bridge
    node.create_subscription(MultiDOFJointTrajectory, 'bench/bare_setpoint', lambda m: None,
                             qos.SETPOINT_QOS)

    def answered(future):
        seen['pending'] = False

    def drive():
        s, age = seen['state'], time.monotonic() - seen['since']
        if seen['pending'] or not start.service_is_ready():
            return
        if s == 'WAITING' or (s in ('DONE', 'ABORTED') and age > 1.0):
            seen['pending'] = True
            seen['since'] = time.monotonic()
            start.call_async(Trigger.Request()).add_done_callback(answered)

    node.create_timer(0.1, drive)
    try:
        rclpy.spin(node)
    except BaseException:       # SIGINT / external shutdown: write what was seen
        pass
    with open(args.result, 'w', encoding='utf-8') as f:
        json.dump({'maneuvers': seen['maneuvers'], 'states': seen['states'][:50]}, f)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


ROLES = {'node': role_node, 'bare': role_bare, 'autopilot': role_autopilot,
         'mocap': role_mocap}


# ---------------------------------------------------------------------- cgroups, /proc

class CpuCap:
    """A cgroup limiting its processes to ``fraction`` of one core (v1 cpu or v2)."""

    def __init__(self, name: str, fraction: float):
        v1, v2 = '/sys/fs/cgroup/cpu', '/sys/fs/cgroup'
        period = 100_000
        quota = int(round(fraction * period))
        if os.path.exists(os.path.join(v1, 'cpu.cfs_quota_us')):
            self.path = os.path.join(v1, name)
            os.makedirs(self.path, exist_ok=True)
            self._write('cpu.cfs_period_us', str(period))
            self._write('cpu.cfs_quota_us', str(quota))
        elif os.path.exists(os.path.join(v2, 'cgroup.controllers')):
            self.path = os.path.join(v2, name)
            os.makedirs(self.path, exist_ok=True)
            self._write('cpu.max', f'{quota} {period}')
        else:
            raise RuntimeError('no writable cgroup cpu controller here')

    def _write(self, name: str, text: str) -> None:
        with open(os.path.join(self.path, name), 'w', encoding='utf-8') as f:
            f.write(text)

    def add(self, pid: int) -> None:
        self._write('cgroup.procs', str(pid))

    def throttled(self) -> dict:
        with open(os.path.join(self.path, 'cpu.stat'), encoding='utf-8') as f:
            return dict((k, int(v)) for k, v in (line.split() for line in f))

    def remove(self) -> None:
        try:
            os.rmdir(self.path)
        except OSError:
            pass


def proc_cpu(pid: int) -> float:
    """User + system CPU seconds of process ``pid`` (all its threads)."""
    with open(f'/proc/{pid}/stat', encoding='utf-8') as f:
        fields = f.read().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / CLK_TCK


def proc_wakeups(pid: int) -> int:
    """Voluntary context switches of all threads of ``pid`` (each a sleep ended by a wake-up)."""
    total = 0
    for tid in os.listdir(f'/proc/{pid}/task'):
        try:
            with open(f'/proc/{pid}/task/{tid}/status', encoding='utf-8') as f:
                for line in f:
                    if line.startswith('voluntary_ctxt_switches'):
                        total += int(line.split()[1])
        except OSError:                 # a thread that ended meanwhile
            pass
    return total


def _py_spy() -> str:
    near = os.path.join(os.path.dirname(sys.executable), 'py-spy')
    return near if os.path.exists(near) else 'py-spy'


def _load() -> str:
    with open('/proc/loadavg', encoding='utf-8') as f:
        return ' '.join(f.read().split()[:3])


def _machine() -> str:
    model = 'unknown CPU'
    with open('/proc/cpuinfo', encoding='utf-8') as f:
        for line in f:
            if line.startswith('model name'):
                model = line.split(':', 1)[1].strip()
                break
    return f'{model}, {os.cpu_count()} cores'


# -------------------------------------------------------------------------- a phase

def timer_figures(ticks, begin_ns: int, end_ns: int) -> dict:
    """Period error (|interval - 10 ms|) median / p99 / max and late ticks (> 1.5 periods)."""
    t = np.array([x for x in ticks if begin_ns <= x <= end_ns], dtype=np.int64)
    if len(t) < 3:
        return {'ticks': int(len(t))}
    d = np.diff(t)
    err = np.abs(d - PERIOD_NS) / 1e3
    return {'ticks': int(len(t)), 'err_median_us': float(np.median(err)),
            'err_p99_us': float(np.percentile(err, 99)), 'err_max_ms': float(err.max() / 1e3),
            'late': int(np.sum(d > 1.5 * PERIOD_NS))}


def run_phase(graph: str, executor: str, seconds: float, cap: float | None,
              tmp: str, profile: str | None = None, code: str = ROOT,
              cprofile: str | None = None) -> dict:
    """Run one graph beside the bare node (the package imported from ``code``)."""
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               ROS_DOMAIN_ID=str(5 + (os.getpid() + int(time.time())) % 85))
    if cprofile:
        env['BENCH_CPROFILE'] = os.path.abspath(cprofile)
    env['PYTHONPATH'] = os.pathsep.join([code] + [p for p in [env.get('PYTHONPATH')] if p])
    me = [sys.executable, os.path.abspath(__file__)]
    tag = f'{graph}-{executor}-{"cap" if cap else "free"}-{len(os.listdir(tmp))}'

    def spawn(role, result, *extra, stdout=subprocess.DEVNULL):
        return subprocess.Popen(me + ['--role', role, '--result', result, *extra], env=env,
                                stdout=stdout, stderr=open(result + '.log', 'w'))

    out = {}
    auto = spawn('autopilot', os.path.join(tmp, f'{tag}-autopilot.json'),
                 stdout=subprocess.PIPE)
    port = int(auto.stdout.readline())
    site = os.path.join(tmp, f'{tag}-site.yaml')
    with open(site, 'w', encoding='utf-8') as f:
        f.write(f'mavlink_bridge_node:\n  ros__parameters:\n'
                f'    fcu_url: "udpout:127.0.0.1:{port}"\n    on_done: "none"\n'
                f'    setpoint_timeout: 1.0\n')
    ros_args = ['--executor', executor, '--ros-args']
    for name in CONFIGS:
        ros_args += ['--params-file', os.path.join(ROOT, 'config', name)]
    ros_args += ['--params-file', site]
    caps = {}
    if cap:
        caps = {'graph': CpuCap(f'bench_graph_{os.getpid()}', cap),
                'bare': CpuCap(f'bench_bare_{os.getpid()}', cap)}
    procs = {}
    for module in GRAPHS[graph]:
        procs[module] = spawn('node', os.path.join(tmp, f'{tag}-{module}.json'), '--module',
                              module, '--', *ros_args)
        if cap:
            caps['graph'].add(procs[module].pid)
    procs['bare'] = spawn('bare', os.path.join(tmp, f'{tag}-bare.json'), '--', '--executor',
                          executor)
    if cap:
        caps['bare'].add(procs['bare'].pid)
    mocap = spawn('mocap', os.path.join(tmp, f'{tag}-mocap.json'))
    time.sleep(WARMUP)
    load0 = _load()
    begin = time.monotonic_ns()
    cpu0 = {k: proc_cpu(p.pid) for k, p in procs.items()}
    wake0 = {k: proc_wakeups(p.pid) for k, p in procs.items()}
    thr0 = {k: c.throttled() for k, c in caps.items()}
    spies = []
    if profile:
        for k, p in procs.items():
            spies.append(subprocess.Popen(
                [_py_spy(), 'record', '--nonblocking', '-r', '200', '-d', str(int(seconds)),
                 '-f', 'raw', '-o', os.path.join(profile, f'{tag}-{k}.txt'), '-p',
                 str(p.pid)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
    time.sleep(seconds)
    end = time.monotonic_ns()
    cpu1 = {k: proc_cpu(p.pid) for k, p in procs.items()}
    wake1 = {k: proc_wakeups(p.pid) for k, p in procs.items()}
    thr1 = {k: c.throttled() for k, c in caps.items()}
    load1 = _load()
    for spy in spies:
        spy.wait(timeout=60)
    for p in list(procs.values()) + [mocap]:
        p.send_signal(signal.SIGINT)
    auto.send_signal(signal.SIGTERM)
    for k, p in list(procs.items()) + [('mocap', mocap), ('autopilot', auto)]:
        try:
            p.wait(timeout=30)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()
    wall = (end - begin) / 1e9
    out = {'graph': graph, 'executor': executor, 'cap': cap, 'load': [load0, load1],
           'code': code,
           'seconds': wall, 'cpu': {k: (cpu1[k] - cpu0[k]) / wall * 100.0 for k in procs},
           'wakeups': {k: (wake1[k] - wake0[k]) / wall for k in procs}}
    results = {}
    for k in list(procs) + ['mocap', 'autopilot']:
        path = os.path.join(tmp, f'{tag}-{k}.json')
        try:
            with open(path, encoding='utf-8') as f:
                results[k] = json.load(f)
        except (OSError, ValueError):
            with open(path + '.log', encoding='utf-8', errors='replace') as f:
                results[k] = {'error': f.read()[-2000:]}
    planner = 'planner_node' if graph == 'processes' else 'companion'
    out['planner'] = timer_figures(results[planner].get('ticks', []), begin, end)
    out['bare'] = timer_figures(results['bare'].get('ticks', []), begin, end)
    out['maneuvers'] = results['mocap'].get('maneuvers')
    out['autopilot'] = results['autopilot']
    out['errors'] = {k: v['error'] for k, v in results.items() if 'error' in v}
    if caps:
        out['throttled'] = {k: thr1[k].get('nr_throttled', 0) - thr0[k].get('nr_throttled', 0)
                            for k in caps}
        for c in caps.values():
            c.remove()
    return out


def print_phase(r: dict) -> None:
    """Print one phase's figures, each beside the bare node's and as a ratio."""
    cpu, p, b = r['cpu'], r['planner'], r['bare']
    graph_cpu = sum(v for k, v in cpu.items() if k != 'bare')
    planner_cpu = cpu.get('planner_node', cpu.get('companion'))
    cap = f", capped to {r['cap']:.3g} core (graph, bare each)" if r['cap'] else ''
    code = '' if r['code'] == ROOT else f", package from {r['code']}"
    print(f"\n== {r['graph']}, {r['executor']} executor{cap}{code}: {r['seconds']:.0f} s, load "
          f"{r['load'][0]} -> {r['load'][1]}, {r['maneuvers']} maneuvers, autopilot took "
          f"{r['autopilot'].get('setpoints')} setpoints ({r['autopilot'].get('rejected')} "
          'rejected)')
    wake = r.get('wakeups', {})
    for k, v in cpu.items():
        print(f'  CPU {k:22s} {v:6.1f} % of a core  ({v / cpu["bare"]:.2f} x bare), '
              f'{wake.get(k, float("nan")):5.0f} thread wake-ups/s')
    if r['graph'] == 'processes':
        print(f'  CPU whole graph              {graph_cpu:6.1f} %  ({graph_cpu / cpu["bare"]:.2f}'
              ' x bare; target <= 3)')
    print(f'  planner process / bare: {planner_cpu / cpu["bare"]:.2f} (target <= 1.5, '
          'for the companion process: all three nodes)')
    if 'err_p99_us' in p and 'err_p99_us' in b:
        print(f"  period error p99 planner {p['err_p99_us']:.0f} us, bare {b['err_p99_us']:.0f}"
              f" us: {p['err_p99_us'] / b['err_p99_us']:.2f} x (target <= 1.2); median "
              f"{p['err_median_us']:.0f} / {b['err_median_us']:.0f} us; max "
              f"{p['err_max_ms']:.1f} / {b['err_max_ms']:.1f} ms")
        print(f"  late ticks (> 15 ms) planner {p['late']}, bare {b['late']} (target <= bare); "
              f"ticks {p['ticks']} / {b['ticks']}")
    else:
        print(f'  too few ticks: planner {p}, bare {b}')
    if r.get('throttled'):
        print(f"  cgroup periods throttled: {r['throttled']}")
    for k, e in r['errors'].items():
        print(f'  {k} FAILED: {e}')


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.strip().split('\n')[0])
    parser.add_argument('--seconds', type=float, default=30.0, help='window of each phase')
    parser.add_argument('--executor', nargs='+', default=['single'],
                        choices=('single', 'events', 'multi'))
    parser.add_argument('--graph', choices=('processes', 'companion', 'both'), default='both')
    parser.add_argument('--cap', type=float, nargs='*', default=None,
                        help='also run each phase with the graph and the bare node capped to '
                        'this fraction of one core (no value: 1/3)')
    parser.add_argument('--json', help='write all figures to this file')
    parser.add_argument('--before', metavar='DIR', help='run every phase twice, back to '
                        'back: first with the package of another checkout (e.g. main), then '
                        'with this one')
    parser.add_argument('--py-spy', dest='profile', help='py-spy record each process into '
                        'this directory during the window (raw folded stacks)')
    parser.add_argument('--cprofile', help='run each node process under cProfile and write '
                        '<module>.prof into this directory (it slows them: relative figures)')
    parser.add_argument('--role', choices=sorted(ROLES), help=argparse.SUPPRESS)
    parser.add_argument('--module', help=argparse.SUPPRESS)
    parser.add_argument('--result', help=argparse.SUPPRESS)
    argv = list(sys.argv[1:] if argv is None else argv)
    rest = []
    if '--' in argv:
        rest = argv[argv.index('--') + 1:]
        argv = argv[:argv.index('--')]
    args = parser.parse_args(argv)
    if args.role:
        return ROLES[args.role](args, rest) or 0
    caps = [None]
    if args.cap is not None:
        caps += args.cap or [1.0 / 3.0]
    graphs = ('processes', 'companion') if args.graph == 'both' else (args.graph,)
    print(f'bench_companion: {datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M} '
          f'UTC, {_machine()}, Python {sys.version.split()[0]}, '
          f"RMW {os.environ.get('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp (default)')}")
    for directory in (args.profile, args.cprofile):
        if directory:
            os.makedirs(directory, exist_ok=True)
    runs = []
    with tempfile.TemporaryDirectory() as tmp:
        for cap in caps:
            for executor in args.executor:
                for graph in graphs:
                    for code in ([os.path.abspath(args.before)] if args.before else []) + [ROOT]:
                        mine = code == ROOT
                        r = run_phase(graph, executor, args.seconds, cap, tmp,
                                      args.profile if mine else None, code,
                                      args.cprofile if mine else None)
                        print_phase(r)
                        runs.append(r)
    if args.json:
        with open(args.json, 'w', encoding='utf-8') as f:
            json.dump(runs, f, indent=1)
    return 0


if __name__ == '__main__':
    sys.exit(main())
