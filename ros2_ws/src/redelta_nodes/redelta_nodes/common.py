# Copyright 2026 The redelta authors
# SPDX-License-Identifier: Apache-2.0
"""Plumbing shared by the redelta nodes: clean start/stop, diagnostics, dropped messages."""

import faulthandler
import gc
import signal
import sys
import threading
import time

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions

from . import qos
from .transport import BUS, connect
from .parameters import Spec, StartupError, one_of
from .runtime import prepare_process

OK, WARN, ERROR = DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR
# The namespace of every redelta node started without one: `--ros-args -r __ns:=/other`
# (or a launch file's namespace) moves a node, its relative topics and its services.
DEFAULT_NAMESPACE = 'delta'

STEADY = Clock(clock_type=ClockType.STEADY_TIME)
# s from a stop request to the end of the process: past it the stop is stuck (a callback that
# does not return, a DDS deletion that never does), and the process dumps its stacks and ends.
# Below the 10 s a redelta runner gives a process after SIGINT before it sends SIGKILL
# (redelta_bringup.processes.STOP_TIMEOUT_S).
STOP_LIMIT_S = 8.0

# s a stop request waits at most for the spin loop to see it (the signal handler runs between
# spin_once calls); a chain's processes are stopped one after the other, so it adds up.
STOP_POLL_S = 0.02


EXECUTORS = ('events', 'single_threaded')


def executor_spec():
    """The ``executor`` parameter of every control node (read at start)."""
    return Spec('executor', 'events', "rclpy executor of the process: 'events' (rclpy's "
                "EventsExecutor: events dispatched from C++, less CPU per message; see "
                "docs/benchmarks.md, chain) or 'single_threaded' (rclpy's wait-set executor)",
                read_only=True, check=one_of(*EXECUTORS))


def make_executor(kind):
    """An executor of ``kind`` (one of EXECUTORS)."""
    if kind == 'events':
        from rclpy.experimental import EventsExecutor
        return EventsExecutor()
    return SingleThreadedExecutor()


class StopSignal:
    """SIGINT and SIGTERM as a stop request that the spin loop sees between callbacks.

    rclpy's own handler would shut the context down and raise KeyboardInterrupt wherever
    the main thread is, often inside a callback (a safe-stop computation, a publish): the
    node then logged a traceback and "context is invalid" errors on every stop.  Here the
    first signal only sets the request (and calls ``on_stop`` callbacks, e.g. to end a
    wall-clock wait); a second SIGINT raises KeyboardInterrupt, for a node that does not
    stop.  :meth:`install` needs ``rclpy.init(signal_handler_options=SignalHandlerOptions.NO)``
    (:func:`init_ros`).  ``limit``: s from the first request to the end of the process,
    whatever it is doing by then (:func:`bound_the_stop`); None for no bound.
    """

    def __init__(self, limit=None):
        self.event = threading.Event()
        self.on_stop = []
        self.limit = limit

    def install(self):
        signal.signal(signal.SIGINT, self._handle)
        signal.signal(signal.SIGTERM, self._handle)
        return self

    def _handle(self, signum, frame):
        if self.event.is_set() and signum == signal.SIGINT:
            raise KeyboardInterrupt
        if self.limit is not None and not self.event.is_set():
            bound_the_stop(self.limit)
        self.event.set()
        for callback in self.on_stop:
            callback()

    def __bool__(self):
        return self.event.is_set()


def bound_the_stop(limit=STOP_LIMIT_S):
    """End this process ``limit`` s from now, whatever it is doing then: faulthandler's own
    thread (it needs no GIL, so a main thread stuck in a native call cannot hold it up) writes
    every thread's stack to stderr and exits with status 1.  A runner then gets a stack instead
    of a process it must kill without knowing where it hung.  Armed once, by the stop request
    (or by a teardown that no request began), and left armed through the interpreter's exit;
    a process that ends in time never sees it fire.
    """
    faulthandler.dump_traceback_later(limit, exit=True)


def init_ros(args=None):
    """rclpy.init without rclpy's signal handlers, after the process's Fast DDS profile and
    parent-death signal (:func:`redelta_nodes.runtime.prepare_process`); returns the
    installed :class:`StopSignal`, which ends the process STOP_LIMIT_S after a stop request.
    """
    prepare_process()
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    return StopSignal(STOP_LIMIT_S).install()


def spin(executor, kind, stop, node):
    """Spin until ``stop`` (a :class:`StopSignal`) is requested or the context shuts down.

    Driven by spin_once so that the request is seen between callbacks.  The EventsExecutor's
    own spin() of rclpy 7.1 hangs without firing timers anyway (seen here with a single steady
    timer); its spin_once returns on every event and after the timeout.  The wait-set executor
    creates a timer per spin_once with a timeout, so it waits without one and a steady wake
    timer on ``node`` bounds how long a stop request waits (STOP_POLL_S).  An exception that
    escapes a callback anyway (the node's callbacks are guarded, see node_base) is counted by
    the node's guard and the loop goes on.  Between callbacks it runs what the nodes posted to
    each other in this process (:mod:`redelta_nodes.transport.bus`).
    """
    guard = getattr(node, 'guard', None)

    def once(**kwargs):
        try:
            executor.spin_once(**kwargs)
            if BUS.pending:
                BUS.drain()
        except (KeyboardInterrupt, ExternalShutdownException):
            raise
        except Exception as exc:
            if guard is None or not rclpy.ok():
                raise
            guard.record('executor', exc)

    if kind == 'events':
        while not stop and rclpy.ok():
            once(timeout_sec=STOP_POLL_S)
    else:
        wake = node.create_timer(STOP_POLL_S, lambda: None, clock=STEADY)
        while not stop and rclpy.ok():
            once()
        node.destroy_timer(wake)


