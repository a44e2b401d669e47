"""Engine-level checks of the linear (Hooke) contact model, theory.md (7), (20): head-on impacts
against the damped-oscillator solution (restitution e exactly, contact duration
t_c = π / (ω₀ √(1 − ζ²)), ω₀ = √(k_n/m*), ζ = −β), its time-step rule, and its selection per
material pair through the presets and the TOML configuration.

Tolerances: the leapfrog evaluates the dashpot with the half-step velocity (first order in
dt), as for Hertz contacts (test_restitution.py).  At the advised step (0.1 · 2√(m*/k_n),
16–20 steps per contact) the measured restitution was within 0.026 of e and the contact
duration within 8 % (counted in whole steps); at dt/10 within 0.004 and 0.6 %.
"""
import math

import pytest

from dembpm.engine import MaterialTable, PairProperties, Particles, Simulation
from dembpm.errors import ParameterError
from dembpm.layout import HOOKE, P_COEF, P_MODEL
from dembpm.physics.contact import damping_beta
from factories import GRAIN, STEEL, hooke_materials, sphere_on_wall, two_spheres

KN = 1e4                                   # N/m
R = 1e-3
M = GRAIN.density * 4 / 3 * math.pi * R ** 3


def duration(e, mstar):
    zeta = -damping_beta(e)
    return math.pi / (math.sqrt(KN / mstar) * math.sqrt(1 - zeta * zeta))


def impact(kind, e, dt_factor):
    make = two_spheres if kind == "pair" else sphere_on_wall
    mats = hooke_materials(KN, restitution=e)
    sim = make(restitution=e, mats=mats)
    sim = make(restitution=e, mats=mats, dt=sim.dt * dt_factor)
    steps = int(3 * duration(e, M / 2) / sim.dt) + 50
    sim.run(steps, output_interval=1)
    touching = sum(1 for o in sim.outputs if o.contacts + o.wall_contacts > 0)
    v = sim.velocity
    speed_out = (v[1, 0] - v[0, 0]) / 0.2 if kind == "pair" else v[0, 2] / 0.1
    assert sim.outputs[-1].contacts + sim.outputs[-1].wall_contacts == 0
    return speed_out, touching * sim.dt, sim


@pytest.mark.parametrize("e", [0.1, 0.5, 0.9])
@pytest.mark.parametrize("kind", ["pair", "wall"])
def test_restitution_and_duration(kind, e):
    mstar = M / 2 if kind == "pair" else M
    out, t_touch, sim = impact(kind, e, 1.0)
    assert out == pytest.approx(e, abs=0.03)
    assert t_touch == pytest.approx(duration(e, mstar), rel=0.1)       # whole steps: ±1 step of ~16
    fine, t_fine, _ = impact(kind, e, 0.1)
    assert fine == pytest.approx(e, abs=0.005)
    assert t_fine == pytest.approx(duration(e, mstar), rel=0.01)


def test_time_step_rule_is_the_contact_duration():
    """A pure-Hooke system: the advisor ignores the Rayleigh time and advises 0.1 · 2√(m*/k_n)."""
    sim = two_spheres(mats=hooke_materials(KN))
    assert math.isinf(sim.advice.rayleigh_s)
    assert sim.advice.hooke_s == pytest.approx(2 * math.sqrt(M / 2 / KN), rel=1e-12)
    assert sim.dt == pytest.approx(0.1 * sim.advice.hooke_s, rel=1e-12)
    wall = sphere_on_wall(mats=hooke_materials(KN))       # a wall is infinitely heavy: m* = m
    assert wall.advice.hooke_s == pytest.approx(2 * math.sqrt(M / KN), rel=1e-12)


def test_hooke_energy_in_the_diagnostics():
    """The recorded contact energy of a Hooke contact is ½ k_n ξ² of its current overlap."""
    ov = 2e-6
    p = Particles([[0.0, 0.0, 0.0], [2 * R - ov, 0.0, 0.0]], [R, R], [0, 0])
    sim = Simulation(p, hooke_materials(KN), gravity=(0, 0, 0))
    out = sim.run(1)[-1]
    gap = 2 * R - (sim.position[1, 0] - sim.position[0, 0])
    assert out.contact_energy == pytest.approx(0.5 * KN * gap ** 2, rel=1e-12)


def test_hertz_pairs_still_set_the_rayleigh_limit():
    mixed = MaterialTable((GRAIN, STEEL), {("grain", "grain"): PairProperties(0.5, model="hooke", normal_stiffness=KN)})
    sim = sphere_on_wall(mats=mixed)          # grain–steel stays Hertz–Mindlin: Rayleigh applies
    assert math.isfinite(sim.advice.rayleigh_s)
    assert sim.dt == pytest.approx(0.1 * min(sim.advice.rayleigh_s, sim.advice.hooke_s), rel=1e-12)


def test_pair_properties_validation():
    with pytest.raises(ParameterError, match=r"normal_stiffness \(N/m\) is required"):
        PairProperties(model="hooke")
    with pytest.raises(ParameterError, match="model must be one of"):
        PairProperties(model="linear")
    with pytest.raises(ParameterError, match="applies to the hooke model only"):
        PairProperties(normal_stiffness=1e4)
    p = PairProperties(model="hooke", normal_stiffness=7e3)
    assert p.effective_tangential_stiffness == pytest.approx(2e3, rel=1e-12)
    assert p.replace(normal_stiffness=1.4e4).effective_tangential_stiffness == pytest.approx(4e3, rel=1e-12)
    assert PairProperties(model="hooke", normal_stiffness=7e3, tangential_stiffness=1e3).replace(
        normal_stiffness=1.4e4).effective_tangential_stiffness == 1e3           # a given k_t is kept
    assert p.replace(model="hertz-mindlin").normal_stiffness is None


def test_selectable_per_pair_in_presets_and_configs():
    from dembpm.granules.presets import preset
    from dembpm.scenarios.config import resolve
    p = preset("LF", **{"pair.poraver-steel.model": "hooke", "pair.poraver-steel.normal_stiffness": 5e4})
    tab = p.material_table().pair_table()
    assert tab[0, 1, P_MODEL] == HOOKE and tab[0, 1, P_COEF] == 5e4 and tab[0, 1, P_COEF + 1] == pytest.approx(5e4 * 2 / 7)
    assert tab[0, 0, P_MODEL] != HOOKE                           # poraver–poraver untouched
    cfg = resolve({"scenario": {"kind": "spt"}, "preset": {"name": "LF", "overrides": {
        "pair.poraver-steel.model": "hooke", "pair.poraver-steel.normal_stiffness": 5e4}}})
    assert cfg["preset"]["values"]["pairs"]["poraver-steel"]["model"] == "hooke"
    with pytest.raises(ParameterError, match="normal_stiffness"):
        resolve({"preset": {"name": "LF", "overrides": {"pair.poraver-steel.model": "hooke"}}})
