# Copyright 2026 The redelta authors
# SPDX-License-Identifier: Apache-2.0
"""Kinematics and exact rigid-body dynamics of an n-arm (n >= 3) Delta robot (n-RRPaR).

Conventions (docs/model.md, "Conventions"):

* Base frame: origin at the centre of the base, z up, platform below the base (z < 0).
  SI units (m, s, kg, N, N m), radians.
* Arm i: base joint A_i = r_b (cos a_i, sin a_i, 0), joint axis u_i = (-sin a_i, cos a_i, 0).
* Joint angle q_i = 0 with the upper arm horizontal and radially outward, q_i > 0 downward:
  elbow B_i = R_z(a_i) (r_b + l1 cos q_i, 0, -l1 sin q_i).
* Platform attachment C_i = p + R_z(a_i) (r_p, 0, 0); loop closure |C_i - B_i| = l2.
* Jacobian J (n x 3): qdot = J pdot, row i = s_i^T / (s_i . dB_i/dq_i), s_i = C_i - B_i.
* Statics: F = J^T tau.

Every public method accepts one point, shape (3,), or k points, shape (k, 3), and returns
arrays with the same leading shape (no Python loop over points).

The methods are spread by concern: :mod:`redelta_core.kinematics` (the batch kinematics),
:mod:`redelta_core.dynamics` (the batch dynamics and its derivation),
:mod:`redelta_core.point_model` (the single-point fast path of both) and
:mod:`redelta_core.model_constants` (what they precompute).
"""

from dataclasses import dataclass, replace
from typing import Tuple

import numpy as np
from numpy.typing import ArrayLike

from .dynamics import DynamicsMixin
from .kinematics import ArmState, ForwardKinematicsResult
from .model_constants import ROD_COEFFICIENTS, RobotConstants
from .point_model import PointDynamics

# m between the two rods of a parallelogram when the YAML gives none (docs/config.md).
DEFAULT_PARALLELOGRAM_WIDTH = 0.1

__all__ = ['ArmState', 'DEFAULT_PARALLELOGRAM_WIDTH', 'ForwardKinematicsResult',
           'PointDynamics', 'Robot']


@dataclass(frozen=True)
class Robot(DynamicsMixin):
    """An n-arm Delta robot: its parameters (the fields of
    :class:`redelta_core.model_constants.RobotParameters`: geometry, inertia and actuators,
    one entry per arm), their derived ``constants`` and the model's methods (kinematics,
    dynamics, the single-point path, variants, workspace).

    Use :func:`redelta_core.load_robot` to build one from a YAML file; the constructor trusts
    its inputs (validation lives in the loader).
    """

    def __post_init__(self):
        if self.parallelogram_width is None:     # the loader's default, for direct builds
            object.__setattr__(self, 'parallelogram_width',
                               np.full(self.n, DEFAULT_PARALLELOGRAM_WIDTH))
        if self.velocity_max is None:
            object.__setattr__(self, 'velocity_max', np.full(self.n, np.inf))
        if self.rod_model not in ROD_COEFFICIENTS:
            raise ValueError(f"rod_model: expected 'exact' or 'lumped', got {self.rod_model!r}")
        object.__setattr__(self, 'constants', RobotConstants.of(self))

    # ------------------------------------------------------------------ variants
    def with_payload(self, payload_mass: float) -> 'Robot':
        """A copy with ``payload_mass`` kg added to the platform."""
        return replace(self, platform_mass=self.platform_mass + float(payload_mass))

    def with_torque_scale(self, scale: float) -> 'Robot':
        """A copy whose torque limits are ``scale`` (> 0) times these (torque_min and
        torque_max, N m): a plant whose motors are weaker or stronger than the controller
        assumes.
        """
        scale = float(scale)
        if not scale > 0.0 or not np.isfinite(scale):
            raise ValueError(f'torque scale: expected a finite number > 0, got {scale}')
        return replace(self, torque_max=self.torque_max * scale,
                       torque_min=self.torque_min * scale)

    def with_rod_model(self, rod_model: str) -> 'Robot':
        """A copy using ``rod_model`` ('exact' or 'lumped') for the forearm rods."""
        return replace(self, rod_model=rod_model)

    def copper_loss(self, tau: ArrayLike) -> np.ndarray:
        """Copper losses P = sum_i R_i (tau_i / k_i)^2, W.  tau: (..., n) N m -> (...)."""
        current = np.asarray(tau, dtype=float) / self.torque_constant
        return np.sum(self.winding_resistance * current**2, axis=-1)

    def torque_ratio(self, tau: ArrayLike) -> np.ndarray:
        """Each torque over the limit on its side, |tau_i| / torque_max_i for tau_i >= 0 and
        tau_i / torque_min_i below (1: at the limit).  tau: (..., n) N m -> (..., n).
        """
        tau = np.asarray(tau, dtype=float)
        return np.where(tau >= 0.0, tau / self.torque_max, tau / self.torque_min)

    # ------------------------------------------------------------------ workspace
    def workspace_bounds(self) -> Tuple[np.ndarray, np.ndarray]:
        """Axis-aligned box (lower (3,), upper (3,)) in m that contains the whole workspace."""
        reach = np.max(self.base_radius + self.upper_arm_length + self.forearm_length
                       - self.platform_radius)
        depth = np.max(self.upper_arm_length + self.forearm_length)
        return np.array([-reach, -reach, -depth]), np.array([reach, reach, depth])

    def workspace_grid(self, spacing: float = 0.02, margin: float = 0.0,
                       z_max: float = 0.0) -> np.ndarray:
        """Reachable points of a regular grid of ``spacing`` m covering the workspace below
        ``z_max``, (k, 3).  margin as in :meth:`reachable`.
        """
        lower, upper = self.workspace_bounds()
        upper[2] = min(upper[2], z_max)
        axes = [np.arange(lo, hi + 0.5 * spacing, spacing) for lo, hi in zip(lower, upper)]
        grid = np.stack(np.meshgrid(*axes, indexing='ij'), axis=-1).reshape(-1, 3)
        return grid[self.reachable(grid, margin)]
