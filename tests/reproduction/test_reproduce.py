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


def _g(v):
    return "—" if v is None else f"{v:.4g}"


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
    off = json.loads((out / "items" / "fig7.json").read_text())["result"]["runs"]["LF, no bonded contacts"]
    assert off["bonded_contacts"] is False and off["summary"]["stiffness_N_per_m"] < fig7["stiffness_N_per_m"]
    assert f"| LF, no bonded contacts | {_g(off['summary']['crushing_force_N'])} | 11.18 |" in text
    assert "The study's LF set both ways" in text and paper.CLAIMS["lf_curve"] in text
    assert paper.CLAIMS["mpt_overlap"] in text and paper.CLAIMS["cost"] in text   # claims quoted, and answered:
    assert "Ours at 20 % strain" in text and "HF-A / LF" in text
    for fig in ("fig7_coated.png", "mpt_stress_strain.png", "mpt_bonds_overlap.png"):
        assert (out / "figures" / fig).stat().st_size > 1000 and f"figures/{fig}" in text
    # Fig. 6: each perturbed parameter's changes, our verdict and the paper's, the claim answered
    f6 = json.loads((out / "items" / "fig6.json").read_text())["result"]["models"]["LF"]
    oat, noise = f6["oat"], f6["noise"]
    row = next(r for r in text.splitlines() if r.startswith("| E_poraver |"))
    assert f"| {'**yes**' if oat['sensitive']['E_poraver'] else 'no'} | " in row and row.endswith("| yes |")
    # the noise floor: the base perturbed in the 7th digit, 4 more runs, each a real change or none
    assert f6["evaluations"] == 1 + 2 + 4 and 0.0 <= noise["crushing_force_N"] < 0.5
    assert f"moves the crushing force by up to {100 * noise['crushing_force_N']:.3g} %" in text
    from dembpm.calibration.store import Store
    base = oat["base"]["E_poraver"]
    recs = [r for r in Store(str(out / f6["folder"] / "evaluations.sqlite")).records()
            if r.params["E_poraver"] != base and abs(r.params["E_poraver"] / base - 1) < 1e-5]
    F0 = oat["base_outputs"]["crushing_force_N"]
    assert len(recs) == 4 and noise["crushing_force_N"] == max(abs(r.summary["crushing_force_N"] / F0 - 1) for r in recs)
    x10 = next(r for r in oat["rows"] if r["direction"] == "x10")
    assert f"| {100 * x10['crushing_force_N_change']:.3g} / " in row
    assert paper.CLAIMS["fig6"] in text and "Ours for LF: " in text
    # Fig. 8: the bonds broken by type (all the run's breaks, none lost in the typing) and the picture
    f8 = json.loads((out / "items" / "fig8.json").read_text())["result"]["runs"]["LF"]
    run = json.loads((out / f8["folder"] / "summary.json").read_text())["summary"]
    assert f8["zones"]["core-core"]["broken"] == run["broken_bonds"] > 0
    assert abs(f8["travel_m"] - R.PROFILES["tiny"].fig8_travel) < 1e-9
    assert f"| LF | {f8['crushing_displacement_m'] * 1e3:.4g} | core-core | {run['broken_bonds']} / " in text
    # Tables 4 / 5: each calibrated value beside the paper's, with its interval; J of both points
    t4 = json.loads((out / "items" / "table4.json").read_text())["result"]["models"]["LF"]
    lo, hi, _ = t4["intervals"]["E_poraver"]
    row = next(r for r in text.splitlines() if r.startswith("| E_poraver [Pa] |"))
    assert row.startswith(f"| E_poraver [Pa] | {t4['paper']['E_poraver']:.4g}") and f"**{t4['best']['E_poraver']:.4g}**" in row
    assert f"| [{lo:.4g}, {hi:.4g}]" in row and ("✓" in row) == (lo <= 502e6 <= hi)
    assert t4["paper"] == {"E_poraver": 502e6, "eb_poraver_poraver": 0.0033}            # Table 4
    assert t4["ours_point"]["objective"] <= t4["paper_point"]["objective"]               # the best point found
    assert f"| the paper's | {t4['paper_point']['objective']:.4g}" in text
    for fig in ("fig6_LF.png", "fig8_cross_sections.png", "table4_LF_uncertainty.png"):
        assert (out / "figures" / fig).stat().st_size > 1000 and f"figures/{fig}" in text
    assert "everything but LF" in text                                          # what the profile left out


def test_a_second_run_reads_the_finished_items_back(tiny):
    out, path, _ = tiny
    before = {f: (out / "items" / f).stat().st_mtime_ns for f in os.listdir(out / "items")}
    lines = []
    R.reproduce(str(out), "tiny", log=lines.append)
    assert all(line.endswith("done before, read back") for line in lines) and len(lines) == len(R.ITEMS)
    assert {f: (out / "items" / f).stat().st_mtime_ns for f in os.listdir(out / "items")} == before
    # each item keeps the code that made it; a report read back by other code says so per item
    item = json.loads((out / "items" / "table1.json").read_text())
    assert item["provenance"]["code_digest"] == R.provenance()["code_digest"]
    assert "Made by an earlier run" not in (out / "report.md").read_text()
    item["provenance"]["git_commit"] = "abc1234"
    (out / "items" / "table1.json").write_text(json.dumps(item))
    with open(R.reproduce(str(out), "tiny", only=["table1"], log=lines.append), encoding="utf-8") as fh:
        text = fh.read()
    section = text.split("## " + R.ITEMS["table1"].title)[1].split("\n## ")[0]
    assert "*Made by an earlier run: commit abc1234" in section and text.count("Made by an earlier run") == 1


def test_bad_input_is_refused_before_any_work(tiny, tmp_path):
    out, _, _ = tiny
    with pytest.raises(ParameterError, match="holds a tiny reproduction: give --tiny"):
        R.reproduce(str(out), "quick")
    with pytest.raises(ParameterError, match="--only fig99: no such item; the items are table1, fig6, table4, "):
        R.plan("quick", ["fig99"])
    for args, needle in ((["--only", "nonsense"], "--only nonsense: no such item"),
                         (["--quick", "--full"], "not allowed with argument"),
                         (["--workers", "0"], "argument --workers: 0 must be at least 1")):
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
