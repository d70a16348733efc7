"""Rigid-body dynamics against independent routes: energy balance, kinetic energy of the
bodies, potential energy gradient, Lagrange's equations by finite differences."""

import copy

import numpy as np
import pytest

from redelta_core import load_robot, robot_from_dict
from robot_reference import (ROBOT_FILES, ROBOT_IDS, ROBOTS, derivative, kinetic_energy,
                             potential_energy, random_points, straight_path)


@pytest.fixture(params=ROBOT_FILES, ids=ROBOT_IDS, scope='module')
def robot(request):
    return load_robot(request.param)


def random_state(robot, rng, count):
    points = random_points(robot, count, rng)
    return points, rng.normal(size=(count, 3)) * 1.5, rng.normal(size=(count, 3)) * 25.0


def test_power_balance_matches_the_rate_of_total_energy(robot):
    """W . v = d/dt (T + V) - F_ext . v, with T and V summed over the bodies."""
    rng = np.random.default_rng(10)
    points, velocities, accelerations = random_state(robot, rng, 12)
    external = rng.normal(size=(12, 3)) * 20.0
    wrench = robot.task_wrench(points, velocities, accelerations, external_force=external)
    for p, v, a, f, w in zip(points, velocities, accelerations, external, wrench):
        path = straight_path(p, v, a)
        energy_rate = derivative(
            lambda t: kinetic_energy(robot, path, t) + potential_energy(robot, path(t)),
            0.0, 3e-4)
        power = w @ v
        assert power == pytest.approx(energy_rate - f @ v,
                                      rel=1e-6, abs=1e-6 * np.linalg.norm(w) * np.linalg.norm(v))


def test_mass_matrix_gives_the_kinetic_energy_of_the_bodies(robot):
    """1/2 v^T M(p) v equals T from the body velocities, for any v: so M is right entirely."""
    rng = np.random.default_rng(11)
    points = random_points(robot, 8, rng)
    mass = robot.mass_matrix(points)
    for p, m in zip(points, mass):
        np.testing.assert_allclose(m, m.T, atol=1e-12)
        assert np.all(np.linalg.eigvalsh(m) > 0.0)
        for v in rng.normal(size=(4, 3)):
            expected = kinetic_energy(robot, lambda t: p + v * t, 0.0, step=1e-4)
            assert 0.5 * v @ m @ v == pytest.approx(expected, rel=1e-9)


def test_static_wrench_is_the_gradient_of_the_potential_energy(robot):
    rng = np.random.default_rng(12)
    for p in random_points(robot, 10, rng):
        gradient = np.array([derivative(lambda s: potential_energy(robot, p + s * e), 0.0, 1e-4)
                             for e in np.eye(3)])
        np.testing.assert_allclose(robot.gravity_wrench(p), gradient, rtol=1e-8,
                                   atol=1e-8 * np.linalg.norm(gradient))


def test_task_wrench_satisfies_lagrange_equations(robot):
    """W + F_ext = d/dt dT/dv - dT/dp + dV/dp, every term by finite differences of the body
    energies (T is quadratic in v, so dT/dv by central differences is exact)."""
    rng = np.random.default_rng(13)
    points, velocities, accelerations = random_state(robot, rng, 4)

    def kinetic(p, v):
        return kinetic_energy(robot, lambda t: p + v * t, 0.0)

    def momentum(p, v, dv=1e-2):
        return np.array([(kinetic(p, v + dv * e) - kinetic(p, v - dv * e)) / (2 * dv)
                         for e in np.eye(3)])

    for p, v, a in zip(points, velocities, accelerations):
        momentum_rate = derivative(lambda t: momentum(p + v * t + 0.5 * a * t * t, v + a * t),
                                   0.0, 3e-4)
        kinetic_gradient = np.array([derivative(lambda s: kinetic(p + s * e, v), 0.0, 3e-4)
                                     for e in np.eye(3)])
        potential_gradient = np.array([
            derivative(lambda s: potential_energy(robot, p + s * e), 0.0, 1e-4)
            for e in np.eye(3)])
        expected = momentum_rate - kinetic_gradient + potential_gradient
        np.testing.assert_allclose(robot.task_wrench(p, v, a), expected, rtol=1e-6,
                                   atol=1e-6 * np.linalg.norm(expected))


