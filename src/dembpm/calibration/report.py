"""Reports of sensitivity studies and calibrations: tables (CSV, JSON) and plots (PNG), every
file written atomically.  Units are in every column name and axis label."""
from __future__ import annotations

import csv
import io
import json
import math
import os

import numpy as np

from ..io.atomic import pyplot, save_png, write_text


def write_json(path, obj):
    return write_text(path, json.dumps(obj, indent=2, default=_default, allow_nan=True))


def _default(o):
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    return str(o)


def write_csv(path, rows, columns=None):
    columns = columns or list(dict.fromkeys(k for r in rows for k in r))
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=columns, extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})
    return write_text(path, buf.getvalue())


# --------------------------------------------------------------------------- calibration
def objective_history_plot(history, path, unit="N²"):
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6, 4))
    it = [h["iteration"] for h in history]
    best = [h["best"] for h in history]
    ax.semilogy(it, best, "o-", ms=3, label="best objective")
    mean = [h["mean"] for h in history]
    if all(math.isfinite(m) for m in mean):
        ax.semilogy(it, mean, "-", alpha=0.5, label="swarm mean")
    ax.set_xlabel("iteration [-]")
    ax.set_ylabel(f"objective J [{unit}]")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    return save_png(fig, path)


def best_curve_plot(curve, record, path, label="best simulation", problem=None):
    """The experimental curve, the best run's punch force and — when the problem scores a
    processed force (post_crush = zero) — that force and the simulated crushing point."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(curve.displacement_m * 1e3, curve.force_N, "k-", lw=2, label=f"experiment ({curve.name})")
    if record is not None and record.curve:
        u = np.asarray(record.curve["displacement_m"])
        F = np.asarray(record.curve["force_N"])
        members = record.curve.get("members")
        for k, c in enumerate(members or []):             # an ensemble objective: each granule, then the mean
            ax.plot(np.asarray(c["displacement_m"]) * 1e3, c["force_N"], "-", color="0.6", lw=0.8,
                    label="granules of the ensemble" if k == 0 else None)
        ax.plot(u * 1e3, F, "C0-", label=f"{label} (mean of {len(members)} granules)" if members else label)
        s = record.summary
        if problem is not None and hasattr(problem, "scored_force") and not members:
            Fs = problem.scored_force(u, F, record.curve.get("active_bonds"))
            if not np.array_equal(Fs, F):
                ax.plot(u * 1e3, Fs, "C1--", label="as scored (0 after the simulated crush)")
        if s.get("crushing_displacement_m") is not None and s.get("crushing_force_N") is not None:
            ax.plot([s["crushing_displacement_m"] * 1e3], [s["crushing_force_N"]], "C3o",
                    label=f"simulated crushing point ({s.get('crushing_rule', '')})")
    ax.set_xlabel("displacement [mm]")
    ax.set_ylabel("punch force [N]")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return save_png(fig, path)


def calibration_report(result, problem, out: str) -> dict:
    """Write ``calibration.json``, ``history.csv``, ``objective_history.png`` and
    ``best_curve.png`` into ``out``."""
    os.makedirs(out, exist_ok=True)
    space = problem.space
    d = result.to_dict()
    d["parameters"] = space.to_dict()["parameters"]
    d["objective_kind"] = getattr(problem, "objective_kind", "")
    paths = {"summary": write_json(os.path.join(out, "calibration.json"), d)}
    rows = []
    for h in result.history:
        r = {"iteration": h["iteration"], "evaluations": h["evaluations"], "best_objective": h["best"],
             "mean_objective": h["mean"], "inertia": h["inertia"], "neighborhood": h["neighborhood"],
             "stall_counter": h["stall"]}
        for p in space:
            r[f"best_{p.name}_{p.unit}"] = h["best_values"][p.name]
        rows.append(r)
    paths["history"] = write_csv(os.path.join(out, "history.csv"), rows)
    unit = "N²" if getattr(problem, "objective_kind", "sse") == "sse" else "-"
    paths["objective_plot"] = objective_history_plot(result.history, os.path.join(out, "objective_history.png"),
                                                     unit)
    if getattr(problem, "curve", None) is not None:
        paths["curve_plot"] = best_curve_plot(problem.curve, result.best_record,
                                              os.path.join(out, "best_curve.png"), problem=problem)
        if result.best_record is not None and result.best_record.curve:
            c = result.best_record.curve
            paths["best_curve"] = write_csv(os.path.join(out, "best_curve.csv"),
                                            [{"displacement_m": u, "force_N": f}
                                             for u, f in zip(c["displacement_m"], c["force_N"])])
    return paths


# --------------------------------------------------------------------------- sensitivity
def oat_plot(res, path):
    plt = pyplot()
    outs = [k for k in res.base_outputs]
    fig, axes = plt.subplots(1, len(outs), figsize=(5 * len(outs), 0.5 * len(res.rows) + 2), squeeze=False)
    labels = [f"{r['parameter']} {r['direction']}" for r in res.rows]
    y = np.arange(len(labels))
    for ax, o in zip(axes[0], outs):
        v = np.array([100 * r[f"{o}_change"] if math.isfinite(r[f"{o}_change"]) else 0.0 for r in res.rows])
        colors = ["C3" if abs(x) >= 100 * res.threshold else "C0" for x in v]
        ax.barh(y, v, color=colors)
        ax.axvline(100 * res.threshold, color="k", ls="--", lw=0.8)
        ax.axvline(-100 * res.threshold, color="k", ls="--", lw=0.8)
        ax.set_yticks(y)
        ax.set_yticklabels(labels, fontsize=8)
        ax.set_xlabel(f"change of {o} [%]")
        ax.grid(True, axis="x", alpha=0.3)
    fig.suptitle(f"one-at-a-time ×/÷{res.factor:g}; red: |change| ≥ {100 * res.threshold:g} %")
    fig.tight_layout()
    return save_png(fig, path)


def morris_plot(res, path):
    plt = pyplot()
    outs = list(res.outputs)
    fig, axes = plt.subplots(1, len(outs), figsize=(5 * len(outs), 0.4 * len(res.names) + 2), squeeze=False)
    y = np.arange(len(res.names))
    for ax, o in zip(axes[0], outs):
        m = np.array(res.outputs[o]["mu_star"], float)
        c = np.array(res.outputs[o]["mu_star_conf"], float)
        ax.barh(y, m, xerr=np.where(np.isfinite(c), c, 0.0), color="C0")
        ax.set_yticks(y)
        ax.set_yticklabels(res.names, fontsize=8)
        ax.set_xlabel(f"Morris μ* of {o} [output unit, across the search range]")
        ax.grid(True, axis="x", alpha=0.3)
    fig.suptitle(f"Morris screening: {res.trajectories} trajectories, {res.levels} levels")
    fig.tight_layout()
    return save_png(fig, path)


def sensitivity_report(oat=None, mor=None, out: str = ".") -> dict:
    os.makedirs(out, exist_ok=True)
    paths = {}
    if oat is not None:
        paths["oat_table"] = write_csv(os.path.join(out, "oat.csv"), oat.rows)
        paths["oat_plot"] = oat_plot(oat, os.path.join(out, "oat.png"))
    if mor is not None:
        rows = []
        for o, d in mor.outputs.items():
            for k, n in enumerate(mor.names):
                rows.append({"output": o, "parameter": n, "mu": d["mu"][k], "mu_star": d["mu_star"][k],
                             "sigma": d["sigma"][k], "mu_star_conf": d["mu_star_conf"][k]})
        paths["morris_table"] = write_csv(os.path.join(out, "morris.csv"), rows)
        paths["morris_plot"] = morris_plot(mor, os.path.join(out, "morris.png"))
    summary = {"oat": None if oat is None else oat.to_dict(), "morris": None if mor is None else mor.to_dict()}
    paths["summary"] = write_json(os.path.join(out, "sensitivity.json"), summary)
    return paths
