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
            Fs = problem.scored_force(u, F, record.curve.get("active_bonds"), record.curve.get("initial_bonds"))
            if not np.array_equal(Fs, F):
                ax.plot(u * 1e3, Fs, "C1--", label="as scored (0 after the simulated crush)")
        if s.get("crushing_displacement_m") is not None and s.get("crushing_force_N") is not None:
            ax.plot([s["crushing_displacement_m"] * 1e3], [s["crushing_force_N"]], "C3o",
                    label="simulated crushing point" + (f" ({s['crushing_rule']})" if s.get("crushing_rule") else
                                                        " (mean of the granules')" if members else ""))
    ax.set_xlabel("displacement [mm]")
    ax.set_ylabel("punch force [N]")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return save_png(fig, path)


def calibration_summary(result, problem) -> dict:
    """The calibration's outcome in short (summary.json): method, best point, J, the intervals
    with their checks, the warnings and diagnostics, the cost."""
    space = problem.space
    iv = None if result.intervals is None else result.intervals.to_dict(space)
    unit = "N²" if getattr(problem, "objective_kind", "sse") == "sse" else "-"
    return {"kind": "calibration", "method": result.method, "objective_unit": unit,
            "best": {p.name: {"value": result.best[p.name], "unit": p.unit,
                              "interval": None if iv is None else [iv["parameters"][p.name]["lo"],
                                                                   iv["parameters"][p.name]["hi"]]}
                     for p in space},
            "objective": result.objective, "trusted": not result.warnings, "warnings": list(result.warnings),
            "diagnostics": result.diagnostics, "intervals": iv, "exitflag": result.exitflag, "message": result.message,
            "points": result.evaluations, "runs": result.spts, "computed": result.computed, "served": result.served,
            "failed": result.failed, "wall_time_s": result.wall_time_s}


def calibration_report(result, problem, out: str) -> dict:
    """Write ``calibration.json`` (everything, with the history), ``summary.json`` (the outcome:
    best point, intervals, warnings), ``history.csv``, ``objective_history.png``,
    ``best_curve.png`` and ``uncertainty.png`` into ``out``."""
    from ..io.jsontext import json_text
    os.makedirs(out, exist_ok=True)
    space = problem.space
    d = result.to_dict()
    d["parameters"] = space.to_dict()["parameters"]
    d["objective_kind"] = getattr(problem, "objective_kind", "")
    paths = {"calibration": write_json(os.path.join(out, "calibration.json"), d),
             "summary": write_text(os.path.join(out, "summary.json"),
                                   json_text(calibration_summary(result, problem), indent=2))}
    rows = []
    for h in result.history:
        r = {"iteration": h["iteration"], "evaluations": h["evaluations"], "best_objective": h["best"],
             "mean_objective": h["mean"]}
        for k in ("inertia", "neighborhood", "stall", "ei_max"):
            if k in h:
                r["stall_counter" if k == "stall" else k] = h[k]
        for p in space:
            r[f"best_{p.name}_{p.unit}"] = h["best_values"][p.name]
        rows.append(r)
    paths["history"] = write_csv(os.path.join(out, "history.csv"), rows)
    unit = "N²" if getattr(problem, "objective_kind", "sse") == "sse" else "-"
    paths["objective_plot"] = objective_history_plot(result.history, os.path.join(out, "objective_history.png"),
                                                     unit)
    if result.intervals is not None:
        paths["uncertainty_plot"] = uncertainty_plot(result, space, os.path.join(out, "uncertainty.png"), unit)
    if getattr(problem, "curve", None) is not None:
        paths["curve_plot"] = best_curve_plot(problem.curve, result.best_record,
                                              os.path.join(out, "best_curve.png"), problem=problem)
        if result.best_record is not None and result.best_record.curve:
            c = result.best_record.curve
            paths["best_curve"] = write_csv(os.path.join(out, "best_curve.csv"),
                                            [{"displacement_m": u, "force_N": f}
                                             for u, f in zip(c["displacement_m"], c["force_N"])])
    return paths


