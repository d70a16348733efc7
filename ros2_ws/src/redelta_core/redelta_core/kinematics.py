# Copyright 2026 The redelta authors
# SPDX-License-Identifier: Apache-2.0
"""Kinematics of an n-arm Delta robot, the batch path: inverse kinematics in closed form,
the Jacobian, forward kinematics (trilateration and Gauss-Newton), joint rates (base frame,
SI units; conventions in docs/model.md and :mod:`redelta_core.robot`).

The methods belong to :class:`redelta_core.Robot` (through :class:`KinematicsMixin`); one
point (3,) goes to the single-point twins of :mod:`redelta_core.point_model`, k points (k, 3)
stay on numpy arrays with no Python loop over the points.
"""

from dataclasses import dataclass
from functools import cached_property
from typing import Union

import numpy as np
from numpy.typing import ArrayLike

from .errors import UnreachableError
from .point_model import PointModelMixin
from .shapes import AT_REST, as_points, single_call, single_point

# Forward kinematics: the per-arm residual (m) under which joint angles count as consistent
# (they give ~1e-15; measured ones, with noise, far more).
_FK_RESIDUAL = 1e-9


class ArmState:
    """Kinematic quantities of every arm at k platform positions (base frame, SI units).

    Public arrays (built on first access from the per-arm components the dynamics uses):
    q: (k, n) joint angles, rad.  elbow: (k, n, 3) B_i, m.  forearm: (k, n, 3) s_i = C_i - B_i.
    elbow_tangent: (k, n, 3) dB_i/dq_i, m/rad.  elbow_curvature: (k, n, 3) d2B_i/dq_i2.
    transmission: (k, n) s_i . dB_i/dq_i, m^2/rad (0 at an arm singularity).
    jacobian: (k, n, 3) J, rad/m.

    Components, (k, n) each (n-vectors for cos/sin): cos, sin (of the arm angles), l1_cos,
    l1_sin (l1 cos q, l1 sin q), radial, tangential, vertical (s_i in the arm frame), jx, jy, jz
    (the columns of J).
    """

    def __init__(self, q, cos, sin, base_radius, l1_cos, l1_sin, radial, tangential, vertical,
                 transmission, jx, jy, jz):
        self.q, self.cos, self.sin, self.base_radius = q, cos, sin, base_radius
        self.l1_cos, self.l1_sin = l1_cos, l1_sin
        self.radial, self.tangential, self.vertical = radial, tangential, vertical
        self.transmission, self.jx, self.jy, self.jz = transmission, jx, jy, jz

    @cached_property
    def jacobian(self):
        return np.stack([self.jx, self.jy, self.jz], axis=-1)

    @cached_property
    def elbow(self):
        reach = self.base_radius + self.l1_cos
        return np.stack([self.cos * reach, self.sin * reach, -self.l1_sin], axis=-1)

    @cached_property
    def forearm(self):
        return np.stack([self.cos * self.radial - self.sin * self.tangential,
                         self.sin * self.radial + self.cos * self.tangential,
                         self.vertical], axis=-1)

    @cached_property
    def elbow_tangent(self):
        return np.stack([-self.l1_sin * self.cos, -self.l1_sin * self.sin, -self.l1_cos],
                        axis=-1)

    @cached_property
    def elbow_curvature(self):
        return np.stack([-self.l1_cos * self.cos, -self.l1_cos * self.sin, self.l1_sin],
                        axis=-1)


@dataclass(frozen=True)
class ForwardKinematicsResult:
    """Platform position for measured joint angles.

    position: (3,) or (k, 3), m.  residual: (n,) or (k, n), m: |C_i - B_i| - l2_i per arm at
    the returned position (zero when the joint angles are consistent).  rms_residual: () or
    (k,), m.
    """

    position: np.ndarray
    residual: np.ndarray
    rms_residual: np.ndarray


