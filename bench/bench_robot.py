"""Robot model throughput: vectorised batches vs one call per point, side by side.

Figures: points per second for inverse kinematics, Jacobian, task wrench and forward
dynamics on a batch of workspace points, the same on single-point calls (what a control loop
does), and their ratio; median over repeats.
"""

import statistics
import time
from pathlib import Path

import numpy as np

from redelta_core import load_robot

ROBOTS = Path(__file__).resolve().parents[1] / 'config' / 'robots'


def _median_seconds(function, repeats):
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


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
        results[name] = entry
    return results
