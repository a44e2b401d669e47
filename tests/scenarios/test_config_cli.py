"""Configuration files and the command line."""
import json
import os
import subprocess
import sys

import pytest

from dembpm import ParameterError
from dembpm.scenarios.config import load, scenario_from

GOOD = """
[scenario]
kind = "spt"
[preset]
name = "LF"
[preset.overrides]
"bond.core-core.breakage_strain" = 0.004
[simulation]
dt_s = "advised"
seed = 3
outputs = 30
[spt]
velocity_m_per_s = 0.2
max_strain = 0.1
"""


def write(tmp_path, text, name="c.toml"):
    p = tmp_path / name
    p.write_text(text)
    return str(p)


def test_good_config_resolves(tmp_path):
    cfg = load(write(tmp_path, GOOD))
    assert cfg["simulation"]["dt_s"] is None and cfg["simulation"]["seed"] == 3
    assert cfg["preset"]["values"]["bonds"]["core-core"]["breakage_strain"] == 0.004
    s = scenario_from(cfg)
    assert s.velocity == 0.2 and s.max_strain == 0.1 and s.preset.bonds["core-core"].breakage_strain == 0.004


def test_contacts_between_bonded_spheres_are_a_simulation_setting(tmp_path):
    cfg = load(write(tmp_path, GOOD.replace("seed = 3", "seed = 3\ncontacts_between_bonded = false")))
    assert cfg["preset"]["values"]["contacts_between_bonded"] is False
    assert scenario_from(cfg).preset.contacts_between_bonded is False
    assert scenario_from(load(write(tmp_path, GOOD, "on.toml"))).preset.contacts_between_bonded is True


@pytest.mark.parametrize("text,words", [
    (GOOD.replace("max_strain = 0.1", "max_strain = 0.1\nspeed = 3"), ["unknown key", "[spt] speed"]),
    (GOOD + "\n[physics]\nx = 1\n", ["unknown section", "[physics]"]),
    (GOOD.replace("velocity_m_per_s = 0.2", "velocity_m_per_s = -0.2"), ["velocity_m_per_s", "m/s", "range"]),
    (GOOD.replace("max_strain = 0.1", "max_strain = 2.0"), ["max_strain", "(0, 0.95]"]),
    (GOOD.replace('dt_s = "advised"', 'dt_s = "small"'), ["dt_s", "number", '"advised"']),
    (GOOD.replace("seed = 3", "seed = 1.5"), ["seed", "integer"]),
    (GOOD.replace('name = "LF"', 'name = "XX"'), ["unknown preset"]),
    (GOOD.replace("0.004", "-1.0"), ["breakage_strain"]),
    (GOOD.replace('kind = "spt"', 'kind = "spt"') + "\n[mpt]\nheight_m = 0.01\n", ["[mpt] does not apply"]),
    ("[scenario\nkind=", ["not valid TOML"]),
    (GOOD.replace("seed = 3", "seed = 3\ncontacts_between_bonded = 1"),
     ["[simulation] contacts_between_bonded = 1", "true or false"]),
])
def test_bad_configs_name_the_key(tmp_path, text, words):
    with pytest.raises(ParameterError) as ei:
        load(write(tmp_path, text))
    for w in words:
        assert w in str(ei.value), (w, str(ei.value))


def run_cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "dembpm.cli", *args], capture_output=True, text=True, timeout=600,
                          cwd=cwd)


def test_cli_run_writes_results_and_bad_config_writes_nothing(tmp_path):
    out = tmp_path / "res"
    r = run_cli("run", write(tmp_path, GOOD), "--out", str(out), "--json")
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)
    assert s["crushing_force_N"] > 0
    for f in ("series.csv", "summary.json", "broken_bonds.csv", "force_displacement.png", "config.json"):
        assert (out / f).exists(), f
    cfg = json.loads((out / "config.json").read_text())
    assert cfg["resolved_config"]["simulation"]["seed"] == 3
    log = (out / "run.log").read_text()
    import dembpm
    assert log.startswith(f"dembpm {dembpm.__version__}\ncommand: ") and " run " in log.splitlines()[1]
    assert "host: " in log and "numba " in log
    assert "granule LF seed 3" in log and "SPT finished:" in log and "us/step" in log
    bad_out = tmp_path / "bad"
    r = run_cli("run", write(tmp_path, GOOD.replace("max_strain = 0.1", "max_strain = 7"), "bad.toml"),
                "--out", str(bad_out))
    assert r.returncode == 2 and "max_strain" in r.stderr and not bad_out.exists()