def run_node(factory, args=None, name='redelta node'):
    """Init rclpy (:func:`init_ros`), build the node with ``factory()``, spin the executor its
    ``executor`` parameter names (SingleThreadedExecutor for nodes without one) until SIGINT,
    SIGTERM or shutdown, then destroy the node and shut down.  A StartupError is logged as
    one clear line and the process exits with status 2 (no traceback).
    """
    return run_nodes([factory], args, name)


def run_nodes(factories, args=None, name='redelta node', intra_process=False):
    """:func:`run_node` for several nodes in one process: each of ``factories`` builds one
    node (in order), and one executor spins them all.  Their ``executor`` parameters must
    agree (a StartupError names them otherwise).  ``intra_process``: wire their control loop
    inside the process (:func:`redelta_nodes.transport.connect`), with the DDS copies
    written after the deliveries.
    """
    stop = init_ros(args)
    nodes = []
    executor = None
    code = 0
    try:
        for factory in factories:
            nodes.append(factory())
        if intra_process:
            for topic, publishing, subscribing in connect(nodes):
                nodes[0].get_logger().info(f'intra-process: {topic} from {publishing} to '
                                           f'{subscribing}')
        kinds = {}
        for node in nodes:
            params = getattr(node, 'params', None)
            kind = params['executor'] if params is not None and 'executor' in params.specs \
                else 'single_threaded'
            kinds.setdefault(kind, []).append(node.get_name())
        if len(kinds) > 1:
            raise StartupError('the nodes of one process need one executor; parameter '
                               f"'executor' differs: {kinds}")
        kind = next(iter(kinds))
        executor = make_executor(kind)
        for node in nodes:
            executor.add_node(node)
        # what start-up built (modules, compiled kernels, the robot) lives as long as the
        # process: out of the collector's generations, a full collection in the loop only
        # walks what the loop made
        gc.freeze()
        spin(executor, kind, stop, nodes[0])
    except StartupError as exc:
        print(f'[{name}] cannot start: {exc}', file=sys.stderr, flush=True)
        code = 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if not stop and stop.limit is not None:
            bound_the_stop(stop.limit)
        release(executor, nodes)
        rclpy.try_shutdown()
    return code


def release(executor, nodes):
    """Destroy ``nodes`` (the last one built first) after ``executor`` (or None) has let go of
    them: an executor still holding a node keeps its DDS entities (an EventsExecutor does, and
    with them the participant that rmw_fastrtps deletes with the last node) past
    ``destroy_node``, until the executor itself is freed.
    """
    if executor is not None:
        executor.shutdown()
    for node in reversed(nodes):
        node.destroy_node()


class Diagnostics:
    """Publishes one DiagnosticStatus named '<namespace>/<node>' on /diagnostics, at most every
    ``period`` s of steady time unless forced (an event).  Every status carries the node's
    full set of values: an event (:meth:`event`) adds its keys to the last values published.
    """

    def __init__(self, node, hardware_id, period=0.5):
        self.node = node
        self.pub = node.create_publisher(DiagnosticArray, '/diagnostics', qos.EVENTS)
        ns = node.get_namespace().rstrip('/')
        self.name = f'{ns}/{node.get_name()}'.lstrip('/')
        self.hardware_id = hardware_id
        self.period = period
        self._last = -1e9
        self._values = {}

    def publish(self, level, message, values, force=False):
        now = time.monotonic()
        if not force and now - self._last < self.period:
            return
        self._last = now
        self._values = dict(values)
        status = DiagnosticStatus(level=level, name=self.name, message=message,
                                  hardware_id=self.hardware_id)
        status.values = [KeyValue(key=str(k), value=str(v)) for k, v in values.items()]
        array = DiagnosticArray(status=[status])
        array.header.stamp = self.node.get_clock().now().to_msg()
        self.pub.publish(array)

    def event(self, level, message, values, force=False):
        """:meth:`publish` with ``values`` added to the last values published, so that a reader
        of one status never misses a key the node reports.
        """
        self.publish(level, message, {**self._values, **values}, force)


class ThrottledLog:
    """Logs at most once per ``period`` s per key.  rclpy's own throttle_duration_sec
    inspects the caller's frame on every call, too slow for a 1 kHz loop, so the time check
    comes first here.
    """

    def __init__(self, logger, period=1.0):
        self.logger = logger
        self.period = period
        self._last = {}

    def __call__(self, key, text, level='warning'):
        now = time.monotonic()
        if now - self._last.get(key, -1e9) >= self.period:
            self._last[key] = now
            log_at(self.logger, level, text)


def log_at(logger, level, text):
    """Log ``text`` at ``level`` ('debug', 'info', 'warning' or 'error').

    rclpy remembers the severity of each call site (file and line) and raises ValueError when
    the same call site logs at another severity, so each severity has its own call here (one
    ``getattr(logger, level)(text)`` would raise as soon as two severities passed through
    it).
    """
    if level == 'error':
        logger.error(text)
    elif level == 'warning':
        logger.warning(text)
    elif level == 'info':
        logger.info(text)
    elif level == 'debug':
        logger.debug(text)
    else:
        raise ValueError(f"level: expected 'debug', 'info', 'warning' or 'error', got {level!r}")


class DropCounter:
    """Counts dropped messages per topic, logs a throttled warning and keeps the last reason
    for the diagnostics.
    """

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
            self.diagnostics.event(WARN, f'dropped message on {topic}: {reason}',
                                   {**self.values(), 'reason': reason},
                                   force=self.counts[topic] <= 3)

    def values(self):
        out = {f'dropped_{k}': v for k, v in self.counts.items()}
        if self.last_reason:
            out['last_drop_reason'] = self.last_reason
        return out
