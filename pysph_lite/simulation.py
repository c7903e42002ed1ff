"""The :class:`Simulation`: components composed into a runnable SPH model.

A Simulation is built from Python objects (kernel, equation of state,
density scheme, viscosity, boundary conditions, integrator, shifting) and
composes three parts, each with one job:

* :class:`~pysph_lite.pipeline.model.Model` -- the right-hand side: rates and
  drift velocity from the state it is given, in the documented order (see
  :mod:`pysph_lite.pipeline.model`), compiled;
* :class:`~pysph_lite.stepper.Stepper` -- the clock, the time-step limits, the
  integrator and the loop;
* monitors (:mod:`pysph_lite.monitors`) -- the divergence check and the
  progress bar, called after each step.

Checkpointing gathers the state of every part (particles, stepper and
integrator, model, boundaries) through ``state_dict`` / ``load_state_dict``.

Open boundaries (:mod:`pysph_lite.boundaries.open`) change the particle set
between steps: :meth:`Simulation.exchange` collects every boundary's
:class:`~pysph_lite.particles.ParticleChange`, applies them at once and has
every part follow the new numbering (boundaries, model, integrator), and
books the mass that crossed in a :class:`~pysph_lite.particles.MassLedger`.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Iterable, Sequence
from typing import Any

import attrs
import numpy as np

from .boundaries.base import BoundaryCondition
from .context import Evaluation
from .density.base import DensityScheme
from .eos.base import EquationOfState
from .errors import ConfigurationError
from .integrators.base import Integrator, Rates
from .kernels.base import Kernel
from .monitors import Progress, StateCheck
from .neighbours import Box, CellList
from .particles import MassLedger, Particles, apply_changes
from .pipeline.model import BACKENDS, Model
from .shifting.base import ParticleShifting
from .stepper import Observer, Stepper, describe
from .validators import non_negative, one_of, optional_positive, positive, unit_interval
from .viscosity.base import ViscosityModel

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


def _backend(inst: Any, attr: Any, value: Any) -> None:
    if value == "numpy":
        raise ConfigurationError(
            "Simulation.backend 'numpy' is gone: the physics has one implementation, compiled "
            "by numba; backend='python' runs the same code uncompiled (a slow reference)")
    one_of(BACKENDS)(inst, attr, value)


def _pressure_form(inst: Any, attr: Any, value: Any) -> None:
    from .motion import PRESSURE_FORMS

    one_of(PRESSURE_FORMS)(inst, attr, value)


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
    pressure_form:
        The pressure term: ``"symmetric"``, eq. (12), or ``"tensile_control"``, eq. (12)
        on particles with ``p >= 0`` and the difference form ``-Σ_b m_b (p_b - p_a)/(ρ_a
        ρ_b) ∇_a W_ab`` on those with ``p < 0``, where eq. (12) pulls particles together
        (:func:`~pysph_lite.motion.pressure_term`). The difference form is not
        antisymmetric: momentum is conserved to round-off only while no ``p`` is negative.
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
        ``"auto"`` (compiled; a component numba cannot compile runs uncompiled,
        with a warning), ``"numba"`` (compiled; such a component is an error) or
        ``"python"`` (everything uncompiled: the same code, a slow reference).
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
    pressure_form: str = attrs.field(default="symmetric", validator=_pressure_form)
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
    backend: str = attrs.field(default="auto", validator=_backend)
    bounds: np.ndarray | None = attrs.field(default=None, kw_only=True)

    box: Box = attrs.field(init=False)
    model: Model = attrs.field(init=False, repr=False)
    stepper: Stepper = attrs.field(init=False, repr=False)
    monitor: StateCheck = attrs.field(init=False, repr=False)
    #: The fluid's mass account when a boundary changes the particle set (else None).
    ledger: MassLedger | None = attrs.field(init=False, default=None, repr=False)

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
        if not isinstance(self.allow_unstable_dt, (bool, np.bool_)):
            raise ConfigurationError(
                f"Simulation.allow_unstable_dt must be True or False, got "
                f"{self.allow_unstable_dt!r}")
        if (getattr(self.shifting, "fixed_points", False)
                and getattr(self.density, "moving_particles_only", False)):
            raise ConfigurationError(
                f"Simulation: the density scheme {self.density!r} needs particles that move, "
                f"but the shifting {type(self.shifting).__name__} keeps them fixed (the "
                "relaxation towards summation density would make their pressure decay); "
                "set relaxation=0")
        self._check_duplicates()
        self._check_order()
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
        reach = self.kernel.radius(self.h) + self.skin * self.h
        for a in np.flatnonzero(self.box.periodic):
            if reach >= 0.5 * self.box.length[a]:
                raise ConfigurationError(
                    f"the periodic length {self.box.length[a]:.6g} m on axis {a} must exceed "
                    f"twice the interaction radius plus skin ({reach:.6g} m): lengthen the "
                    "periodic box or lower h or skin")
        self.model = Model(
            kernel=self.kernel, h=self.h, eos=self.eos, density=self.density,
            viscosity=self.viscosity, boundaries=self.boundaries, body_force=self.body_force,
            xsph=self.xsph, shifting=self.shifting, box=self.box, skin=self.skin * self.h,
            backend=self.backend, group=self._pair_groups(), pressure_form=self.pressure_form)
        self.stepper = Stepper(self.integrator, self.dt, self.cfl, self.viscous_factor,
                               self.force_factor)
        self.monitor = StateCheck(self.check_every, self.density_band, self.bounds)
        if self.exchanging:
            self.ledger = MassLedger.start(self.particles)
        self.model.prepare(self.particles)
        self.model.compile(self.particles)
        if self.dt is not None:
            limits = self.stability_limits()
            if self.dt > limits["dt"] * (1 + 1e-12):
                if not self.allow_unstable_dt:
                    raise ConfigurationError(
                        f"Simulation.dt = {self.dt!r} s exceeds the stability limit "
                        f"{limits['dt']:.4g} s ({describe(limits)}); lower it or pass "
                        "allow_unstable_dt=True (command line: --allow-unstable-dt)"
                    )
                log.warning("dt = %r s exceeds the stability limit %.4g s (%s); running anyway "
                            "because allow_unstable_dt is set", self.dt, limits["dt"],
                            describe(limits))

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

    def _check_order(self) -> None:
        # Walls read the values of open-boundary particles, so those are set first.
        seen_wall = None
        for k, bc in enumerate(self.boundaries):
            if bc.carries_flow and seen_wall is not None:
                raise ConfigurationError(
                    f"Simulation.boundaries[{k}] ({type(bc).__name__}) carries the flow (an "
                    f"open boundary) but comes after boundaries[{seen_wall}], which owns "
                    "particles of its own: put open boundaries before the walls, whose fits "
                    "read their particles' values")
            if not bc.carries_flow and getattr(bc, "indices", None) is not None:
                seen_wall = k

    @property
    def exchanging(self) -> bool:
        """Whether a boundary may change the particle set between steps (an open boundary)."""
        return any(type(bc).exchange is not BoundaryCondition.exchange
                   for bc in self.boundaries)

    def exchange(self, dt: float = 0.0) -> bool:
        """Let the boundaries hand particles to the fluid, take them over, delete and add
        them (after a step of ``dt`` s); True if the particle set changed.

        Called by the stepper after every step. The changes of all boundaries are applied
        at once (:func:`~pysph_lite.particles.apply_changes`, a fixed order, so a resumed
        run makes the same ones), then every part follows the new numbering: the
        boundaries (:meth:`~pysph_lite.boundaries.BoundaryCondition.renumber`), the pair
        groups and the model (its neighbour list is rebuilt at the next evaluation when
        indices moved) and the integrator's cached rates; the mass that crossed is booked
        in :attr:`ledger`.
        """
        if self.ledger is None:
            return False
        p = self.particles
        changes = [bc.exchange(p, self.t, dt) for bc in self.boundaries]
        if all(ch is None or ch.empty for ch in changes):
            return False
        m = p.m.copy()  # the masses the changes' indices refer to
        r = apply_changes(p, changes)  # checks the changes first
        self.ledger.record(m, changes)
        for bc, added in zip(self.boundaries, r.added, strict=True):
            bc.renumber(r, p, added)
        self.model.set_groups(self._pair_groups())
        self.model.renumber(r, p)
        self.integrator.renumber(r, p)
        return True

    def _pair_groups(self) -> np.ndarray | None:
        """Group numbers whose internal pairs the neighbour lists may leave out (or None)."""
        group = np.full(self.particles.n, -1, dtype=np.int64)
        for k, bc in enumerate(self.boundaries):
            idx = getattr(bc, "indices", None)
            if not bc.virtual_pairs and idx is not None:
                group[np.asarray(idx)] = k
        return group if (group >= 0).any() else None

    def _check_duplicates(self) -> None:
        # Pairs closer than 1e-9 h, from a cell list of that reach (a pair at distance 0
        # would have no direction and silently drop out of every sum).
        x = self.particles.x
        cells = CellList(1e-9 * self.h, 0.0, Box.open(x.shape[1]))
        cells.build(x)
        assert cells.start is not None and cells.nbr is not None
        if cells.nbr.size:
            i = int(np.flatnonzero(np.diff(cells.start))[0])
            j = int(cells.nbr[cells.start[i]])
            raise ConfigurationError(
                f"particles {i} and {j} (and {cells.nbr.size - 1} more pairs) sit at "
                f"the same position {x[i].tolist()}"
            )

    # ---- the clock --------------------------------------------------------------------
    @property
    def t(self) -> float:
        """Simulated time, s."""
        return self.stepper.t

    @t.setter
    def t(self, value: float) -> None:
        self.stepper.t = float(value)

    @property
    def step_count(self) -> int:
        """Steps taken."""
        return self.stepper.step_count

    @property
    def last_dt(self) -> float:
        """The latest step's dt, s (NaN before the first step)."""
        return self.stepper.last_dt

    # ---- the system interface used by integrators ----------------------------------
    def accelerations(self, state: Particles | None = None) -> Rates:
        """One force evaluation at ``state``'s positions and velocities (default: the run's
        particles); see :mod:`pysph_lite.pipeline.model` for the order."""
        return self.model.rates(self.particles if state is None else state, self.t)

    def drift_velocity(self, state: Particles | None = None) -> np.ndarray:
        """Velocity with which positions move: v + XSPH (eq. 20) + shift for fluid, prescribed
        for walls, from the latest evaluation's geometry."""
        return self.model.drift_velocity(self.particles if state is None else state, self.t)

    def wrap(self) -> None:
        """Map particles back into the domain (periodic faces) and forget the pair list."""
        for bc in self.boundaries:
            bc.wrap(self.particles)
        self.model.neighbours.reset()

    @property
    def backend_in_use(self) -> str:
        """``"numba"`` (all compiled), ``"python"`` (none) or ``"mixed"`` (see ``fallbacks``)."""
        return self.model.backend_in_use

    @property
    def fallbacks(self) -> list[str]:
        """Components that run uncompiled, each with the reason."""
        out = [f"{label}: {reason}" for label, reason in self.model.fallbacks]
        out += [f"boundary {type(bc).__name__}: its hooks are plain Python"
                for bc in self.boundaries if type(bc).runs == "python hooks"]
        return out

    @property
    def neighbour_builds(self) -> int:
        """How many times the neighbour list has been built."""
        return self.model.neighbours.builds

    @property
    def neighbours(self) -> Any:
        """The neighbour list (:class:`~pysph_lite.neighbours.CellList`)."""
        return self.model.neighbours

    # ---- time stepping ---------------------------------------------------------------
    def stability_limits(self) -> dict[str, float]:
        """Time-step limits (s): ``cfl``, ``viscous``, ``force`` and their minimum ``dt``."""
        return self.stepper.limits(self)

    def run(self, t_end: float, *, output_times: Sequence[float] = (),
            observers: Sequence[Observer] = (), progress: bool | str = False,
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

        ``progress``: False for none, True or ``"bar"`` for a progress bar, ``"lines"``
        for a line on standard error every minute of wall time (for output to a file).
        """
        if progress not in (False, True, "bar", "lines"):
            raise ConfigurationError(
                f"Simulation.run: progress must be False, True, 'bar' or 'lines', got "
                f"{progress!r}")
        if not (isinstance(t_end, (int, float)) and math.isfinite(t_end) and t_end > self.t):
            raise ConfigurationError(
                f"t_end must be a finite time after the current t = {self.t} s, got {t_end!r}")
        monitors: list[Any] = [self.monitor]
        bar = None
        if progress:
            bar = Progress(self.t, float(t_end), style="lines" if progress == "lines" else "bar")
            bar.open(self)
            monitors.append(bar)
        try:
            self.stepper.run(self, float(t_end), output_times=output_times, observers=observers,
                             step_observers=step_observers, monitors=monitors)
        finally:
            if bar is not None:
                bar.close()

    def step(self, dt: float | None = None) -> None:
        """Take one step of ``dt`` (s; default: the stability limit)."""
        dt = dt if dt is not None else (self.dt or self.stability_limits()["dt"])
        self.stepper.step(self, dt)
        self.stepper.t += dt
        self.exchange(dt)
        self.check_state()

    def check_state(self) -> None:
        """Raise :class:`SimulationDiverged` on NaN/Inf or a density outside the band."""
        self.monitor.check(self)

    # ---- checkpointing ---------------------------------------------------------------
    def state_dict(self) -> dict[str, np.ndarray]:
        """Everything that decides the rest of the trajectory, as named arrays (copies).

        Particle arrays, the stepper's clock and the integrator's cached
        derivatives, the model's neighbour list and latest evaluation, and
        every boundary condition's state. Restoring it with
        :meth:`load_state_dict` into a simulation built from the same
        configuration continues the run bit for bit.
        """
        p = self.particles
        out: dict[str, np.ndarray] = {}
        for name in ("x", "v", "m", "rho", "p", "fluid"):
            out[f"particles/{name}"] = np.array(getattr(p, name), copy=True)
        parts: list[tuple[str, Any]] = [("", self.stepper), ("model/", self.model)]
        parts += [(f"boundaries/{k}/", bc) for k, bc in enumerate(self.boundaries)]
        if self.ledger is not None:
            parts.append(("ledger/", self.ledger))
        for prefix, part in parts:
            for key, val in part.state_dict().items():
                out[prefix + key] = np.array(val, copy=True)
        return out

    def load_state_dict(self, data: dict[str, np.ndarray]) -> None:
        """Restore what :meth:`state_dict` returned (same particle count and kinds, unless an
        open boundary changes the particle set: then the saved set replaces this one)."""
        p = self.particles
        try:
            fluid = np.asarray(data["particles/fluid"])
            n = fluid.shape[0] if fluid.ndim == 1 else -1
            if self.ledger is not None and n > 0 and fluid.dtype == bool:
                self._load_particle_set(data, n)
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
            self.stepper.load_state_dict(data)
        except KeyError as exc:
            raise ConfigurationError(f"the saved state lacks {exc.args[0]!r}") from None

        def section(prefix: str) -> dict[str, np.ndarray]:
            return {k[len(prefix):]: np.asarray(v) for k, v in data.items()
                    if k.startswith(prefix)}

        for k, bc in enumerate(self.boundaries):
            bc.load_state_dict(section(f"boundaries/{k}/"))
        if self.ledger is not None:
            self.ledger.load_state_dict(section("ledger/"))
            self.model.set_groups(self._pair_groups())
        self.model.load_state_dict(section("model/"), p)

    def _load_particle_set(self, data: dict[str, np.ndarray], n: int) -> None:
        """Take the saved particle set's size and kinds (its values are copied after)."""
        p = self.particles
        d = p.dim
        shapes = {"x": (n, d), "v": (n, d), "m": (n,), "rho": (n,), "p": (n,)}
        for name, shape in shapes.items():
            arr = np.asarray(data[f"particles/{name}"])
            if arr.shape != shape:
                raise ConfigurationError(
                    f"saved particles.{name} has shape {arr.shape}, expected {shape}: the state "
                    "belongs to another configuration")
        if n == p.n and np.array_equal(np.asarray(data["particles/fluid"]), p.fluid):
            return
        p.x, p.v = np.zeros((n, d)), np.zeros((n, d))
        p.m, p.rho, p.p = np.ones(n), np.ones(n), np.zeros(n)
        p.fluid = np.array(data["particles/fluid"], dtype=bool)
        self.integrator.reset()
        self.model.prepare(p)

    @property
    def last_evaluation(self) -> Evaluation | None:
        """The context of the most recent force evaluation (pairs, kernel values)."""
        return self.model.last_evaluation
