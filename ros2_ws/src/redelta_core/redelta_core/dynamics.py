# Copyright 2026 The redelta authors
# SPDX-License-Identifier: Apache-2.0
"""Exact rigid-body dynamics of an n-arm Delta robot, the batch path: the task-space mass
matrix, the bias, the task wrench and the forward dynamics (methods of
:class:`redelta_core.Robot` through :class:`DynamicsMixin`; one point goes to
:mod:`redelta_core.point_model`).

Dynamics (exact rigid-body model, derived by Lagrange in the platform coordinates p).
With B_i' = dB_i/dq_i (|B_i'| = l1), Bdot_i = B_i' qdot_i and Cdot_i = pdot, the kinetic
energy of platform, upper arms, elbows and the two uniform rods per arm is

    T = 1/2 m_p' |pdot|^2 + sum_i [1/2 I_i' qdot_i^2 + x_i qdot_i B_i' . pdot]
    m_p' = m_p + (2/3) sum_i m_r,i     I_i' = I_c,i + (m_e,i + (2/3) m_r,i) l1_i^2
    x_i = m_r,i / 3                    (lumped model: m_p + sum m_r, I_c + (m_e + m_r) l1^2, 0)

and the potential energy V = -g . (m_p p + sum_i [m_c (A_i + r_c u_i) + m_e B_i + m_r (B_i +
C_i)]).  Treating (p, q) as coordinates, the equations of p and of each q_i are

    E_p   = m_p' a + sum_i x_i (B_i'' qdot_i^2 + B_i' qddot_i) - (m_p + sum m_r) g
    E_q,i = I_i' qddot_i + x_i B_i' . a - (m_c r_c / l1 + m_e + m_r) g . B_i'

(the velocity-dependent cross terms of the q_i equation cancel).  Projecting with the
virtual displacements (dp, J dp) and J^T tau + F_ext as the generalised force gives the task
wrench W = J^T tau = E_p + J^T E_q - F_ext.  With qdot = J v and qddot = J a + gamma,
gamma_i = (|v - B_i' qdot_i|^2 - qdot_i^2 s_i . B_i'') / (s_i . B_i'), this is
W = M(p) a + h(p, v) - F_ext with

    M = m_p' I + sum_i [I_i' J_i J_i^T + x_i (B_i' J_i^T + J_i B_i'^T)]
    h = sum_i [x_i (B_i'' qdot_i^2 + B_i' gamma_i) + J_i (I_i' gamma_i
        - (m_c r_c / l1 + m_e + m_r) g . B_i')] - (m_p + sum m_r) g.
"""

from typing import Optional

import numpy as np
from numpy.typing import ArrayLike

from .kinematics import KinematicsMixin
from .point_model import point_acceleration, point_wrench, symmetric
from .shapes import (AT_REST, as_points, is_vector_or_none, optional_force, single_call,
                     single_point)


