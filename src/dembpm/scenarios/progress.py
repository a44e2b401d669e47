"""Progress line for long runs: simulated time, steps per second, ETA (to stderr)."""
from __future__ import annotations

import sys
import time


class Progress:
    def __init__(self, total_steps: int, dt: float, stream=None, label: str = ""):
        self.total = max(int(total_steps), 1)
        self.dt = dt
        self.stream = stream or sys.stderr
        self.label = label
        self.t0 = time.perf_counter()
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()

    def __call__(self, sim, out):
        el = time.perf_counter() - self.t0
        rate = sim.step / el if el > 0 else 0.0
        eta = (self.total - sim.step) / rate if rate > 0 else float("inf")
        frac = min(sim.step / self.total, 1.0)
        line = (f"{self.label}{100 * frac:5.1f} %  t = {sim.step * self.dt:.4e} s  {rate:7.0f} steps/s  "
                f"ETA {eta:6.0f} s  bonds {out.active_bonds}")
        if self.tty:
            self.stream.write("\r" + line + ("\n" if frac >= 1.0 else ""))
        elif int(frac * 20) != int(getattr(self, "_last", -1)):
            self.stream.write(line + "\n")
            self._last = int(frac * 20)
        self.stream.flush()
