"""Flow between parallel plates, periodic along them: the machinery shared by
the Poiseuille and Couette cases.

Particle placement (a parameter, since the seed paper leaves it open):

* ``"staggered"``: ``ny`` fluid rows at ``y = (k + 1/2) Δ``, ``Δ = l / ny``, so
  each plate lies half a spacing from the nearest fluid row and virtual rows
  mirror the fluid rows about the plate;
* ``"on-wall"``: ``ny`` rows at ``y = k Δ``, ``Δ = l / (ny - 1)``, the first
  and last on the plates (the literal reading of "41 particles across
  0 <= y <= l"), virtual rows at ``-Δ, -2Δ, ...``.

In both, ``nx`` columns sit at ``x = (i + 1/2) Δ`` and the periodic length is
``nx Δ``. Enough virtual layers are placed to fill the kernel support of the
fluid rows nearest to each plate. Each plate is one wall boundary condition,
moving with its plate's velocity.

With ``dim = 3`` the plates are planes ``y = 0`` and ``y = l`` and the flow is
periodic in ``x`` and ``z``, with ``nz`` layers of particles along ``z`` at
``z = (k + 1/2) Δ``: the same flow, so the same exact solution.
"""

from __future__ import annotations

import math
from abc import abstractmethod
from pathlib import Path
from typing import Any, ClassVar

import attrs
import numpy as np

from .. import registry
from ..boundaries.base import make_wall
from ..boundaries.periodic import PeriodicBoundary
from ..errors import ConfigurationError
from ..forces import SurfaceQuadrature
from ..particles import Particles
from ..simulation import Simulation
from ..validators import (
    int_at_least,
    one_of,
    optional_positive,
    positive,
    registered,
    registered_wall,
    unit_interval,
)
from .base import Case, CaseSize, l2_linf

_SEED_C = math.sqrt(5e-12)

#: Component choices of each preset; case fields set to None take these.
CHANNEL_PRESETS: dict[str, dict[str, Any]] = {
    # The paper's method as printed: eqs. (11)-(13), (15), (19)-(21), zero-velocity walls.
    "seed": {
        "kernel": "cubic_spline", "h_factor": 2.2, "density": "summation",
        "eos": "isothermal", "c": _SEED_C, "viscosity": "strain_rate",
        "wall": "fixed_wall", "placement": "on-wall", "xsph": 0.3, "integrator": "leapfrog",
    },
    # The same equations; virtual particles carry the fluid's velocity and strain rate
    # continued by a quadratic that meets the wall velocity on the plate; staggered rows.
    "seed-walls-fixed": {
        "kernel": "cubic_spline", "h_factor": 2.2, "density": "summation",
        "eos": "isothermal", "c": _SEED_C, "viscosity": "strain_rate",
        "wall": "mls_wall", "placement": "staggered", "xsph": 0.3, "integrator": "leapfrog",
    },
    # Morris et al. (1997) viscosity with quadratic wall extrapolation.
    "morris": {
        "kernel": "cubic_spline", "h_factor": 2.2, "density": "summation",
        "eos": "isothermal", "c": _SEED_C, "viscosity": "morris",
        "wall": "mls_wall", "placement": "staggered", "xsph": 0.3, "integrator": "leapfrog",
    },
    # Consistent operators: ∇·v and ∇²v from a local quadratic least-squares fit, so the
    # steady profile is an exact discrete equilibrium on any arrangement of particles;
    # p = c²(ρ - ρ0) so that a uniform density exerts no force on a sheared lattice. With
    # no lattice-sum error to suppress, h can be small: h = 1.5 Δ halves the smoothing
    # error of the transient against h = 2.2 Δ at about the same cost (fewer neighbours,
    # more steps).
    "default": {
        "kernel": "cubic_spline", "h_factor": 1.5, "density": "consistent_continuity",
        "eos": "linear", "c": _SEED_C, "viscosity": "consistent_laplacian",
        "wall": "mls_wall", "placement": "staggered", "xsph": 0.3, "integrator": "leapfrog",
    },
}

