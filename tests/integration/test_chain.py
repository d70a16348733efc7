"""The four nodes as real processes over DDS in lockstep at 1 kHz (redelta_bringup.chain).

One chain run per scenario, shared by the assertions that read it (fixtures): nominal
tracking, with the monitor's process frozen for 0.3 s on the way (the ``nominal`` fixture of
tests/conftest.py, which test_layouts.py shares); determinism (a second run in another namespace,
disturbed only by malformed inputs that must be dropped); an unknown payload,
energy-weighted QP vs pinv on 4n-1, an actuator failure mid-cycle, and the executables where
``ros2 run`` looks.
"""

import numpy as np
import pytest
from conftest import CONFIG, REPO
from ros_support import exit_report

from redelta_bringup.chain import DEFAULT_LAYOUT
from redelta_core import load_robot
from redelta_core.motion.trajectory import load_task, plan_task

TASK = CONFIG / 'tasks' / 'pick_and_place.yaml'
DT = 1e-3
# the scenarios about control run in the default layout, two processes instead of four
# (test_layouts.py: every layout commands the same, bit for bit)
CONTROL = DEFAULT_LAYOUT


def plan_for(robot_name):
    robot = load_robot(CONFIG / 'robots' / f'{robot_name}.yaml')
    task = load_task(TASK)
    task.cycles = 1
    return robot, plan_task(robot, task)


def run_chain(tmp_path_factory, label, robot_name='4n-3', on_node=None, layout='processes',
              interface=None, **kw):
    """``interface``: a CommandInterface (redelta_nodes.command_interface) the chain and
    its monitor use (None: joint_command)."""
    from redelta_bringup.chain import ChainRun, chain_specs
    robot, plan = plan_for(robot_name)
    steps = int(np.ceil((plan.duration + 0.1) / DT))
    if interface is not None:
        kw.update(command_interface=interface.kind, controller_joints=interface.joints)
    specs = chain_specs(CONFIG, str(CONFIG / 'robots' / f'{robot_name}.yaml'), str(TASK),
                        cycles=1, start=plan.start, max_steps=steps, **kw)
    run = ChainRun(specs, robot.n, steps, tmp_path_factory.mktemp(label), on_node=on_node,
                   joint_names=robot.joint_names, layout=layout, interface=interface)
    run.robot, run.plan = robot, plan
    run.run(timeout=150.0)
    run.error = np.linalg.norm(run.pose - run.reference, axis=1)
    return run


def coverage(run):
    return np.mean(np.isfinite(run.error))


def lost_steps(run, steps=None):
    """{kind: steps without a (finite) sample} of pose, reference and command, among the
    first ``steps`` (all if None)."""
    return {k: np.flatnonzero(~np.all(np.isfinite(getattr(run, k)[:steps]), axis=1))
            for k in ('pose', 'reference', 'command')}


def check_clean(run):
    assert all(code == 0 for code in run.exit_codes.values()), exit_report(run)
    # Nothing of the start is lost to discovery: the plant waits for its pose and state
    # readers, the distributor for its command readers, the references are transient-local.
    # Later the monitor (in this process) loses samples only when the whole process is held
    # up for longer than the writers' history of 1000 samples lasts (test_frozen_monitor...).
    start = lost_steps(run, 100)
    assert all(len(v) == 0 for v in start.values()), start
    missing = lost_steps(run)
    assert coverage(run) > 0.9, {k: (len(v), v[:5], v[-5:]) for k, v in missing.items()}


def torques_within_limits(run):
    cmd = run.command[np.all(np.isfinite(run.command), axis=1)]
    applied = run.applied[np.all(np.isfinite(run.applied), axis=1)]
    limit = run.robot.torque_max
    return (cmd.shape[0] > 0.9 * run.steps and np.all(np.abs(cmd) <= limit + 1e-9)
            and np.all(np.abs(applied) <= limit + 1e-9))


