"""trajectory node alone (lockstep, driven by the test's /clock): the MoveTo and RunTask
actions: rejected with the reason naming the field (malformed, unreachable, bad frame,
non-finite, a node not ready), reached with feedback whose distance left never grows,
cancelled mid-motion (the reference comes to rest on the straight path within the jerk limits
and holds), preempted by a newer goal, and a task of inline waypoints with feedback per
waypoint and cycle."""

import numpy as np
import pytest
from node_support import ros_node_fixture  # noqa: F401
from node_support import NODES, start_node
from ros_support import NodeProcess, spin_until

NS = 1_000_000
START = np.array([-0.1525, 0.0, -0.775])     # the node's start_position (no task)
LOOKAHEAD = 20
JERK = 600.0                                 # config/nodes/trajectory.yaml limits, m/s^3


@pytest.fixture(scope='module')
def traj(ros_node, tmp_path_factory):
    from rclpy.action import ActionClient
    from rosgraph_msgs.msg import Clock
    from trajectory_msgs.msg import MultiDOFJointTrajectory
    from redelta_interfaces.action import MoveTo, RunTask
    from redelta_nodes import qos
    steps = {}

    def on_reference(msg):
        t = msg.points[0].transforms[0].translation
        a = msg.points[0].accelerations[0].linear
        stamp = (msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec) // NS
        steps[stamp] = (np.array([t.x, t.y, t.z]), np.array([a.x, a.y, a.z]))

    ros_node.create_subscription(MultiDOFJointTrajectory, 'reference', on_reference,
                                 qos.STREAM)
    from geometry_msgs.msg import PointStamped
    from redelta_interfaces.msg import TrajectoryState
    states = []
    ros_node.create_subscription(TrajectoryState, 'trajectory_state', states.append, qos.EVENTS)
    goal_topic = ros_node.create_publisher(PointStamped, 'goal', qos.EVENTS)
    clock = ros_node.create_publisher(Clock, '/clock', qos.CONTROL)
    logs = tmp_path_factory.mktemp('trajectory_actions')
    procs = []
    try:             # every process started is stopped, also when the set-up fails
        procs.append(start_node('trajectory', logs, [
            f'lookahead:={LOOKAHEAD}', "task:=''", 'start_from_measured:=false',
            'feedback_rate:=50.0', 'max_goal_rate:=1000.0']))
        # a second node that waits for joint_states that never come: not ready
        procs.append(NodeProcess('redelta_nodes', 'trajectory', log_dir=logs, label='waiting',
                                 ros_args=['--params-file', str(NODES / 'trajectory.yaml'),
                                           '-r', '__ns:=/waiting']).start())
        move = ActionClient(ros_node, MoveTo, 'move_to')
        task = ActionClient(ros_node, RunTask, 'run_task')
        waiting_move = ActionClient(ros_node, MoveTo, '/waiting/move_to')
        spin_until(ros_node, lambda: move.server_is_ready() and task.server_is_ready()
                   and waiting_move.server_is_ready() and clock.get_subscription_count() > 0,
                   30.0, 'action servers', procs)
        state = {'steps': steps, 'clock': clock, 'move': move, 'task': task, 'procs': procs,
                 'step': 0, 'waiting_move': waiting_move, 'states': states,
                 'goal_topic': goal_topic}
        advance(ros_node, state, 0)
        yield state
    finally:
        ended = [(p.stop(), p.output()) for p in procs]
    for code, output in ended:
        assert code == 0, output
        assert 'Traceback' not in output


def tick(state, step):
    from rosgraph_msgs.msg import Clock
    msg = Clock()
    msg.clock.sec, msg.clock.nanosec = divmod(step * NS, 1_000_000_000)
    state['clock'].publish(msg)


def advance(ros_node, state, step, timeout=10.0):
    """/clock = ``step`` (re-sent every 0.2 s, as a plant does) until its references are out."""
    import time
    deadline = time.monotonic() + timeout
    while step + LOOKAHEAD not in state['steps']:
        if time.monotonic() > deadline:
            raise TimeoutError(f'no reference for step {step + LOOKAHEAD}')
        tick(state, step)
        resend = time.monotonic() + 0.2
        spin_until(ros_node, lambda: step + LOOKAHEAD in state['steps']
                   or time.monotonic() > resend, timeout, 'references', state['procs'])
    state['step'] = max(state['step'], step)


