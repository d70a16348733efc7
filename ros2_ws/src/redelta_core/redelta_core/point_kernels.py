# Copyright 2026 The redelta authors
# SPDX-License-Identifier: Apache-2.0
"""Compiled kernels (numba) of the single-point model: the arms of ONE platform state, the
plant's RK4 step and the warm-started forward kinematics of the control loop.

A 1 kHz loop evaluates the model at one point per call, where the Python interpreter, not
the arithmetic, takes the time (about 60 us per evaluation of four arms in Python floats,
240 us per RK4 step).  These kernels run the same equations as machine code: a few
microseconds per call.  The equations are those of :mod:`redelta_core.kinematics` and
:mod:`redelta_core.dynamics` (docs/model.md); tests compare every kernel with the batch
numpy path, which is an independent implementation.

Conventions: base frame, SI units.  Per-arm constants come as arrays of
:class:`redelta_core.model_constants.RobotConstants`: ``geometry`` (n, 6) rows (cos a_i,
sin a_i, r_p - r_b, l1^2 - l2^2, 1 / (2 l1), l1) and ``inertia`` (n, 3) rows (I_i', x_i,
gravity arm mass); every other array argument goes through :func:`kernel_array`.  Kernels
write into the output arrays they are given and return an int
status: -1 success, i >= 0 the first arm that cannot reach the point, -2 a mass matrix that
is not positive definite (a singular or non-finite state), -3 an iteration that did not
converge.

Compiled on first use and cached next to this file (``cache=True``): the first process
after an install compiles for a few seconds, later ones load the machine code.
"""

from math import atan2, copysign, cos, inf, sin, sqrt, tanh

import numpy as np
from numba import njit

OK = -1
NOT_POSITIVE_DEFINITE = -2
NOT_CONVERGED = -3


def kernel_array(values):
    """``values`` as a new writable, C-contiguous float64 array: the one array type the
    kernels are compiled and cached for (numba compiles anew for a read-only or strided
    array, which would stall the first message that brings one, such as a decoded wire
    sample).
    """
    return np.array(values, dtype=float)


def kernel_input(values):
    """``values`` itself when it already is a writable, C-contiguous float64 array (a kernel
    that only reads it can take it as it is), else :func:`kernel_array` of it.
    """
    if (type(values) is np.ndarray and values.dtype == np.float64
            and values.flags.c_contiguous and values.flags.writeable):
        return values
    return kernel_array(values)


@njit(cache=True, nogil=True)
def ldl_solve3(a00, a01, a02, a11, a12, a22, b0, b1, b2):
    """x with A x = b for a symmetric positive definite A (upper triangle given), by the
    closed-form factorisation A = L D L^T.  Returns (ok, x0, x1, x2); ok is False, and x
    zeros, when a pivot is not > 0 (A singular, indefinite or non-finite).
    """
    if not a00 > 0.0:
        return False, 0.0, 0.0, 0.0
    l10 = a01 / a00
    l20 = a02 / a00
    d1 = a11 - l10 * a01
    if not d1 > 0.0:
        return False, 0.0, 0.0, 0.0
    u12 = a12 - l20 * a01           # (L D)_21 of the second column
    l21 = u12 / d1
    d2 = a22 - l20 * a02 - l21 * u12
    if not d2 > 0.0:
        return False, 0.0, 0.0, 0.0
    y1 = b1 - l10 * b0
    y2 = b2 - l20 * b0 - l21 * y1
    x2 = y2 / d2
    x1 = y1 / d1 - l21 * x2
    x0 = b0 / a00 - l10 * x1 - l20 * x2
    return True, x0, x1, x2


@njit(cache=True, nogil=True, inline='always')
def _closure(geometry, i, x, y, z):
    """Arm i's loop closure at p = (x, y, z): (ex, ey, K, R^2 - K^2) in the arm frame, with
    the IK equation ex cos q - ez sin q = K (kinematics.py).
    """
    cos_a, sin_a = geometry[i, 0], geometry[i, 1]
    ex = cos_a * x + sin_a * y + geometry[i, 2]
    ey = cos_a * y - sin_a * x
    ex2z2 = ex * ex + z * z
    big_k = (ex2z2 + ey * ey + geometry[i, 3]) * geometry[i, 4]
    return ex, ey, big_k, ex2z2 - big_k * big_k


