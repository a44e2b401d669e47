"""Compile every CUDA kernel of the CUDA backend for a real GPU, without a GPU.

    python benchmarks/cuda_compile_check.py [--cc 9.0]

Numba's CUDA simulator runs the kernels as Python, so it accepts code that real CUDA rejects.
This check compiles each kernel to PTX for compute capability ``--cc`` (default 9.0, the H100)
with the argument types it really gets: (1) a child process runs a small bonded granule between
plates with ``backend="cuda"`` under the simulator and records the argument types of every
launch; (2) this process compiles each kernel with ``numba.cuda.compile_ptx`` for those types.
It prints one line per kernel (PTX size, fused multiply-adds in it) and exits 1 if any fails.

Needs numba-cuda's compiler libraries (``pip install "numba-cuda[cu13]"`` or the
``nvidia-cuda-nvrtc``, ``nvidia-cuda-nvcc`` wheels); no driver, no GPU.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))


def record():
    """Child: run a tiny CUDA-backend simulation in the simulator, print the launch types as JSON."""
    import warnings

    import numpy as np
    warnings.simplefilter("ignore")
    sys.path.insert(0, HERE)
    from numba.cuda.simulator.cudadrv.devicearray import FakeCUDAArray

    from dembpm.engine import cuda_kernels as G
    from scenes import small_granule_between_plates

    seen = {}

    def describe(a):
        if isinstance(a, FakeCUDAArray):
            a = a.copy_to_host()
        if isinstance(a, np.ndarray):
            return ["array", a.dtype.str, a.ndim]
        if isinstance(a, (bool, np.bool_)):
            return ["bool"]
        if isinstance(a, (int, np.integer)):
            return ["int64"]
        return ["float64"]

    class Spy:
        def __init__(self, name, k):
            self.name, self.k = name, k

        def __getitem__(self, cfg):
            launch = self.k[cfg]

            def call(*args):
                seen.setdefault(self.name, [describe(a) for a in args])
                return launch(*args)
            return call

    for name in dir(G):
        obj = getattr(G, name)
        if name.startswith("k_") and hasattr(obj, "py_func"):
            setattr(G, name, Spy(name, obj))
    sim = small_granule_between_plates(backend="cuda")
    sim.run(40, 20)
    print(json.dumps(seen))


def compile_all(types: dict, cc: tuple) -> int:
    import numpy as np
    import numba
    from numba import cuda

    import numba.cuda.dispatcher as dispatcher

    from dembpm.engine import cuda_kernels as G

    class Target:                      # device functions compile for the current device's
        compute_capability = cc        # capability: without a driver, say which one

    dispatcher.get_current_device = lambda: Target()
    kernels = sorted(name for name in dir(G) if name.startswith("k_"))
    failed = 0
    for name in kernels:
        if name not in types:
            print(f"{name:18s} NOT LAUNCHED in the recording run")
            failed += 1
            continue
        sig = []
        for d in types[name]:
            if d[0] == "array":
                sig.append(numba.typeof(np.zeros((1,) * d[2], dtype=np.dtype(d[1]))))
            else:
                sig.append(getattr(numba.types, d[0] if d[0] != "bool" else "boolean"))
        try:
            ptx, _ = cuda.compile_ptx(getattr(G, name).py_func, tuple(sig), cc=cc)
            print(f"{name:18s} ok   {len(ptx):8d} bytes of PTX, {ptx.count('fma.rn.f64'):4d} fma.rn.f64")
        except Exception as exc:                          # report every kernel, then fail
            failed += 1
            print(f"{name:18s} FAIL {type(exc).__name__}: {str(exc).splitlines()[0][:300]}")
    return failed


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cc", default="9.0", help="compute capability to compile for (default 9.0: H100)")
    ap.add_argument("--record", action="store_true", help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.record:
        record()
        return 0
    env = dict(os.environ, NUMBA_ENABLE_CUDASIM="1")
    out = subprocess.run([sys.executable, os.path.abspath(__file__), "--record"], env=env, capture_output=True,
                         text=True)
    if out.returncode != 0:
        print(out.stderr[-3000:])
        return 1
    types = json.loads(out.stdout.strip().splitlines()[-1])
    cc = tuple(int(p) for p in a.cc.split("."))
    failed = compile_all(types, cc)
    print(f"{len(types)} kernels launched, {failed} failed to compile for sm_{cc[0]}{cc[1]}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
