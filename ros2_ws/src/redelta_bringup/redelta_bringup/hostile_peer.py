# Copyright 2026 The redelta authors
# SPDX-License-Identifier: Apache-2.0
"""hostile_peer: a seeded fuzzer that attacks a running redelta chain from another process.

    python -m redelta_bringup.hostile_peer --seed 3 --duration 5 --rate 2000
        [--namespace /delta] [--robot config/robots/4n-3.yaml] [--report peer.json]

For ``--duration`` s it publishes ``--rate`` messages per second, spread over every topic a
redelta node subscribes to (joint_states, joint_command, reference, joint_reference,
wrench_feedforward, external_wrench, goal, /clock), each through publishers of every QoS a
peer could offer (reliable and best effort, volatile and transient local, depth 1 and 1000):
wrong lengths; empty, repeated, unknown and very long names; NaN, +-Inf, +-1e308, -0.0 and
subnormal values; stamps that are zero, negative, invalid (nanosec >= 10^9), from the past or
the far future, and near the chain's own (duplicates, just before, just after: it listens to
joint_states); raw bytes that are no valid CDR; references and goals out of reach (its
goals are all ones the trajectory node must refuse: a valid goal is an order, not an
attack; so are its external wrenches: a valid one is a push the simulated robot must
feel).  Meanwhile it calls every parameter service of the nodes with requests each node
must refuse: wrong types, an unknown type code, values outside the range or failing the
check, read-only and unknown parameters, plus get/describe/list requests with junk names.

Its messages are marked where no node looks, so that a recorder can tell them from the
chain's own (:func:`is_hostile`): a JointState's ``header.frame_id`` starts with ``hostile``
(JointState has no frame), a reference point has ``time_from_start`` = 1 ns (the nodes
publish 0 and never read it).  At the
end it prints (and writes with ``--report``) a JSON summary: messages per topic, parameter
requests sent, answered and accepted (a node that accepted one has a validation gap).  The
fuzz starts once every parameter service is discovered (at most ``--discovery-timeout`` s).
"""

import argparse
import json
import math
import sys
import time
from pathlib import Path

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


