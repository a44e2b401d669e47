"""MUSEN text scenes (dembpm.io.musen): the shipped example MUSEN imported, exact round trips,
skipped tags named, malformed lines refused with their line number."""
import os
import warnings

import numpy as np
import pytest

from dembpm.errors import ParameterError
from dembpm.io import musen

SCENE = os.path.join(os.path.dirname(__file__), "data", "musen_spt_scene.txt")


def test_the_example_scene_reads_as_musen_imported_it():
    sc = musen.read(SCENE, warn=False)
    assert (sc.n_spheres, sc.n_bonds, sc.n_walls, len(sc.geometries), len(sc.compounds), len(sc.interactions)) \
        == (485, 3219, 4, 2, 3, 2)
    assert np.all(sc.radius == 1.25e-4) and set(sc.sphere_compound) == {"PORAVER"}
    assert np.all(sc.bond_diameter == 2.5e-4) and sc.compound_property("PORAVERBOND", "yield_strength_Pa") == 2.5e6
    # L0 is the centre distance at creation: the scene is that moment
    idx = {int(i): k for k, i in enumerate(sc.sphere_id)}
    xl = sc.position[[idx[int(i)] for i in sc.bond_left]]
    xr = sc.position[[idx[int(i)] for i in sc.bond_right]]
    assert np.allclose(np.linalg.norm(xl - xr, axis=1), sc.bond_length, rtol=1e-12, atol=0)
    punch, base = sc.geometries
    assert (punch.name, base.name) == ("Punch", "Base")
    assert punch.velocity_intervals() == [(0.0, 1.0, (0.0, 0.0, -0.01), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))]
    assert base.velocity_intervals() == []
    n = dict(zip(sc.wall_id.tolist(), sc.wall_normals()))
    assert all(np.allclose(n[w], [0, 0, 1]) for w in base.walls) and all(np.allclose(n[w], [0, 0, -1]) for w in punch.walls)
    low = float(np.min(sc.position[:, 2] - sc.radius))
    assert sc.wall_vertices[sc.wall_id == base.walls[0]][0, 0, 2] == pytest.approx(low, abs=1e-15)
    assert sc.domain == (-0.005, -0.005, -0.004, 0.005, 0.005, 0.004)
    assert sc.interactions[1][:2] == ("PORAVER", "STEEL") and sc.interactions[1][2][201] == 0.48


def _same(a, b):
    for f in ("sphere_id", "radius", "contact_radius", "sphere_activity", "position", "velocity", "angular_velocity",
              "bond_id", "bond_left", "bond_right", "bond_diameter", "bond_length", "bond_activity", "wall_id",
              "wall_vertices", "wall_velocity", "wall_activity"):
        x, y = getattr(a, f), getattr(b, f)
        assert x.dtype == y.dtype and np.array_equal(x, y), f
    assert (a.orientation is None) == (b.orientation is None)
    if a.orientation is not None:
        assert np.array_equal(a.orientation, b.orientation)
    assert a.sphere_compound == b.sphere_compound and a.bond_compound == b.bond_compound
    assert a.wall_compound == b.wall_compound and a.compounds == b.compounds and a.interactions == b.interactions
    assert a.geometries == b.geometries and a.domain == b.domain and a.verbatim == b.verbatim and a.time == b.time


def test_round_trip_is_exact(tmp_path):
    a = musen.read(SCENE, warn=False)
    a.velocity[3] = [1e-3 / 3, -2.0 ** -40, 7.0]                      # values with every bit in use
    a.position[0, 0] = np.nextafter(a.position[0, 0], 1.0)
    p = str(tmp_path / "out.txt")
    musen.write(p, a)
    b = musen.read(p, warn=False)
    _same(a, b)
    assert musen.text(b) == (tmp_path / "out.txt").read_text()         # written again: the same text
    assert not [f for f in os.listdir(tmp_path) if f.startswith(".tmp")]


SPHERE = "0 {id} 1 1 5 0.000125 0.000125 23 P 24 0 1e+300 2 0 12 {x} 0 0 15 0 0 0"
COMPOUNDS = "32 P Poraver 0 792.4\n32 B Bond"


def _file(tmp_path, *lines):
    p = tmp_path / "s.txt"
    p.write_text("\n".join(lines) + "\n")
    return str(p)


def test_skipped_tags_are_named_and_kept_lines_written_back(tmp_path):
    p = _file(tmp_path, SPHERE.format(id=0, x=0.0) + " 18 2.5 20 1 2 3", SPHERE.format(id=1, x=3e-4),
              "0 2 1 9 5 0 1 0.00025 0.0003 23 B 24 0 1e+300 2 0 12 1 2 3 43 0",
              "99 something new", "34 MIX Mix 0 P 0.00025 0.00025 1", "32 P Poraver 0 792.4 7 5e8", "32 B Bond")
    with pytest.warns(UserWarning) as rec:
        sc = musen.read(p)
    msg = str(rec[0].message)
    assert "18 (force magnitude)" in msg and "20 (force)" in msg and "unknown scene tag 99" in msg
    assert "bonds not kept: 12 (coordinates), 43 (total torque)" in msg
    assert sc.n_spheres == 2 and sc.n_bonds == 1 and sc.compounds["P"]["properties"] == {0: 792.4, 7: 5e8}
    out = str(tmp_path / "o.txt")
    musen.write(out, sc)
    text = (tmp_path / "o.txt").read_text()
    assert "99 something new" in text and "34 MIX Mix 0 P 0.00025 0.00025 1" in text


@pytest.mark.parametrize("bad,needle", [
    (SPHERE.format(id=0, x="abc"), "line 1: 'abc' is not a number"),
    ("0 0 1 1 5 0.000125", "line 1: expected 2 more value(s)"),
    (SPHERE.format(id=0, x=0) + " 77 1", "line 1: unknown object tag 77"),
    ("x 1 2", "line 1: a line starts with an integer tag"),
    ("0 5 1 1 23 P 2 0 12 0 0 0", "line 1: object 5 of type 1 without its geometry"),
])
def test_malformed_lines_are_refused_with_their_number(tmp_path, bad, needle):
    with pytest.raises(ParameterError, match=needle.replace("(", r"\(").replace(")", r"\)")):
        musen.read(_file(tmp_path, bad), warn=False)


def test_inconsistent_scenes_are_refused(tmp_path):
    two = [SPHERE.format(id=0, x=0.0), SPHERE.format(id=1, x=3e-4), COMPOUNDS]
    with pytest.raises(ParameterError, match="line 2: object id 0 is used twice"):
        musen.read(_file(tmp_path, SPHERE.format(id=0, x=0.0), SPHERE.format(id=0, x=1e-3), COMPOUNDS), warn=False)
    with pytest.raises(ParameterError, match="line 5: bond 2 joins particle 7"):
        musen.read(_file(tmp_path, *two, "0 2 1 9 5 0 7 0.00025 0.0003 23 B 24 0 1e+300 2 0"), warn=False)
    with pytest.raises(ParameterError, match="lists wall id"):
        musen.read(_file(tmp_path, *two, "25 Punch K 0 0 0 0 0", "26 0 0", "27 1 99"), warn=False)
    with pytest.raises(ParameterError, match="not a UTF-8 text file"):
        p = tmp_path / "bin.txt"
        p.write_bytes(b"\xff\xfe\x00")
        musen.read(str(p))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert musen.read(_file(tmp_path, *two)).n_spheres == 2          # nothing skipped: no warning
