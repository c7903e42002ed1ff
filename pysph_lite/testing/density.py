"""Conformance checks for :class:`~pysph_lite.density.DensityScheme` classes.

:func:`check_density_scheme` evaluates the scheme on periodic particle sets
(so no boundary enters) with the cubic B-spline, or the kernel given, at a
support radius of 4.4 spacings (the seed paper's h = 2.2 Δ; 3 spacings in 3-D):

``shape``
    The result has shape (N,) and is finite, on regular and disordered sets.
``invariance``
    Translating the whole periodic set, or permuting its particles, changes
    the result only by the translation / permutation (to 1e-10).
``uniform`` (summation schemes)
    On a regular lattice with m = ρ0 Δ^d the density is ρ0 within the
    kernel's partition-of-unity error (5e-3), and it is > 0 on disordered sets.
``galilean`` (integrated schemes)
    dρ/dt = 0 for a uniform velocity, on disordered sets (to round-off).
``divergence`` (integrated schemes)
    For a linear velocity ``v = A x`` on a regular lattice, dρ/dt = -ρ tr(A)
    at particles a support radius from the edges, within 2 % of
    ρ0 Σ|A_kl| (the error is Σ (B - I)_kl A_lk with B the lattice's
    first-moment matrix, whose entries are within 1 % of I for the cubic
    B-spline at a support radius of 3 Δ).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Any

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from .. import registry
from ..eos.builtin import LinearEOS
from ..kernels.base import Kernel
from ..particles import Particles
from ._support import build_evaluation, factory_for, fail, hypothesis_settings
from .strategies import ParticleSet, disordered_particles, lattices

DENSITY_CHECKS = ("shape", "invariance", "uniform", "galilean", "divergence")


#: Support radius in spacings: the seed paper's h = 2.2 Δ in 1-2-D; in 3-D 3 Δ
#: (cubic B-spline h = 1.5 Δ, partition-of-unity error 1.3e-3) keeps the sets small.
REACH = {1: 4.4, 2: 4.4, 3: 3.0}


def _evaluate(scheme: Any, ps: ParticleSet, kernel: Kernel, v: np.ndarray | None = None
              ) -> np.ndarray:
    p = ps.particles
    if v is not None:
        p.v[:] = v
    h = REACH[p.dim] * ps.spacing / kernel.support
    ctx = build_evaluation(p, kernel, h, LinearEOS(c=1.0, rho0=1000.0), box=ps.box)
    return np.asarray(scheme.evaluate(ctx), float)


def _permuted(ps: ParticleSet, perm: np.ndarray, shift: np.ndarray | None = None) -> ParticleSet:
    p = ps.particles
    x = p.x[perm].copy()
    if shift is not None:
        x = np.mod(x + shift, ps.box.length)
    q = Particles(x=x, v=p.v[perm].copy(), m=p.m[perm].copy(), rho=p.rho[perm].copy(),
                  fluid=p.fluid[perm].copy())
    return ParticleSet(q, ps.spacing, ps.box, ps.interior)


def _dimension_runs(obj: Any, k: Kernel, dim: int, label: str, cfg: Any
                    ) -> dict[str, Callable[[], None]]:
    """The hypothesis-driven density checks in one dimension, keyed by name."""
    integrated = bool(type(obj).integrated)
    sets = st.one_of(lattices(dim, periodic=True), disordered_particles(dim, periodic=True))

    @cfg
    @given(ps=sets)
    def shape(ps: ParticleSet) -> None:
        out = _evaluate(obj, ps, k)
        n = ps.particles.n
        if out.shape != (n,):
            fail(label, f"evaluate returned shape {out.shape}, expected ({n},)")
        if not np.all(np.isfinite(out)):
            fail(label, "evaluate returned non-finite values")
        if not integrated and np.any(out <= 0):
            fail(label, f"summation density {out.min():.4g} <= 0 on a particle set")

    @cfg
    @given(ps=disordered_particles(dim, periodic=True), seed=st.integers(0, 2**32 - 1))
    def invariance(ps: ParticleSet, seed: int) -> None:
        rng = np.random.default_rng(seed)
        n = ps.particles.n
        v = rng.normal(size=(n, dim))
        base = _evaluate(obj, ps, k, v)
        perm = rng.permutation(n)
        shift = rng.uniform(0, 1, dim) * ps.box.length
        moved = _evaluate(obj, _permuted(ps, perm, shift), k, v[perm])
        scale = max(float(np.max(np.abs(base))), 1e-300)
        if not np.allclose(moved, base[perm], rtol=1e-10, atol=1e-10 * scale):
            fail(label, "translating and re-numbering the particles changed the result by "
                        f"up to {np.max(np.abs(moved - base[perm])):.3e} (of {scale:.3e})")

    @cfg
    @given(ps=lattices(dim, periodic=True))
    def uniform(ps: ParticleSet) -> None:
        rho = _evaluate(obj, ps, k)
        err = float(np.max(np.abs(rho / 1000.0 - 1.0)))
        if err > 5e-3:
            fail(label, f"on a regular lattice with m = ρ0 Δ^d the density is off by "
                        f"{100 * err:.3f} % of ρ0 (allowed: the partition-of-unity error, 0.5 %)")

    @cfg
    @given(ps=disordered_particles(dim, periodic=True),
           U=st.lists(st.floats(-1, 1), min_size=dim, max_size=dim))
    def galilean(ps: ParticleSet, U: list[float]) -> None:
        v = np.broadcast_to(np.asarray(U), (ps.particles.n, dim)).copy()
        rate = _evaluate(obj, ps, k, v)
        bound = 1e-10 * 1000.0 * (np.linalg.norm(U) + 1e-300) / ps.spacing
        if np.max(np.abs(rate)) > bound:
            fail(label, f"dρ/dt = {np.max(np.abs(rate)):.3e} kg/m³/s for a uniform velocity "
                        f"{U}; it must be 0 (Galilean invariance)")

    @cfg
    @given(ps=lattices(dim, margin=REACH[dim], counts={1: (24,), 2: (14, 14), 3: (8, 8, 8)}[dim]),
           A=st.lists(st.floats(-1, 1), min_size=dim * dim, max_size=dim * dim).filter(
               lambda a: np.max(np.abs(a)) > 1e-3))
    def divergence(ps: ParticleSet, A: list[float]) -> None:
        Am = np.asarray(A).reshape(dim, dim)
        v = ps.particles.x @ Am.T
        rate = _evaluate(obj, ps, k, v)[ps.interior]
        exact = -ps.particles.rho[ps.interior] * np.trace(Am)
        err = float(np.max(np.abs(rate - exact))) / (1000.0 * np.sum(np.abs(Am)))
        if err > 0.02:
            fail(label, f"dρ/dt differs from -ρ ∇·v by {100 * err:.2f} % of ρ0 Σ|A_kl| for the "
                        f"linear field v = A x, A = {np.round(Am, 4).tolist()} "
                        "(sign or scale error?)")

    return {"shape": shape, "invariance": invariance, "uniform": uniform,
            "galilean": galilean, "divergence": divergence}


def check_density_scheme(scheme: Any, *, params: dict[str, Any] | None = None,
                         kernel: Any = "cubic_spline", dims: Iterable[int] = (1, 2, 3),
                         max_examples: int | None = None,
                         checks: Iterable[str] = DENSITY_CHECKS) -> list[str]:
    """Check a density scheme against the :class:`~pysph_lite.density.DensityScheme` contract.

    ``scheme`` is a class, a registered name or a factory; ``kernel`` a
    registered kernel name or class used for the sums. Returns the checks run.
    """
    name, make = factory_for("density", scheme, params)
    label0 = f"density scheme {name}"
    obj = make()
    integrated = bool(type(obj).integrated)
    kcls = registry.get("kernels", kernel) if isinstance(kernel, (str, type)) else type(kernel)
    cfg = hypothesis_settings(max_examples)
    checks = tuple(checks)
    unknown = sorted(set(checks) - set(DENSITY_CHECKS))
    if unknown:
        raise ValueError(f"unknown density checks {unknown}; known: {', '.join(DENSITY_CHECKS)}")
    done: list[str] = []
    for dim in dims:
        runs = _dimension_runs(obj, kcls(dim=dim), dim, f"{label0} (dim={dim})", cfg)
        for check in checks:
            if check == "uniform" and integrated:
                continue
            if check in ("galilean", "divergence") and not integrated:
                continue
            runs[check]()
            done.append(f"{check}[dim={dim}]")
    return done


__all__ = ["DENSITY_CHECKS", "check_density_scheme"]
