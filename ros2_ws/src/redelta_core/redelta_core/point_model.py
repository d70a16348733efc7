# Copyright 2026 The redelta authors
# SPDX-License-Identifier: Apache-2.0
"""The single-point fast path of the model: the kinematics and dynamics of ONE platform
state in Python floats, one loop over the arms.

The control loop calls the model with one point, where per-call numpy overhead (about 80
tiny operations on (1, n) arrays) dominates.  These are the single-point twins of the
batch path (:mod:`redelta_core.kinematics`, :mod:`redelta_core.dynamics`): the same
equations, equal bit for bit; tests compare them row by row.
"""

from dataclasses import dataclass, field
from math import copysign, cos, inf, sin, sqrt
from typing import Optional, Tuple

import numpy as np
from numpy.typing import ArrayLike

from .errors import UnreachableError
from .linalg3 import solve3
from .model_constants import RobotParameters
from .shapes import float_vector, optional_force


@dataclass(frozen=True)
class PointDynamics:
    """Everything the control loop and the plant need at ONE platform state (p, v), from one
    evaluation (:meth:`Robot.point_dynamics`).  Base frame, SI units.

    q: (n,) joint angles, rad.  joint_velocities: (n,) qdot = J v, rad/s.  jacobian: (n, 3) J,
    rad/m.  mass: (3, 3) M(p), kg.  bias: (3,) h(p, v), N (Coriolis/centrifugal and gravity),
    so that the task wrench is W = M a + h - F_ext and the forward dynamics is
    pddot = M^-1 (J^T tau + F_ext - h).  ``terms`` holds the same J, M and h as Python floats
    (J rows, the upper triangle m00 m01 m02 m11 m12 m22, h) for :meth:`wrench` and
    :meth:`acceleration`.
    """

    q: np.ndarray
    joint_velocities: np.ndarray
    jacobian: np.ndarray
    mass: np.ndarray
    bias: np.ndarray
    terms: tuple = field(repr=False, compare=False)

    def wrench(self, accelerations: ArrayLike,
               external_force: Optional[ArrayLike] = None) -> np.ndarray:
        """Task wrench W = M a + h - F_ext, N (3,).  accelerations (3,) m/s^2, external_force
        (3,) N or None.
        """
        _, mass, bias = self.terms
        return point_wrench(mass, bias, float_vector(accelerations, 3, 'accelerations'),
                            optional_force(external_force))

    def acceleration(self, tau: ArrayLike,
                     external_force: Optional[ArrayLike] = None) -> np.ndarray:
        """Forward dynamics pddot = M^-1 (J^T tau + F_ext - h), m/s^2 (3,).  tau (n,) N m at the
        joints, external_force (3,) N or None.
        """
        rows, mass, bias = self.terms
        return point_acceleration(rows, mass, bias, float_vector(tau, len(rows), 'tau'),
                                  optional_force(external_force))


def point_wrench(mass, bias, acceleration, force):
    """W = M a + h - F_ext (3,) N from floats: M upper triangle (kg), h (N), a (m/s^2),
    F_ext (N) or None.
    """
    m00, m01, m02, m11, m12, m22 = mass
    h0, h1, h2 = bias
    ax, ay, az = acceleration
    w0 = m00 * ax + m01 * ay + m02 * az + h0
    w1 = m01 * ax + m11 * ay + m12 * az + h1
    w2 = m02 * ax + m12 * ay + m22 * az + h2
    if force is not None:
        w0, w1, w2 = w0 - force[0], w1 - force[1], w2 - force[2]
    return np.array([w0, w1, w2])


def point_acceleration(rows, mass, bias, tau, force):
    """pddot = M^-1 (J^T tau + F_ext - h) (3,) m/s^2 from floats: J rows (rad/m), M upper
    triangle (kg), h (N), tau (N m), F_ext (N) or None.
    """
    h0, h1, h2 = bias
    f0, f1, f2 = -h0, -h1, -h2
    for (jx, jy, jz), torque in zip(rows, tau):
        f0 += jx * torque
        f1 += jy * torque
        f2 += jz * torque
    if force is not None:
        f0, f1, f2 = f0 + force[0], f1 + force[1], f2 + force[2]
    return solve3(mass, (f0, f1, f2))


def symmetric(upper):
    """(3, 3) array from the upper triangle (m00, m01, m02, m11, m12, m22)."""
    m00, m01, m02, m11, m12, m22 = upper
    return np.array([[m00, m01, m02], [m01, m11, m12], [m02, m12, m22]])


