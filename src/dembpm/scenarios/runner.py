"""Running a scenario: progress, periodic atomic checkpoints, clean stop on Ctrl-C, exact resume.

A checkpoint is the pickled run state (scenario, engine simulation with all its arrays, step
targets) written atomically at output boundaries every ``checkpoint_every`` outputs.  Ctrl-C
(SIGINT) only sets a flag; the run stops at the next output, a consistent point, writes the
checkpoint and raises :class:`Interrupted` so the caller can write what was computed.
``resume(path)`` continues from a checkpoint; because the compiled loop's state is entirely
in the pickled arrays and chunks end on output boundaries, the continued run is bitwise the
uninterrupted one (tested).
"""
from __future__ import annotations

import logging
import pickle
import signal
import time

from ..errors import Interrupted, ParameterError
from ..io.atomic import atomic_write
from ..io.vtk import snapshot
from . import defaults as D
from .progress import Progress

FORMAT = "dembpm-checkpoint-1"
log = logging.getLogger(__name__)
__all__ = ["Interrupted", "execute", "load_checkpoint", "resume", "save_checkpoint"]


def save_checkpoint(state: dict, path: str) -> str:
    def write(tmp):
        with open(tmp, "wb") as fh:
            pickle.dump({"format": FORMAT, **state}, fh, protocol=pickle.HIGHEST_PROTOCOL)
    return atomic_write(path, write)


def load_checkpoint(path: str) -> dict:
    try:
        with open(path, "rb") as fh:
            state = pickle.load(fh)
    except (OSError, pickle.UnpicklingError, EOFError) as e:
        raise ParameterError(f"{path}: cannot read the checkpoint ({e})") from None
    if not isinstance(state, dict) or state.get("format") != FORMAT:
        raise ParameterError(f"{path}: not a dembpm checkpoint")
    return state


def execute(state: dict, callback=None, progress=False, checkpoint=None, checkpoint_every=D.CHECKPOINT_EVERY,
            stop_after=None, after_chunk=None):
    """Advance ``state['sim']`` to ``state['steps']`` in chunks of ``checkpoint_every`` outputs.
    ``stop_after``: stop (as on Ctrl-C) at the first output boundary at or after this step —
    for tests and batch schedulers.  ``after_chunk()`` is called after each chunk (and its
    checkpoint), e.g. to rewrite the run log."""
    sim, steps, every = state["sim"], state["steps"], state["every"]
    if stop_after is not None:                 # stop on an output boundary: nothing extra recorded
        stop_after = -(-int(stop_after) // every) * every
    stop = {"flag": False}

    def on_sigint(signum, frame):
        stop["flag"] = True

    bar = Progress(steps, sim.dt, label=f"{state['scenario'].__class__.__name__} ") if progress else None

    snaps = state.setdefault("snapshots", [])
    snap_every = state.get("snapshot_every", 0)
    if snap_every and not snaps:
        snaps.append(snapshot(sim))                    # the initial state

    def cb(s, o):
        if snap_every and len(s.outputs) % snap_every == 0:
            snaps.append(snapshot(s))
        if bar is not None:
            bar(s, o)
        if callback is not None:
            callback(s, o)

    old = None
    try:
        old = signal.signal(signal.SIGINT, on_sigint)
    except ValueError:           # not in the main thread: no handler, Ctrl-C behaves as usual
        old = None
    t0 = time.perf_counter()
    name = state["scenario"].__class__.__name__
    log.info("%s from step %d to %d (dt %.4e s, output every %d steps): %d particles, %d bonds, %d walls",
             name, sim.step, steps, sim.dt, every, sim.n_particles, sim.n_bonds, len(sim.walls))
    try:
        chunk = every * max(int(checkpoint_every), 1)
        while sim.step < steps:
            n = min(steps - sim.step, chunk)
            if stop_after is not None:
                n = min(n, max(stop_after - sim.step, 0))
            if n > 0:
                sim.run(n, output_interval=every, callback=cb)
            state["wall_time_s"] = state.get("wall_time_s", 0.0) + time.perf_counter() - t0
            t0 = time.perf_counter()
            o = sim.outputs[-1] if sim.outputs else None
            log.info("step %d of %d (%.1f %%), %.1f s; %d active bonds, %d broken", sim.step, steps,
                     100.0 * sim.step / max(steps, 1), state["wall_time_s"], o.active_bonds if o else sim.n_bonds,
                     sim.n_broken_bonds)
            if checkpoint:
                save_checkpoint(state, checkpoint)
                log.info("checkpoint %s", checkpoint)
            if after_chunk is not None:
                after_chunk()
            if stop["flag"] or (stop_after is not None and sim.step >= stop_after and sim.step < steps):
                log.warning("stopped at step %d of %d", sim.step, steps)
                raise Interrupted(f"stopped at step {sim.step} of {steps}", state)
        if snap_every and snaps[-1]["step"] != sim.step:
            snaps.append(snapshot(sim))                # the final state
        wall = state.get("wall_time_s", 0.0)
        log.info("%s finished: %d steps in %.1f s (%.1f us/step)", name, sim.step, wall,
                 1e6 * wall / max(sim.step, 1))
    finally:
        if old is not None:
            signal.signal(signal.SIGINT, old)
    return state


def resume(path: str, callback=None, progress=False, checkpoint_every=D.CHECKPOINT_EVERY):
    """Continue a checkpointed run to its end and return its :class:`Result`."""
    state = load_checkpoint(path)
    execute(state, callback, progress, checkpoint=path, checkpoint_every=checkpoint_every)
    return state["scenario"].result(state)

