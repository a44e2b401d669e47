"""Test configuration: ``factories`` (tiny systems) is importable from every test module."""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))


#: most pytest-xdist workers ``-n auto`` starts: each compiles (or loads) the kernels and runs
#: tests that start processes and threads of their own, so more workers than this mostly contend
MAX_WORKERS = 4


def pytest_xdist_auto_num_workers(config):
    return max(1, min(os.cpu_count() or 1, MAX_WORKERS))


def pytest_sessionstart(session):
    """Before pytest-xdist starts its workers (its own hook runs last): compile the engine's
    kernels once, on a tiny bonded granule between plates, so that the workers — and the
    command-line runs and child processes the tests start — load them from Numba's cache instead
    of each compiling the same kernels at the same time on a fresh clone (a no-op when cached)."""
    if os.environ.get("PYTEST_XDIST_WORKER") or not getattr(session.config.option, "numprocesses", None):
        return
    import factories
    factories.agglomerate_between_plates().run(5)


import pytest  # noqa: E402


@pytest.fixture(scope="session")
def shared_granule(tmp_path_factory, worker_id):
    """``shared_granule(name, seed=1, **generate_kw)``: ``generate(preset(name), seed, …)``, built
    once per test session for all pytest-xdist workers (a template in the session's shared temporary
    folder, written by the first worker to ask while the others wait on its lock, then loaded —
    bit for bit the generated granule: tests/granules/test_agglomerate.py checks the round trip).
    For tests that need *a* study granule; the tests of generation itself call ``generate``."""
    import fcntl
    from dembpm.granules.agglomerate import Agglomerate, generate
    from dembpm.granules.presets import preset
    base = tmp_path_factory.getbasetemp()
    root = (base.parent if worker_id != "master" else base) / "shared_granules"
    root.mkdir(exist_ok=True)

    def get(name, seed=1, **kw):
        key = "_".join([name, str(seed), *(f"{k}-{v}" for k, v in sorted(kw.items()))])
        path = root / f"{key}.npz"
        with open(root / f"{key}.lock", "w") as lock:
            fcntl.flock(lock, fcntl.LOCK_EX)
            if not path.exists():
                generate(preset(name), seed=seed, **kw).save(str(path))
            return Agglomerate.load(str(path))
    return get
