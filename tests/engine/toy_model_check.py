"""A contact model of one's own, from a module outside dembpm: write it to the folder argv[1],
import it (it registers itself), and print one JSON object of what the test compares.
``python toy_model_check.py FOLDER quick``: the model's laws (run as Python), its pair-table row,
its parameter checks, its time-step rule and the refusal of a late registration; ``... run``: a
two-sphere impact with it on the CPU and on the CUDA backend (Numba's CUDA simulator).  Run in
its own process with NUMBA_ENABLE_CUDASIM=1: a model is registered before anything compiles."""
import json
import math
import os
import sys
import warnings

assert os.environ.get("NUMBA_ENABLE_CUDASIM") == "1"
warnings.simplefilter("ignore")          # NumPy uint64 wrap-around warnings of the RNG in Python mode
HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))

#: the toy: a linear spring without dashpot or tangential stiffness, so an impact is elastic
#: whatever the pair's restitution; its time-step rule is half the spring time 2 √(m*/k)
TOY = '''
from dembpm._jit import helper
from dembpm.physics.contact import ContactModel, register_contact_model, spring_time


@helper
def toy_normal(k0, k1, k2, k3, beta, overlap, Rstar, mstar, vn):
    fel = k0 * overlap
    return -fel, fel, 0.0, 0.0


@helper
def toy_energy(k0, k1, k2, k3, overlap, Rstar):
    return 0.5 * k0 * overlap * overlap


MODEL = register_contact_model(ContactModel(
    "toy-elastic", 7, toy_normal, toy_energy, lambda pair, Estar, Gstar: (pair.normal_stiffness,),
    lambda ks, m_star, t_rayleigh: 0.5 * spring_time(m_star, ks[0]), coefficient_names=("k [N/m]",),
    parameters=("normal_stiffness",), required=("normal_stiffness",)))
'''

folder = sys.argv[1]
with open(os.path.join(folder, "toy_contact.py"), "w") as f:
    f.write(TOY)
sys.path.insert(0, folder)
import toy_contact  # noqa: E402,F401  (registers the model)

import numpy as np  # noqa: E402

import factories as F  # noqa: E402
from dembpm import _jit  # noqa: E402
from dembpm.engine import MaterialTable, PairProperties  # noqa: E402

from dembpm.errors import ParameterError  # noqa: E402
from dembpm.layout import P_COEF, P_MODEL  # noqa: E402
from dembpm.physics.contact import (CF_F, CF_FEL, ContactModel, contact_energy, contact_force,  # noqa: E402
                                    register_contact_model)

KN, R, SPEED, E = 2e3, 1e-3, 0.1, 0.3
pair = PairProperties(E, 0.5, 0.0, model="toy-elastic", normal_stiffness=KN)
mats = MaterialTable((F.GRAIN, F.STEEL), {("grain", "grain"): pair})
out = {"cache_dir_keyed": "+models-" in _jit.numba.config.CACHE_DIR}


def refusal(**kw):
    try:
        PairProperties(**kw)
    except ParameterError as e:
        return str(e)
    return None


def quick():
    row = tuple(mats.pair_table()[0, 0].tolist())
    ov = 3e-6
    f = contact_force.py_func(0.0, 0.0, 1.0, ov, R, R, R / 2, 1e-6, *(0.0,) * 12, 0.0, 0.0, 0.0, row, 1e-7)
    out.update(row_model=row[P_MODEL], row_k=row[P_COEF], force=list(f[CF_F]), fel=f[CF_FEL],
               force_law=-KN * ov, energy=contact_energy.py_func(ov, R / 2, row), energy_law=0.5 * KN * ov * ov,
               missing=refusal(model="toy-elastic"), foreign=refusal(model="toy-elastic", normal_stiffness=KN, tangential_stiffness=1.0))
    sim = F.two_spheres(R=R, speed=SPEED, restitution=E, mats=mats)      # compiles a kernel (particle_bonds)
    out.update(advice=dict(sim.advice.contact_s), dt=sim.dt, dt_rule=0.1 * 0.5 * 2 * math.sqrt(sim.mass[0] / 2 / KN))
    try:
        register_contact_model(ContactModel("late", 8, toy_contact.toy_normal, toy_contact.toy_energy,
                                            lambda *a: (), lambda *a: 1.0))
        out["late"] = None
    except ValueError as e:
        out["late"] = str(e)


def run():
    runs = {}
    for backend in ("cpu", "cuda"):
        sim = F.two_spheres(R=R, speed=SPEED, restitution=E, mats=mats, backend=backend)
        mid = sim.run(10, 10)[-1]            # in contact: the impact lasts ~31 steps
        gap = float(np.linalg.norm(sim.position[1] - sim.position[0]))
        sim.run(200)                         # apart again
        runs[backend] = sim
        out[backend] = {"contact_energy": mid.contact_energy, "energy_law": 0.5 * KN * (2 * R - gap) ** 2,
                        "overlap": 2 * R - gap, "rebound": float(-sim.velocity[0, 0] / SPEED)}
    a, b = runs["cpu"], runs["cuda"]
    out["bitwise"] = all(np.array_equal(getattr(a, k), getattr(b, k)) for k in
                         ("position", "velocity", "angular_velocity", "force", "torque"))


{"quick": quick, "run": run}[sys.argv[2]]()
print(json.dumps(out))
