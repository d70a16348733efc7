"""Crash and restart in real time at 1 kHz: each of the four nodes killed with SIGKILL and
started again CYCLES times in a row while the others run on, in the default layout
(DEFAULT_LAYOUT, where a node dies with the node that shares its process) and in one process
per node (``by_layout``; the per-node figures sum both).  Per node: the cycles, how many
recovered (the first command after the restart, then the trajectory playing its task again,
resumed through its ``resume`` service where it held, with commands for FLOW_FRACTION of the
periods of FLOW_S, within RECOVERY_DEADLINE_S of the restart), how many had the plant's safe
stop on its first tick after the newest command aged past ``command_timeout`` (killed with
the plant: the trajectory's hold on its first tick after the newest joint_states aged past
``state_timeout``, which stands for it; read from the stop's time and ticks the node reports
in its statuses), the time from the restart to the first command stamped after it (p50, max)
and the age of the newest input when the stop engaged.  The same
cycles of the default layout under Fast DDS's own defaults instead of the nodes' profile
(redelta_nodes/fastdds_profile.xml) are the baseline (``baseline_fastdds_defaults``); then
the middleware alone (``probe``): a bare 1 kHz writer and a reader killed and restarted
PROBE_CYCLES times, under each and under the profile with its user data in shared memory
(``shared_memory``, the profile less its locators).

``REDELTA_RESTART_CYCLES`` sets CYCLES (default 50), ``REDELTA_RESTART_PROBE_CYCLES``
PROBE_CYCLES (50).  ``checks`` says whether every cycle with the profile recovered with its
stop within one step; a failed cycle is counted, never retried.
"""

import os
import tempfile
import time
from collections import deque
from pathlib import Path

import numpy as np

from redelta_bringup.chain import (DEFAULT_LAYOUT, NODES, STOP_KEYS, ChainRun, chain_specs,
                                   find_config_dir)
from redelta_core import load_robot

CYCLES = int(os.environ.get('REDELTA_RESTART_CYCLES', '50'))
PROBE_CYCLES = int(os.environ.get('REDELTA_RESTART_PROBE_CYCLES', '50'))
PROBE_SEED = 1
PROBE_MAX_PAUSE_S = 4.0         # a killed reader stays down up to this long
PROBE_MAX_ALIVE_S = 4.0         # ... and a restarted one runs up to this long once it has data
PROBE_MATCH_DEADLINE_S = 30.0   # for a restarted reader to match the writer
PROBE_DATA_DEADLINE_S = 5.0     # for its first sample once matched (1 kHz: 5000 samples)
LAYOUTS = (DEFAULT_LAYOUT, 'processes')
RATE = 1000.0
FLOW_S = 0.5                # commands at the plant rate for this long: running
# ... at least this fraction of the periods: the chain runs again (a loaded 2-core machine
# leaves some states of a 1 kHz loop unanswered; a restarted node that gets nothing, none)
FLOW_FRACTION = 0.5
STOP_DEADLINE_S = 2.0       # the safe stop (or hold) event must come within this of the kill
RECOVERY_DEADLINE_S = 30.0  # the chain must run again within this of the restart
START_DEADLINE_S = 60.0     # the chain's first start
RESUME_PERIOD_S = 1.0       # the resume service is called at most this often
NS = 1_000_000_000


def _stamp_ns(data):
    """The header stamp (ns) of a serialized JointState, or None if it is no valid CDR."""
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState
    try:
        stamp = deserialize_message(data, JointState).header.stamp
    except Exception:       # rclpy raises its own error types for bytes that are no CDR
        return None
    return stamp.sec * NS + stamp.nanosec


