"""The compiled best effort (redelta_core.best_effort) against independent routes: scipy's
BVLS for the bounded least squares, DAQP's active set for the stage-2 QP at the force BVLS
finds, the KKT conditions checked in numpy, and a dense scan of the null-space segment for
n = 4."""

import numpy as np
import pytest
from conftest import ROBOTS
from scipy.optimize import lsq_linear

from redelta_core import best_effort, load_robot
from redelta_core.distribution import DistributionStatus, TorqueDistributor
from redelta_core.qp_solvers import DaqpSolver

NAMES = ['3n', '4n-1', '4n-3', '6n-1', '6n-3']
ITERATIONS = 50


@pytest.fixture(scope='module', params=NAMES)
def robot(request):
    return load_robot(ROBOTS / f'{request.param}.yaml')


def problems(robot, count, seed):
    """(J, W, lb, ub, d) at random workspace points: W of 30-3000 N in a random direction,
    the torque limits or a preload band of random signs (a narrow box), random weights."""
    rng = np.random.default_rng(seed)
    grid = robot.workspace_grid(spacing=0.05, margin=0.05)
    for k in range(count):
        J = robot.jacobian(grid[rng.integers(grid.shape[0])])
        direction = rng.normal(size=3)
        W = direction / np.linalg.norm(direction) * 10.0 ** rng.uniform(1.5, 3.5)
        lb, ub = robot.torque_min.astype(float), robot.torque_max.astype(float)
        if k % 2:
            band = rng.uniform(0.2, 1.0, robot.n) * rng.choice([-1.0, 1.0], robot.n)
            lb, ub = np.where(band > 0, band, lb), np.where(band < 0, band, ub)
        yield J, W, lb, ub, rng.uniform(0.5, 2.0, robot.n)


def compiled(J, W, lb, ub, d, start=None):
    tau = np.zeros(len(d)) if start is None else start.copy()
    status = best_effort.solve_scaled(J.copy(), W.copy(), d, lb, ub, tau, ITERATIONS)
    return status, tau


def test_stage_one_is_scipys_bounded_least_squares(robot):
    """The force J^T tau (unique) is BVLS's to rounding; for n = 3 the torques are too."""
    codes = {}
    for J, W, lb, ub, d in problems(robot, 120, 1):
        status, tau = compiled(J, W, lb, ub, d)
        codes[status] = codes.get(status, 0) + 1
        if status != best_effort.OK:
            continue
        assert np.all(tau >= lb) and np.all(tau <= ub)
        ref = lsq_linear(J.T, W, bounds=(lb, ub), method='bvls', tol=1e-15)
        scale = 1.0 + np.abs(W).max()
        np.testing.assert_allclose(J.T @ tau, J.T @ ref.x, rtol=0, atol=1e-11 * scale)
        if robot.n == 3:
            np.testing.assert_allclose(tau, ref.x, rtol=0,
                                       atol=1e-11 * (1 + np.abs(ref.x).max()))
    # the kernel answers the common case; n = 6 has stage-2 freedom when W is realisable
    assert codes.get(best_effort.OK, 0) >= (100 if robot.n <= 4 else 40), codes
    assert best_effort.NOT_CONVERGED not in codes, codes


def test_the_answer_meets_the_kkt_conditions_of_both_stages(robot):
    """Stage 1: g = J (J^T tau - W) is 0 on the free torques and points out of the box on
    the held ones.  Stage 2: the least tau^T H tau among the torques of that force, by
    DAQP's exact active set on the main QP at that force (an independent solver)."""
    checked = 0
    for J, W, lb, ub, d in problems(robot, 120, 2):
        status, tau = compiled(J, W, lb, ub, d)
        if status != best_effort.OK:
            continue
        g = J @ (J.T @ tau - W)
        scale = 1.0 + np.abs(W).max() * np.abs(J).max()
        free = (tau > lb + 1e-9) & (tau < ub - 1e-9)
        np.testing.assert_allclose(g[free], 0.0, atol=1e-8 * scale)
        assert np.all(g[tau <= lb + 1e-9] >= -1e-8 * scale)
        assert np.all(g[tau >= ub - 1e-9] <= 1e-8 * scale)
        daqp = DaqpSolver(robot.n, 1.0 / d)
        second, flag = daqp.solve(J, J.T @ tau, lb, ub)
        if second is None:
            continue                    # DAQP itself finds no point at a force on an edge
        checked += 1
        cost = tau @ (tau / d)
        assert cost <= second @ (second / d) * (1 + 1e-9) + 1e-12
        np.testing.assert_allclose(tau, second, rtol=0, atol=1e-6 * (1 + np.abs(tau).max()))
    assert checked >= 30


def test_n4_stage_two_is_the_least_point_of_its_segment():
    """n = 4 from a deliberately poor stage-1 start: the torques of one force form the
    segment tau + t z (z the null vector of J^T, from the SVD); a dense scan of t over the
    box finds no lower tau^T H tau."""
    robot = load_robot(ROBOTS / '4n-3.yaml')
    scanned = 0
    for J, W, lb, ub, d in problems(robot, 60, 3):
        status, tau = compiled(J, W, lb, ub, d, start=ub.copy())
        assert status == best_effort.OK
        z = np.linalg.svd(J.T)[2][3]
        np.testing.assert_allclose(J.T @ z, 0.0, atol=1e-12)
        t = np.linspace(-40.0, 40.0, 400001)
        alternatives = tau[None, :] + t[:, None] * z[None, :]
        inside = np.all((alternatives >= lb) & (alternatives <= ub), axis=1)
        costs = np.einsum('kn,n,kn->k', alternatives[inside], 1.0 / d, alternatives[inside])
        assert costs.min() >= tau @ (tau / d) * (1 - 1e-9)
        scanned += int(inside.sum() > 1)
    assert scanned >= 20                # segments longer than a point were scanned


