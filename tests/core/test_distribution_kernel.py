"""The torque distribution's compiled route (redelta_core.distribution_kernel) against
independent routes: DAQP's active set on every call (fast_path off), the KKT conditions
checked directly, and the general Python route for what the kernel hands back."""

import numpy as np
import pytest
from conftest import ROBOTS

from redelta_core import load_robot
from redelta_core import distribution_kernel as kernel
from redelta_core.distribution import DistributionStatus, TorqueDistributor
from redelta_core.qp_solvers import DUAL_NEWTON_ITERATIONS

NAMES = ['3n', '4n-3', '4n-4', '6n-1', '6n-3']


@pytest.fixture(scope='module', params=NAMES)
def robot(request):
    return load_robot(ROBOTS / f'{request.param}.yaml')


def samples(robot, count, seed):
    """(J, W) at random points of the workspace, W of a few to a few hundred N (some beyond
    what the box realises)."""
    rng = np.random.default_rng(seed)
    grid = robot.workspace_grid(spacing=0.05, margin=0.05)
    for _ in range(count):
        J = robot.jacobian(grid[rng.integers(grid.shape[0])])
        yield J, rng.normal(size=3) * 10.0 ** rng.uniform(0.5, 2.5)


def preload_for(robot, rng):
    """A preload band (signs random, 0.2-1 N m) on every second arm: bounds active at the
    optimum, and room left for the wrenches."""
    band = rng.uniform(0.2, 1.0, robot.n) * rng.choice([-1.0, 1.0], robot.n)
    return np.where(np.arange(robot.n) % 2 == 0, band, 0.0)


@pytest.mark.parametrize('banded', [False, True])
def test_the_compiled_route_is_the_daqp_optimum_and_meets_the_kkt_conditions(robot, banded):
    rng = np.random.default_rng(7)
    preload = preload_for(robot, rng) if banded and robot.n > 3 else None
    compiled = TorqueDistributor(robot, preload=preload)
    reference = TorqueDistributor(robot, preload=preload, qp_solver='daqp')
    reference.fast_path = False                     # every call through DAQP
    lb, ub = compiled._static_lo, compiled._static_hi
    routes = {}
    for J, W in samples(robot, 300, 11):
        got = compiled.solve(None, W, J)
        expected = reference.solve(None, W, J)
        routes[got.solver] = routes.get(got.solver, 0) + 1
        if got.solver not in ('closed_form', 'dual_newton'):
            continue
        assert got.status is DistributionStatus.OK and got.message == ''
        assert expected.status is DistributionStatus.OK, expected.message
        np.testing.assert_allclose(got.tau, expected.tau, rtol=0,
                                   atol=1e-9 * (1 + np.abs(expected.tau).max()))
        # KKT without DAQP: J^T tau = W, the box, and each torque the weighted s = J lambda
        # clipped to its box, lambda by least squares on the free torques
        np.testing.assert_allclose(J.T @ got.tau, W, rtol=0, atol=1e-9 * (1 + np.abs(W).max()))
        assert np.all(got.tau >= lb) and np.all(got.tau <= ub)
        free = (got.tau > lb + 1e-9) & (got.tau < ub - 1e-9)
        d = compiled._d_qp
        lam = np.linalg.lstsq(J[free] * d[free, None], got.tau[free], rcond=None)[0]
        s = d * (J @ lam)
        np.testing.assert_allclose(got.tau[free], s[free], rtol=0, atol=1e-7)
        assert np.all(s[got.tau <= lb + 1e-9] <= lb[got.tau <= lb + 1e-9] + 1e-7)
        assert np.all(s[got.tau >= ub - 1e-9] >= ub[got.tau >= ub - 1e-9] - 1e-7)
        np.testing.assert_allclose(got.residual, J.T @ got.tau - W, rtol=0, atol=1e-9)
        assert got.copper_loss == pytest.approx(robot.copper_loss(got.tau), rel=1e-12)
    # the band puts bounds at the optimum of (nearly) every call; without it most are free
    assert routes.get('closed_form' if preload is None else 'dual_newton', 0) > 50, routes


