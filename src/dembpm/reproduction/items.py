"""The items of the study's reproduction, named after the paper, and the sizes each profile gives
them.  Each item plans its runs (for ``--dry-run``: sizes and the cost estimated on this
project's reference machine), runs them resumably (every SPT and MPT in its own folder with a
checkpoint: a finished run is read back, an interrupted one resumed) and writes its section of
the report, our figures beside the paper's."""
from __future__ import annotations

import math
import os
import shutil
import time
from dataclasses import dataclass, field

import numpy as np

from ..engine.simulation import SimulationError
from ..granules.agglomerate import generate
from ..granules.presets import preset as get_preset
from ..io.atomic import atomic_write, write_text
from ..io.jsontext import json_text
from ..scenarios import SPT, study
from ..scenarios import defaults as D
from ..scenarios.config import resolve, scenario_from
from ..scenarios.plots import mpt_plots, spt_plot
from ..scenarios.result import Result
from ..scenarios.runner import execute, load_checkpoint
from . import paper

#: cost model of ``--dry-run`` [s]: measured on the project's 2-core Zen 3 machine, one thread,
#: whole runs with their outputs (docs/results/reproduction_quick, Fig. 7's SPTs: LF 1.16, HF-A
#: 1.35, uncoated 0.94 µs per sphere-step — twice the bare step loop's 0.53 of
#: benchmarks/bench_engine.py agg1; whole scaled MPTs, docs/results/mpt_study and
#: mpt_soft_variants: 0.8–1.1 µs per sphere-step)
US_PER_SPHERE_STEP = {"spt": 1.2, "mpt": 1.0}
#: what two cores give over one: 2 threads on a scaled MPT ≥ 1.8× (benchmarks/bench_engine.py
#: grid100), independent SPTs on 2 workers ~1.9×
TWO_CORE_SPEEDUP = 1.85
GENERATE_S = {"HF-A": 40.0, "HF-B": 40.0, "LF": 4.0, "uncoated": 4.0}     # one granule, packed and bonded
SPHERES = {"HF-A": 2143, "HF-B": 2143, "LF": 485, "uncoated": 413}       # per granule (force-biased packing)
#: the advisor's time step of each MPT variant [s] (each variant file's header)
ADVISED_DT = {"hf1300": 9.78e-8, "lf1300": 4.95e-7, "lf2306": 4.95e-7, "lf4612": 4.95e-7, "lf2306_e01": 1.57e-6,
              "uncoated3127": 5.52e-7, "uncoated3127_e20": 2.47e-6}
GRANULE_HEIGHT = 2.28e-3        # m, the coated granules' diameter (uncoated: 2.16 mm)


def spt_seconds(pre: str, steps: float, granules: int = 1) -> float:
    """The estimated cost [s] of ``steps`` SPT steps in all on granules of ``pre`` (and building
    ``granules`` of them)."""
    return granules * GENERATE_S[pre] + steps * SPHERES[pre] * US_PER_SPHERE_STEP["spt"] * 1e-6


@dataclass(frozen=True)
class Fit:
    """One calibration of the Tables 4/5 item: "bayes" (theory.md (56)) on the study's domains,
    J the mean over ``granules`` granules (theory.md (53)), every parameter with its interval
    (theory.md (58)).  None: the method's default for the number of parameters."""
    granules: int = 4
    initial_points: int | None = None
    max_evaluations: int | None = None
    batch_size: int = 1                  # one point per round: the same points on any worker count
    check: bool = True                   # the intervals' check runs


#: the target of every calibration: the averaged experimental curve up to this displacement [m]
#: (past its crushing point, 0.294 / 0.356 mm coated / uncoated)
CALIBRATION_TARGET_M = 4e-4


@dataclass(frozen=True)
class Profile:
    """The sizes of one reproduction (``quick``, ``full``; ``tiny`` for the tests)."""
    name: str
    table1_presets: tuple
    table1_seeds: int
    spt_presets: tuple
    spt_velocity: float          # m/s
    spt_dt: float | None         # s; None: the advisor's, capped at spt_max_dt
    spt_max_dt: float | None
    spt_max_strain: float
    spt_outputs: int
    mpt_scale: float
    mpt_variants: dict           # name -> punch travel [m] (None: the variant file's)
    mpt_dt: str                  # "advised" or "file"
    mpt_velocity: float | None   # m/s; None: the variant file's (the study's 0.1)
    mpt_outputs: int
    left_out: tuple = field(default=())     # what this profile leaves out, in words
    fig7_contacts_off: tuple = ("LF",)      # presets also run with contacts between bonded spheres off
    fig6_presets: tuple = ()                # models whose every material parameter is perturbed ×/÷10
    fig6_parameters: tuple | None = None    # None: all of them (28 HF, 14 LF); else these names
    fig8_presets: tuple = ()                # granules cut at fig8_travel of punch travel
    fig8_travel: float = 0.35e-3            # m: past every model's crushing point and the experiment's
    table4: dict = field(default_factory=dict)      # preset -> Fit (Tables 4 / 5)
    calibration_velocity: float = D.CALIBRATION_VELOCITY    # m/s: theory.md (55)
    calibration_max_dt: float = D.CALIBRATION_MAX_DT        # s: theory.md (55)


