"""03: split one platform wrench over four unequal motors (4n-1: 100, 10, 100, 10 N m): the
energy-optimal QP meets it within every limit; the pseudo-inverse overloads the small
motors, is clipped to their limits (saturated) and misses the wrench.

    python examples/03_torque_distribution.py
"""

from pathlib import Path

import numpy as np

from redelta_core import TorqueDistributor, load_robot

ROBOT = Path(__file__).resolve().parents[1] / 'config' / 'robots' / '4n-1.yaml'


def main():
    robot = load_robot(ROBOT)                      # four arms: 100, 10, 100, 10 N m motors
    p = np.array([0.05, 0.02, -0.80])               # m, base frame
    wrench = robot.gravity_wrench(p) + np.array([40.0, -25.0, 60.0])   # N
    for method in ('qp', 'pinv'):
        result = TorqueDistributor(robot, method=method).solve(p, wrench)
        achieved = robot.jacobian(p).T @ result.tau
        print(f'{method:4s} tau = {np.round(result.tau, 2).tolist()} N m, copper loss '
              f'{result.copper_loss:7.2f} W, |J^T tau - W| = '
              f'{np.linalg.norm(achieved - wrench):.1e} N ({result.status.value})')


if __name__ == '__main__':
    main()
