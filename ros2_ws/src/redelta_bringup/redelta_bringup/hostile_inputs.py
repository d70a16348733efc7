# Copyright 2026 The redelta authors
# SPDX-License-Identifier: Apache-2.0
"""What the hostile DDS peer (:mod:`redelta_bringup.hostile_peer`) sends: malformed,
non-finite, oversized, stale and future messages for every input topic of the chain, invalid
parameter values for every declared parameter of the four nodes, and junk parameter
requests; and the mark that tells them from the chain's own (:func:`is_hostile`).
"""

import math

import numpy as np

MARKER = 'hostile'
REFERENCE_MARK_NS = 1
NS = 1_000_000_000
INT32_MAX = 2**31 - 1
SPECIAL_FLOATS = (math.nan, math.inf, -math.inf, 1e308, -1e308, -0.0, 5e-324, 1e30)
CONTROL_NODES = ('plant', 'distributor', 'kinematics', 'trajectory')


def is_hostile(msg):
    """Whether ``msg`` (JointState, MultiDOFJointTrajectory or anything else) carries the
    hostile peer's mark.
    """
    frame = getattr(getattr(msg, 'header', None), 'frame_id', '')
    if hasattr(msg, 'name') and frame.startswith(MARKER):
        return True
    points = getattr(msg, 'points', None)
    return bool(points) and points[0].time_from_start.nanosec == REFERENCE_MARK_NS


