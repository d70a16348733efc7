"""What one message costs: rclpy's conversion of message objects against the fixed-layout
codecs of redelta_nodes.transport.wire (per message type, serialize vs encode and deserialize vs
decode, interleaved, median of REPEATS), and a sensor_msgs/JointState ping-pong (the
distributor's answer to a state, without the work): two nodes in one process or in two,
EventsExecutor or SingleThreadedExecutor, samples as message objects or as bytes, and
between two processes under the nodes' Fast DDS profile (redelta_nodes/fastdds_profile.xml:
user data over UDPv4, the participant lease) against Fast DDS's own defaults (user data in
shared memory: with ROS_AUTOMATIC_DISCOVERY_RANGE LOCALHOST, rmw_fastrtps sets the transports
itself, shared memory and UDPv4), interleaved, median of PROFILE_REPEATS.  The chain
pays these per step: its layouts (one process per node, or shared processes) and the raw
per-step topics come from these figures (docs/nodes.md, "Process layouts").  Also what one
diagnostics report costs the plant and the distributor per timing series: p50 and p99 of a
WINDOW-sample window after REPORT_SAMPLES new samples (0.5 s at 1 kHz), by
redelta_nodes.rolling_window against numpy.percentile of the window, interleaved, median of
REPEATS (the report runs in the control loop's thread)."""

import os
import subprocess
import sys
import time
import timeit
from pathlib import Path

import numpy as np

from redelta_bringup.processes import run_child, runner_environment, spawn

ROUND_TRIPS = 2000
REPEATS = 5
NUMBER = 500
NAMES = ['arm_1', 'arm_2', 'arm_3', 'arm_4']
PING_PONG = Path(__file__).resolve().parent / 'ping_pong.py'
# the two-process ping-pong under the nodes' profile and under Fast DDS's own defaults,
# PROFILE_REPEATS times each, interleaved
PROFILE_REPEATS = 5
REPORT_SAMPLES = 500


def _codec_cases():
    from geometry_msgs.msg import WrenchStamped
    from rclpy.serialization import deserialize_message, serialize_message
    from sensor_msgs.msg import JointState
    from redelta_nodes.transport import wire
    from redelta_nodes.conversions import fill_reference, make_reference

    state = JointState(name=list(NAMES), position=[0.1] * 4, velocity=[0.2] * 4,
                       effort=[0.3] * 4)
    ref = fill_reference(make_reference(), 123456789, [0.1, 0.2, -0.7], [1, 2, 3], [4, 5, 6])
    w = WrenchStamped()
    w.header.frame_id = 'base'
    cases = {
        'joint_state': (state, JointState, wire.joint_state_layout(NAMES),
                        [1, 2] + [0.1] * 4 + [0.2] * 4 + [0.3] * 4),
        'reference': (ref, type(ref), wire.reference_layout(), [0, 123456789] + [0.5] * 9),
        'wrench': (w, WrenchStamped, wire.wrench_layout(), [1, 2] + [0.5] * 6),
    }
    out = {}
    for name, (msg, msg_type, layout, values) in cases.items():
        data = serialize_message(msg)
        funcs = {
            'rclpy_serialize_us': lambda: serialize_message(msg),
            'wire_encode_us': lambda: layout.encode(values),
            'rclpy_deserialize_us': lambda: deserialize_message(data, msg_type),
            'wire_decode_us': lambda: layout.decode(data),
        }
        samples = {k: [] for k in funcs}
        for _ in range(REPEATS):               # interleaved
            for key, func in funcs.items():
                samples[key].append(timeit.timeit(func, number=NUMBER) / NUMBER * 1e6)
        figures = {k: float(np.median(v)) for k, v in samples.items()}
        figures['encode_speedup'] = figures['rclpy_serialize_us'] / figures['wire_encode_us']
        figures['decode_speedup'] = figures['rclpy_deserialize_us'] / figures['wire_decode_us']
        out[name] = figures
    return out


