"""Presets carry the study's values (the study's Tables 2–5, docs/theory.md section 10) and override field by field."""
import json

import pytest

from dembpm import ParameterError
from dembpm.granules.presets import PRESETS, preset


def test_table_values():
    a, b, lf, un = (preset(n) for n in ("HF-A", "HF-B", "LF", "uncoated"))
    assert a.coating.youngs_modulus == 2441e6 and a.core.youngs_modulus == 861e6
    assert a.bonds["core-core"].breakage_strain == 0.0050 and a.bonds["core-coating"].breakage_strain == 0.0026
    assert a.pairs[("coating", "coating")].sliding_friction == 0.5273
    assert a.pairs[("coating", "steel")].sliding_friction == 0.8306
    assert a.pairs[("poraver", "coating")].sliding_friction == 0.9000
    assert b.coating.youngs_modulus == 690e6 and b.bonds["core-core"].breakage_strain == 0.00005
    assert lf.core.youngs_modulus == 502e6 and lf.bonds["core-core"].breakage_strain == 0.0033
    assert un.core.youngs_modulus == 400e6 and un.bonds["core-core"].yield_stress == 9.2e6
    assert un.pairs[("poraver", "steel")].sliding_friction == 0.7212 and un.structure.outer_diameter == 2.16e-3
    for p in PRESETS.values():                         # Table 3, fixed values
        assert p.core.density * p.mass_scaling == pytest.approx(79239.5)
        assert p.core.poisson_ratio == 0.30
        assert all(pp.restitution == 0.1 and pp.rolling_friction == 0.1 for pp in p.pairs.values())
        assert p.bonds["core-core"].yield_stress == (9.2e6 if p.name == "uncoated" else 2.5e6)
        assert p.bonds["core-core"].law == "micro-cracking"
    assert a.coating.density * a.mass_scaling == pytest.approx(96000) and a.coating.poisson_ratio == 0.37
    assert a.bonds["coating-coating"].yield_stress == 6e6 and a.bonds["coating-coating"].diameter == 0.1e-3
    assert lf.pairs[("poraver", "steel")].sliding_friction == 0.48 and lf.pairs[("poraver", "poraver")].sliding_friction == 0.87


def test_override_field_by_field():
    p = preset("LF", core_youngs_modulus=1e9, **{"bond.core-core.breakage_strain": 0.01,
                                                "pair.poraver-steel.sliding_friction": 0.6,
                                                "structure.outer_diameter": 2.0e-3})
    assert p.core.youngs_modulus == 1e9 and p.bonds["core-core"].youngs_modulus == 1e9   # tied, as in the study
    assert p.bonds["core-core"].breakage_strain == 0.01
    assert p.pairs[("poraver", "steel")].sliding_friction == 0.6
    assert p.structure.outer_diameter == 2.0e-3
    assert preset("LF").core.youngs_modulus == 502e6            # the original is untouched
    q = preset("HF-B").override(coating_youngs_modulus=3e9)
    assert q.coating.youngs_modulus == 3e9 and q.bonds["core-coating"].youngs_modulus == 3e9
    assert q.bonds["core-core"].youngs_modulus == 993e6


def test_bad_overrides_and_names():
    with pytest.raises(ParameterError, match="unknown preset"):
        preset("HF-C")
    with pytest.raises(ParameterError, match="unknown field"):
        preset("LF", **{"bond.core-core.stiffness": 1.0})
    with pytest.raises(ParameterError, match="breakage_strain"):
        preset("LF", **{"bond.core-core.breakage_strain": -1.0})
    with pytest.raises(ParameterError, match="no coating"):
        preset("LF", coating_youngs_modulus=1e9)


def test_describe_is_complete_json():
    d = json.loads(preset("HF-A").describe())
    assert set(d["bonds"]) == {"core-core", "core-coating", "coating-coating"}
    assert d["materials"]["wall"]["youngs_modulus_Pa"] == 210e9
    assert d["structure"]["shell_thickness_m"] == 0.13e-3
