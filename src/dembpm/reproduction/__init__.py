"""The study reproduced in one command (``dembpm reproduce``): its items
(:mod:`dembpm.reproduction.items`, named after the paper's tables and figures) run at the sizes
of a profile — ``quick`` (scaled to a few hours on a 2-core machine, saying what it scaled or
left out), ``full`` (the study's sizes) — resumably, and ``DIR/report.md`` sets each of our
numbers beside the paper's (:mod:`dembpm.reproduction.paper`)."""
from __future__ import annotations

import json
import os
import platform
import time

from .._validate import ParameterError
from ..provenance import code_digest
from . import items as I
from .items import ITEMS, PROFILES, Context

__all__ = ["plan", "reproduce", "ITEMS", "PROFILES"]


def provenance() -> dict:
    """The version, code digest and (in a git checkout) commit that this reproduction ran."""
    import subprocess

    import dembpm
    commit = None
    try:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, timeout=10,
                                cwd=os.path.dirname(os.path.abspath(dembpm.__file__))).stdout.strip() or None
    except (OSError, subprocess.SubprocessError):
        pass
    return {"version": dembpm.__version__, "code_digest": code_digest(), "git_commit": commit}


def cpu_name() -> str:
    """The CPU model as the system names it (Linux /proc/cpuinfo), else the platform's word."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            for line in fh:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _items(only) -> list:
    if not only:
        return list(ITEMS)
    bad = [n for n in only if n not in ITEMS]
    if bad:
        raise ParameterError(f"--only {' '.join(bad)}: no such item; the items are {', '.join(ITEMS)}")
    return [n for n in ITEMS if n in only]


def _profile(name: str):
    if name not in PROFILES:
        raise ParameterError(f"profile {name!r}: must be one of {', '.join(PROFILES)}")
    return PROFILES[name]


def plan(profile: str = "quick", only=()) -> list:
    """Each item's runs with their sizes and estimated cost [s] on the project's reference
    machine (2-core Zen 3, one thread): [(item, title, [task, ...]), ...]."""
    p = _profile(profile)
    return [(n, ITEMS[n].title, ITEMS[n].tasks(p)) for n in _items(only)]


def plan_text(profile: str = "quick", only=()) -> str:
    lines, total = [], 0.0
    for name, title, tasks in plan(profile, only):
        lines.append(f"{name}: {title}")
        for t in tasks:
            steps = f", {t['steps']:.3g} steps" if "steps" in t else ""
            lines.append(f"    {t['run']}: {t['spheres']} spheres{steps}, ~{t['seconds'] / 60:.1f} min")
            total += t["seconds"]
    p = _profile(profile)
    lines.append(f"total ~{total / 3600:.2f} h on one core of the reference machine (2-core Zen 3; "
                 f"{I.US_PER_SPHERE_STEP['spt']:g} / {I.US_PER_SPHERE_STEP['mpt']:g} us per sphere-step in an SPT / MPT); "
                 f"~{total / I.TWO_CORE_SPEEDUP / 3600:.2f} h on its 2 cores with --workers 2 --threads 2")
    for w in p.left_out:
        lines.append(f"scaled or left out ({profile}): {w}")
    return "\n".join(lines)


def reproduce(out: str, profile: str = "quick", only=(), threads: int = 1, workers: int = 1, log=print) -> str:
    """Run the items (all, or ``only``) at ``profile``'s sizes into ``out``; items that finished
    there before are read back (``out/items/NAME.json``), runs that were interrupted resume.
    ``threads`` per run; ``workers``: processes for an item's independent runs (Fig. 6's SPTs).
    Writes ``out/report.md`` (with the figures in ``out/figures``) and returns its path."""
    p = _profile(profile)
    names = _items(only)
    ctx = Context(out=out, profile=p, threads=threads, workers=workers)
    os.makedirs(ctx.folder("items"), exist_ok=True)
    meta_path = os.path.join(out, "reproduction.json")
    if os.path.exists(meta_path):
        with open(meta_path, encoding="utf-8") as fh:
            was = json.load(fh).get("profile")
        if was != p.name:
            raise ParameterError(f"--out {out} holds a {was} reproduction: give --{was} to go on with it, or a new --out")
    I.save_json(meta_path, {"profile": p.name, "provenance": provenance()})
    done = {}
    for name in ITEMS:                                  # what earlier runs finished, for the report
        path = os.path.join(out, "items", f"{name}.json")
        if os.path.exists(path):
            with open(path, encoding="utf-8") as fh:
                done[name] = json.load(fh)
    for name in names:
        if name in done:
            log(f"{name}: done before, read back")
            continue
        log(f"{name}: {ITEMS[name].title} ...")
        t0 = time.perf_counter()
        res = ITEMS[name].run(ctx)
        done[name] = {"result": res, "wall_s": time.perf_counter() - t0, "profile": p.name, "provenance": provenance()}
        I.save_json(os.path.join(out, "items", f"{name}.json"), done[name])
        log(f"{name}: finished in {done[name]['wall_s']:.0f} s")
        write_report(ctx, done)                         # after each item: a stop keeps the report so far
    return write_report(ctx, done)


def write_report(ctx: Context, done: dict) -> str:
    p = ctx.profile
    prov = provenance()
    lines = [f"# The study reproduced: {p.name} profile", "",
             f"dembpm {prov['version']} (commit {prov['git_commit'] or 'unknown'}, code {prov['code_digest']}), {cpu_name()}, "
             f"{os.cpu_count()} CPUs, {ctx.threads} thread(s) per run.  Each number stands beside the paper's where "
             "the paper gives one; where it gives only a figure or a sentence, the sentence is quoted and answered.",
             ""]
    if p.left_out:
        lines += ["**Scaled or left out in this profile:**", ""] + [f"- {w}" for w in p.left_out] + [""]
    for name, item in ITEMS.items():
        lines.append(f"## {item.title}")
        lines.append("")
        if name not in done:
            lines.append("Not run (give it in --only, or run without --only).")
        else:
            made = done[name].get("provenance")
            if not made:
                lines += ["*Made by an earlier run, before the items recorded their commit.*", ""]
            elif (made.get("git_commit"), made.get("code_digest")) != (prov["git_commit"], prov["code_digest"]):
                lines += [f"*Made by an earlier run: commit {made.get('git_commit') or 'unknown'}, code "
                          f"{made.get('code_digest')}.*", ""]
            lines.append(item.section(done[name]["result"], ctx, done))
        lines.append("")
    path = os.path.join(ctx.out, "report.md")
    I.write_text(path, "\n".join(lines))
    return path
