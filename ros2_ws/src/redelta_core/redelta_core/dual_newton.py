# Copyright 2026 The redelta authors
# SPDX-License-Identifier: Apache-2.0
"""The torque distribution's main QP by Newton's method on its 3-D dual (compiled, numba).

    minimise 1/2 tau^T H tau   subject to  J^T tau = W,  lb <= tau <= ub

with H = diag(h) > 0, J (n, 3) rad/m, W (3,) N, the box (n,) N m.  With multipliers lambda
(3,) for the equality, the KKT conditions say that every torque is its own unconstrained
optimum clipped to its box:

    tau_i(lambda) = clip(d_i J_i . lambda, lb_i, ub_i),   d_i = 1 / h_i

and lambda maximises the concave, piecewise quadratic dual function

    g(lambda) = lambda . W + sum_i (1/2 h_i tau_i^2 - (J_i . lambda) tau_i),
    grad g = W - J^T tau(lambda).

Each Newton step solves (J_F^T D_F J_F) dlambda = W - J^T tau(lambda) over the free torques
F (strictly inside their box at lambda), a 3 x 3 system, with a backtracking line search on g.
On its final active set the dual is an exact quadratic, so the last full step lands on the
optimum to rounding: the answer is exact, as DAQP's (its active set is the same KKT point:
the QP is strictly convex).  With n - 3 <= 3 null-space dimensions a few steps suffice.

It returns NOT_CONVERGED instead of guessing when the free torques stop spanning 3-D (a
singular step, typical of a W on the boundary of what the box can realise) or after
``max_iterations``; an infeasible W (beyond the box) makes g unbounded and ends the same
way.  :class:`redelta_core.qp_solvers.DualNewtonSolver` then hands the problem to DAQP.
"""

import sys
from math import frexp, isfinite, ldexp

import numpy as np

from numba import njit

from .linalg3 import RANK_TOLERANCE
from .point_kernels import OK, ldl_solve3

NOT_CONVERGED = 1
_SMALLEST_NORMAL = sys.float_info.min
# |J^T tau - W| at which the iteration ends, relative to 1 + max |W| (the problem is scaled
# by the caller to max |J_ij| in [0.5, 1)); the full step on the final active set reaches
# rounding, far below it
RESIDUAL = 1e-13
# a full step that keeps every torque on its side ends the iteration when it also leaves
# |J^T tau - W| below this, relative to 1 + max |W| (rounding times the condition of J)
EXACT_RESIDUAL = 1e-9
MAX_HALVINGS = 30
ARMIJO = 1e-4
# J_F^T D_F J_F + damping J^T D J, tried in this order until the line search finds ascent:
# the exact Newton step first; where the free torques do not span 3-D (g is linear along
# the missing directions up to the next breakpoint), Levenberg-Marquardt-like damped steps
DAMPING = (0.0, 1e-6, 1e-3, 1.0)


@njit(cache=True, nogil=True)
def _torques(J, d, lb, ub, l0, l1, l2, tau, side):
    """tau(lambda) into ``tau``, each torque's side into ``side`` (-1 clipped to lb, +1 to ub,
    0 free) and g(lambda) without the lambda . W term, which it returns.
    """
    value = 0.0
    for i in range(J.shape[0]):
        s = J[i, 0] * l0 + J[i, 1] * l1 + J[i, 2] * l2
        t = d[i] * s
        side[i] = 0
        if t < lb[i]:
            t, side[i] = lb[i], -1
        elif t > ub[i]:
            t, side[i] = ub[i], 1
        tau[i] = t
        value += 0.5 * t * t / d[i] - s * t
    return value


@njit(cache=True, nogil=True)
def _gram(J, d, side, free_only):
    """Upper triangle of J_F^T D_F J_F over the free torques (``free_only``: side 0), or of
    J^T D J over all of them.
    """
    a00 = a01 = a02 = a11 = a12 = a22 = 0.0
    for i in range(J.shape[0]):
        if free_only and side[i] != 0:
            continue
        jx, jy, jz, di = J[i, 0], J[i, 1], J[i, 2], d[i]
        a00 += di * jx * jx
        a01 += di * jx * jy
        a02 += di * jx * jz
        a11 += di * jy * jy
        a12 += di * jy * jz
        a22 += di * jz * jz
    return a00, a01, a02, a11, a12, a22