CHANNEL_PRESET_DESCRIPTIONS: dict[str, str] = {
    "default": "consistent operators: quadratic-fit divergence and Laplacian, quadratic walls "
               "(most accurate)",
    "morris": "Morris viscosity, summation density, quadratic wall extrapolation",
    "seed-walls-fixed": "the paper's equations; walls continue velocity and strain rate "
                        "quadratically, staggered rows",
    "seed": "the paper's method as printed: strain-rate viscosity, zero-velocity walls",
}


@attrs.frozen
class ChannelCase(Case):
    """Base of plane channel flows: plates at ``y = 0`` and ``y = l``, periodic in ``x``.

    Subclasses give the body force, the plates' velocities, the exact
    solution and the velocity scale.

    Parameters (SI units)
    ---------------------
    ny, nx:
        Fluid rows across the channel and columns along it (paper: 41 × 21;
        ``nx`` default 21 in 2-D, 8 in 3-D).
    dim, nz:
        2 or 3 dimensions; in 3-D, ``nz`` layers along the periodic ``z``
        (default 8: the periodic length must exceed twice the kernel's reach).
    l, rho0, nu:
        Plate spacing, density, kinematic viscosity.
    kernel, h_factor, density, eos, c, viscosity, wall, placement, xsph, integrator:
        Override the preset's choice (registry names; ``c`` the EOS sound
        speed). ``h_factor`` is h/Δ whatever the kernel, so the kernel's reach
        is ``support · h_factor · Δ``: with the presets' cubic B-spline
        (support 2h) ``h_factor = 2.2`` reaches 4.4 Δ, and a kernel of support
        3h needs ``h_factor = 4.4 / 3`` for the same reach (the conformance
        kit's :func:`~pysph_lite.testing.channel` reads ``h_factor`` the same way).
    layers:
        Virtual particle layers per wall (None: enough to fill the support).
    dt:
        Fixed time step (None: from the stability limits).
    ghost_velocity, ghost_gradient:
        Passed to walls that take them (``mls_wall``): what the virtual
        particles' velocity and velocity gradient are (see
        :class:`~pysph_lite.boundaries.walls.ExtrapolatedWall`).

    ``wall`` names any registered boundary condition that follows the wall
    contract (:mod:`pysph_lite.boundaries.base`): each plate's wall is built
    as ``cls(indices=..., velocity=...)`` plus ``surface_points``,
    ``ghost_velocity`` and ``ghost_gradient`` where the constructor takes them.
    """

    presets: ClassVar[dict[str, str]] = CHANNEL_PRESET_DESCRIPTIONS
    preset_choices: ClassVar[dict[str, dict[str, Any]]] = CHANNEL_PRESETS
    #: Title of the case's figure.
    title: ClassVar[str] = "Channel flow"

    ny: int = attrs.field(default=41, validator=int_at_least(3))
    nx: int | None = attrs.field(default=None,
                                 validator=attrs.validators.optional(int_at_least(1)))
    dim: int = attrs.field(default=2, validator=one_of((2, 3)))
    nz: int | None = attrs.field(default=None,
                                 validator=attrs.validators.optional(int_at_least(1)))
    l: float = attrs.field(default=1e-3, validator=positive)
    rho0: float = attrs.field(default=1e3, validator=positive)
    nu: float = attrs.field(default=1e-6, validator=positive)
    kernel: str | None = attrs.field(default=None, validator=registered("kernels"))
    h_factor: float | None = attrs.field(default=None, validator=optional_positive)
    density: str | None = attrs.field(default=None, validator=registered("density"))
    eos: str | None = attrs.field(default=None, validator=registered("eos"))
    c: float | None = attrs.field(default=None, validator=optional_positive)
    viscosity: str | None = attrs.field(default=None, validator=registered("viscosity"))
    wall: str | None = attrs.field(default=None, validator=registered_wall)
    placement: str | None = attrs.field(
        default=None, validator=attrs.validators.optional(one_of(("staggered", "on-wall"))))
    xsph: float | None = attrs.field(
        default=None, validator=attrs.validators.optional(unit_interval))
    integrator: str | None = attrs.field(default=None, validator=registered("integrators"))
    layers: int | None = attrs.field(
        default=None, validator=attrs.validators.optional(int_at_least(1)))
    dt: float | None = attrs.field(default=None, validator=optional_positive)
    ghost_velocity: str | None = attrs.field(
        default=None, validator=attrs.validators.optional(one_of(("extrapolated", "wall"))))
    ghost_gradient: str | None = attrs.field(
        default=None, validator=attrs.validators.optional(one_of(("extrapolated", "sph"))))

    # ---- what a subclass decides ----------------------------------------------------
    @abstractmethod
    def driving_force(self) -> float:
        """Acceleration on the fluid along +x, m/s²."""

    @abstractmethod
    def plate_speeds(self) -> tuple[float, float]:
        """Speeds (m/s) of the lower and upper plate along +x."""

    def __attrs_post_init__(self) -> None:
        super().__attrs_post_init__()
        if self.dim == 2 and self.nz is not None:
            raise ConfigurationError(
                f"{type(self).__name__}: nz = {self.nz} is for a 3-D channel (dim = 3)")

    def along_x(self, value: float) -> np.ndarray:
        """A vector of this channel's dimension pointing along +x with length ``value``."""
        out = np.zeros(self.dim)
        out[0] = value
        return out

    @property
    def columns(self) -> int:
        """Particles along x (``nx``, or its default for the dimension)."""
        return self.nx if self.nx is not None else (21 if self.dim == 2 else 8)

    @property
    def layers_z(self) -> int:
        """Particles along z in 3-D (``nz`` or 8); 1 in 2-D."""
        return 1 if self.dim == 2 else (self.nz if self.nz is not None else 8)

    @abstractmethod
    def exact(self, y: np.ndarray, t: float) -> np.ndarray:
        """Exact v_x at heights ``y`` (m from the lower plate) and time ``t``."""

    # ---- configuration --------------------------------------------------------------
    @property
    def spacing(self) -> float:
        """Initial particle spacing Δ (m)."""
        if self.choice("placement") == "staggered":
            return self.l / self.ny
        return self.l / (self.ny - 1)

    @property
    def length(self) -> float:
        """Periodic length along x, nx Δ (m)."""
        return self.columns * self.spacing

    @property
    def depth(self) -> float:
        """Periodic length along z in 3-D, nz Δ (m)."""
        return self.layers_z * self.spacing

    def resolution(self) -> float:
        return self.spacing

    def refine(self, factor: int) -> ChannelCase:
        """Spacing divided by ``factor``: ny, nx scaled (on-wall rows keep a row on each plate)."""
        if self.choice("placement") == "staggered":
            ny = self.ny * factor
        else:
            ny = (self.ny - 1) * factor + 1
        nz = None if self.dim == 2 else self.layers_z * factor
        return attrs.evolve(self, ny=ny, nx=self.columns * factor, nz=nz)

    # ---- building -------------------------------------------------------------------
    def _layers(self) -> int:
        """Virtual rows per wall: given, or enough to fill the support of the nearest fluid row."""
        d = self.spacing
        kernel = registry.create("kernels", self.choice("kernel"), dim=self.dim)
        reach = kernel.radius(self.choice("h_factor") * d)
        gap = d  # nearest fluid row to nearest virtual row, both placements
        return self.layers or max(1, math.floor((reach - gap) / d + 1e-9) + 1)

    def size(self) -> CaseSize:
        return CaseSize(particles=self.columns * self.layers_z * (self.ny + 2 * self._layers()),
                        dim=self.dim)

    def _rows(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Fluid row heights, virtual row heights, and each virtual row's plate height."""
        d = self.spacing
        if self.choice("placement") == "staggered":
            fluid = (np.arange(self.ny) + 0.5) * d
        else:
            fluid = np.arange(self.ny) * d
        gap = d  # nearest fluid row to nearest virtual row, both placements
        layers = self._layers()
        below = fluid[0] - gap - np.arange(layers) * d
        above = fluid[-1] + gap + np.arange(layers) * d
        walls = np.concatenate([below, above])
        plates = np.concatenate([np.zeros(layers), np.full(layers, self.l)])
        return fluid, walls, plates

    def plate_quadrature(self, upper: bool) -> SurfaceQuadrature:
        """Quadrature points on a plate: one per column (and layer), weight Δ (Δ² in 3-D),
        the normal into the fluid."""
        d = self.spacing
        xs = (np.arange(self.columns) + 0.5) * d
        y = self.l if upper else 0.0
        if self.dim == 2:
            pts = np.column_stack([xs, np.full(xs.size, y)])
        else:
            zs = (np.arange(self.layers_z) + 0.5) * d
            Z, X = np.meshgrid(zs, xs, indexing="ij")
            pts = np.column_stack([X.ravel(), np.full(X.size, y), Z.ravel()])
        normal = np.zeros_like(pts)
        normal[:, 1] = -1.0 if upper else 1.0
        return SurfaceQuadrature(pts, normal, np.full(len(pts), d ** (self.dim - 1)))

    def _wall(self, indices: np.ndarray, surface: np.ndarray, velocity: np.ndarray,
              upper: bool) -> Any:
        # The wall contract of pysph_lite.boundaries.base: any class taking indices and velocity.
        return make_wall(registry.get("boundaries", self.choice("wall")), indices, velocity,
                         surface_points=surface, ghost_velocity=self.choice("ghost_velocity"),
                         ghost_gradient=self.choice("ghost_gradient"),
                         quadrature=self.plate_quadrature(upper),
                         body="upper" if upper else "lower")

    def setup(self) -> dict[str, Any]:
        d = self.spacing
        dim = self.dim
        h = self.choice("h_factor") * d
        fluid_y, wall_y, plate_y = self._rows()
        xs = (np.arange(self.columns) + 0.5) * d
        zs = (np.arange(self.layers_z) + 0.5) * d

        def grid(ys: np.ndarray) -> np.ndarray:
            # rows of particles: x fastest, then z, then y (2-D: no z)
            if dim == 2:
                X, Y = np.meshgrid(xs, ys, indexing="xy")
                return np.column_stack([X.ravel(), Y.ravel()])
            Y, Z, X = np.meshgrid(ys, zs, xs, indexing="ij")
            return np.column_stack([X.ravel(), Y.ravel(), Z.ravel()])

        xf, xw = grid(fluid_y), grid(wall_y)
        per_row = self.columns * self.layers_z
        surface = xw.copy()
        surface[:, 1] = np.repeat(plate_y, per_row)
        nf, nw = len(xf), len(xw)
        x = np.concatenate([xf, xw])
        lo_speed, hi_speed = self.plate_speeds()
        lo_v, hi_v = self.along_x(lo_speed), self.along_x(hi_speed)
        v = np.zeros_like(x)
        lower = np.repeat(plate_y == 0.0, per_row)
        v[nf:][lower] = lo_v
        v[nf:][~lower] = hi_v
        mass = self.rho0 * d**dim
        particles = Particles(
            x=x, v=v, m=np.full(nf + nw, mass), rho=np.full(nf + nw, self.rho0),
            fluid=np.arange(nf + nw) < nf,
        )
        idx = np.arange(nf, nf + nw)
        walls = [self._wall(idx[lower], surface[lower], lo_v, upper=False),
                 self._wall(idx[~lower], surface[~lower], hi_v, upper=True)]
        periodic = [PeriodicBoundary(axis=0, lo=0.0, hi=self.length)]
        if dim == 3:
            periodic.append(PeriodicBoundary(axis=2, lo=0.0, hi=self.depth))
        mu = self.nu * self.rho0
        lo_b = np.full(dim, -math.inf)
        hi_b = np.full(dim, math.inf)
        # Fluid crossing a plate (by more than half a spacing for rows on the plates) has
        # left the channel; x (and z) are periodic.
        lo_b[1], hi_b[1] = fluid_y[0] - 0.5 * d, fluid_y[-1] + 0.5 * d
        return {
            "particles": particles,
            "kernel": registry.create("kernels", self.choice("kernel"), dim=dim),
            "h": h,
            "eos": registry.create("eos", self.choice("eos"), c=self.choice("c"),
                                   rho0=self.rho0),
            "density": registry.create("density", self.choice("density")),
            "viscosity": registry.create("viscosity", self.choice("viscosity"), mu=mu),
            "boundaries": [*periodic, *walls],
            "integrator": registry.create("integrators", self.choice("integrator")),
            "body_force": self.along_x(self.driving_force()),
            "xsph": self.choice("xsph"),
            "dt": self.dt,
            # Particles move at most about one spacing per second here: a thin
            # Verlet skin keeps the pair lists short and is rebuilt rarely.
            "skin": 0.05,
            "bounds": (lo_b, hi_b),
        }

    # ---- measuring ------------------------------------------------------------------
    def errors(self, sim: Simulation) -> dict[str, float]:
        """L2 (root mean square) and L∞ error of the fluid v_x, relative to the velocity scale."""
        p = sim.particles
        fl = p.fluid
        err = (p.v[fl, 0] - self.exact(p.x[fl, 1], sim.t)) / self.velocity_scale()
        return l2_linf(err)

    def profile(self, sim: Simulation) -> dict[str, np.ndarray]:
        p = sim.particles
        fl = p.fluid
        out = {"x": p.x[fl, 0].copy(), "y": p.x[fl, 1].copy()}
        if self.dim == 3:
            out["z"] = p.x[fl, 2].copy()
        out["vx"] = p.v[fl, 0].copy()
        return out

    def plot(self, records: list[dict[str, Any]], path: Path) -> None:
        """SPH velocities (dots) against the exact profiles (lines) at the report times."""
        import matplotlib
        from matplotlib.figure import Figure

        fig = Figure(figsize=(6.4, 5.0), dpi=120)
        ax = fig.subplots()
        yy = np.linspace(0.0, self.l, 400)
        colors = matplotlib.rcParams["axes.prop_cycle"].by_key()["color"]
        for k, rec in enumerate(records):
            col = colors[k % len(colors)]
            t = rec["t"]
            label = "steady" if t >= 1.0 else f"t = {t:g} s"
            ax.plot(yy * 1e3, self.exact(yy, t) * 1e5, color=col, lw=1.2)
            prof = rec["profile"]
            ax.plot(prof["y"] * 1e3, prof["vx"] * 1e5, "o", ms=2.5, color=col, alpha=0.7,
                    label=f"{label}  (L2 {100 * rec['errors']['l2']:.3g} %)")
        ax.set_xlabel("y (mm)")
        # Plain Unicode, not mathtext: its parser costs a tenth of a second per process.
        ax.set_ylabel("vₓ (10⁻⁵ m/s)")
        ax.set_title(f"{self.title}, preset '{self.preset}': SPH (dots), exact (lines)")
        ax.title.set_fontsize(9)
        ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2,
                  frameon=False)
        ax.set_xlim(0, self.l * 1e3)
        ax.grid(alpha=0.3)
        # Fixed margins that hold the legend below the axes: tight_layout would draw the
        # figure once more to measure it.
        fig.subplots_adjust(left=0.11, right=0.97, top=0.93, bottom=0.23)
        fig.savefig(path)


__all__ = ["CHANNEL_PRESETS", "ChannelCase"]
