"""Force-biased packing (MUSEN's generator, theory.md section 7): reproducible, inside its region,
overlaps spread over many pairs, fixed particles stay put."""
import numpy as np
import pytest

from dembpm.granules.force_biased import force_biased, overlap_statistics
from dembpm.granules.packing import pack_sphere, random_in_ball

D, d = 2.28e-3, 0.25e-3


def test_same_seed_same_packing_other_seed_other():
    a, b, c = (pack_sphere(D, d, 0.36, seed=s, method="force-biased", max_iter=20000) for s in (5, 5, 6))
    assert np.array_equal(a.position, b.position) and a.iterations == b.iterations == 20000
    assert not np.array_equal(a.position, c.position)


def test_spheres_stay_inside_up_to_the_boundary_overlap():
    p = pack_sphere(D, d, 0.36, seed=2, method="force-biased")
    q = np.linalg.norm(p.position, axis=1) + p.radius
    assert np.all(q <= 0.5 * D * 1.01)                 # the boundary overlap is a few % of d at most
    assert len(p.radius) == 485 and abs(p.diameter / D - 1) < 0.01


def test_loose_packing_converges_to_no_overlap():
    """Well below random close packing the target is reached: the iteration stops early."""
    rng = np.random.default_rng(1)
    r = np.full(100, 0.5 * d)
    x = random_in_ball(rng, 0.5 * D - r)
    res = force_biased(x, r, 0.5 * D, target=1e-9)
    st = overlap_statistics(res.position, r, d)
    assert res.converged and res.iterations < 100_000 and st["overlap_max_rel"] * d < 1e-9


def test_size_distribution_and_overlap_bands():
    p = pack_sphere(D, d, 0.36, seed=3, method="force-biased", diameter_std=0.03e-3)
    assert np.ptp(p.radius) > 0
    assert 0.01 < p.overlap_mean_rel < 0.03 and p.overlap_max_rel < 0.12


def test_shell_around_fixed_core():
    rng = np.random.default_rng(4)
    core = pack_sphere(1.0e-3, d, 0.36, seed=4, method="force-biased", max_iter=5000)
    rs = 0.05e-3
    n = 300
    u = rng.normal(size=(n, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    xs = u * rng.uniform(0.5e-3 + rs, 0.7e-3 - rs, n)[:, None]
    x = np.concatenate([core.position, xs])
    r = np.concatenate([core.radius, np.full(n, rs)])
    mobile = np.arange(len(r)) >= len(core.radius)
    res = force_biased(x, r, 0.7e-3, r_in=0.5e-3, mobile=mobile, max_iter=20000)
    assert np.array_equal(res.position[~mobile], x[~mobile])           # the core does not move
    q = np.linalg.norm(res.position[mobile], axis=1)
    assert q.min() - rs >= 0.5e-3 - 0.2 * rs and q.max() + rs <= 0.7e-3 + 0.2 * rs


def test_bad_region_is_rejected():
    with pytest.raises(Exception, match="r_in"):
        force_biased(np.zeros((1, 3)), [1e-4], 1e-3, r_in=2e-3)


def test_progress_reports_change_nothing():
    """reporting(): a callback at each return to Python (pair rebuild) with the iterations so far,
    rising to the result's, and the very same packing as without it."""
    from dembpm.granules.force_biased import reporting
    rng = np.random.default_rng(4)
    D, d = 1.6e-3, 0.25e-3
    r = np.full(150, 0.5 * d)
    x = random_in_ball(rng, 0.5 * D - r)
    plain = force_biased(x, r, 0.5 * D, max_iter=3000)
    seen = []
    with reporting(lambda it, mx, ov: seen.append((it, mx, ov))):
        reported = force_biased(x, r, 0.5 * D, max_iter=3000)
    assert np.array_equal(plain.position, reported.position) and plain.iterations == reported.iterations
    assert len(seen) >= 2 and [s[0] for s in seen] == sorted(s[0] for s in seen)
    assert seen[-1][0] == reported.iterations and all(s[1] == 3000 and s[2] >= 0 for s in seen)
    n = len(seen)
    force_biased(x, r, 0.5 * D, max_iter=10)
    assert len(seen) == n                                            # outside the block: no more calls


def test_the_presets_iteration_limit_sets_the_residual_overlaps():
    """structure.packing_iterations reaches the generator: the default (MUSEN's 100 000) is the
    granule as before, bit for bit; a lower limit stops the packing earlier, with deeper overlaps;
    a limit below 1 is refused naming the key."""
    from dembpm import ParameterError
    from dembpm.granules.agglomerate import generate
    from dembpm.granules.presets import preset
    small = {"structure.outer_diameter": 1.2e-3, "structure.shell_thickness": 0.1e-3}
    base = generate(preset("HF-A", **small), seed=2)
    same = generate(preset("HF-A", **small, **{"structure.packing_iterations": 100_000}), seed=2)
    assert np.array_equal(base.position, same.position) and np.array_equal(base.bond_i, same.bond_i)
    short = generate(preset("HF-A", **small, **{"structure.packing_iterations": 300}), seed=2)
    assert short.summary()["overlap_mean_rel"] > 1.5 * base.summary()["overlap_mean_rel"]
    assert preset("LF", **{"structure.packing_iterations": 300}).to_dict()["structure"]["packing_iterations"] == 300
    with pytest.raises(ParameterError, match=r"structure.packing_iterations = 0 is outside the accepted range"):
        preset("LF", **{"structure.packing_iterations": 0})
