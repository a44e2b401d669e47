"""Run small systems on the CPU and on the CUDA backend (Numba's CUDA simulator) and print what
the test compares, one JSON object per case.  Run in its own process with NUMBA_ENABLE_CUDASIM=1:
``python cuda_backend_check.py CASE [CASE ...]``."""
import json
import os
import sys
import tempfile
import warnings

assert os.environ.get("NUMBA_ENABLE_CUDASIM") == "1"
warnings.simplefilter("ignore")          # NumPy uint64 wrap-around warnings of the RNG in Python mode
HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))
sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(HERE)), "benchmarks"))

import numpy as np  # noqa: E402

import factories as F  # noqa: E402
from dembpm.engine import Particles, PlaneWall, Simulation  # noqa: E402
from dembpm.engine.simulation import SimulationError  # noqa: E402
from scenes import small_granule_between_plates  # noqa: E402

STATE = ("position", "velocity", "angular_velocity", "force", "torque")


def compare(a, b) -> dict:
    """Bitwise flags and largest differences of everything a run leaves."""
    out = {}
    for k in STATE:
        x, y = getattr(a, k), getattr(b, k)
        scale = float(np.max(np.abs(x))) or 1.0
        out[k] = [bool(np.array_equal(x, y)), float(np.max(np.abs(x - y))) / scale]
    sa, sb = a.bond_state(), b.bond_state()
    out["bond_state"] = all(np.array_equal(sa[k], sb[k]) for k in sa)
    la, lb = a.broken_bonds, b.broken_bonds
    out["log"] = all(np.array_equal(la[k], lb[k]) for k in la)
    out["broken"] = [a.n_broken_bonds, b.n_broken_bonds]
    out["wall_force"] = [bool(np.array_equal(a.wall_force(), b.wall_force())),
                         float(np.max(np.abs(a.wall_force() - b.wall_force()), initial=0.0))]
    out["outputs"] = [len(a.outputs), len(b.outputs),
                      all(oa.kinetic_energy == ob.kinetic_energy and oa.contacts == ob.contacts
                          and oa.bond_energy == ob.bond_energy and np.array_equal(oa.wall_force_mean, ob.wall_force_mean)
                          for oa, ob in zip(a.outputs, b.outputs))]
    out["rebuilds"] = [a.rebuilds, b.rebuilds]
    out["entries"] = [a.neighbour_entries, b.neighbour_entries]
    out["contacts"] = [a.outputs[-1].contacts + a.outputs[-1].wall_contacts if a.outputs else 0,
                       b.outputs[-1].contacts + b.outputs[-1].wall_contacts if b.outputs else 0]
    out["removed"] = [a.n_removed, b.n_removed]
    out["device_bytes"] = b.device_memory_bytes()
    return out


def both(make, steps, every=None):
    a = make("cpu")
    a.run(steps, every)
    b = make("cuda")
    b.run(steps, every)
    return a, b


def case_two_spheres():
    return compare(*both(lambda be: F.two_spheres(dt=1e-7, backend=be), 150))


def case_one_bond():
    return compare(*both(_pulled_bond, 150))


def _pulled_bond(backend):
    """One elastic bond, both ends free, R pushed sideways and spun: stretch, shear, torsion."""
    s = F.one_bond(fixed_right=False, backend=backend)
    s.set_velocity([[0.05, 0.0, 0.0], [0.0, 0.02, -0.01]], [[0.0, 0.0, 0.0], [5.0, -3.0, 2.0]])
    return s


#: a breakage strain below the preset's, so that bonds break within the first hundred steps (the
#: CUDA simulator runs each device thread as a Python thread: every step counts)
EARLY = {"bond.core-core.breakage_strain": 0.0015}


def case_granule():
    return compare(*both(lambda be: small_granule_between_plates(punch_speed=8.0, overrides=EARLY, backend=be),
                         100, 50))


