"""Force capability: the closed-form zonotope against HiGHS linear programs and against the
convex hull of the box corners; scaling vs optimal; isotropic force; NaN/0 conventions."""

from itertools import product

import numpy as np
import pytest
from conftest import ROBOTS
from scipy.optimize import linprog
from scipy.spatial import ConvexHull

from redelta_core import force_capability, isotropic_force, load_robot

CONFIGS = sorted(path.stem for path in ROBOTS.glob('*.yaml'))


def test_every_config_is_covered():
    assert len(CONFIGS) == 11


@pytest.fixture(scope='module', params=CONFIGS)
def robot(request):
    return load_robot(ROBOTS / f'{request.param}.yaml')


def random_points(robot, count, seed, margin=0.05):
    rng = np.random.default_rng(seed)
    grid = robot.workspace_grid(spacing=0.06, margin=margin)
    return grid[rng.choice(grid.shape[0], count, replace=False)]


def random_directions(count, seed):
    d = np.random.default_rng(seed).normal(size=(count, 3))
    return d / np.linalg.norm(d, axis=1)[:, None]


def lp_capability(robot, p, d, gravity):
    """max lambda s.t. J^T tau - lambda d = b, torque_min <= tau <= torque_max (HiGHS)."""
    J = robot.jacobian(p)
    bias = robot.gravity_wrench(p) if gravity else np.zeros(3)
    cost = np.zeros(robot.n + 1)
    cost[-1] = -1.0
    result = linprog(cost, A_eq=np.hstack([J.T, -d[:, None]]), b_eq=bias,
                     bounds=list(zip(robot.torque_min, robot.torque_max)) + [(None, None)],
                     method='highs-ds', options={'primal_feasibility_tolerance': 1e-10,
                                                 'dual_feasibility_tolerance': 1e-10})
    assert result.status == 0, result.message
    return result.x[-1]


def hull_of_forces(robot, p):
    """Convex hull of J^T tau over the 2^n corners of the torque box (an independent route
    to the zonotope): unit normals (f, 3) and offsets (f,), Z = {F : normals F <= offsets}."""
    J = robot.jacobian(p)
    corners = np.array(list(product(*zip(robot.torque_min, robot.torque_max))))
    hull = ConvexHull(corners @ J)
    return hull.equations[:, :3], -hull.equations[:, 3]


@pytest.mark.parametrize('gravity', [False, True])
def test_optimal_matches_highs_linear_program(robot, gravity):
    points = random_points(robot, 6, 1)
    dirs = np.vstack([np.eye(3), -np.eye(3), random_directions(4, 2)])
    forces = force_capability(robot, points, dirs, method='optimal', gravity=gravity)
    assert forces.shape == (6, 10)
    for k, p in enumerate(points):
        for m, d in enumerate(dirs):
            expected = lp_capability(robot, p, d, gravity)
            assert forces[k, m] == pytest.approx(expected, rel=1e-9)


def test_optimal_matches_the_convex_hull_of_the_torque_box(robot):
    points = random_points(robot, 4, 3)
    dirs = random_directions(50, 4)
    forces = force_capability(robot, points, dirs)
    for k, p in enumerate(points):
        normals, offsets = hull_of_forces(robot, p)
        along = dirs @ normals.T
        with np.errstate(divide='ignore'):
            ratio = np.where(along > 1e-12, offsets / along, np.inf)
        np.testing.assert_allclose(forces[k], ratio.min(axis=1), rtol=1e-9)


def test_scaling_never_beats_optimal_and_equals_it_for_three_arms(robot):
    points = random_points(robot, 300, 5)
    dirs = random_directions(12, 6)
    for gravity in (False, True):
        optimal = force_capability(robot, points, dirs, 'optimal', gravity)
        scaling = force_capability(robot, points, dirs, 'scaling', gravity)
        assert np.all(np.isfinite(optimal)) and np.all(np.isfinite(scaling))
        assert np.all(scaling <= optimal * (1 + 1e-12) + 1e-9)
        if robot.n == 3:
            np.testing.assert_allclose(scaling, optimal, rtol=1e-10)
    if robot.n > 3:
        assert np.max(optimal / scaling) > 1.01   # redundancy buys force somewhere


