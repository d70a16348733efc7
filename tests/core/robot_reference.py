"""Independent reference computations for the robot model tests.

Nothing here calls the robot's Jacobian or dynamics code: positions come from the conventions
of docs/model.md written out again, joint angles from inverse kinematics (itself checked against
forward kinematics and the loop-closure constraint), and velocities from finite differences.
"""

from pathlib import Path

import numpy as np

ROBOTS = Path(__file__).resolve().parents[2] / 'config' / 'robots'

ROBOT_FILES = sorted(ROBOTS.glob('*.yaml'))
ROBOT_IDS = [path.stem for path in ROBOT_FILES]

# Five-point central difference: error O(h^4).
_STENCIL = np.array([1.0, -8.0, 0.0, 8.0, -1.0]) / 12.0
_OFFSETS = np.array([-2.0, -1.0, 0.0, 1.0, 2.0])


def derivative(function, x0, step):
    """d/dx function(x) at x0 (scalar x), fourth-order central difference."""
    values = [function(x0 + k * step) for k in _OFFSETS]
    return sum(c * v for c, v in zip(_STENCIL, values)) / step


def random_points(robot, count, rng, margin=0.25):
    """``count`` reachable points, well inside the workspace (margin as Robot.reachable)."""
    points = np.empty((0, 3))
    while len(points) < count:
        candidates = rng.uniform([-0.45, -0.45, -1.15], [0.45, 0.45, -0.4], size=(4 * count, 3))
        points = np.vstack([points, candidates[robot.reachable(candidates, margin)]])
    return points[:count]


def elbows(robot, q):
    """B_i = R_z(a_i) (r_b + l1 cos q_i, 0, -l1 sin q_i), (n, 3), from docs/model.md."""
    radial = robot.base_radius + robot.upper_arm_length * np.cos(q)
    return np.stack([np.cos(robot.angles) * radial, np.sin(robot.angles) * radial,
                     -robot.upper_arm_length * np.sin(q)], axis=1)


def attachments(robot, p):
    """C_i = p + R_z(a_i) (r_p, 0, 0), (n, 3)."""
    offset = np.stack([np.cos(robot.angles), np.sin(robot.angles), np.zeros(robot.n)], axis=1)
    return p + robot.platform_radius[:, None] * offset


def upper_arm_centres(robot, q):
    """Centre of mass of each upper arm, r_c along the arm from its joint, (n, 3)."""
    radial = robot.base_radius + robot.upper_arm_com * np.cos(q)
    return np.stack([np.cos(robot.angles) * radial, np.sin(robot.angles) * radial,
                     -robot.upper_arm_com * np.sin(q)], axis=1)


def potential_energy(robot, p):
    """V = -g . sum(m x) over every body (J); the two rods of an arm have their centres at
    (B + C)/2 each."""
    q = robot.inverse_kinematics(p)
    b, c = elbows(robot, q), attachments(robot, p)
    weighted = (robot.platform_mass * p
                + np.sum(robot.upper_arm_mass[:, None] * upper_arm_centres(robot, q), axis=0)
                + np.sum(robot.elbow_mass[:, None] * b, axis=0)
                + np.sum(2.0 * robot.forearm_rod_mass[:, None] * 0.5 * (b + c), axis=0))
    return -float(robot.gravity @ weighted)


def kinetic_energy(robot, path, t, step=3e-4):
    """T (J) of every body at time t along the platform path p(t) (a function of t).

    Joint and elbow velocities are finite differences of inverse kinematics along the path.
    Upper arm: 1/2 I_c qdot^2; elbow: 1/2 m_e |Bdot|^2; each of the two rods:
    (m_r / 6)(|Bdot|^2 + |Cdot|^2 + Bdot . Cdot); platform: 1/2 m_p |pdot|^2.
    """
    qd = derivative(lambda s: robot.inverse_kinematics(path(s)), t, step)
    bd = derivative(lambda s: elbows(robot, robot.inverse_kinematics(path(s))), t, step)
    pd = derivative(path, t, step)
    rod = (robot.forearm_rod_mass / 6.0) * (np.sum(bd * bd, axis=1) + pd @ pd + bd @ pd)
    return float(0.5 * robot.platform_mass * pd @ pd
                 + np.sum(0.5 * robot.upper_arm_inertia * qd**2)
                 + np.sum(0.5 * robot.elbow_mass * np.sum(bd * bd, axis=1))
                 + np.sum(2.0 * rod))


def straight_path(p, v, a):
    """p(t) = p + v t + a t^2 / 2."""
    return lambda t: p + v * t + 0.5 * a * t * t