PROFILES = {
    "tiny": Profile("tiny", ("LF",), 1, ("LF",), 0.2, None, 1e-7, 0.2, 40, 0.0052, {"lf1300": 0.6e-3}, "advised", 1.0,
                    20, ("everything but LF, at miniature sizes (a test of the command itself)",),
                    fig6_presets=("LF",), fig6_parameters=("E_poraver",), fig8_presets=("LF",), fig8_travel=0.3e-3,
                    table4={"LF": Fit(granules=1, initial_points=4, max_evaluations=5, check=False)},
                    calibration_velocity=0.2),
    "quick": Profile("quick", ("HF-A", "LF", "uncoated"), 3, ("HF-A", "HF-B", "LF", "uncoated"),
                     D.CALIBRATION_VELOCITY, None, D.CALIBRATION_MAX_DT, 0.25, 200, 0.02,
                     {"lf1300": 8e-3, "lf2306": 4.5e-3, "lf2306_e01": None, "uncoated3127": 4.5e-3,
                      "uncoated3127_e20": None}, "advised", None, 400,
                     ("SPTs at the calibration settings (25 mm/s, dt ≤ 1e-7 s: theory.md (55)), not the study's "
                      "10 mm/s and 5e-8 s",
                      "MPTs at 2 % of the study's granules in a 7.07 mm cylinder (theory.md (48b)) at the advised time "
                      "step; lf1300, lf2306 and uncoated3127 to ~20–30 % strain (8, 4.5, 4.5 mm of travel), the soft "
                      "variants the study's whole 11 mm",
                      "hf1300 and lf4612 (each ~4–6 h even at 2 %)",
                      "Fig. 6 for LF only (its 14 parameters); the HF model's 28 (57 HF-A SPTs, ~5 h on one core) in "
                      "--full",
                      "Tables 4 / 5 for LF only, 40 points × 4 granules (~1 h on 2 workers; --full: 60); HF-A and "
                      "HF-B (7 parameters, ~12 h each) and uncoated (5) in --full"),
                     fig6_presets=("LF",), fig8_presets=("HF-A", "HF-B", "LF"),
                     table4={"LF": Fit(granules=4, initial_points=20, max_evaluations=40)}),
    "full": Profile("full", ("HF-A", "LF", "uncoated"), 10, ("HF-A", "HF-B", "LF", "uncoated"), paper.SPT_VELOCITY,
                    paper.SPT_DT, None, D.SPT_MAX_STRAIN, D.OUTPUTS, 1.0,
                    {name: None for name in ("hf1300", "lf1300", "lf2306", "lf4612", "lf2306_e01", "uncoated3127",
                                             "uncoated3127_e20")}, "file", None, D.OUTPUTS,
                    ("nothing of the study's sizes: the full MPTs are weeks on a CPU, meant for a GPU or a cluster",),
                    fig6_presets=("HF-A", "LF"), fig8_presets=("HF-A", "HF-B", "LF"),
                    table4={pre: Fit() for pre in ("HF-A", "HF-B", "LF", "uncoated")}),
}


@dataclass
class Context:
    """Where a reproduction writes, and how."""
    out: str
    profile: Profile
    threads: int = 1
    workers: int = 1            # processes for the items whose runs are independent (fig6)

    @property
    def run_threads(self) -> int:
        """Threads of a run in an item whose runs go to ``workers`` processes: one when there are
        several workers (the cores are theirs), else ``threads`` (the numbers are the same)."""
        return 1 if self.workers > 1 else self.threads

    def folder(self, *parts) -> str:
        p = os.path.join(self.out, *parts)
        os.makedirs(p, exist_ok=True)
        return p


def run_resumable(scen, folder: str) -> Result:
    """Run ``scen`` in ``folder``: read back if it finished there, resume its checkpoint if one
    is there (a Ctrl-C stops at the next checkpoint: :class:`~dembpm.errors.Interrupted`), else
    start it; an unstable run keeps what it computed (status "unstable", its diagnostic)."""
    if os.path.exists(os.path.join(folder, "summary.json")):
        return Result.read(folder)
    os.makedirs(folder, exist_ok=True)
    ckpt = os.path.join(folder, "checkpoint.npz")
    state = load_checkpoint(ckpt) if os.path.exists(ckpt) else scen.start()
    scen = state["scenario"]
    try:
        execute(state, checkpoint=ckpt)
        r = scen.result(state)
        r.summary["status"] = "finished"
    except SimulationError as e:
        r = scen.result(state)
        r.summary["status"] = "unstable"
        r.summary["diagnostic"] = str(e)
    r.write(folder)
    if os.path.exists(ckpt):
        os.remove(ckpt)                       # finished: the summary is what a rerun reads
    return r


def _fmt(v, scale=1.0, digits=4, unit=""):
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "—"
    return f"{v * scale:.{digits}g}{unit}"


# ---------------------------------------------------------------- Table 1
class Table1:
    name = "table1"
    title = "Table 1: counts of the HF, LF and uncoated granules"

    def tasks(self, p: Profile):
        return [{"run": f"{pre} granule, {p.table1_seeds} seed(s)", "spheres": SPHERES[pre],
                 "seconds": GENERATE_S[pre] * p.table1_seeds} for pre in p.table1_presets]

    def run(self, ctx: Context) -> dict:
        rows = {}
        for pre in ctx.profile.table1_presets:
            n, b = [], []
            for seed in range(1, ctx.profile.table1_seeds + 1):
                g = generate(get_preset(pre), seed=seed)
                n.append(len(g))
                b.append(g.n_bonds)
            rows[pre] = {"seeds": list(range(1, ctx.profile.table1_seeds + 1)), "particles": n, "bonds": b}
        return {"rows": rows}

    def section(self, res: dict, ctx: Context, done: dict) -> str:
        lines = ["| granule | particles: ours (seeds) | paper | bonds: ours | paper |", "|---|---|---|---|---|"]
        for pre, r in res["rows"].items():
            ref = paper.TABLE1.get(pre, {})
            lines.append(f"| {pre} | {_stat(r['particles'])} | {_fmt(ref.get('particles'))} | {_stat(r['bonds'])} | "
                         f"{_fmt(ref.get('bonds'))} |")
        out = "\n".join(lines) + "\n"
        for pre, r in res["rows"].items():
            ref = paper.TABLE1.get(pre, {})
            if ref.get("particles"):
                dn = np.mean(r["particles"]) / ref["particles"] - 1
                db = np.mean(r["bonds"]) / ref["bonds"] - 1
                out += f"\n{pre}: particles {100 * dn:+.1f} %, bonds {100 * db:+.1f} % against the paper's generator."
        return out + "\n"


def _stat(x) -> str:
    x = np.asarray(x, float)
    if len(x) == 1:
        return f"{x[0]:.0f} (1)"
    return f"{x.mean():.1f} ± {x.std(ddof=1):.1f} ({len(x)})"


