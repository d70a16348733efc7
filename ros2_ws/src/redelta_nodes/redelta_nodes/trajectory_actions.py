# Copyright 2026 The redelta authors
# SPDX-License-Identifier: Apache-2.0
"""The actions of the trajectory node: MoveTo on ``move_to`` and RunTask on ``run_task``
(redelta_interfaces), served with rclpy's ActionServer.

One goal at a time.  Every goal that passes the rate limit is accepted by the action protocol;
one the node cannot take (a malformed field, an unreachable target, a node not ready) then
finishes at once with outcome REJECTED and the reason naming the field, so a client always
learns why.  A goal is put in play as it is accepted, in the callback that sends the goal
response, so whatever a client sends after that response finds it in play.  A taken goal
replaces the rest of the plan through the same code path as a goal on the ``goal`` topic
(:meth:`TrajectoryNode._apply`): a motion in progress is retargeted without a jump, a hold is
left.  A newer goal (either action or the topic) aborts the running one with that reason; a
cancel brings the platform to rest on its path
(:meth:`redelta_core.motion.trajectory.MotionPlan.stop`, within the jerk limits) and the plan
then holds there; a fault hold (real time) aborts the goal with the hold's reason.

A goal ends REACHED once the plan is at its end and the measured platform (forward kinematics
of ``joint_states``; the reference when the node has no joint states, e.g. lockstep without a
plant) is within the goal's tolerance of the target, ABORTED when it is not within
``goal_settle_timeout`` s after that.  Feedback goes out at ``feedback_rate``: the reference
now (whose distance to the target never grows) and the measured platform beside it.

A mixin of :class:`redelta_nodes.trajectory_node.TrajectoryNode`, whose plan, clock and hold
state it uses.
"""

import math
import re
from dataclasses import dataclass, field
from typing import Any, Tuple

import numpy as np
from geometry_msgs.msg import Point
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.task import Future
from sensor_msgs.msg import JointState

from redelta_core import RobotConfigError
from redelta_core.motion.trajectory import Task, TrajectoryError, load_task, prepare_task

from . import qos
from .common import STEADY
from .conversions import BASE_FRAME, MessageError, finite_array
from .parameters import StartupError, resolve_config

NS = 1_000_000_000
DEFAULT_TOLERANCE = 1e-3     # m
MAX_TOLERANCE = 0.1          # m
MAX_WAYPOINTS = 1000
MAX_MOVES = 10000            # waypoints x cycles of one RunTask goal: its plan is made at once
TASK_NAME = re.compile(r'^[A-Za-z0-9_\-]{1,64}(\.yaml)?$')


@dataclass
class ActiveGoal:
    """The goal in play: ``kind`` 'move_to' or 'run_task', its handle, the future its
    execute callback waits on ((outcome, reason)), the target (3,) m and tolerance m; a task's
    waypoint count, cycles and the plan time its first cycle starts.
    """

    kind: str
    handle: object
    done: Future
    target: np.ndarray
    tolerance: float
    waypoints: int = 0
    cycles: int = 0
    begin: float = 0.0
    stopping: bool = False
    arrived_at: int = None           # steady ns at which the plan reached its end
    extra: dict = field(default_factory=dict)


def _scaling(value, name):
    value = float(value)
    if value == 0.0:
        return 1.0
    if not math.isfinite(value) or not 0.0 < value <= 1.0:
        raise MessageError(f'{name}: expected a number in (0, 1] (0: 1), got {value!r}')
    return value


def _tolerance(value):
    value = float(value)
    if value == 0.0:
        return DEFAULT_TOLERANCE
    if not math.isfinite(value) or not 0.0 < value <= MAX_TOLERANCE:
        raise MessageError(f'position_tolerance: expected a number in [0, {MAX_TOLERANCE}] m '
                           f'(0: {DEFAULT_TOLERANCE}), got {value!r}')
    return value


