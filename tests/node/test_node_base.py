"""The plumbing that keeps a node alive on any input: the throttled logger at every severity,
the callback guard, the stamp buffer, and a node's parameter services refusing requests
rclpy itself cannot parse (an unknown type code raised out of the executor before)."""

import inspect

import numpy as np
import pytest
from node_support import ros_node_fixture  # noqa: F401
from node_support import set_parameters, start_node
from ros_support import spin_until


def test_throttled_log_takes_every_severity_from_one_instance(ros_node):
    """rclpy refuses a call site whose severity changes; one ThrottledLog logs them all."""
    from redelta_nodes.common import ThrottledLog, log_at
    log = ThrottledLog(ros_node.get_logger(), period=0.0)
    for level in ('error', 'warning', 'info', 'debug', 'warning', 'error'):
        log(level, f'a {level} line', level)
    with pytest.raises(ValueError, match='level'):
        log_at(ros_node.get_logger(), 'fatal!', 'x')


def test_callback_guard_counts_and_keeps_the_signature():
    from redelta_nodes.node_base import CallbackGuard
    guard = CallbackGuard()
    seen = []

    def with_info(msg, info):
        seen.append((msg, info))
        raise KeyError('boom')

    wrapped = guard.wrap('topic', with_info)
    # rclpy decides from the signature whether the callback also takes the message info
    inspect.signature(wrapped).bind(1, 2)
    with pytest.raises(TypeError):
        inspect.signature(wrapped).bind(1)
    assert wrapped('m', 'i') is None
    assert seen == [('m', 'i')] and guard.total == 1
    assert "topic: KeyError: 'boom'" in guard.values()['last_callback_error']

    def service(request, response):
        raise RuntimeError('bad request')
    response = object()
    assert guard.wrap_service('srv', service)('req', response) is response
    assert guard.counts == {'topic': 1, 'srv': 1}


def test_stamp_buffer_floor_capacity_and_neighbours():
    from redelta_nodes.stamp_buffer import StampBuffer
    buf = StampBuffer(capacity=4)
    for stamp in (30, 10, 20):
        assert buf.put(stamp, stamp * 1.0) is None
    assert buf.put(20, -1.0) is None and buf.get(20) == -1.0     # the newest sample wins
    assert buf.around(25) == ((20, -1.0), (30, 30.0))
    assert buf.around(20) == ((20, -1.0), (20, -1.0))
    assert buf.around(5) == (None, (10, 10.0)) and buf.around(99) == ((30, 30.0), None)
    assert buf.put(40, 40.0) is None
    # full: a nearer stamp pushes out the farthest, a farther one is refused
    assert buf.put(15, 15.0) is None and 40 not in buf and len(buf) == 4
    assert 'buffered already' in buf.put(50, 50.0)
    buf.advance(20)
    assert buf.floor == 20 and len(buf) == 1 and buf.first() == 30
    assert 'not after' in buf.put(20, 0.0) and 'not after' in buf.put(1, 0.0)
    buf.advance(5)                      # never lowers the floor
    assert buf.floor == 20
    assert buf.pop(30) == 30.0 and buf.pop(30) is None and len(buf) == 0


def test_stamp_buffer_interpolates_between_its_samples():
    """interpolated: the straight line through the two bracketing samples (exact for a
    linear signal), the nearest sample up to ``timeout`` beyond them, None farther."""
    import numpy as np
    from redelta_nodes.stamp_buffer import StampBuffer
    buf = StampBuffer(capacity=8)

    def signal(t):
        return np.array([2.0 * t - 5.0, -0.5 * t]), np.array([3.0 + t])
    for stamp in (100, 200, 400):
        buf.put(stamp, signal(stamp))
    for stamp in (100, 150, 200, 250, 333, 400):
        for got, want in zip(buf.interpolated(stamp, 0), signal(stamp)):
            np.testing.assert_allclose(got, want, rtol=1e-15, atol=1e-12)
    for stamp, nearest in ((90, 100), (410, 400)):       # beyond the samples: the nearest
        got = buf.interpolated(stamp, 10)
        assert all(np.array_equal(g, w) for g, w in zip(got, signal(nearest)))
    assert buf.interpolated(89, 10) is None and buf.interpolated(411, 10) is None
    single = StampBuffer(capacity=2)
    single.put(7, np.array([1.0]))
    assert single.interpolated(7, 0)[0] == 1.0 and single.interpolated(8, 0) is None
    assert StampBuffer(capacity=2).interpolated(0, 10**9) is None


def test_stamp_buffer_stays_fast_for_a_flood_of_stamps():
    """A flood of stamps from the past and the far future leaves the buffer bounded and the
    stamps needed next in it (the real-time check of the cost is the benchmark's)."""
    from redelta_nodes.stamp_buffer import StampBuffer
    buf = StampBuffer(capacity=100)
    rng = np.random.default_rng(0)
    for step in range(2000):
        buf.put(step, 'genuine')
        for stamp in rng.integers(-10**12, 10**15, 5):
            buf.put(int(stamp), 'hostile')
        assert buf.get(step) == 'genuine' and len(buf) <= 100
        buf.advance(step)


