"""Newton's method on the dual of the torque distribution's QP (redelta_core.dual_newton)
against independent routes: DAQP's active set on the same problem, the KKT conditions
checked directly (equality, box, and every torque its own optimum clipped to its box with
multipliers of the right sign), and the warm-started sequence of a control loop."""

import numpy as np
import pytest
from conftest import ROBOTS

from redelta_core import load_robot
from redelta_core.distribution import weighting_diagonal
from redelta_core.dual_newton import NOT_CONVERGED, OK, solve_box_qp
from redelta_core.qp_solvers import DaqpSolver, DualNewtonSolver, power_of_two_scaled

NAMES = ['3n', '4n-3', '4n-4', '6n-1', '6n-3']


@pytest.fixture(scope='module', params=NAMES)
def robot(request):
    return load_robot(ROBOTS / f'{request.param}.yaml')


def problems(robot, count, seed):
    """(J, W, lb, ub) at random points: the torque box and a wrench of about 100 N (some
    beyond the box), and on every second problem a preload band with a W realisable inside
    it (bounds active at the optimum)."""
    rng = np.random.default_rng(seed)
    grid = robot.workspace_grid(spacing=0.05, margin=0.05)
    for k in range(count):
        J = robot.jacobian(grid[rng.integers(grid.shape[0])])
        lb, ub = robot.torque_min.copy(), robot.torque_max.copy()
        if k % 2:
            preload = rng.uniform(0.2, 1.0, robot.n) * rng.choice([-1.0, 1.0], robot.n)
            lb = np.where(preload > 0.0, preload, lb)
            ub = np.where(preload < 0.0, preload, ub)
            yield J, J.T @ rng.uniform(lb, ub), lb, ub
        else:
            yield J, rng.normal(size=3) * 100.0, lb, ub


def test_the_dual_newton_optimum_is_daqps_and_meets_the_kkt_conditions(robot):
    h = weighting_diagonal(robot, 'energy')
    h = h / h.max()
    daqp = DaqpSolver(robot.n, h)
    solved = active = 0
    for J, W, lb, ub in problems(robot, 300, 3):
        expected, _ = daqp.solve(J, W, lb, ub)
        if expected is None:
            continue                              # beyond the box: no optimum to compare
        scaled_j, scaled_w = power_of_two_scaled(J, W)
        multipliers, tau = np.zeros(3), np.empty(robot.n)
        assert solve_box_qp(scaled_j, scaled_w, 1.0 / h, lb, ub, multipliers, False, tau,
                            50) == OK
        solved += 1
        np.testing.assert_allclose(tau, expected, rtol=0, atol=1e-9)
        # KKT, independently of DAQP: J^T tau = W, lb <= tau <= ub, and with s = J lambda each
        # torque is h-weighted s clipped to its box (stationarity with signed multipliers)
        np.testing.assert_allclose(J.T @ tau, W, rtol=0, atol=1e-9 * (1 + np.abs(W).max()))
        assert np.all(tau >= lb) and np.all(tau <= ub)
        unclipped = (scaled_j @ multipliers) / h
        np.testing.assert_allclose(tau, np.clip(unclipped, lb, ub), rtol=0, atol=1e-9)
        active += int(np.any((unclipped < lb) | (unclipped > ub)))
    # n = 3 has no null space: its one solution is the unconstrained optimum
    assert solved >= 100 and (robot.n == 3 or active >= 50), (solved, active)


def test_a_wrench_beyond_the_box_is_not_converged_and_daqp_says_why(robot):
    """Beyond the box the dual is unbounded: the kernel gives up, DualNewtonSolver hands the
    problem to DAQP, which reports it infeasible."""
    h = weighting_diagonal(robot, 'energy')
    J = robot.jacobian(robot.workspace_grid(spacing=0.05, margin=0.1)[0])
    W = np.array([0.0, 0.0, 1e5])                 # far more than the motors can push
    scaled_j, scaled_w = power_of_two_scaled(J, W)
    tau = np.empty(robot.n)
    assert solve_box_qp(scaled_j, scaled_w, 1.0 / h, robot.torque_min, robot.torque_max,
                        np.zeros(3), False, tau, 20) == NOT_CONVERGED
    solver = DualNewtonSolver(robot.n, h)
    assert solver.solve(J, W, robot.torque_min, robot.torque_max) == (None, 'infeasible')
    assert solver.route == 'daqp'


def test_a_warm_started_sequence_takes_one_step_and_stays_exact():
    """Along a slowly changing sequence (a control loop) the previous multipliers start each
    solve: the answers equal DAQP's, and most solves end after one Newton step."""
    robot = load_robot(ROBOTS / '4n-3.yaml')
    h = weighting_diagonal(robot, 'energy')
    solver, daqp = DualNewtonSolver(robot.n, h), DaqpSolver(robot.n, h)
    lb = np.where([True, False, True, False], 0.5, robot.torque_min)   # two preloaded arms
    ub = np.where([True, False, True, False], robot.torque_max, -0.5)
    p0 = np.array([0.0, 0.0, -0.8])
    one_step = 0
    for k in range(200):
        t = 1e-3 * k
        J = robot.jacobian(p0 + 0.05 * np.array([np.sin(3 * t), np.cos(2 * t) - 1, 0.0]))
        W = np.array([20.0 * np.sin(5 * t), 10.0, 60.0 + 5.0 * np.cos(4 * t)])
        tau, status = solver.solve(J, W, lb, ub)
        expected, _ = daqp.solve(J, W, lb, ub)
        assert status == 'solved' and solver.route == 'dual_newton'
        np.testing.assert_allclose(tau, expected, rtol=0, atol=1e-9)
        scaled_j, scaled_w = power_of_two_scaled(J, W)
        exponent = np.frexp(np.max(np.abs(J)))[1]
        warm = np.ldexp(solver.multipliers, exponent)
        one_step += solve_box_qp(scaled_j, scaled_w, 1.0 / h, lb, ub, warm, True,
                                 np.empty(robot.n), 1) == OK
    assert one_step >= 150, one_step


def test_the_rank_test_fails_where_its_threshold_underflows():
    """det / prod(diag) > RANK_TOLERANCE, scale-free: a rank-2 Gram matrix fails at every
    scale, the identity passes until RANK_TOLERANCE * prod(diag) is no longer a normal float;
    below, a rounding-level det would pass, so the test fails (the caller then takes the
    damped step or the general route)."""
    from redelta_core.dual_newton import _full_rank, passes_rank_test
    rows = np.array([[1.0, 2.0, 3.0], [0.5, -1.0, 2.0]])
    singular = rows.T @ rows                        # rank 2 in exact arithmetic
    for scale in (1.0, 1e-50, 1e-100, 1e-104):
        a = singular * scale
        assert not _full_rank(a[0, 0], a[0, 1], a[0, 2], a[1, 1], a[1, 2], a[2, 2])
    for scale, decided in ((1.0, True), (1e-98, True), (1e-100, False), (1e-110, False)):
        assert _full_rank(scale, 0.0, 0.0, scale, 0.0, scale) is decided
    # a det that rounding leaves barely positive, with the threshold underflowed to 0
    assert not passes_rank_test(1e-320, 1e-310)
    assert passes_rank_test(1.0, 1.0) and not passes_rank_test(1e-13, 1.0)
