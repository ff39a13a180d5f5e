"""
Fly a scenario on ArduPilot SITL several times with each planner mode; print the figures.

    python benchmarks/sitl_runs.py [--scenario ivb_impulse] [--runs 3] [--modes otsa noa robust]

One SITL process (``$ARDUPILOT_SITL``, else ``arducopter`` on PATH), its EKF settled
once; every run takes off from the ground, flies the maneuver, lands with
``on_done: land`` and disarms. Prints one line per run and a summary per mode
(final error at the end of the maneuver, touchdown error, max tau; EKF positions).
This is the script behind the figures in docs/sitl.md.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import sys
import time

from dmp_otsa_ros.core.params import PLANNER_PARAM_SPECS


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument('--scenario', default='ivb_impulse')
    p.add_argument('--runs', type=int, default=3)
    p.add_argument('--modes', nargs='+', default=['otsa', 'noa'],
                   choices=list(PLANNER_PARAM_SPECS['mode'].choices))
    p.add_argument('--yaw-deg', type=float, default=None,
                   help='heading of the start (deg, ENU, from east); default: the take-off '
                   "heading (the SITL's home heading)")
    p.add_argument('--json', action='store_true', help='end with one JSON line of all runs')
    args = p.parse_args(argv)
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    os.environ.setdefault('ROS_DOMAIN_ID', str(1 + os.getpid() % 100))
    import rclpy

    from dmp_otsa_ros.sitl import SitlProcess
    from dmp_otsa_ros.sitl.gcs import GroundStation
    from dmp_otsa_ros.sitl.graph import SitlGraph

    context = rclpy.Context()
    rclpy.init(context=context, args=['--ros-args', '--log-level', 'error'])
    results = []
    t0 = time.monotonic()
    with SitlProcess() as sitl:
        gcs = GroundStation(sitl.gcs_url)
        try:
            for k in range(args.runs):
                for mode in args.modes:
                    yaw = None if args.yaw_deg is None else math.radians(args.yaw_deg)
                    graph = SitlGraph(sitl.url, gcs, args.scenario, mode, context=context,
                                      on_done='land', yaw=yaw)
                    try:
                        r = graph.run()
                    finally:
                        graph.close()
                    results.append(r)
                    print(f"run {k + 1} {mode}: {r['outcome']}, landed {r['landed']}, "
                          f"final {100 * (r['final_error_m'] or float('nan')):.1f} cm "
                          f"(xy {100 * (r['final_error_xy_m'] or float('nan')):.1f}), "
                          f"touchdown {100 * (r['touchdown_error_m'] or float('nan')):.1f} cm, "
                          f"max tau {r['max_tau_s'] or float('nan'):.1f} s, "
                          f"duration {r['duration_s'] or float('nan'):.1f} s, "
                          f"ground {100 * r['ground_z_m']:+.1f} cm (EKF)", flush=True)
        finally:
            gcs.close()
    rclpy.try_shutdown(context=context)
    heading = 'take-off heading' if args.yaw_deg is None else f'yaw {args.yaw_deg:g} deg ENU'
    print(f'\n{args.scenario} on ArduPilot SITL ({heading}, {args.runs} runs per mode, '
          f'{time.monotonic() - t0:.0f} s in all)')
    print('mode   landed  final error cm (mean, min-max)   touchdown error cm (mean)   max tau s')
    for mode in args.modes:
        rs = [r for r in results if r['mode'] == mode]
        fin = [100 * r['final_error_m'] for r in rs if r['final_error_m'] is not None]
        tdn = [100 * r['touchdown_error_m'] for r in rs if r['touchdown_error_m'] is not None]
        tau = [r['max_tau_s'] for r in rs if r['max_tau_s'] is not None]
        landed = sum(bool(r['landed']) for r in rs)
        print(f'{mode:5s}  {landed}/{len(rs)}     {statistics.mean(fin):5.2f} '
              f'({min(fin):.2f}-{max(fin):.2f})'.ljust(49)
              + f'{statistics.mean(tdn) if tdn else float("nan"):5.2f}'.ljust(28)
              + f'{max(tau) if tau else float("nan"):.1f}')
    if args.json:
        print(json.dumps(results))
    return 0


if __name__ == '__main__':
    sys.exit(main())
