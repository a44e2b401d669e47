"""Poured MPT beds: what each way of pouring gives and costs (theory.md (44b)–(44d)).

    python benchmarks/pour.py compare [--granules 8] [--cylinder 7e-3] [--seed 1]
        the same bed poured both ways (pour="spheres", the default, and pour="granules"):
        bed height, packing fraction, steps, wall time, bonds broken while settling;
    python benchmarks/pour.py study [--mass 7.1e-3] [--cylinder 0.05] [--frictions]
        the spheres' stage of the study's bed (7.1 g of LF granules in the 50 mm cylinder; the
        study reports ~14.3 mm): bed height and packing fraction of the granules' bounding
        spheres; --frictions repeats it with lower sliding/rolling friction to show what the
        height depends on.

Prints one line per run (``--json``: JSON lines).
"""
from __future__ import annotations

import argparse
import json
import math
import time


def compare(a):
    from dembpm.scenarios.mpt import MPT
    for mode in ("spheres", "granules"):
        m = MPT(a.preset, n_agglomerates=a.granules, cylinder_diameter=a.cylinder, height=a.cylinder,
                displacement=1e-4, bed="poured", seed=a.seed, pour=mode, threads=a.threads)
        t = time.perf_counter()
        st = m.start()
        bed = st["specimen_report"]["poured"]
        row = {"pour": mode, "granules": a.granules, "cylinder_m": a.cylinder, "bed_height_m": bed["bed_height_m"],
               "packing_fraction": bed["packing_fraction"], "settling_time_s": bed["settling_time_s"],
               "steps": bed["settling_steps"], "wall_s": time.perf_counter() - t,
               "bonds_broken": st["sim"].n_broken_bonds, "bonds": st["sim"].n_bonds}
        _print(row, a.json, f"pour={mode:8s}: bed {1e3 * row['bed_height_m']:.3f} mm, packing fraction "
                            f"{row['packing_fraction']:.3f}, {row['settling_time_s'] * 1e3:.1f} ms simulated in "
                            f"{row['steps']} steps, {row['wall_s']:.0f} s wall, {row['bonds_broken']} of "
                            f"{row['bonds']} bonds broken")


def study(a):
    from dembpm.granules.agglomerate import generate
    from dembpm.granules.presets import preset
    from dembpm.granules.specimen import build_specimen
    from dembpm.scenarios.pour import pour_proxies
    base = preset(a.preset)
    g = generate(base, seed=a.seed)
    spec = build_specimen(g, base, target_mass=a.mass, cylinder_diameter=a.cylinder, placement="poured", seed=a.seed)
    Ra = 0.5 * spec.report["agglomerate_diameter_m"]
    variants = [({}, "study's frictions")]
    if a.frictions:
        pair = "poraver-poraver" if base.coating is None else "coating-coating"
        variants += [({f"pair.{pair}.rolling_friction": 0.0}, "no rolling friction"),
                     ({f"pair.{pair}.rolling_friction": 0.0, f"pair.{pair}.sliding_friction": 0.3}, "mu_s 0.3, no rolling"),
                     ({f"pair.{pair}.rolling_friction": 0.0, f"pair.{pair}.sliding_friction": 0.0}, "frictionless")]
    for overrides, label in variants:
        p = preset(a.preset, **overrides)
        t = time.perf_counter()
        c, rep = pour_proxies(spec.centers, Ra, g.mass(p), p, cylinder_diameter=a.cylinder, seed=a.seed,
                              fraction=1e-3, max_time=2.0, threads=a.threads)
        vol = len(c) * 4 / 3 * math.pi * Ra ** 3
        phi = vol / (math.pi / 4 * a.cylinder ** 2 * rep["bed_height_m"])
        row = {"variant": label, "granules": len(c), "mass_kg": a.mass, "bed_height_m": rep["bed_height_m"],
               "bounding_sphere_packing_fraction": phi, "steps": rep["steps"], "wall_s": time.perf_counter() - t}
        _print(row, a.json, f"{label:22s}: {len(c)} granules, bed {1e3 * rep['bed_height_m']:.2f} mm, bounding-sphere "
                            f"packing fraction {phi:.3f}, {rep['steps']} steps, {row['wall_s']:.1f} s wall")


def _print(row, as_json, text):
    print(json.dumps(row) if as_json else text, flush=True)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="what", required=True)
    c = sub.add_parser("compare")
    c.add_argument("--granules", type=int, default=8)
    c.add_argument("--cylinder", type=float, default=7e-3, help="inner diameter [m]")
    s = sub.add_parser("study")
    s.add_argument("--mass", type=float, default=7.1e-3, help="granule mass [kg] (unscaled)")
    s.add_argument("--cylinder", type=float, default=0.05, help="inner diameter [m]")
    s.add_argument("--frictions", action="store_true")
    for p in (c, s):
        p.add_argument("--preset", default="LF")
        p.add_argument("--seed", type=int, default=1)
        p.add_argument("--threads", type=int, default=1)
        p.add_argument("--json", action="store_true")
    a = ap.parse_args(argv)
    (compare if a.what == "compare" else study)(a)


if __name__ == "__main__":
    main()
