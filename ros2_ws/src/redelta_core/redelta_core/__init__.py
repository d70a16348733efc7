# Copyright 2026 The redelta authors
# SPDX-License-Identifier: Apache-2.0
"""redelta_core: the pure numerical core of redelta (numpy/scipy, never rclpy).

Kinematics and exact rigid-body dynamics of an n-arm Delta robot (:class:`Robot`, loaded with
:func:`load_robot`), the redundancy-resolving torque distributor and force capability.
"""

from .capability import force_capability, isotropic_force
from .config import load_robot, robot_from_dict
from .distribution import DistributionResult, DistributionStatus, TorqueDistributor
from .errors import RobotConfigError, UnreachableError
from .robot import ArmState, ForwardKinematicsResult, Robot

__all__ = ['ArmState', 'ForwardKinematicsResult', 'Robot', 'RobotConfigError',
           'UnreachableError', 'load_robot', 'robot_from_dict']
__all__ += ['DistributionResult', 'DistributionStatus', 'TorqueDistributor',
            'force_capability', 'isotropic_force']
