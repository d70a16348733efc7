# Copyright 2026 The redelta authors
# SPDX-License-Identifier: Apache-2.0
"""The torque distribution's common cases in one compiled call (numba): the exact closed form,
where a bound is active Newton's method on the dual, and for a wrench beyond the torque box
the lexicographic best effort, with the checks of
:class:`redelta_core.distribution.TorqueDistributor` between them.

    minimise tau^T H tau   subject to  J^T tau = W,  lb <= tau <= ub

J (n, 3) rad/m, W (3,) N, H = diag(h), tau and the box (n,) N m, base frame.  The route is
the one :meth:`TorqueDistributor._solve_qp` takes, step for step:

1. tau* = D J (J^T D J)^-1 W (D = H^-1 with 0 for a disabled arm) by the adjugate of the
   3 x 3 system, with the scale-free rank test det / (a e i) > RANK_TOLERANCE
   (:func:`redelta_core.closed_form.adjugate`), refined once when J^T tau* misses W by more
   than the tolerance 1e-6 N + 1e-10 max |W|;
2. tau* inside the box: it is the optimum (KKT with no active bound): CLOSED_FORM;
3. else, with max |W| within the force bound b = sum_i max_j |J_ij| max(|lb_i|, |ub_i|):
   :func:`redelta_core.dual_newton.solve_scaled`, warm-started, its torques clipped to the
   box and refined on the free set when J^T tau misses W by more than 1e-10 (1 + max |W|):
   DUAL_NEWTON when the equality then holds to the tolerance;
4. where the dual Newton does not converge, or max |W| > b: the best effort of
   :mod:`redelta_core.best_effort` (W brought back along its direction to FAR b when beyond
   it), when it certifies its answer as the lexicographic optimum: BEST_EFFORT where J^T tau
   misses W by more than the tolerance (W is beyond the box), ACTIVE_SET where it realises W
   (a W the dual Newton did not reach, such as one near the edge of what the box realises:
   the lexicographic optimum is then the main QP's).  The caller's warm start is to be
   dropped after either, as the general route drops it.

The minimum-norm method ('pinv') takes steps 1 and 2 with D = 1 on the working arms and the
torque limits as the box: its torques need no scaling there.

Everything else (a rank test that fails, an overflow, a best effort it cannot certify,
non-finite input) returns GENERAL without touching the warm start: the caller's Python route
then handles the call as it always did (DAQP, the best effort, the messages).  Python does the
same arithmetic in another order (numpy's matrix products), so the two routes agree to
rounding, not bit for bit.
"""

from math import isfinite

import numpy as np
from numba import njit

from . import best_effort, dual_newton

CLOSED_FORM = 0
DUAL_NEWTON = 1
GENERAL = 2
BEST_EFFORT = 3
ACTIVE_SET = 4

# the distributor's equality tolerance, 1e-6 N + 1e-10 max |W| (distribution.py)
RESIDUAL_ABSOLUTE = 1e-6
RESIDUAL_RELATIVE = 1e-10
# the QP answer is refined when J^T tau misses W by more than this times 1 + max |W|
REFINE_RELATIVE = 1e-10
# torques within this of a bound count as on it in the refinement (N m)
FREE_MARGIN = 1e-9
# a W beyond this multiple of the force bound is brought back along its direction to it
FAR = 1e6
# steps of the best effort's active-set method (each holds or frees one torque)
BEST_EFFORT_ITERATIONS = 50


@njit(cache=True, nogil=True)
def _shortfall(J, wrench, tau):
    """W - J^T tau (3,) N."""
    r = np.empty(3)
    r[0], r[1], r[2] = dual_newton._residual_vector(J, wrench, tau)
    return r


@njit(cache=True, nogil=True)
def weighted_min_norm(J, wrench, d, tau):
    """tau = D J (J^T D J)^-1 W into ``tau`` (n,), D = diag(d) (0: an arm not working).
    Returns False, leaving ``tau`` undefined, where the adjugate's rank test fails or cannot
    be decided (the threshold underflows) or the solution overflows.
    """
    a, b, c, e, f, i = dual_newton._gram(J, d, np.zeros(J.shape[0], dtype=np.int8), False)
    co_a, co_b, co_c = e * i - f * f, c * f - b * i, b * f - c * e
    det = a * co_a + b * co_b + c * co_c
    if not dual_newton.passes_rank_test(det, a * e * i):
        return False
    co_e, co_f, co_i = a * i - c * c, b * c - a * f, a * e - b * b
    w0, w1, w2 = wrench[0], wrench[1], wrench[2]
    x0 = (co_a * w0 + co_b * w1 + co_c * w2) / det
    x1 = (co_b * w0 + co_e * w1 + co_f * w2) / det
    x2 = (co_c * w0 + co_f * w1 + co_i * w2) / det
    if not (isfinite(x0) and isfinite(x1) and isfinite(x2)):
        return False
    for k in range(J.shape[0]):
        # a working arm's torque; exactly +0 for one that is not (0 * x could be -0)
        tau[k] = d[k] * (J[k, 0] * x0 + J[k, 1] * x1 + J[k, 2] * x2) if d[k] != 0.0 else 0.0
    return True


@njit(cache=True, nogil=True)
def _refined(J, wrench, d, tau, scratch):
    """One step of iterative refinement of ``tau`` in place: tau + D J (J^T D J)^-1 r with
    r = W - J^T tau, kept when it lowers max |J^T tau - W|.  Returns that residual (N).
    """
    r = _shortfall(J, wrench, tau)
    before = max(abs(r[0]), abs(r[1]), abs(r[2]))
    if not weighted_min_norm(J, r, d, scratch):
        return before
    n = J.shape[0]
    candidate = np.empty(n)
    for k in range(n):
        candidate[k] = tau[k] + scratch[k]
    after = dual_newton._residual(J, wrench, candidate)
    if after < before:
        tau[:] = candidate
        return after
    return before


