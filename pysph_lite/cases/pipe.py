"""Start-up Hagen-Poiseuille flow in a circular pipe: the 3-D counterpart of the seed case.

Fluid at rest in a pipe of radius ``R`` whose axis is the x axis (centred at
``y = z = 0``, periodic along x); a body force ``F`` along +x starts at
``t = 0``. The exact solution (e.g. Batchelor 1967, section 4.3; the
Fourier-Bessel series of the start-up flow) is

    v_x(r, t) = F R²/(4ν) [1 - (r/R)² - Σ_n 8 J0(λ_n r/R) / (λ_n³ J1(λ_n)) exp(-λ_n² ν t/R²)]

with λ_n the zeros of J0 and ``v0 = F R²/(4ν)`` the steady centre-line
velocity; errors are relative to v0. With the seed paper's values (R = 0.5 mm,
ν = 10⁻⁶ m²/s, F = 2·10⁻⁴ m/s²) the viscous time R²/ν is 0.25 s and the
flow is steady to 10⁻¹⁰ at t = 1 s.

The pipe's set-up
-----------------
``Domain(InfiniteCylinder(R), periodic={0: (0, n_x Δ)})`` discretised at
``Δ = 2R/n`` (:mod:`pysph_lite.geometry`): the lattice is symmetric about the
axis, and the wall particles fill the kernel's reach outside the pipe, each
with its nearest point on the pipe's surface, so the quadratic wall
extrapolation (``mls_wall``,
:class:`~pysph_lite.boundaries.walls.ExtrapolatedWall`) continues the
velocity to the curved wall exactly for the steady parabola, as on the
channel's flat plates. The presets and components are the channel cases'
(:data:`~pysph_lite.cases.channel.CHANNEL_PRESETS`), ``default`` and ``morris``
(both with ``mls_wall``); ``default`` is the consistent one (quadratic-fit
divergence and Laplacian). The flow is along the wall, so the lattice needs
no packing: the pressure stays uniform and the particles only slide along x.
The pipe wall carries a surface quadrature (points on the circle at every
lattice layer), so ``forces.csv`` holds the wall's shear force, which at
steady state balances the body force ``ρ F π R² L_x``.

Outputs: ``profiles.csv`` with ``t, x, y, z, vx`` of every fluid particle at
the report times; ``summary.json`` with ``radius``, ``nu`` and ``F`` (SI
units) besides the errors.
"""

from __future__ import annotations

import math
from functools import cache
from pathlib import Path
from typing import Any, ClassVar

import attrs
import numpy as np

from .. import registry
from ..boundaries.base import make_wall
from ..boundaries.periodic import PeriodicBoundary
from ..errors import ConfigurationError
from ..forces import SurfaceQuadrature
from ..geometry import Domain, InfiniteCylinder
from ..simulation import Simulation
from ..validators import (
    int_at_least,
    optional_positive,
    positive,
    registered,
    unit_interval,
)
from .base import CaseSize, LatticeCase, ValidationRun, l2_linf
from .channel import CHANNEL_PRESET_DESCRIPTIONS, CHANNEL_PRESETS

#: Times (s) of the seed paper's profiles; 1 s is steady state.
REPORT_TIMES = (0.0225, 0.045, 0.1125, 1.0)


@cache
def _bessel_zeros(count: int) -> tuple[np.ndarray, np.ndarray]:
    """The first ``count`` zeros λ_n of J0 and J1(λ_n)."""
    from scipy.special import j1, jn_zeros

    lam = jn_zeros(0, count)
    return lam, j1(lam)


def pipe_velocity(r: np.ndarray, t: float, *, R: float, nu: float, F: float,
                  tol: float = 1e-13) -> np.ndarray:
    """Exact start-up Hagen-Poiseuille velocity v_x(r, t), m/s (module docstring).

    The terms fall like ``e^{-λ_n² τ}`` (``τ = ν t/R²``, ``λ_n ≈ (n - 1/4) π``); the
    series is summed until that factor is below ``tol``. The fluid is at rest at t = 0.
    """
    from scipy.special import j0

    r = np.asarray(r, dtype=float)
    if t < 0:
        raise ConfigurationError(f"t must be >= 0, got {t!r}")
    if t == 0:
        return np.zeros_like(r)
    tau = nu * t / (R * R)
    # Terms fall like e^{-λ² τ} with λ_n ≈ (n - 1/4) π: enough terms for e^{-λ² τ} <= tol.
    count = max(8, math.ceil(math.sqrt(-math.log(tol) / tau) / math.pi + 2))
    lam, j1_lam = _bessel_zeros(count)
    s = r / R
    coeff = 8.0 / (lam**3 * j1_lam) * np.exp(-lam * lam * tau)
    series = j0(np.multiply.outer(s, lam)) @ coeff
    return F * R * R / (4.0 * nu) * (1.0 - s * s - series)


