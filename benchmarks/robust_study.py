"""
What of the tracking error is a push and what is a lag: the study behind docs/robust.md.

    python benchmarks/robust_study.py [--out docs/figures]

Flies, on the simulated airframe (the ROS-free runner), the IV-B impulse (seed 0)
and the IV-B wind at F/mg = 0.4 (seed 100) with DMP-OTSA and DMP-OTSA-R, and prints
for each the residual ``|y_s - y|`` (vehicle to DMP reference) and its transient
part ``|r - r_bar|`` (the residual less its low-pass of ``transient_time``) at a few
moments, the largest tau, the duration and the touchdown error. Writes
``robust_error_split.png``: the residual, its transient part and tau over time.
"""

from __future__ import annotations

import argparse
import math
import os
import sys

import numpy as np

from dmp_otsa_ros.core.params import PlannerParams
from dmp_otsa_ros.sim.runner import run_scenario
from dmp_otsa_ros.sim.scenario import load_scenario, scenario_dir

CASES = (('ivb_impulse', None, 0, 'IV-B impulse (a push)'),
         ('ivb_wind_sweep', 0.4, 100, 'IV-B wind F/mg = 0.4 (a lag)'))
MODES = ('otsa', 'robust')


def split(series, transient_time: float):
    """Return (t, |r|, |r - r_bar|) of a run's series, r_bar as the planner filters it."""
    m = series['planning'] > 0.5
    t = series['t'][m]
    r = series['position'][m] - series['reference'][m]
    r_bar = np.zeros(3)
    transient = []
    for k in range(len(t)):
        h = t[k] - t[k - 1] if k else 0.0
        r_bar += (1.0 - math.exp(-h / transient_time)) * (r[k] - r_bar)
        transient.append(float(np.linalg.norm(r[k] - r_bar)))
    return t, np.linalg.norm(r, axis=1), np.array(transient)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    p.add_argument('--out', default=os.path.join('docs', 'figures'))
    args = p.parse_args(argv)
    t_r = PlannerParams().transient_time
    runs = {}
    for stem, level, seed, label in CASES:
        sc = load_scenario(os.path.join(scenario_dir(), stem + '.yaml'))
        if level is not None:
            sc = dict(sc.variants())[level]
        for mode in MODES:
            r = run_scenario(sc, mode, seed)
            t, res, tr = split(r.series, t_r)
            runs[(label, mode)] = (r, t, res, tr)
            at = [i for i in np.searchsorted(t, [1.0, 3.0, 5.0, 7.0]) if i < len(t)]
            moments = ', '.join(f't={t[i]:.0f} s: |r| {100 * res[i]:.1f} / transient '
                                f'{100 * tr[i]:.1f} cm' for i in at)
            print(f'{label:30s} {mode:6s} {moments}; max tau {r.max_tau_s:.1f} s, duration '
                  f'{r.duration_s:.1f} s, touchdown error {100 * r.touchdown_error_m:.1f} cm')
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(3, len(CASES), figsize=(11, 8), sharex='col')
    for col, (_, _, _, label) in enumerate(CASES):
        for mode, colour in zip(MODES, ('tab:red', 'tab:green')):
            r, t, res, tr = runs[(label, mode)]
            name = {'otsa': 'DMP-OTSA', 'robust': 'DMP-OTSA-R'}[mode]
            axes[0, col].plot(t, 100 * res, color=colour, label=name)
            axes[1, col].plot(t, 100 * tr, color=colour, label=name)
            m = r.series['planning'] > 0.5
            axes[2, col].plot(r.series['t'][m], r.series['tau'][m], color=colour, label=name)
            for a, b in r.windows:
                for ax in axes[:, col]:
                    ax.axvspan(a, b, color='0.9', zorder=0)
        axes[0, col].set_title(label)
        axes[0, col].set_ylabel('|y_s - y| (cm)')
        axes[1, col].set_ylabel(f'|r - r_bar| (cm), T_r = {t_r:g} s')
        axes[2, col].set_ylabel('tau (s)')
        axes[2, col].set_xlabel('t since the maneuver start (s)')
        for ax in axes[:, col]:
            ax.legend(fontsize=7)
    fig.suptitle('The residual, its transient part (what DMP-OTSA-R adapts to) and tau')
    fig.tight_layout()
    os.makedirs(args.out, exist_ok=True)
    path = os.path.join(args.out, 'robust_error_split.png')
    fig.savefig(path, dpi=100)
    print(f'figure: {path}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
