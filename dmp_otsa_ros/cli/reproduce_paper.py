"""
``reproduce_paper``: the paper's simulation experiments on the ROS-free simulator.

Runs every scenario of ``config/scenarios/`` used by the paper's Section IV (and the
simulated stand-ins of Section V) with every planner mode (DMP-NOA, DMP-OTSA and any
other ``mode`` choice of the planner), ``--runs`` seeds a row (default 20), in a pool
of ``--jobs`` processes. It prints one table with our figures beside the paper's: per
row and mode the landing rate on the pad, the median, 90th percentile and worst error
over all runs, the mean ± std and the outcome counts. It writes PNG figures like the
paper's Fig. 3, 4, 5 and 6 and one of the error distributions to ``--out``, and with
``--json`` ends its output with one JSON object line holding every figure of the
table (and every run's metrics)::

    reproduce_paper [--quick] [--runs N] [--modes noa,otsa,...] [--jobs N] [--json]
                    [--out DIR] [--no-figures] [--scenario-dir DIR]

Progress goes to stderr (one line per landing), the table (and the JSON line) to
stdout. The figures do not depend on ``--jobs``: every run is seeded and the results
are put back in plan order.
"""

from __future__ import annotations

import argparse
import json
import math
import multiprocessing
import os
import sys
import textwrap
import time

import numpy as np

from ..core.params import PLANNER_PARAM_SPECS
from ..sim.pad import MeasurementNoise
from ..sim.runner import run_scenario
from ..sim.scenario import ScenarioError, load_scenario, scenario_dir

__all__ = ['main', 'EXPERIMENTS', 'available_modes', 'mode_name', 'mode_colour',
           'error_distribution', 'run_error_cm', 'uses_tracker', 'build_plan', 'fly']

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
    ('steady_wind', 'steady 3 m/s wind (beyond the paper)', 'touchdown', {}),
)
#: Seeds per row (scenario, or wind level of the sweep) by default, and with --quick.
DEFAULT_RUNS = 20
QUICK_RUNS = 2
QUICK_LEVELS = (0.0, 0.2, 0.4)
#: Scenarios whose first seed's run is recorded for Fig. 3, 5 and 6.
RECORDED = ('ivb_impulse', 'ivc_moving_goal')

#: Display name and colour of the planner modes; other modes get a generic name and
#: one of the fallback colours.
MODE_NAMES = {'noa': 'DMP-NOA', 'otsa': 'DMP-OTSA', 'robust': 'DMP-OTSA-R'}
MODE_COLOURS = {'noa': 'tab:blue', 'otsa': 'tab:red', 'robust': 'tab:green'}
_FALLBACK_COLOURS = ('tab:purple', 'tab:orange', 'tab:brown', 'tab:pink', 'tab:olive',
                     'tab:cyan')
_MODE_ORDER = ('noa', 'otsa', 'robust')


def available_modes() -> tuple:
    """
    Return every planner mode, from ``PLANNER_PARAM_SPECS['mode'].choices``.

    The known ones first (NOA, OTSA, the robust variant), then any other in the
    spec's order.
    """
    choices = tuple(PLANNER_PARAM_SPECS['mode'].choices)
    return tuple(m for m in _MODE_ORDER if m in choices) + \
        tuple(m for m in choices if m not in _MODE_ORDER)


def mode_name(mode: str) -> str:
    """Return the display name of a planner mode ('DMP-' + upper case if unknown)."""
    return MODE_NAMES.get(mode, 'DMP-' + mode.upper())


def mode_colour(mode: str) -> str:
    """Return the plot colour of a planner mode (a fallback colour if unknown)."""
    if mode in MODE_COLOURS:
        return MODE_COLOURS[mode]
    others = [m for m in available_modes() if m not in MODE_COLOURS]
    k = others.index(mode) if mode in others else sum(map(ord, mode))
    return _FALLBACK_COLOURS[k % len(_FALLBACK_COLOURS)]


def _modes_arg(text: str) -> tuple:
    modes = tuple(m.strip() for m in text.split(',') if m.strip())
    known = available_modes()
    bad = [m for m in modes if m not in known]
    if not modes or bad:
        raise argparse.ArgumentTypeError(
            f'unknown planner mode(s) {", ".join(bad) or "(none given)"}: choose from '
            + ', '.join(known))
    return tuple(dict.fromkeys(modes))


