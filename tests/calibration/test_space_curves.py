"""Parameter spaces (study domains, ties, log scale), experimental curves, averaging, objective."""
import math

import numpy as np
import pytest

from dembpm import ParameterError
from dembpm.granules.presets import preset
from dembpm.calibration.objective import objective
from dembpm.data.curves import Curve, average, curve, read_csv
from dembpm.calibration.space import STUDY_SPACES, Parameter, ParameterSpace, study_space

# the study's Tables 4 and 5 (docs/theory.md section 10): (space, parameter, lo, hi)
DOMAINS = [
    ("LF", "E_poraver", 1e8, 1e10), ("LF", "eb_poraver_poraver", 1e-5, 1e-2),
    ("HF-A", "E_coating", 1e9, 9e9), ("HF-A", "E_poraver", 1e8, 1e9),
    ("HF-A", "eb_poraver_coating_coating", 1e-4, 5e-3), ("HF-A", "eb_poraver_poraver", 5e-3, 1e-1),
    ("HF-B", "E_coating", 1e8, 1e9), ("HF-B", "eb_poraver_coating_coating", 1e-5, 1e-1),
    ("HF-B", "eb_poraver_poraver", 1e-5, 1e-1), ("HF-A", "mu_coating_steel", 0.5, 0.9),
    ("uncoated", "mu_poraver_steel", 0.5, 0.9), ("uncoated", "E_poraver", 1e8, 1e9),
    ("uncoated", "eb_poraver_poraver", 1e-5, 1e-2), ("uncoated", "yield_poraver_poraver", 5e5, 1e7),
]


@pytest.mark.parametrize("space,name,lo,hi", DOMAINS)
def test_study_domains(space, name, lo, hi):
    p = study_space(space)[name]
    assert (p.lo, p.hi) == (lo, hi)


@pytest.mark.parametrize("name", STUDY_SPACES)
def test_study_optimum_lies_in_its_domain_and_round_trips(name):
    sp = study_space(name)
    assert len(sp) == {"HF-A": 7, "HF-B": 7, "LF": 2, "uncoated": 5}[name]      # sensitive parameters
    v = sp.from_preset(preset(name))
    assert sp.in_bounds(v), v
    assert sp.values(sp.search(v)) == pytest.approx(v, rel=1e-14)
    assert sp.from_preset(sp.apply(preset(name), v)) == pytest.approx(v)


def test_tied_parameters_set_every_field():
    sp = study_space("HF-A")
    p = sp.apply(preset("HF-A"), {**sp.from_preset(preset("HF-A")), "E_coating": 3e9,
                                  "eb_poraver_coating_coating": 0.004})
    assert p.coating.youngs_modulus == 3e9                       # particles and bonds together
    assert p.bonds["core-coating"].youngs_modulus == p.bonds["coating-coating"].youngs_modulus == 3e9
    assert p.bonds["core-coating"].breakage_strain == p.bonds["coating-coating"].breakage_strain == 0.004
    assert p.bonds["core-core"].breakage_strain == 0.0050 and p.core.youngs_modulus == 861e6


def test_log_scale_search_coordinates():
    sp = study_space("LF")
    lo, hi = sp.search_bounds
    assert lo == pytest.approx([8, -5]) and hi == pytest.approx([10, -2])
    assert sp.values([9.0, -3.0]) == pytest.approx({"E_poraver": 1e9, "eb_poraver_poraver": 1e-3})
    lin = study_space("LF", log=False)
    assert lin.search_bounds[0] == pytest.approx([1e8, 1e-5])


@pytest.mark.parametrize("kw,match", [
    (dict(lo=2.0, hi=1.0), "must be below"), (dict(lo=0.0, hi=1.0, log=True), "log-scale parameter needs lo > 0"),
    (dict(lo=float("nan"), hi=1.0), "finite"), (dict(keys=()), "keys"),
])
def test_bad_parameters_name_themselves(kw, match):
    args = dict(name="E", keys="core_youngs_modulus", lo=1e8, hi=1e9, unit="Pa")
    args.update(kw)
    with pytest.raises(ParameterError, match=match):
        Parameter(**args)


def test_space_errors():
    p = Parameter("E", "core_youngs_modulus", 1e8, 1e9, "Pa")
    with pytest.raises(ParameterError, match="unique"):
        ParameterSpace([p, p])
    with pytest.raises(ParameterError, match="one parameter only"):
        ParameterSpace([p, Parameter("E2", "core_youngs_modulus", 1, 2)])
    sp = ParameterSpace([p])
    with pytest.raises(ParameterError, match="missing"):
        sp.overrides({})
    with pytest.raises(ParameterError, match="unknown field"):
        ParameterSpace([Parameter("x", "bond.core-core.nonsense", 1, 2)]).apply(preset("LF"), {"x": 1.5})
    with pytest.raises(ParameterError, match="youngs_modulus"):            # the preset's own range check
        sp.apply(preset("LF"), {"E": -5.0})


