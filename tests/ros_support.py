"""Helpers for node and integration tests: node processes, deadlines, clean shutdown.

Nodes are started as real processes from the colcon install prefix, the same executables
``ros2 run <package> <executable>`` starts (lib/<package>/<executable>).  Waits always have a
deadline and spin an rclpy node meanwhile; there are no bare sleeps.
"""

import contextlib
import time
from pathlib import Path

from redelta_bringup import chain

REPO = Path(__file__).resolve().parents[1]
INSTALL = REPO / 'ros2_ws' / 'install'

# The real-time chain of the integration tests runs at 200 Hz, where a shared 2-core machine
# keeps up: gains for that rate (50 rad/s, critically damped, stable with a command one
# period late; the defaults are for 1 kHz), a command timeout of 10 periods, and a following
# error limit above the 10 mm a command one period late costs at 2 m/s (a loaded machine
# answers late at times; a stopped platform leaves a moving reference far faster), and a
# trajectory state timeout of 50 periods (a loaded machine pauses a process at times; the
# plant's own command timeout still stops the robot).
REAL_TIME_RATE = 200.0
REAL_TIME_OVERRIDES = {'plant': {'command_timeout': 0.05},
                       'distributor': {'kp': 2500.0, 'kd': 100.0},
                       'trajectory': {'following_error_limit': 0.03, 'state_timeout': 0.25,
                                      # kinematics, the distributor, the ChainRun monitor
                                      'wait_for_subscribers': 3}}


def executable(package, name):
    """Path of an installed executable where ``ros2 run`` looks for it."""
    path = INSTALL / package / 'lib' / package / name
    if not path.exists():
        raise FileNotFoundError(f'{path} not found: run `make setup` first')
    return path


class NodeProcess(chain.NodeProcess):
    """One installed node (package, executable) as a child process, run from the repository
    root; its stdout and stderr go to ``log_dir/<label>.log``.

    ``ros_args`` are appended after ``--ros-args`` (e.g. ['-p', 'rate:=1000.0',
    '--params-file', 'config/nodes/plant.yaml']).
    """

    def __init__(self, package, name, ros_args=(), log_dir='.', label=None, args=(), env=None):
        command = [executable(package, name), *args]
        if ros_args:
            command += ['--ros-args', *ros_args]
        label = label or name
        super().__init__(command, Path(log_dir) / f'{label}.log', label, env=env, cwd=REPO)


@contextlib.contextmanager
def chain_processes(specs, log_dir):
    """The nodes of ``specs`` (redelta_bringup.chain.NodeSpec) as processes, logs in
    ``log_dir``; on exit each is stopped, and each must have ended with status 0 and no
    traceback in its log.
    """
    processes = []
    try:
        for spec in specs:
            processes.append(chain.NodeProcess(spec.command(), Path(log_dir) /
                                               f'{spec.executable}.log',
                                               spec.executable).start())
        yield processes
    finally:
        codes = {p.label: p.stop() for p in processes}
    assert all(code == 0 for code in codes.values()), (codes, [p.output()[-2000:]
                                                               for p in processes])
    for p in processes:
        assert 'Traceback' not in p.output(), p.output()[-3000:]


def spin_until(node, predicate, timeout, what='condition', processes=()):
    """Spin ``node`` until ``predicate()`` is true; raise TimeoutError naming ``what`` after
    ``timeout`` s (wall clock) with the end of each of ``processes``' output, or RuntimeError
    as soon as one of them died."""
    import rclpy
    deadline = time.monotonic() + timeout
    while not predicate():
        for proc in processes:
            if not proc.alive():
                raise RuntimeError(f'{proc.label} exited with {proc.process.returncode} while '
                                   f'waiting for {what}:\n{proc.output()[-3000:]}')
        if time.monotonic() > deadline:
            logs = ''.join(f'\n--- {proc.label}:\n{proc.output()[-2000:]}' for proc in processes)
            raise TimeoutError(f'no {what} within {timeout} s{logs}')
        rclpy.spin_once(node, timeout_sec=0.05)


def latest_series(run, kind):
    """(stamps s, values (k, m)) of a ChainRun's recorded series ``kind`` in stamp order, the
    sample that came last for a stamp sent again (a real-time trajectory re-sends the stamps
    it published ahead when it holds)."""
    import numpy as np
    latest = dict(run.series[kind])
    stamps = sorted(latest)
    return np.array(stamps) * 1e-9, np.array([latest[s] for s in stamps])


def resume_a_fault_hold(run, monitor, now, period=1.0):
    """Resume a real-time ChainRun's trajectory that holds on its own (a loaded machine can
    answer late enough for its supervision to stop the motion) through its resume service,
    at most once every ``period`` s (steady time ``now``); the start's wait for a controller
    is left alone.  Whether it holds."""
    status = run.diagnostics.get(f'{run.namespace}/trajectory', {}).get('values', {})
    holding = status.get('holding') == 'True'
    if holding and 'controller' not in status.get('hold_reason', '') \
            and now - getattr(run, 'resumed_at', 0.0) > period:
        from std_srvs.srv import Trigger
        if not hasattr(run, 'resume_client'):
            run.resume_client = monitor.create_client(Trigger, f'/{run.namespace}/resume')
            run.resume_calls = []
        if run.resume_client.service_is_ready():
            run.resume_calls.append(run.resume_client.call_async(Trigger.Request()))
            run.resumed_at = now
    return holding


def exit_report(run, tail=6000):
    """The exit codes of ``run``'s processes, and the end of the log of each that did not end
    with 0 (a stop that hit the node's bound leaves every thread's stack there), as one
    string: an assertion's message that pytest shows whole.
    """
    lines = [f'exit codes: {run.exit_codes}']
    logs = run.logs()
    for label, code in run.exit_codes.items():
        if code != 0:
            lines.append(f'--- {label} (exit {code}), the end of its log:\n'
                         f'{logs.get(label, "")[-tail:]}')
    return '\n'.join(lines)