class Restarts:
    """ChainRun hook: kills the process of ``node`` and restarts it ``cycles`` times, each
    time once the chain runs (commands at the rate for FLOW_S, the trajectory playing), and
    measures each cycle (``results``).  The recorded commands are taken and dropped as they
    come, so a long run keeps no backlog.
    """

    def __init__(self, node, cycles, rate):
        self.node, self.cycles, self.rate = node, cycles, rate
        self.results = []
        self.repairs = 0
        self.phase = 'start'
        self.since = time.monotonic()
        self.arrivals = deque()         # steady time of each command of the last FLOW_S
        self.newest_stamp = 0
        self.first_after = None         # the stamp of the first command after the restart
        self.cycle = None
        self.resumed_at = 0.0
        self.resume_client = None
        self.resume_calls = 0

    # ------------------------------------------------------------------ observations
    def _take_commands(self, run, now):
        samples = run.raw['command']
        for data in samples:
            stamp = _stamp_ns(data)
            if stamp is None:
                continue
            self.arrivals.append(now)
            self.newest_stamp = max(self.newest_stamp, stamp)
            restart = None if self.cycle is None else self.cycle.get('restart_ns')
            if restart is not None and self.first_after is None and stamp > restart:
                self.first_after = stamp
        samples.clear()
        while self.arrivals and self.arrivals[0] < now - FLOW_S:
            self.arrivals.popleft()

    def _flowing(self):
        return len(self.arrivals) >= FLOW_FRACTION * FLOW_S * self.rate

    def _status(self, run, node, since):
        """The newest status of ``node`` that came after steady time ``since``, or None."""
        entry = run.diagnostics.get(f'{run.namespace}/{node}')
        return entry if entry is not None and entry['wall'] > since else None

    def _playing(self, run, monitor, since, now):
        """Whether the trajectory reports (after ``since``) that it plays its task; resumes
        a hold for a fault through the service, at most once every RESUME_PERIOD_S.
        """
        status = self._status(run, 'trajectory', since)
        if status is None:
            return False
        values = status['values']
        if values.get('started') != 'True':
            return False
        if values.get('holding') != 'True':
            return True
        if 'controller' not in values.get('hold_reason', '') and \
                now - self.resumed_at > RESUME_PERIOD_S:
            from std_srvs.srv import Trigger
            if self.resume_client is None:
                self.resume_client = monitor.create_client(Trigger, f'/{run.namespace}/resume')
            if self.resume_client.service_is_ready():
                self.resume_client.call_async(Trigger.Request())
                self.resume_calls += 1
                self.resumed_at = now
        return False

    # ------------------------------------------------------------------ the cycles
    def __call__(self, run, monitor):
        now = time.monotonic()
        self._take_commands(run, now)
        getattr(self, f'_{self.phase}')(run, monitor, now)

    def _label(self, run):
        for label, members in run.process_groups():
            if any(spec.executable == self.node for spec in members):
                return label
        raise KeyError(self.node)

    def _start(self, run, monitor, now):
        if self._flowing() and self._playing(run, monitor, self.since, now):
            self._enter('running', now)
        elif now - self.since > START_DEADLINE_S:
            raise TimeoutError(f'the chain did not run within {START_DEADLINE_S} s of its '
                               f'start (commands over the last {FLOW_S} s: '
                               f'{len(self.arrivals)}); the nodes report {_statuses(run)}')

    def _running(self, run, monitor, now):
        """Kill once the chain has run for FLOW_S since the last recovery, with commands
        coming and the trajectory playing by a status of that span (a hold it entered on its
        own meanwhile, a loaded machine answering late, is resumed first: a kill while it
        holds would cause no hold of its own).
        """
        if now - self.since < FLOW_S:
            return
        if len(self.results) >= self.cycles:
            run.stop_requested = True
            return
        if not (self._flowing() and self._playing(run, monitor, self.since, now)):
            if now - self.since > RECOVERY_DEADLINE_S:
                raise TimeoutError(f'the chain stopped running between two cycles; the nodes '
                                   f'report {_statuses(run)}')
            return
        label = self._label(run)
        trajectory = self._status(run, 'trajectory', 0.0)['values']
        self.cycle = {'process': label, 'kill': now,
                      'moving': trajectory.get('finished') == 'False',
                      'plant_survives': 'plant' not in label.split('+')}
        run.expected_down.add(label)
        run.process(label).kill()
        self._enter('stopping', now)

    def _stopping(self, run, monitor, now):
        """Wait for the safe stop (or the trajectory's hold) the kill must cause, as the
        node reports it in any status after it (ChainRun.stop_after), then restart the
        process.
        """
        cycle = self.cycle
        node = 'plant' if cycle['plant_survives'] else 'trajectory'
        stop = run.stop_after(node, cycle['kill'])
        if stop is None and now - cycle['kill'] < STOP_DEADLINE_S:
            return
        cycle['stop'] = stop is not None
        if stop is not None:
            prefix = STOP_KEYS[node]
            ticks, age = stop.get(f'{prefix}_ticks'), stop.get(f'{prefix}_age_ms')
            cycle['stop_ticks'] = int(ticks) if ticks is not None else None
            cycle['stop_age_ms'] = float(age) if age is not None else None
            cycle['stop_after_kill_ms'] = (float(stop[f'{prefix}_steady_s'])
                                           - cycle['kill']) * 1e3
        self._restart(run, now)

    def _restart(self, run, now):
        label = self.cycle['process']
        self.cycle['restart'] = now
        self.cycle['restart_ns'] = time.time_ns()
        self.first_after = None
        run.process(label).restart()
        run.expected_down.discard(label)
        self._enter('restarting', now)

    def _restarting(self, run, monitor, now):
        cycle = self.cycle
        if self.first_after is not None and 'first_command_ms' not in cycle:
            cycle['first_command_ms'] = (self.first_after - cycle['restart_ns']) / 1e6
        playing = 'first_command_ms' in cycle and \
            self._playing(run, monitor, max(cycle['restart'], self.resumed_at), now)
        flowing = 'first_command_ms' in cycle and self._flowing()
        for name, reached in (('playing_ms', playing), ('flowing_ms', flowing)):
            if reached and name not in cycle:
                cycle[name] = (now - cycle['restart']) * 1e3
        if playing and flowing:
            if 'recovered' not in cycle:
                cycle['recovered'] = True
                cycle['recovered_ms'] = (now - cycle['restart']) * 1e3
            self._finish(now)
        elif now - cycle['restart'] > RECOVERY_DEADLINE_S:
            cycle['recovered'] = False
            cycle['flow_at_deadline'] = len(self.arrivals) / (FLOW_S * self.rate)
            cycle.setdefault('statuses', []).append(_statuses(run))
            if cycle.get('repaired'):
                self._finish(now)
                raise TimeoutError(f'{cycle["process"]} did not recover, twice; the nodes '
                                   f'report {_statuses(run)}')
            # counted as not recovered; the process is killed and started once more so that
            # the next cycles can run
            cycle['repaired'] = True
            self.repairs += 1
            run.expected_down.add(cycle['process'])
            run.process(cycle['process']).kill()
            restart_ns = cycle['restart_ns']
            self._restart(run, now)
            cycle['restart_ns'] = restart_ns

    def _finish(self, now):
        cycle = self.cycle
        self.results.append({key: value for key, value in cycle.items()
                             if key not in ('kill', 'restart', 'restart_ns')})
        self.cycle = None
        self._enter('running', now)

    def _enter(self, phase, now):
        self.phase, self.since = phase, now