@njit(cache=True, nogil=True, inline='always')
def _arm(geometry, inertia, i, q, ex, ey, z, vx, vy, vz, gx, gy, gz):
    """Arm i at joint angle q: J_i (jx, jy, jz) rad/m, qdot_i, gamma_i = (Jdot pdot)_i, its
    six terms of M (m00 m01 m02 m11 m12 m22, kg) and three of h (N), as dynamics.py
    derives them.
    """
    cos_a, sin_a, l1 = geometry[i, 0], geometry[i, 1], geometry[i, 5]
    l1_cos, l1_sin = l1 * cos(q), l1 * sin(q)
    radial, vertical = ex - l1_cos, z + l1_sin
    transmission = -(l1_sin * radial + l1_cos * vertical)
    # at an exact arm singularity: a signed inf, as numpy's 1 / 0
    inverse = 1.0 / transmission if transmission != 0.0 else copysign(inf, transmission)
    jx = (cos_a * radial - sin_a * ey) * inverse
    jy = (sin_a * radial + cos_a * ey) * inverse
    jz = vertical * inverse
    qd = jx * vx + jy * vy + jz * vz
    # pdot - B' qdot in the arm frame
    rate_radial = cos_a * vx + sin_a * vy + l1_sin * qd
    rate_tangential = cos_a * vy - sin_a * vx
    rate_vertical = vz + l1_cos * qd
    forearm_curvature = l1_sin * vertical - l1_cos * radial      # s . B''
    gamma = (rate_radial * rate_radial + rate_tangential * rate_tangential
             + rate_vertical * rate_vertical - qd * qd * forearm_curvature) * inverse
    arm_inertia, cross, gravity_mass = inertia[i, 0], inertia[i, 1], inertia[i, 2]
    ijx, ijy, ijz = arm_inertia * jx, arm_inertia * jy, arm_inertia * jz
    ctx, cty, ctz = -cross * l1_sin * cos_a, -cross * l1_sin * sin_a, -cross * l1_cos
    # h += J_i f_i + x_i (B_i'' qdot_i^2 + B_i' gamma_i): radial and vertical parts
    arm_force = arm_inertia * gamma - gravity_mass * (
        -l1_sin * (cos_a * gx + sin_a * gy) - l1_cos * gz)
    qd2 = qd * qd
    radial_force = -cross * (qd2 * l1_cos + gamma * l1_sin)
    return (jx, jy, jz, qd, gamma,
            ijx * jx + 2.0 * jx * ctx, ijx * jy + jx * cty + ctx * jy,
            ijx * jz + jx * ctz + ctx * jz, ijy * jy + 2.0 * jy * cty,
            ijy * jz + jy * ctz + cty * jz, ijz * jz + 2.0 * jz * ctz,
            arm_force * jx + radial_force * cos_a, arm_force * jy + radial_force * sin_a,
            arm_force * jz + cross * (qd2 * l1_sin - gamma * l1_cos))


@njit(cache=True, nogil=True)
def arm_closures(point, geometry, closure, atan2_args):
    """The IK closures at ONE point (3,) m: ``closure`` (n, 2) gets (ex, ey) per arm,
    ``atan2_args`` (2, 2n) the arguments of the 2n angles: row 0 (z..., root...), row 1
    (ex..., K...), for numpy's arctan2 (whose SIMD result the batch path has, bit for bit).
    Returns OK or the first arm that cannot reach the point (NaN included).
    """
    n = geometry.shape[0]
    x, y, z = point[0], point[1], point[2]
    for i in range(n):
        ex, ey, big_k, discriminant = _closure(geometry, i, x, y, z)
        if not discriminant >= 0.0:
            return i
        closure[i, 0], closure[i, 1] = ex, ey
        atan2_args[0, i], atan2_args[0, n + i] = z, sqrt(discriminant)
        atan2_args[1, i], atan2_args[1, n + i] = ex, big_k
    return OK


