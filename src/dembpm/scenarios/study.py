"""The study's MPT variants as ready configuration files (``studies/*.toml``, also in
``examples/mpt_study``): ``dembpm mpt --study NAME [--scale F]``.  Each file states the variant's
size, its expected memory and its estimated wall time (``benchmarks/mpt_study.py`` measures
them); ``[study] scale`` (or ``--scale``) runs a scaled-down form, theory.md (48b)."""
from __future__ import annotations

import os

from .._validate import ParameterError, read_toml

STUDY_DIR = os.path.join(os.path.dirname(__file__), "studies")


def names() -> list[str]:
    """The study variants shipped with the package, sorted."""
    return sorted(f[:-5] for f in os.listdir(STUDY_DIR) if f.endswith(".toml"))


def path(name: str) -> str:
    if name not in names():
        raise ParameterError(f"--study {name!r} is not a study variant; accepted: {', '.join(names())}")
    return os.path.join(STUDY_DIR, name + ".toml")


def raw(name: str) -> dict:
    """The variant's configuration as read (not yet resolved)."""
    return read_toml(path(name))


def header(name: str) -> str:
    """The comment block at the top of the variant's file: size, memory, wall-time estimates."""
    lines = []
    with open(path(name), encoding="utf-8") as fh:
        for line in fh:
            if not line.startswith("#"):
                break
            lines.append(line[1:].rstrip()[1:] if line.startswith("# ") else line[1:].rstrip())
    return "\n".join(lines)
