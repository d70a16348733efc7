# Copyright 2026 The redelta authors
# SPDX-License-Identifier: Apache-2.0
"""The processes of a redelta chain: what each node is started with (:class:`NodeSpec`, the
chain's four by :func:`chain_specs`), how (one process each, or several in a container:
LAYOUTS; SCHED_FIFO and CPU affinity: :func:`scheduled`) and the handle that starts,
watches and stops one (:class:`NodeProcess`).  :class:`redelta_bringup.chain.ChainRun`
runs and records a chain of them.
"""

import os
import select
import signal
import subprocess
import threading
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
from redelta_nodes.runtime import (DIE_WITH_PARENT, STACK_DUMP_SIGNAL, parent_death_preexec,
                                   set_default_profile)

NS = 1_000_000_000
NODES = ('plant', 'distributor', 'kinematics', 'trajectory')


def isolate_ros_environment(env=None):
    """Default to a private ROS_DOMAIN_ID and localhost-only discovery unless already set.

    The default lies in 215..231 (clear of Linux's ephemeral ports, and of the 10..209 the test
    suite uses in tests/conftest.py),
    so a demo and a test run on one machine never see each other's topics.
    """
    env = os.environ if env is None else env
    env.setdefault('ROS_DOMAIN_ID', str(215 + os.getpid() % 17))
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    return env


def runner_environment(env=None):
    """``env`` (default os.environ) set up for a runner and the processes it starts: a private
    DDS domain on localhost (:func:`isolate_ros_environment`), the nodes' Fast DDS profile
    (redelta_nodes.runtime.PROFILE, unless a profiles file is set) and DIE_WITH_PARENT, so
    that a node started further down (by a shell) also ends with the process that started
    it.
    """
    env = isolate_ros_environment(env)
    set_default_profile(env)
    env[DIE_WITH_PARENT] = '1'
    return env


_SPAWNER = None
_SPAWNER_LOCK = threading.Lock()


def spawn(args, **kwargs):
    """``subprocess.Popen(args, **kwargs)`` whose child gets SIGKILL when this process ends,
    killed with SIGKILL included (redelta_nodes.runtime.parent_death_preexec; Linux).  Linux
    sends that signal when the thread that forked the child ends, so a call from any other
    thread than the main one forks from a thread that lives as long as the process.
    """
    kwargs['preexec_fn'] = parent_death_preexec()
    if threading.current_thread() is threading.main_thread():
        return subprocess.Popen(args, **kwargs)
    global _SPAWNER
    with _SPAWNER_LOCK:
        if _SPAWNER is None:
            _SPAWNER = ThreadPoolExecutor(max_workers=1, thread_name_prefix='redelta-spawner')
    return _SPAWNER.submit(subprocess.Popen, args, **kwargs).result()


def run_child(args, timeout=None, input=None, capture_output=False, check=False, **kwargs):
    """subprocess.run through :func:`spawn`: the child ends with this process; killed past
    ``timeout`` s (subprocess.TimeoutExpired).  Returns a subprocess.CompletedProcess.
    """
    if capture_output:
        kwargs['stdout'] = kwargs['stderr'] = subprocess.PIPE
    if input is not None:
        kwargs['stdin'] = subprocess.PIPE
    with spawn(args, **kwargs) as process:
        try:
            out, err = process.communicate(input, timeout=timeout)
        except subprocess.TimeoutExpired:
            process.kill()
            process.communicate()
            raise
    result = subprocess.CompletedProcess(process.args, process.returncode, out, err)
    if check:
        result.check_returncode()
    return result


