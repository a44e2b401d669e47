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
def test_a_granule_through_musen_text_and_back(name, tmp_path, shared_granule):
    p = preset(name)
    g = shared_granule(name)                                       # generate(p, seed=1)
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


def test_scene_plates_are_the_scenes_geometries_in_the_granules_frame():
    from dembpm.granules.external import scene_plates
    sc = musen.read(SCENE, warn=False)
    pl = scene_plates(sc)
    zc = sc.position.mean(axis=0)[2]
    assert (pl.base_name, pl.punch_name, pl.compound) == ("Base", "Punch", "STEEL")
    z = {g.name: sc.wall_vertices[[k for k, w in enumerate(sc.wall_id) if w in g.walls]][:, :, 2]
         for g in sc.geometries}
    assert np.ptp(z["Base"]) == 0 and np.ptp(z["Punch"]) == 0
    assert pl.base_z == z["Base"][0, 0] - zc and pl.punch_z == z["Punch"][0, 0] - zc
    assert pl.base_z == pytest.approx(-1.1333e-3 - zc, abs=1e-10)
    assert pl.punch_speed == 0.01                                      # the scene's motion: -0.01 m/s along z
    g = from_musen(sc, preset("LF"))
    lo, hi = np.min(g.position[:, 2] - g.radius), np.max(g.position[:, 2] + g.radius)
    assert abs(pl.base_z - lo) < 1e-9 and abs(pl.punch_z - hi) < 1e-9  # MUSEN put them on the extremes
    moved = musen.read(SCENE, warn=False)
    top = [k for k, w in enumerate(moved.wall_id) if w in moved.geometries[0].walls]
    moved.wall_vertices[top, :, 2] += 1e-4                             # lift the punch 0.1 mm
    assert scene_plates(moved).punch_z == pytest.approx(pl.punch_z + 1e-4, abs=1e-15)
    moved.wall_vertices[top[0], 0, 2] += 1e-5                          # no longer one plane
    with pytest.raises(ParameterError, match="not one plane normal to z"):
        scene_plates(moved)
    still = musen.read(SCENE, warn=False)
    still.geometries[0].motion = ["0", "0"]
    with pytest.raises(ParameterError, match="one moving geometry"):
        scene_plates(still)


def test_scene_plates_run_the_spt_the_scene_describes(tmp_path):
    """The example's plates lie on the granule's extremes and its punch moves at the study's
    10 mm/s: the SPT on them is the default SPT of that granule (plates ~1e-11 m apart); a punch
    lifted 20 µm loads the granule 20 µm of travel later."""
    from dembpm.granules.external import load_external
    from dembpm.scenarios import SPT
    ext = load_external(SCENE, preset("LF"), plates="scene")
    kw = dict(max_strain=0.03, outputs=40, snapshots=0)
    r0 = SPT("LF", granule=ext.granule, velocity=0.01, **kw).run()
    r1 = SPT("LF", granule=ext.granule, velocity=ext.plates.punch_speed,
             plates=(ext.plates.base_z, ext.plates.punch_z), **kw).run()
    F0, F1 = r0.series["punch_force_N"], r1.series["punch_force_N"]
    assert F0[-1] > 1.0 and np.allclose(F1, F0, rtol=1e-3, atol=1e-3 * F0.max())
    r2 = SPT("LF", granule=ext.granule, velocity=0.01, plates=(ext.plates.base_z, ext.plates.punch_z + 2e-5),
             **kw).run()

    def onset(r):                                   # first recorded displacement with a real load
        return r.series["displacement_m"][np.argmax(r.series["punch_force_N"] > 0.2)]
    du = np.diff(r0.series["displacement_m"])[0]
    assert r2.series["punch_force_N"].max() > 0.2
    assert abs(onset(r2) - onset(r0) - 2e-5) <= 1.01 * du


