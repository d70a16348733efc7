# Copyright 2026 The redelta authors
# SPDX-License-Identifier: Apache-2.0
"""The single-point fast path of the model: the kinematics and dynamics of ONE platform
state, by the compiled kernels of :mod:`redelta_core.point_kernels`.

The control loop calls the model with one point, where per-call numpy overhead (about 80
tiny operations on (1, n) arrays) dominates.  These are the single-point twins of the
batch path (:mod:`redelta_core.kinematics`, :mod:`redelta_core.dynamics`): the same
equations; the joint angles equal the batch path's bit for bit (numpy's arctan2 for both),
the rest to rounding.  Tests compare them row by row.
"""

from dataclasses import dataclass, field
from typing import NamedTuple, Optional, Tuple

import numpy as np
from numpy.typing import ArrayLike

from . import point_kernels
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


class PointTerms(NamedTuple):
    """The model at ONE state (p, v), arrays: q (n,) rad, jacobian (n, 3) rad/m, rates (n, 2)
    (qdot_i rad/s, gamma_i = (Jdot pdot)_i rad/s^2), terms (9,): M(p) upper triangle (m00 m01
    m02 m11 m12 m22) kg then h(p, v) (3) N.
    """

    q: np.ndarray
    jacobian: np.ndarray
    rates: np.ndarray
    terms: np.ndarray

    @property
    def mass(self):
        """M(p) upper triangle (6 floats), kg."""
        return self.terms[:6].tolist()

    @property
    def bias(self):
        """h(p, v) (3 floats), N."""
        return self.terms[6:].tolist()


class PointModelMixin(RobotParameters):
    """The single-point methods of :class:`redelta_core.Robot`."""

    def jacobian_and_mass(self, point: ArrayLike) -> Tuple[np.ndarray, np.ndarray]:
        """J (n, 3) rad/m and M(p) (3, 3) kg at ONE platform position (3,) m from one
        evaluation of the arms: what the control loop needs at its estimated position, equal
        to :meth:`jacobian` and :meth:`mass_matrix` to rounding.  Raises UnreachableError.
        """
        point = point_kernels.kernel_array(float_vector(point, 3, 'point', as_list=False))
        c = self.constants
        jacobian, mass = np.empty((self.n, 3)), np.empty((3, 3))
        arm = point_kernels.jacobian_and_mass(point, c.point_geometry, c.point_inertia,
                                              c.gravity_components, c.point_platform_mass,
                                              c.point_platform_force, jacobian, mass)
        if arm != point_kernels.OK:
            raise UnreachableError(arm, point, None, float(self.angles[arm]))
        return jacobian, mass

    def point_dynamics(self, point: ArrayLike, velocity: ArrayLike) -> PointDynamics:
        """q, qdot, J, M(p) and h(p, v) at ONE platform state from one evaluation, as a
        :class:`PointDynamics`.  point (3,) m, velocity (3,) m/s, base frame.

        W = M a + h - F_ext (:meth:`PointDynamics.wrench`) and pddot = M^-1 (J^T tau + F_ext
        - h) (:meth:`PointDynamics.acceleration`) equal :meth:`task_wrench` and
        :meth:`forward_dynamics`.  Raises UnreachableError naming the arm, ValueError for
        other shapes.
        """
        return self._point_dynamics(float_vector(point, 3, 'point', as_list=False),
                                    float_vector(velocity, 3, 'velocity', as_list=False))

    def _point_dynamics(self, point, velocity):
        """:meth:`point_dynamics` for a (3,) float array and a velocity of 3 floats."""
        terms = self._point_terms(point, velocity)
        mass, bias = terms.mass, terms.bias
        return PointDynamics(
            q=terms.q, joint_velocities=terms.rates[:, 0].copy(), jacobian=terms.jacobian,
            mass=symmetric(mass), bias=np.array(bias),
            terms=(terms.jacobian.tolist(), mass, bias))

    def _point_angles(self, point):
        """The 2n angles (phi_i = atan2(z, ex_i) then theta_i = atan2(sqrt(R^2 - K^2), K_i),
        rad) at one point ((3,) float array), as :meth:`_solve_ik` computes them bit for bit,
        with the (n, 2) closures (ex, ey).

        Raises UnreachableError naming the first arm that cannot reach the point (NaN
        included), as the batch path does.
        """
        c = self.constants
        n = self.n
        point = point_kernels.kernel_array(point)
        closure, atan2_args = np.empty((n, 2)), np.empty((2, 2 * n))
        arm = point_kernels.arm_closures(point, c.point_geometry, closure, atan2_args)
        if arm != point_kernels.OK:
            raise UnreachableError(arm, point, None, float(self.angles[arm]))
        # numpy's (SIMD) arctan2 and the libm atan2 differ in the last bit, and q must equal
        # the batch path's bit for bit: one numpy call for all 2n angles.
        return np.arctan2(atan2_args[0], atan2_args[1]), closure

    def _point_terms(self, point, velocity):
        """:class:`PointTerms` at one (p, v): p a (3,) float array, v 3 floats.  Raises
        UnreachableError.
        """
        c = self.constants
        point = point_kernels.kernel_array(point)
        velocity = point_kernels.kernel_array(velocity)
        n = self.n
        angles, closure = self._point_angles(point)
        terms = PointTerms(np.empty(n), np.empty((n, 3)), np.empty((n, 2)), np.empty(9))
        point_kernels.point_terms(point, velocity, angles, closure, c.point_geometry,
                                  c.point_inertia, c.gravity_components,
                                  c.point_platform_mass, c.point_platform_force, *terms)
        return terms

    def _point_q(self, point):
        """Joint angles q (n,) rad of the elbow-out branch at one point ((3,) float array),
        equal to :meth:`_solve_ik`'s bit for bit: q = -phi - copysign(theta, -z).
        """
        angles, _ = self._point_angles(point)
        n = self.n
        return -angles[:n] - np.copysign(angles[n:], -point[2])
