"""Local process pools: workers die with their parent, kill -9 included."""
import os
import signal
import subprocess
import sys
import time

import pytest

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


def test_cpu_batch_executor_gives_the_serial_records_and_batches_each_round(monkeypatch):
    """A round of SPT evaluations through the batching executor on the CPU batch backend (one
    batch of lanes of the same granule) against the serial executor: the same records, bit for
    bit, with the SPTs stopped where their crushing points are decided."""
    import dembpm.engine.cpu_batch as cpu_batch
    import dembpm.scenarios.batch as batch_module
    from dembpm.calibration.evaluator import Evaluator
    from dembpm.calibration.executors import BatchExecutor, SerialExecutor, executor
    from dembpm.calibration.problem import SPTProblem
    from dembpm.calibration.space import Parameter, ParameterSpace
    from dembpm.errors import ParameterError
    from dembpm.granules.presets import preset
    small = preset("LF", **{"structure.outer_diameter": 1.0e-3, "structure.packing": "free"})
    space = ParameterSpace([Parameter("E_poraver", "core_youngs_modulus", 2e8, 2e9, "Pa", log=True),
                            Parameter("eb_poraver_poraver", "bond.core-core.breakage_strain", 1e-3, 1e-2, log=True)])
    problem = SPTProblem(small, space, None, seed=1, velocity=4.0, outputs=20, max_strain=0.3, dt=2e-7)
    points = [{"E_poraver": 5e8, "eb_poraver_poraver": 0.0033}, {"E_poraver": 1e9, "eb_poraver_poraver": 0.002},
              {"E_poraver": 3e8, "eb_poraver_poraver": 0.006}]
    monkeypatch.setattr(cpu_batch, "MIN_LANES", 1)         # the 3 members as lanes (not one by one)
    batches = []
    run = batch_module.run_spts
    batch_module.run_spts = lambda scen, backend, **kw: batches.append((len(scen), backend)) or run(scen, backend, **kw)
    try:
        lanes = Evaluator(problem, BatchExecutor("cpu-batch"), None).evaluate(points)
    finally:
        batch_module.run_spts = run
    serial = Evaluator(problem, SerialExecutor(), None).evaluate(points)
    assert batches == [(3, "cpu-batch")]
    assert [r.status for r in lanes] == ["ok"] * 3
    assert any(r.summary.get("stopped_at_crush") for r in serial)      # early stops are part of the round
    for a, b in zip(serial, lanes):
        assert a.curve == b.curve
        assert {k: v for k, v in a.summary.items() if k != "wall_time_s"} == \
            {k: v for k, v in b.summary.items() if k != "wall_time_s"}
    with pytest.raises(ParameterError, match="one core of this machine"):
        with executor(workers=2, backend="cpu-batch"):
            pass