class HostilePeer:
    """The fuzzing node: publishers on every input topic, parameter-service clients."""

    def __init__(self, node, inputs, rng, namespace, specs, rate):
        from geometry_msgs.msg import PointStamped, WrenchStamped
        from rcl_interfaces.srv import (DescribeParameters, GetParameters, GetParameterTypes,
                                        ListParameters, SetParameters,
                                        SetParametersAtomically)
        from rosgraph_msgs.msg import Clock
        from sensor_msgs.msg import JointState
        from trajectory_msgs.msg import MultiDOFJointTrajectory
        from redelta_nodes import qos
        self.node, self.inputs, self.rng, self.rate = node, inputs, rng, rate
        ns = namespace.rstrip('/')
        torque = 100.0
        self.topics = {
            'joint_states': (JointState, lambda: inputs.joint_state(torque)),
            'joint_command': (JointState, lambda: inputs.joint_state(torque)),
            'joint_reference': (JointState, lambda: inputs.joint_state(torque)),
            'reference': (MultiDOFJointTrajectory, inputs.reference),
            'wrench_feedforward': (WrenchStamped, inputs.wrench),
            'external_wrench': (WrenchStamped, inputs.external_wrench),
            'goal': (PointStamped, inputs.goal),
            '/clock': (Clock, inputs.clock),
        }
        self.publishers = {}
        for topic, (cls, _) in self.topics.items():
            name = topic if topic.startswith('/') else f'{ns}/{topic}'
            self.publishers[topic] = [node.create_publisher(cls, name, profile)
                                      for profile in qos_variants()]
        self.sent = {topic: 0 for topic in self.topics}
        self.refused = 0
        # the chain's own stamps (its joint_states: sim time in lockstep), to aim near them
        node.create_subscription(JointState, f'{ns}/joint_states', self._on_state,
                                 qos.RECORDER)
        self.specs = specs
        self.clients = {}
        for target in specs:
            base = f'{ns}/{target}'
            self.clients[target] = {
                'set': node.create_client(SetParameters, f'{base}/set_parameters'),
                'atomic': node.create_client(SetParametersAtomically,
                                             f'{base}/set_parameters_atomically'),
                'get': node.create_client(GetParameters, f'{base}/get_parameters'),
                'describe': node.create_client(DescribeParameters,
                                               f'{base}/describe_parameters'),
                'list': node.create_client(ListParameters, f'{base}/list_parameters'),
                'types': node.create_client(GetParameterTypes,
                                            f'{base}/get_parameter_types'),
            }
        self.pending = []
        self.parameter_requests = self.parameter_answers = self.parameters_accepted = 0
        self.accepted = []
        self.services_found = 0

    def services_ready(self):
        """Whether every parameter service of every node is discovered (counted in
        ``services_found``).
        """
        self.services_found = sum(c.service_is_ready() for clients in self.clients.values()
                                  for c in clients.values())
        return self.services_found == sum(len(c) for c in self.clients.values())

    def _on_state(self, msg):
        if msg.header.frame_id.startswith(MARKER):
            return
        ns = msg.header.stamp.sec * NS + msg.header.stamp.nanosec
        if self.inputs.genuine_ns is None or ns > self.inputs.genuine_ns:
            self.inputs.genuine_ns = ns

    def publish_some(self, count):
        from rclpy._rclpy_pybind11 import RCLError
        from rclpy.serialization import serialize_message
        topics = list(self.topics)
        for _ in range(count):
            topic = topics[int(self.rng.integers(len(topics)))]
            msg = self.topics[topic][1]()
            pub = self.publishers[topic][int(self.rng.integers(len(self.publishers[topic])))]
            try:
                garbage = self.inputs.garbage(serialize_message(msg)) \
                    if self.rng.random() < 0.05 else None
                if garbage is not None and not self._unmarked(garbage, type(msg)):
                    pub.publish(garbage)
                else:
                    pub.publish(msg)
            except RCLError:
                self.refused += 1        # rmw would not send it
                continue
            self.sent[topic] += 1

    @staticmethod
    def _unmarked(data, msg_type):
        """Whether corrupted bytes still decode to a message that lost the hostile mark (a
        recorder could not tell it from the chain's own): such bytes are not sent.
        """
        from rclpy.serialization import deserialize_message
        try:
            msg = deserialize_message(data, msg_type)
        except Exception:          # no valid CDR: what the garbage is for
            return False
        return (hasattr(msg, 'name') or hasattr(msg, 'points')) and not is_hostile(msg)

    def call_parameters(self):
        from rcl_interfaces.srv import (DescribeParameters, GetParameters, GetParameterTypes,
                                        ListParameters, SetParameters,
                                        SetParametersAtomically)
        self.pending = [f for f in self.pending if not self._settle(f)]
        if len(self.pending) > 50:
            return
        target = list(self.specs)[int(self.rng.integers(len(self.specs)))]
        clients = self.clients[target]
        n_arms = len(self.inputs.names)
        specs = self.specs[target]
        params = []
        for _ in range(int(self.rng.integers(1, 4))):
            spec = specs[int(self.rng.integers(len(specs)))]
            options = invalid_parameter_messages(spec, self.rng, n_arms)
            params.append(options[int(self.rng.integers(len(options)))])
        if self.rng.random() < 0.3:
            params += junk_parameters(self.rng)[:2]
        kind = self.inputs.choice(('set', 'set', 'atomic', 'get', 'describe', 'list', 'types'))
        client = clients[kind]
        if not client.service_is_ready():
            return
        junk_names = ['', 'x' * 5000, 'no_such', '\u00e9'] + [p.name for p in params]
        if kind == 'set':
            request = SetParameters.Request(parameters=params)
        elif kind == 'atomic':
            request = SetParametersAtomically.Request(parameters=params)
        elif kind == 'get':
            request = GetParameters.Request(names=junk_names)
        elif kind == 'describe':
            request = DescribeParameters.Request(names=junk_names)
        elif kind == 'types':
            request = GetParameterTypes.Request(names=junk_names)
        else:
            request = ListParameters.Request(prefixes=junk_names, depth=2**63 - 1)
        future = client.call_async(request)
        future.redelta = (target, kind, [p.name for p in params])
        self.pending.append(future)
        self.parameter_requests += 1

    def _settle(self, future):
        if not future.done():
            return False
        self.parameter_answers += 1
        target, kind, names = future.redelta
        result = future.result()
        results = result.results if kind == 'set' else [result.result] if kind == 'atomic' \
            else []
        for r in results:
            if r.successful:
                self.parameters_accepted += 1
                self.accepted.append(f'{target}: {names}')
        return True

    def summary(self, seconds):
        return {'seconds': round(seconds, 3), 'messages': dict(self.sent),
                'messages_total': sum(self.sent.values()), 'refused_by_rmw': self.refused,
                'parameter_requests': self.parameter_requests,
                'parameter_answers': self.parameter_answers,
                'parameters_accepted': self.parameters_accepted,
                'services_found': self.services_found,
                'accepted': self.accepted[:20]}