def _positive(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f'expected a whole number >= 1, got {text!r}')
    return value


def cpu_count() -> int:
    """Return how many CPUs this process may run on (its affinity set, else the count)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog='reproduce_paper',
        description="Run the paper's simulation experiments (Section IV, and stand-ins of "
                    'Section V) with every planner mode on the ROS-free simulator, '
                    '--runs seeds a row; print our figures beside the paper\'s and write '
                    'figures.')
    p.add_argument('--out', default=os.path.join('out', 'reproduce_paper'),
                   help='directory for the PNG figures and results.json '
                        '(default: out/reproduce_paper)')
    p.add_argument('--json', action='store_true',
                   help='end the output with one JSON object line holding every figure')
    p.add_argument('--quick', action='store_true',
                   help=f'a reduced set: wind levels 0, 0.2, 0.4 and {QUICK_RUNS} seeds a row '
                        '(unless --runs says otherwise)')
    p.add_argument('--runs', type=_positive, default=None,
                   help=f'seeds per row: scenario, or wind level (default {DEFAULT_RUNS}, '
                        f'{QUICK_RUNS} with --quick)')
    p.add_argument('--modes', type=_modes_arg, default=None,
                   help='comma-separated planner modes to fly (default: all, now '
                        + ','.join(available_modes()) + ')')
    p.add_argument('--jobs', type=_positive, default=None,
                   help='landings flown in parallel processes (default: the CPUs this '
                        f'process may use, {cpu_count()} here)')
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
        text = (f'[{eta}] {label:34s} {result.mode:6s} '
                f'{result.outcome:8s} end error {err:8.2f} cm  x{result.speedup:4.0f}')
        if self.tty:
            n = self.BAR * self.done // max(self.total, 1)
            bar = '#' * n + '-' * (self.BAR - n)
            end = '\n' if self.done == self.total else ''
            self.stream.write('\r' + (bar + ' ' + text)[:140].ljust(140) + end)
        else:
            self.stream.write(text + '\n')
        self.stream.flush()


def uses_tracker(scenario) -> bool:
    """
    Tell whether the planner flies on the goal tracker's estimate in this scenario.

    True when the scenario's ``measurement:`` block has pad noise or dropouts: the
    planner then sees the Kalman filter's estimate of the noisy poses, as in the ROS
    graph. Without one it gets the true pad, as in the paper's simulation.
    """
    m = scenario.measurement
    return m != MeasurementNoise() and (m.position_std > 0.0 or m.yaw_std > 0.0
                                        or m.dropout_probability > 0.0)


def build_plan(directory: str, quick: bool = False, runs: int | None = None):
    """
    Return ``[(experiment, level, scenario)]`` in table order, each with its seeds.

    ``runs`` seeds a row (default :data:`DEFAULT_RUNS`, :data:`QUICK_RUNS` with
    ``quick``), from the scenario file's ``seed`` on; ``quick`` keeps the wind levels
    :data:`QUICK_LEVELS` only.
    """
    if runs is None:
        runs = QUICK_RUNS if quick else DEFAULT_RUNS
    plan = []
    for stem, label, metric, paper in EXPERIMENTS:
        path = os.path.join(directory, stem + '.yaml')
        sc = load_scenario(path)
        variants = sc.variants()
        if quick and sc.sweep_field is not None:
            variants = [(v, s) for v, s in variants if v in QUICK_LEVELS]
        for level, variant in variants:
            plan.append(((stem, label, metric, paper), level, variant.with_runs(runs)))
    return plan


def _tasks(plan, modes):
    """Return one ``(index, row, scenario, mode, seed, record, tracker)`` per landing."""
    tasks = []
    for row, ((stem, _, _, _), _, sc) in enumerate(plan):
        tracker = uses_tracker(sc)
        for mode in modes:
            for seed in sc.run_seeds():
                record = stem in RECORDED and seed == sc.seed
                tasks.append((len(tasks), row, sc, mode, seed, record, tracker))
    return tasks


def _fly_one(task):
    """Fly one landing of :func:`_tasks` (in a worker process); return (index, result, cpu s)."""
    index, _, sc, mode, seed, record, tracker = task
    cpu0 = time.process_time()
    r = run_scenario(sc, mode, seed, record=record, tracker=tracker)
    return index, r, time.process_time() - cpu0


def _pool_context():
    # forkserver: no fork of a process that may run threads (rclpy under pytest)
    methods = multiprocessing.get_all_start_methods()
    return multiprocessing.get_context('forkserver' if 'forkserver' in methods else 'spawn')


def fly(tasks, jobs: int = 1, progress=None):
    """
    Fly every task, ``jobs`` at a time; return ``[(result, cpu s)]`` in task order.

    Every landing is seeded by its task, so the results do not depend on ``jobs``;
    ``progress.show(label, result)`` is called once per landing as it finishes.
    """
    out = [None] * len(tasks)

    def done(item):
        index, result, cpu = item
        out[index] = (result, cpu)
        if progress is not None:
            sc, seed = tasks[index][2], tasks[index][4]
            progress.show(f'{sc.name} seed {seed}', result)

    jobs = max(1, min(int(jobs), len(tasks)))
    if jobs == 1:
        for task in tasks:
            done(_fly_one(task))
    else:
        with _pool_context().Pool(jobs) as pool:
            for item in pool.imap_unordered(_fly_one, tasks, chunksize=1):
                done(item)
    return out


def run_error_cm(result, metric: str):
    """
    Return (error in cm, where from) of one run for a row's ``metric``.

    'final' rows: the end-of-maneuver error ('end'). 'touchdown' and 'landed' rows:
    the touchdown error ('touchdown'); a run without a touchdown counts with its
    end-of-maneuver error ('end'), so it stays in the distribution. A run that never
    started has neither: (nan, 'none').
    """
    if metric != 'final' and math.isfinite(result.touchdown_error_m):
        return result.touchdown_error_m * 100.0, 'touchdown'
    if math.isfinite(result.final_error_m):
        return result.final_error_m * 100.0, 'end'
    return math.nan, 'none'


def error_distribution(values) -> dict:
    """
    Return the median, p90 (linear interpolation), worst (max), mean and std of ``values``.

    Non-finite values are left out (their count is ``missing``); all None when none is
    left.
    """
    v = np.array([x for x in values if x is not None and math.isfinite(x)], dtype=float)
    out = {'n': int(len(v)), 'missing': len(list(values)) - int(len(v))}
    if not len(v):
        return {**out, **dict.fromkeys(('median_cm', 'p90_cm', 'worst_cm', 'mean_cm',
                                        'std_cm'))}
    return {**out, 'median_cm': float(np.median(v)), 'p90_cm': float(np.percentile(v, 90)),
            'worst_cm': float(np.max(v)), 'mean_cm': float(np.mean(v)),
            'std_cm': float(np.std(v))}


#: The planner's own outcomes that the run outcome already names.
_PLAIN_PLANNER_OUTCOMES = ('', 'running', 'done', 'ceiling')


def outcome_name(result) -> str:
    """
    Return the outcome a run is counted under in the table.

    The run's :class:`~dmp_otsa_ros.sim.loop.RunOutcome` (done, ceiling, aborted,
    timeout), except that an abort the planner itself names with an outcome of its
    own (one a new planner mode may add) is counted under the planner's name.
    """
    name = result.outcome.value
    planner = getattr(result, 'planner_outcome', '')
    if name == 'aborted' and planner not in _PLAIN_PLANNER_OUTCOMES:
        return planner
    return name


def _stats(results, metric: str) -> dict:
    """Summary of one method's runs of one row."""
    n = len(results)
    outcomes = {}
    for r in results:
        name = outcome_name(r)
        outcomes[name] = outcomes.get(name, 0) + 1
    errors, sources = [], {}
    for r in results:
        value, source = run_error_cm(r, metric)
        errors.append(value)
        sources[source] = sources.get(source, 0) + 1
    dist = error_distribution(errors)
    done = [e for r, e in zip(results, errors) if r.outcome == 'done']
    done_dist = error_distribution(done)
    landed = sum(1 for r in results if r.landed)
    td = [r.touchdown_error_m * 100.0 for r in results if math.isfinite(r.touchdown_error_m)]
    return {
        'runs': n, 'outcomes': outcomes,
        'landed_on_pad': landed, 'landing_rate': landed / n if n else None,
        'median_cm': dist['median_cm'], 'p90_cm': dist['p90_cm'],
        'worst_cm': dist['worst_cm'], 'mean_cm': dist['mean_cm'], 'std_cm': dist['std_cm'],
        'errors_cm': [None if not math.isfinite(e) else round(e, 3) for e in errors],
        'run_outcomes': [outcome_name(r) for r in results],
        'error_sources': sources,
        'done_mean_cm': done_dist['mean_cm'], 'done_std_cm': done_dist['std_cm'],
        'touchdown_mean_cm': float(np.mean(td)) if td else None,
        'duration_mean_s': float(np.mean([r.duration_s for r in results])),
        'max_tau_s': float(max(r.max_tau_s for r in results)),
        'longest_x_nominal': _longest(results),
    }


