"""
landing_sim: the whole graph on the simulated airframe, one scenario, a result.

::

    landing_sim [--autopilot sim|sitl] [--scenario NAME|PATH] [--mode otsa|noa|robust]
                [--out DIR] [--json] [--realtime | --speed K] [--timeout S] [--seed N]
                [--namespace NS] [--executor single|events] [--on-done land|disarm|none]
                [--no-mcap] [--quiet]

runs ``planner_node``, ``goal_tracker_node`` and ``dynamics_node`` (and a topic
log) in one process on one executor (:mod:`dmp_otsa_ros.graph.sim_graph` says why),
on a scenario of ``config/scenarios/`` -- by default ``ivc_moving_goal``, the
paper's moving pad with a push (Section IV-C). It starts the maneuver the way
the scenario says, prints one progress line per simulated second, the outcome,
and writes to ``--out`` (default ``out/landing_sim``):

* ``landing_sim.png`` -- 3-D path with the pad path and the setpoints; position,
  phase s and tau over time, pushes shaded;
* ``topics/<topic>.csv`` -- every message of every topic (``t_rx`` = arrival time
  on the simulated clock, then the message's fields; ENU, SI);
* ``truth.csv`` -- the simulator's ground truth every tick;
* ``result.json`` -- the result object;
* ``run.mcap`` -- every message of every topic as it went over DDS (CDR with the
  ROS 2 message definitions: ``ros2 bag info``, Foxglove, PlotJuggler and the
  ``mcap`` CLI open it), from :class:`dmp_otsa_ros.ros.recorder.FlightRecorder`;
  ``--no-mcap`` skips it (recording every message costs wall time: about a third
  more for a simulated run on a loaded 2-core machine).

``--autopilot sitl`` flies the same graph on a real ArduPilot instead of the
simulated airframe: an ``arducopter`` SITL process (``$ARDUPILOT_SITL``, else
``arducopter`` on PATH; see :mod:`dmp_otsa_ros.sitl`) with ``mavlink_bridge_node``
in place of ``dynamics_node``, in real time, through take-off, the maneuver and the
``on_done`` landing (:class:`dmp_otsa_ros.sitl.graph.SitlGraph`). It flies the
scenarios with a stationary pad on the ground (the IV-B and V-D ones).

``--json`` ends the output with that object on one line. Exit status 0 when the
run finished (landed or not: see ``"landed"``), 1 on an error (bad scenario,
bad arguments, a node refusing its parameters), 2 when ``--timeout`` (wall
seconds) ran out first.

DDS stays on this machine: unless already set, ``ROS_AUTOMATIC_DISCOVERY_RANGE``
is set to ``LOCALHOST`` and ``ROS_DOMAIN_ID`` to one of the process's own,
before rclpy is imported.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

from ..core.params import PLANNER_PARAM_SPECS

__all__ = ['main']

DEFAULT_SCENARIO = 'ivc_moving_goal'
DEFAULT_SITL_SCENARIO = 'ivb_impulse'
DEFAULT_SPEED = 10.0


def _environment() -> None:
    """Keep DDS on localhost and on a domain of our own (before rclpy is imported)."""
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    os.environ.setdefault('ROS_DOMAIN_ID', str(1 + os.getpid() % 100))


def _positive(text: str) -> float:
    value = float(text)
    if not (value > 0.0 and value < float('inf')):
        raise argparse.ArgumentTypeError(f'{text!r} is not a positive number')
    return value


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog='landing_sim', description='Land the simulated quadrotor with the ROS 2 graph '
        '(planner_node, goal_tracker_node, dynamics_node) on one scenario.')
    p.add_argument('--autopilot', choices=('sim', 'sitl'), default='sim',
                   help="'sim': the simulated airframe (dynamics_node, default); 'sitl': "
                   'ArduPilot SITL through mavlink_bridge_node ($ARDUPILOT_SITL or arducopter '
                   'on PATH), real time, stationary pads only')
    p.add_argument('--scenario', default=None,
                   help='scenario name in config/scenarios/ or a YAML path '
                   f'(default {DEFAULT_SCENARIO}: the paper\'s moving pad with a push; '
                   f'{DEFAULT_SITL_SCENARIO} with --autopilot sitl)')
    p.add_argument('--mode', choices=PLANNER_PARAM_SPECS['mode'].choices, default='otsa',
                   help="DMP-OTSA, the DMP-NOA baseline or DMP-OTSA-R ('robust', "
                   'docs/robust.md) (default otsa)')
    p.add_argument('--out', default=os.path.join('out', 'landing_sim'),
                   help='directory for the plot and the logs (default out/landing_sim)')
    p.add_argument('--json', action='store_true', help='end with one JSON line of results')
    p.add_argument('--no-mcap', action='store_true',
                   help='do not record run.mcap (recording slows a simulated run down)')
    speed = p.add_mutually_exclusive_group()
    speed.add_argument('--realtime', action='store_true',
                       help='run on the system clock in real time (no /clock)')
    speed.add_argument('--speed', type=_positive, default=DEFAULT_SPEED, metavar='K',
                       help='simulated time at up to K x real time, lock-step with the planner '
                       f'(default {DEFAULT_SPEED:g}; the machine sets the real limit)')
    p.add_argument('--timeout', type=_positive, default=120.0, metavar='S',
                   help='give up after S wall-clock seconds (default 120)')
    p.add_argument('--seed', type=int, default=None, help="random draws' seed "
                   "(default: the scenario's)")
    p.add_argument('--executor', choices=('single', 'events'), default='single',
                   help="'single': rclpy's SingleThreadedExecutor, as the nodes' main() use "
                   "(default); 'events': rclpy.experimental.EventsExecutor, faster")
    p.add_argument('--namespace', default=None, help='run the graph under this namespace')
    p.add_argument('--on-done', choices=('land', 'disarm', 'none'), default=None,
                   help="--autopilot sitl: the bridge's on_done (default config/bridge.yaml's)")
    p.add_argument('--quiet', action='store_true',
                   help='no progress lines, node logs only from warnings up')
    return p


def _fmt(value, spec: str, unit: str = '') -> str:
    return '-' if value is None else f'{value:{spec}}{unit}'


def _progress_line(f: dict) -> str:
    return (f"t={f['t']:6.1f} s  {f['state']:8s}  s={_fmt(f['s'], '.3f'):>5s}  "
            f"tau={_fmt(f['tau'], '.2f', ' s'):>7s}  error={_fmt(f['error'], '.3f', ' m'):>7s}"
            f"  pad {f['pad_distance']:.2f} m")


def _outcome_text(r: dict) -> str:
    cm = (lambda v: '-' if v is None else f'{100 * v:.1f} cm')
    head = {'done': 'DONE (the phase reached s_end)', 'aborted': 'ABORTED',
            'ceiling': 'ABORTED (the planner\'s tau or duration ceiling)',
            'timeout': 'TIMEOUT'}.get(r['outcome'], r['outcome'])
    lines = [f"outcome: {head}: {r['reason']}",
             f"landed on the pad: {'yes' if r['landed'] else 'no'}"
             + (f" ({r['landed_on']})" if r['landed_on'] and not r['landed'] else ''),
             f"final error {cm(r['final_error_m'])} (horizontal {cm(r['final_error_xy_m'])}),"
             f" touchdown error {cm(r['touchdown_error_m'])}",
             f"maneuver {_fmt(r['duration_s'], '.2f', ' s')} after a wait of "
             f"{_fmt(r['wait_s'], '.2f', ' s')}; max tracking error "
             f"{cm(r['max_tracking_error_m'])}, max tau {_fmt(r['max_tau_s'], '.1f', ' s')}",
             f"simulated {r['sim_time_s']:.1f} s in {_fmt(r['wall_time_s'], '.1f', ' s')} "
             f"(x{_fmt(r['speedup'], '.1f')}), lockstep misses {r['lockstep_misses']}"]
    return '\n'.join(lines)


def _sitl_outcome_text(r: dict) -> str:
    cm = (lambda v: '-' if v is None else f'{100 * v:.1f} cm')
    return '\n'.join([
        f"outcome: {r['outcome'].upper()}: {r['reason']}",
        f"landed on the pad: {'yes' if r['landed'] else 'no'} (touchdown on "
        f"{r['landed_on'] or '-'}, {'disarmed' if r['disarmed'] else 'still armed'})",
        f"final error {cm(r['final_error_m'])} (horizontal {cm(r['final_error_xy_m'])}), "
        f"touchdown error {cm(r['touchdown_error_m'])} (EKF position)",
        f"maneuver {_fmt(r['duration_s'], '.2f', ' s')}; max tracking error "
        f"{cm(r['max_tracking_error_m'])}, max tau {_fmt(r['max_tau_s'], '.1f', ' s')}; "
        f"{_fmt(r['wall_time_s'], '.0f', ' s')} in all"]
        + [f'note: {n}' for n in r['notes']])


def _run_sitl(args, say) -> int:
    """``--autopilot sitl``: start arducopter, fly the scenario, report (exit status)."""
    import rclpy

    from dmp_otsa_ros.sitl import SitlNotFound, SitlProcess
    from dmp_otsa_ros.sitl.graph import GroundStation, SitlGraph
    from dmp_otsa_ros.nodes.dynamics_config import resolve_scenario
    from dmp_otsa_ros.sim.scenario import load_scenario
    from dmp_otsa_ros.sitl.graph import check_scenario
    scenario = args.scenario or DEFAULT_SITL_SCENARIO
    try:                                  # refuse a scenario before starting an autopilot
        check_scenario(load_scenario(resolve_scenario(scenario)))
        sitl = SitlProcess()
    except (ValueError, SitlNotFound) as exc:
        print(f'landing_sim: error: {exc}', file=sys.stderr)
        return 1
    context = rclpy.Context()
    rclpy.init(context=context, args=['--ros-args', '--log-level', 'warn'] if args.quiet
               else None)
    graph = gcs = None
    try:
        say(f'landing_sim: starting ArduPilot SITL {sitl.binary} -I {sitl.instance} '
            f'({sitl.url})')
        sitl.start()
        gcs = GroundStation(sitl.gcs_url)
        try:
            graph = SitlGraph(sitl.url, gcs, scenario, args.mode, context=context,
                              seed=args.seed, on_done=args.on_done, say=say,
                              record=_mcap_path(args))
        except (ValueError, RuntimeError) as exc:   # RuntimeError: no mcap to record
            print(f'landing_sim: error: {exc}', file=sys.stderr)
            return 1
        say(f'landing_sim: scenario {graph.scenario.name} ({graph.path}), mode {args.mode}, '
            f'ArduPilot SITL in real time\n  {graph.scenario.description}')
        try:
            result = graph.run()
        except RuntimeError as exc:
            print(f'landing_sim: error: {exc}\nSITL output:\n{sitl.output(15)}',
                  file=sys.stderr)
            return 1
        print(_sitl_outcome_text(result), flush=True)
        paths = graph.write(args.out)
        with open(os.path.join(args.out, 'result.json'), 'w', encoding='utf-8') as f:
            json.dump(result, f, indent=2)
        print(f'wrote {len(paths)} files to {args.out} (landing_sim.png, topics/, truth.csv, '
              'result.json; run.mcap when the graph closes)', flush=True)
        if args.json:
            print(json.dumps(result), flush=True)
        return 0
    except KeyboardInterrupt:
        print('landing_sim: interrupted', file=sys.stderr)
        return 130
    finally:
        if graph is not None:
            graph.close()
        if gcs is not None:
            gcs.close()
        rclpy.try_shutdown(context=context)
        sitl.stop()


def _mcap_path(args):
    """Return the path of run.mcap in ``--out``, or None with ``--no-mcap``."""
    return None if args.no_mcap else os.path.join(args.out, 'run.mcap')


def main(argv=None) -> int:
    """Run one scenario through the graph; see the module docstring for the exit status."""
    args = _parser().parse_args(argv)
    _environment()
    say = (lambda *a: None) if args.quiet else (lambda *a: print(*a, flush=True))
    if args.autopilot == 'sitl':
        return _run_sitl(args, say)
    args.scenario = args.scenario or DEFAULT_SCENARIO
    import rclpy

    from dmp_otsa_ros.graph.sim_graph import SimGraph

    speed = None if args.realtime else args.speed
    context = rclpy.Context()
    rclpy.init(context=context, args=['--ros-args', '--log-level', 'warn'] if args.quiet
               else None)
    graph = None
    try:
        try:
            graph = SimGraph(args.scenario, args.mode, speed, context=context,
                             namespace=args.namespace, seed=args.seed, executor=args.executor,
                             progress=lambda f: say(_progress_line(f)),
                             record=_mcap_path(args))
        except (ValueError, RuntimeError) as exc:   # RuntimeError: no mcap to record
            print(f'landing_sim: error: {exc}', file=sys.stderr)
            return 1
        sc = graph.scenario
        say(f"landing_sim: scenario {sc.name} ({graph.path}), mode {args.mode}, "
            + ('real time' if speed is None else f'simulated time up to x{speed:g} (lockstep)')
            + f'\n  {sc.description}')
        try:
            result = graph.run(timeout=args.timeout)
        except RuntimeError as exc:          # e.g. the simulated state became non-finite
            print(f'landing_sim: error: {exc}', file=sys.stderr)
            return 1
        print(_outcome_text(result), flush=True)
        wall0 = time.monotonic()
        paths = graph.write(args.out)
        with open(os.path.join(args.out, 'result.json'), 'w', encoding='utf-8') as f:
            json.dump(result, f, indent=2)
        print(f'wrote {os.path.join(args.out, "landing_sim.png")}, {len(paths) - 2} topic '
              f'CSVs in {os.path.join(args.out, "topics")}, truth.csv, result.json'
              + ('' if args.no_mcap else ', run.mcap') + ' '
              f'({time.monotonic() - wall0:.1f} s)', flush=True)
        if args.json:
            print(json.dumps(result), flush=True)
        return 2 if result['outcome'] == 'timeout' else 0
    except KeyboardInterrupt:
        print('landing_sim: interrupted', file=sys.stderr)
        return 130
    finally:
        if graph is not None:
            graph.close()
        rclpy.try_shutdown(context=context)


if __name__ == '__main__':
    sys.exit(main())
