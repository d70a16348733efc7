"""Robot model throughput: vectorised batches vs one call per point, side by side.

Figures: points per second for inverse kinematics, Jacobian, task wrench and forward
dynamics on a batch of workspace points, the same on single-point calls (what a control loop
does), and their ratio; median over repeats.  For every single-point method (and the plant's
RK4 step) also the old vectorised route (the batch path called with a (1, 3) array) against
the scalar single-point path (compiled kernels, redelta_core.point_kernels), in the same
run, and old / new; and what the nodes call per step: the plant's measurement and step, the
distributor's state estimate.
"""

import statistics
import time
from pathlib import Path

import numpy as np

from redelta_core import load_robot
from redelta_core.control import StateEstimator
from redelta_core.simulation import PlantSimulator

ROBOTS = Path(__file__).resolve().parents[1] / 'config' / 'robots'


def _median_seconds(function, repeats):
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def _per_call_us(call, arguments, repeats=5):
    """Median over ``repeats`` of the mean time (us) of call(*a) over the argument tuples."""
    def loop():
        for args in arguments:
            call(*args)
    return 1e6 * _median_seconds(loop, repeats) / len(arguments)


def _vectorised_step(sim, tau):
    """PlantSimulator.step as it was before the scalar path: RK4 on the batch forward dynamics
    with (1, 3) rows (frictionless plant, so no qdot is needed)."""
    robot, dt, p, v = sim.robot, sim.dt, sim.position, sim.velocity
    applied, _ = sim.limit(tau)

    def acceleration(p, v):
        return robot.forward_dynamics(p[None, :], v[None, :], applied[None, :])[0]

    k1v = acceleration(p, v)
    k2p = v + 0.5 * dt * k1v
    k2v = acceleration(p + 0.5 * dt * v, k2p)
    k3p = v + 0.5 * dt * k2v
    k3v = acceleration(p + 0.5 * dt * k2p, k3p)
    k4p = v + dt * k3v
    k4v = acceleration(p + dt * k3p, k4p)
    sim.position = p + dt / 6.0 * (v + 2.0 * k2p + 2.0 * k3p + k4p)
    sim.velocity = v + dt / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v)
    sim.steps += 1
    return applied


def _old_vs_new(robot, points, velocities, accelerations, tau):
    """Single-point us per call: old route ((1, 3) batch call) vs the scalar path."""
    rows = [(p[None, :], v[None, :], a[None, :], t[None, :])
            for p, v, a, t in zip(points, velocities, accelerations, tau)]
    singles = list(zip(points, velocities, accelerations, tau))
    calls = {
        'inverse_kinematics': lambda p, v, a, t: robot.inverse_kinematics(p),
        'jacobian': lambda p, v, a, t: robot.jacobian(p),
        'joint_velocities': lambda p, v, a, t: robot.joint_velocities(p, v),
        'joint_accelerations': lambda p, v, a, t: robot.joint_accelerations(p, v, a),
        'mass_matrix': lambda p, v, a, t: robot.mass_matrix(p),
        'gravity_wrench': lambda p, v, a, t: robot.gravity_wrench(p),
        'task_wrench': lambda p, v, a, t: robot.task_wrench(p, v, a),
        'forward_dynamics': lambda p, v, a, t: robot.forward_dynamics(p, v, t),
    }
    figures = {}
    for label, call in calls.items():
        old = _per_call_us(call, rows)
        new = _per_call_us(call, singles)
        figures[label] = {'old_vectorised_us': old, 'new_scalar_us': new,
                          'old_over_new_ratio': old / new}
    figures['point_dynamics'] = {
        'new_scalar_us': _per_call_us(lambda p, v, a, t: robot.point_dynamics(p, v), singles)}
    # The plant: hold the platform against gravity so that it stays in the workspace.
    start = points[0]
    hold = np.linalg.pinv(robot.jacobian(start).T) @ robot.gravity_wrench(start)
    steps = [(hold,)] * 200

    def step_us(step):
        sim = PlantSimulator(robot, 1e-3, start)
        return _per_call_us(lambda t: step(sim, t), steps)
    old = step_us(_vectorised_step)
    new = step_us(PlantSimulator.step)
    figures['plant_step'] = {'old_vectorised_us': old, 'new_scalar_us': new,
                             'old_over_new_ratio': old / new}

    def measure_and_step(sim, t):
        sim.measure()
        return sim.step(t)
    # what the plant node does per step: the sensors of the state, then the step
    figures['plant_measure_and_step'] = {'new_scalar_us': step_us(measure_and_step)}
    # what the distributor does per state: FK warm-started from the previous state, v, J and
    # M(p), along a path of 0.1 mm steps (1 kHz at 0.1 m/s), as the states of a loop come
    path = start + 1e-4 * np.arange(len(points))[:, None] * np.array([0.6, -0.48, 0.64])
    path = path[robot.reachable(path)]
    estimator = StateEstimator(robot)
    states = [(robot.inverse_kinematics(p), robot.joint_velocities(p, v))
              for p, v in zip(path, velocities)]
    estimator.estimate(*states[0])
    figures['state_estimate'] = {
        'new_scalar_us': _per_call_us(lambda q, qd: estimator.estimate(q, qd), states)}
    return figures


def run(output_dir):
    rng = np.random.default_rng(0)
    results = {}
    for name in ('3n', '4n-3', '6n-4'):
        robot = load_robot(ROBOTS / f'{name}.yaml')
        grid = robot.workspace_grid(spacing=0.03, margin=0.1)
        points = grid[rng.choice(len(grid), size=min(20000, len(grid)), replace=False)]
        velocities = rng.normal(size=points.shape)
        accelerations = rng.normal(size=points.shape) * 10.0
        tau = np.zeros((len(points), robot.n))
        single = points[:500]
        entry = {'batch_points': len(points), 'single_points': len(single)}
        calls = {
            'inverse_kinematics': (lambda p, v, a, t: robot.inverse_kinematics(p)),
            'jacobian': (lambda p, v, a, t: robot.jacobian(p)),
            'task_wrench': (lambda p, v, a, t: robot.task_wrench(p, v, a)),
            'forward_dynamics': (lambda p, v, a, t: robot.forward_dynamics(p, v, t)),
        }
        for label, call in calls.items():
            batch = _median_seconds(lambda: call(points, velocities, accelerations, tau), 5)

            def per_point():
                for k in range(len(single)):
                    call(single[k], velocities[k], accelerations[k], tau[k])
            looped = _median_seconds(per_point, 3)
            batch_rate = len(points) / batch
            single_rate = len(single) / looped
            entry[label] = {
                'batch_points_per_s': batch_rate,
                'single_call_us': 1e6 * looped / len(single),
                'batch_over_single_ratio': batch_rate / single_rate,
            }
        count = len(single)
        entry['single_point_old_vs_new'] = _old_vs_new(
            robot, single, velocities[:count], accelerations[:count],
            rng.normal(size=(count, robot.n)) * 10.0)
        results[name] = entry
    return results
