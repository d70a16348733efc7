"""plant node alone: lockstep stepping on commands, sensors, malformed commands, fault
injection by parameter, parameter rejection, start-up errors, real-time safe stop."""

import numpy as np
import pytest
from node_support import ros_node_fixture  # noqa: F401
from node_support import (CONFIG, DiagnosticsCollector, assert_startup_error, set_parameters,
                          start_node, values, wait_for_publishers)
from ros_support import spin_until

from redelta_core import load_robot

ROBOT = load_robot(CONFIG / 'robots' / '4n-3.yaml')
START = np.array([-0.1525, 0.0, -0.775])
NS = 1_000_000


def gravity_torque(p=START):
    return np.linalg.pinv(ROBOT.jacobian(p).T) @ ROBOT.gravity_wrench(p)


@pytest.fixture(scope='module')
def io(ros_node):
    from geometry_msgs.msg import PoseStamped
    from sensor_msgs.msg import JointState
    from redelta_nodes import qos
    states, poses = [], []
    ros_node.create_subscription(JointState, 'joint_states', states.append, qos.CONTROL)
    ros_node.create_subscription(PoseStamped, 'platform_pose', poses.append, qos.MONITOR)
    pub = ros_node.create_publisher(JointState, 'joint_command', qos.CONTROL)
    diags = DiagnosticsCollector(ros_node)
    return states, poses, pub, diags


def command(tau, step, names=ROBOT.joint_names):
    from sensor_msgs.msg import JointState
    msg = JointState(name=list(names), effort=[float(x) for x in tau])
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(step * NS, 1_000_000_000)
    return msg


def command_now(tau):
    """A real-time command: stamped with the current time (older stamps are dropped)."""
    import time
    msg = command(tau, 0)
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(time.time_ns(), 1_000_000_000)
    return msg


def step_of(msg):
    return (msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec) // NS


def test_lockstep_plant(ros_node, io, tmp_path):
    from rclpy.parameter import Parameter
    states, poses, pub, diags = io
    plant = start_node('plant', tmp_path, ['resend_period:=0.05'])
    procs = [plant]
    try:
        spin_until(ros_node, lambda: states, 20.0, 'joint_states of step 0', procs)
        first = states[-1]
        assert step_of(first) == 0
        np.testing.assert_allclose(first.position, ROBOT.inverse_kinematics(START), atol=1e-12)
        np.testing.assert_allclose(first.velocity, 0.0, atol=1e-12)
        wait_for_publishers(ros_node, 'joint_command', 1, 5.0, procs)
        # a valid command advances exactly one step; gravity compensation holds still
        spin_until(ros_node, lambda: pub.get_subscription_count() > 0, 10.0, 'plant sub',
                   procs)
        pub.publish(command(gravity_torque(), 0))
        spin_until(ros_node, lambda: any(step_of(m) == 1 for m in states), 10.0, 'step 1',
                   procs)
        spin_until(ros_node, lambda: any(step_of(m) == 1 for m in poses), 10.0, 'pose 1',
                   procs)
        pose = [m for m in poses if step_of(m) == 1][-1].pose.position
        np.testing.assert_allclose([pose.x, pose.y, pose.z], START, atol=1e-12)
        state1 = [m for m in states if step_of(m) == 1][-1]
        np.testing.assert_allclose(state1.effort, gravity_torque(), atol=1e-12)

        # malformed commands: dropped with a reason, the plant does not step
        bad = {'non-finite': command([np.nan, 0, 0, 0], 1),
               'expected 4 values': command([1.0, 2.0], 1),
               'unknown joint': command([0, 0, 0, 0], 1, ('a', 'b', 'c', 'd')),
               'missing or repeated': command([0, 0, 0], 1, ROBOT.joint_names[:3])}
        for reason, msg in bad.items():
            pub.publish(msg)
            spin_until(ros_node, lambda: diags.find('plant', reason), 10.0,
                       f'diagnostic naming {reason!r}', procs)
        # an inf command is dropped too, never applied
        pub.publish(command([np.inf, 0, 0, 0], 1))
        pub.publish(command(gravity_torque(), 1))
        spin_until(ros_node, lambda: any(step_of(m) == 2 for m in states), 10.0, 'step 2',
                   procs)
        assert not any(step_of(m) == 3 for m in states)
        assert 'dropped a message on joint_command' in plant.output()

        # fault injection by parameter: actuator 3 applies nothing
        results = set_parameters(ros_node, '/delta/plant', [
            Parameter('failed_actuators', Parameter.Type.INTEGER_ARRAY, [3])], processes=procs)
        assert results[0].successful, results[0].reason
        pub.publish(command(gravity_torque(), 2))
        spin_until(ros_node, lambda: any(step_of(m) == 3 for m in states), 10.0, 'step 3',
                   procs)
        state3 = [m for m in states if step_of(m) == 3][-1]
        assert state3.effort[3] == 0.0
        np.testing.assert_allclose(state3.effort[:3], gravity_torque()[:3], atol=1e-12)
        # over-limit commands are saturated at the plant's own limits
        pub.publish(command([500.0, -500.0, 0.0, 0.0], 3))
        spin_until(ros_node, lambda: any(step_of(m) == 4 for m in states), 10.0, 'step 4',
                   procs)
        state4 = [m for m in states if step_of(m) == 4][-1]
        np.testing.assert_allclose(state4.effort, [100.0, -100.0, 0.0, 0.0])
        # ... and counted: only that step (a failed actuator is no saturation)

        def after_step_4():
            return [st for st in diags.find('plant', 'steps=4') if values(st)['steps'] == '4']
        spin_until(ros_node, after_step_4, 10.0, 'plant diagnostics after step 4', procs)
        status = after_step_4()[-1]
        assert values(status)['saturated_steps'] == '1', values(status)

        # bad runtime parameters are rejected with a reason
        for param, why in [(Parameter('failed_actuators', Parameter.Type.INTEGER_ARRAY, [9]),
                            'outside'),
                           (Parameter('rate', Parameter.Type.DOUBLE, 10.0), 'read-only'),
                           (Parameter('command_timeout', Parameter.Type.DOUBLE, -1.0), ''),
                           (Parameter('safe_stop_damping', Parameter.Type.STRING, 'x'),
                            'type')]:
            result = set_parameters(ros_node, '/delta/plant', [param], processes=procs)[0]
            assert not result.successful
            assert why in result.reason, result.reason
        assert plant.alive()
    finally:
        assert plant.stop() == 0, plant.output()


