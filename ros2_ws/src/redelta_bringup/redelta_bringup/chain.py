# Copyright 2026 The redelta authors
# SPDX-License-Identifier: Apache-2.0
"""Run the redelta node chain as separate processes and record it from a monitor node.

:class:`ChainRun` starts the installed executables (lib/redelta_nodes/<exe>, what ``ros2 run``
starts) with the parameter files of config/nodes plus overrides, subscribes to the topics
from this process, waits (with a deadline) until the plant has simulated the requested
steps, and stops every process (SIGINT, then SIGKILL) whatever happens.  Used by the demo,
the integration tests and the chain benchmark.
"""

import os
from collections import deque
import time
from pathlib import Path

import numpy as np
from redelta_nodes.runtime import PROFILE_VARIABLE

from .hostile_inputs import is_hostile
# the chain's processes; re-exported: callers import them from here
from .processes import (DEFAULT_LAYOUT, INTRA_PROCESS_LAYOUTS,  # noqa: F401
                        LAYOUTS,
                        NODES, NS, NodeProcess, NodeSpec, chain_specs, container_command,
                        fifo_permitted, find_config_dir, find_executable,
                        isolate_ros_environment, run_child, runner_environment, scheduled,
                        spawn, wait_for_a_recorder)

HISTORY = 20000         # diagnostic statuses kept in ChainRun.diagnostic_history
CHECK_PERIOD = 0.02     # s between the monitor's liveness and progress checks
POLL_PERIOD = 0.005     # s between the monitor's takes of the recorded topics
RECORDED = ('pose', 'reference', 'command', 'state')
SETTLE_QUIET = 0.5      # s recorded after the last step until no sample came for this long
SETTLE_LATENCY = 0.1    # s: a status that came this long after the last step was sent after it
SETTLE_MAX = 5.0        # ... but no longer than this
# the prefix of the status keys of a node's last stop (``_steady_s``: when it engaged on the
# steady clock; ``_ticks``, ``_age_ms``): ChainRun.stop_after
STOP_KEYS = {'plant': 'last_safe_stop', 'trajectory': 'last_stale_hold'}


