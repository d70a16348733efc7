# Copyright 2026 The redelta authors
# SPDX-License-Identifier: Apache-2.0
"""Message <-> numpy conversions with validation (a bad message raises MessageError naming the
field, the node drops it and reports why).  Times are integer nanoseconds so that stamps of
the same lockstep step compare exactly.
"""

import math

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Transform, Twist
from trajectory_msgs.msg import MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint

PLATFORM_JOINT = 'platform'
BASE_FRAME = 'base'


class MessageError(ValueError):
    """A malformed message: the text says which field is wrong and why."""


def stamp_ns(stamp):
    """builtin_interfaces/Time -> int ns."""
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def ns_to_stamp(ns, out=None):
    out = Time() if out is None else out
    out.sec, out.nanosec = divmod(int(ns), 1_000_000_000)
    return out


def stamp_problem(ns, now_ns, newest_ns, max_age_ns, max_ahead_ns, age_name=None,
                  ahead_name=None):
    """Why a real-time stamp ``ns`` (int ns, the sender's clock) cannot be taken at ``now_ns``
    (this node's clock), or None.  Taken: not older than ``max_age_ns``, at most
    ``max_ahead_ns`` in the future (clock offsets between hosts, scheduling), and after
    ``newest_ns``, the newest stamp taken so far (None: nothing yet).  ``age_name`` and
    ``ahead_name``: the parameters that set the two limits, named in the reason.
    """
    if ns > now_ns + max_ahead_ns:
        limit = '' if ahead_name is None else \
            f' (more than {ahead_name} = {max_ahead_ns * 1e-9:g} s)'
        return f'header.stamp: {(ns - now_ns) * 1e-9:.6f} s in the future{limit}'
    if now_ns - ns > max_age_ns:
        name = '' if age_name is None else f'{age_name} = '
        return f'header.stamp: {(now_ns - ns) * 1e-9:.6f} s old (more than ' \
               f'{name}{max_age_ns * 1e-9:g} s)'
    if newest_ns is not None and ns <= newest_ns:
        return (f'header.stamp: {"the same as" if ns == newest_ns else "older than"} the '
                f'newest one taken ({(newest_ns - ns) * 1e-9:.6f} s)')
    return None


def loop_residual_problem(residual, limit, position_finite=True):
    """Why joint angles whose arm loops close with the RMS residual ``residual`` (m) admit no
    platform pose, or None: the residual is above ``limit`` (the max_loop_residual parameter)
    or not a number, or their forward kinematics gave no finite position.
    """
    if position_finite and residual <= limit:
        return None
    return (f'position: joint angles of no platform pose (loop closure off by {residual:.3g} '
            f'm, more than max_loop_residual = {limit} m)')


def brief(items, count=6, length=40):
    """A short repr of a list for an error text: at most ``count`` items, each string cut to
    ``length`` characters (a hostile message may carry megabytes of names).
    """
    items = list(items[:count + 1]) if hasattr(items, '__getitem__') else list(items)
    shown = [x[:length] + '...' if isinstance(x, str) and len(x) > length else x
             for x in items[:count]]
    return repr(shown)[:-1] + (', ...]' if len(items) > count else ']')


def finite_array(values, field):
    """``values`` as a float array; MessageError naming ``field`` when one is not finite."""
    arr = np.asarray(values, dtype=float)
    if not np.isfinite(arr).all():
        raise MessageError(f'{field}: non-finite value in {brief(np.round(arr, 6).tolist())}')
    return arr


class JointStateReader:
    """Validates sensor_msgs/JointState against the robot's joint names and reorders it.

    ``fields``: which of 'position', 'velocity', 'effort' must have one finite value per
    name.  Names must be the robot's joints in any order, each once; other names are
    rejected, or with ``ignore_unknown`` skipped with their values (joint_state_broadcaster's
    /joint_states may hold every joint of a machine).
    """

    def __init__(self, joint_names, fields, ignore_unknown=False):
        self.names = tuple(joint_names)
        self.fields = tuple(fields)
        self.ignore_unknown = ignore_unknown
        self._index = {name: i for i, name in enumerate(self.names)}
        self._last_names, self._last_order = self.names, None

    def _order(self, names):
        names = tuple(names)
        if names == self._last_names:
            return self._last_order
        unknown = [n for n in names if n not in self._index]
        if unknown and not self.ignore_unknown:
            raise MessageError(f'name: unknown joint(s) {brief(unknown)}; expected '
                               f'{list(self.names)}')
        missing = [n for n in self.names if n not in names]
        if missing or len(names) - len(unknown) != len(self.names):
            raise MessageError(f'name: missing or repeated joint(s) '
                               f'{brief(missing or list(names))}; expected {list(self.names)}')
        order = np.array([names.index(n) for n in self.names])
        self._last_names, self._last_order = names, order
        return order

    def read(self, msg):
        """Returns a tuple of (n,) arrays in robot order, one per requested field."""
        order = self._order(msg.name)
        out = []
        m = len(msg.name)
        for field in self.fields:
            values = getattr(msg, field)
            if len(values) != m:
                raise MessageError(f'{field}: expected {m} values (one per joint), got '
                                   f'{len(values)}')
            arr = np.asarray(values, dtype=float)
            out.append(finite_array(arr if order is None else arr[order], field))
        return tuple(out)