class BadInputs:
    """Publishes every kind of malformed message, an unreachable goal and a bad parameter
    while the chain runs (once the plant passed step 200)."""

    def __init__(self):
        self.sent = False
        self.future = None

    def __call__(self, run, node):
        if self.sent or run.last_pose_step < 200:
            return
        from geometry_msgs.msg import PointStamped, WrenchStamped
        from rcl_interfaces.srv import SetParameters
        from rclpy.parameter import Parameter
        from sensor_msgs.msg import JointState
        from trajectory_msgs.msg import MultiDOFJointTrajectory
        from redelta_nodes import qos
        from redelta_nodes.conversions import fill_reference, make_reference
        names = list(run.robot.joint_names)
        pubs = {t: node.create_publisher(JointState, t, qos.CONTROL)
                for t in ('joint_command', 'joint_states')}
        for topic, pub in pubs.items():
            for msg in (JointState(name=names, position=[0.1] * 4, velocity=[0.0] * 4,
                                   effort=[float('nan')] * 4),
                        JointState(name=names[:3], position=[0.1] * 3, velocity=[0.0] * 3,
                                   effort=[1.0] * 3),
                        JointState(name=names[:3] + ['bogus'], position=[0.1] * 4,
                                   velocity=[0.0] * 4, effort=[1.0] * 4),
                        JointState(name=names, position=[0.1] * 4, velocity=[0.0] * 2,
                                   effort=[1.0] * 2)):
                pub.publish(msg)
        ref_pub = node.create_publisher(MultiDOFJointTrajectory, 'reference', qos.STREAM)
        bad_ref = fill_reference(make_reference(), 0, [0, 0, -0.8], [0, 0, 0], [0, 0, 0])
        bad_ref.points[0].transforms[0].translation.x = float('nan')
        ref_pub.publish(bad_ref)
        wrench_pub = node.create_publisher(WrenchStamped, 'wrench_feedforward', qos.STREAM)
        w = WrenchStamped()
        w.wrench.force.z = float('inf')
        wrench_pub.publish(w)
        ext_pub = node.create_publisher(WrenchStamped, 'external_wrench', qos.CONTROL)
        ext_pub.publish(w)
        goal_pub = node.create_publisher(PointStamped, 'goal', qos.EVENTS)
        goal = PointStamped()
        goal.header.frame_id = 'base'
        goal.point.z = -2.5
        goal_pub.publish(goal)
        # relative: the chain's namespace
        self.client = node.create_client(SetParameters, 'distributor/set_parameters')
        if self.client.wait_for_service(timeout_sec=5.0):
            req = SetParameters.Request(parameters=[
                Parameter('method', value='bogus').to_parameter_msg()])
            self.future = self.client.call_async(req)
        self.sent = True


class LookAtTheGraph:
    """Takes the topics and services of the graph once every node is up and stepping."""

    def __init__(self):
        self.graph = {}

    def __call__(self, run, node):
        if not self.graph and len(run.raw['pose']) > 100:
            self.graph['topics'] = [name for name, _ in node.get_topic_names_and_types()]
            self.graph['services'] = [name for name, _ in node.get_service_names_and_types()]


@pytest.fixture(scope='module')
def disturbed(tmp_path_factory):
    """The chain with ``-r __ns:=/line2`` on every node, fed every kind of malformed message
    on the way (BadInputs), the graph taken meanwhile."""
    bad, look = BadInputs(), LookAtTheGraph()

    def hook(run, node):
        bad(run, node)
        look(run, node)
    run = run_chain(tmp_path_factory, 'disturbed', on_node=hook, namespace='line2')
    run.bad, run.graph = bad, look.graph
    return run


def test_nominal_tracks_a_cycle(nominal):
    check_clean(nominal)
    err = nominal.error[np.isfinite(nominal.error)]
    assert np.max(err) < 1e-4, np.max(err)
    assert torques_within_limits(nominal)
    # the platform really did the cycle: it reached the far end of the traverse
    assert np.nanmax(nominal.pose[:, 0]) == pytest.approx(0.1525, abs=1e-4)