# ---------------------------------------------------------------- Fig. 7 / 16
class Fig7:
    name = "fig7"
    title = "Figs. 7 / 16: SPT force–displacement at the paper's parameter sets, with the experimental average"

    OFF = ", no bonded contacts"          # the run of a preset with contacts between bonded spheres off

    def _runs(self, p: Profile):
        """(name, preset, contacts between bonded spheres) of each SPT."""
        return ([(pre, pre, True) for pre in p.spt_presets]
                + [(pre + self.OFF, pre, False) for pre in p.fig7_contacts_off])

    def tasks(self, p: Profile):
        out = []
        for name, pre, _ in self._runs(p):
            steps = p.spt_max_strain * GRANULE_HEIGHT / p.spt_velocity / (p.spt_dt or p.spt_max_dt)   # (the cap)
            out.append({"run": f"SPT {name} at {p.spt_velocity * 1e3:g} mm/s to {100 * p.spt_max_strain:g} % strain",
                        "spheres": SPHERES[pre], "steps": steps,
                        "seconds": spt_seconds(pre, steps)})
        return out

    def run(self, ctx: Context) -> dict:
        p = ctx.profile
        runs = {}
        for name, pre, contacts in self._runs(p):
            t0 = time.perf_counter()
            preset = get_preset(pre) if contacts else get_preset(pre).override(contacts_between_bonded=False)
            scen = SPT(preset, seed=1, velocity=p.spt_velocity, max_strain=p.spt_max_strain, dt=p.spt_dt,
                       max_dt=p.spt_max_dt if p.spt_dt is None else None, outputs=p.spt_outputs, snapshots=0,
                       threads=ctx.threads)
            folder = ctx.folder("runs", "fig7", pre if contacts else f"{pre}_no_bonded_contacts")
            r = run_resumable(scen, folder)
            runs[name] = {"folder": os.path.relpath(folder, ctx.out), "preset": pre, "bonded_contacts": contacts,
                          "summary": {k: r.summary.get(k) for k in ("crushing_force_N", "crushing_displacement_m",
                                                                    "stiffness_N_per_m", "energy_absorbed_J",
                                                                    "status", "wall_time_s")},
                          "wall_s": time.perf_counter() - t0}
        figs = {}
        for kind in ("coated", "uncoated"):
            names = [n for n, r in runs.items() if (r["preset"] == "uncoated") == (kind == "uncoated")]
            if names:
                path = os.path.join(ctx.folder("figures"), f"fig7_{kind}.png")
                spt_plot([Result.read(os.path.join(ctx.out, runs[n]["folder"])) for n in names], path,
                         labels=[f"{n} (paper's set)" for n in names], experiment=kind)
                figs[kind] = os.path.relpath(path, ctx.out)
        return {"runs": runs, "figures": figs}

    def section(self, res: dict, ctx: Context, done: dict) -> str:
        lines = ["| parameter set | crushing force: ours [N] | experiment [N] | at: ours [mm] | experiment [mm] | "
                 "stiffness [kN/m] | status |", "|---|---|---|---|---|---|---|"]
        verdicts = []
        for pre, r in res["runs"].items():
            s = r["summary"]
            ef, eu = paper.EXPERIMENT_CRUSH["uncoated" if r.get("preset", pre) == "uncoated" else "coated"]
            lines.append(f"| {pre} | {_fmt(s['crushing_force_N'])} | {ef:g} | {_fmt(s['crushing_displacement_m'], 1e3)} "
                         f"| {eu * 1e3:g} | {_fmt(s.get('stiffness_N_per_m'), 1e-3, 3)} | {s.get('status')} |")
            f = s["crushing_force_N"]
            if f is not None:
                verdicts.append(f"{pre}: {100 * (f / ef - 1):+.0f} % in force"
                                + (f", {100 * (s['crushing_displacement_m'] / eu - 1):+.0f} % in displacement"
                                   if s["crushing_displacement_m"] else ""))
        out = "\n".join(lines) + "\n\n"
        out += f"The paper: \"{paper.CLAIMS['fig7']}\".  Ours against the experimental crushing point: " \
               + ("; ".join(verdicts) if verdicts else "no crushing point") + ".\n\n"
        out += self._both_ways(res["runs"])
        for kind, path in res["figures"].items():
            out += f"![SPT {kind}]({path})\n"
        return out

    def _both_ways(self, runs) -> str:
        """The study's set with contacts between bonded spheres on and off, against the study's
        own curve as its text gives it: which setting, if either, explains it."""
        out = ""
        for name, r in runs.items():
            on = runs.get(r.get("preset")) if not r.get("bonded_contacts", True) else None
            if on is None:
                continue
            F0, u0 = paper.LF_CURVE
            ks = paper.EXPERIMENT_STIFFNESS

            def words(s):
                return (f"{_fmt(s['crushing_force_N'])} N at {_fmt(s['crushing_displacement_m'], 1e3)} mm, stiffness "
                        f"{_fmt(s.get('stiffness_N_per_m'), 1e-3, 3)} kN/m")

            def explains(s):
                F, u, k = s["crushing_force_N"], s["crushing_displacement_m"], s.get("stiffness_N_per_m")
                return (F is not None and u is not None and k is not None and abs(F / F0 - 1) <= 0.2
                        and abs(u / u0 - 1) <= 0.2 and k < ks)
            which = [w for w, s in (("on", on["summary"]), ("off", r["summary"])) if explains(s)]
            out += (f"The study's {r['preset']} set both ways — contacts between bonded spheres on (MUSEN's default, "
                    f"the study's): {words(on['summary'])}; off: {words(r['summary'])}.  The study (its text): "
                    f"\"{paper.CLAIMS['lf_curve']}\".  Within 20 % of its force and displacement and softer than "
                    f"the experiment: {' and '.join(which) if which else 'neither setting'}.\n\n")
        return out


# ---------------------------------------------------------------- Fig. 6
def _model(pre: str) -> str:
    """The study's model of a preset (HF for HF-A and HF-B)."""
    return "HF" if pre.startswith("HF") else pre