@njit(cache=True, nogil=True)
def point_terms(point, velocity, angles, closure, geometry, inertia, gravity, platform_mass,
                platform_force, q, jacobian, rates, terms):
    """Everything at ONE state (p (3,) m, v (3,) m/s) from the :func:`arm_closures` outputs
    and ``angles`` = arctan2 of its ``atan2_args`` (2n,): q (n,) rad (elbow out: q = -phi -
    copysign(theta, -z)), ``jacobian`` (n, 3) rad/m, ``rates`` (n, 2) (qdot_i rad/s,
    gamma_i rad/s^2) and ``terms`` (9,): M(p) upper triangle (m00 m01 m02 m11 m12 m22) kg
    and h(p, v) (3) N, so that W = M a + h - F_ext.
    """
    n = geometry.shape[0]
    z = point[2]
    vx, vy, vz = velocity[0], velocity[1], velocity[2]
    gx, gy, gz = gravity[0], gravity[1], gravity[2]
    for k in range(9):
        terms[k] = 0.0
    for i in range(n):
        q[i] = -angles[i] - copysign(angles[n + i], -z)
        arm = _arm(geometry, inertia, i, q[i], closure[i, 0], closure[i, 1], z, vx, vy, vz,
                   gx, gy, gz)
        jacobian[i, 0], jacobian[i, 1], jacobian[i, 2] = arm[0], arm[1], arm[2]
        rates[i, 0], rates[i, 1] = arm[3], arm[4]
        for k in range(9):
            terms[k] += arm[5 + k]
    terms[0] += platform_mass
    terms[3] += platform_mass
    terms[5] += platform_mass
    for k in range(3):
        terms[6 + k] -= platform_force[k]


@njit(cache=True, nogil=True)
def jacobian_and_mass(point, geometry, inertia, gravity, platform_mass, platform_force,
                      jacobian, mass):
    """J (n, 3) rad/m into ``jacobian`` and M(p) (3, 3) kg into ``mass`` at ONE point (3,)
    m, from one evaluation of the arms (:func:`point_terms` at rest, the angles from
    math.atan2).  Returns OK or the first arm that cannot reach the point.
    """
    n = geometry.shape[0]
    closure, atan2_args = np.empty((n, 2)), np.empty((2, 2 * n))
    arm = arm_closures(point, geometry, closure, atan2_args)
    if arm != OK:
        return arm
    angles = np.empty(2 * n)
    for k in range(2 * n):
        angles[k] = atan2(atan2_args[0, k], atan2_args[1, k])
    terms = np.empty(9)
    point_terms(point, np.zeros(3), angles, closure, geometry, inertia, gravity, platform_mass,
                platform_force, np.empty(n), jacobian, np.empty((n, 2)), terms)
    mass[0, 0], mass[0, 1], mass[0, 2] = terms[0], terms[1], terms[2]
    mass[1, 0], mass[1, 1], mass[1, 2] = terms[1], terms[3], terms[4]
    mass[2, 0], mass[2, 1], mass[2, 2] = terms[2], terms[4], terms[5]
    return OK


@njit(cache=True, nogil=True)
def _acceleration(x, y, z, vx, vy, vz, tau, force, geometry, inertia, gravity, platform_mass,
                  platform_force, viscous, coulomb, smoothing):
    """pddot = M^-1 (J^T (tau + tau_friction(qdot)) + F_ext - h) at one state, with the
    angles from math.atan2.  Returns (status, ax, ay, az).
    """
    n = geometry.shape[0]
    gx, gy, gz = gravity[0], gravity[1], gravity[2]
    m00 = m01 = m02 = m11 = m12 = m22 = 0.0
    h0 = h1 = h2 = 0.0
    f0, f1, f2 = force[0], force[1], force[2]
    for i in range(n):
        ex, ey, big_k, discriminant = _closure(geometry, i, x, y, z)
        if not discriminant >= 0.0:
            return i, 0.0, 0.0, 0.0
        q = -atan2(z, ex) - copysign(atan2(sqrt(discriminant), big_k), -z)
        (jx, jy, jz, qd, _, a00, a01, a02, a11, a12, a22, b0, b1, b2) = _arm(
            geometry, inertia, i, q, ex, ey, z, vx, vy, vz, gx, gy, gz)
        m00 += a00
        m01 += a01
        m02 += a02
        m11 += a11
        m12 += a12
        m22 += a22
        h0 += b0
        h1 += b1
        h2 += b2
        torque = tau[i] + (-viscous[i] * qd - coulomb[i] * tanh(qd / smoothing))
        f0 += jx * torque
        f1 += jy * torque
        f2 += jz * torque
    ok, ax, ay, az = ldl_solve3(
        m00 + platform_mass, m01, m02, m11 + platform_mass, m12, m22 + platform_mass,
        f0 - (h0 - platform_force[0]), f1 - (h1 - platform_force[1]),
        f2 - (h2 - platform_force[2]))
    return (OK if ok else NOT_POSITIVE_DEFINITE), ax, ay, az