@njit(cache=True, nogil=True)
def _inside(tau, lb, ub):
    for k in range(tau.shape[0]):
        if not (tau[k] >= lb[k] and tau[k] <= ub[k]):
            return False
    return True


@njit(cache=True, nogil=True)
def distribute(J, wrench, d_closed, d_solver, lb, ub, reach, copper, newton, multipliers,
               warm, iterations, tau, out):
    """The distribution of W over the n arms by the route of the module docstring; ``tau``
    (n,) gets the torques.  d_closed (n,): 1 / h_i, 0 for a disabled arm (the closed form);
    d_solver (n,): 1 / h_i for every arm (the dual Newton: a disabled arm has lb = ub = 0);
    reach (n,) N m: max(|torque_min_i|, |torque_max_i|), 0 for a disabled arm; ``newton``:
    whether the dual Newton and the best effort may answer (otherwise an active bound
    returns GENERAL);
    ``multipliers`` (3,) and ``warm``: the dual Newton's warm start, updated only when it
    answered.  ``out`` (4,) gets J^T tau - W (3) N and the copper loss sum_i copper_i
    tau_i^2 (W, copper (n,) = R_i / k_i^2).  Returns CLOSED_FORM, DUAL_NEWTON, BEST_EFFORT,
    ACTIVE_SET or GENERAL.
    """
    n = J.shape[0]
    peak_w = 0.0
    for k in range(3):
        if not isfinite(wrench[k]):
            return GENERAL
        peak_w = max(peak_w, abs(wrench[k]))
    bound = 0.0
    for i in range(n):
        row = 0.0
        for k in range(3):
            if not isfinite(J[i, k]):
                return GENERAL
            row = max(row, abs(J[i, k]))
        bound += row * reach[i]
    tolerance = RESIDUAL_ABSOLUTE + RESIDUAL_RELATIVE * peak_w
    scratch = np.empty(n)
    if not weighted_min_norm(J, wrench, d_closed, tau):
        return GENERAL
    residual = dual_newton._residual(J, wrench, tau)
    if residual > tolerance:
        residual = _refined(J, wrench, d_closed, tau, scratch)
        if residual > tolerance:
            return GENERAL
    if _inside(tau, lb, ub):
        _summary(J, wrench, copper, tau, out)
        return CLOSED_FORM
    if not newton:
        return GENERAL
    if peak_w > bound:
        return _best_effort(J, wrench, d_solver, lb, ub, copper, peak_w, bound, tolerance,
                            tau, out)
    start = multipliers.copy()
    if dual_newton.solve_scaled(J, wrench, d_solver, lb, ub, start, warm, tau,
                                iterations) != dual_newton.OK:
        return _best_effort(J, wrench, d_solver, lb, ub, copper, peak_w, bound, tolerance,
                            tau, out)
    for k in range(n):
        tau[k] = min(max(tau[k], lb[k]), ub[k])
    residual = dual_newton._residual(J, wrench, tau)
    if residual > REFINE_RELATIVE * (1.0 + peak_w):
        free = np.empty(n)
        for k in range(n):
            inside = tau[k] > lb[k] + FREE_MARGIN and tau[k] < ub[k] - FREE_MARGIN
            free[k] = d_closed[k] if inside else 0.0
        candidate = tau.copy()
        residual_before = residual
        if weighted_min_norm(J, _shortfall(J, wrench, tau), free, scratch):
            for k in range(n):
                candidate[k] += scratch[k]
            if _inside(candidate, lb, ub):
                after = dual_newton._residual(J, wrench, candidate)
                if after <= residual_before:
                    tau[:] = candidate
                    residual = after
    if residual > tolerance:
        return GENERAL
    multipliers[:] = start
    _summary(J, wrench, copper, tau, out)
    return DUAL_NEWTON


@njit(cache=True, nogil=True)
def _best_effort(J, wrench, d, lb, ub, copper, peak_w, bound, tolerance, tau, out):
    """Step 4 of the module docstring from the torques in ``tau`` (the closed form or the
    dual Newton's last iterate, clipped): BEST_EFFORT, ACTIVE_SET or GENERAL.
    """
    target = wrench
    if peak_w > FAR * bound:
        target = np.empty(3)
        for k in range(3):
            target[k] = (wrench[k] / peak_w) * (FAR * bound)    # in this order: no underflow
    if best_effort.solve_scaled(J, target, d, lb, ub, tau,
                                BEST_EFFORT_ITERATIONS) != best_effort.OK:
        return GENERAL
    _summary(J, wrench, copper, tau, out)
    if dual_newton._residual(J, wrench, tau) <= tolerance:
        return ACTIVE_SET               # W is realised: the answer is the main QP's optimum
    return BEST_EFFORT


@njit(cache=True, nogil=True)
def _summary(J, wrench, copper, tau, out):
    """``out`` (4,): J^T tau - W (3) N and sum_i copper_i tau_i^2 (W)."""
    r0, r1, r2 = dual_newton._residual_vector(J, wrench, tau)
    out[0], out[1], out[2] = -r0, -r1, -r2
    loss = 0.0
    for k in range(tau.shape[0]):
        loss += copper[k] * tau[k] * tau[k]
    out[3] = loss