def test_cli_spt_and_plot(tmp_path):
    out = tmp_path / "spt"
    r = run_cli("spt", "--preset", "LF", "--velocity", "0.2", "--max-strain", "0.1", "--outputs", "20",
                "--bonded-contacts", "off", "--out", str(out))
    assert r.returncode == 0, r.stderr
    assert "advisor" in r.stdout and str(out) in r.stdout
    config = json.loads((out / "config.json").read_text())
    assert config["preset_values"]["contacts_between_bonded"] is False         # the flag reached the run
    png = tmp_path / "both.png"
    r = run_cli("plot", str(out), str(out), "--out", str(png))
    assert r.returncode == 0, r.stderr
    assert png.read_bytes()[:4] == b"\x89PNG"
    for bad in (tmp_path / "none", tmp_path):            # missing folder; a folder without results
        r = run_cli("plot", str(bad))
        assert r.returncode == 2 and "results folder" in r.stderr and "Traceback" not in r.stderr
        assert len(r.stderr.strip().splitlines()) == 1
    r = run_cli("timestep", "--preset", "LF", "--json")
    assert r.returncode == 0 and json.loads(r.stdout)["advised_s"] > 0
    assert not [f for f in os.listdir(out) if f.startswith(".tmp-")]


def test_ctrl_c_stops_cleanly_and_resume_equals_the_uninterrupted_run(tmp_path):
    import signal
    import time
    args = ["spt", "--preset", "LF", "--velocity", "0.05", "--max-strain", "0.15", "--outputs", "60",
            "--checkpoint-every", "3", "--seed", "2"]
    ref = tmp_path / "ref"
    assert run_cli(*args, "--out", str(ref)).returncode == 0
    out = tmp_path / "cut"
    p = subprocess.Popen([sys.executable, "-m", "dembpm.cli", *args, "--out", str(out)], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 300
    while time.time() < deadline:                      # wait for the run proper (after compilation)
        line = p.stderr.readline()
        if line.startswith("SPT") or not line:
            break
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=300)
    assert p.returncode == 130, err
    assert "--resume" in err and (out / "checkpoint.npz").exists() and (out / "series.csv").exists()
    before = {f: (out / f).read_bytes() for f in ("series.csv", "summary.json", "checkpoint.npz")}
    changed = [a if a != "0.05" else "0.06" for a in args]          # another --velocity: refused
    r = run_cli(*changed, "--out", str(out), "--resume")
    assert r.returncode == 2 and "velocity (0.05 in the checkpoint, 0.06 now)" in r.stderr, r.stderr
    assert "Traceback" not in r.stderr and {f: (out / f).read_bytes() for f in before} == before
    r = run_cli(*args, "--out", str(out), "--resume")
    assert r.returncode == 0, r.stderr
    assert (out / "series.csv").read_text() == (ref / "series.csv").read_text()
    assert (out / "broken_bonds.csv").read_text() == (ref / "broken_bonds.csv").read_text()
    # kill -9 after the first checkpoint: nothing is left half-written and --resume is bitwise too
    out9 = tmp_path / "kill9"
    p = subprocess.Popen([sys.executable, "-m", "dembpm.cli", *args, "--out", str(out9)], stdout=subprocess.DEVNULL,
                         stderr=subprocess.DEVNULL)
    deadline = time.time() + 300
    while time.time() < deadline and not (out9 / "checkpoint.npz").exists():
        time.sleep(0.05)
    p.kill()
    p.wait(timeout=60)
    r = run_cli(*args, "--out", str(out9), "--resume")
    assert r.returncode == 0, r.stderr
    assert (out9 / "series.csv").read_text() == (ref / "series.csv").read_text()


POURED = """
[scenario]
kind = "mpt"
[preset]
name = "LF"
[preset.overrides]
"structure.outer_diameter" = 1.0e-3
"structure.packing" = "free"
[simulation]
seed = 2
outputs = 10
snapshots = 0
[mpt]
n_agglomerates = 3
cylinder_diameter_m = 2.6e-3
height_m = 3e-3
velocity_m_per_s = 0.1
displacement_m = 0.05e-3
threshold_N = 0.5
bed = "poured"
pour = "spheres"
settled_fraction = 0.05
"""


def test_cli_poured_bed_reports_its_settling_as_it_goes(tmp_path):
    """A poured bed's settling is the long part of preparing an MPT: each stage's progress goes
    to stderr before the results folder exists, the bed's height and cost to stdout."""
    out = tmp_path / "mpt"
    r = run_cli("run", write(tmp_path, POURED), "--out", str(out))
    assert r.returncode == 0, r.stderr
    assert "pouring (spheres): settled after" in r.stderr and "pouring (granules): settled after" in r.stderr
    assert "poured bed (spheres): height" in r.stdout
    s = json.loads((out / "summary.json").read_text())
    bed = s["summary"]["specimen"]["poured"]
    assert bed["pour"] == "spheres" and bed["spheres_stage"]["n_particles"] == 3
    r = run_cli("run", write(tmp_path, POURED.replace('pour = "spheres"', 'pour = "sphere"'), "bad.toml"),
                "--out", str(tmp_path / "bad"))
    assert r.returncode == 2 and "pour" in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "bad").exists()


