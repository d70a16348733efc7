"""Helpers for the node and integration tests of the control nodes: an rclpy test node,
message collectors, parameter service calls and diagnostics look-ups (all waits have
deadlines, see ros_support.spin_until)."""

import pytest
from ros_support import REPO, NodeProcess, spin_until

CONFIG = REPO / 'config'
NODES = CONFIG / 'nodes'


@pytest.fixture(scope='module', name='ros_node')
def ros_node_fixture():
    """An rclpy context and a test node in the test process (namespace /delta)."""
    import rclpy
    from rclpy.node import Node
    rclpy.init()
    node = Node('test_probe', namespace='delta')
    yield node
    node.destroy_node()
    rclpy.try_shutdown()


class Collector:
    """Keeps every message received on ``topic``."""

    def __init__(self, node, msg_type, topic, qos):
        self.messages = []
        self.sub = node.create_subscription(msg_type, topic, self.messages.append, qos)

    def clear(self):
        self.messages.clear()


class DiagnosticsCollector:
    """Every DiagnosticStatus on /diagnostics, per status name."""

    def __init__(self, node):
        from diagnostic_msgs.msg import DiagnosticArray
        from redelta_nodes import qos
        self.statuses = []
        node.create_subscription(DiagnosticArray, '/diagnostics', self._on, qos.EVENTS)

    def _on(self, msg):
        self.statuses.extend(msg.status)

    def find(self, name_suffix, text):
        """Statuses of a node whose message or values mention ``text``."""
        out = []
        for st in self.statuses:
            if not st.name.endswith(name_suffix):
                continue
            blob = st.message + ' ' + ' '.join(f'{kv.key}={kv.value}' for kv in st.values)
            if text in blob:
                out.append(st)
        return out

    def latest(self, name_suffix):
        for st in reversed(self.statuses):
            if st.name.endswith(name_suffix):
                return st
        return None


def values(status):
    return {kv.key: kv.value for kv in status.values}


def set_parameters(node, target, params, timeout=10.0, processes=()):
    """Call <target>/set_parameters with rclpy Parameters; returns the SetParametersResults."""
    from rcl_interfaces.srv import SetParameters
    client = node.create_client(SetParameters, f'{target}/set_parameters')
    try:
        spin_until(node, client.service_is_ready, timeout, f'{target}/set_parameters',
                   processes)
        request = SetParameters.Request(parameters=[p.to_parameter_msg() for p in params])
        future = client.call_async(request)
        spin_until(node, future.done, timeout, f'reply of {target}/set_parameters', processes)
        return future.result().results
    finally:
        node.destroy_client(client)


def start_node(name, tmp_path, overrides=(), label=None):
    """One control node from its parameter file plus ``-p`` overrides."""
    args = ['--params-file', str(NODES / f'{name}.yaml')]
    for o in overrides:
        args += ['-p', o]
    return NodeProcess('redelta_nodes', name, ros_args=args, log_dir=tmp_path,
                       label=label or name).start()


def assert_startup_error(proc, why, timeout=30.0):
    """``proc`` (started) exits by itself with status 2 and one clear line naming ``why``:
    'cannot start: ...', no traceback."""
    code = proc.process.wait(timeout)
    out = proc.output()
    proc.stop()
    assert code == 2, out
    assert 'cannot start' in out and why in out, out
    assert 'Traceback' not in out


def wait_for_subscribers(node, publisher, count, timeout, what, processes=()):
    spin_until(node, lambda: publisher.get_subscription_count() >= count, timeout, what,
               processes)


def wait_for_publishers(node, topic, count, timeout, processes=()):
    spin_until(node, lambda: node.count_publishers(topic) >= count, timeout,
               f'{count} publisher(s) on {topic}', processes)