@njit(cache=True, nogil=True)
def _residual_vector(J, wrench, tau):
    """W - J^T tau (3 floats)."""
    r0, r1, r2 = wrench[0], wrench[1], wrench[2]
    for i in range(J.shape[0]):
        r0 -= J[i, 0] * tau[i]
        r1 -= J[i, 1] * tau[i]
        r2 -= J[i, 2] * tau[i]
    return r0, r1, r2


@njit(cache=True, nogil=True)
def _residual(J, wrench, tau):
    """max |W - J^T tau|."""
    r0, r1, r2 = _residual_vector(J, wrench, tau)
    return max(abs(r0), abs(r1), abs(r2))


@njit(cache=True, nogil=True)
def _same_sides(side, other):
    for i in range(side.shape[0]):
        if side[i] != other[i]:
            return False
    return True


@njit(cache=True, nogil=True)
def passes_rank_test(det, diagonal):
    """The scale-free rank test det / diagonal > RANK_TOLERANCE of a symmetric positive
    semi-definite matrix (diagonal: the product of its diagonal, Hadamard's bound on det),
    decided only where the threshold RANK_TOLERANCE * diagonal is a normal float: below it a
    rounding-level det would pass, so the test fails there.
    """
    threshold = RANK_TOLERANCE * diagonal
    return det > threshold and threshold >= _SMALLEST_NORMAL


@njit(cache=True, nogil=True)
def _full_rank(a00, a01, a02, a11, a12, a22):
    """:func:`passes_rank_test` of a symmetric positive semi-definite 3 x 3 matrix (upper
    triangle): the exact Newton step needs J_F^T D_F J_F of rank 3.
    """
    det = (a00 * (a11 * a22 - a12 * a12) - a01 * (a01 * a22 - a02 * a12)
           + a02 * (a01 * a12 - a02 * a11))
    return passes_rank_test(det, a00 * a11 * a22)


@njit(cache=True, nogil=True)
def solve_box_qp(J, wrench, d, lb, ub, multipliers, warm, tau, max_iterations):
    """Newton's method on the dual (module docstring); ``tau`` (n,) gets the torques and
    ``multipliers`` (3,) the optimal lambda.  It starts from ``multipliers`` when ``warm``
    (the previous solve's: a control loop's problems change little), else from the lambda
    of the unconstrained weighted minimum norm, (J^T D J)^-1 W.  d (n,) = 1 / h > 0;
    lb <= ub (n,).  Returns OK or NOT_CONVERGED.

    It ends with OK when |J^T tau - W| is below RESIDUAL, or after a full Newton step that
    kept every torque on its side: the dual is then one quadratic between the two points,
    so the step landed on its maximum, and the sides are the KKT conditions (free torques
    inside the box, clipped ones pushed outwards), however ill-conditioned J is.  Where the
    exact step fails (the free torques do not span 3-D, or it finds no ascent) the step is
    damped with J^T D J (DAMPING), still an ascent direction.
    """
    n = J.shape[0]
    w0, w1, w2 = wrench[0], wrench[1], wrench[2]
    scale = 1.0 + max(abs(w0), abs(w1), abs(w2))
    tolerance, exact_tolerance = RESIDUAL * scale, EXACT_RESIDUAL * scale
    side = np.zeros(n, dtype=np.int8)
    trial_side = np.zeros(n, dtype=np.int8)
    trial_tau = np.empty(n)
    full = _gram(J, d, side, False)
    if warm:
        l0, l1, l2 = multipliers[0], multipliers[1], multipliers[2]
    else:
        ok, l0, l1, l2 = ldl_solve3(full[0], full[1], full[2], full[3], full[4], full[5],
                                    w0, w1, w2)
        if not ok:
            return NOT_CONVERGED
    value = l0 * w0 + l1 * w1 + l2 * w2 + _torques(J, d, lb, ub, l0, l1, l2, tau, side)
    for _ in range(max_iterations):
        r0, r1, r2 = _residual_vector(J, wrench, tau)
        if max(abs(r0), abs(r1), abs(r2)) <= tolerance:
            multipliers[0], multipliers[1], multipliers[2] = l0, l1, l2
            return OK
        a00, a01, a02, a11, a12, a22 = _gram(J, d, side, True)
        accepted = exact = False
        for damping in DAMPING:
            if damping == 0.0 and not _full_rank(a00, a01, a02, a11, a12, a22):
                continue
            ok, s0, s1, s2 = ldl_solve3(
                a00 + damping * full[0], a01 + damping * full[1], a02 + damping * full[2],
                a11 + damping * full[3], a12 + damping * full[4], a22 + damping * full[5],
                r0, r1, r2)
            if not ok:
                continue
            slope = s0 * r0 + s1 * r1 + s2 * r2      # grad g . dlambda > 0: an ascent step
            step = 1.0
            for _ in range(MAX_HALVINGS):
                t0, t1, t2 = l0 + step * s0, l1 + step * s1, l2 + step * s2
                trial = t0 * w0 + t1 * w1 + t2 * w2 + _torques(J, d, lb, ub, t0, t1, t2,
                                                               trial_tau, trial_side)
                if damping == 0.0 and step == 1.0:
                    exact = (_same_sides(side, trial_side)
                             and _residual(J, wrench, trial_tau) <= exact_tolerance)
                if exact or trial >= value + ARMIJO * step * slope:
                    accepted = True
                    break
                step *= 0.5
            if accepted:
                break
        if not accepted:
            return NOT_CONVERGED
        l0, l1, l2, value = t0, t1, t2, trial
        for i in range(n):
            tau[i], side[i] = trial_tau[i], trial_side[i]
        if exact:
            multipliers[0], multipliers[1], multipliers[2] = l0, l1, l2
            return OK
    return NOT_CONVERGED