class Fig6:
    name = "fig6"
    title = "Fig. 6: one-at-a-time ×/÷10 sensitivity of every material parameter (the 5 % rule)"

    def _space(self, pre, p: Profile):
        from ..calibration.space import ParameterSpace, model_space
        s = model_space(pre, paper.FIG6_FACTOR)
        return s if p.fig6_parameters is None else ParameterSpace([s[n] for n in p.fig6_parameters], s.name)

    def tasks(self, p: Profile):
        out = []
        for pre in p.fig6_presets:
            n = 1 + 2 * len(self._space(pre, p)) + len(self.NOISE)
            # each SPT stops once its crush is decided (~20 % strain); stiffer and crush-free points cost more: ×1.5
            steps = 1.5 * 0.2 * GRANULE_HEIGHT / p.spt_velocity / (p.spt_dt or p.spt_max_dt)
            out.append({"run": f"{n} SPTs of {pre} (base, each parameter ×/÷{paper.FIG6_FACTOR:g}, the noise floor)",
                        "spheres": SPHERES[pre], "steps": n * steps,
                        "seconds": spt_seconds(pre, n * steps)})
        return out

    def run(self, ctx: Context) -> dict:
        from ..calibration.evaluator import Evaluator
        from ..calibration.executors import executor
        from ..calibration.problem import SPTProblem
        from ..calibration.report import sensitivity_report
        from ..calibration.sensitivity import one_at_a_time
        p = ctx.profile
        out = {}
        for pre in p.fig6_presets:
            space = self._space(pre, p)
            problem = SPTProblem(pre, space, None, seed=1, velocity=p.spt_velocity, dt=p.spt_dt,
                                 max_dt=p.spt_max_dt, max_strain=p.spt_max_strain, outputs=p.spt_outputs,
                                 threads=ctx.run_threads, name=f"fig6 {pre}")
            folder = ctx.folder("runs", "fig6", pre)
            with executor(workers=ctx.workers if ctx.workers > 1 else 0) as ex:
                ev = Evaluator(problem, ex, os.path.join(folder, "evaluations.sqlite"))
                base = space.from_preset(problem.preset)
                oat = one_at_a_time(ev, base, paper.FIG6_FACTOR, paper.FIG6_THRESHOLD, clip=True)
                noise = self._noise(ev, base, oat)
            paths = sensitivity_report(oat, None, folder)
            fig = os.path.join(ctx.folder("figures"), f"fig6_{pre}.png")
            atomic_write(fig, lambda tmp, src=paths["oat_plot"]: shutil.copyfile(src, tmp))
            domain = {q.name: [q.lo, q.hi] for q in space}
            out[pre] = {"oat": oat.to_dict(), "noise": noise, "domain": domain, "figure": os.path.relpath(fig, ctx.out),
                        "folder": os.path.relpath(folder, ctx.out), "evaluations": ev.store.count(),
                        "run_wall_s": float(sum(r.wall_time_s for r in ev.store.records()))}   # its own store
        return {"models": out}

    #: the noise floor's perturbations of the base: E_poraver × (1 + these), physically the same granule
    NOISE = (-2e-6, -1e-6, 1e-6, 2e-6)

    def _noise(self, ev, base: dict, oat) -> dict:
        """The noise floor of one granule's crushing point (breakage is chaotic: a change in the
        7th digit moves it): the largest change of crushing force and displacement against the
        base over the base with E_poraver × (1 + :attr:`NOISE`)."""
        pts = [{**base, "E_poraver": base["E_poraver"] * (1.0 + d)} for d in self.NOISE]
        recs = ev.evaluate(pts)
        out = {"perturbations": list(self.NOISE), "parameter": "E_poraver"}
        for o, v0 in oat.base_outputs.items():
            ch = [abs(float(r.summary[o]) / v0 - 1.0) for r in recs
                  if r.status == "ok" and r.summary.get(o) is not None and v0]
            out[o] = max(ch) if len(ch) == len(recs) else None
        return out

    def section(self, res: dict, ctx: Context, done: dict) -> str:
        out = ""
        for pre, r in res["models"].items():
            oat = r["oat"]
            noise = r.get("noise")
            model = _model(pre)
            theirs = set(paper.FIG6_SENSITIVE.get(model, ()))
            b = oat["base_outputs"]
            n = len(oat["sensitive"])
            out += (f"### {pre}: {n} parameter{'s' if n != 1 else ''} ({paper.FIG6_COUNT.get(model, '—')} in the paper's "
                    f"{model} model)\n\nBase: the preset's values; crushing {_fmt(b['crushing_force_N'])} N at "
                    f"{_fmt(b['crushing_displacement_m'], 1e3)} mm.  Each value ×/÷{oat['factor']:g} (cut at the "
                    "physical limit: Poisson's ratio 0.49, restitution 1); sensitive: crushing force or displacement "
                    f"changes by ≥ {100 * oat['threshold']:g} %.\n\n")
            floor = None
            if noise and noise.get("crushing_force_N") is not None and noise.get("crushing_displacement_m") is not None:
                floor = (noise["crushing_force_N"], noise["crushing_displacement_m"])
                steps = ", ".join(f"1 {'+' if d > 0 else '−'} {abs(d):g}" for d in noise["perturbations"])
                out += (f"Noise floor of one granule: the base with {noise['parameter']} × ({steps}) — "
                        f"physically the same granule — moves the crushing force by up to {100 * floor[0]:.3g} % and "
                        f"its displacement by up to {100 * floor[1]:.3g} % (breakage is chaotic).  \"Beyond the "
                        "noise\": a change ≥ 5 % that is also larger than that.\n\n")
            lines = ["| parameter | base | ×10: ΔF / Δu [%] | ÷10: ΔF / Δu [%] | sensitive: ours | beyond the noise "
                     "| paper |", "|---|---|---|---|---|---|---|"]
            rows = {(q["parameter"], q["direction"][0]): q for q in oat["rows"]}

            def cell(q):
                if q is None:
                    return "—"
                if q["status"] != "ok":
                    return "failed"
                return (f"{_fmt(q['crushing_force_N_change'], 100, 3)} / "
                        f"{_fmt(q['crushing_displacement_m_change'], 100, 3)}")
            def beyond(name) -> bool | None:
                if floor is None:
                    return None
                return any(q is not None and q["status"] == "ok" and any(
                    math.isfinite(q[f"{o}_change"]) and abs(q[f"{o}_change"]) >= max(oat["threshold"], fl)
                    for o, fl in zip(("crushing_force_N", "crushing_displacement_m"), floor))
                    for q in (rows.get((name, "x")), rows.get((name, "/"))))
            for name, flag in oat["sensitive"].items():
                b_ = beyond(name)
                lines.append(f"| {name} | {_fmt(oat['base'][name])} | {cell(rows.get((name, 'x')))} | "
                             f"{cell(rows.get((name, '/')))} | {'**yes**' if flag else 'no'} | "
                             f"{'—' if b_ is None else ('**yes**' if b_ else 'no')} | "
                             f"{'yes' if name in theirs else ('no' if model in paper.FIG6_SENSITIVE else '—')} |")
            out += "\n".join(lines) + "\n\n"
            ours = {n for n, f in oat["sensitive"].items() if f}
            clear = {n for n in oat["sensitive"] if beyond(n)}
            if model in paper.FIG6_SENSITIVE:
                tested = set(oat["sensitive"])
                agree = len([n for n in tested if (n in ours) == (n in theirs)])
                only_ours = sorted(ours - theirs)
                only_theirs = sorted((theirs & tested) - ours)
                out += (f"The paper: \"{paper.CLAIMS['fig6']}\".  Ours for {pre}: {len(ours)} of {len(tested)} "
                        f"sensitive; we agree with the paper on {agree} of {len(tested)} parameters"
                        + (f"; sensitive here, not in the paper: {', '.join(only_ours)}" if only_ours else "")
                        + (f"; sensitive in the paper, not here: {', '.join(only_theirs)}" if only_theirs else "")
                        + ".")
                if floor is not None:
                    agree_clear = len([n for n in tested if (n in clear) == (n in theirs)])
                    out += (f"  Beyond the noise: {len(clear)} of {len(tested)} ({', '.join(sorted(clear)) or 'none'}); "
                            f"on that reading we agree on {agree_clear} of {len(tested)}.")
                out += "\n\n"
            failed = [f"{q['parameter']} {q['direction']}" for q in oat["rows"] if q["status"] != "ok"]
            if failed:
                out += f"Failed runs (their changes not counted): {', '.join(failed)}.\n\n"
            out += f"![Fig. 6, {pre}]({r['figure']})\n\n"
        return out


