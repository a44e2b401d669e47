"""Command line: ``dembpm spt | mpt | run CONFIG | plot RESULT… | timestep | presets | agglomerate |
sensitivity CONFIG | calibrate CONFIG``.

Every run writes a results folder (``--out``) and prints where it is; ``--json`` prints the
summary.  Numbers carry SI units; flags say theirs."""
from __future__ import annotations

import argparse
import json
import os
import sys

from . import _validate as V
from ._validate import ParameterError, positive_int_arg
from .scenarios import defaults as D


def _cmd_presets(a) -> int:
    from .granules.presets import PRESETS, preset
    if a.action == "list" or a.name is None:
        for name, p in PRESETS.items():
            print(f"{name:10s} {p.description}")
        return 0
    print(preset(a.name).describe())
    return 0


#: seconds between two progress lines of a long granule build
PACKING_REPORT_S = 10.0


def _packing_progress(every_s: float):
    """A :func:`dembpm.granules.force_biased.reporting` callback printing a line every ``every_s``
    seconds: the packing's iterations so far and its largest overlap."""
    import time
    last = [time.monotonic()]

    def report(iterations, max_iter, overlap_m):
        now = time.monotonic()
        if now - last[0] >= every_s:
            last[0] = now
            print(f"  packing: iteration {iterations} of at most {max_iter}, largest overlap "
                  f"{overlap_m * 1e6:.3g} µm", flush=True)
    return report


def _cmd_agglomerate(a) -> int:
    import contextlib
    from .granules.agglomerate import LARGE_GRANULE, checked_size, generate
    from .granules.force_biased import reporting
    from .granules.presets import preset
    p = preset(a.preset)
    for flag, path in (("--save", a.save), ("--png", a.png)):
        if path:
            V.writable_file(path, flag)
    spheres, bonds = checked_size(p, a.diameter, a.shell)
    report = contextlib.nullcontext()
    if spheres > LARGE_GRANULE and not a.json:
        print(f"building a granule of about {spheres:.3g} spheres and {bonds:.3g} bonds: this takes minutes or more",
              flush=True)
        report = reporting(_packing_progress(PACKING_REPORT_S))
    with report:
        agg = generate(p, seed=a.seed, relax_mode=a.relax, outer_diameter=a.diameter, shell_thickness=a.shell)
    s = agg.summary()
    if a.save:
        from .granules.external import save_granule
        s["template"] = save_granule(a.save, agg, p)
    if a.png:
        from .granules.plot import cross_section_png
        s["png"] = cross_section_png(agg, a.png)
    if a.settle:
        from .scenarios.release import settle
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
    print(f"  overlap     {s['contacts']} overlapping pairs; mean {100 * s['overlap_mean_rel']:.3f} %, p90 "
          f"{100 * s['overlap_p90_rel']:.3f} %, p99 {100 * s['overlap_p99_rel']:.3f} %, max "
          f"{100 * s['overlap_max_rel']:.3f} % of the largest particle diameter")
    for k in ("template", "png"):
        if k in s:
            print(f"  {k:11s} {s[k]}")
    if "settle" in s:
        st = s["settle"]
        print(f"  released   {st['steps']} steps of {st['dt_s']:.2e} s free (no walls, no gravity): "
              f"{st['broken_bonds']} of {st['n_bonds']} bonds broke ({100 * st['broken_fraction']:.2f} %); "
              f"outer diameter {100 * st['diameter_change_rel']:+.3f} %; mean overlap "
              f"{100 * st['overlap_mean_rel']:.3f} %, max {100 * st['overlap_max_rel']:.3f} %; kinetic energy "
              f"{st['kinetic_energy_J']:.3e} J")
    return 0


def _finish(result, out, as_json, run_log=None, quiet_warnings=False) -> int:
    import os
    from .io.atomic import write_text
    from .scenarios import plots
    from .io.jsontext import json_text
    paths = result.write(out)
    if result.kind == "SPT":
        paths["plot"] = plots.spt_plot([result], os.path.join(out, "force_displacement.png"))
    else:
        paths["plot_stress"], paths["plot_bonds"] = plots.mpt_plots(
            [result], os.path.join(out, "stress_strain.png"), os.path.join(out, "bonds_overlap.png"))
    paths["config"] = write_text(os.path.join(out, "config.json"), json_text(result.config, indent=2))
    if run_log:
        paths["run_log"] = run_log
    if as_json:
        print(json_text(result.summary))
    else:
        s = result.summary
        if result.kind == "SPT":
            if s.get("crushing_force_N") is None:
                print("crushing point: none (see the warning below)")
            else:
                print(f"crushing point ({s['crushing_rule']}): {s['crushing_force_N']:.3f} N at "
                      f"{s['crushing_displacement_m'] * 1e3:.4f} mm; stiffness {_num(s.get('stiffness_N_per_m'))} "
                      f"N/m; energy {s['energy_absorbed_J']:.4g} J ({s['energy_to_crush_J']:.4g} J to the crushing point)")
                if s.get("stopped_at_crush"):
                    print(f"stopped where the crushing point was decided (--stop-at-crush), after "
                          f"{s['travel_m'] * 1e3:.4f} mm of punch travel")
        else:
            thr = (f"{s['threshold_N']:g} N" if s.get("threshold_rule") == "force" else
                   f"{s['threshold_stress_Pa'] / 1e6:.4g} MPa = {s['threshold_N']:.4g} N")
            if s.get("threshold_displacement_m") is None:
                print(f"threshold ({thr}) not reached; largest stress {s['max_stress_Pa'] / 1e6:.4g} MPa")
            else:
                print(f"threshold ({thr}) at {s['threshold_displacement_m'] * 1e3:.4f} mm; stress at 10 % / 20 % "
                      f"strain: {_num(s['stress_at_10pct_Pa'], 1e-6)} / {_num(s['stress_at_20pct_Pa'], 1e-6)} MPa "
                      f"(run ended at {100 * s['strain_reached']:.3g} % strain)")
        print(f"{s['steps']} steps of {s['dt_s']:.3e} s in {s['wall_time_s']:.1f} s; broken bonds {s['broken_bonds']}; "
              f"particles removed (left the domain) {s.get('removed_particles', 0)}")
        print(f"results: {os.path.abspath(out)}")
        for k, v in paths.items():
            print(f"  {k:13s} {v}")
    for w in ([] if quiet_warnings else result.summary.get("warnings", [])):
        print(f"dembpm: warning: {w}", file=sys.stderr)
    return 0


