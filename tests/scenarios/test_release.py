"""A generated granule left alone: at the study's parameters it must not crack by itself."""
from dembpm.granules.agglomerate import generate
from dembpm.granules.presets import preset
from dembpm.scenarios.release import settle


def test_free_relaxed_lf_granule_stays_intact():
    p = preset("LF")
    r = settle(generate(p, seed=1), p, steps=3000, dt=5e-8)
    assert r["broken_bonds"] == 0 and r["micro_crack_events"] == 0
    assert r["overlap_max_rel"] < 2e-3 and abs(r["diameter_change_rel"]) < 1e-4


def test_confined_packing_prestresses_and_cracks():
    """Bonds created before settling (confined packing, overlaps ~15 % of d) start pre-stressed:
    the documented reason the default relaxes first."""
    p = preset("LF")
    r = settle(generate(p, seed=1, relax_mode="confined"), p, steps=3000, dt=5e-8)
    assert r["broken_bonds"] > 0.1 * r["n_bonds"]


def test_free_relaxed_hf_granule_stays_intact():
    p = preset("HF-A")
    r = settle(generate(p, seed=1), p, steps=1000, dt=5e-8)
    assert r["broken_bonds"] == 0 and r["micro_crack_events"] == 0