def test_cli_mpt_with_an_unreached_threshold_warns_and_writes_nulls(tmp_path):
    """A scaled-down MPT that never reaches the threshold stress: the run ends normally with a
    warning on stderr, ``null`` (not NaN) in summary.json and a stress plot that is not empty."""
    out = tmp_path / "mpt"
    r = run_cli("mpt", "--preset", "LF", "--agglomerates", "2", "--cylinder-diameter", "5e-3", "--height", "5e-3",
                "--displacement", "2e-5", "--outputs", "4", "--snapshots", "0", "--out", str(out))
    assert r.returncode == 0, r.stderr
    assert "threshold (0.5093 MPa" in r.stdout and "not reached" in r.stdout
    assert "warning: the threshold (0.5093 MPa" in r.stderr and "never reached" in r.stderr
    text = (out / "summary.json").read_text()
    assert "NaN" not in text
    s = json.loads(text)["summary"]
    assert s["threshold_reached"] is False and s["stress_at_20pct_Pa"] is None and s["warnings"]
    assert (out / "stress_strain.png").stat().st_size > 10_000


def test_cli_unstable_run_keeps_what_it_computed(tmp_path):
    """A time step 100x the advised one blows up: exit 1, one error line, and the results folder
    holds the series, the summary with status "unstable" and the diagnostic, and the plot."""
    out = tmp_path / "unstable"
    r = run_cli("spt", "--preset", "LF", "--dt", "5e-5", "--outputs", "50", "--snapshots", "0", "--out", str(out))
    assert r.returncode == 1, r.stderr
    assert "Traceback" not in r.stderr and "dembpm: error: unstable" in r.stderr and "smaller --dt" in r.stderr
    doc = json.loads((out / "summary.json").read_text())
    assert doc["summary"]["status"] == "unstable" and "unstable at step" in doc["summary"]["diagnostic"]
    assert (out / "series.csv").read_text().count("\n") >= 2 and (out / "force_displacement.png").exists()


@pytest.mark.parametrize("args,needle", [
    (["spt", "--checkpoint-every", "0"], "--checkpoint-every: 0 must be at least 1"),
    (["spt", "--checkpoint-every", "-3"], "--checkpoint-every: -3 must be at least 1"),
    (["spt", "--dt", "-1e-7"], "dt = -1e-07 s is outside the accepted range"),
    (["spt", "--dt", "fast"], "--dt 'fast' must be a time step in s or 'advised'"),
    (["calibrate", "x.toml", "--stop-after", "-1"], "--stop-after: -1 must be at least 1"),
    (["run", "EMPTY"], "the configuration file is empty"),
    (["run", "BINARY"], "not a UTF-8 text file"),
    (["run", "INF"], "[simulation] dt_s = inf s must be a finite number"),
    (["spt", "--out", "AFILE"], "is a file, not a folder"),
    (["spt", "--out", "AFILE/sub"], "is a file, so the folder cannot be created"),
    (["plot", "CORRUPT"], "is not a complete dembpm results folder"),
    (["spt", "--resume", "--out", "NOCKPT"], "no checkpoint there"),
    (["agglomerate", "--preset", "LF", "--save", "NOCKPT/none/t.npz"], "does not exist (create it first)"),
    (["agglomerate", "--preset", "LF", "--png", "NOCKPT"], "is a folder: give a file name"),
    (["plot", "CORRUPT", "--out", "NOCKPT/none/p"], "is not a complete dembpm results folder"),
    # refused once the granule is built and the time step known: the folder the run had locked goes again
    (["spt", "--dt", "1e-30", "--max-strain", "0.01", "--out", "NOCKPT/new/run"], "accepted: give a larger --dt"),
    (["spt", "--velocity", "1e4", "--max-strain", "0.01"], "more than its whole travel"),
    (["spt", "--outputs", "1000000000000", "--max-strain", "0.01"], "is more than the run's"),
    (["spt", "--bonded-contacts", "maybe"], "argument --bonded-contacts: 'maybe': give on or off"),
    (["mpt", "--on-overlap", "maybe"], "argument --on-overlap: invalid choice: 'maybe'"),
    (["spt", "--ensemble", "2", "--on-overlap", "continue"], "--on-overlap continue with --ensemble"),
])
def test_cli_bad_input_is_one_line_exit_2_and_writes_nothing(args, needle, tmp_path, capsys, monkeypatch):
    from dembpm import cli
    work = tmp_path / "cwd"                  # an empty working folder: the default results/ must not appear
    work.mkdir()
    monkeypatch.chdir(work)
    files = {"EMPTY": b"", "BINARY": "[scenario]\nkind = 'spt'\n".encode("utf-16"), "INF": b"[simulation]\ndt_s = inf\n",
             "AFILE": b"x"}
    for name, data in files.items():
        (tmp_path / name).write_bytes(data)
    (tmp_path / "CORRUPT").mkdir()
    (tmp_path / "CORRUPT" / "summary.json").write_text("[1, 2]")
    (tmp_path / "NOCKPT").mkdir()
    before = sorted(os.listdir(tmp_path))
    argv = [str(tmp_path / a) if a in ("EMPTY", "BINARY", "INF", "AFILE", "CORRUPT", "NOCKPT")
            or a.startswith(("AFILE/", "NOCKPT/")) else a for a in args]
    try:
        rc = cli.main(argv)
    except SystemExit as e:                  # argparse refuses a flag's value itself
        rc = e.code
    err = capsys.readouterr().err
    assert rc == 2 and needle in err, err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert sorted(os.listdir(tmp_path)) == before and os.listdir(work) == []


