# Copyright 2026 The redelta authors
# SPDX-License-Identifier: Apache-2.0
"""plant node: the simulated robot (exact forward dynamics, fixed-step RK4, zero-order hold).

Its own robot YAML (``robot``, plus ``payload_mass``, friction, a torque-limit scale and seeded
sensor noise) may differ from the controller's.  Subscribes ``joint_command`` (effort, N m)
and ``external_wrench`` (geometry_msgs/WrenchStamped, base frame, held until the next one);
publishes ``joint_states`` (measured q, qdot and the effort applied during the last step),
``platform_pose`` (the true position) and /diagnostics.  It never applies a non-finite or
over-limit torque: such commands are dropped (non-finite) or saturated.

Fault injection: ``failed_actuators`` (runtime parameter, actuators that produce no torque)
and ``scheduled_failure_actuator`` / ``scheduled_failure_time`` (one actuator fails when the
simulated time reaches that value: reproducible).

Modes: lockstep (``lockstep: true``): publishes /clock and the state of step k, then waits
for the joint_command stamped t_k; only then integrates to t_{k+1}.  While waiting it
re-sends the clock and state every ``resend_period`` s (a reader that joined late still
starts).  Real time: a wall-clock timer steps at ``rate``; a command is taken only if its
stamp is at most ``command_timeout`` old, at most ``stamp_tolerance`` in the future and newer
than the last one taken.  When the newest
command is older than ``command_timeout`` a safe stop
(:class:`redelta_core.simulation.SafeStop`: gravity compensation and damping from the
plant's own model, then a position hold once the platform is slower than 5 mm/s or has
braked for 5 / safe_stop_damping s) holds the platform until commands are fresh again;
reported on /diagnostics with the age of the last command and the ticks since it when the
stop engaged.

``command_interface: ros2_control`` (redelta_nodes.command_interface): the plant stands in
for a controller manager with joint_state_broadcaster and an effort controller: it publishes
``/joint_states`` in the order of ``controller_joints`` and takes Float64MultiArray efforts on
``/<controller_name>/commands``, unstamped (lockstep: each as the command of the state
published last; real time: the newest holds, fresh by its arrival).

Untrusted input: every message is checked (names, lengths, finite values, stamps, the
external wrench's frame and magnitude) and dropped with a reason; a second writer on
joint_command is reported as ERROR (:class:`redelta_nodes.node_base.PublisherWatch`).
"""

import time

import numpy as np
from geometry_msgs.msg import PoseStamped, WrenchStamped
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from redelta_core import UnreachableError
from redelta_core.model.kernels import kernel_array, kernel_input
from redelta_core.simulation import Friction, PlantSimulator, SafeStop, peak_torque_ratio

from . import qos
from .command_interface import CommandInterface, interface_specs
from .common import (DEFAULT_NAMESPACE, ERROR, OK, STEADY, WARN, Diagnostics, DropCounter,
                     ThrottledLog, executor_spec, run_node)
from .conversions import MessageError, ns_to_stamp, read_wrench, stamp_problem
from .transport import BUS
from . import rolling_window
from .node_base import ControlNode, PublisherWatch
from .parameters import (ParameterSet, Spec, StartupError, finite_vector,
                         load_robot_parameter, one_of)
from .rolling_window import RollingWindow
from .transport.wire import pose_layout, split_stamp

NS = 1_000_000_000
WINDOW = 20000
MAX_CATCH_UP = 20       # real time: steps a late tick may integrate
PUBLISHED_KEPT = 64     # real time: publish times kept to match the commands that answer them