def _statuses(run):
    """The newest diagnostic message of every node, for an error."""
    return {name: entry['message'] for name, entry in run.diagnostics.items()}


def _percentile(values, q):
    values = [v for v in values if v is not None]
    return float(np.percentile(values, q)) if values else None


def summarise(results):
    """The figures of a list of cycle results (the pinned keys first)."""
    first = [r.get('first_command_ms') for r in results]
    ages = [r.get('stop_age_ms') for r in results]
    return {
        'cycles': len(results),
        'recovered': sum(1 for r in results if r.get('recovered')),
        'safe_stop_within_one_step': sum(1 for r in results if r.get('stop_ticks') == 1),
        'restart_to_first_command_p50_ms': _percentile(first, 50),
        'restart_to_first_command_max_ms': _percentile(first, 100),
        'restart_to_recovered_p50_ms': _percentile([r.get('recovered_ms') for r in results], 50),
        'restart_to_recovered_max_ms': _percentile([r.get('recovered_ms') for r in results],
                                                   100),
        'stop_age_p50_ms': _percentile(ages, 50),
        'stop_age_max_ms': _percentile(ages, 100),
        'moving_at_kill': sum(1 for r in results if r.get('moving')),
    }


def cycle_node(config, robot, node, layout, logs, env=None):
    """CYCLES kill/restart cycles of ``node`` in a real-time chain of ``layout`` (``env``: of
    its processes, default this one's)."""
    robot_path = config / 'robots' / f'{robot.name}.yaml'
    task_path = config / 'tasks' / 'pick_and_place.yaml'
    # a kill interrupts the motion and its holds stop the plan's clock: two cycles of the
    # task per kill are more than the run plays
    specs = chain_specs(config, str(robot_path), str(task_path), cycles=2 * CYCLES + 10,
                        lockstep=False, rate=RATE,
                        extra={'trajectory': {'wait_for_subscribers': 2}})
    hook = Restarts(node, CYCLES, RATE)
    # steps: the hook ends the run; no recorded array is indexed by step in real time
    run = ChainRun(specs, robot.n, 1, logs, rate=RATE, lockstep=False, on_node=hook,
                   joint_names=robot.joint_names, record=('command',), layout=layout,
                   env=env)
    started = time.monotonic()
    error = None
    try:
        run.run(timeout=START_DEADLINE_S + CYCLES * (RECOVERY_DEADLINE_S + 10.0),
                settle_diagnostics=False)
    except (RuntimeError, TimeoutError) as exc:
        error = str(exc)[:2000]
    figures = summarise(hook.results)
    codes = getattr(run, 'exit_codes', {})
    figures.update({'process': hook._label(run), 'repairs': hook.repairs,
                    'resume_calls': hook.resume_calls,
                    'wall_s': time.monotonic() - started,
                    'exit_codes': ', '.join(f'{label} {code}' for label, code in codes.items()),
                    'error': error})
    return figures, hook.results


