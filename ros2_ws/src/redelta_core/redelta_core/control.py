# Copyright 2026 The redelta authors
# SPDX-License-Identifier: Apache-2.0
"""Task-space feedback and failed-actuator detection (pure numpy, no rclpy).

The controller never fights itself in joint space: it estimates the platform state from the
measured joints, computes ONE task wrench and leaves its split over the actuators to the
torque distributor.

    p = FK(q)                      (least squares over all n arms)
    v = argmin |J(p) v - qdot|     (normal equations of qdot = J v)
    W = W_ff + M(p) (Kp (p_ref - p) + Kd (v_ref - v))      (N, base frame)

With an exact model and W_ff = M a_ref + h, the error obeys e'' + Kd e' + Kp e = 0 (gains in
1/s^2 and 1/s, the same for every direction because they are scaled by the mass matrix).
"""

from dataclasses import dataclass

import numpy as np

from . import point_kernels


@dataclass
class PlatformState:
    """Estimated platform position (3,) m, velocity (3,) m/s, Jacobian (n, 3) at it, the
    RMS loop-closure residual of the joint angles at that position, m (sqrt(mean_i (|C_i -
    B_i| - l2_i)^2): 0 for consistent angles; sensor noise of s rad gives about l1 s), and
    the mass matrix M(p) (3, 3) kg when the estimator evaluated it (None: not evaluated).
    """

    position: np.ndarray
    velocity: np.ndarray
    jacobian: np.ndarray
    residual: float = 0.0
    mass: np.ndarray = None

    def predicted(self, robot, lead):
        """The state ``lead`` s later at constant velocity: p + v lead, with J and M(p)
        evaluated there.  Raises UnreachableError when p + v lead is out of reach.
        """
        position = self.position + lead * self.velocity
        jacobian, mass = robot.jacobian_and_mass(position)
        return PlatformState(position, self.velocity, jacobian, self.residual, mass)


def estimate_state(robot, q, qdot):
    """Platform state from measured joint angles q (n,) rad and rates qdot (n,) rad/s."""
    fk = robot.forward_kinematics(q, full_output=True)
    jac = robot.jacobian(fk.position)
    v = np.linalg.solve(jac.T @ jac, jac.T @ qdot)
    return PlatformState(fk.position, v, jac, float(fk.rms_residual))


class StateEstimator:
    """:func:`estimate_state` warm-started from the previous estimate (a control loop).

    FK by Gauss-Newton on sum_i (|p + d_i - B_i(q_i)| - l2_i)^2 from the last position: the
    platform moves little between samples, so 1-3 quadratically converging iterations reach
    machine precision (checked: |step| < ``tolerance`` m, else the full
    ``robot.forward_kinematics`` takes over).
    """

    def __init__(self, robot, tolerance=1e-12, max_iterations=4):
        self.robot = robot
        self.tolerance = tolerance
        self.max_iterations = max_iterations
        self.attachment = np.stack([robot.platform_radius * np.cos(robot.angles),
                                    robot.platform_radius * np.sin(robot.angles),
                                    np.zeros(robot.n)], axis=1)
        # per-arm constants of the compiled Gauss-Newton loop, (n, 7) rows: cos a_i, sin a_i,
        # r_b, l1, attachment d_i (x, y), l2
        self._arms = np.ascontiguousarray(np.stack(
            [np.cos(robot.angles), np.sin(robot.angles), robot.base_radius,
             robot.upper_arm_length, self.attachment[:, 0], self.attachment[:, 1],
             robot.forearm_length], axis=1))
        self._found = np.empty(4)
        self.position = None
        self.residual = None     # RMS loop-closure residual of the last estimate, m

    def forward_kinematics(self, q):
        """Platform position (3,) m for joint angles q (n,) rad; ``residual`` then holds its
        RMS loop-closure residual (m).
        """
        angles = point_kernels.kernel_array(q)
        # Other shapes go to the full FK, which raises for them as before.
        if (self.position is not None and angles.shape == (self.robot.n,)
                and point_kernels.gauss_newton_fk(angles, self._arms, self.position,
                                                  self.tolerance, self.max_iterations,
                                                  self._found)):
            self.position, self.residual = self._found[:3].copy(), float(self._found[3])
            return self.position
        fk = self.robot.forward_kinematics(q, full_output=True)
        self.position, self.residual = fk.position, float(fk.rms_residual)
        return self.position

    def _compiled_estimate(self, q, qdot):
        """:meth:`estimate` as one kernel call (:func:`point_kernels.estimate_state`) from
        the last position, or None where it does not converge or the state has no estimate
        there (the step-by-step route then takes over, and raises as it does).
        """
        angles, rates = point_kernels.kernel_input(q), point_kernels.kernel_input(qdot)
        n = self.robot.n
        if angles.shape != (n,) or rates.shape != (n,):
            return None
        c = self.robot.constants
        state, jacobian, mass = np.empty(7), np.empty((n, 3)), np.empty((3, 3))
        status = point_kernels.estimate_state(
            angles, rates, self._arms, c.point_geometry, c.point_inertia, c.gravity_components,
            c.point_platform_mass, c.point_platform_force, self.position, self.tolerance,
            self.max_iterations, state, jacobian, mass)
        if status != point_kernels.OK:
            return None
        self.position, self.residual = state[:3], float(state[6])
        return PlatformState(state[:3].copy(), state[3:6], jacobian, self.residual, mass)

    def estimate(self, q, qdot):
        """:class:`PlatformState` from q (n,) rad and qdot (n,) rad/s, with J and M(p) from
        one evaluation of the arms at the estimated p (the controller and the distributor
        need both).
        """
        if self.position is not None:
            state = self._compiled_estimate(q, qdot)
            if state is not None:
                return state
        p = self.forward_kinematics(q)
        jac, mass = self.robot.jacobian_and_mass(p)
        rates = point_kernels.kernel_array(qdot)
        v = np.empty(3)
        if rates.shape != (self.robot.n,) or not point_kernels.least_squares_velocity(
                jac, rates, v):
            v = np.linalg.solve(jac.T @ jac, jac.T @ rates)   # raises as it always did
        return PlatformState(p, v, jac, self.residual, mass)


