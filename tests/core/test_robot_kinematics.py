"""Kinematics of every shipped robot against independent routes (constraint, finite
differences, scipy least squares)."""

import numpy as np
import pytest
from scipy.optimize import least_squares

from redelta_core import UnreachableError, load_robot, robot_from_dict
from robot_reference import (ROBOT_FILES, ROBOT_IDS, attachments, derivative, elbows,
                             random_points, straight_path)


@pytest.fixture(params=ROBOT_FILES, ids=ROBOT_IDS, scope='module')
def robot(request):
    return load_robot(request.param)


def test_inverse_then_forward_kinematics_returns_the_point(robot):
    rng = np.random.default_rng(1)
    points = random_points(robot, 300, rng, margin=0.05)
    q = robot.inverse_kinematics(points)
    assert q.shape == (300, robot.n)
    back = robot.forward_kinematics(q, full_output=True)
    assert np.max(np.abs(back.position - points)) < 1e-10
    assert np.max(np.abs(back.residual)) < 1e-10
    # The loop-closure constraint |C_i - B_i| = l2, from the conventions of docs/model.md.
    for p, q_row in zip(points[:50], q[:50]):
        lengths = np.linalg.norm(attachments(robot, p) - elbows(robot, q_row), axis=1)
        np.testing.assert_allclose(lengths, robot.forearm_length, rtol=0, atol=1e-12)


def test_inverse_kinematics_takes_the_elbow_out_branch(robot):
    rng = np.random.default_rng(2)
    points = random_points(robot, 30, rng, margin=0.05)
    q = robot.inverse_kinematics(points)
    for p, q_row in zip(points, q):
        # The other root of ex cos q - ez sin q = K has the elbow less far out along the arm's
        # radial direction (signed: an elbow swung past the base axis is the inward branch).
        b = elbows(robot, q_row)
        c = attachments(robot, p)
        for i in range(robot.n):
            other = _other_branch(robot, p, i, q_row[i])
            b_other = elbows(robot, np.where(np.arange(robot.n) == i, other, q_row))[i]
            assert np.linalg.norm(c[i] - b_other) == pytest.approx(robot.forearm_length[i],
                                                                   abs=1e-9)
            radial = np.array([np.cos(robot.angles[i]), np.sin(robot.angles[i])])
            assert b[i, :2] @ radial > b_other[:2] @ radial


def _other_branch(robot, p, arm, q):
    """The second solution of the arm's loop closure: a dense scan of the closure error over
    a full turn starting just past q, then a scalar root search (scipy)."""
    from scipy.optimize import brentq
    attachment = attachments(robot, p)[arm]

    def closure(angles):
        qq = np.zeros((np.size(angles), robot.n))
        qq[:, arm] = angles
        b = robot.elbow_positions(qq)[:, arm]
        return np.linalg.norm(attachment - b, axis=1) - robot.forearm_length[arm]
    grid = q + np.linspace(1e-3, 2 * np.pi - 1e-3, 4000)
    values = closure(grid)
    change = np.nonzero(np.sign(values[:-1]) != np.sign(values[1:]))[0][0]
    return brentq(lambda x: closure(x)[0], grid[change], grid[change + 1], xtol=1e-14)


def test_single_point_and_batch_agree(robot):
    rng = np.random.default_rng(3)
    points = random_points(robot, 20, rng)
    batch_q = robot.inverse_kinematics(points)
    batch_j = robot.jacobian(points)
    assert batch_j.shape == (20, robot.n, 3)
    for k, p in enumerate(points):
        np.testing.assert_array_equal(robot.inverse_kinematics(p), batch_q[k])
        np.testing.assert_allclose(robot.jacobian(p), batch_j[k], rtol=1e-15, atol=0)


def test_jacobian_matches_finite_differences_of_inverse_kinematics(robot):
    rng = np.random.default_rng(4)
    points = random_points(robot, 40, rng)
    jac = robot.jacobian(points)
    for k, p in enumerate(points):
        numeric = np.stack([derivative(lambda s: robot.inverse_kinematics(p + s * e), 0.0, 1e-4)
                            for e in np.eye(3)], axis=1)
        np.testing.assert_allclose(jac[k], numeric, rtol=1e-6, atol=1e-6 * np.abs(numeric).max())


def test_joint_velocities_and_accelerations_match_finite_differences(robot):
    rng = np.random.default_rng(5)
    points = random_points(robot, 15, rng)
    for p in points:
        v = rng.normal(size=3) * 1.5
        a = rng.normal(size=3) * 20.0
        path = straight_path(p, v, a)
        qd = derivative(lambda t: robot.inverse_kinematics(path(t)), 0.0, 1e-4)
        qdd = derivative(lambda t: derivative(lambda s: robot.inverse_kinematics(path(s)), t,
                                              3e-4), 0.0, 3e-4)
        np.testing.assert_allclose(robot.joint_velocities(p, v), qd, rtol=1e-7, atol=1e-7)
        np.testing.assert_allclose(robot.joint_accelerations(p, v, a), qdd, rtol=1e-6,
                                   atol=1e-6 * np.abs(qdd).max())


