"""The four-process node chain: real-time factor in lockstep at 1 kHz and the state-to-command
latency (joint_states published by the plant -> the command answering it, stamped with the
state's stamp, received by the plant) in real-time mode at 1 kHz and 200 Hz.  Nodes are the
installed executables, one process each, plus the recording monitor of
redelta_bringup.chain in this process (as in the demo).  Lockstep runs the default
configuration with the demo's recording monitor and with no per-step observer at all
(REPEATS times each, interleaved: median, min, max) and, side by side, each tuning undone
alone (/clock every 10 steps with lookahead 20, /clock every step, rclpy's single-threaded
executor) plus a monitor that records only the pose and the reference, with the CPU time of
every process per simulated step."""

import tempfile
import time
from pathlib import Path

import numpy as np

from redelta_bringup.chain import RECORDED, ChainRun, chain_specs, find_config_dir
from redelta_core import load_robot
from redelta_core.trajectory import load_task, plan_task

CYCLES = 2
_CLASSIC = {'executor': 'single_threaded'}
# label -> chain_specs extra overrides
LOCKSTEP_VARIANTS = {
    'default': {},
    # the previous defaults: /clock every 10 steps, lookahead 20 (goals take effect sooner)
    'clock_10_lookahead_20': {'plant': {'clock_period_steps': 10},
                              'trajectory': {'lookahead': 20}},
    # the monitor records only platform_pose and reference (enough for the tracking error)
    'light_monitor': {'plant': {'wait_for_subscribers': 1},
                      'distributor': {'wait_for_subscribers': 1}},
    # no observer on any per-step topic (only /diagnostics): the chain alone, figures from
    # the plant's own count
    'no_monitor': {'plant': {'wait_for_subscribers': 1, 'wait_for_pose_subscribers': 0},
                   'distributor': {'wait_for_subscribers': 1}},
    'clock_every_step': {'plant': {'clock_period_steps': 1}},
    'single_threaded_executor': {node: dict(_CLASSIC) for node in
                                 ('plant', 'distributor', 'kinematics', 'trajectory')},
}
REAL_TIME_SECONDS = 4.0
RECORD = {'light_monitor': ('pose', 'reference'), 'no_monitor': ()}
# The machine is shared: these run REPEATS times each, interleaved (median, min, max).
REPEATED = ('default', 'no_monitor')
REPEATS = 3


def _num(values, key):
    try:
        return float(values[key])
    except (KeyError, ValueError):
        return None


def run(output_dir):
    config = find_config_dir()
    robot_path = config / 'robots' / '4n-3.yaml'
    task_path = config / 'tasks' / 'pick_and_place.yaml'
    robot = load_robot(robot_path)
    task = load_task(task_path)
    task.cycles = CYCLES
    plan = plan_task(robot, task)
    steps = int(np.ceil(plan.duration / 1e-3))
    logs = Path(tempfile.mkdtemp(prefix='bench_chain_'))
    result = {'robot': robot.name, 'rate_hz': 1000.0, 'cycles': CYCLES}

    # lockstep: simulated time / wall time between the first and the last recorded step.
    # The default configuration first, then each change alone, side by side in this run.
    result['lockstep'] = {}
    runs = [(label, i) for i in range(REPEATS) for label in REPEATED] + \
        [(label, 0) for label in LOCKSTEP_VARIANTS if label not in REPEATED]
    for label, repeat in runs:
        extra = LOCKSTEP_VARIANTS[label]
        specs = chain_specs(config, str(robot_path), str(task_path), CYCLES, start=plan.start,
                            max_steps=steps, extra=extra)
        lock = ChainRun(specs, robot.n, steps, logs / f'lockstep_{label}_{repeat}',
                        joint_names=robot.joint_names,
                        executor=extra.get('plant', {}).get('executor', 'events'),
                        record=RECORD.get(label, RECORDED)).run(timeout=600.0)
        plant = lock.diagnostics.get('delta/plant', {}).get('values', {})
        dist = lock.diagnostics.get('delta/distributor', {}).get('values', {})
        observed = 'pose' in RECORD.get(label, RECORDED)
        error = np.linalg.norm(lock.pose - lock.reference, axis=1) if observed else None
        figures = {
            'overrides': extra,
            'steps': steps, 'simulated_s': steps * 1e-3,
            # The plant's own count (simulated time / wall time from its first to its last
            # step) is the figure; the monitor's (first to last pose it received) also
            # contains its own lag behind the stream at the end.
            'real_time_factor': _num(plant, 'real_time_factor'),
            'wall_s_monitor': lock.wall_duration if observed else None,
            'real_time_factor_monitor': steps * 1e-3 / lock.wall_duration if observed
            else None,
            'step_wall_p50_us': _num(plant, 'step_wall_p50_us'),
            'step_wall_p99_us': _num(plant, 'step_wall_p99_us'),
            'plant_step_compute_p50_us': _num(plant, 'step_compute_p50_us'),
            'distributor_compute_p50_us': _num(dist, 'compute_time_p50_us'),
            'qp_solve_p50_us': _num(dist, 'solve_time_p50_us'),
            'qp_solve_p99_us': _num(dist, 'solve_time_p99_us'),
            'cpu_ms_per_step': {k: round(v, 4) for k, v in lock.cpu_per_step().items()},
            'max_tracking_error_mm': float(np.nanmax(error) * 1e3) if observed else None,
        }
        if label in REPEATED:
            result['lockstep'].setdefault(f'{label}_runs', []).append(figures)
        else:
            result['lockstep'][label] = figures
    for label in REPEATED:
        factors = [r['real_time_factor'] for r in result['lockstep'][f'{label}_runs']]
        result['lockstep'][f'{label}_real_time_factor'] = {
            'median': float(np.median(factors)), 'min': float(min(factors)),
            'max': float(max(factors)), 'runs': len(factors)}

    # real time: wall-clock stepping; latency measured by the plant on receipt.  1 kHz is the
    # target; 200 Hz shows the latency of the chain when it is not overloaded.
    for rate in (1000.0, 200.0):
        specs = chain_specs(config, str(robot_path), str(task_path), 100, lockstep=False,
                            rate=rate, start=plan.start)
        rt = ChainRun(specs, robot.n, int(REAL_TIME_SECONDS * rate), logs / f'realtime_{rate:g}',
                      rate=rate, lockstep=False, joint_names=robot.joint_names)
        started = time.monotonic()
        rt.run(timeout=60.0 + REAL_TIME_SECONDS)
        plant = rt.diagnostics.get('delta/plant', {}).get('values', {})
        result[f'real_time_{rate:g}hz'] = {
            'wall_s': time.monotonic() - started,
            'latency_state_to_command_p50_us': _num(plant, 'command_latency_p50_us'),
            'latency_state_to_command_p99_us': _num(plant, 'command_latency_p99_us'),
            'latency_samples': _num(plant, 'command_latency_samples'),
            'plant_steps': _num(plant, 'steps'),
            'safe_stops': _num(plant, 'safe_stop_count'),
            'workspace_stops': _num(plant, 'workspace_stops'),
            'time_slips': _num(plant, 'time_slips'),
            'real_time_factor_plant': _num(plant, 'real_time_factor'),
        }
    result['logs'] = str(logs)
    result['command'] = 'python bench/run.py --only chain --output output/bench'
    return result


if __name__ == '__main__':
    import json
    print(json.dumps(run(Path('output/bench')), indent=2))
