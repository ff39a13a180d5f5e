"""Every ``file::test`` that docs/fault_matrix.md and docs/sitl.md name exists."""

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ['docs/fault_matrix.md', 'docs/sitl.md', 'docs/setpoint_gate.md']


def _functions(path: Path) -> set:
    tree = ast.parse(path.read_text(encoding='utf-8'))
    return {n.name for n in ast.walk(tree) if isinstance(n, ast.FunctionDef)}


def _resolve(name: str):
    """Find ``name`` (``x.py``, ``ros/x.py`` or ``test/ros/x.py``) under test/."""
    name = name[len('test/'):] if name.startswith('test/') else name
    hits = [p for p in (ROOT / 'test').rglob(Path(name).name)
            if p.as_posix().endswith('/' + name)]
    return hits


@pytest.mark.parametrize('doc', DOCS)
def test_every_named_test_exists(doc):
    text = (ROOT / doc).read_text(encoding='utf-8')
    refs = set(re.findall(r'([\w/]+\.py)::(\w+)', text))
    if doc == 'docs/fault_matrix.md':
        assert len(refs) > 50
    missing = []
    for name, test in sorted(refs):
        hits = _resolve(name)
        if not any(test in _functions(p) for p in hits):
            missing.append(f'{name}::{test}')
    assert not missing, f'{doc} names tests that do not exist: {missing}'
