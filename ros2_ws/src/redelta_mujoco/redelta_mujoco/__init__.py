# Copyright 2026 The redelta authors
# SPDX-License-Identifier: Apache-2.0
"""redelta_mujoco: the real closed-chain linkage of a redelta robot in MuJoCo (an engine
independent of redelta_core's own model), pure Python (no rclpy).
"""

from .mjcf import DEFAULT_PARALLELOGRAM_WIDTH, build_mjcf
from .simulator import MujocoDelta

__all__ = ['DEFAULT_PARALLELOGRAM_WIDTH', 'MujocoDelta', 'build_mjcf']
