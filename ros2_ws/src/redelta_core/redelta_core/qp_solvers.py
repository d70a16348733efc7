# Copyright 2026 The redelta authors
# SPDX-License-Identifier: Apache-2.0
"""The two box-constrained problems of the torque distribution, with two interchangeable
solvers.  For J (n, 3) (F = J^T tau, base frame), H = diag(h) > 0 and a box lb <= tau <= ub
(N m):

* main:           minimise 1/2 tau^T H tau   subject to  J^T tau = W,  lb <= tau <= ub
* least squares:  minimise 1/2 |J^T tau - W|^2  subject to  lb <= tau <= ub
  (stage 1 of the best effort: the force F* = J^T tau it reaches is unique, the torques are
  not when n > 3)

``DaqpSolver`` (the default): DAQP's dual active-set method.  It ends on the exact active set
of the KKT conditions and solves them by an LDL factorisation, so the answer is the optimum
to rounding whatever the width of the box; with n - 3 null-space dimensions it takes a few
iterations.  The least-squares problem has a singular Hessian J J^T (rank 3); DAQP's
proximal-point iterations solve it, with a fixed proximal weight of 1e-2 (on J scaled to
max |J_ij| in [0.5, 1)): the automatic choice stopped short by up to 1e-5 of the force bound
on far wrenches, 1e-2 ends within 1e-9 of scipy's BVLS on the robots' Jacobians.

``DualNewtonSolver``: the main problem by Newton's method on its 3-D dual, compiled
(:mod:`redelta_core.dual_newton`), warm-started from the previous call's multipliers: exact
like DAQP (its last step lands on the optimum to rounding) in a few microseconds, one or two
steps along a control loop's sequence of problems.  Where it does not converge (a W beyond
the box, or on its boundary, where the dual has no finite optimum) DAQP solves the problem,
and the least-squares problem always goes to DAQP.

``OsqpSolver``: OSQP's ADMM, warm-started, with a fixed sparsity pattern set up once.  Its
answer is accurate to its tolerances (1e-9 scaled), which a narrow box (a rate window of a
few N m) makes coarse in the null space; it is kept as the alternative and for comparison.

Both return (tau or None, status): tau is the raw solver answer (the caller clips it to the
box and polishes the equality), None when the solver found no solution; status is 'solved',
'infeasible' (the box cannot realise W) or the solver's own name for another outcome.
"""

import math
from ctypes import c_int

import daqp
import numpy as np
import osqp
from scipy import sparse

from . import dual_newton, point_kernels

SOLVED = 'solved'
INFEASIBLE = 'infeasible'

_DAQP_EXIT = {1: SOLVED, 2: SOLVED, -1: INFEASIBLE, -2: 'cycling', -3: 'unbounded',
              -4: 'iteration_limit', -5: 'nonconvex', -6: 'initial_infeasible'}
# DAQP's primal tolerance is absolute: torques of 1e-3..1e3 N m kept to 1e-10 N m.
_DAQP_SETTINGS = dict(primal_tol=1e-10, iter_limit=1000)
_DAQP_PROXIMAL = dict(_DAQP_SETTINGS, eps_prox=1e-2)
_EQUALITY = 5            # DAQP sense flag of an equality row

_OSQP_SETTINGS = dict(eps_abs=1e-9, eps_rel=1e-9, polishing=True, polish_refine_iter=5,
                      verbose=False, warm_starting=True, max_iter=20000,
                      eps_prim_inf=1e-7, eps_dual_inf=1e-7)
_OSQP_SOLVED = (osqp.SolverStatus.OSQP_SOLVED, osqp.SolverStatus.OSQP_SOLVED_INACCURATE)
_OSQP_INFEASIBLE = (osqp.SolverStatus.OSQP_PRIMAL_INFEASIBLE,
                    osqp.SolverStatus.OSQP_PRIMAL_INFEASIBLE_INACCURATE)

SOLVERS = ('dual_newton', 'daqp', 'osqp')
# the steps Newton's method on the dual may take before DAQP takes over: 1-5 suffice for the
# feasible problems of the bench, and an infeasible one would run to the limit
DUAL_NEWTON_ITERATIONS = 20


