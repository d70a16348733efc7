# Copyright 2026 The redelta authors
# SPDX-License-Identifier: Apache-2.0
"""trajectory node: jerk-limited, time-optimal platform reference with ruckig.

Plays a task (config/tasks/*.yaml: waypoints, dwell, cycles) and retargets online to goals on
``goal`` (geometry_msgs/PointStamped, base frame); every target is checked for reachability
first, a rejected goal is logged and reported on /diagnostics while the motion in progress
continues.  Publishes ``reference`` (trajectory_msgs/MultiDOFJointTrajectory, one point: the
platform position, velocity, acceleration in the base frame, stamped with the time it is
for).

Start: with ``start_from_measured`` the plan starts where the platform is, from the forward
kinematics of the first ``joint_states`` (the task's own start when the two agree within
1 nm), so a restarted node never steps the reference; nothing is published before that.

Lockstep: driven by /clock; when the clock reaches step k it publishes the references of the
steps up to k + lookahead (the reference does not depend on the state, so running ahead
takes the trajectory and kinematics hops out of the critical loop).  A /clock equal to the
last one is the plant re-sending while it waits: the references from that step on are
published again, so a sample lost on the way (a reader held up for longer than the writers'
history) cannot stall the chain.  A /clock that goes back changes nothing, one more than
``max_clock_jump`` steps ahead is dropped, and each /clock publishes at most lookahead + 1
references, so a hostile clock can neither run the chain far ahead nor flood it.

Real time: a wall-clock timer at ``rate`` publishes the reference for lookahead periods from
now (the distributor picks, for each measured state, the reference of that state's time), and
the node supervises the motion: when the measured
platform is more than ``following_error_limit`` from the reference of its own stamp, or no
fresh joint_states came for ``state_timeout``, it holds: the reference becomes the measured
position (latched once the platform is slower than 5 mm/s, or after 0.25 s), so a controller
that comes back starts where the platform is.  A goal, or the ``resume`` service
(std_srvs/Trigger: the rest of the task from the hold position), ends the hold
(:mod:`redelta_nodes.trajectory_hold`).

Actions (:mod:`redelta_nodes.trajectory_actions`): MoveTo on ``move_to`` and RunTask on
``run_task`` (redelta_interfaces), one goal at a time, with feedback, cancel (a stop on the
path) and a result; a goal on the ``goal`` topic takes the same path and preempts them.
Publishes ``trajectory_state`` (redelta_interfaces/TrajectoryState) at 2 Hz and on each change
of mode or goal.
"""

from collections import deque

import numpy as np
from geometry_msgs.msg import PointStamped
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Header
from std_srvs.srv import Trigger
from trajectory_msgs.msg import MultiDOFJointTrajectory

from redelta_core import RobotConfigError
from redelta_core.control import StateEstimator
from redelta_core.motion.trajectory import (MotionLimits, MotionPlan, TrajectoryError,
                                            load_task, prepare_task)

from . import qos
from .command_interface import CommandInterface, interface_specs
from .common import (DEFAULT_NAMESPACE, OK, STEADY, WARN, Diagnostics, DropCounter, ThrottledLog,
                     executor_spec, run_node)
from .conversions import (MessageError, loop_residual_problem, read_point, stamp_ns,
                          stamp_problem)
from .node_base import ControlNode, PublisherWatch
from .trajectory_actions import GoalActions
from .parameters import (ParameterSet, Spec, StartupError, finite_vector, load_robot_parameter,
                         resolve_config)
from .trajectory_hold import HoldSupervision
from .transport.wire import reference_layout, split_stamp

NS = 1_000_000_000
SAME_START = 1e-9        # m: a measured start this close to the task's start is the task's
GOAL_BURST = 10.0        # goals that may come at once (max_goal_rate limits the long run)