def _num(v, factor=1.0) -> str:
    """A summary value for a person: 'n/a' for one the run could not give (null)."""
    return "n/a" if v is None else f"{v * factor:.4g}"


def _start_showing_progress(scen, quiet: bool):
    """``scen.start()`` with the long preparation steps (building an MPT specimen, a poured bed's settling) reported on
    stderr as they go, unless ``quiet``; the bed report is printed when it is done."""
    import logging
    handler = logging.StreamHandler(sys.stderr)
    handler.setLevel(logging.INFO)
    handler.setFormatter(logging.Formatter("%(message)s"))
    loggers = [logging.getLogger(n) for n in ("dembpm.scenarios.pour", "dembpm.scenarios.mpt")]
    old_levels = [lg.level for lg in loggers]
    if not quiet:
        for lg in loggers:
            lg.addHandler(handler)
            lg.setLevel(logging.INFO)
    try:
        state = scen.start()
    finally:
        for lg, lev in zip(loggers, old_levels):
            lg.removeHandler(handler)
            lg.setLevel(lev)
    rep = state.get("specimen_report", {})
    if rep.get("placement") == "packed" and not quiet:       # the pre-compression report
        print(f"specimen: {rep['n_agglomerates']} granules, {rep['n_particles']} particles, {rep['n_bonds']} bonds in "
              f"a {rep['cylinder_diameter_m'] * 1e3:.4g} mm x {rep['height_m'] * 1e3:.4g} mm cylinder (packing "
              f"fraction {rep['packing_fraction']:.3f}); pre-compression: "
              + (f"{rep['overlapping_pairs']} granule pairs overlap, mean {100 * rep['agglomerate_overlap_mean_rel']:.2f} "
                 f"%, max {100 * rep['agglomerate_overlap_max_rel']:.2f} % of the granule diameter"
                 if rep.get("pre_compressed") else "none (no granules overlap)"), flush=True)
    bed = rep.get("poured")
    if bed and not quiet:
        print(f"poured bed ({bed['pour']}): height {bed['bed_height_m'] * 1e3:.3f} mm, packing fraction "
              f"{bed['packing_fraction']:.3f}, settled in {bed['settling_time_s'] * 1e3:.1f} ms simulated "
              f"({bed['settling_steps']} steps, {bed['settling_wall_time_s']:.0f} s wall)", flush=True)
    return state


#: flags that do not change what a run computes: a --resume may give other values for them
_NOT_SETTINGS = {"func", "_parser", "_argv", "cmd", "out", "resume", "json", "checkpoint_every", "threads", "config",
                 "debug"}


def _settings(a, extra_config) -> dict:
    """What a run computes from, as JSON values: the command's flags (less those that only say
    where or how fast it runs) and the resolved configuration of a file or study."""
    from .io.jsontext import json_text
    d = {k: v for k, v in vars(a).items() if k not in _NOT_SETTINGS}
    cfg = (extra_config or {}).get("resolved_config")
    if cfg is not None:
        cfg = json.loads(json_text(cfg))
        cfg.get("simulation", {}).pop("threads", None)
        d["resolved_config"] = cfg
    return json.loads(json_text(d))


