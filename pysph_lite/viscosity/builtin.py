"""Viscous terms: the paper's strain-rate form (eqs. 12-13) and Morris et al. (1997)."""

from __future__ import annotations

from typing import Any

import attrs
import numpy as np

from ..context import Evaluation
from ..corrections.base import KernelCorrection
from ..errors import ConfigurationError
from ..validators import non_negative, positive
from .base import ViscosityModel


def velocity_gradient(ctx: Evaluation) -> np.ndarray:
    """``G[a, k, l] ≈ ∂v_l/∂x_k`` at every particle, shape (N, d, d), 1/s.

    ``G_a = Σ_b (m_b/ρ_b) (v_b - v_a) ⊗ ∇_a W_ab``: the sums of eq. (13).
    """
    pairs, p = ctx.pairs, ctx.particles
    d = p.dim
    vij = pairs.difference(p.v)
    # (v_b - v_a) ⊗ ∇_a W_ab = -v_ab ⊗ ∇W: symmetric under a <-> b.
    outer = -(pairs.gradW[:, None, :] * vij[None, :, :]).reshape(d * d, -1)
    return pairs.volume_sum(outer, p.rho, symmetric=True).reshape(-1, d, d)


def strain_rate_tensor(G: np.ndarray, trace_factor: float) -> np.ndarray:
    """``ε_kl = G_kl + G_lk - trace_factor δ_kl tr(G)`` (eq. 13), shape (N, d, d)."""
    eps = G + np.swapaxes(G, 1, 2)
    div = np.trace(G, axis1=1, axis2=2)
    idx = np.arange(G.shape[1])
    eps[:, idx, idx] -= trace_factor * div[:, None]
    return eps


def _check_correction(inst: Any, attr: Any, value: Any) -> None:
    """None, a registered correction name, or a KernelCorrection instance."""
    if value is None or isinstance(value, KernelCorrection):
        return
    if isinstance(value, str):
        from .. import registry

        registry.get("corrections", value)  # names the available ones if unknown
        return
    raise ConfigurationError(
        f"{type(inst).__name__}.{attr.name}: correction must be None, a registered correction "
        f"name or a KernelCorrection, got {value!r}")


def _resolve_correction(value: KernelCorrection | str | None) -> KernelCorrection | None:
    if isinstance(value, str):
        from .. import registry

        return registry.create("corrections", value)
    return value


@attrs.frozen
class StrainRateViscosity(ViscosityModel):
    """The seed paper's viscous term: strain rate first (eq. 13), then its divergence (eq. 12).

    ``Dv_a/Dt += Σ_b m_b (μ ε_a/ρ_a² + μ ε_b/ρ_b²) · ∇_a W_ab``. Only first
    kernel derivatives appear. Boundary conditions may replace the velocity
    gradient of their virtual particles
    (``BoundaryCondition.set_velocity_gradient``) between the two passes.

    Parameters
    ----------
    trace_factor:
        Coefficient of ``δ_ij ∇·v`` in eq. (13): 2/3 as printed.
    correction:
        Kernel correction (a :mod:`pysph_lite.corrections` name or instance)
        applied to the velocity gradient of every particle after the sums of
        eq. (13), ``G_a <- L_a G_a``; None (default) uses eq. (13) as printed.
        The second pass (eq. 12) stays uncorrected so that the pair forces
        remain antisymmetric and momentum is conserved.
    """

    trace_factor: float = attrs.field(default=2.0 / 3.0, validator=non_negative)
    correction: KernelCorrection | str | None = attrs.field(default=None,
                                                           validator=_check_correction)

    @property
    def kernel_correction(self) -> KernelCorrection | None:
        """The correction as a component (a name is looked up in the registry)."""
        return _resolve_correction(self.correction)

    def strain_rate(self, ctx: Evaluation) -> np.ndarray:
        """ε at every particle after the boundary conditions' corrections, (N, d, d), 1/s."""
        G = velocity_gradient(ctx)
        correction = self.kernel_correction
        if correction is not None:
            p = ctx.particles
            G = correction.factors(ctx.pairs, p.rho, p.m).correct_gradient(G)
        for bc in ctx.boundaries:
            bc.set_velocity_gradient(ctx, G)
        return strain_rate_tensor(G, self.trace_factor)

    def acceleration(self, ctx: Evaluation) -> np.ndarray:
        pairs, p = ctx.pairs, ctx.particles
        d = p.dim
        tau = self.mu * self.strain_rate(ctx) / (p.rho * p.rho)[:, None, None]
        # (τ_a + τ_b)·∇_a W_ab, component k: Σ_l (τ_a + τ_b)_kl ∂_l W; antisymmetric.
        q = np.zeros((d, pairs.count))
        for k in range(d):
            for l_ in range(d):
                tkl = np.ascontiguousarray(tau[:, k, l_])
                q[k] += (tkl[pairs.i] + tkl[pairs.j]) * pairs.gradW[l_]
        return pairs.mass_sum(q, symmetric=False)


@attrs.frozen
class CorrectedStrainRateViscosity(StrainRateViscosity):
    """:class:`StrainRateViscosity` with the first-order gradient correction by default.

    The velocity gradient of eq. (13) is multiplied by the inverse first-moment
    matrix, ``G_a <- B_a⁻¹ G_a`` (:class:`~pysph_lite.corrections.GradientCorrection`),
    so the strain rate of any linear velocity field is exact for any particle
    arrangement, next to walls and for disordered particles. Other corrections:
    ``StrainRateViscosity(correction=...)``.
    """

    # Not a constructor parameter: the class *is* the corrected scheme (a configuration
    # that swaps it in must not inherit another model's ``correction = None``).
    correction: KernelCorrection | str | None = attrs.field(default="gradient", init=False)


@attrs.frozen
class MorrisViscosity(ViscosityModel):
    """Laplacian form of Morris, Fox & Zhu (1997), J. Comput. Phys. 136:214, eq. (8)

    ``Dv_a/Dt += Σ_b m_b (μ_a + μ_b) x_ab·∇_a W_ab / (ρ_a ρ_b (r_ab² + η²)) v_ab``.

    Parameters
    ----------
    eta:
        Regularisation η in units of h. Morris et al. take η = 0.1 h; with
        h = 2.2 Δx that lowers the nearest neighbours' weight by 5 % and the
        effective viscosity by about 1 %, so the default is 10⁻³ (pairs never
        coincide, so η only guards against r = 0).
    """

    eta: float = attrs.field(default=1e-3, validator=positive)

    def acceleration(self, ctx: Evaluation) -> np.ndarray:
        pairs, p = ctx.pairs, ctx.particles
        eta2 = (self.eta * ctx.h) ** 2
        fac = (2.0 * self.mu) * pairs.r * pairs.dWdr / (
            p.rho[pairs.i] * p.rho[pairs.j] * (pairs.r * pairs.r + eta2))
        return pairs.mass_sum(fac * pairs.difference(p.v), symmetric=False)


__all__ = ["CorrectedStrainRateViscosity", "MorrisViscosity", "StrainRateViscosity",
           "strain_rate_tensor", "velocity_gradient"]