def test_scene_materials_are_applied_and_a_preset_survives_musen_text(tmp_path):
    from dembpm.granules.external import preset_from_musen, save_granule
    lf = preset("LF")
    p, changes, notes = preset_from_musen(musen.read(SCENE, warn=False), lf)
    assert p.to_dict() == lf.to_dict()              # the study's scene holds the LF preset's values
    assert changes["bond.core-core.yield_stress"] == 2.5e6 and changes["bond.core-core.normal_strength"] == np.inf
    assert any("mass scaling 100" in n for n in notes) and any("bond law" in n for n in notes)
    # another parameter point written by to_musen and read back onto the plain LF preset
    q = lf.override(**{"core_youngs_modulus": 7.7e8, "core.poisson_ratio": 0.27, "core.density": 650.0,
                       "bond.core-core.yield_stress": 3.1e6, "pair.poraver-steel.sliding_friction": 0.33,
                       "pair.poraver-poraver.restitution": 0.42, "pair.poraver-steel.rolling_friction": 0.05})
    f = str(tmp_path / "g.txt")
    save_granule(f, generate(q, seed=1), q)
    back, _, _ = preset_from_musen(musen.read(f), lf)
    assert back.core.youngs_modulus == 7.7e8 and back.bonds["core-core"].youngs_modulus == 7.7e8
    assert back.core.poisson_ratio == 0.27 and back.core.density == pytest.approx(650.0, rel=1e-15)
    assert back.bonds["core-core"].yield_stress == 3.1e6
    assert back.pairs[("poraver", "steel")].sliding_friction == 0.33
    assert back.pairs[("poraver", "steel")].rolling_friction == 0.05
    assert back.pairs[("poraver", "poraver")].restitution == 0.42
    assert back.bonds["core-core"].law == lf.bonds["core-core"].law       # not in the file: the preset's


def test_cli_scene_plates_and_materials_end_to_end(tmp_path):
    out = tmp_path / "spt"
    r = subprocess.run([sys.executable, "-m", "dembpm.cli", "spt", "--granule", SCENE, "--scene-plates",
                        "--scene-materials", "--max-strain", "0.03", "--outputs", "10", "--snapshots", "0",
                        "--out", str(out)], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    assert "plates from the scene: Base" in r.stdout and "materials from the scene" in r.stdout
    doc = json.loads((out / "summary.json").read_text())
    assert doc["config"]["plates"]["punch_speed_m_per_s"] == 0.01 and doc["config"]["velocity_m_per_s"] == 0.01
    assert doc["config"]["materials"]["applied"]["pair.poraver-steel.sliding_friction"] == 0.48
    for args, msg in ((["--scene-plates"], "needs --granule"),
                      (["--granule", SCENE, "--scene-plates", "--velocity", "0.1"], "--velocity with --scene-plates")):
        r = subprocess.run([sys.executable, "-m", "dembpm.cli", "spt", *args, "--out", str(tmp_path / "x")],
                           capture_output=True, text=True, timeout=120)
        assert r.returncode == 2 and msg in r.stderr and not (tmp_path / "x").exists()


def test_config_takes_the_scenes_plates_and_materials(tmp_path):
    import shutil
    from dembpm.scenarios.config import load, scenario_from
    shutil.copy(SCENE, tmp_path / "scene.txt")
    cfg = tmp_path / "c.toml"
    sc = musen.read(SCENE, warn=False)
    sc.compounds["PORAVERBOND"]["properties"][15] = 4.0e6          # another bond yield strength
    musen.write(str(tmp_path / "scene.txt"), sc)
    cfg.write_text('[scenario]\nkind = "spt"\n[granule]\nfile = "scene.txt"\nplates = "scene"\nmaterials = "scene"\n')
    scen = scenario_from(load(str(cfg)))
    assert scen.velocity == 0.01 and scen.plates is not None and scen.plates[0] < 0 < scen.plates[1]
    assert scen.preset.bonds["core-core"].yield_stress == 4.0e6
    for text, msg in (('plates = "scene"\n[spt]\nvelocity_m_per_s = 0.1\n', "punch moves as the scene says"),
                      ('materials = "mine"\n', 'must be "preset" or "scene"')):
        cfg.write_text(f'[scenario]\nkind = "spt"\n[granule]\nfile = "scene.txt"\n{text}')
        with pytest.raises(ParameterError, match=msg):
            load(str(cfg))
    cfg.write_text('[scenario]\nkind = "mpt"\n[granule]\nfile = "scene.txt"\nplates = "scene"\n')
    with pytest.raises(ParameterError, match="spt scenario only"):
        load(str(cfg))
