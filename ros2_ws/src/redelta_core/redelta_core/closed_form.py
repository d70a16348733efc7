# Copyright 2026 The redelta authors
# SPDX-License-Identifier: Apache-2.0
"""The torque distribution's closed form: the weighted minimum-norm torques
tau = D J (J^T D J)^-1 W of the working arms, by the adjugate of the 3x3 system in Python
floats (cheaper than LAPACK for one 3x3, exact to rounding), with a scale-free rank test
and a least-squares fallback (:mod:`redelta_core.distribution`).
"""

import math
import sys

import numpy as np

from .linalg3 import RANK_TOLERANCE
from .qp_solvers import power_of_two_scaled


def adjugate(gram):
    """(det, (co_a, co_b, co_c, co_e, co_f, co_i)) of a symmetric 3x3 matrix given as nested
    lists (cofactors of the upper triangle a b c / e f / i), or None where the scale-free rank
    test det / (a e i) > RANK_TOLERANCE fails, and where it cannot be decided: non-finite
    entries, or a threshold RANK_TOLERANCE a e i that underflows below the smallest normal
    float (a rounding-level det would then pass it).
    """
    (a, b, c), (_, e, f), (_, _, i) = gram
    co_a, co_b, co_c = e * i - f * f, c * f - b * i, b * f - c * e
    det = a * co_a + b * co_b + c * co_c
    threshold = RANK_TOLERANCE * a * e * i
    if not det > threshold >= sys.float_info.min:
        return None
    return det, (co_a, co_b, co_c, a * i - c * c, b * c - a * f, a * e - b * b)


def weighted_min_norm(J, wrench, d):
    """Weighted minimum-norm tau = D J (J^T D J)^-1 W, or None if the working arms (d > 0)
    do not span 3-D.  J (n, 3) rad/m, wrench (3,) N, d (n,) the weights (0: an arm not
    working), tau (n,) N m.

    The symmetric 3x3 system is solved by its adjugate in Python floats: cheaper than a
    LAPACK call for one 3x3 and exact to rounding.  Its scale-free rank test also fails
    where the working arms do span 3-D but J^T D J is out of the adjugate's reach: a J of
    unusual magnitude (the products overflow or underflow) or weights spread over many
    decades (one heavy arm dominates every diagonal entry).  Then, if the working rows of
    J pass the same test unweighted, tau = D^1/2 y with y the minimum-norm solution of
    (D^1/2 J)^T y = W by LAPACK least squares (SVD), with J and W scaled by the power of
    two that brings max |J_ij| into [0.5, 1): tau is unchanged by a common scale of J and
    W, and a power of two adds no rounding.  NaN torques where the solution overflows (a
    W far beyond anything J can balance).
    """
    jd = J * d[:, None]
    inverse = adjugate((J.T @ jd).tolist())
    if inverse is not None:
        det, (co_a, co_b, co_c, co_e, co_f, co_i) = inverse
        w0, w1, w2 = wrench.tolist()
        x = ((co_a * w0 + co_b * w1 + co_c * w2) / det,
             (co_b * w0 + co_e * w1 + co_f * w2) / det,
             (co_c * w0 + co_f * w1 + co_i * w2) / det)
        if not (math.isfinite(x[0]) and math.isfinite(x[1]) and math.isfinite(x[2])):
            return np.full(J.shape[0], np.nan)      # overflow: W far beyond what J balances
        return jd @ x
    J, wrench = power_of_two_scaled(J, wrench)
    working = J[d > 0.0]
    if working.shape[0] < 3 or adjugate((working.T @ working).tolist()) is None:
        return None
    if not np.all(np.isfinite(wrench)):
        return np.full(J.shape[0], np.nan)
    root = np.sqrt(d)
    return root * np.linalg.lstsq((J * root[:, None]).T, wrench, rcond=None)[0]