def _execute(scen, out, a, extra_config=None) -> int:
    """Run (or resume) a scenario into ``out`` with checkpoints and a run log; Ctrl-C or SIGTERM
    stops cleanly (exit 130), an unstable run keeps what it computed (exit 1)."""
    import os
    from .engine.simulation import SimulationError
    from .errors import Interrupted
    from .io.lock import FolderLock
    from .io.runlog import RunLog
    from .scenarios.runner import execute, load_checkpoint
    V.writable_folder(out, "--out")
    ckpt = os.path.join(out, "checkpoint.npz")
    settings = _settings(a, extra_config)
    resuming = bool(getattr(a, "resume", None))
    if resuming:                                  # checked before anything is written
        state = load_checkpoint(ckpt, settings, check_settings=True)
        scen = state["scenario"]
    with FolderLock(out), RunLog(out, keep_previous=resuming) as runlog:   # one run per folder
        if not resuming:
            state = _start_showing_progress(scen, quiet=a.json)   # built before anything is written
        os.makedirs(out, exist_ok=True)
        sim = state["sim"]
        if resuming:
            print(f"resuming {ckpt} at step {sim.step} of {state['steps']}")
        if not a.json:
            how = (f"from the advisor: {sim.advice}" if getattr(scen, "dt", None) is None else "given")
            print(f"time step {sim.dt:.4e} s ({how}); {state['steps']} steps; {sim.n_particles} particles, "
                  f"{sim.n_bonds} bonds", flush=True)

        def written():
            r = scen.result(state)
            if extra_config:
                r.config.update(extra_config)
            return r
        try:
            execute(state, progress=not a.json, checkpoint=ckpt, checkpoint_every=a.checkpoint_every,
                    after_chunk=runlog.write, settings=settings)
        except Interrupted:
            written().write(out)
            print(f"\nstopped at step {state['sim'].step} of {state['steps']}: results so far and checkpoint in "
                  f"{os.path.abspath(out)}; continue with the same command and --resume (--out {out})", file=sys.stderr)
            return 130
        except SimulationError as e:
            r = written()
            r.summary["status"] = "unstable"
            r.summary["diagnostic"] = str(e)
            r.summary.setdefault("warnings", []).append(f"the run went unstable: {e}")
            hint = ""
            if e.step == 0 and getattr(scen, "n_agglomerates", None) is not None:
                hint = (" — at the first step: the specimen is over-filled (granules interpenetrate); use fewer "
                        "granules or a taller/wider cylinder")
            elif e.step > 0 and "overlap" in str(e.cause):
                hint = (" — if a smaller --dt stops at the same pair and time, the contact itself is that deep "
                        "(soft or over-loaded spheres): --on-overlap continue lets the run go on as MUSEN's "
                        "would (the largest overlap reported, spheres pushed through a wall removed)")
            elif e.step > 0:
                hint = " — try a smaller --dt (the advisor's step is the default)"
            _finish(r, out, a.json, runlog.path, quiet_warnings=True)
            print(f"dembpm: error: {e}{hint}; everything computed so far is in "
                  f"{os.path.abspath(out)}", file=sys.stderr)
            return 1
        except OSError as e:                 # a checkpoint that could not be written (a full disk)
            return _not_written(e, out, ckpt, f"at step {state['sim'].step} of {state['steps']}")
        r = written()
        r.summary["status"] = "finished"
        try:
            return _finish(r, out, a.json, runlog.path)
        except OSError as e:                 # the results that could not be written (a full disk)
            return _not_written(e, out, ckpt, "the run finished; its results were being written")


def _not_written(e: OSError, out: str, ckpt: str, when: str) -> int:
    """The one line for an output that could not be written (a full disk): the file, the reason,
    when, and the way on (the last checkpoint, whole by the atomic writes, is kept)."""
    where = V.shown(e.filename) if getattr(e, "filename", None) else os.path.abspath(out)
    kept = (f"; the last checkpoint is kept: free some space, then run the same command with --resume "
            f"(--out {out})" if os.path.isfile(ckpt) else "; nothing was kept")
    print(f"dembpm: error: cannot write {where}: {e.strerror or e} ({when}){kept}", file=sys.stderr)
    return 1


def _dt(text):
    """--dt: a number [s] or 'advised' (None: the advisor's step)."""
    if text == "advised":
        return None
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--dt {text!r} must be a time step in s or 'advised'") from None


def _common_sim(sp):
    sp.add_argument("--preset", default=D.PRESET, help=f"HF-A, HF-B, LF or uncoated (default {D.PRESET})")
    sp.add_argument("--seed", type=int, default=D.SEED, help=f"seed of the granule and every draw (default {D.SEED})")
    sp.add_argument("--dt", type=_dt, default=None, help="time step [s] or 'advised' (default: the advisor's)")
    sp.add_argument("--threads", type=int, default=D.THREADS, help=f"worker threads (default {D.THREADS})")
    sp.add_argument("--backend", choices=("cpu", "cuda"), default=D.BACKEND,
                    help=f"engine backend: cpu, or cuda for an NVIDIA GPU (default {D.BACKEND})")
    sp.add_argument("--outputs", type=int, default=D.OUTPUTS, help=f"recorded points (default {D.OUTPUTS})")
    sp.add_argument("--snapshots", type=int, default=D.SNAPSHOTS,
                    help=f"particle/bond snapshots (HDF5, ParaView; default {D.SNAPSHOTS})")
    sp.add_argument("--overlap-guard", type=float, default=D.OVERLAP_GUARD, metavar="F",
                    help="stop as unstable when a contact overlap exceeds F x the smaller radius, 0 < F <= 1 "
                         f"(default {D.OVERLAP_GUARD:g})")
    sp.add_argument("--on-overlap", choices=D.OVERLAP_POLICIES, default=None,
                    help="what an overlap beyond the guard does: stop (the run ends as unstable) or continue (as "
                         "MUSEN: the largest overlap is reported, a sphere pushed through a wall is removed and "
                         "counted; NaN or energy growth still stop the run) (default: spt "
                         f"{D.SPT_OVERLAP_POLICY}, mpt {D.MPT_OVERLAP_POLICY})")
    sp.add_argument("--bonded-contacts", type=_on_off, default=None, metavar="on|off",
                    help="contacts between spheres joined by a bond (default: the preset's, on as in MUSEN and "
                         "the study; off: a bonded pair interacts through its bond alone)")
    sp.add_argument("--out", default=None, help="results folder")
    sp.add_argument("--json", action="store_true", help="print the summary as JSON")
    _resume_args(sp)


