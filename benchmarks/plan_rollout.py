"""
Cost of planner/path's rollout against the 100 Hz tick (ROS-free core + the message build).

Run: ``python benchmarks/plan_rollout.py [--repeat 30]``. Prints figures; asserts nothing.

* one supervisor tick while LANDING (what the 100 Hz timer does before publishing);
* the rollout of the rest of the maneuver (``Supervisor.remaining_path``) from the
  start, the middle and near the end of a maneuver, for several ``plan_step``;
* building the nav_msgs/Path and MarkerArray of a rollout (``path_to_msg``,
  ``plan_markers_to_msg``; needs the ROS message packages).

The rollout is compared with the tick period (10 ms at 100 Hz): above ~10 % of it,
it must not run inside the tick (planner_node runs it on its own plan_rate_hz timer).
"""

from __future__ import annotations

import argparse
import platform
import time

import numpy as np

from dmp_otsa_ros.core.plan_view import PLAN_VIEW_SPECS, plan_view
from dmp_otsa_ros.core.supervisor import Supervisor

PERIOD = 0.01
STEP = PLAN_VIEW_SPECS['plan_step'].default


def _landing(until_s: float) -> tuple:
    """Return a supervisor LANDING (perfect tracking) with phase at most ``until_s``."""
    sup = Supervisor()
    t = 0.0
    vehicle, pad = np.array([0.0, 0.0, 1.5]), np.array([1.0, -1.0, 0.1])
    for _ in range(3):
        t += PERIOD
        sup.on_vehicle(t, vehicle, np.zeros(3), 0.0)
        sup.on_goal(t, pad, np.zeros(3), 0.0)
        sup.tick(t)
    assert sup.start(t)[0]
    ticks = []
    while sup.planner.s > until_s and sup.state.value == 'LANDING':
        t += PERIOD
        here = sup.last_command.position if sup.last_command is not None else vehicle
        sup.on_vehicle(t, here, np.zeros(3), 0.0)
        sup.on_goal(t, pad, np.zeros(3), 0.0)
        t0 = time.perf_counter()
        sup.tick(t)
        ticks.append(time.perf_counter() - t0)
    return sup, t, ticks


def _stats(samples) -> str:
    a = np.array(samples) * 1e3
    return f'median {np.median(a):7.3f} ms  p99 {np.percentile(a, 99):7.3f} ms'


def main() -> None:
    """Print the figures."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[1])
    parser.add_argument('--repeat', type=int, default=30)
    args = parser.parse_args()
    print(f'{platform.machine()}, CPython {platform.python_version()}, '
          f'numpy {np.__version__}, {time.strftime("%Y-%m-%d")}')
    _, _, ticks = _landing(0.011)
    print(f'supervisor tick while LANDING ({len(ticks)} ticks): {_stats(ticks)}')
    for label, phase in (('start', 0.999), ('middle', 0.3), ('near the end', 0.03)):
        sup, t, _ = _landing(phase)
        for step in (0.01, 0.02, 0.05):
            times, n = [], 0
            for _ in range(args.repeat):
                t0 = time.perf_counter()
                path, _ = sup.remaining_path(t, step)
                times.append(time.perf_counter() - t0)
                n = len(path)
            share = 100.0 * float(np.median(times)) / PERIOD
            print(f'rollout from the {label:12s} (s = {sup.planner.s:.3f}), plan_step {step:4g} '
                  f's, {n:4d} points: {_stats(times)} = {share:5.1f} % of a 10 ms tick')
    try:
        from dmp_otsa_ros.ros.convert import path_to_msg, plan_markers_to_msg
    except ImportError:
        print('(no ROS message packages: message build not measured)')
        return
    sup, t, _ = _landing(0.999)
    times = []
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        view = plan_view(sup, t, STEP)
        path_to_msg(t, view.path, view.path_yaw, STEP)
        plan_markers_to_msg(t, view.pad, view.pad_yaw, 1.0, view.setpoint, view.vehicle,
                            view.error)
        times.append(time.perf_counter() - t0)
    print(f'whole publication from the start, plan_step {STEP:g} s (the default; rollout + '
          f'Path of '
          f'{len(view.path)} poses + markers): {_stats(times)}')


if __name__ == '__main__':
    main()
