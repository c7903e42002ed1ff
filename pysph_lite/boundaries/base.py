"""The :class:`BoundaryCondition` abstraction.

Contract
--------
A boundary condition is bound to the particle set once (:meth:`prepare`,
abstract) and then takes part in every step through hooks, called by the
:class:`~pysph_lite.simulation.Simulation` in this order:

1. :meth:`wrap` -- before the neighbour list is rebuilt: keep particles
   inside the domain (periodic re-entry).
2. :meth:`update` -- at the start of each force evaluation, after the
   neighbour update and the pair geometry: precompute what depends on
   positions only.
3. :meth:`set_velocity` -- give the virtual particles it owns their
   velocity (also called before the XSPH drift velocity is formed).
4. (density update, then the equation of state for every particle)
5. :meth:`set_pressure` -- give its virtual particles pressure and density.
6. :meth:`set_velocity_gradient` -- with a strain-rate viscosity, replace
   the velocity gradient (N, d, d) of its virtual particles before the
   strain rate (eq. 13) is formed from it.

:meth:`box` declares periodic axes to the neighbour search, and
:meth:`drift_velocity` the prescribed motion of owned particles. Every hook
but :meth:`prepare` has a do-nothing default, so a subclass implements only
what it changes. :meth:`state_dict` / :meth:`load_state_dict` carry whatever
it caches between steps through a checkpoint.

Boundaries through which fluid enters and leaves (:mod:`pysph_lite.boundaries.open`)
change the particle set. Between two steps, the stepper asks every boundary
for its :meth:`exchange` (a :class:`~pysph_lite.particles.ParticleChange`:
particles handed to the fluid, taken over, deleted, added), applies all of
them at once (:func:`~pysph_lite.particles.apply_changes`) and tells every
boundary the new numbering through :meth:`renumber`; the default carries an
``indices`` attribute over, which is all a wall needs. A boundary whose
virtual particles carry the flow's own values (an inlet's or outlet's
buffer) says so with :attr:`carries_flow`; walls then take those particles
into their fits like fluid particles (``Evaluation.flow_index``), and such a
boundary comes before the walls in the list, so that its particles' values
are set when the walls read them.

The hooks are plain Python, called once per evaluation from one place
(:mod:`pysph_lite.pipeline.model`); they see an
:class:`~pysph_lite.context.Evaluation` whose ``pairs`` are the interacting
pairs as numpy arrays (built when first read). A boundary whose work is
heavy keeps it in compiled helpers (``numba.njit``) called from the hooks, as
the built-in walls do, and says so with ``runs = "compiled"``.

The wall contract
-----------------
A *wall* is a boundary condition that owns a set of virtual particles and
moves with a velocity. The channel cases (``--set wall=NAME``) and the
conformance kit's :func:`~pysph_lite.testing.check_boundary` build one with
:func:`make_wall`, by keyword:

``indices``
    (required) indices of the virtual particles it owns, shape (M,).
``velocity``
    (required) the wall's velocity, shape (d,), m/s.
``surface_points``
    each virtual particle's foot point on the wall surface, (M, d), m.
``ghost_velocity``, ``ghost_gradient``, ``pressure``, ``radius``
    what the virtual particles carry, how their pressure is found and over
    what radius the fluid is fitted (``mls_wall``'s options; passed only when
    set).
``angular_velocity``, ``centre``, ``moves``
    rotation about an axis and whether the particles are displaced by the
    motion (see :class:`~pysph_lite.boundaries.WallBoundary`; passed only when
    set).
``quadrature``, ``body``
    surface points over which the force on the wall is integrated, and the
    name of its body (:mod:`pysph_lite.forces`).

The optional ones are passed only if the constructor takes a parameter of
that name, so any class works -- an attrs class, a plain Python class, a
subclass of :class:`~pysph_lite.boundaries.WallBoundary` or only of
:class:`BoundaryCondition` -- as long as its constructor takes ``indices``
and ``velocity``, and it keeps them as the attributes ``indices`` and
``velocity`` (the kit reads them; :class:`~pysph_lite.boundaries.WallBoundary`
does all of this and checks the values).
"""

from __future__ import annotations

import inspect
from abc import ABC, abstractmethod
from typing import Any, ClassVar

import attrs
import numpy as np

from ..context import Evaluation
from ..neighbours import Box
from ..particles import ParticleChange, Particles, Renumbering