def _on_off(text: str) -> bool:
    if text not in ("on", "off"):
        raise argparse.ArgumentTypeError(f"{text!r}: give on or off")
    return text == "on"


def preset_of(a):
    """The preset named by ``--preset`` with the settings the command line changes in it."""
    from .granules.presets import command_preset
    return command_preset(a.preset, a.bonded_contacts)


def _resume_args(sp):
    sp.add_argument("--checkpoint-every", type=positive_int_arg, default=D.CHECKPOINT_EVERY, metavar="OUTPUTS",
                    help=f"write a checkpoint every OUTPUTS outputs (default {D.CHECKPOINT_EVERY})")
    sp.add_argument("--resume", action="store_true", help="continue the run checkpointed in --out DIR")


def _cmd_spt(a) -> int:
    from .scenarios import SPT
    if a.ensemble is not None:
        from .calibration.cli import EnsembleSettings, cmd_spt_ensemble, settings_from
        if a.granule:
            raise ParameterError("--ensemble draws its own granules (seeds): it cannot take --granule")
        if a.stop_at_crush:
            raise ParameterError("--stop-at-crush with --ensemble: an ensemble runs each member to --max-strain "
                                 "(its band and statistics need the whole curves)")
        if a.on_overlap not in (None, D.SPT_OVERLAP_POLICY):
            raise ParameterError(f"--on-overlap {a.on_overlap} with --ensemble: an ensemble's members stop on the "
                                 f"overlap guard ({D.SPT_OVERLAP_POLICY}), as calibration SPTs do")
        return cmd_spt_ensemble(settings_from(EnsembleSettings, a))
    for flag, v in (("--diameter-range", a.diameter_range), ("--workers", a.workers), ("--scheduler", a.scheduler),
                    ("--store", a.store), ("--stop-after", a.stop_after)):
        if v is not None:
            raise ParameterError(f"{flag} is an --ensemble option: give --ensemble N too")
    granule, extra, plates, p, velocity = None, None, None, preset_of(a), a.velocity
    if (a.scene_plates or a.scene_materials) and not a.granule:
        raise ParameterError(f"--scene-{'plates' if a.scene_plates else 'materials'} needs --granule SCENE.txt "
                             "(a MUSEN text scene)")
    if a.granule:
        from .granules.external import load_external
        ext = load_external(a.granule, p, plates="scene" if a.scene_plates else "preset",
                            materials="scene" if a.scene_materials else "preset")
        granule, p = ext.granule, ext.preset
        extra = {"granule_file": os.path.abspath(a.granule), "granule_particles": len(granule),
                 "granule_bonds": granule.n_bonds}
        if ext.plates is not None:
            if "velocity" in _given_flags(a):
                raise ParameterError("--velocity with --scene-plates: the punch moves as the scene says "
                                     f"({ext.plates.punch_speed:g} m/s); give one of them")
            plates, velocity = (ext.plates.base_z, ext.plates.punch_z), ext.plates.punch_speed
            extra["plates"] = {"source": "scene", "base": ext.plates.base_name, "punch": ext.plates.punch_name,
                               "base_z_m": plates[0], "punch_z_m": plates[1], "punch_speed_m_per_s": velocity}
        if a.scene_materials:
            extra["materials"] = {"source": "scene", "applied": ext.changes, "notes": ext.notes}
        if not a.json:
            if ext.plates is not None:
                print(f"plates from the scene: {ext.plates.base_name} at {plates[0] * 1e3:.5g} mm, "
                      f"{ext.plates.punch_name} at {plates[1] * 1e3:.5g} mm moving down at {velocity:g} m/s "
                      "(heights from the spheres' centroid)")
            for n in ext.notes:
                print(f"materials from the scene: {n}")
    scen = SPT(p, seed=a.seed, velocity=velocity, max_strain=a.max_strain, dt=a.dt, threads=a.threads, backend=a.backend,
               outputs=a.outputs, snapshots=a.snapshots, overlap_guard=a.overlap_guard, granule=granule,
               plates=plates, stop_at_crush=a.stop_at_crush, overlap_policy=a.on_overlap or D.SPT_OVERLAP_POLICY)
    return _execute(scen, a.out or f"results/spt_{a.preset}_seed{a.seed}", a, extra)