@pytest.mark.parametrize('override, why', [
    ('robot:=config/robots/nope.yaml', 'not found'),
    ('initial_position:=[0.0,0.0,-2.0]', 'initial_position'),
    ('failed_actuators:=[7]', 'outside'),
    ('rate:=0.0', 'rate'),
    ('executor:=multi', 'executor'),
    ('engine:=bullet', 'engine'),
])
def test_bad_start_parameters_exit_cleanly(tmp_path, override, why):
    assert_startup_error(start_node('plant', tmp_path, [override]), why)


@pytest.mark.real_time
@pytest.mark.parametrize('engine', ['model', 'mujoco'])
def test_real_time_safe_stop(ros_node, io, tmp_path, engine):
    """Real time, on either engine: without commands the safe stop holds the platform, and
    its status says when it engaged on the steady clock this process shares; fresh commands
    end it."""
    import time
    if engine == 'mujoco':
        pytest.importorskip('mujoco')
    states, poses, pub, diags = io
    states.clear()
    poses.clear()
    diags.statuses.clear()
    started = time.monotonic()
    plant = start_node('plant', tmp_path, ['lockstep:=false', 'command_timeout:=0.02',
                                           f'engine:={engine}'], label=f'plant_rt_{engine}')
    procs = [plant]
    try:
        spin_until(ros_node, lambda: diags.find('plant', 'safe stop'), 20.0,
                   'safe stop diagnostic', procs)
        engaged = float(values(diags.find('plant', 'safe stop')[0])['last_safe_stop_steady_s'])
        assert started < engaged < time.monotonic(), (started, engaged)
        spin_until(ros_node, lambda: len(poses) > 300, 20.0, '300 poses', procs)
        last = poses[-1].pose.position
        # held still (gravity compensation + damping of the plant's own model)
        np.testing.assert_allclose([last.x, last.y, last.z], START, atol=1e-3)
        # fresh commands leave the safe stop
        n0 = len(states)
        spin_until(ros_node, lambda: (pub.publish(command_now(gravity_torque())) or
                                      len(states) > n0 + 100), 20.0, 'states under command',
                   procs)
        spin_until(ros_node, lambda: 'leaving the safe stop' in plant.output(), 10.0,
                   'leaving the safe stop', procs)
        assert values(diags.find('plant', 'safe stop')[0])['safe_stop'] == 'True'
    finally:
        assert plant.stop() == 0, plant.output()
    # SIGINT is a stop request seen between callbacks, not an exception inside one: a busy
    # real-time plant must not log a traceback when it is stopped
    assert 'Traceback' not in plant.output() and 'Exception in' not in plant.output()


