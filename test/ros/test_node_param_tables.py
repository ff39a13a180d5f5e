"""Each node declares exactly the parameter table that docs/nodes.md is generated from."""

import importlib

import pytest

from dmp_otsa_ros.tools import gen_docs


@pytest.mark.parametrize('node', sorted(gen_docs.NODE_TABLES))
def test_node_declares_the_documented_table(node):
    module = importlib.import_module(f'dmp_otsa_ros.nodes.{node}')
    declared = list(module.SPECS)
    if node == 'mavlink_bridge_node':      # declared apart: it may be '' (no signing)
        declared.append(module.KEY_SPEC)
    assert sorted(s.name for s in declared) == sorted(s.name for s in gen_docs.specs_of(node))
    assert {s.name: s for s in declared} == {s.name: s for s in gen_docs.specs_of(node)}
