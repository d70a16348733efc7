"""config/nodes/*.yaml against the nodes' parameter specs, the single source of every
parameter: each key the file sets is declared by the node, with the same default, so a node
started without the file behaves as with it."""

import importlib

import pytest
import yaml
from node_support import NODES

# Chosen by the file, required or empty in the code on purpose: a node must be told its
# robot; the trajectory's task is none (hold) unless given; the files run on sim time.
CHOSEN_BY_THE_FILE = {'robot', 'task', 'use_sim_time'}


@pytest.mark.parametrize('node', ['distributor', 'kinematics', 'plant', 'trajectory',
                                  'visualizer', 'recorder', 'replay'])
def test_the_parameter_file_holds_the_code_defaults(node):
    specs = importlib.import_module(f'redelta_nodes.{node}_node').parameter_specs()
    # an array that may be empty defaults to the empty list (None in the spec)
    defaults = {spec.name: [] if spec.kind and spec.default is None else spec.default
                for spec in specs}
    values = yaml.safe_load((NODES / f'{node}.yaml').read_text())['/**']['ros__parameters']
    unknown = set(values) - set(defaults) - {'use_sim_time'}
    assert not unknown, f'{node}.yaml sets undeclared parameters {sorted(unknown)}'
    differ = {name: (values[name], defaults[name]) for name in set(values) & set(defaults)
              if name not in CHOSEN_BY_THE_FILE
              and values[name] != (list(defaults[name]) if isinstance(defaults[name], tuple)
                                   else defaults[name])}
    assert not differ, f'{node}.yaml (file, code): {differ}'
    for name in CHOSEN_BY_THE_FILE & set(values):
        assert values[name] not in ('', None), name
