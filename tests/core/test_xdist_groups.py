"""make test's distribution (tests/conftest.py, the Makefile's XDIST): each module's tests on one
pytest-xdist worker, so that a module-scoped run (a chain, a demo) is made once, and the tiers
handed out in TIER_ORDER.  Under pytest 9.2, pytest-xdist before 3.9 drops the groups without
a word (pytest-dev/pytest-xdist#1386): each module would run on both workers, its fixtures
twice.
"""

import re
import sys
from collections import defaultdict

from conftest import REPO, TIER_ORDER

from redelta_bringup.processes import run_child

# three quick modules of several tests each
MODULES = ('tests/core/test_linkage.py', 'tests/core/test_stiffness.py',
           'tests/core/test_cycle_path.py')


def make_variable(name):
    """The value of ``NAME ?= value`` in the Makefile, split into arguments."""
    text = (REPO / 'Makefile').read_text()
    match = re.search(rf'^{name} \?= (.*)$', text, re.MULTILINE)
    assert match, f'Makefile: no {name} ?='
    return match.group(1).split()


def run_pytest(*args):
    result = run_child([sys.executable, '-m', 'pytest', '-p', 'no:cacheprovider', *args],
                       cwd=REPO, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    return result.stdout


def test_each_module_runs_on_one_worker():
    output = run_pytest(*make_variable('XDIST'), '-v', *MODULES)
    workers = defaultdict(set)
    for worker, nodeid in re.findall(r'\[(gw\d+)\] \[\s*\d+%\] PASSED (\S+)', output):
        workers[nodeid.split('::')[0]].add(worker)
    assert set(workers) == set(MODULES), output[-3000:]
    assert all(len(seen) == 1 for seen in workers.values()), dict(workers)


def test_the_tiers_are_collected_in_their_order():
    one_each = {'core': MODULES[0], 'node': 'tests/node/test_rolling_window.py',
                'integration': 'tests/integration/test_time_optimal_chain.py'}
    listed = run_pytest('--collect-only', '-q', *(one_each[t] for t in reversed(TIER_ORDER)))
    tiers = [line.split('/')[1] for line in listed.splitlines() if line.startswith('tests/')]
    first = [tier for k, tier in enumerate(tiers) if k == 0 or tiers[k - 1] != tier]
    assert first == list(TIER_ORDER), first
