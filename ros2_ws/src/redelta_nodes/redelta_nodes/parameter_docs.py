# Copyright 2026 The redelta authors
# SPDX-License-Identifier: Apache-2.0
"""The parameter tables of docs/nodes.md and docs/bags.md, generated from the nodes'
parameter specs.

Each node's table sits between ``<!-- parameters: NODE -->`` and ``<!-- /parameters -->`` in
a document; this module renders it from ``parameter_specs()`` of the node's module (the
single source of every name, default, range, description and whether it may change at run
time), so the documents cannot drift from the code::

    python -m redelta_nodes.parameter_docs docs/nodes.md docs/bags.md           # rewrite
    python -m redelta_nodes.parameter_docs docs/nodes.md docs/bags.md --check   # exit 1 if stale
"""

import argparse
import importlib
import re
import sys
from pathlib import Path
from typing import List

#: The nodes whose parameters are ParameterSet specs, in the documents' order.
NODES = ('trajectory', 'kinematics', 'distributor', 'plant', 'visualizer', 'recorder', 'replay')
#: Where their tables are.
DOCUMENTS = {'docs/nodes.md': NODES[:5], 'docs/bags.md': NODES[5:]}
_BLOCK = re.compile(r'(<!-- parameters: (\w+) -->\n)(.*?)(<!-- /parameters -->)', re.S)


def _cell(value) -> str:
    if value is None or value == '':
        return '(none)'
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, (list, tuple)):
        return '[' + ', '.join(_cell(v) for v in value) + ']'
    if isinstance(value, str):
        return f"'{value}'"
    return f'{value:g}' if isinstance(value, float) else str(value)


def parameter_table(node: str) -> str:
    """The markdown table of ``node``'s parameters (one row per spec, in declaration order)."""
    specs = importlib.import_module(f'redelta_nodes.{node}_node').parameter_specs()
    lines = ['| parameter | default | range | changes | description |',
             '|---|---|---|---|---|']
    for spec in specs:
        bounds = '' if spec.range is None else f'{_cell(spec.range[0])} .. {_cell(spec.range[1])}'
        changes = 'at start' if spec.read_only else 'at run time'
        text = ' '.join(spec.description.split()).replace('|', '\\|')
        default = [] if spec.kind and spec.default is None else spec.default
        lines.append(f'| `{spec.name}` | {_cell(default)} | {bounds} | {changes} | '
                     f'{text} |')
    return '\n'.join(lines) + '\n'


def render(text: str) -> str:
    """``text`` with every parameter block rendered anew."""
    return _BLOCK.sub(lambda m: m.group(1) + parameter_table(m.group(2)) + m.group(4), text)


def blocks(text: str) -> List[str]:
    """The node names of the parameter blocks in ``text``."""
    return [m.group(2) for m in _BLOCK.finditer(text)]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('documents', nargs='+', help='the markdown files holding the blocks')
    parser.add_argument('--check', action='store_true',
                        help='exit 1 (naming the stale tables) instead of rewriting')
    args = parser.parse_args(argv)
    status = 0
    for path in map(Path, args.documents):
        text = path.read_text()
        fresh = render(text)
        if args.check:
            stale = [node for node, old, new in zip(blocks(text), _BLOCK.findall(text),
                                                    _BLOCK.findall(fresh)) if old != new]
            if stale:
                print(f'{path}: parameter tables out of date: {", ".join(stale)} (run python '
                      f'-m redelta_nodes.parameter_docs {path})', file=sys.stderr)
                status = 1
            continue
        path.write_text(fresh)
        print(f'wrote the parameter tables of {", ".join(blocks(fresh))} into {path}')
    return status


if __name__ == '__main__':
    sys.exit(main())
