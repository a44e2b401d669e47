"""Numba configuration shared by every compiled function of dembpm.

Facts this relies on (measured on the project machines; see ARCHITECTURE.md, Numba notes):

* element bodies are compiled with ``inline='always'`` and ``error_model='numpy'`` (together
  they halve the step time); ``fastmath`` is *not* used because it reassociates sums and breaks
  bitwise determinism;
* the OpenMP threading layer is the only one that behaved well on the project machines;
* cached kernels must be module-level functions (closures never hit the cache).

The Numba cache directory is keyed by a hash of the sources of the compiled code (physics/,
layout.py, engine/, this module), and by those of any contact model registered from outside
dembpm (:func:`add_sources`).  Numba's cache only checks the timestamp of the file that defines
a kernel, not of the bodies it inlines from other modules, so a changed physics body could
otherwise be served stale from the cache.
"""
from __future__ import annotations

import hashlib
import os
from pathlib import Path

_PKG = Path(__file__).resolve().parent


def _source_hash() -> str:
    """Hash of the sources that compiled code is built from (physics/, engine/, layout.py, this file)."""
    h = hashlib.sha1()
    files = [_PKG / "_jit.py", _PKG / "layout.py"] + sorted((_PKG / "physics").rglob("*.py")) + sorted((_PKG / "engine").rglob("*.py"))
    for p in files:
        h.update(p.relative_to(_PKG).as_posix().encode())
        h.update(p.read_bytes())
    return h.hexdigest()[:16]


_MODELS_TAG = "+models-"


def _configure() -> None:
    if "NUMBA_CACHE_DIR" not in os.environ:
        base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
        os.environ["NUMBA_CACHE_DIR"] = os.path.join(base, "dembpm", "numba", _source_hash())
    # a directory keyed by a parent's registered models (add_sources) is not this process's
    # until it registers the same models itself
    os.environ["NUMBA_CACHE_DIR"] = os.environ["NUMBA_CACHE_DIR"].split(_MODELS_TAG)[0]
    os.environ.setdefault("NUMBA_THREADING_LAYER", "omp")


_configure()

import numba  # noqa: E402  (configured above)

numba.config.CACHE_DIR = os.environ["NUMBA_CACHE_DIR"]
numba.config.THREADING_LAYER = os.environ["NUMBA_THREADING_LAYER"]

from numba.extending import register_jitable  # noqa: E402

#: every cached CPU dispatcher of dembpm, in decoration order (:func:`compiled`, :func:`add_sources`)
_CACHED: list = []
#: set once a CUDA device version of dembpm code exists (:func:`mark_device_built`)
_DEVICE_BUILT: list = []


def _cached(**options):
    """``numba.njit(cache=True, **options)`` that also records the dispatcher in ``_CACHED``."""
    jit = numba.njit(cache=True, **options)

    def decorate(fn):
        dispatcher = jit(fn)
        _CACHED.append(dispatcher)
        return dispatcher
    return decorate


#: decorator for the per-element physics entry points (``contact_force``, ``bond_step``, wall
#: geometry, energies): plain scalar code (math module, tuples, no NumPy calls or allocation),
#: inlined into the CPU kernels.  A CUDA kernel compiles the same function, ``fn.py_func``,
#: with ``numba.cuda.jit(device=True)``.
body = _cached(inline="always", error_model="numpy")


def helper(fn):
    """Decorator for the sub-models the entry points call (``hertz_normal``, ``carry_vector``,
    ``uniform``, …): registered for Numba's CPU target (inlined), and marked so that the CUDA
    backend compiles a device version of the same source (numba-cuda rejects inlined
    ``register_jitable`` overloads when compiling for a real GPU:
    :func:`dembpm.engine.cuda_kernels.device_version`); from Python it runs as ordinary Python
    (same IEEE arithmetic)."""
    fn.dembpm_helper = True
    return register_jitable(inline="always", error_model="numpy")(fn)


#: decorator for CPU-kernel helpers inlined into the loops that call them (a non-inlined call
#: increfs/decrefs every array argument)
inline_kernel = _cached(inline="always", error_model="numpy")

#: decorator for serial compiled helpers
kernel = _cached(error_model="numpy")

#: decorator for parallel compiled kernels (one ``def`` per variant: see numba-notes)
parallel_kernel = _cached(parallel=True, error_model="numpy")


def compiled() -> list[str]:
    """Names of the dembpm functions already compiled in this process (CPU dispatchers with a
    compiled signature; ``"CUDA device code"`` once a device version exists): code that a change
    of the compiled sources — a contact model registered now — could no longer reach."""
    names = [d.py_func.__qualname__ for d in _CACHED if d.signatures]
    return names + (["CUDA device code"] if _DEVICE_BUILT else [])


def mark_device_built() -> None:
    """Called by the CUDA backend when it compiles the first device version of dembpm code."""
    if not _DEVICE_BUILT:
        _DEVICE_BUILT.append(True)


_BASE_CACHE_DIR = os.environ["NUMBA_CACHE_DIR"]
_EXTRA_SOURCES: dict = {}


def add_sources(paths) -> str:
    """Key the kernel cache also by these source files (a contact model's module registered from
    outside dembpm, whose laws the kernels inline): every cached dispatcher is pointed at the
    cache directory of the new key, so no kernel compiled without them is loaded.  Returns the
    directory.  Only before anything is compiled (:func:`compiled`)."""
    for p in paths:
        p = Path(p).resolve()
        _EXTRA_SOURCES[str(p)] = p.read_bytes()
    h = hashlib.sha1()
    for text in sorted(_EXTRA_SOURCES.values()):       # by content: the same model, wherever its file lies
        h.update(hashlib.sha1(text).digest())
    new = f"{_BASE_CACHE_DIR}{_MODELS_TAG}{h.hexdigest()[:12]}"
    os.environ["NUMBA_CACHE_DIR"] = new
    numba.config.CACHE_DIR = new
    for d in _CACHED:
        d.enable_caching()
    return new


def set_threads(n: int) -> None:
    """Set the number of worker threads for the parallel kernels (1 … cores)."""
    maxn = numba.config.NUMBA_NUM_THREADS
    if not isinstance(n, (int,)) or isinstance(n, bool) or n < 1 or n > maxn:
        from ._validate import ParameterError

        raise ParameterError(f"threads must be an integer in [1, {maxn}] (count), got {n!r}")
    numba.set_num_threads(n)
