"""Granules: Table 1 counts, bonds by material-pair windows, determinism, shells, templates."""
import json
import subprocess
import sys

import numpy as np
import pytest

from dembpm.granules.agglomerate import COATING_ID, Agglomerate, generate
from dembpm.granules.presets import preset


@pytest.fixture(scope="module")
def lf(shared_granule):
    return shared_granule("LF")             # generate(preset("LF"), seed=1), once per session


@pytest.fixture(scope="module")
def hf(shared_granule):
    return shared_granule("HF-A")


def test_table1_lf_counts(lf):
    """The default (force-biased) LF granule: Table 1 counts, the nominal diameter, and the
    overlap distribution of MUSEN's generator (its granule: 1664 overlapping pairs, mean 2.0 %,
    p90 3.8 %, p99 5.7 %, max 7.2 % of d; measured here for seed 1: 1645, 1.87, 3.53, 5.38, 7.35 %)."""
    s = lf.summary()
    assert s["relax"] == "force-biased"
    assert abs(s["n_particles"] - 484) <= 0.03 * 484
    assert abs(s["n_bonds"] - 3180) <= 0.03 * 3180            # measured 3147 (−1.0 %)
    assert abs(s["diameter_m"] / 2.28e-3 - 1) < 0.01
    assert 1500 <= s["contacts"] <= 1800
    assert 0.015 <= s["overlap_mean_rel"] <= 0.025 and 0.03 <= s["overlap_p90_rel"] <= 0.045
    assert 0.045 <= s["overlap_p99_rel"] <= 0.07 and 0.06 <= s["overlap_max_rel"] <= 0.10


def test_free_packing_bonds_at_rest():
    s = generate(preset("LF"), seed=1, relax_mode="free").summary()
    assert s["relax"] == "free" and s["overlap_max_rel"] < 2e-3   # bonds created at rest
    assert abs(s["n_bonds"] - 3180) <= 0.10 * 3180


def test_packing_is_a_preset_field():
    p = preset("LF", **{"structure.packing": "free"})
    assert generate(p, seed=3).relax == "free"
    with pytest.raises(Exception, match="structure.packing must be one of"):
        preset("LF", **{"structure.packing": "loose"})


def test_table1_hf_particle_count(hf):
    s = hf.summary()
    assert abs(s["n_particles"] - 2141) <= 0.03 * 2141
    assert s["n_core"] == 338 and s["n_coating"] == 1805


@pytest.mark.parametrize("seed", [1, 2])
def test_table1_hf_bond_count(seed, hf):
    agg = hf if seed == 1 else generate(preset("HF-B"), seed=seed)
    assert abs(agg.n_bonds - 8685) <= 0.10 * 8685
    s = agg.summary()["n_bonds_by_type"]
    assert min(s.values()) > 0                                # all three bond types present


def _brute(agg, p):
    st = p.structure
    x, r, m = agg.position, agg.radius, agg.material
    gap = np.linalg.norm(x[:, None] - x[None], axis=2) - r[:, None] - r[None]
    cc = (m[:, None] == 0) & (m[None] == 0)
    lo = np.where(cc, st.core_gap[0], st.coating_gap[0])
    hi = np.where(cc, st.core_gap[1], st.coating_gap[1])
    i, j = np.nonzero(np.triu((gap >= lo) & (gap <= hi), 1))
    return set(zip(i.tolist(), j.tolist()))


@pytest.mark.parametrize("name", ["LF", "HF-A"])
def test_bond_set_equals_brute_force(name, lf, hf):
    agg = lf if name == "LF" else hf
    p = preset(name)
    assert set(zip(agg.bond_i.tolist(), agg.bond_j.tolist())) == _brute(agg, p)
    both_core = (agg.material[agg.bond_i] == 0) & (agg.material[agg.bond_j] == 0)
    assert np.array_equal(agg.bond_type == 0, both_core)
    assert np.all(agg.bond_diameter[both_core] == 0.25e-3) and np.all(agg.bond_diameter[~both_core] == 0.1e-3)
    assert np.allclose(agg.bond_length, np.linalg.norm(agg.position[agg.bond_i] - agg.position[agg.bond_j], axis=1),
                       rtol=0, atol=0)