def send(ros_node, state, client, goal, feedback=None):
    future = client.send_goal_async(goal, feedback_callback=feedback)
    spin_until(ros_node, future.done, 10.0, 'goal response', state['procs'])
    handle = future.result()
    assert handle.accepted
    return handle, handle.get_result_async()


def run_until(ros_node, state, done, what, steps=20, limit=3000, paced=None):
    """Advance the clock ``steps`` at a time until ``done()``; with ``paced`` (a list the
    feedback goes to) each step waits for a feedback first, so that the feedback (at the
    node's steady feedback_rate) sees every stage of a motion the clock runs through fast.
    """
    while not done():
        if state['step'] > limit + state.setdefault('base', 0):
            raise TimeoutError(f'no {what} by step {state["step"]}')
        count = None if paced is None else len(paced)
        advance(ros_node, state, state['step'] + steps)
        if count is not None:
            spin_until(ros_node, lambda: len(paced) > count or done(), 10.0, 'feedback',
                       state['procs'])
    state['base'] = state['step']


def move_goal(point, frame='base', **fields):
    from geometry_msgs.msg import PointStamped
    from redelta_interfaces.action import MoveTo
    target = PointStamped()
    target.header.frame_id = frame
    target.point.x, target.point.y, target.point.z = (float(v) for v in point)
    return MoveTo.Goal(target=target, **fields)


def result_of(ros_node, state, future, timeout=10.0):
    spin_until(ros_node, future.done, timeout, 'result', state['procs'])
    return future.result().result


@pytest.mark.parametrize('goal, field', [
    (dict(point=(0.0, 0.0, -2.0)), 'not reachable'),
    (dict(point=(float('nan'), 0.0, -0.8)), 'target.point: non-finite'),
    (dict(point=(0.0, 0.0, -0.8), frame='world'), 'target.header.frame_id'),
    (dict(point=(0.0, 0.0, -0.8), velocity_scaling=1.5), 'velocity_scaling'),
    (dict(point=(0.0, 0.0, -0.8), acceleration_scaling=float('inf')), 'acceleration_scaling'),
    (dict(point=(0.0, 0.0, -0.8), position_tolerance=-1.0), 'position_tolerance'),
])
def test_move_to_rejected_with_the_reason(ros_node, traj, goal, field):
    from redelta_interfaces.action import MoveTo
    _, future = send(ros_node, traj, traj['move'], move_goal(**goal))
    result = result_of(ros_node, traj, future)
    assert result.outcome == MoveTo.Result.REJECTED
    assert field in result.reason, result.reason
    np.testing.assert_allclose([result.final_position.x, result.final_position.y,
                                result.final_position.z], START, atol=1e-12)


def test_a_node_not_ready_rejects(ros_node, traj):
    from redelta_interfaces.action import MoveTo
    _, future = send(ros_node, traj, traj['waiting_move'], move_goal((0.0, 0.0, -0.8)))
    result = result_of(ros_node, traj, future)
    assert result.outcome == MoveTo.Result.REJECTED and 'not ready' in result.reason


def inline_task(points, dwell=(), cycles=1, name=''):
    from geometry_msgs.msg import Point
    from redelta_interfaces.action import RunTask
    return RunTask.Goal(task_name=name, waypoints=[Point(x=p[0], y=p[1], z=p[2])
                                                   for p in points],
                        dwell=list(dwell), cycles=cycles)


