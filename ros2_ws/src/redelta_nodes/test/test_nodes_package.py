# Copyright 2026 The redelta authors
# SPDX-License-Identifier: Apache-2.0
"""redelta_nodes as a package (colcon test): one node per module, each with ``main(args=None)``
and (for those with parameters) ``parameter_specs()`` whose names are unique and whose
defaults pass their own checks; setup.py declares a console script for each.
"""

import importlib
import inspect
import re
from pathlib import Path

HERE = Path(__file__).resolve().parents[1]
NODES = ('trajectory', 'kinematics', 'distributor', 'plant', 'recorder', 'replay',
         'visualizer')


def console_scripts():
    text = (HERE / 'setup.py').read_text()
    return dict(re.findall(r"'(\w+) = redelta_nodes\.(\w+):main'", text))


def test_every_node_has_its_module_main_and_console_script():
    scripts = console_scripts()
    for node in NODES:
        module = importlib.import_module(f'redelta_nodes.{node}_node')
        assert list(inspect.signature(module.main).parameters) == ['args'], node
        assert scripts[node] == f'{node}_node', node
    assert scripts['container'] == 'container'


def test_parameter_specs_are_unique_and_their_defaults_valid():
    from redelta_nodes.parameters import ARRAY_KINDS
    for node in NODES:
        specs = importlib.import_module(f'redelta_nodes.{node}_node').parameter_specs()
        names = [s.name for s in specs]
        assert len(names) == len(set(names)), node
        for spec in specs:
            assert spec.description, (node, spec.name)
            if spec.kind in ARRAY_KINDS or spec.check is None or not spec.default:
                continue
            assert spec.check(spec.default) is None, (node, spec.name)
            if spec.range is not None and not isinstance(spec.default, bool):
                assert spec.range[0] <= spec.default <= spec.range[1], (node, spec.name)
