"""Built-in integrators: the paper's leapfrog (21), velocity Verlet, symplectic Euler."""

from __future__ import annotations

from typing import Any

import attrs
import numpy as np

from ..validators import boolean
from .base import Integrator, Rates, State, System


def _maybe(arr: np.ndarray | None) -> np.ndarray | None:
    return None if arr is None else np.array(arr, copy=True)


@attrs.define
class _Cached(Integrator):
    """An integrator that carries the last acceleration (and drift velocity) between steps."""

    _a: np.ndarray | None = attrs.field(default=None, init=False, repr=False,
        on_setattr=attrs.setters.NO_OP)
    _drho: np.ndarray | None = attrs.field(default=None, init=False, repr=False,
        on_setattr=attrs.setters.NO_OP)
    _u: np.ndarray | None = attrs.field(default=None, init=False, repr=False,
        on_setattr=attrs.setters.NO_OP)

    def reset(self) -> None:
        self._a = self._drho = self._u = None

    def renumber(self, r: Any, state: State) -> None:
        # Kept particles keep their cached rates; added (virtual) particles have none, and
        # move, until their first evaluation, with the velocity their boundary gave them.
        if self._a is not None:
            self._a = r.rows(self._a)
        if self._drho is not None:
            self._drho = r.rows(self._drho)
        if self._u is not None:
            u = r.rows(self._u)
            u[r.kept.size:] = state.v[r.kept.size:]
            self._u = u

    def state_dict(self) -> dict[str, np.ndarray]:
        out = {}
        for key in ("a", "drho", "u"):
            val = getattr(self, "_" + key)
            if val is not None:
                out[key] = val.copy()
        return out

    def load_state_dict(self, data: dict[str, np.ndarray]) -> None:
        self.reset()
        for key in ("a", "drho", "u"):
            if key in data:
                setattr(self, "_" + key, np.array(data[key], copy=True))

    def _start(self, state: State, system: System) -> None:
        rates = system.accelerations(state)
        self._a = rates.dvdt.copy()
        self._drho = _maybe(rates.drhodt)
        self._u = system.drift_velocity(state).copy()


@attrs.define
class LeapfrogDKD(_Cached):
    """Drift-kick-drift leapfrog, eq. (21) of the seed paper.

    ``x_{n+1/2} = x_n + u_n dt/2``; ``v_{n+1} = v_n + a_{n+1/2} dt``;
    ``x_{n+1} = x_{n+1/2} + u_{n+1} dt/2``, with ``u`` the drift (XSPH)
    velocity. The acceleration at the half step needs the velocity there for
    the viscous term; it is predicted as ``v_n + a_{n-1/2} dt/2`` (the
    previous step's acceleration), which keeps the scheme second order for
    velocity-dependent forces at one evaluation per step. With
    ``predict = False`` the force sees ``v_n`` (first order for viscosity).
    With continuity density, ρ is advanced like v.
    """

    order = 2
    predict: bool = attrs.field(default=True, validator=boolean)

    def step(self, state: State, dt: float, system: System) -> None:
        if self._u is None or self._a is None:
            self._start(state, system)
        assert self._u is not None and self._a is not None
        state.x += 0.5 * dt * self._u
        v_n = state.v.copy()
        rho_n = state.rho.copy() if self._drho is not None else None
        if self.predict:
            state.v += 0.5 * dt * self._a
            if rho_n is not None and self._drho is not None:
                state.rho += 0.5 * dt * self._drho
        rates = system.accelerations(state)
        # v = v_n + dt a written in place: dt a, then + v_n (the same sum, no temporaries)
        np.multiply(rates.dvdt, dt, out=state.v)
        state.v += v_n
        if rates.drhodt is not None:
            base = rho_n if rho_n is not None else state.rho.copy()
            np.multiply(rates.drhodt, dt, out=state.rho)
            state.rho += base
        self._u = system.drift_velocity(state).copy()
        state.x += 0.5 * dt * self._u
        self._a = rates.dvdt.copy()
        self._drho = _maybe(rates.drhodt)


@attrs.define
class VelocityVerlet(_Cached):
    """Kick-drift-kick (velocity Verlet) with a predicted end-of-step velocity.

    ``v_{n+1/2} = v_n + a_n dt/2``; ``x_{n+1} = x_n + u_{n+1/2} dt``; the
    force at ``x_{n+1}`` sees ``v_{n+1/2} + a_n dt/2``;
    ``v_{n+1} = v_{n+1/2} + a_{n+1} dt/2``.
    """

    order = 2

    def step(self, state: State, dt: float, system: System) -> None:
        if self._a is None:
            self._start(state, system)
        assert self._a is not None
        state.v += 0.5 * dt * self._a
        if self._drho is not None:
            state.rho += 0.5 * dt * self._drho
        u = system.drift_velocity(state)
        state.x += dt * u
        v_half = state.v.copy()
        rho_half = state.rho.copy() if self._drho is not None else None
        state.v += 0.5 * dt * self._a
        if self._drho is not None:
            state.rho += 0.5 * dt * self._drho
        rates = system.accelerations(state)
        state.v[...] = v_half + 0.5 * dt * rates.dvdt
        if rates.drhodt is not None:
            base = rho_half if rho_half is not None else state.rho.copy()
            state.rho[...] = base + 0.5 * dt * rates.drhodt
        self._a = rates.dvdt.copy()
        self._drho = _maybe(rates.drhodt)
        self._u = None


@attrs.define
class SymplecticEuler(Integrator):
    """First order: ``v_{n+1} = v_n + a(x_n, v_n) dt``; ``x_{n+1} = x_n + u(v_{n+1}) dt``."""

    order = 1

    def step(self, state: State, dt: float, system: System) -> None:
        rates: Rates = system.accelerations(state)
        state.v += dt * rates.dvdt
        if rates.drhodt is not None:
            state.rho += dt * rates.drhodt
        state.x += dt * system.drift_velocity(state)


__all__ = ["LeapfrogDKD", "SymplecticEuler", "VelocityVerlet"]