def test_cli_over_filled_cylinder_is_refused_before_any_work(tmp_path):
    """More granules than fit: refused as bad input (exit 2, one line saying what to change),
    not an unstable run at step 0, and no results folder."""
    out = tmp_path / "over"
    r = run_cli("mpt", "--preset", "uncoated", "--agglomerates", "63", "--cylinder-diameter", "7.07e-3",
                "--height", "14.3e-3", "--displacement", "1e-4", "--snapshots", "0", "--out", str(out))
    assert r.returncode == 2 and "do not fit" in r.stderr and "fewer granules" in r.stderr, r.stderr
    lines = r.stderr.strip().splitlines()             # progress lines while building, then the error
    assert [l for l in lines if "error" in l] == lines[-1:] and "Traceback" not in r.stderr and not out.exists()


def test_debug_works_before_and_after_the_subcommand(capsys):
    """--debug shows the traceback of a failure wherever it stands on the command line."""
    from dembpm import cli
    from dembpm.errors import ParameterError
    for argv in (["--debug", "spt", "--dt", "-1e-7"], ["spt", "--dt", "-1e-7", "--debug"]):
        with pytest.raises(ParameterError, match="outside the accepted range"):
            cli.main(argv)
    assert cli.main(["spt", "--dt", "-1e-7"]) == 2 and "dembpm: error:" in capsys.readouterr().err


def test_ctrl_c_stops_a_command_started_with_sigint_ignored(tmp_path):
    """A command started in the background of a script inherits SIGINT ignored; a SIGINT sent to
    it stops it all the same (exit 130, one line) — here while it builds a granule, before any
    run's stop handler is in place.  Sent once a second until it ends: the first that arrives
    after the imports stops it."""
    import signal
    import time
    p = subprocess.Popen([sys.executable, "-m", "dembpm.cli", "agglomerate", "--preset", "LF", "--diameter", "5e-3",
                          "--seed", "3", "--save", str(tmp_path / "g.npz")], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True, preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    t0 = time.time()
    while p.poll() is None and time.time() - t0 < 60:
        time.sleep(1.0)
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
    stdout, stderr = p.communicate(timeout=300)
    assert p.returncode == 130 and stderr.strip() == "dembpm: interrupted", (p.returncode, stderr[-2000:])
    assert not (tmp_path / "g.npz").exists()


def test_a_ctrl_c_that_lands_in_a_destructor_still_stops_the_command(capsys):
    """Python cannot raise a KeyboardInterrupt out of a destructor: it prints "Exception ignored
    in ..." and drops it (seen during a first compile, in llvmlite's object finalisers).  While a
    command runs, such an interrupt is delivered again and stops it, with nothing printed."""
    import time

    from dembpm import cli

    class Finaliser:
        def __del__(self):
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        with cli._InterruptsFromDestructors():
            f = Finaliser()
            del f
            time.sleep(0.5)                                  # the interrupt arrives here
            pytest.fail("the interrupt raised in the destructor was lost")
    assert capsys.readouterr().err == ""
    # a command that ends before the interrupt is delivered again ends as interrupted all the same
    with pytest.raises(KeyboardInterrupt):
        with cli._InterruptsFromDestructors():
            f = Finaliser()
            del f
    assert capsys.readouterr().err == ""
