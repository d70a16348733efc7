"""Helpers for node and integration tests: node processes, deadlines, clean shutdown.

Nodes are started as real processes from the colcon install prefix, the same executables
``ros2 run <package> <executable>`` starts (lib/<package>/<executable>).  Waits always have a
deadline and spin an rclpy node meanwhile; there are no bare sleeps.
"""

import os
import signal
import subprocess
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
INSTALL = REPO / 'ros2_ws' / 'install'


def executable(package, name):
    """Path of an installed executable where ``ros2 run`` looks for it."""
    path = INSTALL / package / 'lib' / package / name
    if not path.exists():
        raise FileNotFoundError(f'{path} not found: run `make setup` first')
    return path


class NodeProcess:
    """One node as a child process; its stdout and stderr go to ``log_dir/<label>.log``.

    ``ros_args`` are appended after ``--ros-args`` (e.g. ['-p', 'rate:=1000.0',
    '--params-file', 'config/nodes/plant.yaml']).
    """

    def __init__(self, package, name, ros_args=(), log_dir='.', label=None, args=(), env=None):
        self.label = label or name
        self.log_path = Path(log_dir) / f'{self.label}.log'
        self.command = [str(executable(package, name)), *args]
        if ros_args:
            self.command += ['--ros-args', *ros_args]
        self._env = dict(os.environ if env is None else env)
        self._env.setdefault('PYTHONUNBUFFERED', '1')
        self.process = None

    def start(self):
        self._log = open(self.log_path, 'w')
        self.process = subprocess.Popen(self.command, stdout=self._log, stderr=subprocess.STDOUT,
                                        env=self._env, cwd=str(REPO), start_new_session=True)
        return self

    def alive(self):
        return self.process is not None and self.process.poll() is None

    def stop(self, timeout=10.0):
        """SIGINT (clean rclpy shutdown), then SIGKILL after ``timeout`` s.  Returns the exit
        code."""
        if self.process is None:
            return None
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGINT)
            try:
                self.process.wait(timeout)
            except subprocess.TimeoutExpired:
                os.killpg(self.process.pid, signal.SIGKILL)
                self.process.wait(5.0)
        self._log.close()
        return self.process.returncode

    def output(self):
        return self.log_path.read_text() if self.log_path.exists() else ''

    def __enter__(self):
        return self.start()

    def __exit__(self, *exc):
        self.stop()


def spin_until(node, predicate, timeout, what='condition', processes=()):
    """Spin ``node`` until ``predicate()`` is true; raise TimeoutError naming ``what`` after
    ``timeout`` s (wall clock), or RuntimeError as soon as one of ``processes`` died."""
    import rclpy
    deadline = time.monotonic() + timeout
    while not predicate():
        for proc in processes:
            if not proc.alive():
                raise RuntimeError(f'{proc.label} exited with {proc.process.returncode} while '
                                   f'waiting for {what}:\n{proc.output()[-3000:]}')
        if time.monotonic() > deadline:
            raise TimeoutError(f'no {what} within {timeout} s')
        rclpy.spin_once(node, timeout_sec=0.05)
