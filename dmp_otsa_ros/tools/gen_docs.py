"""
Generate the parameter tables of ``docs/nodes.md`` from the ``ParamSpec`` tables.

Each node's table sits between two markers in ``docs/nodes.md``::

    <!-- BEGIN GENERATED parameters: planner_node -->
    ...
    <!-- END GENERATED parameters: planner_node -->

and is rebuilt from the same table the node declares its parameters from, so a
name, default, range, unit or description is written once, in the code.
Nothing here imports ROS; the bridge's table needs pymavlink.

Usage::

    python -m dmp_otsa_ros.tools.gen_docs            # rewrite docs/nodes.md in place
    python -m dmp_otsa_ros.tools.gen_docs --check    # exit 1 if it is stale
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path
from typing import Callable, Dict, Iterable, Sequence

from dmp_otsa_ros.core.params import ParamSpec

__all__ = ['NODE_TABLES', 'DEFAULT_DOC', 'specs_of', 'table', 'render', 'main']

DEFAULT_DOC = Path(__file__).resolve().parents[2] / 'docs' / 'nodes.md'


def _planner_node() -> Sequence[ParamSpec]:
    from dmp_otsa_ros.core.params import PLANNER_PARAM_SPECS
    from dmp_otsa_ros.core.plan_view import PLAN_VIEW_SPECS
    from dmp_otsa_ros.core.supervisor import SUPERVISOR_PARAM_SPECS
    return tuple(PLANNER_PARAM_SPECS.values()) + tuple(SUPERVISOR_PARAM_SPECS.values()) + \
        tuple(PLAN_VIEW_SPECS.values())


def _goal_tracker_node() -> Sequence[ParamSpec]:
    from dmp_otsa_ros.nodes.goal_tracker_config import SPECS
    return SPECS


def _dynamics_node() -> Sequence[ParamSpec]:
    from dmp_otsa_ros.nodes.dynamics_config import SPECS
    return SPECS


def _mavlink_bridge_node() -> Sequence[ParamSpec]:
    from dmp_otsa_ros.mavlink.config import BRIDGE_PARAM_SPECS
    return tuple(BRIDGE_PARAM_SPECS.values())


#: node name -> a function returning the parameter table the node declares.
NODE_TABLES: Dict[str, Callable[[], Sequence[ParamSpec]]] = {
    'planner_node': _planner_node,
    'goal_tracker_node': _goal_tracker_node,
    'dynamics_node': _dynamics_node,
    'mavlink_bridge_node': _mavlink_bridge_node,
}

_BLOCK = re.compile(
    r'(<!-- BEGIN GENERATED parameters: (?P<node>\w+) -->\n)(?P<body>.*?)'
    r'(<!-- END GENERATED parameters: (?P=node) -->)', re.S)


def specs_of(node: str) -> Sequence[ParamSpec]:
    """Return the parameter table of ``node`` (a key of :data:`NODE_TABLES`)."""
    try:
        return NODE_TABLES[node]()
    except KeyError:
        raise ValueError(f'no parameter table for node {node!r}; known: '
                         f'{sorted(NODE_TABLES)}') from None


def _value(v) -> str:
    if isinstance(v, bool):
        return 'true' if v else 'false'
    if isinstance(v, str):
        return f'"{v}"'
    if isinstance(v, (tuple, list)):
        return '[' + ', '.join(_value(x) for x in v) + ']'
    return repr(v)


def _cell(text: str) -> str:
    return text.replace('|', '\\|').replace('\n', ' ')


def table(specs: Iterable[ParamSpec]) -> str:
    """Return the Markdown table of ``specs``: name, default, allowed values, unit, meaning."""
    lines = ['| parameter | default | allowed | unit | meaning |',
             '| --- | --- | --- | --- | --- |']
    for s in specs:
        lines.append(f'| `{s.name}` | `{_value(s.default)}` | {_cell(s.range_text())} | '
                     f'{_cell(s.unit)} | {_cell(s.description)} |')
    return '\n'.join(lines) + '\n'


def render(text: str, nodes: Iterable[str] | None = None) -> str:
    """Return ``text`` with the generated blocks (of ``nodes``, default all) rebuilt."""
    wanted = None if nodes is None else set(nodes)

    def replace(m: re.Match) -> str:
        node = m.group('node')
        if wanted is not None and node not in wanted:
            return m.group(0)
        return m.group(1) + table(specs_of(node)) + m.group(4)
    return _BLOCK.sub(replace, text)


def blocks(text: str) -> list:
    """Return the node names of the generated blocks in ``text``, in order."""
    return [m.group('node') for m in _BLOCK.finditer(text)]


def main(argv=None) -> int:
    """Rewrite (or with ``--check`` verify) the generated tables; return the exit status."""
    ap = argparse.ArgumentParser(prog='python -m dmp_otsa_ros.tools.gen_docs',
                                 description=__doc__.strip().split('\n\n')[0])
    ap.add_argument('--check', action='store_true',
                    help='do not write; exit 1 if the file is out of date')
    ap.add_argument('--file', type=Path, default=DEFAULT_DOC, help='default: docs/nodes.md')
    args = ap.parse_args(argv)
    text = args.file.read_text(encoding='utf-8')
    new = render(text)
    if new == text:
        print(f'{args.file}: up to date ({len(blocks(text))} tables)')
        return 0
    if args.check:
        print(f'{args.file}: stale; run python -m dmp_otsa_ros.tools.gen_docs')
        return 1
    args.file.write_text(new, encoding='utf-8')
    print(f'{args.file}: rewrote {len(blocks(text))} tables')
    return 0


if __name__ == '__main__':
    sys.exit(main())
