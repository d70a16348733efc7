# Copyright 2026 The redelta authors
# SPDX-License-Identifier: Apache-2.0
"""redelta_bringup as a package (colcon test): its launch files compile and name only nodes
that redelta_nodes provides, and setup.py installs every configuration folder of the
repository.
"""

import ast
import re
from pathlib import Path

HERE = Path(__file__).resolve().parents[1]
REPO = HERE.parents[2]
NODE_SCRIPTS = ('trajectory', 'kinematics', 'distributor', 'plant', 'recorder', 'replay',
                'visualizer', 'container')


def test_launch_files_compile_and_run_known_executables():
    files = sorted((HERE / 'launch').glob('*.launch.py'))
    assert files
    for path in files:
        text = path.read_text()
        ast.parse(text, str(path))
        # Node(executable='...') or the chain's node('name', ...) helper
        executables = re.findall(r"(?:executable=|\bnode\()['\"](\w+)['\"]", text)
        assert executables and set(executables) <= set(NODE_SCRIPTS), (path.name, executables)


def test_every_config_folder_is_installed():
    setup = (HERE / 'setup.py').read_text()
    installed = set(re.findall(r"config_files\('(\w+)'", setup))
    folders = {p.name for p in (REPO / 'config').iterdir() if p.is_dir()}
    assert folders == installed, (folders, installed)