def parameter_specs():
    return [
        Spec('robot', '', 'robot YAML (path or topology name) used for reachability checks',
             read_only=True),
        Spec('task', '', "task YAML (waypoints, dwell, cycles); '' holds start_position",
             read_only=True),
        Spec('cycles', 0, 'task cycles to run; 0 takes the count from the task file',
             (0, 100000), read_only=True),
        Spec('rate', 1000.0, 'reference rate, Hz (must equal the plant rate in lockstep)',
             (1.0, 10000.0), read_only=True),
        Spec('lockstep', True, 'follow /clock and run ahead (true) or publish on a wall-clock '
             'timer (false)', read_only=True),
        Spec('lookahead', 50, 'references published this many periods ahead of their time '
             '(lockstep: of the clock); goals take effect as late', (0, 90), read_only=True),
        Spec('publish_period_steps', 10, 'real time: the timer ticks every this many periods; '
             'each tick publishes every reference on the rate grid up to lookahead periods '
             'ahead that is not out yet, and supervises once (10 periods: 10 ms at 1 kHz; '
             'fewer at low rates for a finer supervision)', (1, 50), read_only=True),
        Spec('max_clock_jump', 100, 'lockstep: a /clock more than this many steps after the '
             'last one is dropped (the plant advances it by its clock_period_steps)',
             (1, 100000), read_only=True),
        Spec('start_position', [-0.1525, 0.0, -0.775],
             'platform start (m, base frame) when the task does not give one',
             check=finite_vector(), read_only=True),
        Spec('start_from_measured', True, 'start the plan at the platform position measured '
             'by the first joint_states (false: at the task start, without waiting)',
             read_only=True),
        Spec('wait_for_subscribers', 0, 'real time: the plan leaves its hold at the measured '
             'pose only once reference has this many subscribers (e.g. 3: kinematics, the '
             'distributor and a recorder), so none misses the start of the motion', (0, 100),
             read_only=True),
        Spec('following_error_limit', 0.005, 'real time: hold when the measured platform is '
             'farther than this from its reference, m (0: never)', (0.0, 1.0)),
        Spec('state_timeout', 0.05, 'real time: hold when no joint_states came for this long, '
             's; older stamps are dropped', (0.001, 10.0)),
        Spec('stamp_tolerance', 0.005, 'real time: joint_states stamped more than this (s) '
             'in the future are dropped', (0.0, 1.0)),
        Spec('max_loop_residual', 0.001, 'joint_states whose angles close the arm loops worse '
             'than this (RMS, m) are dropped: no platform pose has them', (1e-9, 1.0)),
        Spec('max_goal_rate', 50.0, 'goals per second taken at most in the long run (bursts '
             'of up to 10 pass); more are dropped', (0.01, 10000.0)),
        Spec('use_task_limits', True, 'use the limits of the task file (else the parameters '
             'below)', read_only=True),
        Spec('max_velocity', [2.0, 2.0, 2.0], 'per-axis velocity limit, m/s (goals, tasks '
             'without limits)', check=finite_vector(positive=True)),
        Spec('max_acceleration', [20.0, 20.0, 20.0], 'per-axis acceleration limit, m/s^2',
             check=finite_vector(positive=True)),
        Spec('max_jerk', [600.0, 600.0, 600.0], 'per-axis jerk limit, m/s^3',
             check=finite_vector(positive=True)),
        Spec('feedback_rate', 10.0, 'action feedback (MoveTo, RunTask) and the check of the '
             'goal in play, Hz (steady clock)', (0.1, 100.0), read_only=True),
        Spec('goal_settle_timeout', 5.0, 'an action goal whose plan ended is ABORTED when the '
             'measured platform is not within its tolerance this long after, s (steady '
             'clock)', (0.01, 600.0)),
        Spec('reachability_margin', 0.02, 'a target is accepted when reachable with this '
             'margin (sin of the arm-forearm angle)', (0.0, 0.5)),
        *interface_specs(),
        executor_spec(),
    ]


