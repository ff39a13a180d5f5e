"""Docstring style (PEP 257, ament_pep257's convention) with pydocstyle.

setup.cfg's [pydocstyle] holds ament_pep257's default ignore list; this checks
the package, the tests, the benchmarks, the launch files and setup.py.
"""

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PATHS = ['dmp_otsa_ros', 'test', 'benchmarks', 'launch', 'setup.py']

pytest.importorskip('pydocstyle',
                    reason="pydocstyle is in the 'test' extra: pip install -e '.[test]'")


@pytest.mark.linter
def test_pep257():
    run = subprocess.run([sys.executable, '-m', 'pydocstyle', *PATHS], cwd=ROOT,
                         capture_output=True, text=True)
    assert run.returncode == 0, f'pydocstyle found problems:\n{run.stdout}{run.stderr}'
