"""Explicit Runge-Kutta integrators given by their Butcher tableaux.

The SPH system is the first-order system ``dx/dt = u(x, v)`` (the drift
velocity: v plus XSPH), ``dv/dt = a(x, v)``, ``dρ/dt = D(x, v)`` (continuity
density only). Stage ``i`` sets the state to
``y_n + dt Σ_{j<i} a_ij k_j``, asks the system for ``a`` (a full force
evaluation) and then ``u`` (which uses that evaluation's geometry), and the
step ends with ``y_{n+1} = y_n + dt Σ_i b_i k_i``.

Unlike the leapfrog, these schemes are not symplectic and cost ``s`` force
evaluations per step; they are of higher order for velocity-dependent
(viscous) forces without any velocity prediction.
"""

from __future__ import annotations

from typing import ClassVar

import attrs
import numpy as np
from pysph_lite.integrators import Integrator
from pysph_lite.integrators.base import State, System


@attrs.define
class ExplicitRungeKutta(Integrator):
    """An explicit Runge-Kutta scheme: subclasses set ``A`` (strictly lower triangular) and ``b``.

    Nothing is carried between steps, so ``state_dict`` is empty and a
    restart is exact.
    """

    A: ClassVar[tuple[tuple[float, ...], ...]] = ()
    b: ClassVar[tuple[float, ...]] = ()

    def step(self, state: State, dt: float, system: System) -> None:
        x0, v0, rho0 = state.x.copy(), state.v.copy(), state.rho.copy()
        kx: list[np.ndarray] = []
        kv: list[np.ndarray] = []
        kr: list[np.ndarray | None] = []
        for i, row in enumerate(self.A):
            if i > 0:
                state.x[...] = x0 + dt * sum(c * k for c, k in zip(row, kx, strict=False) if c)
                state.v[...] = v0 + dt * sum(c * k for c, k in zip(row, kv, strict=False) if c)
                if kr[0] is not None:
                    state.rho[...] = rho0 + dt * sum(
                        c * k for c, k in zip(row, kr, strict=False) if c and k is not None)
            rates = system.accelerations(state)
            kv.append(rates.dvdt.copy())
            kr.append(None if rates.drhodt is None else rates.drhodt.copy())
            kx.append(system.drift_velocity(state).copy())
        state.x[...] = x0 + dt * sum(c * k for c, k in zip(self.b, kx, strict=True) if c)
        state.v[...] = v0 + dt * sum(c * k for c, k in zip(self.b, kv, strict=True) if c)
        if kr[0] is not None:
            state.rho[...] = rho0 + dt * sum(
                c * k for c, k in zip(self.b, kr, strict=True) if c and k is not None)


@attrs.define
class RK4(ExplicitRungeKutta):
    """The classical fourth-order Runge-Kutta scheme (4 evaluations per step)."""

    order = 4
    evaluations_per_step = 4
    A = ((), (0.5,), (0.0, 0.5), (0.0, 0.0, 1.0))
    b = (1 / 6, 1 / 3, 1 / 3, 1 / 6)


@attrs.define
class SSPRK3(ExplicitRungeKutta):
    """Third-order strong-stability-preserving Runge-Kutta of Shu & Osher (1988), 3 evaluations."""

    order = 3
    evaluations_per_step = 3
    A = ((), (1.0,), (0.25, 0.25))
    b = (1 / 6, 1 / 6, 2 / 3)


__all__ = ["RK4", "SSPRK3", "ExplicitRungeKutta"]
