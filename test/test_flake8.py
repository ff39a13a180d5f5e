"""
flake8 over the whole repository, configured by setup.cfg's [flake8] (99 columns).

The ament_python way (ament_flake8's test_flake8.py), with the PyPI flake8 of the
``test`` extra, so it runs in a venv without a ROS install.
"""

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

pytest.importorskip('flake8', reason="flake8 is in the 'test' extra: pip install -e '.[test]'")


@pytest.mark.linter
def test_flake8():
    run = subprocess.run([sys.executable, '-m', 'flake8', '.'], cwd=ROOT,
                         capture_output=True, text=True)
    assert run.returncode == 0, f'flake8 found problems:\n{run.stdout}{run.stderr}'
