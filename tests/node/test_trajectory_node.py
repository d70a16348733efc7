"""trajectory node alone: lockstep references running ahead of /clock and equal to the core
plan, goals (accepted, unreachable, non-finite, wrong frame) and parameter rejection."""

import re

import numpy as np
import pytest
from node_support import ros_node_fixture  # noqa: F401
from node_support import CONFIG, DiagnosticsCollector, set_parameters, start_node, values
from ros_support import spin_until

from redelta_core import load_robot
from redelta_core.motion.trajectory import load_task, plan_task

ROBOT = load_robot(CONFIG / 'robots' / '4n-3.yaml')
NS = 1_000_000


@pytest.fixture(scope='module')
def traj(ros_node, tmp_path_factory):
    from geometry_msgs.msg import PointStamped
    from rosgraph_msgs.msg import Clock
    from trajectory_msgs.msg import MultiDOFJointTrajectory
    from redelta_nodes import qos
    refs, steps = [], {}

    def on_reference(msg):
        # indexed as they come: the tests look up steps after every message
        refs.append(msg)
        steps.setdefault(step_of(msg), sample(msg))

    ros_node.create_subscription(MultiDOFJointTrajectory, 'reference', on_reference,
                                 qos.STREAM)
    clock = ros_node.create_publisher(Clock, '/clock', qos.CONTROL)
    goal = ros_node.create_publisher(PointStamped, 'goal', qos.EVENTS)
    diags = DiagnosticsCollector(ros_node)
    # lookahead 20 (not the config's 50) keeps the expected step ranges short; the plan
    # starts at the task's start (no plant here to measure one)
    proc = start_node('trajectory', tmp_path_factory.mktemp('trajectory'),
                      ['cycles:=1', 'lookahead:=20', 'start_from_measured:=false'])
    spin_until(ros_node, lambda: clock.get_subscription_count() > 0 and
               goal.get_subscription_count() > 0, 20.0, 'trajectory subs', [proc])
    yield {'refs': refs, 'steps': steps, 'clock': clock, 'goal': goal, 'diags': diags,
           'proc': proc}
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


def step_of(msg):
    return (msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec) // NS


def sample(msg):
    t = msg.points[0].transforms[0].translation
    v = msg.points[0].velocities[0].linear
    return np.array([t.x, t.y, t.z]), np.array([v.x, v.y, v.z])


def test_runs_ahead_of_the_clock_and_matches_the_plan(ros_node, traj):
    task = load_task(CONFIG / 'tasks' / 'pick_and_place.yaml')
    task.cycles = 1
    plan = plan_task(ROBOT, task)
    tick_until(ros_node, traj, 0, lambda: len(traj['steps']) >= 21, 'steps 0..20')
    tick_until(ros_node, traj, 100, lambda: 120 in traj['steps'], 'steps up to 120')
    got = traj['steps']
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
    # 2 s later: arrived and at rest (the clock advances as a plant's does, 20 steps a time)
    for step in range(140, 2001, 20):
        tick_until(ros_node, traj, step, lambda: step + 20 in traj['steps'],
                   f'step {step + 20}')
    got = traj['steps']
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


def test_hostile_clock_neither_floods_nor_stalls(ros_node, traj):
    """A /clock far ahead, negative or with nanosec >= 10^9 is dropped, one going back
    publishes nothing, and the genuine clock then goes on without a gap; a repeated clock (the
    plant re-sending while it waits) publishes the references from its step on again, the
    same ones."""
    from rosgraph_msgs.msg import Clock
    if not traj['steps']:       # the first of the module's tests to tick: start the plan
        tick_until(ros_node, traj, 0, lambda: len(traj['steps']) >= 21, 'steps 0..20')
        tick_until(ros_node, traj, 100, lambda: 120 in traj['steps'], 'steps up to 120')
    last_clock = max(traj['steps']) - 20
    for sec, nanosec, why in ((2**31 - 1, 999_999_999, 'max_clock_jump'), (-5, 0, 'negative'),
                              (1, 1_000_000_000, 'nanosec')):
        bad = Clock()
        bad.clock.sec, bad.clock.nanosec = sec, nanosec
        traj['clock'].publish(bad)
        spin_until(ros_node, lambda: traj['diags'].find('trajectory', why), 10.0,
                   f'/clock dropped ({why})', [traj['proc']])
    tick(traj, 0)                                    # back in time: nothing new
    for step in range(last_clock + 20, last_clock + 81, 20):
        tick_until(ros_node, traj, step, lambda: step + 20 in traj['steps'],
                   f'step {step + 20}')
    assert max(traj['steps']) == last_clock + 100
    count = len(traj['refs'])
    tick(traj, last_clock + 80)                      # a re-send: steps 80..100 once more
    spin_until(ros_node, lambda: len(traj['refs']) >= count + 21, 10.0, 'the re-published',
               [traj['proc']])
    seen = {}
    for m in traj['refs']:
        k = (m.header.stamp.sec * 10**9 + m.header.stamp.nanosec) // NS
        t = m.points[0].transforms[0].translation
        assert seen.setdefault(k, (t.x, t.y, t.z)) == (t.x, t.y, t.z), f'step {k} differs'
    assert sorted(seen) == list(range(min(seen), max(seen) + 1)), 'a step is missing'
    assert max(seen) == last_clock + 100
    assert traj['proc'].alive()
    assert 'Traceback' not in traj['proc'].output()