def parameter_specs():
    return [
        Spec('robot', '', "the plant's robot YAML (path or topology name)", read_only=True),
        Spec('engine', 'model', "'model' (redelta_core's rigid-body model, RK4) or 'mujoco' "
             '(the real closed-chain linkage in MuJoCo, redelta_mujoco: docs/mujoco.md)',
             read_only=True, check=one_of('model', 'mujoco')),
        Spec('payload_mass', 0.0, 'payload on the platform unknown to the controller, kg',
             (0.0, 100.0), read_only=True),
        Spec('rate', 1000.0, 'simulation and control rate, Hz', (1.0, 10000.0),
             read_only=True),
        Spec('lockstep', True, 'lockstep with /clock (true) or wall-clock real time (false)',
             read_only=True),
        Spec('initial_position', [-0.1525, 0.0, -0.775], 'platform start, m (base frame)',
             check=finite_vector(), read_only=True),
        Spec('viscous_friction', 0.0, 'joint viscous friction, N m s/rad', (0.0, 1000.0),
             read_only=True),
        Spec('coulomb_friction', 0.0, 'joint Coulomb friction, N m', (0.0, 1000.0),
             read_only=True),
        Spec('torque_limit_scale', 1.0, "plant saturation = scale x the YAML's torque limits",
             (0.01, 10.0), read_only=True),
        Spec('position_noise', 0.0, 'joint angle noise std, rad', (0.0, 0.1), read_only=True),
        Spec('velocity_noise', 0.0, 'joint rate noise std, rad/s', (0.0, 10.0),
             read_only=True),
        Spec('noise_seed', 0, 'seed of the sensor noise', (0, 2**31 - 1), read_only=True),
        Spec('failed_actuators', None, 'actuator indices (0-based) that produce no torque',
             kind='int_array'),
        Spec('scheduled_failure_actuator', -1, 'actuator that fails at scheduled_failure_time '
             '(-1: none)', (-1, 63), read_only=True),
        Spec('scheduled_failure_time', 0.0, 'simulated time of the scheduled failure, s',
             (0.0, 1.0e6), read_only=True),
        Spec('command_timeout', 0.02, 'real time: a command older than this (s) engages the '
             'safe stop; older stamps are dropped', (0.0001, 10.0)),
        Spec('stamp_tolerance', 0.005, 'real time: a command stamped more than this (s) in '
             'the future is dropped (clock offset between hosts)', (0.0, 1.0)),
        Spec('safe_stop_damping', 40.0, 'safe stop: task-space damping, 1/s', (0.0, 1000.0)),
        Spec('safe_stop_stiffness', 400.0, 'safe stop: task-space stiffness of the position '
             'hold that follows the braking, 1/s^2 (damping^2 / 4: critically damped)',
             (0.0, 1.0e6)),
        Spec('max_external_force', 1000.0, 'an external_wrench with a larger force (N) is '
             'dropped', (0.0, 1.0e6)),
        Spec('resend_period', 0.2, 'lockstep: re-send clock and state while waiting, s',
             (0.01, 10.0)),
        Spec('clock_period_steps', 25, 'lockstep: publish /clock every this many steps (and on '
             're-sends).  >1 saves every sim-time node a wake-up per step; the trajectory '
             'lookahead must exceed it', (1, 1000), read_only=True),
        Spec('max_steps', 0, 'lockstep: stop stepping after this many steps (0: never); the '
             'platform then stays where it is and the status says finished', (0, 2**31 - 1),
             read_only=True),
        Spec('wait_for_subscribers', 0, 'lockstep: do not start before joint_states has this '
             'many subscribers (e.g. 2: the distributor and a recorder)', (0, 100),
             read_only=True),
        Spec('wait_for_pose_subscribers', 0, 'lockstep: do not start before platform_pose '
             'has this many subscribers', (0, 100), read_only=True),
        *interface_specs(),
        executor_spec(),
    ]


