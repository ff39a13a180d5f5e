"""
``reproduce_paper``: the paper's simulation experiments on the ROS-free simulator.

Runs every scenario of ``config/scenarios/`` used by the paper's Section IV (and the
simulated stand-ins of Section V) with DMP-OTSA and DMP-NOA, prints one table with
our figures beside the paper's, writes PNG figures like the paper's Fig. 3, 4, 5
and 6 to ``--out``, and with ``--json`` ends its output with one JSON object line
holding every figure of the table (and every run's metrics)::

    reproduce_paper [--quick] [--json] [--out DIR] [--no-figures] [--scenario-dir DIR]

Progress goes to stderr, the table (and the JSON line) to stdout.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time

import numpy as np

from ..sim.runner import planner_for, run_scenario
from ..sim.scenario import ScenarioError, load_scenario, scenario_dir

__all__ = ['main', 'EXPERIMENTS']

#: (scenario file stem, label, metric, paper figures). Metrics: 'final' = error at the
#: end of the maneuver (cm), 'touchdown' = error at touchdown (cm), 'landed' = on the pad.
EXPERIMENTS = (
    ('ivb_impulse', 'IV-B impulse (Fig. 3)', 'final', {'noa': 17.55, 'otsa': 3.48}),
    ('ivb_wind_sweep', 'IV-B wind (Fig. 4)', 'touchdown', {}),
    ('ivc_moving_goal', 'IV-C moving goal (Fig. 5, 6)', 'landed',
     {'noa': 'misses', 'otsa': 'lands'}),
    ('vd_wind', 'V-D wind stand-in (Fig. 8)', 'final', {'noa': 11.62, 'otsa': 3.09}),
    ('vd_pull', 'V-D pull stand-in (Fig. 9)', 'final', {'noa': 42.05, 'otsa': 1.66}),
    ('ve_moving', 'V-E moving pad (Fig. 10)', 'landed', {'otsa': 'lands'}),
    ('ve_moving_pull', 'V-E moving pad + pull (Fig. 1)', 'landed', {'otsa': 'lands'}),
)
MODES = ('noa', 'otsa')
QUICK_LEVELS = (0.0, 0.2, 0.4)
QUICK_RUNS = {'ivb_wind_sweep': 2}


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog='reproduce_paper',
        description="Run the paper's simulation experiments (Section IV, and stand-ins of "
                    'Section V) with DMP-OTSA and DMP-NOA on the ROS-free simulator; print '
                    "our figures beside the paper's and write figures.")
    p.add_argument('--out', default=os.path.join('out', 'reproduce_paper'),
                   help='directory for the PNG figures and results.json '
                        '(default: out/reproduce_paper)')
    p.add_argument('--json', action='store_true',
                   help='end the output with one JSON object line holding every figure')
    p.add_argument('--quick', action='store_true',
                   help='a reduced set: wind levels 0, 0.2, 0.4 with 2 runs, 1 run elsewhere')
    p.add_argument('--no-figures', action='store_true', help='skip the PNG figures')
    p.add_argument('--scenario-dir', default=None,
                   help='where the scenario YAML files are (default: config/scenarios)')
    return p


def eta_text(done: int, total: int, elapsed: float) -> str:
    """
    Return ``done/total``, the percentage and the time left, estimated from ``elapsed`` s.

    The estimate is the mean wall time per landing so far times the landings left.
    """
    left = max(total - done, 0)
    pct = 100.0 * done / total if total else 100.0
    if done <= 0:
        eta = 'left ?'
    else:
        seconds = round(elapsed / done * left)
        eta = f'left {seconds // 60:d}m{seconds % 60:02d}s'
    return f'{done}/{total} {pct:3.0f}% {eta}'


class _Progress:
    """
    One line per landing on stderr: done/total and the time left.

    On a terminal the line is rewritten in place with a progress bar; piped, plain lines.
    """

    BAR = 20

    def __init__(self, total: int, stream=None, clock=time.perf_counter):
        self.total = total
        self.done = 0
        self.stream = sys.stderr if stream is None else stream
        self.tty = self.stream.isatty()
        self.clock = clock
        self.t0 = clock()

    def show(self, label: str, result) -> None:
        self.done += 1
        err = result.final_error_m * 100.0
        eta = eta_text(self.done, self.total, self.clock() - self.t0)
        text = (f'[{eta}] {label:34s} {result.mode:4s} '
                f'{result.outcome:8s} end error {err:8.2f} cm  x{result.speedup:4.0f}')
        if self.tty:
            n = self.BAR * self.done // max(self.total, 1)
            bar = '#' * n + '-' * (self.BAR - n)
            end = '\n' if self.done == self.total else ''
            self.stream.write('\r' + (bar + ' ' + text)[:140].ljust(140) + end)
        else:
            self.stream.write(text + '\n')
        self.stream.flush()


def _plan(directory: str, quick: bool):
    """[(experiment, level, scenario)] in table order."""
    plan = []
    for stem, label, metric, paper in EXPERIMENTS:
        path = os.path.join(directory, stem + '.yaml')
        sc = load_scenario(path)
        variants = sc.variants()
        if quick:
            if sc.sweep_field is not None:
                variants = [(v, s) for v, s in variants if v in QUICK_LEVELS]
            variants = [(v, s.with_runs(min(s.runs, QUICK_RUNS.get(stem, 1))))
                        for v, s in variants]
        for level, variant in variants:
            plan.append(((stem, label, metric, paper), level, variant))
    return plan


def _stats(results, metric: str) -> dict:
    """Summary of one method's runs of one row."""
    n = len(results)
    done = [r for r in results if r.outcome == 'done']
    outcomes = {}
    for r in results:
        outcomes[r.outcome] = outcomes.get(r.outcome, 0) + 1
    key = 'touchdown_error_m' if metric == 'touchdown' else 'final_error_m'
    values = [getattr(r, key) * 100.0 for r in done if math.isfinite(getattr(r, key))]
    td = [r.touchdown_error_m * 100.0 for r in results if math.isfinite(r.touchdown_error_m)]
    return {
        'runs': n, 'outcomes': outcomes,
        'landed_on_pad': sum(1 for r in results if r.landed),
        'mean_cm': float(np.mean(values)) if values else None,
        'std_cm': float(np.std(values)) if values else None,
        'values_cm': [round(v, 3) for v in values],
        'touchdown_mean_cm': float(np.mean(td)) if td else None,
        'duration_mean_s': float(np.mean([r.duration_s for r in results])),
        'max_tau_s': float(max(r.max_tau_s for r in results)),
    }