def real_time_trajectory(ros_node, tmp_path, namespace, more=()):
    """A real-time trajectory node at 200 Hz in ``namespace`` (``more``: further '-p'
    settings): (its references as they come, publishers of joint_states and joint_command,
    the process)."""
    from sensor_msgs.msg import JointState
    from trajectory_msgs.msg import MultiDOFJointTrajectory
    from ros_support import NodeProcess
    from node_support import NODES
    from redelta_nodes import qos
    refs = []
    ros_node.create_subscription(MultiDOFJointTrajectory, f'/{namespace}/reference',
                                 refs.append, qos.stream(False))
    states = ros_node.create_publisher(JointState, f'/{namespace}/joint_states', qos.REALTIME)
    commands = ros_node.create_publisher(JointState, f'/{namespace}/joint_command',
                                         qos.REALTIME)
    # state_timeout: this process publishes the states, and a pause of its own (its garbage
    # collector after the whole suite) must not read as a plant that stopped.  A tick per
    # period (5 ms): the supervision tests expect the hold within a tick of the error, and
    # the default 10 periods are 50 ms at this rate
    settings = ['lockstep:=false', 'use_sim_time:=false', 'rate:=200.0', 'state_timeout:=1.0',
                'publish_period_steps:=1', *more]
    proc = NodeProcess('redelta_nodes', 'trajectory', log_dir=tmp_path, label=namespace,
                       ros_args=['--params-file', str(NODES / 'trajectory.yaml'),
                                 *[a for setting in settings for a in ('-p', setting)],
                                 '-r', f'__ns:=/{namespace}']).start()
    return refs, states, commands, proc


@pytest.mark.real_time
def test_real_time_start_hold_and_resume(ros_node, tmp_path):
    """Real time: the node starts from the measured pose (not the task's start) and holds
    it until a controller commands; then it plays the task ahead of time, holds at the
    measured pose when the platform does not follow (here: it never moves), and goes on
    with the task from there on the resume service."""
    import time
    from sensor_msgs.msg import JointState
    from std_srvs.srv import Trigger
    refs, states, commands, proc = real_time_trajectory(ros_node, tmp_path, 'rtt')
    measured = np.array([-0.11, 0.03, -0.79])       # not the task's start (-0.1525, 0, -0.775)
    q = ROBOT.inverse_kinematics(measured).tolist()

    def send_state():
        msg = JointState(name=list(ROBOT.joint_names), position=q, velocity=[0.0] * ROBOT.n)
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(time.time_ns(), 10**9)
        states.publish(msg)

    def pump(seconds, until=lambda: False):
        """Publish the (unmoving) state every 10 ms for ``seconds`` or until ``until()``."""
        end = time.monotonic() + seconds
        while time.monotonic() < end and not until():
            send_state()
            step = time.monotonic() + 0.01
            spin_until(ros_node, lambda: time.monotonic() > step, 5.0, 'a tick', [proc])

    def position(msg):
        t = msg.points[0].transforms[0].translation
        return np.array([t.x, t.y, t.z])
    try:
        spin_until(ros_node, lambda: states.get_subscription_count() > 0, 20.0,
                   'trajectory subscriptions', [proc])
        pump(10.0, lambda: len(refs) > 60)
        assert len(refs) > 60
        # holding the measured pose (no controller yet), ahead of time
        np.testing.assert_allclose(position(refs[-1]), measured, atol=1e-12)
        ahead = refs[-1].header.stamp.sec * 10**9 + refs[-1].header.stamp.nanosec
        assert ahead > time.time_ns()
        # a controller commands: the plan starts, from the measured pose
        command = JointState(name=list(ROBOT.joint_names), effort=[0.0] * ROBOT.n)
        commands.publish(command)
        pump(5.0, lambda: 'hold ended: a controller commands' in proc.output())
        # the platform does not follow: the node holds at the measured pose again
        pump(10.0, lambda: 'following error' in proc.output())
        assert 'holding at the measured pose: following error' in proc.output()
        moved = max(float(np.linalg.norm(position(m) - measured)) for m in refs)
        assert moved > 0.005                          # it moved off (lookahead ahead), and
        pump(5.0, lambda: np.linalg.norm(position(refs[-1]) - measured) < 1e-12)
        np.testing.assert_allclose(position(refs[-1]), measured, atol=1e-12,  # came back
                                   err_msg=proc.output())
        # resume: the rest of the task from the hold position
        client = ros_node.create_client(Trigger, '/rtt/resume')
        spin_until(ros_node, client.service_is_ready, 10.0, 'resume service', [proc])
        future = client.call_async(Trigger.Request())
        spin_until(ros_node, future.done, 10.0, 'resume answer', [proc])
        assert future.result().success, future.result().message
        # from where the hold interrupted the task: which waypoint that is depends on when
        # this process's states showed the error (a dwell at waypoint 0 makes it 1)
        interrupted = re.search(r'following error [^;]*; a goal or the resume service goes '
                                r'on from cycle (\d+) waypoint (\d+)', proc.output())
        assert interrupted, proc.output()
        assert interrupted.group(1) == '0' and int(interrupted.group(2)) <= 1, proc.output()
        assert future.result().message == 'resumed at cycle {} waypoint {}'.format(
            *interrupted.groups()), proc.output()
        count = len(refs)

        def resumed_moved():
            return any(np.linalg.norm(position(m) - measured) > 1e-4 for m in refs[count:])
        pump(5.0, resumed_moved)
        assert resumed_moved(), proc.output()
        # (the platform still does not follow: it holds again, the second time)
        pump(10.0, lambda: proc.output().count('holding at the measured pose: following') > 1)
        assert proc.output().count('holding at the measured pose: following') == 2, \
            proc.output()
    finally:
        assert proc.stop() == 0, proc.output()
    assert 'Traceback' not in proc.output()


