"""SPT and MPT end to end on small, fast settings; results written and read back."""
import json
import os

import numpy as np
import pytest

from dembpm.scenarios import MPT, SPT, Result


@pytest.fixture(scope="module")
def spt_result(tmp_path_factory):
    r = SPT("LF", seed=1, velocity=0.2, max_strain=0.25, outputs=60).run()
    folder = tmp_path_factory.mktemp("spt")
    return r, r.write(str(folder)), str(folder)


def test_spt_summary(spt_result):
    r, paths, _ = spt_result
    s = r.summary
    for k in ("crushing_force_N", "crushing_displacement_m", "crushing_rule", "stiffness_N_per_m",
              "energy_absorbed_J", "broken_bonds", "n_particles", "n_bonds", "steps", "dt_s", "wall_time_s",
              "quasi_static_ratio"):
        assert k in s
    assert s["crushing_force_N"] > 1.0 and 0 < s["crushing_displacement_m"] < 0.25 * s["granule_height_m"] * 1.01
    assert s["broken_bonds"] > 0 and s["stiffness_N_per_m"] > 0
    u, F = r.series["displacement_m"], r.series["punch_force_N"]
    assert s["energy_absorbed_J"] == pytest.approx(np.sum(0.5 * (F[1:] + F[:-1]) * np.diff(u)))
    assert u[-1] == pytest.approx(0.25 * s["granule_height_m"], rel=0.02)
    # the last-step force (MUSEN's) scatters about the interval mean but follows the same curve
    last = r.series["punch_force_last_step_N"]
    assert not np.array_equal(last, F) and abs(np.mean(last) - np.mean(F)) < 0.1 * np.max(F)


def test_spt_files_read_back(spt_result):
    r, paths, folder = spt_result
    back = Result.read(folder)
    for k, v in r.series.items():
        assert np.array_equal(np.asarray(v, float), back.series[k]), k
    assert back.summary == json.loads(json.dumps(r.summary))
    assert np.array_equal(back.broken_bonds["bond"], r.broken_bonds["bond"])
    assert list(back.broken_bonds["cause"]) == list(r.broken_bonds["cause"])
    assert back.config["preset"] == "LF" and back.config["preset_values"]["bonds"]["core-core"]["breakage_strain"] == 0.0033
    assert not [f for f in os.listdir(folder) if f.startswith(".tmp-")]      # atomic writes left nothing behind


def test_small_mpt(tmp_path):
    m = MPT("LF", n_agglomerates=8, cylinder_diameter=7e-3, height=4e-3, velocity=0.5, displacement=1.5e-3,
            threshold=5.0, seed=2, outputs=40)
    r = m.run()
    s = r.summary
    assert s["n_agglomerates"] == 8 and s["n_particles"] == 8 * 485
    assert np.isfinite(s["threshold_displacement_m"]) and s["threshold_bed_height_m"] < s["initial_bed_height_m"]
    k = np.nonzero(np.isfinite(r.series["strain"]))[0][0]
    assert r.series["punch_force_N"][k] >= 5.0 and r.series["strain"][k] == 0.0
    assert r.series["stress_Pa"][k] == pytest.approx(r.series["punch_force_N"][k] / (np.pi * 0.0035 ** 2))
    assert s["overlap_policy"] == "continue" and r.config["overlap_policy"] == "continue"     # (48c)
    assert s["through_wall_particles"] == int(r.series["through_wall"][-1]) <= s["removed_particles"]
    assert s["overlap_max_rel_largest"] == pytest.approx(float(np.max(r.series["overlap_max_rel"])))
    r.write(str(tmp_path))
    assert Result.read(str(tmp_path)).kind == "MPT"


def test_resume_after_a_stop_is_bitwise_the_uninterrupted_run(tmp_path):
    from dembpm.errors import Interrupted
    from dembpm.scenarios.runner import resume
    kw = dict(seed=4, velocity=0.2, max_strain=0.15, outputs=40)
    full = SPT("LF", **kw).run()
    ck = str(tmp_path / "ck.npz")
    with pytest.raises(Interrupted) as ei:
        SPT("LF", **kw).run(checkpoint=ck, checkpoint_every=7, stop_after=1500)
    assert ei.value.state["sim"].step < full.summary["steps"]
    again = resume(ck, checkpoint_every=7)
    for k, v in full.series.items():
        assert np.array_equal(v, again.series[k]), k
    for k in ("crushing_force_N", "crushing_displacement_m", "broken_bonds", "steps", "energy_absorbed_J"):
        assert full.summary[k] == again.summary[k]
    assert np.array_equal(full.broken_bonds["step"], again.broken_bonds["step"])
    assert np.array_equal(full.broken_bonds["strain"], again.broken_bonds["strain"])


