"""Property-based fuzzing of the files dembpm reads: granule files (MUSEN text scenes, LAMMPS data
files, .npz templates) and checkpoints.

Each example starts from a valid file and breaks it at random — a token replaced by text, a
huge, tiny, negative or non-finite number, a line deleted, duplicated or cut, the file cut at any
byte; for checkpoints (re-written by dembpm, so that the digest matches) one array of the
simulation forged: an element set to an extreme value, the array cut or of another kind.  The
property every example must have: the file is either read into a granule (or a simulation) that
passes the range and consistency checks, or refused with one ParameterError line naming the
file — never another exception, a numpy warning, or a crash; a forged checkpoint that loads
runs a few steps or stops with a SimulationError.

The default run draws a bounded number of examples, the same ones on every run
(``derandomize``: CI stays reproducible); ``pytest -m slow`` draws many more at random and sweeps
every single-array forgery of a checkpoint systematically.
"""
import math
import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from dembpm.engine.simulation import SimulationError
from dembpm.errors import Interrupted, ParameterError
from dembpm.granules import checks
from dembpm.granules.external import load_granule, save_granule
from dembpm.granules.presets import preset

FAST = settings(max_examples=40, deadline=None, database=None, derandomize=True,
                suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
SLOW = settings(max_examples=600, deadline=None, database=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
#: a 1 mm LF granule (41 spheres, free packing): small files, quick examples
SMALL = preset("LF", **{"structure.outer_diameter": 1.0e-3, "structure.packing": "free"})

numbers = st.one_of(st.sampled_from(["nan", "inf", "-inf", "1e30", "-1e30", "1e-300", "0", "-1", "-0.0", "1e308",
                                     "9" * 25, "1.5", "2.0", "x", "", "#", "0x10"]),
                    st.floats(allow_nan=True, allow_infinity=True).map(repr), st.integers().map(str))


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    from dembpm.granules.agglomerate import generate
    g = generate(SMALL, seed=1)
    d = tmp_path_factory.mktemp("fuzz")
    out = {}
    for suffix in (".txt", ".data", ".npz"):
        p = str(d / f"g{suffix}")
        save_granule(p, g, SMALL)
        with open(p, "rb") as fh:
            out[suffix] = fh.read()
    return out


def read_or_refuse(path):
    """Load the granule; a refusal must be one line naming the file; no warning of any kind."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        with np.errstate(all="warn"):
            try:
                g = load_granule(str(path), SMALL)
            except ParameterError as e:
                msg = str(e)
                assert str(path) in msg and "\n" not in msg, msg
                g = None
    assert not [w for w in caught if not issubclass(w.category, UserWarning) or "numpy" in str(w.filename)], \
        [str(w.message) for w in caught]
    if g is not None:                            # what is read passes the checks, by construction
        checks.check(str(path), g.position, g.radius, g.material, g.bond_i, g.bond_j, g.bond_type, g.bond_diameter,
                     g.bond_length)
    return g


@st.composite
def text_mutation(draw, data: bytes):
    lines = data.decode().split("\n")
    kind = draw(st.sampled_from(["token", "token", "token", "delete", "duplicate", "cut_line", "cut_byte", "swap"]))
    k = draw(st.integers(0, max(0, len(lines) - 2)))
    if kind == "token":
        toks = lines[k].split(" ")
        if toks and toks != [""]:
            toks[draw(st.integers(0, len(toks) - 1))] = draw(numbers)
        lines[k] = " ".join(toks)
    elif kind == "delete":
        del lines[k]
    elif kind == "duplicate":
        lines.insert(k, lines[k])
    elif kind == "cut_line":
        lines[k] = lines[k][:draw(st.integers(0, len(lines[k])))]
    elif kind == "swap":
        j = draw(st.integers(0, max(0, len(lines) - 2)))
        lines[k], lines[j] = lines[j], lines[k]
    text = "\n".join(lines)
    if kind == "cut_byte":
        text = text[:draw(st.integers(0, len(text)))]
    return text


def _text_property(files, tmp_path, suffix, data):
    text = data.draw(text_mutation(files[suffix]))
    p = tmp_path / f"f{suffix}"
    p.write_text(text)
    read_or_refuse(p)


@FAST
@given(data=st.data())
def test_fuzzed_musen_scenes_are_read_or_refused_in_one_line(files, tmp_path, data):
    _text_property(files, tmp_path, ".txt", data)


@FAST
@given(data=st.data())
def test_fuzzed_lammps_files_are_read_or_refused_in_one_line(files, tmp_path, data):
    _text_property(files, tmp_path, ".data", data)


@pytest.mark.slow
@SLOW
@given(data=st.data())
def test_fuzzed_scene_files_many_examples(files, tmp_path, data):
    _text_property(files, tmp_path, data.draw(st.sampled_from([".txt", ".data"])), data)


def _extremes(a) -> list:
    """The values an element of ``a`` is forged to: small, boundary, huge and non-finite."""
    if a.dtype.kind in "iu":
        info = np.iinfo(a.dtype)
        return [int(v) for v in (-1, 0, 1, 2, 3, 10 ** 6, info.min, info.max) if info.min <= v <= info.max]
    if a.dtype.kind == "f":
        return [math.nan, math.inf, -math.inf, 0.0, -1.0, 1e30, 1e-300]
    return [0]


#: the kinds an array is cast to
KINDS = ("float64", "int64", "int8", "bool", "float32", "U3")


def _values(a):
    return st.sampled_from(_extremes(a))


@st.composite
def array_mutation(draw, arrays: dict):
    """How to break one array of ``arrays`` (an element, its length, its kind or its shape): a
    short plan for :func:`broken` (drawn small, so that hypothesis reports it in a line)."""
    name = draw(st.sampled_from(sorted(arrays)))
    a = np.asarray(arrays[name])
    kind = draw(st.sampled_from(["element", "element", "cut", "kind", "shape", "drop"]))
    if kind == "element" and a.size:
        return name, kind, draw(st.integers(0, a.size - 1)), draw(_values(a))
    if kind == "cut" and a.ndim:
        return name, kind, draw(st.integers(0, max(0, len(a) - 1))), None
    if kind == "kind":
        return name, kind, None, draw(st.sampled_from(KINDS))
    return name, kind if kind in ("shape", "drop") else "shape", None, None


def broken(arrays: dict, plan) -> dict:
    name, kind, k, value = plan
    a = np.asarray(arrays[name])
    out = dict(arrays)
    if kind == "element":
        flat = a.reshape(-1).copy()
        flat[k] = value
        out[name] = flat.reshape(a.shape)
    elif kind == "cut":
        out[name] = a[:k]
    elif kind == "kind":
        try:
            with np.errstate(invalid="ignore", over="ignore"):    # inf to int: whatever the cast gives
                out[name] = a.astype(value)
        except (ValueError, TypeError, OverflowError):         # text that is no number: zeros of that kind
            out[name] = np.zeros(a.shape, value)
    elif kind == "shape":
        out[name] = a.reshape(-1) if a.ndim > 1 else a.reshape(-1, 1)
    else:
        del out[name]
    return out


def _npz_property(files, tmp_path, data):
    p = tmp_path / "f.npz"
    p.write_bytes(files[".npz"])
    with np.load(p) as z:
        arrays = {k: z[k] for k in z.files}
    with open(p, "wb") as fh:
        np.savez(fh, **broken(arrays, data.draw(array_mutation(arrays))))
    if data.draw(st.booleans()):
        raw = p.read_bytes()
        p.write_bytes(raw[:data.draw(st.integers(0, len(raw)))])
    read_or_refuse(p)


@FAST
@given(data=st.data())
def test_fuzzed_npz_templates_are_read_or_refused_in_one_line(files, tmp_path, data):
    _npz_property(files, tmp_path, data)


@pytest.mark.slow
@SLOW
@given(data=st.data())
def test_fuzzed_npz_templates_many_examples(files, tmp_path, data):
    _npz_property(files, tmp_path, data)


# ---------------------------------------------------------------- checkpoints

@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory):
    """A stopped SPT of the small granule, its checkpoint."""
    from dembpm.scenarios import SPT
    p = str(tmp_path_factory.mktemp("fuzz_ck") / "ck.npz")
    with pytest.raises(Interrupted):
        SPT(SMALL, seed=1, velocity=0.5, max_strain=0.05, outputs=8).run(checkpoint=p, checkpoint_every=1,
                                                                           stop_after=1)
    return p


def _sim_arrays(sim) -> dict:
    return {k: v for k, v in vars(sim).items() if isinstance(v, np.ndarray) and k.startswith("_")}


def _checkpoint_property(checkpoint, tmp_path, data):
    from dembpm.scenarios import runner
    arrays = _sim_arrays(runner.load_checkpoint(checkpoint)["sim"])
    _forged_checkpoint_is_refused_or_runs(checkpoint, tmp_path, data.draw(array_mutation(arrays)))


def _forged_checkpoint_is_refused_or_runs(checkpoint, tmp_path, plan):
    from dembpm.scenarios import runner
    state = runner.load_checkpoint(checkpoint)
    sim = state["sim"]
    arrays = _sim_arrays(sim)
    forged = broken(arrays, plan)
    for k in arrays:
        setattr(sim, k, forged.get(k, np.zeros(0)))   # "drop": an empty array in its place
    p = str(tmp_path / "forged.npz")
    try:
        runner.save_checkpoint(state, p)             # written by dembpm: its digest matches
    except (ParameterError, ValueError, TypeError):
        return                                       # not even writable as a checkpoint
    with warnings.catch_warnings(record=True):
        warnings.simplefilter("always")
        with np.errstate(all="ignore"):
            try:
                again = runner.load_checkpoint(p)
            except ParameterError as e:
                assert p in str(e) and "\n" not in str(e), str(e)
                return
            try:
                again["sim"].run(3)                  # loaded: consistent, so no compiled code may crash on it
            except SimulationError:
                pass


@FAST
@given(data=st.data())
def test_forged_checkpoints_are_refused_or_run(checkpoint, tmp_path, data):
    _checkpoint_property(checkpoint, tmp_path, data)


@pytest.mark.slow
@SLOW
@given(data=st.data())
def test_forged_checkpoints_many_examples(checkpoint, tmp_path, data):
    _checkpoint_property(checkpoint, tmp_path, data)


def _sweep(arrays: dict):
    """Every plan of :func:`array_mutation` at the edges: each extreme value at the first, second,
    middle and last elements (every element of a short array), each cut, kind, shape and drop."""
    for name in sorted(arrays):
        a = np.asarray(arrays[name])
        at = range(a.size) if a.size <= 16 else sorted({0, 1, a.size // 2, a.size - 2, a.size - 1})
        for k in at:
            for v in _extremes(a):
                yield name, "element", k, v
        if a.ndim:
            for k in sorted({0, 1, len(a) // 2, max(0, len(a) - 1)}):
                yield name, "cut", k, None
        for kind in KINDS:
            yield name, "kind", None, kind
        yield name, "shape", None, None
        yield name, "drop", None, None


@pytest.mark.slow
def test_every_forgery_of_the_sweep_is_refused_or_runs(checkpoint, tmp_path):
    """The systematic counterpart of the random checkpoint examples (a crash here takes the
    worker down: run it with ``-n 0`` and ``-s`` to see the last plan printed)."""
    from dembpm.scenarios import runner
    arrays = _sim_arrays(runner.load_checkpoint(checkpoint)["sim"])
    plans = list(_sweep(arrays))
    assert len(plans) > 20 * len(arrays)
    for plan in plans:
        print(plan, flush=True)
        _forged_checkpoint_is_refused_or_runs(checkpoint, tmp_path, plan)
