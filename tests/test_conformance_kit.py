"""The conformance kit catches real mistakes, and says what is wrong.

Each test breaks one property of a correct built-in component and checks
that the kit fails with a message naming that property.
"""

from __future__ import annotations

import attrs
import numpy as np
import pytest

from pysph_lite.boundaries import FixedWall
from pysph_lite.corrections import ShepardCorrection
from pysph_lite.density import ContinuityDensity
from pysph_lite.eos import LinearEOS
from pysph_lite.integrators import SymplecticEuler
from pysph_lite.kernels import CubicSpline
from pysph_lite.testing import (
    ConformanceError,
    check_boundary,
    check_correction,
    check_density_scheme,
    check_eos,
    check_integrator,
    check_kernel,
)


@attrs.frozen
class OffNormalisation(CubicSpline):
    """Normalisation 0.1 % too large."""

    def normalisation(self, dim):
        return 1.001 * super().normalisation(dim)


@attrs.frozen
class WrongGradientSign(CubicSpline):
    """dW/dr with the wrong sign."""

    def dshape(self, q):
        return -super().dshape(q)

    def shape_and_derivative(self, q):
        return self.shape(q), self.dshape(q)


@attrs.frozen
class LargerSupport(CubicSpline):
    """The cubic B-spline, non-zero up to 2h, declaring a support of 1.8h."""

    support = 1.8


@attrs.frozen
class ClaimsFourthOrder(CubicSpline):
    """A non-negative kernel declaring consistency order 3 (M2 = 0), which it cannot have."""

    consistency_order = 3


@attrs.frozen
class BrokenEvaluate(CubicSpline):
    """evaluate() (what simulations call) disagrees with W()."""

    def shape_and_derivative(self, q):
        f, df = super().shape_and_derivative(q)
        return 1.01 * f, df


@attrs.frozen
class NotMonotone(LinearEOS):
    """p = c² ρ0 (ρ/ρ0 - 1)²: decreasing below ρ0."""

    def pressure(self, rho):
        return self.c**2 * self.rho0 * (np.asarray(rho, float) / self.rho0 - 1.0) ** 2

    def sound_speed(self, rho):
        return np.full_like(np.asarray(rho, float), self.c)


@attrs.define
class EulerClaimingSecondOrder(SymplecticEuler):
    """A first-order scheme declaring order 2."""

    order = 2


@attrs.frozen
class ContinuityWrongSign(ContinuityDensity):
    """dρ/dt with the sign flipped."""

    def evaluate(self, ctx):
        return -super().evaluate(ctx)


@attrs.define(eq=False)
class LeakyWall(FixedWall):
    """Sets its own particles, and also slows the fluid next to it."""

    def set_velocity(self, ctx):
        super().set_velocity(ctx)
        near = np.flatnonzero(ctx.particles.fluid)[:5]
        ctx.particles.v[near] *= 0.5


@attrs.frozen
class ShepardClaimingGradients(ShepardCorrection):
    """Shepard values only, declaring first-order gradients."""

    gradient_order = 1


def test_kernel_normalisation_off_by_a_tenth_of_a_percent():
    with pytest.raises(ConformanceError, match=r"OffNormalisation.*∫ W dV = 1\.001.*normalisation"):
        check_kernel(OffNormalisation, max_examples=5)


def test_kernel_gradient_with_the_wrong_sign():
    with pytest.raises(ConformanceError, match=r"WrongGradientSign.*finite difference.*wrong sign"):
        check_kernel(WrongGradientSign, max_examples=5)


def test_kernel_support_larger_than_declared():
    with pytest.raises(ConformanceError,
                       match=r"LargerSupport.*beyond the declared support 1\.8 h.*larger than"):
        check_kernel(LargerSupport, max_examples=5)


def test_kernel_declaring_a_consistency_order_it_lacks():
    with pytest.raises(ConformanceError,
                       match=r"consistency_order = 3 but its moment ∫ \|x\|\^2 W dV"):
        check_kernel(ClaimsFourthOrder, max_examples=5)


def test_kernel_whose_evaluate_disagrees_with_W():
    with pytest.raises(ConformanceError, match="evaluate"):
        check_kernel(BrokenEvaluate, max_examples=5)


def test_eos_that_is_not_monotone():
    with pytest.raises(ConformanceError, match=r"NotMonotone: pressure is not monotone"):
        check_eos(NotMonotone, max_examples=20)


def test_integrator_of_lower_order_than_declared():
    with pytest.raises(ConformanceError,
                       match=r"EulerClaimingSecondOrder: observed order 1\.\d\d .* "
                             r"declares order 2"):
        check_integrator(EulerClaimingSecondOrder)


def test_integrator_with_wrong_evaluation_count():
    @attrs.define
    class Counted(SymplecticEuler):
        evaluations_per_step = 2

    with pytest.raises(ConformanceError, match="made 1 force evaluations"):
        check_integrator(Counted)


def test_density_scheme_with_the_wrong_sign():
    with pytest.raises(ConformanceError, match=r"ContinuityWrongSign.*differs from -ρ ∇·v"):
        check_density_scheme(ContinuityWrongSign, dims=(2,), max_examples=10)


def test_wall_that_changes_fluid_particles():
    with pytest.raises(ConformanceError, match=r"LeakyWall: set_velocity changed v of particle"):
        check_boundary(LeakyWall, max_examples=3)


def test_wall_that_does_not_continue_shear_fields():
    # Zero-velocity virtual particles (the seed paper's walls) do not continue even
    # a linear shear field: asking for degree 1 must fail.
    with pytest.raises(ConformanceError, match=r"FixedWall: the shear field .*degree 1"):
        check_boundary(FixedWall, reproduces=1, max_examples=3)


def test_correction_claiming_a_higher_order():
    with pytest.raises(ConformanceError, match=r"ShepardClaimingGradients.*= I fails"):
        check_correction(ShepardClaimingGradients, max_examples=5)
