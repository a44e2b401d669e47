"""The MPT strain threshold as a stress (theory.md (48a)) and runs that cannot give a value:
warnings, nulls in summary.json, plots that are never empty."""
import json

import numpy as np
import pytest

from dembpm.errors import ParameterError
from dembpm.scenarios import MPT, Result
from dembpm.scenarios import defaults as D
from dembpm.scenarios.plots import mpt_plots


def _bed_curve(diameter):
    """A synthetic MPT on a cylinder of ``diameter`` [m]: the same stress–displacement law on any
    cross-section (force = stress × area), bed height 14 mm − u."""
    u = np.linspace(0.0, 6e-3, 601)
    stress = np.where(u < 2e-3, 2e5 * u / 2e-3, 2e5 + 3e8 * (u - 2e-3))        # Pa: 0.509 MPa at u ≈ 3.03 mm
    area = np.pi * 0.25 * diameter ** 2
    return u, stress * area, 14e-3 - u


def test_default_threshold_is_the_studys_force_as_a_stress():
    assert D.MPT_THRESHOLD_STRESS == pytest.approx(1e3 / (np.pi * 0.025 ** 2))
    assert MPT("LF").threshold == pytest.approx(1e3)                   # 1 kN on the study's 50 mm cylinder
    small = MPT("LF", cylinder_diameter=10e-3)
    assert small.threshold_rule == "stress" and small.threshold == pytest.approx(1e3 / 25)


def test_stress_threshold_gives_the_same_strain_origin_on_two_cylinders():
    out = {}
    for d in (50e-3, 10e-3):
        nz, found = MPT("LF", cylinder_diameter=d).analyse(*_bed_curve(d))
        out[d] = (nz, found)
        assert found["threshold_reached"] and found["threshold_rule"] == "stress"
    (a, fa), (b, fb) = out[50e-3], out[10e-3]
    assert a.index == b.index and fa["threshold_displacement_m"] == fb["threshold_displacement_m"]
    assert fa["threshold_displacement_m"] == pytest.approx(2e-3 + (D.MPT_THRESHOLD_STRESS - 2e5) / 3e8, abs=1e-5)
    assert np.allclose(a.strain, b.strain, equal_nan=True)
    assert fa["stress_at_10pct_Pa"] == pytest.approx(fb["stress_at_10pct_Pa"], rel=1e-12)
    # the study's fixed 1 kN instead is 12.7 MPa on the small cylinder: never reached (the rule matters)
    nz, found = MPT("LF", cylinder_diameter=10e-3, threshold=1e3).analyse(*_bed_curve(10e-3))
    assert found["threshold_rule"] == "force" and not found["threshold_reached"]


def test_threshold_given_twice_is_refused():
    with pytest.raises(ParameterError, match="not both"):
        MPT("LF", threshold=1e3, threshold_stress=5e5)
    with pytest.raises(ParameterError, match="threshold_stress.*Pa"):
        MPT("LF", threshold_stress=-1.0)


def _result(m, u, F, H, summary_extra=None):
    nz, found = m.analyse(u, F, H)
    n = len(u)
    series = {"time_s": u / 0.1, "displacement_m": u, "punch_force_N": F, "bed_height_m": H,
              "stress_Pa": nz.stress_Pa, "strain": nz.strain, "bonds_change_rel": -np.linspace(0, 0.1, n),
              "overlap_mean_rel": np.linspace(0, 0.02, n)}
    log = {"step": np.zeros(0, np.int64), "time": np.zeros(0), "bond": np.zeros(0, np.int64),
           "i": np.zeros(0, np.int64), "j": np.zeros(0, np.int64), "position": np.zeros((0, 3)),
           "cause": np.zeros(0, object), "strain": np.zeros(0)}
    summary = {**found, "initial_bed_height_m": float(H[0]), **(summary_extra or {})}
    config = {"scenario": "MPT", "preset": "LF", "threshold_rule": m.threshold_rule, "threshold_N": m.threshold,
              "threshold_stress_Pa": m.threshold_stress, "seed": 0}
    return Result("MPT", series, log, summary, config)


def _coloured_pixels(path, rgb):
    import matplotlib.image as mpimg
    img = mpimg.imread(path)[..., :3]
    return int(np.sum(np.all(np.abs(img - np.array(rgb)) < 0.08, axis=-1)))


C0 = (0x1f / 255, 0x77 / 255, 0xb4 / 255)


def test_unreached_threshold_gives_a_warning_nulls_and_a_plot(tmp_path):
    d = 10e-3
    u, F, H = _bed_curve(d)
    k = 250                                                     # stop at 2.5 mm: below 0.509 MPa
    m = MPT("LF", cylinder_diameter=d)
    r = _result(m, u[:k], F[:k], H[:k])
    s = r.summary
    assert s["threshold_reached"] is False and s["threshold_displacement_m"] is None
    assert s["stress_at_10pct_Pa"] is None and s["stress_at_20pct_Pa"] is None and s["strain_reached"] is None
    assert len(s["warnings"]) == 1 and "never reached" in s["warnings"][0] and "MPa" in s["warnings"][0]
    r.write(str(tmp_path))
    text = (tmp_path / "summary.json").read_text()
    assert "NaN" not in text
    doc = json.loads(text)
    assert doc["summary"]["threshold_reached"] is False and doc["summary"]["stress_at_10pct_Pa"] is None
    back = Result.read(str(tmp_path))
    stress_png, bonds_png = mpt_plots([back], str(tmp_path / "s.png"), str(tmp_path / "b.png"))
    assert _coloured_pixels(stress_png, C0) > 200                # the raw stress curve is drawn


def test_strain_beyond_the_run_is_null_with_a_warning():
    d = 10e-3
    u, F, H = _bed_curve(d)
    nz, found = MPT("LF", cylinder_diameter=d).analyse(u[:400], F[:400], H[:400])   # ends at ~8 % strain
    assert found["threshold_reached"] and 0.05 < found["strain_reached"] < 0.10
    assert found["stress_at_10pct_Pa"] is None and found["stress_at_20pct_Pa"] is None
    assert sum("not reached" in w for w in found["warnings"]) == 2


def test_reached_threshold_plots_the_strain_curve(tmp_path):
    d = 10e-3
    m = MPT("LF", cylinder_diameter=d)
    r = _result(m, *_bed_curve(d))
    assert r.summary["warnings"] == [] and r.summary["stress_at_20pct_Pa"] > r.summary["stress_at_10pct_Pa"]
    sp, _ = mpt_plots([r], str(tmp_path / "s.png"), str(tmp_path / "b.png"))
    r2 = _result(m, *(x[:250] for x in _bed_curve(d)))
    sp2, _ = mpt_plots([r2], str(tmp_path / "s2.png"), str(tmp_path / "b2.png"))
    # the strain panel holds a curve only when the threshold was reached
    assert _coloured_pixels(sp, C0) > _coloured_pixels(sp2, C0) + 200