@attrs.define(eq=False)
class BoundaryCondition(ABC):
    """A boundary of the fluid domain (see the module docstring for the hooks)."""

    #: Registry group (see :mod:`pysph_lite.registry`).
    group: ClassVar[str] = "boundaries"
    #: How the hooks do their work, as ``pysph-lite plugins`` and a run's summary report it:
    #: ``"compiled"`` (numba helpers), ``"numpy (whole arrays)"`` (a few array operations
    #: per evaluation) or ``"python hooks"`` (anything else; correct, only slower).
    runs: ClassVar[str] = "python hooks"

    @classmethod
    def execution(cls) -> str:
        """Where the hooks' work runs (see :attr:`runs`)."""
        return cls.runs
    #: Whether pairs of two of this boundary's own virtual particles can change any
    #: result. False lets the neighbour lists leave them out (for walls whose
    #: virtual particles all share one velocity, or get their velocity gradient,
    #: density and pressure from the fluid alone). Boundaries that own particles
    #: list them in an ``indices`` attribute.
    virtual_pairs: ClassVar[bool] = True
    #: Whether the virtual particles it owns carry the flow's own values (the buffer of an
    #: open boundary): walls then fit them like fluid particles (module docstring).
    carries_flow: ClassVar[bool] = False

    @abstractmethod
    def prepare(self, particles: Particles) -> None:
        """Bind to ``particles``: check indices and geometry, precompute; called once."""

    def box(self, dim: int) -> Box | None:
        """Periodic axes this boundary imposes (None: none)."""
        return None

    def wrap(self, particles: Particles) -> None:
        """Map particles back into the domain after a position update."""

    def update(self, ctx: Evaluation) -> None:
        """Position-dependent precomputation at the start of a force evaluation."""

    def set_velocity(self, ctx: Evaluation) -> None:
        """Set the velocities of owned virtual particles in ``ctx.particles.v``."""

    def set_pressure(self, ctx: Evaluation) -> None:
        """Set pressure and density of owned virtual particles (after the EOS)."""

    def set_velocity_gradient(self, ctx: Evaluation, G: np.ndarray) -> None:
        """Replace rows of ``G[a, k, l] = ∂v_l/∂x_k`` (N, d, d) for owned particles."""

    def drift_velocity(self, particles: Particles) -> tuple[np.ndarray, np.ndarray] | None:
        """``(indices, velocities)`` with which owned virtual particles move, or None.

        ``velocities`` is (len(indices), d) or one (d,) velocity for all of them.
        """
        return None

    def exchange(self, particles: Particles, t: float, dt: float) -> ParticleChange | None:
        """After a step of ``dt`` (s) that ended at ``t``: the particles this boundary hands
        to the fluid, takes over, deletes or adds (None: none). Also the place to update what
        accumulates over time (e.g. a running mean). Default: nothing."""
        return None

    def renumber(self, r: Renumbering, particles: Particles, added: np.ndarray) -> None:
        """Follow a change of the particle set: ``r`` maps old indices to new ones,
        ``added`` are the new indices of the particles this boundary added.

        The default carries an ``indices`` attribute to the new numbering (an error if one
        of them was deleted); a boundary that caches per-particle data overrides it.
        """
        idx = getattr(self, "indices", None)
        if idx is not None:
            self.indices = r.indices(idx)

    def state_dict(self) -> dict[str, np.ndarray]:
        """Arrays carried between steps that a restart must restore (default: none).

        A boundary that caches anything across force evaluations (reference
        densities, neighbour lists) returns it here, so that a resumed run
        continues bit for bit.
        """
        return {}

    def load_state_dict(self, data: dict[str, np.ndarray]) -> None:
        """Restore what :meth:`state_dict` returned (called after :meth:`prepare`)."""


#: Keyword arguments of the wall contract (module docstring): required first, then optional.
WALL_REQUIRED: tuple[str, ...] = ("indices", "velocity")
WALL_OPTIONAL: tuple[str, ...] = ("surface_points", "ghost_velocity", "ghost_gradient",
                                   "angular_velocity", "centre", "moves", "quadrature", "body",
                                   "pressure", "radius")


def constructor_arguments(cls: type) -> frozenset[str] | None:
    """Keyword arguments the constructor of ``cls`` takes (None: any, it has ``**kwargs``)."""
    try:
        params = inspect.signature(cls).parameters.values()
    except (TypeError, ValueError):
        return frozenset()
    names = set()
    for p in params:
        if p.kind is inspect.Parameter.VAR_KEYWORD:
            return None
        if p.kind in (inspect.Parameter.POSITIONAL_OR_KEYWORD, inspect.Parameter.KEYWORD_ONLY):
            names.add(p.name)
    return frozenset(names)


def is_wall_class(cls: type) -> bool:
    """Whether ``cls`` is a boundary condition a channel case can build as a wall."""
    if not (isinstance(cls, type) and issubclass(cls, BoundaryCondition)):
        return False
    takes = constructor_arguments(cls)
    return takes is None or set(WALL_REQUIRED) <= takes


def make_wall(cls: type, indices: np.ndarray, velocity: np.ndarray, **optional: Any
              ) -> BoundaryCondition:
    """Build wall ``cls`` as the wall contract says (module docstring).

    ``optional`` holds values for :data:`WALL_OPTIONAL`; each is passed if it
    is not None and the constructor takes it.
    """
    unknown = sorted(set(optional) - set(WALL_OPTIONAL))
    if unknown:
        raise TypeError(f"make_wall: unknown wall argument(s) {unknown}; the optional ones are "
                        f"{', '.join(WALL_OPTIONAL)}")
    takes = constructor_arguments(cls)
    kwargs: dict[str, Any] = {"indices": indices, "velocity": velocity}
    for key, value in optional.items():
        if value is not None and (takes is None or key in takes):
            kwargs[key] = value
    return cls(**kwargs)
