"""Which code produced a result: a digest of the sources results depend on."""
from __future__ import annotations

import functools
import hashlib


#: modules that only draw (PNG): no result depends on them, so they stay out of the digest
DRAWING_ONLY = ("plot.py", "plots.py")


@functools.lru_cache(maxsize=4)
def code_digest(root=None) -> str:
    """Digest of the sources a simulation's result depends on (physics, engine, granules,
    scenarios, data, layout, the JIT settings; not the modules that only draw,
    :data:`DRAWING_ONLY`): part of a calibration problem's fingerprint and of every checkpoint,
    so that a stored run or a checkpoint made by other code is never taken for a current one —
    the package version alone does not change with every commit.  ``root``: the package folder
    (default: this package's)."""
    from pathlib import Path
    if root is None:
        import dembpm
        root = Path(dembpm.__file__).resolve().parent
    root = Path(root)
    h = hashlib.sha256()
    files = [root / "_jit.py", root / "layout.py"] + [f for d in ("physics", "engine", "granules", "scenarios", "data")
                                                     for f in sorted((root / d).rglob("*.py"))
                                                     if f.name not in DRAWING_ONLY]
    for f in files:
        h.update(f.relative_to(root).as_posix().encode())
        h.update(f.read_bytes())
    return h.hexdigest()[:16]
