"""The single-point fast path of Robot (the compiled kernels of redelta_core.point_kernels)
against the batch path.

The independent route is the (k, 3) batch call, itself checked against finite differences,
energies and the loop closure (test_robot_kinematics.py, test_robot_dynamics.py): every
single-point result must equal its batch row within 1e-12 relative.  Also: the same
UnreachableError (arm and message) for unreachable and non-finite points, unchanged shape
errors and broadcasting, the plant's RK4 against an RK4 written here on the batch forward
dynamics, the state estimator against the batch forward kinematics, and the 3 x 3 solve.
"""

import numpy as np
import pytest
from robot_reference import ROBOT_FILES, ROBOT_IDS

from redelta_core import UnreachableError, load_robot
from redelta_core.control import StateEstimator, TaskSpaceController, estimate_state
from redelta_core.linalg3 import solve3, solve_spd3
from redelta_core.point_kernels import kernel_array, peak_torque_ratio
from redelta_core.robot import PointDynamics
from redelta_core.simulation import Friction, PlantSimulator, applied_torque

RTOL = 1e-12
# Absolute slack per row, relative to the row's largest entry: components that cancel to
# nearly zero (a horizontal bias under vertical gravity) carry the rounding of the others.
ATOL_OF_ROW = 1e-13
POINTS = 200


@pytest.fixture(scope='module', params=ROBOT_FILES, ids=ROBOT_IDS)
def robot(request):
    return load_robot(request.param)


def sample_points(robot, count, rng, margin=0.05):
    """``count`` seeded random reachable points, spread over the whole workspace box."""
    lower, upper = robot.workspace_bounds()
    upper[2] = 0.0
    points = np.empty((0, 3))
    while len(points) < count:
        candidates = rng.uniform(lower, upper, size=(20 * count, 3))
        points = np.vstack([points, candidates[robot.reachable(candidates, margin)]])
    return points[:count]


def motion(robot, seed):
    """Points (k, 3), velocities (k, 3) m/s, accelerations (k, 3) m/s^2, torques (k, n) N m
    and external forces (k, 3) N, seeded."""
    rng = np.random.default_rng(seed)
    points = sample_points(robot, POINTS, rng)
    shape = points.shape
    return (points, rng.normal(size=shape), 10.0 * rng.normal(size=shape),
            20.0 * rng.normal(size=(POINTS, robot.n)), 10.0 * rng.normal(size=shape))


def assert_row(single, batch_row, name):
    assert single.shape == batch_row.shape, name
    np.testing.assert_allclose(single, batch_row, rtol=RTOL,
                               atol=ATOL_OF_ROW * np.abs(batch_row).max(), err_msg=name)


@pytest.mark.parametrize('rod_model', ['exact', 'lumped'])
def test_every_single_point_result_equals_its_batch_row(robot, rod_model):
    model = robot.with_rod_model(rod_model)
    points, velocities, accelerations, torques, forces = motion(model, seed=11)
    batch = {
        'inverse_kinematics': model.inverse_kinematics(points),
        'jacobian': model.jacobian(points),
        'joint_velocities': model.joint_velocities(points, velocities),
        'joint_accelerations': model.joint_accelerations(points, velocities, accelerations),
        'mass_matrix': model.mass_matrix(points),
        'gravity_wrench': model.gravity_wrench(points),
        'task_wrench': model.task_wrench(points, velocities, accelerations),
        'task_wrench_external': model.task_wrench(points, velocities, accelerations, forces),
        'forward_dynamics': model.forward_dynamics(points, velocities, torques),
        'forward_dynamics_external': model.forward_dynamics(points, velocities, torques, forces),
        'bias': model.task_wrench(points, velocities, np.zeros_like(points)),
    }
    for k, (p, v, a, tau, f) in enumerate(zip(points, velocities, accelerations, torques,
                                              forces)):
        dynamics = model.point_dynamics(p, v)
        single = {
            'inverse_kinematics': model.inverse_kinematics(p),
            'jacobian': model.jacobian(p),
            'joint_velocities': model.joint_velocities(p, v),
            'joint_accelerations': model.joint_accelerations(p, v, a),
            'mass_matrix': model.mass_matrix(p),
            'gravity_wrench': model.gravity_wrench(p),
            'task_wrench': model.task_wrench(p, v, a),
            'task_wrench_external': model.task_wrench(p, v, a, f),
            'forward_dynamics': model.forward_dynamics(p, v, tau),
            'forward_dynamics_external': model.forward_dynamics(p, v, tau, f),
            'bias': dynamics.bias,
        }
        for name, value in single.items():
            assert_row(value, batch[name][k], name)
        assert_row(dynamics.q, batch['inverse_kinematics'][k], 'point_dynamics.q')
        assert_row(dynamics.jacobian, batch['jacobian'][k], 'point_dynamics.jacobian')
        assert_row(dynamics.mass, batch['mass_matrix'][k], 'point_dynamics.mass')
        assert_row(dynamics.joint_velocities, batch['joint_velocities'][k],
                   'point_dynamics.joint_velocities')
        assert_row(dynamics.wrench(a, f), batch['task_wrench_external'][k],
                   'point_dynamics.wrench')
        assert_row(dynamics.acceleration(tau, f), batch['forward_dynamics_external'][k],
                   'point_dynamics.acceleration')