def parse_args(argv):
    parser = argparse.ArgumentParser(prog='hostile_peer', description=__doc__.splitlines()[0])
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--duration', type=float, default=5.0, help='s of fuzzing')
    parser.add_argument('--rate', type=float, default=2000.0, help='messages per second')
    parser.add_argument('--parameter-rate', type=float, default=50.0,
                        help='parameter-service requests per second')
    parser.add_argument('--discovery-timeout', type=float, default=30.0,
                        help='s to wait for the parameter services before the fuzz starts')
    parser.add_argument('--namespace', default='/delta')
    parser.add_argument('--robot', default='4n-3', help='robot YAML (path or topology '
                        'name): its joint names')
    parser.add_argument('--step', type=float, default=1e-3, help='the chain step, s')
    parser.add_argument('--report', default=None, help='write the JSON summary here')
    return parser.parse_args(argv)


def main(argv=None):
    args = parse_args(sys.argv[1:] if argv is None else argv)
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from redelta_nodes.parameters import load_robot_parameter
    robot = load_robot_parameter(args.robot)
    rclpy.init()
    node = Node('hostile_peer')
    rng = np.random.default_rng(args.seed)
    inputs = HostileInputs(rng, robot.joint_names, int(round(args.step * NS)))
    peer = HostilePeer(node, inputs, rng, args.namespace, node_specs(), args.rate)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    # the attack on the services counts only once they are found (slow on a loaded machine)
    until = time.monotonic() + args.discovery_timeout
    while not peer.services_ready() and time.monotonic() < until:
        executor.spin_once(timeout_sec=0.05)
    tick = 0.005
    start = time.monotonic()
    next_tick = start
    next_parameter = start
    try:
        while time.monotonic() - start < args.duration:
            now = time.monotonic()
            if now >= next_tick:
                peer.publish_some(max(1, int(round(args.rate * tick))))
                next_tick += tick
            if now >= next_parameter:
                peer.call_parameters()
                next_parameter += 1.0 / args.parameter_rate
            executor.spin_once(timeout_sec=max(0.0, min(next_tick, next_parameter)
                                               - time.monotonic()))
        # the answers still on their way
        until = time.monotonic() + 2.0
        while peer.pending and time.monotonic() < until:
            executor.spin_once(timeout_sec=0.05)
            peer.pending = [f for f in peer.pending if not peer._settle(f)]
    finally:
        summary = peer.summary(time.monotonic() - start)
        text = json.dumps(summary, indent=2)
        print(text, flush=True)
        if args.report:
            Path(args.report).write_text(text)
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
