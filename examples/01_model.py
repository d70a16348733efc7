"""01: the model of a redundant Delta robot (4n-3, four arms): joint angles of a platform
position, the Jacobian checked by a finite difference, forward kinematics back, and the
torques that hold a force.

    python examples/01_model.py [x y z]

Conventions (docs/model.md): base frame, z up, SI units; qdot = J pdot and F = J^T tau.
"""

import sys
from pathlib import Path

import numpy as np

from redelta_core import load_robot

ROBOT = Path(__file__).resolve().parents[1] / 'config' / 'robots' / '4n-3.yaml'


def main(argv):
    robot = load_robot(ROBOT)
    p = np.array([float(x) for x in argv] if argv else [0.05, -0.03, -0.8])   # m
    q = robot.inverse_kinematics(p)                         # (n,) rad, closed form per arm
    print(f'{robot.name}: {robot.n} arms; p = {p.tolist()} m -> q = '
          f'{np.round(np.degrees(q), 3).tolist()} deg')
    back = robot.forward_kinematics(q, full_output=True)
    print(f'forward kinematics back: |p - FK(q)| = {np.linalg.norm(back.position - p):.1e} m, '
          f'loop residual {back.rms_residual:.1e} m')
    J = robot.jacobian(p)                                   # (n, 3) rad/m
    step = 1e-6 * np.array([1.0, -2.0, 0.5])               # a small platform motion, m
    difference = (robot.inverse_kinematics(p + step) - robot.inverse_kinematics(p - step)) / 2
    print(f'J dp vs the joint motion it predicts: {np.max(np.abs(J @ step - difference)):.1e} '
          f'rad apart (of {np.max(np.abs(difference)):.1e} rad)')
    # pressing 50 N down on a part: the part pushes back on the platform with +50 N in z
    wrench = robot.task_wrench(p, np.zeros(3), np.zeros(3), external_force=[0.0, 0.0, 50.0])
    tau = np.linalg.pinv(J.T) @ wrench                      # the least-squares split
    print(f'pressing 50 N down at rest: W = {np.round(wrench, 3).tolist()} N, tau = '
          f'{np.round(tau, 3).tolist()} N m, |J^T tau - W| = '
          f'{np.linalg.norm(J.T @ tau - wrench):.1e} N (examples/03 splits it better)')


if __name__ == '__main__':
    main(sys.argv[1:])
