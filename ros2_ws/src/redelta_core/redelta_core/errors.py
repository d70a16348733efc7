# Copyright 2026 The redelta authors
# SPDX-License-Identifier: Apache-2.0
"""Typed exceptions of redelta_core."""


class RobotConfigError(ValueError):
    """A robot description is invalid.

    The message always names the source (file or ``<dict>``) and the offending key, e.g.
    ``config/robots/x.yaml: arms[2].torque_max: must be > 0, got -5.0``.
    """

    def __init__(self, source, key, problem):
        self.source = str(source)
        self.key = str(key)
        self.problem = str(problem)
        super().__init__(f'{self.source}: {self.key}: {self.problem}')


class UnreachableError(ValueError):
    """A platform position is outside the workspace of at least one arm.

    Attributes
    ----------
    arm : int
        Index (0-based) of the first arm that cannot reach the point.
    point : numpy.ndarray, shape (3,)
        The first offending platform position, base frame, m.
    point_index : int or None
        Row of ``point`` in the caller's (k, 3) array, or None for a single point.
    """

    def __init__(self, arm, point, point_index=None, arm_angle=None):
        self.arm = int(arm)
        self.point = point
        self.point_index = point_index
        where = '' if point_index is None else f' (row {point_index})'
        angle = '' if arm_angle is None else f' at angle {arm_angle:.4f} rad'
        super().__init__(
            f'platform position [{point[0]:.6g}, {point[1]:.6g}, {point[2]:.6g}] m{where} is out '
            f'of reach of arm {self.arm}{angle}: the forearm cannot close the loop')