class KinematicsMixin(PointModelMixin):
    """The kinematics of :class:`redelta_core.Robot` (which holds the parameters and
    ``constants``, :class:`redelta_core.model_constants.RobotConstants`).
    """

    def _closure(self, pts):
        """Loop closure of every arm in its own frame (radial, tangential, vertical axes at
        the base joint): e = R_z(-a_i) p + (r_p - r_b, 0, 0) and
        ex cos q - ez sin q = K,  K = (|e|^2 + l1^2 - l2^2) / (2 l1),  R^2 = ex^2 + ez^2.

        Returns (ex, ey, z, K, discriminant = R^2 - K^2): (k, n) arrays, z (k, 1).  The arm
        reaches the point iff discriminant >= 0.
        """
        c = self.constants
        x, y, z = pts[:, 0:1], pts[:, 1:2], pts[:, 2:3]
        ex = c.cos * x + c.sin * y + c.radial_offset
        ey = c.cos * y - c.sin * x
        ex2z2 = ex * ex + z * z
        big_k = (ex2z2 + ey * ey + c.closure_constant) * c.half_inverse_l1
        return ex, ey, z, big_k, ex2z2 - big_k * big_k

    def reachable(self, points: ArrayLike, margin: float = 0.0) -> np.ndarray:
        """Whether each point is reachable by every arm.

        points: (3,) or (k, 3), m.  margin: required sin of the angle between the upper arm and
        the forearm plane, so margin > 0 keeps away from the arm singularities at the workspace
        boundary (0: the exact reachable set).  Returns bool () or (k,).
        """
        pts, single = as_points(points)
        ex, ey, z, big_k, disc = self._closure(pts)
        with np.errstate(invalid='ignore'):
            ok = np.all(disc >= (margin**2) * (ex * ex + z * z), axis=1)
        ok &= np.all(np.isfinite(pts), axis=1)
        return ok[0] if single else ok

    def inverse_kinematics(self, points: ArrayLike) -> np.ndarray:
        """Joint angles q (rad, in [-pi, pi]) of the elbow-out branch for platform positions p.

        Closed form per arm: ex cos q - ez sin q = K  =>  q = -atan2(ez, ex) -+ atan2(sqrt(R^2
        - K^2), K); the branch whose elbow lies farther out along the arm's radial direction
        (larger cos q) is taken.  (3,) -> (n,), (k, 3) -> (k, n).  Raises UnreachableError
        naming the arm.
        """
        point = single_point(points)
        if point is not None:
            return self._point_q(point)
        pts, single = as_points(points)
        q = self._solve_ik(pts)[0]
        return q[0] if single else q

    def _solve_ik(self, pts):
        """(q, ex, ey, z) at k points (see :meth:`_closure`); raises UnreachableError."""
        ex, ey, z, big_k, disc = self._closure(pts)
        if not disc.min() >= 0.0:       # also catches NaN
            row, arm = np.argwhere(~(disc >= 0.0))[0]
            raise UnreachableError(arm, pts[row], None if pts.shape[0] == 1 else int(row),
                                   float(self.angles[arm]))
        theta = np.arctan2(np.sqrt(disc), big_k)
        # cos(-phi - theta) - cos(-phi + theta) = -2 sin(phi) sin(theta) with sin(theta) >= 0
        # and sin(phi) of the sign of z: below the base (z < 0) the elbow-out root is
        # -phi - theta, above it -phi + theta (at z = 0 both have the same cos q).
        q = -np.arctan2(z, ex) - np.copysign(theta, -z)
        return q, ex, ey, z

    def elbow_positions(self, q: ArrayLike) -> np.ndarray:
        """Elbow positions B_i (m, base frame).  q: (n,) -> (n, 3); (k, n) -> (k, n, 3)."""
        q = np.asarray(q, dtype=float)
        c = self.constants
        radial = self.base_radius + self.upper_arm_length * np.cos(q)
        return np.stack([c.cos * radial, c.sin * radial,
                         -self.upper_arm_length * np.sin(q)], axis=-1)

    def arm_state(self, points: ArrayLike) -> ArmState:
        """All per-arm kinematic quantities at points p: an :class:`ArmState` with k rows."""
        pts, _ = as_points(points)
        return self._arm_state(pts)

    def _arm_state(self, pts):
        q, ex, ey, z = self._solve_ik(pts)
        c = self.constants
        l1_cos = self.upper_arm_length * np.cos(q)
        l1_sin = self.upper_arm_length * np.sin(q)
        # Forearm s = C - B in the arm frame: radial, tangential (ey), vertical.
        radial = ex - l1_cos
        vertical = z + l1_sin
        # s . dB/dq with dB/dq = (-l1 sin q, 0, -l1 cos q) in the arm frame.
        transmission = -(l1_sin * radial + l1_cos * vertical)
        inverse = 1.0 / transmission
        jx = (c.cos * radial - c.sin * ey) * inverse
        jy = (c.sin * radial + c.cos * ey) * inverse
        jz = vertical * inverse
        return ArmState(q, c.cos, c.sin, self.base_radius, l1_cos, l1_sin, radial, ey,
                        vertical, transmission, jx, jy, jz)

    def jacobian(self, points: ArrayLike) -> np.ndarray:
        """Jacobian J (rad/m) with qdot = J pdot: (3,) -> (n, 3); (k, 3) -> (k, n, 3).

        Row i = s_i^T / (s_i . dB_i/dq_i), s_i = C_i - B_i.  Raises UnreachableError.
        """
        point = single_point(points)
        if point is not None:
            return self._point_terms(point, AT_REST).jacobian
        pts, single = as_points(points)
        jac = self._arm_state(pts).jacobian
        return jac[0] if single else jac

    def conditioning(self, points: ArrayLike) -> np.ndarray:
        """Inverse condition number sigma_min / sigma_max of J at each point, in [0, 1].

        1 is isotropic; it tends to 0 at arm singularities (workspace boundary, where J grows
        unbounded) and at parallel singularities (forearms failing to span 3-D).  Unreachable
        points give 0.  (3,) -> (), (k, 3) -> (k,).
        """
        pts, single = as_points(points)
        out = np.zeros(pts.shape[0])
        ok = self.reachable(pts)
        if np.any(ok):
            with np.errstate(divide='ignore', invalid='ignore'):
                sv = np.linalg.svd(self._arm_state(pts[ok]).jacobian, compute_uv=False)
                ratio = sv[:, -1] / sv[:, 0]
            out[ok] = np.where(np.isfinite(ratio), ratio, 0.0)
        return out[0] if single else out

    def forward_kinematics(self, q: ArrayLike, full_output: bool = False,
                           iterations: int = 8) -> Union[np.ndarray, ForwardKinematicsResult]:
        """Platform position p (m) for joint angles q (rad).

        A closed-form trilateration on the three best-spread arms, then Gauss-Newton on all n
        arms minimising sum_i (|p + d_i - B_i(q_i)| - l2_i)^2, so for n > 3 the result is the
        consistent least-squares solution.  The three spheres meet in two points, mirror images
        across the plane of their centres, and Gauss-Newton starts from the lower one (platform
        below the elbows).  Where that leaves a residual above 1e-9 m, it is repeated from the
        upper one, which is the result if it closes every loop to 1e-9 m: consistent angles
        of a platform above the tilted plane of the centres (only n > 3 arms can tell; for
        n = 3 both fit exactly and the lower one is the result).  Inconsistent angles keep
        the least-squares solution from the lower start.
        (n,) -> (3,), (k, n) -> (k, 3).  With ``full_output`` returns a
        :class:`ForwardKinematicsResult` holding the per-arm residual (m).
        """
        q = np.asarray(q, dtype=float)
        single = q.ndim == 1
        qk = np.atleast_2d(q)
        if qk.shape[-1] != self.n:
            raise ValueError(f'q: expected {self.n} joint angles per row, got {qk.shape[-1]}')
        centres = self.elbow_positions(qk) - self.constants.attachment   # (k, n, 3)
        radii = self.forearm_length
        i, j, m = self.constants.triple
        c1, c2, c3, r1, r2, r3 = (centres[:, i], centres[:, j], centres[:, m],
                                  radii[i], radii[j], radii[m])
        p = _gauss_newton(_trilaterate(c1, c2, c3, r1, r2, r3), centres, radii, iterations)
        residual = np.linalg.norm(p[:, None, :] - centres, axis=2) - radii
        retry = np.flatnonzero(~(np.max(np.abs(residual), axis=1) <= _FK_RESIDUAL))
        if retry.size:
            upper = _trilaterate(c1[retry], c2[retry], c3[retry], r1, r2, r3, below=False)
            try:
                other = _gauss_newton(upper, centres[retry], radii, iterations)
            except np.linalg.LinAlgError:     # a degenerate step: the lower start stands
                other = np.full_like(upper, np.nan)
            other_residual = np.linalg.norm(other[:, None, :] - centres[retry], axis=2) - radii
            better = np.max(np.abs(other_residual), axis=1) <= _FK_RESIDUAL
            p[retry[better]] = other[better]
            residual[retry[better]] = other_residual[better]
        if single:
            p, residual = p[0], residual[0]
        if not full_output:
            return p
        return ForwardKinematicsResult(p, residual, np.sqrt(np.mean(residual**2, axis=-1)))

    def joint_velocities(self, points: ArrayLike, velocities: ArrayLike) -> np.ndarray:
        """qdot = J pdot, rad/s.  (3,),(3,) -> (n,); (k,3),(k,3) -> (k,n)."""
        one_point = single_call(points, velocities)
        if one_point is not None:
            point, velocity = one_point
            return self._point_terms(point, velocity).rates[:, 0].copy()
        pts, single = as_points(points)
        vel = np.broadcast_to(np.asarray(velocities, dtype=float), pts.shape)
        st = self._arm_state(pts)
        qd = st.jx * vel[:, 0:1] + st.jy * vel[:, 1:2] + st.jz * vel[:, 2:3]
        return qd[0] if single else qd

    def joint_accelerations(self, points: ArrayLike, velocities: ArrayLike,
                            accelerations: ArrayLike) -> np.ndarray:
        """qddot (rad/s^2) for platform motion (p, pdot, pddot).

        Differentiating s_i . (pdot - B_i' qdot_i) = 0 gives
        qddot_i = J_i pddot + (|pdot - B_i' qdot_i|^2 - qdot_i^2 s_i . B_i'') / (s_i . B_i').
        Shapes as :meth:`joint_velocities`.
        """
        one_point = single_call(points, velocities, accelerations)
        if one_point is not None:
            point, velocity, (ax, ay, az) = one_point
            terms = self._point_terms(point, velocity)
            jac = terms.jacobian
            return jac[:, 0] * ax + jac[:, 1] * ay + jac[:, 2] * az + terms.rates[:, 1]
        pts, single = as_points(points)
        st = self._arm_state(pts)
        vel = np.broadcast_to(np.asarray(velocities, dtype=float), pts.shape)
        acc = np.broadcast_to(np.asarray(accelerations, dtype=float), pts.shape)
        qd, gamma = self._velocity_terms(st, vel)
        qdd = st.jx * acc[:, 0:1] + st.jy * acc[:, 1:2] + st.jz * acc[:, 2:3] + gamma
        return qdd[0] if single else qdd

    @staticmethod
    def _velocity_terms(st, vel):
        """qdot (k, n) and the velocity part of qddot, gamma = Jdot pdot (k, n).

        In the arm frame B' = (-l1 sin q, 0, -l1 cos q) and B'' = (-l1 cos q, 0, l1 sin q).
        """
        vx, vy, vz = vel[:, 0:1], vel[:, 1:2], vel[:, 2:3]
        qd = st.jx * vx + st.jy * vy + st.jz * vz
        # pdot - B' qdot in the arm frame.
        rate_radial = st.cos * vx + st.sin * vy + st.l1_sin * qd
        rate_tangential = st.cos * vy - st.sin * vx
        rate_vertical = vz + st.l1_cos * qd
        forearm_curvature = st.l1_sin * st.vertical - st.l1_cos * st.radial      # s . B''
        gamma = (rate_radial * rate_radial + rate_tangential * rate_tangential
                 + rate_vertical * rate_vertical - qd * qd * forearm_curvature) / st.transmission
        return qd, gamma