@pytest.mark.real_time
def test_real_time_hold_when_states_stop_engages_on_the_first_tick_after_the_timeout(
        ros_node, tmp_path):
    """Real time: joint_states stop while the task plays (a plant killed): the node holds on
    its first tick after the newest state aged past state_timeout, and says so on
    /diagnostics (last_stale_hold_ticks 1, the newest state's age then, and when)."""
    import time
    from sensor_msgs.msg import JointState
    timeout, tick = 0.1, 0.005
    diags = DiagnosticsCollector(ros_node)
    # a following-error limit the unmoving platform never reaches: only the states' stop
    # makes this node hold
    refs, states, commands, proc = real_time_trajectory(
        ros_node, tmp_path, 'rts_stale', [f'state_timeout:={timeout}',
                                          'following_error_limit:=1.0'])
    q = ROBOT.inverse_kinematics(np.array([-0.11, 0.03, -0.79])).tolist()

    def pump(seconds, until):
        """Publish the state, and a command once the node reads them, every 5 ms until
        ``until()`` (at most ``seconds``)."""
        end = time.monotonic() + seconds
        while not until():
            assert time.monotonic() < end, proc.output()
            msg = JointState(name=list(ROBOT.joint_names), position=q,
                             velocity=[0.0] * ROBOT.n)
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(time.time_ns(), 10**9)
            states.publish(msg)
            if commands.get_subscription_count():
                commands.publish(JointState(name=list(ROBOT.joint_names),
                                            effort=[0.0] * ROBOT.n))
            step = time.monotonic() + tick
            spin_until(ros_node, lambda: time.monotonic() > step, 5.0, 'a tick', [proc])
    try:
        spin_until(ros_node, lambda: states.get_subscription_count() > 0, 20.0,
                   'trajectory subscriptions', [proc])
        pump(30.0, lambda: 'hold ended: a controller commands' in proc.output())
        # the states stop
        stopped = time.monotonic()
        spin_until(ros_node, lambda: diags.find('rts_stale/trajectory', 'no joint_states'),
                   20.0, 'the hold on the stopped states', [proc])
        found = time.monotonic()
    finally:
        assert proc.stop() == 0, proc.output()
    held = values(diags.find('rts_stale/trajectory', 'no joint_states')[0])
    assert held['holding'] == 'True' and int(held['last_stale_hold_ticks']) == 1, held
    # older than the timeout (how much older is up to the node's timer, and the machine)
    assert float(held['last_stale_hold_age_ms']) * 1e-3 > timeout, held
    # when, on the steady clock this process shares: after the last state, before it said so
    assert stopped < float(held['last_stale_hold_steady_s']) < found, (stopped, found, held)
    assert 'Traceback' not in proc.output()