def _longest(results):
    """Return the longest maneuver of ``results`` over its nominal duration (None if none)."""
    ratios = [r.duration_s / r.nominal_s for r in results
              if math.isfinite(r.nominal_s) and r.nominal_s > 0.0]
    return float(max(ratios)) if ratios else None


def _num(value, digits: int = 1) -> str:
    return '-' if value is None else f'{value:.{digits}f}'


def _outcome_text(outcomes: dict) -> str:
    order = sorted(outcomes, key=lambda k: (k != 'done', k))
    return ', '.join(f'{outcomes[k]} {k}' for k in order)


def _sources_text(sources: dict) -> str:
    names = {'touchdown': 'td', 'end': 'end', 'none': 'none'}
    return ' + '.join(f'{sources[k]} {names[k]}' for k in ('touchdown', 'end', 'none')
                      if sources.get(k))


def _paper_cell(paper: dict, mode: str) -> str:
    value = paper.get(mode)
    if value is None:
        return '-'
    return f'{value:.2f}' if isinstance(value, float) else str(value)


def _metric_text(metric: str, level) -> str:
    if metric == 'landed':
        return 'touchdown err (cm)'
    if metric == 'touchdown':
        return 'touchdown err (cm)' if level is None else f'F/mg={level:g}: touchdown err (cm)'
    return 'end-of-maneuver err (cm)'


