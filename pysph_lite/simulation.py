"""The :class:`Simulation`: components composed into a runnable SPH model.

One force evaluation (called by the integrator, see
:mod:`pysph_lite.integrators.base`) does, in this order:

1. periodic wrap of positions; neighbour pairs from the Verlet list; kernel
   values and gradients (eqs. 10, 15);
2. boundary conditions: ``update`` then ``set_velocity`` (virtual particles);
3. density (eq. 11 by summation, or dρ/dt for continuity density);
4. pressure from the equation of state (eq. 19) for every particle, then the
   boundaries' ``set_pressure``;
5. acceleration: pressure term of eq. (12), the viscous term (eq. 12-13 or
   another model), and the body force on the fluid;
6. particle shifting (optional, :mod:`pysph_lite.shifting`): the shift
   velocity δu from this evaluation's pairs and, if the shifting corrects
   the fields, ``(δu·∇)v`` added to the acceleration and ``(δu·∇)ρ`` to an
   integrated density rate.

The drift velocity adds the XSPH correction (eq. 20) and the shift velocity
δu of step 6 to the fluid velocity.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Iterable, Sequence
from typing import Any

import attrs
import numpy as np

from .boundaries.base import BoundaryCondition
from .context import Evaluation
from .density.base import DensityScheme
from .eos.base import EquationOfState
from .errors import ConfigurationError, SimulationDiverged
from .integrators.base import Integrator, Rates
from .kernels.base import Kernel
from .neighbours import Box, NeighbourSearch
from .pairs import Pairs, PairTopology
from .particles import Particles
from .shifting.base import ParticleShifting
from .validators import non_negative, optional_positive, positive, unit_interval
from .viscosity.base import ViscosityModel

Observer = Callable[["Simulation"], Any]


def _instance_of(cls: type, what: str, optional: bool = False):
    def check(inst: Any, attr: Any, value: Any) -> None:
        if value is None and optional:
            return
        if not isinstance(value, cls):
            raise ConfigurationError(
                f"Simulation.{attr.name} must be {what} (an instance of {cls.__name__}), "
                f"got {value!r}"
            )

    return check


def _boundaries(value: Iterable[BoundaryCondition] | BoundaryCondition | None
                ) -> tuple[BoundaryCondition, ...]:
    if value is None:
        return ()
    if isinstance(value, BoundaryCondition):
        return (value,)
    return tuple(value)


def _check_boundaries(inst: Any, attr: Any, value: tuple) -> None:
    for k, bc in enumerate(value):
        if not isinstance(bc, BoundaryCondition):
            raise ConfigurationError(
                f"Simulation.boundaries[{k}] must be a BoundaryCondition, got {bc!r}"
            )


def pressure_acceleration(ctx: Evaluation) -> np.ndarray:
    """``-Σ_b m_b (p_a/ρ_a² + p_b/ρ_b²) ∇_a W_ab``: the pressure term of eq. (12), (N, d)."""
    pairs, p = ctx.pairs, ctx.particles
    prho2 = p.p / (p.rho * p.rho)
    coef = prho2[pairs.i] + prho2[pairs.j]
    return -pairs.mass_sum(coef * pairs.gradW, symmetric=False)


def xsph_correction(ctx: Evaluation, eps: float) -> np.ndarray:
    """``-ε Σ_b (m_b/ρ_b) v_ab W_ab`` (eq. 20), (N, d)."""
    pairs, p = ctx.pairs, ctx.particles
    q = pairs.difference(p.v) * pairs.W
    return -eps * pairs.volume_sum(q, p.rho, symmetric=False)


@attrs.define(eq=False)
class Simulation:
    """An SPH model composed from components, and the state of its run.

    Parameters
    ----------
    particles:
        Fluid and virtual particles.
    kernel:
        Smoothing kernel; its dimension must match the particles'.
    h:
        Smoothing length, m.
    eos, density, integrator:
        Equation of state, density scheme and time integrator.
    viscosity:
        Viscous term (None: inviscid).
    boundaries:
        Boundary conditions (periodic faces, walls), applied in this order.
    body_force:
        Acceleration on the fluid, shape (d,), m/s² (the channel's driving
        pressure gradient F).
    xsph:
        XSPH coefficient ε of eq. (20), 0 <= ε <= 1.
    dt:
        Fixed time step, s; None chooses it from the stability limits at every step.
    cfl, viscous_factor, force_factor:
        Coefficients of the limits ``cfl h/(c+|v|)``, ``viscous_factor h²/ν``,
        ``force_factor sqrt(h/|F|)``.
    allow_unstable_dt:
        Accept a fixed ``dt`` above the stability limits (otherwise refused).
    skin:
        Verlet-list skin in units of h.
    density_band:
        Fluid densities outside ``[lo, hi] · ρ0`` stop the run (None: no check).
    check_every:
        Check the fields for NaN/Inf and the density band every this many steps.
    shifting:
        Particle-shifting technique (None: particles move with the fluid).
    """

    particles: Particles = attrs.field(validator=_instance_of(Particles, "a Particles set"))
    kernel: Kernel = attrs.field(validator=_instance_of(Kernel, "a kernel"))
    h: float = attrs.field(validator=positive)
    eos: EquationOfState = attrs.field(validator=_instance_of(EquationOfState, "an EOS"))
    density: DensityScheme = attrs.field(
        validator=_instance_of(DensityScheme, "a density scheme"))
    integrator: Integrator = attrs.field(validator=_instance_of(Integrator, "an integrator"))
    viscosity: ViscosityModel | None = attrs.field(
        default=None, validator=_instance_of(ViscosityModel, "a viscosity model", optional=True))
    boundaries: tuple[BoundaryCondition, ...] = attrs.field(
        default=(), converter=_boundaries, validator=_check_boundaries)
    body_force: np.ndarray | None = attrs.field(default=None)
    xsph: float = attrs.field(default=0.0, validator=unit_interval)
    dt: float | None = attrs.field(default=None, validator=optional_positive)
    cfl: float = attrs.field(default=0.25, validator=positive)
    viscous_factor: float = attrs.field(default=0.125, validator=positive)
    force_factor: float = attrs.field(default=0.25, validator=positive)
    allow_unstable_dt: bool = False
    skin: float = attrs.field(default=0.2, validator=non_negative)
    density_band: tuple[float, float] | None = (0.5, 2.0)
    check_every: int = attrs.field(default=1)
    shifting: ParticleShifting | None = attrs.field(
        default=None, validator=_instance_of(ParticleShifting, "a particle-shifting technique",
                                             optional=True))

    t: float = attrs.field(default=0.0, init=False)
    step_count: int = attrs.field(default=0, init=False)
    box: Box = attrs.field(init=False)
    neighbours: NeighbourSearch = attrs.field(init=False)
    last_dt: float = attrs.field(default=math.nan, init=False)
    _ctx: Evaluation | None = attrs.field(default=None, init=False, repr=False)
    _rates: Rates | None = attrs.field(default=None, init=False, repr=False)
    _topology: PairTopology | None = attrs.field(default=None, init=False, repr=False)
    _shift: np.ndarray | None = attrs.field(default=None, init=False, repr=False)

    def __attrs_post_init__(self) -> None:
        d = self.particles.dim
        if self.kernel.dim != d:
            raise ConfigurationError(
                f"the kernel is {self.kernel.dim}-D but the particles are {d}-D; "
                f"create the kernel with dim={d}"
            )
        if self.body_force is None:
            self.body_force = np.zeros(d)
        self.body_force = np.asarray(self.body_force, dtype=float)
        if self.body_force.shape != (d,) or not np.all(np.isfinite(self.body_force)):
            raise ConfigurationError(
                f"Simulation.body_force must be {d} finite numbers (m/s²), got "
                f"{np.asarray(self.body_force).tolist()}"
            )
        if not (isinstance(self.check_every, int) and self.check_every >= 1):
            raise ConfigurationError(
                f"Simulation.check_every must be an integer >= 1, got {self.check_every!r}")
        if self.density_band is not None:
            lo, hi = self.density_band
            if not 0 < lo < 1 < hi:
                raise ConfigurationError(
                    f"Simulation.density_band must be (lo, hi) with 0 < lo < 1 < hi, got "
                    f"{self.density_band!r}")
        self._check_duplicates()
        lo, length = np.zeros(d), np.zeros(d)
        for bc in self.boundaries:
            bc.prepare(self.particles)
            b = bc.box(d)
            if b is not None:
                for a in np.flatnonzero(b.periodic):
                    if length[a] > 0:
                        raise ConfigurationError(f"two periodic boundaries on axis {a}")
                    lo[a], length[a] = b.lo[a], b.length[a]
        self.box = Box(lo, length)
        self.neighbours = NeighbourSearch(self.kernel.radius(self.h), self.skin * self.h, self.box)
        if self.dt is not None and not self.allow_unstable_dt:
            limits = self.stability_limits()
            if self.dt > limits["dt"] * (1 + 1e-12):
                raise ConfigurationError(
                    f"Simulation.dt = {self.dt!r} s exceeds the stability limit "
                    f"{limits['dt']:.4g} s ({_describe(limits)}); lower it or pass "
                    "allow_unstable_dt=True"
                )

    def _check_duplicates(self) -> None:
        from scipy.spatial import cKDTree

        tol = 1e-9 * self.h
        dup = cKDTree(self.particles.x).query_pairs(tol, output_type="ndarray")
        if dup.size:
            raise ConfigurationError(
                f"particles {dup[0, 0]} and {dup[0, 1]} (and {len(dup) - 1} more pairs) sit at "
                f"the same position {self.particles.x[dup[0, 0]].tolist()}"
            )

    # ---- the system interface used by integrators ----------------------------------
    def _pairs(self) -> Pairs:
        p = self.particles
        nb = self.neighbours
        if self._topology is None or nb.needs_rebuild(p.x):
            self.wrap()
            nb.build(p.x)
            assert nb.i is not None and nb.j is not None
            self._topology = PairTopology(nb.i, nb.j, p.n, p.m)
        topo = self._topology
        assert nb.shift is not None
        d = p.dim
        dx = np.empty((d, topo.count))
        for a in range(d):
            dx[a] = topo.difference(p.x[:, a])
            if self.box.length[a] > 0:
                dx[a] += nb.shift[a]
        r = np.sqrt(np.einsum("kp,kp->p", dx, dx))
        W, dWdr = self.kernel.evaluate(r, self.h)
        f = np.zeros_like(r)
        np.divide(dWdr, r, out=f, where=r > 0)
        return Pairs(topo, dx, r, W, dWdr, dx * f, float(self.kernel.W(0.0, self.h)))

    def wrap(self) -> None:
        """Map particles back into the domain (periodic faces) and forget the pair list."""
        for bc in self.boundaries:
            bc.wrap(self.particles)
        self.neighbours.reset()

    def accelerations(self, state: Particles | None = None) -> Rates:
        """One force evaluation at the current positions and velocities (see module docstring)."""
        p = self.particles
        ctx = Evaluation(p, self._pairs(), self.kernel, self.h, self.t, self.body_force,
                         self.eos, self.box, self.boundaries)
        for bc in self.boundaries:
            bc.update(ctx)
        for bc in self.boundaries:
            bc.set_velocity(ctx)
        drhodt = None
        if self.density.integrated:
            drhodt = self.density.evaluate(ctx)
            drhodt[~p.fluid] = 0.0
        else:
            rho = self.density.evaluate(ctx)
            p.rho[p.fluid] = rho[p.fluid]
        p.p[:] = self.eos.pressure(p.rho)
        for bc in self.boundaries:
            bc.set_pressure(ctx)
        a = pressure_acceleration(ctx)
        if self.viscosity is not None:
            a += self.viscosity.acceleration(ctx)
        a[p.fluid] += self.body_force
        if self.shifting is not None:
            self._shift = self.shifting.velocity(ctx)
            if self.shifting.correct:
                dv, drho = self.shifting.correction(ctx, self._shift, drhodt is not None)
                a += dv
                if drhodt is not None and drho is not None:
                    drhodt[p.fluid] += drho[p.fluid]
        a[~p.fluid] = 0.0
        self._ctx = ctx
        self._rates = Rates(a, drhodt)
        return self._rates

    def drift_velocity(self, state: Particles | None = None) -> np.ndarray:
        """Velocity with which positions move: v + XSPH (eq. 20) + shift for fluid, prescribed
        for walls."""
        if self._ctx is None:
            self.accelerations()
        ctx = self._ctx
        assert ctx is not None
        p = self.particles
        u = p.v.copy()
        if self.xsph > 0:
            for bc in self.boundaries:
                bc.set_velocity(ctx)
            u += xsph_correction(ctx, self.xsph)
        if self.shifting is not None and self._shift is not None:
            u += self._shift
        u[~p.fluid] = 0.0
        for bc in self.boundaries:
            moving = bc.drift_velocity(p)
            if moving is not None:
                u[moving[0]] = moving[1]
        return u

    # ---- time stepping ---------------------------------------------------------------
    def stability_limits(self) -> dict[str, float]:
        """Time-step limits (s): ``cfl``, ``viscous``, ``force`` and their minimum ``dt``."""
        p = self.particles
        fl = p.fluid
        c = float(np.max(self.eos.sound_speed(p.rho[fl])))
        vmax = float(np.sqrt(np.max(np.einsum("ij,ij->i", p.v[fl], p.v[fl]))))
        limits = {"cfl": self.cfl * self.h / (c + vmax) if c + vmax > 0 else math.inf}
        if self.viscosity is not None:
            nu = self.viscosity.max_kinematic(p.rho[fl])
            limits["viscous"] = self.viscous_factor * self.h * self.h / nu
        assert self.body_force is not None
        fmag = float(np.linalg.norm(self.body_force))
        if fmag > 0:
            limits["force"] = self.force_factor * math.sqrt(self.h / fmag)
        limits["dt"] = min(limits.values())
        if not math.isfinite(limits["dt"]):
            raise ConfigurationError(
                "no time-step limit applies (no sound speed, viscosity or force): give dt")
        return limits

    def run(self, t_end: float, *, output_times: Sequence[float] = (),
            observers: Sequence[Observer] = (), progress: bool = False) -> None:
        """Advance to ``t_end`` (s), calling every observer at each of ``output_times``.

        Steps are shortened so that every output time and ``t_end`` are hit
        exactly. Positions are wrapped into the periodic cell before each
        observer call and on return. The fields are checked every ``check_every`` steps; a
        non-finite value or a density outside ``density_band`` raises
        :class:`~pysph_lite.errors.SimulationDiverged` (observers have already
        been called for every earlier output time).
        """
        if not (isinstance(t_end, (int, float)) and math.isfinite(t_end) and t_end > self.t):
            raise ConfigurationError(
                f"t_end must be a finite time after the current t = {self.t} s, got {t_end!r}")
        targets = sorted({float(t) for t in output_times if self.t < t <= t_end} | {t_end})
        outputs = {float(t) for t in output_times}
        bar = _progress(self.t, t_end) if progress else None
        try:
            for target in targets:
                self._advance_to(target, bar)
                if target in outputs:
                    self.wrap()
                    for obs in observers:
                        obs(self)
            self.wrap()
        finally:
            if bar is not None:
                bar.close()

    def _advance_to(self, target: float, bar: Any) -> None:
        while self.t < target:
            dt = self.dt if self.dt is not None else self.stability_limits()["dt"]
            remaining = target - self.t
            n = max(1, math.ceil(remaining / dt - 1e-9))
            dt = remaining / n
            self.integrator.step(self.particles, dt, self)
            self.step_count += 1
            self.last_dt = dt
            self.t = target if n == 1 else self.t + dt
            if self.step_count % self.check_every == 0 or self.t == target:
                self.check_state()
            if bar is not None:
                bar.update(dt)

    def step(self, dt: float | None = None) -> None:
        """Take one step of ``dt`` (s; default: the stability limit)."""
        dt = dt if dt is not None else (self.dt or self.stability_limits()["dt"])
        self.integrator.step(self.particles, dt, self)
        self.step_count += 1
        self.last_dt = dt
        self.t += dt
        self.check_state()

    def check_state(self) -> None:
        """Raise :class:`SimulationDiverged` on NaN/Inf or a density outside the band."""
        p = self.particles
        fl = p.fluid
        for name in ("x", "v", "rho", "p"):
            arr = getattr(p, name)
            ok = np.isfinite(arr) if arr.ndim == 1 else np.all(np.isfinite(arr), axis=1)
            bad = np.flatnonzero(~ok & fl)
            if bad.size:
                raise SimulationDiverged(self.step_count, self.t, name, bad)
        if self.density_band is not None:
            lo, hi = self.density_band[0] * self.eos.rho0, self.density_band[1] * self.eos.rho0
            bad = np.flatnonzero(fl & ((p.rho < lo) | (p.rho > hi)))
            if bad.size:
                raise SimulationDiverged(
                    self.step_count, self.t, "rho", bad,
                    reason=f"left the band [{lo:.6g}, {hi:.6g}] kg/m³")

    @property
    def last_evaluation(self) -> Evaluation | None:
        """The context of the most recent force evaluation (pairs, kernel values)."""
        return self._ctx


def _describe(limits: dict[str, float]) -> str:
    return ", ".join(f"{k} {v:.4g} s" for k, v in limits.items() if k != "dt")


def _progress(t0: float, t_end: float) -> Any:
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover - tqdm is a dependency
        warnings.warn("tqdm is not installed; no progress bar", stacklevel=3)
        return None
    return tqdm(total=t_end - t0, unit="s", unit_scale=False, dynamic_ncols=True,
                bar_format="{l_bar}{bar}| t={n:.4g}/{total:.4g} s [{elapsed}<{remaining}]",
                leave=False)