def power_of_two_scaled(J, *arrays):
    """(J, *arrays), each times the power of two 2^-e that brings max |J_ij| into [0.5, 1)
    (e = 0 for J = 0).  J^T tau = W is unchanged by a common scale of J and W, a power of two
    adds no rounding, and a solver's absolute tolerances then see the same magnitudes whatever
    the units of J.  Scaled by exponent (np.ldexp), not by multiplying with 2^-e, which itself
    overflows for a J below 2^-1023; an entry beyond the float range becomes inf.
    """
    exponent = math.frexp(float(np.max(np.abs(J))))[1]
    with np.errstate(over='ignore'):
        return tuple(np.ldexp(a, -exponent) for a in (J,) + arrays)


def make_solver(name, n, h):
    """The solver ``name`` (one of SOLVERS) for n actuators and weights h (n,)."""
    if name == 'dual_newton':
        return DualNewtonSolver(n, h)
    if name == 'daqp':
        return DaqpSolver(n, h)
    if name == 'osqp':
        return OsqpSolver(n, h)
    raise ValueError(f"qp_solver: expected one of {list(SOLVERS)}, got {name!r}")


class DaqpSolver:
    """DAQP, one call per problem (no state but the buffers)."""

    name = route = 'daqp'

    def __init__(self, n, h):
        self.n = n
        self._sense_main = np.array([0] * n + [_EQUALITY] * 3, dtype=c_int)
        self._sense_box = np.zeros(n, dtype=c_int)
        self._no_rows = np.zeros((0, n))
        self._zero = np.zeros(n)
        self._upper = np.zeros(n + 3)
        self._lower = np.zeros(n + 3)
        self.set_weights(h)

    def set_weights(self, h):
        self._hessian = np.diag(np.asarray(h, dtype=float))

    def reset(self):
        """Nothing is carried from one call to the next."""

    def solve(self, J, wrench, lb, ub):
        n = self.n
        J, wrench = power_of_two_scaled(J, wrench)
        self._upper[:n], self._lower[:n] = ub, lb
        self._upper[n:] = self._lower[n:] = wrench
        x, _, flag, _ = daqp.solve(self._hessian, self._zero, np.ascontiguousarray(J.T),
                                   self._upper, self._lower, self._sense_main,
                                   **_DAQP_SETTINGS)
        status = _DAQP_EXIT.get(flag, f'exit_{flag}')
        return (np.array(x) if status == SOLVED else None), status

    def least_squares(self, J, wrench, lb, ub):
        J, wrench = power_of_two_scaled(J, wrench)
        x, _, flag, _ = daqp.solve(J @ J.T, -(J @ wrench), self._no_rows,
                                   np.array(ub, dtype=float), np.array(lb, dtype=float),
                                   self._sense_box, **_DAQP_PROXIMAL)
        status = _DAQP_EXIT.get(flag, f'exit_{flag}')
        return (np.array(x) if status == SOLVED else None), status


class DualNewtonSolver:
    """The main problem by :func:`redelta_core.dual_newton.solve_box_qp`, DAQP where it does
    not converge and for the least-squares problem.  ``route`` names the solver that
    answered the last main problem ('dual_newton' or 'daqp').
    """

    name = 'dual_newton'

    def __init__(self, n, h):
        self.n = n
        self._fallback = DaqpSolver(n, h)
        #: the warm start: lambda (3,) of the last solve (unscaled J and W), and whether it
        #: holds one; a compiled caller (redelta_core.distribution_kernel) passes both on
        self.multipliers = np.zeros(3)
        self.warm = False
        self._tau = np.empty(n)
        self.route = self.name
        self.set_weights(h)

    def set_weights(self, h):
        #: d = 1 / h (n,), the weights of the dual
        self.d = 1.0 / np.array(h, dtype=float)
        self._fallback.set_weights(h)
        self.warm = False

    def reset(self):
        """Forget the warm start."""
        self.warm = False

    def answered(self):
        """Record that the dual Newton answered a main problem solved outside
        :meth:`solve` (``multipliers`` updated by the caller).
        """
        self.warm = True
        self.route = self.name

    def solve(self, J, wrench, lb, ub):
        kernel_array = point_kernels.kernel_array
        status = dual_newton.solve_scaled(
            kernel_array(J), kernel_array(wrench), self.d, kernel_array(lb), kernel_array(ub),
            self.multipliers, self.warm, self._tau, DUAL_NEWTON_ITERATIONS)
        if status == dual_newton.OK:
            self.answered()
            return self._tau.copy(), SOLVED
        self.warm = False
        self.route = self._fallback.name
        return self._fallback.solve(J, wrench, lb, ub)

    def least_squares(self, J, wrench, lb, ub):
        return self._fallback.least_squares(J, wrench, lb, ub)