def test_hdf5_and_paraview_files(spt_result):
    import xml.etree.ElementTree as ET
    from dembpm.io.hdf5 import read_results
    r, paths, folder = spt_result
    h = read_results(paths["hdf5"])
    assert h["kind"] == "SPT" and h["config"]["seed"] == 1 and h["summary"]["dt_s"] == r.summary["dt_s"]
    for k, v in r.series.items():
        assert np.array_equal(h["series"][k], v), k
    assert np.array_equal(h["broken_bonds"]["bond"], r.broken_bonds["bond"])
    assert len(h["snapshots"]) == len(r.snapshots) >= 2
    last = h["snapshots"][-1]
    assert np.array_equal(last["position"], r.snapshots[-1]["position"]) and last["step"] == r.summary["steps"]
    pvd = ET.parse(os.path.join(folder, "paraview", "particles.pvd")).getroot()
    files = [d.get("file") for d in pvd.iter("DataSet")]
    assert len(files) == len(r.snapshots)
    for f in files:
        root = ET.parse(os.path.join(folder, "paraview", f)).getroot()
        piece = next(root.iter("Piece"))
        assert int(piece.get("NumberOfPoints")) == r.summary["n_particles"]
        assert {a.get("Name") for a in root.iter("DataArray")} >= {"radius", "velocity", "angular_velocity",
                                                                     "force", "material"}
    bonds = ET.parse(os.path.join(folder, "paraview", "bonds_00000.vtp")).getroot()
    assert int(next(bonds.iter("Piece")).get("NumberOfLines")) == r.summary["n_bonds"]
    # walls: one disc per plate, in the plate's plane at the time of the snapshot (the punch moves)
    walls = [d.get("file") for d in ET.parse(os.path.join(folder, "paraview", "walls.pvd")).getroot().iter("DataSet")]
    assert len(walls) == len(r.snapshots)
    for f, snap in zip((walls[0], walls[-1]), (r.snapshots[0], r.snapshots[-1])):
        root = ET.parse(os.path.join(folder, "paraview", f)).getroot()
        assert int(next(root.iter("Piece")).get("NumberOfPolys")) == 2
        z = _points(root)[:, 2]
        n = len(z) // 2
        assert np.allclose(z[:n], snap["wall_position"][0, 2], rtol=0, atol=1e-12)       # base
        assert np.allclose(z[n:], snap["wall_position"][1, 2], rtol=0, atol=1e-12)       # punch
    assert r.snapshots[-1]["wall_position"][1, 2] < r.snapshots[0]["wall_position"][1, 2]


def _points(root):
    import base64
    arr = next(a for a in root.iter("DataArray") if a.get("Name") == "Points")
    raw = base64.b64decode(arr.text)[4:]
    return np.frombuffer(raw, dtype=np.float64).reshape(-1, 3)


def test_cylinder_wall_surface():
    """A cylinder wall is drawn as its surface: every point at the cylinder's radius from its axis,
    spanning the plates along the axis; plates are discs of the cylinder's radius."""
    from dembpm.io.vtk import SEGMENTS, wall_surfaces
    snap = {"position": np.array([[0.0, 0.0, 1e-3], [1e-3, 0.0, 2e-3]]), "radius": np.array([2e-4, 2e-4]),
            "wall_kind": np.array([0, 1, 0]), "wall_position": np.array([[0, 0, 0.0], [0, 0, 0.0], [0, 0, 4e-3]]),
            "wall_axis": np.array([[0, 0, 1.0], [0, 0, 1.0], [0, 0, -1.0]]), "wall_radius": np.array([0, 5e-3, 0])}
    pts, polys, ids = wall_surfaces(snap)
    assert ids.count(1) == SEGMENTS and ids.count(0) == 1 and ids.count(2) == 1
    cyl = np.unique(np.concatenate([polys[k] for k in range(len(ids)) if ids[k] == 1]))
    assert np.allclose(np.hypot(pts[cyl, 0], pts[cyl, 1]), 5e-3, rtol=1e-12)
    assert pts[cyl, 2].min() <= 0.0 and pts[cyl, 2].max() >= 4e-3
    disc = polys[ids.index(2)]
    assert np.allclose(np.hypot(pts[disc, 0], pts[disc, 1]), 5e-3, rtol=1e-12) and np.allclose(pts[disc, 2], 4e-3)


