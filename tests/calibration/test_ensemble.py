"""SPT ensembles: members and their diameters, statistics and the force band against direct
computation, and the acceptance run — 10 LF granules in parallel through the CLI, stopped with
Ctrl-C, resumed without recomputing, its summary checked against the members' own summaries."""
import csv
import json
import os
import signal
import sqlite3
import subprocess
import sys
import time

import numpy as np
import pytest

from dembpm import ParameterError
from dembpm.calibration import ensemble as E

#: cheap LF members: fast punch, short travel, few outputs (the crush is at ~0.25 mm of ~0.45 mm)
FAST = ["--preset", "LF", "--velocity", "0.2", "--max-strain", "0.2", "--outputs", "50"]


def test_members_are_fixed_by_their_own_seed_not_by_the_ensemble_size():
    a = E.members(4, seed=7, diameter_range=(2.0e-3, 2.5e-3))
    b = E.members(9, seed=7, diameter_range=(2.0e-3, 2.5e-3))
    assert a == b[:4]
    assert [m["granule_seed"] for m in b] == [7.0 + k for k in range(9)]
    d = np.array([m["outer_diameter_m"] for m in b])
    assert np.all((d >= 2.0e-3) & (d <= 2.5e-3)) and len(set(d)) == len(d)
    assert "outer_diameter_m" not in E.members(2, 0)[0]
    with pytest.raises(ParameterError, match="diameter-range HI"):
        E.check_diameter_range((2.5e-3, 2.0e-3))


def test_statistics_and_band_against_direct_computation():
    x = [3.0, None, 5.0, float("nan"), 10.0]
    st = E.statistics(x)
    ref = np.array([3.0, 5.0, 10.0])
    assert st == {"n": 3, "mean": ref.mean(), "sd": ref.std(ddof=1), "min": 3.0, "max": 10.0}
    assert E.statistics([2.0])["sd"] is None and E.statistics([])["mean"] is None
    # two linear curves of different travel: the band's mean is exact where both exist,
    # the longer curve alone beyond the shorter one's end
    c1 = {"displacement_m": [0.0, 1.0], "force_N": [0.0, 2.0]}
    c2 = {"displacement_m": [0.0, 0.5], "force_N": [0.0, 2.0]}
    b = E.band([c1, c2], points=11)
    u = b["displacement_m"]
    both = u <= 0.5 + 1e-12
    assert np.allclose(b["mean_force_N"][both], 0.5 * (2 * u + 4 * u)[both])
    assert np.allclose(b["sd_force_N"][both], np.std(np.stack([2 * u, 4 * u]), axis=0, ddof=1)[both])
    assert np.allclose(b["min_force_N"][both], 2 * u[both]) and np.allclose(b["max_force_N"][both], 4 * u[both])
    assert np.all(b["n_members"][~both] == 1) and np.allclose(b["mean_force_N"][~both], 2 * u[~both])
    assert np.all(np.isnan(b["sd_force_N"][~both]))