@njit(cache=True, nogil=True)
def forward_dynamics(point, velocity, tau, force, geometry, inertia, gravity, platform_mass,
                     platform_force, viscous, coulomb, smoothing, out):
    """pddot (3,) m/s^2 into ``out`` at (p (3,) m, v (3,) m/s) with joint torques tau (n,)
    N m, an external force (3,) N on the platform, and joint friction tau_f = -viscous qdot
    - coulomb tanh(qdot / smoothing) ((n,) N m s/rad, (n,) N m, rad/s).  Returns the status.
    """
    status, out[0], out[1], out[2] = _acceleration(
        point[0], point[1], point[2], velocity[0], velocity[1], velocity[2], tau, force,
        geometry, inertia, gravity, platform_mass, platform_force, viscous, coulomb, smoothing)
    return status


@njit(cache=True, nogil=True)
def rk4_step(point, velocity, tau, force, dt, geometry, inertia, gravity, platform_mass,
             platform_force, viscous, coulomb, smoothing, out):
    """One classic RK4 step dt (s) of (p, v) under :func:`forward_dynamics` with tau held:
    ``out`` (6,) gets (p, v) after the step.  Every stage and the result must be reachable:
    on an unreachable one, ``out[:3]`` holds that point and the arm is returned.
    """
    x, y, z = point[0], point[1], point[2]
    vx, vy, vz = velocity[0], velocity[1], velocity[2]
    # stage s is at (p + c_s k_p, v + c_s k_v) with (k_p, k_v) the previous stage's (velocity,
    # acceleration), c = (0, dt/2, dt/2, dt); the step adds dt/6 of the weighted sums
    kpx, kpy, kpz, kvx, kvy, kvz = vx, vy, vz, 0.0, 0.0, 0.0
    spx = spy = spz = svx = svy = svz = 0.0
    for stage in range(4):
        c = 0.0 if stage == 0 else (0.5 * dt if stage < 3 else dt)
        weight = 1.0 if stage == 0 or stage == 3 else 2.0
        px, py, pz = x + c * kpx, y + c * kpy, z + c * kpz
        wx, wy, wz = vx + c * kvx, vy + c * kvy, vz + c * kvz
        s, ax, ay, az = _acceleration(px, py, pz, wx, wy, wz, tau, force, geometry, inertia,
                                      gravity, platform_mass, platform_force, viscous,
                                      coulomb, smoothing)
        if s != OK:
            out[0], out[1], out[2] = px, py, pz
            return s
        spx, spy, spz = spx + weight * wx, spy + weight * wy, spz + weight * wz
        svx, svy, svz = svx + weight * ax, svy + weight * ay, svz + weight * az
        kpx, kpy, kpz, kvx, kvy, kvz = wx, wy, wz, ax, ay, az
    sixth = dt / 6.0
    px, py, pz = x + sixth * spx, y + sixth * spy, z + sixth * spz
    out[0], out[1], out[2] = px, py, pz
    # every stage was reachable, but the combination need not be
    for i in range(geometry.shape[0]):
        if not _closure(geometry, i, px, py, pz)[3] >= 0.0:
            return i
    out[3], out[4], out[5] = vx + sixth * svx, vy + sixth * svy, vz + sixth * svz
    return OK