def _point(msg, name):
    return finite_array((msg.x, msg.y, msg.z), name)


def read_move_to(goal: Any) -> Tuple[np.ndarray, float, float, float]:
    """MoveTo.Goal -> (target (3,) m, velocity scaling, acceleration scaling, tolerance m);
    MessageError naming the field.
    """
    frame = goal.target.header.frame_id
    if frame not in ('', BASE_FRAME):
        raise MessageError(f'target.header.frame_id: expected {BASE_FRAME!r} (or empty), got '
                           f'{frame[:40]!r}')
    return (_point(goal.target.point, 'target.point'),
            _scaling(goal.velocity_scaling, 'velocity_scaling'),
            _scaling(goal.acceleration_scaling, 'acceleration_scaling'),
            _tolerance(goal.position_tolerance))


def read_run_task(goal: Any) -> Tuple[Task, float, float, float]:
    """RunTask.Goal -> (Task, velocity scaling, acceleration scaling, tolerance m) (the task
    not yet prepared for a robot); MessageError naming the field.
    """
    scales = (_scaling(goal.velocity_scaling, 'velocity_scaling'),
              _scaling(goal.acceleration_scaling, 'acceleration_scaling'))
    tolerance = _tolerance(goal.position_tolerance)
    name = goal.task_name
    if name and (len(goal.waypoints) or len(goal.dwell)):
        raise MessageError('waypoints: give a task_name or inline waypoints (and dwell), '
                           'not both')
    if name:
        if not TASK_NAME.match(name):
            raise MessageError(f'task_name: expected the name of a file of config/tasks '
                               f'(letters, digits, _ and -), got {name[:70]!r}')
        try:
            task = load_task(resolve_config(name, 'tasks'))
        except (StartupError, RobotConfigError) as exc:
            raise MessageError(f'task_name: {exc}') from None
    else:
        count = len(goal.waypoints)
        if not 1 <= count <= MAX_WAYPOINTS:
            raise MessageError(f'waypoints: expected 1 to {MAX_WAYPOINTS} points (or a '
                               f'task_name), got {count}')
        points = np.array([_point(p, f'waypoints[{i}]') for i, p in enumerate(goal.waypoints)])
        dwell = np.zeros(count)
        if len(goal.dwell):
            if len(goal.dwell) != count:
                raise MessageError(f'dwell: expected none or one per waypoint ({count}), got '
                                   f'{len(goal.dwell)}')
            dwell = finite_array(goal.dwell, 'dwell')
            if np.any(dwell < 0.0):
                raise MessageError('dwell: expected values >= 0 s')
        task = Task(points, dwell, 1, None, None, 'inline', '<RunTask goal>')
    if goal.cycles:
        task.cycles = int(goal.cycles)
    if task.cycles * len(task.waypoints) > MAX_MOVES:
        raise MessageError(f'cycles: {task.cycles} cycles of {len(task.waypoints)} waypoints '
                           f'are more than {MAX_MOVES} moves in one goal')
    return task, scales[0], scales[1], tolerance


