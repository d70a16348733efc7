"""Plumbing shared by the redelta nodes: clean start/stop, diagnostics, dropped messages."""

import sys
import time

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

from . import qos
from .parameters import Spec, StartupError, one_of

OK, WARN, ERROR = DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR
STEADY = Clock(clock_type=ClockType.STEADY_TIME)


EXECUTORS = ('events', 'single_threaded')


def executor_spec():
    """The ``executor`` parameter of every control node (read at start)."""
    return Spec('executor', 'events', "rclpy executor of the process: 'events' (rclpy's "
                "EventsExecutor: events dispatched from C++, less CPU per message; see "
                "README.md, 'Benchmarks') or 'single_threaded' (rclpy's wait-set executor)",
                read_only=True, check=one_of(*EXECUTORS))


def make_executor(kind):
    """An executor of ``kind`` (one of EXECUTORS)."""
    if kind == 'events':
        from rclpy.experimental import EventsExecutor
        return EventsExecutor()
    return SingleThreadedExecutor()


def spin(executor, kind):
    """Spin until shutdown.  The EventsExecutor's own spin() of rclpy 7.1 hangs without
    firing timers (seen here with a single steady timer), so it is driven by spin_once, which
    returns on every event and on shutdown (the context wakes it)."""
    if kind == 'events':
        while rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
    else:
        executor.spin()


def run_node(factory, args=None, name='redelta node'):
    """rclpy.init, build the node with ``factory()``, spin the executor its ``executor``
    parameter names (SingleThreadedExecutor for nodes without one) until SIGINT/shutdown.
    A StartupError is logged as one clear line and the process exits with status 2 (no
    traceback)."""
    rclpy.init(args=args)
    node = None
    code = 0
    try:
        node = factory()
        params = getattr(node, 'params', None)
        kind = params['executor'] if params is not None and 'executor' in params.specs \
            else 'single_threaded'
        executor = make_executor(kind)
        executor.add_node(node)
        spin(executor, kind)
    except StartupError as exc:
        print(f'[{name}] cannot start: {exc}', file=sys.stderr, flush=True)
        code = 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:
        # Under load SIGINT can shut the context down between the wait set reporting a
        # message and the executor taking it; rclpy then raises from take_message
        # (RuntimeError, "Unable to convert call argument"; cf. ros/joint_state_publisher#117).
        # After a requested shutdown that is a clean stop, anything else is a real failure.
        if rclpy.ok():
            raise
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return code


class Diagnostics:
    """Publishes one DiagnosticStatus named '<namespace>/<node>' on /diagnostics, at most every
    ``period`` s of steady time unless forced (an event)."""

    def __init__(self, node, hardware_id, period=0.5):
        self.node = node
        self.pub = node.create_publisher(DiagnosticArray, '/diagnostics', qos.EVENTS)
        ns = node.get_namespace().rstrip('/')
        self.name = f'{ns}/{node.get_name()}'.lstrip('/')
        self.hardware_id = hardware_id
        self.period = period
        self._last = -1e9

    def publish(self, level, message, values, force=False):
        now = time.monotonic()
        if not force and now - self._last < self.period:
            return
        self._last = now
        status = DiagnosticStatus(level=level, name=self.name, message=message,
                                  hardware_id=self.hardware_id)
        status.values = [KeyValue(key=str(k), value=str(v)) for k, v in values.items()]
        array = DiagnosticArray(status=[status])
        array.header.stamp = self.node.get_clock().now().to_msg()
        self.pub.publish(array)


class ThrottledLog:
    """Logs at most once per ``period`` s per key.  rclpy's own throttle_duration_sec still
    inspects the caller's frame on every call (about 0.7 ms), far too slow for a 1 kHz
    loop, so the time check comes first here."""

    def __init__(self, logger, period=1.0):
        self.logger = logger
        self.period = period
        self._last = {}

    def __call__(self, key, text, level='warning'):
        now = time.monotonic()
        if now - self._last.get(key, -1e9) >= self.period:
            self._last[key] = now
            getattr(self.logger, level)(text)


class DropCounter:
    """Counts dropped messages per topic, logs a throttled warning and keeps the last reason
    for the diagnostics."""

    def __init__(self, node, diagnostics=None, throttle=1.0):
        self.node = node
        self.diagnostics = diagnostics
        self.throttle = throttle
        self.counts = {}
        self.last_reason = ''
        self.log = ThrottledLog(node.get_logger(), throttle)

    def drop(self, topic, reason):
        self.counts[topic] = self.counts.get(topic, 0) + 1
        self.last_reason = f'{topic}: {reason}'
        self.log(topic, f'dropped a message on {topic}: {reason}')
        if self.diagnostics is not None:
            self.diagnostics.publish(WARN, f'dropped message on {topic}: {reason}',
                                     {'dropped_' + topic: self.counts[topic],
                                      'reason': reason}, force=self.counts[topic] <= 3)

    def values(self):
        out = {f'dropped_{k}': v for k, v in self.counts.items()}
        if self.last_reason:
            out['last_drop_reason'] = self.last_reason
        return out
