# Copyright 2026 The redelta authors
# SPDX-License-Identifier: Apache-2.0
"""redelta_mujoco as a package (colcon test): it imports without rclpy, and the MJCF it builds
for a shipped robot compiles in MuJoCo and assembles at the start pose with its loops
closed.
"""

import subprocess
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[4]


def test_no_module_imports_rclpy():
    code = ('import sys, redelta_mujoco, redelta_mujoco.cli, redelta_mujoco.plant\n'
            "print(sorted(m for m in sys.modules if m.split('.')[0] == 'rclpy'))")
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip() == '[]', out


def test_the_linkage_assembles_where_the_model_puts_it():
    from redelta_core import load_robot
    from redelta_mujoco import MujocoDelta
    robot = load_robot(REPO / 'config' / 'robots' / '4n-3.yaml')
    sim = MujocoDelta(robot, dt=0.001)
    p = np.array([0.02, -0.03, -0.79])
    sim.reset(p, np.zeros(3))
    np.testing.assert_allclose(sim.position, p, atol=1e-6)
    np.testing.assert_allclose(sim.joint_positions(), robot.inverse_kinematics(p), atol=1e-5)
    assert '<mujoco' in sim.to_xml()
