"""Hypothesis strategies shared by the property tests (test_properties*.py).

Reachable points come from a reachable grid (one drawn index) plus a drawn offset inside the
grid cell, so nearly every draw is usable; the caller filters by ``robot.reachable`` with the
margin it needs.  Half of the draws come from the grid's outer shell (points with a neighbour
outside the workspace), where the kinematics is at its hardest and where a uniform draw seldom
goes.
"""

from functools import lru_cache

import numpy as np
from hypothesis import assume
from hypothesis import strategies as st

from redelta_core import load_robot
from robot_reference import ROBOT_FILES, ROBOT_IDS

SPACING = 0.05
# Grid points keep this margin; an offset of up to half a cell costs little of it.
GRID_MARGIN = 0.05


@lru_cache(maxsize=None)
def robot(name):
    return load_robot(ROBOT_FILES[ROBOT_IDS.index(name)])


@lru_cache(maxsize=None)
def _grids(name):
    """(grid, shell): the reachable grid below the base (forward kinematics takes the platform
    below the elbows by design) and its points with a neighbour that is not on it."""
    rob = robot(name)
    grid = rob.workspace_grid(spacing=SPACING, margin=GRID_MARGIN, z_max=-SPACING)
    steps = SPACING * np.vstack([np.eye(3), -np.eye(3)])
    neighbours = (grid[None, :, :] + steps[:, None, :]).reshape(-1, 3)
    inside = rob.reachable(neighbours, GRID_MARGIN) & (neighbours[:, 2] < -0.5 * SPACING)
    return grid, grid[~np.all(inside.reshape(6, -1), axis=0)]


@st.composite
def reachable_point(draw, name, margin):
    """A (3,) point reachable by every arm of robot ``name`` with ``margin``."""
    grid, shell = _grids(name)
    points = shell if draw(st.booleans()) else grid
    half = 0.5 * SPACING
    offset = draw(st.lists(st.floats(-half, half), min_size=3, max_size=3))
    point = points[draw(st.integers(0, len(points) - 1))] + np.array(offset)
    assume(robot(name).reachable(point, margin) and point[2] < 0.0)
    return point


def reachable_points(name, margin, max_size=6):
    """A (k, 3) array of 1..max_size reachable points."""
    return st.lists(reachable_point(name, margin), min_size=1, max_size=max_size).map(np.array)


def unit_direction():
    """A unit vector (3,); components drawn on [-1, 1] so that axes and diagonals appear."""
    component = st.floats(-1.0, 1.0, allow_nan=False)
    vector = st.tuples(component, component, component).map(np.array)
    return vector.filter(lambda v: np.linalg.norm(v) > 1e-3).map(lambda v: v / np.linalg.norm(v))