class ChainRun:
    """Start ``specs`` as processes, record the topics, stop everything on exit.

    ``steps``: record until the plant's platform_pose of step ``steps - 1`` arrived (lockstep)
    or for ``steps`` periods of wall time (real time).  ``executor``: the monitor's rclpy
    executor ('events' or 'single_threaded', as the nodes' ``executor`` parameter).
    ``record``: which of RECORDED the monitor subscribes to (the arrays of the others stay
    NaN; the plant's ``wait_for_subscribers`` must count the monitor only if 'state' is
    recorded, ``wait_for_pose_subscribers`` only if 'pose' is).  Without 'pose', progress
    comes from the plant's diagnostics (steps, 2 Hz) and the wall times are not measured:
    use the plant's own ``real_time_factor``.  ``layout``: one of LAYOUTS, which nodes share a
    process (redelta_nodes/container); processes are labelled by their nodes' labels joined
    by '+'.  ``priority``: run every node process under SCHED_FIFO at this priority (1..99;
    needs the permission, see :func:`fifo_permitted`); ``cpus``: {process label: CPU list
    (taskset syntax, e.g. '1')} for an affinity.

    ``on_node(run, monitor_node)`` is called every CHECK_PERIOD s while recording (to inject
    inputs, kill and restart processes: :meth:`process`, ``expected_down``); it ends the
    recording early by setting ``stop_requested``, or keeps it going past the last step (a
    lockstep plant then holds still) with ``keep_open``.  After the run, ``series`` holds every
    recorded sample with its stamp (the arrays index lockstep steps), ``diagnostic_history``
    every diagnostic status with its arrival time.
    """

    def __init__(self, specs, n_joints, steps, log_dir, rate=1000.0, lockstep=True,
                 env=None, on_node=None, joint_names=None, executor='events',
                 record=RECORDED, layout='processes', priority=None, cpus=None,
                 interface=None):
        if layout not in LAYOUTS:
            raise ValueError(f'layout: expected one of {sorted(LAYOUTS)}, got {layout!r}')
        self.layout = layout
        # the monitor joins the chain's namespace (that of its nodes)
        from redelta_nodes.common import DEFAULT_NAMESPACE
        self.namespace = next((spec.namespace.strip('/') for spec in specs if spec.namespace),
                              DEFAULT_NAMESPACE)
        self.priority = priority
        self.cpus = dict(cpus or {})
        self.specs = specs
        self.n = n_joints
        self.steps = int(steps)
        self.log_dir = Path(log_dir)
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self.dt_ns = int(round(NS / rate))
        self.lockstep = lockstep
        self.executor = executor
        unknown = set(record) - set(RECORDED)
        if unknown:
            raise ValueError(f'record: unknown topic kinds {sorted(unknown)}; expected a '
                             f'subset of {list(RECORDED)}')
        self.record = tuple(record)
        self.env = dict(runner_environment(dict(os.environ) if env is None else env))
        self.processes = []
        self.expected_down = set()      # labels killed on purpose (not a failure)
        self.stop_requested = False     # set by on_node to end the recording now
        self.keep_open = False          # set by on_node to go on past the last step
        self.on_node = on_node
        self.joint_names = None if joint_names is None else list(joint_names)
        # redelta_nodes.command_interface.CommandInterface of the chain (None: joint_command)
        self.interface = interface if interface is not None and interface.ros2_control \
            else None
        size = self.steps + 1 if self.record else 0      # nothing recorded: no arrays
        self.pose = np.full((size, 3), np.nan)
        self.reference = np.full((size, 3), np.nan)
        self.command = np.full((size, self.n), np.nan)
        self.applied = np.full((size, self.n), np.nan)
        self.measured_q = np.full((size, self.n), np.nan)
        self.diagnostics = {}
        self.diagnostic_log = []
        # every status with its arrival (steady s), for scenarios that look back in time
        self.diagnostic_history = deque(maxlen=HISTORY)
        self.wall = {}
        self.cpu = {}

    # ------------------------------------------------------------------ monitor
    def _index(self, stamp):
        k = (stamp.sec * NS + stamp.nanosec) // self.dt_ns
        return k if 0 <= k <= self.steps else None

    def _make_monitor(self):
        """The recording node: raw (serialized) subscriptions so that the callbacks stay cheap
        at 1 kHz; the samples are deserialized after the run (:meth:`_decode`).
        """
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import PoseStamped
        from rclpy.node import Node
        from sensor_msgs.msg import JointState
        from trajectory_msgs.msg import MultiDOFJointTrajectory
        from redelta_nodes import qos
        from redelta_nodes.transport import PolledSubscription
        node = Node('demo_monitor', namespace=self.namespace)
        self.raw = {'pose': [], 'reference': [], 'command': [], 'state': []}
        self.types = {'pose': PoseStamped, 'reference': MultiDOFJointTrajectory,
                      'command': JointState, 'state': JointState}
        self.last_pose_step = -1
        self._pose_count = 0
        from rclpy.serialization import deserialize_message

        def on_pose(data):
            self.raw['pose'].append(data)
            self._pose_count += 1
            if self._pose_count == 1:
                self.wall['first_pose'] = time.monotonic()
                self.cpu['first_pose'] = self._cpu_seconds()
            # Progress by stamp is a lockstep notion (real-time stamps are wall-clock times).
            if self.lockstep and (self._pose_count % 50 == 1
                                  or self.last_pose_step >= self.steps - 60):
                try:
                    msg = deserialize_message(data, PoseStamped)
                except Exception:    # no valid CDR (only a hostile peer sends such bytes)
                    return
                k = (msg.header.stamp.sec * NS + msg.header.stamp.nanosec) // self.dt_ns
                self.last_pose_step = max(self.last_pose_step, k)
                if self.last_pose_step >= self.steps and 'last_pose' not in self.wall:
                    self.wall['last_pose'] = time.monotonic()
                    self.cpu['last_pose'] = self._cpu_seconds()

        def on_diag(msg):
            for status in msg.status:
                level = status.level
                level = level[0] if isinstance(level, bytes) else int(level)
                entry = {'level': level, 'message': status.message,
                         'values': {kv.key: kv.value for kv in status.values},
                         'wall': time.monotonic()}
                self.diagnostics[status.name] = entry
                self.diagnostic_history.append((status.name, entry))
                if 'pose' not in self.record and self.lockstep and \
                        status.name.endswith('/plant'):
                    # no pose stream: progress from the plant's own step count (2 Hz)
                    try:
                        steps = int(entry['values'].get('steps', -1))
                    except ValueError:
                        steps = -1
                    self.last_pose_step = max(self.last_pose_step, steps)
                if level != 0 or 'fail' in status.message:
                    self.diagnostic_log.append((status.name, entry['message']))

        topics = {'reference': (MultiDOFJointTrajectory, 'reference'),
                  'command': (JointState, 'joint_command'),
                  'state': (JointState, 'joint_states')}
        if self.interface is not None:
            topics['command'] = (self.interface.command_type, self.interface.command_topic)
            topics['state'] = (JointState, self.interface.state_topic)
        # Polled readers (redelta_nodes.transport.PolledSubscription): the samples wait in
        # DDS (depth 1000) and the run loop takes them all every POLL_PERIOD, instead of an
        # executor wake-up per message, which costs more than the chain's own work per step
        self._matched = {
            kind: PolledSubscription(node, topics[kind][0], topics[kind][1],
                                     self.raw[kind].append,
                                     # the lockstep stream is transient-local; real time is
                                     # volatile (a transient-local reader would not match)
                                     qos.RECORDER_STREAM if kind == 'reference' and
                                     self.lockstep else qos.RECORDER)
            for kind in self.record if kind != 'pose'}
        self._polled = list(self._matched.values())
        node.create_subscription(DiagnosticArray, '/diagnostics', on_diag, qos.EVENTS)
        # The plant waits for a platform_pose subscriber before step 0 (parameter
        # wait_for_pose_subscribers), so this one is created only once every other recorded
        # topic is matched: nothing of the run is lost to discovery.
        self._pose_subscription = lambda: self._polled.append(PolledSubscription(
            node, PoseStamped, 'platform_pose', on_pose, qos.RECORDER))
        return node

    def writers_matched(self, kind):
        """How many writers the monitor's reader of ``kind`` (one of ``record`` but 'pose')
        has matched, as that reader sees it (a killed writer counts until its lease ends).
        """
        return self._matched[kind].get_publisher_count()

    def _poll(self):
        """Take what the recorded topics' readers hold (oldest first)."""
        for subscription in self._polled:
            subscription.poll()

    def _values_of(self, kind, msg):
        """The recorded numbers of a message: the position (3,) of a pose or reference, the
        effort (n,) of a command or state; None when malformed.
        """
        if kind == 'pose':
            p = msg.pose.position
            return (p.x, p.y, p.z)
        if kind == 'reference':
            if not (msg.points and msg.points[0].transforms):
                return None
            t = msg.points[0].transforms[0].translation
            return (t.x, t.y, t.z) if np.all(np.isfinite((t.x, t.y, t.z))) else None
        return tuple(msg.effort) if self._valid_joints(msg) else None

    def _valid_joints(self, msg):
        if self.joint_names is not None and list(msg.name) != self.joint_names:
            return False
        return len(msg.effort) == self.n and np.all(np.isfinite(msg.effort))

    def _decode(self):
        """Fill the per-step arrays from the raw samples (indexed by stamp / dt) and
        ``series`` ({kind: [(stamp ns, values)]}, every sample in arrival order: real-time
        stamps are wall-clock times, no step index).  Samples that are no valid CDR (a hostile
        peer may publish any bytes) are counted in ``undecodable`` and skipped, as are the
        messages the hostile peer marks (hostile_inputs.is_hostile) and malformed ones.
        """
        from rclpy.serialization import deserialize_message
        self.undecodable = 0
        self.series = {kind: [] for kind in self.raw}
        for kind, samples in self.raw.items():
            if self.interface is not None and kind in ('command', 'state'):
                self._decode_by_interface(kind, samples)
                continue
            for data in samples:
                try:
                    msg = deserialize_message(data, self.types[kind])
                except Exception:       # rclpy raises RMWError for bytes that are no CDR
                    self.undecodable += 1
                    continue
                if is_hostile(msg):
                    continue
                values = self._values_of(kind, msg)
                if values is None:
                    continue                             # a malformed sample: not recorded
                stamp = msg.header.stamp.sec * NS + msg.header.stamp.nanosec
                self.series[kind].append((stamp, values))
                k = self._index(msg.header.stamp)
                if k is None:
                    continue
                if kind == 'pose':
                    self.pose[k] = values
                elif kind == 'reference':
                    self.reference[k] = values
                elif kind == 'command':
                    self.command[k] = values
                elif k > 0:
                    self.applied[k - 1] = values         # applied during step k-1 -> k
                    self.measured_q[k] = msg.position
            samples.clear()

    def _decode_by_interface(self, kind, samples):
        """ros2_control: states by joint name, commands unstamped (in lockstep the i-th one
        is the command of step i: the plant takes one per state).
        """
        from redelta_nodes.conversions import MessageError
        reader = (self.interface.command_input() if kind == 'command'
                  else self.interface.state_input(('position', 'effort')))
        count = 0
        for data in samples:
            try:
                stamp, values = reader.read(data)
            except MessageError:
                self.undecodable += 1
                continue
            if kind == 'command':
                stamp = count * self.dt_ns if self.lockstep else None
                count += 1
                self.series[kind].append((stamp, tuple(values)))
                if stamp is not None and count - 1 <= self.steps:
                    self.command[count - 1] = values
                continue
            q, effort = values
            self.series[kind].append((stamp, tuple(effort)))
            k = stamp // self.dt_ns
            if 0 < k <= self.steps:
                self.applied[k - 1] = effort
                self.measured_q[k] = q
        samples.clear()

    # ------------------------------------------------------------------ run
    def stop_after(self, node, since):
        """The status values of ``node`` ('plant': its safe stop, 'trajectory': its hold on
        stale joint_states) describing the first such stop that engaged after steady time
        ``since`` (s), or None.  Read from the stop's time the node reports in every status
        after it (``last_safe_stop_steady_s``, ``last_stale_hold_steady_s``: the steady clock
        this process shares), so that a status lost on the way (/diagnostics keeps the last 10
        of a writer) hides no stop.
        """
        key = f'{STOP_KEYS[node]}_steady_s'
        for name, entry in self.diagnostic_history:
            if name != f'{self.namespace}/{node}' or key not in entry['values']:
                continue
            try:
                at = float(entry['values'][key])
            except ValueError:          # not a node's status: any peer may publish one
                continue
            if at > since:
                return entry['values']
        return None

    def process_groups(self):
        """[(label, [NodeSpec])]: the processes of ``layout``, a shared one labelled with its
        nodes' labels joined by '+'.
        """
        by_label = {spec.label or spec.executable: spec for spec in self.specs}
        groups, grouped = [], set()
        for names in LAYOUTS[self.layout]:
            members = [by_label[name] for name in names if name in by_label]
            if len(members) > 1:
                groups.append(('+'.join(name for name in names if name in by_label), members))
                grouped.update(name for name in names if name in by_label)
        alone = [(label, [spec]) for label, spec in by_label.items() if label not in grouped]
        return alone + groups

    def start(self):
        for label, members in self.process_groups():
            command = members[0].command() if len(members) == 1 else \
                container_command(members, self.layout in INTRA_PROCESS_LAYOUTS)
            command = scheduled(command, self.priority, self.cpus.get(label))
            self.processes.append(NodeProcess(command, self.log_dir / f'{label}.log',
                                              label, env=self.env).start())
        return self

    def stop(self):
        """Stop every process, one after the other, the last started first: each one's SIGINT
        waits for the exit of the one before (:meth:`NodeProcess.stop`).  Their exit codes by
        label.

        Not all at once, because Fast DDS 2.14 can deadlock the deletion of a participant
        (eProsima/Fast-DDS#6513): rmw_fastrtps first removes the participant's listener,
        which waits without a bound for a discovery callback in progress, and in the wheels'
        build that wait keeps the lock the callback needs to end.  A callback is in progress
        when a peer removes its endpoints or itself, which is what peers stopping at once do;
        stopped in turn, each process deletes its participant while its peers run unchanged.
        """
        codes = {}
        for proc in reversed(self.processes):
            codes[proc.label] = proc.stop()
        self.processes = []
        return codes

    def process(self, label):
        """The NodeProcess of ``label`` (the executable name unless the spec gives one)."""
        for proc in self.processes:
            if proc.label == label:
                return proc
        raise KeyError(f'no process {label!r} (have {[p.label for p in self.processes]})')

    def check_alive(self):
        for proc in self.processes:
            if proc.label in self.expected_down:
                continue
            if not proc.alive():
                raise RuntimeError(f'{proc.label} exited with {proc.process.returncode}:\n'
                                   f'{proc.output()[-3000:]}')

    def run(self, timeout=120.0, settle_diagnostics=True):
        """Start, record until done (or ``timeout`` s wall), stop.  Returns self."""
        import rclpy
        from redelta_nodes.common import make_executor
        # the monitor in this process: the chain's domain and Fast DDS profile
        os.environ.update({k: self.env[k] for k in ('ROS_DOMAIN_ID',
                                                    'ROS_AUTOMATIC_DISCOVERY_RANGE',
                                                    PROFILE_VARIABLE) if k in self.env})
        own_context = not rclpy.ok()
        if own_context:
            rclpy.init()
        node = self._make_monitor()
        executor = make_executor(self.executor)
        executor.add_node(node)
        try:
            self.start()
            deadline = time.monotonic() + timeout
            self.wall['start'] = time.monotonic()
            pose_subscribed = False
            next_check = 0.0
            while self.last_pose_step < self.steps or self.keep_open:
                executor.spin_once(timeout_sec=POLL_PERIOD)
                self._poll()
                now = time.monotonic()
                if now < next_check:
                    continue        # the bookkeeping below costs more than a message
                next_check = now + CHECK_PERIOD
                if not pose_subscribed and 'pose' in self.record and \
                        all(sub.get_publisher_count() > 0 for sub in self._matched.values()):
                    self._pose_subscription()
                    pose_subscribed = True
                if self.on_node is not None:
                    self.on_node(self, node)
                    if self.stop_requested:
                        break
                first = self.wall.get('first_pose')
                if not self.lockstep and first is not None and \
                        now - first > self.steps * self.dt_ns / NS:
                    break
                self.check_alive()
                if now > deadline:
                    raise TimeoutError(f'chain reached step {self.last_pose_step} of '
                                       f'{self.steps} within {timeout} s; logs in '
                                       f'{self.log_dir}')
            self.wall['first_step'] = self.wall.get('first_pose')
            self.wall['last_step'] = self.wall.get('last_pose', time.monotonic())
            self.wall['end'] = time.monotonic()
            self.cpu['end'] = self._cpu_seconds()
            if settle_diagnostics:
                # On until every chain node's status of after the last step came (the
                # periodic diagnostics, every 0.5 s: the figures of the whole run), and until
                # the recorded streams have been quiet for SETTLE_QUIET s: a monitor held up
                # by a loaded machine is still working through a backlog of samples when the
                # last pose arrives.  On a loaded machine the discovery of a node's
                # /diagnostics writer can take seconds, longer than a short run (at most
                # SETTLE_MAX s in all).
                start = last_sample = time.monotonic()
                received = self._received()
                reporting = {f'{self.namespace}/{spec.executable}' for spec in self.specs
                             if spec.executable in NODES}
                while True:
                    executor.spin_once(timeout_sec=POLL_PERIOD)
                    self._poll()
                    now = time.monotonic()
                    if self._received() != received:
                        received, last_sample = self._received(), now
                    settled = (now - last_sample >= SETTLE_QUIET
                               and all(self.diagnostics.get(name, {}).get('wall', 0.0)
                                       > self.wall['last_step'] + SETTLE_LATENCY
                                       for name in reporting))
                    if settled or now - start >= SETTLE_MAX:
                        break
        finally:
            self._poll()        # before the stop: what came while the chain still ran
            self.exit_codes = self.stop()
            self._decode()
            executor.remove_node(node)
            for subscription in self._polled:
                subscription.destroy()
            node.destroy_node()
            if own_context:
                rclpy.try_shutdown()
        return self

    def _received(self):
        """How many samples of each recorded stream have arrived so far."""
        return tuple(len(samples) for samples in self.raw.values())

    def _cpu_seconds(self):
        """CPU time (user + system, s) of every node process and of this one (the monitor),
        from /proc (Linux); {} where it cannot be read.
        """
        out = {}
        for proc in self.processes:
            seconds = proc.cpu_seconds()
            if seconds is not None:
                out[proc.label] = seconds
        out['monitor'] = time.process_time()
        return out

    def cpu_per_step(self):
        """CPU milliseconds each process spent per simulated step between the first and the
        last recorded pose (lockstep), {label: ms}; {} if not measured.
        """
        first, last = self.cpu.get('first_pose'), self.cpu.get('last_pose')
        if not first or not last or self.steps <= 0:
            return {}
        return {k: 1e3 * (last[k] - first[k]) / self.steps for k in first if k in last}

    def cpu_per_wall_second(self):
        """CPU seconds each process used per second of wall time from the first recorded pose
        to the end of the recording, {label: s/s}; {} if not measured.
        """
        first, last = self.cpu.get('first_pose'), self.cpu.get('end')
        wall = self.wall.get('end', 0.0) - (self.wall.get('first_pose') or 0.0)
        if not first or not last or wall <= 0.0 or self.wall.get('first_pose') is None:
            return {}
        return {k: (last[k] - first[k]) / wall for k in first if k in last}

    def logs(self):
        """The log of each process by its label ('plant+distributor'), and of each node by
        its name (a node that shares a process: that process's log).
        """
        out = {}
        for path in sorted(self.log_dir.glob('*.log')):
            out[path.stem] = path.read_text()
            for node in path.stem.split('+'):
                out.setdefault(node, out[path.stem])
        return out

    @property
    def wall_duration(self):
        return self.wall['last_step'] - self.wall['first_step']


__all__ = ['DEFAULT_LAYOUT', 'INTRA_PROCESS_LAYOUTS', 'LAYOUTS',
           'ChainRun', 'NodeProcess', 'NodeSpec', 'chain_specs', 'container_command',
           'fifo_permitted', 'find_config_dir', 'find_executable', 'isolate_ros_environment',
           'run_child', 'runner_environment', 'scheduled', 'spawn', 'wait_for_a_recorder']