class TrajectoryNode(GoalActions, HoldSupervision, ControlNode):
    def __init__(self, **node_options):
        """``node_options``: rclpy Node keyword arguments (``cli_args`` of this node in a
        shared process, see :mod:`redelta_nodes.container`).
        """
        super().__init__('trajectory', namespace=DEFAULT_NAMESPACE, **node_options)
        self.params = ParameterSet(self, parameter_specs(), self._on_change)
        prm = self.params
        self.robot = load_robot_parameter(prm['robot'])
        limits = MotionLimits.of(prm['max_velocity'], prm['max_acceleration'], prm['max_jerk'])
        task = None
        if prm['task']:
            try:
                task = load_task(resolve_config(prm['task'], 'tasks'))
            except RobotConfigError as exc:
                raise StartupError(f"parameter 'task': {exc}") from None
            if prm['cycles']:
                task.cycles = prm['cycles']
            try:
                task = prepare_task(self.robot, task)
            except TrajectoryError as exc:
                raise StartupError(f"parameter 'task': {exc}") from None
            if task.motions is not None:
                cycle = sum(m.duration for m in task.motions) + float(np.sum(task.dwell))
                self.get_logger().info(
                    f'time-optimal cycle on {self.robot.name}: {cycle:.4f} s, '
                    f'{60.0 / cycle:.1f} picks/min (torque margin '
                    f'{task.time_optimal["torque_margin"]:g}, payload '
                    f'{task.time_optimal["payload"]:g} kg, path jerk limit '
                    f'{task.time_optimal["jerk_max"]} m/s^3)')
            if prm['use_task_limits'] and task.limits is not None:
                limits = task.limits
        self.task = task
        self.limits = limits
        start = np.array(prm['start_position'])
        if task is not None:
            start = task.start if task.start is not None else task.waypoints[0]
        self.task_start = np.asarray(start, dtype=float)
        try:
            self.plan = self._task_plan(self.task_start)
        except TrajectoryError as exc:
            raise StartupError(f'task {prm["task"]!r}: {exc}') from None
        self.goal_limits = limits
        self.task_name = task.name if task is not None else 'hold'
        self.cycles = task.cycles if task is not None else 0
        self.dt_ns = int(round(NS / prm['rate']))
        self.lockstep = prm['lockstep']
        self.lookahead = prm['lookahead']
        self.diagnostics = Diagnostics(self, self.robot.name)
        self.drops = DropCounter(self, self.diagnostics)
        self.reference_layout = reference_layout()   # published as bytes (wire)
        self.pub = self.create_publisher(MultiDOFJointTrajectory, 'reference',
                                         qos.stream(self.lockstep), intra_process=True)
        self.create_subscription(PointStamped, 'goal', self._on_goal, qos.EVENTS)
        self.create_service(Trigger, 'resume', self._on_resume)
        from redelta_interfaces.msg import TrajectoryState
        self.TrajectoryState = TrajectoryState
        self.state_pub = self.create_publisher(TrajectoryState, 'trajectory_state', qos.EVENTS)
        self.origin_ns = None        # time of plan time 0
        self.next_step = 0           # lockstep: first step not yet published
        self.last_clock_step = None
        self.log = ThrottledLog(self.get_logger())
        self.plan_time = 0.0
        self.goals_accepted = self.goals_rejected = 0
        self.last_rejection = ''
        self.goal_tokens, self.goal_tokens_at = GOAL_BURST, 0.0
        self.finished_reported = False
        # the measured platform: start pose and, in real time, supervision
        self.started = not prm['start_from_measured']
        self.interface = CommandInterface.from_parameters(self.robot.joint_names, prm)
        self.state_topic = self.interface.state_topic
        self.state_input = self.interface.state_input(('position', 'velocity'))
        self.estimator = StateEstimator(self.robot)
        self.latest_state = None     # (stamp ns, q, qdot, steady s)
        self.checked_stamp = None    # real time: stamp of the last state supervised
        self.measured = None         # newest measured platform position (3,) m
        self.hold = None             # real time: {'reason', 'position' (latched or None)}
        self.ahead = deque(maxlen=self.lookahead + 2)   # real time: stamps published ahead
        self.next_stamp = None       # real time: the first stamp of the grid not published
        self.holds = 0
        self.stale_ticks = 0         # real time: supervision ticks with a stale state in a row
        self.last_stale_hold = None  # (age s of the newest state, stale_ticks, steady ns) then
        self.state_sub = None
        self.command_sub = None      # real time: until a controller commands
        self.waiting_for_readers = False
        self.command_input = self.interface.command_input()
        self.commanded = False
        watched = {}
        if not self.started or not self.lockstep:
            # real time: the newest state (depth 1) is taken on each tick, without a wake-up
            # of its own (transport.PolledSubscription)
            subscribe = (self.create_subscription if self.lockstep
                         else self.create_polled_subscription)
            self.state_sub = subscribe(JointState, self.state_topic, self._on_state,
                                       qos.control(self.lockstep), raw=True)
            watched[self.state_topic] = 1
        if self.lockstep:
            self.create_subscription(Clock, '/clock', self._on_clock, qos.control(self.lockstep))
            watched['/clock'] = 1
        else:
            self.create_timer(prm['publish_period_steps'] / prm['rate'], self._on_timer)
        self.watch = PublisherWatch(self, watched, self._report)
        self._create_actions()
        self.create_timer(0.5, self._report, clock=STEADY)
        self.get_logger().info(
            f'{self.task_name}: {len(self.plan.segments)} segments, {self.plan.duration:.3f} s, '
            f'{"lockstep" if self.lockstep else "real time"} at {prm["rate"]:g} Hz'
            + ('; waiting for joint_states to start from the measured pose'
               if not self.started else ''))

    # ------------------------------------------------------------------ plans
    def _task_plan(self, start, cycle=0, waypoint=0):
        """A plan from rest at ``start`` through the task from (cycle, waypoint) on."""
        plan = MotionPlan(self.robot, self.limits, start, self.params['reachability_margin'])
        if self.task is not None:
            plan.append_task(self.task, cycle, waypoint)
        return plan

    def _on_change(self, changes, values):
        if {'max_velocity', 'max_acceleration', 'max_jerk'} & changes.keys():
            self.goal_limits = MotionLimits.of(values['max_velocity'],
                                               values['max_acceleration'], values['max_jerk'])
            self.plan.limits = self.goal_limits
        if 'reachability_margin' in changes:
            self.plan.margin = values['reachability_margin']
        return None

    # ------------------------------------------------------------------ measured platform
    def _on_state(self, data):
        try:
            ns, (q, qd) = self.state_input.read(data)
        except MessageError as exc:
            self.drops.drop(self.state_topic, str(exc))
            return
        if not self.lockstep:
            newest = None if self.latest_state is None else self.latest_state[0]
            reason = stamp_problem(ns, self.get_clock().now().nanoseconds, newest,
                                   int(self.params['state_timeout'] * NS),
                                   int(self.params['stamp_tolerance'] * NS))
            if reason is not None:
                self.drops.drop(self.state_topic, reason)
                return
        if not self.started:
            self._start_from(q)
        self.latest_state = (ns, q, qd, STEADY.now().nanoseconds)

    def _platform(self, q):
        """FK of q, or None (dropped with the reason) for angles that close no loop."""
        result = self.robot.forward_kinematics(q, full_output=True)
        reason = loop_residual_problem(float(result.rms_residual),
                                       self.params['max_loop_residual'],
                                       bool(np.all(np.isfinite(result.position))))
        if reason is not None:
            self.drops.drop(self.state_topic, reason)
            return None
        return result.position

    def _no_pose(self, p):
        """Whether the estimator's last forward kinematics (position ``p``) found angles of no
        platform pose (a malformed or hostile sample): dropped with the reason, so that it
        neither trips the following-error hold nor becomes a hold position.
        """
        reason = loop_residual_problem(self.estimator.residual, self.params['max_loop_residual'],
                                       bool(np.all(np.isfinite(p))))
        if reason is not None:
            self.drops.drop(self.state_topic, reason)
        return reason is not None

    def _start_from(self, q):
        p = self._platform(q)
        if p is None:
            return
        if np.max(np.abs(p - self.task_start)) > SAME_START:
            try:
                self.plan = self._task_plan(p)
            except TrajectoryError as exc:
                self.log('start', f'cannot start from the measured pose: {exc}', 'error')
                return
        self.measured = p
        self.started = True
        self.get_logger().info(f'starting from the measured pose {np.round(p, 6).tolist()} m')
        if not self.lockstep:
            # the plan runs once a controller commands: until then the reference holds the
            # measured pose, so neither a late distributor nor the plant's safe stop makes
            # the motion run away from the platform
            self._enter_hold(f'waiting for a controller on {self.interface.command_topic}',
                             fault=False)
            self.hold['position'], self.hold['stale'] = p, False
            self.command_sub = self.create_subscription(
                self.interface.command_type, self.interface.command_topic, self._on_command,
                qos.control(self.lockstep), raw=True)
        if self.lockstep:
            # the start needs one state; every further one would only cost a wake-up
            self.destroy_subscription(self.state_sub)
            self.state_sub = None
            if self.last_clock_step is not None:
                self._publish_ahead(self.last_clock_step)

    def _on_command(self, data):
        try:
            self.command_input.read(data)
        except MessageError:
            return
        self.commanded = True

    # ------------------------------------------------------------------ publishing
    def _publish(self, ns):
        t = (ns - self.origin_ns) / NS
        self.plan_time = t
        p, v, a = self.plan.sample(t)
        self._publish_reference(ns, p, v, a)

    def _publish_reference(self, ns, p, v, a):
        self.pub.publish(self.reference_layout.encode(
            (*split_stamp(ns), *np.asarray(p, dtype=float).tolist(),
             *np.asarray(v, dtype=float).tolist(), *np.asarray(a, dtype=float).tolist())))

    def _publish_ahead(self, step):
        """Lockstep: the references up to step + lookahead, at most lookahead + 1 of them."""
        last = min(step + self.lookahead, self.next_step + self.lookahead)
        while self.next_step <= last:
            self._publish(self.next_step * self.dt_ns)
            self.next_step += 1
        self._check_finished()

    def _publish_again(self, step):
        """Lockstep: the references already published from ``step`` on, once more."""
        for k in range(max(step, self.next_step - self.lookahead - 1), self.next_step):
            self._publish(k * self.dt_ns)

    def _on_clock(self, msg):
        now = stamp_ns(msg.clock)
        if self.origin_ns is None:
            self.origin_ns = now
            self.next_step = now // self.dt_ns
        step = now // self.dt_ns
        if self.last_clock_step is not None:
            if step == self.last_clock_step:
                if self.started:
                    self._publish_again(step)      # the plant waits: a sample may be lost
                    self._publish_ahead(step)
                return
            if step < self.last_clock_step:
                return
            if step - self.last_clock_step > self.params['max_clock_jump']:
                self.drops.drop('/clock', f'clock jumped {step - self.last_clock_step} steps, '
                                f'more than max_clock_jump = {self.params["max_clock_jump"]}')
                return
        if self.last_clock_step is not None and step - self.last_clock_step > self.lookahead:
            # The plant then waits for references only the next /clock releases: it stalls
            # until its re-send period (clock_period_steps >= lookahead).
            self.log('lookahead', f'/clock advanced {step - self.last_clock_step} steps at '
                     f'once, more than lookahead = {self.lookahead}: a lockstep plant stalls '
                     'between clocks; raise lookahead above its clock_period_steps')
        self.last_clock_step = step
        if self.started:
            self._publish_ahead(step)

    def _on_timer(self):
        """Real time: the references of the grid (one period apart, from the first tick's
        time) up to now + lookahead periods that are not out yet, at most lookahead + 1 (a
        late tick skips the oldest); the distributor interpolates, for each state's time,
        between those it holds.
        """
        self.state_sub.poll()
        if not self.started:
            return
        now = self.get_clock().now().nanoseconds
        lead = self.lookahead * self.dt_ns
        if self.origin_ns is None:
            self.origin_ns = now
        if self.commanded and self.command_sub is not None and self._readers_ready():
            self.destroy_subscription(self.command_sub)
            self.command_sub = None
            self._leave_hold(self.plan, now, 'a controller commands')
        self._supervise(now)
        end = now + lead
        if self.next_stamp is None:
            self.next_stamp = now
        behind = (end - self.next_stamp) // self.dt_ns - self.lookahead
        if behind > 0:
            self.next_stamp += behind * self.dt_ns
        while self.next_stamp <= end:
            stamp = self.next_stamp
            self.next_stamp += self.dt_ns
            self.ahead.append(stamp)
            if self.hold is not None:
                self._publish_hold(stamp)
            else:
                self._publish(stamp)
        if self.hold is None:
            self._check_finished()

    def _publish_hold(self, stamp):
        zero = (0.0, 0.0, 0.0)
        self._publish_reference(stamp, self._hold_position(), zero, zero)

    # ------------------------------------------------------------------ goals
    def _next_plan_time(self):
        if self.origin_ns is None:
            return 0.0
        if self.lockstep:
            return (self.next_step * self.dt_ns - self.origin_ns) / NS
        return (self.get_clock().now().nanoseconds + (self.lookahead + 1) * self.dt_ns
                - self.origin_ns) / NS

    def _take_goal_token(self, topic):
        """A token bucket: GOAL_BURST goals at once, max_goal_rate per second in the long run;
        False (dropped with the reason) when none is left.
        """
        now = STEADY.now().nanoseconds / NS
        self.goal_tokens = min(GOAL_BURST, self.goal_tokens + (now - self.goal_tokens_at)
                               * self.params['max_goal_rate'])
        self.goal_tokens_at = now
        if self.goal_tokens < 1.0:
            self.drops.drop(topic, f'more than max_goal_rate = '
                            f'{self.params["max_goal_rate"]:g} goals/s')
            return False
        self.goal_tokens -= 1.0
        return True

    def _apply(self, retarget, fresh, what):
        """Put a goal in play, the one code path of the ``goal`` topic and the actions:
        ``retarget(plan, t)`` changes the plan from its next unpublished time t on, or, while
        holding, ``fresh(plan)`` fills a new plan from the hold position, which then plays.
        Returns what they return; TrajectoryError leaves the plan as it was.
        """
        if self.hold is not None:
            plan = MotionPlan(self.robot, self.goal_limits, self._hold_position(),
                              self.params['reachability_margin'])
            out = fresh(plan)
            self._leave_hold(plan, self.get_clock().now().nanoseconds, what)
        else:
            out = retarget(self.plan, self._next_plan_time())
        self.finished_reported = False
        return out

    def _on_goal(self, msg):
        try:
            goal = read_point(msg)
        except MessageError as exc:
            self.drops.drop('goal', str(exc))
            return
        if not self._take_goal_token('goal'):
            return
        if not self.started:
            self.drops.drop('goal', 'not started yet (waiting for joint_states)')
            return
        try:
            seg = self._apply(lambda plan, t: plan.retarget(t, goal),
                              lambda plan: plan.append_move(goal, 'goal'), 'a goal')
        except TrajectoryError as exc:
            self.goals_rejected += 1
            self.last_rejection = str(exc)
            self.get_logger().warning(f'goal rejected: {exc}')
            self.diagnostics.publish(WARN, f'goal rejected: {exc}', self._values(), force=True)
            return
        self._abort_goal('preempted by a goal on the goal topic')
        self.goals_accepted += 1
        self.get_logger().info(f'goal {np.round(goal, 4).tolist()} accepted, arrives in '
                               f'{seg.duration:.3f} s')
        # one diagnostic per goal: max_goal_rate bounds how many a peer can cause
        self.diagnostics.publish(OK, 'goal accepted', self._values(), force=True)

    # ------------------------------------------------------------------ status
    def _cycles_done(self):
        return sum(1 for c in self.plan.cycle_ends if c <= self.plan_time)

    def _values(self):
        values = {'task': self.task_name, 'plan_time': f'{self.plan_time:.6f}',
                  'duration': f'{self.plan.duration:.6f}', 'cycles': self.cycles,
                  'cycles_completed': self._cycles_done(),
                  'finished': self.plan_time >= self.plan.duration,
                  'started': self.started, 'holding': self.hold is not None,
                  'holds': self.holds,
                  'goals_accepted': self.goals_accepted,
                  'goals_rejected': self.goals_rejected,
                  'last_rejection': self.last_rejection}
        if self.hold is not None:
            values['hold_reason'] = self.hold['reason']
        if self.last_stale_hold is not None:
            age, ticks, at = self.last_stale_hold
            values['last_stale_hold_age_ms'] = f'{age * 1e3:.3f}'
            values['last_stale_hold_ticks'] = ticks
            values['last_stale_hold_steady_s'] = f'{at / NS:.6f}'
        return self.input_values(values)

    def _check_finished(self):
        if not self.finished_reported and self.plan_time >= self.plan.duration:
            self.finished_reported = True
            self.diagnostics.publish(OK, 'finished', self._values(), force=True)
            self._publish_state()

    def _mode(self):
        state = self.TrajectoryState
        if not self.started:
            return state.WAITING
        if self.hold is not None:
            return state.HOLDING
        return state.MOVING if self._plan_time_now() < self.plan.duration else state.IDLE

    def _publish_state(self):
        """trajectory_state (the report timer and each change of mode or goal calls it)."""
        mode = self._mode()
        now = self._plan_time_now()
        where = self.plan.task_position(now)
        p = self.plan.sample(now)[0] if self.hold is None else self._platform_now()
        msg = self.TrajectoryState(
            header=Header(stamp=self.get_clock().now().to_msg(), frame_id='base'),
            mode=mode, hold_reason='' if self.hold is None else self.hold['reason'],
            task=self.task_name, cycles=self.cycles, cycles_completed=self._cycles_done(),
            cycle=-1 if where is None else int(where[0]),
            waypoint=-1 if where is None else int(where[1]),
            plan_time=float(now), duration=float(self.plan.duration),
            active_goal='' if self.active is None else self.active.kind,
            goals_accepted=self.goals_accepted, goals_rejected=self.goals_rejected,
            last_rejection=self.last_rejection[:1000])
        msg.position.x, msg.position.y, msg.position.z = (float(v) for v in p)
        self.state_pub.publish(msg)

    def _report(self):
        self._publish_state()
        self.publish_status(
            self._values(),
            (WARN, f'holding: {self.hold["reason"]}') if self.hold is not None else None,
            (WARN, 'waiting for joint_states to start from the measured pose')
            if not self.started else None,
            ok='finished' if self.plan_time >= self.plan.duration else 'running')


def main(args=None):
    return run_node(TrajectoryNode, args, 'trajectory')


if __name__ == '__main__':
    raise SystemExit(main())
