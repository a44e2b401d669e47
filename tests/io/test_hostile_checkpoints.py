"""Checkpoints changed after dembpm wrote them are refused before any compiled code sees them:
an edited or spliced file fails its digest; a forged one that carries a valid digest fails the
consistency check of the simulation's arrays (index ranges, offsets, shapes, dtypes, the log);
a truncated one is unreadable.  Each a one-line ParameterError naming the file."""
from pathlib import Path

import numpy as np
import pytest

from dembpm.errors import Interrupted, ParameterError
from dembpm.layout import IP_PBLOCK, S_LOGN
from dembpm.scenarios import SPT
from dembpm.scenarios import runner


@pytest.fixture(scope="module")
def checkpoints(tmp_path_factory):
    """Two SPTs' checkpoints of the same shapes (seeds 4 and 5: same preset, same granule size)."""
    d = tmp_path_factory.mktemp("hostile")
    out = {}
    for seed in (4, 5):
        p = str(d / f"seed{seed}.npz")
        with pytest.raises(Interrupted):
            SPT("LF", seed=seed, velocity=0.2, max_strain=0.05, outputs=8).run(checkpoint=p, checkpoint_every=2,
                                                                                stop_after=1)
        out[seed] = p
    return out


def _arrays(path):
    with np.load(path, allow_pickle=False) as z:
        return {k: z[k] for k in z.files}


def _refused(path, needle):
    with pytest.raises(ParameterError) as e:
        runner.load_checkpoint(str(path))
    msg = str(e.value)
    assert str(path) in msg and needle in msg and "\n" not in msg, msg
    return msg


def test_the_valid_checkpoints_load(checkpoints):
    for p in checkpoints.values():
        assert runner.load_checkpoint(p)["sim"].step > 0


def test_an_array_swapped_in_from_another_run_fails_the_digest(checkpoints, tmp_path):
    a, b = _arrays(checkpoints[4]), _arrays(checkpoints[5])
    same = [k for k in a if k.startswith("a") and k in b and a[k].shape == b[k].shape and a[k].size > 3
            and not np.array_equal(a[k], b[k])]
    assert same                                      # the two runs differ in same-shaped arrays
    spliced = tmp_path / "spliced.npz"
    np.savez(spliced, **{**a, same[0]: b[same[0]]})
    _refused(spliced, "do not match the digest")


def test_an_edited_document_fails_the_digest(checkpoints, tmp_path):
    a = _arrays(checkpoints[4])
    text = a["meta"].tobytes().decode()
    state = runner.load_checkpoint(checkpoints[4])
    edited = text.replace(f'["steps", {state["steps"]}]', f'["steps", {3 * state["steps"]}]')
    assert edited != text                            # the step count is in the document
    p = tmp_path / "edited.npz"
    np.savez(p, **{**a, "meta": np.frombuffer(edited.encode(), np.uint8)})
    _refused(p, "do not match the digest")


@pytest.mark.parametrize("length", [0, 10, 1000, -200])
def test_a_truncated_checkpoint_is_unreadable(checkpoints, tmp_path, length):
    data = Path(checkpoints[4]).read_bytes()
    p = tmp_path / "cut.npz"
    p.write_bytes(data[:length])
    _refused(p, "cannot use this checkpoint")


def _forge(name, change):
    """Change the state's simulation in place: one forged field."""
    def apply(sim, state):
        if name.startswith("state."):
            state[name[6:]] = change(state[name[6:]])
        else:
            setattr(sim, name, change(getattr(sim, name)))
    return apply


def _set(k, value):
    def change(a):
        a = a.copy()
        a[k] = value
        return a
    return change


FORGED = [
    ("_adj_off", _set(5, 10 ** 9), "adj_off is not an offset array"),
    ("_nbr_off", _set(3, -1), "nbr_off is not an offset array"),
    # an end of -2**63: its difference to the entry before wraps to a huge positive step (found
    # by the fuzzer: it passed a check by np.diff and crashed the bond loop)
    ("_adj_off", _set(-1, np.iinfo(np.int64).min), "adj_off is not an offset array"),
    ("_live_off", _set(-1, np.iinfo(np.int64).min), "live_off is not an offset array"),
    ("_bL", _set(0, 10 ** 6), "bL has values in"),
    ("_btype", _set(1, 3), "btype has values in"),
    ("_mat", _set(0, 7), "mat has values in"),
    ("_nbr_j", _set(0, 10 ** 7), "nbr_j has values in"),
    ("_pid", _set(1, 0), "pid has repeated particle ids"),
    ("_bL", lambda a: a.astype(float), "bL has dtype float64"),
    ("_x", lambda a: a[:-1], "has shape"),
    ("_x", _set((0, 0), np.nan), "x holds NaN"),
    ("_ip", _set(IP_PBLOCK, 0), "particle block size"),
    ("_status", _set(S_LOGN, 10 ** 9), "logged breaks"),
    ("_log", lambda log: log[:3], "break log"),
    ("state.steps", lambda s: -5, "its steps (-5) is not an integer"),
    ("state.every", lambda s: 0.5, "its every (0.5) is not an integer"),
]


@pytest.mark.parametrize("name, change, needle", FORGED, ids=[f"{f[0]}-{k}" for k, f in enumerate(FORGED)])
def test_a_forged_checkpoint_with_a_valid_digest_fails_the_consistency_check(checkpoints, tmp_path, name, change,
                                                                              needle):
    state = runner.load_checkpoint(checkpoints[4])
    _forge(name, change)(state["sim"], state)
    p = str(tmp_path / "forged.npz")
    runner.save_checkpoint(state, p)                 # written by dembpm: its digest matches
    _refused(p, needle)


def test_every_array_of_the_simulation_is_checked(checkpoints, tmp_path):
    """Each array the simulation holds, turned into text (a kind no kernel takes), is refused on
    loading: no array escapes the consistency check (a new one must be added to it)."""
    state = runner.load_checkpoint(checkpoints[4])
    names = [k for k, v in vars(state["sim"]).items() if isinstance(v, np.ndarray)]
    assert len(names) > 60 and "_wp0" in names and "gravity" in names
    for name in names:
        again = runner.load_checkpoint(checkpoints[4])
        setattr(again["sim"], name, getattr(again["sim"], name).astype("U3"))
        p = str(tmp_path / f"forged{name}.npz")
        runner.save_checkpoint(again, p)
        _refused(p, name.lstrip("_"))
