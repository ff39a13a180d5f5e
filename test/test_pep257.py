"""
Docstring style (PEP 257, ament_pep257's convention) with pydocstyle.

setup.cfg's [pydocstyle] holds ament_pep257's default ignore list; this checks
the package, the tests, the benchmarks, the launch files and setup.py.
"""

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PATHS = ['dmp_otsa_ros', 'test', 'benchmarks', 'launch', 'setup.py']
# Being rewritten by issue 11's one-simulation-loop change: checked once that lands.
NOT_YET: set = set()

pytest.importorskip('pydocstyle',
                    reason="pydocstyle is in the 'test' extra: pip install -e '.[test]'")


def _files():
    for top in PATHS:
        path = ROOT / top
        found = [path] if path.is_file() else sorted(path.rglob('*.py'))
        for f in found:
            rel = f.relative_to(ROOT).as_posix()
            if rel not in NOT_YET and not any(p.startswith(('.', '_')) and p != '__init__.py'
                                              for p in f.relative_to(ROOT).parts):
                yield rel


@pytest.mark.linter
def test_pep257():
    files = list(_files())
    assert len(files) > 50
    run = subprocess.run([sys.executable, '-m', 'pydocstyle', *files], cwd=ROOT,
                         capture_output=True, text=True)
    assert run.returncode == 0, f'pydocstyle found problems:\n{run.stdout}{run.stderr}'
