"""Checkpoints without pickle: one ``.npz`` file of plain arrays plus a JSON document.

A run state (dicts, lists, tuples, numbers, strings, NumPy arrays and scalars, and objects of
an explicit list of classes) is written as a JSON tree whose arrays sit in the same ``.npz`` as
``a0``, ``a1``, …; the tree itself is the uint8 array ``meta``.  Loading uses
``numpy.load(allow_pickle=False)`` and rebuilds only the allowed classes, by creating the
object without calling its constructor and setting its attributes: a crafted file can hold
wrong numbers, never code.  The caller checks the document's metadata (format, package
version, code digest, run settings) before using the state.

Tree nodes: JSON scalars as themselves; ``[...]`` a list; ``{"t": [...]}`` a tuple;
``{"d": [[key, value], ...]}`` a dict (keys of any allowed kind); ``{"a": k}`` the array
``a<k>``; ``{"s": k}`` the NumPy scalar ``a<k>[()]``; ``{"o": "module:Class", "f": {...}}`` an
object of an allowed class with its attributes.

The file also holds ``digest``: a SHA-256 of the document and of every array (name, dtype,
shape, bytes).  A file changed after it was written — an array swapped in from another run, an
offset or a step count edited — no longer matches it and is refused before anything is rebuilt.
"""
from __future__ import annotations

import hashlib
import json
import zipfile

import numpy as np

from .atomic import atomic_write


class CheckpointError(ValueError):
    """A checkpoint file that cannot be read, or one that holds something not allowed."""


def class_name(cls) -> str:
    return f"{cls.__module__}:{cls.__qualname__}"


def _encode(obj, arrays: list, allowed: dict, memo: dict):
    if obj is None or isinstance(obj, (bool, str)):
        return obj
    if isinstance(obj, (int, float)) and type(obj) in (int, float):
        return obj
    if isinstance(obj, np.ndarray):
        if obj.dtype == object:
            raise CheckpointError("an object array cannot go into a checkpoint")
        if id(obj) not in memo:             # one array held in two places stays one array
            arrays.append(obj)
            memo[id(obj)] = len(arrays) - 1
        return {"a": memo[id(obj)]}
    if isinstance(obj, np.generic):
        arrays.append(np.asarray(obj))
        return {"s": len(arrays) - 1}
    if isinstance(obj, list):
        return [_encode(v, arrays, allowed, memo) for v in obj]
    if isinstance(obj, tuple):
        return {"t": [_encode(v, arrays, allowed, memo) for v in obj]}
    if isinstance(obj, dict):
        return {"d": [[_encode(k, arrays, allowed, memo), _encode(v, arrays, allowed, memo)] for k, v in obj.items()]}
    name = class_name(type(obj))
    if name not in allowed or not hasattr(obj, "__dict__"):
        raise CheckpointError(f"{name} is not a checkpointable type")
    return {"o": name, "f": {k: _encode(v, arrays, allowed, memo) for k, v in vars(obj).items()}}


def _decode(node, arrays, allowed: dict):
    if node is None or isinstance(node, (bool, int, float, str)):
        return node
    if isinstance(node, list):
        return [_decode(v, arrays, allowed) for v in node]
    if not isinstance(node, dict) or len(node) not in (1, 2):
        raise CheckpointError("malformed tree node")
    if "a" in node or "s" in node:
        k = node.get("a", node.get("s"))
        key = f"a{k}"
        if not isinstance(k, int) or key not in arrays:
            raise CheckpointError(f"missing array {k!r}")
        a = arrays[key]
        return a[()] if "s" in node else a
    if "t" in node:
        return tuple(_decode(v, arrays, allowed) for v in node["t"])
    if "d" in node:
        out = {}
        for pair in node["d"]:
            if not isinstance(pair, list) or len(pair) != 2:
                raise CheckpointError("malformed dict entry")
            out[_decode(pair[0], arrays, allowed)] = _decode(pair[1], arrays, allowed)
        return out
    if "o" in node:
        cls = allowed.get(node["o"])
        if cls is None:
            raise CheckpointError(f"{node['o']!r} is not a checkpointable type")
        obj = cls.__new__(cls)
        fields = node.get("f", {})
        if not isinstance(fields, dict):
            raise CheckpointError("malformed object fields")
        obj.__dict__.update({str(k): _decode(v, arrays, allowed) for k, v in fields.items()})
        return obj
    raise CheckpointError("malformed tree node")


def digest(text: bytes, arrays: dict) -> str:
    """SHA-256 (hex) of the document ``text`` and the arrays ``a0``, ``a1``, … of ``arrays``."""
    h = hashlib.sha256(text)
    for k in range(len(arrays)):
        a = np.ascontiguousarray(arrays[f"a{k}"])
        h.update(f"a{k}:{a.dtype.str}:{a.shape};".encode())
        h.update(a.tobytes())
    return h.hexdigest()


def save(path: str, meta: dict, state, allowed) -> str:
    """Write ``state`` (see the module docstring) and the JSON-able ``meta`` atomically to ``path``."""
    allowed = {class_name(c): c for c in allowed}
    arrays: list = []
    doc = {"meta": meta, "state": _encode(state, arrays, allowed, {})}
    text = json.dumps(doc, allow_nan=True).encode("utf-8")

    named = {f"a{k}": a for k, a in enumerate(arrays)}
    sealed = np.frombuffer(digest(text, named).encode("ascii"), dtype=np.uint8)

    def write(tmp):
        with open(tmp, "wb") as fh:
            np.savez(fh, meta=np.frombuffer(text, dtype=np.uint8), digest=sealed, **named)
    return atomic_write(path, write)


def read_meta(path: str) -> tuple[dict, object, dict]:
    """(meta, encoded state tree, arrays) of a checkpoint file, nothing rebuilt yet."""
    try:
        with open(path, "rb") as fh, np.load(fh, allow_pickle=False) as z:   # (closed even when not a zip)
            arrays = {k: z[k] for k in z.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as e:
        raise CheckpointError(f"not a readable checkpoint ({type(e).__name__}: {e})") from None
    if "meta" not in arrays or arrays["meta"].dtype != np.uint8:
        raise CheckpointError("not a dembpm checkpoint (no metadata)")
    sealed = arrays.pop("digest", None)
    text = arrays.pop("meta").tobytes()
    names = {f"a{k}" for k in range(len(arrays))}
    if sealed is None or sealed.dtype != np.uint8 or set(arrays) != names or \
            sealed.tobytes() != digest(text, arrays).encode("ascii"):
        raise CheckpointError("its contents do not match the digest written with them: the file was changed "
                              "(or assembled from other files) after dembpm wrote it")
    try:
        doc = json.loads(text.decode("utf-8"))
    except (UnicodeDecodeError, ValueError) as e:
        raise CheckpointError(f"corrupt metadata ({e})") from None
    if not isinstance(doc, dict) or not isinstance(doc.get("meta"), dict) or "state" not in doc:
        raise CheckpointError("not a dembpm checkpoint (no metadata)")
    return doc["meta"], doc["state"], arrays


def rebuild(tree, arrays: dict, allowed):
    """The state of a tree from :func:`read_meta`, rebuilding only the ``allowed`` classes."""
    return _decode(tree, arrays, {class_name(c): c for c in allowed})
