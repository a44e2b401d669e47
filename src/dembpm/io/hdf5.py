"""HDF5 results file: series (with units), broken bonds, metadata (resolved config, package
version, seed, dt) and particle/bond snapshots.  Written atomically."""
from __future__ import annotations

import json

import numpy as np

from .atomic import atomic_write
from .jsontext import json_text


def write_results(path: str, result, snapshots=(), version: str = "") -> str:
    import h5py

    def write(tmp):
        with h5py.File(tmp, "w") as f:
            f.attrs["format"] = "dembpm-results-1"
            f.attrs["kind"] = result.kind
            f.attrs["dembpm_version"] = version
            f.attrs["config_json"] = json_text(result.config)
            f.attrs["summary_json"] = json_text(result.summary)
            f.attrs["seed"] = int(result.config.get("seed", 0))
            f.attrs["dt_s"] = float(result.summary.get("dt_s", 0.0))
            g = f.create_group("series")
            for k, v in result.series.items():
                g.create_dataset(k, data=np.asarray(v))
            b = f.create_group("broken_bonds")
            log = result.broken_bonds
            for k in ("step", "time", "bond", "i", "j", "position", "strain"):
                b.create_dataset(k, data=np.asarray(log[k]))
            b.create_dataset("cause", data=np.array([str(c) for c in log["cause"]], dtype="S"))
            s = f.create_group("snapshots")
            for k, snap in enumerate(snapshots):
                h = s.create_group(f"{k:05d}")
                h.attrs["time_s"] = snap["time_s"]
                h.attrs["step"] = snap["step"]
                for name in ("position", "velocity", "angular_velocity", "force", "radius", "material", "bond_i",
                             "bond_j", "bond_strain", "bond_active", "wall_kind", "wall_position", "wall_axis",
                             "wall_radius"):
                    h.create_dataset(name, data=np.asarray(snap[name]), compression="gzip", compression_opts=1)
    return atomic_write(path, write)


def read_results(path: str) -> dict:
    import h5py
    with h5py.File(path, "r") as f:
        out = {"kind": f.attrs["kind"], "config": json.loads(f.attrs["config_json"]),
               "summary": json.loads(f.attrs["summary_json"]),
               "series": {k: f["series"][k][()] for k in f["series"]},
               "broken_bonds": {k: f["broken_bonds"][k][()] for k in f["broken_bonds"]},
               "snapshots": [{**{k: g[k][()] for k in g}, "time_s": g.attrs["time_s"], "step": g.attrs["step"]}
                             for _, g in sorted(f["snapshots"].items())]}
    return out