@njit(cache=True, nogil=True)
def gauss_newton_fk(q, arms, start, tolerance, max_iterations, out):
    """Warm-started forward kinematics: minimise sum_i (|p - c_i| - l2_i)^2 over p (m) with
    the sphere centres c_i = B_i(q_i) - d_i, steps dp = (U^T U)^-1 U^T r (U rows the unit
    vectors (p - c_i) / |p - c_i|, r_i = |p - c_i| - l2_i) from ``start`` (3,).

    q (n,) rad; ``arms`` (n, 7) rows (cos a_i, sin a_i, r_b, l1, d_x, d_y, l2).  On
    convergence (|dp| < tolerance m) ``out`` (4,) gets (p, RMS residual of the last
    iteration, m) and True is returned; False when it did not converge or a step was
    degenerate (the caller then runs the full FK).
    """
    n = arms.shape[0]
    x, y, z = start[0], start[1], start[2]
    for _ in range(max_iterations):
        a00 = a01 = a02 = a11 = a12 = a22 = b0 = b1 = b2 = squares = 0.0
        for i in range(n):
            cos_a, sin_a, base_radius, l1, offset_x, offset_y, l2 = (
                arms[i, 0], arms[i, 1], arms[i, 2], arms[i, 3], arms[i, 4], arms[i, 5],
                arms[i, 6])
            reach = base_radius + l1 * cos(q[i])
            dx = x - (cos_a * reach - offset_x)
            dy = y - (sin_a * reach - offset_y)
            dz = z + l1 * sin(q[i])
            dist = sqrt(dx * dx + dy * dy + dz * dz)
            if not dist > 0.0:
                return False
            ux, uy, uz, residual = dx / dist, dy / dist, dz / dist, dist - l2
            a00 += ux * ux
            a01 += ux * uy
            a02 += ux * uz
            a11 += uy * uy
            a12 += uy * uz
            a22 += uz * uz
            b0 += ux * residual
            b1 += uy * residual
            b2 += uz * residual
            squares += residual * residual
        ok, sx, sy, sz = ldl_solve3(a00, a01, a02, a11, a12, a22, b0, b1, b2)
        if not ok:
            return False
        x, y, z = x - sx, y - sy, z - sz
        if sx * sx + sy * sy + sz * sz < tolerance * tolerance:
            out[0], out[1], out[2], out[3] = x, y, z, sqrt(squares / n)
            return True
    return False


@njit(cache=True, nogil=True)
def estimate_state(q, qdot, arms, geometry, inertia, gravity, platform_mass, platform_force,
                   start, tolerance, max_iterations, state, jacobian, mass):
    """The control loop's state estimate in one call: :func:`gauss_newton_fk` from ``start``
    (3,) m, :func:`jacobian_and_mass` there and :func:`least_squares_velocity`.  q, qdot
    (n,) rad, rad/s.  On OK ``state`` (7,) gets (p (3) m, v (3) m/s, RMS loop-closure
    residual m), ``jacobian`` (n, 3) and ``mass`` (3, 3) those at p.  Returns OK, NOT_CONVERGED
    (the caller runs the full FK), an unreachable arm or NOT_POSITIVE_DEFINITE (J^T J
    singular); only OK writes ``state``.
    """
    found = np.empty(4)
    if not gauss_newton_fk(q, arms, start, tolerance, max_iterations, found):
        return NOT_CONVERGED
    status = jacobian_and_mass(found[:3], geometry, inertia, gravity, platform_mass,
                               platform_force, jacobian, mass)
    if status != OK:
        return status
    velocity = np.empty(3)
    if not least_squares_velocity(jacobian, qdot, velocity):
        return NOT_POSITIVE_DEFINITE
    state[0], state[1], state[2] = found[0], found[1], found[2]
    state[3], state[4], state[5] = velocity[0], velocity[1], velocity[2]
    state[6] = found[3]
    return OK


