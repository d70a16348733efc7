"""No process outlives its runner: the demo, the chain runner (redelta_bringup.chain) and a
pytest-xdist run of the suite killed with SIGKILL once their nodes are up leave no process
running, and a child that redelta_bringup.processes.spawn started from a thread that ended
lives on (the kernel's parent-death signal fires when the forking *thread* ends: spawn forks
from a long-lived one).

Each runner is a process of its own; its node processes are read from /proc (its
descendants), and after the kill every one of them must be gone within DEADLINE_S.  Whatever
is still there at the end is killed by the test, so a failure leaves nothing behind.
"""

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from conftest import CONFIG, REPO
from node_support import ros_node_fixture  # noqa: F401
from ros_support import spin_until

from redelta_bringup.processes import spawn

DEADLINE_S = 10.0       # after the runner's death, every node process must be gone by then
START_TIMEOUT_S = 90.0  # for the runner's nodes to report
NODES = ('plant', 'distributor', 'kinematics', 'trajectory')


def start_time(pid):
    """The start time (clock ticks since boot) of process ``pid``, None once it is gone or
    a zombie; with the pid, it names one process even if the pid is reused."""
    try:
        fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    except OSError:
        return None
    return None if fields[0] in ('Z', 'X') else int(fields[19])


def descendants(pid):
    """{pid: start time} of every living descendant of process ``pid`` (from /proc)."""
    parents = {}
    for entry in Path('/proc').iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / 'stat').read_text().rsplit(')', 1)[1].split()
            except OSError:
                continue
            parents.setdefault(int(fields[1]), []).append(int(entry.name))
    found, todo = {}, [pid]
    while todo:
        for child in parents.get(todo.pop(), []):
            started = start_time(child)
            if started is not None:
                found[child] = started
                todo.append(child)
    return found


def alive(processes):
    """The ones of ``processes`` ({pid: start time}) that still run."""
    return {pid: t for pid, t in processes.items() if start_time(pid) == t}


def kill_all(processes):
    for pid in alive(processes):
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass


def statuses(node):
    """A /diagnostics subscription on ``node``; the names of the statuses received."""
    from diagnostic_msgs.msg import DiagnosticArray
    from redelta_nodes import qos
    names = set()
    node.create_subscription(DiagnosticArray, '/diagnostics',
                             lambda msg: names.update(s.name for s in msg.status), qos.EVENTS)
    return names


def kill_when_up_and_wait(ros_node, command, nodes, log, env=None):
    """Start ``command`` (a runner, with ``env``), wait until ``nodes`` report on
    /diagnostics, SIGKILL the runner, and return (its descendants when it was killed, those
    alive DEADLINE_S later).
    """
    names = statuses(ros_node)
    with open(log, 'w') as out:
        runner = spawn(command, cwd=REPO, stdout=out, stderr=subprocess.STDOUT, env=env)
    children = {}
    try:
        class Runner:                   # what spin_until watches
            label = 'runner'
            process = runner

            def alive(self):
                return runner.poll() is None

            def output(self):
                return Path(log).read_text()
        spin_until(ros_node, lambda: {f'delta/{n}' for n in nodes} <= names, START_TIMEOUT_S,
                   f'a status of each of {nodes}', [Runner()])
        children = descendants(runner.pid)
        assert children, 'the runner has no child processes'
        runner.send_signal(signal.SIGKILL)
        runner.wait(5.0)
        try:
            spin_until(ros_node, lambda: not alive(children), DEADLINE_S,
                       "the end of the runner's processes")
        except TimeoutError:
            pass
        return children, alive(children)
    finally:
        if runner.poll() is None:
            runner.kill()
            runner.wait(5.0)
        kill_all(children)


def test_the_demos_nodes_end_with_the_demo(ros_node, tmp_path):
    command = [sys.executable, '-m', 'redelta_bringup.demo', '--cycles', '200',
               '--output', str(tmp_path / 'demo'), '--timeout', '600']
    children, left = kill_when_up_and_wait(ros_node, command, NODES, tmp_path / 'demo.log')
    # the demo's processes: the recorder, the visualizer and the two of its layout
    assert len(children) >= 4, children
    assert not left, f'{len(left)} of the demo\'s {len(children)} processes outlived it'


CHAIN_RUNNER = """
import sys
from redelta_bringup.chain import ChainRun, chain_specs
from redelta_core import load_robot
config, layout = sys.argv[1], sys.argv[2]
robot = load_robot(config + '/robots/4n-3.yaml')
specs = chain_specs(config, config + '/robots/4n-3.yaml', config + '/tasks/pick_and_place.yaml',
                    cycles=100, lockstep=False)
ChainRun(specs, robot.n, 1, sys.argv[3], lockstep=False, record=(), layout=layout,
         joint_names=robot.joint_names).run(timeout=600.0)
"""


@pytest.mark.real_time
@pytest.mark.parametrize('layout', ['control_loop', 'processes'])
def test_the_chain_runners_nodes_end_with_it(ros_node, tmp_path, layout):
    command = [sys.executable, '-c', CHAIN_RUNNER, str(CONFIG), layout, str(tmp_path / 'logs')]
    children, left = kill_when_up_and_wait(ros_node, command, NODES, tmp_path / 'runner.log')
    assert len(children) == (2 if layout == 'control_loop' else 4), children
    assert not left, f'{len(left)} of the runner\'s {len(children)} processes outlived it'


def test_a_child_spawned_for_a_thread_that_ended_lives_on():
    """The parent-death signal is the forking thread's: spawn() called from a thread that
    then ends must not take the child with it."""
    box = {}

    def start():
        box['child'] = spawn([sys.executable, '-c', 'import sys; sys.stdin.readline(); '
                              'print("alive", flush=True)'],
                             stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        box['tid'] = threading.get_native_id()
    thread = threading.Thread(target=start)
    thread.start()
    thread.join()
    child = box['child']
    try:
        # the thread's task is gone from /proc once the kernel has run its exit (and sent any
        # parent-death signal); the child answers only if it is alive
        deadline = time.monotonic() + DEADLINE_S
        while Path(f'/proc/self/task/{box["tid"]}').exists():
            assert time.monotonic() < deadline, 'the thread did not end'
            threading.Event().wait(0.01)
        out, _ = child.communicate('go\n', timeout=DEADLINE_S)
        assert out.strip() == 'alive' and child.returncode == 0, (out, child.returncode)
    finally:
        if child.poll() is None:
            child.kill()
            child.wait()


def test_a_pytest_runs_processes_end_with_it(ros_node, tmp_path):
    """make test killed: its xdist worker and the chain a test of it started end too."""
    env = {k: v for k, v in os.environ.items() if k != 'PYTEST_XDIST_WORKER'}
    env['REDELTA_TEST_DOMAIN_ID'] = os.environ['ROS_DOMAIN_ID']     # its gw0 on this domain
    command = [sys.executable, '-m', 'pytest', '-n', '1', '-p', 'no:cacheprovider',
               '--basetemp', str(tmp_path / 'run'), 'tests/integration/test_time_optimal_chain.py']
    children, left = kill_when_up_and_wait(ros_node, command, NODES, tmp_path / 'pytest.log',
                                           env=env)
    # the worker and the chain's node processes
    assert len(children) >= 1 + len(NODES), children
    assert not left, f'{len(left)} of the run\'s {len(children)} processes outlived it'
