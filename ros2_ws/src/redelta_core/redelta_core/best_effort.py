# Copyright 2026 The redelta authors
# SPDX-License-Identifier: Apache-2.0
"""The torque distribution's best effort for a wrench beyond the torque box (numba).

J (n, 3) rad/m, W (3,) N, the box lb <= tau <= ub (n,) N m, D = diag(d) = H^-1 > 0, base
frame.  The best effort (:mod:`redelta_core.distribution`) is lexicographic:

1. the bounded least squares   minimise 1/2 |J^T tau - W|^2  subject to  lb <= tau <= ub,
   whose force F* = J^T tau is unique (the objective is strictly convex in F);
2. among its solutions, the least tau^T H tau.

Stage 1 is solved by a primal active-set method, as BVLS (Stark and Parker, 1995): on the
free torques F it takes the step to the least-squares optimum of the free subproblem,

    dtau_F = D_F J_F (J_F^T D_F J_F)^+ e,   e = W - J^T tau,

the pseudo-inverse (on an orthonormal basis of the free rows' span) because the free torques
often span fewer than 3 directions, and the weights D pick, among the subproblem's optima, the
least D^-1 norm step.  A step that would leave the box stops at the first bound, which joins
the bounds held; a full step ends on the subproblem's optimum, where the gradient g = J (J^T
tau - W) (n,) is checked: a held torque whose g points into the box (g_i < 0 at lb_i, g_i > 0
at ub_i) is freed, the worst first.  It ends when none does: that is the KKT certificate of
stage 1, checked once more at the end.

Stage 2 is answered here only where it has nothing to choose.  g is the same at every
stage-1 optimum (it depends on F* alone), so every optimum holds each torque with g_i != 0 at
the bound g pushes it to.  The torques left, S (g_i = 0, within a generous tolerance, and
lb_i < ub_i), satisfy J_S^T tau_S = F* - J_{not S}^T tau_{not S}; where the rows J_i of S are
linearly independent (|S| <= 3 and a scale-free rank test) that system has one solution, so
the stage-1 torques are the lexicographic optimum.  That is the common case (a wrench beyond
a 3- or 4-arm robot's box, F* on a face, edge or corner of the zonotope J^T [lb, ub]).  With
n = 4 the torques of one force form a segment along the null vector of J^T, and stage 2 is
the least of a parabola on an interval, exact in closed form: it answers every other case of
a 4-arm robot, a realisable W included (then the result is the main QP's optimum).  Where S
is larger with n > 4 (W realisable, or several generators parallel to a face) it returns
NOT_UNIQUE and the caller's general route (DAQP's two stages) answers; where the method does
not end in ``max_iterations`` or its certificate fails, NOT_CONVERGED, with the same
consequence.
"""

import numpy as np
from numba import njit

from . import dual_newton
from .point_kernels import ldl_solve3

OK = 0
NOT_CONVERGED = 1
NOT_UNIQUE = 2

# a free row adds a direction to the range of J_F^T D_F J_F when more than this fraction of
# its length lies outside the earlier rows' span (the rank decision of the pseudo-inverse)
SPAN = 1e-6
# a held torque's gradient must point out of the box by more than this, relative to the
# scale of J^T tau and W, to be freed: rounding in g stays far below it
GRADIENT = 1e-11
# |g_i| up to this (same scale) puts torque i in S: S may only be too large (NOT_UNIQUE, the
# general route answers), never too small
UNDETERMINED = 1e-7


