"""Which hot loops LLVM vectorised: packed (ymm/zmm) against scalar (xmm ``…sd``) arithmetic in
the assembly of the per-block kernels.

    python benchmarks/simd_check.py [--json]

Compiles the kernels afresh in a temporary Numba cache (the assembly of a kernel loaded from
the cache cannot be inspected), runs a few steps of one bonded granule between plates, and
prints, per kernel, the count of each packed and scalar floating-point instruction kind
(``vmulpd ymm`` = 4 doubles per instruction, ``zmm`` = 8).  A kernel with no packed
``vsqrtpd``/``vdivpd``/``vmulpd`` has no vectorised physics loop.  Also prints the CPU LLVM
compiled for.
"""
from __future__ import annotations

import collections
import json
import os
import re
import sys
import tempfile

os.environ["NUMBA_CACHE_DIR"] = tempfile.mkdtemp(prefix="dembpm-simd-")
sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "tests"))

KINDS = ("vsqrtpd", "vdivpd", "vmulpd", "vaddpd", "vsubpd", "vsqrtsd", "vdivsd", "vmulsd", "vaddsd", "vsubsd")


def counts(asm: str) -> dict:
    c = collections.Counter()
    for line in asm.splitlines():
        m = re.match(r"\s+(v[a-z0-9]+)\s+(.*)", line)
        if m and m.group(1) in KINDS:
            reg = "zmm" if "zmm" in m.group(2) else "ymm" if "ymm" in m.group(2) else "xmm"
            c[f"{m.group(1)} {reg}"] += 1
    return dict(sorted(c.items()))


def main(argv=None) -> int:
    as_json = "--json" in (argv if argv is not None else sys.argv[1:])
    import llvmlite.binding as ll
    import factories
    from dembpm.engine import kernels as K
    sim = factories.agglomerate_between_plates()
    sim.run(5)
    ll.initialize_native_target()
    out = {"cpu": ll.get_host_cpu_name(), "kernels": {}}
    for name in ("contact_block", "bond_block"):
        fn = getattr(K, name)
        asm = "\n".join(fn.inspect_asm(sig) for sig in fn.signatures)
        c = counts(asm)
        packed = sum(v for k, v in c.items() if not k.endswith("xmm"))
        out["kernels"][name] = {"instructions": c, "packed": packed, "vectorised": packed > 0}
    if as_json:
        print(json.dumps(out))
        return 0
    print(f"LLVM target CPU: {out['cpu']}")
    for name, d in out["kernels"].items():
        print(f"{name}: {'vectorised' if d['vectorised'] else 'scalar'} ({d['packed']} packed instructions)")
        print("   " + ", ".join(f"{k} {v}" for k, v in d["instructions"].items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