# ---------------------------------------------------------------- Fig. 8
class Fig8:
    name = "fig8"
    title = "Fig. 8: cross-sections of HF-A, HF-B and LF at the same punch travel: where the coating and the core break"

    def tasks(self, p: Profile):
        out = []
        for pre in p.fig8_presets:
            steps = p.fig8_travel / p.spt_velocity / (p.spt_dt or p.spt_max_dt)
            out.append({"run": f"SPT {pre} to {p.fig8_travel * 1e3:g} mm of punch travel", "spheres": SPHERES[pre],
                        "steps": steps,
                        "seconds": spt_seconds(pre, steps)})
        return out

    def run(self, ctx: Context) -> dict:
        from ..granules.agglomerate import TYPE_NAMES, bond_type_of
        from ..io.hdf5 import read_results
        from ..scenarios.analysis import break_locations
        from ..scenarios.plots import spt_cross_sections
        p = ctx.profile
        runs, panels = {}, []
        slab = 0.5 * get_preset(p.fig8_presets[0]).structure.core_particle_diameter   # each side of the plane
        for pre in p.fig8_presets:
            folder = ctx.folder("runs", "fig8", pre)
            if not os.path.exists(os.path.join(folder, "summary.json")):
                g = generate(get_preset(pre), seed=1)
                scen = SPT(pre, seed=1, velocity=p.spt_velocity, max_strain=p.fig8_travel / g.height, dt=p.spt_dt,
                           max_dt=p.spt_max_dt if p.spt_dt is None else None, outputs=p.spt_outputs, snapshots=1,
                           stop_at_crush=False, threads=ctx.threads, granule=g)
            else:
                scen = None                     # finished before: read back
            r = run_resumable(scen, folder)
            snaps = read_results(os.path.join(folder, "results.h5"))["snapshots"]
            first, last = snaps[0], snaps[-1]
            log = r.broken_bonds
            mat = np.asarray(first["material"])
            btype = bond_type_of(mat[first["bond_i"]], mat[first["bond_j"]])
            brtype = bond_type_of(mat[np.asarray(log["i"], np.int64)], mat[np.asarray(log["j"], np.int64)])
            x0 = np.asarray(first["position"])
            mid = 0.5 * (x0[first["bond_i"]] + x0[first["bond_j"]])
            lo, hi = np.min(x0 - first["radius"][:, None], axis=0), np.max(x0 + first["radius"][:, None], axis=0)
            centre, radius = 0.5 * (lo + hi), 0.25 * float(np.sum((hi - lo)[:2]))
            zones = break_locations(log["position"], brtype, mid, btype, centre, radius, TYPE_NAMES)
            u = r.series["displacement_m"]
            runs[pre] = {"folder": os.path.relpath(folder, ctx.out), "travel_m": float(u[-1]) if len(u) else None,
                         "crushing_displacement_m": r.summary.get("crushing_displacement_m"),
                         "force_N": float(r.series["punch_force_N"][-1]) if len(u) else None,
                         "zones": zones, "run_wall_s": r.summary.get("wall_time_s"), "status": r.summary.get("status")}
            panels.append((f"{pre} at {p.fig8_travel * 1e3:g} mm of travel", last,
                           {"position": log["position"], "type": brtype}))
        path = os.path.join(ctx.folder("figures"), "fig8_cross_sections.png")
        spt_cross_sections(panels, path, slab, 0.65 * GRANULE_HEIGHT)
        return {"runs": runs, "figure": os.path.relpath(path, ctx.out), "travel_m": p.fig8_travel, "slab_m": slab}

    def section(self, res: dict, ctx: Context, done: dict) -> str:
        from ..scenarios.analysis import AXIS_ZONE, PLATE_ZONE, ZONE_SHARE
        lines = [f"Seed 1 of each granule, {res['travel_m'] * 1e3:g} mm of punch travel (the experiment's crush: "
                 f"{paper.EXPERIMENT_CRUSH['coated'][1] * 1e3:g} mm).  Per bond type: the bonds broken, and where — "
                 f"the share of the broken bonds near a plate (|z − z_c| > {PLATE_ZONE:g} R) and near the loading "
                 f"axis (distance < {AXIS_ZONE:g} R), each beside the share of all bonds of that type there.", "",
                 "| granule | crush: ours [mm] | bond type | broken / bonds | near a plate: broken (all) | "
                 "near the axis: broken (all) |", "|---|---|---|---|---|---|"]
        verdicts = []
        for pre, r in res["runs"].items():
            for t, z in r["zones"].items():
                lines.append(f"| {pre} | {_fmt(r['crushing_displacement_m'], 1e3)} | {t} | {z['broken']} / {z['bonds']} "
                             f"({_fmt(z['broken_fraction'], 100, 3, ' %')}) | {_fmt(z['near_plate_broken'], 100, 3, ' %')} "
                             f"({_fmt(z['near_plate_all'], 100, 3, ' %')}) | {_fmt(z['near_axis_broken'], 100, 3, ' %')} "
                             f"({_fmt(z['near_axis_all'], 100, 3, ' %')}) |")
            words = []
            for t, z in r["zones"].items():
                if not z["broken"]:
                    words.append(f"no {t} bond broke")
                    continue
                where = []
                if z["near_plate_broken"] >= ZONE_SHARE * z["near_plate_all"]:
                    where.append("at the plates")
                if z["near_axis_broken"] >= ZONE_SHARE * z["near_axis_all"]:
                    where.append("along the axis")
                words.append(f"{t} bonds break "
                             + (" and ".join(where) if where else f"throughout (no zone ≥ {ZONE_SHARE:g}× its share)"))
            verdicts.append(f"{pre}: " + "; ".join(words))
        out = "\n".join(lines) + "\n\n"
        out += ("The paper's Fig. 8 is a picture (no numbers to set beside these).  Ours, reading a zone as where a type "
                f"breaks when its share of the broken bonds is ≥ {ZONE_SHARE:g}× its share of the bonds: "
                + "; ".join(verdicts)
                + ".\n\n")
        out += (f"Cross-sections through the punch axis (the spheres the plane y = y_c cuts; dots: the bonds broken "
                f"within {res['slab_m'] * 1e3:g} mm of it):\n\n![Fig. 8]({res['figure']})\n")
        return out