def command_drops(diags):
    """(commands the plant dropped, the reason of the last one) from its newest status that
    counts them ((0, '') before any)."""
    newest = (0, '')
    for status in diags.find('plant', 'dropped_joint_command='):
        values = {kv.key: kv.value for kv in status.values}
        count = int(values['dropped_joint_command'])
        if count >= newest[0]:
            newest = (count, values.get('reason', values.get('last_drop_reason', '')))
    return newest


@pytest.mark.real_time
def test_real_time_commands_need_a_current_stamp(ros_node, io, tmp_path):
    """Real time: a command stamped in the future, older than command_timeout, zero, or not
    after the newest one taken is dropped with the reason; current ones are applied."""
    import time
    states, poses, pub, diags = io
    plant = start_node('plant', tmp_path, ['lockstep:=false', 'command_timeout:=10.0'],
                       label='plant_stamps')
    procs = [plant]
    try:
        spin_until(ros_node, lambda: 'safe stop engaged' in plant.output(), 20.0,
                   'the plant stepping', procs)
        n0 = len(states)
        spin_until(ros_node, lambda: (pub.publish(command_now(gravity_torque())) or
                                      len(states) > n0 + 20), 20.0, 'states under command',
                   procs)
        now = time.time_ns()
        offsets = {'in the future': 10**9, 's old (more than': -60 * 10**9}
        for reason, offset in offsets.items():
            msg = command([50.0, 50.0, 50.0, 50.0], 0)
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(now + offset, 10**9)
            pub.publish(msg)
            spin_until(ros_node, lambda: diags.find('plant', reason), 10.0,
                       f'a command dropped: {reason}', procs)
        # a drop is an event on the node's full status: the plant's own keys come with it
        keys = {kv.key for kv in diags.find('plant', 'in the future')[0].values}
        assert {'mode', 'steps', 'safe_stop', 'dropped_joint_command'} <= keys, keys
        # An out-of-order command must arrive within command_timeout of the newest one's
        # stamp, else it is dropped as too old first: with the longest timeout the plant
        # takes, that needs a stall as long as the deadline of the wait below
        marked = gravity_torque() + 0.5
        newest = command_now(marked)
        earlier = command([50.0, 50.0, 50.0, 50.0], 0)
        stamp = newest.header.stamp.sec * 10**9 + newest.header.stamp.nanosec - 10**6
        earlier.header.stamp.sec, earlier.header.stamp.nanosec = divmod(stamp, 10**9)
        pub.publish(newest)
        # taken (applied) first: the real-time reader keeps only the newest sample
        spin_until(ros_node, lambda: any(np.allclose(m.effort, marked) for m in states[-5:]),
                   10.0, 'the newest command applied', procs)
        before = command_drops(diags)[0]
        pub.publish(earlier)        # 1 ms before the newest one taken: out of order
        spin_until(ros_node, lambda: command_drops(diags)[0] > before, 10.0,
                   'an out-of-order command dropped', procs)
        assert 'older than the newest one taken' in command_drops(diags)[1]
        # none of the dropped ones was ever applied
        assert all(max(abs(e) for e in m.effort) < 50.0 for m in states[n0:])
    finally:
        assert plant.stop() == 0, plant.output()


@pytest.mark.real_time
def test_sigterm_stops_a_busy_plant_cleanly(ros_node, io, tmp_path):
    """SIGTERM (docker stop, a process manager) ends a real-time plant stepping at 1 kHz in
    its safe stop with status 0 and no traceback, as SIGINT does."""
    import signal
    states, poses, pub, diags = io
    plant = start_node('plant', tmp_path, ['lockstep:=false'], label='plant_term')
    try:
        # its own output, not poses: the reader may still hold those of the previous plant
        spin_until(ros_node, lambda: 'safe stop engaged' in plant.output(), 20.0,
                   'the plant stepping in its safe stop', [plant])
        poses.clear()
        spin_until(ros_node, lambda: len(poses) > 100, 20.0, '100 poses', [plant])
        plant.process.send_signal(signal.SIGTERM)
        assert plant.process.wait(10.0) == 0, plant.output()
    finally:
        plant.stop()
    assert 'Traceback' not in plant.output() and 'Exception in' not in plant.output()