def _ping_pong(processes, executor, raw, env):
    """Round trip and CPU per round trip of ROUND_TRIPS JointState exchanges."""
    args = [sys.executable, str(PING_PONG), '--executor', executor, '--trips',
            str(ROUND_TRIPS)] + (['--raw'] if raw else [])
    if processes == 1:
        done = run_child(args + ['--role', 'both'], env=env, capture_output=True, text=True,
                         timeout=120)
        lines = [done.stdout]
    else:
        echo = spawn(args + ['--role', 'echo'], env=env, stdout=subprocess.PIPE,
                     stderr=subprocess.STDOUT, text=True)
        try:
            done = run_child(args + ['--role', 'ping'], env=env, capture_output=True,
                             text=True, timeout=120)
            lines = [done.stdout, echo.communicate(timeout=60)[0]]
        finally:
            if echo.poll() is None:
                echo.kill()
    figures = {}
    for line in '\n'.join(lines).splitlines():
        if '=' in line and line.startswith('figure '):
            key, value = line[len('figure '):].split('=')
            figures[key] = float(value)
    return figures


def _profiles(env, folder):
    """The two-process ping-pong (events executor, bytes) under the nodes' Fast DDS profile
    and under Fast DDS's own defaults (redelta_nodes.runtime.FASTDDS_DEFAULTS), PROFILE_REPEATS
    times each, interleaved: the median of each figure, and the profile's against the
    defaults'.
    """
    from redelta_nodes.runtime import fastdds_defaults_environment
    variants = {'profile': env, 'fastdds_defaults': fastdds_defaults_environment(env, folder)}
    runs = {name: [] for name in variants}
    for _ in range(PROFILE_REPEATS):
        for name, variant in variants.items():
            runs[name].append(_ping_pong(2, 'events', True, variant))
    out = {}
    for name, figures in runs.items():
        keys = sorted(set.intersection(*(set(f) for f in figures)))
        out[name] = {key: float(np.median([f[key] for f in figures])) for key in keys}
        out[name]['runs'] = len(figures)
    profile, default = out['profile'], out['fastdds_defaults']
    out['profile_against_defaults'] = {key: profile[key] / default[key] for key in
                                       ('round_trip_p50_us', 'round_trip_p99_us',
                                        'ping_cpu_us_per_trip', 'echo_cpu_us_per_trip')
                                       if key in profile and key in default and default[key]}
    return out


def _diagnostics_window():
    from redelta_nodes.plant_node import WINDOW
    from redelta_nodes.rolling_window import RollingWindow, warm_up
    warm_up()
    rng = np.random.default_rng(0)
    window = RollingWindow(WINDOW)
    for value in rng.exponential(1e-3, 2 * WINDOW).tolist():
        window.add(value)
    window.percentiles(50, 99)
    fresh = rng.exponential(1e-3, REPORT_SAMPLES).tolist()
    rolling, full = [], []
    for _ in range(REPEATS):
        for times, query in ((rolling, lambda: window.percentiles(50, 99)),
                             (full, lambda: np.percentile(window.values(), [50, 99]))):
            spent = 0.0
            for _ in range(20):
                for value in fresh:
                    window.add(value)
                started = time.perf_counter()
                query()
                spent += time.perf_counter() - started
            times.append(spent / 20)
    return {'window': WINDOW, 'new_samples_per_report': REPORT_SAMPLES,
            'rolling_window_us': float(np.median(rolling) * 1e6),
            'numpy_percentile_us': float(np.median(full) * 1e6),
            'ratio': float(np.median(full) / np.median(rolling))}


def run(output_dir):
    result = {'codecs': _codec_cases(), 'diagnostics_window': _diagnostics_window()}
    env = runner_environment(dict(os.environ))
    cases = {}
    for processes in (1, 2):
        for executor in ('events', 'single_threaded'):
            for raw in (True, False):
                label = (f'{"one_process" if processes == 1 else "two_processes"}_{executor}'
                         f'_{"bytes" if raw else "objects"}')
                started = time.perf_counter()
                cases[label] = _ping_pong(processes, executor, raw, env)
                cases[label]['wall_s'] = time.perf_counter() - started
    result['ping_pong'] = cases
    result['profiles'] = _profiles(env, Path(output_dir))
    result['round_trips'] = ROUND_TRIPS
    return result


if __name__ == '__main__':
    import json
    print(json.dumps(run(Path('output/bench')), indent=2))
