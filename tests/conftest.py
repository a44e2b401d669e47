"""Test configuration: ``factories`` (tiny systems) is importable from every test module."""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))


#: most pytest-xdist workers ``-n auto`` starts: each compiles (or loads) the kernels and runs
#: tests that start processes and threads of their own, so more workers than this mostly contend
MAX_WORKERS = 4


def pytest_xdist_auto_num_workers(config):
    return max(1, min(os.cpu_count() or 1, MAX_WORKERS))
