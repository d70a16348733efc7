"""Crash and restart in real time (redelta_bringup.chain): the distributor, then the plant,
then the trajectory killed with SIGKILL mid-motion and started again, the others running on,
in one chain run that the tests read (each node's phase of it).

- distributor: the plant's safe stop engages on its first tick after command_timeout and
  holds the platform (drift over 2 s of plant ticks, from 0.5 s of them after the kill); the
  restarted distributor resumes from the measured state: torques within the limits,
  tracking back under 0.1 mm within 0.5 s;
- plant: the distributor reports the stale state and commands nothing, and resumes when
  states come back;
- trajectory: the restarted node starts from the measured pose, no step in the reference.

Every step of the scenario waits for an event (the platform moving, a safe stop, a stale
state, poses simulated, commands, the monitor matching the restarted writer), each with a
deadline; nothing is tried twice.  50 restarts of each node at 1 kHz are
bench/bench_restart.py's (docs/robustness.md).  The figures each test measured are printed
(pytest -s) and written to figures.json in its folder.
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

pytestmark = pytest.mark.real_time

ROBOT_PATH = CONFIG / 'robots' / '4n-3.yaml'
TASK = CONFIG / 'tasks' / 'pick_and_place.yaml'
RATE = REAL_TIME_RATE
TIMEOUT = REAL_TIME_OVERRIDES['plant']['command_timeout']
# the trajectory's plan begins this long after a controller commands (its lookahead, s)
PLAN_LEAD = yaml.safe_load((CONFIG / 'nodes' / 'trajectory.yaml').read_text())[
    '/**']['ros__parameters']['lookahead'] / RATE
HOLD_WINDOW_S = 2.0     # the safe stop's hold is watched over this much of the plant's ticks
HOLD_FROM_S = 0.5       # ... from this long after the kill (the platform has braked)
COMMANDING_S = 2.0      # a restarted node's phase ends after this much of commands
PLANT_AWAY_S = 1.5      # the plant stays away this long after the distributor saw it gone
TRAJECTORY_AWAY_S = 1.0  # the trajectory stays away this long after the plant's safe stop
# the trajectory's plan waits for kinematics, the distributor, the monitor's recording reader
# and its gate (below)
OVERRIDES = {**REAL_TIME_OVERRIDES,
             'trajectory': {**REAL_TIME_OVERRIDES['trajectory'], 'wait_for_subscribers': 4}}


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
    trajectory entered on its own before (a loaded machine can answer late enough, and every
    restart holds it) is resumed, at most once a second."""
    t, p = latest_poses(run, 3)
    resume_a_fault_hold(run, run.monitor, now)
    status = run.diagnostics.get('delta/trajectory', {}).get('values', {})
    return t is not None and status.get('holding') == 'False' and \
        np.linalg.norm(p[-1] - p[0]) / max(t[-1] - t[0], 1e-9) > speed


def after(seconds, mark):
    """A condition: ``seconds`` after the scenario step ``mark``."""
    return lambda run, now, times: now - times[mark] >= seconds


def event(node, text, mark):
    """A condition: a diagnostic message of ``node`` containing ``text`` came after the
    scenario step ``mark``."""
    return lambda run, now, times: bool(events(run, node, text, times[mark]))


def plant_stopped(mark):
    """A condition: the plant's safe stop engaged after the scenario step ``mark``, as its
    statuses report it (ChainRun.stop_after: one status lost on the way hides nothing)."""
    return lambda run, now, times: run.stop_after('plant', times[mark]) is not None


def ticks_after(mark, seconds):
    """A condition: the monitor has ``seconds`` worth of the plant's ticks published after
    the scenario step ``mark`` (a pose each; a tick integrates at least one step, so they
    span at least that much simulated time, whatever a stalled machine does to the wall
    clock).  The poses since the kill are decoded as they come."""
    from geometry_msgs.msg import PoseStamped
    from rclpy.serialization import deserialize_message
    seen = {'next': None, 'count': 0}

    def condition(run, now, times):
        if seen['next'] is None:
            seen['next'] = run.poses_at_kill
        start = times[mark] + run.offset
        for data in run.raw['pose'][seen['next']:]:
            stamp = deserialize_message(data, PoseStamped).header.stamp
            seen['count'] += stamp.sec + stamp.nanosec * 1e-9 > start
        seen['next'] = len(run.raw['pose'])
        return seen['count'] >= seconds * RATE
    return condition


def kill(label):
    def action(run):
        run.expected_down.add(label)
        run.process(label).kill()
        run.poses_at_kill = len(run.raw['pose'])
        run.references_writers_at_kill = run.writers_matched('reference')
    return action