def test_single_point_inverse_kinematics_is_bit_identical(robot):
    """q enters every other result; the batch path's numpy arctan2 is used on purpose."""
    points = motion(robot, seed=12)[0]
    batch = robot.inverse_kinematics(points)
    single = np.array([robot.inverse_kinematics(p) for p in points])
    np.testing.assert_array_equal(single, batch)


def unreachable_points(robot, rng):
    """Points outside the workspace, a few just outside it, and non-finite ones."""
    lower, upper = robot.workspace_bounds()
    candidates = rng.uniform(lower, upper, size=(4000, 3))
    outside = candidates[~robot.reachable(candidates)][:40]
    # Just beyond the boundary: the first unreachable point along rays from the centre.
    centre = np.array([0.0, 0.0, -0.775])
    directions = rng.normal(size=(20, 3))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    steps = np.linspace(0.0, 2.0, 4001)
    rays = centre + steps[None, :, None] * directions[:, None, :]
    first_out = np.argmin(robot.reachable(rays.reshape(-1, 3)).reshape(rays.shape[:2]), axis=1)
    boundary = rays[np.arange(len(rays)), first_out]
    non_finite = np.array([[np.nan, 0.0, -0.8], [0.0, np.nan, -0.8], [0.0, 0.0, np.nan],
                           [np.inf, 0.0, -0.8], [0.0, -np.inf, -0.8], [0.0, 0.0, -np.inf]])
    return np.vstack([outside, boundary, non_finite])


def single_point_calls(robot, p):
    v, a, tau = np.ones(3), np.ones(3), np.ones(robot.n)
    return {
        'inverse_kinematics': lambda: robot.inverse_kinematics(p),
        'jacobian': lambda: robot.jacobian(p),
        'joint_velocities': lambda: robot.joint_velocities(p, v),
        'joint_accelerations': lambda: robot.joint_accelerations(p, v, a),
        'mass_matrix': lambda: robot.mass_matrix(p),
        'gravity_wrench': lambda: robot.gravity_wrench(p),
        'task_wrench': lambda: robot.task_wrench(p, v, a),
        'forward_dynamics': lambda: robot.forward_dynamics(p, v, tau),
        'point_dynamics': lambda: robot.point_dynamics(p, v),
    }


def test_unreachable_and_non_finite_points_raise_like_the_batch_path(robot):
    points = unreachable_points(robot, np.random.default_rng(13))
    arms_seen = set()
    for p in points:
        # The batch path with one row (numpy warns about the inf arithmetic; floats do not).
        with pytest.raises(UnreachableError) as batch, np.errstate(invalid='ignore'):
            robot.inverse_kinematics(p[None, :])
        arms_seen.add(batch.value.arm)
        for name, call in single_point_calls(robot, p).items():
            with pytest.raises(UnreachableError) as single:
                call()
            assert single.value.arm == batch.value.arm, name
            assert single.value.point_index is None, name
            assert str(single.value) == str(batch.value), name
            np.testing.assert_array_equal(single.value.point, p)
    assert len(arms_seen) > 1        # the points really exercise different arms


