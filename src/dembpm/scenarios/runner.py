"""Running a scenario: progress, periodic atomic checkpoints, clean stop on Ctrl-C, exact resume.

A checkpoint is the run state (scenario, engine simulation with all its arrays, step targets)
written atomically at output boundaries every ``checkpoint_every`` outputs, without pickle:
arrays in an ``.npz`` plus a JSON document (:mod:`dembpm.io.checkpoint`) that records the format,
the package version, the code digest and the run's settings.  Loading checks all of them before
anything is rebuilt, and rebuilds only the classes :func:`_checkpoint_classes` names (the
engine's and the granules' state classes, and the scenarios registered with
:func:`checkpointable`) — a crafted
file cannot run code.  Ctrl-C (SIGINT) or SIGTERM only sets a flag; the run stops at the next
output, a consistent point, writes the checkpoint and raises :class:`Interrupted` so the caller
can write what was computed.  ``resume(path)`` continues from a checkpoint; because the compiled
loop's state is entirely in the saved arrays and chunks end on output boundaries, the continued
run is bitwise the uninterrupted one (tested).
"""
from __future__ import annotations

import logging
import time

import numpy as np

from .._signals import StopSignals
from ..engine import materials, simulation, timestep, walls
from ..engine.consistency import StateError
from ..errors import Interrupted, ParameterError
from ..granules import agglomerate, presets
from ..io.vtk import snapshot
from . import defaults as D
from .progress import Progress

FORMAT = "dembpm-checkpoint-2"
log = logging.getLogger(__name__)
__all__ = ["Interrupted", "checkpointable", "execute", "load_checkpoint", "resume", "save_checkpoint"]


#: the scenario classes whose run states a checkpoint may hold (each registers itself with
#: :func:`checkpointable`; the runner never imports a scenario module)
_SCENARIOS: list = []


def checkpointable(cls):
    """Class decorator: a scenario whose run state :func:`save_checkpoint` may write and
    :func:`load_checkpoint` may rebuild."""
    if cls not in _SCENARIOS:
        _SCENARIOS.append(cls)
    return cls


def _checkpoint_classes():
    """The classes a run state is made of: the only ones a checkpoint may rebuild."""
    return (*_SCENARIOS, agglomerate.Agglomerate, presets.Preset, presets.Structure, materials.Material,
            materials.PairProperties, materials.BondModel, materials.MaterialTable, simulation.Simulation,
            simulation.Output, walls.PlaneWall, walls.CylinderWall, walls.VelocitySchedule, timestep.TimeStepAdvice)


def _meta(settings) -> dict:
    from .. import __version__
    from ..provenance import code_digest
    return {"format": FORMAT, "dembpm_version": __version__, "code_digest": code_digest(),
            "settings": settings}


def save_checkpoint(state: dict, path: str, settings=None) -> str:
    """Write the run state to ``path`` (``.npz`` + JSON, atomically).  ``settings``: a JSON-able
    description of the run (the command's resolved settings) that a resume must match."""
    from ..io import checkpoint as ck
    return ck.save(path, _meta(settings), state, _checkpoint_classes())


def differences(old, new, prefix="") -> list[str]:
    """The settings (dotted keys) that differ between two JSON-able descriptions of a run."""
    if isinstance(old, dict) and isinstance(new, dict):
        out = []
        for k in sorted(set(old) | set(new), key=str):
            out += differences(old.get(k, "<absent>"), new.get(k, "<absent>"), f"{prefix}{k}.")
        return out
    return [] if old == new else [f"{prefix[:-1]} ({old!r} in the checkpoint, {new!r} now)"]


def load_checkpoint(path: str, settings=None, check_settings: bool = False) -> dict:
    """The run state of a checkpoint written by :func:`save_checkpoint`.  Refused with a
    :class:`ParameterError` (before anything is rebuilt): an unreadable or foreign file, another
    format, package version or code digest, or — with ``check_settings`` — settings other than
    ``settings`` (the message names each one that differs)."""
    from ..io import checkpoint as ck
    import os
    if not os.path.isfile(path):
        raise ParameterError(f"{path}: no checkpoint there (start the run without --resume, or give the --out "
                             "folder of a run that was stopped)")
    try:
        meta, tree, arrays = ck.read_meta(path)
    except ck.CheckpointError as e:
        raise ParameterError(f"{path}: cannot use this checkpoint: {e}") from None
    now = _meta(settings)
    for key, what in (("format", "format"), ("dembpm_version", "dembpm version"), ("code_digest", "code digest")):
        if meta.get(key) != now[key]:
            raise ParameterError(f"{path}: checkpoint {what} {meta.get(key)!r} differs from this installation's "
                                 f"{now[key]!r}: a resumed run would not continue the same computation; start it "
                                 "again (without --resume) or resume with the code that wrote it")
    if check_settings:
        diff = differences(meta.get("settings"), settings)
        if diff:
            raise ParameterError(f"{path}: --resume with other settings than the checkpointed run: " + "; ".join(diff)
                                 + " — give the same settings (the run's config.json lists them) or a new --out")
    try:
        state = ck.rebuild(tree, arrays, _checkpoint_classes())
    except (ck.CheckpointError, RecursionError) as e:
        raise ParameterError(f"{path}: cannot use this checkpoint: {e}") from None
    if not isinstance(state, dict) or not isinstance(state.get("sim"), simulation.Simulation) or "scenario" not in state:
        raise ParameterError(f"{path}: not a dembpm run checkpoint")
    sim = state["sim"]
    try:
        sim.check_state()                       # before any compiled code reads the arrays
    except StateError as e:
        raise ParameterError(f"{path}: cannot use this checkpoint: {e}") from None
    for key, lo in (("steps", sim.step), ("every", 1)):
        if key not in state and state["scenario"] is None:
            continue                            # a bare simulation's state (no scenario, no run targets)
        v = state.get(key)
        if not isinstance(v, (int, np.integer)) or isinstance(v, bool) or v < lo:
            raise ParameterError(f"{path}: cannot use this checkpoint: its {key} ({v!r}) is not an integer ≥ {lo}")
    return state