def _cell(stats: dict, metric: str) -> str:
    n = stats['runs']
    if metric == 'landed':
        text = f"{stats['landed_on_pad']}/{n} on pad"
        if stats['touchdown_mean_cm'] is not None:
            text += f" ({stats['touchdown_mean_cm']:.1f} cm)"
        return text
    if stats['mean_cm'] is None:
        text = '-'
    elif n == 1:
        text = f"{stats['mean_cm']:.2f}"
    else:
        text = f"{stats['mean_cm']:.2f} ± {stats['std_cm']:.2f}"
    others = {k: v for k, v in stats['outcomes'].items() if k != 'done'}
    if others:
        text += ' [' + ', '.join(f'{v}/{n} {k}' for k, v in sorted(others.items())) + ']'
    return text


def _paper_cell(paper: dict, mode: str) -> str:
    value = paper.get(mode)
    if value is None:
        return '-'
    return f'{value:.2f}' if isinstance(value, float) else str(value)


def _metric_text(metric: str, level) -> str:
    if metric == 'landed':
        return 'landed on pad (touchdown err)'
    if metric == 'touchdown':
        return f'F/mg={level:g}: touchdown err (cm)'
    return 'end-of-maneuver err (cm)'


def _table(rows) -> str:
    head = ('experiment', 'metric', 'paper NOA', 'paper OTSA', 'ours NOA', 'ours OTSA')
    body = [(r['experiment'], r['metric'], r['paper_noa'], r['paper_otsa'], r['noa_text'],
             r['otsa_text']) for r in rows]
    widths = [max(len(str(x[i])) for x in [head] + body) for i in range(len(head))]
    line = '  '.join('-' * w for w in widths)
    out = ['  '.join(str(h).ljust(w) for h, w in zip(head, widths)), line]
    for b in body:
        out.append('  '.join(str(c).ljust(w) for c, w in zip(b, widths)))
    return '\n'.join(out)


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    wall0 = time.perf_counter()
    try:
        directory = args.scenario_dir or scenario_dir()
        plan = _plan(directory, args.quick)
    except ScenarioError as exc:
        print(f'reproduce_paper: {exc}', file=sys.stderr)
        return 2
    total = sum(len(sc.run_seeds()) * len(MODES) for _, _, sc in plan)
    for _, _, sc in plan:             # fit each DMP once, before the clock runs
        for mode in MODES:
            planner_for(sc.planner_params(mode))
    progress = _Progress(total)
    print(f'reproduce_paper: {total} landings from {directory}'
          + (' (quick set)' if args.quick else ''), file=sys.stderr)

    rows, all_runs, keep = [], [], {}
    sim_time = run_wall = 0.0
    slowest = math.inf
    for (stem, label, metric, paper), level, sc in plan:
        per_mode = {}
        for mode in MODES:
            results = []
            for seed in sc.run_seeds():
                record = stem in ('ivb_impulse', 'ivc_moving_goal') and seed == sc.seed
                r = run_scenario(sc, mode, seed, record=record)
                results.append(r)
                sim_time += r.sim_time_s
                run_wall += r.wall_time_s
                if r.outcome == 'done':    # a whole landing, not a cut-short run
                    slowest = min(slowest, r.speedup)
                progress.show(sc.name + f' seed {seed}', r)
                m = r.metrics()
                m['experiment'] = stem
                m['level'] = level
                all_runs.append(m)
                if record:
                    keep[(stem, mode)] = r
            per_mode[mode] = results
        row = {'experiment': label, 'scenario': stem, 'level': level,
               'metric': _metric_text(metric, level), 'metric_kind': metric,
               'paper_noa': _paper_cell(paper, 'noa'), 'paper_otsa': _paper_cell(paper, 'otsa')}
        for mode in MODES:
            st = _stats(per_mode[mode], metric)
            row[mode] = st
            row[mode + '_text'] = _cell(st, metric)
        rows.append(row)

    speedup = sim_time / run_wall if run_wall > 0 else math.inf
    print(_table(rows))
    print()
    print(f'{total} landings, {sim_time:.0f} s simulated in {run_wall:.1f} s: speed-up '
          f'{speedup:.0f}x real time (slowest complete landing {slowest:.0f}x)')

    figures = []
    if not args.no_figures:
        os.makedirs(args.out, exist_ok=True)
        figures = _figures(args.out, keep, rows)
        print('figures: ' + ', '.join(figures))
    wall = time.perf_counter() - wall0
    print(f'wall time {wall:.1f} s')
    summary = {
        'tool': 'reproduce_paper', 'quick': bool(args.quick), 'landings': total,
        'sim_time_s': round(sim_time, 3), 'run_wall_time_s': round(run_wall, 3),
        'wall_time_s': round(wall, 3), 'speedup': round(speedup, 1),
        'slowest_speedup': round(slowest, 1),
        'rows': [{k: v for k, v in r.items() if not k.endswith('_text')} for r in rows],
        'runs': all_runs, 'figures': figures,
    }
    if not args.no_figures:
        with open(os.path.join(args.out, 'results.json'), 'w', encoding='utf-8') as f:
            json.dump(summary, f, indent=1)
    if args.json:
        print(json.dumps(summary, separators=(',', ':')))
    return 0


