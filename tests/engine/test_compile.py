"""Cold compile: the step loop compiles one copy of each block kernel.

Numba compiles a separate copy of a compiled function for each distinct tuple of argument
types, and a literal argument (``0``, ``True``) or a ``prange`` index (unsigned) is a type of
its own.  The two call sites of ``contact_block`` and ``bond_block`` in ``run_steps`` once
differed in that way and compiled them three and two times (~60 s of the ~150 s cold compile).
Checked in a fresh process with an empty Numba cache, so that the kernels really compile there
(a cached ``run_steps`` loads without compiling its callees at all)."""
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

SCRIPT = """
import json, numpy as np
from dembpm.engine import Bonds, Material, MaterialTable, PairProperties, Particles, PlaneWall, Simulation, BondModel
from dembpm.engine import kernels as K
m = Material("grain", 800.0, 5e8, 0.3)
mats = MaterialTable((m,), {("grain", "grain"): PairProperties(0.1, 0.5, 0.1)})
x = np.array([[0.0, 0.0, 0.0], [1.9e-4, 0.0, 0.0], [3.8e-4, 0.0, 0.0]])
sim = Simulation(Particles(x, np.full(3, 1e-4), np.zeros(3, int)), mats,
                 bond_models=[BondModel("micro-cracking", 5e8, 0.3, 1e-4, yield_stress=2e6, breakage_strain=0.003)],
                 bonds=Bonds([0, 1], [1, 2], 0), walls=[PlaneWall((0, 0, -1e-4), (0, 0, 1), material="grain")],
                 dt=1e-8, threads=2)
sim.run(3)
print(json.dumps({k: len(getattr(K, k).signatures) for k in ("contact_block", "bond_block", "run_steps")}))
"""


@pytest.mark.slow
def test_run_steps_compiles_one_copy_of_each_block_kernel(tmp_path):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "numba"), NUMBA_NUM_THREADS="2")
    out = subprocess.run([sys.executable, "-c", SCRIPT], env=env, capture_output=True, text=True, timeout=900,
                         cwd=Path(__file__).parent)
    assert out.returncode == 0, out.stderr[-2000:]
    counts = json.loads(out.stdout.strip().splitlines()[-1])
    assert counts == {"contact_block": 1, "bond_block": 1, "run_steps": 1}
