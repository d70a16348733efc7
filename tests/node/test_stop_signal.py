"""SIGINT / SIGTERM as a stop request (redelta_nodes.common.StopSignal, used by run_node, the
recorder and the replay).  The process-level check is in test_plant_node.py."""

import signal

import pytest


@pytest.fixture
def restored_handlers():
    saved = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
    yield
    for sig, handler in saved.items():
        signal.signal(sig, handler)


def test_first_signal_requests_a_stop_second_sigint_interrupts(restored_handlers):
    from redelta_nodes.common import StopSignal
    stop = StopSignal().install()
    calls = []
    stop.on_stop.append(lambda: calls.append('stop'))
    assert not stop
    signal.raise_signal(signal.SIGTERM)      # handled before raise_signal returns
    assert stop and calls == ['stop']
    signal.raise_signal(signal.SIGTERM)      # a repeated SIGTERM is still only a request
    assert calls == ['stop', 'stop']
    with pytest.raises(KeyboardInterrupt):   # a second Ctrl-C, for a node that does not stop
        signal.raise_signal(signal.SIGINT)
    assert calls == ['stop', 'stop']
