"""``dembpm reproduce``: a tiny reproduction (every item at miniature sizes) writes a report
that holds every item with our figures beside the paper's, reads finished items back when run
again, and refuses bad input in one line before any work."""
import json
import os
import subprocess
import sys

import pytest

from dembpm import ParameterError
from dembpm import reproduction as R
from dembpm.reproduction import paper


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    out = tmp_path_factory.mktemp("repro")
    lines = []
    path = R.reproduce(str(out), "tiny", log=lines.append)
    return out, path, lines


def test_the_report_holds_every_item_with_ours_beside_the_papers(tiny):
    out, path, _ = tiny
    with open(path, encoding="utf-8") as fh:
        text = fh.read()
    for item in R.ITEMS.values():
        assert f"## {item.title}" in text
    # Table 1: our count and the paper's in one row
    rows = [r for r in text.splitlines() if r.startswith("| LF |")]
    assert f"| {paper.TABLE1['LF']['particles']} |" in rows[0] and f"| {paper.TABLE1['LF']['bonds']} |" in rows[0]
    fig7 = json.loads((out / "items" / "fig7.json").read_text())["result"]["runs"]["LF"]["summary"]
    assert f"| LF | {fig7['crushing_force_N']:.4g} | 11.18 |" in text            # ours, the experiment's
    assert paper.CLAIMS["mpt_overlap"] in text and paper.CLAIMS["cost"] in text   # claims quoted, and answered:
    assert "Ours at 20 % strain" in text and "HF-A / LF" in text
    for fig in ("fig7_coated.png", "mpt_stress_strain.png", "mpt_bonds_overlap.png"):
        assert (out / "figures" / fig).stat().st_size > 1000 and f"figures/{fig}" in text
    assert "everything but LF" in text                                          # what the profile left out
    for later in R.NOT_YET.values():
        assert later in text


def test_a_second_run_reads_the_finished_items_back(tiny):
    out, path, _ = tiny
    before = {f: (out / "items" / f).stat().st_mtime_ns for f in os.listdir(out / "items")}
    lines = []
    R.reproduce(str(out), "tiny", log=lines.append)
    assert all(line.endswith("done before, read back") for line in lines) and len(lines) == len(R.ITEMS)
    assert {f: (out / "items" / f).stat().st_mtime_ns for f in os.listdir(out / "items")} == before


def test_bad_input_is_refused_before_any_work(tiny, tmp_path):
    out, _, _ = tiny
    with pytest.raises(ParameterError, match="holds a tiny reproduction: give --tiny"):
        R.reproduce(str(out), "quick")
    with pytest.raises(ParameterError, match="--only table4: no such item .table4: not in this command yet."):
        R.plan("quick", ["table4"])
    for args, needle in ((["--only", "nonsense"], "--only nonsense: no such item"),
                         (["--quick", "--full"], "not allowed with argument")):
        r = subprocess.run([sys.executable, "-m", "dembpm.cli", "reproduce", "--out", str(tmp_path / "r"), *args],
                           capture_output=True, text=True, timeout=120)
        assert r.returncode == 2 and needle in r.stderr and len(r.stderr.strip().splitlines()) <= 2, r.stderr
        assert "Traceback" not in r.stderr
    assert not (tmp_path / "r").exists()


def test_dry_run_lists_every_items_runs_and_cost_and_runs_nothing(tmp_path):
    r = subprocess.run([sys.executable, "-m", "dembpm.cli", "reproduce", "--out", str(tmp_path / "r"), "--dry-run"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    for name in R.ITEMS:
        assert f"\n{name}: " in "\n" + r.stdout
    assert "MPT lf2306_e01" in r.stdout and "total ~" in r.stdout and "hf1300 and lf4612" in r.stdout
    assert not (tmp_path / "r").exists()
    plan = R.plan("full")
    assert {t["run"].split(":")[0] for n, _, ts in plan if n == "mpt" for t in ts} >= {"MPT hf1300", "MPT lf4612"}


def test_an_interrupted_run_resumes_from_its_checkpoint_to_the_uninterrupted_result(tmp_path, monkeypatch):
    import numpy as np

    from dembpm.errors import Interrupted
    from dembpm.reproduction import items
    from dembpm.reproduction.items import run_resumable
    from dembpm.scenarios import SPT
    from dembpm.scenarios.runner import execute

    def scen():
        return SPT("LF", seed=1, velocity=0.2, max_strain=0.2, outputs=40, snapshots=0)
    whole = run_resumable(scen(), str(tmp_path / "whole"))
    folder = tmp_path / "stopped"
    folder.mkdir()
    state = scen().start()
    with pytest.raises(Interrupted):                   # as a Ctrl-C would stop it: at a checkpoint
        execute(state, checkpoint=str(folder / "checkpoint.npz"), checkpoint_every=10, stop_after=state["steps"] // 2)
    assert (folder / "checkpoint.npz").exists() and not (folder / "summary.json").exists()
    resumed_at = []
    load = items.load_checkpoint

    def loaded(path):
        state = load(path)
        resumed_at.append(state["sim"].step)
        return state
    monkeypatch.setattr(items, "load_checkpoint", loaded)
    back = run_resumable(scen(), str(folder))
    assert len(resumed_at) == 1 and 0 < resumed_at[0] < whole.summary["steps"]      # went on, not anew
    for k in ("punch_force_N", "displacement_m", "active_bonds"):
        assert np.array_equal(back.series[k], whole.series[k])
    assert back.summary["crushing_force_N"] == whole.summary["crushing_force_N"]
    assert not (folder / "checkpoint.npz").exists() and (folder / "summary.json").exists()
