"""Conformance checks for :class:`~pysph_lite.integrators.Integrator` classes.

:func:`check_integrator` drives the integrator with a small exact system --
independent damped oscillators ``x'' = -ω² x - γ x'`` in 2-D, with a density
that relaxes as ``ρ' = -λ (ρ - 1)`` -- instead of an SPH model, so its
order is measured without spatial error:

``order``
    Halving dt twice (ω dt from 0.05 down), the observed order of the
    position, velocity and density errors after 5 time units reaches the
    declared ``order`` within 0.2, with and without the velocity-dependent
    (viscous-like) force.
``evaluations``
    After the first step, each step asks for exactly
    ``evaluations_per_step`` force evaluations.
``density``
    Without a density rate (summation density) ρ is left untouched.
``restart``
    ``state_dict``/``load_state_dict`` continue a run bit for bit, and after
    ``reset`` a step equals a fresh integrator's.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

import numpy as np

from ..integrators.base import Rates
from ._support import factory_for, fail

INTEGRATOR_CHECKS = ("order", "evaluations", "density", "restart")


class OscillatorSystem:
    """Independent damped oscillators as an integrator's ``State`` and ``System`` in one.

    Particle ``a`` has ``ω_a`` (0.7-1.3 rad/s); ``rates_rho`` switches the
    density rate on. ``evaluations`` counts force evaluations.
    """

    def __init__(self, gamma: float = 0.0, rates_rho: bool = True, n: int = 3) -> None:
        self.omega = np.linspace(0.7, 1.3, n)[:, None]
        self.gamma = gamma
        self.lam = 0.8
        self.rates_rho = rates_rho
        self.x = np.stack([np.linspace(1.0, 0.5, n), np.linspace(-0.3, 0.4, n)], axis=1)
        self.v = np.stack([np.linspace(0.0, 0.2, n), np.linspace(0.1, -0.1, n)], axis=1)
        self.rho = np.linspace(1.5, 0.7, n)
        self._x0, self._v0, self._rho0 = self.x.copy(), self.v.copy(), self.rho.copy()
        self.evaluations = 0

    def accelerations(self, state: Any) -> Rates:
        self.evaluations += 1
        a = -self.omega**2 * state.x - self.gamma * state.v
        drho = -self.lam * (state.rho - 1.0) if self.rates_rho else None
        return Rates(a, drho)

    def drift_velocity(self, state: Any) -> np.ndarray:
        return state.v.copy()

    def exact(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Exact (x, v, ρ) at time ``t``."""
        w, g = self.omega, self.gamma
        wd = np.sqrt(w * w - g * g / 4)
        e = np.exp(-g * t / 2)
        c, s = np.cos(wd * t), np.sin(wd * t)
        x0, v0 = self._x0, self._v0
        # x = e^{-γt/2} (A cos + B sin), A = x0, B = (v0 + γ x0/2)/ω_d
        A, B = x0, (v0 + g * x0 / 2) / wd
        x = e * (A * c + B * s)
        v = e * (-g / 2 * (A * c + B * s) + wd * (-A * s + B * c))
        rho = 1.0 + (self._rho0 - 1.0) * math.exp(-self.lam * t)
        return x, v, rho


def _errors(make: Any, dt: float, gamma: float, T: float = 5.0) -> np.ndarray:
    sys_ = OscillatorSystem(gamma)
    integ = make()
    n = round(T / dt)
    for _ in range(n):
        integ.step(sys_, dt, sys_)
    x, v, rho = sys_.exact(n * dt)
    return np.array([np.abs(sys_.x - x).max(), np.abs(sys_.v - v).max(),
                     np.abs(sys_.rho - rho).max()])