#: ``dembpm mpt`` flag -> ([section], key) of the configuration file, for --study overrides
_MPT_KEYS = {"preset": ("preset", "name"), "seed": ("simulation", "seed"), "dt": ("simulation", "dt_s"),
             "threads": ("simulation", "threads"), "backend": ("simulation", "backend"),
             "outputs": ("simulation", "outputs"),
             "snapshots": ("simulation", "snapshots"), "overlap_guard": ("simulation", "overlap_guard"),
             "on_overlap": ("simulation", "overlap_policy"), "agglomerates": ("mpt", "n_agglomerates"),
             "target_mass": ("mpt", "target_mass_kg"), "cylinder_diameter": ("mpt", "cylinder_diameter_m"),
             "height": ("mpt", "height_m"), "velocity": ("mpt", "velocity_m_per_s"),
             "displacement": ("mpt", "displacement_m"), "threshold": ("mpt", "threshold_N"),
             "threshold_stress": ("mpt", "threshold_stress_Pa"), "bed": ("mpt", "bed"),
             "settled_fraction": ("mpt", "settled_fraction"), "pour": ("mpt", "pour"), "granule": ("granule", "file"),
             "bonded_contacts": ("simulation", "contacts_between_bonded")}
#: settings that replace one another: giving the first drops the others from a study's file
_REPLACES = {"agglomerates": ("target_mass_kg",), "target_mass": ("n_agglomerates",),
             "threshold": ("threshold_stress_Pa",), "threshold_stress": ("threshold_N",)}


def _given_flags(a) -> set:
    """The destinations of the flags the user typed on this subcommand (not their defaults)."""
    import argparse
    sp, argv = a._parser, a._argv
    saved = [(act, act.default) for act in sp._actions]
    for act, _ in saved:
        act.default = argparse.SUPPRESS
    try:
        ns, _ = sp.parse_known_args(argv[argv.index(a.cmd) + 1:])
    finally:
        for act, d in saved:
            act.default = d
    return set(vars(ns))


def _study_config(a) -> dict:
    """A study variant's configuration with the flags the user typed applied on top, and --scale."""
    from .scenarios import study
    raw = study.raw(a.study)
    given = _given_flags(a)
    for dest, (section, key) in _MPT_KEYS.items():
        if dest in given:
            table = raw.setdefault(section, {})
            for other in _REPLACES.get(dest, ()):
                table.pop(other, None)
            v = getattr(a, dest)
            table[key] = "advised" if (dest == "dt" and v is None) else v
    if a.scale is not None:
        raw.setdefault("study", {})["scale"] = a.scale
    return raw


def _cmd_mpt(a) -> int:
    from .scenarios import MPT
    if a.study == "list":
        from .scenarios import study
        for name in study.names():
            print(f"{name:14s} {study.raw(name)['study']['title']}")
            print("    " + study.header(name).replace("\n", "\n    "))
        return 0
    if a.study or a.scale is not None:
        from .scenarios.config import resolve, scenario_from
        if a.study:
            raw = _study_config(a)
        else:                                   # --scale on the flags' own specimen
            raw = {"scenario": {"kind": "mpt"}, "study": {"scale": a.scale}}
            for dest, (section, key) in _MPT_KEYS.items():
                v = getattr(a, dest)
                if v is not None:
                    raw.setdefault(section, {})[key] = v
        cfg = resolve(raw)
        scen = scenario_from(cfg)
        name = a.study or "flags"
        out = a.out or raw.get("scenario", {}).get("out") or f"results/mpt_{name}"
        if cfg.get("study", {}).get("scale") is not None and not a.out:
            out += f"_scale{cfg['study']['scale']:g}"
        return _execute(scen, out, a, {"resolved_config": cfg})
    granule, p = None, preset_of(a)
    if a.granule:
        from .granules.external import load_granule
        granule = load_granule(a.granule, p)
    scen = MPT(p, n_agglomerates=a.agglomerates, target_mass=a.target_mass,
               cylinder_diameter=a.cylinder_diameter, height=a.height, velocity=a.velocity,
               displacement=a.displacement, threshold=a.threshold, threshold_stress=a.threshold_stress, seed=a.seed,
               dt=a.dt, threads=a.threads, backend=a.backend, outputs=a.outputs, snapshots=a.snapshots, bed=a.bed, settled_fraction=a.settled_fraction, pour=a.pour,
               overlap_guard=a.overlap_guard, granule=granule, overlap_policy=a.on_overlap or D.MPT_OVERLAP_POLICY)
    extra = {"granule_file": os.path.abspath(a.granule)} if a.granule else None
    return _execute(scen, a.out or f"results/mpt_{a.preset}_seed{a.seed}", a, extra)


def _cmd_run(a) -> int:
    from .scenarios.config import load, scenario_from
    cfg = load(a.config)                          # validated before any work
    scen = scenario_from(cfg)
    return _execute(scen, a.out or cfg["scenario"].get("out") or "results/run", a, {"resolved_config": cfg})


def _cmd_timestep(a) -> int:
    from .granules.agglomerate import generate
    from .granules.presets import preset
    from .scenarios.setup import simulation
    p = preset(a.preset)
    sim = simulation(generate(p, seed=a.seed), p)
    adv = sim.advice
    if a.json:
        print(json.dumps({"rayleigh_s": adv.rayleigh_s, "bond_s": adv.bond_s, "advised_s": adv.advised_s,
                          "contact_s": dict(adv.contact_s)}))
    else:
        contacts = ", ".join(f"{name} contacts {t:.4e} s" for name, t in adv.contact_s)
        print(f"{a.preset}: {contacts}, bond {adv.bond_s:.4e} s -> advised dt "
              f"{adv.advised_s:.4e} s (0.1 x min; mass scaling {p.mass_scaling:g})")
    return 0


