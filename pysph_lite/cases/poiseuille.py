"""Start-up Poiseuille flow between parallel plates: the seed paper's case (section 4).

Fluid at rest between plates at ``y = 0`` and ``y = l``, periodic in ``x``;
a body force ``F`` along +x starts at ``t = 0``. The exact solution is the
series (18), sign-corrected (see ``METHOD.md``):

    v_x(y, t) = F/(2ν) y (l - y)
                - Σ_{n>=0} 4 F l² / (ν π³ (2n+1)³) sin((2n+1) π y / l) exp(-(2n+1)² π² ν t / l²)

with steady centre-line velocity ``v0 = F l² / (8 ν)``. Errors are reported
relative to ``v0``.

Particle placement (a parameter, since the paper leaves it open):

* ``"staggered"``: ``ny`` fluid rows at ``y = (k + 1/2) Δ``, ``Δ = l / ny``, so
  each plate lies half a spacing from the nearest fluid row and virtual rows
  mirror the fluid rows about the plate;
* ``"on-wall"``: ``ny`` rows at ``y = k Δ``, ``Δ = l / (ny - 1)``, the first
  and last on the plates (the literal reading of "41 particles across
  0 <= y <= l"), virtual rows at ``-Δ, -2Δ, ...``.

In both, ``nx`` columns sit at ``x = (i + 1/2) Δ`` and the periodic length is
``nx Δ`` (21 columns tile a period of 0.51-0.53 mm, the paper's 0.5 mm).
Enough virtual layers are placed to fill the kernel support of the fluid
rows nearest to each plate.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, ClassVar

import attrs
import numpy as np

from .. import registry
from ..boundaries.periodic import PeriodicBoundary
from ..errors import ConfigurationError
from ..particles import Particles
from ..simulation import Simulation
from ..validators import (
    int_at_least,
    one_of,
    optional_positive,
    positive,
    registered,
    unit_interval,
)
from .base import Case

#: Times (s) of the paper's / Morris et al.'s profiles; 1 s is steady state.
REPORT_TIMES = (0.0225, 0.045, 0.1125, 1.0)


def poiseuille_velocity(y: np.ndarray, t: float, *, l: float, nu: float, F: float,
                        tol: float = 1e-13) -> np.ndarray:
    """Exact start-up Poiseuille velocity v_x(y, t) (m/s), the corrected eq. (18).

    The series is truncated once a bound on the remaining terms falls below
    ``tol · v0`` (v0 = F l²/(8ν)); for ``t = 0`` the fluid is at rest.
    """
    y = np.asarray(y, dtype=float)
    if t < 0:
        raise ConfigurationError(f"t must be >= 0, got {t!r}")
    if t == 0:
        return np.zeros_like(y)
    v0 = F * l * l / (8.0 * nu)
    A = 4.0 * F * l * l / (nu * math.pi**3)
    lam = math.pi**2 * nu * t / (l * l)
    # Tail bound after the term with odd index k: A e^{-(k+2)² λ} (1/(k+2)³ + 1/(4 (k+2)²)).
    k = 1
    while True:
        k2 = k + 2
        tail = A * math.exp(-k2 * k2 * lam) * (1.0 / k2**3 + 1.0 / (4.0 * k2 * k2))
        if tail <= tol * v0:
            break
        k += 2
    ks = np.arange(1, k + 1, 2, dtype=float)
    coeff = A / ks**3 * np.exp(-ks * ks * lam)
    series = np.zeros_like(y)
    # Chunk over terms so that early times (many terms) stay within memory.
    for start in range(0, ks.size, 4096):
        kk = ks[start:start + 4096]
        series += np.sin(np.multiply.outer(y, kk) * (math.pi / l)) @ coeff[start:start + 4096]
    return F / (2.0 * nu) * y * (l - y) - series


_SEED_C = math.sqrt(5e-12)

#: Component choices of each preset; case fields set to None take these.
PRESET_CHOICES: dict[str, dict[str, Any]] = {
    "seed": {
        "kernel": "cubic_spline", "h_factor": 2.2, "density": "summation",
        "eos": "isothermal", "c": _SEED_C, "viscosity": "strain_rate",
        "wall": "fixed_wall", "placement": "on-wall", "xsph": 0.3, "integrator": "leapfrog",
    },
    "default": {
        "kernel": "cubic_spline", "h_factor": 2.2, "density": "summation",
        "eos": "isothermal", "c": _SEED_C, "viscosity": "morris",
        "wall": "mls_wall", "placement": "staggered", "xsph": 0.3, "integrator": "leapfrog",
    },
}


@attrs.frozen
class PoiseuilleCase(Case):
    """Start-up plane Poiseuille flow (seed paper, section 4; Morris et al. 1997).

    Parameters
    ----------
    preset:
        ``"seed"``: the paper's method as printed -- strain-rate viscosity
        (12)-(13), virtual walls at zero velocity, p = c²ρ with c² = 5·10⁻¹²,
        XSPH ε = 0.3, cubic B-spline with h = 2.2 Δy, rows on the plates.
        ``"default"``: the most accurate configuration -- Morris viscosity and
        walls that continue the fluid velocity quadratically
        (:class:`~pysph_lite.boundaries.walls.ExtrapolatedWall`), staggered rows.
    ny, nx:
        Fluid rows across the channel and columns along it (paper: 41 × 21).
    l, rho0, nu, F:
        Plate spacing, density, kinematic viscosity, body force (SI units).
    kernel, h_factor, density, eos, c, viscosity, wall, placement, xsph, integrator:
        Override the preset's choice (registry names; ``h_factor`` = h/Δy;
        ``c`` the EOS sound speed).
    layers:
        Virtual particle layers per wall (None: enough to fill the support).
    dt:
        Fixed time step (None: from the stability limits).
    backend:
        ``"auto"``, ``"numpy"`` or ``"numba"`` (see :class:`~pysph_lite.simulation.Simulation`).
    """

    presets: ClassVar[dict[str, str]] = {
        "default": "Morris viscosity, quadratic wall extrapolation (most accurate)",
        "seed": "the paper's method as printed: strain-rate viscosity, zero-velocity walls",
    }
    report_times: ClassVar[tuple[float, ...]] = REPORT_TIMES
    default_t_end: ClassVar[float] = 1.0

    ny: int = attrs.field(default=41, validator=int_at_least(3))
    nx: int = attrs.field(default=21, validator=int_at_least(1))
    l: float = attrs.field(default=1e-3, validator=positive)
    rho0: float = attrs.field(default=1e3, validator=positive)
    nu: float = attrs.field(default=1e-6, validator=positive)
    F: float = attrs.field(default=2e-4, validator=positive)
    kernel: str | None = attrs.field(default=None, validator=registered("kernels"))
    h_factor: float | None = attrs.field(default=None, validator=optional_positive)
    density: str | None = attrs.field(default=None, validator=registered("density"))
    eos: str | None = attrs.field(default=None, validator=registered("eos"))
    c: float | None = attrs.field(default=None, validator=optional_positive)
    viscosity: str | None = attrs.field(default=None, validator=registered("viscosity"))
    wall: str | None = attrs.field(default=None,
                                   validator=registered("boundaries", "WallBoundary"))
    placement: str | None = attrs.field(
        default=None, validator=attrs.validators.optional(one_of(("staggered", "on-wall"))))
    xsph: float | None = attrs.field(
        default=None, validator=attrs.validators.optional(unit_interval))
    integrator: str | None = attrs.field(default=None, validator=registered("integrators"))
    layers: int | None = attrs.field(
        default=None, validator=attrs.validators.optional(int_at_least(1)))
    dt: float | None = attrs.field(default=None, validator=optional_positive)
    backend: str = attrs.field(default="auto", validator=one_of(("auto", "numpy", "numba")))

    # ---- configuration --------------------------------------------------------------
    def choice(self, key: str) -> Any:
        """The value in force for ``key``: the field if set, else the preset's."""
        value = getattr(self, key)
        return PRESET_CHOICES[self.preset][key] if value is None else value

    @property
    def v0(self) -> float:
        """Steady centre-line velocity F l²/(8ν), m/s."""
        return self.F * self.l * self.l / (8.0 * self.nu)

    @property
    def spacing(self) -> float:
        """Initial particle spacing Δ (m)."""
        if self.choice("placement") == "staggered":
            return self.l / self.ny
        return self.l / (self.ny - 1)

    @property
    def length(self) -> float:
        """Periodic length nx Δ (m)."""
        return self.nx * self.spacing

    def velocity_scale(self) -> float:
        return self.v0

    def exact(self, y: np.ndarray, t: float) -> np.ndarray:
        """Exact v_x at heights ``y`` (m from the lower plate) and time ``t``."""
        return poiseuille_velocity(y, t, l=self.l, nu=self.nu, F=self.F)

    # ---- building -------------------------------------------------------------------
    def _rows(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Fluid row heights, virtual row heights, and each virtual row's plate height."""
        d = self.spacing
        kernel = registry.create("kernels", self.choice("kernel"), dim=2)
        h = self.choice("h_factor") * d
        reach = kernel.radius(h)
        if self.choice("placement") == "staggered":
            fluid = (np.arange(self.ny) + 0.5) * d
        else:
            fluid = np.arange(self.ny) * d
        gap = d  # nearest fluid row to nearest virtual row, both placements
        layers = self.layers or max(1, math.floor((reach - gap) / d + 1e-9) + 1)
        below = fluid[0] - gap - np.arange(layers) * d
        above = fluid[-1] + gap + np.arange(layers) * d
        walls = np.concatenate([below, above])
        plates = np.concatenate([np.zeros(layers), np.full(layers, self.l)])
        return fluid, walls, plates

    def build(self) -> Simulation:
        d = self.spacing
        h = self.choice("h_factor") * d
        fluid_y, wall_y, plate_y = self._rows()
        xs = (np.arange(self.nx) + 0.5) * d
        X, Y = np.meshgrid(xs, fluid_y, indexing="xy")
        xf = np.column_stack([X.ravel(), Y.ravel()])
        Xw, Yw = np.meshgrid(xs, wall_y, indexing="xy")
        xw = np.column_stack([Xw.ravel(), Yw.ravel()])
        surface = np.column_stack([Xw.ravel(), np.repeat(plate_y, self.nx)])
        nf, nw = len(xf), len(xw)
        x = np.concatenate([xf, xw])
        mass = self.rho0 * d * d
        particles = Particles(
            x=x, v=np.zeros_like(x), m=np.full(nf + nw, mass), rho=np.full(nf + nw, self.rho0),
            fluid=np.arange(nf + nw) < nf,
        )
        wall_cls = registry.get("boundaries", self.choice("wall"))
        wall_kwargs: dict[str, Any] = {"indices": np.arange(nf, nf + nw)}
        if attrs.has(wall_cls) and "surface_points" in attrs.fields_dict(wall_cls):
            wall_kwargs["surface_points"] = surface
        wall = wall_cls(**wall_kwargs)
        mu = self.nu * self.rho0
        return Simulation(
            particles=particles,
            kernel=registry.create("kernels", self.choice("kernel"), dim=2),
            h=h,
            eos=registry.create("eos", self.choice("eos"), c=self.choice("c"), rho0=self.rho0),
            density=registry.create("density", self.choice("density")),
            viscosity=registry.create("viscosity", self.choice("viscosity"), mu=mu),
            boundaries=[PeriodicBoundary(axis=0, lo=0.0, hi=self.length), wall],
            integrator=registry.create("integrators", self.choice("integrator")),
            body_force=np.array([self.F, 0.0]),
            xsph=self.choice("xsph"),
            dt=self.dt,
            backend=self.backend,
            # Particles move at most about one spacing per second here: a thin
            # Verlet skin keeps the pair lists short and is rebuilt rarely.
            skin=0.05,
            # Fluid crossing a plate (by more than half a spacing for rows on the plates)
            # has left the channel; x is periodic.
            bounds=([-math.inf, fluid_y[0] - 0.5 * d], [math.inf, fluid_y[-1] + 0.5 * d]),
        )

    # ---- measuring ------------------------------------------------------------------
    def errors(self, sim: Simulation) -> dict[str, float]:
        """L2 (root mean square) and L∞ error of the fluid v_x, relative to v0."""
        p = sim.particles
        fl = p.fluid
        err = (p.v[fl, 0] - self.exact(p.x[fl, 1], sim.t)) / self.v0
        return {"l2": float(np.sqrt(np.mean(err * err))), "linf": float(np.max(np.abs(err)))}

    def profile(self, sim: Simulation) -> dict[str, np.ndarray]:
        p = sim.particles
        fl = p.fluid
        return {"x": p.x[fl, 0].copy(), "y": p.x[fl, 1].copy(), "vx": p.v[fl, 0].copy()}

    def plot(self, records: list[dict[str, Any]], path: Path) -> None:
        """Figure 4 of the paper: SPH velocities against the exact profiles."""
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(6.4, 5.0), dpi=120)
        yy = np.linspace(0.0, self.l, 400)
        colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
        for k, rec in enumerate(records):
            col = colors[k % len(colors)]
            t = rec["t"]
            label = "steady" if t >= 1.0 else f"t = {t:g} s"
            ax.plot(yy * 1e3, self.exact(yy, t) * 1e5, color=col, lw=1.2)
            prof = rec["profile"]
            ax.plot(prof["y"] * 1e3, prof["vx"] * 1e5, "o", ms=2.5, color=col, alpha=0.7,
                    label=f"{label}  (L2 {100 * rec['errors']['l2']:.3g} %)")
        ax.set_xlabel("y (mm)")
        ax.set_ylabel(r"$v_x$ ($10^{-5}$ m/s)")
        ax.set_title(f"Start-up Poiseuille flow, preset '{self.preset}': SPH (dots), exact (lines)")
        ax.title.set_fontsize(9)
        ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2,
                  frameon=False)
        ax.set_xlim(0, self.l * 1e3)
        ax.grid(alpha=0.3)
        fig.tight_layout()
        fig.savefig(path)
        plt.close(fig)
