"""Conformance checks for :class:`~pysph_lite.eos.EquationOfState` classes.

:func:`check_eos` verifies, for sound speeds from 10⁻⁷ to 10³ m/s and
reference densities from 1 to 10⁴ kg/m³:

``shape``
    ``pressure`` and ``sound_speed`` keep the shape of their input (scalars,
    1-D and 2-D arrays) and return finite values over ``[0.5, 2] ρ0``.
``monotone``
    p(ρ) is non-decreasing (a barotropic fluid that got softer as it is
    compressed would have an imaginary sound speed).
``sound_speed``
    ``sound_speed(ρ) > 0`` and ``sound_speed(ρ)² = dp/dρ`` (central
    difference, to 1e-6) across ``[0.5, 2] ρ0``.
``inverse``
    Where ``has_inverse``: ``density(pressure(ρ)) = ρ`` and
    ``pressure(density(p)) = p`` to 1e-9.
``input``
    ``c`` of 0, -1, NaN and inf is refused with ``ConfigurationError``
    naming ``c``.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import numpy as np
from hypothesis import given

from ..errors import ConfigurationError
from ._support import ConformanceError, factory_for, fail, hypothesis_settings
from .strategies import density_ratios, reference_densities, sound_speeds

EOS_CHECKS = ("shape", "monotone", "sound_speed", "inverse", "input")


def _make(make: Any, label: str, c: float, rho0: float) -> Any:
    try:
        return make(c=c, rho0=rho0)
    except ConfigurationError as exc:
        raise ConformanceError(f"{label}: refused valid c = {c!r}, rho0 = {rho0!r}: {exc}") from exc


def _shape(label: str, eos: Any, rho0: float) -> None:
    for rho in (np.float64(rho0), np.full(3, rho0), np.full((2, 3), rho0)):
        for what in ("pressure", "sound_speed"):
            out = np.asarray(getattr(eos, what)(rho))
            if out.shape != np.shape(rho):
                fail(label, f"{what} of an array of shape {np.shape(rho)} has shape {out.shape}")
    rho = np.linspace(0.5, 2.0, 31) * rho0
    for what in ("pressure", "sound_speed"):
        out = np.asarray(getattr(eos, what)(rho))
        if not np.all(np.isfinite(out)):
            fail(label, f"{what} is not finite for ρ in [0.5, 2] ρ0 (ρ0 = {rho0:g})")


def _monotone(label: str, eos: Any, rho0: float, ratios: list[float]) -> None:
    rho = np.sort(np.asarray(ratios)) * rho0
    p = np.asarray(eos.pressure(rho), float)
    drop = np.diff(p)
    tol = 1e-12 * max(float(np.max(np.abs(p))), 1e-300)
    bad = np.flatnonzero(drop < -tol)
    if bad.size:
        b = int(bad[0])
        fail(label, f"pressure is not monotone: p(ρ = {rho[b]:.6g}) = {p[b]:.6g} Pa but "
                    f"p(ρ = {rho[b + 1]:.6g}) = {p[b + 1]:.6g} Pa; a barotropic EOS must be "
                    "non-decreasing in ρ")


def _sound_speed(label: str, eos: Any, rho0: float, ratios: list[float]) -> None:
    rho = np.asarray(ratios) * rho0
    c = np.asarray(eos.sound_speed(rho), float)
    if np.any(~(c > 0)):
        b = int(np.flatnonzero(~(c > 0))[0])
        fail(label, f"sound_speed(ρ = {rho[b]:.6g}) = {c[b]!r}, must be > 0 "
                    "(it sets the CFL limit)")
    d = 1e-5 * rho
    slope = (np.asarray(eos.pressure(rho + d)) - np.asarray(eos.pressure(rho - d))) / (2 * d)
    # Central difference: truncation (δρ/ρ)² ~ 1e-10, round-off ~1e-16/1e-5 relative.
    if not np.allclose(c * c, slope, rtol=1e-6, atol=0):
        b = int(np.argmax(np.abs(c * c - slope) / np.abs(slope)))
        fail(label, f"sound_speed(ρ)² = {c[b] ** 2:.8g} but dp/dρ = {slope[b]:.8g} at "
                    f"ρ = {rho[b]:.6g}")


def _inverse(label: str, eos: Any, rho0: float, ratios: list[float]) -> None:
    rho = np.asarray(ratios) * rho0
    p = np.asarray(eos.pressure(rho), float)
    back = np.asarray(eos.density(p), float)
    if not np.allclose(back, rho, rtol=1e-9, atol=0):
        b = int(np.argmax(np.abs(back - rho)))
        fail(label, f"density(pressure(ρ)) = {back[b]:.10g} for ρ = {rho[b]:.10g}")
    again = np.asarray(eos.pressure(back), float)
    if not np.allclose(again, p, rtol=1e-9, atol=1e-9 * np.max(np.abs(p))):
        fail(label, "pressure(density(p)) != p")


def _bad_input(label: str, make: Any) -> None:
    for bad in (0.0, -1.0, float("nan"), float("inf")):
        try:
            make(c=bad)
        except ConfigurationError as exc:
            if "c must be" not in str(exc):
                fail(label, f"c = {bad} refused with a message that does not name c: {exc}")
        else:
            fail(label, f"c = {bad} was accepted; the sound speed must be a finite number > 0")


def check_eos(eos: Any, *, params: dict[str, Any] | None = None, max_examples: int | None = None,
              checks: Iterable[str] = EOS_CHECKS) -> list[str]:
    """Check an equation of state against the :class:`~pysph_lite.eos.EquationOfState` contract.

    ``eos`` is a class, a registered name or a factory ``(c=, rho0=) -> EOS``;
    ``params`` are further constructor arguments. Returns the checks run;
    raises :class:`~pysph_lite.testing.ConformanceError` on the first violation.
    """
    name, make = factory_for("eos", eos, params)
    label = f"EOS {name}"
    checks = tuple(checks)
    unknown = sorted(set(checks) - set(EOS_CHECKS))
    if unknown:
        raise ValueError(f"unknown EOS checks {unknown}; known: {', '.join(EOS_CHECKS)}")
    cfg = hypothesis_settings(max_examples)
    cs, rho0s, ratios = sound_speeds(), reference_densities(), density_ratios()
    done = []

    @cfg
    @given(c=cs, rho0=rho0s)
    def shape(c: float, rho0: float) -> None:
        _shape(label, _make(make, label, c, rho0), rho0)

    @cfg
    @given(c=cs, rho0=rho0s, r=ratios)
    def monotone(c: float, rho0: float, r: list[float]) -> None:
        _monotone(label, _make(make, label, c, rho0), rho0, r)

    @cfg
    @given(c=cs, rho0=rho0s, r=ratios)
    def sound_speed(c: float, rho0: float, r: list[float]) -> None:
        _sound_speed(label, _make(make, label, c, rho0), rho0, r)

    @cfg
    @given(c=cs, rho0=rho0s, r=ratios)
    def inverse(c: float, rho0: float, r: list[float]) -> None:
        _inverse(label, _make(make, label, c, rho0), rho0, r)

    runs = {"shape": shape, "monotone": monotone, "sound_speed": sound_speed, "inverse": inverse}
    for check in checks:
        if check == "inverse" and not getattr(_make(make, label, 1.0, 1000.0), "has_inverse",
                                              False):
            continue
        if check == "input":
            _bad_input(label, make)
        else:
            runs[check]()
        done.append(check)
    return done


__all__ = ["EOS_CHECKS", "check_eos"]
