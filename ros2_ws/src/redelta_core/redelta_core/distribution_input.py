# Copyright 2026 The redelta authors
# SPDX-License-Identifier: Apache-2.0
"""What :meth:`redelta_core.distribution.TorqueDistributor.solve` accepts: the platform
position p (3,) m, the wrench W (3,) N and, optionally, the Jacobian J (n, 3) (base frame,
qdot = J pdot), each checked for shape, type and finite values, with a message that names the
argument when one is not usable.
"""

import numpy as np

from .errors import UnreachableError


def float_array(value, shape):
    """Whether ``value`` is a real floating-point numpy array of ``shape`` (what the compiled
    route takes as it is).
    """
    return isinstance(value, np.ndarray) and value.shape == shape and value.dtype.kind == 'f'


def real_array(value):
    """``value`` as a float array; TypeError for complex values (numpy would silently drop the
    imaginary part) and whatever numpy raises for non-numeric ones.
    """
    array = np.asarray(value)
    if np.iscomplexobj(array):
        raise TypeError('complex values')
    return np.asarray(array, dtype=float)


def validated_input(robot, p, W, jacobian=None):
    """(J (n, 3), W (3,), None) as float arrays, or (None, None, reason) for malformed or
    non-finite input.  Without ``jacobian``, J = J(p) of ``robot`` (one compiled evaluation);
    an unreachable p is a reason too.
    """
    try:
        wrench = real_array(W)
    except (TypeError, ValueError) as exc:
        return None, None, f'W: not a numeric (3,) array ({exc})'
    if wrench.shape != (3,):
        return None, None, f'W: expected shape (3,), got {wrench.shape}'
    if not np.isfinite(wrench).all():
        return None, None, f'W: non-finite wrench {wrench.tolist()} N'
    if jacobian is None:
        try:
            point = real_array(p)
            if point.shape != (3,) or not np.isfinite(point).all():
                return None, None, f'p: expected 3 finite coordinates (m), got {p!r}'
            J, _ = robot.jacobian_and_mass(point)
        except UnreachableError as exc:
            return None, None, f'p: {exc}'
        except (TypeError, ValueError) as exc:
            return None, None, f'p: {exc}'
    else:
        try:
            J = real_array(jacobian)
        except (TypeError, ValueError) as exc:
            return None, None, f'jacobian: not numeric ({exc})'
        if J.shape != (robot.n, 3):
            return None, None, f'jacobian: expected shape ({robot.n}, 3), got {J.shape}'
    if not np.isfinite(J).all():
        return None, None, 'jacobian: non-finite entries (singular or unreachable pose)'
    return J, wrench, None
