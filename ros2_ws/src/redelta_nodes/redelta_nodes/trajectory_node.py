"""trajectory node: jerk-limited, time-optimal platform reference with ruckig.

Plays a task (config/tasks/*.yaml: waypoints, dwell, cycles) and retargets online to goals on
``goal`` (geometry_msgs/PointStamped, base frame); every target is checked for reachability
first, a rejected goal is logged and reported on /diagnostics while the motion in progress
continues.  Publishes ``reference`` (trajectory_msgs/MultiDOFJointTrajectory, one point: the
platform position, velocity, acceleration in the base frame, stamped with the time it is
for).

Lockstep: driven by /clock; when the clock reaches step k it publishes the references of the
steps up to k + lookahead (the reference does not depend on the state, so running ahead
takes the trajectory and kinematics hops out of the critical loop).  Real time: a wall-clock
timer at ``rate`` publishes the reference for now.
"""

import numpy as np
from geometry_msgs.msg import PointStamped
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from trajectory_msgs.msg import MultiDOFJointTrajectory

from redelta_core import RobotConfigError
from redelta_core.trajectory import MotionLimits, MotionPlan, TrajectoryError, load_task

from . import qos
from .common import OK, WARN, Diagnostics, DropCounter, ThrottledLog, executor_spec, run_node
from .conversions import MessageError, fill_reference, make_reference, read_point, stamp_ns
from .parameters import (ParameterSet, Spec, StartupError, finite_vector, load_robot_parameter,
                         resolve_config)

NS = 1_000_000_000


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
        Spec('lookahead', 20, 'lockstep: steps published ahead of the clock', (0, 90),
             read_only=True),
        Spec('start_position', [-0.1525, 0.0, -0.775],
             'platform start (m, base frame) when the task does not give one',
             check=finite_vector(), read_only=True),
        Spec('use_task_limits', True, 'use the limits of the task file (else the parameters '
             'below)', read_only=True),
        Spec('max_velocity', [2.0, 2.0, 2.0], 'per-axis velocity limit, m/s (goals, tasks '
             'without limits)', check=finite_vector(positive=True)),
        Spec('max_acceleration', [20.0, 20.0, 20.0], 'per-axis acceleration limit, m/s^2',
             check=finite_vector(positive=True)),
        Spec('max_jerk', [600.0, 600.0, 600.0], 'per-axis jerk limit, m/s^3',
             check=finite_vector(positive=True)),
        Spec('reachability_margin', 0.02, 'a target is accepted when reachable with this '
             'margin (sin of the arm-forearm angle)', (0.0, 0.5)),
        executor_spec(),
    ]


