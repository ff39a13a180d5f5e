r"""
Run a pytest command N times while two CPU burners keep both cores busy.

::

    python benchmarks/under_load.py [--runs 3] [--burners 2] [--burn-limit S] \\
        [--] test/core test/sim test/ros

Starts ``--burners`` processes that spin on the CPU (each stops by itself after
``--burn-limit`` s, default 1800, and is also stopped when this script ends),
then runs ``python -m pytest -q <args>`` ``--runs`` times in a row (with this
interpreter, in the repository, ``PYTHONPATH`` = the repository) and prints each
run's exit status, its pytest summary line and its duration, then the load
average. Exit status 0 when every run passed.

The burners run at normal priority: the tests compete for the cores as they
would on a shared CI machine. Each pytest run gets a ``ROS_DOMAIN_ID`` of its own
(unless one is set), as test/conftest.py would give it.
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def burn(seconds: float) -> None:
    """Keep one core busy for ``seconds`` (then return: a burner stops by itself)."""
    end = time.monotonic() + seconds
    x = 0
    while time.monotonic() < end:
        for _ in range(10000):
            x = (x * 1103515245 + 12345) & 0x7FFFFFFF


def _summary(output: str) -> str:
    lines = [line for line in output.strip().splitlines() if line.strip()]
    for line in reversed(lines):
        if ' passed' in line or ' failed' in line or ' error' in line:
            return line.strip('= ').strip()
    return lines[-1] if lines else '(no output)'


def main(argv=None) -> int:
    """Burn, run, report (module docstring)."""
    p = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    p.add_argument('--runs', type=int, default=3)
    p.add_argument('--burners', type=int, default=2)
    p.add_argument('--burn-limit', type=float, default=1800.0,
                   help='a burner stops by itself after this many seconds')
    p.add_argument('--log', default=None, help='append every run\'s full output here')
    p.add_argument('pytest_args', nargs='*', default=['test/core', 'test/sim', 'test/ros'])
    args = p.parse_args(argv)
    burners = [multiprocessing.Process(target=burn, args=(args.burn_limit,), daemon=True)
               for _ in range(args.burners)]
    for b in burners:
        b.start()
    env = dict(os.environ)
    env['PYTHONPATH'] = os.pathsep.join([str(ROOT)] + [x for x in [env.get('PYTHONPATH')]
                                                       if x])
    results = []
    try:
        print(f'{args.burners} CPU burners running (pids '
              f'{", ".join(str(b.pid) for b in burners)}), at most {args.burn_limit:g} s; '
              f'{os.cpu_count()} cores', flush=True)
        for k in range(1, args.runs + 1):
            run_env = dict(env)
            run_env.setdefault('ROS_DOMAIN_ID', str(1 + (os.getpid() + k) % 100))
            t0 = time.monotonic()
            proc = subprocess.run([sys.executable, '-m', 'pytest', '-q', '-p',
                                   'no:cacheprovider', *args.pytest_args], cwd=ROOT,
                                  env=run_env, capture_output=True, text=True)
            duration = time.monotonic() - t0
            alive = sum(b.is_alive() for b in burners)
            ok = proc.returncode == 0
            results.append(ok)
            print(f'run {k}/{args.runs}: {"PASS" if ok else "FAIL"} (exit {proc.returncode}) '
                  f'in {duration:.1f} s, {alive} burners alive, load average '
                  f'{os.getloadavg()[0]:.2f}: {_summary(proc.stdout)}', flush=True)
            if not ok:
                failed = [line for line in proc.stdout.splitlines()
                          if line.startswith(('FAILED', 'ERROR'))]
                for line in failed:
                    print('   ', line, flush=True)
            if args.log:
                with open(args.log, 'a', encoding='utf-8') as f:
                    f.write(f'===== run {k}: exit {proc.returncode}, {duration:.1f} s\n')
                    f.write(proc.stdout + proc.stderr)
    finally:
        for b in burners:
            b.terminate()
        for b in burners:
            b.join(5.0)
    print(f'{sum(results)} of {len(results)} runs passed under load', flush=True)
    return 0 if all(results) else 1


if __name__ == '__main__':
    sys.exit(main())
