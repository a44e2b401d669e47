"""Property-based fuzzing of what users type: configuration files and command-line flags.

Each example starts from a valid configuration (or command) and breaks exactly one thing — a
value of the wrong type, a number outside its range (NaN and ±inf included), an unknown key or
section, a file that is not UTF-8, a truncated file — and asserts what every bad input must
give: exit code 2, one line on stderr that names the key (or the file), no traceback, nothing
written.  The run itself is replaced by a recorder (``cli._execute``): only what happens before
any work starts is under test here, so an example that happens to be valid is recorded, not run.
Build-stage errors (a cylinder too small, an over-filled one) have their own tests.

A few hundred examples in the default run; ``pytest -m slow`` runs many more.
"""
import json
import math
import os
import re

import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from dembpm import cli
from dembpm.scenarios.config import SCHEMA

FAST = settings(max_examples=60, deadline=None, database=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
SLOW = settings(max_examples=1500, deadline=None, database=None, suppress_health_check=[HealthCheck.function_scoped_fixture])

VALID = {"scenario": {"kind": "mpt"}, "preset": {"name": "LF"},
         "simulation": {"dt_s": 1e-7, "seed": 1, "threads": 1, "outputs": 40, "snapshots": 0},
         "mpt": {"n_agglomerates": 4, "cylinder_diameter_m": 8e-3, "height_m": 6e-3, "velocity_m_per_s": 0.1,
                 "displacement_m": 1e-4, "threshold_stress_Pa": 1e5, "bed": "packed"}}
CHOICES = {("scenario", "kind"): ("spt", "mpt"), ("mpt", "bed"): ("packed", "poured"),
           ("mpt", "pour"): ("spheres", "granules"), ("preset", "name"): ("HF-A", "HF-B", "LF", "uncoated")}


def toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v == math.inf else "-inf" if v == -math.inf else repr(v))
    if isinstance(v, str):                   # a TOML basic string: JSON escapes, and DEL escaped too
        return json.dumps(v, ensure_ascii=False).replace("\x7f", "\\u007f")
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    raise TypeError(v)


def toml_text(cfg: dict) -> str:
    out = []
    for section, table in cfg.items():
        out.append(f"[{section}]")
        out += [f'"{k}" = {toml_value(v)}' for k, v in table.items()]
    return "\n".join(out) + "\n"


def wrong_values(section, key):
    """Values that [section] key must refuse."""
    unit, lo, hi, typ = SCHEMA[section][key]
    other_types = st.one_of(st.lists(st.integers(), max_size=2), st.booleans())
    if typ in ("num", "dt"):
        bad = [st.sampled_from([math.nan, math.inf, -math.inf]), st.text(max_size=4).filter(lambda s: s != "advised"),
               other_types, st.floats(max_value=lo, allow_nan=False, allow_infinity=False)]
        if hi != math.inf:
            bad.append(st.floats(min_value=hi, exclude_min=True, allow_nan=False, allow_infinity=False))
        return st.one_of(*bad)
    if typ == "int":
        bad = [st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=4), other_types,
               st.integers(max_value=lo - 1)]
        if hi is not None:
            bad.append(st.integers(min_value=hi + 1, max_value=hi + 10 ** 20))
        return st.one_of(*bad)
    if (section, key) in CHOICES:
        return st.one_of(st.text(max_size=8).filter(lambda s: s not in CHOICES[(section, key)]), other_types,
                         st.floats(allow_nan=False))
    if typ == "table":
        return st.one_of(st.integers(), st.text(max_size=3))
    if typ == "bool":                         # true or false only: not 0/1, not "yes"
        return st.one_of(st.integers(), st.text(max_size=4), st.floats(allow_nan=False), st.lists(st.booleans(),
                                                                                                   max_size=2))
    return st.one_of(st.just(""), st.integers(), other_types)     # a free-form string: only the type is checked


BREAKABLE = [(s, k) for s, keys in SCHEMA.items() if s in VALID or s == "mpt" for k in keys
             if not (s == "scenario" and k == "out") and not (s == "study" and k in ("name", "title", "figures"))]


@st.composite
def broken_config(draw):
    """(TOML text, the key or section the error must name) with exactly one thing wrong."""
    cfg = {s: dict(t) for s, t in VALID.items()}
    how = draw(st.sampled_from(["value", "value", "value", "unknown key", "unknown section"]))
    if how == "value":
        section, key = draw(st.sampled_from(BREAKABLE))
        cfg.setdefault(section, {})[key] = draw(wrong_values(section, key))
        if section == "mpt" and key == "n_agglomerates":
            cfg["mpt"].pop("target_mass_kg", None)
        return toml_text(cfg), key
    name = draw(st.from_regex(r"[a-z][a-z_]{2,12}", fullmatch=True))
    if how == "unknown key":
        section = draw(st.sampled_from(["scenario", "simulation", "mpt"]))
        if name in SCHEMA[section]:
            name += "_x"
        cfg[section][name] = 1
        return toml_text(cfg), name
    if name in SCHEMA:
        name += "_x"
    cfg[name] = {"a": 1}
    return toml_text(cfg), name


def recorder(monkeypatch):
    ran = []
    monkeypatch.setattr(cli, "_execute", lambda scen, out, a, extra=None: ran.append(out) or 0)
    return ran


