"""The conformance kit catches real mistakes, and says what is wrong.

Each test breaks one property of a correct built-in component and checks
that the kit fails with a message naming that property.
"""

from __future__ import annotations

import math

import attrs
import numpy as np
import pytest

from pysph_lite.boundaries import FixedWall
from pysph_lite.cases.base import CaseSize, ValidationRun
from pysph_lite.cases.poiseuille import PoiseuilleCase
from pysph_lite.corrections import GradientCorrection, ShepardCorrection
from pysph_lite.density import ContinuityDensity, DensityScheme
from pysph_lite.eos import LinearEOS
from pysph_lite.integrators import SymplecticEuler
from pysph_lite.kernels import CubicSpline, Kernel
from pysph_lite.pipeline.terms import Term
from pysph_lite.testing import (
    ConformanceError,
    check_boundary,
    check_case,
    check_correction,
    check_density_scheme,
    check_eos,
    check_integrator,
    check_kernel,
    check_mirrored,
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
class GradientGivingUp(GradientCorrection):
    """The gradient correction, reporting every particle degenerate."""

    def factors(self, ctx):
        f = super().factors(ctx)
        return attrs.evolve(f, ok=np.zeros_like(f.ok))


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
    # W is cut off at the declared 1.8 h, where the cubic's shape is still 2e-3 of its peak.
    with pytest.raises(ConformanceError,
                       match=r"LargerSupport.*at r = 1\.8 \(1 - 1e-6\) h \(h = .*declared "
                             r"support 1\.8 h.*support is larger than declared"):
        check_kernel(LargerSupport, max_examples=5)


@attrs.frozen
class NaturalQuintic(Kernel):
    """The quintic B-spline as a user writes it: no cut-off of its own."""

    support = 3.0
    constant_3d = 1.0 / (120.0 * math.pi)

    def shape(self, q):
        return (np.clip(3 - q, 0, None) ** 5 - 6 * np.clip(2 - q, 0, None) ** 5
                + 15 * np.clip(1 - q, 0, None) ** 5)

    def dshape(self, q):
        return -5 * (np.clip(3 - q, 0, None) ** 4 - 6 * np.clip(2 - q, 0, None) ** 4
                     + 15 * np.clip(1 - q, 0, None) ** 4)

    def normalisation(self, dim):
        return {1: 1 / 120, 2: 7 / (478 * math.pi), 3: self.constant_3d}[dim]


@attrs.frozen
class QuinticWrong3D(NaturalQuintic):
    """The same with the 3-D constant 3/(359π) for 1/(120π) = 3/(360π)."""

    constant_3d = 3.0 / (359.0 * math.pi)


@attrs.frozen
class OverridesWithoutCut(CubicSpline):
    """W overridden from the shape alone, dropping the base class's cut-off on r."""

    def W(self, r, h):
        return self.sigma / h**self.dim * self.shape(np.asarray(r, float) / h) + 1e-300


def test_a_kernel_at_r_equal_support_h_is_zero_whatever_q_rounds_to():
    # r = 3h gives r/h just below 3 for some h: the shape then is (3 - q)^5 ~ 1e-78, not 0.
    hs = [h for h in np.geomspace(1e-4, 10.0, 2000) if (3.0 * h) / h < 3.0]
    assert len(hs) > 50
    for dim in (1, 2, 3):
        k = NaturalQuintic(dim=dim)
        r = 3.0 * np.asarray(hs)
        for h, rr in zip(hs, r, strict=True):
            assert k.W(rr, h) == 0 and k.dWdr(rr, h) == 0
            w, dw = k.evaluate(np.array([rr]), h)
            assert w[0] == 0 and dw[0] == 0
        # inside the support nothing changes: the values are the shape's, bit for bit
        q = np.linspace(0.0, 2.999, 50)
        assert np.array_equal(k.W(q * 0.7, 0.7), k.sigma / 0.7**dim * k.shape(q * 0.7 / 0.7))


def test_a_natural_quintic_passes_the_kit():
    check_kernel(NaturalQuintic, max_examples=40)
    # h-scaling at r = 3h, where r/h = 3 - 4e-16 is inside and r = 3h is not (found by
    # hypothesis): the two sides differ by 2.5e-80, a round-off, not a scaling error
    from pysph_lite.testing.kernels import _scaling

    _scaling("NaturalQuintic", NaturalQuintic(dim=2), 1.7782794100389228, np.array([3.0]))


def test_the_natural_quintic_with_a_wrong_3d_constant_fails_on_its_integral():
    check_kernel(QuinticWrong3D, dims=(1, 2), max_examples=10)
    with pytest.raises(ConformanceError, match=r"QuinticWrong3D \(dim=3\): ∫ W dV = 1\.00278"):
        check_kernel(QuinticWrong3D, dims=(3,), max_examples=10)


def test_an_override_that_drops_the_cut_off_is_named():
    with pytest.raises(ConformanceError,
                       match=r"OverridesWithoutCut.*>= support·h = 2\.0 × .* overrides W, dWdr "
                             r"or evaluate without that cut-off"):
        check_kernel(OverridesWithoutCut, dims=(2,), checks=["support"], max_examples=5)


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


def test_correction_degenerate_only_where_the_neighbours_do_not_span():
    # A corner particle of a cut set with one neighbour has a singular moment matrix: the
    # gradient correction leaves it uncorrected and says so, which the kit accepts (it
    # checks the identities on the others); reporting particles whose neighbours span the
    # dimensions degenerate is refused.
    from pysph_lite import Particles
    from pysph_lite.testing import build_evaluation
    from pysph_lite.testing.corrections import _spanning

    x = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0], [2.0, 0.5], [4.4, 0.5]])
    p = Particles(x=x, v=np.zeros_like(x), m=np.full(6, 1000.0), rho=np.full(6, 1000.0),
                  fluid=np.ones(6, bool))
    ctx = build_evaluation(p, CubicSpline(dim=2), 1.25, LinearEOS(c=1.0, rho0=1000.0))
    assert _spanning(ctx.pairs, p.m / p.rho, 6, 2).tolist() == [True] * 5 + [False]
    assert GradientCorrection().factors(ctx).ok.tolist() == [True] * 5 + [False]
    assert check_correction(GradientCorrection, dims=(2,), max_examples=10)
    with pytest.raises(ConformanceError, match=r"GradientGivingUp.*reported degenerate "
                                               r"\(their neighbours span the dimensions\)"):
        check_correction(GradientGivingUp, dims=(2,), max_examples=5)


