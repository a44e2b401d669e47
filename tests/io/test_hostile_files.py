"""Broken granule files — MUSEN text scenes, LAMMPS data files, dembpm .npz templates — handed to
``dembpm spt --granule``: each is refused with exit code 2 and one line that names the file (and
its line or array), before anything is written, with no crash and no warning from numpy.  The
files are built from good ones (the MUSEN-imported SPT scene, a granule written by dembpm) cut
short at every kind of line, with NaN, inf and huge values, wrong types and shapes, and
inconsistent indices.  (Checkpoints: tests/io/test_hostile_checkpoints.py.)"""
import json
import os
import warnings

import numpy as np
import pytest

from dembpm.cli import main
from dembpm.granules.external import from_musen, to_lammps
from dembpm.granules.presets import preset
from dembpm.io import lammps, musen

SCENE = os.path.join(os.path.dirname(__file__), "data", "musen_spt_scene.txt")
with open(SCENE) as _fh:
    LINES = _fh.read().splitlines()


def _first(pred) -> int:
    return next(k for k, line in enumerate(LINES) if pred(line.split()))


def _obj(t, typ):
    return t[0] == "0" and t[3] == str(typ)


#: the first line of each kind in the scene (0-based)
KINDS = {"sphere": _first(lambda t: _obj(t, 1)), "bond": _first(lambda t: _obj(t, 9)),
         "wall": _first(lambda t: _obj(t, 14)), "domain": _first(lambda t: t[0] == "22"),
         "flag": _first(lambda t: t[0] == "28"), "geometry": _first(lambda t: t[0] == "25"),
         "motion": _first(lambda t: t[0] == "26"), "wall list": _first(lambda t: t[0] == "27"),
         "compound": _first(lambda t: t[0] == "32"), "interaction": _first(lambda t: t[0] == "33")}
SPHERE, BOND = KINDS["sphere"], KINDS["bond"]
#: token index of: a sphere's radius, x; a bond's ends, diameter, L0
RADIUS, X = 5, LINES[SPHERE].split().index("12", 10) + 1
LEFT, RIGHT, BDIAM, BLEN = 5, 6, 7, 8


def refused(tmp_path, path, needle, *flags):
    """Run ``dembpm spt --granule PATH`` in this process, recording warnings (numpy's too): what
    :func:`check` asserts on."""
    out = tmp_path / "out"
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        with np.errstate(all="warn"):
            rc = main(["spt", "--preset", "LF", "--granule", str(path), "--out", str(out), *flags])
    return rc, out, [str(w.message) for w in caught], needle, str(path)


def check(capsys, result, *more):
    """The refusal of :func:`refused`: exit 2, one line with the file's name, its needle and
    ``more``, no output folder, no warning."""
    rc, out, caught, needle, path = result
    cap = capsys.readouterr()
    lines = cap.err.strip().splitlines()
    assert rc == 2, cap.err
    assert len(lines) == 1 and lines[0].startswith("dembpm: error: "), cap.err
    for n in (path, needle, *more):
        assert n in lines[0], (n, lines[0])
    assert not out.exists()
    assert caught == []


def _scene(tmp_path, lines=None, raw=None, name="scene.txt"):
    p = tmp_path / name
    p.write_text(raw if raw is not None else "\n".join(lines) + "\n")
    return p


def _set(k, i, value):
    lines = list(LINES)
    t = lines[k].split()
    t[i] = value
    lines[k] = " ".join(t)
    return lines


def test_the_base_scene_is_accepted():
    """The good files these cases are built from read without error (else every case below
    would pass for the wrong reason)."""
    g = from_musen(musen.read(SCENE, warn=False), preset("LF"), SCENE)
    assert len(g) > 400 and g.n_bonds > 3000


