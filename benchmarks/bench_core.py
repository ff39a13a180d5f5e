"""
Benchmark of the core planner: one OTSA step (N = 300, 3 DoF) and the fit.

Run: ``python benchmarks/bench_core.py [--steps 20000]``. Prints figures; asserts
nothing (targets: step <= 10 us median, fit <= 20 ms). If movement_primitives is
installed, its default DMP step is measured in the same run for the ratio.
"""

import argparse
import platform
import time

import numpy as np

from dmp_otsa_ros.core.dmp import fit_forcing
from dmp_otsa_ros.core.params import PlannerParams
from dmp_otsa_ros.core.planner import LandingPlanner
from dmp_otsa_ros.core.trajectory import LandingTrajectory


def time_steps(steps: int):
    planner = LandingPlanner(PlannerParams(mode='otsa'))
    goal = np.array([-2.0, 2.0, 0.0])
    goal_vel = np.array([0.0, 0.1, 0.0])
    rng = np.random.default_rng(0)
    noise = rng.normal(0.0, 0.05, size=(steps, 3))
    samples = np.empty(steps)
    planner.start([0.0, 0.0, 2.0], goal, goal_vel)
    clock = time.perf_counter_ns
    for i in range(steps):
        if not planner.running:
            planner.start([0.0, 0.0, 2.0], goal, goal_vel)
        measured = planner.reference + noise[i]        # a vehicle that tracks with error
        t0 = clock()
        planner.step(0.01, measured, goal, goal_vel)
        samples[i] = clock() - t0
    return samples / 1e3


def time_fit(repeats: int):
    params = PlannerParams()
    demo = LandingTrajectory.demonstration(params)
    _, y = demo.sample(0.01)
    samples = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fit_forcing(y, 0.01, params.n_basis)
        samples.append(time.perf_counter() - t0)
    return np.array(samples) * 1e3


def time_movement_primitives(steps: int):
    try:
        from movement_primitives.dmp import DMP
    except ImportError:
        return None
    demo = LandingTrajectory.demonstration(PlannerParams())
    t, y = demo.sample(0.01)
    dmp = DMP(n_dims=3, execution_time=t[-1], dt=0.01, n_weights_per_dim=300)
    dmp.imitate(t, y)
    dmp.configure(start_y=np.array([0.0, 0.0, 2.0]), goal_y=np.array([-2.0, 2.0, 0.0]))
    y_, yd_ = np.array([0.0, 0.0, 2.0]), np.zeros(3)
    samples = np.empty(steps)
    for i in range(steps):
        t0 = time.perf_counter_ns()
        y_, yd_ = dmp.step(y_, yd_)
        samples[i] = time.perf_counter_ns() - t0
        if i % 400 == 399:
            dmp.reset()
    return samples / 1e3


def main():
    ap = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    ap.add_argument('--steps', type=int, default=20000)
    args = ap.parse_args()
    print(f'machine: {platform.processor() or platform.machine()}, '
          f'python {platform.python_version()}, numpy {np.__version__}')
    steps = time_steps(args.steps)
    fit = time_fit(20)
    print(f'OTSA step (N=300, 3 DoF): median {np.median(steps):.2f} us, '
          f'p99 {np.percentile(steps, 99):.2f} us over {args.steps} steps (target <= 10 us)')
    print(f'fit (LWR, 484 samples, N=300): median {np.median(fit):.2f} ms, '
          f'max {fit.max():.2f} ms (target <= 20 ms)')
    peer = time_movement_primitives(min(args.steps, 5000))
    if peer is None:
        print('movement_primitives not installed: no ratio printed')
    else:
        print(f'movement_primitives DMP.step: median {np.median(peer):.2f} us; '
              f'ratio peer/ours {np.median(peer) / np.median(steps):.1f}x')


if __name__ == '__main__':
    main()
