# Copyright 2026 The redelta authors
# SPDX-License-Identifier: Apache-2.0
"""The assembled linkage at a platform state: every joint of the MJCF model (mjcf.py) from the
platform position p (3,) m and velocity v (3,) m/s, base frame.

Per arm i (arm frame R_z(a_i): x radial, y tangent, z up): q_i = IK(p), qdot = J(p) v.  The
upper arm's frame is the arm frame turned by q_i about y.  Each rod runs from
``S = B_i + R_z(a_i) (0, +-w/2, 0)`` to ``E = p + R_z(a_i) (r_p, +-w/2, 0)``; its ball joint
turns the rod's +z axis onto ``E - S`` by the smallest rotation (no spin about the rod's own
axis), and its angular velocity is ``omega = s x (Edot - Sdot) / |s|^2`` with ``s = E - S``,
``Sdot = Bdot`` (the offset lies on the hinge axis) and ``Edot = v`` (the platform
translates).  MuJoCo's ball joint takes the rotation relative to its parent (the upper arm)
as a quaternion (w, x, y, z) and the relative angular velocity in the rod's own frame.
Pure numpy.
"""

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Assembly:
    """q (n,) rad, qdot (n,) rad/s; per rod (2n, in the order arm 0 side a, arm 0 side b, ...):
    quaternion (2n, 4) of the ball joint, angular velocity (2n, 3) rad/s of the rod relative
    to its upper arm in the rod's frame, its start S (2n, 3) and end E (2n, 3), m, base
    frame.
    """

    q: np.ndarray
    qdot: np.ndarray
    rod_quaternion: np.ndarray
    rod_angular_velocity: np.ndarray
    rod_start: np.ndarray
    rod_end: np.ndarray


SIDES = (1.0, -1.0)


def rotation_z(angle):
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rotation_y(angle):
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def quaternion_from_z(direction):
    """Unit quaternion (w, x, y, z) of the smallest rotation taking +z onto ``direction``."""
    d = np.asarray(direction, dtype=float)
    d = d / np.linalg.norm(d)
    dot = float(d[2])
    if dot < -1.0 + 1e-15:
        return np.array([0.0, 1.0, 0.0, 0.0])
    q = np.array([1.0 + dot, -d[1], d[0], 0.0])      # (1 + z.d, z x d)
    return q / np.linalg.norm(q)


def quaternion_matrix(quat):
    w, x, y, z = quat
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def assemble(robot, position, velocity, width):
    """:class:`Assembly` of ``robot`` at platform ``position`` (3,) m, ``velocity`` (3,) m/s,
    rods ``width`` m apart (scalar or (n,)).  Raises UnreachableError naming the arm.
    """
    p = np.asarray(position, dtype=float)
    v = np.asarray(velocity, dtype=float)
    q = robot.inverse_kinematics(p)
    qdot = robot.jacobian(p) @ v
    halves = 0.5 * np.broadcast_to(np.asarray(width, dtype=float), (robot.n,))
    quats, omegas, starts, ends = [], [], [], []
    for i in range(robot.n):
        half = float(halves[i])
        arm = rotation_z(float(robot.angles[i]))
        upper = arm @ rotation_y(float(q[i]))              # the upper arm's frame
        l1 = float(robot.upper_arm_length[i])
        base = arm @ np.array([float(robot.base_radius[i]), 0.0, 0.0])
        elbow = base + upper @ np.array([l1, 0.0, 0.0])
        hinge_axis = arm @ np.array([0.0, 1.0, 0.0])
        elbow_velocity = np.cross(qdot[i] * hinge_axis, elbow - base)
        for sign in SIDES:
            start = elbow + arm @ np.array([0.0, sign * half, 0.0])
            end = p + arm @ np.array([float(robot.platform_radius[i]), sign * half, 0.0])
            s = end - start
            quat = quaternion_from_z(upper.T @ s)
            omega = np.cross(s, v - elbow_velocity) / float(s @ s)
            rod = upper @ quaternion_matrix(quat)           # the rod's frame, base axes
            quats.append(quat)
            omegas.append(rod.T @ (omega - qdot[i] * hinge_axis))
            starts.append(start)
            ends.append(end)
    return Assembly(q, qdot, np.array(quats), np.array(omegas), np.array(starts),
                    np.array(ends))


__all__ = ['Assembly', 'assemble', 'quaternion_from_z', 'quaternion_matrix', 'rotation_y',
           'rotation_z']