def uncertainty_plot(result, space, path, unit="N²"):
    """Two parameters: the surrogate's J over them (log colour scale) with every evaluation, the
    best point, the region J ≤ T and the intervals, the check points (inside / outside, filled
    where they agree).  More parameters: J along each parameter through the model's best
    point, the threshold T and the interval."""
    plt = pyplot()
    from matplotlib.patches import Rectangle
    iv = result.intervals
    model = iv.model
    lb, ub = space.search_bounds
    xb = space.search(iv.best)
    X = np.vstack([model.X])
    if len(space) == 2:
        fig, ax = plt.subplots(figsize=(6.4, 5.0))
        g = np.linspace(0.0, 1.0, 121)
        A, B = np.meshgrid(lb[0] + g * (ub[0] - lb[0]), lb[1] + g * (ub[1] - lb[1]))
        J = model.predict_J(np.column_stack([A.ravel(), B.ravel()])).reshape(A.shape)
        Jc = np.log10(np.maximum(J, 1e-12))
        cs = ax.contourf(A, B, Jc, levels=30, cmap="viridis")
        fig.colorbar(cs, ax=ax, label=f"log10 model J [{unit}]")
        ax.contour(A, B, J, levels=[iv.threshold], colors="w", linewidths=1.5)
        ax.plot(X[:, 0], X[:, 1], "k.", ms=3, alpha=0.6, label=f"evaluations ({len(X)})")
        p0, p1 = space.parameters
        ax.add_patch(Rectangle(
            (p0.to_search(iv.lo[p0.name]), p1.to_search(iv.lo[p1.name])),
            p0.to_search(iv.hi[p0.name]) - p0.to_search(iv.lo[p0.name]),
            p1.to_search(iv.hi[p1.name]) - p1.to_search(iv.lo[p1.name]), fill=False, ec="w", ls="--", lw=1,
            label=f"intervals (J ≤ {iv.threshold:.4g} {unit})"))
        bx = space.search(result.best)
        ax.plot([bx[0]], [bx[1]], "r*", ms=12, label="best evaluated point")
        for c in iv.checks:
            cx = space.search(c["values"])
            ax.plot([cx[0]], [cx[1]], "o" if c["where"] == "inside" else "s", ms=6,
                    mfc=("C2" if c["where"] == "inside" else "C1") if c["agrees"] else "none",
                    mec="C2" if c["where"] == "inside" else "C1")
        ax.set_xlabel(f"{'log10 ' if p0.log else ''}{p0.name} [{p0.unit}]")
        ax.set_ylabel(f"{'log10 ' if p1.log else ''}{p1.name} [{p1.unit}]")
        ax.set_title("surrogate J; white: the region and the intervals; circles/squares: checks inside/outside",
                     fontsize=8)
        ax.legend(fontsize=7, loc="lower right")
        # an inset around the region, which is often small against the domain
        lo = np.array([space[p.name].to_search(iv.lo[p.name]) for p in space])
        hi = np.array([space[p.name].to_search(iv.hi[p.name]) for p in space])
        pad = np.maximum(1.5 * (hi - lo), 0.02 * (ub - lb))
        ins = ax.inset_axes([0.02, 0.62, 0.36, 0.36])
        ga, gb = np.meshgrid(np.linspace(lo[0] - pad[0], hi[0] + pad[0], 81), np.linspace(lo[1] - pad[1], hi[1] + pad[1], 81))
        Ji = model.predict_J(np.column_stack([ga.ravel(), gb.ravel()])).reshape(ga.shape)
        ins.contourf(ga, gb, np.log10(np.maximum(Ji, 1e-12)), levels=20, cmap="viridis")
        ins.contour(ga, gb, Ji, levels=[iv.threshold], colors="w", linewidths=1)
        near = np.all((X >= [lo - pad]) & (X <= [hi + pad]), axis=1)
        ins.plot(X[near, 0], X[near, 1], "k.", ms=3)
        ins.plot([bx[0]], [bx[1]], "r*", ms=8)
        ins.set_xlim(lo[0] - pad[0], hi[0] + pad[0])
        ins.set_ylim(lo[1] - pad[1], hi[1] + pad[1])
        ins.tick_params(labelsize=6)
    else:
        n = len(space)
        cols = min(n, 4)
        rows_ = -(-n // cols)
        fig, axes = plt.subplots(rows_, cols, figsize=(3.2 * cols, 2.6 * rows_), squeeze=False)
        for k, p in enumerate(space):
            ax = axes[k // cols][k % cols]
            line = np.repeat(xb[None, :], 301, axis=0)
            line[:, k] = np.linspace(lb[k], ub[k], 301)
            m, s = model.predict(line)
            J = np.exp(m) - model.eps
            ax.semilogy(line[:, k], np.maximum(J, 1e-12), "C0-")
            ax.fill_between(line[:, k], np.maximum(np.exp(m - s) - model.eps, 1e-12), np.exp(m + s) - model.eps,
                            color="C0", alpha=0.2, lw=0)
            ax.axhline(iv.threshold, color="k", ls="--", lw=0.8)
            ax.axvspan(p.to_search(iv.lo[p.name]), p.to_search(iv.hi[p.name]), color="C2", alpha=0.2)
            ax.axvline(xb[k], color="C3", lw=0.8)
            ax.set_xlabel(f"{'log10 ' if p.log else ''}{p.name} [{p.unit}]", fontsize=8)
            ax.set_ylabel(f"model J [{unit}]", fontsize=8)
            ax.tick_params(labelsize=7)
        for k in range(n, rows_ * cols):
            axes[k // cols][k % cols].set_visible(False)
        fig.suptitle(f"model J along each parameter through its best point (band: ±1 sd); dashed: T = "
                     f"{iv.threshold:.4g} {unit}; green: the interval", fontsize=9)
    fig.tight_layout()
    return save_png(fig, path)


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