def test_lockstep_is_deterministic_and_bad_inputs_are_dropped(nominal, disturbed):
    check_clean(disturbed)
    both = np.all(np.isfinite(nominal.command) & np.isfinite(disturbed.command), axis=1)
    assert both.mean() > 0.9
    np.testing.assert_array_equal(nominal.command[both], disturbed.command[both])
    bad = disturbed.bad
    assert bad.sent
    assert bad.future is not None and bad.future.done()
    result = bad.future.result().results[0]
    assert not result.successful and 'method' in result.reason
    events = ' | '.join(f'{name}: {msg}' for name, msg in disturbed.diagnostic_log)
    for text in ('plant: dropped message on joint_command',
                 'distributor: dropped message on joint_states',
                 'distributor: dropped message on reference',
                 'distributor: dropped message on wrench_feedforward',
                 'kinematics: dropped message on reference',
                 'plant: dropped message on external_wrench',
                 'trajectory: goal rejected'):
        assert text in events, events
    logs = disturbed.logs()
    assert 'not reachable' in logs['trajectory']
    for name in ('plant', 'distributor', 'kinematics'):
        assert 'dropped a message on' in logs[name]


def test_ros2_control_commands_are_the_joint_command_ones(nominal, tmp_path_factory):
    """The chain over the ros2_control topics (Float64MultiArray on
    /effort_controller/commands, /joint_states), with the controller's joints in another
    order than the robot YAML's: the plant receives bit for bit the torques of the nominal
    run over joint_command, one command per step, and tracks the same."""
    from redelta_nodes.command_interface import CommandInterface
    robot = nominal.robot
    joints = [robot.joint_names[i] for i in (2, 0, 3, 1)]
    interface = CommandInterface.from_parameters(robot.joint_names, {
        'command_interface': 'ros2_control', 'controller_name': 'effort_controller',
        'controller_joints': joints})
    run = run_chain(tmp_path_factory, 'ros2_control', interface=interface)
    check_clean(run)
    assert len(run.series['command']) == run.steps + 1      # one per state, none re-sent
    both = np.all(np.isfinite(nominal.command) & np.isfinite(run.command), axis=1)
    assert both.mean() > 0.9
    np.testing.assert_array_equal(nominal.command[both], run.command[both])
    np.testing.assert_array_equal(nominal.pose[both], run.pose[both])
    err = run.error[np.isfinite(run.error)]
    assert np.max(err) < 1e-4, np.max(err)
    assert torques_within_limits(run)


def test_a_remapped_namespace_moves_the_whole_chain(nominal, disturbed):
    """The chain with ``-r __ns:=/line2`` on every node: its topics, services and diagnostics
    live under /line2, none under the default /delta, and it computes bit for bit what the
    default one does (the malformed inputs it was also fed are all dropped)."""
    run, graph = disturbed, disturbed.graph
    check_clean(run)
    assert run.namespace == 'line2'
    ours = [name for name in graph['topics'] + graph['services']
            if name.startswith('/delta/') or name.startswith('/line2/')]
    assert ours and all(name.startswith('/line2/') for name in ours), ours
    for topic in ('reference', 'wrench_feedforward', 'joint_command', 'joint_states',
                  'platform_pose'):
        assert f'/line2/{topic}' in graph['topics'], graph['topics']
    assert '/line2/plant/set_parameters' in graph['services']
    assert {name for name in run.diagnostics if name.endswith(('plant', 'distributor'))} == \
        {'line2/plant', 'line2/distributor'}
    both = np.all(np.isfinite(nominal.command) & np.isfinite(run.command), axis=1)
    assert both.mean() > 0.9
    np.testing.assert_array_equal(nominal.command[both], run.command[both])
    np.testing.assert_array_equal(nominal.pose[both], run.pose[both])


def test_unknown_payload_still_tracks(tmp_path_factory):
    run = run_chain(tmp_path_factory, 'payload', payload=0.5, layout=CONTROL)
    check_clean(run)
    err = run.error[np.isfinite(run.error)]
    assert 1e-4 < np.max(err) < 1e-3, np.max(err)   # visibly worse than nominal, < 1 mm
    assert torques_within_limits(run)


def copper_power(run):
    cmd = run.command[:run.steps]
    ok = np.all(np.isfinite(cmd), axis=1)
    return np.mean(run.robot.copper_loss(cmd[ok]))


