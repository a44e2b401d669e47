"""StopSignals: SIGINT and SIGTERM only count while it is active, whatever handler was there
(an ignored SIGINT included), and the previous handlers come back afterwards."""
import os
import signal

import pytest

from dembpm._signals import StopSignals


@pytest.mark.parametrize("previous", [signal.SIG_IGN, signal.default_int_handler])
def test_signals_count_and_the_previous_handlers_come_back(previous):
    old_int = signal.signal(signal.SIGINT, previous)
    old_term = signal.getsignal(signal.SIGTERM)
    try:
        with StopSignals() as stop:
            os.kill(os.getpid(), signal.SIGINT)          # neither raises nor is ignored: it counts
            after_int = stop.count
            os.kill(os.getpid(), signal.SIGTERM)         # nor ends the process
            assert (after_int, stop.count) == (1, 2)
        assert signal.getsignal(signal.SIGINT) is previous
        assert signal.getsignal(signal.SIGTERM) is old_term
    finally:
        signal.signal(signal.SIGINT, old_int)