def case_blocks():
    """216 touching spheres in several particle blocks and bond blocks: both backends gather
    each particle's loads in the same order whatever the blocks (the same gather_loads)."""
    make = lambda be: F.bonded_cluster(n_side=6, seed=2, velocity_scale=0.05, backend=be)   # noqa: E731
    a, b = both(make, 12, 6)
    out = compare(a, b)
    c = make("cuda")
    c.run(12, 6)
    out["repeat_bitwise"] = all(np.array_equal(getattr(b, k), getattr(c, k)) for k in STATE)
    out["blocks"] = a.block_count
    return out


def case_unstable():
    """The same error, step and particles on both backends: a sphere leaving the domain (removal
    off) and an overlap beyond the guard."""
    msgs = []
    for be in ("cpu", "cuda"):
        for make in (lambda: Simulation(Particles([[0.0, 0.0, 0.0]], [1e-3], [0], velocity=[[20.0, 0, 0]]), F.materials(),
                                        gravity=(0, 0, 0), dt=1e-5, domain=((-3e-3,) * 3, (3e-3,) * 3),
                                        remove_escaped=False, backend=be),
                     lambda: F.two_spheres(dt=1e-7, speed=1.0, gap=1e-6, overlap_guard=0.01, backend=be)):
            s = make()
            try:
                s.run(400)
                msgs.append(None)
            except SimulationError as e:
                msgs.append([be, str(e), e.step, e.particles, e.cause])
    return {"errors": msgs}


def case_removal():
    """A sphere shot out of the domain is removed (MUSEN's rule) on both backends alike."""
    def make(be):
        p = Particles([[0.0, 0.0, 0.0], [2.2e-3, 0.0, 0.0]], [1e-3, 1e-3], [0, 0], velocity=[[0, 0, 0], [30.0, 0, 0]])
        return Simulation(p, F.materials(), gravity=(0, 0, 0), dt=1e-6, domain=((-5e-3, -5e-3, -5e-3), (5e-3, 5e-3, 5e-3)),
                          backend=be)
    a, b = both(make, 200, 100)
    out = compare(a, b)
    out["removed_ke"] = [a.outputs[-1].removed_kinetic_energy, b.outputs[-1].removed_kinetic_energy]
    return out


def case_through_wall():
    """Overlap policy "continue": the pair passes the guard, both spheres are pushed through the
    walls and removed, on both backends alike (bitwise)."""
    make = lambda be: F.sandwich(speed=50.0, dt=1e-7, bonded=True, overlap_guard=0.5,   # noqa: E731
                                 overlap_policy="continue", backend=be)
    a, b = both(make, 700, 100)
    out = compare(a, b)
    out["through"] = [a.n_through, b.n_through]
    out["through_series"] = [[o.through_wall for o in a.outputs], [o.through_wall for o in b.outputs]]
    return out


def case_checkpoint():
    """CUDA run 120 steps straight = 60 steps, checkpoint, load, 60 steps (bitwise)."""
    from dembpm.scenarios.runner import load_checkpoint, save_checkpoint
    make = lambda: F.bonded_cluster(n_side=2, seed=4, velocity_scale=0.05, backend="cuda")   # noqa: E731
    a = make()
    a.run(120, 30)
    b = make()
    b.run(60, 30)
    with tempfile.TemporaryDirectory() as d:
        path = os.path.join(d, "ck.npz")
        save_checkpoint({"sim": b, "scenario": None}, path)
        c = load_checkpoint(path)["sim"]
    c.run(60, 30)
    out = compare(a, c)
    out["backend"] = c.backend
    return out