def test_energy_weighted_qp_beats_pinv_on_4n1(tmp_path_factory):
    qp = run_chain(tmp_path_factory, 'qp_4n1', robot_name='4n-1', method='qp',
                   weighting='energy', layout=CONTROL)
    pinv = run_chain(tmp_path_factory, 'pinv_4n1', robot_name='4n-1', method='pinv',
                     layout=CONTROL)
    for run in (qp, pinv):
        check_clean(run)
        assert torques_within_limits(run)
    # the QP keeps the 10 N m motors inside their limits and tracks; min-norm torques
    # saturate them (the distributor says so) and the tracking suffers, still under 1 mm
    assert np.nanmax(qp.error) < 1e-4
    assert qp.diagnostics['delta/distributor']['values']['saturated_steps'] == '0'
    assert int(pinv.diagnostics['delta/distributor']['values']['saturated_steps']) > 0
    assert np.nanmax(pinv.error) < 1e-3
    # same motion, mean copper power over the cycle (= energy per cycle / cycle time)
    assert copper_power(qp) < 0.9 * copper_power(pinv), (copper_power(qp), copper_power(pinv))


class FreezeMonitor:
    """Stops the monitor's whole process (its DDS threads too) for ``seconds`` once the plant
    passed step 200, as a loaded machine may; a child process sends SIGSTOP and SIGCONT."""

    def __init__(self, seconds):
        self.seconds = seconds
        self.child = None

    def __call__(self, run, node):
        import os
        from redelta_bringup.processes import spawn
        if self.child is None and run.last_pose_step >= 200:
            pid = os.getpid()
            self.child = spawn(
                ['sh', '-c', f'kill -STOP {pid}; sleep {self.seconds}; kill -CONT {pid}'])


def test_frozen_monitor_loses_no_sample(nominal):
    """A recorder held up for 0.3 s (the chain runs on, up to ~400 steps) still gets every
    sample: the writers keep 1000.  With the former depth of 100 this lost 120-150 samples of
    reference and command, the pattern a loaded CI machine once showed."""
    freeze = nominal.freeze
    assert freeze.child is not None and freeze.child.wait(timeout=10.0) == 0
    assert all(code == 0 for code in nominal.exit_codes.values()), exit_report(nominal)
    lost = lost_steps(nominal)
    assert all(len(v) == 0 for v in lost.values()), lost
    assert np.max(nominal.error) < 1e-4


def test_actuator_failure_mid_cycle(tmp_path_factory):
    fail_time = 0.4
    run = run_chain(tmp_path_factory, 'failure', fail_actuator=0, fail_time=fail_time,
                    layout=CONTROL)
    check_clean(run)
    t = np.arange(run.steps + 1) * DT
    before = np.isfinite(run.error) & (t < fail_time)
    after = np.isfinite(run.error) & (t > fail_time + 0.15)
    assert np.max(run.error[before]) < 1e-4
    assert np.max(run.error[after]) < 1e-3, np.max(run.error[after])
    assert torques_within_limits(run)
    # detected and redistributed: the distributor commands 0 to actuator 0 afterwards
    late = np.all(np.isfinite(run.command), axis=1) & (t > fail_time + 0.05)
    assert np.all(run.command[late, 0] == 0.0)
    status = run.diagnostics['delta/distributor']['values']
    assert status['detected_failures'] == '[0]'
    assert 'actuator(s) [0] failed' in run.logs()['distributor']


@pytest.mark.parametrize('package, name', [('redelta_nodes', n) for n in
                                           ('trajectory', 'kinematics', 'distributor',
                                            'plant', 'visualizer', 'recorder', 'replay',
                                            'container')] + [('redelta_bringup', 'demo')])
def test_executables_where_ros2_run_looks(package, name):
    prefix = REPO / 'ros2_ws' / 'install' / package
    exe = prefix / 'lib' / package / name
    assert exe.is_file() and exe.stat().st_mode & 0o111
    assert (prefix / 'share' / 'ament_index' / 'resource_index' / 'packages' / package).is_file()
