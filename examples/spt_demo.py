"""Example: an LF single-particle compression test from Python (what `dembpm spt` does).

    python examples/spt_demo.py [--out DIR]

One LF granule (the study's Tables 2–4, docs/theory.md section 10: 485 Poraver spheres, ~3150 bonds, E = 502 MPa,
breakage strain 0.0033) between steel plates, punch at 10 mm/s to 35 % strain, with the
advised time step.  Writes series.csv, summary.json and force_displacement.png.
"""
import argparse

from dembpm.scenarios import SPT, plots

ap = argparse.ArgumentParser()
ap.add_argument("--out", default="results/spt_demo")
a = ap.parse_args()
spt = SPT("LF", seed=0, velocity=0.01, max_strain=0.35)      # dt=None: the advisor's step
result = spt.run(progress=True)
paths = result.write(a.out)
paths["plot"] = plots.spt_plot([result], f"{a.out}/force_displacement.png")
s = result.summary
print(f"dt {s['dt_s']:.3e} s (advised), {s['steps']} steps in {s['wall_time_s']:.1f} s")
print(f"crushing point ({s['crushing_rule']}): {s['crushing_force_N']:.2f} N at {s['crushing_displacement_m'] * 1e3:.3f} mm")
for k, v in paths.items():
    print(f"{k}: {v}")
