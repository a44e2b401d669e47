"""``dembpm sensitivity CONFIG``, ``dembpm calibrate CONFIG`` (see calibration/config.py) and
``dembpm spt --ensemble N``.  The command line's flags reach these commands as typed, frozen
settings (:class:`StudySettings`, :class:`EnsembleSettings`), built from the parsed arguments at
the edge (:func:`settings_from`) and checked there, before any work."""
from __future__ import annotations

import contextlib
import dataclasses
import json
import logging
import os
import signal
import sys
from dataclasses import dataclass

from .. import _validate as V


def _check_parallel(workers, scheduler) -> None:
    if workers is not None and scheduler is not None:
        raise V.ParameterError("give --workers (local processes) or --scheduler (Dask), not both")
    if workers is not None and workers < 0:
        raise V.ParameterError(f"--workers {workers} must be ≥ 0 (processes; 0: in this process)")


@dataclass(frozen=True)
class StudySettings:
    """The flags of ``calibrate`` and ``sensitivity``: the TOML ``config`` path, the results
    folder ``out`` (None: the config's), ``workers`` (local processes; 0: serial) or
    ``scheduler`` (a Dask address), ``stop_after`` computed evaluations, ``json`` output."""
    config: str
    out: str | None = None
    workers: int | None = None
    scheduler: str | None = None
    stop_after: int | None = None
    json: bool = False

    def __post_init__(self):
        _check_parallel(self.workers, self.scheduler)


@dataclass(frozen=True, kw_only=True)
class EnsembleSettings:
    """The flags of ``spt --ensemble N``: N granules of ``preset`` (``bonded_contacts`` True,
    False or None: the preset's contacts between bonded spheres; seeds ``seed`` …, outer
    diameters uniform in ``diameter_range`` [m] if given), each an SPT at ``velocity`` [m/s] to
    ``max_strain`` [-] (``dt`` [s], None: the advisor's; ``outputs``, ``threads``,
    ``overlap_guard`` [-]), through ``workers`` local processes or a Dask ``scheduler``
    (None: one process per core), on ``backend``, into ``out`` with the evaluation ``store``
    (None: inside ``out``), stopping after ``stop_after`` computed members if given.  The values
    the flags leave out are the command line's defaults (scenarios/defaults.py), so every field
    is given."""
    ensemble: int
    preset: str
    bonded_contacts: bool | None
    seed: int
    velocity: float
    max_strain: float
    outputs: int
    threads: int
    overlap_guard: float
    backend: str
    diameter_range: tuple | None
    dt: float | None
    out: str | None
    store: str | None
    workers: int | None
    scheduler: str | None
    stop_after: int | None
    json: bool

    def __post_init__(self):
        _check_parallel(self.workers, self.scheduler)


def settings_from(cls, args):
    """The ``cls`` settings of the parsed arguments ``args`` (an argparse namespace): each field
    from the flag of its name, nothing else of the namespace."""
    return cls(**{f.name: getattr(args, f.name) for f in dataclasses.fields(cls) if hasattr(args, f.name)})


