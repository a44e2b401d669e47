"""Curve analysis on synthetic curves with known answers."""
import numpy as np
import pytest

from dembpm import ParameterError
from dembpm.scenarios.analysis import (crushing_point, energy_absorbed, initial_stiffness, threshold_normalise,
                                       value_at)


def test_force_drop_rule_finds_first_peak_before_a_major_drop():
    u = np.linspace(0, 1e-3, 1001)
    F = np.where(u <= 0.3e-3, 11.18 * u / 0.3e-3, 2.0)               # linear to 11.18 N, then a drop
    F = F + np.where(u > 0.6e-3, 50 * (u - 0.6e-3) / 0.4e-3, 0.0)     # rises again later, higher
    cp = crushing_point(u, F)
    assert cp.rule == "force-drop" and cp.force_N == pytest.approx(11.18) and cp.displacement_m == pytest.approx(0.3e-3)
    # a small wiggle (10 %) is not a major drop
    G = 10 * u / 1e-3 * (1 - 0.1 * (np.abs(u - 0.5e-3) < 0.01e-3))
    assert crushing_point(u, G).rule != "force-drop"
    # nor is chatter at first touch (a 0.5 N blip before a rise to 20 N)
    H = 20 * u / 1e-3
    H[5:8] = [0.5, 0.1, 0.1]
    assert crushing_point(u, H).rule != "force-drop"


def test_bond_collapse_rule_when_force_keeps_rising():
    u = np.linspace(0, 1e-3, 201)
    F = 1e4 * u + 5e6 * u ** 2                                          # monotonic
    bonds = 3000 - 2000 / (1 + np.exp(-(u - 0.4e-3) / 0.02e-3))       # collapse centred at 0.4 mm
    cp = crushing_point(u, F, bonds)
    assert cp.rule == "bond-collapse"
    assert cp.displacement_m == pytest.approx(0.4e-3, abs=2 * (u[1] - u[0]))
    assert cp.force_N == pytest.approx(np.interp(cp.displacement_m, u, F))
    # a handful of bonds (0.6 % of them) breaking at once is no crush: the largest force counts
    few = 3000 - 18 / (1 + np.exp(-(u - 0.3e-3) / 0.002e-3))
    cp = crushing_point(u, F, few)
    assert cp.rule == "maximum" and cp.displacement_m == u[-1]
    assert crushing_point(u, F, few, min_collapse=0.005).rule == "bond-collapse"


def test_energy_and_stiffness():
    u = np.linspace(0, 0.294e-3, 300)
    F = 11.18 * u / 0.294e-3
    assert energy_absorbed(u, F) == pytest.approx(0.5 * 11.18 * 0.294e-3, rel=1e-12)    # triangle
    k = 11.18 / 0.294e-3
    F2 = np.concatenate([np.zeros(20), k * u[:100]])                    # free travel, then contact
    u2 = np.concatenate([np.linspace(-20e-6, -1e-6, 20), u[:100]])
    F2[:20] = 0.0
    assert initial_stiffness(u2, F2, 0.5 * F2.max()) == pytest.approx(k, rel=1e-9)


def test_threshold_normalisation():
    u = np.linspace(0, 11e-3, 1101)
    H = 14e-3 - u
    F = np.where(u < 2e-3, 400 * u / 2e-3, 400 + 5e5 * (u - 2e-3))      # reaches 1 kN at u = 3.2 mm
    area = np.pi * 0.025 ** 2
    nz = threshold_normalise(u, F, H, area, 1e3)
    k = nz.index
    assert F[k] >= 1e3 and F[k - 1] < 1e3
    assert nz.displacement_m == pytest.approx(u[k]) and nz.bed_height_m == pytest.approx(14e-3 - u[k])
    assert np.all(np.isnan(nz.strain[:k])) and nz.strain[k] == 0.0
    assert nz.strain[-1] == pytest.approx((u[-1] - u[k]) / (14e-3 - u[k]))
    assert nz.stress_Pa[-1] == pytest.approx(F[-1] / area)
    assert value_at(nz.strain, nz.stress_Pa, 0.1) == pytest.approx(
        F[k] / area + 5e5 * 0.1 * (14e-3 - u[k]) / area, rel=1e-3)
    never = threshold_normalise(u, 0.5 * F / F.max() * 999, H, area, 1e3)
    assert never.index == -1 and np.all(np.isnan(never.strain))


def test_bad_arguments():
    with pytest.raises(ParameterError, match="drop"):
        crushing_point([0, 1], [0, 1], drop=1.5)
    with pytest.raises(ParameterError, match="area"):
        threshold_normalise([0, 1], [0, 1], [1, 1], 0.0)


def test_overlap_warning_beyond_the_hertz_guideline():
    from dembpm.scenarios.analysis import overlap_warning
    u = np.linspace(0, 5e-3, 51)
    assert overlap_warning(u, np.full(51, 0.02)) is None
    w = overlap_warning(u, np.linspace(0.02, 0.06, 51))
    assert w is not None and "from 2.6 mm" in w and "up to 6 %" in w     # first point above 4 %: u = 2.6 mm
