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