class Progress:
    """One line per swarm iteration / per evaluation batch: iteration, best objective,
    evaluations (computed / from the store), evaluations per hour."""

    def __init__(self, quiet=False, total=None):
        self.quiet = quiet
        self.total = total
        self.n = 0

    def record(self, rec, ev):
        self.n += 1
        if self.quiet or self.total is None:
            return
        tty = sys.stderr.isatty()
        if not tty and self.n != self.total and self.n % max(self.total // 10, 1):
            return                                   # in a log file: about ten lines
        print(f"{chr(13) if tty else ''}  evaluation {self.n}/{self.total}: {ev.computed} computed, "
              f"{ev.served} from the store, {ev.rate_per_hour():.0f}/h", end="" if tty else "\n",
              file=sys.stderr, flush=True)

    def iteration(self, st, unit):
        if self.quiet:
            return False
        ev = st["evaluator"]
        vals = ", ".join(f"{k} {v:.5g}" for k, v in st["best_values"].items())
        print(f"iteration {st['iteration']:4d}: best J {st['best']:.6g} {unit} at {vals}; "
              f"{st['evaluations']} evaluations ({ev.computed} computed, {ev.served} from the store, "
              f"{ev.failed} failed), {ev.rate_per_hour():.0f} evaluations/h", flush=True)
        return False


def _raise_interrupt(signum, frame):
    raise KeyboardInterrupt


@contextlib.contextmanager
def _sigterm_stops():
    """SIGTERM (batch schedulers, kill) stops like Ctrl-C while the study runs: what finished
    is in the store.  The previous handler is restored afterwards."""
    old = signal.signal(signal.SIGTERM, _raise_interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)


def _setup(a: StudySettings):
    from .config import build, load
    cfg = load(a.config)                         # everything validated before any work
    if a.workers is not None:
        cfg["study"]["workers"] = a.workers
        cfg["study"].pop("scheduler", None)
    if a.scheduler is not None:
        cfg["study"]["scheduler"] = a.scheduler
        cfg["study"].pop("workers", None)
    out = a.out or cfg["study"].get("out") or "results/calibration"
    V.writable_folder(out, "--out")
    store = cfg["study"].get("store") or os.path.join(out, "evaluations.sqlite")
    objs = build(cfg)
    return cfg, objs, out, store


def _stopped(e, ev, store) -> int:
    print(f"\nstopped: {str(e) or 'interrupted (Ctrl-C)'}; {ev.computed} evaluations computed in this session are in "
          f"{store}. Run the same command again to continue.", file=sys.stderr)
    return 130


@contextlib.contextmanager
def _executor(cfg):
    from .executors import executor
    st = cfg["study"]
    with _sigterm_stops(), executor(workers=st.get("workers"), scheduler=st.get("scheduler"),
                                    backend=st.get("backend", "cpu")) as ex:
        yield ex


def _logged(fn):
    """Run a command with an ExitStack on which it opens the results folder's run log; from the
    command line (an argparse namespace), with its :class:`StudySettings`."""
    def run(a) -> int:
        if not isinstance(a, StudySettings):
            a = settings_from(StudySettings, a)
        with contextlib.ExitStack() as stack:
            return fn(a, stack)
    run.__name__ = run.__qualname__ = fn.__name__.lstrip("_")
    run.__doc__ = fn.__doc__
    return run


def _open_out(out, stack):
    from ..io.lock import FolderLock
    from ..io.runlog import RunLog
    stack.enter_context(FolderLock(out))           # one study per folder at a time
    return stack.enter_context(RunLog(out))


def _parallelism(ex) -> int:
    """How many runs the executor runs at once (what a "bayes" round should fill)."""
    for attr in ("workers", "_max_workers"):
        n = getattr(ex, attr, None)
        if isinstance(n, int) and n > 0:
            return n
    return 16 if hasattr(ex, "flush") else 1          # a GPU batch: many at once; serial: one


@_logged
def cmd_calibrate(a: StudySettings, stack) -> int:
    from .calibrate import calibrate
    from .config import optimizer_options
    from ..errors import Interrupted
    from .evaluator import Evaluator
    from .report import calibration_report, write_json
    cfg, objs, out, store = _setup(a)
    problem, space = objs["problem"], objs["space"]
    unit = "N²" if problem.objective_kind == "sse" else "(-)"
    prog = Progress(a.json)
    unc = cfg["uncertainty"]
    with _executor(cfg) as ex:                  # a scheduler that cannot be reached: nothing written
        options, seed, from_preset = optimizer_options(cfg, objs, _parallelism(ex))
        init = [space.from_preset(objs["preset"])] if from_preset else None
        method = cfg["optimizer"].get("method", "pso")
        runlog = _open_out(out, stack)
        write_json(os.path.join(out, "study.json"), {"command": "calibrate", "config": cfg, "method": method,
                                                     "options": options.__dict__,
                                                     "problem": problem.describe(),
                                                     "fingerprint": problem.fingerprint(),
                                                     "store": os.path.abspath(store)})
        ev = Evaluator(problem, ex, store, workers_write=cfg["study"].get("scheduler") is None,
                       stop_after=a.stop_after)
        if not a.json:
            how = ("particle swarm (MATLAB semantics)" if method == "pso" else
                   f"bayes (batches of {options.batch_size} points, budget {options.resolved(len(space))[1]})")
            k = getattr(problem, "granules", 1)
            print(f"calibrating {', '.join(space.names)} of preset {problem.preset.name} against "
                  f"'{problem.curve.name}' ({len(problem.curve.displacement_m)} points, objective "
                  f"{problem.objective_kind}) by {how}; granule {problem.describe()['granule']['n_particles']} particles"
                  f"{f', {k} granules per point' if k > 1 else ''}; store {store}", flush=True)
        try:
            res = calibrate(ev, options, seed=seed, initial=init, callback=lambda st: prog.iteration(st, unit),
                            uncertainty=unc.get("intervals", True), check=unc.get("check", True))
        except (Interrupted, KeyboardInterrupt) as e:
            return _stopped(e, ev, store)
    paths = calibration_report(res, problem, out)
    paths["run_log"] = runlog.path
    for w in res.warnings:
        logging.getLogger(__name__).warning(w)          # into run.log
    if a.json:
        print(json.dumps(res.to_dict(), default=float))
        for w in res.warnings:
            print(f"warning: {w}", file=sys.stderr)
        return 0
    print(f"best J {res.objective:.6g} {unit}: " + ", ".join(f"{k} = {v:.6g} {space[k].unit}"
                                                              for k, v in res.best.items()))
    print(f"{res.message} (exit flag {res.exitflag}); {res.iterations} {'iterations' if res.method == 'pso' else 'rounds'}, "
          f"{res.evaluations} points, {res.spts} runs ({res.computed} computed, {res.served} from the store, "
          f"{res.failed} failed) in {res.wall_time_s:.1f} s")
    if res.best_record is not None and res.best_record.summary:
        s = res.best_record.summary
        F, u = problem.curve.peak
        Fs, us = s.get("crushing_force_N"), s.get("crushing_displacement_m")
        what = f"mean of {s['granules']} granules" if "granules" in s else "best run"
        found = (f"crushing {Fs:.3f} N at {us * 1e3:.4f} mm" if Fs is not None and us is not None
                 else "no crushing point")
        print(f"{what}: {found} (experiment {F:.3f} N at {u * 1e3:.4f} mm)")
    iv = res.intervals
    if iv is not None:
        print(f"intervals (region where the model's J ≤ {iv.threshold:.4g} {unit} = its best {iv.model_best:.4g} + "
              f"SE {iv.se:.3g} from the {iv.se_source}):")
        for p in space:
            op = f"  (reaches the {' and '.join(iv.open_at[p.name])} bound)" if iv.open_at[p.name] else ""
            print(f"  {p.name:28s} {iv.best[p.name]:.5g} in [{iv.lo[p.name]:.5g}, {iv.hi[p.name]:.5g}] {p.unit}{op}")
        if iv.checks:
            agree = sum(c["agrees"] for c in iv.checks)
            print(f"  checked by {len(iv.checks)} evaluations inside and outside: {agree} agree")
    for w in res.warnings:
        print(f"warning: {w}", file=sys.stderr)
    if not res.warnings:
        print("no warnings: the best point is inside the domain and within the noise level of J")
    print(f"results: {os.path.abspath(out)}")
    for k, v in paths.items():
        print(f"  {k:15s} {v}")
    return 0


@_logged
def cmd_sensitivity(a: StudySettings, stack) -> int:
    from ..errors import Interrupted
    from .evaluator import Evaluator
    from .report import sensitivity_report, write_json
    from .sensitivity import morris, one_at_a_time
    cfg, objs, out, store = _setup(a)
    problem, space = objs["problem"], objs["space"]
    s = cfg["sensitivity"]
    method = s.get("method", "both")
    base = space.from_preset(objs["preset"]) if s.get("base", "preset") == "preset" else s["base"]
    n_oat = 1 + 2 * len(space) if method in ("oat", "both") else 0
    n_mor = s.get("trajectories", 10) * (len(space) + 1) if method in ("morris", "both") else 0
    prog = Progress(a.json, n_oat + n_mor)
    oat = mor = None
    with _executor(cfg) as ex:                  # a scheduler that cannot be reached: nothing written
        runlog = _open_out(out, stack)
        write_json(os.path.join(out, "study.json"), {"command": "sensitivity", "config": cfg,
                                                     "problem": problem.describe(), "store": os.path.abspath(store)})
        ev = Evaluator(problem, ex, store, workers_write=cfg["study"].get("scheduler") is None,
                       stop_after=a.stop_after, progress=prog.record)
        if not a.json:
            print(f"sensitivity ({method}) of {', '.join(space.names)}, preset {problem.preset.name}: "
                  f"{n_oat + n_mor} evaluations; store {store}", flush=True)
        try:
            if n_oat:
                oat = one_at_a_time(ev, base, s.get("factor", 10.0), s.get("threshold", 0.05), clip=s.get("clip", False))
            if n_mor:
                mor = morris(ev, s.get("trajectories", 10), s.get("levels", 4), s.get("seed", 0))
        except (Interrupted, KeyboardInterrupt) as e:
            return _stopped(e, ev, store)
    if not a.json and sys.stderr.isatty():
        print(file=sys.stderr)                      # end the progress line
    paths = sensitivity_report(oat, mor, out)
    paths["run_log"] = runlog.path
    if a.json:
        print(json.dumps({"oat": None if oat is None else oat.to_dict(),
                          "morris": None if mor is None else mor.to_dict()}, default=float))
        return 0
    if oat is not None:
        print(f"one-at-a-time (×/÷{oat.factor:g}, sensitive: change ≥ {100 * oat.threshold:g} %); base: "
              f"crushing {oat.base_outputs['crushing_force_N']:.4g} N at "
              f"{oat.base_outputs['crushing_displacement_m'] * 1e3:.4g} mm")
        print(f"  {'parameter':28s} {'step':>5s} {'value':>12s} {'dF [%]':>9s} {'du [%]':>9s}")
        for r in oat.rows:
            print(f"  {r['parameter']:28s} {r['direction']:>5s} {r['value']:12.4g} "
                  f"{100 * r['crushing_force_N_change']:9.2f} {100 * r['crushing_displacement_m_change']:9.2f}"
                  f"{'  sensitive' if r['sensitive'] else ''}{'' if r['status'] == 'ok' else '  (failed)'}")
        print("  sensitive parameters: " + (", ".join(n for n, f in oat.sensitive.items() if f) or "none"))
    if mor is not None:
        print(f"Morris ({mor.trajectories} trajectories, {mor.levels} levels; μ*: output change across the search range):")
        for o, d in mor.outputs.items():
            print(f"  {o}: " + ", ".join(f"{n} {m:.4g}" for n, m in zip(mor.names, d["mu_star"])))
    print(f"results: {os.path.abspath(out)}")
    for k, v in paths.items():
        print(f"  {k:13s} {v}")
    return 0


def cmd_spt_ensemble(a: EnsembleSettings) -> int:
    """``dembpm spt --ensemble N``: N granules' SPTs through the executors and the store."""
    from ..errors import Interrupted
    from ..granules.presets import command_preset
    from ..io.lock import FolderLock
    from ..io.runlog import RunLog
    from .ensemble import (SPTMemberProblem, check_buildable, check_diameter_range, check_no_foreign_members,
                           member_folder, run_ensemble)
    from .executors import executor
    n = a.ensemble
    rng = check_diameter_range(a.diameter_range)
    out = a.out or f"results/spt_ensemble_{a.preset}_seed{a.seed}_n{n}"
    V.writable_folder(out, "--out")
    store = a.store or os.path.join(out, "evaluations.sqlite")
    runs = os.path.join(out, "runs")
    problem = SPTMemberProblem(command_preset(a.preset, a.bonded_contacts), velocity=a.velocity,
                               max_strain=a.max_strain, dt=a.dt,
                               outputs=a.outputs, threads=a.threads, overlap_guard=a.overlap_guard,
                               runs_folder=os.path.abspath(runs))
    check_buildable(problem, rng)
    check_no_foreign_members(runs, n, a.seed)
    done = [0]

    def progress(rec, ev):
        done[0] += 1
        if a.json:
            return
        s = rec.summary
        seed = int(rec.params["granule_seed"])
        d = rec.params.get("outer_diameter_m")
        what = (f"{s['crushing_force_N']:.3f} N at {s['crushing_displacement_m'] * 1e3:.4f} mm"
                if rec.status == "ok" and s.get("crushing_force_N") is not None
                else ("no crushing point" if rec.status == "ok" else f"failed: {rec.error}"))
        how = "from the store" if rec.source == "store" else f"computed in {rec.wall_time_s:.0f} s"
        print(f"  member {done[0]:3d}/{n}: seed {seed}{f', D = {d * 1e3:.3f} mm' if d else ''}: {what} ({how})",
              flush=True)
    with _sigterm_stops(), executor(workers=a.workers, scheduler=a.scheduler, backend=a.backend) as ex:
        # after the executor: an unreachable scheduler writes nothing; one ensemble per folder at a time
        with FolderLock(out), RunLog(out, keep_previous=True) as runlog:
            if not a.json:
                where = (f"Dask {a.scheduler}" if a.scheduler else
                         "this process" if a.workers == 0 else f"{a.workers or os.cpu_count()} local processes")
                print(f"SPT ensemble: {n} {a.preset} granules (seeds {a.seed}..{a.seed + n - 1}"
                      f"{f', outer diameter uniform in {rng[0] * 1e3:g}–{rng[1] * 1e3:g} mm' if rng else ''}) on {where}; "
                      f"store {store}", flush=True)
            try:
                res = run_ensemble(problem, n, a.seed, rng, ex, store, workers_write=a.scheduler is None,
                                   stop_after=a.stop_after, progress=progress)
            except (Interrupted, KeyboardInterrupt) as e:
                print(f"\nstopped: {str(e) or 'interrupted (Ctrl-C)'}; finished members are in {store} (and {runs}). Run the same "
                      "command again to continue: they are not recomputed.", file=sys.stderr)
                return 130
            paths = res.write(out)
            paths["runs"] = os.path.abspath(runs)
            paths["run_log"] = runlog.path
            runlog.write()
    summ = res.summary()
    if a.json:
        from ..io.jsontext import json_text
        print(json_text(summ))
        return 0
    print(f"{summ['ok']} of {summ['members']} members ran ({res.computed} computed, {res.served} from the store)")
    for k, st in summ["statistics"].items():
        if st["mean"] is None:
            print(f"  {k:26s} no values")
            continue
        sd = f"{st['sd']:.4g}" if st["sd"] is not None else "–"
        print(f"  {k:26s} mean {st['mean']:.4g} ± sd {sd}  (min {st['min']:.4g}, max {st['max']:.4g}; "
              f"n = {st['n']}) [{st['unit']}]")
    for w in summ["warnings"]:
        print(f"warning: {w}", file=sys.stderr)
    print(f"results: {os.path.abspath(out)} (one folder per member under runs/: "
          f"{member_folder(a.seed)} …)")
    for k, v in paths.items():
        print(f"  {k:8s} {v}")
    return 0 if summ["ok"] == summ["members"] else 1


def add_parsers(sub):
    for name, fn, hlp in (("calibrate", cmd_calibrate, "particle swarm calibration against an SPT curve"),
                          ("sensitivity", cmd_sensitivity, "one-at-a-time and Morris sensitivity of SPT results")):
        sp = sub.add_parser(name, help=hlp)
        sp.add_argument("config", help="TOML file (see dembpm.calibration.config)")
        sp.add_argument("--out", default=None, help="results folder (default: [study] out)")
        sp.add_argument("--workers", type=int, default=None, help="local processes (0: serial; default: one per core)")
        sp.add_argument("--scheduler", default=None, help="Dask scheduler address, e.g. tcp://host:8786")
        sp.add_argument("--stop-after", type=V.positive_int_arg, default=None, metavar="N",
                        help="stop after N computed evaluations (resume by running again)")
        sp.add_argument("--json", action="store_true", help="print the result as JSON")
        sp.set_defaults(func=fn)