@pytest.mark.real_time
def test_real_time_plan_waits_for_its_reference_readers(ros_node, tmp_path):
    """Real time, wait_for_subscribers 2: with a controller commanding but one reader of
    reference, the node keeps holding the measured pose and says what it waits for; a
    second reader starts the plan."""
    import time
    from sensor_msgs.msg import JointState
    from trajectory_msgs.msg import MultiDOFJointTrajectory
    from redelta_nodes import qos
    refs, states, commands, proc = real_time_trajectory(ros_node, tmp_path, 'rtw',
                                                        ['wait_for_subscribers:=2'])
    start = np.array([-0.1525, 0.0, -0.775])
    q = ROBOT.inverse_kinematics(start).tolist()

    def pump(until, seconds=10.0, what='the trajectory'):
        end = time.monotonic() + seconds
        while time.monotonic() < end and not until():
            msg = JointState(name=list(ROBOT.joint_names), position=q, velocity=[0.0] * ROBOT.n)
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(time.time_ns(), 10**9)
            states.publish(msg)
            commands.publish(JointState(name=list(ROBOT.joint_names), effort=[0.0] * ROBOT.n))
            step = time.monotonic() + 0.01
            spin_until(ros_node, lambda: time.monotonic() > step, 5.0, 'a tick', [proc])
        assert until(), f'{what} within {seconds} s: {proc.output()}'

    def moved(messages):
        return max((float(np.linalg.norm(np.array([
            m.points[0].transforms[0].translation.x, m.points[0].transforms[0].translation.y,
            m.points[0].transforms[0].translation.z]) - start)) for m in messages), default=0.0)
    try:
        spin_until(ros_node, lambda: states.get_subscription_count() > 0, 20.0,
                   'trajectory subscriptions', [proc])
        pump(lambda: 'once reference has 2 subscribers (now 1)' in proc.output(),
             what='the wait for a second reader')
        count = len(refs)
        pump(lambda: len(refs) > count + 100, what='100 more references')
        assert 'hold ended' not in proc.output()
        assert moved(refs) < 1e-12                  # still the measured pose
        ros_node.create_subscription(MultiDOFJointTrajectory, '/rtw/reference',
                                     lambda msg: None, qos.stream(False))
        pump(lambda: 'hold ended: a controller commands' in proc.output(),
             what='the plan starting')
        pump(lambda: moved(refs) > 1e-3, what='the reference moving')
    finally:
        assert proc.stop() == 0, proc.output()
    assert 'Traceback' not in proc.output()


@pytest.mark.real_time
def test_real_time_supervision_drops_states_of_no_pose(ros_node, tmp_path):
    """Real time: joint angles that close no arm loop (a malformed or hostile sample) are
    dropped by the supervision instead of tripping the following-error hold: with every
    other state such a sample and the genuine ones following the reference, the node never
    holds."""
    import time
    from sensor_msgs.msg import JointState
    from trajectory_msgs.msg import MultiDOFJointTrajectory
    from ros_support import NodeProcess
    from node_support import NODES
    from redelta_nodes import qos
    refs = {}

    def on_reference(msg):
        t = msg.points[0].transforms[0].translation
        refs[msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec] = (t.x, t.y, t.z)
    ros_node.create_subscription(MultiDOFJointTrajectory, '/rts/reference', on_reference,
                                 qos.stream(False))
    states = ros_node.create_publisher(JointState, '/rts/joint_states', qos.REALTIME)
    commands = ros_node.create_publisher(JointState, '/rts/joint_command', qos.REALTIME)
    proc = NodeProcess('redelta_nodes', 'trajectory', log_dir=tmp_path, label='rts',
                       ros_args=['--params-file', str(NODES / 'trajectory.yaml'),
                                 '-p', 'lockstep:=false', '-p', 'use_sim_time:=false',
                                 '-p', 'rate:=200.0', '-p', 'state_timeout:=1.0',
                                 '-r', '__ns:=/rts']).start()
    start = np.array([-0.1525, 0.0, -0.775])
    bad_offset = np.zeros(ROBOT.n)
    bad_offset[0] = 0.4                         # arm 0 off by 0.4 rad: no pose has these

    def following(now):
        """The newest reference stamped at or before ``now``, as (stamp ns, position): a state
        of that stamp at that position follows exactly, however far apart a stalled node
        published the references (interpolating between them would not)."""
        stamps = [t for t in refs if t <= now]
        if not stamps:
            return now, start
        stamp = max(stamps)
        return stamp, np.array(refs[stamp])

    def send(bad):
        stamp, p = following(time.time_ns())
        q = ROBOT.inverse_kinematics(p) + (bad_offset if bad else 0.0)
        msg = JointState(name=list(ROBOT.joint_names), position=q.tolist(),
                         velocity=[0.0] * ROBOT.n)
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp, 10**9)
        states.publish(msg)

    def pump(seconds, until, alternate=False):
        end = time.monotonic() + seconds
        k = 0
        while time.monotonic() < end and not until():
            send(alternate and k % 2 == 0)
            k += 1
            step = time.monotonic() + 0.004
            spin_until(ros_node, lambda: time.monotonic() > step, 5.0, 'a tick', [proc])

    try:
        spin_until(ros_node, lambda: states.get_subscription_count() > 0, 20.0,
                   'trajectory subscriptions', [proc])
        pump(10.0, lambda: 'starting from the measured pose' in proc.output())
        spin_until(ros_node, lambda: commands.get_subscription_count() > 0, 10.0,
                   'the joint_command subscription', [proc])
        command = JointState(name=list(ROBOT.joint_names), effort=[0.0] * ROBOT.n)
        pump(10.0, lambda: commands.publish(command) or
             'hold ended: a controller commands' in proc.output())
        pump(1.5, lambda: 'following error' in proc.output(), alternate=True)
        out = proc.output()
        assert 'joint angles of no platform pose' in out, out
        assert 'following error' not in out, out
        moved = max(np.linalg.norm(np.array(p) - start) for p in refs.values())
        assert moved > 0.01, moved           # the plan did move meanwhile
    finally:
        assert proc.stop() == 0, proc.output()
    assert 'Traceback' not in proc.output()