class DynamicsMixin(KinematicsMixin):
    """The dynamics of :class:`redelta_core.Robot` (equations in the module docstring)."""

    def _dynamics_terms(self, pts, vel):
        """Mass matrix M (k,3,3), bias h (k,3) and the ArmState at (p, v)."""
        c = self.constants
        st = self._arm_state(pts)
        qd, gamma = self._velocity_terms(st, vel)
        inertia, cross = c.arm_inertia, c.cross_mass
        jac, tangent = st.jacobian, st.elbow_tangent
        # M = m_p' I + sum_i [I_i J_i J_i^T + x_i (B_i' J_i^T + J_i B_i'^T)]
        jac_t = jac.transpose(0, 2, 1)
        coupling = jac_t @ (cross[:, None] * tangent)
        mass = jac_t @ (inertia[:, None] * jac) + coupling + coupling.transpose(0, 2, 1)
        mass += c.kinetic_platform_mass_eye
        # h = sum_i [x_i (B_i'' qd_i^2 + B_i' gamma_i) + J_i f_i] - (m_p + sum m_r) g with
        # f_i = I_i gamma_i - (m_c r_c / l1 + m_e + m_r) g . B_i'.  Horizontally B_i'' and B_i'
        # both point along the arm's radial direction, so the first sum is a radial magnitude
        # times (cos a_i, sin a_i) plus a vertical part.
        g = c.gravity_components
        arm_force = inertia * gamma - c.gravity_arm_mass * (
            -st.l1_sin * (st.cos * g[0] + st.sin * g[1]) - st.l1_cos * g[2])
        radial = -cross * (qd * qd * st.l1_cos + gamma * st.l1_sin)
        vertical = cross * (qd * qd * st.l1_sin - gamma * st.l1_cos)
        # Sums over the arms as matrix products (far cheaper than reductions on small arrays).
        bias = ((arm_force[:, None, :] @ jac)[:, 0, :] + radial @ c.radial_directions
                + vertical @ c.vertical_directions - c.gravity_platform_force)
        return mass, bias, st

    def mass_matrix(self, points: ArrayLike) -> np.ndarray:
        """Task-space mass matrix M(p), kg: (3,) -> (3, 3); (k, 3) -> (k, 3, 3).

        From T = 1/2 pdot^T M(p) pdot with every moving body (platform, upper arms, elbows,
        rods); symmetric positive definite inside the workspace.
        """
        point = single_point(points)
        if point is not None:
            return symmetric(self._point_terms(point, AT_REST).terms[:6])
        pts, single = as_points(points)
        mass, _, _ = self._dynamics_terms(pts, np.zeros_like(pts))
        return mass[0] if single else mass

    def task_wrench(self, points: ArrayLike, velocities: ArrayLike, accelerations: ArrayLike,
                    external_force: Optional[ArrayLike] = None) -> np.ndarray:
        """Task wrench W (N, base frame) that makes the platform follow (p, pdot, pddot).

        W = M(p) pddot + h(p, pdot) - F_ext, derived by Lagrange from the exact body energies
        (docs/model.md, "Dynamics"); any tau with J^T tau = W realises the motion.  p, pdot, pddot,
        F_ext: (3,) -> (3,); (k, 3) -> (k, 3).  Raises UnreachableError.
        """
        one_point = single_call(points, velocities, accelerations)
        if one_point is not None and is_vector_or_none(external_force, 3):
            point, velocity, acceleration = one_point
            terms = self._point_terms(point, velocity)
            return point_wrench(terms.mass, terms.bias, acceleration,
                                optional_force(external_force))
        pts, single = as_points(points)
        vel = np.broadcast_to(np.asarray(velocities, dtype=float), pts.shape)
        acc = np.broadcast_to(np.asarray(accelerations, dtype=float), pts.shape)
        mass, bias, _ = self._dynamics_terms(pts, vel)
        wrench = (mass @ acc[:, :, None])[:, :, 0] + bias
        if external_force is not None:
            wrench = wrench - np.asarray(external_force, dtype=float)
        return wrench[0] if single else wrench

    def gravity_wrench(self, points: ArrayLike) -> np.ndarray:
        """Static wrench that holds the platform still against gravity, N: W(p, 0, 0)."""
        point = single_point(points)
        if point is not None:
            return self._point_terms(point, AT_REST).terms[6:]
        pts, single = as_points(points)
        _, bias, _ = self._dynamics_terms(pts, np.zeros_like(pts))
        return bias[0] if single else bias

    def forward_dynamics(self, points: ArrayLike, velocities: ArrayLike, tau: ArrayLike,
                         external_force: Optional[ArrayLike] = None) -> np.ndarray:
        """Platform acceleration pddot = M^-1 (J^T tau + F_ext - h(p, pdot)), m/s^2.

        The exact inverse of :meth:`task_wrench`.  tau: (n,) or (k, n) N m.
        """
        one_point = single_call(points, velocities)
        if (one_point is not None and np.shape(tau) == (self.n,)
                and is_vector_or_none(external_force, 3)):
            point, velocity = one_point
            terms = self._point_terms(point, velocity)
            return point_acceleration(terms.jacobian.tolist(), terms.mass, terms.bias,
                                      np.asarray(tau, dtype=float).tolist(),
                                      optional_force(external_force))
        pts, single = as_points(points)
        vel = np.broadcast_to(np.asarray(velocities, dtype=float), pts.shape)
        tau = np.broadcast_to(np.asarray(tau, dtype=float), (pts.shape[0], self.n))
        mass, bias, st = self._dynamics_terms(pts, vel)
        rhs = (tau[:, None, :] @ st.jacobian)[:, 0, :] - bias
        if external_force is not None:
            rhs = rhs + np.asarray(external_force, dtype=float)
        acc = np.linalg.solve(mass, rhs[..., None])[..., 0]
        return acc[0] if single else acc