def test_forward_dynamics_inverts_task_wrench(robot):
    rng = np.random.default_rng(14)
    points, velocities, accelerations = random_state(robot, rng, 50)
    external = rng.normal(size=(50, 3)) * 10.0
    wrench = robot.task_wrench(points, velocities, accelerations, external_force=external)
    jac = robot.jacobian(points)
    # Any tau with J^T tau = W: min-norm plus a random null-space component.
    tau = np.stack([np.linalg.pinv(j.T) @ w for j, w in zip(jac, wrench)])
    for k, j in enumerate(jac):
        null = np.linalg.svd(j.T)[2][3:]
        tau[k] += rng.normal(size=null.shape[0]) @ null * 30.0 if null.size else 0.0
    back = robot.forward_dynamics(points, velocities, tau, external_force=external)
    np.testing.assert_allclose(back, accelerations, rtol=1e-9, atol=1e-9)
    single = robot.forward_dynamics(points[0], velocities[0], tau[0], external[0])
    np.testing.assert_allclose(single, accelerations[0], rtol=1e-9, atol=1e-9)


def test_platform_mass_alone_at_rest_needs_minus_m_g():
    robot = load_robot(ROBOT_FILES[0])
    data = _as_dict(robot)
    for key in ('upper_arm_mass', 'upper_arm_inertia', 'forearm_rod_mass', 'elbow_mass'):
        data['inertia'][key] = 0.0
    data['inertia']['platform_mass'] = 2.5
    bare = robot_from_dict(data)
    rng = np.random.default_rng(15)
    points = random_points(bare, 20, rng)
    zero = np.zeros_like(points)
    expected = -2.5 * np.array([0.0, 0.0, -9.81])
    np.testing.assert_allclose(bare.task_wrench(points, zero, zero),
                               np.broadcast_to(expected, points.shape), atol=1e-12)
    # With motion, the platform alone obeys Newton: W = m (a - g).
    a = rng.normal(size=3)
    np.testing.assert_allclose(bare.task_wrench(points[0], rng.normal(size=3), a),
                               2.5 * (a - np.array([0.0, 0.0, -9.81])), atol=1e-12)


def test_lumped_rod_model_is_an_option_and_differs_from_the_exact_one():
    robot = load_robot(ROBOT_FILES[0])
    lumped = robot.with_rod_model('lumped')
    assert robot.rod_model == 'exact'
    p, v, a = np.array([0.05, 0.0, -0.8]), np.array([1.0, -0.5, 0.3]), np.array([5.0, 2, -3])
    exact_w, lumped_w = robot.task_wrench(p, v, a), lumped.task_wrench(p, v, a)
    assert np.linalg.norm(exact_w - lumped_w) > 1e-3
    # Gravity does not depend on how the rod inertia is modelled.
    np.testing.assert_allclose(robot.gravity_wrench(p), lumped.gravity_wrench(p), atol=1e-12)
    # Lumped kinetic energy: half of each rod at the elbow, half at the platform.
    m_r = robot.forearm_rod_mass
    qd = robot.joint_velocities(p, v)
    expected = 0.5 * (robot.platform_mass + robot.n * m_r[0]) * v @ v + np.sum(
        0.5 * (robot.upper_arm_inertia + (robot.elbow_mass + m_r) * robot.upper_arm_length**2)
        * qd**2)
    assert 0.5 * v @ lumped.mass_matrix(p) @ v == pytest.approx(expected, rel=1e-12)


def test_payload_adds_platform_mass():
    robot = load_robot(ROBOT_FILES[0])
    heavier = robot.with_payload(0.5)
    p, zero = np.array([0.0, 0.0, -0.775]), np.zeros(3)
    np.testing.assert_allclose(heavier.gravity_wrench(p) - robot.gravity_wrench(p),
                               [0.0, 0.0, 0.5 * 9.81], atol=1e-12)
    np.testing.assert_allclose(heavier.mass_matrix(p) - robot.mass_matrix(p), 0.5 * np.eye(3),
                               atol=1e-12)
    assert heavier.platform_mass == robot.platform_mass + 0.5
    accelerating = np.array([0.0, 0.0, 2.0])
    np.testing.assert_allclose(
        heavier.task_wrench(p, zero, accelerating) - robot.task_wrench(p, zero, accelerating),
        0.5 * (accelerating - robot.gravity), atol=1e-12)


