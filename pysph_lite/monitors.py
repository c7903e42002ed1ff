"""Monitors: observers of a run that check it (divergence) or show it (progress).

A monitor's ``after_step(sim, at_target)`` is called by the
:class:`~pysph_lite.stepper.Stepper` after every step; ``at_target`` is True
for a step that ends on an output time or the end time.
"""

from __future__ import annotations

import math
import sys
import time
import warnings
from typing import TYPE_CHECKING, Any

import attrs
import numba as nb
import numpy as np

from .errors import SimulationDiverged

if TYPE_CHECKING:
    from .simulation import Simulation


@nb.njit(cache=True, nogil=True)
def _screen(x, v, rho, p, fluid, rho_lo, rho_hi, lo, hi):
    """True if every fluid particle is finite, inside [lo, hi] and in the density band."""
    d = x.shape[1]
    for a in range(fluid.shape[0]):
        i = fluid[a]
        r = rho[i]
        if not (r >= rho_lo and r <= rho_hi and np.isfinite(p[i])):
            return False
        for k in range(d):
            if not (x[i, k] >= lo[k] and x[i, k] <= hi[k] and np.isfinite(v[i, k])):
                return False
    return True


@attrs.define(eq=False)
class StateCheck:
    """Stops a run with :class:`SimulationDiverged` on NaN/Inf, a fluid density outside
    ``band · ρ0`` or a fluid particle outside ``bounds`` (on non-periodic axes).

    Checks every ``every`` steps and after every step that ends on a target time.
    """

    every: int = 1
    band: tuple[float, float] | None = (0.5, 2.0)
    bounds: np.ndarray | None = None
    _limits: tuple[Any, ...] | None = attrs.field(default=None, init=False)

    def after_step(self, sim: Simulation, at_target: bool) -> None:
        if sim.step_count % self.every == 0 or at_target:
            self.check(sim)

    def _screen_limits(self, sim: Simulation) -> tuple[Any, ...]:
        if self._limits is None:
            d = sim.particles.dim
            lo, hi = np.full(d, -np.inf), np.full(d, np.inf)
            if self.bounds is not None:
                open_axes = ~sim.box.periodic
                lo[open_axes] = self.bounds[0][open_axes]
                hi[open_axes] = self.bounds[1][open_axes]
            rho_lo, rho_hi = -np.inf, np.inf
            if self.band is not None:
                rho_lo, rho_hi = self.band[0] * sim.eos.rho0, self.band[1] * sim.eos.rho0
            self._limits = (rho_lo, rho_hi, lo, hi)
        return self._limits

    def check(self, sim: Simulation) -> None:
        """Raise :class:`SimulationDiverged` naming the step, time, field and particles."""
        p = sim.particles
        fluid = sim.model.fluid_index(p)
        if _screen(p.x, p.v, p.rho, p.p, fluid, *self._screen_limits(sim)):
            return
        fl = p.fluid
        for name in ("x", "v", "rho", "p"):
            arr = getattr(p, name)
            ok = np.isfinite(arr) if arr.ndim == 1 else np.all(np.isfinite(arr), axis=1)
            bad = np.flatnonzero(~ok & fl)
            if bad.size:
                raise SimulationDiverged(sim.step_count, sim.t, name, bad)
        if self.band is not None:
            lo, hi = self.band[0] * sim.eos.rho0, self.band[1] * sim.eos.rho0
            bad = np.flatnonzero(fl & ((p.rho < lo) | (p.rho > hi)))
            if bad.size:
                raise SimulationDiverged(
                    sim.step_count, sim.t, "rho", bad,
                    reason=f"left the band [{lo:.6g}, {hi:.6g}] kg/m³")
        if self.bounds is not None:
            for a in np.flatnonzero(~sim.box.periodic):
                lo, hi = self.bounds[0, a], self.bounds[1, a]
                xa = p.x[:, a]
                bad = np.flatnonzero(fl & ((xa < lo) | (xa > hi)))
                if bad.size:
                    raise SimulationDiverged(
                        sim.step_count, sim.t, "x", bad,
                        reason=f"left the domain {lo:.6g} <= x[{a}] <= {hi:.6g} m")


def _duration(seconds: float) -> str:
    """``3 h 05 min``, ``12 min 30 s`` or ``45 s``."""
    s = round(seconds)
    if s >= 3600:
        return f"{s // 3600} h {s % 3600 // 60:02d} min"
    if s >= 60:
        return f"{s // 60} min {s % 60:02d} s"
    return f"{s} s"


#: Seconds of wall time between two progress lines (``Progress(style="lines")``).
LINE_INTERVAL = 60.0


@attrs.define(eq=False)
class Progress:
    """Progress over simulated time, with the step rate and the time left.

    ``style = "bar"`` draws a tqdm bar (a terminal, a notebook); ``"lines"`` writes a
    line to ``stream`` (default standard error) every ``interval`` seconds of wall time,
    for a run whose output goes to a file (``nohup``, a batch queue), where a bar's
    carriage returns would pile up. A run shorter than ``interval`` writes none.
    """

    t0: float
    t_end: float
    style: str = attrs.field(default="bar", validator=attrs.validators.in_(("bar", "lines")))
    interval: float = attrs.field(factory=lambda: LINE_INTERVAL)
    stream: Any = None
    _bar: Any = attrs.field(default=None, init=False)
    _start: tuple[float, int] = attrs.field(default=(0.0, 0), init=False)
    _t_seen: float = attrs.field(default=math.nan, init=False)
    _next: float = attrs.field(default=math.inf, init=False)

    def open(self, sim: Simulation) -> None:
        self._start = (time.perf_counter(), sim.step_count)
        self._t_seen = sim.t
        if self.style == "lines":
            self._next = self._start[0] + self.interval
            return
        try:
            from tqdm import tqdm
        except ImportError:  # pragma: no cover - tqdm is a dependency
            warnings.warn("tqdm is not installed; no progress bar", stacklevel=3)
            return
        self._bar = tqdm(total=self.t_end - self.t0, unit="s", unit_scale=False,
                         dynamic_ncols=True, leave=False,
                         bar_format="{l_bar}{bar}| t={n:.4g}/{total:.4g} s "
                                    "[{elapsed}<{remaining}{postfix}]")

    def after_step(self, sim: Simulation, at_target: bool) -> None:
        if self.style == "lines":
            now = time.perf_counter()
            if now >= self._next:
                self._next = now + self.interval
                self._line(sim, now)
            return
        if self._bar is None:
            return
        elapsed = time.perf_counter() - self._start[0]
        if elapsed > 0:
            self._bar.set_postfix_str(f"{(sim.step_count - self._start[1]) / elapsed:.3g} steps/s",
                                      refresh=False)
        self._bar.update(sim.t - self._t_seen)
        self._t_seen = sim.t

    def _line(self, sim: Simulation, now: float) -> None:
        elapsed = now - self._start[0]
        done = sim.t - self.t0
        total = self.t_end - self.t0
        rate = (sim.step_count - self._start[1]) / elapsed
        # The time left at the mean pace of simulated time since the start.
        left = _duration(elapsed * (total - done) / done) if done > 0 else "?"
        stream = self.stream if self.stream is not None else sys.stderr
        print(f"pysph-lite: t = {sim.t:.6g} of {self.t_end:.6g} s ({100.0 * done / total:.1f} %), "
              f"step {sim.step_count}, {rate:.3g} steps/s, {_duration(elapsed)} so far, "
              f"{left} left", file=stream, flush=True)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None


__all__ = ["Progress", "StateCheck"]