def _order(label: str, make: Any, declared: int) -> None:
    for gamma in (0.0, 0.3):
        dts = (0.05, 0.025, 0.0125)
        errs = np.array([_errors(make, dt, gamma) for dt in dts])
        for q, what in enumerate(("x", "v", "rho")):
            e = errs[:, q]
            if e[-1] < 1e-13:  # exact to round-off: nothing to measure
                continue
            observed = math.log2(e[-2] / e[-1])
            # Halving dt from ω dt = 0.025 is in the asymptotic regime; 0.2 absorbs
            # the next-order term.
            if observed < declared - 0.2:
                fail(label, f"observed order {observed:.2f} in {what} on x'' = -ω²x - γx' "
                            f"(γ = {gamma}; max errors {', '.join(f'{v:.3e}' for v in e)} at "
                            f"dt = {', '.join(map(str, dts))}) but the class declares order "
                            f"{declared}")


def _evaluations(label: str, make: Any, declared: int) -> None:
    sys_ = OscillatorSystem(0.2)
    integ = make()
    integ.step(sys_, 0.01, sys_)
    for k in range(3):
        before = sys_.evaluations
        integ.step(sys_, 0.01, sys_)
        used = sys_.evaluations - before
        if used != declared:
            fail(label, f"step {k + 2} made {used} force evaluations, the class declares "
                        f"evaluations_per_step = {declared}")


def _density(label: str, make: Any) -> None:
    sys_ = OscillatorSystem(0.2, rates_rho=False)
    rho = sys_.rho.copy()
    integ = make()
    for _ in range(5):
        integ.step(sys_, 0.01, sys_)
    if not np.array_equal(sys_.rho, rho):
        fail(label, "changed ρ although the system gave no density rate (summation density)")


def _restart(label: str, make: Any) -> None:
    a, b = OscillatorSystem(0.2), OscillatorSystem(0.2)
    ia = make()
    for _ in range(10):
        ia.step(a, 0.01, a)
    b.x, b.v, b.rho = a.x.copy(), a.v.copy(), a.rho.copy()
    ib = make()
    ib.load_state_dict(ia.state_dict())
    for _ in range(10):
        ia.step(a, 0.01, a)
        ib.step(b, 0.01, b)
    if not (np.array_equal(a.x, b.x) and np.array_equal(a.v, b.v)
            and np.array_equal(a.rho, b.rho)):
        fail(label, "a run continued from state_dict()/load_state_dict() differs from the "
                    "uninterrupted run (checkpoints would not restart exactly)")
    ia.reset()
    c = OscillatorSystem(0.2)
    c.x, c.v, c.rho = a.x.copy(), a.v.copy(), a.rho.copy()
    ic = make()
    ia.step(a, 0.01, a)
    ic.step(c, 0.01, c)
    if not (np.array_equal(a.x, c.x) and np.array_equal(a.v, c.v)):
        fail(label, "after reset() a step differs from a fresh integrator's first step")


def check_integrator(integrator: Any, *, params: dict[str, Any] | None = None,
                     checks: Iterable[str] = INTEGRATOR_CHECKS) -> list[str]:
    """Check an integrator against the :class:`~pysph_lite.integrators.Integrator` contract.

    ``integrator`` is a class, a registered name or a factory; ``params``
    are constructor arguments. The declared ``order`` and
    ``evaluations_per_step`` are read from the class. Returns the checks run.
    """
    name, make0 = factory_for("integrators", integrator, params)
    label = f"integrator {name}"
    checks = tuple(checks)
    unknown = sorted(set(checks) - set(INTEGRATOR_CHECKS))
    if unknown:
        raise ValueError(f"unknown integrator checks {unknown}; "
                         f"known: {', '.join(INTEGRATOR_CHECKS)}")
    sample = make0()
    declared = int(type(sample).order)
    per_step = int(type(sample).evaluations_per_step)
    for check in checks:
        if check == "order":
            _order(label, make0, declared)
        elif check == "evaluations":
            _evaluations(label, make0, per_step)
        elif check == "density":
            _density(label, make0)
        elif check == "restart":
            _restart(label, make0)
    return list(checks)


__all__ = ["INTEGRATOR_CHECKS", "OscillatorSystem", "check_integrator"]