class ProbeReader:
    """A probe reader process (bench/restart_probe.py --role reader) and the events it
    printed so far ({'matched' or 'got': its time.monotonic()}).
    """

    def __init__(self, command, env):
        import subprocess
        from redelta_bringup.processes import spawn
        self.process = spawn(command, env=env, stdout=subprocess.PIPE)
        self.events = {}
        self._rest = b''

    def wait(self, what, deadline):
        """Read its output until ``what`` came, it ended or steady time ``deadline``; whether
        ``what`` came.  The pipe is read as it comes (os.read): a buffered readline could keep
        a line that came with the one before from select().
        """
        import select
        pipe = self.process.stdout
        while what not in self.events and time.monotonic() < deadline:
            ready, _, _ = select.select([pipe], [], [], deadline - time.monotonic())
            chunk = os.read(pipe.fileno(), 4096) if ready else b''
            if not chunk:
                break
            *lines, self._rest = (self._rest + chunk).split(b'\n')
            for line in lines:
                words = line.decode(errors='replace').split()
                if len(words) == 2 and words[0] in ('matched', 'got'):  # not a DDS log line
                    self.events[words[0]] = float(words[1])
        return what in self.events

    def kill(self):
        self.process.kill()
        self.process.communicate()


def probe(variants, cycles, logs):
    """The middleware alone: a bare writer at 1 kHz (bench/restart_probe.py) and a reader
    process killed with SIGKILL at a random moment after its first sample and started again
    after a random pause (as a restarted node comes back), ``cycles`` times in each of
    ``variants`` ({name: environment}).  Per variant: how many restarted readers matched the
    writer and then got no sample within PROBE_DATA_DEADLINE_S, the first such cycle, the
    time from the match to the first sample (p50, max), and how often the writer's publish()
    took longer than ten periods (its longest: a 1 kHz loop that waits this long on the
    transport misses its ticks).
    """
    import sys
    from redelta_bringup.processes import spawn
    probe = [sys.executable, str(Path(__file__).resolve().parent / 'restart_probe.py')]
    rng = np.random.default_rng(PROBE_SEED)
    out = {}
    for name, variant in variants.items():
        writer_log = Path(logs) / f'probe_writer_{name}.log'
        with open(writer_log, 'wb') as log:
            writer = spawn(probe + ['--role', 'writer'], env=variant, stdout=log)
        no_data, never_matched, first_gap, to_data = 0, 0, None, []
        try:
            for cycle in range(cycles):
                reader = ProbeReader(probe + ['--role', 'reader'], variant)
                if not reader.wait('matched', time.monotonic() + PROBE_MATCH_DEADLINE_S):
                    never_matched += 1
                elif not reader.wait('got', reader.events['matched'] + PROBE_DATA_DEADLINE_S):
                    no_data += 1
                    first_gap = cycle if first_gap is None else first_gap
                else:
                    to_data.append(max(reader.events['got'] - reader.events['matched'], 0.0)
                                   * 1e3)
                    # killed at a moment of its work, not right after its first sample, and
                    # often after its dead predecessor's lease ran out beside it
                    threading_wait(rng.uniform(0.05, PROBE_MAX_ALIVE_S))
                reader.kill()
                threading_wait(rng.uniform(0.0, PROBE_MAX_PAUSE_S))
        finally:
            writer.kill()
            writer.wait()
        slow = [float(line.split()[1]) for line in writer_log.read_text(errors='replace')
                .splitlines() if line.startswith('slow ') and len(line.split()) == 3]
        out[name] = {'cycles': cycles, 'matched_without_data': no_data,
                     'first_cycle_without_data': first_gap, 'never_matched': never_matched,
                     'match_to_first_sample_p50_ms': _percentile(to_data, 50),
                     'match_to_first_sample_max_ms': _percentile(to_data, 100),
                     'writer_publishes_over_10_ms': len(slow),
                     'writer_publish_max_ms': max(slow, default=None)}
    return out