def refused(argv, tmp_path, capsys, needle):
    before = sorted(os.listdir(tmp_path))
    try:
        rc = cli.main(argv)
    except SystemExit as e:
        rc = e.code
    err = capsys.readouterr().err
    assert rc == 2, (argv, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    assert needle in lines[0], (needle, err)
    assert sorted(os.listdir(tmp_path)) == before


def check_config(text, needle, tmp_path, capsys, monkeypatch):
    ran = recorder(monkeypatch)
    f = tmp_path / "c.toml"
    f.write_text(text, encoding="utf-8")
    refused(["run", str(f), "--out", str(tmp_path / "out")], tmp_path, capsys, needle)
    assert not ran


def test_the_valid_bases_are_accepted(tmp_path, monkeypatch):
    """The starting points of the examples below are valid: each refusal is the broken thing's."""
    ran = recorder(monkeypatch)
    f = tmp_path / "c.toml"
    f.write_text(toml_text(VALID), encoding="utf-8")
    assert cli.main(["run", str(f), "--out", str(tmp_path / "out")]) == 0 and ran
    assert cli.main(["mpt", "--agglomerates", "4", "--cylinder-diameter", "8e-3", "--height", "6e-3",
                     "--displacement", "1e-4", "--out", str(tmp_path / "out")]) == 0 and len(ran) == 2
    assert cli.main(["spt", "--out", str(tmp_path / "out")]) == 0 and len(ran) == 3


@FAST
@given(case=broken_config())
def test_a_config_with_one_thing_wrong_is_refused(case, tmp_path, capsys, monkeypatch):
    check_config(*case, tmp_path, capsys, monkeypatch)


@pytest.mark.slow
@SLOW
@given(case=broken_config())
def test_a_config_with_one_thing_wrong_is_refused_many(case, tmp_path, capsys, monkeypatch):
    check_config(*case, tmp_path, capsys, monkeypatch)


@FAST
@given(data=st.binary(min_size=1, max_size=64), cut=st.floats(0.05, 0.95))
def test_broken_encodings_and_truncated_files_are_refused(data, cut, tmp_path, capsys, monkeypatch):
    ran = recorder(monkeypatch)
    f = tmp_path / "c.toml"
    for content in (b"\xff\xfe" + data, toml_text(VALID).encode("utf-16"),
                    toml_text(VALID).encode()[: max(1, int(cut * len(toml_text(VALID))))]):
        f.write_bytes(content)
        before = sorted(os.listdir(tmp_path))
        try:
            rc = cli.main(["run", str(f), "--out", str(tmp_path / "out")])
        except SystemExit as e:
            rc = e.code
        err = capsys.readouterr().err
        if rc == 0:                         # a truncation that left a valid file (e.g. a whole section cut)
            assert ran
            ran.clear()
            continue
        assert rc == 2 and len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
        # the file is named, or (a cut that left valid TOML with a broken value) the key is
        assert str(f) in err or re.search(r"\[\w+\] \w+", err), err
        assert sorted(os.listdir(tmp_path)) == before


FLAGS = {"--velocity": ("velocity", "m/s"), "--max-strain": ("max_strain", None), "--outputs": ("outputs", None),
         "--seed": ("seed", None), "--dt": ("dt", "s"), "--threads": ("threads", None),
         "--snapshots": ("snapshots", None), "--checkpoint-every": ("checkpoint-every", None),
         "--overlap-guard": ("overlap_guard", None)}
MPT_FLAGS = {"--cylinder-diameter": "cylinder_diameter", "--height": "height", "--displacement": "displacement",
             "--threshold-stress": "threshold_stress", "--threshold": "threshold", "--agglomerates": "n_agglomerates",
             "--target-mass": "target_mass", "--settled-fraction": "settled_fraction", "--scale": "scale"}
BAD_TEXT = st.one_of(st.sampled_from(["-1", "0", "-0.5", "nan", "inf", "-inf", "-1e-7", "1e400", "x", "", "1,5",
                                      "--", "0x10"]),
                     st.text(st.characters(codec="utf-8", exclude_categories=("Cs",)), max_size=6))


def _name(flag, table):
    v = table[flag]
    return v[0] if isinstance(v, tuple) else v


@FAST
@given(flag=st.sampled_from(sorted(FLAGS)), value=BAD_TEXT)
def test_spt_flags_with_bad_values(flag, value, tmp_path, capsys, monkeypatch):
    ran = recorder(monkeypatch)
    argv = ["spt", flag, value, "--out", str(tmp_path / "out")]
    try:
        rc = cli.main(argv)
    except SystemExit as e:
        rc = e.code
    err = capsys.readouterr().err
    if rc == 0:                              # the value was valid after all (e.g. --seed 0): recorded, not run
        assert ran and not err
        return
    assert rc == 2 and len(err.strip().splitlines()) == 1 and "Traceback" not in err, (argv, err)
    assert _name(flag, FLAGS) in err or flag in err, (argv, err)
    assert not (tmp_path / "out").exists() and not ran


@FAST
@given(flag=st.sampled_from(sorted(MPT_FLAGS)), value=BAD_TEXT)
def test_mpt_flags_with_bad_values(flag, value, tmp_path, capsys, monkeypatch):
    ran = recorder(monkeypatch)
    argv = ["mpt", "--agglomerates", "4", "--cylinder-diameter", "8e-3", "--height", "6e-3", "--displacement", "1e-4",
            flag, value, "--out", str(tmp_path / "out")]
    if flag == "--target-mass":
        argv = argv[:1] + argv[3:]
    try:
        rc = cli.main(argv)
    except SystemExit as e:
        rc = e.code
    err = capsys.readouterr().err
    if rc == 0:
        assert ran and not err
        return
    assert rc == 2 and len(err.strip().splitlines()) == 1 and "Traceback" not in err, (argv, err)
    assert MPT_FLAGS[flag] in err or flag in err, (argv, err)
    assert not (tmp_path / "out").exists() and not ran
