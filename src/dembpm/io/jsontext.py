"""Strict JSON for results: a quantity a run could not give is ``null``, never ``NaN``."""
from __future__ import annotations

import json

import numpy as np


def finite_or_null(v):
    """``v`` with every non-finite float (NaN, ±inf) and NumPy scalar or array turned into JSON
    values: a quantity a run could not give is ``null``, never ``NaN`` (which is not JSON)."""
    if isinstance(v, dict):
        return {k: finite_or_null(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [finite_or_null(x) for x in v]
    if isinstance(v, np.ndarray):
        return finite_or_null(v.tolist())
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    if isinstance(v, np.integer):
        return int(v)
    if isinstance(v, (float, np.floating)):
        return float(v) if np.isfinite(v) else None
    return v


def json_text(doc, indent=None) -> str:
    """Strict JSON of a summary (``null`` for what could not be found; no NaN)."""
    return json.dumps(finite_or_null(doc), indent=indent, default=str, allow_nan=False)


