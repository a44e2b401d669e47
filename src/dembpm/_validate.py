"""Validation helpers: every bad input is rejected in Python, before any compiled work starts,
with a message that names the parameter, its unit and the accepted range."""
from __future__ import annotations

import math
import os
import stat
from typing import Any

import numpy as np

from .errors import ParameterError


def number(name: str, value: Any, unit: str, lo: float = -math.inf, hi: float = math.inf,
           lo_open: bool = False, hi_open: bool = False) -> float:
    """Return ``value`` as float after checking it lies in the interval [lo, hi] (or open)."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ParameterError(f"{name} must be a number ({unit}), got {type(value).__name__} {value!r}")
    v = float(value)
    rng = f"{'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"
    if math.isnan(v):
        raise ParameterError(f"{name} = nan ({unit}) is not a number; accepted range {rng}")
    bad = (v < lo or v > hi or (lo_open and v == lo) or (hi_open and v == hi))
    if bad:
        raise ParameterError(f"{name} = {v:g} {unit} is outside the accepted range {rng} {unit}")
    return v


def choice(name: str, value: Any, accepted: tuple) -> str:
    """``value`` if it is one of the strings ``accepted``, else a ParameterError naming them."""
    if not isinstance(value, str) or value not in accepted:
        raise ParameterError(f"{name} must be one of {', '.join(repr(a) for a in accepted)}, got {value!r}")
    return value


def positive_int_arg(text: str) -> int:
    """An argparse type: an integer >= 1 (``--checkpoint-every``, ``--stop-after``)."""
    import argparse
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"{text} must be at least 1")
    return v


def integer(name: str, value: Any, lo: int | None = None, hi: int | None = None, unit: str = "count") -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ParameterError(f"{name} must be an integer ({unit}), got {type(value).__name__} {value!r}")
    v = int(value)
    if (lo is not None and v < lo) or (hi is not None and v > hi):
        raise ParameterError(f"{name} = {v} is outside the accepted range "
                             f"[{'-inf' if lo is None else lo}, {'inf' if hi is None else hi}] ({unit})")
    return v


def vector(name: str, value: Any, unit: str, n: int = 3) -> tuple[float, ...]:
    try:
        arr = np.asarray(value, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be a sequence of {n} numbers ({unit}), got {value!r}") from None
    if arr.size != n or not np.all(np.isfinite(arr)):
        raise ParameterError(f"{name} must be {n} finite numbers ({unit}), got {value!r}")
    return tuple(float(a) for a in arr)


def array(name: str, value: Any, unit: str, shape: tuple, dtype=np.float64,
          lo: float = -math.inf, hi: float = math.inf, lo_open: bool = False) -> np.ndarray:
    """Check an array's shape (-1 = any) and range; return a C-contiguous copy of ``dtype``."""
    try:
        arr = np.array(value, dtype=dtype, copy=True, order="C")
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be an array of numbers ({unit})") from None
    if arr.ndim != len(shape) or any(s not in (-1, a) for s, a in zip(shape, arr.shape)):
        want = "x".join("N" if s == -1 else str(s) for s in shape)
        raise ParameterError(f"{name} must have shape {want}, got {arr.shape}")
    if arr.size:
        if np.issubdtype(arr.dtype, np.floating) and not np.all(np.isfinite(arr)):
            raise ParameterError(f"{name} contains NaN or Inf ({unit})")
        amin, amax = arr.min(), arr.max()
        if amin < lo or amax > hi or (lo_open and amin == lo):
            rng = f"{'(' if lo_open else '['}{lo:g}, {hi:g}]"
            raise ParameterError(f"{name} has values in [{amin:g}, {amax:g}] {unit}, outside the accepted "
                                 f"range {rng} {unit}")
    return arr


def read_text(path: str, what: str) -> str:
    """The text of a UTF-8 file; unreadable or non-UTF-8 files raise ParameterError naming the path
    and ``what`` it should be (e.g. "a MUSEN text scene")."""
    try:
        with open(path, encoding="utf-8", newline="") as fh:
            return fh.read()
    except OSError as e:
        raise ParameterError(f"{path}: cannot read {what}: {e.strerror}") from None
    except UnicodeDecodeError as e:
        raise ParameterError(f"{path}: not a UTF-8 text file ({what} must be UTF-8 text): {e.reason} at byte "
                             f"{e.start}") from None


def read_toml(path: str) -> dict:
    """A TOML file as a dict; unreadable or invalid files raise ParameterError naming the path."""
    import tomllib
    try:
        with open(path, "rb") as fh:
            return tomllib.load(fh)
    except tomllib.TOMLDecodeError as e:
        raise ParameterError(f"{path}: not valid TOML: {e}") from None
    except UnicodeDecodeError as e:
        raise ParameterError(f"{path}: not a UTF-8 text file (TOML must be UTF-8): {e.reason} at byte {e.start}") from None
    except OSError as e:
        raise ParameterError(f"{path}: cannot read: {e.strerror}") from None


def sections(raw: dict, schema: dict, check) -> dict:
    """Validate a configuration's ``[section] key = value`` tables against ``schema``
    ({section: {key: spec}}); ``check(section, key, value)`` converts one value."""
    cfg = {}
    for section, table in raw.items():
        if section not in schema:
            raise ParameterError(f"unknown section [{section}]; accepted: {', '.join('[' + s + ']' for s in schema)}")
        if not isinstance(table, dict):
            raise ParameterError(f"[{section}] must be a table")
        for key, value in table.items():
            if key not in schema[section]:
                raise ParameterError(f"unknown key [{section}] {key}; accepted: {', '.join(schema[section])}")
            cfg.setdefault(section, {})[key] = check(section, key, value)
    return cfg


