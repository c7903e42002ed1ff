"""Flow around a cylinder in a channel: the DFG benchmark of Schäfer & Turek (1996), 2-D cases.

A channel ``[0, 2.2] × [0, 0.41]`` m with a cylinder of diameter ``D = 0.1``
m centred at ``(0.2, 0.2)``, slightly below the mid-line (which is what
gives a lift). Fluid of density 1 and viscosity ``ν = 10⁻³`` m²/s enters at
``x = 0`` with the parabolic profile ``u = 4 U_m y (H - y)/H²`` and leaves
at ``x = 2.2`` through a "do nothing" outflow. The mean inflow velocity is
``U = 2 U_m/3`` and ``Re = U D/ν``:

* ``2D-1``: ``U_m = 0.3`` m/s, Re = 20, steady;
* ``2D-2``: ``U_m = 1.5`` m/s, Re = 100, periodic vortex shedding.

The benchmark quantities are the drag and lift coefficients
``c_D = 2 F_D/(ρ U² D)``, ``c_L = 2 F_L/(ρ U² D)`` of the force on the
cylinder, the pressure difference ``Δp = p(0.15, 0.2) - p(0.25, 0.2)``
between its front and back points, for 2D-1 the recirculation length
``L_a``, and for 2D-2 the Strouhal number ``St = D f/U`` of the lift's
frequency ``f``, the maxima of ``c_D`` and ``c_L`` and ``Δp`` half a period
after a maximum of ``c_L``. The paper's bounds, and for 2D-1 the
high-accuracy values of later finite-element computations, are shipped in
``pysph_lite/cases/data/schaefer_turek_1996.csv`` with their source.

**Set-up.**

* Geometry: ``Domain(Rectangle((-L_b, 0), (2.2 + L_b, H)), solids={"cylinder":
  Circle((0.2, 0.2), D/2)})`` discretised at ``Δ = D/n`` (``n`` a multiple of
  10, so that ``H/Δ`` is whole), periodic along x only so that no wall is
  laid across the ends: wall layers on the plates (over the buffers too) and
  around the cylinder, each wall particle with its surface point.
* The lattice columns with ``x < 0`` are the inlet's buffer
  (:class:`~pysph_lite.boundaries.open.VelocityInlet`, the parabolic profile
  ramped up from rest over ``ramp`` seconds), those with ``x > 2.2`` the
  outlet's (:class:`~pysph_lite.boundaries.open.NonReflectingOutlet` about
  the equation of state's background pressure ``p_b``, 0 by default); ``L_b`` is the
  kernel's support plus the exchange lag (a quarter spacing), rounded up to whole
  spacings.
* Walls: ``mls_wall`` (quadratic extrapolation that meets no-slip on the
  surface, fitted over 1.5 kernel supports) on the plates and the cylinder;
  the cylinder's wall carries a quadrature of ``8 n`` equally spaced points
  on the circle over which the force is integrated (:mod:`pysph_lite.forces`).
* Fluid: weakly compressible, linear equation of state with ``c = 15 U_m``
  (Mach number about 0.07 on the fastest streamline), the consistent
  operators of the channel cases (quadratic-fit divergence and Laplacian),
  Lagrangian particles kept ordered by Fickian shifting (preset ``default``), the
  density's relaxation towards summation density (``density_relaxation``) and the
  pressure term's tensile-instability control (the Simulation setting
  ``pressure_form``), with no background pressure; for 2D-2 density diffusion
  (``diffusion``).
* 2D-2's wake is started by one short spin of the cylinder about its axis at the
  end of the inflow's ramp (``kick``), after which a run of 5 s reaches the periodic
  state the benchmark's values are of.
* Preset ``eulerian``, for 2D-1 only: the same on fixed points
  (:class:`~pysph_lite.shifting.eulerian.EulerianFrame`). No particle disorder
  next to the walls and nothing created or deleted at the open ends (their
  buffers stay in place too); the cylinder's wall is fitted over one support
  (``cylinder_fit``), the walls take the pressure of the wall-normal momentum
  balance with its viscous term (``wall_pressure``), the outlet's mean is
  taken over 1 s (``relaxation``), and the momentum balance includes the rate
  of change of the momentum in its box.
  2D-2's cell Reynolds number (15 at D/Δ = 10) is far beyond what central
  differences of the convective term on fixed points bear.

**Measurement.**

At every report time: the force on the cylinder (``forces.csv``) twice, as
the traction integrated over its surface (``cylinder``) and as the momentum
balance of the fluid in a rectangle around it (``cylinder_balance``,
:meth:`DFGCylinderCase.momentum_balance`), the pressure on its surface at
every 5° (``profiles.csv``, columns ``theta``, ``p_surface``) and ``u`` on
the wake's axis ``y = 0.2`` behind it (``x_wake``, ``u_wake``), and the
volume flux ``∫ u dy`` through 72 sections of the channel (``x_section``,
``q_section``, :meth:`DFGCylinderCase.section_flux`), all by the
quadratic least-squares fit of the fluid particles around each point
(:mod:`pysph_lite.sampling`); the balance takes the rate of change of the
momentum in its box out (:meth:`DFGCylinderCase.box_momentum_rate`). The
pressure next to the cylinder carries a particle-scale pattern that the
surface traction picks up (its c_D about
twice the benchmark's at D/Δ = 10, docs/open_boundaries.md); the balance,
taken over lines half a diameter and more away, does not. ``errors`` holds
the instantaneous relative deviations of ``c_D``, ``c_L`` (of the balance)
and ``Δp`` from the benchmark values (for 2D-2 from the maxima, so only
indicative); the benchmark quantities themselves are computed from the
time series over the last ``window`` seconds
(:meth:`DFGCylinderCase.results`): for 2D-1 the means of ``c_D``, ``c_L``
(of the balance; of the surface traction as ``cd_surface``,
``cl_surface``), ``Δp`` and ``L_a`` from the last wake line; for
2D-2 ``St`` from the peak of the lift's spectrum, the maxima of ``c_D`` and
``c_L`` and ``Δp`` half a period after the last maximum of ``c_L`` (with the window's
mean and range of ``Δp`` as ``dp_mean``, ``dp_range``), all of the
balance's force (the surface traction's maxima as ``cd_surface``, ``cl_surface``)
through a low-pass filter below the channel's transverse acoustic modes
(:attr:`DFGCylinderCase.low_pass_cutoff`), which the weak compressibility adds;
and the same three from the series' periodic parts, their least-squares fits by
the lift's frequency and its harmonics up to the cut-off (``cd_periodic``,
``cl_periodic``, ``dp_periodic``; ``periodic_rms`` the rms of what each fit
leaves), which a noise that passes the filter does not raise as it raises a
maximum.
``summary.json`` holds them as ``cd``, ``cl``, ``dp`` (and ``st``, ``la``)
with ``run_errors`` against the references, and as ``flux_ratio`` the
smallest and largest over the sections of the window's mean volume flux
divided by the inflow's ``U H`` (1 for an incompressible flow), and as
``volume_ratio`` the volume ``Σ m/ρ`` of the fluid's particles over the fluid's area
(:meth:`DFGCylinderCase.volume_ratio`).
"""

from __future__ import annotations

import csv
import math
from functools import cache
from importlib import resources
from pathlib import Path
from typing import Any, ClassVar

import attrs
import numpy as np

from .. import registry
from ..boundaries.base import make_wall
from ..boundaries.open import NonReflectingOutlet, ParabolicProfile, VelocityInlet
from ..boundaries.walls import AngularPulse
from ..errors import ConfigurationError
from ..forces import SurfaceQuadrature
from ..geometry import Circle, Domain, Rectangle
from ..shifting.base import DENSITY_RATES
from ..simulation import Simulation
from ..validators import (
    finite,
    int_at_least,
    non_negative,
    one_of,
    optional_positive,
    registered_wall,
)
from .base import CaseSize, LatticeCase, ValidationRun

