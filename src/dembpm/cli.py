"""Command line: ``dembpm presets``, ``dembpm agglomerate`` (more commands: issue 4)."""
from __future__ import annotations

import argparse
import json
import sys

from ._validate import ParameterError


def _cmd_presets(a) -> int:
    from .build.presets import PRESETS, preset
    if a.action == "list" or a.name is None:
        for name, p in PRESETS.items():
            print(f"{name:10s} {p.description}")
        return 0
    print(preset(a.name).describe())
    return 0


def _cmd_agglomerate(a) -> int:
    from .build.agglomerate import generate
    from .build.presets import preset
    p = preset(a.preset)
    agg = generate(p, seed=a.seed, relax_mode=a.relax, outer_diameter=a.diameter, shell_thickness=a.shell)
    s = agg.summary()
    if a.save:
        s["template"] = agg.save(a.save)
    if a.png:
        from .build.plot import cross_section_png
        s["png"] = cross_section_png(agg, a.png)
    if a.settle:
        from .build.settle import settle
        s["settle"] = settle(agg, p, steps=a.settle, dt=a.dt)
    if a.json:
        print(json.dumps(s, default=float))
        return 0
    print(f"preset {s['preset']} seed {s['seed']} (relax: {s['relax']})")
    print(f"  particles   {s['n_particles']} (core {s['n_core']}, coating {s['n_coating']})")
    print(f"  bonds       {s['n_bonds']} " + ", ".join(f"{k} {v}" for k, v in s["n_bonds_by_type"].items()))
    print(f"  diameter    {s['diameter_m'] * 1e3:.4f} mm")
    print(f"  porosity    {s['porosity']:.4f} (of the outer sphere)")
    print(f"  coordination {s['coordination']:.3f} bonds per particle")
    print(f"  overlap     mean {100 * s['overlap_mean_rel']:.4f} %, max {100 * s['overlap_max_rel']:.4f} % "
          "of the largest particle diameter")
    for k in ("template", "png"):
        if k in s:
            print(f"  {k:11s} {s[k]}")
    if "settle" in s:
        st = s["settle"]
        print(f"  settled {st['steps']} steps (dt {st['dt_s']:.2e} s): {st['broken_bonds']} bonds broke, "
              f"mean overlap {100 * st['overlap_mean_rel']:.4f} %")
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="dembpm", description="DEM-BPM simulator for bonded-sphere agglomerates")
    sub = ap.add_subparsers(dest="cmd", required=True)
    sp = sub.add_parser("presets", help="list the parameter sets or show one")
    sp.add_argument("action", nargs="?", choices=["list", "show"], default="list")
    sp.add_argument("name", nargs="?")
    sp.set_defaults(func=_cmd_presets)
    sa = sub.add_parser("agglomerate", help="build one granule and print its summary")
    sa.add_argument("--preset", required=True, help="HF-A, HF-B, LF or uncoated")
    sa.add_argument("--seed", type=int, default=0)
    sa.add_argument("--relax", choices=["free", "confined"], default="free",
                    help="free: relax without confinement, bonds at rest (default); confined: pre-stressed")
    sa.add_argument("--diameter", type=float, default=None, help="outer diameter [m]")
    sa.add_argument("--shell", type=float, default=None, help="coating shell thickness [m] (HF)")
    sa.add_argument("--save", default=None, help="write the granule as a template (.npz)")
    sa.add_argument("--png", default=None, help="write a cross-section picture (PNG)")
    sa.add_argument("--settle", type=int, default=0, metavar="STEPS", help="settle free for STEPS steps and report")
    sa.add_argument("--dt", type=float, default=None, help="time step for --settle [s] (default: advised)")
    sa.add_argument("--json", action="store_true", help="print the summary as JSON")
    sa.set_defaults(func=_cmd_agglomerate)
    a = ap.parse_args(argv)
    try:
        return a.func(a)
    except ParameterError as e:
        print(f"dembpm: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