TABLE_HEAD = ('experiment', 'metric', 'method', 'paper', 'landed', 'median', 'p90', 'worst',
              'mean ± std', 'longest', 'outcomes', 'errors from')


def _table(rows, modes) -> str:
    body = []
    for r in rows:
        for k, mode in enumerate(modes):
            st = r[mode]
            mean = '-' if st['mean_cm'] is None else f"{st['mean_cm']:.1f} ± {st['std_cm']:.1f}"
            body.append((r['experiment'] if k == 0 else '', r['metric'] if k == 0 else '',
                         mode_name(mode), r['paper'].get(mode, '-'),
                         f"{st['landed_on_pad']}/{st['runs']}", _num(st['median_cm']),
                         _num(st['p90_cm']), _num(st['worst_cm']), mean,
                         '-' if st['longest_x_nominal'] is None else
                         f"{st['longest_x_nominal']:.2f}x",
                         _outcome_text(st['outcomes']), _sources_text(st['error_sources'])))
    widths = [max(len(str(x[i])) for x in [TABLE_HEAD] + body) for i in range(len(TABLE_HEAD))]
    line = '  '.join('-' * w for w in widths)
    out = ['  '.join(str(h).ljust(w) for h, w in zip(TABLE_HEAD, widths)).rstrip(), line]
    for b in body:
        out.append('  '.join(str(c).ljust(w) for c, w in zip(b, widths)).rstrip())
    return '\n'.join(out)