class GoalActions:
    """The MoveTo and RunTask servers of a trajectory node (module docstring)."""

    def _create_actions(self):
        from redelta_interfaces.action import MoveTo, RunTask
        self.MoveTo, self.RunTask = MoveTo, RunTask
        self.active = None           # ActiveGoal or None
        self.goal_state_sub = None   # lockstep: joint_states while a goal runs
        self.taken = {}              # goal id -> the ActiveGoal it became, or why it was not
        self.action_servers = [
            ActionServer(self, action, name, execute, goal_callback=self._on_goal_request,
                         handle_accepted_callback=lambda handle, take=take:
                         self._on_goal_accepted(handle, take),
                         cancel_callback=self._on_cancel_request)
            for action, name, take, execute in (
                (MoveTo, 'move_to', self._take_move_to, self._execute_move_to),
                (RunTask, 'run_task', self._take_run_task, self._execute_run_task))]
        self.create_timer(1.0 / self.params['feedback_rate'], self._on_goal_tick, clock=STEADY)

    def destroy_node(self):
        # an ActionServer is a waitable, which Node.destroy_node leaves alive: its services and
        # topics would stay in the graph until the interpreter's exit
        for server in getattr(self, 'action_servers', []):
            server.destroy()
        self.action_servers = []
        return super().destroy_node()

    # ------------------------------------------------------------------ requests
    def _on_goal_request(self, goal):
        """The protocol's answer: ACCEPT unless more than ``max_goal_rate`` goals come."""
        if not self._take_goal_token('action goal'):
            return GoalResponse.REJECT
        return GoalResponse.ACCEPT

    def _on_cancel_request(self, handle):
        """ACCEPT a cancel of the goal in play, whose stop is planned at once; REJECT others."""
        goal = self.active
        if goal is None or goal.handle is not handle:
            return CancelResponse.REJECT
        if not goal.stopping:
            try:
                if self.hold is None:
                    seg = self.plan.stop(self._next_plan_time(), self.goal_limits)
                    goal.target = np.asarray(seg.position, dtype=float)
                    self.finished_reported = False
                else:
                    goal.target = self._platform_now()
            except TrajectoryError as exc:
                self.get_logger().error(f'cancel refused: no stop could be planned: {exc}')
                return CancelResponse.REJECT
            goal.stopping = True
            self.get_logger().info('goal cancelled: stopping on the path')
        return CancelResponse.ACCEPT

    def _result(self, action, outcome, reason, position=None, target=None, **extra):
        result = action.Result(outcome=outcome, reason=reason[:1000], **extra)
        if position is not None:
            result.final_position = Point(x=float(position[0]), y=float(position[1]),
                                          z=float(position[2]))
            if target is not None:
                result.position_error = float(np.linalg.norm(position - target))
        return result

    def _on_goal_accepted(self, handle, take):
        """Put an accepted goal in play (``take(handle)``) before any other callback runs.
        rclpy calls this right after the goal response went out, in the same callback, so
        whatever the client sends after that response (a goal on the goal topic, another
        goal, a cancel) comes later and finds this goal in play.
        """
        try:
            taken = take(handle)
        except Exception as exc:     # an input must never end the node: a reason instead
            self.get_logger().error(f'goal: {type(exc).__name__}: {exc}')
            taken = f'{type(exc).__name__}: {exc}'
        if isinstance(taken, str):
            self.goals_rejected += 1
            self.last_rejection = taken
            self.get_logger().warning(f'goal rejected: {taken}')
        self.taken[bytes(handle.goal_id.uuid)] = taken
        handle.execute()

    def _not_ready(self):
        """Why the node takes no goal now, or None."""
        if not self.started:
            return 'not ready: waiting for joint_states (the start pose)'
        return None

    def _take_move_to(self, handle):
        """The MoveTo goal of ``handle`` in play (an ActiveGoal), or why not (str)."""
        try:
            target, vs, acc, tolerance = read_move_to(handle.request)
            why = self._not_ready()
            if why is not None:
                return why
            limits = self.goal_limits.scaled(vs, acc)
            self._apply(lambda plan, t: plan.retarget(t, target, limits),
                        lambda plan: plan.retarget(0.0, target, limits), 'a MoveTo goal')
        except (MessageError, TrajectoryError) as exc:
            return str(exc)
        return self._start_goal('move_to', handle, target, tolerance)

    def _take_run_task(self, handle):
        """The RunTask goal of ``handle`` in play (an ActiveGoal), or why not (str)."""
        try:
            task, vs, acc, tolerance = read_run_task(handle.request)
            why = self._not_ready()
            if why is not None:
                return why
            try:
                task = prepare_task(self.robot, task)
            except TrajectoryError as exc:
                raise TrajectoryError(f'task_name: {exc}') from None
            limits = self.goal_limits.scaled(vs, acc)
            begin = self._apply(lambda plan, t: plan.retarget_task(t, task, limits),
                                lambda plan: plan.retarget_task(0.0, task, limits),
                                f'a RunTask goal ({task.name})')
        except (MessageError, TrajectoryError) as exc:
            return str(exc)
        return self._start_goal('run_task', handle, np.asarray(task.waypoints[-1], float),
                                tolerance, waypoints=len(task.waypoints), cycles=task.cycles,
                                begin=begin)

    async def _execute_move_to(self, handle):
        return await self._execute(handle, self.MoveTo)

    async def _execute_run_task(self, handle):
        return await self._execute(handle, self.RunTask)

    async def _execute(self, handle, action):
        """The result of the goal :meth:`_on_goal_accepted` took: REJECTED with the reason at
        once, or the outcome once the goal ends.
        """
        goal = self.taken.pop(bytes(handle.goal_id.uuid))
        if isinstance(goal, str):
            handle.abort()
            return self._result(action, action.Result.REJECTED, goal, self._platform_now())
        outcome, reason = await goal.done
        if action is self.RunTask:
            return self._finish_result(handle, action, goal, outcome, reason,
                                       cycles_completed=goal.extra.get('cycles_completed', 0))
        return self._finish_result(handle, action, goal, outcome, reason)

    def _start_goal(self, kind, handle, target, tolerance, **task):
        """Make the accepted goal the one in play (the running one is preempted)."""
        self._abort_goal(f'preempted by a newer goal ({kind})')
        self.goals_accepted += 1
        self.finished_reported = False
        goal = ActiveGoal(kind, handle, Future(), target, tolerance, **task)
        self.active = goal
        if self.lockstep and self.state_sub is None and self.goal_state_sub is None:
            self.goal_state_sub = self.create_subscription(
                JointState, self.state_topic, self._on_state, qos.control(self.lockstep),
                raw=True)
        self.get_logger().info(f'{kind} goal to {np.round(target, 4).tolist()} m accepted')
        self._publish_state()
        return goal

    def _finish_result(self, handle, action, goal, outcome, reason, **extra):
        position = goal.extra.get('position')
        if outcome == action.Result.REACHED:
            handle.succeed()
        elif outcome == action.Result.CANCELLED:
            handle.canceled()
        else:
            handle.abort()
        return self._result(action, outcome, reason, position, goal.target, **extra)

    # ------------------------------------------------------------------ ending a goal
    def _end_goal(self, outcome, reason=''):
        """End the goal in play with ``outcome`` (an action Result constant)."""
        goal, self.active = self.active, None
        if goal is None:
            return
        goal.extra['position'] = self._platform_now()
        goal.extra['cycles_completed'] = self._task_cycles_done(goal)
        if self.goal_state_sub is not None:
            self.destroy_subscription(self.goal_state_sub)
            self.goal_state_sub = None
        if reason:
            self.get_logger().warning(f'{goal.kind} goal ended: outcome {outcome}: {reason}')
        else:
            self.get_logger().info(f'{goal.kind} goal ended: outcome {outcome}')
        goal.done.set_result((outcome, reason))
        self._publish_state()

    def _abort_goal(self, reason):
        """Abort the goal in play (a newer goal, a fault hold), if any."""
        if self.active is not None:
            self._end_goal(self.MoveTo.Result.ABORTED, reason)

    def _task_cycles_done(self, goal):
        if goal.kind != 'run_task':
            return 0
        now = self._plan_time_now()
        return sum(1 for c in self.plan.cycle_ends if goal.begin < c <= now)

    # ------------------------------------------------------------------ monitoring
    def _plan_time_now(self):
        """The plan time of now (lockstep: of the last /clock), s."""
        if self.origin_ns is None:
            return 0.0
        if self.lockstep:
            if self.last_clock_step is None:
                return 0.0
            return (self.last_clock_step * self.dt_ns - self.origin_ns) / NS
        return (self.get_clock().now().nanoseconds - self.origin_ns) / NS

    def _measured(self):
        """Forward kinematics (3,) m of the newest joint_states, or None (none came, or no
        pose).
        """
        if self.latest_state is None:
            return None
        p = self.estimator.forward_kinematics(self.latest_state[1])
        return np.asarray(p, dtype=float).copy() if np.all(np.isfinite(p)) else None

    def _platform_now(self):
        """The measured platform (3,) m when joint states came, else the reference now."""
        p = self._measured()
        if p is not None:
            return p
        if self.hold is not None and self._hold_position() is not None:
            return np.asarray(self._hold_position(), dtype=float).copy()
        return self.plan.sample(self._plan_time_now())[0]

    def _tracking(self, reference):
        """(the measured platform (3,) m, its distance m from the plan's reference at the
        measured state's stamp), from the newest joint_states; (``reference``, the one of
        now, and 0.0) without them.
        """
        p = self._measured()
        if p is None or self.origin_ns is None:
            return reference, 0.0
        at = self.plan.sample((self.latest_state[0] - self.origin_ns) / NS)[0]
        return p, float(np.linalg.norm(p - at))

    def _on_goal_tick(self):
        """At feedback_rate: cancels, feedback, and the end of the goal in play."""
        goal = self.active
        if goal is None:
            return
        result = self.MoveTo.Result
        now = self._plan_time_now()
        reference = self.plan.sample(now)[0]
        left = max(0.0, self.plan.duration - now)
        self._publish_feedback(goal, reference, left, now)
        if now < self.plan.duration and self.hold is None:
            return
        position = self._platform_now()
        error = float(np.linalg.norm(position - goal.target))
        stamp = STEADY.now().nanoseconds
        if goal.arrived_at is None:
            goal.arrived_at = stamp
        if goal.stopping:
            self._end_goal(result.CANCELLED, 'cancelled: at rest on the path, holding')
        elif error <= goal.tolerance:
            self._end_goal(result.REACHED)
        elif stamp - goal.arrived_at > self.params['goal_settle_timeout'] * NS:
            self._end_goal(result.ABORTED, f'not within the tolerance {goal.tolerance:g} m '
                           f'{self.params["goal_settle_timeout"]:g} s after the motion: '
                           f'{error * 1e3:.3f} mm from the target')

    def _publish_feedback(self, goal, reference, left, now):
        position = Point(x=float(reference[0]), y=float(reference[1]), z=float(reference[2]))
        platform, error = self._tracking(reference)
        measured = {'measured_position': Point(x=float(platform[0]), y=float(platform[1]),
                                               z=float(platform[2])),
                    'tracking_error': error}
        if goal.kind == 'move_to':
            feedback = self.MoveTo.Feedback(
                position=position, time_left=left,
                distance_left=float(np.linalg.norm(goal.target - reference)), **measured)
        else:
            where = self.plan.task_position(now)
            if where is None:
                # outside the task's segments: before its first one (the plan may start
                # with a move or a stop that is no waypoint's), heading for (0, 0); else done
                first = next((s.start for s in self.plan.segments if s.cycle is not None),
                             None)
                where = (0, 0) if first is not None and now < first else (
                    goal.cycles - 1, goal.waypoints - 1)
            cycle, waypoint = where
            seg_dwell = any(s.dwell and s.start <= now < s.end for s in self.plan.segments)
            if seg_dwell:
                waypoint -= 1
            feedback = self.RunTask.Feedback(
                cycle=max(0, int(cycle)), waypoint=max(0, min(int(waypoint),
                                                              goal.waypoints - 1)),
                cycles=goal.cycles, waypoint_count=goal.waypoints, dwelling=seg_dwell,
                position=position, time_left=left, **measured)
        goal.handle.publish_feedback(feedback)
