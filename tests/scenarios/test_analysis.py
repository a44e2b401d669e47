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


# ---------------------------------------------------------------- rule (46) read in order (online)
from hypothesis import given, settings, strategies as st  # noqa: E402

from dembpm.scenarios.analysis import CrushingPoint, crush_decision  # noqa: E402


def _first_decision(u, F, b, **kw):
    for k in range(len(F)):
        cp = crush_decision(u, F, b, k, **kw)
        if cp is not None:
            return k, cp
    return None, None


@st.composite
def curves(draw):
    n = draw(st.integers(3, 60))
    du = draw(st.lists(st.floats(0.5e-6, 5e-6), min_size=n - 1, max_size=n - 1))
    u = np.concatenate([[0.0], np.cumsum(du)])
    F = np.array(draw(st.lists(st.floats(0.0, 30.0), min_size=n, max_size=n)))
    b0 = draw(st.integers(1, 400))
    losses = draw(st.lists(st.integers(0, 40), min_size=n - 1, max_size=n - 1))
    b = np.maximum(b0 - np.concatenate([[0], np.cumsum(losses)]), 0).astype(float)
    margin = draw(st.sampled_from([0.0, 3e-6, 2e-5, np.inf]))
    initial = draw(st.sampled_from([None, int(b[0]), int(b[0]) + draw(st.integers(1, 400))]))
    return u, F, b, margin, initial


@settings(max_examples=150, deadline=None)
@given(curves())
def test_crushing_point_is_the_first_decision_and_stays(c):
    """crushing_point of a whole curve is what crush_decision decides first, and every longer
    prefix from there gives it too (the SPT's early stop asks crush_decision; the summary and J
    use crushing_point)."""
    u, F, b, margin, initial = c
    kw = dict(margin=margin, initial_bonds=initial)
    k, cp = _first_decision(u, F, b, **kw)
    full = crushing_point(u, F, b, **kw)
    if k is None:
        return
    assert full == cp and 0 <= cp.index <= k
    assert crushing_point(u[:k + 1], F[:k + 1], b[:k + 1], **kw) == cp
    for j in range(k + 1, len(F)):        # a longer curve keeps it
        assert crushing_point(u[:j + 1], F[:j + 1], b[:j + 1], **kw) == cp


def test_online_rule_on_typical_curves():
    u = np.linspace(0, 0.4e-3, 201)
    # chatter at first touch breaks no bond: no crush; the later drop with broken bonds is one
    F = 40 * u / 0.3e-3
    F[3:6] = [0.5, 0.1, 0.1]
    F[u > 0.3e-3] = 3.0
    b = np.where(u > 0.3e-3, 2000.0, 3000.0)
    cp = crushing_point(u, F, b)
    assert cp.rule == "force-drop" and cp.displacement_m == pytest.approx(0.3e-3, abs=2.1e-6)
    k, dec = _first_decision(u, F, b)
    assert dec == cp and u[k] > 0.3e-3 and u[k] < 0.31e-3           # decided at the drop
    # the same drop without a broken bond is no crush (debris sliding, chatter)
    assert crushing_point(u, F, np.full_like(u, 3000.0)).rule == "maximum"
    # bonds lost before any load (pre-stressed bonds going at once) are no collapse ...
    G = 1e4 * u + 5e6 * u ** 2
    pre = np.where(np.arange(len(u)) >= 1, 2250.0, 3000.0)           # 25 % at the first output
    collapse = 1500 / (1 + np.exp(-(u - 0.25e-3) / 0.005e-3))
    cp = crushing_point(u, G, pre - collapse, margin=0.05e-3)
    assert cp.rule == "bond-collapse" and cp.displacement_m == pytest.approx(0.25e-3, abs=4e-6)
    k, dec = _first_decision(u, G, pre - collapse, margin=0.05e-3)
    assert dec == cp and u[k] == pytest.approx(cp.displacement_m + 0.05e-3, abs=2.1e-6)   # the margin
    # ... unless the granule falls apart: all but 5 % of the bonds gone decides at once
    gone = np.where(np.arange(len(u)) >= 2, 10.0, 3000.0)
    k, dec = _first_decision(u, G, gone, margin=np.inf)
    assert k == 2 and dec.rule == "bond-collapse" and dec.index == 1
    # bonds that all broke before the first output (pre-stressed bonds of a weak granule): with
    # the initial count the granule is decided fallen apart at the first output; without it
    # the series carries no bonds and only the drop rule is left
    none_left = np.zeros_like(u)
    assert crush_decision(u, G, none_left, 0, initial_bonds=3000) == CrushingPoint(0, G[0], u[0], "bond-collapse")
    assert crushing_point(u, G, none_left, initial_bonds=3000).index == 0
    assert crushing_point(u, G, none_left).rule == "maximum"
    # a steeper loss within the margin replaces the first one; beyond it, it does not
    two = 3000 - 300 / (1 + np.exp(-(u - 0.1e-3) / 0.003e-3)) - 900 / (1 + np.exp(-(u - 0.2e-3) / 0.003e-3))
    assert crushing_point(u, G, two, margin=0.15e-3).displacement_m == pytest.approx(0.2e-3, abs=4e-6)
    assert crushing_point(u, G, two, margin=0.05e-3).displacement_m == pytest.approx(0.1e-3, abs=4e-6)
    assert crushing_point(u, G, two).displacement_m == pytest.approx(0.2e-3, abs=4e-6)    # margin ∞: steepest


def test_bad_margin():
    with pytest.raises(ParameterError, match="margin"):
        crushing_point([0, 1], [0, 1], [3, 2], margin=-1.0)


def test_break_locations_count_each_zone_against_where_the_bonds_are():
    """Fig. 8's numbers: of a type's broken bonds, the share near a plate and near the axis,
    beside that type's share of all bonds there."""
    from dembpm.scenarios.analysis import AXIS_ZONE, PLATE_ZONE, break_locations
    R, c = 1e-3, np.array([0.1e-3, -0.2e-3, 0.5e-3])
    cap = [0.0, 0.0, (PLATE_ZONE + 0.1) * R]             # near the top plate, on the axis
    rim = [(AXIS_ZONE + 0.2) * R, 0.0, 0.0]              # equator, off the axis
    mid = [0.0, 0.1 * R, 0.0]                             # centre: on the axis, away from the plates
    bonds = c + np.array([cap, rim, rim, rim, mid, mid, [0.0, 0.0, -(PLATE_ZONE + 0.2) * R], rim])
    types = np.array([0, 0, 0, 0, 0, 1, 1, 1])
    broken = c + np.array([cap, cap, mid, rim])          # core-core: 2 at a plate, 1 at the centre; 1 other type
    btypes = np.array([0, 0, 0, 1])
    z = break_locations(broken, btypes, bonds, types, c, R, ("core-core", "core-coating", "coating-coating"))
    assert set(z) == {"core-core", "core-coating"}        # no coating-coating bonds: no row
    cc = z["core-core"]
    assert (cc["bonds"], cc["broken"], cc["broken_fraction"]) == (5, 3, 0.6)
    assert cc["near_plate_broken"] == pytest.approx(2 / 3) and cc["near_plate_all"] == pytest.approx(1 / 5)
    assert cc["near_axis_broken"] == pytest.approx(1.0) and cc["near_axis_all"] == pytest.approx(2 / 5)
    oc = z["core-coating"]
    assert (oc["broken"], oc["near_plate_broken"], oc["near_axis_broken"]) == (1, 0.0, 0.0)
    assert oc["near_plate_all"] == pytest.approx(1 / 3) and oc["near_axis_all"] == pytest.approx(2 / 3)