def find_executable(name, package='redelta_nodes'):
    """lib/<package>/<name> in the first prefix of AMENT_PREFIX_PATH that has it (ros2 run's
    rule), else in the repository's ros2_ws/install.
    """
    prefixes = [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    repo_install = Path(__file__).resolve().parents[4] / 'ros2_ws' / 'install' / package
    for prefix in prefixes + [str(repo_install)]:
        path = Path(prefix) / 'lib' / package / name
        if path.is_file() and os.access(path, os.X_OK):
            return path
    raise FileNotFoundError(f'executable {package}/{name} not found under AMENT_PREFIX_PATH '
                            f'or {repo_install}: run `make setup` first')


def find_config_dir():
    """The repository's config/ when run from a checkout, else share/redelta_bringup/config."""
    candidates = [Path.cwd() / 'config', Path(__file__).resolve().parents[4] / 'config']
    for prefix in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        if prefix:
            candidates.append(Path(prefix) / 'share' / 'redelta_bringup' / 'config')
    for c in candidates:
        if (c / 'nodes' / 'plant.yaml').is_file():
            return c
    raise FileNotFoundError('config/nodes/plant.yaml not found (run from the repository or '
                            'source an install of redelta_bringup)')


def _value(v):
    """A parameter value as the text of a ``-p name:=value`` override (YAML)."""
    if isinstance(v, str) and not v:
        return "''"            # rcl cannot parse an empty override
    if isinstance(v, bool):
        return 'true' if v else 'false'
    if isinstance(v, (list, tuple, np.ndarray)):
        return '[' + ','.join(_value(x) for x in v) + ']'
    return repr(float(v)) if isinstance(v, float) else str(v)


@dataclass
class NodeSpec:
    """One process: executable name, its parameter file and -p overrides; ``namespace``
    ('': the node's default) is given by remapping (``-r __ns:=``).
    """

    executable: str
    params_file: Path
    overrides: dict = field(default_factory=dict)
    package: str = 'redelta_nodes'
    label: str = ''
    namespace: str = ''

    def ros_arguments(self):
        """``--ros-args --params-file FILE -p key:=value ... [-r __ns:=/NS]`` of this
        node.
        """
        args = ['--ros-args', '--params-file', str(self.params_file)]
        for key, value in self.overrides.items():
            args += ['-p', f'{key}:={_value(value)}']
        if self.namespace:
            args += ['-r', f'__ns:=/{self.namespace.strip("/")}']
        return args

    def command(self):
        return [str(find_executable(self.executable, self.package))] + self.ros_arguments()


def fifo_permitted():
    """Whether this process may start children under SCHED_FIFO (``chrt -f``): root, or
    CAP_SYS_NICE, or an rtprio limit.
    """
    import shutil
    if shutil.which('chrt') is None:
        return False
    return subprocess.run(['chrt', '-f', '1', 'true'], capture_output=True).returncode == 0


def scheduled(command, priority=None, cpus=None):
    """``command`` under SCHED_FIFO ``priority`` (chrt) and pinned to ``cpus`` (taskset)."""
    prefix = []
    if cpus is not None:
        prefix += ['taskset', '-c', str(cpus)]
    if priority is not None:
        if not 1 <= int(priority) <= 99:
            raise ValueError(f'priority: expected 1..99 (SCHED_FIFO), got {priority!r}')
        prefix += ['chrt', '-f', str(int(priority))]
    return prefix + list(command)


def container_command(specs, intra_process=False):
    """The command that runs the nodes of ``specs`` in one process (redelta_nodes/container),
    each with its own parameter file and overrides; ``intra_process``: the control loop wired
    inside the process (``container --intra-process``).
    """
    cmd = [str(find_executable('container'))]
    if intra_process:
        cmd.append('--intra-process')
    for spec in specs:
        cmd += ['--node', spec.executable] + spec.ros_arguments()
    return cmd


# Process layouts of the chain (ChainRun's ``layout``): groups of node labels that share a
# process; a node named in no group runs alone.  docs/nodes.md, "Process layouts".
LAYOUTS = {
    'processes': (),
    'one_process': (NODES,),
    'control_process': (('plant', 'distributor'), ('kinematics', 'trajectory')),
    'control_loop': (('plant', 'distributor'), ('kinematics', 'trajectory')),
}
# Layouts whose shared processes wire the control loop inside the process (joint_states and
# joint_command between plant and distributor without DDS: redelta_nodes.transport.bus).
INTRA_PROCESS_LAYOUTS = frozenset({'control_loop'})
# What the demo and the bench's default run (docs/benchmarks.md, chain: why this one).
DEFAULT_LAYOUT = 'control_loop'


# s a runner waits for a process after SIGINT before it asks for its stacks and kills it; a
# node bounds its own stop below this (redelta_nodes.common.STOP_LIMIT_S)
STOP_TIMEOUT_S = 10.0


class NodeProcess:
    """One node as a child process in a session of its own, which ends when this process
    does (:func:`spawn`); stdout and stderr go to ``log_path``.  ``command``: the executable
    and its arguments (``NodeSpec.command()``).  :meth:`stop` sends SIGINT (rclpy's clean
    shutdown), then SIGKILL to the process group.  Shared by :class:`ChainRun`, the demo and
    the node tests (tests/ros_support.py).
    """

    def __init__(self, command, log_path, label, env=None, cwd=None):
        self.command = [str(c) for c in command]
        self.log_path = Path(log_path)
        self.label = label
        self._env = dict(os.environ if env is None else env)
        self._env.setdefault('PYTHONUNBUFFERED', '1')
        self._cwd = None if cwd is None else str(cwd)
        self.process = None
        self._log = None

    def start(self, append=False):
        """Start the process; ``append`` keeps the log of an earlier run (a restart)."""
        self._log = open(self.log_path, 'a' if append else 'w')
        self.process = spawn(self.command, stdout=self._log, stderr=subprocess.STDOUT,
                             env=self._env, cwd=self._cwd, start_new_session=True)
        return self

    def kill(self):
        """SIGKILL, as a crash: no handler runs, nothing is cleaned up; returns the code."""
        if self.process is not None and self.process.poll() is None:
            os.killpg(self.process.pid, signal.SIGKILL)
            self.process.wait(5.0)
        if self._log is not None and not self._log.closed:
            self._log.close()
        return None if self.process is None else self.process.returncode

    def restart(self):
        """Start the same command again (after :meth:`kill` or :meth:`stop`)."""
        return self.start(append=True)

    def alive(self):
        return self.process is not None and self.process.poll() is None

    def stop(self, timeout=STOP_TIMEOUT_S):
        """Stop (SIGINT, rclpy's clean shutdown) and wait; returns the exit code
        (None if never started).  A process still running after ``timeout`` s is asked for
        its threads' stacks (STACK_DUMP_SIGNAL: they go to its log), then killed.
        """
        if self.process is None:
            return None
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGINT)
            try:
                self._wait(timeout)
            except subprocess.TimeoutExpired:
                self._dump_stacks()
                os.killpg(self.process.pid, signal.SIGKILL)
                self.process.wait(5.0)
        if not self._log.closed:
            self._log.close()
        return self.process.returncode

    def _wait(self, timeout):
        """Wait up to ``timeout`` s for the process to end, and reap it; TimeoutExpired if it
        runs on.  Through a pidfd (Linux), which wakes at the exit itself: ``Popen.wait`` with a
        timeout polls, with sleeps of up to 50 ms, and a chain stops its processes in turn.
        """
        try:
            pidfd = os.pidfd_open(self.process.pid)
        except (AttributeError, OSError):    # not Linux 5.3 or later, or reaped already
            return self.process.wait(timeout)
        try:
            ended, _, _ = select.select([pidfd], [], [], timeout)
        finally:
            os.close(pidfd)
        if not ended:
            raise subprocess.TimeoutExpired(self.command, timeout)
        return self.process.wait()

    def _dump_stacks(self, wait=1.0):
        """Ask the running process for its stacks (its log gets them) and give it ``wait`` s."""
        if STACK_DUMP_SIGNAL is None:
            return
        try:
            self.process.send_signal(STACK_DUMP_SIGNAL)
            self.process.wait(wait)
        except (OSError, subprocess.TimeoutExpired):
            pass

    def output(self):
        return self.log_path.read_text() if self.log_path.exists() else ''

    def rss_bytes(self):
        """Resident memory (bytes) of the process, from /proc (Linux); None if unreadable."""
        if self.process is None:
            return None
        try:
            for line in Path(f'/proc/{self.process.pid}/status').read_text().splitlines():
                if line.startswith('VmRSS:'):
                    return int(line.split()[1]) * 1024
        except (OSError, IndexError, ValueError):
            return None
        return None

    def cpu_seconds(self):
        """CPU time (user + system, s) the process has used so far, from /proc (Linux);
        None when it cannot be read (not started, already reaped, not Linux).
        """
        if self.process is None:
            return None
        try:
            fields = Path(f'/proc/{self.process.pid}/stat').read_text().rsplit(')', 1)[1]
            utime, stime = fields.split()[11:13]
        except (OSError, IndexError, ValueError):
            return None
        return (int(utime) + int(stime)) / os.sysconf('SC_CLK_TCK')

    def __enter__(self):
        return self.start()

    def __exit__(self, *exc):
        self.stop()


