# Copyright 2026 The redelta authors
# SPDX-License-Identifier: Apache-2.0
"""redelta_lint on a package made to fail each check once, on a clean one, and on itself."""

from pathlib import Path

import pytest

from redelta_lint import CHECKS, main

HERE = Path(__file__).resolve().parents[1]
HEADER = '# Copyright 2026 The redelta authors\n# SPDX-License-Identifier: Apache-2.0\n'
CLEAN = HEADER + '"""A module."""\n\n\ndef answer():\n    """Return 42."""\n    return 42\n'


def make_package(folder, files):
    (folder / 'pkg').mkdir(parents=True)
    (folder / 'package.xml').write_text('<package><license>Apache-2.0</license></package>')
    (folder / 'LICENSE').write_text((HERE / 'LICENSE').read_text())
    for name, text in files.items():
        (folder / name).write_text(text)
    return folder


def test_a_clean_package_passes(tmp_path):
    package = make_package(tmp_path, {'pkg/__init__.py': CLEAN})
    assert {name: check(package) for name, check in CHECKS.items()} == {
        'flake8': [], 'pep257': [], 'copyright': []}


@pytest.mark.parametrize('check, text, expected', [
    ('flake8', HEADER + '"""A module."""\n\nimport os\n', 'F401'),
    ('flake8', HEADER + '"""A module."""\n\nx = ' + '1 + ' * 30 + '1\n', 'E501'),
    ('pep257', CLEAN + '\n\ndef f():\n    """  Padded."""\n', 'D210'),
    ('pep257', CLEAN + "\n\ndef f():\n    '''Single quotes.'''\n", 'D300'),
    ('copyright', CLEAN.replace('# Copyright 2026 The redelta authors\n', ''), 'pkg/bad.py'),
    ('copyright', CLEAN.replace('Apache-2.0', 'MIT'), 'pkg/bad.py'),
])
def test_each_check_names_the_file_and_the_problem(tmp_path, check, text, expected):
    package = make_package(tmp_path, {'pkg/__init__.py': CLEAN, 'pkg/bad.py': text})
    problems = CHECKS[check](package)
    assert len(problems) == 1 and expected in problems[0] and 'bad.py' in problems[0], problems
    assert main([str(package)]) == 1


def test_a_package_without_the_licence_text_fails(tmp_path):
    package = make_package(tmp_path, {'pkg/__init__.py': CLEAN})
    (package / 'LICENSE').unlink()
    assert any('LICENSE' in problem for problem in CHECKS['copyright'](package))


@pytest.mark.parametrize('check', sorted(CHECKS))
def test_this_package(check):
    problems = CHECKS[check](HERE)
    assert not problems, '\n'.join(problems)
