"""A generated granule left alone (theory.md, section 7; the release check of `dembpm agglomerate
--settle`): at the study's parameters and time step it must not break up or swell by itself.

Measured (seed 1, 20 000 steps of 5e-8 s, free): LF 0 of 3147 bonds broke, +0.12 % diameter;
uncoated 0 of 2682, +0.09 %; HF-A 121 of 8746 (1.4 %), +0.24 %.  HF-B loses every core–core
bond (2174 of 8746): its core-bond breakage strain 5e-5 lies below the strain any pre-stressed
packing takes on release — a property of the study's HF-B set, not tested here as a bound."""
import pytest

from dembpm.granules.agglomerate import generate
from dembpm.granules.presets import preset
from dembpm.scenarios.release import settle


def _release_bounds(get, name, steps=20000):
    p = preset(name)
    g = get(name)                                                        # generate(p, seed=1)
    assert g.relax == "force-biased"
    r = settle(g, p, steps=steps, dt=5e-8)
    assert abs(r["diameter_m"] / r["nominal_diameter_m"] - 1) <= 0.02     # as generated
    assert r["broken_fraction"] <= 0.05
    assert r["diameter_change_rel"] <= 0.05
    return r


def test_study_lf_granule_survives_release(shared_granule):
    r = _release_bounds(shared_granule, "LF")
    assert r["broken_bonds"] == 0 and r["diameter_change_rel"] < 0.005     # measured 0 and 0.12 %
    assert r["overlap_mean_rel"] > 0.5 * r["overlap_mean_rel_start"]      # it stays pre-stressed


@pytest.mark.slow
@pytest.mark.parametrize("name", ["HF-A", "uncoated"])
def test_study_granules_survive_release(name, shared_granule):
    _release_bounds(shared_granule, name)


def test_free_relaxed_lf_granule_stays_intact():
    p = preset("LF")
    r = settle(generate(p, seed=1, relax_mode="free"), p, steps=3000, dt=5e-8)
    assert r["broken_bonds"] == 0 and r["micro_crack_events"] == 0
    assert r["overlap_max_rel"] < 2e-3 and abs(r["diameter_change_rel"]) < 1e-4


def test_confined_packing_prestresses_and_cracks():
    """Overlap relaxation confined to the sphere leaves few but deep overlaps (~15 % of d): most
    bonds break on release — why it is not the study's packing although equally pre-stressed."""
    p = preset("LF")
    r = settle(generate(p, seed=1, relax_mode="confined"), p, steps=3000, dt=5e-8)
    assert r["broken_bonds"] > 0.1 * r["n_bonds"]


def test_free_relaxed_hf_granule_stays_intact():
    p = preset("HF-A")
    r = settle(generate(p, seed=1, relax_mode="free"), p, steps=1000, dt=5e-8)
    assert r["broken_bonds"] == 0 and r["micro_crack_events"] == 0


def test_template_at_rest_keeps_its_bonds_and_no_longer_swells(shared_granule):
    """(44d): the LF granule after 2 ms of release, taken at rest, keeps every bond and its L0 as
    generated, is centred, and left free again barely moves (the release's swelling and ringing
    are behind it)."""
    import numpy as np
    from dembpm.scenarios.release import at_rest
    from dembpm.scenarios.setup import simulation
    p = preset("LF")
    g = shared_granule("LF")                                             # generate(p, seed=1)
    rest, rep = at_rest(g, p)
    assert rep["broken_bonds"] == 0 and rest.n_bonds == g.n_bonds
    assert np.array_equal(rest.bond_length, g.bond_length) and np.array_equal(rest.bond_i, g.bond_i)
    assert 0 < rep["diameter_change_rel"] < 0.005
    assert np.abs(rest.position.mean(axis=0)).max() < 1e-12
    assert not np.array_equal(rest.position, g.position - g.position.mean(axis=0))
    ke = []
    for agg in (g, rest):
        sim = simulation(agg, p, gravity=(0.0, 0.0, 0.0))
        ke.append(sim.run(1000, output_interval=1000)[-1].kinetic_energy)
    assert ke[1] < 1e-2 * ke[0]                 # measured 4.7e-14 J against 2.2e-11 J
