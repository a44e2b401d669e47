"""Results of a scenario: time series, broken-bond log, summary; written atomically."""
from __future__ import annotations

import csv
import io
import json
import os
from dataclasses import dataclass, field

import numpy as np

from ..errors import ParameterError
from ..io.atomic import write_text
from ..io.jsontext import finite_or_null, json_text  # noqa: F401  (re-exported)


def _csv(columns: dict) -> str:
    buf = io.StringIO()
    w = csv.writer(buf)
    names = list(columns)
    w.writerow(names)
    n = len(next(iter(columns.values()))) if columns else 0
    for k in range(n):
        w.writerow([repr(float(columns[c][k])) if np.issubdtype(np.asarray(columns[c]).dtype, np.floating)
                    else columns[c][k] for c in names])
    return buf.getvalue()


@dataclass
class Result:
    kind: str                          # "SPT" or "MPT"
    series: dict                       # column name (unit in the name) -> array
    broken_bonds: dict                 # the engine's log
    summary: dict
    config: dict = field(default_factory=dict)
    snapshots: list = field(default_factory=list)     # particle/bond states (io.vtk.snapshot)

    def write(self, folder: str) -> dict:
        """Write series.csv, broken_bonds.csv, summary.json, results.h5 (HDF5: series, log, metadata,
        snapshots) and paraview/ (particles, bonds and walls: .vtp + .pvd collections), each atomically."""
        os.makedirs(folder, exist_ok=True)
        paths = {"series": os.path.join(folder, "series.csv"),
                 "broken_bonds": os.path.join(folder, "broken_bonds.csv"),
                 "summary": os.path.join(folder, "summary.json")}
        write_text(paths["series"], _csv(self.series))
        log = self.broken_bonds
        cols = {"step": log["step"], "time_s": log["time"], "bond": log["bond"], "particle_i": log["i"],
                "particle_j": log["j"], "x_m": log["position"][:, 0], "y_m": log["position"][:, 1],
                "z_m": log["position"][:, 2], "cause": log["cause"], "strain": log["strain"]}
        write_text(paths["broken_bonds"], _csv(cols))
        doc = {"kind": self.kind, "summary": self.summary, "config": self.config}
        write_text(paths["summary"], json_text(doc, indent=2))
        from .. import __version__
        from ..io import hdf5, vtk
        paths["hdf5"] = hdf5.write_results(os.path.join(folder, "results.h5"), self, self.snapshots, __version__)
        pv = os.path.join(folder, "paraview")
        vtk.remove_stale(pv, len(self.snapshots))          # no frames of an earlier run beside these
        if self.snapshots:
            for k, snap in enumerate(self.snapshots):
                vtk.write_snapshot(pv, k, snap)
            times = [s["time_s"] for s in self.snapshots]
            paths["paraview"] = vtk.write_collection(pv, times, "particles")
            vtk.write_collection(pv, times, "bonds")
            vtk.write_collection(pv, times, "walls")
        return paths

    @classmethod
    def read(cls, folder: str) -> "Result":
        """A results folder written by :meth:`write`; a missing or unreadable one is a
        :class:`~dembpm.errors.ParameterError` naming the folder."""
        if not os.path.isdir(folder):
            raise ParameterError(f"results folder {folder!r} does not exist (give a folder written by "
                                 "dembpm spt/mpt/run)")
        try:
            with open(os.path.join(folder, "summary.json"), encoding="utf-8") as fh:
                doc = json.load(fh)
            series = _read_csv(os.path.join(folder, "series.csv"))
            raw = _read_csv(os.path.join(folder, "broken_bonds.csv"), text=("cause",))
            return cls._from_parts(doc, series, raw)
        except (OSError, ValueError, KeyError, IndexError, TypeError, AttributeError) as e:
            raise ParameterError(f"results folder {folder!r} is not a complete dembpm results folder "
                                 f"(summary.json, series.csv, broken_bonds.csv): {e}") from None

    @classmethod
    def _from_parts(cls, doc, series, raw) -> "Result":
        log = {"step": raw["step"].astype(np.int64), "time": raw["time_s"], "bond": raw["bond"].astype(np.int64),
               "i": raw["particle_i"].astype(np.int64), "j": raw["particle_j"].astype(np.int64),
               "position": np.stack([raw["x_m"], raw["y_m"], raw["z_m"]], axis=1) if len(raw["x_m"])
               else np.zeros((0, 3)), "cause": raw["cause"], "strain": raw["strain"]}
        return cls(doc["kind"], series, log, doc["summary"], doc.get("config", {}))


def _jsonable(v):
    if isinstance(v, (np.integer,)):
        return int(v)
    if isinstance(v, (np.floating,)):
        return float(v)
    if isinstance(v, np.ndarray):
        return v.tolist()
    return str(v)


def _read_csv(path, text=()):
    with open(path, encoding="utf-8", newline="") as fh:
        rows = list(csv.reader(fh))
    names, data = rows[0], rows[1:]
    out = {}
    for k, name in enumerate(names):
        col = [r[k] for r in data]
        out[name] = np.array(col, dtype=object) if name in text else np.array([float(c) for c in col])
    return out