# ---------------------------------------------------------------- Tables 4 / 5
class Table4:
    name = "table4"
    title = "Tables 4 / 5: HF-A, HF-B, LF and uncoated calibrated (bayes, ensemble objective) with intervals"

    def _problem(self, pre, fit: Fit, p: Profile, threads: int):
        from ..calibration.problem import SPTProblem
        from ..calibration.space import study_space
        from ..data.curves import curve
        target = curve("uncoated" if pre == "uncoated" else "coated").truncated(CALIBRATION_TARGET_M)
        return SPTProblem(pre, study_space(pre), target, seed=1, velocity=p.calibration_velocity,
                          max_dt=p.calibration_max_dt, outputs=p.spt_outputs, threads=threads,
                          granules=fit.granules, name=f"table4 {pre}")

    def _options(self, fit: Fit):
        from ..calibration.bayes import BayesOptions
        return BayesOptions(batch_size=fit.batch_size, initial_points=fit.initial_points,
                            max_evaluations=fit.max_evaluations)

    def tasks(self, p: Profile):
        from ..calibration.space import study_space
        out = []
        for pre, fit in p.table4.items():
            n0, budget, _ = self._options(fit).resolved(len(study_space(pre)))
            runs = (budget + 1 + (2 * 2 * len(study_space(pre)) if fit.check else 0)) * fit.granules
            # an SPT to its crush + margin (~0.5 mm), far less on the plateau (points whose bonds break
            # at once stop within their first outputs): ~0.15 mm on average (docs/results/calibration_lf_bayes:
            # 272 SPTs, 38 s each)
            steps = 0.15e-3 / p.calibration_velocity / p.calibration_max_dt
            out.append({"run": f"calibrate {pre}: {budget} points ({n0} initial) × {fit.granules} granules + the "
                               f"paper's point{' + interval checks' if fit.check else ''} = ~{runs} SPTs",
                        "spheres": SPHERES[pre], "steps": runs * steps,
                        "seconds": spt_seconds(pre, runs * steps, granules=fit.granules)})
        return out

    def run(self, ctx: Context) -> dict:
        from ..calibration.calibrate import calibrate
        from ..calibration.evaluator import Evaluator
        from ..calibration.executors import executor
        from ..calibration.report import calibration_report
        p = ctx.profile
        out = {}
        for pre, fit in p.table4.items():
            problem = self._problem(pre, fit, p, ctx.run_threads)
            folder = ctx.folder("runs", "table4", pre)
            paper_point = problem.space.from_preset(get_preset(pre))      # the presets hold Tables 4 / 5
            with executor(workers=ctx.workers if ctx.workers > 1 else 0) as ex:
                ev = Evaluator(problem, ex, os.path.join(folder, "evaluations.sqlite"))
                res = calibrate(ev, self._options(fit), seed=0, initial=[paper_point], check=fit.check)
                theirs, = ev.evaluate([paper_point])          # the paper's exact values, on the same granules
            paths = calibration_report(res, problem, folder)
            figs = {}
            for key in ("curve_plot", "uncertainty_plot"):
                if key in paths:
                    dst = os.path.join(ctx.folder("figures"), f"table4_{pre}_{os.path.basename(paths[key])}")
                    atomic_write(dst, lambda tmp, src=paths[key]: shutil.copyfile(src, tmp))
                    figs[key] = os.path.relpath(dst, ctx.out)
            iv = res.intervals.to_dict(problem.space) if res.intervals is not None else None

            def point(rec):
                s = rec.summary if rec is not None else {}
                return {"objective": None if rec is None else rec.objective,
                        "members": s.get("objective_members"), "crushing_force_N": s.get("crushing_force_N"),
                        "crushing_displacement_m": s.get("crushing_displacement_m")}
            out[pre] = {"best": res.best, "paper": paper_point, "units": {q.name: q.unit for q in problem.space},
                        "domain": {q.name: [q.lo, q.hi] for q in problem.space},
                        "intervals": None if iv is None else {n: [v["lo"], v["hi"], v["open_at"]]
                                                              for n, v in iv["parameters"].items()},
                        "checks": None if iv is None else [c["agrees"] for c in iv["checks"]],
                        "ours_point": point(res.best_record), "paper_point": point(theirs),
                        "warnings": list(res.warnings), "granules": fit.granules, "seeds": problem.ensemble_seeds,
                        "points": res.evaluations, "runs": res.spts, "computed": res.computed,
                        "run_wall_s": float(sum(r.wall_time_s for r in ev.store.records())),   # its own store
                        "wall_s": res.wall_time_s, "figures": figs, "folder": os.path.relpath(folder, ctx.out)}
        return {"models": out, "velocity": p.calibration_velocity, "max_dt": p.calibration_max_dt,
                "target_m": CALIBRATION_TARGET_M}

    def section(self, res: dict, ctx: Context, done: dict) -> str:
        out = (f"Each model on the study's domains (Tables 4, 5), J = the mean over K granules of Σ (F_sim − F_exp)² "
               f"[N²] against the averaged experimental curve to {res['target_m'] * 1e3:g} mm (the force 0 after the "
               f"simulated crush); punch {res['velocity'] * 1e3:g} mm/s, the advised step capped at "
               f"{res['max_dt']:g} s (theory.md (55)); \"bayes\" (theory.md (56)), the paper's values the first design "
               "point; intervals: the region where the model's J is within one standard error of its best "
               "(theory.md (58)).\n\n")
        for pre, r in res["models"].items():
            out += f"### {pre} ({len(r['best'])} parameters, K = {r['granules']}: seeds {', '.join(map(str, r['seeds']))})\n\n"
            lines = ["| parameter | paper | ours | interval | domain |", "|---|---|---|---|---|"]
            for n, v in r["best"].items():
                iv = r["intervals"][n] if r["intervals"] else None
                ivs = "—" if iv is None else (f"[{_fmt(iv[0])}, {_fmt(iv[1])}]"
                                              + (f" (reaches the {' and '.join(iv[2])} bound)" if iv[2] else ""))
                inside = "" if iv is None else (" ✓" if iv[0] <= r["paper"][n] <= iv[1] else "")
                lo, hi = r["domain"][n]
                lines.append(f"| {n} [{r['units'][n]}] | {_fmt(r['paper'][n])}{inside} | **{_fmt(v)}** | {ivs} | "
                             f"{_fmt(lo)} – {_fmt(hi)} |")
            out += "\n".join(lines) + "\n\n(✓: the paper's value lies inside our interval.)\n\n"
            out += "| point | J [N²] (members) | crushing force [N] | at [mm] |\n|---|---|---|---|\n"
            for label, q in (("the paper's", r["paper_point"]), ("ours", r["ours_point"])):
                mem = ", ".join(f"{m:.0f}" for m in q["members"]) if q.get("members") else ""
                out += (f"| {label} | {_fmt(q['objective'])}{f' ({mem})' if mem else ''} | "
                        f"{_fmt(q['crushing_force_N'])} | {_fmt(q['crushing_displacement_m'], 1e3)} |\n")
            ef, eu = paper.EXPERIMENT_CRUSH["uncoated" if pre == "uncoated" else "coated"]
            out += f"| experiment | | {ef:g} | {eu * 1e3:g} |\n\n"
            inside = [n for n in r["best"] if r["intervals"] and r["intervals"][n][0] <= r["paper"][n] <= r["intervals"][n][1]]
            out += (f"The paper's values inside our intervals: {len(inside)} of {len(r['best'])}"
                    + (f" ({', '.join(inside)})" if inside else "") + ".  ")
            out += (f"Interval checks (runs inside and outside each interval): {sum(r['checks'])} of "
                    f"{len(r['checks'])} agree.  " if r["checks"] else "Interval checks: not run in this profile.  ")
            out += (f"Cost: {r['points']} points, {r['runs']} SPTs ({r['computed']} computed by the invocation that "
                    f"finished it, the rest from its store); {_fmt(r.get('run_wall_s'), 1, 4)} SPT-seconds in its "
                    f"store (interval checks and the paper's point included).  ")
            out += ("Warnings: " + "; ".join(r["warnings"]) if r["warnings"] else "No warnings (theory.md (57)).") + "\n\n"
            for key, path in r["figures"].items():
                out += f"![{pre} {key}]({path})\n"
            out += "\n"
        return out