def test_forward_kinematics_of_inconsistent_angles_is_the_least_squares_solution(robot):
    rng = np.random.default_rng(6)
    for p in random_points(robot, 10, rng):
        q = robot.inverse_kinematics(p) + rng.normal(scale=2e-3, size=robot.n)
        result = robot.forward_kinematics(q, full_output=True)
        b = elbows(robot, q)

        def residuals(x):
            return np.linalg.norm(attachments(robot, x) - b, axis=1) - robot.forearm_length
        reference = least_squares(residuals, p, xtol=1e-15, ftol=1e-15, gtol=1e-15)
        np.testing.assert_allclose(result.residual, residuals(result.position), atol=1e-15)
        if robot.n == 3:
            # Three arms always close the loop: the residual vanishes.
            assert np.max(np.abs(result.residual)) < 1e-10
        else:
            assert result.rms_residual > 1e-8
        assert np.sum(result.residual**2) <= np.sum(reference.fun**2) * (1 + 1e-9) + 1e-24
        np.testing.assert_allclose(result.position, reference.x, atol=1e-9)


def test_unreachable_points_raise_naming_the_arm(robot):
    with pytest.raises(UnreachableError, match=r'arm \d') as info:
        robot.inverse_kinematics([0.0, 0.0, -2.0])
    assert 0 <= info.value.arm < robot.n
    points = np.array([[0.0, 0.0, -0.775], [0.0, 0.0, -0.8], [3.0, 0.0, -0.5]])
    with pytest.raises(UnreachableError, match=r'row 2') as info:
        robot.jacobian(points)
    assert info.value.point_index == 2
    np.testing.assert_array_equal(robot.reachable(points), [True, True, False])
    with pytest.raises(UnreachableError):
        robot.task_wrench([np.nan, 0.0, -0.8], np.zeros(3), np.zeros(3))


def test_unreachable_point_named_arm_is_the_one_that_cannot_close(robot):
    # Far out along arm 0's direction: the arms on the other side cannot reach.
    direction = np.array([np.cos(robot.angles[0]), np.sin(robot.angles[0]), 0.0])
    point = 1.35 * direction + np.array([0.0, 0.0, -0.3])
    with pytest.raises(UnreachableError) as info:
        robot.inverse_kinematics(point)
    single = arm_closes_loop(robot, point, info.value.arm)
    assert not single


def arm_closes_loop(robot, point, arm):
    """Whether arm ``arm`` alone closes its loop at ``point``, by a dense scan over q."""
    angles = np.linspace(-np.pi, np.pi, 20001)
    qq = np.zeros((angles.size, robot.n))
    qq[:, arm] = angles
    b = robot.elbow_positions(qq)[:, arm]
    distance = np.linalg.norm(attachments(robot, point)[arm] - b, axis=1)
    return bool(np.any(distance <= robot.forearm_length[arm]) and
                np.any(distance >= robot.forearm_length[arm]))


def test_conditioning_and_workspace_grid(robot):
    grid = robot.workspace_grid(spacing=0.08)
    assert len(grid) > 100
    assert np.all(robot.reachable(grid))
    cond = robot.conditioning(grid)
    assert np.all((cond >= 0.0) & (cond <= 1.0))
    # Independent: singular values of the Jacobian at one point.
    p = np.array([0.0, 0.0, -0.775])
    sv = np.linalg.svd(robot.jacobian(p), compute_uv=False)
    assert robot.conditioning(p) == pytest.approx(sv[-1] / sv[0], rel=1e-12)
    assert robot.conditioning([5.0, 0.0, 0.0]) == 0.0


def test_arms_of_different_sizes():
    data = {
        'name': 'mixed',
        'arms': [{'angle': a, 'torque_max': 100.0, 'torque_constant': 10.0,
                  'winding_resistance': 1.2} for a in (0.0, 2.0, 4.0)],
        'geometry': {'base_radius': 0.2, 'platform_radius': 0.05, 'upper_arm_length': 0.4,
                     'forearm_length': 0.9},
        'inertia': {'platform_mass': 1.0, 'upper_arm_mass': 1.2, 'upper_arm_com': 0.16,
                    'upper_arm_inertia': 0.118, 'forearm_rod_mass': 0.12, 'elbow_mass': 0.15},
        'gravity': [0.0, 0.0, -9.81],
    }
    data['arms'][1].update(forearm_length=0.95, upper_arm_length=0.35, base_radius=0.22)
    robot = robot_from_dict(data)
    np.testing.assert_allclose(robot.forearm_length, [0.9, 0.95, 0.9])
    p = np.array([0.03, -0.02, -0.8])
    q = robot.inverse_kinematics(p)
    lengths = np.linalg.norm(attachments(robot, p) - elbows(robot, q), axis=1)
    np.testing.assert_allclose(lengths, robot.forearm_length, atol=1e-12)
    np.testing.assert_allclose(robot.forward_kinematics(q), p, atol=1e-10)
