"""The parameter tables of docs/nodes.md and docs/bags.md are those the code's specs generate
(fails when stale)."""

import importlib

from conftest import REPO

from redelta_nodes import parameter_docs

DOC = REPO / 'docs' / 'nodes.md'


def test_the_documents_hold_a_fresh_table_for_every_node():
    found = []
    for name, nodes in parameter_docs.DOCUMENTS.items():
        text = (REPO / name).read_text()
        assert parameter_docs.blocks(text) == list(nodes), name
        assert parameter_docs.render(text) == text, (
            f'{name}: parameter tables out of date; run make docs')
        assert parameter_docs.main([str(REPO / name), '--check']) == 0
        found += nodes
    assert found == list(parameter_docs.NODES)


def test_a_changed_default_makes_the_table_stale(monkeypatch, tmp_path, capsys):
    from dataclasses import replace
    module = importlib.import_module('redelta_nodes.plant_node')
    specs = module.parameter_specs()
    changed = [replace(s, default=7) if s.name == 'clock_period_steps' else s for s in specs]
    monkeypatch.setattr(module, 'parameter_specs', lambda: changed)
    copy = tmp_path / 'nodes.md'
    copy.write_text(DOC.read_text())
    assert parameter_docs.main([str(copy), '--check']) == 1
    assert 'plant' in capsys.readouterr().err
    assert parameter_docs.main([str(copy)]) == 0
    assert '| `clock_period_steps` | 7 |' in copy.read_text()