@pytest.mark.parametrize("kernel", ["cubic_spline", "quintic_spline", "wendland_c4"])
@pytest.mark.parametrize("h_factor", [1.0, 1.5, 2.2])
def test_h_factor_means_h_over_spacing_in_the_kit_and_the_cases(kernel, h_factor):
    from pysph_lite.cases.poiseuille import PoiseuilleCase
    from pysph_lite.testing import channel

    case = PoiseuilleCase(preset="morris", ny=30, nx=30, kernel=kernel, h_factor=h_factor)
    sim = case.build()
    ch = channel(kernel, h_factor=h_factor, spacing=case.spacing)
    assert ch.h == sim.h == h_factor * case.spacing
    assert ch.kernel.radius(ch.h) == sim.kernel.radius(sim.h)


def test_the_kit_channel_defaults_to_the_cubic_reach_for_every_kernel():
    from pysph_lite.testing import channel

    for kernel in ("cubic_spline", "quintic_spline", "wendland_c4"):
        ch = channel(kernel)
        assert ch.kernel.radius(ch.h) == pytest.approx(4.4 * ch.spacing, rel=1e-15)
    assert channel().h == 2.2 * 1e-3


@attrs.frozen
class UnseededCase(PoiseuilleCase):
    """Jitters its particles with an unseeded generator: every build differs."""

    def build(self):
        sim = super().build()
        fl = sim.particles.fluid
        sim.particles.x[fl] += np.random.default_rng().uniform(-1e-9, 1e-9, (fl.sum(), 2))
        return sim


@attrs.frozen
class WrongSize(PoiseuilleCase):
    """size() forgets the wall particles."""

    def size(self):
        return CaseSize(particles=self.nx * self.ny, dim=2)


@attrs.frozen
class RefineChangesH(PoiseuilleCase):
    """refine() keeps h instead of h/Δ."""

    def refine(self, factor):
        fine = super().refine(factor)
        return attrs.evolve(fine, h_factor=self.choice("h_factor") * factor)


@attrs.frozen
class UnknownMetric(PoiseuilleCase):
    """A validation run measuring a metric errors() does not report."""

    @classmethod
    def validation(cls):
        return (ValidationRun("default", 0.1, "l3", 1e-3, "no such metric"),)


@attrs.frozen
class NegativeError(PoiseuilleCase):
    """An 'error' that can be negative."""

    def errors(self, sim):
        return {**super().errors(sim), "bias": -1.0}


@attrs.frozen
class LateReports(PoiseuilleCase):
    """Report times that all lie beyond the default run."""

    report_times = (5.0, 10.0)


@attrs.frozen
class UnsortedReports(PoiseuilleCase):
    """Report times out of order."""

    report_times = (0.5, 0.2)


SMALL = {"ny": 11, "nx": 11}


@pytest.mark.parametrize(("cls", "message"), [
    (UnseededCase, r"UnseededCase \(preset 'default'\): building twice gives different states"),
    (WrongSize, r"size\(\) says 121 particles in 2-D but build\(\) made 187"),
    (RefineChangesH, r"refine\(2\) changes h/Δ from 1\.5 to 3"),
    (UnknownMetric, r"measures 'l3', which errors\(\) does not report"),
    (NegativeError, r"'bias' = -1\.0 is not a finite number >= 0"),
    (LateReports, r"report_times must be .* the first within the default run"),
    (UnsortedReports, r"report_times must be increasing"),
])
def test_case_mistakes(cls, message):
    with pytest.raises(ConformanceError, match=message):
        check_case(cls, params=SMALL, presets=["default"])


# ---- a term that claims to be mirrored ------------------------------------------------
def lopsided_pair(i, j, dx, r, W, F, P, prm, acc):
    acc[i, 0] += W * P.V[j]
    acc[j, 0] += 2.0 * W * P.V[i]  # not the mirror image of the line above


def copy_end(i, P, prm, acc):
    P.rho[i] = acc[i, 0]


@attrs.frozen
class LopsidedDensity(DensityScheme):
    """A summation that claims to be mirrored and is not."""

    def terms(self, setup):
        return (Term("lopsided sum", "density", pair=lopsided_pair, end=copy_end, width=1,
                     mirrored=True),)


def test_a_term_that_is_not_mirrored_is_caught():
    with pytest.raises(ConformanceError,
                       match=r"lopsided sum.*differs between the gather and the pair sweep"):
        check_mirrored(LopsidedDensity(), dims=(2,), max_examples=1)