def test_shape_errors_and_broadcasting_are_unchanged():
    robot = load_robot(ROBOT_FILES[0])
    p = np.array([0.02, -0.01, -0.8])
    with pytest.raises(ValueError, match=r'expected shape \(3,\) or \(k, 3\), got \(4,\)'):
        robot.jacobian(np.zeros(4))
    with pytest.raises(ValueError, match=r'expected shape \(3,\) or \(k, 3\), got \(3, 1\)'):
        robot.mass_matrix(np.zeros((3, 1)))
    with pytest.raises(ValueError, match=r'point: expected shape \(3,\)'):
        robot.point_dynamics(p[None, :], np.zeros(3))
    with pytest.raises(ValueError, match=r'velocity: expected shape \(3,\)'):
        robot.point_dynamics(p, np.zeros(2))
    with pytest.raises(ValueError):
        robot.forward_dynamics(p, np.zeros(3), np.zeros(robot.n + 1))
    # Scalars and (1, 3) rows still broadcast (through the batch path), and agree with the
    # single-point path given the full vectors.
    zeros, tau = np.zeros(3), np.full(robot.n, 2.0)
    np.testing.assert_allclose(robot.task_wrench(p, 0.0, 0.0), robot.task_wrench(p, zeros, zeros),
                               rtol=RTOL)
    np.testing.assert_allclose(robot.forward_dynamics(p, zeros, 2.0),
                               robot.forward_dynamics(p, zeros, tau), rtol=RTOL)
    np.testing.assert_allclose(robot.task_wrench(p, zeros, zeros, np.ones((1, 3))),
                               robot.task_wrench(p, zeros, zeros, np.ones(3)), rtol=RTOL)
    # Lists are points too.
    np.testing.assert_array_equal(robot.jacobian(p.tolist()), robot.jacobian(p))
    assert isinstance(robot.point_dynamics(p, zeros), PointDynamics)


def batch_rk4(robot, p, v, tau, dt, steps, friction=None, external_force=None):
    """Classic RK4 on the batch forward dynamics ((1, 3) rows), friction from J v."""
    def acceleration(p, v):
        total = tau
        if friction is not None:
            total = tau + friction.torque(robot.jacobian(p[None, :])[0] @ v)
        force = None if external_force is None else external_force[None, :]
        return robot.forward_dynamics(p[None, :], v[None, :], total[None, :], force)[0]

    for _ in range(steps):
        k1v = acceleration(p, v)
        k2v = acceleration(p + 0.5 * dt * v, v + 0.5 * dt * k1v)
        k3v = acceleration(p + 0.5 * dt * (v + 0.5 * dt * k1v), v + 0.5 * dt * k2v)
        k4v = acceleration(p + dt * (v + 0.5 * dt * k2v), v + dt * k3v)
        k2p, k3p, k4p = v + 0.5 * dt * k1v, v + 0.5 * dt * k2v, v + dt * k3v
        p, v = (p + dt / 6.0 * (v + 2.0 * k2p + 2.0 * k3p + k4p),
                v + dt / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v))
    return p, v


@pytest.mark.parametrize('name', ['3n', '4n-3', '6n-1'])
@pytest.mark.parametrize('rod_model', ['exact', 'lumped'])
def test_plant_step_follows_the_batch_rk4(name, rod_model):
    robot = load_robot(ROBOT_FILES[ROBOT_IDS.index(name)]).with_rod_model(rod_model)
    p0, v0 = np.array([0.03, -0.02, -0.775]), np.array([0.4, -0.3, 0.2])
    tau = np.linspace(-3.0, 5.0, robot.n)
    force = np.array([1.0, -2.0, 3.0])
    friction = Friction(viscous=np.linspace(0.2, 1.0, robot.n), coulomb=0.3)
    for kwargs in ({}, {'friction': friction}):
        sim = PlantSimulator(robot, 1e-3, p0, v0, **kwargs)
        total = tau + (friction.torque(robot.jacobian(p0[None, :])[0] @ v0) if kwargs else 0.0)
        np.testing.assert_allclose(
            sim.acceleration(p0, v0, tau, force),
            robot.forward_dynamics(p0[None, :], v0[None, :], total[None, :], force[None, :])[0],
            rtol=1e-12, atol=1e-12)
        for _ in range(200):
            sim.step(tau, force)
        p, v = batch_rk4(robot, p0, v0, tau, 1e-3, 200, kwargs.get('friction'), force)
        assert np.linalg.norm(sim.position - p0) > 0.05          # it really moved
        np.testing.assert_allclose(sim.position, p, rtol=0, atol=1e-12)
        np.testing.assert_allclose(sim.velocity, v, rtol=0, atol=1e-12)
        measured = sim.measure()
        np.testing.assert_allclose(measured.position,
                                   robot.inverse_kinematics(sim.position[None, :])[0],
                                   rtol=RTOL, atol=1e-15)
        np.testing.assert_allclose(
            measured.velocity, robot.jacobian(sim.position[None, :])[0] @ sim.velocity,
            rtol=RTOL, atol=1e-14)