@njit(cache=True, nogil=True)
def scaled_problem(J, wrench, lb, ub):
    """(ok, e, J 2^-e, W 2^-e): J (n, 3) and W (3,) scaled by the power of two that brings
    max |J_ij| into [0.5, 1), by exponent (no rounding added).  ok is False, and the arrays
    unset, for a non-finite J or W, a J = 0 or a box with lb > ub.
    """
    n = J.shape[0]
    scaled_j = np.empty((n, 3))
    scaled_w = np.empty(3)
    peak = 0.0
    for i in range(n):
        if not lb[i] <= ub[i]:
            return False, 0, scaled_j, scaled_w
        for k in range(3):
            if not isfinite(J[i, k]):
                return False, 0, scaled_j, scaled_w
            peak = max(peak, abs(J[i, k]))
    for k in range(3):
        if not isfinite(wrench[k]):
            return False, 0, scaled_j, scaled_w
    if peak == 0.0:
        return False, 0, scaled_j, scaled_w
    exponent = frexp(peak)[1]
    for k in range(3):
        scaled_w[k] = ldexp(wrench[k], -exponent)
        for i in range(n):
            scaled_j[i, k] = ldexp(J[i, k], -exponent)
    return True, exponent, scaled_j, scaled_w


@njit(cache=True, nogil=True)
def solve_scaled(J, wrench, d, lb, ub, multipliers, warm, tau, max_iterations):
    """:func:`solve_box_qp` on J and W scaled by the power of two 2^-e that brings max |J_ij|
    into [0.5, 1) (as :func:`redelta_core.qp_solvers.power_of_two_scaled`: the same
    torques, exact, and tolerances that see the same magnitudes whatever the units of J);
    ``multipliers`` are those of the unscaled problem (lambda' = 2^e lambda).  Returns
    NOT_CONVERGED at once for non-finite J or W or a box with lb > ub.
    """
    ok, exponent, scaled_j, scaled_w = scaled_problem(J, wrench, lb, ub)
    if not ok:
        return NOT_CONVERGED
    start = np.empty(3)
    for k in range(3):
        start[k] = ldexp(multipliers[k], exponent)
    status = solve_box_qp(scaled_j, scaled_w, d, lb, ub, start, warm, tau, max_iterations)
    if status == OK:
        for k in range(3):
            multipliers[k] = ldexp(start[k], -exponent)
    return status