# ---------------------------------------------------------------- Figs. 9–12, 17–19
class MPTVariants:
    name = "mpt"
    title = "Figs. 9–12 and 17–19: the MPT variants (stress–strain, relative bond count, relative overlap)"

    def _raw(self, name, p: Profile):
        raw = study.raw(name)
        raw.setdefault("study", {})["scale"] = p.mpt_scale
        sim, m = raw.setdefault("simulation", {}), raw.setdefault("mpt", {})
        if p.mpt_dt == "advised":
            sim["dt_s"] = "advised"
        travel = p.mpt_variants[name]
        if travel is not None:
            m["displacement_m"] = travel
        if p.mpt_velocity is not None:
            m["velocity_m_per_s"] = p.mpt_velocity
        sim["outputs"] = p.mpt_outputs
        sim["snapshots"] = 0
        return raw

    def tasks(self, p: Profile):
        out = []
        for name in p.mpt_variants:
            cfg = resolve(self._raw(name, p))
            m = cfg["mpt"]
            pre = cfg["preset"]["name"]
            k = m.get("n_agglomerates") or 1
            dt = ADVISED_DT[name] if p.mpt_dt == "advised" else cfg["simulation"]["dt_s"]
            steps = m["displacement_m"] / m["velocity_m_per_s"] / dt
            n = k * SPHERES[pre]
            out.append({"run": f"MPT {name}: {k} granules, {m['displacement_m'] * 1e3:g} mm of travel", "spheres": n,
                        "steps": steps, "seconds": steps * n * US_PER_SPHERE_STEP["mpt"] * 1e-6})
        return out

    def run(self, ctx: Context) -> dict:
        runs = {}
        for name in ctx.profile.mpt_variants:
            t0 = time.perf_counter()
            raw = self._raw(name, ctx.profile)
            raw["simulation"]["threads"] = ctx.threads
            scen = scenario_from(resolve(raw))
            folder = ctx.folder("runs", "mpt", name)
            r = run_resumable(scen, folder)
            s = r.summary
            st = r.series["strain"]

            def at(col, level):
                ok = np.isfinite(st)
                if not np.any(ok) or np.nanmax(st) < level:
                    return None
                k = int(np.nanargmin(np.where(ok, np.abs(st - level), np.inf)))
                return float(r.series[col][k])
            runs[name] = {"folder": os.path.relpath(folder, ctx.out), "status": s.get("status"),
                          "strain_reached": s.get("strain_reached"),
                          "stress_10_Pa": s.get("stress_at_10pct_Pa"), "stress_20_Pa": s.get("stress_at_20pct_Pa"),
                          "stress_70_Pa": at("stress_Pa", 0.70), "bonds_20": at("bonds_change_rel", 0.20),
                          "overlap_20": at("overlap_mean_rel", 0.20), "through_wall": s.get("through_wall_particles"),
                          "through_first_strain": s.get("through_wall_first_strain"),
                          "granules": s.get("n_agglomerates"), "spheres": s.get("n_particles"),
                          "wall_s": time.perf_counter() - t0, "run_wall_s": s.get("wall_time_s")}
        names = list(runs)
        results = [Result.read(os.path.join(ctx.out, runs[n]["folder"])) for n in names]
        sp, bp = (os.path.join(ctx.folder("figures"), f) for f in ("mpt_stress_strain.png", "mpt_bonds_overlap.png"))
        mpt_plots(results, sp, bp, labels=names)
        return {"runs": runs, "figures": {"stress": os.path.relpath(sp, ctx.out), "bonds": os.path.relpath(bp, ctx.out)},
                "scale": ctx.profile.mpt_scale}

    def section(self, res: dict, ctx: Context, done: dict) -> str:
        lines = [f"Scale {res['scale']:g} of the study's granules (theory.md (48b)).", "",
                 "| variant | granules / spheres | strain reached | stress at 10 / 20 / 70 % [MPa] | bonds lost at 20 % | "
                 "mean overlap at 20 % | spheres through a wall (first at) | status |", "|---|---|---|---|---|---|---|---|"]
        for name, r in res["runs"].items():
            first = (f" ({_fmt(r['through_first_strain'], 100, 3)} %)" if r["through_first_strain"] is not None else "")
            lines.append(f"| {name} | {r['granules']} / {r['spheres']} | {_fmt(r['strain_reached'], 100, 3, ' %')} | "
                         f"{_fmt(r['stress_10_Pa'], 1e-6, 3)} / {_fmt(r['stress_20_Pa'], 1e-6, 3)} / "
                         f"{_fmt(r['stress_70_Pa'], 1e-6, 3)} | {_fmt(r['bonds_20'], -100, 3, ' %')} | "
                         f"{_fmt(r['overlap_20'], 100, 3, ' %')} | {r['through_wall']}{first} | {r['status']} |")
        out = "\n".join(lines) + "\n\n"
        within = [n for n, r in res["runs"].items() if r["overlap_20"] is not None and r["overlap_20"] <= 0.04]
        beyond = [n for n, r in res["runs"].items() if r["overlap_20"] is not None and r["overlap_20"] > 0.04]
        short = [n for n, r in res["runs"].items() if r["overlap_20"] is None]
        out += (f"The paper: \"{paper.CLAIMS['mpt_overlap']}\".  Ours at 20 % strain: within 4 % for "
                f"{', '.join(within) or 'none'}; beyond it for {', '.join(beyond) or 'none'}"
                + (f"; {', '.join(short)} did not reach 20 % strain" if short else "") + ".\n\n")
        soft = {n: r for n, r in res["runs"].items() if n in ("lf2306_e01", "uncoated3127_e20")}
        if soft:
            need = {"lf2306_e01": 0.70, "uncoated3127_e20": 0.42}
            ans = [f"{n} reached {_fmt(r['strain_reached'], 100, 3, ' %')} (the study: {100 * need[n]:g} %)"
                   for n, r in soft.items()]
            out += f"The paper: \"{paper.CLAIMS['mpt_strains']}\".  Ours: {'; '.join(ans)}.\n\n"
        out += f"![stress–strain]({res['figures']['stress']})\n![bonds and overlap]({res['figures']['bonds']})\n"
        return out