def test_scaling_saturates_exactly_one_actuator_at_the_limit(robot):
    """Independent check of the scaling factor: tau = pinv(J^T) (b + lambda d) is inside the
    box and touches it."""
    points = random_points(robot, 20, 7)
    dirs = random_directions(5, 8)
    forces = force_capability(robot, points, dirs, 'scaling', gravity=True)
    for k, p in enumerate(points):
        J = robot.jacobian(p)
        bias = robot.gravity_wrench(p)
        for m, d in enumerate(dirs):
            tau = np.linalg.pinv(J.T) @ (bias + forces[k, m] * d)
            usage = np.where(tau >= 0, tau / robot.torque_max, tau / robot.torque_min)
            assert np.max(usage) == pytest.approx(1.0, abs=1e-9)


def test_isotropic_is_the_distance_to_the_nearest_facet(robot):
    points = random_points(robot, 5, 9)
    iso = isotropic_force(robot, points)
    dense = force_capability(robot, points, random_directions(4000, 10))
    assert np.all(iso <= dense.min(axis=1) * (1 + 1e-12))
    assert np.all(dense.min(axis=1) <= iso * 1.05)
    for k, p in enumerate(points):
        normals, offsets = hull_of_forces(robot, p)
        assert iso[k] == pytest.approx(np.min(offsets), rel=1e-9)
        # The nearest facet normal is a direction where the LP gives exactly the iso force.
        nearest = normals[np.argmin(offsets)]
        assert lp_capability(robot, p, nearest, False) == pytest.approx(iso[k], rel=1e-9)


def test_isotropic_scaling_and_gravity(robot):
    points = random_points(robot, 5, 11)
    dense = random_directions(4000, 12)
    for gravity in (False, True):
        for method in ('optimal', 'scaling'):
            iso = isotropic_force(robot, points, method, gravity)
            sampled = force_capability(robot, points, dense, method, gravity).min(axis=1)
            assert np.all(iso <= sampled * (1 + 1e-12))
            assert np.all(sampled <= iso * 1.05)
    for k, p in enumerate(points):
        normals, offsets = hull_of_forces(robot, p)
        bias = robot.gravity_wrench(p)
        expected = np.min(offsets - normals @ bias)
        assert isotropic_force(robot, p, gravity=True) == pytest.approx(expected, rel=1e-9)


def test_unreachable_points_are_nan_and_shapes():
    robot = load_robot(ROBOTS / '4n-3.yaml')
    points = np.array([[0.0, 0.0, -0.775], [0.0, 0.0, 2.0], [3.0, 0.0, -0.7],
                       [np.nan, 0.0, -0.8]])
    forces = force_capability(robot, points, np.eye(3))
    assert forces.shape == (4, 3)
    assert np.all(np.isfinite(forces[0])) and np.all(np.isnan(forces[1:]))
    assert np.all(np.isnan(isotropic_force(robot, points)[1:]))
    assert np.all(np.isnan(force_capability(robot, points, np.eye(3), 'scaling')[1:]))
    single = force_capability(robot, points[0], [0.0, 0.0, 5.0])
    assert single.shape == (1,)
    assert single[0] == pytest.approx(forces[0, 2], rel=1e-12)   # directions normalised
    assert np.ndim(isotropic_force(robot, points[0])) == 0
    with pytest.raises(ValueError, match='directions'):
        force_capability(robot, points, [[0.0, 0.0, 0.0]])
    with pytest.raises(ValueError, match='method'):
        force_capability(robot, points, np.eye(3), method='lp')
    with pytest.raises(ValueError, match='points'):
        force_capability(robot, np.zeros((2, 2)), np.eye(3))


def test_a_load_beyond_the_limits_leaves_zero_capability():
    robot = load_robot(ROBOTS / '4n-1.yaml').with_payload(500.0)
    p = np.array([0.0, 0.0, -0.775])
    J = robot.jacobian(p)
    # Independent: holding 500 kg needs more than the box allows (bounded least squares).
    result = linprog(np.zeros(4), A_eq=J.T, b_eq=robot.gravity_wrench(p),
                     bounds=list(zip(robot.torque_min, robot.torque_max)), method='highs')
    assert result.status == 2   # infeasible
    for method in ('optimal', 'scaling'):
        assert np.all(force_capability(robot, p, np.eye(3), method, gravity=True) == 0.0)
        assert isotropic_force(robot, p, method, gravity=True) == 0.0
        assert np.all(force_capability(robot, p, np.eye(3), method) > 0.0)
