# Copyright 2026 The redelta authors
# SPDX-License-Identifier: Apache-2.0
"""Redundancy resolution: the actuator torques tau (N m) that realise a platform wrench W (N).

With n >= 3 arms every tau with J(p)^T tau = W moves the platform the same way (J: (n, 3),
qdot = J pdot, so F = J^T tau by virtual work; base frame, SI units).  The choice among them is
the redundancy (docs/model.md, "Torque distribution"):

* ``method='pinv'``: tau = J (J^T J)^-1 W, the minimum-norm solution (the classic choice).
* ``method='qp'``: the quadratic program::

      minimise    tau^T H tau                       H = diag(h), h > 0
      subject to  J^T tau = W
                  lb <= tau <= ub

  where the box [lb, ub] collects the torque limits [torque_min, torque_max], the optional rate
  limit |tau - tau_prev| <= dtau, the optional preload band (tau_i sign(pre_i) >= |pre_i|) and
  the disabled actuators (lb = ub = 0).  ``weighting='energy'`` takes h_i = R_i / k_i^2, so
  tau^T H tau is the copper loss sum R_i (tau_i / k_i)^2 in W; ``'capacity'`` takes
  h_i = 1 / tau_max_i^2 (the torques relative to each motor's size); an array is an explicit
  diagonal.

Fast path (exact, not an approximation): when no bound is active the KKT conditions of the QP
are solved in closed form by the weighted minimum-norm solution
tau* = D J (J^T D J)^-1 W with D = H^-1 (disabled actuators: D_ii = 0).  If tau* satisfies every
bound it *is* the QP optimum, so a QP solver (:mod:`.qp_solvers`: by default Newton's method
on the 3-D dual, exact, with DAQP's exact active set where it does not converge; DAQP or
OSQP alone as the alternatives) is called only when some bound is active.  The closed form
and the dual Newton, with the checks between them, run as one compiled call
(:mod:`.distribution_kernel`), as does 'pinv' where its minimum norm needs no scaling;
whatever that call does not realise exactly goes the general route below, in Python.

Best effort: when W cannot be realised inside the box the result is lexicographic: first the
torques inside the box that minimise |J^T tau - W|^2 (the force achieved, F* = J^T tau, is
unique since the objective is strictly convex in F), then, among those, the one minimising
tau^T H tau.  With the default solver it is compiled too (:mod:`.best_effort`: an active-set
bounded least squares, answering where stage 2 has a single candidate or, for n = 4, a
segment); the rest goes to DAQP's two stages.  A wrench beyond 1e6 times the largest force the
working actuators can produce, b = sum_i max_j |J_ij| max(|torque_min_i|, |torque_max_i|) (so
|J^T tau|_inf <= b inside the limits), is first brought back along its own direction to that
distance D = 1e6 b: the solver, whose tolerances are relative to the data (OSQP cannot even
represent bounds beyond 1e30), never sees the raw number, and the result no longer depends on
the magnitude.  The least-squares optimum at distance D pushes along W within |F|_max^2 / (2 D)
<= 1.5e-6 b of the most the torque box allows (the limit as the distance grows).  'pinv' does
the same only where its minimum-norm torques would overflow: its saturated result depends on
the direction of W alone.

Never raises inside :meth:`TorqueDistributor.solve` for bad numbers: the returned torques are
always finite and inside [torque_min, torque_max] (disabled actuators exactly 0), and the
:class:`DistributionStatus` says what happened.
"""

import math
import time

from typing import TYPE_CHECKING, Iterable, Optional, Union

import numpy as np
from numpy.typing import ArrayLike

from .errors import UnreachableError
from . import distribution_kernel
from .closed_form import weighted_min_norm
from .distribution_input import float_array, validated_input
from .distribution_result import DistributionResult, DistributionStatus, weighting_diagonal
from .point_kernels import kernel_input
from .qp_solvers import DUAL_NEWTON_ITERATIONS, INFEASIBLE, SOLVERS, make_solver

if TYPE_CHECKING:
    from .robot import Robot

