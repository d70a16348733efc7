"""redelta_core.simulation and redelta_core.control: RK4 order, energy conservation and
balance, plant limits, sensors, safe stop, state estimation, the closed-loop error
dynamics and the failed-actuator detector.  Independent routes: Richardson-style error
ratios, kinetic energy and the friction work integral, the analytic solution of
e'' + kd e' + kp e = 0, the IK round trip."""

from dataclasses import replace

import numpy as np
import pytest
from conftest import ROBOTS

from redelta_core import UnreachableError, load_robot
from redelta_core.control import (ActuatorFailureDetector, StateEstimator,
                                  TaskSpaceController, estimate_state)
from redelta_core.simulation import Friction, PlantSimulator, SafeStop, safe_stop_torque

P0 = np.array([0.03, -0.02, -0.775])
V0 = np.array([0.4, -0.3, 0.2])


@pytest.fixture(scope='module')
def robot():
    return load_robot(ROBOTS / '4n-3.yaml')


@pytest.fixture(scope='module')
def weightless(robot):
    return replace(robot, gravity=np.zeros(3))


def simulate(robot, dt, duration, tau=None, **kw):
    sim = PlantSimulator(robot, dt, P0, V0, **kw)
    tau = np.zeros(robot.n) if tau is None else tau
    for _ in range(int(round(duration / dt))):
        sim.step(tau)
    return sim


def test_rk4_converges_with_fourth_order(robot):
    duration = 0.05
    ref = simulate(robot, duration / 320, duration)
    errors = []
    for steps in (10, 20, 40):
        sim = simulate(robot, duration / steps, duration)
        errors.append(np.linalg.norm(sim.position - ref.position)
                      + duration * np.linalg.norm(sim.velocity - ref.velocity))
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    assert np.all(ratios > 12.0) and np.all(ratios < 20.0), (errors, ratios)


def test_zero_torque_no_gravity_conserves_kinetic_energy(weightless):
    sim = PlantSimulator(weightless, 1e-3, P0, V0)
    energy0 = sim.kinetic_energy()
    for _ in range(200):
        sim.step(np.zeros(weightless.n))
    assert sim.kinetic_energy() == pytest.approx(energy0, rel=1e-9)
    assert np.linalg.norm(sim.position - P0) > 0.05      # it really moved


def test_friction_work_balances_the_energy_loss(weightless):
    """dT/dt = tau_f . qdot: the loss of kinetic energy equals the friction work."""
    friction = Friction(viscous=np.array([0.5, 1.0, 0.2, 0.8]))
    dt = 1e-4
    sim = PlantSimulator(weightless, dt, P0, V0, friction=friction)
    energy0 = sim.kinetic_energy()

    def friction_power():
        qdot = weightless.jacobian(sim.position) @ sim.velocity
        return friction.torque(qdot) @ qdot

    powers = [friction_power()]
    for _ in range(1000):
        sim.step(np.zeros(weightless.n))
        powers.append(friction_power())
    powers = np.array(powers)
    work = dt * (np.sum(powers) - 0.5 * (powers[0] + powers[-1]))   # trapezoid rule
    loss = sim.kinetic_energy() - energy0
    assert loss < 0
    assert loss == pytest.approx(work, rel=1e-4)


def test_gravity_compensation_holds_still(robot):
    tau = np.linalg.pinv(robot.jacobian(P0).T) @ robot.gravity_wrench(P0)
    sim = PlantSimulator(robot, 1e-3, P0)
    for _ in range(100):
        sim.step(tau)
    np.testing.assert_allclose(sim.position, P0, atol=1e-12)
    np.testing.assert_allclose(sim.velocity, 0.0, atol=1e-10)


def test_plant_limits_saturation_nonfinite_failures(robot):
    sim = PlantSimulator(robot, 1e-3, P0)
    applied, saturated = sim.limit([500.0, -500.0, np.nan, 3.0])
    np.testing.assert_array_equal(applied, [100.0, -100.0, 0.0, 3.0])
    np.testing.assert_array_equal(saturated, [True, True, True, False])
    sim.set_failed([3])
    assert not sim.limited.any()
    applied = sim.step([1.0, 2.0, np.inf, 50.0])
    np.testing.assert_array_equal(applied, [1.0, 2.0, 0.0, 0.0])
    # a failed actuator is not a limited command; the non-finite entry is
    np.testing.assert_array_equal(sim.limited, [False, False, True, False])
    assert np.all(np.isfinite(sim.position))
    np.testing.assert_array_equal(sim.measure().effort, applied)
    sim.step([1.0, -200.0, 0.0, 0.0])
    np.testing.assert_array_equal(sim.limited, [False, True, False, False])