def shared_memory_environment(env, folder):
    """``env`` with the nodes' profile less its user-data locators (written to ``folder``):
    the same lease, user data in shared memory, where rmw_fastrtps puts it by default.
    """
    import re
    from redelta_nodes.runtime import PROFILE, PROFILE_VARIABLE
    profile = PROFILE.read_text()
    text = re.sub(r'\s*<defaultUnicastLocatorList>.*?</defaultUnicastLocatorList>', '',
                  profile, flags=re.S)
    if text == profile:
        raise RuntimeError(f'{PROFILE}: no defaultUnicastLocatorList to leave out')
    path = Path(folder) / 'shared_memory.xml'
    path.write_text(text)
    return dict(env, **{PROFILE_VARIABLE: str(path)})


def threading_wait(seconds):
    """A pause of the probe's schedule (when to kill, how long to stay down), not a wait for
    something to be ready.
    """
    import threading
    threading.Event().wait(seconds)


def layout_cycles(config, robot, layouts, logs, env=None):
    """({layout: {node: figures}}, {'layout.node': cycle results}) of CYCLES cycles of each
    node in each of ``layouts``."""
    by_layout, cycles = {}, {}
    for layout in layouts:
        by_layout[layout] = {}
        for node in NODES:
            figures, results = cycle_node(config, robot, node, layout, logs / layout / node,
                                          env)
            by_layout[layout][node] = figures
            cycles[f'{layout}.{node}'] = results
    return by_layout, cycles


def run(output_dir):
    import json
    from redelta_bringup.chain import runner_environment
    from redelta_nodes.runtime import PROFILE_VARIABLE, fastdds_defaults_environment
    config = find_config_dir()
    robot = load_robot(config / 'robots' / '4n-3.yaml')
    logs = Path(tempfile.mkdtemp(prefix='bench_restart_'))
    env = runner_environment(dict(os.environ))
    defaults = fastdds_defaults_environment(env, logs)
    by_layout, cycles = layout_cycles(config, robot, LAYOUTS, logs, env)
    result = {}
    for node in NODES:
        results = [r for layout in LAYOUTS for r in cycles[f'{layout}.{node}']]
        result[node] = summarise(results)
    result['by_layout'] = by_layout
    result['checks'] = {
        'every_cycle_recovered': all(result[n]['recovered'] == result[n]['cycles'] ==
                                     CYCLES * len(LAYOUTS) for n in NODES),
        'every_stop_within_one_step': all(
            result[n]['safe_stop_within_one_step'] == result[n]['cycles'] for n in NODES)}
    baseline, baseline_cycles = layout_cycles(config, robot, (DEFAULT_LAYOUT,),
                                              logs / 'fastdds_defaults', defaults)
    result['baseline_fastdds_defaults'] = baseline[DEFAULT_LAYOUT]
    result['probe'] = probe({'fastdds_defaults': defaults,
                             'shared_memory': shared_memory_environment(env, logs),
                             'profile': env}, PROBE_CYCLES, logs)
    result.update({'robot': robot.name, 'rate_hz': RATE, 'cycles_per_layout': CYCLES,
                   'layouts': list(LAYOUTS), 'profile': env[PROFILE_VARIABLE],
                   'logs': str(logs)})
    (Path(output_dir) / 'restart_cycles.json').write_text(json.dumps(
        {'profile': cycles, 'fastdds_defaults': baseline_cycles}, indent=1))
    return result


if __name__ == '__main__':
    import json
    print(json.dumps(run(Path('output/bench')), indent=2))