# -- figures -----------------------------------------------------------------------------

_COLOURS = {'noa': 'tab:blue', 'otsa': 'tab:red'}
_NAMES = {'noa': 'DMP-NOA', 'otsa': 'DMP-OTSA'}


def _shade(ax, result) -> None:
    for a, b in result.windows:
        ax.axvspan(a, b, color='0.85', zorder=0)


def _path3d(ax, result, colour, label, reference=True) -> None:
    s = result.series
    p = s['position']
    ax.plot(p[:, 0], p[:, 1], p[:, 2], color=colour, lw=1.6, label=label)
    if reference:
        r = s['sp_position'][s['planning'] > 0.5]
        ax.plot(r[:, 0], r[:, 1], r[:, 2], 'k--', lw=1.0,
                label=f'{label} reference' if label else 'reference')
    for a, _ in result.windows:
        i = int(np.searchsorted(s['t'], a))
        if i < len(p):
            f = s['force'][min(i + 1, len(p) - 1)]
            n = np.linalg.norm(f)
            if n > 0:
                d = f / n * 0.5
                ax.quiver(p[i, 0], p[i, 1], p[i, 2], d[0], d[1], d[2], color='goldenrod',
                          lw=2.0, arrow_length_ratio=0.3)


def _pad3d(ax, result, t_index=-1) -> None:
    s = result.series
    c = s['pad'][t_index]
    ax.scatter([c[0]], [c[1]], [c[2]], color='k', marker='x', s=30)