class TaskSpaceController:
    """W = W_ff + M(p) (Kp e + Kd e_dot), e = p_ref - p.  kp 1/s^2, kd 1/s (scalars or (3,))."""

    def __init__(self, robot, kp, kd):
        self.robot = robot
        self.set_gains(kp, kd)

    def set_gains(self, kp, kd):
        self.kp = np.broadcast_to(np.asarray(kp, dtype=float), (3,)).copy()
        self.kd = np.broadcast_to(np.asarray(kd, dtype=float), (3,)).copy()

    def wrench(self, state, reference_position, reference_velocity, feedforward):
        """Task wrench (3,) N for the estimated ``state`` and the reference (M(p) from the
        state when it has it).
        """
        mass = state.mass if state.mass is not None else self.robot.mass_matrix(state.position)
        kernel_input = point_kernels.kernel_input
        wrench = np.empty(3)
        point_kernels.task_wrench(
            kernel_input(reference_position), kernel_input(reference_velocity),
            kernel_input(feedforward), kernel_input(state.position),
            kernel_input(state.velocity), kernel_input(mass), self.kp, self.kd, wrench)
        return wrench


class ActuatorFailureDetector:
    """Flags an actuator whose applied torque stays far from the commanded one.

    A sample is informative for actuator i when |tau_cmd,i| >= ``min_effort`` N m; it is a
    mismatch when |tau_applied,i - tau_cmd,i| > ``tolerance`` |tau_cmd,i|.  Informative
    mismatches count up, informative matches reset the count, uninformative samples leave it
    unchanged (a command that crosses zero says nothing).  ``samples`` consecutive informative
    mismatches flag the actuator; flags are latched until :meth:`reset`.

    ``max_simultaneous``: a sample in which more actuators mismatch at once is taken as the
    plant not applying this command at all (a real-time plant in its safe stop, or one that
    lags behind) and says nothing about any actuator.  None: no such limit (lockstep, where
    the applied effort belongs to exactly the previous command).  n - 3 is the natural value:
    more failures than that cannot be redistributed anyway.
    """

    def __init__(self, n, samples=10, tolerance=0.5, min_effort=1.0, max_simultaneous=None):
        if samples < 1 or not tolerance > 0.0 or not min_effort > 0.0:
            raise ValueError('samples >= 1, tolerance > 0, min_effort > 0 expected')
        if max_simultaneous is not None and max_simultaneous < 1:
            raise ValueError(f'max_simultaneous: expected None or >= 1, got {max_simultaneous}')
        self.max_simultaneous = max_simultaneous
        self.samples, self.tolerance, self.min_effort = int(samples), tolerance, min_effort
        self.count = np.zeros(n, dtype=int)
        self.failed = np.zeros(n, dtype=bool)

    def reset(self):
        self.count[:] = 0
        self.failed[:] = False

    def update(self, commanded, applied):
        """Feed one (commanded, applied) pair (n,) each; returns the indices newly flagged.

        In Python floats (a control loop calls it every step with n <= 8; numpy's per-call
        overhead on such arrays costs more than the comparisons).
        """
        commanded = np.asarray(commanded, dtype=float)
        applied = np.asarray(applied, dtype=float)
        n = self.count.shape[0]
        if commanded.shape != (n,) or applied.shape != (n,):
            raise ValueError(f'commanded and applied: expected shape ({n},), got '
                             f'{commanded.shape} and {applied.shape}')
        failed = self.failed.tolist()
        informative, mismatch = [], []
        for cmd, app in zip(commanded.tolist(), applied.tolist()):
            magnitude = abs(cmd)
            informative.append(magnitude >= self.min_effort)
            mismatch.append(abs(app - cmd) > self.tolerance * magnitude)
        if self.max_simultaneous is not None and sum(
                i and m and not f for i, m, f in zip(informative, mismatch, failed)) \
                > self.max_simultaneous:
            return np.empty(0, dtype=np.intp)    # not our command: no evidence
        counts = self.count.tolist()
        new = []
        for i in range(n):
            if informative[i]:
                counts[i] = counts[i] + 1 if mismatch[i] else 0
            if counts[i] >= self.samples and not failed[i]:
                new.append(i)
        self.count = np.array(counts, dtype=int)
        if new:
            self.failed[new] = True
        return np.array(new, dtype=np.intp)