def chain_specs(config, robot, task, cycles=None, method='qp', weighting='energy',
                payload=0.0, plant_robot=None, fail_actuator=-1, fail_time=0.0,
                lockstep=True, rate=1000.0, start=None, extra=None, max_steps=0,
                plant_engine='model', command_interface='joint_command',
                controller_joints=None, namespace=''):
    """The four node specs.  ``extra``: {node: {param: value}} more overrides.  ``max_steps``
    (lockstep): the plant stops after that many steps (0: never).  ``plant_engine``: the
    plant's ``engine`` ('model' or 'mujoco').  ``command_interface``: 'joint_command' or
    'ros2_control' (redelta_nodes.command_interface) with the effort controller's
    ``controller_joints`` (None: the robot YAML's order).  ``namespace``: the chain's
    ('': the nodes' default, redelta_nodes.common.DEFAULT_NAMESPACE).
    """
    config = Path(config)
    sim = {'use_sim_time': lockstep}
    specs = {
        'plant': {'robot': plant_robot or robot, 'payload_mass': payload, 'rate': rate,
                  'lockstep': lockstep, 'scheduled_failure_actuator': fail_actuator,
                  'scheduled_failure_time': fail_time, 'resend_period': 0.05,
                  # the distributor and the monitor of this process must hear step 0
                  'wait_for_subscribers': 2, 'wait_for_pose_subscribers': 1,
                  'max_steps': int(max_steps), 'engine': plant_engine},
        'distributor': {'robot': robot, 'method': method, 'weighting': weighting,
                        'lockstep': lockstep, 'rate': rate,
                        # joint_command: the plant and the monitor of this process
                        'wait_for_subscribers': 2 if lockstep else 0, **sim},
        'kinematics': {'robot': robot, 'lockstep': lockstep, **sim},
        'trajectory': {'robot': robot, 'task': task, 'rate': rate, 'lockstep': lockstep,
                       **sim},
    }
    if command_interface != 'joint_command':
        for name in ('plant', 'distributor', 'trajectory'):
            specs[name]['command_interface'] = command_interface
            if controller_joints:
                specs[name]['controller_joints'] = list(controller_joints)
    if cycles:
        specs['trajectory']['cycles'] = int(cycles)
    if start is not None:
        specs['plant']['initial_position'] = [float(x) for x in start]
    for node, more in (extra or {}).items():
        specs[node].update(more)
    return [NodeSpec(name, config / 'nodes' / f'{name}.yaml', specs[name],
                     namespace=namespace) for name in NODES]


# The start-up gates of the lockstep chain that count the readers of a per-step topic.
_READER_GATES = {'plant': ('wait_for_subscribers', 'wait_for_pose_subscribers'),
                 'distributor': ('wait_for_subscribers',)}


def wait_for_a_recorder(specs):
    """``specs`` (new NodeSpecs, the given ones unchanged) whose plant and distributor also
    wait for a recorder: one more reader of joint_states, platform_pose and joint_command
    before step 0, so that a bag recorder loses nothing to discovery.
    """
    return [replace(spec, overrides={**spec.overrides, **{
        key: spec.overrides[key] + 1 for key in _READER_GATES.get(spec.executable, ())}})
        for spec in specs]