@pytest.mark.parametrize('goal, field', [
    (inline_task([]), 'waypoints: expected 1'),
    (inline_task([(0.0, 0.0, -0.8)], dwell=[0.1, 0.2]), 'dwell: expected none or one'),
    (inline_task([(0.0, 0.0, -0.8)], dwell=[-1.0]), 'dwell'),
    (inline_task([(0.0, 0.0, -0.8), (0.0, 0.0, -3.0)]), 'not reachable'),
    (inline_task([(0.0, float('nan'), -0.8)]), 'waypoints[0]'),
    (inline_task([], name='../../etc/passwd'), 'task_name'),
    (inline_task([], name='no_such_task'), 'task_name'),
    (inline_task([(0.0, 0.0, -0.8)], name='square'), 'not both'),
    (inline_task([(0.0, 0.0, -0.8)] * 10, cycles=2**32 - 1), 'cycles'),
])
def test_run_task_rejected_with_the_reason(ros_node, traj, goal, field):
    from redelta_interfaces.action import RunTask
    _, future = send(ros_node, traj, traj['task'], goal)
    result = result_of(ros_node, traj, future)
    assert result.outcome == RunTask.Result.REJECTED
    assert field in result.reason, result.reason


def test_move_to_reached_with_monotone_feedback(ros_node, traj):
    from redelta_interfaces.action import MoveTo
    target = np.array([0.05, 0.08, -0.82])
    feedback = []
    _, future = send(ros_node, traj, traj['move'], move_goal(target),
                     lambda msg: feedback.append(msg.feedback))
    run_until(ros_node, traj, future.done, 'MoveTo result', paced=feedback)
    result = future.result().result
    assert result.outcome == MoveTo.Result.REACHED, result.reason
    final = np.array([result.final_position.x, result.final_position.y,
                      result.final_position.z])
    np.testing.assert_allclose(final, target, atol=1e-9)
    assert result.position_error < 1e-9
    left = [f.distance_left for f in feedback]
    assert len(left) >= 3 and left[0] > 0.05
    assert all(b <= a + 1e-12 for a, b in zip(left, left[1:])), left
    times = [f.time_left for f in feedback]
    assert all(b <= a + 1e-12 for a, b in zip(times, times[1:])), times
    # no joint_states in this chain: the measured position is the reference's
    for f in feedback:
        assert (f.measured_position.x, f.measured_position.y, f.measured_position.z) == \
            (f.position.x, f.position.y, f.position.z) and f.tracking_error == 0.0
    # trajectory_state: moving with the goal in play, then idle at its end
    from redelta_interfaces.msg import TrajectoryState
    assert any(m.mode == TrajectoryState.MOVING and m.active_goal == 'move_to'
               for m in traj['states'])
    spin_until(ros_node, lambda: traj['states'] and traj['states'][-1].mode
               == TrajectoryState.IDLE and traj['states'][-1].active_goal == '', 10.0,
               'trajectory_state idle', traj['procs'])
    last = traj['states'][-1]
    np.testing.assert_allclose([last.position.x, last.position.y, last.position.z], target,
                               atol=1e-12)
    assert last.goals_accepted >= 1 and last.goals_rejected >= 1 and last.last_rejection


def test_cancel_stops_on_the_path_and_holds(ros_node, traj):
    from redelta_interfaces.action import MoveTo
    start = traj['steps'][max(traj['steps'])][0]
    target = np.array([-0.1, -0.1, -0.8])
    handle, future = send(ros_node, traj, traj['move'], move_goal(target))
    first = traj['step'] + LOOKAHEAD + 1
    run_until(ros_node, traj, lambda: np.linalg.norm(
        traj['steps'][max(traj['steps'])][0] - start) > 0.02, 'motion')
    cancel = handle.cancel_goal_async()
    spin_until(ros_node, cancel.done, 10.0, 'cancel response', traj['procs'])
    assert len(cancel.result().goals_canceling) == 1
    run_until(ros_node, traj, future.done, 'cancelled result')
    result = future.result().result
    assert result.outcome == MoveTo.Result.CANCELLED, result.reason
    for _ in range(10):                                  # then holds
        advance(ros_node, traj, traj['step'] + 20)
    steps = sorted(k for k in traj['steps'] if k >= first)
    pos = np.array([traj['steps'][k][0] for k in steps])
    acc = np.array([traj['steps'][k][1] for k in steps])
    d = (target - start) / np.linalg.norm(target - start)
    off = pos - start
    assert np.max(np.linalg.norm(off - np.outer(off @ d, d), axis=1)) < 1e-9   # on the line
    assert np.linalg.norm(pos[-1] - target) > 0.01                   # short of the target
    np.testing.assert_allclose(pos[-40:], np.repeat(pos[-1:], 40, axis=0), atol=1e-15)
    assert np.max(np.abs(np.diff(acc, axis=0))) / 1e-3 <= JERK * (1 + 1e-6)
    final = np.array([result.final_position.x, result.final_position.y,
                      result.final_position.z])
    np.testing.assert_allclose(final, pos[-1], atol=1e-9)
    # an unknown goal's cancel is refused and the node goes on
    cancel = handle.cancel_goal_async()
    spin_until(ros_node, cancel.done, 10.0, 'cancel response', traj['procs'])
    assert len(cancel.result().goals_canceling) == 0


