"""ChainRun's reading of a node's stop from its statuses (redelta_bringup.chain.stop_after),
on statuses as its monitor records them: the stop a kill caused is found from any status after
it, whichever statuses were lost on the way, and a status no node sent is passed over."""

from types import SimpleNamespace

from redelta_bringup.chain import ChainRun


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
