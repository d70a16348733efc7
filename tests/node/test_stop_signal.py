"""SIGINT / SIGTERM as a stop request (redelta_nodes.common.StopSignal, used by run_node, the
recorder and the replay), the bound on how long a stop may take, the teardown's order, and
the stacks a runner asks for before it kills a process that does not stop.  The
process-level check of a node's clean stop is in test_plant_node.py."""

import signal
import sys
import textwrap
import time

import pytest

from redelta_bringup.processes import STOP_TIMEOUT_S, NodeProcess, run_child

DEADLINE_S = 30.0       # for a child process that must end by itself


@pytest.fixture
def restored_handlers():
    saved = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
    yield
    for sig, handler in saved.items():
        signal.signal(sig, handler)


def test_first_signal_requests_a_stop_second_sigint_interrupts(restored_handlers):
    from redelta_nodes.common import StopSignal
    stop = StopSignal().install()
    calls = []
    stop.on_stop.append(lambda: calls.append('stop'))
    assert not stop
    signal.raise_signal(signal.SIGTERM)      # handled before raise_signal returns
    assert stop and calls == ['stop']
    signal.raise_signal(signal.SIGTERM)      # a repeated SIGTERM is still only a request
    assert calls == ['stop', 'stop']
    with pytest.raises(KeyboardInterrupt):   # a second Ctrl-C, for a node that does not stop
        signal.raise_signal(signal.SIGINT)
    assert calls == ['stop', 'stop']


def run_python(source, timeout=DEADLINE_S):
    """``source`` run by this interpreter in a process of its own; (result, seconds)."""
    start = time.monotonic()
    result = run_child([sys.executable, '-c', textwrap.dedent(source)], timeout=timeout,
                       capture_output=True, text=True)
    return result, time.monotonic() - start


# A stop request, then a main thread that never comes back: in a call that holds the GIL
# (ctypes.PyDLL does not release it), as a native DDS call may.
STUCK_AFTER_THE_REQUEST = '''
    import ctypes, os, signal, time
    from redelta_nodes.common import StopSignal
    stop = StopSignal({limit}).install()
    os.kill(os.getpid(), signal.SIGINT)
    assert stop
    print('requested', time.monotonic(), flush=True)
    ctypes.PyDLL(None).sleep({stuck})
    print('came back', flush=True)
'''


def test_a_stop_that_hangs_ends_with_every_threads_stack():
    result, seconds = run_python(STUCK_AFTER_THE_REQUEST.format(limit=0.5, stuck=60))
    assert result.returncode == 1, (result.returncode, result.stdout, result.stderr)
    assert 'requested' in result.stdout and 'came back' not in result.stdout
    # faulthandler's report: the timeout, then the main thread's stack down to the call
    assert 'Timeout (0:00:00.500000)!' in result.stderr, result.stderr
    assert 'Thread 0x' in result.stderr and 'line 8 in <module>' in result.stderr, \
        result.stderr
    assert seconds < DEADLINE_S


def test_a_stop_in_time_is_not_cut_short():
    # the bound is armed, the process ends before it: its own status, no report
    result, _ = run_python(STUCK_AFTER_THE_REQUEST.format(limit=20.0, stuck=1))
    assert result.returncode == 0, (result.returncode, result.stderr)
    assert 'came back' in result.stdout and 'Timeout' not in result.stderr


def test_init_ros_bounds_the_stop():
    from redelta_nodes import common
    assert 0.0 < common.STOP_LIMIT_S < STOP_TIMEOUT_S      # the node's report comes first
    result, _ = run_python('''
        from redelta_nodes.common import STOP_LIMIT_S, init_ros
        stop = init_ros()
        assert stop.limit == STOP_LIMIT_S, stop.limit
    ''')
    assert result.returncode == 0, result.stderr


@pytest.mark.parametrize('kind', ['events', 'single_threaded'])
def test_release_takes_the_nodes_dds_entities_with_it(kind):
    """After release (and before the context's shutdown) another participant no longer sees
    the node's publisher; with destroy_node alone, an EventsExecutor keeps it."""
    result, _ = run_python(f'''
        import time
        import rclpy
        from std_msgs.msg import String
        from redelta_nodes.common import make_executor, release

        def published(watcher, topic, count, deadline=10.0):
            until = time.monotonic() + deadline
            while time.monotonic() < until:
                if watcher.count_publishers(topic) == count:
                    return True
                time.sleep(0.01)
            return False

        watching = rclpy.Context()
        rclpy.init(context=watching)
        watcher = rclpy.create_node('watcher', context=watching)
        rclpy.init()
        for name, let_go in (('held', False), ('released', True)):
            node = rclpy.create_node(name)
            node.create_publisher(String, '/' + name, 10)
            executor = make_executor({kind!r})
            executor.add_node(node)
            executor.spin_once(timeout_sec=0.01)
            assert published(watcher, '/' + name, 1), name
            if let_go:
                release(executor, [node])
            else:
                node.destroy_node()
            print(name, 'gone' if published(watcher, '/' + name, 0, 2.0) else 'seen',
                  flush=True)
        rclpy.try_shutdown()
    ''')
    assert result.returncode == 0, result.stderr
    assert 'released gone' in result.stdout, result.stdout
    if kind == 'events':        # why release shuts the executor down first
        assert 'held seen' in result.stdout, result.stdout


def test_a_process_that_does_not_stop_leaves_its_stacks_in_its_log(tmp_path):
    # prepare_process, as every node does; SIGINT ignored: stop() must kill it
    command = [sys.executable, '-c', textwrap.dedent('''
        import signal, time
        from redelta_nodes.runtime import prepare_process
        prepare_process()
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        print('up', flush=True)
        while True:
            time.sleep(0.05)
    ''')]
    process = NodeProcess(command, tmp_path / 'stuck.log', 'stuck').start()
    until = time.monotonic() + DEADLINE_S
    while 'up' not in process.output():
        assert process.alive() and time.monotonic() < until, process.output()
        time.sleep(0.01)
    try:
        assert process.stop(timeout=0.5) == -signal.SIGKILL
    finally:
        if process.alive():
            process.kill()
    log = process.output()
    assert 'Current thread 0x' in log and 'File "<string>", line' in log, log