# Equality residual under which J^T tau = W counts as realised: 1e-6 N plus 1e-10 |W|_inf
# (for |W| up to 10^4 N that is within 2e-6 N; beyond, double precision itself limits it).
# One definition with the compiled route's, which applies the same checks.
_RESIDUAL_TOLERANCE = distribution_kernel.RESIDUAL_ABSOLUTE
_RESIDUAL_RELATIVE = distribution_kernel.RESIDUAL_RELATIVE


# Wrenches beyond this multiple of the force bound are brought back to it (module docstring).
_FAR = distribution_kernel.FAR


def _tolerance(wrench):
    return _RESIDUAL_TOLERANCE + _RESIDUAL_RELATIVE * float(np.max(np.abs(wrench)))


def _beyond_message(wrench, residual):
    w0, w1, w2 = wrench.tolist()
    return (f'W = [{w0:.6g}, {w1:.6g}, {w2:.6g}] N is beyond the torque box: least-squares '
            f'best effort, residual {residual:.6g} N')


class TorqueDistributor:
    """Torque distribution for one robot: ``solve(p, W)`` -> :class:`DistributionResult`.

    Parameters
    ----------
    robot : Robot
    method : 'pinv' or 'qp' (see module docstring).
    weighting : 'energy', 'capacity' or (n,) positive diagonal of H (qp only).
    rate_limit : None, float or (n,) N m per solve: |tau - tau_prev| <= dtau, tau_prev being the
        torques returned by the previous call (any status; zeros after invalid input).  In
        'pinv' the min-norm torques are clipped to the rate window.
    preload : None or (n,) signed N m: actuator i keeps tau_i sign(pre_i) >= |pre_i| (against
        gear backlash); 0 = no band.  qp only ('pinv' has no null space to use, it ignores it).
    disabled : indices of actuators held at exactly 0 N m (failed or switched off).
    qp_solver : 'dual_newton' (exact, Newton's method on the 3-D dual with DAQP where it does
        not converge; the default), 'daqp' (exact active set) or 'osqp'
        (:mod:`.qp_solvers`), for the calls where a bound is active.
    """

    def __init__(self, robot: 'Robot', method: str = 'qp',
                 weighting: Union[str, ArrayLike] = 'energy',
                 rate_limit: Optional[ArrayLike] = None, preload: Optional[ArrayLike] = None,
                 disabled: Iterable[int] = (), qp_solver: str = 'dual_newton') -> None:
        self.robot = robot
        n = self.n = robot.n
        self.torque_min = np.array(robot.torque_min, dtype=float)
        self.torque_max = np.array(robot.torque_max, dtype=float)
        self._copper = np.asarray(robot.winding_resistance / robot.torque_constant**2,
                                  dtype=float)
        self._rate = None
        if rate_limit is not None:
            rate = np.broadcast_to(np.asarray(rate_limit, dtype=float), (n,)).copy()
            if not np.all(np.isfinite(rate)) or np.any(rate <= 0.0):
                raise ValueError(f'rate_limit: expected a positive N m per solve (scalar or '
                                 f'{n} values), got {rate_limit!r}')
            self._rate = rate
        pre = np.zeros(n) if preload is None else np.asarray(preload, dtype=float)
        if pre.shape != (n,) or not np.all(np.isfinite(pre)):
            raise ValueError(f'preload: expected {n} finite signed torques (N m), got {preload!r}')
        if np.any(pre > self.torque_max) or np.any(pre < self.torque_min):
            raise ValueError(f'preload: {pre.tolist()} N m exceeds the torque limits '
                             f'[{self.torque_min.tolist()}, {self.torque_max.tolist()}]')
        self._preload = pre
        self._pre_lo = np.where(pre > 0.0, pre, -np.inf)
        self._pre_hi = np.where(pre < 0.0, pre, np.inf)
        self._tau_prev: Optional[np.ndarray] = None

        if qp_solver not in SOLVERS:
            raise ValueError(f"qp_solver: expected one of {list(SOLVERS)}, got {qp_solver!r}")
        self.qp_solver = qp_solver
        self._solver = make_solver(qp_solver, n, np.ones(n))
        self._no_multipliers = np.zeros(3)      # the compiled call's, when not dual_newton

        #: Use the exact closed form when no bound is active (True); False sends every qp
        #: solve through the QP solver (for tests and benchmarks of the solver itself).
        self.fast_path = True
        #: Try the compiled route (:mod:`.distribution_kernel`) first (True); False takes the
        #: Python route for every call (for tests and benchmarks of the route itself).
        self.compiled_route = True
        self._active = np.ones(n, dtype=bool)
        self.method: Optional[str] = None
        self.set_method(method)
        self.weighting: Union[str, np.ndarray, None] = None
        self.set_weighting(weighting)
        self.set_disabled(disabled)

    # ------------------------------------------------------------------ configuration
    def set_method(self, method: str) -> None:
        """Switch between 'pinv' and 'qp' (no rebuild: both share the set-up problems)."""
        if method not in ('pinv', 'qp'):
            raise ValueError(f"method: expected 'pinv' or 'qp', got {method!r}")
        self.method = method

    def set_weighting(self, weighting: Union[str, ArrayLike]) -> None:
        """Change H ('energy', 'capacity' or (n,) diagonal); updates P of the QP once."""
        h = weighting_diagonal(self.robot, weighting)
        # The argmin is invariant to a positive scale of H; normalising keeps the solver's
        # tolerances meaningful whatever the units of an explicit diagonal.
        self._h = h / np.max(h)
        self._hinv = 1.0 / self._h
        self._solver.set_weights(self._h)
        self.weighting = weighting if isinstance(weighting, str) else h
        self._update_masks()

    def set_disabled(self, indices: Iterable[int]) -> None:
        """Hold the actuators ``indices`` at exactly 0 N m (others enabled); bounds only."""
        idx = np.asarray(list(indices), dtype=int).ravel()
        if np.any(idx < 0) or np.any(idx >= self.n):
            raise ValueError(f'disabled: actuator indices must lie in 0..{self.n - 1}, '
                             f'got {idx.tolist()}')
        active = np.ones(self.n, dtype=bool)
        active[idx] = False
        self._active = active
        self.disabled = tuple(sorted(set(idx.tolist())))
        self._update_masks()

    def _update_masks(self):
        if not hasattr(self, '_hinv'):
            return
        act = self._active
        self._d_qp = np.where(act, self._hinv, 0.0)
        self._d_pinv = act.astype(float)
        self._hard_lo = np.where(act, self.torque_min, 0.0)
        self._hard_hi = np.where(act, self.torque_max, 0.0)
        self._static_lo = np.where(act, np.maximum(self.torque_min, self._pre_lo), 0.0)
        self._static_hi = np.where(act, np.minimum(self.torque_max, self._pre_hi), 0.0)
        self._n_active = int(np.count_nonzero(act))
        self._torque_reach = np.where(act, np.maximum(-self.torque_min, self.torque_max), 0.0)

    def _force_bound(self, J, wrench):
        """(bound, target): bound = sum_i max_j |J_ij| max(|torque_min_i|, |torque_max_i|) over
        the working actuators, N, so that |J^T tau|_inf <= bound inside the torque limits;
        target = ``wrench``, brought back along its direction to _FAR * bound when beyond.
        """
        bound = float(np.max(np.abs(J), axis=1) @ self._torque_reach)
        peak = float(np.max(np.abs(wrench)))
        if peak <= _FAR * bound:
            return bound, wrench
        return bound, (wrench / peak) * (_FAR * bound)      # in this order: no underflow

    def reset(self) -> None:
        """Forget tau_prev (rate limit) and the solver's warm start."""
        self._tau_prev = None
        self._solver.reset()

    @property
    def tau_prev(self) -> Optional[np.ndarray]:
        """Torques returned by the previous call (None after construction or reset)."""
        return None if self._tau_prev is None else self._tau_prev.copy()

    # ------------------------------------------------------------------ solve
    def solve(self, p: ArrayLike, W: ArrayLike,
              jacobian: Optional[ArrayLike] = None) -> DistributionResult:
        """Distribute the platform wrench W (3,) N at position p (3,) m.

        jacobian: optional (n, 3) J(p) if the caller has it (then p is not used for
        kinematics).  Returns a :class:`DistributionResult`; never raises for bad numbers.
        """
        start = time.perf_counter()
        compiled = self.compiled_route and (self.method == 'pinv' or self.fast_path)
        # float arrays of the right shapes go to the compiled route as they are; anything
        # else is validated first (the messages of bad input are the general route's)
        if compiled and float_array(W, (3,)):
            given = jacobian
            if given is None and float_array(p, (3,)):
                try:
                    given, _ = self.robot.jacobian_and_mass(p)    # one compiled evaluation
                except UnreachableError:
                    given = None            # the general route says why
            if float_array(given, (self.n, 3)):
                result = self._solve_compiled(given, W, start)
                if result is not None:
                    return result
                compiled = False            # tried: the general route takes it
                jacobian = given            # J(p) evaluated once (validated below as J)
        J, wrench, problem = validated_input(self.robot, p, W, jacobian)
        if problem is not None:
            tau = np.zeros(self.n)
            self._tau_prev = tau.copy()
            return DistributionResult(tau, DistributionStatus.INVALID_INPUT,
                                      np.full(3, np.nan), time.perf_counter() - start, 0.0,
                                      problem, 'none')
        if compiled:
            result = self._solve_compiled(J, wrench, start)
            if result is not None:
                return result
        if self.method == 'pinv':
            tau, status, message, solver = self._solve_pinv(J, wrench)
        else:
            tau, status, message, solver = self._solve_qp(J, wrench)
        residual = J.T @ tau - wrench
        self._tau_prev = tau
        return DistributionResult(tau, status, residual, time.perf_counter() - start,
                                  float(self._copper @ (tau * tau)), message, solver)

    def _solve_compiled(self, jacobian, W, start):
        """One compiled call (:mod:`.distribution_kernel`) for float arrays J (n, 3) and
        W (3,): the result when the qp's closed form or dual Newton realises W with no
        rate/preload conflict, or its compiled best effort answers a W beyond the box, or
        pinv's minimum norm within the limits; None for everything else, which the general
        route then handles (validation and its messages, DAQP or OSQP, the best effort the
        kernel leaves, pinv's scaling).
        """
        solver = self._solver
        if self.method == 'pinv':
            # the minimum norm inside the torque limits, where it needs neither scaling nor
            # the rate limit's clipping
            if self._rate is not None and self._tau_prev is not None:
                return None
            d, lb, ub, newton, name = self._d_pinv, self._hard_lo, self._hard_hi, False, 'pinv'
        else:
            lb, ub, clash = self._bounds()
            if clash is not None:
                return None
            d, newton, name = self._d_qp, self.qp_solver == 'dual_newton', 'closed_form'
        J, wrench = kernel_input(jacobian), kernel_input(W)
        tau, out = np.empty(self.n), np.empty(4)
        route = distribution_kernel.distribute(
            J, wrench, d, solver.d if newton else d, kernel_input(lb), kernel_input(ub),
            self._torque_reach, self._copper, newton,
            solver.multipliers if newton else self._no_multipliers,
            solver.warm if newton else False, DUAL_NEWTON_ITERATIONS, tau, out)
        if route == distribution_kernel.GENERAL:
            return None
        status, message = DistributionStatus.OK, ''
        if route == distribution_kernel.DUAL_NEWTON:
            solver.answered()
            name = solver.name
        elif route == distribution_kernel.ACTIVE_SET:
            solver.reset()                  # the dual Newton found no optimum for this W
            name = 'active_set'
        elif route == distribution_kernel.BEST_EFFORT:
            solver.reset()
            status, name = DistributionStatus.SATURATED, 'best_effort'
            r0, r1, r2 = out[:3].tolist()
            message = _beyond_message(W, max(abs(r0), abs(r1), abs(r2)))
        self._tau_prev = tau
        return DistributionResult(tau, status, out[:3], time.perf_counter() - start,
                                  float(out[3]), message, name)

    def _bounds(self):
        """Per-call box [lb, ub] and the preload/rate conflicts (indices) it had to resolve."""
        if self._rate is None or self._tau_prev is None:
            return self._static_lo, self._static_hi, None
        prev, rate = self._tau_prev, self._rate
        lb = np.maximum(self._static_lo, prev - rate)
        ub = np.minimum(self._static_hi, prev + rate)
        conflict = lb > ub
        if not conflict.any():
            return lb, ub, None
        # A disabled actuator drops to 0 at once (it is off, the rate limit cannot hold it);
        # an enabled one cannot reach its preload band within one step: it moves towards the
        # band as fast as the rate limit allows.
        window_lo = np.maximum(self._hard_lo, prev - rate)
        window_hi = np.minimum(self._hard_hi, prev + rate)
        towards = np.clip(self._preload, window_lo, window_hi)
        fixed = np.where(self._active, towards, 0.0)
        lb = np.where(conflict, fixed, lb)
        ub = np.where(conflict, fixed, ub)
        clash = np.flatnonzero(conflict & self._active)
        return lb, ub, (clash if clash.size else None)

    def _rank_message(self):
        if self._n_active < 3:
            return (f'only {self._n_active} working actuators (disabled {list(self.disabled)}): '
                    f'fewer than 3 independent arms, W cannot be controlled')
        return (f'the {self._n_active} working arms do not span 3-D at this pose '
                f'(singular J^T D J; disabled {list(self.disabled)})')

    def _accurate(self, J, wrench, tau, d):
        """tau, refined by one step of iterative refinement when J^T tau misses W by more
        than the tolerance (ill-conditioned J); (tau, accurate?).
        """
        w0, w1, w2 = wrench.tolist()
        tol = _RESIDUAL_TOLERANCE + _RESIDUAL_RELATIVE * max(abs(w0), abs(w1), abs(w2))
        r = wrench - J.T @ tau
        r0, r1, r2 = r.tolist()
        if max(abs(r0), abs(r1), abs(r2)) <= tol:     # plain floats: cheaper than np.max
            return tau, True
        delta = weighted_min_norm(J, r, d)
        if delta is not None:
            refined = tau + delta
            if np.max(np.abs(wrench - J.T @ refined)) < np.max(np.abs(r)):
                tau = refined
        return tau, bool(np.max(np.abs(wrench - J.T @ tau)) <= tol)

    def _min_norm(self, J, wrench):
        """(tau, spans): the minimum-norm torques over the working arms from the closed form,
        spans True; where they do not span 3-D, the least-squares minimum-norm solution and
        False.
        """
        tau = weighted_min_norm(J, wrench, self._d_pinv)
        if tau is not None:
            return tau, True
        return np.linalg.pinv((J * self._d_pinv[:, None]).T, rcond=1e-10) @ wrench, False

    def _solve_pinv(self, J, wrench):
        tau, spans = self._min_norm(J, wrench)
        if not math.isfinite(float(np.sum(tau))):
            # The torques overflowed: W is far beyond the box, and the saturated result
            # depends only on its direction (module docstring).
            _, wrench = self._force_bound(J, wrench)
            tau, spans = self._min_norm(J, wrench)
        status, messages = DistributionStatus.OK, []
        if not spans:
            status, messages = DistributionStatus.INFEASIBLE, [self._rank_message()]
        else:
            tau, accurate = self._accurate(J, wrench, tau, self._d_pinv)
            if not accurate:
                status = DistributionStatus.INFEASIBLE
                messages.append('J^T J too ill-conditioned to realise W to the tolerance '
                                '(near a singularity)')
        tau = np.where(self._active, tau, 0.0)
        # Scaling-factor method: shrink the whole vector until the first motor saturates
        # (keeps the direction of the force; the limits contain 0).
        with np.errstate(divide='ignore', invalid='ignore', over='ignore'):
            ratio = np.where(tau > 0.0, self.torque_max / tau,
                             np.where(tau < 0.0, self.torque_min / tau, np.inf))
        scale = float(np.min(ratio))
        if scale < 1.0:
            tau = tau * scale
            if status is DistributionStatus.OK:
                status = DistributionStatus.SATURATED
            messages.append(f'min-norm torques scaled by {scale:.6g} to the torque limits')
        if self._rate is not None and self._tau_prev is not None:
            lo = np.maximum(self._hard_lo, self._tau_prev - self._rate)
            hi = np.minimum(self._hard_hi, self._tau_prev + self._rate)
            # A disabled actuator is off: 0 at once, whatever the rate limit.
            clipped = np.where(self._active, np.clip(tau, lo, hi), 0.0)
            if np.any(clipped != tau):
                tau = clipped
                if status is DistributionStatus.OK:
                    status = DistributionStatus.SATURATED
                messages.append('clipped to the rate limit')
        return np.clip(tau, self.torque_min, self.torque_max), status, '; '.join(messages), 'pinv'

    def _solve_qp(self, J, wrench):
        lb, ub, clash = self._bounds()
        tau = weighted_min_norm(J, wrench, self._d_qp)
        rank_ok = tau is not None
        if rank_ok and clash is None and self.fast_path:
            tau, accurate = self._accurate(J, wrench, tau, self._d_qp)
            if accurate and np.all(tau >= lb) and np.all(tau <= ub):
                return tau, DistributionStatus.OK, '', 'closed_form'
        messages = []
        if clash is not None:
            messages.append(f'rate limit keeps actuators {clash.tolist()} outside their '
                            f'preload band this step')
        if not rank_ok:
            messages.append(self._rank_message())
        solver = self._solver.name
        tau = None
        bound, target = self._force_bound(J, wrench)
        # Beyond the bound W cannot be realised: straight to the best effort.
        if rank_ok and float(np.max(np.abs(wrench))) <= bound:
            tau, qp_status = self._main(J, wrench, lb, ub)
            solver = self._solver.route
            if tau is None and qp_status != INFEASIBLE:
                messages.append(f'{solver} returned {qp_status}')
        if tau is None:
            solver = 'best_effort'
            tau, problem = self._best_effort(J, target, lb, ub)
            if problem:
                messages.append(problem)
                solver = 'fallback'
        residual = np.max(np.abs(J.T @ tau - wrench))
        if clash is not None or not rank_ok:
            status = DistributionStatus.INFEASIBLE
        elif residual > _tolerance(wrench):
            status = DistributionStatus.SATURATED
            messages.insert(0, _beyond_message(wrench, residual))
        else:
            # W is realised; ``solver`` still tells which route got there.
            status, messages = DistributionStatus.OK, []
        return tau, status, '; '.join(messages), solver

    def _refine(self, J, wrench, tau, lb, ub):
        """Newton step on J^T tau = W over the actuators strictly inside their bounds
        (the solver's active set kept): removes a residual such as OSQP's ~1e-9; kept only
        if it stays inside the box and helps.
        """
        margin = distribution_kernel.FREE_MARGIN
        free = (tau > lb + margin) & (tau < ub - margin)
        r = wrench - J.T @ tau
        delta = weighted_min_norm(J, r, np.where(free, self._d_qp, 0.0))
        if delta is None:
            return tau
        candidate = tau + delta
        if np.all(candidate >= lb) and np.all(candidate <= ub):
            if np.max(np.abs(J.T @ candidate - wrench)) <= np.max(np.abs(r)):
                return candidate
        return tau

    def _main(self, J, wrench, lb, ub):
        """The main QP; (tau, status), tau None unless solved to the tolerance."""
        tau, status = self._solver.solve(J, wrench, lb, ub)
        if tau is None:
            return None, status
        tau = np.clip(tau, lb, ub)
        if np.max(np.abs(J.T @ tau - wrench)) > distribution_kernel.REFINE_RELATIVE * (
                1.0 + np.max(np.abs(wrench))):
            tau = self._refine(J, wrench, tau, lb, ub)
        if np.max(np.abs(J.T @ tau - wrench)) > _tolerance(wrench):
            return None, status
        return tau, status

    def _best_effort(self, J, wrench, lb, ub):
        """Lexicographic best effort inside [lb, ub]; (tau, problem or '')."""
        stage1, status = self._solver.least_squares(J, wrench, lb, ub)
        if stage1 is None:
            # Last resort, still inside the box: the closest box point to the min-norm
            # solution.
            guess = np.linalg.pinv((J * self._d_pinv[:, None]).T, rcond=1e-10) @ wrench
            guess = np.where(np.isfinite(guess), guess, 0.0)
            return np.clip(guess, lb, ub), f'best-effort {self._solver.name} returned {status}'
        stage1 = np.clip(stage1, lb, ub)
        # Stage 2: among the torques that achieve F* = J^T tau_1 (exactly feasible: tau_1 is
        # in the box), the one with the least tau^T H tau.
        tau, _ = self._main(J, J.T @ stage1, lb, ub)
        if tau is None:
            return stage1, ''
        return tau, ''