@pytest.mark.parametrize('name', ['3n', '4n-3', '6n-1'])
def test_plant_steps_from_the_state_it_holds(name):
    """measure() then step() (the plant node's loop) follows the batch RK4, and so does a
    step from a state changed in place after measure() (the node zeroes the velocity when
    the simulation leaves the workspace)."""
    robot = load_robot(ROBOT_FILES[ROBOT_IDS.index(name)])
    p0, v0 = np.array([0.03, -0.02, -0.775]), np.array([0.4, -0.3, 0.2])
    tau = np.linspace(-3.0, 5.0, robot.n)
    sim = PlantSimulator(robot, 1e-3, p0, v0)
    for _ in range(100):
        sim.measure()
        sim.step(tau)
    p, v = batch_rk4(robot, p0, v0, tau, 1e-3, 100, None, None)
    np.testing.assert_allclose(sim.position, p, rtol=0, atol=1e-12)
    np.testing.assert_allclose(sim.velocity, v, rtol=0, atol=1e-12)
    sim.measure()
    sim.velocity[:] = 0.0                      # in place, after the measurement
    sim.step(tau)
    p, v = batch_rk4(robot, p, np.zeros(3), tau, 1e-3, 1, None, None)
    np.testing.assert_allclose(sim.position, p, rtol=0, atol=1e-12)
    np.testing.assert_allclose(sim.velocity, v, rtol=0, atol=1e-12)


def test_estimator_and_controller_match_the_batch_route(robot):
    """Warm-started float Gauss-Newton vs the batch FK; controller wrench vs the batch M."""
    points, velocities, accelerations = motion(robot, seed=14)[:3]
    estimator = StateEstimator(robot)
    controller = TaskSpaceController(robot, kp=400.0, kd=40.0)
    # A slowly moving path (warm starts converge), then jumps (the full FK takes over).
    path = points[0] + np.linspace(0.0, 1.0, 50)[:, None] * 0.02 * (points[1] - points[0])
    for p, v, a in zip(np.vstack([path, points[:50]]), velocities, accelerations):
        q = robot.inverse_kinematics(p[None, :])[0]
        qdot = robot.jacobian(p[None, :])[0] @ v
        state = estimator.estimate(q, qdot)
        expected = estimate_state(robot, q, qdot)
        np.testing.assert_allclose(state.position, expected.position, rtol=0, atol=1e-12)
        np.testing.assert_allclose(state.velocity, expected.velocity, rtol=1e-9, atol=1e-11)
        np.testing.assert_allclose(state.jacobian, expected.jacobian, rtol=1e-9, atol=1e-11)
        wrench = controller.wrench(state, p, v, a)
        mass = robot.mass_matrix(state.position[None, :])[0]
        accel = 400.0 * (p - state.position) + 40.0 * (v - state.velocity)
        np.testing.assert_allclose(wrench, a + mass @ accel, rtol=1e-12, atol=1e-10)