def test_shipped_curves():
    c = curve("coated")
    assert c.peak == pytest.approx((11.18, 0.294e-3))
    k = np.searchsorted(c.displacement_m, 0.294e-3)
    assert np.allclose(c.force_N[:k + 1], 11.18 * c.displacement_m[:k + 1] / 0.294e-3)   # linear from 0
    assert np.all(c.force_N[k + 1:] == 0.0)
    assert curve("uncoated").peak == pytest.approx((14.81, 0.356e-3))


def test_csv_units_samples_and_average(tmp_path):
    f = tmp_path / "s.csv"
    f.write_text("# two samples\ndisplacement_mm,force_N_1,force_N_2\n0,0,0\n0.1,1,3\n0.2,2,5\n")
    a, b = read_csv(str(f))
    assert a.displacement_m == pytest.approx([0, 1e-4, 2e-4]) and b.force_N.tolist() == [0, 3, 5]
    m = curve(str(f))                                   # several samples: averaged
    assert m.force_N == pytest.approx([0, 2, 3.5])
    short = Curve([0, 1e-4], [0, 4.0], "short")
    z = average([a, short])                              # beyond its end a sample counts 0 N
    assert z.force_N == pytest.approx([0, 2.5, 1.0])
    e = average([a, short], beyond="exclude")
    assert e.force_N == pytest.approx([0, 2.5, 2.0])
    bad = tmp_path / "b.csv"
    bad.write_text("x,y\n0,0\n1,1\n")
    with pytest.raises(ParameterError, match="displacement_mm"):
        read_csv(str(bad))
    with pytest.raises(ParameterError, match="strictly increasing"):
        Curve([0, 2e-4, 1e-4], [0, 1, 2])


def test_objective_values():
    c = Curve(np.linspace(0, 3e-4, 31), np.linspace(0, 9, 31))
    u = np.linspace(0, 4e-4, 401)
    F = np.interp(u, c.displacement_m, c.force_N, right=9.0) + 0.5
    assert objective(c, u, F) == pytest.approx(31 * 0.25)                    # Σ (0.5 N)²
    assert objective(c, u, F, "nrmse") == pytest.approx(0.5 / 9.0)
    assert objective(c, u, np.full(len(u), np.nan)) == math.inf
    with pytest.raises(ParameterError, match="objective"):
        objective(c, u, F, "mae")


def _leaves(d, prefix=""):
    out = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(_leaves(v, f"{prefix}{k}."))
        else:
            out[prefix + k] = v
    return out


@pytest.mark.parametrize("name,count", [("HF-A", 28), ("HF-B", 28), ("LF", 14), ("uncoated", 14)])
def test_model_space_holds_every_material_parameter_once(name, count):
    """The study's Fig. 6 counts 28 parameters for HF and 14 for LF.  Each of ours moves only
    its own preset fields; together they move every density, modulus and Poisson's ratio of the
    materials (walls included), every pair's restitution and frictions, and every bond's
    modulus, Poisson's ratio, yield stress and breakage strain."""
    from dembpm.calibration.space import model_space
    pre = preset(name)
    sp = model_space(pre)
    assert len(sp) == count
    base = sp.from_preset(pre)
    before = _leaves(pre.to_dict())
    moved = {}
    for p in sp:
        assert p.lo == pytest.approx(base[p.name] / 10) and p.lo < base[p.name] < p.hi
        after = _leaves(sp.apply(pre, {**base, p.name: p.hi}).to_dict())     # the cut domain is valid
        changed = {k for k in before if before[k] != after[k]}
        assert changed, p.name
        assert not (changed & set(moved)), (p.name, changed & set(moved))     # one parameter per field
        moved.update(dict.fromkeys(changed, p.name))
    fields = ("density_kg_m3", "youngs_modulus_Pa", "poisson_ratio", "restitution", "sliding_friction",
              "rolling_friction", "yield_stress_Pa", "breakage_strain")
    want = {k for k in before if k.rsplit(".", 1)[-1] in fields and before[k] is not None}
    assert set(moved) == want
    # the ties the study makes: a material's modulus and Poisson's ratio are its bonds' too
    assert moved["bonds.core-core.poisson_ratio"] == moved["materials.core.poisson_ratio"] == "nu_poraver"
    assert moved["bonds.core-core.youngs_modulus_Pa"] == "E_poraver"
    if pre.coating is not None:
        assert {moved[f"bonds.{b}.{f}"] for b in ("core-coating", "coating-coating")
                for f in ("youngs_modulus_Pa", "poisson_ratio")} == {"E_coating", "nu_coating"}
        assert moved["bonds.core-coating.breakage_strain"] == moved["bonds.coating-coating.breakage_strain"]
    # the physical limits cut the ×10 domains
    mu = pre.pairs[("poraver", "steel")].sliding_friction
    assert sp["nu_poraver"].hi == 0.49 and sp["e_poraver_steel"].hi == 1.0 and sp["mu_poraver_steel"].hi == 10 * mu