def _figures(out: str, keep: dict, rows) -> list:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    written = []

    def save(fig, name):
        path = os.path.join(out, name)
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path)

    # Fig. 3: IV-B impulse, both methods
    if ('ivb_impulse', 'otsa') in keep and ('ivb_impulse', 'noa') in keep:
        fig = plt.figure(figsize=(12, 8.5))
        ax = fig.add_subplot(2, 2, 1, projection='3d')
        for mode in MODES:
            r = keep[('ivb_impulse', mode)]
            _path3d(ax, r, _COLOURS[mode], _NAMES[mode], reference=mode == 'otsa')
        _pad3d(ax, keep[('ivb_impulse', 'otsa')])
        ax.set_xlabel('x (m)')
        ax.set_ylabel('y (m)')
        ax.set_zlabel('z (m)')
        ax.set_title('(a) 3-D path, reference dashed; push: arrow')
        ax.legend(fontsize=7, loc='upper right')
        ax = fig.add_subplot(2, 2, 2)
        for mode in MODES:
            r = keep[('ivb_impulse', mode)]
            s = r.series
            m = s['planning'] > 0.5
            for k, style in zip(range(3), ('-', '--', ':')):
                ax.plot(s['t'][m], s['sp_velocity'][m, k], style, color=_COLOURS[mode],
                        label=f'{_NAMES[mode]} v{"xyz"[k]}')
        _shade(ax, keep[('ivb_impulse', 'noa')])
        _shade(ax, keep[('ivb_impulse', 'otsa')])
        ax.set_xlabel('t (s)')
        ax.set_ylabel('velocity setpoint (m/s)')
        ax.set_title('(b) reference velocities; push window shaded')
        ax.legend(fontsize=7, ncol=2)
        for idx, (key, ylabel, title) in enumerate(
                (('s', 'phase s', '(c) phase variable'),
                 ('tau', 'tau (s)', '(d) temporal scaling factor'))):
            ax = fig.add_subplot(2, 2, 3 + idx)
            for mode in MODES:
                r = keep[('ivb_impulse', mode)]
                s = r.series
                m = s['planning'] > 0.5
                ax.plot(s['t'][m], s[key][m], color=_COLOURS[mode], label=_NAMES[mode])
                _shade(ax, r)
            ax.set_xlabel('t (s)')
            ax.set_ylabel(ylabel)
            ax.set_title(title)
            ax.legend(fontsize=8)
        fig.suptitle('IV-B stationary goal, F = [-1, 1, 0] N for 3 s from s = 0.2 '
                     '(cf. paper Fig. 3)')
        fig.tight_layout()
        save(fig, 'fig3_ivb_impulse.png')

    # Fig. 4: wind sweep
    sweep = [r for r in rows if r['scenario'] == 'ivb_wind_sweep']
    if sweep:
        fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
        levels = [r['level'] for r in sweep]
        for mode in MODES:
            mean = [r[mode]['mean_cm'] if r[mode]['mean_cm'] is not None else np.nan
                    for r in sweep]
            std = [r[mode]['std_cm'] if r[mode]['std_cm'] is not None else np.nan
                   for r in sweep]
            axes[0].errorbar(levels, mean, yerr=std, color=_COLOURS[mode], marker='o',
                             capsize=3, label=_NAMES[mode])
            axes[1].plot(levels, std, color=_COLOURS[mode], marker='o', label=_NAMES[mode])
            for lv, r in zip(levels, sweep):
                bad = r[mode]['runs'] - r[mode]['outcomes'].get('done', 0)
                if bad:
                    axes[0].annotate(f'{bad}/{r[mode]["runs"]} not done', (lv, 0),
                                     textcoords='offset points',
                                     xytext=(0, 12 if mode == 'otsa' else 24),
                                     fontsize=7, color=_COLOURS[mode], ha='center')
        axes[0].set_yscale('symlog', linthresh=10.0)
        axes[0].set_xlabel('F/mg')
        axes[0].set_ylabel('error at touchdown (cm), mean ± std')
        axes[0].set_title('(a) accuracy (runs that finished)')
        axes[1].set_yscale('symlog', linthresh=10.0)
        axes[1].set_xlabel('F/mg')
        axes[1].set_ylabel('precision: std of the error (cm)')
        axes[1].set_title('(b) precision')
        lean = math.tan(math.radians(30.0))
        for ax in axes:
            ax.axvline(lean, color='0.5', ls=':', lw=1)
            ax.text(lean, ax.get_ylim()[1], ' tan 30°', fontsize=7, color='0.4', va='top')
            ax.legend(fontsize=8)
        fig.suptitle('IV-B wind (Appendix A), 0 <= F/mg <= 1, random direction (cf. paper '
                     'Fig. 4)')
        fig.tight_layout()
        save(fig, 'fig4_wind_sweep.png')

    # Fig. 5 and 6: IV-C moving goal
    for mode, name, number in (('otsa', 'fig5_ivc_otsa.png', 5), ('noa', 'fig6_ivc_noa.png', 6)):
        r = keep.get(('ivc_moving_goal', mode))
        if r is None:
            continue
        s = r.series
        m = s['planning'] > 0.5
        fig = plt.figure(figsize=(13, 4.4))
        ax = fig.add_subplot(1, 3, 1, projection='3d')
        _path3d(ax, r, _COLOURS[mode], _NAMES[mode])
        ax.plot(s['pad'][:, 0], s['pad'][:, 1], s['pad'][:, 2], color='0.4', lw=1,
                label='pad centre')
        if r.landed_on is not None:
            i = int(np.searchsorted(s['t'], r.touchdown_time_s))
            i = min(i, len(s['t']) - 1)
            c = s['pad'][i]
            length, width, pad_yaw = r.pad
            corners = []
            for a, b in ((0.5, 0.5), (-0.5, 0.5), (-0.5, -0.5), (0.5, -0.5), (0.5, 0.5)):
                a, b = a * length, b * width
                corners.append([c[0] + math.cos(pad_yaw) * a - math.sin(pad_yaw) * b,
                                c[1] + math.sin(pad_yaw) * a + math.cos(pad_yaw) * b, c[2]])
            corners = np.array(corners)
            ax.plot(corners[:, 0], corners[:, 1], corners[:, 2], color='green', lw=1.2,
                    label='pad at touchdown')
        ax.set_xlabel('x (m)')
        ax.set_ylabel('y (m)')
        ax.set_zlabel('z (m)')
        verdict = 'on the pad' if r.landed else 'off the pad'
        ax.set_title(f'(a) 3-D path: touchdown {verdict}, '
                     f'{r.touchdown_error_xy_m * 100:.1f} cm from centre', fontsize=9)
        ax.legend(fontsize=7)
        ax = fig.add_subplot(1, 3, 2)
        for k, style in zip(range(3), ('-', '--', ':')):
            ax.plot(s['t'][m], s['sp_velocity'][m, k], style, color=_COLOURS[mode],
                    label=f'v{"xyz"[k]} setpoint')
        ax.plot(s['t'][m], s['pad_velocity'][m, 1], color='0.3', lw=1, label='goal vy')
        _shade(ax, r)
        ax.set_xlabel('t (s)')
        ax.set_ylabel('m/s')
        ax.set_title('(b) reference velocity and goal velocity')
        ax.legend(fontsize=7)
        ax = fig.add_subplot(1, 3, 3)
        ax.plot(s['t'][m], s['s'][m], color='k', label='phase s')
        ax.set_xlabel('t (s)')
        ax.set_ylabel('phase s')
        ax2 = ax.twinx()
        ax2.plot(s['t'][m], s['tau'][m], color=_COLOURS[mode], label='tau')
        ax2.set_ylabel('tau (s)', color=_COLOURS[mode])
        _shade(ax, r)
        ax.set_title('(c) phase and temporal scaling')
        fig.suptitle(f'IV-C moving goal, {_NAMES[mode]}: F = [2, 0, 0] N for 2 s from '
                     f's = 0.05 (cf. paper Fig. {number})')
        fig.tight_layout()
        save(fig, name)
    return written


if __name__ == '__main__':
    sys.exit(main())
