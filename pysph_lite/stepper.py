"""The :class:`Stepper`: time-step limits, the integrator, and the loop that advances a run."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any

import attrs
import numba as nb
import numpy as np

from .errors import ConfigurationError

if TYPE_CHECKING:
    from .simulation import Simulation

Observer = Callable[["Simulation"], Any]


@nb.njit(cache=True, nogil=True)
def max_speed2(v, index):
    """Largest |v|² over the particles ``index``, m²/s²."""
    d = v.shape[1]
    worst = 0.0
    for a in range(index.shape[0]):
        s = 0.0
        for k in range(d):
            s += v[index[a], k] * v[index[a], k]
        worst = max(worst, s)
    return worst


def describe(limits: dict[str, float]) -> str:
    """``"cfl 1e-3 s, viscous ..."`` for a limits dictionary."""
    return ", ".join(f"{k} {v:.4g} s" for k, v in limits.items() if k != "dt")


@attrs.define(eq=False, on_setattr=attrs.setters.NO_OP)
class Stepper:
    """Advances a :class:`~pysph_lite.simulation.Simulation` in time.

    Holds the clock (``t``, ``step_count``, ``last_dt``), the integrator and
    the time-step settings; see :class:`~pysph_lite.simulation.Simulation` for
    the meaning of ``dt``, ``cfl``, ``viscous_factor`` and ``force_factor``.
    """

    integrator: Any
    dt: float | None = None
    cfl: float = 0.25
    viscous_factor: float = 0.125
    force_factor: float = 0.25
    t: float = 0.0
    step_count: int = 0
    last_dt: float = math.nan

    def limits(self, sim: Simulation) -> dict[str, float]:
        """Time-step limits (s): ``cfl h/(c+|v|)``, ``viscous_factor h²/ν``,
        ``force_factor sqrt(h/|F|)`` and their minimum ``dt``."""
        p = sim.particles
        fl = sim.model.fluid_index(p)
        rho_f = p.rho.take(fl)
        # A process of a distributed run may own no fluid; the maxima then come from others.
        c = sim.eos.max_sound_speed(rho_f) if fl.size else -math.inf
        v2 = max_speed2(p.v, fl)
        nu = (sim.viscosity.max_kinematic(rho_f) if sim.viscosity is not None and fl.size
              else -math.inf)
        exchange = sim.model.exchange
        if exchange is not None:  # every process's maxima: the serial run's dt exactly
            c, v2, nu = exchange.maxima(c, v2, nu)
        vmax = math.sqrt(v2)
        h = sim.h
        limits = {"cfl": self.cfl * h / (c + vmax) if c + vmax > 0 else math.inf}
        if sim.viscosity is not None:
            limits["viscous"] = self.viscous_factor * h * h / nu
        assert sim.body_force is not None
        fmag = math.sqrt(float(np.dot(sim.body_force, sim.body_force)))
        if fmag > 0:
            limits["force"] = self.force_factor * math.sqrt(h / fmag)
        limits["dt"] = min(limits.values())
        if not math.isfinite(limits["dt"]):
            raise ConfigurationError(
                "no time-step limit applies (no sound speed, viscosity or force): give dt")
        return limits

    def step(self, sim: Simulation, dt: float) -> None:
        """One integrator step of ``dt`` (s); the clock is advanced by the caller."""
        self.integrator.step(sim.particles, dt, sim)
        self.step_count += 1
        self.last_dt = dt

    def run(self, sim: Simulation, t_end: float, *, output_times: Sequence[float] = (),
            observers: Sequence[Observer] = (), step_observers: Sequence[Observer] = (),
            monitors: Sequence[Any] = ()) -> None:
        """Advance to ``t_end``, calling ``observers`` at each output time (see
        :meth:`Simulation.run <pysph_lite.simulation.Simulation.run>`)."""
        targets = sorted({float(t) for t in output_times if self.t < t <= t_end} | {t_end})
        outputs = {float(t) for t in output_times}
        for target in targets:
            stepped = self._advance_to(sim, target, step_observers, monitors)
            if target in outputs:
                sim.wrap()
                for obs in observers:
                    obs(sim)
            if target == t_end:
                sim.wrap()
            if stepped:
                for obs in step_observers:
                    obs(sim)

    def _advance_to(self, sim: Simulation, target: float, step_observers: Sequence[Observer],
                    monitors: Sequence[Any]) -> bool:
        """Step until ``t == target``; step observers see every step but the last."""
        stepped = False
        exchange = sim.model.exchange
        while self.t < target:
            if stepped:
                for obs in step_observers:
                    obs(sim)
            if exchange is not None:  # a distributed run: migrate particles, renew halos
                exchange.before_step(sim)
            dt = self.dt if self.dt is not None else self.limits(sim)["dt"]
            remaining = target - self.t
            n = max(1, math.ceil(remaining / dt - 1e-9))
            dt = remaining / n
            self.step(sim, dt)
            self.t = target if n == 1 else self.t + dt
            # Open boundaries move particles in and out of the fluid between steps.
            sim.exchange(dt)
            stepped = True
            at_target = self.t == target
            for mon in monitors:
                mon.after_step(sim, at_target)
        return stepped

    def state_dict(self) -> dict[str, np.ndarray]:
        """The clock and the integrator's cached derivatives."""
        out = {"t": np.array(self.t, dtype=np.float64),
               "step_count": np.array(self.step_count, dtype=np.int64),
               "last_dt": np.array(self.last_dt, dtype=np.float64)}
        for key, val in self.integrator.state_dict().items():
            out[f"integrator/{key}"] = np.array(val, copy=True)
        return out

    def load_state_dict(self, data: dict[str, np.ndarray]) -> None:
        """Restore :meth:`state_dict`."""
        self.t = float(data["t"])
        self.step_count = int(data["step_count"])
        self.last_dt = float(data["last_dt"])
        self.integrator.load_state_dict({k[11:]: np.asarray(v) for k, v in data.items()
                                         if k.startswith("integrator/")})


__all__ = ["Stepper", "describe"]
