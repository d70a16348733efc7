# Copyright 2026 The redelta authors
# SPDX-License-Identifier: Apache-2.0
"""Source checks of a redelta package, run by each package's own tests (``colcon test``).

The same three checks ament_flake8, ament_pep257 and ament_copyright make in a full ROS
install, on the package's Python files (its module, ``test/``, ``setup.py``, launch files):

* ``flake8``: pycodestyle and pyflakes at line length 99 (the project's style).
* ``pep257``: pydocstyle's pep257 convention with ament_pep257's ignores (missing docstrings
  D100-D107, D203, D212, D404) and five more of ours, PEP257_IGNORE: a summary may run over
  two lines (D205, D400), describe rather than command (D401), and start with or name the
  symbol it defines (D402, D403: ``qdot = J pdot``, ``position (3,)``), as numpydoc
  summaries do.
* ``copyright``: every file opens with ``# Copyright <year> <holder>`` and the SPDX identifier
  of the licence in package.xml (Apache-2.0), and the package ships that licence's text.

Each check maps a package folder to a list of problems, one line each naming the file (and
line where there is one); empty when the package passes.  ``python -m redelta_lint DIR...``
runs all three on each folder and exits 1 on any problem.
"""

import re
import subprocess
import sys
from pathlib import Path
from typing import Callable, Dict, List

MAX_LINE_LENGTH = 99
PEP257_IGNORE = ('D100', 'D101', 'D102', 'D103', 'D104', 'D105', 'D106', 'D107', 'D203',
                 'D212', 'D404', 'D205', 'D400', 'D401', 'D402', 'D403')
LICENCE = 'Apache-2.0'
# what the first lines of a file must hold (a shebang may come first)
COPYRIGHT = re.compile(r'^# Copyright (\d{4})(-\d{4})? \S.*$')
SPDX = f'# SPDX-License-Identifier: {LICENCE}'
SKIPPED = ('__pycache__', '.pytest_cache', 'build', 'install', 'log')


def python_files(package: Path) -> List[Path]:
    """The package's Python files, sorted, without caches and colcon's output folders."""
    package = Path(package)
    return sorted(path for path in package.rglob('*.py')
                  if not set(path.relative_to(package).parts) & set(SKIPPED))


def _tool(module: str, arguments: List[str], package: Path) -> List[str]:
    """The output lines of ``python -m module arguments FILES`` (empty: it passed)."""
    files = [str(path) for path in python_files(package)]
    if not files:
        return []
    result = subprocess.run([sys.executable, '-m', module, *arguments, *files],
                            capture_output=True, text=True)
    if result.returncode not in (0, 1):
        return [f'{module} failed ({result.returncode}): {result.stderr.strip()}']
    return [line for line in result.stdout.splitlines() if line.strip()]


def flake8_problems(package: Path) -> List[str]:
    """flake8 at line length 99: one line per problem, ``FILE:LINE:COL: CODE text``."""
    return _tool('flake8', [f'--max-line-length={MAX_LINE_LENGTH}'], package)


def pep257_problems(package: Path) -> List[str]:
    """pydocstyle, pep257 convention less PEP257_IGNORE: ``FILE:LINE where: CODE text``."""
    lines = _tool('pydocstyle', ['--convention=pep257',
                                 f'--add-ignore={",".join(PEP257_IGNORE)}'], package)
    # pydocstyle prints each problem on two lines (where, then what): join them
    return [f'{where.strip()} {what.strip()}' for where, what in zip(lines[::2], lines[1::2])]


def copyright_problems(package: Path) -> List[str]:
    """Files without the copyright line and the SPDX identifier in their first lines, and a
    package whose package.xml or LICENSE disagree with LICENCE.
    """
    package = Path(package)
    problems = []
    for path in python_files(package):
        head = path.read_text(encoding='utf-8', errors='replace').splitlines()[:3]
        if head and head[0].startswith('#!'):
            head = head[1:]
        if len(head) < 2 or not COPYRIGHT.match(head[0]) or head[1] != SPDX:
            problems.append(f'{path}: the first lines are not "# Copyright <year> <holder>" '
                            f'and "{SPDX}"')
    manifest = package / 'package.xml'
    if manifest.exists() and f'<license>{LICENCE}</license>' not in manifest.read_text():
        problems.append(f'{manifest}: no <license>{LICENCE}</license>')
    licence = package / 'LICENSE'
    if not licence.exists() or 'Apache License' not in licence.read_text()[:200]:
        problems.append(f'{licence}: missing or not the {LICENCE} text')
    return problems


CHECKS: Dict[str, Callable[[Path], List[str]]] = {
    'flake8': flake8_problems, 'pep257': pep257_problems, 'copyright': copyright_problems}


def main(argv=None) -> int:
    folders = sys.argv[1:] if argv is None else list(argv)
    failed = False
    for folder in folders:
        for name, check in CHECKS.items():
            problems = check(Path(folder))
            failed |= bool(problems)
            for problem in problems:
                print(f'[{name}] {problem}')
    return 1 if failed else 0