class HostileInputs:
    """Draws hostile messages (pure: ``rng`` numpy Generator, the robot's joint names, the
    step dt_ns).  ``genuine_ns`` is the newest stamp seen from the chain (None: none yet).
    """

    def __init__(self, rng, joint_names, dt_ns=1_000_000):
        self.rng = rng
        self.names = list(joint_names)
        self.n = len(self.names)
        self.dt_ns = dt_ns
        self.genuine_ns = None

    # ------------------------------------------------------------------ building blocks
    def choice(self, options):
        return options[int(self.rng.integers(len(options)))]

    def stamp_ns(self):
        """(sec, nanosec) of a hostile stamp; sec may be negative, nanosec >= 10^9."""
        base = self.genuine_ns if self.genuine_ns is not None else 0
        kind = self.choice(('zero', 'past', 'near_past', 'duplicate', 'near_future',
                            'future', 'far_future', 'negative', 'bad_nanosec', 'random'))
        if kind == 'negative':
            return int(self.rng.integers(-2**31, 0)), int(self.rng.integers(0, NS))
        if kind == 'bad_nanosec':
            return int(self.rng.integers(0, INT32_MAX)), int(self.rng.integers(NS, 2**32))
        if kind == 'far_future':
            return INT32_MAX, NS - 1
        if kind == 'random':
            return int(self.rng.integers(0, INT32_MAX)), int(self.rng.integers(0, NS))
        offset = {'zero': -base, 'past': -int(self.rng.integers(1, 100)) * NS,
                  'near_past': -int(self.rng.integers(1, 100)) * self.dt_ns,
                  'duplicate': 0, 'near_future': int(self.rng.integers(1, 100)) * self.dt_ns,
                  'future': int(self.rng.integers(1, 1000)) * NS}[kind]
        ns = max(0, base + offset)
        return divmod(ns, NS)

    def set_stamp(self, header):
        sec, nanosec = self.stamp_ns()
        header.stamp.sec, header.stamp.nanosec = sec, nanosec

    def floats(self, count, scale=1.0):
        """``count`` floats: mostly plausible, some special (NaN, inf, 1e308, ...)."""
        values = (self.rng.normal(0.0, scale, count)).tolist()
        for i in range(count):
            if self.rng.random() < 0.3:
                values[i] = self.choice(SPECIAL_FLOATS)
        return values

    def length(self):
        return self.choice((0, 1, self.n - 1, self.n, self.n, self.n + 1, 100))

    def joint_names(self):
        kind = self.choice(('right', 'right', 'permuted', 'empty', 'repeated', 'unknown',
                            'few', 'many', 'long'))
        if kind == 'right':
            return list(self.names)
        if kind == 'permuted':
            return [self.names[i] for i in self.rng.permutation(self.n)]
        if kind == 'empty':
            return []
        if kind == 'repeated':
            return [self.names[0]] * self.n
        if kind == 'unknown':
            return [f'joint_{i}' for i in range(self.n)]
        if kind == 'few':
            return self.names[:-1]
        if kind == 'many':
            return self.names + ['extra_joint']
        return ['x' * 10000] * self.n

    # ------------------------------------------------------------------ messages
    def joint_state(self, scale):
        from sensor_msgs.msg import JointState
        msg = JointState()
        self.set_stamp(msg.header)
        msg.header.frame_id = MARKER + self.choice(('', '/base', '\u00e9\u4e2d', 'x' * 300))
        msg.name = self.joint_names()
        msg.position = self.floats(self.length())
        msg.velocity = self.floats(self.length())
        msg.effort = self.floats(self.length(), scale)
        return msg

    def reference(self):
        from geometry_msgs.msg import Transform, Twist
        from trajectory_msgs.msg import MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint
        msg = MultiDOFJointTrajectory()
        self.set_stamp(msg.header)
        msg.header.frame_id = self.choice(('base', 'base', '', 'world'))
        msg.joint_names = self.choice((['platform'], ['platform'], [], ['platform'] * 2,
                                       ['arm']))
        points = []
        for _ in range(self.choice((1, 1, 1, 0, 2))):
            point = MultiDOFJointTrajectoryPoint()
            point.transforms = [Transform() for _ in range(self.choice((1, 1, 0, 2)))]
            point.velocities = [Twist() for _ in range(self.choice((1, 1, 0, 2)))]
            point.accelerations = [Twist() for _ in range(self.choice((1, 1, 0, 2)))]
            for t in point.transforms:
                t.translation.x, t.translation.y, t.translation.z = self.point()
            for tw in point.velocities + point.accelerations:
                tw.linear.x, tw.linear.y, tw.linear.z = self.floats(3, 2.0)
            point.time_from_start.nanosec = REFERENCE_MARK_NS
            points.append(point)
        msg.points = points
        return msg

    def point(self):
        """A platform position: in and around the workspace, sometimes special values."""
        if self.rng.random() < 0.3:
            return self.floats(3, 0.5)
        return (self.rng.uniform(-1.5, 1.5), self.rng.uniform(-1.5, 1.5),
                self.rng.uniform(-1.5, 0.3))

    def wrench(self):
        from geometry_msgs.msg import WrenchStamped
        msg = WrenchStamped()
        self.set_stamp(msg.header)
        msg.header.frame_id = self.choice(('base', '', 'world'))
        force = self.floats(3, 1e4)
        msg.wrench.force.x, msg.wrench.force.y, msg.wrench.force.z = force
        msg.wrench.torque.x, msg.wrench.torque.y, msg.wrench.torque.z = self.floats(3, 10.0)
        return msg

    def external_wrench(self):
        """An external wrench the plant must refuse: not finite, beyond its
        max_external_force (1000 N) or in another frame (a valid one is a push the simulated
        robot must feel, not an attack).
        """
        msg = self.wrench()
        kind = self.choice(('special', 'large', 'frame'))
        force = msg.wrench.force
        if kind == 'special':
            setattr(force, self.choice(('x', 'y', 'z')), self.choice(SPECIAL_FLOATS[:5]))
        elif kind == 'large':
            direction = self.rng.normal(size=3)
            force.x, force.y, force.z = (float(x) for x in (1001.0 + 1e5 * self.rng.random())
                                         * direction / np.linalg.norm(direction))
        else:
            msg.header.frame_id = self.choice(('world', 'platform', 'x' * 100))
        return msg

    def goal(self):
        """A goal the trajectory node must refuse: out of reach, not finite or in another
        frame (a valid goal is an order, not an attack).
        """
        from geometry_msgs.msg import PointStamped
        msg = PointStamped()
        self.set_stamp(msg.header)
        kind = self.choice(('far', 'far', 'special', 'frame'))
        msg.header.frame_id = 'world' if kind == 'frame' else self.choice(('base', ''))
        if kind == 'special':
            point = self.floats(3, 0.5)
            point[int(self.rng.integers(3))] = self.choice(SPECIAL_FLOATS[:5])
        else:
            # beyond any arm's reach (base radius + arms < 1.6 m for these robots)
            direction = self.rng.normal(size=3)
            point = (2.0 + 10.0 * self.rng.random()) * direction / np.linalg.norm(direction)
        msg.point.x, msg.point.y, msg.point.z = (float(x) for x in point)
        return msg

    def clock(self):
        from rosgraph_msgs.msg import Clock
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = self.stamp_ns()
        return msg

    def garbage(self, serialized):
        """Bytes that are no valid CDR of the type: a cut or corrupted serialization."""
        data = bytearray(serialized)
        kind = self.choice(('cut', 'flip', 'random', 'header'))
        if kind == 'cut':
            return bytes(data[:int(self.rng.integers(1, max(2, len(data))))])
        if kind == 'flip':
            for i in self.rng.integers(0, len(data), 4):
                data[int(i)] = int(self.rng.integers(256))
            return bytes(data)
        if kind == 'random':
            return self.rng.bytes(int(self.rng.integers(1, 200)))
        return bytes(data[:4])          # the CDR encapsulation header alone


