"""Record a lockstep run with the recorder, replay its reference into a fresh kinematics +
distributor + plant chain (no trajectory node): the joint commands are identical.

Both runs are recorded by the recorder (lossless, started before the plant); the commands are
taken from the bags by stamp, and the recorded run's bag is checked against what the ChainRun
monitor of the chain saw.
"""

import numpy as np
import pytest
import rclpy
from rclpy.serialization import deserialize_message
from rosbags.rosbag2 import Reader
from geometry_msgs.msg import PoseStamped
from sensor_msgs.msg import JointState

from redelta_bringup.chain import ChainRun, NodeSpec, chain_specs, wait_for_a_recorder
from redelta_core import load_robot
from ros_support import REPO, NodeProcess, spin_until

CONFIG = REPO / 'config'
ROBOT = CONFIG / 'robots' / '4n-3.yaml'
TASK = CONFIG / 'tasks' / 'pick_and_place.yaml'
STEPS = 600          # 0.6 s of simulated time at 1 kHz
NS = 1_000_000_000


def node_process(spec, tmp_path, label):
    """A ChainRun NodeSpec started as a tests/ros_support NodeProcess."""
    ros_args = spec.command()[2:]          # after '<exe> --ros-args'
    return NodeProcess(spec.package, spec.executable, ros_args=ros_args, log_dir=tmp_path,
                       label=label).start()


@pytest.fixture
def rclpy_context():
    rclpy.init()
    yield
    rclpy.try_shutdown()


def recorded_run(tmp_path, label, upstream, plant, n):
    """Start the recorder and ``upstream`` specs, wait until the recorder subscribed to
    reference and joint_command (nothing moves before the plant publishes /clock), then run
    the plant for STEPS steps with ChainRun; stop everything.  Returns (ChainRun, bag path)."""
    bag = tmp_path / f'{label}_bag'
    recorder = NodeSpec('recorder', CONFIG / 'nodes' / 'recorder.yaml',
                        {'output': str(bag), 'use_sim_time': True, 'discovery_period': 0.1})
    logs = tmp_path / label
    logs.mkdir()
    waiting = [node_process(recorder, logs, 'recorder')]
    try:
        for spec in upstream:
            waiting.append(node_process(spec, logs, spec.executable))
        probe = rclpy.create_node('probe')
        try:
            spin_until(probe, lambda: all(f'recording /delta/{t} ' in waiting[0].output()
                                          for t in ('reference', 'joint_command')),
                       30.0, 'recorder subscribed to reference and joint_command', waiting)
        finally:
            probe.destroy_node()
        # the plant starts only once the recorder reads its joint_states and platform_pose
        # too (discovery of the plant may take longer than the run on a loaded machine)
        plant, = wait_for_a_recorder([plant])
        run = ChainRun([plant], n, STEPS, logs).run(timeout=120)
    finally:
        codes = {p.label: p.stop() for p in reversed(waiting)}
    assert codes['recorder'] == 0, waiting[0].output()
    assert all(code == 0 for code in codes.values()), codes
    return run, bag


def commands_by_step(bag, n):
    """joint_command efforts of the bag, row k = the command stamped at step k; every step
    must have one."""
    commands = np.full((STEPS, n), np.nan)
    with Reader(bag) as reader:
        connections = [c for c in reader.connections if c.topic == '/delta/joint_command']
        assert connections, f'{bag}: no /delta/joint_command'   # () would read every topic
        for _, _, data in reader.messages(connections):
            msg = deserialize_message(bytes(data), JointState)
            k = (msg.header.stamp.sec * NS + msg.header.stamp.nanosec) // 1_000_000
            if k < STEPS:
                # the plant re-sends its state while it waits, and the distributor its
                # command: a repeat must be the same command
                if not np.all(np.isnan(commands[k])):
                    np.testing.assert_array_equal(commands[k], msg.effort, f'step {k}')
                commands[k] = msg.effort
    missing = np.flatnonzero(~np.all(np.isfinite(commands), axis=1))
    assert missing.size == 0, f'{bag}: no joint_command at steps {missing}'
    return commands


def poses_by_step(bag):
    """{step: (x, y, z)} of the bag's platform_pose messages."""
    poses = {}
    with Reader(bag) as reader:
        connections = [c for c in reader.connections if c.topic == '/delta/platform_pose']
        assert connections, f'{bag}: no /delta/platform_pose'   # () would read every topic
        for _, _, data in reader.messages(connections):
            msg = deserialize_message(bytes(data), PoseStamped)
            k = (msg.header.stamp.sec * NS + msg.header.stamp.nanosec) // 1_000_000
            p = msg.pose.position
            poses[k] = (p.x, p.y, p.z)
    return poses


def test_replayed_reference_reproduces_joint_commands(tmp_path, rclpy_context):
    robot = load_robot(ROBOT)
    specs = {s.executable: s for s in chain_specs(CONFIG, str(ROBOT), str(TASK), cycles=1)}
    # 1. the recorded lockstep run
    first, bag = recorded_run(tmp_path, 'recorded', [specs[name] for name in (
        'trajectory', 'kinematics', 'distributor')], specs['plant'], robot.n)
    with Reader(bag) as reader:
        assert {'/delta/reference', '/delta/joint_command', '/clock'} <= \
            {c.topic for c in reader.connections}
    recorded = commands_by_step(bag, robot.n)
    # the monitor of ChainRun (which may drop samples under load) agrees where it has them
    seen = np.all(np.isfinite(first.command[:STEPS]), axis=1)
    np.testing.assert_array_equal(first.command[:STEPS][seen], recorded[seen])

    # 2. a fresh chain without the trajectory node: replay feeds the recorded reference
    replay = NodeSpec('replay', CONFIG / 'nodes' / 'replay.yaml',
                      {'bag': str(bag), 'use_sim_time': True, 'topics': ['/delta/reference'],
                       'exit_at_end': False})
    upstream = [replay, specs['kinematics'], specs['distributor']]
    _, bag2 = recorded_run(tmp_path, 'replayed', upstream, specs['plant'], robot.n)
    replayed = commands_by_step(bag2, robot.n)
    # bit-identical torques at every step (not approximately equal)
    np.testing.assert_array_equal(replayed, recorded)
    # the platform moved the same way, bit for bit, at every step
    poses, poses2 = poses_by_step(bag), poses_by_step(bag2)
    assert set(range(STEPS)) <= set(poses) and set(range(STEPS)) <= set(poses2)
    assert all(poses[k] == poses2[k] for k in range(STEPS))
