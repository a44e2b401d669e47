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


def test_a_signal_inside_a_nested_counter_counts_in_the_enclosing_one_too():
    """A run's counter inside an evaluator's (one process): the evaluator must see the Ctrl-C
    that the run caught, or it goes on with the rest of its batch."""
    with StopSignals() as outer:
        with StopSignals() as inner:
            os.kill(os.getpid(), signal.SIGINT)
        assert (inner.count, outer.count) == (1, 1)
        os.kill(os.getpid(), signal.SIGTERM)             # the inner one is gone: the outer alone counts
        assert (inner.count, outer.count) == (1, 2)


def test_ctrl_c_while_the_command_starts_is_one_line():
    """A Ctrl-C within the first second of ``dembpm`` — while Python still imports the package
    and Numba, before the command's own handler is in place — ends it with one line, not an
    import traceback; a library user's ``import dembpm`` leaves sys.excepthook alone."""
    import shutil
    import subprocess
    import sys
    import time
    exe = shutil.which("dembpm")
    if exe is None:
        pytest.skip("the dembpm console script is not installed")
    said = []
    for delay in (0.3, 0.5):
        p = subprocess.Popen([exe, "presets"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                             start_new_session=True)
        time.sleep(delay)
        os.killpg(p.pid, signal.SIGINT)
        _, err = p.communicate(timeout=60)
        assert "Traceback" not in err and p.returncode in (-signal.SIGINT, 130, 0), (delay, p.returncode, err)
        said.append(err.strip())
    assert "dembpm: interrupted" in said, said          # at least one landed during the imports
    r = subprocess.run([sys.executable, "-c", "import sys, dembpm; print(sys.excepthook is sys.__excepthook__)"],
                       capture_output=True, text=True, timeout=60)
    assert r.stdout.strip() == "True", r.stderr