def test_spt_domain_leaves_room_for_ejected_fragments():
    """Fragments pushed sideways are a result: the domain reaches 10 granule diameters to each
    side of the granule (the engine's default would stop the run ~10 particle diameters out)."""
    from dembpm.granules.presets import preset
    from dembpm.scenarios.spt import LATERAL
    sim, g, height = SPT(preset("LF", **{"structure.outer_diameter": 1.0e-3}), seed=1).build()
    lo, hi = sim.domain
    c = g.position.mean(axis=0)
    D = float(np.ptp(g.position[:, 0])) + 2 * float(g.radius.max())
    assert np.all(c[:2] - lo[:2] >= LATERAL * D * 0.999) and np.all(hi[:2] - c[:2] >= LATERAL * D * 0.999)
    zlo = float(np.min(g.position[:, 2] - g.radius))
    assert lo[2] < zlo and hi[2] > zlo + height


def test_spt_plot_draws_the_matching_experimental_curve(tmp_path, monkeypatch):
    import dembpm.data.curves as curves
    from dembpm.scenarios import Result, plots
    asked = []
    real = curves.curve
    monkeypatch.setattr(curves, "curve", lambda name: asked.append(name) or real(name))
    series = {"displacement_m": np.array([0.0, 1e-4, 2e-4]), "punch_force_N": np.array([0.0, 1.0, 2.0])}
    for preset_name, want in (("uncoated", "uncoated"), ("LF", "coated"), ("HF-A", "coated")):
        r = Result("SPT", series, {}, {"crushing_displacement_m": 2e-4, "crushing_force_N": 2.0}, {"preset": preset_name})
        plots.spt_plot([r], str(tmp_path / f"{preset_name}.png"))
        assert asked[-1] == want


@pytest.mark.parametrize("pour", ["spheres", "granules"])
def test_poured_bed_settles_before_the_punch_moves(pour):
    """bed="poured": a loose pile of non-touching granules falls and settles under gravity in the
    cylinder (pour="spheres": as one sphere each first, then as bonded granules); the punch starts
    on the bed's top once the granules' centre-of-mass kinetic energy is below the stated fraction
    of the potential energy released.  (Small free-packed 1 mm granules keep it short.)"""
    from dembpm.granules.presets import preset
    from dembpm.scenarios import MPT
    from dembpm.scenarios.pour import centre_of_mass_kinetic_energy
    p = preset("LF", **{"structure.outer_diameter": 1.0e-3, "structure.packing": "free"})
    m = MPT(p, n_agglomerates=3, cylinder_diameter=2.6e-3, height=3e-3, velocity=0.1, displacement=0.05e-3,
            threshold=0.5, seed=2, outputs=10, snapshots=0, bed="poured", settled_fraction=0.05, pour=pour)
    st = m.start()
    sim, rep = st["sim"], st["specimen_report"]["poured"]
    assert rep["pour"] == pour and ("spheres_stage" in rep) == (pour == "spheres")
    group = np.repeat(np.arange(3), 41)
    ke = centre_of_mass_kinetic_energy(sim.mass, sim.velocity, group, 3)
    assert ke == pytest.approx(rep["kinetic_energy_centres_of_mass_J"], rel=1e-12)
    own = rep["granules_stage"]["potential_energy_released_J"]          # the granules' own stage
    assert own > 0 and ke < 0.05 * own
    assert rep["settling_steps"] >= rep["granules_stage"]["steps"] == sim.step > 0
    if pour == "spheres":          # the spheres fell first: the energy is counted from the loose pile
        s1 = rep["spheres_stage"]
        assert s1["n_particles"] == 3 and s1["steps"] > 0
        assert rep["potential_energy_released_J"] > s1["potential_energy_released_J"] > 0
        assert rep["settling_steps"] == s1["steps"] + sim.step
    assert sim.n_particles == 3 * 41 and st["specimen_report"]["n_agglomerates"] == 3
    assert rep["mass_kg"] == pytest.approx(np.sum(sim.mass) / p.mass_scaling, rel=1e-9)
    x, r = sim.position, sim.radius
    assert np.all(np.hypot(x[:, 0], x[:, 1]) + r <= 1.3e-3 * (1 + 0.02))     # inside the cylinder
    assert np.all(x[:, 2] - r >= -0.02 * 2 * r.max())                         # on or above the base
    top = float(np.max(x[:, 2] + r))
    assert rep["bed_height_m"] == top and sim.wall_position[2, 2] == top
    assert sim.wall_velocity[2].tolist() == [0.0, 0.0, -0.1] and sim.outputs == []
    assert sim.gravity.tolist() == [0.0, 0.0, -9.81]       # poured at g, compressed at g / mass scaling again
    assert st["specimen_report"]["template_at_rest"]["broken_bonds"] == 0
    assert 0.05 < rep["packing_fraction"] < 0.7           # measured 0.15 for these three granules
    from dembpm.scenarios.runner import execute           # the compression runs on
    execute(st)
    res = m.result(st)
    assert res.series["displacement_m"][-1] == pytest.approx(0.05e-3, rel=0.05)
    assert res.summary["specimen"]["poured"]["bed_height_m"] == top


