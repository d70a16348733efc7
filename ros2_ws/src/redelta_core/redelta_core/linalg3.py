# Copyright 2026 The redelta authors
# SPDX-License-Identifier: Apache-2.0
"""3 x 3 linear algebra on Python floats for the single-point fast paths.

A (3, 3) numpy solve costs several microseconds of call overhead, far more than the few dozen
floating-point operations it needs; the 1 kHz control loop and the plant's RK4 stages solve
one small symmetric positive definite system per call (mass matrix, Gauss-Newton normal
equations, J^T J), so they write it out.
"""

import numpy as np


def solve_spd3(a00, a01, a02, a11, a12, a22, b0, b1, b2):
    """x with A x = b for a symmetric positive definite A (upper triangle given), by the
    closed-form LDL^T factorisation A = L D L^T (L unit lower triangular, D diagonal).

    Units: those of b over those of A.  Returns (x0, x1, x2) floats, or None when a pivot is
    not > 0 (A singular, indefinite or non-finite): the caller then falls back to
    ``numpy.linalg.solve`` so that such inputs behave as they always did.
    """
    if not a00 > 0.0:
        return None
    l10 = a01 / a00
    l20 = a02 / a00
    d1 = a11 - l10 * a01
    if not d1 > 0.0:
        return None
    u12 = a12 - l20 * a01           # (L D)_21 of the second column
    l21 = u12 / d1
    d2 = a22 - l20 * a02 - l21 * u12
    if not d2 > 0.0:
        return None
    y1 = b1 - l10 * b0
    y2 = b2 - l20 * b0 - l21 * y1
    x2 = y2 / d2
    x1 = y1 / d1 - l21 * x2
    x0 = b0 / a00 - l10 * x1 - l20 * x2
    return x0, x1, x2


def normal_equations3(rows, values):
    """Normal equations of the least-squares problem min |A x - b|: the upper triangle of
    A^T A (a00, a01, a02, a11, a12, a22) and A^T b (3 floats), for the rows (ax, ay, az) of A
    and the entries of b (floats).
    """
    a00 = a01 = a02 = a11 = a12 = a22 = b0 = b1 = b2 = 0.0
    for (ax, ay, az), value in zip(rows, values):
        a00 += ax * ax
        a01 += ax * ay
        a02 += ax * az
        a11 += ay * ay
        a12 += ay * az
        a22 += az * az
        b0 += ax * value
        b1 += ay * value
        b2 += az * value
    return (a00, a01, a02, a11, a12, a22), (b0, b1, b2)


def solve3(upper, rhs):
    """:func:`solve_spd3` with the numpy fallback: ``upper`` the 6 floats (a00, a01, a02,
    a11, a12, a22), ``rhs`` 3 floats.  Returns a (3,) array; a matrix that is not positive
    definite goes to ``numpy.linalg.solve`` (LinAlgError when singular, as before).
    """
    x = solve_spd3(*upper, *rhs)
    if x is None:
        a00, a01, a02, a11, a12, a22 = upper
        matrix = np.array([[a00, a01, a02], [a01, a11, a12], [a02, a12, a22]])
        return np.linalg.solve(matrix, np.array(rhs))
    return np.array(x)