def test_sensors_exact_without_noise_and_seeded_with_noise(robot):
    sim = PlantSimulator(robot, 1e-3, P0, V0)
    m = sim.measure()
    np.testing.assert_allclose(m.position, robot.inverse_kinematics(P0), atol=0)
    np.testing.assert_allclose(m.velocity, robot.joint_velocities(P0, V0), atol=1e-12)
    a = PlantSimulator(robot, 1e-3, P0, V0, position_noise=1e-4, seed=7).measure()
    b = PlantSimulator(robot, 1e-3, P0, V0, position_noise=1e-4, seed=7).measure()
    c = PlantSimulator(robot, 1e-3, P0, V0, position_noise=1e-4, seed=8).measure()
    np.testing.assert_array_equal(a.position, b.position)
    assert not np.array_equal(a.position, c.position)
    assert 0 < np.max(np.abs(a.position - m.position)) < 1e-3


def test_safe_stop_brings_the_platform_to_rest(robot):
    sim = PlantSimulator(robot, 1e-3, P0, V0)
    for _ in range(500):
        sim.step(safe_stop_torque(robot, sim.position, sim.velocity, damping=40.0))
    assert np.linalg.norm(sim.velocity) < 1e-6
    assert np.linalg.norm(sim.position - P0) < 0.05
    # with a failed actuator the remaining three still hold it
    sim = PlantSimulator(robot, 1e-3, P0, V0)
    sim.set_failed([1])
    failed = np.array([False, True, False, False])
    for _ in range(500):
        tau = safe_stop_torque(robot, sim.position, sim.velocity, 40.0, failed)
        assert tau[1] == 0.0
        sim.step(tau)
    assert np.linalg.norm(sim.velocity) < 1e-6


def test_safe_stop_engages_within_the_timeout_plus_one_tick(robot):
    """Synthetic steady clock: commands every 1 ms until t = 0.1 s, timeout 20 ms."""
    dt, timeout = 1e-3, 0.02
    stop = SafeStop(robot, timeout)
    command = np.array([1.0, 2.0, 3.0, 4.0])
    events = []
    for k in range(200):
        now = k * dt
        if now <= 0.1:
            stop.accept(command, now)
        tau, event = stop.select(now + 0.3 * dt, P0, np.zeros(3))
        if event:
            events.append((k, event))
        if now <= 0.1:
            np.testing.assert_array_equal(tau, command)
    # engaged exactly once, at the first tick whose newest command (t = 0.1 s) is older than
    # the timeout
    first_stale = int(np.ceil((0.1 + timeout - 0.3 * dt) / dt + 1e-9))
    assert events == [(first_stale, 'engaged')]
    assert timeout < stop.last_age <= timeout + dt and stop.last_ticks == 1
    assert stop.engaged and stop.count == 1


def test_safe_stop_counts_the_start_up_hold_apart(robot):
    """Ticks before any command engage the stop (the plant holds itself until the controller
    answers): counted in ``count`` and in ``count_before_command``; a stop after commands
    came only in ``count``."""
    stop = SafeStop(robot, 0.02)
    command = np.ones(robot.n)
    assert stop.select(0.0, P0, np.zeros(3))[1] == 'engaged'
    assert stop.count == stop.count_before_command == 1
    stop.accept(command, 0.005)
    assert stop.select(0.006, P0, np.zeros(3))[1] == 'released'
    assert stop.select(0.030, P0, np.zeros(3))[1] == 'engaged'   # 25 ms old: stale
    assert stop.count == 2 and stop.count_before_command == 1


