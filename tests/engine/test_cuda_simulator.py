"""The physics bodies run unchanged inside a CUDA kernel (Numba's CUDA simulator, own process)
and give bitwise the CPU results."""
import os
import subprocess
import sys

import pytest

pytest.importorskip("numba.cuda")


def test_contact_and_bond_bodies_in_cuda_kernel_match_cpu():
    env = dict(os.environ, NUMBA_ENABLE_CUDASIM="1")
    script = os.path.join(os.path.dirname(__file__), "cuda_sim_check.py")
    out = subprocess.run([sys.executable, script, "3"], env=env, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-3000:]
    lines = dict(line.split(" ", 1) for line in out.stdout.strip().splitlines())
    assert lines["bitwise_equal"] == "True", out.stdout
    n_broken, _, n_intact = lines["broken"].split()
    assert int(n_broken) > 0 and int(n_intact) > 0        # both branches of the bond law ran
