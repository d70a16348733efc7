"""Crash and restart in real time (redelta_bringup.chain): a node killed with SIGKILL mid-motion
and started again, the others running on.

- distributor: the plant's safe stop engages on its first tick after command_timeout and
  holds the platform (drift over 2 s); the restarted distributor resumes from the measured
  state: torques within the limits, tracking back under 0.1 mm within 0.5 s;
- plant: the distributor reports the stale state and commands nothing, and resumes when
  states come back;
- trajectory: the restarted node starts from the measured pose, no step in the reference.

The figures each test measured are printed (pytest -s) and written to figures.json in its
folder.
"""

import json
import time

import numpy as np
import pytest
import yaml
from conftest import CONFIG
from ros_support import (REAL_TIME_OVERRIDES, REAL_TIME_RATE, latest_series,
                         resume_a_fault_hold)

from redelta_core import load_robot

ROBOT_PATH = CONFIG / 'robots' / '4n-3.yaml'
TASK = CONFIG / 'tasks' / 'pick_and_place.yaml'
RATE = REAL_TIME_RATE
TIMEOUT = REAL_TIME_OVERRIDES['plant']['command_timeout']
# the trajectory's plan begins this long after a controller commands (its lookahead, s)
PLAN_LEAD = yaml.safe_load((CONFIG / 'nodes' / 'trajectory.yaml').read_text())[
    '/**']['ros__parameters']['lookahead'] / RATE


class Scenario:
    """ChainRun hook that runs ``steps`` [(name, condition(run, now, times) -> bool,
    action(run))] one after the other, each condition polled until true (then its action
    runs), with the steady time of each step in ``times``; a step that waits longer than
    ``patience`` s fails the test."""

    def __init__(self, steps, patience=60.0):
        self.steps = list(steps)
        self.patience = patience
        self.times = {}
        self.index = 0
        self.since = None

    def __call__(self, run, node):
        now = time.monotonic()
        run.monitor = node
        if self.index >= len(self.steps):
            return
        if self.since is None:
            self.since = now
        name, condition, action = self.steps[self.index]
        if condition(run, now, self.times):
            self.times[name] = now
            if action is not None:
                action(run)
            self.index += 1
            self.since = now
            run.stop_requested = self.done
        elif now - self.since > self.patience:
            status = {node: (entry.get('message'), entry.get('values'))
                      for node, entry in run.diagnostics.items()}
            resumes = [f.result().message if f.done() else 'no answer'
                       for f in getattr(run, 'resume_calls', [])]
            raise TimeoutError(f'scenario step {name!r} not reached in {self.patience} s; '
                               f'resume calls answered {resumes}; the nodes report {status}')

    @property
    def done(self):
        return self.index >= len(self.steps)


def latest_poses(run, count):
    """The newest ``count`` genuine poses as (stamps s, positions (k, 3)), decoded now."""
    from geometry_msgs.msg import PoseStamped
    from rclpy.serialization import deserialize_message
    out = []
    for data in run.raw['pose'][-count:]:
        msg = deserialize_message(data, PoseStamped)
        p = msg.pose.position
        out.append((msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9, (p.x, p.y, p.z)))
    if len(out) < 2:
        return None, None
    return np.array([t for t, _ in out]), np.array([p for _, p in out])


def moving(run, now, times, speed=0.2):
    """A condition: the platform moves faster than ``speed`` m/s on the task.  A hold the
    trajectory entered on its own before (a loaded machine can answer late enough) is
    resumed, at most once a second."""
    t, p = latest_poses(run, 3)
    resume_a_fault_hold(run, run.monitor, now)
    status = run.diagnostics.get('delta/trajectory', {}).get('values', {})
    return t is not None and status.get('holding') == 'False' and \
        np.linalg.norm(p[-1] - p[0]) / max(t[-1] - t[0], 1e-9) > speed


def after(seconds, mark):
    """A condition: ``seconds`` after the scenario step ``mark``."""
    return lambda run, now, times: now - times[mark] >= seconds


def run_scenario(tmp_path, steps, seconds):
    """The chain in real time at RATE, the scenario ``steps`` played meanwhile, for at most
    ``seconds`` of wall time after its first pose (the run ends with the scenario)."""
    from redelta_bringup.chain import ChainRun, chain_specs
    robot = load_robot(ROBOT_PATH)
    specs = chain_specs(CONFIG, str(ROBOT_PATH), str(TASK), cycles=20, lockstep=False,
                        rate=RATE, extra=REAL_TIME_OVERRIDES)
    scenario = Scenario(steps)
    run = ChainRun(specs, robot.n, int(seconds * RATE), tmp_path / 'logs', rate=RATE,
                   lockstep=False, on_node=scenario, joint_names=robot.joint_names)
    run.run(timeout=seconds + 90.0)
    assert scenario.done, f'the scenario stopped at step {scenario.index}'
    run.robot, run.times = robot, dict(scenario.times)
    run.offset = time.time() - time.monotonic()     # steady time -> system-clock stamps
    return run