def test_lockstep_plant_over_ros2_control(ros_node, io, tmp_path):
    """command_interface ros2_control: /joint_states in the order of controller_joints, effort
    commands as Float64MultiArray on /effort_controller/commands in that order, each taken as
    the command of the newest state (without a stamp, two commands step twice).  The applied
    effort in the plant's diagnostics (robot order) is the command reordered."""
    import json
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray
    from redelta_nodes import qos
    _, _, _, diags = io
    joints = [ROBOT.joint_names[i] for i in (2, 0, 3, 1)]
    order = [ROBOT.joint_names.index(j) for j in joints]
    states = []
    ros_node.create_subscription(JointState, '/joint_states', states.append, qos.CONTROL)
    pub = ros_node.create_publisher(Float64MultiArray, '/effort_controller/commands',
                                    qos.CONTROL)
    earlier = len(diags.statuses)          # statuses of the plants of earlier tests
    plant = start_node('plant', tmp_path, ['resend_period:=0.05',
                                           'command_interface:=ros2_control',
                                           f'controller_joints:=[{",".join(joints)}]'])
    procs = [plant]

    def at_step(k):
        return [m for m in states if step_of(m) == k]
    try:
        spin_until(ros_node, lambda: at_step(0), 20.0, '/joint_states of step 0', procs)
        first = at_step(0)[-1]
        assert list(first.name) == joints
        np.testing.assert_allclose(first.position, ROBOT.inverse_kinematics(START)[order],
                                   atol=1e-12)
        spin_until(ros_node, lambda: pub.get_subscription_count() > 0, 10.0, 'plant sub',
                   procs)
        tau = gravity_torque() + np.array([0.5, -0.25, 0.125, -1.0])   # robot order
        pub.publish(Float64MultiArray(data=tau[order].tolist()))
        spin_until(ros_node, lambda: at_step(1), 10.0, 'step 1', procs)
        np.testing.assert_allclose(at_step(1)[-1].effort, tau[order], atol=1e-12)

        def applied():
            status = [s for s in diags.statuses[earlier:] if s.name.endswith('plant')
                      and values(s).get('steps') == '1']
            return status and json.loads(values(status[-1])['applied_effort'])
        spin_until(ros_node, applied, 10.0, 'status after step 1', procs)
        np.testing.assert_allclose(applied(), np.round(tau, 4), atol=1e-12)
        pub.publish(Float64MultiArray(data=[1.0, 2.0]))
        spin_until(ros_node, lambda: diags.find('plant', 'expected 4 values (one per '
                                                'controller joint)'), 10.0,
                   'a short command refused', procs)
        assert not at_step(2)
        pub.publish(Float64MultiArray(data=tau[order].tolist()))
        pub.publish(Float64MultiArray(data=tau[order].tolist()))
        spin_until(ros_node, lambda: at_step(3), 10.0, 'two commands, two steps', procs)
    finally:
        assert plant.stop() == 0, plant.output()


def test_torque_limit_scale_saturates_at_the_scaled_limit(ros_node, io, tmp_path):
    """torque_limit_scale 0.5: a command of 80 N m on a 100 N m motor is applied as 50 N m
    (the plant's own, weaker motors), the other joints as commanded."""
    states, _, pub, diags = io
    states.clear()
    plant = start_node('plant', tmp_path, ['resend_period:=0.05', 'torque_limit_scale:=0.5'])
    try:
        spin_until(ros_node, lambda: any(step_of(m) == 0 for m in states), 20.0,
                   'joint_states of step 0', [plant])
        spin_until(ros_node, lambda: pub.get_subscription_count() > 0, 10.0, 'plant sub',
                   [plant])
        tau = gravity_torque().copy()
        tau[0] = 80.0
        pub.publish(command(tau, 0))
        spin_until(ros_node, lambda: any(step_of(m) == 1 for m in states), 10.0, 'step 1',
                   [plant])
        applied = np.array([m for m in states if step_of(m) == 1][-1].effort)
        expected = np.clip(tau, 0.5 * ROBOT.torque_min, 0.5 * ROBOT.torque_max)
        assert expected[0] == 50.0
        np.testing.assert_allclose(applied, expected, atol=1e-12)
    finally:
        assert plant.stop() == 0, plant.output()
