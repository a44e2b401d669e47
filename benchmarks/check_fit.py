"""Does a calibrated point hold at other SPT settings?  J and the crushing point of named points
on a calibration configuration's granules, at the configuration's settings or at others
(for example the study's punch speed, 10 mm/s, for a fit made at 25 mm/s).

    python benchmarks/check_fit.py examples/calibrate_lf_bayes.toml --velocity 0.01 \\
        --fit docs/results/calibration_lf_bayes/summary.json --point E_poraver=207.7e6,eb_poraver_poraver=0.004452

The points: ``study`` (the preset's own values: the paper's set) always, ``fit`` (the best point of
a results folder's summary.json) with ``--fit``, and each ``--point NAME=VALUE,…`` (SI units).
Printed per point: J [N²] as the mean over the K granules ± its standard error, the members'
J, the crushing force [N] and displacement [mm] (mean ± standard error), and J's paired
difference to the study's point on the same granules with its standard error (the granules
are the same for every point, so the pairing removes the scatter between granules).
Every run goes through an evaluation store (``--store``), so a second call computes nothing.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tempfile

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from convergence import mean_se  # noqa: E402  (mean, its SE, n; None and non-finite values left out)


def parse_point(text: str) -> dict:
    out = {}
    for item in text.split(","):
        name, sep, value = item.partition("=")
        if not sep:
            raise ValueError(f"--point {text!r}: give NAME=VALUE pairs separated by commas (SI units)")
        try:
            out[name.strip()] = float(value)
        except ValueError:
            raise ValueError(f"--point {text!r}: {value!r} is not a number") from None
    return out


def j_mean_se(J) -> tuple[float, float]:
    """Mean ± SE of members' J; a failed member (J = inf) makes the point's J inf, as in a calibration."""
    return mean_se(J)[:2] if np.all(np.isfinite(J)) else (math.inf, math.nan)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("config", help="calibration TOML (its preset, space, target and [spt] settings)")
    ap.add_argument("--velocity", type=float, help="punch speed [m/s] (default: the configuration's)")
    ap.add_argument("--dt", help="time step [s] or 'advised' (default: the configuration's)")
    ap.add_argument("--max-dt", type=float, help="cap on the advised step [s] (default: the configuration's)")
    ap.add_argument("--granules", type=int, help="K granules (default: the configuration's)")
    ap.add_argument("--fit", help="summary.json of a calibration: its best point")
    ap.add_argument("--point", action="append", default=[], help="NAME=VALUE,… in SI units")
    ap.add_argument("--workers", type=int, default=os.cpu_count())
    ap.add_argument("--store", default=os.path.join(tempfile.gettempdir(), "dembpm_check_fit.sqlite"))
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args(argv)

    from dembpm import _validate as V
    from dembpm.calibration.config import build, load
    from dembpm.calibration.evaluator import Evaluator
    from dembpm.calibration.executors import local_executor
    try:
        cfg = load(a.config)
        spt = cfg["spt"]
        if a.velocity is not None:
            spt["velocity_m_per_s"] = a.velocity
        if a.dt is not None:
            spt["dt_s"] = a.dt if a.dt == "advised" else float(a.dt)
        if a.max_dt is not None:
            spt["max_dt_s"] = a.max_dt
        if a.granules is not None:
            spt["granules"] = a.granules
        objs = build(cfg)
        problem, space = objs["problem"], objs["space"]
        points = {"study": space.from_preset(objs["preset"])}
        if a.fit:
            with open(a.fit) as f:
                best = json.load(f)["best"]
            points["fit"] = {k: float(v["value"]) for k, v in best.items()}
        for i, text in enumerate(a.point, 1):
            points[f"point {i}"] = parse_point(text)
        for label, p in points.items():
            space.search(p)                                       # names and numbers, or a one-line error
            if not space.in_bounds(p):
                raise V.ParameterError(f"{label}: {p} lies outside the domain "
                                       + "; ".join(f"{q.name} [{q.lo:g}, {q.hi:g}] {q.unit}" for q in space))
    except (V.ParameterError, OSError, KeyError, ValueError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2

    print(f"{a.config}: K = {getattr(problem, 'granules', 1)} granules from seed {problem.seed}, punch "
          f"{problem.velocity * 1e3:g} mm/s, dt {'advised' if problem.dt is None else f'{problem.dt:g} s'}"
          f"{'' if problem.max_dt is None or problem.dt is not None else f' (at most {problem.max_dt:g} s)'}; "
          f"store {a.store}", flush=True)
    ex = local_executor(a.workers) if a.workers and a.workers > 1 else None
    try:
        ev = Evaluator(problem, ex, a.store)
        recs = ev.evaluate(list(points.values()))
    finally:
        if ex is not None:
            ex.shutdown()
    rows = []
    J0 = None
    for (label, p), rec in zip(points.items(), recs):
        s = rec.summary
        members = s.get("members", [s])
        J = s.get("objective_members", [rec.objective])
        Fc = [m.get("crushing_force_N") for m in members]
        uc = [m.get("crushing_displacement_m") for m in members]
        row = {"point": label, "values": p, "J_N2": j_mean_se(J), "J_members_N2": J,
               "crushing_force_N": mean_se(Fc)[:2],
               "crushing_displacement_mm": mean_se([None if x is None else 1e3 * x for x in uc])[:2],
               "wall_time_s": rec.wall_time_s}
        if J0 is None:
            J0 = np.asarray(J, float)
        else:
            row["J_minus_study_N2"] = j_mean_se(np.asarray(J, float) - J0)
        rows.append(row)
        vals = ", ".join(f"{k} = {v:.4g}" for k, v in p.items())
        fc = row["crushing_force_N"]
        dc = row["crushing_displacement_mm"]
        print(f"{label:>8} ({vals}): J = {row['J_N2'][0]:.1f} ± {row['J_N2'][1]:.1f} N² "
              f"(members {', '.join(f'{x:.0f}' for x in J)})"
              + (f"; crush {fc[0]:.2f} ± {fc[1]:.2f} N at {dc[0]:.4f} ± {dc[1]:.4f} mm" if math.isfinite(fc[0]) else "")
              + (f"; J − study's = {row['J_minus_study_N2'][0]:.1f} ± {row['J_minus_study_N2'][1]:.1f} N²"
                 if "J_minus_study_N2" in row else ""), flush=True)
    print(f"{ev.computed} runs computed, {ev.served} from the store")
    if a.json:
        print(json.dumps(rows, default=float))
    return 0


if __name__ == "__main__":
    sys.exit(main())