def kill(label):
    def action(run):
        run.expected_down.add(label)
        run.process(label).kill()
    return action


def restart(label):
    def action(run):
        run.commands_before_restart = len(run.raw['command'])
        run.process(label).restart()
        run.expected_down.discard(label)
    return action


def kill_and_restart(tmp_path, label, down_for):
    """The chain with node ``label`` killed once the platform moves and restarted
    ``down_for`` s later, run until 2 s of commands came after the restart: (run, system-clock
    s of the kill, of the restart)."""
    run = run_scenario(tmp_path, [
        ('moving', moving, kill(label)),
        ('restart', after(down_for, 'moving'), restart(label)),
        ('end', commanding_again(2.0), None),
    ], seconds=30.0)
    return run, run.times['moving'] + run.offset, run.times['restart'] + run.offset


def commanding_again(seconds):
    """A condition: ``seconds`` of commands at the plant rate came since the restart (a
    restarted node needs a moment to load its model)."""
    return lambda run, now, times: \
        len(run.raw['command']) - run.commands_before_restart > seconds * RATE


def tracking_error(run):
    """(pose stamps s, |pose - reference at the pose's stamp| m)."""
    pose_t, pose = latest_series(run, 'pose')
    ref_t, ref = latest_series(run, 'reference')
    inside = (pose_t >= ref_t[0]) & (pose_t <= ref_t[-1])
    pose_t, pose = pose_t[inside], pose[inside]
    expected = np.stack([np.interp(pose_t, ref_t, ref[:, i]) for i in range(3)], axis=1)
    return pose_t, np.linalg.norm(pose - expected, axis=1)


def events(run, node, text, since):
    """Diagnostic messages of ``node`` containing ``text`` that arrived after ``since``."""
    return [entry for name, entry in run.diagnostic_history
            if name == f'delta/{node}' and text in entry['message'] and entry['wall'] >= since]


def report(tmp_path, figures):
    print(json.dumps(figures, indent=2))
    (tmp_path / 'figures.json').write_text(json.dumps(figures, indent=2))


def check_limits(run, kind='command'):
    _, efforts = latest_series(run, kind)
    assert efforts.shape[0] > 100 and np.all(np.isfinite(efforts))
    assert np.all(np.abs(efforts) <= run.robot.torque_max + 1e-9), np.max(np.abs(efforts))


def test_distributor_killed_and_restarted(tmp_path):
    # The hold is watched over the 2 s from 0.5 s after the kill.  A machine that stalls the
    # plant's process for seconds then (3 s once in CI: "601 steps due at once", the
    # simulation slipping behind the wall clock) leaves no poses stamped in that window, and
    # a hold nobody simulated cannot be checked, so such a run is repeated (at most 3 times).
    for attempt in range(3):
        folder = tmp_path / f'attempt{attempt}'
        folder.mkdir()
        run, killed, restarted = kill_and_restart(folder, 'distributor', 2.6)
        pose_t, pose = latest_series(run, 'pose')
        hold = (pose_t > killed + 0.5) & (pose_t < killed + 2.5)
        if hold.sum() > 1.5 * RATE:
            break
        print(f'attempt {attempt}: {hold.sum()} poses in the 2 s hold window (the plant '
              'stalled); again')
    else:
        pytest.fail('the plant stalled through the hold window 3 times')
    # the plant's safe stop: its first tick after the newest command aged past the timeout
    stops = events(run, 'plant', 'safe stop: newest command', run.times['moving'])
    assert stops, 'no safe stop after the distributor was killed'
    values = stops[0]['values']
    ticks, age = int(values['last_safe_stop_ticks']), float(values['last_safe_stop_age_ms'])
    assert ticks == 1, values
    # it brakes, then holds: drift over the 2 s after braking (0.5 s after the kill)
    drift = float(np.max(np.linalg.norm(pose[hold] - pose[hold][0], axis=1)))
    at_kill = pose[np.searchsorted(pose_t, killed)]
    braking = float(np.linalg.norm(pose[hold][0] - at_kill))
    assert drift < 1e-3, drift
    # the restarted distributor: torques within the limits, tracking back under 0.1 mm
    check_limits(run)
    commands_t, _ = latest_series(run, 'command')
    first = commands_t[commands_t > restarted][0]
    t, error = tracking_error(run)
    late = t > first + 0.5
    assert late.sum() > 0.5 * RATE, late.sum()
    worst_late = float(np.max(error[late]))
    assert worst_late < 1e-4, worst_late
    report(tmp_path, {'safe_stop_ticks_after_fresh': ticks, 'safe_stop_age_ms': age,
                      'command_timeout_ms': TIMEOUT * 1e3, 'period_ms': 1e3 / RATE,
                      'braking_distance_mm': braking * 1e3, 'drift_over_2s_mm': drift * 1e3,
                      'first_command_after_restart_s': float(first - restarted),
                      'max_tracking_error_from_0.5s_mm': worst_late * 1e3})