#: Channel length and height, cylinder centre and diameter (m), density and viscosity.
LENGTH, HEIGHT, CENTRE, DIAMETER = 2.2, 0.41, (0.2, 0.2), 0.1
RHO, NU = 1.0, 1e-3
#: Maximum inflow velocity of each benchmark, m/s.
U_MAX = {"2D-1": 0.3, "2D-2": 1.5}
#: Front and back points of the cylinder (Δp = p(front) - p(back)).
FRONT, BACK = (0.15, 0.2), (0.25, 0.2)
#: The rectangle around the cylinder over which the momentum balance gives its force:
#: x0, x1, y0, y1 (m), 0.5 D and more from the cylinder and 0.05 m from the plates.
BALANCE_BOX = (0.08, 0.40, 0.05, 0.36)
#: Sections x = const (m) through which :meth:`DFGCylinderCase.profile` measures the
#: volume flux, one per entry of the profile (72), from the inflow to the outflow.
FLUX_SECTIONS = np.linspace(0.05, 2.15, 72)


@cache
def _section_quadrature(sections: tuple[float, ...], spacing: float
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Gauss-Legendre points (M, 2), weights (M,) in m and section indices (M,) of the stretches
    of each section x = const between the plates and the cylinder, about one point per
    ``spacing`` (:meth:`DFGCylinderCase.section_flux`); made once per set of sections, since
    a run measures the same ones at every report time (read-only arrays)."""
    points, weights, owner = [], [], []
    R = 0.5 * DIAMETER
    for k, xs in enumerate(sections):
        dx = abs(xs - CENTRE[0])
        half = math.sqrt(R * R - dx * dx) if dx < R else 0.0
        stretches = ([(0.0, CENTRE[1] - half), (CENTRE[1] + half, HEIGHT)] if half
                     else [(0.0, HEIGHT)])
        for y0, y1 in stretches:
            m = max(4, math.ceil((y1 - y0) / spacing))
            g, w = np.polynomial.legendre.leggauss(m)
            points.append(np.column_stack([np.full(m, xs), y0 + 0.5 * (y1 - y0) * (g + 1)]))
            weights.append(0.5 * (y1 - y0) * w)
            owner.append(np.full(m, k))
    out = (np.concatenate(points), np.concatenate(weights), np.concatenate(owner))
    for a in out:
        a.flags.writeable = False
    return out


#: The Wendland C2 kernel: it has no pairing instability (Dehnen & Aly 2012), and the fluid
#: next to the inlet and the plates, compressed by the start-up, clumped with the cubic and
#: the quintic spline (a channel without the cylinder diverged at t = 0.85 s with either, and
#: ran stably to 2 s with this kernel).
PRESET_CHOICES: dict[str, dict[str, Any]] = {
    "default": {
        "kernel": "wendland_c2", "h_factor": 1.5, "density": "consistent_continuity",
        "eos": "linear", "viscosity": "consistent_laplacian", "wall": "mls_wall",
        "wall_pressure": "hydrostatic", "integrator": "leapfrog", "shifting": "fickian",
        "density_rate": "field", "xsph": 0.0, "diffusion": 0.0,
    },
    # Fixed points (Eulerian SPH): no particle disorder next to the walls and no particles
    # created or deleted; 2D-1 only (DFGCylinderCase.__attrs_post_init__).
    "eulerian": {
        "kernel": "wendland_c2", "h_factor": 1.5, "density": "consistent_continuity",
        "eos": "linear", "viscosity": "consistent_laplacian", "wall": "mls_wall",
        "wall_pressure": "momentum", "integrator": "leapfrog", "shifting": "eulerian",
        "density_rate": "field", "xsph": 0.0, "diffusion": 0.0,
    },
}


@cache
def reference() -> dict[str, dict[str, dict[str, float | None]]]:
    """The benchmark's values: ``{benchmark: {quantity: {"lower", "upper", "reference"}}}``."""
    ref = resources.files("pysph_lite.cases") / "data" / "schaefer_turek_1996.csv"
    lines = [ln for ln in ref.read_text().splitlines() if ln and not ln.startswith("#")]
    out: dict[str, dict[str, dict[str, float | None]]] = {}
    for row in csv.DictReader(lines):
        vals = {k: (float(row[k]) if row[k] else None) for k in ("lower", "upper", "reference")}
        out.setdefault(row["benchmark"], {})[row["quantity"]] = vals
    return out


def target(benchmark: str, quantity: str) -> float:
    """The value a quantity is compared with: the high-accuracy reference where there is one,
    else the middle of the paper's bounds."""
    r = reference()[benchmark][quantity]
    if r["reference"] is not None:
        return float(r["reference"])
    assert r["lower"] is not None and r["upper"] is not None
    return 0.5 * (float(r["lower"]) + float(r["upper"]))


def _crossings(t: np.ndarray, f: np.ndarray) -> np.ndarray:
    """Times at which ``f`` crosses zero upwards (linear interpolation)."""
    k = np.flatnonzero((f[:-1] < 0.0) & (f[1:] >= 0.0))
    return t[k] - f[k] * (t[k + 1] - t[k]) / (f[k + 1] - f[k])


def _peak(t: np.ndarray, f: np.ndarray, k: int) -> tuple[float, float]:
    """The maximum near sample ``k`` by the parabola through its neighbours: ``(t, f)``."""
    if 0 < k < f.size - 1:
        a, b, c = f[k - 1], f[k], f[k + 1]
        den = a - 2 * b + c
        if den < 0:
            s = 0.5 * (a - c) / den
            dt = 0.5 * (t[k + 1] - t[k - 1])
            return float(t[k] + s * dt), float(b - 0.25 * (a - c) * s)
    return float(t[k]), float(f[k])


_optional_non_negative = attrs.validators.optional(non_negative)


def _takes(group: str, name: str, parameter: str) -> bool:
    """Whether the component registered as ``name`` has the attrs field ``parameter``."""
    cls = registry.get(group, name)
    return attrs.has(cls) and parameter in attrs.fields_dict(cls)


@attrs.frozen
class DFGCylinderCase(LatticeCase):
    """The DFG flow around a cylinder, 2-D benchmarks 2D-1 and 2D-2 (module docstring).

    Parameters (SI units)
    ---------------------
    benchmark:
        ``"2D-1"`` (Re = 20, steady) or ``"2D-2"`` (Re = 100, periodic).
    n:
        Resolution ``D/Δ``, a multiple of 10 (so that the channel height is whole spacings).
    c:
        Sound speed (None: 15 U_m, Mach 0.067 on the axis; on fixed points at D/Δ = 10,
        30 U_m gave c_D 0.7 % lower and steady sooner, the weak compressibility's share,
        docs/open_boundaries.md).
    ramp:
        Time over which the inflow rises from rest to the benchmark's, s (None: 3 s for
        2D-1, longer than the channel's quarter-wave acoustic period 4 L/c ≈ 2 s, so that
        the start-up hardly rings it; 1 s for 2D-2, where c is five times higher).
    window:
        Length of the end of the run over which the benchmark quantities are taken, s
        (None: 2 s for 2D-1, the period 4 L/c ≈ 2 s of the channel's quarter-wave acoustic
        mode, which the start-up leaves ringing at a few per cent of c_D; 1.5 s for 2D-2).
    relaxation:
        Time constant of the outlet's running mean of the outflow velocity, s (None:
        0.2 s for 2D-1, 1 s for 2D-1 on fixed points, 0.05 s for 2D-2, below the shedding
        period). While the inflow rises the mean lags the outflow by about
        ``relaxation × dU/dt``, and the outlet holds the pressure ``ρ c`` times half that
        above ``p_ref``: the channel fills with the difference (0.5 s with a 1 s ramp held
        0.4 Pa, more than three times the benchmark's Δp). A mean that follows the
        outflow faster than the channel's quarter-wave acoustic period (about 2 s for
        2D-1) makes the outlet a fixed-pressure end for that mode, which then rings: on
        fixed points, where no particle disorder damps it, c_D oscillated by ±7 % with
        0.2 s and by under 1 % with 1 s.
    diffusion:
        ``δ`` of the density diffusion added to the density scheme (None: the preset's
        for 2D-1, 0.05 for 2D-2, where it halves the particle-scale pressure noise next
        to the cylinder; 0 for none; see :func:`~pysph_lite.density.builtin.diffusion_term`).
        A density scheme without one (summation density, which integrates no rate) does
        not take the preset's δ, and refuses one that is set.
    density_relaxation:
        ``τ`` of the density scheme's relaxation towards summation density, s
        (:func:`~pysph_lite.density.builtin.relaxation_term`; None: 0.05 s with moving
        particles, a sixth of 2D-2's shedding period, none on fixed points; 0: none). It
        ties the particles' volumes to their spacing, which the fitted divergence of
        consistent continuity does not see: without it the fluid's particle count
        drifts, and c_D with it (docs/open_boundaries.md, 2D-2). Moving particles only,
        and a density scheme that integrates a rate (one without takes none). With it and
        the tensile control, 2D-1's c_D at D/Δ = 10 and 20 is −3.0 and −0.1 % (−1.3 and
        +1.5 % with eq. (12) and no relaxation).
    p_background:
        Background pressure ``p_b`` of the equation of state, which the outlet also holds
        as its reference pressure, Pa (None: 0). It shifts the pressure without changing
        its gradient, the force on the closed cylinder or Δp. With the symmetric pressure
        term of eq. (12) (the Simulation's default ``pressure_form``), 2D-2 needs one: its
        pressure is negative where the flow is fastest and in the wake, and eq. (12) there
        pulls particles together and towards the wall (the tensile instability; with
        ``p_b = 0`` a run at D/Δ = 10 left the density band at t = 2.30 s). The drag
        then moves with ``p_b`` and with ``density_relaxation``'s τ, about 2.4 % per
        pascal (docs/open_boundaries.md). The default pressure term with moving
        particles, the tensile-instability control (``pressure_form =
        "tensile_control"``), has no such instability and takes none.
    cylinder_fit:
        Radius of the cylinder wall's fit in kernel supports (None: 1.5 with moving
        particles, whose noise a narrower fit amplifies; 1 on fixed points, which carry no
        such noise: the wider fit resolves the curved wall less well, and gave c_D 2.2 %
        low at D/Δ = 10 against 0.6 % with one support).
    kick:
        Peak speed of the cylinder's surface in a short spin about its axis, over the mean
        inflow velocity U (None: 0.5 for 2D-2, none for 2D-1; 0: none; positive
        counter-clockwise). The spin's angular velocity rises and falls as sin²
        (:class:`~pysph_lite.boundaries.walls.AngularPulse`) over ``kick_duration`` from
        ``kick_start``; after it the wall is at rest again. The benchmark's 2D-2 values
        are those of the periodic state, whatever its start: the spin breaks the wake's
        symmetry at once, and at D/Δ = 20 the run is periodic by t = 3.5 s, where without
        it the wake took until t = 4.5 s to start shedding fully and was still settling
        at 8 s; at D/Δ = 10 the periodic state is the same with and without it
        (docs/open_boundaries.md).
    kick_start, kick_duration:
        When the spin starts and how long it lasts, s (None: at the end of the inflow's
        ramp; one shedding period of the benchmark's St, ``D/(0.3 U)``).
    wall_pressure:
        The ``pressure`` option of a wall that takes one (``mls_wall``): ``"hydrostatic"``
        (preset ``default``) or ``"momentum"`` (preset ``eulerian``: the wall-normal
        momentum balance with its viscous term, which the stagnation point of a body in a
        flow at Re = 20 needs; on fixed points it gave Δp +24 % against +38 % at D/Δ = 10
        and +2.9 % against +20 % at 20, c_D alike).
    plate_wall:
        The plates' wall, a registered wall (None: the one of ``wall``, on the cylinder as
        well). See docs/open_boundaries.md for what the plates' wall does to the fluid
        next to them.
    density_rate:
        The shifting's ``density_rate`` (:class:`~pysph_lite.shifting.base.ParticleShifting`),
        ``"field"`` in both presets. ``"volume"`` (the density of a shifted particle
        follows its volume) keeps the particles filling the channel without the cylinder
        (at D/Δ = 10, 0.6 % of the volume lost in 4 s against 6.3 %), but with the cylinder
        2D-2 diverged at t = 0.55 s next to its upper rear shoulder
        (docs/open_boundaries.md). Fixed points (``eulerian``) take ``"field"`` only.
    kernel, h_factor, density, eos, viscosity, wall, integrator, shifting, xsph, cfl, dt:
        Override the preset's choice (registry names; ``shifting = "none"`` for none).
    """

    preset_choices: ClassVar[dict[str, dict[str, Any]]] = PRESET_CHOICES
    lattice_dim: ClassVar[int] = 2

    presets: ClassVar[dict[str, str]] = {
        "default": "Lagrangian particles with Fickian shifting, consistent operators, mls walls, "
                   "velocity inlet and non-reflecting outlet",
        "eulerian": "the same on fixed points (Eulerian SPH), for the steady 2D-1",
    }
    run_metrics: ClassVar[tuple[str, ...]] = ("st", "cd_max", "cl_max", "dp_half",
                                              "cd_periodic", "cl_periodic")
    #: Every 0.01 s (33 samples per shedding period of 2D-2), to 60 s.
    report_times: ClassVar[tuple[float, ...]] = tuple(round(0.01 * k, 6)
                                                     for k in range(1, 6001))

    benchmark: str = attrs.field(default="2D-1", validator=one_of(tuple(U_MAX)))
    n: int = attrs.field(default=20, validator=int_at_least(10))
    c: float | None = attrs.field(default=None, validator=optional_positive)
    ramp: float | None = attrs.field(default=None, validator=_optional_non_negative)
    window: float | None = attrs.field(default=None, validator=optional_positive)
    relaxation: float | None = attrs.field(default=None, validator=optional_positive)
    diffusion: float | None = attrs.field(default=None, validator=_optional_non_negative)
    density_relaxation: float | None = attrs.field(default=None,
                                                   validator=_optional_non_negative)
    p_background: float | None = attrs.field(default=None, validator=_optional_non_negative)
    cylinder_fit: float | None = attrs.field(default=None, validator=optional_positive)
    kick: float | None = attrs.field(default=None,
                                     validator=attrs.validators.optional(finite))
    kick_start: float | None = attrs.field(default=None, validator=_optional_non_negative)
    kick_duration: float | None = attrs.field(default=None, validator=optional_positive)
    kernel: str | None = None
    h_factor: float | None = attrs.field(default=None, validator=optional_positive)
    density: str | None = None
    eos: str | None = None
    viscosity: str | None = None
    wall: str | None = None
    plate_wall: str | None = attrs.field(default=None, validator=registered_wall)
    wall_pressure: str | None = attrs.field(
        default=None, validator=attrs.validators.optional(one_of(("momentum", "hydrostatic"))))
    integrator: str | None = None
    shifting: str | None = None
    density_rate: str | None = attrs.field(
        default=None, validator=attrs.validators.optional(one_of(DENSITY_RATES)))
    xsph: float | None = None
    cfl: float | None = attrs.field(default=None, validator=optional_positive)
    dt: float | None = attrs.field(default=None, validator=optional_positive)

    def __attrs_post_init__(self) -> None:
        super().__attrs_post_init__()
        if self.n % 10:
            raise ConfigurationError(
                f"DFGCylinderCase.n = {self.n}: D/Δ must be a multiple of 10, so that the "
                f"channel height H = 4.1 D is a whole number of spacings (e.g. 10, 20, 30)")
        if self.benchmark == "2D-2" and self.fixed_points:
            # Central differences of the convective term on fixed points oscillate above a
            # cell Reynolds number U_m Δ/ν of about 2; 2D-2 has 15 at D/Δ = 10, and a run
            # on fixed points there diverged in front of the cylinder at t = 1.76 s.
            raise ConfigurationError(
                f"dfg: benchmark 2D-2 needs moving particles, got shifting = "
                f"{self.choice('shifting')!r} (fixed points; the cell Reynolds number "
                f"U_m Δ/ν = {self.U_m * self.spacing / NU:g} is above the 2 or so up to which "
                "central differences of the convective term do not oscillate); use the "
                "default preset")
        if self.density_relaxation and self.fixed_points:
            raise ConfigurationError(
                f"dfg: density_relaxation = {self.density_relaxation:g} needs moving "
                f"particles, got shifting = {self.choice('shifting')!r} (fixed points, whose "
                "summation density never changes, so their pressure would decay); set "
                "density_relaxation=0 or use the default preset")
        # A component without the parameter does not take the preset's value (summation
        # density integrates no rate to diffuse; p = c²ρ has its own background, c²ρ0);
        # a value that is set is refused.
        for key, group, field, off in (
                ("diffusion", "density", "diffusion", "set diffusion=0"),
                ("density_relaxation", "density", "relaxation", "set density_relaxation=0"),
                ("p_background", "eos", "p_background", "set p_background=0"),
                ("density_rate", "shifting", "density_rate", "leave it unset")):
            name = self.choice(group)
            if getattr(self, key) and (name in (None, "none")
                                       or not _takes(group, name, field)):
                takes = [n for n in registry.names(group) if _takes(group, n, field)]
                raise ConfigurationError(
                    f"dfg: {key} = {getattr(self, key)!r} needs a component with {field}; "
                    f"{group} {name!r} has none (those with it: {', '.join(takes)}; or "
                    f"{off})")

    # ---- configuration ----------------------------------------------------------------
    @property
    def fixed_points(self) -> bool:
        """Whether the run's shifting technique keeps the particles in place."""
        name = self.choice("shifting")
        if name in (None, "none"):
            return False
        return bool(getattr(registry.get("shifting", name), "fixed_points", False))

    @property
    def U_m(self) -> float:
        """Maximum inflow velocity, m/s."""
        return U_MAX[self.benchmark]

    @property
    def U(self) -> float:
        """Mean inflow velocity 2 U_m/3, m/s."""
        return 2.0 * self.U_m / 3.0

    @property
    def reynolds(self) -> float:
        """U D/ν."""
        return self.U * DIAMETER / NU

    @property
    def spacing(self) -> float:
        """Particle spacing Δ = D/n, m."""
        return DIAMETER / self.n

    @property
    def sound_speed(self) -> float:
        """The equation of state's c, m/s."""
        return float(self.c) if self.c is not None else 15.0 * self.U_m

    @property
    def ramp_time(self) -> float:
        """Time of the inflow's rise from rest, s."""
        if self.ramp is not None:
            return float(self.ramp)
        return 3.0 if self.benchmark == "2D-1" else 1.0

    @property
    def averaging_window(self) -> float:
        """The end of the run the benchmark quantities are taken over, s."""
        if self.window is not None:
            return float(self.window)
        return 2.0 if self.benchmark == "2D-1" else 1.5

    @property
    def outlet_relaxation(self) -> float:
        """The outlet's running-mean time constant in force, s (``relaxation``)."""
        if self.relaxation is not None:
            return float(self.relaxation)
        if self.benchmark == "2D-2":
            return 0.05
        return 1.0 if self.fixed_points else 0.2

    @property
    def low_pass_cutoff(self) -> float:
        """Cut-off of the low-pass filter of 2D-2's force series, Hz: half the frequency
        ``c/(2H)`` of the channel's first transverse acoustic mode (13.7 Hz at the default
        c), far above the shedding's lift (about 3 Hz), drag (6 Hz) and the lift's third
        harmonic (9 Hz)."""
        return 0.25 * self.sound_speed / HEIGHT

    @property
    def density_diffusion(self) -> float:
        """The density diffusion's δ in force (``diffusion``; 0 for a density scheme
        without one, which integrates no rate)."""
        if not _takes("density", self.choice("density"), "diffusion"):
            return 0.0
        if self.diffusion is not None:
            return float(self.diffusion)
        return 0.05 if self.benchmark == "2D-2" else float(self.choice("diffusion"))

    @property
    def relaxation_time(self) -> float:
        """``τ`` of the density's relaxation towards summation density in force, s
        (``density_relaxation``; unset, 0.05 s with moving particles and none on fixed
        points; none for a density scheme without one, which refuses a value that is
        set)."""
        if not _takes("density", self.choice("density"), "relaxation"):
            return 0.0
        if self.density_relaxation is not None:
            return float(self.density_relaxation)
        return 0.0 if self.fixed_points else 0.05

    @property
    def background_pressure(self) -> float:
        """The equation of state's ``p_b`` and the outlet's reference pressure, Pa
        (``p_background``; 0 by default, and for an equation of state without one, which
        refuses a value that is set)."""
        return float(self.p_background or 0.0)

    @property
    def pressure_form(self) -> str:
        """The form of the pressure term the case's Simulation gets
        (:attr:`~pysph_lite.simulation.Simulation.pressure_form`; the setting
        ``pressure_form`` of ``[simulation]`` or ``--set`` replaces it): with moving
        particles the tensile-instability control, which lets 2D-2 run without a
        background pressure and leaves its drag hardly moving with
        ``density_relaxation``'s τ (2D-2's St and the periodic part of c_D max −2.0 and
        +1.1 % at D/Δ = 10, +2.8 and −6.1 % at 20 with the spin, ``kick``; 2D-1's c_D
        −3.0 and −0.1 %,
        docs/open_boundaries.md); eq. (12) on fixed points (preset ``eulerian``), whose
        results were measured with it."""
        return "symmetric" if self.fixed_points else "tensile_control"

    @property
    def cylinder_fit_radius(self) -> float:
        """The cylinder wall's fit radius in force, kernel supports (``cylinder_fit``)."""
        if self.cylinder_fit is not None:
            return float(self.cylinder_fit)
        return 1.0 if self.fixed_points else 1.5

    @property
    def kick_pulse(self) -> AngularPulse | None:
        """The cylinder's angular velocity ω(t), rad/s (``kick``; None without a spin)."""
        kick = self.kick if self.kick is not None else (0.5 if self.benchmark == "2D-2"
                                                         else 0.0)
        if not kick:
            return None
        start = self.ramp_time if self.kick_start is None else float(self.kick_start)
        duration = (DIAMETER / (0.3 * self.U) if self.kick_duration is None
                    else float(self.kick_duration))
        return AngularPulse(peak=kick * self.U / (0.5 * DIAMETER), start=start,
                            duration=duration)

    @property
    def default_t_end(self) -> float:  # type: ignore[override]
        """8 s for 2D-1, steady (the 3 s ramp and five more seconds); 5 s for 2D-2, periodic
        from about 2 s after the spin (``kick``) that ends at 1.33 s, and a window of 1.5 s
        (with ``kick=0``, give a later ``--t-end``: the wake then starts by itself, 3–4 s
        later at D/Δ = 20)."""
        return 8.0 if self.benchmark == "2D-1" else 5.0

    def velocity_scale(self) -> float:
        return self.U

    def refine(self, factor: int) -> DFGCylinderCase:
        return attrs.evolve(self, n=self.n * factor)

    @property
    def lag(self) -> float:
        """Exchange lag of the open boundaries: a quarter spacing, m."""
        return 0.25 * self.spacing

    @property
    def buffer_columns(self) -> int:
        """Lattice columns of each buffer: the support plus the lag, rounded up."""
        reach = self.reach()
        return math.ceil((reach + self.lag) / self.spacing - 1e-9)

    def domain(self, cylinder: bool = True) -> Domain:
        """The channel with its buffers and (unless ``cylinder`` is False) the cylinder,
        periodic along x (no end walls)."""
        lb = self.buffer_columns * self.spacing
        solids = {"cylinder": Circle(CENTRE, 0.5 * DIAMETER)} if cylinder else {}
        return Domain(Rectangle((-lb, 0.0), (LENGTH + lb, HEIGHT)), solids=solids,
                      periodic={0: (-lb, LENGTH + lb)}, wall_name="plates")

    def discretisation(self, cylinder: bool = True) -> Any:
        """Fluid (and buffer) lattice points, wall layers and surface points."""
        return self.domain(cylinder).discretise(self.spacing, self.reach())

    def size(self) -> CaseSize:
        return CaseSize(particles=self.discretisation().n, dim=2)

    def quadrature(self) -> SurfaceQuadrature:
        """``8 n`` equally spaced points on the cylinder, normals out of it."""
        m = 8 * self.n
        th = 2.0 * math.pi * (np.arange(m) + 0.5) / m
        nrm = np.column_stack([np.cos(th), np.sin(th)])
        return SurfaceQuadrature(np.asarray(CENTRE) + 0.5 * DIAMETER * nrm, nrm,
                                 np.full(m, math.pi * DIAMETER / m))

    def profile_function(self) -> ParabolicProfile:
        """The inflow, ramped from rest."""
        return ParabolicProfile(U_max=self.U_m, H=HEIGHT, axis=1, direction=0,
                                ramp=self.ramp_time)

    def inflow_flux(self, t: float) -> float:
        """The inflow's volume flux ``U H`` at time ``t`` (s), ramp included, m²/s."""
        return self.U * HEIGHT * self.profile_function().scale(t)

    # ---- building ---------------------------------------------------------------------
    def setup(self, cylinder: bool = True) -> dict[str, Any]:
        """The benchmark's simulation; with ``cylinder=False`` the same channel, inflow and
        outflow without the cylinder, whose exact solution is the inflow's Poiseuille flow
        throughout (the open boundaries' check of docs/open_boundaries.md; the case's
        measurements need the cylinder)."""
        disc = self.discretisation(cylinder)
        particles = disc.to_particles(RHO)
        x = particles.x
        lb = self.buffer_columns * self.spacing
        inlet = np.flatnonzero(disc.fluid & (x[:, 0] < 0.0))
        outlet = np.flatnonzero(disc.fluid & (x[:, 0] > LENGTH))
        particles.fluid[inlet] = False
        particles.fluid[outlet] = False
        plates = disc.wall_indices("plates")
        cls = registry.get("boundaries", self.choice("wall"))
        plate_cls = cls if self.plate_wall is None else registry.get("boundaries", self.plate_wall)
        zero = np.zeros(2)
        # The fit of mls_wall over 1.5 supports: over one, its extrapolation into the wall
        # amplifies particle noise (6 times, rms) into an oscillation that grew along the
        # plates and diverged at t = 2.4 s (ExtrapolatedWall.radius). On fixed points the
        # plates need it too (one support diverged at the outlet's corners at t = 3.4 s).
        walls = [make_wall(plate_cls, plates, zero, surface_points=disc.surface[plates],
                           body="plates", radius=1.5, pressure=self.choice("wall_pressure"))]
        if cylinder:
            cyl = disc.wall_indices("cylinder")
            spin = self.kick_pulse
            walls.append(make_wall(cls, cyl, zero, surface_points=disc.surface[cyl],
                                   quadrature=self.quadrature(), body="cylinder",
                                   angular_velocity=spin,
                                   centre=None if spin is None else np.asarray(CENTRE),
                                   moves=None if spin is None else False,
                                   radius=self.cylinder_fit_radius,
                                   pressure=self.choice("wall_pressure")))
        eos_options: dict[str, float] = {"c": self.sound_speed, "rho0": RHO}
        if self.background_pressure:
            eos_options["p_background"] = self.background_pressure
        eos = registry.create("eos", self.choice("eos"), **eos_options)
        # the outlet holds the pressure of the fluid at rest (p_b, or c²ρ0 for p = c²ρ)
        p_ref = float(eos.pressure(np.array([RHO]))[0])
        ends = [VelocityInlet(inlet, (0.0, 0.0), (1.0, 0.0), lb, lag=self.lag,
                              profile=self.profile_function()),
                NonReflectingOutlet(outlet, (LENGTH, 0.0), (-1.0, 0.0), lb, lag=self.lag,
                                    pressure=p_ref, relaxation=self.outlet_relaxation)]
        kwargs: dict[str, Any] = {
            "particles": particles,
            "kernel": self.kernel_of_run(),
            "h": self.smoothing_length(),
            "eos": eos,
            "density": self._density(),
            "viscosity": registry.create("viscosity", self.choice("viscosity"), mu=NU * RHO),
            "boundaries": [*ends, *walls],
            "integrator": registry.create("integrators", self.choice("integrator")),
            "xsph": float(self.choice("xsph")),
            "shifting": self._shifting(),
            "pressure_form": self.pressure_form,
            "dt": self.dt,
            "bounds": (np.array([-lb, 0.0]), np.array([LENGTH + lb, HEIGHT])),
        }
        if self.cfl is not None:
            kwargs["cfl"] = self.cfl
        return kwargs

    def _shifting(self) -> Any:
        name = self.choice("shifting")
        if name in (None, "none"):
            return None
        if _takes("shifting", name, "density_rate"):
            return registry.create("shifting", name, density_rate=self.choice("density_rate"))
        return registry.create("shifting", name)

    def _density(self) -> Any:
        cls = registry.get("density", self.choice("density"))
        options: dict[str, float] = {}
        if self.density_diffusion:
            options["diffusion"] = self.density_diffusion
        if self.relaxation_time:
            options["relaxation"] = self.relaxation_time
            options["rest_sum"] = self.kernel_of_run().lattice_sum(self.smoothing_length(),
                                                                   self.spacing)
        return cls(**options)

    # ---- measuring --------------------------------------------------------------------
    def coefficients(self, force: np.ndarray) -> tuple[float, float]:
        """``(c_D, c_L)`` of a force (N/m) on the cylinder."""
        q = 0.5 * RHO * self.U**2 * DIAMETER
        return float(force[0] / q), float(force[1] / q)

    def _fit(self, sim: Simulation, points: np.ndarray, field: np.ndarray) -> np.ndarray:
        from ..sampling import fit_at

        p = sim.particles
        fl = np.flatnonzero(p.fluid)
        near = fl[np.linalg.norm(p.x[fl] - np.asarray(CENTRE), axis=1) < 0.5]
        fit = fit_at(points, p.x[near], field[near], kernel=sim.kernel, h=sim.h,
                     radius=sim.kernel.radius(sim.h))
        if not fit.ok.all():
            raise ConfigurationError(
                f"dfg: the fit failed at {int((~fit.ok).sum())} sample points (too few fluid "
                "particles in reach)")
        return fit.value

    def momentum_balance(self, sim: Simulation, points_per_metre: int = 600) -> np.ndarray:
        """The force on the cylinder (N/m) from the momentum balance of the fluid in
        :data:`BALANCE_BOX`: ``F = ∮ (σ·n - ρ u (u·n)) dS`` over the rectangle (``n`` out of
        it, ``σ = -p I + μ (∇u + ∇uᵀ)``), with ``p``, ``u`` and ``∇u`` fitted at midpoint
        quadrature points of its sides, less the rate of change ``d/dt ∫ ρ u dV`` of the
        momentum inside (:meth:`box_momentum_rate`), from the latest evaluation's
        acceleration: on fixed points summed over the particles, with moving particles
        fitted as the local ``∂u/∂t`` inside the box. Without that rate the balance holds
        for a steady flow only; in the shedding of 2D-2 the box's momentum changes by as
        much as the lift."""
        x0, x1, y0, y1 = BALANCE_BOX
        corners = np.array([(x0, y0), (x1, y0), (x1, y1), (x0, y1)])
        outward = np.array([(0.0, -1.0), (1.0, 0.0), (0.0, 1.0), (-1.0, 0.0)])
        pts, nrm, w = [], [], []
        for k in range(4):
            a, b = corners[k], corners[(k + 1) % 4]
            length = float(np.linalg.norm(b - a))
            m = max(8, math.ceil(points_per_metre * length))
            s_ = (np.arange(m) + 0.5) / m
            pts.append(a + s_[:, None] * (b - a))
            nrm.append(np.tile(outward[k], (m, 1)))
            w.append(np.full(m, length / m))
        P, N, Wq = np.concatenate(pts), np.concatenate(nrm), np.concatenate(w)
        from ..sampling import fit_at

        p = sim.particles
        fl = np.flatnonzero(p.fluid)
        # one fit for u and p: the same points, sources and weights
        fit = fit_at(P, p.x[fl], np.column_stack([p.v[fl], p.p[fl]]), kernel=sim.kernel,
                     h=sim.h, radius=sim.kernel.radius(sim.h))
        if not fit.ok.all():
            raise ConfigurationError("dfg: the momentum balance's fit failed on its box")
        d = p.dim
        u, G = fit.value[:, :d], fit.gradient[:, :, :d]  # G[m, a, c] = ∂u_c/∂x_a
        pressure = fit.value[:, d]
        mu = NU * RHO
        strain = G + np.transpose(G, (0, 2, 1))      # symmetric: ∂u_c/∂x_a + ∂u_a/∂x_c
        traction = -pressure[:, None] * N + mu * np.einsum("mac,ma->mc", strain, N)
        flux = RHO * u * np.einsum("ma,ma->m", u, N)[:, None]
        force = ((traction - flux) * Wq[:, None]).sum(axis=0)
        return force - self.box_momentum_rate(sim)

    def box_momentum_rate(self, sim: Simulation) -> np.ndarray:
        """``d/dt ∫ ρ u dV`` over the fluid in :data:`BALANCE_BOX`, N/m, at the latest
        evaluation.

        * On fixed points: ``Σ w_a m_a a_a`` over the fluid particles, ``w_a`` the fraction
          of particle a's lattice cell (side Δ) inside the box, ``a_a`` the latest
          acceleration (there the local ``∂v/∂t``).
        * With moving particles the box is not a set of particles: the local rate
          ``∂u/∂t = a - (ẋ·∇) u`` (``a`` the rate of ``v`` along the path, which moves with
          the drift velocity ``ẋ``, shift included) is fitted at the centres of the
          lattice cells of the box outside the cylinder and summed, times the fitted ρ and
          the cell area. The ``u ∂ρ/∂t`` part is left out: it is of the order of the
          Mach number squared.
        """
        p = sim.particles
        a = sim.model.latest_acceleration
        if a.shape != p.v.shape:
            return np.zeros(p.dim)
        fl = np.flatnonzero(p.fluid)
        x0, x1, y0, y1 = BALANCE_BOX
        dx = self.spacing
        if getattr(sim.shifting, "fixed_points", False):
            half = 0.5 * dx
            w = np.ones(fl.size)
            for k, (lo, hi) in enumerate(((x0, x1), (y0, y1))):
                xk = p.x[fl, k]
                w *= np.clip(np.minimum(xk + half, hi) - np.maximum(xk - half, lo), 0.0, None)
            w /= dx**2
            return (w * p.m[fl]) @ a[fl]
        from ..sampling import fit_at

        gx, gy = np.meshgrid(np.arange(x0 + 0.5 * dx, x1, dx), np.arange(y0 + 0.5 * dx, y1, dx))
        cells = np.column_stack([gx.ravel(), gy.ravel()])
        cells = cells[np.linalg.norm(cells - np.asarray(CENTRE), axis=1) > 0.5 * DIAMETER]
        d = p.dim
        xdot = sim.model.latest_drift_velocity
        fit = fit_at(cells, p.x[fl], np.column_stack([p.v[fl], a[fl], xdot[fl], p.rho[fl]]),
                     kernel=sim.kernel, h=sim.h, radius=sim.kernel.radius(sim.h))
        if not fit.ok.all():
            raise ConfigurationError("dfg: the momentum balance's fit failed inside its box")
        grad_u = fit.gradient[:, :, :d]  # [m, a, c] = ∂u_c/∂x_a
        local = fit.value[:, d:2 * d] - np.einsum("ma,mac->mc", fit.value[:, 2 * d:3 * d],
                                                   grad_u)
        return (fit.value[:, 3 * d] @ local) * dx**2

    def forces(self, sim: Simulation) -> dict[str, np.ndarray]:
        """The traction on the cylinder integrated over its surface (``cylinder``) and the
        momentum balance around it (``cylinder_balance``, :meth:`momentum_balance`)."""
        from ..forces import body_forces

        out = dict(body_forces(sim))
        out["cylinder_balance"] = self.momentum_balance(sim)
        return out

    def pressure_difference(self, sim: Simulation) -> float:
        """``p(0.15, 0.2) - p(0.25, 0.2)``, Pa."""
        v = self._fit(sim, np.array([FRONT, BACK]), sim.particles.p)[:, 0]
        return float(v[0] - v[1])

    def errors(self, sim: Simulation) -> dict[str, float]:
        """Instantaneous relative deviations of c_D, c_L (from the momentum balance) and Δp
        from the benchmark's values (module docstring; for 2D-2 from the maxima, so only
        indicative)."""
        cd, cl = self.coefficients(self.momentum_balance(sim))
        dp = self.pressure_difference(sim)
        b = self.benchmark
        out = {"cd": abs(cd / target(b, "cd") - 1.0), "cl": abs(cl / target(b, "cl") - 1.0),
               "dp": abs(dp / target(b, "dp") - 1.0)}
        if not all(math.isfinite(v) for v in out.values()):
            raise ConfigurationError("dfg: the force on the cylinder is not finite")
        return out

    def profile(self, sim: Simulation) -> dict[str, np.ndarray]:
        """Pressure on the cylinder every 5° (``theta`` from the rear, counter-clockwise),
        u on the wake's axis y = 0.2 at as many points from x = 0.25 to 0.45 m, and the
        volume flux through as many sections (:data:`FLUX_SECTIONS`, :meth:`section_flux`)."""
        th = np.deg2rad(np.arange(0.0, 360.0, 5.0))
        pts = np.asarray(CENTRE) + 0.5 * DIAMETER * np.column_stack([np.cos(th), np.sin(th)])
        p_s = self._fit(sim, pts, sim.particles.p)[:, 0]
        xw = np.linspace(0.25, 0.45, th.size)
        u_w = self._fit(sim, np.column_stack([xw, np.full(th.size, CENTRE[1])]),
                        sim.particles.v)[:, 0]
        return {"theta": np.rad2deg(th), "p_surface": p_s, "x_wake": xw, "u_wake": u_w,
                "x_section": FLUX_SECTIONS,
                "q_section": self.section_flux(sim.particles.x, sim.particles.v[:, 0],
                                               sim.particles.fluid)}

    def section_flux(self, x: np.ndarray, u: np.ndarray, fluid: np.ndarray,
                     sections: np.ndarray = FLUX_SECTIONS) -> np.ndarray:
        """Volume flux ``∫ u dy`` (m²/s) through the fluid part of each section x = const,
        from the positions ``x`` (N, 2, m), the velocity's x-component ``u`` (N, m/s) and
        the fluid mask of a state (a run's or a snapshot's).

        u is fitted at Gauss-Legendre points of each stretch of the section between the
        plates and the cylinder, about one per spacing, so the integral is exact for a
        velocity quadratic in x and y. An incompressible flow passes the inflow's ``U H``
        through every section, the weak compressibility stores or releases a little; a
        fluid whose particles spread out while its continuity density stays at ρ0 passes
        more (docs/open_boundaries.md).
        """
        from ..sampling import fit_at

        sections = np.asarray(sections, dtype=float)
        pts, weights, owner = _section_quadrature(tuple(sections.tolist()), self.spacing)
        kernel, h = self.kernel_of_run(), self.smoothing_length()
        reach = kernel.radius(h)
        fl = np.flatnonzero(np.asarray(fluid, dtype=bool))
        near = fl[(x[fl, 0] > pts[:, 0].min() - reach) & (x[fl, 0] < pts[:, 0].max() + reach)]
        fit = fit_at(pts, x[near], np.asarray(u, dtype=float)[near], kernel=kernel, h=h,
                     radius=reach)
        if not fit.ok.all():
            raise ConfigurationError(
                f"dfg: the fit of the section flux failed at {int((~fit.ok).sum())} points "
                "(too few fluid particles in reach)")
        return np.bincount(owner, weights=weights * fit.value[:, 0], minlength=len(sections))

    @staticmethod
    def volume_ratio(m: np.ndarray, rho: np.ndarray, fluid: np.ndarray,
                     cylinder: bool = True) -> float:
        """The volume ``Σ m/ρ`` the fluid's particles stand for, over the area of the
        channel between the faces (less the cylinder's, unless ``cylinder`` is False), from
        a state's masses (kg/m), densities (kg/m²) and fluid mask. 1 on the initial lattice
        and for any flow that keeps the particles' volumes adding up to the domain's; the
        exchange lag moves the fluid's ends by up to a quarter spacing each."""
        fluid = np.asarray(fluid, dtype=bool)
        area = LENGTH * HEIGHT - (math.pi * 0.25 * DIAMETER**2 if cylinder else 0.0)
        return float(np.sum(m[fluid] / rho[fluid])) / area

    def summary_entries(self, sim: Simulation) -> dict[str, Any]:
        """``volume_ratio`` (:meth:`volume_ratio`) at the latest report time."""
        p = sim.particles
        return {"volume_ratio": self.volume_ratio(p.m, p.rho, p.fluid)}

    def plate_velocity(self, x: np.ndarray, v: np.ndarray, fluid: np.ndarray,
                       rows: int = 3, x_min: float = 0.6) -> float:
        """Mean velocity away from the plates (m/s) of the fluid within ``rows`` spacings of
        either plate and ``x_min < x < L``, from a state's positions ``x`` (N, 2, m),
        velocities ``v`` (N, 2, m/s) and fluid mask. The exact flow has none; fluid that
        leaves the plates (> 0) or goes to them (< 0) while the shift keeps its particles
        in place is a source or sink of volume (docs/open_boundaries.md, 2D-2)."""
        fluid = np.asarray(fluid, dtype=bool) & (x[:, 0] > x_min) & (x[:, 0] < LENGTH)
        band = rows * self.spacing
        lower, upper = fluid & (x[:, 1] < band), fluid & (x[:, 1] > HEIGHT - band)
        return float(np.concatenate([v[lower, 1], -v[upper, 1]]).mean())

    def series(self, records: list[dict[str, Any]], forces: list[tuple[Any, ...]],
               body: str = "cylinder") -> dict[str, np.ndarray]:
        """Time series from a run's records: ``t``, ``cd``, ``cl`` (the forces rows of
        ``body``: ``"cylinder"`` the surface traction, ``"cylinder_balance"`` the momentum
        balance) and ``dp`` (from the surface pressure at 180° and 0°)."""
        rows = [r for r in forces if r[1] == body]
        t = np.array([float(r[0]) for r in rows])
        cd = np.array([self.coefficients(np.array(r[2:4], dtype=float))[0] for r in rows])
        cl = np.array([self.coefficients(np.array(r[2:4], dtype=float))[1] for r in rows])
        dp_t = {float(rec["t"]): _dp_of(rec["profile"]) for rec in records}
        dp = np.array([dp_t.get(float(tt), math.nan) for tt in t])
        return {"t": t, "cd": cd, "cl": cl, "dp": dp}

    def results(self, records: list[dict[str, Any]], forces: list[tuple[Any, ...]]
                ) -> dict[str, Any]:
        s = self.series(records, forces)
        t = s["t"]
        if t.size < 3:
            return {}
        win = t >= t[-1] - self.averaging_window
        b = self.benchmark
        ref = {q: target(b, q) for q in reference()[b]}
        out: dict[str, Any] = {"benchmark": b, "reynolds": self.reynolds, "resolution": self.n,
                               "window_s": [float(t[win][0]), float(t[-1])], "reference": ref}
        # the volume flux through the sections over the window, against the inflow's
        ratios = [rec["profile"]["q_section"] / self.inflow_flux(rec["t"])
                  for rec in records if "q_section" in rec["profile"]
                  and float(rec["t"]) >= t[win][0] and self.inflow_flux(rec["t"]) > 0]
        if ratios:
            mean = np.mean(ratios, axis=0)
            out["flux_ratio"] = [float(mean.min()), float(mean.max())]
        if b == "2D-1":
            # c_D and c_L from the momentum balance (steady flow); the surface traction's
            # means too, for comparison (the pressure next to the wall carries a particle-
            # scale pattern that the traction fit picks up, docs/open_boundaries.md)
            bal = self.series(records, forces, body="cylinder_balance")
            if bal["t"].size == t.size:
                out.update(cd_surface=float(np.mean(s["cd"][win])),
                           cl_surface=float(np.mean(s["cl"][win])))
                s["cd"], s["cl"] = bal["cd"], bal["cl"]
            cd, cl, dp = (float(np.mean(s[k][win])) for k in ("cd", "cl", "dp"))
            out.update(cd=cd, cl=cl, dp=dp,
                       cd_range=float(np.ptp(s["cd"][win])),
                       la=_recirculation(records[-1]["profile"]) if records else math.nan)
            errs = {"cd": abs(cd / ref["cd"] - 1), "cl": abs(cl / ref["cl"] - 1),
                    "dp": abs(dp / ref["dp"] - 1)}
            if math.isfinite(out["la"]):
                errs["la"] = abs(out["la"] / ref["la"] - 1)
            out["run_errors"] = errs
            return out
        # 2D-2: the momentum balance's force (its rate term included), low-passed below the
        # channel's acoustic modes; the surface traction's maxima beside it, for comparison
        bal = self.series(records, forces, body="cylinder_balance")
        cutoff = self.low_pass_cutoff
        filtered = t.size > _FILTER_MIN_SAMPLES and cutoff < 0.5 / float(np.median(np.diff(t)))
        if bal["t"].size == t.size:
            out.update(cd_surface=float(np.max(s["cd"][win])),
                       cl_surface=float(np.max(s["cl"][win])))
            s["cd"], s["cl"] = bal["cd"], bal["cl"]
        if filtered:
            for key in ("cd", "cl", "dp"):
                if np.all(np.isfinite(s[key])):
                    s[key] = _low_pass(t, s[key], cutoff)
            # the filter's end effects reach about 2/cutoff into the series: an oscillation
            # at 27 Hz half the lift's size leaves 0.6 % of the lift's amplitude 0.1 s from
            # the end, 0.2 % at 2/cutoff (0.15 s)
            win &= t <= t[-1] - 2.0 / cutoff
            out["window_s"] = [float(t[win][0]), float(t[win][-1])]
        out["low_pass_hz"] = cutoff if filtered else None
        tw, cl_w, cd_w, dp_w = t[win], s["cl"][win], s["cd"][win], s["dp"][win]
        cd_max = _peak(tw, cd_w, int(np.argmax(cd_w)))[1]
        cl_max = _peak(tw, cl_w, int(np.argmax(cl_w)))[1]
        ups = _crossings(tw, _detrended(tw, cl_w))
        f = _dominant_frequency(tw, cl_w, cutoff) if ups.size >= 3 else None
        if f is None:
            # no period of the lift yet: the maxima so far, no frequency
            out.update(cd=cd_max, cl=cl_max, dp=None, st=None)
            out["run_errors"] = {"cd_max": abs(cd_max / ref["cd"] - 1),
                                 "cl_max": abs(cl_max / ref["cl"] - 1)}
            return out
        st = DIAMETER * f / self.U
        # the last maximum of c_L whose half period later is still recorded
        half = 0.5 / f
        peaks = [k for k in range(1, tw.size - 1)
                 if cl_w[k] >= cl_w[k - 1] and cl_w[k] > cl_w[k + 1]
                 and cl_w[k] > np.mean(cl_w) and tw[k] + half <= tw[-1]]
        dp_half = math.nan
        if peaks:
            t0 = _peak(tw, cl_w, peaks[-1])[0]
            dp_half = float(np.interp(t0 + half, tw, dp_w))
        out.update(st=st, cd=cd_max, cl=cl_max, dp=dp_half, frequency_hz=f,
                   cd_mean=float(np.mean(cd_w)), cl_amplitude=float(0.5 * np.ptp(cl_w)))
        if np.all(np.isfinite(dp_w)):
            # the benchmark's Δp oscillates by about 2 % over a period; a reading that
            # swings by more is one draw of the surface pressure's noise, which these show
            out.update(dp_mean=float(np.mean(dp_w)),
                       dp_range=[float(np.min(dp_w)), float(np.max(dp_w))])
        # The periodic part at the lift's frequency: a maximum of a noisy series is its
        # periodic maximum plus the largest excursion of the noise the filter passes,
        # which the harmonics' fit leaves out (they are taken up to the filter's cut-off,
        # with at most a quarter as many coefficients as samples)
        harmonics = min(max(1, int(cutoff / f)) if filtered else 4, (tw.size - 1) // 8)
        phase = tw[0] + np.arange(720) / (720 * f)
        periodic = {}
        for key, series in (("cd", cd_w), ("cl", cl_w), ("dp", dp_w)):
            if np.all(np.isfinite(series)):
                periodic[key] = _periodic_fit(tw, series, f, harmonics)
        if "cd" in periodic and "cl" in periodic:
            cd_p, cl_p = (periodic[k][0](phase) for k in ("cd", "cl"))
            out.update(cd_periodic=float(cd_p.max()), cl_periodic=float(cl_p.max()),
                       harmonics=harmonics,
                       periodic_rms={k: v[1] for k, v in periodic.items()})
            if "dp" in periodic:
                t0 = phase[int(np.argmax(cl_p))]
                out["dp_periodic"] = float(periodic["dp"][0](np.array([t0 + half]))[0])
        errs = {"st": abs(st / ref["st"] - 1), "cd_max": abs(cd_max / ref["cd"] - 1),
                "cl_max": abs(cl_max / ref["cl"] - 1)}
        if "cd_periodic" in out:
            errs.update(cd_periodic=abs(out["cd_periodic"] / ref["cd"] - 1),
                        cl_periodic=abs(out["cl_periodic"] / ref["cl"] - 1))
        if math.isfinite(dp_half):
            errs["dp_half"] = abs(dp_half / ref["dp"] - 1)
        out["run_errors"] = errs
        return out

    @classmethod
    def validation(cls) -> tuple[ValidationRun, ...]:
        return ()

    def plot(self, records: list[dict[str, Any]], path: Path) -> None:
        """c_D(t) and c_L(t) (from ``forces.csv`` beside the figure) and the pressure on the
        cylinder at the last report time."""
        from matplotlib.figure import Figure

        fig = Figure(figsize=(10.0, 3.6), dpi=120)
        a1, a2, a3 = fig.subplots(1, 3)
        forces = _read_forces(Path(path).parent / "forces.csv")
        s = self.series(records, forces)
        b = self.benchmark
        if s["t"].size:
            a1.plot(s["t"], s["cd"], color="C0")
            a2.plot(s["t"], s["cl"], color="C1")
        for ax, q, name in ((a1, "cd", "$c_D$"), (a2, "cl", "$c_L$")):
            r = reference()[b][q]
            for key in ("lower", "upper"):
                if r[key] is not None:
                    ax.axhline(float(r[key]), color="k", lw=0.6, ls="--")
            ax.set_xlabel("t (s)")
            ax.set_ylabel(name)
            ax.grid(alpha=0.3)
        if records:
            prof = records[-1]["profile"]
            a3.plot(prof["theta"], prof["p_surface"], color="C2")
            a3.set_xlabel("θ (degrees from the rear point)")
            a3.set_ylabel("p on the cylinder (Pa)")
            a3.grid(alpha=0.3)
        fig.suptitle(f"DFG {b} (Re = {self.reynolds:g}), D/Δ = {self.n}: benchmark bounds "
                     "dashed", fontsize=10)
        fig.tight_layout()
        fig.savefig(path)


#: Fewer samples than this are not filtered (the forward-backward filter's padding).
_FILTER_MIN_SAMPLES = 30


def _low_pass(t: np.ndarray, f: np.ndarray, cutoff: float) -> np.ndarray:
    """``f`` sampled at the times ``t`` (evenly spaced), through a fourth-order Butterworth
    low-pass filter of ``cutoff`` Hz run forwards and backwards (no phase shift)."""
    from scipy.signal import butter, sosfiltfilt

    fs = 1.0 / float(np.median(np.diff(t)))
    return sosfiltfilt(butter(4, cutoff, fs=fs, output="sos"), f)


def _detrended(t: np.ndarray, f: np.ndarray) -> np.ndarray:
    """``f`` less its least-squares quadratic in ``t``."""
    tc = t - np.mean(t)
    return f - np.polyval(np.polyfit(tc, f, 2), tc)


def _dominant_frequency(t: np.ndarray, f: np.ndarray, f_max: float) -> float | None:
    """The frequency (Hz) below ``f_max`` at which the spectrum of ``f`` (evenly sampled at
    ``t``, Hann window, zero-padded to 2¹⁶ samples: bins of 0.0015 Hz at the reports'
    100 Hz) peaks. A noisy signal crosses its mean more often than once per period; its
    spectrum still peaks at the period's frequency. A slow drift (a wake not yet
    periodic) would leak into the lowest frequencies through the window and peak there:
    a least-squares quadratic in ``t`` is removed first, not only the mean, and
    frequencies with fewer than 1.5 periods in the series, which it cannot measure, are
    left out. None if no frequency is left (a series shorter than 1.5 periods at
    ``f_max``, or one that is a quadratic in ``t`` to round-off)."""
    dt = float(np.median(np.diff(t)))
    y = _detrended(t, f)
    if not np.any(np.abs(y) > 1e-12 * np.max(np.abs(f))):
        return None                           # a quadratic in t, to round-off
    y *= np.hanning(f.size)
    size = max(1 << 16, f.size)
    spec = np.abs(np.fft.rfft(y, size))
    freq = np.fft.rfftfreq(size, dt)
    f_min = 1.5 / (float(t[-1] - t[0]) + dt)
    spec[(freq < f_min) | (freq >= f_max)] = 0.0
    k = int(np.argmax(spec))
    return float(freq[k]) if spec[k] > 0.0 else None


def _periodic_fit(t: np.ndarray, y: np.ndarray, f: float, harmonics: int
                  ) -> tuple[Any, float]:
    """The least-squares fit of ``y(t)`` by ``a_0 + Σ_k (a_k cos 2πkft + b_k sin 2πkft)``,
    ``k = 1 … harmonics``: the fitted function of time and the rms of what it leaves."""

    def basis(tt: np.ndarray) -> np.ndarray:
        w = 2.0 * math.pi * f * np.asarray(tt, dtype=float)[:, None] * np.arange(
            1, harmonics + 1)
        return np.column_stack([np.ones(w.shape[0]), np.cos(w), np.sin(w)])

    at_t = basis(t)
    coef = np.linalg.lstsq(at_t, y, rcond=None)[0]
    rms = float(np.sqrt(np.mean((y - at_t @ coef) ** 2)))
    return (lambda tt: basis(tt) @ coef), rms


def _dp_of(profile: dict[str, np.ndarray]) -> float:
    th = np.asarray(profile["theta"])
    p = np.asarray(profile["p_surface"])
    front = np.flatnonzero(np.isclose(th, 180.0))
    back = np.flatnonzero(np.isclose(th, 0.0))
    if not (front.size and back.size):
        return math.nan
    return float(p[front[0]] - p[back[0]])


def _recirculation(profile: dict[str, np.ndarray]) -> float:
    """Length of the recirculation behind the cylinder: where u on the axis turns positive,
    less the rear point's x (0.25 m)."""
    x = np.asarray(profile["x_wake"])
    u = np.asarray(profile["u_wake"])
    k = np.flatnonzero((u[:-1] < 0.0) & (u[1:] >= 0.0))
    if not k.size:
        return math.nan
    i = k[0]
    xr = x[i] - u[i] * (x[i + 1] - x[i]) / (u[i + 1] - u[i])
    return float(xr - BACK[0])


def _read_forces(path: Path) -> list[tuple[Any, ...]]:
    if not path.is_file():
        return []
    rows = []
    with path.open() as fh:
        for row in csv.DictReader(fh):
            rows.append((float(row["t"]), row["body"], float(row["fx"]), float(row["fy"])))
    return rows


__all__ = ["DFGCylinderCase", "reference", "target"]