def test_safe_stop_holds_a_model_error_with_its_spring(robot):
    """The plant carries 0.5 kg that the stop's model does not know: with damping alone the
    platform sinks at F / (M d) for ever; with the position hold it settles where the spring
    balances the weight, x = M^-1 dG / k (independent closed form), and stays there."""
    heavy = robot.with_payload(0.5)
    dt = 1e-3
    moving = np.array([0.3, -0.2, 0.1])
    finals = {}
    for stiffness in (0.0, 400.0):
        sim = PlantSimulator(heavy, dt, P0, moving)
        stop = SafeStop(robot, 0.02, damping=40.0, stiffness=stiffness)
        path = []
        for k in range(3000):
            tau, _ = stop.select(k * dt, sim.position, sim.velocity)
            sim.step(tau)
            path.append(sim.position.copy())
        path = np.array(path)
        finals[stiffness] = (path, stop.hold_position)
    sinking, _ = finals[0.0]
    p_late = sinking[-1]
    creep = np.linalg.solve(robot.mass_matrix(p_late),
                            robot.gravity_wrench(p_late) - heavy.gravity_wrench(p_late)) / 40.0
    np.testing.assert_allclose((sinking[-1] - sinking[-101]) / (100 * dt), creep, rtol=0.05,
                               atol=1e-4)
    assert creep[2] < -0.02                                     # 2 cm/s down, for ever
    held, hold = finals[400.0]
    drift = np.max(np.linalg.norm(held[-1000:] - held[-1], axis=1))
    assert drift < 1e-5
    weight_error = heavy.gravity_wrench(hold) - robot.gravity_wrench(hold)
    offset = np.linalg.solve(robot.mass_matrix(hold), -weight_error) / 400.0
    np.testing.assert_allclose(held[-1] - hold, offset, rtol=0.05, atol=2e-5)


def test_state_estimation_round_trip(robot):
    rng = np.random.default_rng(3)
    est = StateEstimator(robot)
    p = P0.copy()
    for _ in range(20):
        p = p + rng.normal(0, 2e-3, 3)
        v = rng.normal(0, 0.5, 3)
        q = robot.inverse_kinematics(p)
        qdot = robot.joint_velocities(p, v)
        state = est.estimate(q, qdot)
        np.testing.assert_allclose(state.position, p, atol=1e-12)
        np.testing.assert_allclose(state.velocity, v, atol=1e-9)
        ref = estimate_state(robot, q, qdot)
        np.testing.assert_allclose(ref.position, p, atol=1e-12)
    # a far jump falls back to the full FK and is still exact
    far = np.array([-0.1, 0.15, -0.9])
    np.testing.assert_allclose(est.forward_kinematics(robot.inverse_kinematics(far)), far,
                               atol=1e-12)


def test_state_estimate_reports_the_loop_closure_residual(robot):
    """Consistent angles close every loop (residual at rounding level); angles that no pose
    has (one arm off by delta) leave the residual the batch FK computes independently, on
    the warm-started path as on the full one."""
    est = StateEstimator(robot)
    q = robot.inverse_kinematics(P0)
    est.estimate(q, np.zeros(robot.n))
    assert est.estimate(q, np.zeros(robot.n)).residual < 1e-12
    for delta in (1e-4, 1e-2, 0.1):
        bad = q + np.array([delta] + [0.0] * (robot.n - 1))
        expected = float(robot.forward_kinematics(bad, full_output=True).rms_residual)
        warm = est.estimate(bad, np.zeros(robot.n))
        assert warm.residual == pytest.approx(expected, rel=1e-6, abs=1e-15)
        cold = StateEstimator(robot).estimate(bad, np.zeros(robot.n))
        assert cold.residual == pytest.approx(expected, rel=1e-12)
        assert expected > 0.05 * robot.upper_arm_length[0] * delta


def test_closed_loop_error_follows_the_linear_dynamics(weightless):
    """Exact model, rest reference, no gravity (so W_ff = 0 is exact everywhere):
    e'' + kd e' + kp e = 0 from e(0) = e0, e'(0) = 0."""
    robot = weightless
    kp, kd = 2500.0, 75.0   # underdamped: wn = 50 rad/s, zeta = 0.75
    ctl = TaskSpaceController(robot, kp, kd)
    dt = 1e-4
    e0 = np.array([1e-3, -5e-4, 2e-4])
    sim = PlantSimulator(robot, dt, P0 - e0)
    w_ff = np.zeros(3)
    estimator = StateEstimator(robot)
    times, errors = [], []
    for k in range(1500):
        m = sim.measure()
        state = estimator.estimate(m.position, m.velocity)
        times.append(k * dt)
        errors.append(P0 - sim.position)
        wrench = ctl.wrench(state, P0, np.zeros(3), w_ff)
        sim.step(np.linalg.pinv(state.jacobian.T) @ wrench)
    t = np.array(times)
    wn, zeta = np.sqrt(kp), kd / (2 * np.sqrt(kp))
    wd = wn * np.sqrt(1 - zeta ** 2)
    shape = np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta * wn / wd * np.sin(wd * t))
    expected = shape[:, None] * e0
    # zero-order hold over dt adds a phase lag of about wn dt / 2 = 0.25 %; Coriolis terms
    # are O(|e'|^2)
    np.testing.assert_allclose(np.array(errors), expected, atol=5e-3 * np.linalg.norm(e0))
    assert np.max(np.abs(expected[-1])) < 0.01 * np.max(np.abs(e0))   # it really converged