def test_plant_killed_and_restarted(tmp_path):
    run, killed, restarted = kill_and_restart(tmp_path, 'plant', 1.5)
    assert events(run, 'distributor', 'no joint_states for more than', run.times['moving'])
    commands_t, _ = latest_series(run, 'command')
    # nothing commanded while the plant was away (the commands answer states, and none came)
    gap = (commands_t > killed + 0.1) & (commands_t < restarted)
    assert not gap.any(), commands_t[gap][:5]
    resumed = commands_t[commands_t > restarted]
    assert resumed.size > RATE, resumed.size            # it commands again, at the rate
    check_limits(run)
    status = run.diagnostics['delta/distributor']['values']
    assert status['state_stale'] == 'False', status
    report(tmp_path, {'first_command_after_plant_restart_s': float(resumed[0] - restarted),
                      'commands_after_restart': int(resumed.size)})


def restarted_start(log_path):
    """(the pose the restarted trajectory logged it started from (3,) m, the system-clock
    stamp of the end of its wait for a controller, of its first hold for a fault after that
    or inf) from its log."""
    import re
    text = log_path.read_text()
    start = text.rindex('starting from the measured pose')
    pose = np.array(json.loads(re.search(r'\[[^\]]*\]', text[start:]).group(0)))
    stamps = {'waited': float('inf'), 'hold': float('inf')}
    for line in text[start:].splitlines():
        stamp = re.search(r'\[(\d+\.\d+)\]', line)
        if 'hold ended: a controller commands' in line and stamps['waited'] == float('inf'):
            stamps['waited'] = float(stamp.group(1))
        if 'holding at the measured pose' in line and 'waiting for a controller' not in line:
            stamps['hold'] = float(stamp.group(1))
            break
    return pose, stamps['waited'], stamps['hold']


def test_trajectory_killed_and_restarted(tmp_path):
    # The recording must begin with the restarted node's references at its start pose: those
    # stamped before its plan begins, a lead after its wait for a controller ended.  A loaded
    # machine can delay the recorder's discovery of the new publisher by seconds, and what it
    # missed cannot be checked, so such a run is repeated (at most 3 times).
    for attempt in range(3):
        folder = tmp_path / f'attempt{attempt}'
        folder.mkdir()
        run, _, restarted = kill_and_restart(folder, 'trajectory', 1.0)
        ref_t, ref = latest_series(run, 'reference')
        new = ref_t > restarted
        assert new.sum() > RATE, new.sum()
        started_at, waited_t, hold_t = restarted_start(folder / 'logs' / 'trajectory.log')
        if ref_t[new][0] < waited_t + PLAN_LEAD:
            break
        print(f'attempt {attempt}: the recording begins {ref_t[new][0] - waited_t:.3f} s '
              'after the restarted node\'s wait for a controller ended; again')
    else:
        pytest.fail('the recorder missed the restarted node\'s first references 3 times')
    first_t, first = ref_t[new][0], ref[new][0]
    # the first reference is the pose the node measured when it started (logged to 1 um) ...
    step = float(np.linalg.norm(first - started_at))
    # ... which is where the platform was (it stands in the plant's safe stop meanwhile)
    pose_t, pose = latest_series(run, 'pose')
    platform = float(np.linalg.norm(first - pose[np.searchsorted(pose_t, first_t) - 1]))
    # and the references go on smoothly until a hold for a fault (a loaded machine can cause
    # one; the reference then moves to the measured pose at once, by design)
    smooth = new & (ref_t < hold_t)
    jumps = np.linalg.norm(np.diff(ref[smooth], axis=0), axis=1) / np.maximum(
        np.diff(ref_t[smooth]), 1e-9)
    np.savez(folder / 'series.npz', ref_t=ref_t, ref=ref, pose_t=pose_t, pose=pose,
             restarted=restarted, started_at=started_at, hold_t=hold_t)
    report(folder, {'first_reference_to_logged_start_mm': step * 1e3,
                    'first_reference_after_restart_s': float(first_t - restarted),
                    'first_reference_to_platform_pose_mm': platform * 1e3,
                    'max_reference_speed_after_restart_m_s': float(np.max(jumps, initial=0.0)),
                    'smooth_span_s': float(ref_t[smooth][-1] - first_t) if smooth.any() else 0.0,
                    'hold_after_restart': bool(hold_t < float('inf'))})
    assert step < 1e-6, step
    assert jumps.size > RATE // 5, jumps.size            # at least 0.2 s of them
    assert np.max(jumps) < 2.5, np.max(jumps)            # the task's 2 m/s limit
    check_limits(run)