@njit(cache=True, nogil=True)
def _free_step(J, d, free, e, step):
    """step (n,) = D_F J_F (J_F^T D_F J_F)^+ e on the free torques, 0 on the others; False
    where the reduced system is not positive definite (rounding on a near-degenerate set).

    M = J_F^T D_F J_F has the range Q of the free rows J_i, an orthonormal basis of which
    Gram-Schmidt gives (a row adds a direction when more than SPAN of its length is left
    after the earlier ones are taken out); M^+ e = Q (Q^T M Q)^-1 Q^T e, a system of at most
    3 x 3, positive definite on that basis.
    """
    n = J.shape[0]
    basis = np.zeros((3, 3))
    rank = 0
    for i in range(n):
        if not free[i] or rank == 3:
            continue
        v0, v1, v2 = J[i, 0], J[i, 1], J[i, 2]
        length = (v0 * v0 + v1 * v1 + v2 * v2) ** 0.5
        for _ in range(2):              # twice: the second pass removes the first's rounding
            for k in range(rank):
                c = basis[k, 0] * v0 + basis[k, 1] * v1 + basis[k, 2] * v2
                v0, v1, v2 = v0 - c * basis[k, 0], v1 - c * basis[k, 1], v2 - c * basis[k, 2]
        left = (v0 * v0 + v1 * v1 + v2 * v2) ** 0.5
        if left > SPAN * length:
            basis[rank, 0], basis[rank, 1], basis[rank, 2] = v0 / left, v1 / left, v2 / left
            rank += 1
    for i in range(n):
        step[i] = 0.0
    if rank == 0:
        return True
    reduced = np.zeros((3, 3))
    rhs = np.zeros(3)
    for k in range(rank):
        rhs[k] = basis[k, 0] * e[0] + basis[k, 1] * e[1] + basis[k, 2] * e[2]
    for i in range(n):
        if free[i]:
            c0 = basis[0, 0] * J[i, 0] + basis[0, 1] * J[i, 1] + basis[0, 2] * J[i, 2]
            c1 = basis[1, 0] * J[i, 0] + basis[1, 1] * J[i, 1] + basis[1, 2] * J[i, 2]
            c2 = basis[2, 0] * J[i, 0] + basis[2, 1] * J[i, 1] + basis[2, 2] * J[i, 2]
            reduced[0, 0] += d[i] * c0 * c0
            reduced[0, 1] += d[i] * c0 * c1
            reduced[0, 2] += d[i] * c0 * c2
            reduced[1, 1] += d[i] * c1 * c1
            reduced[1, 2] += d[i] * c1 * c2
            reduced[2, 2] += d[i] * c2 * c2
    if rank == 3:
        ok, y0, y1, y2 = ldl_solve3(reduced[0, 0], reduced[0, 1], reduced[0, 2],
                                    reduced[1, 1], reduced[1, 2], reduced[2, 2],
                                    rhs[0], rhs[1], rhs[2])
    elif rank == 2:
        # the same factorisation with an identity third row and column
        ok, y0, y1, y2 = ldl_solve3(reduced[0, 0], reduced[0, 1], 0.0,
                                    reduced[1, 1], 0.0, 1.0, rhs[0], rhs[1], 0.0)
    else:
        ok, y1, y2 = reduced[0, 0] > 0.0, 0.0, 0.0
        y0 = rhs[0] / reduced[0, 0] if ok else 0.0
    if not ok:
        return False
    x0 = y0 * basis[0, 0] + y1 * basis[1, 0] + y2 * basis[2, 0]
    x1 = y0 * basis[0, 1] + y1 * basis[1, 1] + y2 * basis[2, 1]
    x2 = y0 * basis[0, 2] + y1 * basis[1, 2] + y2 * basis[2, 2]
    for i in range(n):
        if free[i]:
            step[i] = d[i] * (J[i, 0] * x0 + J[i, 1] * x1 + J[i, 2] * x2)
    return True


@njit(cache=True, nogil=True)
def _gradient(J, e, g):
    """g (n,) = J (J^T tau - W) = -J e."""
    for i in range(J.shape[0]):
        g[i] = -(J[i, 0] * e[0] + J[i, 1] * e[1] + J[i, 2] * e[2])


@njit(cache=True, nogil=True)
def _independent_rows(J, rows, count):
    """Whether the ``count`` rows J[rows[:count]] are linearly independent: count <= 3 and
    their Gram matrix, padded to 3 x 3 with the identity, passes the dual Newton's rank test
    (:func:`redelta_core.dual_newton.passes_rank_test`).
    """
    if count > 3:
        return False
    gram = np.eye(3)
    for a in range(count):
        for b in range(count):
            ra, rb = rows[a], rows[b]
            gram[a, b] = J[ra, 0] * J[rb, 0] + J[ra, 1] * J[rb, 1] + J[ra, 2] * J[rb, 2]
    return dual_newton._full_rank(gram[0, 0], gram[0, 1], gram[0, 2], gram[1, 1], gram[1, 2],
                                  gram[2, 2])


@njit(cache=True, nogil=True)
def solve_box_least_squares(J, wrench, d, lb, ub, tau, max_iterations):
    """Stage 1 by the active-set method of the module docstring, then the uniqueness test of
    stage 2.  ``tau`` (n,) holds the start on entry (clipped to the box) and the torques on
    return.  lb <= ub (n,), d (n,) > 0.  Returns OK, NOT_UNIQUE or NOT_CONVERGED.
    """
    n = J.shape[0]
    free = np.zeros(n, dtype=np.bool_)
    for i in range(n):
        tau[i] = min(max(tau[i], lb[i]), ub[i])
        free[i] = lb[i] < tau[i] < ub[i]
    e = np.empty(3)
    g = np.empty(n)
    step = np.empty(n)
    freed = -1
    converged = False
    for _ in range(max_iterations):
        e[0], e[1], e[2] = dual_newton._residual_vector(J, wrench, tau)
        if not _free_step(J, d, free, e, step):
            return NOT_CONVERGED
        fraction, blocking = 1.0, -1
        for i in range(n):
            if step[i] > 0.0 and tau[i] + fraction * step[i] > ub[i]:
                fraction, blocking = (ub[i] - tau[i]) / step[i], i
            elif step[i] < 0.0 and tau[i] + fraction * step[i] < lb[i]:
                fraction, blocking = (lb[i] - tau[i]) / step[i], i
        for i in range(n):
            if free[i]:
                tau[i] = min(max(tau[i] + fraction * step[i], lb[i]), ub[i])
        if blocking >= 0:
            if blocking == freed and fraction == 0.0:
                return NOT_CONVERGED        # the torque just freed leaves at once: a cycle
            tau[blocking] = ub[blocking] if step[blocking] > 0.0 else lb[blocking]
            free[blocking] = False
            freed = -1
            continue
        e[0], e[1], e[2] = dual_newton._residual_vector(J, wrench, tau)
        _gradient(J, e, g)
        tolerance = GRADIENT * _scale(J, wrench, tau)
        worst, freed = tolerance, -1
        for i in range(n):
            if free[i] or not lb[i] < ub[i]:
                continue
            into_box = -g[i] if tau[i] <= lb[i] else g[i]
            if into_box > worst:
                worst, freed = into_box, i
        if freed < 0:
            converged = True
            break
        free[freed] = True
    if not converged:
        return NOT_CONVERGED
    # the certificate: inside the box, g = 0 on the free torques, pointing out elsewhere
    scale = _scale(J, wrench, tau)
    rows = np.empty(n, dtype=np.int64)
    count = 0
    for i in range(n):
        if not (lb[i] <= tau[i] <= ub[i]):
            return NOT_CONVERGED
        if not lb[i] < ub[i]:
            continue
        if free[i]:
            if abs(g[i]) > UNDETERMINED * scale:
                return NOT_CONVERGED
        elif (-g[i] if tau[i] <= lb[i] else g[i]) > GRADIENT * scale:
            return NOT_CONVERGED
        if abs(g[i]) <= UNDETERMINED * scale:
            rows[count] = i
            count += 1
    if _independent_rows(J, rows, count):
        return OK
    if n == 4 and _least_norm_on_segment(J, d, lb, ub, tau):
        return OK
    return NOT_UNIQUE