def test_failure_detector():
    det = ActuatorFailureDetector(3, samples=4, tolerance=0.5, min_effort=1.0)
    cmd = np.array([10.0, 5.0, 0.1])
    for i in range(3):
        assert det.update(cmd, [10.0, 0.0, 0.0]).size == 0
    # a zero-crossing (uninformative) sample does not reset the count
    assert det.update([10.0, 0.2, 0.1], [10.0, 0.0, 0.0]).size == 0
    np.testing.assert_array_equal(det.update(cmd, [10.0, 0.0, 0.0]), [1])
    assert det.failed.tolist() == [False, True, False]
    # small commands never flag; a match resets; flags are latched
    for _ in range(10):
        det.update([10.0, 5.0, 0.5], [4.0, 5.0, 0.0])
        det.update([10.0, 5.0, 0.5], [10.0, 5.0, 0.0])
    assert det.failed.tolist() == [False, True, False]
    det.reset()
    assert not det.failed.any()


def test_failure_detector_ignores_samples_where_too_many_disagree():
    """max_simultaneous = 1 (4 arms, real time): a safe stop that changes every torque at once
    flags nothing, however long; one motor that stops still gets flagged."""
    det = ActuatorFailureDetector(4, samples=3, tolerance=0.5, min_effort=1.0,
                                  max_simultaneous=1)
    cmd = np.array([10.0, -8.0, 6.0, -4.0])
    for _ in range(50):                                       # plant holding on its own
        assert det.update(cmd, [2.0, 1.0, -1.0, 2.0]).size == 0
    assert not det.failed.any()
    for _ in range(2):
        assert det.update(cmd, [10.0, 0.0, 6.0, -4.0]).size == 0
    np.testing.assert_array_equal(det.update(cmd, [10.0, 0.0, 6.0, -4.0]), [1])
    # the same safe-stop samples without the limit flag everything (the lockstep rule)
    strict = ActuatorFailureDetector(4, samples=3, tolerance=0.5, min_effort=1.0)
    for _ in range(3):
        new = strict.update(cmd, [2.0, 1.0, -1.0, 2.0])
    np.testing.assert_array_equal(new, [0, 1, 2, 3])
    with pytest.raises(ValueError, match='max_simultaneous'):
        ActuatorFailureDetector(4, max_simultaneous=0)


def test_external_force_work_equals_kinetic_energy(weightless):
    """Work-energy theorem with zero torque and no gravity: T(t) - T(0) = F . (p(t) - p(0))."""
    force = np.array([3.0, -2.0, 4.0])
    sim = PlantSimulator(weightless, 1e-3, P0, V0)
    energy0 = sim.kinetic_energy()
    for _ in range(150):
        sim.step(np.zeros(weightless.n), force)
    assert sim.kinetic_energy() - energy0 == pytest.approx(force @ (sim.position - P0),
                                                           rel=1e-9)


def test_a_step_out_of_the_workspace_changes_nothing(robot):
    """A state at the workspace boundary moving outward, found by a seeded search, where
    every RK4 stage is reachable but their combination is not: the step raises
    UnreachableError naming an arm and leaves the state as it was, so the sensors can still be
    read (the plant node then holds still instead of crashing).  Free fall to the boundary
    too (there a stage fails first)."""
    p = np.array([-0.40656883, -0.43907748, -1.04258731])
    v = np.array([-3.57827453, -3.86438816, -2.13504803])
    tau = np.array([36.66517672, 26.66693644, -32.02551345, -3.47933424])
    assert robot.reachable(p)
    sim = PlantSimulator(robot, 1e-3, p, v)
    with pytest.raises(UnreachableError) as caught:
        sim.step(tau)
    assert 0 <= caught.value.arm < robot.n
    np.testing.assert_array_equal(sim.position, p)
    np.testing.assert_array_equal(sim.velocity, v)
    assert sim.steps == 0
    assert np.all(np.isfinite(sim.measure().position))
    sim = PlantSimulator(robot, 1e-3, [0.0, 0.0, -0.9])
    with pytest.raises(UnreachableError):
        for _ in range(5000):
            before = sim.position.copy()
            sim.step([np.nan] + [0.0] * (robot.n - 1))    # applies zero torque
    assert sim.steps > 10
    # the command's flags describe the step that raised (the node counts them after it)
    np.testing.assert_array_equal(sim.limited, [True] + [False] * (robot.n - 1))
    np.testing.assert_array_equal(sim.position, before)
    assert robot.reachable(sim.position)
