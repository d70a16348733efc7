"""01: how much force each robot can push in every direction at once, at one pose.

    python examples/01_force_capability.py [x y z]

The exact force capability is the zonotope Z(p) = {J^T tau : tau_min <= tau <= tau_max}
(docs/model.md); the isotropic force is the radius of the largest ball around zero inside it.
"""

import sys
from pathlib import Path

import numpy as np

from redelta_core import isotropic_force, load_robot

ROBOTS = Path(__file__).resolve().parents[1] / 'config' / 'robots'


def main(argv):
    p = np.array([float(x) for x in argv] if argv else [0.0, 0.0, -0.775])
    print(f'isotropic force at p = {p.tolist()} m (the largest force in every direction)')
    for name in ('3n', '4n-3', '6n-4'):
        robot = load_robot(ROBOTS / f'{name}.yaml')
        print(f'  {name:5s} {robot.n} arms: {float(isotropic_force(robot, p)):8.1f} N')


if __name__ == '__main__':
    main(sys.argv[1:])