@njit(cache=True, nogil=True)
def _least_norm_on_segment(J, d, lb, ub, tau):
    """Stage 2 for n = 4 from a stage-1 optimum ``tau`` (in place): every torque vector with
    the same force is tau + t z, z the null vector of J^T (z_i = (-1)^i det J without row
    i, so J^T z = 0 by the Laplace expansion of a 4 x 4 with a repeated column), and the box
    cuts t to an interval [t_lo, t_hi] that holds 0.  tau^T H tau along it is a parabola,
    least at t = -sum(h_i tau_i z_i) / sum(h_i z_i^2), clipped to the interval: the exact
    optimum.  False where J has rank < 3 (z = 0: the null space is larger).
    """
    z = np.empty(4)
    for i in range(4):
        r0, r1, r2 = (0, 1, 2) if i == 3 else ((1, 2, 3) if i == 0 else
                                               ((0, 2, 3) if i == 1 else (0, 1, 3)))
        minor = (J[r0, 0] * (J[r1, 1] * J[r2, 2] - J[r1, 2] * J[r2, 1])
                 - J[r0, 1] * (J[r1, 0] * J[r2, 2] - J[r1, 2] * J[r2, 0])
                 + J[r0, 2] * (J[r1, 0] * J[r2, 1] - J[r1, 1] * J[r2, 0]))
        z[i] = -minor if i % 2 else minor
    length = (z[0] * z[0] + z[1] * z[1] + z[2] * z[2] + z[3] * z[3]) ** 0.5
    # the minors are products of three rows of max |J_ij| in [0.5, 1): a null vector this
    # short is rounding, not a direction
    if not length > 1e-9:
        return False
    low, high, slope, curvature = -np.inf, np.inf, 0.0, 0.0
    for i in range(4):
        z[i] /= length
        slope += tau[i] * z[i] / d[i]
        curvature += z[i] * z[i] / d[i]
        if z[i] > 0.0:
            low, high = max(low, (lb[i] - tau[i]) / z[i]), min(high, (ub[i] - tau[i]) / z[i])
        elif z[i] < 0.0:
            low, high = max(low, (ub[i] - tau[i]) / z[i]), min(high, (lb[i] - tau[i]) / z[i])
    t = min(max(-slope / curvature, low), high)
    for i in range(4):
        tau[i] = min(max(tau[i] + t * z[i], lb[i]), ub[i])
    return True


@njit(cache=True, nogil=True)
def _scale(J, wrench, tau):
    """|W|_inf + sum_i max_k |J_ik| |tau_i|: the size of the terms of J^T tau - W."""
    total = max(abs(wrench[0]), abs(wrench[1]), abs(wrench[2]))
    for i in range(J.shape[0]):
        total += max(abs(J[i, 0]), abs(J[i, 1]), abs(J[i, 2])) * abs(tau[i])
    return total


@njit(cache=True, nogil=True)
def solve_scaled(J, wrench, d, lb, ub, tau, max_iterations):
    """:func:`solve_box_least_squares` on J and W scaled by the power of two 2^-e that brings
    max |J_ij| into [0.5, 1) (the same torques, no rounding added; tolerances that see the
    same magnitudes whatever the units).  NOT_CONVERGED at once for a non-finite J or W, a
    J = 0 or a box with lb > ub.
    """
    ok, _, scaled_j, scaled_w = dual_newton.scaled_problem(J, wrench, lb, ub)
    if not ok:
        return NOT_CONVERGED
    return solve_box_least_squares(scaled_j, scaled_w, d, lb, ub, tau, max_iterations)