def execute(state: dict, callback=None, progress=False, checkpoint=None, checkpoint_every=D.CHECKPOINT_EVERY,
            stop_after=None, after_chunk=None, settings=None):
    """Advance ``state['sim']`` to ``state['steps']`` in chunks of ``checkpoint_every`` outputs.
    ``stop_after``: stop (as on Ctrl-C) at the first output boundary at or after this step —
    for tests and batch schedulers.  ``after_chunk()`` is called after each chunk (and its
    checkpoint), e.g. to rewrite the run log."""
    sim, steps, every = state["sim"], state["steps"], state["every"]
    if stop_after is not None:                 # stop on an output boundary: nothing extra recorded
        stop_after = -(-int(stop_after) // every) * every
    bar = Progress(steps, sim.dt, label=f"{state['scenario'].__class__.__name__} ") if progress else None

    snaps = state.setdefault("snapshots", [])
    snap_every = state.get("snapshot_every", 0)
    if snap_every and not snaps:
        snaps.append(snapshot(sim))                    # the initial state

    watch = getattr(state["scenario"], "watch", None)   # a scenario's own check at each output (MPT), of the run state

    def cb(s, o):
        if snap_every and len(s.outputs) % snap_every == 0:
            snaps.append(snapshot(s))
        if bar is not None:
            bar(s, o)
        if callback is not None:
            callback(s, o)
        if watch is not None:
            watch(state, s, o)

    sim.compile()                                      # a Ctrl-C while it compiles stops at once
    signals = StopSignals().start()                    # Ctrl-C and SIGTERM stop at the next chunk end
    t0 = time.perf_counter()
    name = state["scenario"].__class__.__name__
    log.info("%s from step %d to %d (dt %.4e s, output every %d steps): %d particles, %d bonds, %d walls",
             name, sim.step, steps, sim.dt, every, sim.n_particles, sim.n_bonds, len(sim.walls))
    stop_now = getattr(state["scenario"], "end_condition", None)   # a scenario that may end early (SPT)
    try:
        chunk = every * max(int(checkpoint_every), 1)
        while sim.step < steps:
            n = min(steps - sim.step, chunk)
            if stop_after is not None:
                n = min(n, max(stop_after - sim.step, 0))
            if n > 0 and stop_now is None:
                sim.run(n, output_interval=every, callback=cb)
            elif n > 0:                        # output by output (the same steps), asking at each one
                end = sim.step + n
                while sim.step < end:
                    sim.run(min(every, end - sim.step), output_interval=every, callback=cb)
                    if stop_now(state):
                        log.info("stopped early at step %d of %d (the scenario's end condition)", sim.step, steps)
                        steps = state["steps"] = sim.step
                        break
            state["wall_time_s"] = state.get("wall_time_s", 0.0) + time.perf_counter() - t0
            t0 = time.perf_counter()
            o = sim.outputs[-1] if sim.outputs else None
            log.info("step %d of %d (%.1f %%), %.1f s; %d active bonds, %d broken", sim.step, steps,
                     100.0 * sim.step / max(steps, 1), state["wall_time_s"], o.active_bonds if o else sim.n_bonds,
                     sim.n_broken_bonds)
            if checkpoint:
                save_checkpoint(state, checkpoint, settings)
                log.info("checkpoint %s", checkpoint)
            if after_chunk is not None:
                after_chunk()
            if signals.count or (stop_after is not None and sim.step >= stop_after and sim.step < steps):
                log.warning("stopped at step %d of %d", sim.step, steps)
                raise Interrupted(f"stopped at step {sim.step} of {steps}", state)
        if snap_every and snaps[-1]["step"] != sim.step:
            snaps.append(snapshot(sim))                # the final state
        wall = state.get("wall_time_s", 0.0)
        log.info("%s finished: %d steps in %.1f s (%.1f us/step)", name, sim.step, wall,
                 1e6 * wall / max(sim.step, 1))
    finally:
        signals.end()
    return state


def checkpoint_settings(path: str):
    """The settings recorded in a checkpoint (None for a file that has none)."""
    from ..io import checkpoint as ck
    try:
        return ck.read_meta(path)[0].get("settings")
    except ck.CheckpointError as e:
        raise ParameterError(f"{path}: cannot use this checkpoint: {e}") from None


def resume(path: str, callback=None, progress=False, checkpoint_every=D.CHECKPOINT_EVERY):
    """Continue a checkpointed run to its end and return its :class:`Result`."""
    state = load_checkpoint(path)
    execute(state, callback, progress, checkpoint=path, checkpoint_every=checkpoint_every,
            settings=checkpoint_settings(path))
    return state["scenario"].result(state)