def test_the_compiled_estimate_answers_a_loop_and_matches_the_batch_route(robot):
    """Along a slowly moving path every estimate after the first is the one compiled call
    (FK, J and M(p), v); p against the points the angles came from, v, J and M against the
    batch rows; a jump it cannot follow goes back to the step-by-step route."""
    points, velocities = motion(robot, seed=18)[:2]
    estimator = StateEstimator(robot)
    path = points[0] + np.linspace(0.0, 1.0, 40)[:, None] * 0.02 * (points[1] - points[0])
    for k, (p, v) in enumerate(zip(path, velocities)):
        q = robot.inverse_kinematics(p[None, :])[0]
        qdot = robot.jacobian(p[None, :])[0] @ v
        if k:
            state = estimator._compiled_estimate(q, qdot)
            assert state is not None
        else:
            state = estimator.estimate(q, qdot)
        np.testing.assert_allclose(state.position, p, rtol=0, atol=1e-12)
        np.testing.assert_allclose(state.velocity, v, rtol=1e-9, atol=1e-11)
        assert_row(state.jacobian, robot.jacobian(p[None, :])[0], 'jacobian')
        assert_row(state.mass, robot.mass_matrix(p[None, :])[0], 'mass')
        assert state.residual < 1e-12
    # one Gauss-Newton iteration cannot reach 1e-12 m from 1 cm away: the full FK answers
    single = StateEstimator(robot, max_iterations=1)
    single.estimate(robot.inverse_kinematics(path[-1][None, :])[0], np.zeros(robot.n))
    near = path[-1] + np.array([0.006, -0.005, 0.006])
    q_near = robot.inverse_kinematics(near[None, :])[0]
    assert single._compiled_estimate(q_near, np.zeros(robot.n)) is None
    np.testing.assert_allclose(single.estimate(q_near, np.zeros(robot.n)).position, near,
                               rtol=0, atol=1e-12)


def test_closed_form_spd_solve_matches_numpy():
    rng = np.random.default_rng(15)
    for _ in range(500):
        factor = rng.normal(size=(3, 3))
        matrix = factor @ factor.T + 0.1 * np.eye(3)
        rhs = rng.normal(size=3)
        upper = (matrix[0, 0], matrix[0, 1], matrix[0, 2], matrix[1, 1], matrix[1, 2],
                 matrix[2, 2])
        np.testing.assert_allclose(solve_spd3(*upper, *rhs), np.linalg.solve(matrix, rhs),
                                   rtol=1e-10, atol=1e-12)
    # Not positive definite: the numpy fallback, with its result or its error.
    assert solve_spd3(1.0, 0.0, 0.0, -1.0, 0.0, 1.0, 1.0, 1.0, 1.0) is None
    np.testing.assert_allclose(solve3((1.0, 0.0, 0.0, -1.0, 0.0, 1.0), (1.0, 1.0, 1.0)),
                               [1.0, -1.0, 1.0])
    with pytest.raises(np.linalg.LinAlgError):
        solve3((1.0, 1.0, 0.0, 1.0, 0.0, 1.0), (1.0, 1.0, 1.0))


def test_jacobian_and_mass_of_one_evaluation_match_the_batch_route(robot):
    """J and M(p) from one evaluation of the arms (the estimator's) against the batch rows."""
    points = sample_points(robot, POINTS, np.random.default_rng(16))
    jacobians, masses = robot.jacobian(points), robot.mass_matrix(points)
    for p, jac, mass in zip(points, jacobians, masses):
        single_jac, single_mass = robot.jacobian_and_mass(p)
        assert_row(single_jac, jac, 'jacobian')
        assert_row(single_mass, mass, 'mass')
    with pytest.raises(UnreachableError):
        robot.jacobian_and_mass([10.0, 0.0, 0.0])