def test_a_disabled_arm_is_exactly_zero_on_the_compiled_route():
    robot = load_robot(ROBOTS / '4n-3.yaml')
    dist = TorqueDistributor(robot, disabled=[2])
    for J, W in samples(robot, 50, 5):
        result = dist.solve(None, W, J)
        if result.solver in ('closed_form', 'dual_newton'):
            assert result.tau[2] == 0.0
            np.testing.assert_allclose(J.T @ result.tau, W, atol=1e-6)


def _call(dist, J, W, multipliers, warm):
    tau, out = np.empty(dist.n), np.empty(4)
    route = kernel.distribute(J, W, dist._d_qp, dist._solver.d, dist._static_lo.copy(),
                              dist._static_hi.copy(), dist._torque_reach, dist._copper, True,
                              multipliers, warm, DUAL_NEWTON_ITERATIONS, tau, out)
    return route, tau


def test_what_the_kernel_hands_back_leaves_the_warm_start_alone(robot):
    dist = TorqueDistributor(robot)
    J, _ = next(samples(robot, 1, 3))
    start = np.array([0.25, -0.5, 2.0])
    for W, expected in ((J.T @ (robot.torque_max * 3.0), kernel.BEST_EFFORT),
                        (np.array([np.nan, 0.0, 0.0]), kernel.GENERAL),
                        (np.array([np.inf, 1.0, 0.0]), kernel.GENERAL)):
        multipliers = start.copy()
        route, _ = _call(dist, J, W, multipliers, True)
        assert route == expected
        np.testing.assert_array_equal(multipliers, start)
    bad = J.copy()
    bad[0, 1] = np.nan
    multipliers = start.copy()
    assert _call(dist, bad, np.ones(3), multipliers, True)[0] == kernel.GENERAL
    np.testing.assert_array_equal(multipliers, start)


def test_the_general_route_still_answers_what_the_kernel_hands_back(robot):
    dist = TorqueDistributor(robot)
    J, _ = next(samples(robot, 1, 4))
    beyond = dist.solve(None, J.T @ (robot.torque_max * 3.0), J)
    assert beyond.status is DistributionStatus.SATURATED
    assert beyond.solver in ('best_effort', 'fallback')
    assert np.all(beyond.tau >= robot.torque_min) and np.all(beyond.tau <= robot.torque_max)
    bad = J.copy()
    bad[1, 2] = np.inf
    invalid = dist.solve(None, np.ones(3), bad)
    assert invalid.status is DistributionStatus.INVALID_INPUT
    assert 'jacobian' in invalid.message and np.all(invalid.tau == 0.0)


