"""ChainRun's reading of a node's stop from its statuses (redelta_bringup.chain.stop_after),
on statuses as its monitor records them: the stop a kill caused is found from any status after
it, whichever statuses were lost on the way, and a status no node sent is passed over.  And
its stop of the chain's processes, one at a time."""

import sys
import time
from types import SimpleNamespace

from redelta_bringup.chain import ChainRun
from redelta_bringup.processes import NodeProcess


def entry(wall, **values):
    return {'level': 0, 'message': 'running', 'wall': wall,
            'values': {key: str(value) for key, value in values.items()}}


def recorded(*entries):
    return SimpleNamespace(namespace='delta', diagnostic_history=list(entries))


def test_a_stop_is_found_from_a_later_status_when_its_event_was_lost():
    # a stop engaged at 10.2 s; the event status saying so never came, a periodic one did
    run = recorded(('delta/plant', entry(9.0, last_safe_stop_steady_s=3.0,
                                         last_safe_stop_ticks=1)),
                   ('delta/plant', entry(11.0, last_safe_stop_steady_s=10.2,
                                         last_safe_stop_ticks=1, last_safe_stop_age_ms=20.4)))
    found = ChainRun.stop_after(run, 'plant', 10.0)
    assert found['last_safe_stop_steady_s'] == '10.2' and found['last_safe_stop_ticks'] == '1'


def test_an_earlier_stop_or_another_node_is_not_the_one_after_the_kill():
    run = recorded(('delta/plant', entry(11.0, last_safe_stop_steady_s=9.9)),
                   ('delta/trajectory', entry(11.5, last_stale_hold_steady_s=10.5)),
                   ('other/plant', entry(12.0, last_safe_stop_steady_s=10.5)))
    assert ChainRun.stop_after(run, 'plant', 10.0) is None
    found = ChainRun.stop_after(run, 'trajectory', 10.0)
    assert found['last_stale_hold_steady_s'] == '10.5'


def test_the_first_stop_after_the_kill_and_junk_passed_over():
    run = recorded(('delta/plant', entry(10.5, last_safe_stop_steady_s='not a time')),
                   ('delta/plant', entry(10.6, last_safe_stop_steady_s=10.3,
                                         last_safe_stop_ticks=1)),
                   ('delta/plant', entry(14.0, last_safe_stop_steady_s=13.0,
                                         last_safe_stop_ticks=2)))
    assert ChainRun.stop_after(run, 'plant', 10.0)['last_safe_stop_steady_s'] == '10.3'


# a child that notes when its SIGINT came and when it exits (steady clock, shared by all
# processes of this machine), taking 0.15 s in between as a node's teardown does
STOPPING_CHILD = '''
import signal, sys, time
def stop(signum, frame):
    print('interrupted', time.monotonic(), flush=True)
    time.sleep(0.15)
    print('exiting', time.monotonic(), flush=True)
    sys.exit(0)
signal.signal(signal.SIGINT, stop)
print('ready', flush=True)
while True:
    time.sleep(0.01)
'''


def test_the_chain_stops_one_process_at_a_time_the_last_started_first(tmp_path):
    # Fast DDS 2.14 can deadlock a participant's deletion while a peer's removal is being
    # discovered (ChainRun.stop): no process is signalled before the one before it has ended
    labels = ['plant', 'distributor', 'kinematics', 'trajectory']
    processes = [NodeProcess([sys.executable, '-c', STOPPING_CHILD], tmp_path / f'{label}.log',
                             label).start() for label in labels]
    run = SimpleNamespace(processes=list(processes))
    try:
        deadline = time.monotonic() + 30.0
        while not all('ready' in proc.output() for proc in processes):
            assert time.monotonic() < deadline, [proc.output() for proc in processes]
            time.sleep(0.01)
        codes = ChainRun.stop(run)
    finally:
        for proc in processes:
            proc.kill()
    assert codes == {label: 0 for label in labels} and run.processes == []
    spans = {}
    for proc in processes:
        marks = dict(line.split() for line in proc.output().splitlines()[1:])
        spans[proc.label] = (float(marks['interrupted']), float(marks['exiting']))
    order = sorted(labels, key=lambda label: spans[label][0])
    assert order == labels[::-1], spans
    for before, after in zip(order, order[1:]):
        assert spans[after][0] > spans[before][1], (before, after, spans)