def _gauss_newton(p, centres, radii, iterations):
    """Gauss-Newton on sum_i (|p - c_i| - r_i)^2 from p (k, 3): centres (k, n, 3), radii (n,),
    at most ``iterations`` steps; returns p (k, 3).
    """
    for _ in range(iterations):
        diff = p[:, None, :] - centres
        dist = np.linalg.norm(diff, axis=2)
        residual = dist - radii
        unit = diff / dist[..., None]
        normal = np.einsum('kni,knj->kij', unit, unit)
        rhs = np.einsum('kni,kn->ki', unit, residual)
        step = np.linalg.solve(normal, rhs[..., None])[..., 0]
        p = p - step
        if not np.max(np.abs(step)) > 1e-15:     # converged (quadratically) or NaN
            break
    return p


def _trilaterate(c1, c2, c3, r1, r2, r3, below=True):
    """Lower (``below``) or upper intersection of three spheres (centres (k, 3), radii
    scalars), (k, 3).

    Where the spheres do not meet (inconsistent data) the point closest to the two-sphere
    circle is returned, which Gauss-Newton then refines.
    """
    d21 = c2 - c1
    d = np.linalg.norm(d21, axis=1)
    ex = d21 / d[:, None]
    d31 = c3 - c1
    i = np.einsum('kj,kj->k', ex, d31)
    ey = d31 - i[:, None] * ex
    j = np.linalg.norm(ey, axis=1)
    ey = ey / j[:, None]
    ez = np.cross(ex, ey)
    x = (r1**2 - r2**2 + d**2) / (2.0 * d)
    y = (r1**2 - r3**2 + i**2 + j**2) / (2.0 * j) - i * x / j
    z = np.sqrt(np.maximum(r1**2 - x**2 - y**2, 0.0))
    base = c1 + x[:, None] * ex + y[:, None] * ey
    # The intersection below (or above) the plane of the centres.
    sign = np.where(ez[:, 2] > 0.0, -1.0, 1.0) * (1.0 if below else -1.0)
    return base + (sign * z)[:, None] * ez