def read_reference(msg):
    """trajectory_msgs/MultiDOFJointTrajectory (one point, joint 'platform', base frame) ->
    p, v, a (3,).
    """
    if msg.header.frame_id not in ('', BASE_FRAME):
        raise MessageError(f'header.frame_id: expected {BASE_FRAME!r} (or empty), got '
                           f'{msg.header.frame_id[:40]!r}')
    if len(msg.points) != 1:
        raise MessageError(f'points: expected exactly 1 point, got {len(msg.points)}')
    if list(msg.joint_names) != [PLATFORM_JOINT]:
        raise MessageError(f'joint_names: expected [{PLATFORM_JOINT!r}], got '
                           f'{brief(msg.joint_names)}')
    point = msg.points[0]
    for field in ('transforms', 'velocities', 'accelerations'):
        if len(getattr(point, field)) != 1:
            raise MessageError(f'points[0].{field}: expected 1 entry, got '
                               f'{len(getattr(point, field))}')
    t = point.transforms[0].translation
    v = point.velocities[0].linear
    a = point.accelerations[0].linear
    return (finite_array((t.x, t.y, t.z), 'points[0].transforms[0].translation'),
            finite_array((v.x, v.y, v.z), 'points[0].velocities[0].linear'),
            finite_array((a.x, a.y, a.z), 'points[0].accelerations[0].linear'))


def make_reference(frame_id=BASE_FRAME):
    """A reusable reference message with its single point allocated once."""
    msg = MultiDOFJointTrajectory()
    msg.header.frame_id = frame_id
    msg.joint_names = [PLATFORM_JOINT]
    point = MultiDOFJointTrajectoryPoint()
    point.transforms = [Transform()]
    point.transforms[0].rotation.w = 1.0
    point.velocities = [Twist()]
    point.accelerations = [Twist()]
    msg.points = [point]
    return msg


def fill_reference(msg, ns, p, v, a):
    ns_to_stamp(ns, msg.header.stamp)
    point = msg.points[0]
    t = point.transforms[0].translation
    t.x, t.y, t.z = float(p[0]), float(p[1]), float(p[2])
    lin = point.velocities[0].linear
    lin.x, lin.y, lin.z = float(v[0]), float(v[1]), float(v[2])
    acc = point.accelerations[0].linear
    acc.x, acc.y, acc.z = float(a[0]), float(a[1]), float(a[2])
    return msg


def read_vector3(vec, field):
    return finite_array((vec.x, vec.y, vec.z), field)


def read_wrench(msg, field='wrench'):
    """geometry_msgs/WrenchStamped in the base frame -> force (3,) N.  The torque part must be
    finite too (the platform only translates, so a torque does nothing and is ignored).
    """
    if msg.header.frame_id not in ('', BASE_FRAME):
        raise MessageError(f'header.frame_id: expected {BASE_FRAME!r} (or empty), got '
                           f'{msg.header.frame_id[:40]!r}')
    read_vector3(msg.wrench.torque, f'{field}.torque')
    return read_vector3(msg.wrench.force, f'{field}.force')


def read_point(msg):
    """geometry_msgs/PointStamped -> (3,) m; frame must be empty or the base frame."""
    if msg.header.frame_id not in ('', BASE_FRAME):
        raise MessageError(f'header.frame_id: expected {BASE_FRAME!r} (or empty), got '
                           f'{msg.header.frame_id[:40]!r}')
    return read_vector3(msg.point, 'point')


def is_finite_number(x):
    return isinstance(x, (int, float)) and math.isfinite(x)