class OsqpSolver:
    """OSQP, both problems set up once with a fixed sparsity pattern and warm-started."""

    name = route = 'osqp'

    def __init__(self, n, h):
        self.n = n
        # main: x = tau; A = [J^T; I_n] stored column by column (tau_j: rows 0, 1, 2 =
        # J[j, :], row 3 + j = 1), so its data is the (n, 4) buffer below, flattened.
        self._ax = np.ones((n, 4))
        indices = np.column_stack([np.tile([0, 1, 2], (n, 1)), 3 + np.arange(n)]).ravel()
        a_main = sparse.csc_matrix((self._ax.ravel().copy(), indices, 4 * np.arange(n + 1)),
                                   shape=(n + 3, n))
        self._lower = np.zeros(n + 3)
        self._upper = np.zeros(n + 3)
        p_main = sparse.csc_matrix((np.ones(n), np.arange(n), np.arange(n + 1)), shape=(n, n))
        self._qp = osqp.OSQP()
        self._qp.setup(p_main, np.zeros(n), a_main, -np.ones(n + 3), np.ones(n + 3),
                       **_OSQP_SETTINGS)
        # least squares: x = (tau, s), min |s|^2 s.t. J^T tau - s = W, box on tau.
        self._ax_lsq = np.ones(4 * n + 3)
        self._ax_lsq[4 * n:] = -1.0
        idx_lsq = np.concatenate([indices, [0, 1, 2]])
        ptr_lsq = np.concatenate([4 * np.arange(n + 1), 4 * n + np.arange(1, 4)])
        a_lsq = sparse.csc_matrix((self._ax_lsq.copy(), idx_lsq, ptr_lsq), shape=(n + 3, n + 3))
        p_lsq = sparse.csc_matrix((np.ones(3), np.arange(n, n + 3),
                                   np.concatenate([np.zeros(n + 1, dtype=int), [1, 2, 3]])),
                                  shape=(n + 3, n + 3))
        self._lsq = osqp.OSQP()
        self._lsq.setup(p_lsq, np.zeros(n + 3), a_lsq, -np.ones(n + 3), np.ones(n + 3),
                        **_OSQP_SETTINGS)
        self.set_weights(h)

    def set_weights(self, h):
        self._qp.update(Px=np.asarray(h, dtype=float).copy())

    def reset(self):
        """Forget the warm start."""
        self._qp.warm_start(x=np.zeros(self.n), y=np.zeros(self.n + 3))
        self._lsq.warm_start(x=np.zeros(self.n + 3), y=np.zeros(self.n + 3))

    @staticmethod
    def _result(result, count):
        status = osqp.SolverStatus(result.info.status_val)
        if status in _OSQP_SOLVED and np.all(np.isfinite(result.x)):
            return result.x[:count].copy(), SOLVED
        return None, INFEASIBLE if status in _OSQP_INFEASIBLE else status.name

    def solve(self, J, wrench, lb, ub):
        J, wrench = power_of_two_scaled(J, wrench)
        self._ax[:, :3] = J
        self._lower[:3] = self._upper[:3] = wrench
        self._lower[3:], self._upper[3:] = lb, ub
        self._qp.update(Ax=self._ax.ravel(), l=self._lower, u=self._upper)
        return self._result(self._qp.solve(raise_error=False), self.n)

    def least_squares(self, J, wrench, lb, ub):
        n = self.n
        J, wrench = power_of_two_scaled(J, wrench)
        columns = self._ax_lsq[:4 * n].reshape(n, 4)
        columns[:, :3] = J
        columns[:, 3] = 1.0
        lower = np.concatenate([wrench, lb])
        upper = np.concatenate([wrench, ub])
        self._lsq.update(Ax=self._ax_lsq, l=lower, u=upper)
        return self._result(self._lsq.solve(raise_error=False), n)