def _cmd_plot(a) -> int:
    import os
    from .scenarios import Result, plots
    rs = [Result.read(f) for f in a.results]
    V.writable_file((a.out or "mpt") + ("" if all(r.kind == "SPT" for r in rs) else "_stress_strain.png"), "--out")
    labels = [os.path.basename(os.path.normpath(f)) for f in a.results]
    if all(r.kind == "SPT" for r in rs):
        print(plots.spt_plot(rs, a.out or "force_displacement.png", labels))
    elif all(r.kind == "MPT" for r in rs):
        base = a.out or "mpt"
        for p in plots.mpt_plots(rs, base + "_stress_strain.png", base + "_bonds_overlap.png", labels):
            print(p)
    else:
        raise ParameterError("plot: results must all be SPT or all MPT")
    return 0


class _Parser(argparse.ArgumentParser):
    """argparse with a one-line error: what is wrong and where the help is (exit code 2)."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _negative_numbers(argv: list) -> list:
    """``--flag -1e-7`` as ``--flag=-1e-7``: argparse takes a value in scientific notation that
    starts with '-' for an option, so such a value would be refused or misread."""
    import re
    out, k = [], 0
    while k < len(argv):
        tok = argv[k]
        if (tok.startswith("--") and "=" not in tok and k + 1 < len(argv)
                and re.fullmatch(r"-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?|-inf|-nan", argv[k + 1])):
            out.append(f"{tok}={argv[k + 1]}")
            k += 2
            continue
        out.append(tok)
        k += 1
    return out


def main(argv=None) -> int:
    ap = _Parser(prog="dembpm", description="DEM-BPM simulator for bonded-sphere agglomerates")
    sub = ap.add_subparsers(dest="cmd", required=True)
    sp = sub.add_parser("presets", help="list the parameter sets or show one")
    sp.add_argument("action", nargs="?", choices=["list", "show"], default="list")
    sp.add_argument("name", nargs="?")
    sp.set_defaults(func=_cmd_presets)
    sa = sub.add_parser("agglomerate", help="build one granule and print its summary")
    sa.add_argument("--preset", required=True, help="HF-A, HF-B, LF or uncoated")
    sa.add_argument("--seed", type=int, default=D.SEED)
    sa.add_argument("--relax", choices=["force-biased", "free", "confined"], default=None,
                    help="packing (default: the preset's, force-biased as the study: bonds on the packing as "
                         "generated); free: relaxed free, bonds at rest; confined: deep residual overlaps")
    sa.add_argument("--diameter", type=float, default=None, help="outer diameter [m]")
    sa.add_argument("--shell", type=float, default=None, help="coating shell thickness [m] (HF)")
    sa.add_argument("--save", default=None, help="write the granule: a dembpm template (.npz), a LAMMPS bpm/sphere "
                                                 "data file (.data) or, with any other suffix, a MUSEN text scene "
                                                 "(spheres, bonds, compounds, interactions)")
    sa.add_argument("--png", default=None, help="write a cross-section picture (PNG)")
    sa.add_argument("--settle", type=int, nargs="?", const=20000, default=0, metavar="STEPS",
                    help="release check: run the granule free for STEPS steps (default 20000) and report")
    sa.add_argument("--dt", type=float, default=None, help="time step for --settle [s] (default: the advisor's)")
    sa.add_argument("--json", action="store_true", help="print the summary as JSON")
    sa.set_defaults(func=_cmd_agglomerate)
    ss = sub.add_parser("spt", help="single-particle compression test")
    _common_sim(ss)
    ss.add_argument("--velocity", type=float, default=D.SPT_VELOCITY,
                    help=f"punch velocity [m/s] (default {D.SPT_VELOCITY:g})")
    ss.add_argument("--max-strain", type=float, default=D.SPT_MAX_STRAIN,
                    help=f"punch travel / granule height [-] (default {D.SPT_MAX_STRAIN:g})")
    ss.add_argument("--stop-at-crush", action="store_true",
                    help="end the run where its crushing point is decided (theory.md (46), (46a))")
    ss.add_argument("--granule", default=None, metavar="FILE",
                    help="compress this granule instead of the preset's: a dembpm .npz template (agglomerate --save), "
                         "a LAMMPS bpm/sphere .data file or a MUSEN text scene (its spheres and solid bonds, L0 and diameters from the file; "
                         "materials and laws from --preset)")
    ss.add_argument("--scene-plates", action="store_true",
                    help="with a MUSEN scene: use its two plane geometries as base and punch where they are, the "
                         "punch moving as the scene says (instead of plates on the granule's extremes at --velocity)")
    ss.add_argument("--scene-materials", action="store_true",
                    help="with a MUSEN scene: apply its compounds and interactions (E, ν, density, bond yield "
                         "and strengths, restitution, friction) to --preset; the bond law, breakage strains and "
                         "mass scaling stay the preset's")
    en = ss.add_argument_group("ensembles (N granules of --preset, seeds --seed … --seed+N-1; run again to resume)")
    en.add_argument("--ensemble", type=positive_int_arg, default=None, metavar="N",
                    help="run the SPTs of N random granules in parallel and summarise their spread "
                         "(mean, sd, min, max; band plot); members write no snapshots")
    en.add_argument("--diameter-range", type=float, nargs=2, default=None, metavar=("LO", "HI"),
                    help="draw each member's outer diameter uniformly in [LO, HI] m (the study's fraction: "
                         "2.0e-3 2.5e-3)")
    en.add_argument("--workers", type=int, default=None, metavar="K",
                    help="local processes (default: one per core; 0: in this process)")
    en.add_argument("--scheduler", default=None, metavar="ADDR", help="a Dask scheduler, e.g. tcp://host:8786")
    en.add_argument("--store", default=None, metavar="FILE",
                    help="evaluation store (SQLite; default: OUT/evaluations.sqlite)")
    en.add_argument("--stop-after", type=positive_int_arg, default=None, metavar="N",
                    help="stop after N computed members (resume by running again)")
    ss.set_defaults(func=_cmd_spt, _parser=ss)
    sm = sub.add_parser("mpt", help="multi-particle compression test")
    _common_sim(sm)
    sm.add_argument("--agglomerates", type=int, default=None, help="number of granules (default: from --target-mass)")
    sm.add_argument("--target-mass", type=float, default=None,
                    help=f"specimen mass [kg] (default {D.MPT_TARGET_MASS:g} without --agglomerates)")
    sm.add_argument("--cylinder-diameter", type=float, default=D.MPT_CYLINDER_DIAMETER,
                    help=f"inner diameter [m] (default {D.MPT_CYLINDER_DIAMETER:g})")
    sm.add_argument("--height", type=float, default=D.MPT_HEIGHT,
                    help=f"cylinder fill height [m] (default {D.MPT_HEIGHT:g})")
    sm.add_argument("--velocity", type=float, default=D.MPT_VELOCITY,
                    help=f"punch velocity [m/s] (default {D.MPT_VELOCITY:g})")
    sm.add_argument("--displacement", type=float, default=D.MPT_DISPLACEMENT,
                    help=f"punch travel [m] (default {D.MPT_DISPLACEMENT:g})")
    th = sm.add_mutually_exclusive_group()
    th.add_argument("--threshold-stress", type=float, default=None, metavar="PA",
                    help="strain is counted from this punch stress [Pa] (default "
                         f"{D.MPT_THRESHOLD_STRESS:.6g} Pa: the study's {D.MPT_STUDY_THRESHOLD_N:g} N on its "
                         f"{D.MPT_CYLINDER_DIAMETER * 1e3:g} mm cylinder, the same on any cylinder)")
    th.add_argument("--threshold", type=float, default=None, metavar="N",
                    help="strain is counted from this punch force [N] instead (the study's rule only on its "
                         "50 mm cylinder)")
    sm.add_argument("--bed", choices=["packed", "poured"], default=D.MPT_BED,
                    help=f"packed in the cylinder, or poured: settled under gravity first (default {D.MPT_BED})")
    sm.add_argument("--settled-fraction", type=float, default=D.MPT_SETTLED_FRACTION,
                    help="poured bed: settled when the kinetic energy is below this fraction of the potential "
                         f"energy released [-] (default {D.MPT_SETTLED_FRACTION:g})")
    sm.add_argument("--pour", choices=["spheres", "granules"], default=D.MPT_POUR,
                    help="poured bed: each granule falls as one sphere first, then the bonded granules settle "
                         f"where those came to rest (spheres), or the bonded granules fall (default {D.MPT_POUR})")
    sm.add_argument("--granule", default=None, metavar="FILE",
                    help="fill the cylinder with copies of this granule: a MUSEN text scene, a LAMMPS bpm/sphere "
                         ".data file or a dembpm .npz template (materials and laws from --preset)")
    sm.add_argument("--study", default=None, metavar="NAME",
                    help="run one of the study's MPT variants (examples/mpt_study/NAME.toml; 'list' shows them "
                         "with their size, memory and wall-time estimates); flags you give replace its values")
    sm.add_argument("--scale", type=float, default=None, metavar="F",
                    help="scaled-down specimen, 0 < F <= 1: granule count x F, cylinder diameter x sqrt(F), same "
                         "height and stress (theory.md (48b))")
    sm.set_defaults(func=_cmd_mpt, _parser=sm)
    sr = sub.add_parser("run", help="run a TOML configuration file")
    sr.add_argument("config")
    sr.add_argument("--out", default=None)
    sr.add_argument("--json", action="store_true")
    _resume_args(sr)
    sr.set_defaults(func=_cmd_run)
    st = sub.add_parser("timestep", help="the time-step advisor for a preset")
    st.add_argument("--preset", default=D.PRESET)
    st.add_argument("--seed", type=int, default=D.SEED)
    st.add_argument("--json", action="store_true")
    st.set_defaults(func=_cmd_timestep)
    sq = sub.add_parser("plot", help="plot one or several results folders (overlaid)")
    sq.add_argument("results", nargs="+")
    sq.add_argument("--out", default=None, help="PNG path (SPT) or path prefix (MPT)")
    sq.set_defaults(func=_cmd_plot)
    from .calibration.cli import add_parsers
    add_parsers(sub)
    sx = sub.add_parser("reproduce", help="the study reproduced: its tables and figures beside the paper's "
                                          "(DIR/report.md); run again to go on after a stop")
    sx.add_argument("--out", required=True, metavar="DIR", help="folder of the reproduction (runs, figures, report.md)")
    size = sx.add_mutually_exclusive_group()
    size.add_argument("--quick", dest="profile", action="store_const", const="quick",
                      help="scaled to a few hours on a 2-core machine; the report says what was scaled or left out "
                           "(default)")
    size.add_argument("--full", dest="profile", action="store_const", const="full",
                      help="the study's sizes (weeks on a CPU: meant for a GPU or a cluster)")
    sx.add_argument("--only", nargs="+", default=(), metavar="ITEM", help="run only these items (table1, fig6, table4, "
                                                                            "fig7, fig8, mpt, cost)")
    sx.add_argument("--dry-run", action="store_true", help="print each item's runs, sizes and estimated cost; run "
                                                            "nothing")
    sx.add_argument("--threads", type=V.positive_int_arg, default=D.THREADS, help="threads per run (default 1)")
    sx.add_argument("--workers", type=V.positive_int_arg, default=1,
                    help="processes for an item's independent runs (the SPTs of Fig. 6 and of the "
                         "Tables 4/5 calibrations; default 1: in this process)")
    sx.set_defaults(func=_cmd_reproduce, profile="quick")
    ap.add_argument("--debug", action="store_true", help="show the Python traceback of a failure")
    for p in sub.choices.values():           # --debug before or after the subcommand alike
        p.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                       help="show the Python traceback of a failure")
    argv = _negative_numbers(sys.argv[1:] if argv is None else list(argv))
    a = ap.parse_args(argv)
    a._argv = argv
    import signal
    import warnings
    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        # started with Ctrl-C ignored (in the background of a script): a SIGINT sent to it stops it
        # anyway, as it does once a run's or evaluator's stop handler is in place (dembpm._signals)
        signal.signal(signal.SIGINT, signal.default_int_handler)
    shown = warnings.showwarning
    if not a.debug:                          # a warning is one line, as an error is (--debug: Python's form)
        warnings.showwarning = _warning_line
    try:
        with _InterruptsFromDestructors():
            return a.func(a)
    except ParameterError as e:
        if a.debug:
            raise
        print(f"dembpm: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("dembpm: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:                  # output piped into e.g. `head`, which stopped reading
        import os
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except Exception as e:                   # a run that failed: one line, exit 1 (--debug: the traceback)
        if a.debug:
            raise
        from .engine.simulation import SimulationError
        if isinstance(e, SimulationError):
            print(f"dembpm: error: {e} (while preparing the run; nothing was computed to keep)", file=sys.stderr)
        elif isinstance(e, OSError):
            where = f" {V.shown(e.filename)}" if getattr(e, "filename", None) else ""
            print(f"dembpm: error: cannot write or read{where}: {e.strerror or e}", file=sys.stderr)
        else:
            print(f"dembpm: error: {type(e).__name__}: {e} (an internal error: please report it with the "
                  "output of --debug)", file=sys.stderr)
        return 1
    finally:
        warnings.showwarning = shown


def _cmd_reproduce(a) -> int:
    from . import reproduction as R
    from .errors import Interrupted
    from .io.lock import FolderLock
    text = R.plan_text(a.profile, a.only)                 # bad --only names refused here, before any work
    if a.dry_run:
        print(text)
        return 0
    V.writable_folder(a.out, "--out")
    with FolderLock(a.out):
        try:
            path = R.reproduce(a.out, a.profile, a.only, threads=a.threads, workers=a.workers, log=lambda m: print(m, flush=True))
        except Interrupted:
            print(f"\nstopped: what finished is kept in {os.path.abspath(a.out)}; run the same command again to go "
                  "on", file=sys.stderr)
            return 130
    print(f"report: {path}")
    return 0


class _InterruptsFromDestructors:
    """While a command runs: a Ctrl-C that Python delivers inside an object's destructor (during
    a first compile, llvmlite's objects are freed all the time) is not printed as "Exception
    ignored in ..." and lost — it is delivered again to the main thread a moment later
    (``_thread.interrupt_main`` from a timer thread: called from the hook itself, it would land
    in the hook), where it stops the command with its one line."""

    def __enter__(self):
        self._hook = sys.unraisablehook
        self._timer = None
        sys.unraisablehook = self._unraisable
        return self

    def __exit__(self, exc_type, exc, tb):
        sys.unraisablehook = self._hook
        if self._timer is not None and self._timer.is_alive():  # the command ended first: it was interrupted
            self._timer.cancel()
            if exc_type is None:
                raise KeyboardInterrupt
        return False

    def _unraisable(self, unraisable) -> None:
        if unraisable.exc_type is not None and issubclass(unraisable.exc_type, KeyboardInterrupt):
            import _thread
            import threading
            self._timer = threading.Timer(0.01, _thread.interrupt_main)
            self._timer.start()
            return
        self._hook(unraisable)


def _warning_line(message, category, filename, lineno, file=None, line=None) -> None:
    """A Python warning as the CLI shows it: ``dembpm: warning: …`` on one line of stderr."""
    text = " ".join(str(message).split())
    print(f"dembpm: warning: {text}", file=file or sys.stderr)


if __name__ == "__main__":
    sys.exit(main())
