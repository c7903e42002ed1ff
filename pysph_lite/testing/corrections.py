"""Conformance checks for :class:`~pysph_lite.corrections.KernelCorrection` classes.

:func:`check_correction` draws disordered particle sets (displacements of up
to 0.3 Δ, volumes varied by ±20 %), half of them cut by a plane so that the
supports near the cut are truncated as next to a wall, with
``h/Δ`` in [1.2, 2.0]. Up to the declared orders it checks, at **every**
particle and to round-off (1e-10):

``values`` -- ``value_order >= 0``: ``Σ_b V_b W̃_ab = 1``;
``value_order >= 1``: ``Σ_b V_b (x_b - x_a) W̃_ab = 0``.

``gradients`` -- ``gradient_order >= 1``:
``L_a Σ_b V_b ∇_a W_ab ⊗ (x_b - x_a) = I`` (the gradient of every linear
field is exact).

``local`` -- the factors are per particle (shape (N,), (N, d), (N, d, d)),
finite, and no neighbourhood that spans the dimensions is reported
degenerate. A particle whose kernel-weighted second moment of the neighbours'
offsets, ``Σ_b V_b F_ab (x_b - x_a) ⊗ (x_b - x_a)``, is singular to within
``SPANNING`` of its scale (e.g. one with a single neighbour, at a corner of a
cut set) may be reported degenerate, and the identities are checked only
where the correction reports none (it leaves such particles uncorrected).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Any

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from .. import registry
from ..eos.builtin import LinearEOS
from ._support import build_evaluation, factory_for, fail, hypothesis_settings
from .strategies import ParticleSet, disordered_particles

CORRECTION_CHECKS = ("local", "values", "gradients")

#: A neighbourhood spans the dimensions where the determinant of its weighted second moment
#: is above this share of its scale ``(trace/d)^d``: a thousand times the threshold below
#: which the built-in corrections leave a particle uncorrected
#: (:data:`~pysph_lite.corrections.base.DEGENERATE`), so that only clear cases are refused.
SPANNING = 1e-3


def _spanning(pairs: Any, vol: np.ndarray, n: int, dim: int) -> np.ndarray:
    """Whether each particle's neighbours span the dimensions (module docstring)."""
    w = np.abs(pairs.F)
    outer = np.einsum("kp,lp->pkl", pairs.dx, pairs.dx)
    M = np.zeros((n, dim, dim))
    np.add.at(M, pairs.i, (vol[pairs.j] * w)[:, None, None] * outer)
    np.add.at(M, pairs.j, (vol[pairs.i] * w)[:, None, None] * outer)
    scale = (np.trace(M, axis1=1, axis2=2) / dim) ** dim
    return np.abs(np.linalg.det(M)) > SPANNING * scale


def _dimension_run(corr: Any, k: Any, dim: int, label: str, checks: tuple[str, ...], cfg: Any
                   ) -> Callable[[], None]:
    """The hypothesis-driven correction check in one dimension."""
    vo, go = int(type(corr).value_order), int(type(corr).gradient_order)

    @cfg
    @given(ps=disordered_particles(dim), ratio=st.floats(1.2, 2.0))
    def run(ps: ParticleSet, ratio: float) -> None:
        p = ps.particles
        n = p.n
        h = ratio * ps.spacing * 2.0 / k.support
        ctx = build_evaluation(p, k, h, LinearEOS(c=1.0, rho0=1000.0))
        pairs = ctx.pairs
        f = corr.factors(ctx)
        where = "a set cut by a wall" if ps.cut else "a disordered set"
        if "local" in checks:
            if np.shape(f.alpha) != (n,) or not np.all(np.isfinite(f.alpha)):
                fail(label, f"alpha must be finite with shape ({n},), got {np.shape(f.alpha)}")
            if f.beta is not None and np.shape(f.beta) != (n, dim):
                fail(label, f"beta must have shape ({n}, {dim}), got {np.shape(f.beta)}")
            if f.L is not None and (np.shape(f.L) != (n, dim, dim)
                                    or not np.all(np.isfinite(f.L))):
                fail(label, f"L must be finite with shape ({n}, {dim}, {dim})")
            if f.ok is not None:
                bad = np.flatnonzero(~np.asarray(f.ok, bool)
                                     & _spanning(pairs, p.m / p.rho, n, dim))
                if bad.size:
                    fail(label, f"particles {bad[:10].tolist()} of {where} reported degenerate "
                                "(their neighbours span the dimensions)")
        # the identities where the correction applies (it leaves degenerate ones uncorrected)
        on = np.ones(n, bool) if f.ok is None else np.asarray(f.ok, bool)
        if "values" in checks and vo >= 0:
            one = f.interpolate(pairs, p.rho, p.m, np.ones(n))[on]
            err = float(np.max(np.abs(one - 1.0), initial=0.0))
            if err > 1e-10:
                fail(label, f"Σ_b V_b W̃_ab = 1 fails by {err:.3e} on {where} "
                            f"(declares value_order = {vo})")
            if vo >= 1:
                xi = f.interpolate(pairs, p.rho, p.m, p.x)[on]
                err = float(np.max(np.abs(xi - p.x[on]), initial=0.0)) / ps.spacing
                if err > 1e-10:
                    fail(label, f"Σ_b V_b (x_b - x_a) W̃_ab = 0 fails by {err:.3e} Δ on {where} "
                                f"(declares value_order = {vo})")
        if "gradients" in checks and go >= 1:
            G = f.gradient(pairs, p.rho, p.m, p.x)[on]
            err = float(np.max(np.abs(G - np.eye(dim)), initial=0.0))
            if err > 1e-10:
                fail(label, f"L_a Σ_b V_b ∇W_ab ⊗ (x_b - x_a) = I fails by {err:.3e} on {where} "
                            f"(declares gradient_order = {go})")

    return run


def check_correction(correction: Any, *, params: dict[str, Any] | None = None,
                     kernel: Any = "cubic_spline", dims: Iterable[int] = (1, 2, 3),
                     max_examples: int | None = None,
                     checks: Iterable[str] = CORRECTION_CHECKS) -> list[str]:
    """Check a kernel correction against the
    :class:`~pysph_lite.corrections.KernelCorrection` contract on disordered particles."""
    name, make = factory_for("corrections", correction, params)
    corr = make()
    kcls = registry.get("kernels", kernel) if isinstance(kernel, (str, type)) else type(kernel)
    cfg = hypothesis_settings(max_examples)
    checks = tuple(checks)
    done = []
    for dim in dims:
        _dimension_run(corr, kcls(dim=dim), dim, f"correction {name} (dim={dim})", checks, cfg)()
        done.append(f"consistency[dim={dim}]")
    return done


__all__ = ["CORRECTION_CHECKS", "check_correction"]
