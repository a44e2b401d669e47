"""Local process pools: workers die with their parent, kill -9 included."""
import os
import signal
import subprocess
import sys
import time

PARENT = r"""
import time
from dembpm.calibration.executors import local_executor
ex = local_executor(2)
futs = [ex.submit(time.sleep, 120) for _ in range(2)]
time.sleep(3)                                  # let the workers start
print(" ".join(str(p) for p in ex._processes), flush=True)
time.sleep(120)
"""


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    # a zombie (exited, not yet reaped by its new parent) counts as gone
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().split(")")[-1].split()[0] != "Z"
    except OSError:
        return False


def test_workers_exit_when_the_parent_is_killed():
    p = subprocess.Popen([sys.executable, "-c", PARENT], stdout=subprocess.PIPE, text=True)
    try:
        pids = [int(x) for x in p.stdout.readline().split()]
        assert len(pids) == 2 and all(_alive(q) for q in pids)
        p.send_signal(signal.SIGKILL)
        p.wait(timeout=30)
        deadline = time.time() + 15
        while time.time() < deadline and any(_alive(q) for q in pids):
            time.sleep(0.2)
        assert not any(_alive(q) for q in pids), "workers outlived their parent"
    finally:
        p.kill()
        p.wait(timeout=30)
        p.stdout.close()
        for q in locals().get("pids", []):
            if _alive(q):
                os.kill(q, signal.SIGKILL)
