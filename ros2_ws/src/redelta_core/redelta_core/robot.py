"""Kinematics and exact rigid-body dynamics of an n-arm (n >= 3) Delta robot (n-RRPaR).

Conventions (docs/model.md, "Conventions"):

* Base frame: origin at the centre of the base, z up, platform below the base (z < 0).
  SI units (m, s, kg, N, N m), radians.
* Arm i: base joint A_i = r_b (cos a_i, sin a_i, 0), joint axis u_i = (-sin a_i, cos a_i, 0).
* Joint angle q_i = 0 with the upper arm horizontal and radially outward, q_i > 0 downward:
  elbow B_i = R_z(a_i) (r_b + l1 cos q_i, 0, -l1 sin q_i).
* Platform attachment C_i = p + R_z(a_i) (r_p, 0, 0); loop closure |C_i - B_i| = l2.
* Jacobian J (n x 3): qdot = J pdot, row i = s_i^T / (s_i . dB_i/dq_i), s_i = C_i - B_i.
* Statics: F = J^T tau.

Every public method accepts one point, shape (3,), or k points, shape (k, 3), and returns
arrays with the same leading shape (no Python loop over points).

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

from dataclasses import dataclass, field, replace
from functools import cached_property
from itertools import combinations
from math import copysign, cos, inf, sin, sqrt

import numpy as np

from .errors import UnreachableError
from .linalg3 import solve3


# m between the two rods of a parallelogram when the YAML gives none (docs/config.md).
DEFAULT_PARALLELOGRAM_WIDTH = 0.1

# Kinetic-energy coefficients of one parallelogram (two rods of mass m_r each), expressed as
# multiples of m_r:  T_rods = 1/2 PLATFORM |C'|^2 + 1/2 ELBOW |B'|^2 + CROSS (B' . C').
# Exact: each uniform rod has T = (m_r / 6)(|B'|^2 + |C'|^2 + B' . C'), so two rods give
# 1/2 (2/3) |B'|^2 + 1/2 (2/3) |C'|^2 + (1/3) B' . C'.
_ROD_COEFFICIENTS = {
    'exact': {'platform': 2.0 / 3.0, 'elbow': 2.0 / 3.0, 'cross': 1.0 / 3.0},
    # Classic lumped simplification: half of each rod at the elbow, half at the platform.
    'lumped': {'platform': 1.0, 'elbow': 1.0, 'cross': 0.0},
}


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

    def wrench(self, accelerations, external_force=None):
        """Task wrench W = M a + h - F_ext, N (3,).  accelerations (3,) m/s^2, external_force
        (3,) N or None."""
        _, mass, bias = self.terms
        return _point_wrench(mass, bias, _floats(accelerations, 3, 'accelerations'),
                             _optional_floats(external_force))

    def acceleration(self, tau, external_force=None):
        """Forward dynamics pddot = M^-1 (J^T tau + F_ext - h), m/s^2 (3,).  tau (n,) N m at the
        joints, external_force (3,) N or None."""
        rows, mass, bias = self.terms
        return _point_acceleration(rows, mass, bias, _floats(tau, len(rows), 'tau'),
                                   _optional_floats(external_force))


def _point_wrench(mass, bias, acceleration, force):
    """W = M a + h - F_ext (3,) N from floats: M upper triangle (kg), h (N), a (m/s^2),
    F_ext (N) or None."""
    m00, m01, m02, m11, m12, m22 = mass
    h0, h1, h2 = bias
    ax, ay, az = acceleration
    w0 = m00 * ax + m01 * ay + m02 * az + h0
    w1 = m01 * ax + m11 * ay + m12 * az + h1
    w2 = m02 * ax + m12 * ay + m22 * az + h2
    if force is not None:
        w0, w1, w2 = w0 - force[0], w1 - force[1], w2 - force[2]
    return np.array([w0, w1, w2])


def _point_acceleration(rows, mass, bias, tau, force):
    """pddot = M^-1 (J^T tau + F_ext - h) (3,) m/s^2 from floats: J rows (rad/m), M upper
    triangle (kg), h (N), tau (N m), F_ext (N) or None."""
    h0, h1, h2 = bias
    f0, f1, f2 = -h0, -h1, -h2
    for (jx, jy, jz), torque in zip(rows, tau):
        f0 += jx * torque
        f1 += jy * torque
        f2 += jz * torque
    if force is not None:
        f0, f1, f2 = f0 + force[0], f1 + force[1], f2 + force[2]
    return solve3(mass, (f0, f1, f2))


def _symmetric(upper):
    """(3, 3) array from the upper triangle (m00, m01, m02, m11, m12, m22)."""
    m00, m01, m02, m11, m12, m22 = upper
    return np.array([[m00, m01, m02], [m01, m11, m12], [m02, m12, m22]])


@dataclass(frozen=True)
class Robot:
    """An n-arm Delta robot: geometry, inertia and actuators, one entry per arm.

    Per-arm arrays have shape (n,). Use :func:`redelta_core.load_robot` to build one from a YAML
    file; the constructor trusts its inputs (validation lives in the loader).

    Parameters
    ----------
    name : str
    angles : (n,) arm angles a_i, rad.
    base_radius, platform_radius, upper_arm_length, forearm_length : (n,) m.
    upper_arm_mass : (n,) kg.  upper_arm_com : (n,) m from the joint.
    upper_arm_inertia : (n,) kg m^2 about the joint axis (reflected rotor and gear included).
    forearm_rod_mass : (n,) kg, ONE rod of the parallelogram.  elbow_mass : (n,) kg.
    platform_mass : kg (platform + payload).
    torque_max, torque_min : (n,) N m actuator limits (torque_min <= 0 <= torque_max).
    torque_constant : (n,) N m / A at the joint.  winding_resistance : (n,) Ohm.
    gravity : (3,) m/s^2 in the base frame.
    joint_names : tuple of n str.
    rod_model : 'exact' (default) or 'lumped' (comparison only).
    parallelogram_width : (n,) m between the two rods of each parallelogram (the model does
    not use it: both rods move alike; the MuJoCo linkage does).
    velocity_max : (n,) rad/s joint speed limits (inf: none), honoured by the time-optimal
    cycle (:mod:`redelta_core.time_optimal`).
    """

    name: str
    angles: np.ndarray
    base_radius: np.ndarray
    platform_radius: np.ndarray
    upper_arm_length: np.ndarray
    forearm_length: np.ndarray
    upper_arm_mass: np.ndarray
    upper_arm_com: np.ndarray
    upper_arm_inertia: np.ndarray
    forearm_rod_mass: np.ndarray
    elbow_mass: np.ndarray
    platform_mass: float
    torque_max: np.ndarray
    torque_min: np.ndarray
    torque_constant: np.ndarray
    winding_resistance: np.ndarray
    gravity: np.ndarray
    joint_names: tuple
    rod_model: str = 'exact'
    source: str = '<dict>'
    parallelogram_width: np.ndarray = None
    velocity_max: np.ndarray = None
    _cache: dict = field(default_factory=dict, repr=False, compare=False)

    def __post_init__(self):
        if self.parallelogram_width is None:     # the loader's default, for direct builds
            object.__setattr__(self, 'parallelogram_width',
                               np.full(self.n, DEFAULT_PARALLELOGRAM_WIDTH))
        if self.velocity_max is None:
            object.__setattr__(self, 'velocity_max', np.full(self.n, np.inf))
        if self.rod_model not in _ROD_COEFFICIENTS:
            raise ValueError(f"rod_model: expected 'exact' or 'lumped', got {self.rod_model!r}")
        rod = _ROD_COEFFICIENTS[self.rod_model]
        cos_a, sin_a = np.cos(self.angles), np.sin(self.angles)
        c = self._cache
        c['cos'], c['sin'] = cos_a, sin_a
        # Platform attachment offset d_i = C_i - p, (n, 3).
        c['attachment'] = np.stack(
            [self.platform_radius * cos_a, self.platform_radius * sin_a, np.zeros(self.n)],
            axis=1)
        m_r = self.forearm_rod_mass
        l1 = self.upper_arm_length
        c['kinetic_platform_mass'] = self.platform_mass + rod['platform'] * np.sum(m_r)
        c['arm_inertia'] = self.upper_arm_inertia + (self.elbow_mass + rod['elbow'] * m_r) * l1**2
        c['cross_mass'] = rod['cross'] * m_r
        # Potential energy: V = -g . (m_p p + sum m_c (A + r_c u) + m_e B + m_r (B + C)).
        c['gravity_platform_mass'] = self.platform_mass + np.sum(m_r)
        # dV/dq_i = -(m_c r_c / l1 + m_e + m_r) g . dB_i/dq_i.
        c['gravity_arm_mass'] = (self.upper_arm_mass * self.upper_arm_com / l1
                                 + self.elbow_mass + m_r)
        c['triple'] = _best_triple(cos_a * self.base_radius, sin_a * self.base_radius)
        c['radial_offset'] = self.platform_radius - self.base_radius
        c['closure_constant'] = l1**2 - self.forearm_length**2
        c['half_inverse_l1'] = 0.5 / l1
        c['kinetic_platform_mass_eye'] = c['kinetic_platform_mass'] * np.eye(3)
        c['gravity_components'] = tuple(float(g) for g in self.gravity)
        c['gravity_platform_force'] = c['gravity_platform_mass'] * self.gravity
        c['radial_directions'] = np.stack([cos_a, sin_a, np.zeros(self.n)], axis=1)
        c['vertical_directions'] = np.outer(np.ones(self.n), [0.0, 0.0, 1.0])
        # The single-point path (Python floats, one loop over the arms): per-arm constants as
        # tuples of floats, because indexing numpy arrays element by element is slow.
        c['point_geometry'] = tuple(zip(
            cos_a.tolist(), sin_a.tolist(), np.broadcast_to(c['radial_offset'], self.n).tolist(),
            c['closure_constant'].tolist(), c['half_inverse_l1'].tolist(), l1.tolist()))
        c['point_inertia'] = tuple(zip(c['arm_inertia'].tolist(), c['cross_mass'].tolist(),
                                       c['gravity_arm_mass'].tolist()))
        c['point_platform_mass'] = float(c['kinetic_platform_mass'])
        c['point_platform_force'] = tuple(c['gravity_platform_force'].tolist())

    # ------------------------------------------------------------------ basic properties
    @property
    def n(self):
        """Number of arms (actuators)."""
        return int(self.angles.shape[0])

    def with_payload(self, payload_mass):
        """A copy with ``payload_mass`` kg added to the platform."""
        return replace(self, platform_mass=self.platform_mass + float(payload_mass), _cache={})

    def with_torque_scale(self, scale):
        """A copy whose torque limits are ``scale`` (> 0) times these (torque_min and
        torque_max, N m): a plant whose motors are weaker or stronger than the controller
        assumes."""
        scale = float(scale)
        if not scale > 0.0 or not np.isfinite(scale):
            raise ValueError(f'torque scale: expected a finite number > 0, got {scale}')
        return replace(self, torque_max=self.torque_max * scale,
                       torque_min=self.torque_min * scale, _cache={})

    def with_rod_model(self, rod_model):
        """A copy using ``rod_model`` ('exact' or 'lumped') for the forearm rods."""
        return replace(self, rod_model=rod_model, _cache={})

    def copper_loss(self, tau):
        """Copper losses P = sum_i R_i (tau_i / k_i)^2, W.  tau: (..., n) N m -> (...)."""
        current = np.asarray(tau, dtype=float) / self.torque_constant
        return np.sum(self.winding_resistance * current**2, axis=-1)

    def torque_ratio(self, tau):
        """Each torque over the limit on its side, |tau_i| / torque_max_i for tau_i >= 0 and
        tau_i / torque_min_i below (1: at the limit).  tau: (..., n) N m -> (..., n)."""
        tau = np.asarray(tau, dtype=float)
        return np.where(tau >= 0.0, tau / self.torque_max, tau / self.torque_min)

    # ------------------------------------------------------------------ kinematics
    def _closure(self, pts):
        """Loop closure of every arm in its own frame (radial, tangential, vertical axes at
        the base joint): e = R_z(-a_i) p + (r_p - r_b, 0, 0) and
        ex cos q - ez sin q = K,  K = (|e|^2 + l1^2 - l2^2) / (2 l1),  R^2 = ex^2 + ez^2.

        Returns (ex, ey, z, K, discriminant = R^2 - K^2): (k, n) arrays, z (k, 1).  The arm
        reaches the point iff discriminant >= 0.
        """
        c = self._cache
        x, y, z = pts[:, 0:1], pts[:, 1:2], pts[:, 2:3]
        ex = c['cos'] * x + c['sin'] * y + c['radial_offset']
        ey = c['cos'] * y - c['sin'] * x
        ex2z2 = ex * ex + z * z
        big_k = (ex2z2 + ey * ey + c['closure_constant']) * c['half_inverse_l1']
        return ex, ey, z, big_k, ex2z2 - big_k * big_k

    def reachable(self, points, margin=0.0):
        """Whether each point is reachable by every arm.

        points: (3,) or (k, 3), m.  margin: required sin of the angle between the upper arm and
        the forearm plane, so margin > 0 keeps away from the arm singularities at the workspace
        boundary (0: the exact reachable set).  Returns bool () or (k,).
        """
        pts, single = _as_points(points)
        ex, ey, z, big_k, disc = self._closure(pts)
        with np.errstate(invalid='ignore'):
            ok = np.all(disc >= (margin**2) * (ex * ex + z * z), axis=1)
        ok &= np.all(np.isfinite(pts), axis=1)
        return ok[0] if single else ok

    def inverse_kinematics(self, points):
        """Joint angles q (rad, in [-pi, pi]) of the elbow-out branch for platform positions p.

        Closed form per arm: ex cos q - ez sin q = K  =>  q = -atan2(ez, ex) -+ atan2(sqrt(R^2
        - K^2), K); the branch whose elbow lies farther out along the arm's radial direction
        (larger cos q) is taken.  (3,) -> (n,), (k, 3) -> (k, n).  Raises UnreachableError
        naming the arm.
        """
        point = _single_point(points)
        if point is not None:
            return np.array(self._point_angles(point)[2])
        pts, single = _as_points(points)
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

    def elbow_positions(self, q):
        """Elbow positions B_i (m, base frame).  q: (n,) -> (n, 3); (k, n) -> (k, n, 3)."""
        q = np.asarray(q, dtype=float)
        c = self._cache
        radial = self.base_radius + self.upper_arm_length * np.cos(q)
        return np.stack([c['cos'] * radial, c['sin'] * radial,
                         -self.upper_arm_length * np.sin(q)], axis=-1)

    def arm_state(self, points):
        """All per-arm kinematic quantities at points p: an :class:`ArmState` with k rows."""
        pts, _ = _as_points(points)
        return self._arm_state(pts)

    def _arm_state(self, pts):
        q, ex, ey, z = self._solve_ik(pts)
        c = self._cache
        l1_cos = self.upper_arm_length * np.cos(q)
        l1_sin = self.upper_arm_length * np.sin(q)
        # Forearm s = C - B in the arm frame: radial, tangential (ey), vertical.
        radial = ex - l1_cos
        vertical = z + l1_sin
        # s . dB/dq with dB/dq = (-l1 sin q, 0, -l1 cos q) in the arm frame.
        transmission = -(l1_sin * radial + l1_cos * vertical)
        inverse = 1.0 / transmission
        jx = (c['cos'] * radial - c['sin'] * ey) * inverse
        jy = (c['sin'] * radial + c['cos'] * ey) * inverse
        jz = vertical * inverse
        return ArmState(q, c['cos'], c['sin'], self.base_radius, l1_cos, l1_sin, radial, ey,
                        vertical, transmission, jx, jy, jz)

    def jacobian(self, points):
        """Jacobian J (rad/m) with qdot = J pdot: (3,) -> (n, 3); (k, 3) -> (k, n, 3).

        Row i = s_i^T / (s_i . dB_i/dq_i), s_i = C_i - B_i.  Raises UnreachableError.
        """
        point = _single_point(points)
        if point is not None:
            return np.array([arm[1:4] for arm in self._point_arms(point)])
        pts, single = _as_points(points)
        jac = self._arm_state(pts).jacobian
        return jac[0] if single else jac

    def jacobian_and_mass(self, point):
        """J (n, 3) rad/m and M(p) (3, 3) kg at ONE platform position (3,) m from one
        evaluation of the arms: what the control loop needs at its estimated position, equal
        to :meth:`jacobian` and :meth:`mass_matrix` bit for bit.  Raises UnreachableError."""
        arms = self._point_arms(_floats(point, 3, 'point', as_list=False))
        return np.array([arm[1:4] for arm in arms]), _symmetric(self._point_mass(arms))

    def conditioning(self, points):
        """Inverse condition number sigma_min / sigma_max of J at each point, in [0, 1].

        1 is isotropic; it tends to 0 at arm singularities (workspace boundary, where J grows
        unbounded) and at parallel singularities (forearms failing to span 3-D).  Unreachable
        points give 0.  (3,) -> (), (k, 3) -> (k,).
        """
        pts, single = _as_points(points)
        out = np.zeros(pts.shape[0])
        ok = self.reachable(pts)
        if np.any(ok):
            with np.errstate(divide='ignore', invalid='ignore'):
                sv = np.linalg.svd(self._arm_state(pts[ok]).jacobian, compute_uv=False)
                ratio = sv[:, -1] / sv[:, 0]
            out[ok] = np.where(np.isfinite(ratio), ratio, 0.0)
        return out[0] if single else out

    def forward_kinematics(self, q, full_output=False, iterations=8):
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
        centres = self.elbow_positions(qk) - self._cache['attachment']   # (k, n, 3)
        radii = self.forearm_length
        i, j, m = self._cache['triple']
        triple = (centres[:, i], centres[:, j], centres[:, m], radii[i], radii[j], radii[m])
        p = _gauss_newton(_trilaterate(*triple), centres, radii, iterations)
        residual = np.linalg.norm(p[:, None, :] - centres, axis=2) - radii
        retry = np.flatnonzero(~(np.max(np.abs(residual), axis=1) <= _FK_RESIDUAL))
        if retry.size:
            upper = _trilaterate(*(c[retry] for c in triple[:3]), *triple[3:], below=False)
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

    def joint_velocities(self, points, velocities):
        """qdot = J pdot, rad/s.  (3,),(3,) -> (n,); (k,3),(k,3) -> (k,n)."""
        single_call = _single_call(points, velocities)
        if single_call is not None:
            point, (vx, vy, vz) = single_call
            return np.array([jx * vx + jy * vy + jz * vz
                             for _, jx, jy, jz, *_ in self._point_arms(point)])
        pts, single = _as_points(points)
        vel = np.broadcast_to(np.asarray(velocities, dtype=float), pts.shape)
        st = self._arm_state(pts)
        qd = st.jx * vel[:, 0:1] + st.jy * vel[:, 1:2] + st.jz * vel[:, 2:3]
        return qd[0] if single else qd

    def joint_accelerations(self, points, velocities, accelerations):
        """qddot (rad/s^2) for platform motion (p, pdot, pddot).

        Differentiating s_i . (pdot - B_i' qdot_i) = 0 gives
        qddot_i = J_i pddot + (|pdot - B_i' qdot_i|^2 - qdot_i^2 s_i . B_i'') / (s_i . B_i').
        Shapes as :meth:`joint_velocities`.
        """
        single_call = _single_call(points, velocities, accelerations)
        if single_call is not None:
            point, velocity, (ax, ay, az) = single_call
            arms = self._point_arms(point)
            rates = self._point_rates(arms, *velocity)
            return np.array([jx * ax + jy * ay + jz * az + gamma
                             for (_, jx, jy, jz, *_), (_, gamma) in zip(arms, rates)])
        pts, single = _as_points(points)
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

    # ------------------------------------------------------------------ dynamics
    def _dynamics_terms(self, pts, vel):
        """Mass matrix M (k,3,3), bias h (k,3) and the ArmState at (p, v)."""
        c = self._cache
        st = self._arm_state(pts)
        qd, gamma = self._velocity_terms(st, vel)
        inertia, cross = c['arm_inertia'], c['cross_mass']
        jac, tangent = st.jacobian, st.elbow_tangent
        # M = m_p' I + sum_i [I_i J_i J_i^T + x_i (B_i' J_i^T + J_i B_i'^T)]
        jac_t = jac.transpose(0, 2, 1)
        coupling = jac_t @ (cross[:, None] * tangent)
        mass = jac_t @ (inertia[:, None] * jac) + coupling + coupling.transpose(0, 2, 1)
        mass += c['kinetic_platform_mass_eye']
        # h = sum_i [x_i (B_i'' qd_i^2 + B_i' gamma_i) + J_i f_i] - (m_p + sum m_r) g with
        # f_i = I_i gamma_i - (m_c r_c / l1 + m_e + m_r) g . B_i'.  Horizontally B_i'' and B_i'
        # both point along the arm's radial direction, so the first sum is a radial magnitude
        # times (cos a_i, sin a_i) plus a vertical part.
        g = c['gravity_components']
        arm_force = inertia * gamma - c['gravity_arm_mass'] * (
            -st.l1_sin * (st.cos * g[0] + st.sin * g[1]) - st.l1_cos * g[2])
        radial = -cross * (qd * qd * st.l1_cos + gamma * st.l1_sin)
        vertical = cross * (qd * qd * st.l1_sin - gamma * st.l1_cos)
        # Sums over the arms as matrix products (far cheaper than reductions on small arrays).
        bias = ((arm_force[:, None, :] @ jac)[:, 0, :] + radial @ c['radial_directions']
                + vertical @ c['vertical_directions'] - c['gravity_platform_force'])
        return mass, bias, st

    def mass_matrix(self, points):
        """Task-space mass matrix M(p), kg: (3,) -> (3, 3); (k, 3) -> (k, 3, 3).

        From T = 1/2 pdot^T M(p) pdot with every moving body (platform, upper arms, elbows,
        rods); symmetric positive definite inside the workspace.
        """
        point = _single_point(points)
        if point is not None:
            return _symmetric(self._point_terms(point, _AT_REST)[2])
        pts, single = _as_points(points)
        mass, _, _ = self._dynamics_terms(pts, np.zeros_like(pts))
        return mass[0] if single else mass

    def task_wrench(self, points, velocities, accelerations, external_force=None):
        """Task wrench W (N, base frame) that makes the platform follow (p, pdot, pddot).

        W = M(p) pddot + h(p, pdot) - F_ext, derived by Lagrange from the exact body energies
        (docs/model.md, "Dynamics"); any tau with J^T tau = W realises the motion.  p, pdot, pddot,
        F_ext: (3,) -> (3,); (k, 3) -> (k, 3).  Raises UnreachableError.
        """
        single_call = _single_call(points, velocities, accelerations)
        if single_call is not None and _is_vector_or_none(external_force, 3):
            point, velocity, acceleration = single_call
            _, _, mass, bias = self._point_terms(point, velocity)
            return _point_wrench(mass, bias, acceleration, _optional_floats(external_force))
        pts, single = _as_points(points)
        vel = np.broadcast_to(np.asarray(velocities, dtype=float), pts.shape)
        acc = np.broadcast_to(np.asarray(accelerations, dtype=float), pts.shape)
        mass, bias, _ = self._dynamics_terms(pts, vel)
        wrench = (mass @ acc[:, :, None])[:, :, 0] + bias
        if external_force is not None:
            wrench = wrench - np.asarray(external_force, dtype=float)
        return wrench[0] if single else wrench

    def gravity_wrench(self, points):
        """Static wrench that holds the platform still against gravity, N: W(p, 0, 0)."""
        point = _single_point(points)
        if point is not None:
            return np.array(self._point_terms(point, _AT_REST)[3])
        pts, single = _as_points(points)
        _, bias, _ = self._dynamics_terms(pts, np.zeros_like(pts))
        return bias[0] if single else bias

    def forward_dynamics(self, points, velocities, tau, external_force=None):
        """Platform acceleration pddot = M^-1 (J^T tau + F_ext - h(p, pdot)), m/s^2.

        The exact inverse of :meth:`task_wrench`.  tau: (n,) or (k, n) N m.
        """
        single_call = _single_call(points, velocities)
        if (single_call is not None and np.shape(tau) == (self.n,)
                and _is_vector_or_none(external_force, 3)):
            point, velocity = single_call
            arms, _, mass, bias = self._point_terms(point, velocity)
            return _point_acceleration([arm[1:4] for arm in arms], mass, bias,
                                       np.asarray(tau, dtype=float).tolist(),
                                       _optional_floats(external_force))
        pts, single = _as_points(points)
        vel = np.broadcast_to(np.asarray(velocities, dtype=float), pts.shape)
        tau = np.broadcast_to(np.asarray(tau, dtype=float), (pts.shape[0], self.n))
        mass, bias, st = self._dynamics_terms(pts, vel)
        rhs = (tau[:, None, :] @ st.jacobian)[:, 0, :] - bias
        if external_force is not None:
            rhs = rhs + np.asarray(external_force, dtype=float)
        acc = np.linalg.solve(mass, rhs[..., None])[..., 0]
        return acc[0] if single else acc

    # ------------------------------------------------------------------ single point
    # The control loop calls the model with ONE point, where per-call numpy overhead (about 80
    # tiny operations on (1, n) arrays) dominates.  These methods are the single-point twins
    # of _arm_state, _velocity_terms and _dynamics_terms: the same equations in Python floats,
    # one loop over the n arms; tests compare them with the batch path row by row.
    def point_dynamics(self, point, velocity):
        """q, qdot, J, M(p) and h(p, v) at ONE platform state from one evaluation, as a
        :class:`PointDynamics`.  point (3,) m, velocity (3,) m/s, base frame.

        W = M a + h - F_ext (:meth:`PointDynamics.wrench`) and pddot = M^-1 (J^T tau + F_ext
        - h) (:meth:`PointDynamics.acceleration`) equal :meth:`task_wrench` and
        :meth:`forward_dynamics`.  Raises UnreachableError naming the arm, ValueError for
        other shapes.
        """
        return self._point_dynamics(_floats(point, 3, 'point', as_list=False),
                                    _floats(velocity, 3, 'velocity'))

    def _point_dynamics(self, point, velocity):
        """:meth:`point_dynamics` for a (3,) float array and 3 floats."""
        arms, rates, mass, bias = self._point_terms(point, velocity)
        rows = [arm[1:4] for arm in arms]
        return PointDynamics(
            q=np.array([arm[0] for arm in arms]),
            joint_velocities=np.array([rate[0] for rate in rates]),
            jacobian=np.array(rows), mass=_symmetric(mass), bias=np.array(bias),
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
                  _) in enumerate(self._cache['point_geometry']):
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
        geometry = self._cache['point_geometry']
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
        velocity (floats, m/s), as :meth:`_velocity_terms` computes them."""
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
        sum_i I_i J_i J_i^T + x_i (J_i B_i'^T + B_i' J_i^T), (ctx, cty, ctz) = x_i B_i'."""
        m00 = m01 = m02 = m11 = m12 = m22 = 0.0
        for (_, jx, jy, jz, cos_a, sin_a, l1_cos, l1_sin, *_), (inertia, cross, _) in zip(
                arms, self._cache['point_inertia']):
            ijx, ijy, ijz = inertia * jx, inertia * jy, inertia * jz
            ctx, cty, ctz = -cross * l1_sin * cos_a, -cross * l1_sin * sin_a, -cross * l1_cos
            m00 += ijx * jx + 2.0 * jx * ctx
            m01 += ijx * jy + jx * cty + ctx * jy
            m02 += ijx * jz + jx * ctz + ctx * jz
            m11 += ijy * jy + 2.0 * jy * cty
            m12 += ijy * jz + jy * ctz + cty * jz
            m22 += ijz * jz + 2.0 * jz * ctz
        platform = self._cache['point_platform_mass']
        return (m00 + platform, m01, m02, m11 + platform, m12, m22 + platform)

    def _point_terms(self, point, velocity):
        """(arms, rates, M upper triangle (m00, m01, m02, m11, m12, m22) kg, h (3 floats) N)
        at one (p, v), with the equations of :meth:`_dynamics_terms`."""
        c = self._cache
        arms = self._point_arms(point)
        rates = self._point_rates(arms, *velocity)
        gx, gy, gz = c['gravity_components']
        h0 = h1 = h2 = 0.0
        for (_, jx, jy, jz, cos_a, sin_a, l1_cos, l1_sin, *_), (qd, gamma), (
                inertia, cross, gravity_mass) in zip(arms, rates, c['point_inertia']):
            # h += J_i f_i + x_i (B_i'' qdot_i^2 + B_i' gamma_i): radial and vertical parts.
            arm_force = inertia * gamma - gravity_mass * (
                -l1_sin * (cos_a * gx + sin_a * gy) - l1_cos * gz)
            qd2 = qd * qd
            radial = -cross * (qd2 * l1_cos + gamma * l1_sin)
            h0 += arm_force * jx + radial * cos_a
            h1 += arm_force * jy + radial * sin_a
            h2 += arm_force * jz + cross * (qd2 * l1_sin - gamma * l1_cos)
        fx, fy, fz = c['point_platform_force']
        return arms, rates, self._point_mass(arms), (h0 - fx, h1 - fy, h2 - fz)

    # ------------------------------------------------------------------ workspace
    def workspace_bounds(self):
        """Axis-aligned box (lower (3,), upper (3,)) in m that contains the whole workspace."""
        reach = np.max(self.base_radius + self.upper_arm_length + self.forearm_length
                       - self.platform_radius)
        depth = np.max(self.upper_arm_length + self.forearm_length)
        return np.array([-reach, -reach, -depth]), np.array([reach, reach, depth])

    def workspace_grid(self, spacing=0.02, margin=0.0, z_max=0.0):
        """Reachable points of a regular grid of ``spacing`` m covering the workspace below
        ``z_max``, (k, 3).  margin as in :meth:`reachable`."""
        lower, upper = self.workspace_bounds()
        upper[2] = min(upper[2], z_max)
        axes = [np.arange(lo, hi + 0.5 * spacing, spacing) for lo, hi in zip(lower, upper)]
        grid = np.stack(np.meshgrid(*axes, indexing='ij'), axis=-1).reshape(-1, 3)
        return grid[self.reachable(grid, margin)]


def _as_points(points):
    """(3,) or (k, 3) -> ((k, 3) float array, single flag)."""
    pts = np.asarray(points, dtype=float)
    if pts.ndim == 1 and pts.shape[0] == 3:
        return pts[None, :], True
    if pts.ndim == 2 and pts.shape[1] == 3:
        return pts, False
    raise ValueError(f'points: expected shape (3,) or (k, 3), got {pts.shape}')


_AT_REST = (0.0, 0.0, 0.0)
# Forward kinematics: the per-arm residual (m) under which joint angles count as consistent
# (they give ~1e-15; measured ones, with noise, far more).
_FK_RESIDUAL = 1e-9


def _single_point(points):
    """``points`` as a (3,) float array when it is ONE point, else None (the batch path)."""
    point = np.asarray(points, dtype=float)
    return point if point.shape == (3,) else None


def _single_call(points, *vectors):
    """(point (3,) float array, each of ``vectors`` as 3 floats) when ``points`` is one point
    and every vector has exactly shape (3,); else None, and the batch path then broadcasts or
    raises exactly as it always did."""
    point = _single_point(points)
    if point is None:
        return None
    floats = [point]
    for vector in vectors:
        array = np.asarray(vector, dtype=float)
        if array.shape != (3,):
            return None
        floats.append(array.tolist())
    return floats


def _is_vector_or_none(value, length):
    """Whether ``value`` is None or has exactly shape (length,)."""
    return value is None or np.shape(value) == (length,)


def _optional_floats(force):
    """An external force (3,) N as 3 floats, or None."""
    return None if force is None else _floats(force, 3, 'external_force')


def _floats(values, length, name, as_list=True):
    """``values`` of shape (length,) as a list of floats (or the float array); ValueError
    naming ``name`` otherwise."""
    array = np.asarray(values, dtype=float)
    if array.shape != (length,):
        raise ValueError(f'{name}: expected shape ({length},), got {array.shape}')
    return array.tolist() if as_list else array


def _best_triple(x, y):
    """Indices of the three base joints spanning the largest triangle (best-conditioned
    trilateration)."""
    best, best_area = (0, 1, 2), -1.0
    for i, j, m in combinations(range(len(x)), 3):
        area = abs((x[j] - x[i]) * (y[m] - y[i]) - (x[m] - x[i]) * (y[j] - y[i]))
        if area > best_area + 1e-12:
            best, best_area = (i, j, m), area
    return best


def _gauss_newton(p, centres, radii, iterations):
    """Gauss-Newton on sum_i (|p - c_i| - r_i)^2 from p (k, 3): centres (k, n, 3), radii (n,),
    at most ``iterations`` steps; returns p (k, 3)."""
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
