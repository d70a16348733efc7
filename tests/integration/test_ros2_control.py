"""The real-time chain over the ros2_control topics (redelta_nodes.command_interface): the
distributor commands std_msgs/Float64MultiArray on /effort_controller/commands in the order
of the controller's joints (not the robot YAML's), reads /joint_states by name; the plant
stands in for the controller manager and the trajectory waits for a command on that topic
before it plays the task.  (Lockstep over ros2_control: test_chain.py, bit for bit the
joint_command run.)"""

import time

import numpy as np
import pytest
from conftest import CONFIG
from ros_support import (REAL_TIME_OVERRIDES, REAL_TIME_RATE, exit_report, latest_series,
                         resume_a_fault_hold)

from redelta_core import load_robot
from redelta_core.motion.trajectory import load_task, plan_task

pytestmark = pytest.mark.real_time

ROBOT_PATH = CONFIG / 'robots' / '4n-3.yaml'
TASK = CONFIG / 'tasks' / 'pick_and_place.yaml'
SECONDS = 6.0


def test_real_time_chain_over_ros2_control(tmp_path):
    from redelta_bringup.chain import ChainRun, chain_specs
    from redelta_nodes.command_interface import CommandInterface
    robot = load_robot(ROBOT_PATH)
    task = load_task(TASK)
    plan = plan_task(robot, task)
    joints = [robot.joint_names[i] for i in (3, 1, 0, 2)]
    interface = CommandInterface.from_parameters(robot.joint_names, {
        'command_interface': 'ros2_control', 'controller_name': 'effort_controller',
        'controller_joints': joints})
    rate = REAL_TIME_RATE
    steps = int(SECONDS * rate)
    specs = chain_specs(CONFIG, str(ROBOT_PATH), str(TASK), cycles=20, start=plan.start,
                        lockstep=False, rate=rate, extra=REAL_TIME_OVERRIDES,
                        command_interface='ros2_control', controller_joints=joints)
    # a machine stall can make the trajectory hold on its own: resumed, as a user would
    run = ChainRun(specs, robot.n, steps, tmp_path / 'logs', rate=rate, lockstep=False,
                   joint_names=robot.joint_names, interface=interface,
                   on_node=lambda run, node: resume_a_fault_hold(run, node, time.monotonic()))
    run.run(timeout=120.0)
    assert all(code == 0 for code in run.exit_codes.values()), exit_report(run)
    for name, log in run.logs().items():
        assert 'Traceback' not in log, (name, log[-3000:])
    assert 'starting from the measured pose' in run.logs()['trajectory']
    # the platform moved along the task, tracking the references it was given
    pose_t = np.array([s for s, _ in run.series['pose']]) * 1e-9
    poses = np.array([v for _, v in run.series['pose']])
    ref_t, ref_p = latest_series(run, 'reference')
    assert np.ptp(poses[:, 0]) > 0.05, 'the platform did not move along the task'
    late = pose_t > pose_t[0] + 1.0
    expected = np.stack([np.interp(pose_t[late], ref_t, ref_p[:, i]) for i in range(3)], 1)
    error = np.linalg.norm(poses[late] - expected, axis=1)
    # Wall-clock control on a shared machine: a stalled process holds a command for tens of
    # ms now and then (0.94 and 5.2 mm seen under load), so the median carries the tracking
    # claim and the worst sample is bounded by the trajectory's following-error limit (past
    # it the trajectory would have held the platform)
    limit = REAL_TIME_OVERRIDES['trajectory']['following_error_limit']
    assert np.median(error) < 5e-4 and np.max(error) < limit, (
        np.median(error), np.max(error), run.diagnostics.get('delta/plant'))
    # commands in the controller's order, every one within the limits; the plant counted
    # the latency of the first command after each state
    commands = np.array([v for _, v in run.series['command']])
    assert commands.shape[0] > 0.5 * late.sum()
    assert np.all(np.abs(commands) <= robot.torque_max + 1e-9)
    plant = run.diagnostics['delta/plant']['values']
    assert int(plant['command_latency_samples']) > 0.5 * late.sum(), plant
    assert float(plant['max_applied_ratio']) <= 1.0 + 1e-12