class PlantNode(ControlNode):
    def __init__(self, **node_options):
        """``node_options``: rclpy Node keyword arguments (``cli_args`` of this node in a
        shared process, see :mod:`redelta_nodes.container`).
        """
        super().__init__('plant', namespace=DEFAULT_NAMESPACE, **node_options)
        self.params = ParameterSet(self, parameter_specs(), self._on_change)
        prm = self.params
        if self.get_parameter('use_sim_time').value:
            raise StartupError('the plant is the clock: run it with use_sim_time false')
        robot = load_robot_parameter(prm['robot'], prm['payload_mass'])
        scale = prm['torque_limit_scale']
        if scale != 1.0:
            robot = robot.with_torque_scale(scale)
        self.robot = robot
        n = robot.n
        self._check_indices(prm['failed_actuators'], StartupError)
        sched = prm['scheduled_failure_actuator']
        if sched >= n:
            raise StartupError(f"parameter 'scheduled_failure_actuator': {sched} outside "
                               f'-1..{n - 1}')
        self.dt_ns = int(round(NS / prm['rate']))
        simulator = PlantSimulator
        if prm['engine'] == 'mujoco':
            try:
                from redelta_mujoco.plant import MujocoPlant
            except ImportError as exc:
                raise StartupError(f"parameter 'engine': 'mujoco' needs redelta_mujoco and the "
                                   f'mujoco package ({exc})') from None
            simulator = MujocoPlant
        try:
            self.sim = simulator(
                robot, self.dt_ns / NS, prm['initial_position'],
                friction=Friction(prm['viscous_friction'], prm['coulomb_friction']),
                position_noise=prm['position_noise'], velocity_noise=prm['velocity_noise'],
                seed=prm['noise_seed'])
        except UnreachableError as exc:
            raise StartupError(f"parameter 'initial_position': {exc}") from None
        self.manual_failed = set(prm['failed_actuators'])
        self.scheduled = (sched, prm['scheduled_failure_time']) if sched >= 0 else None
        self._apply_failures()
        self.lockstep = prm['lockstep']
        self.diagnostics = Diagnostics(self, robot.name)
        self.drops = DropCounter(self, self.diagnostics)
        self.log = ThrottledLog(self.get_logger())
        # the per-step topics are taken and published as bytes (redelta_nodes.transport.wire)
        self.interface = CommandInterface.from_parameters(robot.joint_names, prm)
        self.command_topic = self.interface.command_topic
        self.command_input = self.interface.command_input()
        self.encode_state = self.interface.state_encoder()
        self.pose_layout = pose_layout()
        self.external_force = None
        self.clock_msg = Clock()
        self.state_pub = self.create_publisher(JointState, self.interface.state_topic,
                                               qos.control_writer(self.lockstep),
                                               intra_process=True)
        # intra-process only for its write to wait with the others (intra_process.py)
        self.pose_pub = self.create_publisher(PoseStamped, 'platform_pose', qos.MONITOR,
                                              intra_process=True)
        self.clock_pub = self.create_publisher(Clock, '/clock', qos.control(self.lockstep)) \
            if self.lockstep else None
        self.create_subscription(self.interface.command_type, self.command_topic,
                                 self._on_command, qos.control(self.lockstep), raw=True,
                                 intra_process=True)
        self.create_subscription(WrenchStamped, 'external_wrench', self._on_wrench,
                                 qos.control(self.lockstep))
        # statistics
        rolling_window.warm_up()
        self.step_walls = RollingWindow(WINDOW)
        self.step_computes = RollingWindow(WINDOW)
        self.publish_times = RollingWindow(WINDOW)     # s, the publishes of a step's state
        # s, this thread's CPU time of a step (lockstep) or tick (real time), publishes
        # included: the wall times also hold the waits for a core
        self.step_cpu_times = RollingWindow(WINDOW)
        self.latencies = RollingWindow(WINDOW)
        self.latency_max = 0.0
        # real time: when each recent state was published (time.time_ns), by step modulo
        # PUBLISHED_KEPT, for the latency of the command that answers it
        self.published_at = [(None, 0)] * PUBLISHED_KEPT
        self.answered_states = 0        # real time: states answered before the next tick
        self.unanswered_states = 0      # ... and those whose answer came later or never
        self.tick_lateness = RollingWindow(WINDOW)
        self.missed_deadlines = 0
        self.time_slips = 0
        self.rt_origin = None           # real time: system-clock ns of simulated time 0
        self.saturated_steps = 0
        self.workspace_stops = 0
        self.rejected_commands = 0
        self.first_wall = self.last_step_wall = None
        self.published_wall = time.perf_counter()
        self.safe = SafeStop(robot, prm['command_timeout'], prm['safe_stop_damping'],
                             prm['safe_stop_stiffness'])
        self.newest_command_ns = None   # real time: stamp of the newest command taken
        self.max_applied_ratio = 0.0    # max |applied| / limit over every step
        self.torque_min = kernel_array(self.robot.torque_min)
        self.torque_max = kernel_array(self.robot.torque_max)
        self.watch = PublisherWatch(self, {self.command_topic: 1}, self._report)
        self.create_timer(0.5, self._report, clock=STEADY)
        self.started = False
        if self.lockstep:
            self.create_timer(prm['resend_period'], self._resend, clock=STEADY)
            self._resend()
        else:
            self.create_timer(1.0 / prm['rate'], self._on_tick)
        self.get_logger().info(f'{robot.name} on the {self.sim.engine} engine: '
                               f'{"lockstep" if self.lockstep else "real time"} '
                               f'at {prm["rate"]:g} Hz from {prm["initial_position"]}')

    # ------------------------------------------------------------------ parameters
    def _check_indices(self, indices, error):
        bad = [i for i in indices if not 0 <= i < self.robot.n]
        if bad:
            reason = f'failed_actuators: indices {bad} outside 0..{self.robot.n - 1}'
            if error is StartupError:
                raise StartupError(f'parameter {reason}')
            return reason
        return None

    def _on_change(self, changes, values):
        self.safe.timeout = values['command_timeout']
        self.safe.damping = values['safe_stop_damping']
        self.safe.stiffness = values['safe_stop_stiffness']
        if 'failed_actuators' in changes:
            reason = self._check_indices(values['failed_actuators'], None)
            if reason:
                return reason
            self.manual_failed = set(values['failed_actuators'])
            self._apply_failures()
            self.get_logger().warning(f'failed actuators now {sorted(self.failed_set())}')
        return None

    def failed_set(self):
        failed = set(self.manual_failed)
        if self.scheduled is not None and self.sim.time >= self.scheduled[1] - 1e-12:
            failed.add(self.scheduled[0])
        return failed

    def _apply_failures(self):
        self.sim.set_failed(sorted(self.failed_set()))

    # ------------------------------------------------------------------ inputs
    def _on_wrench(self, msg):
        try:
            force = read_wrench(msg)
            magnitude = float(np.linalg.norm(force))
            if magnitude > self.params['max_external_force']:
                raise MessageError(f'wrench.force: {magnitude:.6g} N is more than '
                                   f'max_external_force = {self.params["max_external_force"]} N')
        except MessageError as exc:
            self.drops.drop('external_wrench', str(exc))
            return
        self.external_force = force

    def _on_command(self, data):
        try:
            ns, tau = self.command_input.read(data)
        except MessageError as exc:
            self.rejected_commands += 1
            self.drops.drop(self.command_topic, str(exc))
            return
        unstamped = ns is None      # ros2_control: it answers the newest state published
        if unstamped and self.lockstep:
            ns = self.sim.steps * self.dt_ns    # one command per state: the step's own
        if not self.lockstep:
            self._on_real_time_command(ns, tau, unstamped)
            return
        if ns != self.sim.steps * self.dt_ns or not self.started:
            return                          # an answer to a re-sent state: already stepped
        if self.params['max_steps'] and self.sim.steps >= self.params['max_steps']:
            return                          # finished
        wall = time.perf_counter()
        cpu = time.thread_time()
        step_wall = wall - self.published_wall
        if self.first_wall is None:
            self.first_wall, self.first_step = wall, self.sim.steps
        self.step_walls.add(step_wall)
        if step_wall > self.dt_ns / NS:
            self.missed_deadlines += 1
        self._step(tau)
        self._publish_state()
        self.last_step_wall = time.perf_counter()
        self.step_cpu_times.add(time.thread_time() - cpu)
        self.step_computes.add(self.last_step_wall - wall)

    def _step(self, tau):
        if self.scheduled is not None and self.scheduled[0] not in self.sim.failed.nonzero()[0]:
            if self.sim.time >= self.scheduled[1] - 1e-12:
                self._apply_failures()
                self.get_logger().warning(f'scheduled failure: actuator {self.scheduled[0]} '
                                          f'stops producing torque at t = {self.sim.time:.3f} s')
        try:
            self.sim.step(tau, self.external_force)
        except (UnreachableError, np.linalg.LinAlgError) as exc:
            # the simulator did not move: the platform stops at the last reachable state
            self.workspace_stops += 1
            self.log('workspace', f'simulation would leave the workspace: {exc}; holding '
                     'still', 'error')
            self.sim.halt()
        if self.sim.limited.any():
            self.saturated_steps += 1
        ratio = peak_torque_ratio(kernel_input(self.sim.applied), self.torque_min,
                                  self.torque_max)
        if not ratio <= self.max_applied_ratio:   # NaN too: shown, never hidden
            self.max_applied_ratio = ratio

    def _publish_state(self, resend=False):
        ns = self.sim.steps * self.dt_ns
        # real time: the wall-clock time of the simulated instant (system clock, as the ROS
        # clock of every node without sim time)
        stamp_ns = ns if self.lockstep else self.rt_origin + ns
        stamp = split_stamp(stamp_ns)
        meas = self.sim.measure()
        state = self.encode_state(stamp_ns, meas.position, meas.velocity, meas.effort)
        pose = self.pose_layout.encode((*stamp, *self.sim.position.tolist()))
        self.published_wall = time.perf_counter()
        if not self.lockstep:
            self.published_at[self.sim.steps % PUBLISHED_KEPT] = (
                self.rt_origin + ns, time.time_ns())
        # joint_states first: the distributor's answer to it is the critical path of a
        # lockstep step; the trajectory runs ahead of /clock and the pose is for recording.
        self.state_pub.publish(state)
        if self.clock_pub is not None and (
                resend or self.sim.steps % self.params['clock_period_steps'] == 0):
            ns_to_stamp(ns, self.clock_msg.clock)
            self.clock_pub.publish(self.clock_msg)
        self.pose_pub.publish(pose)
        self.publish_times.add(time.perf_counter() - self.published_wall)

    def _ready(self):
        return (self.state_pub.get_subscription_count() >= self.params['wait_for_subscribers']
                and self.pose_pub.get_subscription_count()
                >= self.params['wait_for_pose_subscribers'])

    def _resend(self):
        if self.params['max_steps'] and self.sim.steps >= self.params['max_steps']:
            return
        if not self.started:
            if not self._ready():
                return
            self.started = True
            self.get_logger().info('subscribers present: starting at step 0')
            self._publish_state(resend=True)
        elif time.perf_counter() - self.published_wall >= self.params['resend_period']:
            self._publish_state(resend=True)

    # ------------------------------------------------------------------ real time
    # each tick integrates every step that is due with the command that is fresh, or with the
    # safe stop's torque when none is, then publishes the state; a command stamped with a
    # state's stamp answers that state (the state-to-command latency, command_latency_*)
    def _on_real_time_command(self, ns, tau, unstamped):
        """Take the command ``tau`` (n,) N m stamped ``ns`` (``unstamped``: ros2_control's,
        which holds as the newest, fresh by its arrival) if its stamp is fresh, and count the
        latency of the state it answers.
        """
        now = time.time_ns()
        if unstamped:
            # as an effort controller: the newest command holds; fresh by its arrival
            ns = None if self.rt_origin is None else self.rt_origin + \
                self.sim.steps * self.dt_ns
        else:
            reason = stamp_problem(ns, now, self.newest_command_ns,
                                   int(self.params['command_timeout'] * NS),
                                   int(self.params['stamp_tolerance'] * NS))
            if reason is not None:
                self.rejected_commands += 1
                self.drops.drop(self.command_topic, reason)
                return
        stamp, published = self.published_at[
            ((ns - self.rt_origin) // self.dt_ns) % PUBLISHED_KEPT] \
            if ns is not None and self.rt_origin is not None else (None, 0)
        if stamp == ns and ns != self.newest_command_ns:
            latency = (now - published) * 1e-9
            self.latencies.add(latency)
            self.latency_max = max(self.latency_max, latency)
        self.newest_command_ns = ns
        self.safe.accept(tau, time.monotonic())

    def _on_tick(self):
        """Real time: the simulated time follows the wall clock.  A late tick integrates
        every step that is due (the same command, zero-order hold), so physics never slows
        down with a loaded machine; beyond MAX_CATCH_UP steps the simulation slips instead
        (counted in ``time_slips``).
        """
        now_ns = time.time_ns()
        if self.rt_origin is None:
            self.rt_origin = now_ns - self.sim.steps * self.dt_ns
        due = (now_ns - self.rt_origin) // self.dt_ns - self.sim.steps
        if due <= 0:
            return
        # how late this tick is for the first step it integrates, and whether the state
        # published last got its command before now
        self.tick_lateness.add(
            (now_ns - self.rt_origin - (self.sim.steps + 1) * self.dt_ns) * 1e-9)
        if self.sim.steps and self.published_at[self.sim.steps % PUBLISHED_KEPT][0] is not None:
            if self.newest_command_ns == self.rt_origin + self.sim.steps * self.dt_ns:
                self.answered_states += 1
            else:
                self.unanswered_states += 1
        if due > 1:
            self.missed_deadlines += 1
        if due > MAX_CATCH_UP:
            self.time_slips += 1
            self.log('slip', f'{due} steps due at once (more than {MAX_CATCH_UP}): the '
                     'simulation slips behind the wall clock', 'error')
            self.rt_origin = now_ns - (self.sim.steps + 1) * self.dt_ns
            due = 1
        safe = self.safe
        tau, event = safe.select(time.monotonic(), self.sim.position, self.sim.velocity,
                                 self.sim.failed)
        if event == 'engaged':
            why = 'no command yet' if safe.received is None else (
                f'newest command {safe.last_age * 1e3:.1f} ms old (timeout '
                f'{safe.timeout * 1e3:g} ms), {safe.last_ticks} ticks after the last fresh one')
            self.get_logger().warning(f'safe stop engaged: {why}')
            self.diagnostics.publish(WARN, f'safe stop: {why}', self._values(), force=True)
        elif event == 'released':
            self.get_logger().info('commands fresh again: leaving the safe stop')
        wall = time.perf_counter()
        cpu = time.thread_time()
        if self.first_wall is None:
            self.first_wall, self.first_step = wall, self.sim.steps
        for _ in range(due):
            self._step(tau)
        self._publish_state()
        self.last_step_wall = time.perf_counter()
        self.step_cpu_times.add(time.thread_time() - cpu)

    # ------------------------------------------------------------------ status
    def _values(self):
        steps = self.sim.steps
        values = {'mode': 'lockstep' if self.lockstep else 'real time',
                  'engine': self.sim.engine,
                  'steps': steps, 'sim_time': f'{self.sim.time:.6f}',
                  'failed_actuators': sorted(self.failed_set()),
                  'applied_effort': np.round(self.sim.applied, 4).tolist(),
                  'saturated_steps': self.saturated_steps,
                  'workspace_stops': self.workspace_stops,
                  'missed_deadlines': self.missed_deadlines, 'time_slips': self.time_slips,
                  'rejected_commands': self.rejected_commands,
                  'max_applied_ratio': f'{self.max_applied_ratio:.6f}',
                  'safe_stop': self.safe.engaged, 'safe_stop_count': self.safe.count,
                  'safe_stops_before_first_command': self.safe.count_before_command}
        if self.safe.last_ticks is not None:
            values['last_safe_stop_ticks'] = self.safe.last_ticks
            # when it engaged, on the steady clock every process of the machine shares
            values['last_safe_stop_steady_s'] = f'{self.safe.engaged_at:.6f}'
            if self.safe.last_age is not None:
                values['last_safe_stop_age_ms'] = f'{self.safe.last_age * 1e3:.3f}'
        if self.first_wall is not None and steps > self.first_step:
            # up to the last step, so a finished run (max_steps) keeps its figure
            wall = self.last_step_wall - self.first_wall
            simulated = (steps - self.first_step) * self.dt_ns / NS
            values['real_time_factor'] = f'{simulated / wall:.4f}'
        if self.lockstep and len(self.step_walls):
            p50, p99 = self.step_walls.percentiles(50, 99)
            values['step_wall_p50_us'] = f'{p50 * 1e6:.1f}'
            values['step_wall_p99_us'] = f'{p99 * 1e6:.1f}'
        if self.lockstep and len(self.step_computes):
            values['step_compute_p50_us'] = f'{self.step_computes.percentiles(50)[0] * 1e6:.1f}'
        if len(self.step_cpu_times):
            values['step_cpu_p50_us'] = f'{self.step_cpu_times.percentiles(50)[0] * 1e6:.1f}'
        if BUS.writes and steps:
            # this process's DDS copies for observers, made after its steps (intra_process.py)
            values['deferred_writes'] = BUS.writes
            values['deferred_write_cpu_per_step_us'] = f'{BUS.write_cpu_s / steps * 1e6:.1f}'
        if len(self.publish_times):
            values['step_publish_p50_us'] = f'{self.publish_times.percentiles(50)[0] * 1e6:.1f}'
        if self.latencies.count:
            p50, p99 = self.latencies.percentiles(50, 99)
            values['command_latency_p50_us'] = f'{p50 * 1e6:.1f}'
            values['command_latency_p99_us'] = f'{p99 * 1e6:.1f}'
            values['command_latency_max_us'] = f'{self.latency_max * 1e6:.1f}'
            values['command_latency_samples'] = self.latencies.count
        if self.tick_lateness.count:
            p50, p99 = self.tick_lateness.percentiles(50, 99)
            values['tick_lateness_p50_us'] = f'{p50 * 1e6:.1f}'
            values['tick_lateness_p99_us'] = f'{p99 * 1e6:.1f}'
            checked = self.answered_states + self.unanswered_states
            values['states_answered_before_next_step'] = self.answered_states
            values['states_not_answered_before_next_step'] = self.unanswered_states
            if checked:
                values['answered_before_next_step_fraction'] = \
                    f'{self.answered_states / checked:.4f}'
        if self.lockstep and self.published_wall is not None:
            values['waiting_for_step'] = steps
            values['waiting_s'] = f'{time.perf_counter() - self.published_wall:.3f}'
        return self.input_values(values)

    def _report(self):
        values = self._values()
        finished = self.lockstep and self.params['max_steps'] and \
            self.sim.steps >= self.params['max_steps']
        waiting = self.lockstep and time.perf_counter() - self.published_wall > 1.0
        self.publish_status(
            values,
            (ERROR, 'safe stop engaged') if self.safe.engaged else None,
            (OK, f'finished: {self.sim.steps} steps') if finished else None,
            (WARN, 'waiting for subscribers before step 0')
            if self.lockstep and not self.started else None,
            (WARN, f'waiting for joint_command of step {self.sim.steps} (t = '
                   f'{self.sim.time:.3f} s) for {values["waiting_s"]} s') if waiting else None)


def main(args=None):
    return run_node(PlantNode, args, 'plant')


if __name__ == '__main__':
    raise SystemExit(main())