def restart(label):
    def action(run):
        run.commands_before_restart = len(run.raw['command'])
        run.process(label).restart()
        run.expected_down.discard(label)
    return action


def commanding_again(seconds):
    """A condition: ``seconds`` of commands at the plant rate came since the restart (a
    restarted node needs a moment to load its model)."""
    return lambda run, now, times: \
        len(run.raw['command']) - run.commands_before_restart > seconds * RATE


def gate(run):
    """A second reader of reference on the monitor: the trajectory's plan waits for it
    (wait_for_subscribers 4), and it comes only once the recording reader has matched the
    trajectory's writer from its own side, so the recording misses no reference of the plan
    (discovery is not symmetric: a writer may count a reader that does not take its samples
    yet)."""
    from trajectory_msgs.msg import MultiDOFJointTrajectory
    from redelta_nodes import qos
    run.gate = run.monitor.create_subscription(MultiDOFJointTrajectory, 'reference',
                                               lambda _: None, qos.RECORDER, raw=True)


def ungate(run):
    run.monitor.destroy_subscription(run.gate)


def reference_writer_matched():
    """A condition: the recording reader of reference has matched the trajectory's writer
    (before the first start), or its restarted one: the killed one counts until its lease
    ends, so either the count went above that at the kill, or it fell to 0 and rose again."""
    seen = {'none': False}

    def condition(run, now, times):
        count = run.writers_matched('reference')
        seen['none'] |= count == 0
        at_kill = getattr(run, 'references_writers_at_kill', 0)
        return count > at_kill or (seen['none'] and count > 0)
    return condition


def kill_trajectory(run):
    ungate(run)
    kill('trajectory')(run)


def run_scenario(folder, steps, seconds):
    """The chain in real time at RATE, the scenario ``steps`` played meanwhile, for at most
    ``seconds`` of wall time after its first pose (the run ends with the scenario)."""
    from redelta_bringup.chain import ChainRun, chain_specs
    robot = load_robot(ROBOT_PATH)
    specs = chain_specs(CONFIG, str(ROBOT_PATH), str(TASK), cycles=40, lockstep=False,
                        rate=RATE, extra=OVERRIDES)
    scenario = Scenario(steps)
    run = ChainRun(specs, robot.n, int(seconds * RATE), folder / 'logs', rate=RATE,
                   lockstep=False, on_node=scenario, joint_names=robot.joint_names)
    run.offset = time.time() - time.monotonic()     # steady time -> system-clock stamps
    run.run(timeout=seconds + 90.0)
    assert scenario.done, f'the scenario stopped at step {scenario.index}'
    run.robot, run.times = robot, dict(scenario.times)
    return run


@pytest.fixture(scope='module')
def restarts(tmp_path_factory):
    """The chain with the distributor, the plant and the trajectory killed and restarted in
    turn, each once the platform moves again; (run, {node: (system-clock s of its kill, of
    its restart, of COMMANDING_S of commands after the restart)})."""
    folder = tmp_path_factory.mktemp('restarts')
    run = run_scenario(folder, [
        ('gated', reference_writer_matched(), gate),
        ('moving_1', moving, kill('distributor')),
        ('held', ticks_after('moving_1', HOLD_FROM_S + HOLD_WINDOW_S), restart('distributor')),
        ('distributor_back', commanding_again(COMMANDING_S), None),
        ('moving_2', moving, kill('plant')),
        ('plant_missed', event('distributor', 'no joint_states for more than', 'moving_2'),
         None),
        ('plant_away', after(PLANT_AWAY_S, 'plant_missed'), restart('plant')),
        ('plant_back', commanding_again(COMMANDING_S), None),
        ('moving_3', moving, kill_trajectory),
        ('stopped', plant_stopped('moving_3'), None),
        ('trajectory_away', after(TRAJECTORY_AWAY_S, 'stopped'), restart('trajectory')),
        ('regated', reference_writer_matched(), gate),
        ('trajectory_back', commanding_again(COMMANDING_S), None),
    ], seconds=240.0)
    times = {key: value + run.offset for key, value in run.times.items()}
    phases = {'distributor': (times['moving_1'], times['held'], times['distributor_back']),
              'plant': (times['moving_2'], times['plant_away'], times['plant_back']),
              'trajectory': (times['moving_3'], times['trajectory_away'],
                             times['trajectory_back'])}
    return run, phases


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


def report(folder, figures):
    print(json.dumps(figures, indent=2))
    (folder / 'figures.json').write_text(json.dumps(figures, indent=2))


def check_limits(run, start, end, kind='command'):
    stamps, efforts = latest_series(run, kind)
    efforts = efforts[(stamps >= start) & (stamps < end)]
    assert efforts.shape[0] > 100 and np.all(np.isfinite(efforts))
    assert np.all(np.abs(efforts) <= run.robot.torque_max + 1e-9), np.max(np.abs(efforts))