def test_suspect_runs_warn_in_the_summary():
    """A granule without bonds, and a punch that moves more than 1 % of a sphere radius per step,
    run (their results can be computed) but say so in summary.json's warnings; a sound run does not."""
    import dataclasses
    from dembpm.granules.agglomerate import generate
    from dembpm.granules.presets import preset
    small = preset("LF", **{"structure.outer_diameter": 1.0e-3, "structure.packing": "free"})
    g = generate(small, seed=1)
    none = np.zeros(0, np.int64)
    loose = dataclasses.replace(g, bond_i=none, bond_j=none, bond_type=none, bond_diameter=np.zeros(0),
                                bond_length=np.zeros(0))
    sound = SPT(small, granule=g, velocity=0.5, max_strain=0.05, outputs=10).run().summary
    assert not [w for w in sound["warnings"] if "no bonds" in w or "per time step" in w], sound["warnings"]
    r = SPT(small, granule=loose, velocity=0.5, max_strain=0.05, outputs=10).run().summary
    assert r["n_bonds"] == 0 and any("the granule has no bonds" in w for w in r["warnings"]), r["warnings"]
    fast = SPT(small, granule=g, velocity=20.0, max_strain=0.05, outputs=2).run().summary
    rel = 20.0 * fast["dt_s"] / float(g.radius.min())
    assert rel > 0.01 and any(f"{100 * rel:.3g} % of the smallest sphere radius per time step" in w
                              for w in fast["warnings"]), fast["warnings"]


def test_contacts_between_bonded_spheres_follow_the_preset_setting():
    """The preset's ``contacts_between_bonded`` reaches the engine: off, a run is bitwise the run of
    the engine's own switch off, and differs from the default (on) — the granule's bonded spheres
    overlap, so their contacts push where they are on."""
    from dembpm.granules.agglomerate import generate
    from dembpm.granules.presets import preset
    from dembpm.scenarios.setup import simulation
    p = preset("LF", **{"structure.outer_diameter": 1.0e-3})
    off = p.override(contacts_between_bonded=False)
    assert p.contacts_between_bonded is True and off.to_dict()["contacts_between_bonded"] is False
    g = generate(p, seed=1)
    runs = {}
    for name, sim in (("on", simulation(g, p)), ("off", simulation(g, off)),
                      ("engine off", simulation(g, p, contacts_between_bonded=False))):
        sim.run(20)
        runs[name] = (sim.contacts_between_bonded, np.array(sim.position), np.array(sim.force))
    assert [runs[k][0] for k in ("on", "off", "engine off")] == [True, False, False]
    assert np.array_equal(runs["off"][1], runs["engine off"][1]) and np.array_equal(runs["off"][2], runs["engine off"][2])
    assert not np.allclose(runs["on"][2], runs["off"][2], rtol=1e-3, atol=0.0)
