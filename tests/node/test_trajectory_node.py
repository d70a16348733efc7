"""trajectory node alone: lockstep references running ahead of /clock and equal to the core
plan, goals (accepted, unreachable, non-finite, wrong frame) and parameter rejection."""

import numpy as np
import pytest
from node_support import ros_node_fixture  # noqa: F401
from node_support import CONFIG, DiagnosticsCollector, set_parameters, start_node
from ros_support import spin_until

from redelta_core import load_robot
from redelta_core.trajectory import load_task, plan_task

ROBOT = load_robot(CONFIG / 'robots' / '4n-3.yaml')
NS = 1_000_000


@pytest.fixture(scope='module')
def traj(ros_node, tmp_path_factory):
    from geometry_msgs.msg import PointStamped
    from rosgraph_msgs.msg import Clock
    from trajectory_msgs.msg import MultiDOFJointTrajectory
    from redelta_nodes import qos
    refs = []
    ros_node.create_subscription(MultiDOFJointTrajectory, 'reference', refs.append, qos.STREAM)
    clock = ros_node.create_publisher(Clock, '/clock', qos.CONTROL)
    goal = ros_node.create_publisher(PointStamped, 'goal', qos.EVENTS)
    diags = DiagnosticsCollector(ros_node)
    # lookahead 20 (not the config's 50) keeps the expected step ranges short
    proc = start_node('trajectory', tmp_path_factory.mktemp('trajectory'),
                      ['cycles:=1', 'lookahead:=20'])
    spin_until(ros_node, lambda: clock.get_subscription_count() > 0 and
               goal.get_subscription_count() > 0, 20.0, 'trajectory subs', [proc])
    yield {'refs': refs, 'clock': clock, 'goal': goal, 'diags': diags, 'proc': proc}
    assert proc.stop() == 0, proc.output()


def tick(traj, step):
    from rosgraph_msgs.msg import Clock
    msg = Clock()
    msg.clock.sec, msg.clock.nanosec = divmod(step * NS, 1_000_000_000)
    traj['clock'].publish(msg)


def tick_until(ros_node, traj, step, predicate, what, timeout=10.0):
    """Publish /clock = ``step`` every 0.2 s, as the plant re-sends it, until ``predicate()``.
    The graph may show a /clock subscriber (the node's time source) before the node's own
    reader has matched this publisher, and a volatile sample sent before that is lost."""
    import time
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            raise TimeoutError(f'no {what} within {timeout} s')
        tick(traj, step)
        resend = time.monotonic() + 0.2
        spin_until(ros_node, lambda: predicate() or time.monotonic() > resend, timeout, what,
                   [traj['proc']])


def by_step(refs):
    out = {}
    for m in refs:
        k = (m.header.stamp.sec * 10**9 + m.header.stamp.nanosec) // NS
        t = m.points[0].transforms[0].translation
        v = m.points[0].velocities[0].linear
        out[k] = (np.array([t.x, t.y, t.z]), np.array([v.x, v.y, v.z]))
    return out


def test_runs_ahead_of_the_clock_and_matches_the_plan(ros_node, traj):
    task = load_task(CONFIG / 'tasks' / 'pick_and_place.yaml')
    task.cycles = 1
    plan = plan_task(ROBOT, task)
    tick_until(ros_node, traj, 0, lambda: len(by_step(traj['refs'])) >= 21, 'steps 0..20')
    tick_until(ros_node, traj, 100, lambda: 120 in by_step(traj['refs']), 'steps up to 120')
    got = by_step(traj['refs'])
    assert sorted(got) == list(range(121))          # every step once, none skipped
    for k in (0, 7, 60, 120):
        p, v, _ = plan.sample(k * 1e-3)
        np.testing.assert_allclose(got[k][0], p, atol=1e-15)
        np.testing.assert_allclose(got[k][1], v, atol=1e-15)
    assert got[30][1][2] > 0.0                     # lifting at 0.03 s
    # the jump 0 -> 100 exceeds the lookahead (20): the node warns that a plant would stall
    spin_until(ros_node, lambda: 'more than lookahead = 20' in traj['proc'].output(), 10.0,
               'lookahead warning', [traj['proc']])


@pytest.mark.parametrize('point, frame, reason', [
    ((0.0, 0.0, -2.0), 'base', 'not reachable'),
    ((float('nan'), 0.0, -0.8), 'base', 'non-finite'),
    ((0.0, 0.0, -0.8), 'world', 'frame_id'),
])
def test_bad_goal_rejected_motion_continues(ros_node, traj, point, frame, reason):
    from geometry_msgs.msg import PointStamped
    msg = PointStamped()
    msg.header.frame_id = frame
    msg.point.x, msg.point.y, msg.point.z = point
    traj['goal'].publish(msg)
    spin_until(ros_node, lambda: traj['diags'].find('trajectory', reason), 10.0,
               f'diagnostic {reason!r}', [traj['proc']])
    assert traj['proc'].alive()


def test_goal_retargets_online(ros_node, traj):
    from geometry_msgs.msg import PointStamped
    goal = np.array([0.05, 0.08, -0.82])
    msg = PointStamped()
    msg.header.frame_id = 'base'
    msg.point.x, msg.point.y, msg.point.z = goal
    traj['goal'].publish(msg)
    spin_until(ros_node, lambda: traj['diags'].find('trajectory', 'goal accepted'), 10.0,
               'goal accepted', [traj['proc']])
    # 2 s later: arrived and at rest
    tick_until(ros_node, traj, 2000, lambda: 2020 in by_step(traj['refs']), 'step 2020')
    got = by_step(traj['refs'])
    np.testing.assert_allclose(got[2020][0], goal, atol=1e-12)
    np.testing.assert_allclose(got[2020][1], 0.0, atol=1e-12)
    # continuity: no jump between consecutive steps around the switch
    steps = sorted(got)
    jumps = [np.linalg.norm(got[b][0] - got[a][0]) for a, b in zip(steps, steps[1:])
             if b == a + 1]
    assert max(jumps) < 2.0 * 1e-3 * 1.0001          # |v| <= 2 m/s per 1 ms


def test_parameter_rejection(ros_node, traj):
    from rclpy.parameter import Parameter
    for param, why in [(Parameter('max_velocity', value=[1.0, -1.0, 1.0]), '> 0'),
                       (Parameter('max_jerk', value=[1.0, 1.0]), 'expected 3'),
                       (Parameter('reachability_margin', value=0.9), ''),
                       (Parameter('task', value='x.yaml'), 'read-only')]:
        result = set_parameters(ros_node, '/delta/trajectory', [param],
                                processes=[traj['proc']])[0]
        assert not result.successful
        assert why in result.reason, result.reason
    result = set_parameters(ros_node, '/delta/trajectory',
                            [Parameter('max_velocity', value=[1.0, 1.0, 1.0])],
                            processes=[traj['proc']])[0]
    assert result.successful, result.reason


def test_unreachable_task_exits_cleanly(tmp_path):
    bad = tmp_path / 'bad_task.yaml'
    bad.write_text('waypoints:\n  - {position: [0.0, 0.0, -0.8]}\n  - {position: [0.0, 0.0, '
                   '-3.0]}\nlimits: {max_velocity: 1, max_acceleration: 1, max_jerk: 1}\n')
    proc = start_node('trajectory', tmp_path, [f'task:={bad}'])
    code = proc.process.wait(30.0)
    out = proc.output()
    proc.stop()
    assert code == 2 and 'not reachable' in out and 'Traceback' not in out, out