TABLE_NOTE = textwrap.fill(
    'landed: runs that touched down on the pad. median, p90 (linear interpolation), worst '
    '(max), mean ± std (cm): over ALL runs of the row; "errors from": how many runs count '
    'with their touchdown error (td) and how many with their end-of-maneuver error (end: '
    'the end-of-maneuver rows, and runs without a touchdown, e.g. a ceiling abort); none: '
    'never started, left out. longest: the longest maneuver of the row over its nominal '
    'duration (tau at the start). ceiling = the planner aborted as tau exceeded tau_max; '
    'off_track = DMP-OTSA-R aborted as the vehicle left its reference by max_residual.', 99)


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    wall0 = time.perf_counter()
    cpu0 = time.process_time()
    modes = args.modes or available_modes()
    jobs = args.jobs or cpu_count()
    try:
        directory = args.scenario_dir or scenario_dir()
        plan = build_plan(directory, args.quick, args.runs)
    except ScenarioError as exc:
        print(f'reproduce_paper: {exc}', file=sys.stderr)
        return 2
    tasks = _tasks(plan, modes)
    total = len(tasks)
    runs = plan[0][2].runs if plan else 0
    print(f'reproduce_paper: {total} landings ({runs} seeds a row, modes '
          f'{",".join(modes)}, {jobs} jobs) from {directory}'
          + (' (quick set)' if args.quick else ''), file=sys.stderr)
    flown = fly(tasks, jobs, _Progress(total))

    rows, all_runs, keep = [], [], {}
    sim_time = run_wall = run_cpu = 0.0
    slowest = math.inf
    by_row = [{mode: [] for mode in modes} for _ in plan]
    cpu_of = {}
    for (_, row, sc, mode, seed, record, _), (r, cpu) in zip(tasks, flown):
        by_row[row][mode].append(r)
        cpu_of[id(r)] = cpu
        sim_time += r.sim_time_s
        run_wall += r.wall_time_s
        run_cpu += cpu
        if r.outcome == 'done':    # a whole landing, not a cut-short run
            slowest = min(slowest, r.speedup)
        if record:
            keep[(plan[row][0][0], mode)] = (r, push_phase(sc, seed))
    for k, ((stem, label, metric, paper), level, sc) in enumerate(plan):
        row = {'experiment': label, 'scenario': stem, 'level': level,
               'metric': _metric_text(metric, level), 'metric_kind': metric,
               'tracker': uses_tracker(sc), 'seeds': sc.run_seeds(),
               'paper': {m: _paper_cell(paper, m) for m in modes},
               'paper_noa': _paper_cell(paper, 'noa'), 'paper_otsa': _paper_cell(paper, 'otsa')}
        for mode in modes:
            results = by_row[k][mode]
            row[mode] = _stats(results, metric)
            for r in results:
                m = r.metrics()
                m['experiment'] = stem
                m['level'] = level
                m['cpu_time_s'] = round(cpu_of[id(r)], 4)
                all_runs.append(m)
        rows.append(row)

    speedup = sim_time / run_wall if run_wall > 0 else math.inf
    print(_table(rows, modes))
    print(TABLE_NOTE)
    print()
    print(f'{total} landings, {sim_time:.0f} s simulated in {run_wall:.1f} s of landing wall '
          f'time ({run_cpu:.1f} CPU s) on {jobs} jobs: speed-up {speedup:.0f}x real time '
          f'per landing (slowest complete landing {slowest:.0f}x)')

    figures = []
    if not args.no_figures:
        os.makedirs(args.out, exist_ok=True)
        figures = _figures(args.out, keep, rows, modes)
        print('figures: ' + ', '.join(figures))
    wall = time.perf_counter() - wall0
    print(f'wall time {wall:.1f} s')
    summary = {
        'tool': 'reproduce_paper', 'quick': bool(args.quick), 'landings': total,
        'modes': list(modes), 'runs_per_row': runs, 'jobs': jobs,
        'sim_time_s': round(sim_time, 3), 'run_wall_time_s': round(run_wall, 3),
        'run_cpu_time_s': round(run_cpu, 3),
        'main_cpu_time_s': round(time.process_time() - cpu0, 3),
        'wall_time_s': round(wall, 3), 'speedup': round(speedup, 1),
        'slowest_speedup': round(slowest, 1),
        'rows': rows, 'runs': all_runs, 'figures': figures,
    }
    if not args.no_figures:
        with open(os.path.join(args.out, 'results.json'), 'w', encoding='utf-8') as f:
            json.dump(summary, f, indent=1)
    if args.json:
        print(json.dumps(summary, separators=(',', ':')))
    return 0


def push_phase(scenario, seed: int):
    """Return the start phase drawn for the first phase-triggered push of a run, or None."""
    for item in scenario.make_disturbances(seed).items:
        if getattr(item, 'start_phase', None) is not None:
            return float(item.start_phase)
    return None


