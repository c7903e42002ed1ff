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

import logging
import math
import time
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
from .validators import (
    int_at_least,
    non_negative,
    one_of,
    optional_positive,
    positive,
    unit_interval,
)
from .viscosity.base import ViscosityModel

Observer = Callable[["Simulation"], Any]
log = logging.getLogger(__name__)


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
    try:
        return tuple(value)
    except TypeError:
        raise ConfigurationError(
            f"Simulation.boundaries must be a list of BoundaryCondition, got {value!r}") from None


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
    backend:
        ``"numpy"``, ``"numba"`` (the compiled fast path, :mod:`pysph_lite.fast`;
        an error if a component has none) or ``"auto"`` (numba when installed
        and every component supports it).
    threads:
        Threads for the fast path's 2-D passes. One is the default: on a
        machine whose other cores are busy, more threads make a run slower
        (see ``benchmarks/bench_threads.py``).
    bounds:
        ``(lo, hi)``, each ``d`` numbers (m; ``±inf`` allowed): fluid particles
        leaving ``lo <= x <= hi`` on a non-periodic axis stop the run (None: no
        check). Periodic axes are ignored.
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
    backend: str = attrs.field(default="auto", validator=one_of(("auto", "numpy", "numba")))
    threads: int = attrs.field(default=1, validator=int_at_least(1))
    bounds: np.ndarray | None = attrs.field(default=None, kw_only=True)

    t: float = attrs.field(default=0.0, init=False)
    step_count: int = attrs.field(default=0, init=False)
    box: Box = attrs.field(init=False)
    neighbours: NeighbourSearch = attrs.field(init=False)
    last_dt: float = attrs.field(default=math.nan, init=False)
    _ctx: Evaluation | None = attrs.field(default=None, init=False, repr=False)
    _rates: Rates | None = attrs.field(default=None, init=False, repr=False)
    _topology: PairTopology | None = attrs.field(default=None, init=False, repr=False)
    _fast: Any = attrs.field(default=None, init=False, repr=False)
    _fluid_idx: np.ndarray = attrs.field(init=False, repr=False)
    _virtual_idx: np.ndarray = attrs.field(init=False, repr=False)
    _group: np.ndarray | None = attrs.field(default=None, init=False, repr=False)
    #: Positions of the latest force evaluation (a later wrap may have moved particles).
    _ctx_x: np.ndarray | None = attrs.field(default=None, init=False, repr=False)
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
        try:
            force = np.asarray(self.body_force, dtype=float)
        except (TypeError, ValueError):
            force = np.full(1, np.nan)
        if force.shape != (d,) or not np.all(np.isfinite(force)):
            raise ConfigurationError(
                f"Simulation.body_force must be {d} finite numbers (m/s²), got "
                f"{self.body_force!r}"
            )
        self.body_force = force
        if not (isinstance(self.check_every, int) and not isinstance(self.check_every, bool)
                and self.check_every >= 1):
            raise ConfigurationError(
                f"Simulation.check_every must be an integer >= 1, got {self.check_every!r}")
        if self.density_band is not None:
            try:
                lo, hi = (float(b) for b in self.density_band)
            except (TypeError, ValueError):
                lo = hi = math.nan
            if not 0 < lo < 1 < hi < math.inf:
                raise ConfigurationError(
                    f"Simulation.density_band must be (lo, hi) with 0 < lo < 1 < hi, got "
                    f"{self.density_band!r}")
            self.density_band = (lo, hi)
        self._check_duplicates()
        self._fluid_idx = np.flatnonzero(self.particles.fluid)
        self._virtual_idx = np.flatnonzero(~self.particles.fluid)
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
        self._check_bounds()
        self._group = self._pair_groups()
        self.neighbours = NeighbourSearch(self.kernel.radius(self.h), self.skin * self.h, self.box,
                                          self._group)
        self._fast = self._fast_evaluator()
        reach = self.kernel.radius(self.h) + self.skin * self.h
        for a in np.flatnonzero(self.box.periodic):
            if reach >= 0.5 * self.box.length[a]:
                raise ConfigurationError(
                    f"the periodic length {self.box.length[a]:.6g} m on axis {a} must exceed "
                    f"twice the interaction radius plus skin ({reach:.6g} m): lengthen the "
                    "periodic box or lower h or skin")
        if not isinstance(self.allow_unstable_dt, (bool, np.bool_)):
            raise ConfigurationError(
                f"Simulation.allow_unstable_dt must be True or False, got "
                f"{self.allow_unstable_dt!r}")
        if self.dt is not None:
            limits = self.stability_limits()
            if self.dt > limits["dt"] * (1 + 1e-12):
                if not self.allow_unstable_dt:
                    raise ConfigurationError(
                        f"Simulation.dt = {self.dt!r} s exceeds the stability limit "
                        f"{limits['dt']:.4g} s ({_describe(limits)}); lower it or pass "
                        "allow_unstable_dt=True (command line: --allow-unstable-dt)"
                    )
                log.warning("dt = %r s exceeds the stability limit %.4g s (%s); running anyway "
                            "because allow_unstable_dt is set", self.dt, limits["dt"],
                            _describe(limits))

    def _check_bounds(self) -> None:
        if self.bounds is None:
            return
        d = self.particles.dim
        try:
            b = np.array(self.bounds, dtype=float)
        except (TypeError, ValueError):
            b = np.empty(0)
        if b.shape != (2, d) or np.isnan(b).any() or not np.all(b[0] < b[1]):
            raise ConfigurationError(
                f"Simulation.bounds must be (lo, hi), each {d} numbers (m, ±inf allowed) with "
                f"lo < hi, got {self.bounds!r}")
        self.bounds = b
        fl = self.particles.fluid
        x = self.particles.x
        open_axes = ~self.box.periodic
        outside = np.flatnonzero(fl & np.any(((x < b[0]) | (x > b[1])) & open_axes, axis=1))
        if outside.size:
            raise ConfigurationError(
                f"fluid particle(s) {outside[:10].tolist()} start outside Simulation.bounds "
                f"{b.tolist()} (e.g. x = {x[outside[0]].tolist()})")

    def _pair_groups(self) -> np.ndarray | None:
        """Group numbers whose internal pairs the neighbour lists may leave out (or None)."""
        group = np.full(self.particles.n, -1, dtype=np.int64)
        for k, bc in enumerate(self.boundaries):
            idx = getattr(bc, "indices", None)
            if not bc.virtual_pairs and idx is not None:
                group[np.asarray(idx)] = k
        return group if (group >= 0).any() else None

    def _fast_evaluator(self) -> Any:
        if self.backend == "numpy":
            return None
        from . import fast

        reason = fast.unsupported(self)
        if reason is None:
            from .fast.evaluator import FastEvaluator

            return FastEvaluator(self, threads=self.threads)
        if self.backend == "numba":
            raise ConfigurationError(f"backend='numba' is not possible: {reason}")
        log.info("using the numpy path: %s", reason)
        return None

    @property
    def backend_in_use(self) -> str:
        """``"numba"`` if the compiled fast path evaluates this run, else ``"numpy"``."""
        return "numpy" if self._fast is None else "numba"

    @property
    def neighbour_builds(self) -> int:
        """How many times the neighbour list has been built."""
        return self.neighbours.builds if self._fast is None else self._fast.neighbours.builds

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
        return self._geometry()

    def _geometry(self) -> Pairs:
        """Pair separations and kernel values at the current positions, on the current list."""
        p = self.particles
        nb = self.neighbours
        topo = self._topology
        assert topo is not None and nb.shift is not None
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
        if self._fast is not None:
            self._fast.reset()

    def accelerations(self, state: Particles | None = None) -> Rates:
        """One force evaluation at the current positions and velocities (see module docstring)."""
        if self._fast is not None:
            self._rates = self._fast.accelerations()
            self._ctx = self._fast.last_evaluation
            self._ctx_x = self.particles.x.copy()
            return self._rates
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
        a += self.body_force  # the virtual particles' rows are zeroed below
        if self.shifting is not None:
            self._shift = self.shifting.velocity(ctx)
            if self.shifting.correct:
                dv, drho = self.shifting.correction(ctx, self._shift, drhodt is not None)
                a += dv
                if drhodt is not None and drho is not None:
                    drhodt[p.fluid] += drho[p.fluid]
        a[self._virtual_idx] = 0.0
        self._ctx = ctx
        self._ctx_x = p.x.copy()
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
            if self._fast is not None:
                self._fast.xsph(u)
            else:
                u += xsph_correction(ctx, self.xsph)
        if self.shifting is not None and self._shift is not None:
            u += self._shift
        u[self._virtual_idx] = 0.0
        for bc in self.boundaries:
            moving = bc.drift_velocity(p)
            if moving is not None and np.any(moving[1]):
                u[moving[0]] = moving[1]
        return u

    # ---- time stepping ---------------------------------------------------------------
    def stability_limits(self) -> dict[str, float]:
        """Time-step limits (s): ``cfl``, ``viscous``, ``force`` and their minimum ``dt``."""
        p = self.particles
        fl = self._fluid_idx
        rho_f = p.rho.take(fl)
        c = self.eos.max_sound_speed(rho_f)
        if self._fast is not None:
            vmax = math.sqrt(self._fast.max_speed2())
        else:
            vmax = float(np.sqrt(np.max(np.einsum("ij,ij->i", p.v, p.v).take(fl))))
        limits = {"cfl": self.cfl * self.h / (c + vmax) if c + vmax > 0 else math.inf}
        if self.viscosity is not None:
            nu = self.viscosity.max_kinematic(rho_f)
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
            observers: Sequence[Observer] = (), progress: bool = False,
            step_observers: Sequence[Observer] = ()) -> None:
        """Advance to ``t_end`` (s), calling every observer at each of ``output_times``.

        Steps are shortened so that every output time and ``t_end`` are hit
        exactly. Positions are wrapped into the periodic cell before each
        observer call and on return. The fields are checked every ``check_every`` steps; a
        non-finite value, a density outside ``density_band`` or a fluid particle
        outside ``bounds`` raises :class:`~pysph_lite.errors.SimulationDiverged`
        (observers have already been called for every earlier output time).

        ``step_observers`` are called after every step (they decide themselves
        whether to act, e.g. every N steps). For a step that ends on an output
        time they are called after that time's observers (and after the final
        wrap for the last step), so the state they see is always one from which
        the same call continues exactly: what a checkpoint needs.
        """
        if not (isinstance(t_end, (int, float)) and math.isfinite(t_end) and t_end > self.t):
            raise ConfigurationError(
                f"t_end must be a finite time after the current t = {self.t} s, got {t_end!r}")
        targets = sorted({float(t) for t in output_times if self.t < t <= t_end} | {t_end})
        outputs = {float(t) for t in output_times}
        bar = _progress(self.t, t_end) if progress else None
        rate = (time.perf_counter(), self.step_count)
        try:
            for target in targets:
                stepped = self._advance_to(target, bar, step_observers, rate)
                if target in outputs:
                    self.wrap()
                    for obs in observers:
                        obs(self)
                if target == t_end:
                    self.wrap()
                if stepped:
                    for obs in step_observers:
                        obs(self)
        finally:
            if bar is not None:
                bar.close()

    def _advance_to(self, target: float, bar: Any, step_observers: Sequence[Observer] = (),
                    rate: tuple[float, int] = (0.0, 0)) -> bool:
        """Step until ``t == target``; step observers see every step but the last.

        Returns whether any step was taken.
        """
        stepped = False
        while self.t < target:
            if stepped:
                for obs in step_observers:
                    obs(self)
            dt = self.dt if self.dt is not None else self.stability_limits()["dt"]
            remaining = target - self.t
            n = max(1, math.ceil(remaining / dt - 1e-9))
            dt = remaining / n
            self.integrator.step(self.particles, dt, self)
            self.step_count += 1
            self.last_dt = dt
            self.t = target if n == 1 else self.t + dt
            stepped = True
            if self.step_count % self.check_every == 0 or self.t == target:
                self.check_state()
            if bar is not None:
                elapsed = time.perf_counter() - rate[0]
                if elapsed > 0:
                    bar.set_postfix_str(f"{(self.step_count - rate[1]) / elapsed:.3g} steps/s",
                                        refresh=False)
                bar.update(dt)
        return stepped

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
        if self._fast is not None and self._fast.screen():
            return
        # Quick screen: a sum is finite when every term is (barring overflow, which
        # the detailed check below then clears).
        if all(math.isfinite(float(getattr(p, f).sum())) for f in ("x", "v", "rho", "p")):
            ok = True
            if self.density_band is not None:
                rho_f = p.rho.take(self._fluid_idx)
                lo, hi = self.density_band
                ok = lo * self.eos.rho0 <= rho_f.min() and rho_f.max() <= hi * self.eos.rho0
            if ok and self.bounds is not None:
                x_f = p.x.take(self._fluid_idx, axis=0)
                open_axes = ~self.box.periodic
                ok = bool(np.all(x_f.min(axis=0)[open_axes] >= self.bounds[0][open_axes])
                          and np.all(x_f.max(axis=0)[open_axes] <= self.bounds[1][open_axes]))
            if ok:
                return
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
        if self.bounds is not None:
            for a in np.flatnonzero(~self.box.periodic):
                lo, hi = self.bounds[0, a], self.bounds[1, a]
                xa = p.x[:, a]
                bad = np.flatnonzero(fl & ((xa < lo) | (xa > hi)))
                if bad.size:
                    raise SimulationDiverged(
                        self.step_count, self.t, "x", bad,
                        reason=f"left the domain {lo:.6g} <= x[{a}] <= {hi:.6g} m")

    # ---- checkpointing ---------------------------------------------------------------
    def state_dict(self) -> dict[str, np.ndarray]:
        """Everything that decides the rest of the trajectory, as named arrays (copies).

        Particle arrays, ``t``, the step count, the integrator's cached
        derivatives, the neighbour list (pairs, periodic shifts and reference
        positions) and every boundary condition's state. Restoring it with
        :meth:`load_state_dict` into a simulation built from the same
        configuration continues the run bit for bit.
        """
        p = self.particles
        out: dict[str, np.ndarray] = {
            "t": np.array(self.t, dtype=np.float64),
            "step_count": np.array(self.step_count, dtype=np.int64),
            "last_dt": np.array(self.last_dt, dtype=np.float64),
        }
        for name in ("x", "v", "m", "rho", "p", "fluid"):
            out[f"particles/{name}"] = np.array(getattr(p, name), copy=True)
        if self._ctx is not None and self._ctx_x is not None:
            # An integrator may form the drift velocity from the latest evaluation's
            # geometry before its next evaluation (velocity Verlet): keep where it was.
            out["evaluation/x"] = self._ctx_x.copy()
            out["evaluation/t"] = np.array(self._ctx.t, dtype=np.float64)
            if self._shift is not None:
                out["evaluation/shift"] = self._shift.copy()
        for key, val in self.integrator.state_dict().items():
            out[f"integrator/{key}"] = np.array(val, copy=True)
        for key, val in self.neighbours.state_dict().items():
            out[f"neighbours/{key}"] = np.array(val, copy=True)
        if self._fast is not None:
            for key, val in self._fast.state_dict().items():
                out[f"fast/{key}"] = np.array(val, copy=True)
        for k, bc in enumerate(self.boundaries):
            for key, val in bc.state_dict().items():
                out[f"boundaries/{k}/{key}"] = np.array(val, copy=True)
        return out

    def load_state_dict(self, data: dict[str, np.ndarray]) -> None:
        """Restore what :meth:`state_dict` returned (same particle count and kinds)."""
        p = self.particles
        try:
            fluid = np.asarray(data["particles/fluid"])
            for name in ("x", "v", "m", "rho", "p"):
                arr = np.asarray(data[f"particles/{name}"])
                if arr.shape != getattr(p, name).shape:
                    raise ConfigurationError(
                        f"saved particles.{name} has shape {arr.shape}, this simulation "
                        f"{getattr(p, name).shape}: the state belongs to another configuration")
            if fluid.shape != p.fluid.shape or not np.array_equal(fluid, p.fluid):
                raise ConfigurationError(
                    "the saved fluid mask differs from this simulation's: the state belongs to "
                    "another configuration")
            for name in ("x", "v", "m", "rho", "p"):
                getattr(p, name)[...] = data[f"particles/{name}"]
            self.t = float(data["t"])
            self.step_count = int(data["step_count"])
            self.last_dt = float(data["last_dt"])
        except KeyError as exc:
            raise ConfigurationError(f"the saved state lacks {exc.args[0]!r}") from None

        def section(prefix: str) -> dict[str, np.ndarray]:
            return {k[len(prefix):]: np.asarray(v) for k, v in data.items()
                    if k.startswith(prefix)}

        self.integrator.load_state_dict(section("integrator/"))
        self.neighbours.load_state_dict(section("neighbours/"))
        if self._fast is not None:
            self._fast.load_state_dict(section("fast/"))
        for k, bc in enumerate(self.boundaries):
            bc.load_state_dict(section(f"boundaries/{k}/"))
        nb = self.neighbours
        self._topology = (None if nb.i is None or nb.j is None
                          else PairTopology(nb.i, nb.j, p.n, p.m))
        self._ctx = self._ctx_x = None
        self._rates = None
        self._shift = (np.array(data["evaluation/shift"], dtype=float)
                       if "evaluation/shift" in data else None)
        if ("evaluation/x" in data and self._fast is not None
                and self._fast.neighbours.start is not None):
            x_now = p.x.copy()
            p.x[...] = data["evaluation/x"]
            self._ctx = self._fast.restore_evaluation(float(data["evaluation/t"]))
            self._ctx_x = p.x.copy()
            p.x[...] = x_now
        elif "evaluation/x" in data and self._topology is not None:
            # Rebuild the latest evaluation's geometry and the boundaries' position-only
            # precomputation at the positions it had, without touching any field.
            x_now = p.x.copy()
            p.x[...] = data["evaluation/x"]
            ctx = Evaluation(p, self._geometry(), self.kernel, self.h,
                             float(data["evaluation/t"]), self.body_force, self.eos, self.box,
                             self.boundaries)
            for bc in self.boundaries:
                bc.update(ctx)
            self._ctx_x = p.x.copy()
            p.x[...] = x_now
            self._ctx = ctx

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
                bar_format="{l_bar}{bar}| t={n:.4g}/{total:.4g} s "
                           "[{elapsed}<{remaining}{postfix}]",
                leave=False)
