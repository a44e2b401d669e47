"""MPT specimens: inside the cylinder, counts and mass met, seeded, pre-compression reported."""
import numpy as np
import pytest

from dembpm import ParameterError
from dembpm.granules.presets import preset
from dembpm.scenarios.setup import simulation
from dembpm.granules import checks
from dembpm.granules.specimen import BASE_WALL, PUNCH_WALL, build_specimen, cylinder_walls


@pytest.fixture(scope="module")
def lf(shared_granule):
    return preset("LF"), shared_granule("LF")              # generate(preset("LF"), seed=1)


def inside(spec):
    rc = 0.5 * spec.cylinder_diameter
    rad = np.hypot(spec.position[:, 0], spec.position[:, 1])
    z = spec.position[:, 2]
    return (np.all(rad + spec.radius <= rc * (1 + 1e-12)) and np.all(z - spec.radius >= -1e-15)
            and np.all(z + spec.radius <= spec.height * (1 + 1e-12)))


def test_count_inside_and_no_interpenetration_when_space_allows(lf):
    p, t = lf
    s = build_specimen(t, p, n_agglomerates=12, cylinder_diameter=12e-3, height=8e-3, seed=3)
    assert s.report["n_agglomerates"] == 12 and len(s.radius) == 12 * len(t)
    assert s.report["n_bonds"] == 12 * t.n_bonds == len(s.bond_i)
    assert inside(s)
    assert not s.report["pre_compressed"] and s.report["agglomerate_overlap_max_rel"] < 1e-3
    # each copy is a rigid rotation of the template (bond lengths kept exactly as L0)
    k = 5
    sel = s.agglomerate == k
    assert np.allclose(np.linalg.norm(s.position[s.bond_i[:t.n_bonds] + k * len(t)]
                                      - s.position[s.bond_j[:t.n_bonds] + k * len(t)], axis=1),
                       t.bond_length, rtol=1e-12)
    assert np.allclose(s.position[sel].mean(0), s.centers[k], atol=1e-12)
    R = s.rotations[k]
    assert np.allclose(R @ R.T, np.eye(3), atol=1e-12) and np.linalg.det(R) == pytest.approx(1.0)


def test_target_mass_and_seed(lf):
    p, t = lf
    m = 20 * t.mass(p)
    a = build_specimen(t, p, target_mass=m, cylinder_diameter=15e-3, height=10e-3, seed=1)
    b = build_specimen(t, p, target_mass=m, cylinder_diameter=15e-3, height=10e-3, seed=1)
    c = build_specimen(t, p, target_mass=m, cylinder_diameter=15e-3, height=10e-3, seed=2)
    assert a.report["n_agglomerates"] == 20 and a.report["mass_kg"] == pytest.approx(m, rel=1e-12)
    assert np.array_equal(a.position, b.position) and not np.array_equal(a.position, c.position)


def test_overfilled_cylinder_reports_precompression(lf):
    p, t = lf
    s = build_specimen(t, p, n_agglomerates=60, cylinder_diameter=10e-3, height=6e-3, seed=1, max_iter=300)
    assert inside(s)
    assert s.report["pre_compressed"] and s.report["agglomerate_overlap_max_rel"] > 0.01


def test_too_small_and_bad_arguments(lf):
    p, t = lf
    with pytest.raises(ParameterError, match="too small"):
        build_specimen(t, p, n_agglomerates=1, cylinder_diameter=2e-3, height=5e-3)
    with pytest.raises(ParameterError, match="exactly one"):
        build_specimen(t, p, cylinder_diameter=20e-3, height=5e-3)


def test_specimen_runs_in_the_engine(lf):
    p, t = lf
    s = build_specimen(t, p, n_agglomerates=4, cylinder_diameter=8e-3, height=6e-3, seed=2)
    top = float(np.max(s.position[:, 2] + s.radius))
    assert s.walls("steel")[PUNCH_WALL].point[2] == pytest.approx(top)      # the punch on the bed's top
    # lower the punch into the bed by 10 % of a particle radius: the particles it then overlaps,
    # and only those, are wall contacts (none touch the base or the cylinder: bounding spheres inside)
    low = top - 0.1 * float(np.min(s.radius))
    sim = simulation(s, p, walls=cylinder_walls(s.cylinder_diameter, low, "steel"), dt=5e-8)
    sim.run(2, output_interval=1)
    out = sim.outputs[-1]
    x, r = sim.position, sim.radius
    expect = {"base": int(np.sum(x[:, 2] - r < 0)), "cylinder": int(np.sum(np.hypot(x[:, 0], x[:, 1]) + r
                                                                            > 0.5 * s.cylinder_diameter)),
              "punch": int(np.sum(x[:, 2] + r > low))}
    assert expect["punch"] >= 1 and expect["base"] == expect["cylinder"] == 0
    assert out.wall_contacts == sum(expect.values())
    assert out.wall_force[PUNCH_WALL, 2] > 0 and np.all(out.wall_force[BASE_WALL] == 0)    # pushed up, base free
    assert out.active_bonds == s.report["n_bonds"] and np.all(np.isfinite(sim.position))


def test_a_specimen_too_large_is_refused_before_anything_is_built(lf, monkeypatch):
    """A count whose granules' bounding spheres exceed the cylinder (packed), or whose memory
    estimate exceeds what the machine has (any placement), is refused at once — one line with
    the estimate and the flag to change — not after minutes of building or the OOM killer."""
    p, agg = lf
    with pytest.raises(ParameterError, match=r"cannot fit .* bounding spheres alone are .* times its volume; give "
                                             r"fewer --agglomerates"):
        build_specimen(agg, p, n_agglomerates=10 ** 9)
    monkeypatch.setattr(checks, "available_memory", lambda: 2 ** 30)           # a 1 GiB machine
    need = 3000 * (len(agg.radius) * checks.BYTES_PER_SPHERE + agg.n_bonds * checks.BYTES_PER_BOND)
    assert need > 2 ** 30
    with pytest.raises(ParameterError, match=r"3000 granules make .* spheres and .* bonds: about .* GiB, more than "
                                             r"the 1 GiB this machine has available"):
        build_specimen(agg, p, n_agglomerates=3000, placement="poured")
    spec = build_specimen(agg, p, n_agglomerates=3, cylinder_diameter=10e-3, height=10e-3)
    assert spec.report["n_agglomerates"] == 3                                 # what fits is built as before