@njit(cache=True, nogil=True)
def task_wrench(reference_position, reference_velocity, feedforward, position, velocity, mass,
                kp, kd, out):
    """The task-space control law W = W_ff + M(p) (Kp (p_ref - p) + Kd (v_ref - v)) into
    ``out`` (3,) N: positions m, velocities m/s, W_ff N (3,); mass (3, 3) kg; kp 1/s^2 and
    kd 1/s (3,).
    """
    a0 = (kp[0] * (reference_position[0] - position[0])
          + kd[0] * (reference_velocity[0] - velocity[0]))
    a1 = (kp[1] * (reference_position[1] - position[1])
          + kd[1] * (reference_velocity[1] - velocity[1]))
    a2 = (kp[2] * (reference_position[2] - position[2])
          + kd[2] * (reference_velocity[2] - velocity[2]))
    for k in range(3):
        out[k] = feedforward[k] + (mass[k, 0] * a0 + mass[k, 1] * a1 + mass[k, 2] * a2)


@njit(cache=True, nogil=True)
def least_squares_velocity(jacobian, qdot, out):
    """v (3,) m/s into ``out`` from the normal equations (J^T J) v = J^T qdot: J (n, 3)
    rad/m, qdot (n,) rad/s.  Returns False when J^T J is not positive definite.
    """
    a00 = a01 = a02 = a11 = a12 = a22 = b0 = b1 = b2 = 0.0
    for i in range(jacobian.shape[0]):
        ax, ay, az, value = jacobian[i, 0], jacobian[i, 1], jacobian[i, 2], qdot[i]
        a00 += ax * ax
        a01 += ax * ay
        a02 += ax * az
        a11 += ay * ay
        a12 += ay * az
        a22 += az * az
        b0 += ax * value
        b1 += ay * value
        b2 += az * value
    ok, out[0], out[1], out[2] = ldl_solve3(a00, a01, a02, a11, a12, a22, b0, b1, b2)
    return ok


@njit(cache=True, nogil=True)
def joint_state(point, velocity, angles, closure, geometry, inertia, gravity, q, qdot):
    """The joint angles q (n,) rad and rates qdot = J(p) v (n,) rad/s at ONE state (p (3,) m,
    v (3,) m/s) from the :func:`arm_closures` outputs and their ``angles``: the q and
    ``rates[:, 0]`` of :func:`point_terms`, bit for bit (the same operations), without the
    mass matrix and bias terms that a sensor reading does not need.
    """
    n = geometry.shape[0]
    z = point[2]
    vx, vy, vz = velocity[0], velocity[1], velocity[2]
    gx, gy, gz = gravity[0], gravity[1], gravity[2]
    for i in range(n):
        q[i] = -angles[i] - copysign(angles[n + i], -z)
        qdot[i] = _arm(geometry, inertia, i, q[i], closure[i, 0], closure[i, 1], z, vx, vy, vz,
                       gx, gy, gz)[3]


@njit(cache=True, nogil=True, error_model='numpy')
def peak_torque_ratio(tau, torque_min, torque_max):
    """max_i of tau_i / torque_max_i (tau_i >= 0) or tau_i / torque_min_i (tau_i < 0): 1 at a
    limit (``Robot.torque_ratio``, its largest entry).  NaN when an entry is NaN; -inf for no
    entries.
    """
    peak = -inf
    for i in range(tau.shape[0]):
        value = tau[i]
        if value != value:
            return value
        ratio = value / torque_max[i] if value >= 0.0 else value / torque_min[i]
        if ratio > peak:
            peak = ratio
    return peak


@njit(cache=True, nogil=True)
def limit_torque(tau, torque_min, torque_max, failed, applied, limited):
    """What the actuators apply for a command tau (n,) N m: ``applied`` (n,) the command
    clipped to [torque_min, torque_max] (n,), 0 where it is not finite or ``failed`` (n,)
    bool; ``limited`` (n,) bool where it was clipped or not finite.
    """
    for i in range(tau.shape[0]):
        value = tau[i]
        finite = value - value == 0.0          # False for inf and NaN
        if not finite:
            value = 0.0
        clipped = min(max(value, torque_min[i]), torque_max[i])
        limited[i] = clipped != value or not finite
        applied[i] = 0.0 if failed[i] else clipped
