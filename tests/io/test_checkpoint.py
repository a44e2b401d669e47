"""Checkpoints without pickle (dembpm.io.checkpoint, dembpm.scenarios.runner): exact round trip,
refusal of foreign, crafted or mismatched files before anything is rebuilt."""
import json
import os
import pickle
import signal

import numpy as np
import pytest

from dembpm.errors import Interrupted, ParameterError
from dembpm.io import checkpoint as ck
from dembpm.scenarios import SPT
from dembpm.scenarios import runner


class Thing:
    def __init__(self, a, b):
        self.a, self.b = a, b


def test_round_trip_keeps_types_values_and_shared_arrays(tmp_path):
    shared = np.arange(6.0).reshape(2, 3)
    state = {"x": shared, "again": shared, ("t", 1): (1, 2.5, "s", None, True), 3: [np.float32(1.25), np.int64(7)],
             "obj": Thing(np.array([1, 2], dtype=np.int32), {"nan": float("nan"), "inf": -float("inf")})}
    p = str(tmp_path / "c.npz")
    ck.save(p, {"k": 1}, state, [Thing])
    meta, tree, arrays = ck.read_meta(p)
    assert meta == {"k": 1}
    back = ck.rebuild(tree, arrays, [Thing])
    assert back["again"] is back["x"] and np.array_equal(back["x"], shared) and back["x"].dtype == shared.dtype
    assert back[("t", 1)] == (1, 2.5, "s", None, True)
    assert type(back[3][0]) is np.float32 and back[3][0] == np.float32(1.25) and type(back[3][1]) is np.int64
    assert isinstance(back["obj"], Thing) and back["obj"].a.dtype == np.int32
    assert np.isnan(back["obj"].b["nan"]) and back["obj"].b["inf"] == -np.inf
    with pytest.raises(ck.CheckpointError, match="not a checkpointable type"):
        ck.rebuild(tree, arrays, [])                         # a class that is not allowed is never built
    with pytest.raises(ck.CheckpointError, match="not a checkpointable type"):
        ck.save(p, {}, {"f": open}, [Thing])


class Payload:
    """Unpickling this would create the file ``marker``: a stand-in for arbitrary code."""
    def __init__(self, marker):
        self.marker = marker

    def __reduce__(self):
        return (open, (self.marker, "w"))


def test_a_crafted_checkpoint_cannot_run_code(tmp_path):
    marker = tmp_path / "pwned"
    p = tmp_path / "checkpoint.npz"
    p.write_bytes(pickle.dumps({"format": "dembpm-checkpoint-1", "x": Payload(str(marker))}))
    with pytest.raises(ParameterError, match="cannot use this checkpoint"):
        runner.load_checkpoint(str(p))
    assert not marker.exists()
    # a well-formed file naming a class outside the allowed list: refused, nothing built
    # (sealed with a matching digest, so that the class check is what refuses it)
    text = json.dumps({"meta": runner._meta(None), "state": {"o": "builtins:eval", "f": {}}}).encode()
    with open(p, "wb") as fh:
        np.savez(fh, meta=np.frombuffer(text, np.uint8), digest=np.frombuffer(ck.digest(text, {}).encode(), np.uint8))
    with pytest.raises(ParameterError, match="not a checkpointable type"):
        runner.load_checkpoint(str(p))
    # an object array (which numpy could only unpickle) is refused too
    with open(p, "wb") as fh:
        np.savez(fh, meta=np.frombuffer(text, np.uint8), a0=np.array([Payload(str(marker))], dtype=object))
    with pytest.raises(ParameterError, match="cannot use this checkpoint"):
        runner.load_checkpoint(str(p))
    assert not marker.exists()


@pytest.fixture(scope="module")
def small_checkpoint(tmp_path_factory):
    p = str(tmp_path_factory.mktemp("ck") / "checkpoint.npz")
    with pytest.raises(Interrupted):
        SPT("LF", seed=4, velocity=0.2, max_strain=0.05, outputs=8).run(checkpoint=p, checkpoint_every=2,
                                                                          stop_after=1)
    return p