def _cli(*args, **kw):
    # (started as it is, SIGINT ignored included where the test run was started in the background:
    # the evaluator's stop handler takes SIGINT whatever it inherited)
    return subprocess.Popen([sys.executable, "-m", "dembpm.cli", "spt", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, **kw)


def _stored(path) -> int:
    if not os.path.exists(path):
        return 0
    try:
        with sqlite3.connect(path, timeout=30) as con:
            return con.execute("SELECT COUNT(*) FROM evaluations").fetchone()[0]
    except sqlite3.OperationalError:          # the table is not created yet
        return 0


def _workers(pid) -> list:
    """The pids of ``pid``'s pool workers (its children started by multiprocessing's spawn, not
    its resource tracker; Linux /proc)."""
    out = []
    for task in os.listdir(f"/proc/{pid}/task"):
        try:
            with open(f"/proc/{pid}/task/{task}/children") as fh:
                for c in fh.read().split():
                    with open(f"/proc/{c}/cmdline", "rb") as cl:
                        if b"spawn_main" in cl.read():
                            out.append(int(c))
        except OSError:
            pass
    return out


@pytest.mark.skipif(not os.path.exists("/proc/self/task"), reason="needs Linux /proc to see the workers start")
def test_ctrl_c_to_the_process_group_while_workers_start_is_one_clean_stop(tmp_path):
    """A terminal's Ctrl-C goes to the whole process group.  Sent the moment the first worker
    process exists — while it is still importing — it used to print multiprocessing's tracebacks
    from the workers; the workers now leave Ctrl-C to the parent, which stops cleanly (exit 130,
    one message, no traceback) with nothing half-written."""
    out = tmp_path / "ens"
    p = _cli(*FAST, "--ensemble", "4", "--workers", "2", "--out", str(out), start_new_session=True,
             preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    t0 = time.time()
    while not _workers(p.pid) and p.poll() is None and time.time() - t0 < 120:
        time.sleep(0.01)
    assert p.poll() is None and _workers(p.pid), p.communicate()
    os.killpg(p.pid, signal.SIGINT)                           # Ctrl-C: parent and workers alike
    stdout, stderr = p.communicate(timeout=300)
    assert p.returncode == 130, stderr
    assert "Traceback" not in stderr and "KeyboardInterrupt" not in stderr, stderr
    assert "Run the same command again" in stderr
    assert not (out / "ensemble_summary.json").exists()


def test_ensemble_of_10_runs_in_parallel_resumes_after_ctrl_c_and_summarises_its_members(tmp_path):
    out = tmp_path / "ens"
    store = out / "evaluations.sqlite"
    args = [*FAST, "--ensemble", "10", "--seed", "3", "--diameter-range", "2.0e-3", "2.5e-3", "--workers", "2",
            "--out", str(out)]
    p = _cli(*args)
    t0 = time.time()
    while _stored(store) < 3 and p.poll() is None and time.time() - t0 < 300:
        time.sleep(0.2)
    assert p.poll() is None, p.communicate()
    p.send_signal(signal.SIGINT)                              # Ctrl-C
    stdout, stderr = p.communicate(timeout=300)
    assert p.returncode == 130, stderr
    assert "Run the same command again" in stderr and "Traceback" not in stderr
    kept = _stored(store)
    assert 3 <= kept < 10
    assert not (out / "ensemble_summary.json").exists()

    p = _cli(*args, "--json")
    stdout, stderr = p.communicate(timeout=600)
    assert p.returncode == 0, stderr
    summ = json.loads(stdout)
    assert summ["members"] == summ["ok"] == 10
    assert summ["served"] == kept and summ["computed"] == 10 - kept       # nothing recomputed
    assert _stored(store) == 10
    # the workers ran side by side: two worker pids in the store
    with sqlite3.connect(store) as con:
        workers = {w for (w,) in con.execute("SELECT worker FROM evaluations")}
    assert len(workers) >= 2

    # the ensemble's statistics are those of the members' own summaries
    runs = sorted((out / "runs").iterdir())
    assert [r.name for r in runs] == [f"seed_{s:04d}" for s in range(3, 13)]
    per = [json.loads((r / "summary.json").read_text())["summary"] for r in runs]
    for key in E.STATISTICS:
        x = np.array([s[key] for s in per if s[key] is not None], float)
        st = summ["statistics"][key]
        assert st["n"] == len(x) == 10
        assert st["mean"] == pytest.approx(x.mean(), rel=1e-12)
        assert st["sd"] == pytest.approx(x.std(ddof=1), rel=1e-12)
        assert st["min"] == x.min() and st["max"] == x.max()
    assert summ["statistics"]["crushing_force_N"]["sd"] > 0           # different granules, a spread
    rows = list(csv.DictReader((out / "members.csv").read_text().splitlines()))
    assert [float(r["crushing_force_N"]) for r in rows] == [s["crushing_force_N"] for s in per]
    diam = [float(r["outer_diameter_m"]) for r in rows]
    assert diam == [m["outer_diameter_m"] for m in E.members(10, 3, (2.0e-3, 2.5e-3))]
    # the members' granules have those diameters (particle count grows with the diameter)
    n = [s["n_particles"] for s in per]
    assert np.corrcoef(diam, n)[0, 1] > 0.9
    for f in ("band.csv", "band.png", "run.log"):
        assert (out / f).stat().st_size > 0
    band = list(csv.DictReader((out / "band.csv").read_text().splitlines()))
    assert len(band) == E.BAND_POINTS and int(band[1]["n_members"]) == 10


def test_ensemble_options_need_ensemble_and_bad_values_are_refused(tmp_path):
    for args, msg in ((["--workers", "2"], "--workers is an --ensemble option"),
                      (["--ensemble", "2", "--granule", "g.npz"], "cannot take --granule"),
                      (["--ensemble", "2", "--diameter-range", "1e-5", "2e-5"], "outer_diameter"),
                      (["--ensemble", "2", "--workers", "1", "--scheduler", "tcp://x:1"], "not both"),
                      (["--ensemble", "2", "--stop-at-crush"], "--stop-at-crush with --ensemble")):
        p = _cli(*FAST, *args, "--out", str(tmp_path / "x"), cwd=tmp_path)
        _, err = p.communicate(timeout=120)
        assert p.returncode == 2 and msg in err and len(err.strip().splitlines()) == 1, err
        assert not (tmp_path / "x").exists()


def test_an_ensemble_on_a_dask_cluster_is_the_serial_ensemble(tmp_path):
    distributed = pytest.importorskip("distributed")
    from dembpm.calibration.executors import SerialExecutor, executor
    problem = E.SPTMemberProblem("LF", velocity=0.2, max_strain=0.15, outputs=30,
                                 runs_folder=str(tmp_path / "runs"))
    serial = E.run_ensemble(problem, 2, seed=5, executor=SerialExecutor(), store=str(tmp_path / "s.sqlite"))
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cl:
        with executor(scheduler=cl.scheduler_address) as ex:
            dask = E.run_ensemble(E.SPTMemberProblem("LF", velocity=0.2, max_strain=0.15, outputs=30), 2, seed=5,
                                  executor=ex, store=str(tmp_path / "d.sqlite"), workers_write=False)
    assert dask.computed == 2 and dask.statistics() == serial.statistics()
    assert [c["force_N"] for c in dask.curves] == [c["force_N"] for c in serial.curves]
    assert sorted(p.name for p in (tmp_path / "runs").iterdir()) == ["seed_0005", "seed_0006"]


@pytest.mark.slow
def test_an_unreachable_scheduler_is_bad_input_and_writes_nothing(tmp_path):
    """(slow: Dask gives up connecting after 30 s)"""
    pytest.importorskip("distributed")
    cfg = os.path.join(os.path.dirname(__file__), "..", "..", "examples", "calibrate_lf.toml")
    for cmd in (["spt", *FAST, "--ensemble", "2"], ["calibrate", cfg], ["sensitivity", cfg]):
        out = tmp_path / cmd[0]
        r = subprocess.run([sys.executable, "-m", "dembpm.cli", *cmd, "--scheduler", "tcp://127.0.0.1:1",
                            "--out", str(out)], capture_output=True, text=True, timeout=300, cwd=tmp_path)
        assert r.returncode == 2 and "cannot reach the Dask scheduler" in r.stderr, r.stderr
        assert len(r.stderr.strip().splitlines()) == 1 and not out.exists()


def test_an_ensemble_into_a_folder_of_another_ensemble_is_refused(tmp_path):
    """runs/ holding members of another ensemble (here seeds 7 and 99) would mix with this one's:
    refused before any work, one line naming them and the fix; the folder is left as it was.
    The members of this very ensemble (resumed) and a larger one extending it pass the check."""
    out = tmp_path / "ens"
    for s in ("seed_0007", "seed_0099"):
        (out / "runs" / s).mkdir(parents=True)
    before = sorted(p.name for p in (out / "runs").iterdir())
    p = _cli(*FAST, "--ensemble", "2", "--seed", "3", "--out", str(out))
    _, err = p.communicate(timeout=120)
    assert p.returncode == 2 and len(err.strip().splitlines()) == 1, err
    assert "member folder(s) of another ensemble (seed_0007, seed_0099)" in err and "give a new --out" in err, err
    assert sorted(p.name for p in (out / "runs").iterdir()) == before and sorted(os.listdir(out)) == ["runs"]
    E.check_no_foreign_members(str(out / "runs"), 93, 7)          # seeds 7 … 99: both are members
    with pytest.raises(ParameterError, match="seed_0099"):
        E.check_no_foreign_members(str(out / "runs"), 5, 7)       # … but not seed_0099