def invalid_parameter_messages(spec, rng, n_arms):
    """rcl_interfaces/Parameter messages for ``spec`` (redelta_nodes.parameters.Spec) that the
    node must refuse: wrong type, out of range, failing the check, or read-only.
    """
    from rcl_interfaces.msg import Parameter, ParameterType as T, ParameterValue

    def value(kind, **fields):
        v = ParameterValue(type=kind)
        for key, x in fields.items():
            setattr(v, key, x)
        return Parameter(name=spec.name, value=v)

    default = spec.default
    out = []
    if spec.kind == 'int_array':
        out += [value(T.PARAMETER_INTEGER_ARRAY, integer_array_value=[n_arms + 5]),
                value(T.PARAMETER_INTEGER_ARRAY, integer_array_value=[-1, 0]),
                value(T.PARAMETER_STRING, string_value='0')]
    elif isinstance(default, bool):
        out += [value(T.PARAMETER_INTEGER, integer_value=1),
                value(T.PARAMETER_STRING, string_value='true')]
    elif isinstance(default, int):
        out += [value(T.PARAMETER_DOUBLE, double_value=1.5),
                value(T.PARAMETER_STRING, string_value='1')]
        if spec.range is not None:
            lo, hi = spec.range
            out += [value(T.PARAMETER_INTEGER, integer_value=int(hi) + 1),
                    value(T.PARAMETER_INTEGER, integer_value=-2**63)]
    elif isinstance(default, float):
        out += [value(T.PARAMETER_STRING, string_value='1.0'),
                value(T.PARAMETER_INTEGER, integer_value=1)]
        if spec.range is not None:
            lo, hi = spec.range
            out += [value(T.PARAMETER_DOUBLE, double_value=math.nan),
                    value(T.PARAMETER_DOUBLE, double_value=math.inf),
                    value(T.PARAMETER_DOUBLE, double_value=float(hi) * 10 + 1.0),
                    value(T.PARAMETER_DOUBLE, double_value=float(lo) - 1.0)]
    elif isinstance(default, str):
        out += [value(T.PARAMETER_DOUBLE, double_value=1.0)]
        if spec.check is not None or spec.read_only:
            out += [value(T.PARAMETER_STRING, string_value='bogus\u00e9' * 50)]
    elif isinstance(default, (list, tuple)):
        out += [value(T.PARAMETER_DOUBLE_ARRAY, double_array_value=[1.0, 2.0]),
                value(T.PARAMETER_DOUBLE_ARRAY, double_array_value=[math.nan, 1.0, 1.0]),
                value(T.PARAMETER_DOUBLE_ARRAY, double_array_value=[1.0] * 10000),
                value(T.PARAMETER_STRING_ARRAY, string_array_value=['a', 'b', 'c']),
                value(T.PARAMETER_STRING, string_value='[1, 2, 3]')]
    out.append(Parameter(name=spec.name, value=ParameterValue(type=int(rng.integers(10, 256)))))
    return out


def junk_parameters(rng):
    """Parameters no node declares, and the names of rclpy's own, with junk."""
    from rcl_interfaces.msg import Parameter, ParameterType as T, ParameterValue
    names = ['', 'no_such_parameter', '..', '/abs/name', 'x' * 5000, '\u00e9\u00e9',
             'use_sim_time', 'qos_overrides./clock.subscription.reliability']
    out = []
    for name in names:
        v = ParameterValue(type=T.PARAMETER_STRING, string_value='junk')
        out.append(Parameter(name=name, value=v))
    out.append(Parameter(name='use_sim_time',
                         value=ParameterValue(type=T.PARAMETER_INTEGER, integer_value=1)))
    return [out[int(i)] for i in rng.permutation(len(out))]


def node_specs():
    from redelta_nodes import distributor_node, kinematics_node, plant_node, trajectory_node
    return {'plant': plant_node.parameter_specs(),
            'distributor': distributor_node.parameter_specs(),
            'kinematics': kinematics_node.parameter_specs(),
            'trajectory': trajectory_node.parameter_specs()}


def qos_variants():
    """Every combination of reliability, durability and depth a peer could offer."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    out = []
    for reliability in (ReliabilityPolicy.RELIABLE, ReliabilityPolicy.BEST_EFFORT):
        for durability in (DurabilityPolicy.VOLATILE, DurabilityPolicy.TRANSIENT_LOCAL):
            for depth in (1, 1000):
                out.append(QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                                      reliability=reliability, durability=durability))
    return out