def test_estimated_state_carries_the_mass_matrix_and_predicts_ahead(robot):
    p, v = motion(robot, seed=17)[:2]
    p, v = p[0], v[0]
    q = robot.inverse_kinematics(p[None, :])[0]
    state = StateEstimator(robot).estimate(q, robot.jacobian(p[None, :])[0] @ v)
    np.testing.assert_allclose(state.mass, robot.mass_matrix(state.position[None, :])[0],
                               rtol=1e-12, atol=1e-12)
    lead = 0.002
    ahead = state.predicted(robot, lead)
    np.testing.assert_array_equal(ahead.position, state.position + lead * state.velocity)
    np.testing.assert_array_equal(ahead.velocity, state.velocity)
    np.testing.assert_allclose(ahead.jacobian, robot.jacobian(ahead.position[None, :])[0],
                               rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(ahead.mass, robot.mass_matrix(ahead.position[None, :])[0],
                               rtol=1e-12, atol=1e-12)


def test_applied_torque_matches_the_numpy_formula(robot):
    """The compiled torque limits against the formula in numpy: non-finite -> 0, clipped to
    [torque_min, torque_max], failed -> 0; limited where clipped or non-finite."""
    rng = np.random.default_rng(5)
    for _ in range(50):
        tau = 2.0 * rng.normal(size=robot.n) * np.maximum(robot.torque_max, -robot.torque_min)
        tau[rng.random(robot.n) < 0.2] = rng.choice([np.nan, np.inf, -np.inf])
        failed = rng.random(robot.n) < 0.25
        finite = np.isfinite(tau)
        clean = np.where(finite, tau, 0.0)
        expected = np.where(failed, 0.0, np.clip(clean, robot.torque_min, robot.torque_max))
        applied, limited = applied_torque(robot, tau, failed)
        np.testing.assert_array_equal(applied, expected)
        np.testing.assert_array_equal(
            limited, (np.clip(clean, robot.torque_min, robot.torque_max) != clean) | ~finite)
    # a scalar command broadcasts to every actuator, as before
    applied, _ = applied_torque(robot, 0.5, np.zeros(robot.n, dtype=bool))
    np.testing.assert_array_equal(applied, np.clip(0.5, robot.torque_min, robot.torque_max))


def test_the_sensor_reading_equals_the_model_bit_for_bit(robot):
    """measure()'s lighter kernel (q and J v only) gives exactly the q and qdot of the full
    single-point evaluation (point_dynamics: the mass matrix and bias too), and the q of the
    batch inverse kinematics, at seeded states over the workspace; an unreachable state
    raises as the model does."""
    points, velocities, _, _, _ = motion(robot, 11)
    for point, velocity in zip(points[:60], velocities[:60]):
        sim = PlantSimulator(robot, 1e-3, point, velocity)
        measured = sim.measure()
        full = robot.point_dynamics(point, velocity)
        np.testing.assert_array_equal(measured.position, full.q)
        np.testing.assert_array_equal(measured.velocity, full.joint_velocities)
        np.testing.assert_array_equal(measured.position,
                                      robot.inverse_kinematics(point[None, :])[0])
    sim.position = np.array([0.0, 0.0, 5.0])       # far above the base: no arm reaches it
    with pytest.raises(UnreachableError):
        sim.measure()


def test_the_peak_torque_ratio_is_the_largest_of_the_models_ratios(robot):
    """The plant's compiled peak ratio against Robot.torque_ratio(tau).max() in numpy, over
    seeded torques inside and beyond the limits; NaN propagates; a negative torque on a
    motor whose torque_min is 0 gives -inf, as numpy's division."""
    rng = np.random.default_rng(9)
    lower, upper = kernel_array(robot.torque_min), kernel_array(robot.torque_max)
    for _ in range(200):
        tau = 1.5 * rng.normal(size=robot.n) * np.maximum(robot.torque_max, -robot.torque_min)
        assert peak_torque_ratio(tau, lower, upper) == robot.torque_ratio(tau).max()
    tau[rng.integers(robot.n)] = np.nan
    assert np.isnan(peak_torque_ratio(tau, lower, upper))
    one_sided = lower.copy()
    one_sided[0] = 0.0
    tau = np.zeros(robot.n)
    tau[0] = -1.0
    with np.errstate(divide='ignore'):
        expected = np.max(np.where(tau >= 0.0, tau / upper, tau / one_sided))
    assert peak_torque_ratio(tau, one_sided, upper) == expected == 0.0
    assert peak_torque_ratio(np.array([-1.0]), np.array([0.0]), np.array([1.0])) == -np.inf
    assert peak_torque_ratio(np.empty(0), np.empty(0), np.empty(0)) == -np.inf


def test_a_singular_state_raises_instead_of_integrating(robot):
    """Where M(p) is not positive definite (here: a platform mass of -1000 kg makes it
    indefinite) the step raises LinAlgError and leaves the state as it was."""
    from dataclasses import replace
    broken = replace(robot, platform_mass=-1000.0)
    p0 = np.array([0.0, 0.0, -0.8])
    sim = PlantSimulator(broken, 1e-3, p0)
    with pytest.raises(np.linalg.LinAlgError, match='not positive definite'):
        sim.step(np.zeros(robot.n))
    np.testing.assert_array_equal(sim.position, p0)
    assert sim.steps == 0
