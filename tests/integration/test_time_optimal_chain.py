"""The chain plays the time-optimal pick-and-place cycle (config/tasks/
pick_and_place_time_optimal.yaml): the trajectory node computes it at its start for its
robot, and the distributor tracks it on the plant within every torque limit, using the
motors to their limits."""

import numpy as np
from conftest import CONFIG
from ros_support import exit_report

from redelta_core import load_robot
from redelta_core.motion.trajectory import load_task, plan_task, prepare_task

TASK = CONFIG / 'tasks' / 'pick_and_place_time_optimal.yaml'
ROBOT_PATH = CONFIG / 'robots' / '4n-3.yaml'
DT = 1e-3


def test_the_chain_plays_the_time_optimal_cycle(tmp_path):
    from redelta_bringup.chain import ChainRun, chain_specs
    from redelta_bringup.demo import trajectory_limits
    robot = load_robot(ROBOT_PATH)
    task = load_task(TASK)
    task.cycles = 1
    task = prepare_task(robot, task)
    plan = plan_task(robot, task, limits=trajectory_limits(CONFIG))
    cycle = plan.cycle_ends[0]
    assert cycle == sum(m.duration for m in task.motions)
    steps = int(np.ceil((plan.duration + 0.1) / DT))
    specs = chain_specs(CONFIG, str(ROBOT_PATH), str(TASK), cycles=1, start=plan.start,
                        max_steps=steps)
    run = ChainRun(specs, robot.n, steps, tmp_path, joint_names=robot.joint_names)
    run.run(timeout=150.0)
    assert all(code == 0 for code in run.exit_codes.values()), exit_report(run)
    assert 'time-optimal cycle on 4n-3' in run.logs()['trajectory']
    # the node played the cycle computed here (the same computation, deterministic)
    t = np.arange(steps + 1) * DT
    expected, _, _ = plan.sample_many(t)
    have = np.all(np.isfinite(run.reference), axis=1)
    assert have.mean() > 0.9
    np.testing.assert_allclose(run.reference[have], expected[have], atol=1e-9)
    error = np.linalg.norm(run.pose - run.reference, axis=1)
    assert np.nanmax(error) < 1e-3, np.nanmax(error)          # tracked within 1 mm
    commands = run.command[np.all(np.isfinite(run.command), axis=1)]
    assert commands.shape[0] > 0.9 * steps
    assert np.all(commands <= robot.torque_max + 1e-9)
    assert np.all(commands >= robot.torque_min - 1e-9)
    applied = run.applied[np.all(np.isfinite(run.applied), axis=1)]
    assert np.all(np.abs(applied) <= robot.torque_max + 1e-9)
    # the motors are used: some motor above 85 % of its limit
    assert np.max(robot.torque_ratio(commands)) >= 0.85