class PointModelMixin(RobotParameters):
    """The single-point methods of :class:`redelta_core.Robot`."""

    def jacobian_and_mass(self, point: ArrayLike) -> Tuple[np.ndarray, np.ndarray]:
        """J (n, 3) rad/m and M(p) (3, 3) kg at ONE platform position (3,) m from one
        evaluation of the arms: what the control loop needs at its estimated position, equal
        to :meth:`jacobian` and :meth:`mass_matrix` bit for bit.  Raises UnreachableError.
        """
        arms = self._point_arms(float_vector(point, 3, 'point', as_list=False))
        return np.array([arm[1:4] for arm in arms]), symmetric(self._point_mass(arms))

    def point_dynamics(self, point: ArrayLike, velocity: ArrayLike) -> PointDynamics:
        """q, qdot, J, M(p) and h(p, v) at ONE platform state from one evaluation, as a
        :class:`PointDynamics`.  point (3,) m, velocity (3,) m/s, base frame.

        W = M a + h - F_ext (:meth:`PointDynamics.wrench`) and pddot = M^-1 (J^T tau + F_ext
        - h) (:meth:`PointDynamics.acceleration`) equal :meth:`task_wrench` and
        :meth:`forward_dynamics`.  Raises UnreachableError naming the arm, ValueError for
        other shapes.
        """
        return self._point_dynamics(float_vector(point, 3, 'point', as_list=False),
                                    float_vector(velocity, 3, 'velocity'))

    def _point_dynamics(self, point, velocity):
        """:meth:`point_dynamics` for a (3,) float array and 3 floats."""
        arms, rates, mass, bias = self._point_terms(point, velocity)
        rows = [arm[1:4] for arm in arms]
        return PointDynamics(
            q=np.array([arm[0] for arm in arms]),
            joint_velocities=np.array([rate[0] for rate in rates]),
            jacobian=np.array(rows), mass=symmetric(mass), bias=np.array(bias),
            terms=(rows, mass, bias))

    def _point_angles(self, point):
        """Joint angles q at one point ((3,) float array) as :meth:`_closure` and
        :meth:`_solve_ik` compute them, bit for bit: (z, an iterator of (ex, ey) per arm, the
        list of q per arm).

        Raises UnreachableError naming the first arm that cannot reach the point (NaN
        included), as the batch path does.
        """
        x, y, z = point.tolist()
        closures = []
        for arm, (cos_a, sin_a, radial_offset, closure_constant, half_inverse_l1,
                  _) in enumerate(self.constants.point_geometry):
            ex = cos_a * x + sin_a * y + radial_offset
            ey = cos_a * y - sin_a * x
            ex2z2 = ex * ex + z * z
            big_k = (ex2z2 + ey * ey + closure_constant) * half_inverse_l1
            discriminant = ex2z2 - big_k * big_k
            if not discriminant >= 0.0:       # also catches NaN
                raise UnreachableError(arm, point, None, float(self.angles[arm]))
            closures.append((ex, ey, big_k, sqrt(discriminant)))
        # One numpy call for all 2n angles: numpy's (SIMD) arctan2 and math.atan2 differ in the
        # last bit, and q must equal the batch path's bit for bit.
        n = len(closures)
        ex_list, ey_list, big_k_list, root_list = zip(*closures)
        angles = np.arctan2([z] * n + list(root_list), ex_list + big_k_list).tolist()
        # Elbow-out branch, as in _solve_ik: q = -phi - copysign(theta, -z).
        q = [-phi - copysign(theta, -z) for phi, theta in zip(angles[:n], angles[n:])]
        return z, zip(ex_list, ey_list), q

    def _point_arms(self, point):
        """Per-arm kinematics at one point ((3,) float array) in floats, as :meth:`_arm_state`
        computes it.

        Returns n tuples (q, jx, jy, jz, cos a, sin a, l1 cos q, l1 sin q, radial, tangential,
        vertical (s_i in the arm frame), 1 / transmission).  Raises UnreachableError as
        :meth:`_point_angles`.
        """
        z, closures, angles = self._point_angles(point)
        arms = []
        geometry = self.constants.point_geometry
        for (cos_a, sin_a, _, _, _, l1), (ex, ey), q in zip(geometry, closures, angles):
            l1_cos, l1_sin = l1 * cos(q), l1 * sin(q)
            radial, vertical = ex - l1_cos, z + l1_sin
            transmission = -(l1_sin * radial + l1_cos * vertical)
            # At an exact arm singularity numpy's 1 / 0 is a signed inf; Python would raise.
            inverse = 1.0 / transmission if transmission else copysign(inf, transmission)
            arms.append((q, (cos_a * radial - sin_a * ey) * inverse,
                         (sin_a * radial + cos_a * ey) * inverse, vertical * inverse,
                         cos_a, sin_a, l1_cos, l1_sin, radial, ey, vertical, inverse))
        return arms

    @staticmethod
    def _point_rates(arms, vx, vy, vz):
        """(qdot_i, gamma_i = (Jdot pdot)_i) per arm for the :meth:`_point_arms` tuples and a
        velocity (floats, m/s), as :meth:`_velocity_terms` computes them.
        """
        rates = []
        for _, jx, jy, jz, cos_a, sin_a, l1_cos, l1_sin, radial, _, vertical, inverse in arms:
            qd = jx * vx + jy * vy + jz * vz
            # pdot - B' qdot in the arm frame.
            rate_radial = cos_a * vx + sin_a * vy + l1_sin * qd
            rate_tangential = cos_a * vy - sin_a * vx
            rate_vertical = vz + l1_cos * qd
            forearm_curvature = l1_sin * vertical - l1_cos * radial      # s . B''
            gamma = (rate_radial * rate_radial + rate_tangential * rate_tangential
                     + rate_vertical * rate_vertical - qd * qd * forearm_curvature) * inverse
            rates.append((qd, gamma))
        return rates

    def _point_mass(self, arms):
        """M(p) upper triangle (m00, m01, m02, m11, m12, m22), kg, for the :meth:`_point_arms`
        tuples of one point, with the equations of :meth:`_dynamics_terms`: M = m_p I +
        sum_i I_i J_i J_i^T + x_i (J_i B_i'^T + B_i' J_i^T), (ctx, cty, ctz) = x_i B_i'.
        """
        m00 = m01 = m02 = m11 = m12 = m22 = 0.0
        for (_, jx, jy, jz, cos_a, sin_a, l1_cos, l1_sin, *_), (inertia, cross, _) in zip(
                arms, self.constants.point_inertia):
            ijx, ijy, ijz = inertia * jx, inertia * jy, inertia * jz
            ctx, cty, ctz = -cross * l1_sin * cos_a, -cross * l1_sin * sin_a, -cross * l1_cos
            m00 += ijx * jx + 2.0 * jx * ctx
            m01 += ijx * jy + jx * cty + ctx * jy
            m02 += ijx * jz + jx * ctz + ctx * jz
            m11 += ijy * jy + 2.0 * jy * cty
            m12 += ijy * jz + jy * ctz + cty * jz
            m22 += ijz * jz + 2.0 * jz * ctz
        platform = self.constants.point_platform_mass
        return (m00 + platform, m01, m02, m11 + platform, m12, m22 + platform)

    def _point_terms(self, point, velocity):
        """(arms, rates, M upper triangle (m00, m01, m02, m11, m12, m22) kg, h (3 floats) N)
        at one (p, v), with the equations of :meth:`_dynamics_terms`.
        """
        c = self.constants
        arms = self._point_arms(point)
        rates = self._point_rates(arms, *velocity)
        gx, gy, gz = c.gravity_components
        h0 = h1 = h2 = 0.0
        for (_, jx, jy, jz, cos_a, sin_a, l1_cos, l1_sin, *_), (qd, gamma), (
                inertia, cross, gravity_mass) in zip(arms, rates, c.point_inertia):
            # h += J_i f_i + x_i (B_i'' qdot_i^2 + B_i' gamma_i): radial and vertical parts.
            arm_force = inertia * gamma - gravity_mass * (
                -l1_sin * (cos_a * gx + sin_a * gy) - l1_cos * gz)
            qd2 = qd * qd
            radial = -cross * (qd2 * l1_cos + gamma * l1_sin)
            h0 += arm_force * jx + radial * cos_a
            h1 += arm_force * jy + radial * sin_a
            h2 += arm_force * jz + cross * (qd2 * l1_sin - gamma * l1_cos)
        fx, fy, fz = c.point_platform_force
        return arms, rates, self._point_mass(arms), (h0 - fx, h1 - fy, h2 - fz)