# -- figures -----------------------------------------------------------------------------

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


def _figures(out: str, keep: dict, rows, modes) -> list:
    """Write the figures; ``keep[(stem, mode)]`` = (recorded result, drawn push phase)."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    written = []

    def save(fig, name):
        path = os.path.join(out, name)
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path)

    # Fig. 3: IV-B impulse, every method
    fig3 = [m for m in modes if ('ivb_impulse', m) in keep]
    if fig3:
        first, phase = keep[('ivb_impulse', fig3[0])]
        fig = plt.figure(figsize=(12, 8.5))
        ax = fig.add_subplot(2, 2, 1, projection='3d')
        for mode in fig3:
            r = keep[('ivb_impulse', mode)][0]
            _path3d(ax, r, mode_colour(mode), mode_name(mode),
                    reference=mode == ('otsa' if 'otsa' in fig3 else fig3[0]))
        _pad3d(ax, keep[('ivb_impulse', fig3[0])][0])
        ax.set_xlabel('x (m)')
        ax.set_ylabel('y (m)')
        ax.set_zlabel('z (m)')
        ax.set_title('(a) 3-D path, reference dashed; push: arrow')
        ax.legend(fontsize=7, loc='upper right')
        ax = fig.add_subplot(2, 2, 2)
        for mode in fig3:
            r = keep[('ivb_impulse', mode)][0]
            s = r.series
            m = s['planning'] > 0.5
            for k, style in zip(range(3), ('-', '--', ':')):
                ax.plot(s['t'][m], s['sp_velocity'][m, k], style, color=mode_colour(mode),
                        label=f'{mode_name(mode)} v{"xyz"[k]}')
            _shade(ax, r)
        ax.set_xlabel('t (s)')
        ax.set_ylabel('velocity setpoint (m/s)')
        ax.set_title('(b) reference velocities; push window shaded')
        ax.legend(fontsize=7, ncol=2)
        for idx, (key, ylabel, title) in enumerate(
                (('s', 'phase s', '(c) phase variable'),
                 ('tau', 'tau (s)', '(d) temporal scaling factor'))):
            ax = fig.add_subplot(2, 2, 3 + idx)
            for mode in fig3:
                r = keep[('ivb_impulse', mode)][0]
                s = r.series
                m = s['planning'] > 0.5
                ax.plot(s['t'][m], s[key][m], color=mode_colour(mode), label=mode_name(mode))
                _shade(ax, r)
            ax.set_xlabel('t (s)')
            ax.set_ylabel(ylabel)
            ax.set_title(title)
            ax.legend(fontsize=8)
        fig.suptitle('IV-B stationary goal, F = [-1, 1, 0] N for 3 s from s = '
                     f'{_phase_text(phase, 0.2, first.seed)} (cf. paper Fig. 3)')
        fig.tight_layout()
        save(fig, 'fig3_ivb_impulse.png')

    # Fig. 4: wind sweep
    sweep = [r for r in rows if r['scenario'] == 'ivb_wind_sweep']
    if sweep:
        fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
        levels = [r['level'] for r in sweep]
        for k, mode in enumerate(modes):
            mean = [r[mode]['done_mean_cm'] if r[mode]['done_mean_cm'] is not None else np.nan
                    for r in sweep]
            std = [r[mode]['done_std_cm'] if r[mode]['done_std_cm'] is not None else np.nan
                   for r in sweep]
            axes[0].errorbar(levels, mean, yerr=std, color=mode_colour(mode), marker='o',
                             capsize=3, label=mode_name(mode))
            axes[1].plot(levels, std, color=mode_colour(mode), marker='o',
                         label=mode_name(mode))
            for lv, r in zip(levels, sweep):
                bad = r[mode]['runs'] - r[mode]['outcomes'].get('done', 0)
                if bad:
                    axes[0].annotate(f'{bad}/{r[mode]["runs"]} not done', (lv, 0),
                                     textcoords='offset points', xytext=(0, 12 + 12 * k),
                                     fontsize=7, color=mode_colour(mode), ha='center')
        axes[0].set_yscale('symlog', linthresh=10.0)
        axes[0].set_ylim(bottom=0.0)      # the 'not done' notes sit at 0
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

    # Fig. 5 and 6: IV-C moving goal (OTSA as Fig. 5, NOA as Fig. 6; others like Fig. 5)
    for mode in modes:
        if ('ivc_moving_goal', mode) not in keep:
            continue
        r, phase = keep[('ivc_moving_goal', mode)]
        number = 6 if mode == 'noa' else 5
        name = f'fig{number}_ivc_{mode}.png'
        s = r.series
        m = s['planning'] > 0.5
        fig = plt.figure(figsize=(13, 4.4))
        ax = fig.add_subplot(1, 3, 1, projection='3d')
        _path3d(ax, r, mode_colour(mode), mode_name(mode))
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
            ax.plot(s['t'][m], s['sp_velocity'][m, k], style, color=mode_colour(mode),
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
        ax2.plot(s['t'][m], s['tau'][m], color=mode_colour(mode), label='tau')
        ax2.set_ylabel('tau (s)', color=mode_colour(mode))
        _shade(ax, r)
        ax.set_title('(c) phase and temporal scaling')
        fig.suptitle(f'IV-C moving goal, {mode_name(mode)}: F = [2, 0, 0] N for 2 s from '
                     f's = {_phase_text(phase, 0.05, r.seed)} (cf. paper Fig. {number})')
        fig.tight_layout()
        save(fig, name)

    if rows:
        save(_distribution_figure(plt, rows, modes), 'fig_error_distributions.png')
    return written


def _phase_text(phase, paper: float, seed: int) -> str:
    if phase is None or abs(phase - paper) < 5e-4:
        return f'{paper:g}'
    return f"{phase:.3f} (seed {seed}'s draw; paper {paper:g})"


def _distribution_figure(plt, rows, modes):
    """Every row's errors over all runs, per mode: box, the runs as points, landing rate."""
    cols = 4
    nrows = math.ceil(len(rows) / cols)
    fig, axes = plt.subplots(nrows, cols, figsize=(4.0 * cols, 3.3 * nrows), squeeze=False)
    rng = np.random.default_rng(0)      # jitter of the points only
    for ax, row in zip(axes.flat, rows):
        finite = [e for m in modes for e in row[m]['errors_cm'] if e is not None and e > 0]
        low = 10.0 ** math.floor(math.log10(min(finite))) if finite else 0.1
        high = 10.0 ** math.ceil(math.log10(max(finite) * 1.01)) if finite else 10.0
        ticks = []
        for k, mode in enumerate(modes):
            st = row[mode]
            values = np.array([np.nan if e is None else max(e, low) for e in st['errors_cm']])
            ok = np.isfinite(values)
            colour = mode_colour(mode)
            if ok.any():
                ax.boxplot(values[ok], positions=[k], widths=0.5, showfliers=False,
                           medianprops={'color': colour}, whis=(0, 100))
            x = k + rng.uniform(-0.18, 0.18, len(values))
            done = np.array([o == 'done' for o in st['run_outcomes']])
            sel = ok & done
            ax.scatter(x[sel], values[sel], s=9, color=colour, alpha=0.7, zorder=3)
            sel = ok & ~done
            ax.scatter(x[sel], values[sel], s=16, color=colour, marker='x', zorder=3)
            ticks.append(f"{mode_name(mode)}\n{st['landed_on_pad']}/{st['runs']} on pad")
        ax.set_yscale('log')
        ax.set_ylim(low, high)
        ax.set_xticks(range(len(modes)), ticks, fontsize=7)
        ax.set_xlim(-0.6, len(modes) - 0.4)
        ax.set_title(row['experiment'] + ('' if row['level'] is None
                                          else f", F/mg={row['level']:g}"), fontsize=8)
        ax.set_ylabel(row['metric'].split(': ')[-1], fontsize=7)
        ax.grid(alpha=0.3, axis='y')
    for ax in list(axes.flat)[len(rows):]:
        ax.set_visible(False)
    fig.suptitle('Error over all runs of each row (box: quartiles, whiskers: min-max; dots: '
                 'done, x: not done, counted with the end-of-maneuver error); under each '
                 'method: landed on the pad / runs', fontsize=9)
    fig.tight_layout()
    return fig


if __name__ == '__main__':
    sys.exit(main())
