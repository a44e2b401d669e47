"""The study's MPT variants as configuration files, their scaled forms (theory.md (48b)) and
``dembpm mpt --study NAME`` with flags on top."""
import math
import os

import pytest

from dembpm import cli
from dembpm.errors import ParameterError
from dembpm.scenarios import study
from dembpm.scenarios import defaults as D
from dembpm.scenarios.config import resolve, scenario_from

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(__file__)))


def test_the_studys_variants_are_shipped_and_valid():
    assert study.names() == ["hf1300", "lf1300", "lf2306", "lf2306_e01", "lf4612", "uncoated3127", "uncoated3127_e20"]
    assert sorted(f[:-5] for f in os.listdir(os.path.join(ROOT, "examples", "mpt_study"))) == study.names()
    counts = {}
    for name in study.names():
        cfg = resolve(study.raw(name))
        m = scenario_from(cfg)
        assert m.threshold_rule == "stress" and m.threshold == pytest.approx(1e3, rel=1e-6)   # 1 kN on 50 mm
        assert m.cylinder_diameter == 0.05 and m.displacement == 0.011 and m.velocity == 0.1
        assert "spheres" in study.header(name) and "GiB" in study.header(name)
        counts[name] = (cfg["preset"]["name"], m.n_agglomerates, m.height)
    assert counts["lf2306"] == ("LF", 2306, 0.014) and counts["hf1300"][1] == 1300
    assert counts["lf4612"] == ("LF", 4612, 0.041) and counts["uncoated3127"][:2] == ("uncoated", 3127)
    e = resolve(study.raw("lf2306_e01"))["preset"]["values"]["materials"]["core"]["youngs_modulus_Pa"]
    assert e == pytest.approx(0.1 * resolve(study.raw("lf2306"))["preset"]["values"]["materials"]["core"]["youngs_modulus_Pa"])
    assert resolve(study.raw("uncoated3127"))["simulation"]["dt_s"] == 5e-7
    soft = resolve(study.raw("uncoated3127_e20"))["preset"]["values"]["materials"]["core"]["youngs_modulus_Pa"]
    assert soft == 2e7 and counts["uncoated3127_e20"][:2] == ("uncoated", 3127)


def test_scale_keeps_the_mass_per_cross_section():
    raw = study.raw("lf2306")
    raw["study"]["scale"] = 0.02
    cfg = resolve(raw)
    m = cfg["mpt"]
    assert m["n_agglomerates"] == 46 and m["cylinder_diameter_m"] == pytest.approx(0.05 * math.sqrt(0.02))
    assert m["height_m"] == 0.014 and m["threshold_stress_Pa"] == pytest.approx(D.MPT_THRESHOLD_STRESS, rel=1e-6)
    assert cfg["study"]["unscaled"] == {"n_agglomerates": 2306, "cylinder_diameter_m": 0.05}
    per_area = lambda k, d: k / d ** 2
    assert per_area(46, m["cylinder_diameter_m"]) == pytest.approx(per_area(2306, 0.05), rel=0.01)


def test_scale_refuses_a_force_threshold_and_bad_factors():
    with pytest.raises(ParameterError, match="threshold_stress_Pa"):
        resolve({"scenario": {"kind": "mpt"}, "study": {"scale": 0.1}, "mpt": {"threshold_N": 1e3}})
    with pytest.raises(ParameterError, match=r"scale.*\(0, 1\]"):
        resolve({"scenario": {"kind": "mpt"}, "study": {"scale": 1.5}})
    with pytest.raises(ParameterError, match="mpt scenario only"):
        resolve({"scenario": {"kind": "spt"}, "study": {"scale": 0.5}})


def _captured(monkeypatch, argv):
    seen = {}

    def fake(scen, out, a, extra=None):
        seen.update(scen=scen, out=out, cfg=(extra or {}).get("resolved_config"))
        return 0
    monkeypatch.setattr(cli, "_execute", fake)
    assert cli.main(argv) == 0
    return seen


def test_study_flag_with_overrides(monkeypatch):
    s = _captured(monkeypatch, ["mpt", "--study", "lf2306", "--scale", "0.02", "--dt", "advised",
                                "--displacement", "4e-3", "--seed", "0"])
    m = s["scen"]
    assert m.n_agglomerates == 46 and m.displacement == 4e-3 and m.dt is None and m.height == 0.014
    assert s["out"] == "results/mpt_study_lf2306_scale0.02" and s["cfg"]["study"]["name"] == "lf2306"
    s = _captured(monkeypatch, ["mpt", "--study", "lf2306", "--threshold", "500"])
    assert s["scen"].threshold_rule == "force" and s["scen"].threshold == 500.0 and s["scen"].dt == 5e-8
    s = _captured(monkeypatch, ["mpt", "--study", "uncoated3127", "--agglomerates", "10"])
    assert s["scen"].n_agglomerates == 10 and s["scen"].preset.name == "uncoated"
    assert s["scen"].preset.contacts_between_bonded is True
    s = _captured(monkeypatch, ["mpt", "--study", "uncoated3127", "--bonded-contacts", "off"])
    assert s["scen"].preset.contacts_between_bonded is False
    assert s["cfg"]["simulation"]["contacts_between_bonded"] is False
    s = _captured(monkeypatch, ["mpt", "--preset", "LF", "--agglomerates", "3", "--bonded-contacts", "off"])
    assert s["scen"].preset.contacts_between_bonded is False                    # the flags' own specimen


def test_the_overlap_policy_of_an_mpt_and_an_spt(monkeypatch):
    """An MPT goes on past the overlap guard by default (theory.md (48c)), an SPT stops; both
    take --on-overlap, from the flags or a study's file (bad values: test_config_cli)."""
    assert _captured(monkeypatch, ["mpt", "--study", "lf2306_e01"])["scen"].overlap_policy == "continue"
    s = _captured(monkeypatch, ["mpt", "--study", "lf2306_e01", "--on-overlap", "stop"])
    assert s["scen"].overlap_policy == "stop" and s["cfg"]["simulation"]["overlap_policy"] == "stop"
    assert _captured(monkeypatch, ["mpt", "--agglomerates", "3"])["scen"].overlap_policy == "continue"
    assert _captured(monkeypatch, ["spt"])["scen"].overlap_policy == "stop"
    assert _captured(monkeypatch, ["spt", "--on-overlap", "continue"])["scen"].overlap_policy == "continue"
    raw = study.raw("lf2306")
    raw["simulation"]["overlap_policy"] = "go on"
    with pytest.raises(ParameterError, match="overlap_policy must be one of 'stop', 'continue', got 'go on'"):
        scenario_from(resolve(raw))


def test_unknown_study_is_a_clear_error(capsys):
    assert cli.main(["mpt", "--study", "lf9999"]) == 2
    err = capsys.readouterr().err
    assert "lf9999" in err and "lf2306" in err and "Traceback" not in err