@attrs.frozen
class PipeCase(LatticeCase):
    """Start-up Hagen-Poiseuille flow in a periodic circular pipe (module docstring).

    Parameters (SI units)
    ---------------------
    n:
        Lattice points across the diameter (Δ = 2R/n; even, so the lattice is
        symmetric about the axis).
    nx:
        Lattice layers along the periodic x axis (default 8: the period must
        exceed twice the kernel's reach).
    radius, nu, F, rho0:
        Pipe radius R, kinematic viscosity, body force along +x, density.
    kernel, h_factor, density, eos, c, viscosity, wall, xsph, integrator:
        Override the preset's choice (as in the channel cases; ``h_factor`` is h/Δ).
    dt:
        Fixed time step (None: from the stability limits).
    """

    preset_choices: ClassVar[dict[str, dict[str, Any]]] = CHANNEL_PRESETS
    lattice_dim: ClassVar[int] = 3

    #: The channel presets with the accurate walls (the seed paper's fixed walls are the
    #: channels' business: docs/poiseuille.md).
    presets: ClassVar[dict[str, str]] = {k: CHANNEL_PRESET_DESCRIPTIONS[k]
                                         for k in ("default", "morris")}
    report_times: ClassVar[tuple[float, ...]] = REPORT_TIMES
    default_t_end: ClassVar[float] = 1.0

    n: int = attrs.field(default=20, validator=int_at_least(6))
    nx: int = attrs.field(default=8, validator=int_at_least(1))
    radius: float = attrs.field(default=0.5e-3, validator=positive)
    nu: float = attrs.field(default=1e-6, validator=positive)
    F: float = attrs.field(default=2e-4, validator=positive)
    rho0: float = attrs.field(default=1e3, validator=positive)
    kernel: str | None = attrs.field(default=None, validator=registered("kernels"))
    h_factor: float | None = attrs.field(default=None, validator=optional_positive)
    density: str | None = attrs.field(default=None, validator=registered("density"))
    eos: str | None = attrs.field(default=None, validator=registered("eos"))
    c: float | None = attrs.field(default=None, validator=optional_positive)
    viscosity: str | None = attrs.field(default=None, validator=registered("viscosity"))
    wall: str | None = None  # checked against the wall contract by LatticeCase
    xsph: float | None = attrs.field(
        default=None, validator=attrs.validators.optional(unit_interval))
    integrator: str | None = attrs.field(default=None, validator=registered("integrators"))
    dt: float | None = attrs.field(default=None, validator=optional_positive)

    def __attrs_post_init__(self) -> None:
        super().__attrs_post_init__()
        if self.n % 2:
            raise ConfigurationError(
                f"PipeCase.n must be even (a lattice symmetric about the axis), got {self.n}")
        if self.length <= 2 * self.reach():
            raise ConfigurationError(
                f"PipeCase: the periodic length nx Δ = {self.nx} Δ must exceed twice the "
                f"kernel's reach ({2 * self.reach() / self.spacing:.2f} Δ); raise nx")

    # ---- configuration ----------------------------------------------------------------
    @property
    def spacing(self) -> float:
        """Particle spacing Δ = 2R/n, m."""
        return 2.0 * self.radius / self.n

    @property
    def length(self) -> float:
        """Periodic length nx Δ along x, m."""
        return self.nx * self.spacing

    @property
    def v0(self) -> float:
        """Steady centre-line velocity F R²/(4ν), m/s."""
        return self.F * self.radius**2 / (4.0 * self.nu)

    def velocity_scale(self) -> float:
        return self.v0

    def refine(self, factor: int) -> PipeCase:
        """Spacing divided by ``factor``; the period keeps ``nx`` layers (the flow does not
        vary along x, so a shorter period changes nothing but the cost)."""
        return attrs.evolve(self, n=self.n * factor)

    def exact(self, r: np.ndarray, t: float) -> np.ndarray:
        """Exact v_x at distances ``r`` (m) from the axis and time ``t``."""
        return pipe_velocity(r, t, R=self.radius, nu=self.nu, F=self.F)

    def domain(self) -> Domain:
        """The periodic pipe."""
        return Domain(InfiniteCylinder(radius=self.radius, axis=(1.0, 0.0, 0.0)),
                      periodic={0: (0.0, self.length)}, wall_name="pipe")

    def discretisation(self) -> Any:
        """Fluid and wall particles (:meth:`Domain.discretise`)."""
        return self.domain().discretise(self.spacing, self.reach())

    def size(self) -> CaseSize:
        return CaseSize(particles=self.discretisation().n, dim=3)

    def quadrature(self) -> SurfaceQuadrature:
        """Points on the pipe wall: 4 n angles at every lattice layer along x, each
        standing for ``(2πR/(4n)) Δ``; normals towards the axis (into the fluid)."""
        m = 4 * self.n
        theta = 2.0 * math.pi * (np.arange(m) + 0.5) / m
        xs = (np.arange(self.nx) + 0.5) * self.spacing
        T, X = np.meshgrid(theta, xs, indexing="ij")
        T, X = T.ravel(), X.ravel()
        pts = np.column_stack([X, self.radius * np.cos(T), self.radius * np.sin(T)])
        normals = np.column_stack([np.zeros_like(T), -np.cos(T), -np.sin(T)])
        weight = 2.0 * math.pi * self.radius / m * self.spacing
        return SurfaceQuadrature(pts, normals, np.full(T.size, weight))

    # ---- building ---------------------------------------------------------------------
    def setup(self) -> dict[str, Any]:
        disc = self.discretisation()
        particles = disc.to_particles(self.rho0)
        w = disc.wall_indices("pipe")
        wall = make_wall(registry.get("boundaries", self.choice("wall")), w, np.zeros(3),
                         surface_points=disc.surface[w], quadrature=self.quadrature(),
                         body="pipe")
        lo_b = np.array([-math.inf, -self.radius, -self.radius])
        hi_b = np.array([math.inf, self.radius, self.radius])
        return {
            "particles": particles,
            "kernel": self.kernel_of_run(),
            "h": self.smoothing_length(),
            "eos": registry.create("eos", self.choice("eos"), c=self.choice("c"),
                                   rho0=self.rho0),
            "density": registry.create("density", self.choice("density")),
            "viscosity": registry.create("viscosity", self.choice("viscosity"),
                                         mu=self.nu * self.rho0),
            "boundaries": [PeriodicBoundary(axis=0, lo=0.0, hi=self.length), wall],
            "integrator": registry.create("integrators", self.choice("integrator")),
            "body_force": np.array([self.F, 0.0, 0.0]),
            "xsph": self.choice("xsph"),
            "dt": self.dt,
            # Particles move by a small fraction of a spacing per step: a thin skin.
            "skin": 0.05,
            # A fluid particle outside the pipe's bounding square has left the pipe.
            "bounds": (lo_b, hi_b),
        }

    # ---- measuring --------------------------------------------------------------------
    def errors(self, sim: Simulation) -> dict[str, float]:
        """L2 (root mean square) and L∞ error of the fluid v_x, relative to v0."""
        p = sim.particles
        fl = p.fluid
        r = np.hypot(p.x[fl, 1], p.x[fl, 2])
        err = (p.v[fl, 0] - self.exact(r, sim.t)) / self.v0
        return l2_linf(err)

    def summary_entries(self, sim: Simulation) -> dict[str, Any]:
        return {"radius": self.radius, "nu": self.nu, "F": self.F, "v0": self.v0,
                "length": self.length}

    def profile(self, sim: Simulation) -> dict[str, np.ndarray]:
        p = sim.particles
        fl = p.fluid
        return {"x": p.x[fl, 0].copy(), "y": p.x[fl, 1].copy(), "z": p.x[fl, 2].copy(),
                "vx": p.v[fl, 0].copy()}

    @classmethod
    def validation(cls) -> tuple[ValidationRun, ...]:
        goal = ("the goal, L2 <= 0.25 % of F R²/(4ν) at every report time, at n = 20 "
                "(Δ = R/10; docs/pipe.md)")
        quick = ("n = 12 to t = 0.045 s: the goal scaled by the second-order convergence of "
                 "the error, 0.25 % (20/12)² = 0.7 %")
        return (ValidationRun("default", 1.0, "l2", 2.5e-3, goal, params={"n": 20}),
                ValidationRun("default", 0.045, "l2", 7e-3, quick, params={"n": 12},
                              quick=True))

    def plot(self, records: list[dict[str, Any]], path: Path) -> None:
        """SPH velocities against r (dots) and the exact profiles (lines) at the report times."""
        import matplotlib
        from matplotlib.figure import Figure

        fig = Figure(figsize=(6.4, 5.0), dpi=120)
        ax = fig.subplots()
        rr = np.linspace(0.0, self.radius, 300)
        colors = matplotlib.rcParams["axes.prop_cycle"].by_key()["color"]
        for k, rec in enumerate(records):
            col = colors[k % len(colors)]
            t = rec["t"]
            prof = rec["profile"]
            r = np.hypot(prof["y"], prof["z"])
            ax.plot(rr * 1e3, self.exact(rr, t) / self.v0, color=col, lw=1.2)
            ax.plot(r * 1e3, prof["vx"] / self.v0, "o", ms=2.0, color=col, alpha=0.5,
                    label=f"t = {t:g} s (L2 {100 * rec['errors']['l2']:.3g} %)")
        ax.set_xlabel("r (mm)")
        ax.set_ylabel(r"$v_x / v_0$")
        ax.set_title(f"Start-up pipe flow, n = {self.n} across, preset '{self.preset}': "
                     "SPH (dots), exact (lines)", fontsize=9)
        ax.legend(fontsize=8)
        ax.set_xlim(0, self.radius * 1e3)
        ax.grid(alpha=0.3)
        fig.tight_layout()
        fig.savefig(path)


__all__ = ["PipeCase", "pipe_velocity"]