# ---------------------------------------------------------------- cost
class Cost:
    name = "cost"
    title = "Cost: wall time of each item, beside the study's LF/HF speed ratios"
    def tasks(self, p: Profile):
        return [{"run": "none (from the other items' wall times)", "spheres": 0, "seconds": 0.0}]

    def run(self, ctx: Context) -> dict:
        return {}

    def section(self, res: dict, ctx: Context, done: dict) -> str:
        """Each run's own wall time (from its summary: the same whether this invocation ran it or
        read it back), the items' totals, and the HF-A / LF ratios beside the paper's."""
        lines = ["| item | run | wall time [s] |", "|---|---|---|"]
        if "table1" in done:
            lines.append(f"| table1 | all granules | {done['table1']['wall_s']:.0f} |")
        spt = done.get("fig7", {}).get("result", {}).get("runs", {})
        for pre, r in spt.items():
            lines.append(f"| fig7 | SPT {pre} | {_fmt(r['summary'].get('wall_time_s'), 1, 4)} |")
        fig6 = done.get("fig6", {}).get("result", {}).get("models", {})
        for pre, r in fig6.items():
            lines.append(f"| fig6 | {r['evaluations']} SPTs of {pre} (sum of the runs) | {_fmt(r.get('run_wall_s'), 1, 4)} |")
        table4 = done.get("table4", {}).get("result", {}).get("models", {})
        for pre, r in table4.items():
            lines.append(f"| table4 | calibrate {pre}: {r['points']} points × {r['granules']} granules (sum of the runs) | "
                         f"{_fmt(r.get('run_wall_s'), 1, 4)} |")
        fig8 = done.get("fig8", {}).get("result", {}).get("runs", {})
        for pre, r in fig8.items():
            lines.append(f"| fig8 | SPT {pre} | {_fmt(r.get('run_wall_s'), 1, 4)} |")
        mpt = done.get("mpt", {}).get("result", {}).get("runs", {})
        for name, r in mpt.items():
            lines.append(f"| mpt | MPT {name} | {_fmt(r.get('run_wall_s'), 1, 4)} |")
        total = (done.get("table1", {}).get("wall_s", 0.0)
                 + sum(r["summary"].get("wall_time_s") or 0.0 for r in spt.values())
                 + sum(r.get("run_wall_s") or 0.0 for r in (*fig6.values(), *table4.values(), *fig8.values(),
                                                            *mpt.values())))
        lines.append(f"| all | | {total:.0f} ({total / 3600:.2f} h) |")
        out = "\n".join(lines) + "\n\n"
        w = {pre: r["summary"].get("wall_time_s") for pre, r in spt.items()}
        ratio = w["HF-A"] / w["LF"] if w.get("HF-A") and w.get("LF") else None
        out += (f"The paper: \"{paper.CLAIMS['cost']}\".  Ours (this CPU, one SPT each, the same settings): HF-A / LF = "
                + (f"{ratio:.2f}× in the SPT" if ratio else "not measured in the SPT (HF-A or LF not run)"))
        if mpt.get("hf1300", {}).get("run_wall_s") and mpt.get("lf1300", {}).get("run_wall_s"):
            out += f", {mpt['hf1300']['run_wall_s'] / mpt['lf1300']['run_wall_s']:.2f}× in the MPT (hf1300 / lf1300)."
        else:
            out += "; the MPT ratio needs hf1300 and lf1300 (not both run in this profile)."
        return out + "\n"


ITEMS = {it.name: it for it in (Table1(), Fig6(), Table4(), Fig7(), Fig8(), MPTVariants(), Cost())}


def save_json(path: str, doc: dict) -> None:
    write_text(path, json_text(doc, indent=1))        # strict JSON: what a run could not give is null