@pytest.mark.real_time
def test_real_time_references_come_in_batches_on_the_rate_grid(ros_node, tmp_path):
    """Real time, publish_period_steps 4 at 200 Hz: the references are stamped on one grid
    of 5 ms, each stamp once and in order, none further ahead of the wall clock than
    lookahead periods when it is written; they are written in batches of four, one tick
    apart.  The times are the writer's (the middleware's source timestamp of each
    sample), not this process's: how fast this process takes them, a loaded machine's
    business, cannot split a batch."""
    import time
    from sensor_msgs.msg import JointState
    from trajectory_msgs.msg import MultiDOFJointTrajectory
    from redelta_nodes import qos
    refs, states, _, proc = real_time_trajectory(ros_node, tmp_path, 'rtb',
                                                 ['publish_period_steps:=4', 'lookahead:=10'])
    received = []                                   # (stamp ns, source timestamp ns)

    def on_reference(msg, info):
        stamp = msg.header.stamp
        received.append((stamp.sec * 10**9 + stamp.nanosec, info['source_timestamp']))
    ros_node.create_subscription(MultiDOFJointTrajectory, '/rtb/reference', on_reference,
                                 qos.stream(False))
    q = ROBOT.inverse_kinematics(np.array([-0.11, 0.03, -0.79])).tolist()
    try:
        spin_until(ros_node, lambda: states.get_subscription_count() > 0, 20.0,
                   'trajectory subscriptions', [proc])
        end = time.monotonic() + 20.0
        while len(received) < 120:
            assert time.monotonic() < end, (len(received), proc.output())
            msg = JointState(name=list(ROBOT.joint_names), position=q, velocity=[0.0] * ROBOT.n)
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(time.time_ns(), 10**9)
            states.publish(msg)
            step = time.monotonic() + 0.002
            spin_until(ros_node, lambda: time.monotonic() > step, 5.0, 'a spin', [proc])
    finally:
        assert proc.stop() == 0, proc.output()
    stamps = np.array([s for s, _ in received])
    np.testing.assert_array_equal(np.diff(stamps), 5_000_000)    # one grid, each stamp once
    leads = np.array([s - written for s, written in received])
    assert leads.max() <= 10 * 5_000_000                         # at most lookahead ahead
    # after the first tick's lookahead + 1, each tick (20 ms) writes the four stamps it
    # brings within the lead in one callback: writes less than half a tick apart are one
    # batch (a writer preempted inside its callback on a loaded machine keeps its batch;
    # one reference per 5 ms period would make all of them one batch)
    written = np.array([w for _, w in received[11:]])
    ends = np.flatnonzero(np.diff(written) > 10_000_000) + 1
    sizes = np.diff(np.r_[0, ends, written.size])[1:-1]       # whole batches only
    assert sizes.size >= 10 and np.median(sizes) == 4, sizes
    starts = written[np.r_[0, ends]]
    assert 15_000_000 < np.median(np.diff(starts)) < 25_000_000, np.diff(starts)