def test_distributor_killed_and_restarted(restarts, tmp_path):
    run, phases = restarts
    killed, restarted, end = phases['distributor']
    # the plant's safe stop: its first tick after the newest command aged past the timeout
    values = run.stop_after('plant', killed - run.offset)
    assert values is not None, 'no safe stop after the distributor was killed'
    ticks, age = int(values['last_safe_stop_ticks']), float(values['last_safe_stop_age_ms'])
    assert ticks == 1, values
    # it brakes, then holds: drift over 2 s of the plant's ticks from 0.5 s of them after the
    # kill, counted in ticks (each integrates at least one step): a stalled plant, whose
    # stamps jump ahead of its simulation when it slips, only delays the restart
    pose_t, pose = latest_series(run, 'pose')
    after = np.flatnonzero((pose_t > killed) & (pose_t < restarted))
    assert after.size >= (HOLD_FROM_S + HOLD_WINDOW_S) * RATE, after.size
    hold = after[int(HOLD_FROM_S * RATE):]
    drift = float(np.max(np.linalg.norm(pose[hold] - pose[hold][0], axis=1)))
    at_kill = pose[after[0]]
    braking = float(np.linalg.norm(pose[hold][0] - at_kill))
    assert drift < 1e-3, drift
    # the restarted distributor: torques within the limits, tracking back under 0.1 mm
    check_limits(run, restarted, end)
    commands_t, _ = latest_series(run, 'command')
    first = commands_t[commands_t > restarted][0]
    t, error = tracking_error(run)
    late = (t > first + 0.5) & (t < end)
    assert late.sum() > 0.5 * RATE, late.sum()
    worst_late = float(np.max(error[late]))
    assert worst_late < 1e-4, worst_late
    report(tmp_path, {'safe_stop_ticks_after_fresh': ticks, 'safe_stop_age_ms': age,
                      'command_timeout_ms': TIMEOUT * 1e3, 'period_ms': 1e3 / RATE,
                      'braking_distance_mm': braking * 1e3, 'drift_over_2s_mm': drift * 1e3,
                      'first_command_after_restart_s': float(first - restarted),
                      'max_tracking_error_from_0.5s_mm': worst_late * 1e3})


def test_plant_killed_and_restarted(restarts, tmp_path):
    run, phases = restarts
    killed, restarted, end = phases['plant']
    assert events(run, 'distributor', 'no joint_states for more than', killed - run.offset)
    commands_t, _ = latest_series(run, 'command')
    # nothing commanded while the plant was away (the commands answer states, and none came)
    gap = (commands_t > killed + 0.1) & (commands_t < restarted)
    assert not gap.any(), commands_t[gap][:5]
    resumed = commands_t[(commands_t > restarted) & (commands_t < end)]
    assert resumed.size > RATE, resumed.size            # it commands again, at the rate
    check_limits(run, restarted, end)
    stale = [entry['values'].get('state_stale') for name, entry in run.diagnostic_history
             if name == 'delta/distributor' and restarted - run.offset < entry['wall']
             < end - run.offset]
    assert stale and stale[-1] == 'False', stale     # its newest report: states come again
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


def test_trajectory_killed_and_restarted(restarts, tmp_path):
    run, phases = restarts
    _, restarted, end = phases['trajectory']
    ref_t, ref = latest_series(run, 'reference')
    new = ref_t > restarted
    assert new.sum() > RATE, new.sum()
    started_at, waited_t, hold_t = restarted_start(run.log_dir / 'trajectory.log')
    # the recording begins with the restarted node's references at its start pose: those
    # stamped before its plan begins, a lead after its wait for a controller ended (the plan
    # waited for the recording reader: the gate)
    assert ref_t[new][0] < waited_t + PLAN_LEAD, (ref_t[new][0], waited_t)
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
    report(tmp_path, {'first_reference_to_logged_start_mm': step * 1e3,
                      'first_reference_after_restart_s': float(first_t - restarted),
                      'first_reference_to_platform_pose_mm': platform * 1e3,
                      'max_reference_speed_after_restart_m_s': float(np.max(jumps, initial=0.0)),
                      'smooth_span_s': float(ref_t[smooth][-1] - first_t) if smooth.any() else 0.0,
                      'hold_after_restart': bool(hold_t < float('inf'))})
    assert step < 1e-6, step
    assert jumps.size > RATE // 5, jumps.size            # at least 0.2 s of them
    assert np.max(jumps) < 2.5, np.max(jumps)            # the task's 2 m/s limit
    check_limits(run, restarted, end)