def test_a_newer_goal_preempts(ros_node, traj):
    from redelta_interfaces.action import MoveTo
    _, first = send(ros_node, traj, traj['move'], move_goal((0.1, 0.0, -0.8)))
    advance(ros_node, traj, traj['step'] + 20)
    target = np.array([0.0, 0.1, -0.85])
    _, second = send(ros_node, traj, traj['move'], move_goal(target))
    result = result_of(ros_node, traj, first)
    assert result.outcome == MoveTo.Result.ABORTED and 'preempted' in result.reason
    run_until(ros_node, traj, second.done, 'second result')
    result = second.result().result
    assert result.outcome == MoveTo.Result.REACHED, result.reason
    np.testing.assert_allclose(traj['steps'][max(traj['steps'])][0], target, atol=1e-12)


def test_a_goal_on_the_goal_topic_preempts(ros_node, traj):
    from geometry_msgs.msg import PointStamped
    from redelta_interfaces.action import MoveTo
    _, future = send(ros_node, traj, traj['move'], move_goal((0.08, 0.0, -0.8)))
    msg = PointStamped()
    msg.header.frame_id = 'base'
    msg.point.x, msg.point.y, msg.point.z = -0.05, 0.05, -0.8
    traj['goal_topic'].publish(msg)
    result = result_of(ros_node, traj, future)
    assert result.outcome == MoveTo.Result.ABORTED and 'goal topic' in result.reason
    run_until(ros_node, traj, lambda: np.allclose(traj['steps'][max(traj['steps'])][0],
                                                  [-0.05, 0.05, -0.8], atol=1e-12),
              'the topic goal reached')


def test_run_task_inline_waypoints_cycles_and_feedback(ros_node, traj):
    from redelta_interfaces.action import RunTask
    points = [(0.0, 0.0, -0.8), (0.05, 0.0, -0.8), (0.05, 0.05, -0.8)]
    feedback = []
    _, future = send(ros_node, traj, traj['task'],
                     inline_task(points, dwell=[0.05, 0.0, 0.05], cycles=2),
                     lambda msg: feedback.append(msg.feedback))
    run_until(ros_node, traj, future.done, 'RunTask result', paced=feedback)
    result = future.result().result
    assert result.outcome == RunTask.Result.REACHED, result.reason
    assert result.cycles_completed == 2
    np.testing.assert_allclose([result.final_position.x, result.final_position.y,
                                result.final_position.z], points[-1], atol=1e-9)
    seen = {(f.cycle, f.waypoint) for f in feedback}
    assert {(0, 0), (0, 2), (1, 1), (1, 2)} <= seen, sorted(seen)
    assert all(f.cycles == 2 and f.waypoint_count == 3 for f in feedback)
    assert any(f.dwelling for f in feedback)


def test_run_task_by_name(ros_node, traj):
    from redelta_interfaces.action import RunTask
    goal = inline_task([], name='square', cycles=1)
    handle, future = send(ros_node, traj, traj['task'], goal)
    advance(ros_node, traj, traj['step'] + 20)
    cancel = handle.cancel_goal_async()
    spin_until(ros_node, cancel.done, 10.0, 'cancel response', traj['procs'])
    run_until(ros_node, traj, future.done, 'RunTask result')
    assert future.result().result.outcome == RunTask.Result.CANCELLED
    assert all(p.alive() for p in traj['procs'])