def test_same_seed_same_granule_other_seed_other():
    a, b, c = (generate(preset("uncoated"), seed=s) for s in (4, 4, 5))
    assert np.array_equal(a.position, b.position) and np.array_equal(a.bond_i, b.bond_i)
    assert not np.array_equal(a.position, c.position)


def test_confined_granule_inside_its_sphere():
    p = preset("LF")
    a = generate(p, seed=2, relax_mode="confined")
    D, d = p.structure.outer_diameter, p.structure.core_particle_diameter
    assert np.max(np.linalg.norm(a.position, axis=1)) <= 0.5 * (D - d) * (1 + 1e-12)
    assert a.summary()["overlap_max_rel"] > 0.01             # pre-stressed


def test_hf_shell_particles_lie_in_the_shell(hf):
    rad = np.linalg.norm(hf.position - hf.position.mean(0), axis=1)
    core_r = rad[hf.material == 0]
    coat_r = rad[hf.material == COATING_ID]
    # every coating sphere sits outside the core's inner region and inside the granule
    assert coat_r.min() > np.percentile(core_r, 90) - 0.125e-3
    assert coat_r.max() + 0.05e-3 <= 0.5 * hf.diameter * (1 + 1e-12)
    assert np.median(coat_r) > core_r.max() - 0.1e-3


def test_template_round_trip(tmp_path, hf):
    path = hf.save(str(tmp_path / "hf.npz"))
    back = Agglomerate.load(path)
    for f in ("position", "radius", "material", "bond_i", "bond_j", "bond_type", "bond_diameter", "bond_length"):
        assert np.array_equal(getattr(hf, f), getattr(back, f)) and getattr(back, f).dtype == getattr(hf, f).dtype
    assert (back.preset, back.seed, back.relax) == (hf.preset, hf.seed, hf.relax)


def test_cli_agglomerate_json(tmp_path):
    png = tmp_path / "x.png"
    out = subprocess.run([sys.executable, "-m", "dembpm.cli", "agglomerate", "--preset", "LF", "--seed", "1",
                          "--json", "--png", str(png)], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    s = json.loads(out.stdout)
    for k in ("n_particles", "n_bonds", "diameter_m", "porosity", "coordination", "overlap_mean_rel",
              "overlap_max_rel"):
        assert k in s
    assert s["n_particles"] == 485 and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    bad = subprocess.run([sys.executable, "-m", "dembpm.cli", "agglomerate", "--preset", "nope"],
                         capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and "unknown preset" in bad.stderr


def test_a_granule_too_large_for_the_machine_is_refused_before_building(monkeypatch, capsys):
    """The size is estimated from the preset's counts (Table 2) before any sphere is packed: a
    granule that needs more memory than is available is one line naming --diameter; the
    estimate matches the generated counts."""
    from dembpm.cli import main
    from dembpm.granules import agglomerate as A, checks
    n, m = A.size_estimate(preset("LF"))
    g = generate(preset("LF", **{"structure.packing": "free"}), seed=1)
    assert n == len(g) or abs(n - len(g)) <= 0.02 * n                # the free packing keeps the count
    assert m >= g.n_bonds                                            # an upper estimate
    monkeypatch.setattr(checks, "available_memory", lambda: 2 ** 30)   # a 1 GiB machine
    rc = main(["agglomerate", "--preset", "LF", "--diameter", "0.02"])
    err = capsys.readouterr().err
    assert rc == 2 and "outer_diameter = 0.02 m" in err and "give a smaller --diameter" in err, err
    assert len(err.strip().splitlines()) == 1


def test_bond_type_follows_the_materials_of_its_ends(hf):
    """Fig. 8 types a broken bond by its ends' materials (a snapshot has no type column): that
    must give the granule's own bond types, all three of them."""
    from dembpm.granules.agglomerate import bond_type_of
    t = bond_type_of(hf.material[hf.bond_i], hf.material[hf.bond_j])
    assert np.array_equal(t, hf.bond_type) and set(np.unique(t)) == {0, 1, 2}