class TrajectoryNode(Node):
    def __init__(self):
        super().__init__('trajectory', namespace='delta')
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
            if prm['use_task_limits'] and task.limits is not None:
                limits = task.limits
        start = np.array(prm['start_position'])
        if task is not None:
            start = task.start if task.start is not None else task.waypoints[0]
        try:
            self.plan = MotionPlan(self.robot, limits, start, prm['reachability_margin'])
            if task is not None:
                self.plan.append_task(task)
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
        self.msg = make_reference()
        self.pub = self.create_publisher(MultiDOFJointTrajectory, 'reference',
                                         qos.stream(self.lockstep))
        self.create_subscription(PointStamped, 'goal', self._on_goal, qos.EVENTS)
        self.origin_ns = None        # time of plan time 0
        self.next_step = 0           # lockstep: first step not yet published
        self.last_clock_step = None
        self.log = ThrottledLog(self.get_logger())
        self.plan_time = 0.0
        self.goals_accepted = self.goals_rejected = 0
        self.last_rejection = ''
        self.finished_reported = False
        if self.lockstep:
            self.create_subscription(Clock, '/clock', self._on_clock, qos.control(self.lockstep))
        else:
            self.create_timer(1.0 / prm['rate'], self._on_timer)
        from .common import STEADY
        self.create_timer(0.5, self._report, clock=STEADY)
        self.get_logger().info(
            f'{self.task_name}: {len(self.plan.segments)} segments, {self.plan.duration:.3f} s, '
            f'{"lockstep" if self.lockstep else "real time"} at {prm["rate"]:g} Hz')

    def _on_change(self, changes, values):
        if {'max_velocity', 'max_acceleration', 'max_jerk'} & changes.keys():
            self.goal_limits = MotionLimits.of(values['max_velocity'],
                                               values['max_acceleration'], values['max_jerk'])
            self.plan.limits = self.goal_limits
            inp = self.plan._input
            inp.max_velocity = self.goal_limits.max_velocity.tolist()
            inp.max_acceleration = self.goal_limits.max_acceleration.tolist()
            inp.max_jerk = self.goal_limits.max_jerk.tolist()
        if 'reachability_margin' in changes:
            self.plan.margin = values['reachability_margin']
        return None

    def _publish(self, ns):
        t = (ns - self.origin_ns) / NS
        self.plan_time = t
        p, v, a = self.plan.sample(t)
        self.pub.publish(fill_reference(self.msg, ns, p, v, a))

    def _on_clock(self, msg):
        now = stamp_ns(msg.clock)
        if self.origin_ns is None:
            self.origin_ns = now
            self.next_step = now // self.dt_ns
        step = now // self.dt_ns
        if self.last_clock_step is not None and step - self.last_clock_step > self.lookahead:
            # The plant then waits for references only the next /clock releases: it stalls
            # until its re-send period (clock_period_steps >= lookahead).
            self.log('lookahead', f'/clock advanced {step - self.last_clock_step} steps at '
                     f'once, more than lookahead = {self.lookahead}: a lockstep plant stalls '
                     'between clocks; raise lookahead above its clock_period_steps')
        self.last_clock_step = step
        last = step + self.lookahead
        while self.next_step <= last:
            self._publish(self.next_step * self.dt_ns)
            self.next_step += 1
        self._check_finished()

    def _on_timer(self):
        now = self.get_clock().now().nanoseconds
        if self.origin_ns is None:
            self.origin_ns = now
        self._publish(now)
        self._check_finished()

    def _next_plan_time(self):
        if self.origin_ns is None:
            return 0.0
        if self.lockstep:
            return (self.next_step * self.dt_ns - self.origin_ns) / NS
        return (self.get_clock().now().nanoseconds - self.origin_ns) / NS

    def _on_goal(self, msg):
        try:
            goal = read_point(msg)
        except MessageError as exc:
            self.drops.drop('goal', str(exc))
            return
        try:
            seg = self.plan.retarget(self._next_plan_time(), goal)
        except TrajectoryError as exc:
            self.goals_rejected += 1
            self.last_rejection = str(exc)
            self.get_logger().warning(f'goal rejected: {exc}')
            self.diagnostics.publish(WARN, f'goal rejected: {exc}', self._values(), force=True)
            return
        self.goals_accepted += 1
        self.finished_reported = False
        self.get_logger().info(f'goal {np.round(goal, 4).tolist()} accepted, arrives in '
                               f'{seg.duration:.3f} s')
        self.diagnostics.publish(OK, 'goal accepted', self._values(), force=True)

    def _cycles_done(self):
        return sum(1 for c in self.plan.cycle_ends if c <= self.plan_time)

    def _values(self):
        values = {'task': self.task_name, 'plan_time': f'{self.plan_time:.6f}',
                  'duration': f'{self.plan.duration:.6f}', 'cycles': self.cycles,
                  'cycles_completed': self._cycles_done(),
                  'finished': self.plan_time >= self.plan.duration,
                  'goals_accepted': self.goals_accepted,
                  'goals_rejected': self.goals_rejected,
                  'last_rejection': self.last_rejection}
        values.update(self.drops.values())
        return values

    def _check_finished(self):
        if not self.finished_reported and self.plan_time >= self.plan.duration:
            self.finished_reported = True
            self.diagnostics.publish(OK, 'finished', self._values(), force=True)

    def _report(self):
        done = self.plan_time >= self.plan.duration
        self.diagnostics.publish(OK, 'finished' if done else 'running', self._values(),
                                 force=True)


def main(args=None):
    return run_node(TrajectoryNode, args, 'trajectory')


if __name__ == '__main__':
    raise SystemExit(main())