def test_mismatched_version_digest_or_settings_are_refused(small_checkpoint, tmp_path, monkeypatch):
    state = runner.load_checkpoint(small_checkpoint)
    p = str(tmp_path / "c.npz")
    runner.save_checkpoint(state, p, {"velocity": 0.2, "preset": "LF"})
    assert runner.load_checkpoint(p, {"velocity": 0.2, "preset": "LF"}, check_settings=True)["sim"].step > 0
    with pytest.raises(ParameterError, match=r"velocity \(0.2 in the checkpoint, 0.1 now\)"):
        runner.load_checkpoint(p, {"velocity": 0.1, "preset": "LF"}, check_settings=True)
    import dembpm.provenance as prov
    monkeypatch.setattr(runner, "_meta", lambda s: {"format": runner.FORMAT, "dembpm_version": "0.1.0",
                                                    "code_digest": "f" * 16, "settings": s})
    with pytest.raises(ParameterError, match="code digest"):
        runner.load_checkpoint(p)
    assert prov.code_digest() != "f" * 16


def test_differences_name_each_setting():
    d = runner.differences({"a": 1, "b": {"c": 2}}, {"a": 1, "b": {"c": 3}, "e": 4})
    assert d == ["b.c (2 in the checkpoint, 3 now)", "e ('<absent>' in the checkpoint, 4 now)"]


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_sigint_and_sigterm_stop_at_an_output(sig, tmp_path):
    st = SPT("LF", seed=4, velocity=0.2, max_strain=0.05, outputs=8).start()
    sent = []

    def cb(sim, out):
        if not sent:
            sent.append(sim.step)
            os.kill(os.getpid(), sig)
    with pytest.raises(Interrupted):
        runner.execute(st, callback=cb, checkpoint=str(tmp_path / "c.npz"), checkpoint_every=1)
    assert st["sim"].step < st["steps"] and os.path.exists(tmp_path / "c.npz")
    assert signal.getsignal(sig) is not None             # the previous handler is back


def test_an_mpt_checkpoint_resumes_bitwise(tmp_path):
    from dembpm.scenarios import MPT
    kw = dict(n_agglomerates=2, cylinder_diameter=6e-3, height=6e-3, displacement=4e-5, outputs=8, snapshots=0,
              seed=3)
    full = MPT("LF", **kw).run()
    p = str(tmp_path / "m.npz")
    with pytest.raises(Interrupted):
        MPT("LF", **kw).run(checkpoint=p, checkpoint_every=2, stop_after=1)
    again = runner.resume(p, checkpoint_every=2)
    for k, v in full.series.items():
        assert np.array_equal(np.asarray(v), np.asarray(again.series[k]), equal_nan=True), k
    assert again.summary["threshold_rule"] == "stress" and again.summary["steps"] == full.summary["steps"]


def test_the_code_digest_follows_what_results_depend_on_not_the_drawing(tmp_path):
    """A plot-only edit keeps stored runs and checkpoints current; an engine edit does not."""
    import shutil
    from pathlib import Path
    import dembpm
    import dembpm.provenance as prov
    src = Path(dembpm.__file__).resolve().parent
    root = tmp_path / "dembpm"
    shutil.copytree(src, root, ignore=shutil.ignore_patterns("__pycache__"))
    before = prov.code_digest(str(root))
    assert before == prov.code_digest()
    for f in ("scenarios/plots.py", "granules/plot.py"):
        with open(root / f, "a", encoding="utf-8") as fh:
            fh.write("\n# a drawing change\n")
    assert prov.code_digest(str(root) + "/") == before          # (another root string: not the cached answer)
    with open(root / "engine" / "kernels.py", "a", encoding="utf-8") as fh:
        fh.write("\n# an engine change\n")
    assert prov.code_digest(str(root) + "//") != before