@pytest.mark.parametrize("kind", sorted(KINDS))
def test_musen_cut_in_the_middle_of_each_kind_of_line(tmp_path, capsys, kind):
    k = KINDS[kind]
    raw = "\n".join(LINES[:k] + [LINES[k][:len(LINES[k]) // 2]])
    check(capsys, refused(tmp_path, _scene(tmp_path, raw=raw), f"line {k + 1}: the last line has no line break"))


@pytest.mark.parametrize("kind", ["bond", "wall", "domain", "compound"])
def test_musen_cut_at_a_line_end_before_each_kind(tmp_path, capsys, kind):
    """Cut at the end of a line: the objects' compounds (written after them) are missing."""
    check(capsys, refused(tmp_path, _scene(tmp_path, LINES[:KINDS[kind]]), "is not defined"))


@pytest.mark.parametrize("line,i,value,needle", [
    (SPHERE, RADIUS, "nan", "radius nan m is outside the accepted range (0, 0.1] m"),
    (SPHERE, RADIUS, "inf", "radius inf m is outside"),
    (SPHERE, RADIUS, "-1e-4", "radius -0.0001 m is outside"),
    (SPHERE, RADIUS, "0", "radius 0.0 m is outside"),
    (SPHERE, RADIUS, "1e30", "radius 1e+30 m is outside"),
    (SPHERE, RADIUS, "abc", "'abc' is not a number"),
    (SPHERE, X, "nan", "are not finite numbers"),
    (SPHERE, X, "-inf", "are not finite numbers"),
    (SPHERE, X, "1e30", "from the granule's centroid; the accepted distance is at most 1 m"),
    (SPHERE, 1, "1.5", "'1.5' is not an integer"),
    (SPHERE, 1, "1" + "0" * 30, "beyond 2^62"),
    (BOND, LEFT, "3.5", "are not particle ids (integers)"),
    (BOND, LEFT, "nan", "are not particle ids"),
    (BOND, LEFT, "inf", "are not particle ids"),
    (BOND, LEFT, "1e30", "are not particle ids"),
    (BOND, LEFT, "999999", "joins particle 999999, which is not a sphere of the scene"),
    (BOND, LEFT, LINES[BOND].split()[RIGHT], "to itself"),
    (BOND, BDIAM, "nan", "diameter nan m is outside the accepted range (0, 1] m"),
    (BOND, BDIAM, "0", "diameter 0.0 m is outside"),
    (BOND, BDIAM, "-1e-4", "diameter -0.0001 m is outside"),
    (BOND, BLEN, "inf", "length L0 inf m is outside"),
    (BOND, BLEN, "0", "length L0 0.0 m is outside"),
])
def test_musen_values_out_of_range_or_inconsistent(tmp_path, capsys, line, i, value, needle):
    """Each refused with the file and the line of the value."""
    check(capsys, refused(tmp_path, _scene(tmp_path, _set(line, i, value)), needle), f"scene.txt: line {line + 1}")


def test_musen_duplicate_bond_is_refused(tmp_path, capsys):
    lines = list(LINES)
    t = lines[BOND].split()
    t[1] = "999999"                                    # a new id, the same two ends
    lines.insert(BOND + 1, " ".join(t))
    check(capsys, refused(tmp_path, _scene(tmp_path, lines),
                          f"line {BOND + 2} (bond 999999): joins spheres {LINES[BOND].split()[LEFT]} and "
                          f"{LINES[BOND].split()[RIGHT]}, as line {BOND + 1}"))


@pytest.mark.parametrize("motion,needle", [
    ("26 1 abc", "its motion (26) line is '26 1 N'"),
    ("26 1 1 0 1 0 0", "motion has 4 values for 1 interval(s)"),
    ("26 1 -2", "motion has 0 values for -2 interval(s)"),
    ("26 1 1 0 1 0 0 nan 0 0 0 0 0 0", "not finite numbers"),
    ("26 1 1 5 1 0 0 -0.01 0 0 0 0 0 0", "ends (1.0 s) before it begins (5.0 s)"),
])
def test_musen_nonsense_motion_lines(tmp_path, capsys, motion, needle):
    lines = list(LINES)
    lines[KINDS["motion"]] = motion
    check(capsys, refused(tmp_path, _scene(tmp_path, lines), needle, "--scene-plates"),
          f"scene.txt: line {KINDS['motion'] + 1}: geometry")


# ---------------------------------------------------------------- LAMMPS data files

@pytest.fixture(scope="module")
def data_text():
    g = from_musen(musen.read(SCENE, warn=False), preset("LF"), SCENE)
    return lammps.text(to_lammps(g, preset("LF")))


def _data(tmp_path, text):
    p = tmp_path / "g.data"
    p.write_text(text)
    return p


def _section(text, name):
    lines = text.splitlines()
    k = lines.index(name)
    return lines, k + 2                                    # the section's first row


def test_the_base_data_file_is_accepted(tmp_path, data_text):
    assert len(lammps.read(str(_data(tmp_path, data_text))).atom_id) > 400


@pytest.mark.parametrize("where,needle", [
    ("header", "the header does not give the number of atoms"),
    ("Atoms", "the Atoms section has"),
    ("Velocities", "the Bonds section has 0"),
    ("Bonds", "the Bonds section has"),
])
def test_lammps_cut_short_in_each_section(tmp_path, capsys, data_text, where, needle):
    lines = data_text.splitlines()
    k = 2 if where == "header" else next(j for j, x in enumerate(lines) if x.startswith(where)) + 4
    check(capsys, refused(tmp_path, _data(tmp_path, "\n".join(lines[:k]) + "\n"), needle))


@pytest.mark.parametrize("section,col,value,needle", [
    ("Atoms # bpm/sphere", 3, "nan", "radius nan m is outside"),
    ("Atoms # bpm/sphere", 3, "-5e-4", "radius -0.00025 m is outside"),
    ("Atoms # bpm/sphere", 5, "nan", "are not finite numbers"),
    ("Atoms # bpm/sphere", 5, "1e30", "the accepted distance is at most 1 m"),
    ("Atoms # bpm/sphere", 0, "1.5", "'1.5' is not an integer"),
    ("Atoms # bpm/sphere", 0, "9" * 25, "beyond 2^62"),
    ("Atoms # bpm/sphere", 2, "7", "atom types must be 1 (core)"),
    ("Bonds", 2, "999999", "bond to atom 999999, which is not in the Atoms section"),
    ("Bonds", 3, None, "to itself"),
    ("Bonds", 1, "9", "bond types must be 1..1 (core-core) for preset LF"),
    ("Bonds", 2, "2.0", "'2.0' is not an integer"),
])
def test_lammps_values_out_of_range_or_inconsistent(tmp_path, capsys, data_text, section, col, value, needle):
    lines, k = _section(data_text, section)
    t = lines[k].split()
    t[col] = t[2] if value is None else value                # None: the second end = the first (a self-bond)
    lines[k] = " ".join(t)
    check(capsys, refused(tmp_path, _data(tmp_path, "\n".join(lines) + "\n"), needle))


def test_lammps_duplicate_bond_is_refused(tmp_path, capsys, data_text):
    lines, k = _section(data_text, "Bonds")
    t = lines[k].split()
    n = int(lines[3].split()[0])                             # "M bonds"
    lines[3] = f"{n + 1} bonds"
    lines.insert(k + 1, " ".join([str(10 ** 6), t[1], t[3], t[2]]))       # the same pair, the other way round
    check(capsys, refused(tmp_path, _data(tmp_path, "\n".join(lines) + "\n"), "a pair has at most one bond"))


# ---------------------------------------------------------------- dembpm .npz templates

@pytest.fixture(scope="module")
def template(tmp_path_factory):
    g = from_musen(musen.read(SCENE, warn=False), preset("LF"), SCENE)
    p = tmp_path_factory.mktemp("tpl") / "g.npz"
    g.save(str(p))
    with np.load(p) as z:
        return {k: z[k] for k in z.files}


def _npz(tmp_path, arrays, name="t.npz"):
    p = tmp_path / name
    with open(p, "wb") as fh:
        np.savez(fh, **arrays)
    return p


def _with(arrays, **changes):
    out = dict(arrays)
    for k, v in changes.items():
        if v is None:
            del out[k]
        else:
            out[k] = v
    return out


def test_the_base_template_is_accepted(tmp_path, template):
    from dembpm.granules.agglomerate import Agglomerate
    assert Agglomerate.load(str(_npz(tmp_path, template))).n_bonds == len(template["bond_i"])


def _npz_cases():
    def meta(**kw):
        m = {"format": "dembpm-agglomerate-1", "preset": "LF", "seed": 0, "relax": "musen", **kw}
        return np.array(json.dumps(m))
    return [
        ("radius", lambda a: a["radius"][:-1], "'radius' 484: one per sphere"),
        ("radius", lambda a: np.full_like(a["radius"], np.nan), "radius nan m is outside"),
        ("radius", lambda a: a["radius"].astype(str), "holds <U"),
        ("position", lambda a: a["position"][:, :2], "array 'position' has shape"),
        ("position", lambda a: np.where(np.arange(len(a["position"]))[:, None] == 3, np.inf, a["position"]),
         "sphere 3: coordinates"),
        ("position", None, "array 'position' is missing"),
        ("material", lambda a: a["material"] + 4, "material 4 is not 0 (core) or 1 (coating)"),
        ("material", lambda a: a["material"].astype(float), "array 'material' holds float64"),
        ("bond_i", lambda a: a["bond_i"].astype(float), "array 'bond_i' holds float64 values; it must hold integers"),
        ("bond_i", lambda a: a["bond_i"] + 10 ** 6, "its first end"),
        ("bond_j", lambda a: -a["bond_j"] - 1, "its second end"),
        ("bond_j", lambda a: a["bond_i"], "to itself"),
        ("bond_type", lambda a: a["bond_type"] + 7, "type 7 is not 0"),
        ("bond_type", lambda a: a["bond_type"].astype(bool), "holds bool"),
        ("bond_length", lambda a: a["bond_length"][:5], "array 'bond_length' has 5 rows"),
        ("bond_diameter", lambda a: -a["bond_diameter"], "diameter -"),
        ("meta", lambda a: np.array("{not json"), "not a readable dembpm agglomerate template"),
        ("meta", lambda a: np.array("[1, 2]"), "not a dembpm agglomerate template (format None)"),
        ("meta", lambda a: meta(format="other"), "format 'other'"),
        ("meta", lambda a: meta(seed="x"), "seed as an integer"),
        ("meta", None, "no 'meta' entry"),
    ]


@pytest.mark.parametrize("k", range(len(_npz_cases())))
def test_npz_templates_mistyped_misshapen_or_inconsistent(tmp_path, capsys, template, k):
    name, change, needle = _npz_cases()[k]
    arrays = _with(template, **{name: None if change is None else change(template)})
    check(capsys, refused(tmp_path, _npz(tmp_path, arrays), needle))


@pytest.mark.parametrize("body,needle", [
    (b"", "not a readable dembpm agglomerate template"),
    (b"PK\x03\x04 truncated", "not a readable dembpm agglomerate template"),
    (b"0 1 1 1 5 0.000125\n", "not a readable dembpm agglomerate template"),
])
def test_npz_empty_or_not_an_archive(tmp_path, capsys, body, needle):
    p = tmp_path / "t.npz"
    p.write_bytes(body)
    check(capsys, refused(tmp_path, p, needle))


def test_npz_truncated_anywhere(tmp_path, capsys, template):
    good = _npz(tmp_path, template, "good.npz").read_bytes()
    for frac in (0.1, 0.5, 0.9, 0.999):
        p = tmp_path / "t.npz"
        p.write_bytes(good[:int(len(good) * frac)])
        check(capsys, refused(tmp_path, p, "t.npz"))


def test_npz_single_array_and_pickled_arrays(tmp_path, capsys, template):
    p = tmp_path / "t.npz"
    with open(p, "wb") as fh:
        np.save(fh, template["radius"])
    check(capsys, refused(tmp_path, p, "a single array, not an .npz archive"))
    arrays = _with(template, radius=np.array([object()] * len(template["radius"]), dtype=object))
    with open(p, "wb") as fh:
        np.savez(fh, **arrays)
    check(capsys, refused(tmp_path, p, "not a readable dembpm agglomerate template"))


def test_upper_case_suffix_is_read_as_a_template(tmp_path, capsys, template):
    """``G.NPZ`` is a template, not MUSEN text: a bad one is refused as a template."""
    arrays = _with(template, radius=template["radius"][:-1])
    check(capsys, refused(tmp_path, _npz(tmp_path, arrays, "G.NPZ"), "'radius' 484: one per sphere"))
