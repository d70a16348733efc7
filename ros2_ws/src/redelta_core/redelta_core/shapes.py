# Copyright 2026 The redelta authors
# SPDX-License-Identifier: Apache-2.0
"""Argument shapes of the model's methods: one point (3,) takes the single-point fast path
(:mod:`redelta_core.point_model`), k points (k, 3) the batch path.
"""

import numpy as np


def as_points(points):
    """(3,) or (k, 3) -> ((k, 3) float array, single flag)."""
    pts = np.asarray(points, dtype=float)
    if pts.ndim == 1 and pts.shape[0] == 3:
        return pts[None, :], True
    if pts.ndim == 2 and pts.shape[1] == 3:
        return pts, False
    raise ValueError(f'points: expected shape (3,) or (k, 3), got {pts.shape}')


# The velocity (m/s) and acceleration (m/s^2) of a platform at rest.
AT_REST = (0.0, 0.0, 0.0)


def single_point(points):
    """``points`` as a (3,) float array when it is ONE point, else None (the batch path)."""
    point = np.asarray(points, dtype=float)
    return point if point.shape == (3,) else None


def single_call(points, *vectors):
    """(point (3,) float array, each of ``vectors`` as 3 floats) when ``points`` is one point
    and every vector has exactly shape (3,); else None, and the batch path then broadcasts or
    raises exactly as it always did.
    """
    point = single_point(points)
    if point is None:
        return None
    floats = [point]
    for vector in vectors:
        array = np.asarray(vector, dtype=float)
        if array.shape != (3,):
            return None
        floats.append(array.tolist())
    return floats


def is_vector_or_none(value, length):
    """Whether ``value`` is None or has exactly shape (length,)."""
    return value is None or np.shape(value) == (length,)


def optional_force(force):
    """An external force (3,) N as 3 floats, or None."""
    return None if force is None else float_vector(force, 3, 'external_force')


def float_vector(values, length, name, as_list=True):
    """``values`` of shape (length,) as a list of floats (or the float array); ValueError
    naming ``name`` otherwise.
    """
    array = np.asarray(values, dtype=float)
    if array.shape != (length,):
        raise ValueError(f'{name}: expected shape ({length},), got {array.shape}')
    return array.tolist() if as_list else array
