"""Which code produced a result: a digest of the sources results depend on."""
from __future__ import annotations

import functools
import hashlib


@functools.lru_cache(maxsize=1)
def code_digest() -> str:
    """Digest of the sources a simulation's result depends on (physics, engine, granules,
    scenarios, data, layout, the JIT settings): part of a calibration problem's fingerprint and
    of every checkpoint, so that a stored run or a checkpoint made by other code is never taken
    for a current one — the package version alone does not change with every commit."""
    import dembpm
    from pathlib import Path
    root = Path(dembpm.__file__).resolve().parent
    h = hashlib.sha256()
    files = [root / "_jit.py", root / "layout.py"] + [f for d in ("physics", "engine", "granules", "scenarios", "data")
                                                     for f in sorted((root / d).rglob("*.py"))]
    for f in files:
        h.update(f.relative_to(root).as_posix().encode())
        h.update(f.read_bytes())
    return h.hexdigest()[:16]