def config_value(where: str, value, unit: str, lo, hi, typ: str):
    """One configuration value of type ``str`` (non-empty), ``bool``, ``table``, ``int``
    (lo ≤ v ≤ hi), ``num`` (lo < v ≤ hi; lo = −inf admits −inf), ``num0`` (lo ≤ v ≤ hi) or
    ``dt`` (a ``num`` or "advised" → None); the error names ``where``, the value, the unit and
    the range."""
    if typ == "str":
        if not isinstance(value, str) or not value:
            raise ParameterError(f"{where} = {value!r} must be a non-empty string")
        return value
    if typ == "bool":
        if not isinstance(value, bool):
            raise ParameterError(f"{where} = {value!r} must be true or false")
        return value
    if typ == "table":
        if not isinstance(value, dict):
            raise ParameterError(f"{where} must be a table")
        return value
    if typ == "dt" and value == "advised":
        return None
    if typ == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            raise ParameterError(f"{where} = {value!r} must be an integer ({unit}) in [{lo}, {hi}]")
        if not lo <= value <= hi:
            raise ParameterError(f"{where} = {value} {unit} is outside the accepted range [{lo}, {hi}] {unit}")
        return int(value)
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(f"{where} = {value!r} must be a number ({unit})" + (' or "advised"' if typ == "dt" else "")
                             + f" in ({lo:g}, {hi:g}]")
    if not math.isfinite(value) and not (lo == -math.inf and value == -math.inf):
        top = f"{hi:g})" if hi == math.inf else f"{hi:g}]"
        raise ParameterError(f"{where} = {value!r} {unit} must be a finite number in "
                             + ("[" if typ == "num0" else "(") + f"{lo:g}, {top} {unit}")
    if typ == "num0":
        if not lo <= value <= hi:
            raise ParameterError(f"{where} = {value!r} {unit} is outside the accepted range [{lo:g}, {hi:g}] {unit}")
        return float(value)
    if not (lo < value <= hi) and not (lo == -math.inf and value == -math.inf):
        raise ParameterError(f"{where} = {value!r} {unit} is outside the accepted range ({lo:g}, {hi:g}] {unit}")
    return float(value)


def shown(path, most: int = 200) -> str:
    """``repr(path)`` for an error line, cut in the middle beyond ``most`` characters (with the
    length said), so that a mistyped multi-megabyte argument does not fill the terminal."""
    r = repr(path)
    if len(r) <= most:
        return r
    return f"{r[:most // 2]}…{r[-most // 2:]} ({len(str(path))} characters)"


def _limit(name: str, default: int) -> int:
    try:
        return int(os.pathconf("/", name))
    except (OSError, ValueError, AttributeError):
        return default


def path_limits(path: str, what: str) -> None:
    """Refuse a path longer than the system accepts, or with a name longer than it accepts."""
    full = os.fsencode(os.path.abspath(path))
    path_max, name_max = _limit("PC_PATH_MAX", 4096), _limit("PC_NAME_MAX", 255)
    if len(full) >= path_max:
        raise ParameterError(f"{what} {shown(path)}: the path is {len(full)} bytes long, more than the {path_max - 1} "
                             "this system accepts")
    longest = max(full.split(os.fsencode(os.sep)), key=len)
    if len(longest) > name_max:
        raise ParameterError(f"{what} {shown(path)}: a name in it is {len(longest)} bytes long, more than the "
                             f"{name_max} this system accepts")


_KINDS = ((stat.S_ISDIR, "a folder"), (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
          (stat.S_ISFIFO, "a named pipe"), (stat.S_ISSOCK, "a socket"))


def not_a_regular_file(path: str) -> str | None:
    """What ``path`` (a symbolic link followed) is if it exists and is not a regular file ("a
    character device", …); None if it is a regular file or does not exist."""
    try:
        mode = os.stat(path).st_mode
    except (FileNotFoundError, NotADirectoryError):
        return None
    if stat.S_ISREG(mode):
        return None
    return next((what for test, what in _KINDS if test(mode)), "not a regular file")


def writable_folder(path: str, what: str) -> None:
    """Refuse (ParameterError) an output folder that is a file or that cannot be created or
    written, before any work starts."""
    path_limits(path, what)
    if os.path.exists(path) and not os.path.isdir(path):
        raise ParameterError(f"{what} {shown(path)} is a file, not a folder: give a folder for the results")
    probe = path
    while not os.path.exists(probe):
        parent = os.path.dirname(os.path.abspath(probe))
        if parent == os.path.abspath(probe):
            break
        probe = parent
    if not os.path.isdir(probe):
        raise ParameterError(f"{what} {shown(path)}: {shown(probe)} is a file, so the folder cannot be created")
    if not os.access(probe, os.W_OK | os.X_OK):
        raise ParameterError(f"{what} {shown(path)}: no permission to write in {shown(probe)} (choose a writable folder)")


def writable_file(path: str, what: str) -> None:
    """Refuse (ParameterError) an output file whose folder does not exist or cannot be written, or
    that names a folder, before any work starts."""
    path_limits(path, what)
    if os.path.isdir(path):
        raise ParameterError(f"{what} {shown(path)} is a folder: give a file name")
    kind = not_a_regular_file(path)
    if kind is not None:
        raise ParameterError(f"{what} {shown(path)} is {kind}, not a regular file: dembpm writes its output only "
                             "into regular files; give a file path")
    folder = os.path.dirname(os.path.realpath(path))
    if not os.path.isdir(folder):
        raise ParameterError(f"{what} {shown(path)}: the folder {shown(folder)} does not exist (create it first)")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise ParameterError(f"{what} {shown(path)}: no permission to write in {shown(folder)}")