def case_walls_hooke():
    """Hooke contacts, rolling friction off the default, a sphere pressed on a moving plane."""
    def make(be):
        p = Particles([[0.0, 0.0, 1.0005e-3], [0.3e-3, 0.0, 3.0e-3]], [1e-3, 1e-3], [0, 0],
                      velocity=[[0.01, 0, -0.05], [0, 0, -0.1]], angular_velocity=[[0, 30.0, 0], [0, 0, 0]])
        walls = [PlaneWall((0, 0, 0), (0, 0, 1), material="steel", velocity=(0.02, 0, 0.0))]
        return Simulation(p, F.hooke_materials(kn=2e4, rolling=0.05), walls=walls, gravity=(0, 0, -9.81), dt=1e-6,
                          backend=be)
    return compare(*both(make, 300, 100))


def case_batch():
    """Three granules (other seeds, punch speeds, breakage strain) advanced together on the
    device, to different end steps, against each run alone on the CPU."""
    from dembpm.engine.batch import Batch
    spec = [dict(seed=1, punch_speed=8.0, overrides=EARLY), dict(seed=2, punch_speed=5.0, overrides=EARLY),
            dict(seed=3, punch_speed=8.0, overrides={"bond.core-core.breakage_strain": 0.0025})]
    targets = [70, 40, 50]
    alone = []
    for kw, t in zip(spec, targets):
        s = small_granule_between_plates(**kw)
        s.run(t, 20)
        alone.append(s)
    members = [small_granule_between_plates(**kw) for kw in spec]
    seen = []
    Batch(members, backend="cuda").run_to(targets, 20, lambda k, sim, out: seen.append((k, out.step)))
    out = {"members": [compare(a, b) for a, b in zip(alone, members)], "steps": [m.step for m in members],
           "records": seen}
    return out


def case_executor():
    """A calibration round through the batching executor (one batch of three SPTs on the device)
    against the serial executor on the CPU: the same records."""
    import dembpm.scenarios.batch as batch_module
    from dembpm.calibration.evaluator import Evaluator
    from dembpm.calibration.executors import BatchExecutor, SerialExecutor
    from dembpm.calibration.problem import SPTProblem
    from dembpm.calibration.space import Parameter, ParameterSpace
    from dembpm.granules.presets import preset
    small = preset("LF", **{"structure.outer_diameter": 1.0e-3, "structure.packing": "free"})
    space = ParameterSpace([Parameter("E_poraver", "core_youngs_modulus", 2e8, 2e9, "Pa", log=True),
                            Parameter("eb_poraver_poraver", "bond.core-core.breakage_strain", 1e-3, 1e-2, log=True)])
    problem = SPTProblem(small, space, None, seed=1, velocity=4.0, outputs=20, max_strain=0.06, dt=2e-7,
                         post_crush="raw")
    points = [{"E_poraver": 5e8, "eb_poraver_poraver": 0.0033}, {"E_poraver": 1e9, "eb_poraver_poraver": 0.002},
              {"E_poraver": 3e8, "eb_poraver_poraver": 0.006}]
    batches = []
    run = batch_module.run_spts
    batch_module.run_spts = lambda scen, backend, **kw: batches.append((len(scen), backend)) or run(scen, backend, **kw)
    gpu = Evaluator(problem, BatchExecutor("cuda"), None).evaluate(points)
    batch_module.run_spts = run
    cpu = Evaluator(problem, SerialExecutor(), None).evaluate(points)
    return {"batches": batches, "status": [r.status for r in gpu],
            "curves_equal": [a.curve == b.curve for a, b in zip(cpu, gpu)],
            "summary_equal": [{k: v for k, v in a.summary.items() if k != "wall_time_s"}
                              == {k: v for k, v in b.summary.items() if k != "wall_time_s"} for a, b in zip(cpu, gpu)],
            "broken": [b.summary["broken_bonds"] for b in gpu], "points": len(gpu[0].curve["force_N"]),
            "steps": gpu[0].summary["steps"]}


CASES = {name[5:]: fn for name, fn in globals().items() if name.startswith("case_")}

if __name__ == "__main__":
    for name in sys.argv[1:]:
        print(json.dumps({"case": name, **CASES[name]()}), flush=True)