def test_parameter_services_refuse_what_rclpy_cannot_parse(ros_node, tmp_path):
    from rcl_interfaces.msg import Parameter, ParameterValue
    from rcl_interfaces.srv import GetParameters, SetParameters, SetParametersAtomically
    node = start_node('kinematics', tmp_path)
    procs = [node]
    try:
        for code in (99, 255):
            bad = Parameter(name='payload_mass', value=ParameterValue(type=code))
            for srv in (SetParameters, SetParametersAtomically):
                client = ros_node.create_client(srv, '/delta/kinematics/' + (
                    'set_parameters' if srv is SetParameters else 'set_parameters_atomically'))
                spin_until(ros_node, client.service_is_ready, 20.0, 'service', procs)
                future = client.call_async(srv.Request(parameters=[bad, bad]))
                spin_until(ros_node, future.done, 10.0, 'answer', procs)
                results = future.result().results if srv is SetParameters \
                    else [future.result().result]
                assert results and not any(r.successful for r in results)
                assert all('unknown parameter type' in r.reason for r in results)
                ros_node.destroy_client(client)
        from rclpy.parameter import Parameter as RclpyParameter
        for name in ('', 'no_such_parameter'):
            result = set_parameters(ros_node, '/delta/kinematics',
                                    [RclpyParameter(name, value=1.0)], processes=procs)[0]
            assert not result.successful
        client = ros_node.create_client(GetParameters, '/delta/kinematics/get_parameters')
        future = client.call_async(GetParameters.Request(names=['payload_mass']))
        spin_until(ros_node, future.done, 10.0, 'get_parameters', procs)
        assert future.result().values[0].double_value == 0.0
        assert node.alive()
    finally:
        assert node.stop() == 0, node.output()
    assert 'Traceback' not in node.output()


def test_polled_subscription_waits_in_dds_until_polled(ros_node):
    """A polled subscription is a DDS reader the executor never wakes for: spinning hands
    nothing to its callback; poll() hands what the reader holds, oldest first, as the bytes
    that were published, at most ``limit`` per call, and the writer counts it as a reader."""
    import time

    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    from rclpy.serialization import deserialize_message
    from redelta_nodes.node_base import ControlNode
    from std_msgs.msg import Float64

    profile = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=5,
                         reliability=ReliabilityPolicy.RELIABLE)
    node = ControlNode('polled_probe', namespace='delta')
    seen = []
    polled = node.create_polled_subscription(Float64, 'polled_values', seen.append, profile,
                                             limit=2)
    assert polled.topic_name == '/delta/polled_values'
    with pytest.raises(ValueError, match='raw=True'):
        node.create_polled_subscription(Float64, 'other', seen.append, profile, raw=False)
    pub = ros_node.create_publisher(Float64, 'polled_values', profile)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    executor.add_node(ros_node)
    try:
        spin_until(ros_node, lambda: pub.get_subscription_count() == 1, 10.0, 'the reader')
        for value in range(7):                      # depth 5: the two oldest are dropped
            pub.publish(Float64(data=float(value)))
        deadline = time.monotonic() + 1.0
        while time.monotonic() < deadline:          # the executor must not take them
            executor.spin_once(timeout_sec=0.05)
        assert seen == []
        assert polled.poll() == 2 and polled.poll() == 2 and polled.poll() == 1
        assert polled.poll() == 0
        values = [deserialize_message(data, Float64).data for data in seen]
        assert values == [2.0, 3.0, 4.0, 5.0, 6.0]

        def raising(data):
            raise RuntimeError('bad sample')
        polled.callback = node.guard.wrap('polled_values', raising)
        pub.publish(Float64(data=7.0))
        deadline = time.monotonic() + 5.0
        while polled.poll() == 0 and time.monotonic() < deadline:
            rclpy.spin_once(ros_node, timeout_sec=0.01)
        assert node.guard.counts == {'polled_values': 1}
    finally:
        executor.shutdown()
        node.destroy_node()
    assert node.polled == []


@pytest.mark.parametrize('kind', ['events', 'single_threaded'])
def test_a_backlog_taken_in_a_callback_is_not_dispatched_again(ros_node, kind):
    """take_backlog (the lockstep distributor's catch-up): inside the callback of the first
    sample, the samples waiting behind it are taken at once, oldest first and at most
    ``limit``; the executor (rclpy's EventsExecutor, whose events for them are queued
    already, or the wait-set one) then hands the callback only what was left, once each.
    Publisher and reader share this process, so every sample is in the reader before the
    executor spins."""
    import time

    from redelta_nodes.common import make_executor
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    from rclpy.serialization import deserialize_message
    from redelta_nodes.node_base import ControlNode
    from std_msgs.msg import Float64

    profile = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=20,
                         reliability=ReliabilityPolicy.RELIABLE)
    node = ControlNode('backlog_probe', namespace='delta')
    dispatched, taken = [], []

    def on_sample(data):
        dispatched.append(deserialize_message(data, Float64).data)
        if len(dispatched) == 1:
            node.take_backlog(subscription, lambda d: taken.append(
                deserialize_message(d, Float64).data), 3)
    subscription = node.create_subscription(Float64, 'backlog_values', on_sample, profile,
                                            raw=True)
    pub = ros_node.create_publisher(Float64, 'backlog_values', profile)
    executor = make_executor(kind)
    executor.add_node(node)
    try:
        spin_until(ros_node, lambda: pub.get_subscription_count() == 1, 10.0, 'the reader')
        for value in range(6):
            pub.publish(Float64(data=float(value)))
        deadline = time.monotonic() + 10.0
        while len(dispatched) + len(taken) < 6 and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        deadline = time.monotonic() + 0.5
        while time.monotonic() < deadline:        # nothing more may come
            executor.spin_once(timeout_sec=0.05)
    finally:
        executor.shutdown()
        node.destroy_node()
    assert taken == [1.0, 2.0, 3.0]
    assert dispatched == [0.0, 4.0, 5.0]
    assert node.guard.total == 0