def test_the_dual_newton_route_warm_starts_the_next_call():
    robot = load_robot(ROBOTS / '6n-3.yaml')
    rng = np.random.default_rng(2)
    dist = TorqueDistributor(robot, preload=preload_for(robot, rng))
    grid = robot.workspace_grid(spacing=0.05, margin=0.05)
    p = grid[len(grid) // 2]
    J, W = robot.jacobian(p), robot.gravity_wrench(p)
    first = dist.solve(p, W, J)
    assert first.solver == 'dual_newton' and dist._solver.warm
    lam = dist._solver.multipliers.copy()
    # the multipliers are the dual optimum: the free torques are d J lambda
    free = (first.tau > dist._static_lo + 1e-9) & (first.tau < dist._static_hi - 1e-9)
    np.testing.assert_allclose(first.tau[free], (dist._solver.d * (J @ lam))[free], atol=1e-9)
    second = dist.solve(p, W, J)
    np.testing.assert_allclose(second.tau, first.tau, atol=1e-12)


def test_any_float_array_type_gives_the_same_answer():
    robot = load_robot(ROBOTS / '4n-3.yaml')
    J, W = next(samples(robot, 1, 9))
    expected = TorqueDistributor(robot).solve(None, W, J).tau
    cases = ((np.asfortranarray(J), W, 1e-12), (np.array(J), W, 1e-12),
             (J.astype(np.float32), W, 1e-5), (J, W.astype(np.float32), 1e-5),
             (J.tolist(), W.tolist(), 1e-12))
    for k, (j_arg, w_arg, rtol) in enumerate(cases):
        if k == 1:
            j_arg.flags.writeable = False
        got = TorqueDistributor(robot).solve(None, w_arg, j_arg)
        assert got.status is DistributionStatus.OK
        np.testing.assert_allclose(got.tau, expected, rtol=rtol)


def test_the_compiled_and_the_python_route_answer_a_sequence_alike(robot):
    """A warm-started sequence along a path, with a band: the two routes take the same
    steps (same solver named, same status; the compiled active set where the Python route
    calls DAQP) and agree to rounding, except on the best effort: DAQP's proximal least
    squares, the Python route's, ends up to about 1e-5 N short of the bounded least-squares
    force (test_best_effort holds the compiled one to scipy's BVLS at rounding), so there
    the compiled residual is no larger, and the torques agree to DAQP's accuracy."""
    rng = np.random.default_rng(12)
    preload = preload_for(robot, rng) if robot.n > 3 else None
    compiled = TorqueDistributor(robot, preload=preload)
    python = TorqueDistributor(robot, preload=preload)
    python.compiled_route = False
    grid = robot.workspace_grid(spacing=0.05, margin=0.05)
    start, end = grid[rng.integers(len(grid))], grid[rng.integers(len(grid))]
    for s in np.linspace(0.0, 1.0, 200):
        p = start + s * (end - start)
        J = robot.jacobian(p)
        W = robot.gravity_wrench(p) + rng.normal(size=3) * 5.0
        got, expected = compiled.solve(p, W, J), python.solve(p, W, J)
        solver = 'daqp' if got.solver == 'active_set' else got.solver
        assert (solver, got.status) == (expected.solver, expected.status)
        accuracy = 1e-10
        if got.solver == 'best_effort':
            accuracy = 1e-5
            assert np.linalg.norm(got.residual) <= (np.linalg.norm(expected.residual)
                                                    + 1e-12 * (1 + np.abs(W).max()))
        np.testing.assert_allclose(got.tau, expected.tau, rtol=0,
                                   atol=accuracy * (1 + np.abs(expected.tau).max()))


def test_pinv_on_the_compiled_route_is_the_minimum_norm(robot):
    """pinv: the minimum-norm torques J (J^T J)^-1 W (numpy's pseudo-inverse, independently)
    where they fit the limits, with a disabled arm exactly 0; the Python route, which also
    scales, agrees to rounding and names the same route and status."""
    compiled = TorqueDistributor(robot, method='pinv')
    python = TorqueDistributor(robot, method='pinv')
    python.compiled_route = False
    routes = {}
    for k, (J, W) in enumerate(samples(robot, 200, 13)):
        if robot.n > 3 and k == 100:
            compiled.set_disabled([1])
            python.set_disabled([1])
        got, expected = compiled.solve(None, W, J), python.solve(None, W, J)
        assert (got.solver, got.status) == (expected.solver, expected.status)
        np.testing.assert_allclose(got.tau, expected.tau, rtol=0,
                                   atol=1e-10 * (1 + np.abs(expected.tau).max()))
        if got.status is DistributionStatus.OK:
            rows = J.copy()
            rows[list(compiled.disabled)] = 0.0
            np.testing.assert_allclose(got.tau, np.linalg.pinv(rows.T) @ W, rtol=0,
                                       atol=1e-9 * (1 + np.abs(got.tau).max()))
            assert np.all(got.tau[list(compiled.disabled)] == 0.0)
        routes[got.status.value] = routes.get(got.status.value, 0) + 1
    assert routes.get('ok', 0) > 50 and routes.get('saturated', 0) > 5, routes


def test_the_distributor_finds_j_itself_as_the_batch_route_does(robot):
    """solve(p, W) without J evaluates J(p) at the one point: the torques those of the batch
    J(p) to rounding."""
    dist, given = TorqueDistributor(robot), TorqueDistributor(robot)
    grid = robot.workspace_grid(spacing=0.05, margin=0.05)
    for p in grid[::max(1, len(grid) // 50)]:
        W = robot.gravity_wrench(p)
        got, expected = dist.solve(p, W), given.solve(p, W, robot.jacobian(p))
        assert got.status is expected.status
        np.testing.assert_allclose(got.tau, expected.tau, rtol=1e-9, atol=1e-12)
