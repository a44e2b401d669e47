"""Granules from files (dembpm.granules.external): MUSEN scenes and dembpm templates as SPT granules."""
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from dembpm.errors import ParameterError
from dembpm.granules.agglomerate import generate
from dembpm.granules.external import from_musen, load_granule, musen_parameters
from dembpm.granules.presets import preset
from dembpm.io import musen

SCENE = os.path.join(os.path.dirname(os.path.dirname(__file__)), "io", "data", "musen_spt_scene.txt")


def test_musen_scene_as_a_template_keeps_its_geometry_and_bonds():
    sc = musen.read(SCENE, warn=False)
    g = load_granule(SCENE, preset("LF"))
    assert len(g) == 485 and g.n_bonds == 3219 and np.all(g.material == 0) and np.all(g.bond_type == 0)
    assert np.allclose(g.position.mean(axis=0), 0.0, atol=1e-18)
    assert np.array_equal(g.position, sc.position - sc.position.mean(axis=0))
    assert np.array_equal(g.bond_length, sc.bond_length) and np.array_equal(g.bond_diameter, sc.bond_diameter)
    d = np.linalg.norm(g.position[g.bond_i] - g.position[g.bond_j], axis=1)
    assert np.allclose(d, g.bond_length, rtol=1e-12)              # L0 from the file: bonds start unstrained
    p = musen_parameters(sc)
    assert p["compounds"]["PORAVERBOND"]["yield_strength_Pa"] == 2.5e6
    assert p["interactions"]["PORAVER-STEEL"]["sliding_friction"] == 0.48


def test_a_broken_bond_in_the_scene_is_left_out_and_compounds_must_match():
    sc = musen.read(SCENE, warn=False)
    sc.bond_activity[5, 1] = 0.0                                   # ended before the scene's time point
    assert from_musen(sc, preset("LF")).n_bonds == 3218
    sc.sphere_compound[0] = "WAXY"
    sc.compounds["WAXY"] = {"name": "Waxy", "properties": {}}
    with pytest.raises(ParameterError, match="'WAXY' matches none of preset LF's materials"):
        from_musen(sc, preset("LF"))


def test_npz_template_and_missing_files(tmp_path):
    p = preset("LF")
    g = generate(p, seed=2)
    f = str(tmp_path / "g.npz")
    g.save(f)
    h = load_granule(f, p)
    assert np.array_equal(h.position, g.position) and np.array_equal(h.bond_i, g.bond_i)
    with pytest.raises(ParameterError, match="no such file"):
        load_granule(str(tmp_path / "none.txt"), p)


def test_cli_spt_on_the_musen_scene(tmp_path):
    out = tmp_path / "spt"
    r = subprocess.run([sys.executable, "-m", "dembpm.cli", "spt", "--granule", SCENE, "--max-strain", "0.05",
                        "--outputs", "10", "--snapshots", "0", "--out", str(out)], capture_output=True, text=True,
                       timeout=600)
    assert r.returncode == 0, r.stderr
    doc = json.loads((out / "summary.json").read_text())
    assert doc["summary"]["n_particles"] == 485 and doc["summary"]["n_bonds"] == 3219
    assert doc["config"]["granule_file"] == os.path.abspath(SCENE) and doc["summary"]["status"] == "finished"


@pytest.mark.parametrize("name", ["LF", "HF-A"])
def test_a_granule_through_musen_text_and_back(name, tmp_path):
    p = preset(name)
    g = generate(p, seed=1)
    f = str(tmp_path / "g.txt")
    from dembpm.granules.external import save_granule
    save_granule(f, g, p)
    sc = musen.read(f)                                             # nothing skipped: no warning (filterwarnings=error)
    assert sc.compounds["PORAVER"]["properties"][0] == pytest.approx(p.core.density * p.mass_scaling)
    h = load_granule(f, p)
    assert len(h) == len(g) and np.array_equal(h.radius, g.radius) and np.array_equal(h.material, g.material)
    assert np.array_equal(h.bond_i, g.bond_i) and np.array_equal(h.bond_j, g.bond_j)
    assert np.array_equal(h.bond_type, g.bond_type) and np.array_equal(h.bond_length, g.bond_length)
    # re-centred on the mean of the sphere centres (a generated granule is centred on another centroid)
    assert np.allclose(h.position, g.position - g.position.mean(axis=0), rtol=0, atol=1e-18)


def test_a_config_names_the_granule_file_relative_to_itself(tmp_path):
    import shutil
    from dembpm.scenarios.config import load, scenario_from
    shutil.copy(SCENE, tmp_path / "mine.txt")
    cfg = tmp_path / "c.toml"
    cfg.write_text('[scenario]\nkind = "spt"\n[granule]\nfile = "mine.txt"\n')
    scen = scenario_from(load(str(cfg)))
    assert len(scen.granule) == 485 and scen.granule.n_bonds == 3219
    cfg.write_text('[scenario]\nkind = "spt"\n[granule]\nfile = "none.txt"\n')
    with pytest.raises(ParameterError, match="no such file"):
        scenario_from(load(str(cfg)))


def test_an_mpt_of_an_external_granule():
    from dembpm.scenarios import MPT
    g = load_granule(SCENE, preset("LF"))
    m = MPT("LF", n_agglomerates=2, cylinder_diameter=6e-3, height=6e-3, displacement=1e-5, granule=g)
    sim, spec = m.build()
    assert sim.n_particles == 2 * 485 and sim.n_bonds == 2 * 3219
    assert np.array_equal(np.sort(spec.radius[:485]), np.sort(g.radius))
