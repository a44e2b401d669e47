"""Seeded reference runs for refactors that must not change a bit.

    python benchmarks/seeded_runs.py capture before.npz     # on the old code
    python benchmarks/seeded_runs.py capture after.npz      # on the new code
    python benchmarks/seeded_runs.py compare before.npz after.npz
    python benchmarks/seeded_runs.py capture after.npz --packing free   # granules packed another way

(``--packing free`` rebuilds the granules as the default did before the force-biased packing,
so that engine changes can be compared with runs captured on that code.)

Runs an LF SPT (seed 1, 50 mm/s to 30 % strain: bonds break), a short HF-A SPT (seed 2) and a
4-granule LF MPT in a 6 mm cylinder (seed 3), and stores every series and the broken-bond log.
``compare`` prints each array that differs in any bit and exits 1 if one does.
"""
from __future__ import annotations

import sys

import numpy as np


def capture(path: str, packing: str | None = None) -> None:
    from dembpm.granules.presets import preset
    from dembpm.scenarios import MPT, SPT
    over = {} if packing is None else {"structure.packing": packing}
    lf, hf = preset("LF", **over), preset("HF-A", **over)
    arrays = {}
    runs = {"spt": SPT(lf, seed=1, velocity=0.05, max_strain=0.3, outputs=60, snapshots=0),
            "hf": SPT(hf, seed=2, velocity=0.05, max_strain=0.05, outputs=20, snapshots=0),
            "mpt": MPT(lf, n_agglomerates=4, cylinder_diameter=6e-3, height=6e-3, velocity=0.5,
                       displacement=0.3e-3, outputs=20, seed=3, snapshots=0)}
    for name, scen in runs.items():
        r = scen.run()
        for k, v in r.series.items():
            arrays[f"{name}_{k}"] = np.asarray(v)
        for k, v in r.broken_bonds.items():
            arrays[f"{name}log_{k}"] = np.array([str(c) for c in v]) if k == "cause" else np.asarray(v)
    np.savez(path, **arrays)
    print(f"{len(arrays)} arrays written to {path}")


def compare(a_path: str, b_path: str) -> int:
    a, b = np.load(a_path), np.load(b_path)
    bad = [k for k in a.files if k not in b.files or a[k].shape != b[k].shape
           or not (np.array_equal(a[k], b[k]) if a[k].dtype.kind in "US" else
                   np.array_equal(a[k], b[k], equal_nan=True))]
    for k in bad:
        print("differs:", k)
    print(f"compared {len(a.files)} arrays: {len(bad)} differ")
    return 1 if bad else 0


if __name__ == "__main__":
    if len(sys.argv) in (3, 5) and sys.argv[1] == "capture":
        capture(sys.argv[2], sys.argv[4] if len(sys.argv) == 5 and sys.argv[3] == "--packing" else None)
    elif len(sys.argv) == 4 and sys.argv[1] == "compare":
        sys.exit(compare(sys.argv[2], sys.argv[3]))
    else:
        print(__doc__)
        sys.exit(2)
