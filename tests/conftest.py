"""Shared pytest setup for every tier.

Each test run gets a ROS_DOMAIN_ID of its own and localhost-only discovery, set here before any
test module imports rclpy, so that concurrent runs on one machine never see each other, with
the runners' environment (redelta_bringup.processes.runner_environment: the nodes' Fast DDS
profile, and every node ending with the process that started it).

Hypothesis runs under the 'redelta' profile: the same examples on every run and machine
(derandomize), no example database, no per-example deadline (the shared CI machines are too
uneven for one).  Its other caches go to the temporary directory, not to .hypothesis/ in the
working tree.  ``pytest --hypothesis-profile=explore`` draws fresh random examples on every run
instead (same counts), for hunting defects locally.
"""

import os
import sys
import tempfile
from pathlib import Path

import pytest
from hypothesis import settings

from redelta_bringup.processes import runner_environment
from redelta_nodes.runtime import set_parent_death_signal

REPO = Path(__file__).resolve().parents[1]
CONFIG = REPO / 'config'
ROBOTS = CONFIG / 'robots'

if 'REDELTA_TEST_DOMAIN_ID' not in os.environ:
    # Valid localhost domain ids go up to 232; 10..209 keeps clear of the default 0.  Even:
    # the second pytest-xdist worker of the run takes the next one.
    os.environ['REDELTA_TEST_DOMAIN_ID'] = str(10 + 2 * (os.getpid() % 100))
# a pytest-xdist worker (gw0, gw1) inherits the run's id: each worker a domain of its own
WORKER = int(os.environ.get('PYTEST_XDIST_WORKER', 'gw0')[2:] or 0) % 2
os.environ['ROS_DOMAIN_ID'] = str(int(os.environ['REDELTA_TEST_DOMAIN_ID']) + WORKER)
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
# the nodes' Fast DDS profile in this process too, and every process a test starts (a node a
# test's shell starts included) ends with the process that started it
runner_environment(os.environ)
if 'PYTEST_XDIST_WORKER' in os.environ:
    # a worker, and with it every process its tests started, ends with the pytest process
    # that started it at once, not only once it notices its closed channel
    set_parent_death_signal()
os.environ.setdefault('MPLBACKEND', 'Agg')

os.environ.setdefault('HYPOTHESIS_STORAGE_DIRECTORY',
                      str(Path(tempfile.gettempdir()) / 'redelta-hypothesis'))
settings.register_profile('redelta', derandomize=True, database=None, deadline=None,
                          max_examples=50)
settings.register_profile('explore', settings.get_profile('redelta'), derandomize=False)
settings.load_profile('redelta')

sys.path.insert(0, str(Path(__file__).resolve().parent))


# pytest-xdist (make test runs two workers) keeps the tests of a module on one worker, and
# the modules that share a session fixture's run together
SHARED_RUNS = {'test_chain': 'nominal', 'test_layouts': 'nominal',
               'test_demo': 'demo', 'test_readme': 'demo'}
# ... and hands the groups out in collection order (make test: --no-loadscope-reorder), so the
# tiers whose groups run node processes for tens of seconds go first and the many short
# groups of the core tier and the package tests fill both workers up at the end
TIER_ORDER = ('integration', 'node', 'core')


def pytest_addoption(parser):
    parser.addoption('--long', action='store_true',
                     help='also run the tests marked long (minutes each: docs/testing.md)')


def pytest_configure(config):
    config.addinivalue_line('markers', 'real_time: runs nodes in real time (wall-clock '
                            'control: python -m pytest -m real_time, docs/testing.md)')
    config.addinivalue_line('markers', 'long: minutes of work whose figure `make bench` also '
                            'reports; run with --long (docs/testing.md)')


def tier_rank(item):
    """The place of an item's tier in TIER_ORDER (tests/<tier>/...), the package tests last."""
    parts = Path(item.path).relative_to(REPO).parts
    if parts[0] == 'tests' and parts[1] in TIER_ORDER:
        return TIER_ORDER.index(parts[1])
    return len(TIER_ORDER)


def pytest_collection_modifyitems(config, items):
    skip_long = pytest.mark.skip(reason='long: run with --long (docs/testing.md)')
    items.sort(key=tier_rank)       # stable: each module's tests keep their order
    for item in items:
        module = item.module.__name__.rsplit('.', 1)[-1] if item.module else item.nodeid
        item.add_marker(pytest.mark.xdist_group(SHARED_RUNS.get(module, module)))
        if 'long' in item.keywords and not config.getoption('--long'):
            item.add_marker(skip_long)


@pytest.fixture(scope='session')
def nominal(tmp_path_factory):
    """The nominal lockstep chain of tests/integration/test_chain.run_chain (4n-3, one cycle
    of the task, one process per node), its monitor's process frozen for 0.3 s on the way
    (test_chain.FreezeMonitor, whose test reads it): test_chain's baseline, and
    test_layouts's run of the 'processes' layout.
    """
    from test_chain import FreezeMonitor, run_chain
    freeze = FreezeMonitor(0.3)
    run = run_chain(tmp_path_factory, 'nominal', on_node=freeze)
    run.freeze = freeze
    return run


DEMO_JOINTS = ['arm_4_joint', 'arm_2_joint', 'arm_3_joint', 'arm_1_joint']


@pytest.fixture(scope='session')
def demo(tmp_path_factory):
    """``python -m redelta_bringup.demo`` as a user runs it, one cycle over the ros2_control
    topics with the controller's joints in DEMO_JOINTS's order (not the robot YAML's): its
    output folder and the finished process (tests/integration/test_demo.py checks them, and
    test_readme.py replays its bag).
    """
    from redelta_bringup.chain import run_child
    out = tmp_path_factory.mktemp('demo') / 'demo'
    result = run_child(
        [sys.executable, '-m', 'redelta_bringup.demo', '--cycles', '1', '--output', str(out),
         '--ros2-control', '--controller-joints', *DEMO_JOINTS], cwd=REPO,
        capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    return out, result
