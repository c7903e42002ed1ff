"""Summation density (eq. 11) and continuity density."""

from __future__ import annotations

import attrs
import numpy as np

from ..context import Evaluation
from .base import DensityScheme


@attrs.frozen
class SummationDensity(DensityScheme):
    """``ρ_a = Σ_b m_b W_ab``, the self term included (eq. 11)."""

    integrated = False

    def evaluate(self, ctx: Evaluation) -> np.ndarray:
        pairs, m = ctx.pairs, ctx.particles.m
        return m * pairs.W0 + pairs.mass_sum(pairs.W, symmetric=True)


@attrs.frozen
class ContinuityDensity(DensityScheme):
    """``dρ_a/dt = Σ_b m_b (v_a - v_b) · ∇_a W_ab``."""

    integrated = True

    def evaluate(self, ctx: Evaluation) -> np.ndarray:
        pairs, p = ctx.pairs, ctx.particles
        vdotg = np.einsum("kp,kp->p", pairs.difference(p.v), pairs.gradW)
        # v_ab·∇_a W_ab is symmetric under a <-> b (both factors flip sign).
        return pairs.mass_sum(vdotg, symmetric=True)


__all__ = ["ContinuityDensity", "SummationDensity"]