def test_copper_loss():
    robot = load_robot(ROBOT_FILES[0])
    tau = np.arange(1.0, robot.n + 1.0) * 10.0
    current = tau / robot.torque_constant
    expected = float(np.sum(robot.winding_resistance * current**2))
    assert robot.copper_loss(tau) == pytest.approx(expected, rel=1e-15)
    assert robot.copper_loss(np.stack([tau, 2 * tau])).shape == (2,)


def _as_dict(robot):
    return {
        'name': robot.name,
        'arms': [{'angle': float(a), 'torque_max': float(t), 'torque_constant': float(k),
                  'winding_resistance': float(r)}
                 for a, t, k, r in zip(robot.angles, robot.torque_max, robot.torque_constant,
                                       robot.winding_resistance)],
        'geometry': {'base_radius': 0.2, 'platform_radius': 0.05, 'upper_arm_length': 0.4,
                     'forearm_length': 0.9},
        'inertia': {'platform_mass': 1.0, 'upper_arm_mass': 1.2, 'upper_arm_com': 0.16,
                    'upper_arm_inertia': 0.118, 'forearm_rod_mass': 0.12, 'elbow_mass': 0.15},
        'gravity': [0.0, 0.0, -9.81],
    }


def test_a_torque_scale_scales_the_limits_and_the_force_capability_and_nothing_else():
    """Robot.with_torque_scale: the zonotope {J^T tau : tau in the box} scales linearly with
    the box, so the isotropic force scales by the same factor (no gravity); kinematics and
    dynamics stay bit for bit."""
    from redelta_core import isotropic_force
    robot = load_robot(ROBOTS / '4n-1.yaml')
    weaker = robot.with_torque_scale(0.5)
    np.testing.assert_array_equal(weaker.torque_max, 0.5 * robot.torque_max)
    np.testing.assert_array_equal(weaker.torque_min, 0.5 * robot.torque_min)
    points = np.array([[0.0, 0.0, -0.775], [0.1, -0.05, -0.82]])
    np.testing.assert_allclose(isotropic_force(weaker, points),
                               0.5 * isotropic_force(robot, points), rtol=1e-12)
    np.testing.assert_array_equal(weaker.inverse_kinematics(points),
                                  robot.inverse_kinematics(points))
    np.testing.assert_array_equal(weaker.mass_matrix(points), robot.mass_matrix(points))
    for bad in (0.0, -1.0, float('nan')):
        with pytest.raises(ValueError, match='torque scale'):
            robot.with_torque_scale(bad)


def test_a_replaced_robot_has_its_own_constants():
    """dataclasses.replace on a Robot rebuilds its derived constants: a variant with other
    gravity, platform mass and forearms computes bit for bit what the same robot loaded from
    its own description does, on the batch and the single-point path, and the original is
    unchanged."""
    from dataclasses import replace
    base = _as_dict(load_robot(ROBOTS / '4n-3.yaml'))
    robot = robot_from_dict(base)
    moon = copy.deepcopy(base)
    moon['gravity'] = [0.0, 0.0, -1.62]
    moon['inertia']['platform_mass'] = 2.0
    moon['geometry']['forearm_length'] = 0.95
    loaded = robot_from_dict(moon)
    variant = replace(robot, gravity=np.array([0.0, 0.0, -1.62]), platform_mass=2.0,
                      forearm_length=np.full(robot.n, 0.95))
    points = np.array([[0.0, 0.0, -0.8], [0.1, -0.05, -0.85]])
    velocity = np.array([0.3, -0.2, 0.1])
    for method in ('gravity_wrench', 'mass_matrix', 'inverse_kinematics', 'jacobian'):
        for p in (points, points[0]):
            np.testing.assert_array_equal(getattr(variant, method)(p),
                                          getattr(loaded, method)(p), err_msg=method)
    np.testing.assert_array_equal(variant.point_dynamics(points[0], velocity).bias,
                                  loaded.point_dynamics(points[0], velocity).bias)
    np.testing.assert_array_equal(robot.gravity_wrench(points),
                                  robot_from_dict(base).gravity_wrench(points))
    assert not np.allclose(robot.gravity_wrench(points), variant.gravity_wrench(points))
