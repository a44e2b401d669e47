"""Which time step and punch speed a calibration may use: SPT ensembles across settings.

For each preset and parameter set, the SPTs of the same granules (seeds ``--seed`` …) at every
time step dt ∈ {5e-8 s, 1e-7 s, 2e-7 s, advised} × punch speed v ∈ {10, 25, 50 mm/s}, with the
calibration's travel and outputs (``SPTProblem``: just past the coated curve's last point up to
0.4 mm, 200 outputs).  Per cell: mean ± standard error over the granules of the crushing force,
crushing displacement, initial stiffness, energy to the crushing point and J (the calibration
objective against the coated average, post_crush "zero"), and the paired difference to the
study's cell (5e-8 s, 10 mm/s) — granule by granule — with its standard error.

The rule (docs/theory.md (55)): a cell is *equivalent* to the study's when, for every statistic,
|mean paired difference| ≤ the standard error of the study cell's mean (the uncertainty that n
granules leave anyway).

    python benchmarks/convergence.py run  [--presets LF HF-A] [--workers 2] [--store FILE]
    python benchmarks/convergence.py report [--store FILE] [--out docs/results/convergence]

(default store: results/convergence/runs.sqlite under the current folder; the whole grid costs
~3 h for LF and ~2 h for HF-A on the project's 2-core machine.)

``run`` computes what the store lacks (resumable: Ctrl-C and run again), longest runs first;
``report`` prints the table and writes ``convergence.csv``, ``convergence.json`` and
``convergence.png``.  Every run is kept in the store with its curve, so the statistics are
recomputed from the curves by the current analysis code.  Runs are keyed by the simulation's
settings, not by the code digest (unlike a calibration's store): the digest of the code that
computed each run is kept with it, and ``report`` lists the digests it found.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
DEFAULT_STORE = os.path.join("results", "convergence", "runs.sqlite")    # under the (ignored) results/ folder
DTS = (5e-8, 1e-7, 2e-7, None)                 # s; None: the advisor's step for each point
VELOCITIES = (0.01, 0.025, 0.05)               # m/s
REFERENCE = (5e-8, 0.01)                       # the study's cell
OUTPUTS = 200                                  # as examples/calibrate_lf.toml
MAX_DISPLACEMENT = 4e-4                        # m: the coated curve's points used by the calibration
#: parameter sets per preset: the study's (Table 4) and a calibrated one (LF: the force-biased
#: calibration of docs/results/calibration_lf_force_biased_50mm_s)
SETS = {"LF": {"study": None, "calibrated": {"E_poraver": 207.7e6, "eb_poraver_poraver": 0.004452}},
        "HF-A": {"study": None}}
GRANULES = {"LF": 8, "HF-A": 4}
#: statistics: name -> (unit, scale for printing, printed unit)
STATS = {"crushing_force_N": ("N", 1.0, "N"), "crushing_displacement_m": ("m", 1e3, "mm"),
         "stiffness_N_per_m": ("N/m", 1e-3, "N/mm"), "energy_to_crush_J": ("J", 1e3, "mJ"),
         "objective_N2": ("N²", 1.0, "N²")}
LABELS = {"crushing_force_N": "crushing force", "crushing_displacement_m": "crushing displacement",
          "stiffness_N_per_m": "stiffness", "energy_to_crush_J": "energy to crush", "objective_N2": "J"}


def cell_name(dt, v) -> str:
    return f"dt={'advised' if dt is None else f'{dt:.0e}'},v={v * 1e3:g}mm/s"


class CellProblem:
    """The calibration's SPT of one granule at one setting (an ``SPTProblem``), run to the end
    of the travel (no early stop: the whole curve is kept, and the crushing rule can be studied
    on it), keyed without the code digest (see the module docstring) and without the early-stop
    settings (which do not change a run that does not stop)."""

    def __init__(self, preset_name, set_name, seed, dt, velocity):
        from dembpm.calibration.problem import SPTProblem
        from dembpm.calibration.space import study_space
        from dembpm.data.curves import curve
        self.preset_name, self.set_name, self.dt_cell = preset_name, set_name, dt
        space = study_space("LF" if preset_name == "LF" else preset_name)
        self.inner = SPTProblem(preset_name, space, curve("coated").truncated(MAX_DISPLACEMENT), seed=seed,
                                velocity=velocity, dt=dt, max_dt=None, outputs=OUTPUTS,
                                stop_at_crush=False)
        self.space, self.seed = space, seed
        values = SETS[preset_name][set_name]
        self.values = space.from_preset(self.inner.preset) if values is None else dict(values)

    def describe(self) -> dict:
        d = self.inner.describe()
        d["convergence_cell"] = {"preset": self.preset_name, "set": self.set_name}
        return d

    def fingerprint(self) -> str:
        from dembpm.calibration.problem import _digest
        d = self.describe()
        for k in ("name", "threads", "curve", "objective", "post_crush", "code", "stop_at_crush", "crush_margin"):
            d.pop(k, None)
        d["space"] = {p.name: list(p.keys) for p in self.space}
        return _digest(d)

    def evaluate(self, values):
        from dembpm.provenance import code_digest
        out = self.inner.evaluate(values)
        out["summary"]["code"] = code_digest()
        return out

    def cost(self) -> float:
        """Relative cost (steps × granule size) for longest-first scheduling."""
        dt = self.dt_cell or (5e-7 if self.preset_name == "LF" else 1e-7)
        return (MAX_DISPLACEMENT / self.inner.velocity / dt) * (4.5 if self.preset_name != "LF" else 1.0)


def problems(presets, first_seed):
    out = []
    for p in presets:
        for s in SETS[p]:
            for dt in DTS:
                for v in VELOCITIES:
                    for k in range(GRANULES[p]):
                        out.append(CellProblem(p, s, first_seed + k, dt, v))
    return out


def cmd_run(a) -> int:
    from dembpm.calibration.runs import run_one
    from dembpm.calibration.executors import executor
    from dembpm.calibration.store import Store, evaluation_key
    os.makedirs(os.path.dirname(os.path.abspath(a.store)), exist_ok=True)
    store = Store(a.store)
    todo = []
    for pr in problems(a.presets, a.seed):
        fp = pr.fingerprint()
        key = evaluation_key(fp, pr.values, pr.seed)
        if store.get(key) is None:
            store.register(fp, pr.describe())
            todo.append((pr, fp, key))
    todo.sort(key=lambda t: -t[0].cost())
    print(f"{len(todo)} runs to compute ({a.workers} workers); store {a.store}", flush=True)
    t0 = time.time()
    import concurrent.futures as cf
    with executor(workers=a.workers) as ex:
        futs = {ex.submit(run_one, pr, pr.values, key, fp, store): pr for pr, fp, key in todo}
        for n, f in enumerate(cf.as_completed(futs), 1):
            rec = f.result()
            store.put(rec)
            pr = futs[f]
            s = rec.summary
            what = (f"{s.get('crushing_force_N', float('nan')):.3f} N at "
                    f"{1e3 * (s.get('crushing_displacement_m') or float('nan')):.4f} mm, J {rec.objective:.1f} N²"
                    if rec.status == "ok" else f"failed: {rec.error}")
            print(f"[{n}/{len(todo)} {time.time() - t0:.0f} s] {pr.preset_name} {pr.set_name} "
                  f"{cell_name(pr.dt_cell, pr.inner.velocity)} seed {pr.seed}: {what} ({rec.wall_time_s:.0f} s)",
                  flush=True)
    return 0


# --------------------------------------------------------------------------- analysis
def statistics_of(pr, rec) -> dict:
    """The cell statistics of one run, recomputed from its stored curve by the current code."""
    from dembpm.scenarios.analysis import crushing_point, energy_absorbed, initial_stiffness
    c = rec.curve
    u, F, b = (np.asarray(c[k], float) for k in ("displacement_m", "force_N", "active_bonds"))
    cp = crushing_point(u, F, b, initial_bonds=rec.summary.get("n_bonds"), **pr.inner.crush_rule())
    k = initial_stiffness(u, F, 0.5 * cp.force_N)
    upto = u <= cp.displacement_m
    return {"crushing_force_N": cp.force_N, "crushing_displacement_m": cp.displacement_m,
            "stiffness_N_per_m": k, "energy_to_crush_J": energy_absorbed(u[upto], F[upto]),
            "objective_N2": pr.inner.score(rec), "rule": cp.rule,
            "steps": rec.summary.get("steps"), "dt_s": rec.summary.get("dt_s"), "wall_time_s": rec.wall_time_s,
            "quasi_static_ratio": rec.summary.get("quasi_static_ratio"), "code": rec.summary.get("code")}


def mean_se(x):
    x = np.asarray([v for v in x if v is not None and np.isfinite(v)], float)
    if len(x) == 0:
        return math.nan, math.nan, 0
    return float(np.mean(x)), (float(np.std(x, ddof=1) / math.sqrt(len(x))) if len(x) > 1 else math.nan), len(x)


def analyse(store_path, presets, first_seed) -> dict:
    from dembpm.calibration.store import Store, evaluation_key
    store = Store(store_path)
    runs = {}
    for pr in problems(presets, first_seed):
        rec = store.get(evaluation_key(pr.fingerprint(), pr.values, pr.seed))
        if rec is not None and rec.status == "ok":
            runs[(pr.preset_name, pr.set_name, pr.dt_cell, pr.inner.velocity, pr.seed)] = statistics_of(pr, rec)
    cells, codes = [], set()
    for p in presets:
        for s in SETS[p]:
            ref = {k[4]: r for k, r in runs.items() if k[:4] == (p, s, *REFERENCE)}
            for dt in DTS:
                for v in VELOCITIES:
                    mine = {k[4]: r for k, r in runs.items() if k[:4] == (p, s, dt, v)}
                    if not mine:
                        continue
                    codes |= {r["code"] for r in mine.values()}
                    row = {"preset": p, "set": s, "dt_s": dt if dt is not None else "advised", "velocity_m_per_s": v,
                           "granules": len(mine), "reference": (dt, v) == REFERENCE,
                           "dt_used_s": float(np.mean([r["dt_s"] for r in mine.values()])),
                           "wall_time_s": float(np.mean([r["wall_time_s"] for r in mine.values()])),
                           "rules": sorted({r["rule"] for r in mine.values()}), "stats": {}}
                    ok = True
                    for name in STATS:
                        m, se, n = mean_se([r[name] for r in mine.values()])
                        st = {"mean": m, "se": se, "n": n}
                        pair = [mine[g][name] - ref[g][name] for g in mine if g in ref]
                        if ref and (dt, v) != REFERENCE:
                            dm, dse, dn = mean_se(pair)
                            rm, rse, _ = mean_se([ref[g][name] for g in mine if g in ref])
                            st.update(diff=dm, diff_se=dse, pairs=dn, ref_se=rse,
                                      within=bool(abs(dm) <= rse) if np.isfinite(rse) else None,
                                      significant=bool(abs(dm) > 2.0 * dse) if np.isfinite(dse) else None)
                            ok = ok and bool(st["within"])
                        row["stats"][name] = st
                    row["equivalent"] = ok if ref and (dt, v) != REFERENCE else None
                    row["significant"] = [n for n, st in row["stats"].items() if st.get("significant")]
                    cells.append(row)
    return {"cells": cells, "codes": sorted(c for c in codes if c), "rule": "|paired mean difference| <= SE of the "
            "study cell's mean, for every statistic"}


def cmd_report(a) -> int:
    res = analyse(a.store, a.presets, a.seed)
    lines = []
    for row in res["cells"]:
        if row["reference"]:
            lines.append(f"\n{row['preset']} {row['set']} — reference cell (5e-8 s, 10 mm/s), "
                         f"{row['granules']} granules, {row['wall_time_s']:.0f} s per SPT:")
            lines.append("  " + "; ".join(f"{n} {st['mean'] * STATS[n][1]:.4g} ± {st['se'] * STATS[n][1]:.2g} "
                                          f"{STATS[n][2]}" for n, st in row["stats"].items()))
    for row in res["cells"]:
        if row["reference"]:
            continue
        diffs = "; ".join(
            f"{LABELS[n]} {st['diff'] * STATS[n][1]:+.3g} ± {st['diff_se'] * STATS[n][1]:.2g}"
            f" (SE {st['ref_se'] * STATS[n][1]:.2g}){'' if st.get('within') else ' ✗'}{'*' if st.get('significant') else ''}"
            for n, st in row["stats"].items() if "diff" in st)
        lines.append(f"{row['preset']:5s} {row['set']:10s} {cell_name(None if row['dt_s'] == 'advised' else row['dt_s'], row['velocity_m_per_s']):28s}"
                     f" n={row['granules']} {row['wall_time_s']:6.0f} s  "
                     f"{'EQUIVALENT' if row['equivalent'] else 'differs   '}  {diffs}")
    for p in sorted({r["preset"] for r in res["cells"]}):
        sets = sorted({r["set"] for r in res["cells"] if r["preset"] == p})
        cells = {}
        for r in res["cells"]:
            if r["preset"] == p and not r["reference"]:
                cells.setdefault((r["dt_s"], r["velocity_m_per_s"]), []).append(r)
        ok = [(k, sum(x["wall_time_s"] for x in rs) / len(rs)) for k, rs in cells.items()
              if len(rs) == len(sets) and all(x["equivalent"] for x in rs)]
        ok.sort(key=lambda t: t[1])
        ref = [r["wall_time_s"] for r in res["cells"] if r["preset"] == p and r["reference"]]
        res.setdefault("equivalent_everywhere", {})[p] = [{"dt_s": k[0], "velocity_m_per_s": k[1], "wall_time_s": w}
                                                          for k, w in ok]
        lines.append(f"\n{p}: equivalent at every parameter set ({', '.join(sets)}): " + (
            ", ".join(f"{cell_name(None if k[0] == 'advised' else k[0], k[1])} ({w:.0f} s per SPT against "
                      f"{np.mean(ref):.0f} s)" for k, w in ok) if ok else "none — keep the study's settings"))
    text = "\n".join(lines)
    print(text)
    print(f"\nrule: {res['rule']} (✗: outside; *: the paired difference is > 2 of its SE from 0); "
          f"runs computed by code {', '.join(res['codes'])}")
    if a.out:
        write_outputs(res, a.out)
    return 0


def write_outputs(res, out):
    from dembpm.io.atomic import pyplot, save_png, write_text
    os.makedirs(out, exist_ok=True)
    write_text(os.path.join(out, "convergence.json"), json.dumps(res, indent=1, default=float))
    cols = ["preset", "set", "dt_s", "velocity_m_per_s", "granules", "wall_time_s", "equivalent"]
    head = cols + [f"{n}_{q}" for n in STATS for q in ("mean", "se", "diff", "diff_se")]
    rows = [",".join(head)]
    for r in res["cells"]:
        vals = [str(r[c]) for c in cols]
        for n in STATS:
            st = r["stats"][n]
            vals += [repr(st.get(q)) if st.get(q) is not None else "" for q in ("mean", "se", "diff", "diff_se")]
        rows.append(",".join(vals))
    write_text(os.path.join(out, "convergence.csv"), "\n".join(rows) + "\n")
    plt = pyplot()
    groups = sorted({(r["preset"], r["set"]) for r in res["cells"]})
    fig, axes = plt.subplots(len(groups), len(STATS), figsize=(3.2 * len(STATS), 2.8 * len(groups)), squeeze=False)
    for gi, g in enumerate(groups):
        rows_g = [r for r in res["cells"] if (r["preset"], r["set"]) == g]
        for si, n in enumerate(STATS):
            ax = axes[gi][si]
            for vi, v in enumerate(VELOCITIES):
                xs, ys, es = [], [], []
                for di, dt in enumerate(DTS):
                    r = next((r for r in rows_g if r["velocity_m_per_s"] == v
                              and r["dt_s"] == (dt if dt is not None else "advised")), None)
                    if r is None:
                        continue
                    st = r["stats"][n]
                    xs.append(di + 0.1 * (vi - 1))
                    ys.append(st["mean"] * STATS[n][1])
                    es.append(st["se"] * STATS[n][1])
                ax.errorbar(xs, ys, yerr=es, fmt="o-", ms=3, capsize=2, label=f"{v * 1e3:g} mm/s")
            ref = next((r for r in rows_g if r["reference"]), None)
            if ref is not None:
                m, se = ref["stats"][n]["mean"] * STATS[n][1], ref["stats"][n]["se"] * STATS[n][1]
                ax.axhspan(m - se, m + se, color="0.85", zorder=0)
            ax.set_xticks(range(len(DTS)))
            ax.set_xticklabels(["5e-8", "1e-7", "2e-7", "advised"], fontsize=7)
            ax.set_xlabel("time step [s]", fontsize=8)
            ax.set_ylabel(f"{LABELS[n]} [{STATS[n][2]}]", fontsize=8)
            ax.set_title(f"{g[0]} {g[1]}", fontsize=8)
            ax.tick_params(labelsize=7)
            if gi == 0 and si == 0:
                ax.legend(fontsize=7)
    fig.suptitle("mean ± SE over the granules; grey: the study cell's mean ± SE (5e-8 s, 10 mm/s)", fontsize=9)
    fig.tight_layout()
    save_png(fig, os.path.join(out, "convergence.png"))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("command", choices=("run", "report"))
    ap.add_argument("--presets", nargs="+", default=["LF", "HF-A"], choices=sorted(SETS))
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--seed", type=int, default=1, help="first granule seed")
    ap.add_argument("--store", default=DEFAULT_STORE)
    ap.add_argument("--out", default=None, help="report: folder for the table and plot")
    a = ap.parse_args(argv)
    return cmd_run(a) if a.command == "run" else cmd_report(a)


if __name__ == "__main__":
    sys.exit(main())