def test_freedom_left_for_stage_two_goes_to_the_general_route():
    """n = 6 with a realisable W (the box leaves a 3-D family of torques), and a J with two
    identical rows (the same generator twice): NOT_UNIQUE, never a guess."""
    robot = load_robot(ROBOTS / '6n-3.yaml')
    J, _, lb, ub, d = next(problems(robot, 1, 4))
    realisable = J.T @ (0.1 * robot.torque_max)
    assert compiled(J, realisable, lb, ub, d)[0] == best_effort.NOT_UNIQUE
    twins = np.vstack([J[:4], J[3:4]])
    beyond = twins.T @ (3.0 * robot.torque_max[:5])
    status, tau = compiled(twins, beyond, lb[:5], ub[:5], d[:5])
    assert status in (best_effort.OK, best_effort.NOT_UNIQUE)
    if status == best_effort.OK:        # the twins both held at a bound: nothing to choose
        assert tau[3] in (lb[3], ub[3]) and tau[4] in (lb[4], ub[4])


def test_bad_input_is_not_converged_and_a_fixed_arm_stays_fixed():
    robot = load_robot(ROBOTS / '4n-3.yaml')
    J, W, lb, ub, d = next(problems(robot, 1, 5))
    for bad_j, bad_w in ((np.full_like(J, np.nan), W), (J, np.array([np.inf, 0.0, 0.0])),
                         (np.zeros_like(J), W)):
        assert compiled(bad_j, bad_w, lb, ub, d)[0] == best_effort.NOT_CONVERGED
    assert compiled(J, W, ub, lb, d)[0] == best_effort.NOT_CONVERGED      # lb > ub
    lb, ub = lb.copy(), ub.copy()
    lb[2] = ub[2] = 0.0                                                    # disabled
    status, tau = compiled(J, 50.0 * W, lb, ub, d)
    assert status == best_effort.OK and tau[2] == 0.0


def test_the_distributor_answers_beyond_the_box_on_the_compiled_route(robot):
    """Through TorqueDistributor: a W beyond the box is 'best_effort', SATURATED, with the
    message of the Python route, the residual and copper loss of its torques; the Python
    route (DAQP's two stages) reaches no smaller residual."""
    distributor = TorqueDistributor(robot)
    python = TorqueDistributor(robot)
    python.compiled_route = False
    answered = 0
    for J, W, _, _, _ in problems(robot, 40, 6):
        got = distributor.solve(None, 20.0 * W, J)
        expected = python.solve(None, 20.0 * W, J)
        assert got.status is expected.status is DistributionStatus.SATURATED
        assert np.all(got.tau >= robot.torque_min) and np.all(got.tau <= robot.torque_max)
        if got.solver != 'best_effort':
            continue
        answered += 1
        np.testing.assert_allclose(got.residual, J.T @ got.tau - 20.0 * W, atol=1e-9)
        assert got.copper_loss == pytest.approx(robot.copper_loss(got.tau), rel=1e-12)
        assert got.message.startswith('W = [') and 'beyond the torque box' in got.message
        assert (np.linalg.norm(got.residual)
                <= np.linalg.norm(expected.residual) * (1 + 1e-9) + 1e-9)
    assert answered >= 30


def test_a_w_the_dual_newton_misses_is_the_daqp_optimum_on_the_active_set_route():
    """4n-3 with a narrow preload band along the pick-and-place path: where the dual Newton
    does not converge on a realisable W (the band leaves a short segment), the compiled
    active set answers 'active_set', OK, DAQP's optimum (fast_path off: every call DAQP)."""
    from redelta_core.energy_study import pick_and_place_cycle
    robot = load_robot(ROBOTS / '4n-3.yaml')
    cycle = pick_and_place_cycle()
    preload = 0.05 * np.min(robot.torque_max) * (-1.0) ** np.arange(robot.n)
    distributor = TorqueDistributor(robot, preload=preload)
    reference = TorqueDistributor(robot, preload=preload, qp_solver='daqp')
    reference.fast_path = False
    wrenches = robot.task_wrench(cycle.position, cycle.velocity, cycle.acceleration)
    jacobians = robot.jacobian(cycle.position)
    answered = 0
    for J, W in zip(jacobians, wrenches):
        got = distributor.solve(None, W, J)
        if got.solver != 'active_set':
            continue
        answered += 1
        expected = reference.solve(None, W, J)
        assert got.status is expected.status is DistributionStatus.OK
        np.testing.assert_allclose(got.tau, expected.tau, rtol=0,
                                   atol=1e-9 * (1 + np.abs(expected.tau).max()))
        np.testing.assert_allclose(J.T @ got.tau, W, rtol=0, atol=1e-6)
    assert answered >= 5
