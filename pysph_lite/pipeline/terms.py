"""The :class:`Term`: the unit in which components write their physics.

Every density scheme, viscosity model, kernel correction and shifting
technique describes its work as a few terms; the pipeline
(:mod:`pysph_lite.pipeline.model`) fuses the terms of one *phase* into a
single compiled loop over the neighbour pairs and runs it. A term is made of
up to three small functions, each plain Python that numba can compile (and
that also runs as it is, uncompiled, on the ``"python"`` backend):

``begin(i, P, prm, acc)``
    Once per target particle ``i`` before the pair loop of the phase.
``pair(i, j, dx, r, W, F, P, prm, acc)``
    Once per pair of neighbours, ``i < j``, with ``dx = x_i - x_j`` (a tuple
    of ``d`` floats, nearest periodic image, m), ``r = |dx|`` (m), the
    kernel value ``W`` (1/m^d) and ``F = (dW/dr)/r`` (1/m^(d+2)); so
    ``∇_i W_ij = F dx`` (eq. 10) and ``∇_j W_ji = -F dx``. A pair is
    visited once: the function adds the contributions of *both* particles,
    to ``acc[i, :]`` and ``acc[j, :]`` or to an output field such as
    ``P.a`` or ``P.drho``. Pairs farther apart than the kernel support, and
    a particle with itself, are never visited.
``end(i, P, prm, acc)``
    Once per target particle after the pair loop: turns ``acc[i, :]`` into
    results (fields of ``P``). It reads the sums of particle ``i`` only: in a
    phase of mirrored terms (:attr:`Term.mirrored`) it runs as soon as
    particle ``i``'s own pairs are done, before other particles' sums are.

Arguments: ``P`` is a named tuple of per-particle arrays (the fields): the
state ``x``, ``v``, ``m``, ``rho``, ``p``, ``fluid``; the volumes ``V = m/ρ``
(refreshed before every phase, so a pair function need not divide); the
outputs ``a``
(N, d; dv/dt), ``drho`` (N; dρ/dt) and ``u`` (N, d; the drift velocity),
which the pipeline zeroes (``u``: sets to ``v``) before the phase that
writes them; and every field a term declares in :attr:`Term.fields`, by
name. ``prm`` holds the term's parameters (:attr:`Term.params`) as a 1-D
float array, read ``prm[0]``, ``prm[1]``, ... ``acc``
is the term's accumulator, shape (N, :attr:`Term.width`), zeroed before the
phase.

Phases and their order in one force evaluation (the boundary hooks of
:class:`~pysph_lite.boundaries.base.BoundaryCondition` in between):
``"density"`` (ρ or dρ/dt), then the equation of state and
``set_pressure``, ``"gradient"`` (velocity gradients, correction moments,
shift velocities), then ``set_velocity_gradient``, ``"force"`` (dv/dt).
The drift velocity has its own phase, ``"drift"`` (XSPH), after the kick.

Rules that keep a term compilable: use only float and integer arithmetic,
``math`` functions, loops over ``range(len(dx))`` (``len(dx)`` is the
dimension, known when compiling) and element access to ``P``'s arrays;
allocate nothing (the loops run without numba's reference counting, which
would otherwise cost atomic operations per particle): a term that needs
scratch space declares a field whose shape does not start with ``"n"``
(``{"fit_A": (9, 9)}``), one array shared by all particles. A function that
a term function calls must be decorated with :data:`helper` (numba cannot
call plain Python functions from compiled code). Module-level functions are
best: the compiled loops are cached on disk and recompiled when the source of
the module that defines a term's functions changes.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Any

import attrs
import numba as nb

from ..errors import ConfigurationError

if TYPE_CHECKING:
    from ..context import Evaluation

#: Phases of one force evaluation, in order, then the drift phase.
PHASES: tuple[str, ...] = ("density", "gradient", "force", "drift")
#: Fields every pipeline has: (shape spec, meaning). ``"n"``: particles, ``"d"``: dimension.
CORE_FIELDS: dict[str, tuple[tuple[str | int, ...], str]] = {
    "x": (("n", "d"), "positions, m"),
    "v": (("n", "d"), "velocities, m/s"),
    "m": (("n",), "masses, kg"),
    "rho": (("n",), "densities, kg/m^d"),
    "p": (("n",), "pressures, Pa"),
    "fluid": (("n",), "True for fluid particles"),
    "V": (("n",), "volumes m/ρ, m^d (refreshed before every phase)"),
    "a": (("n", "d"), "dv/dt, m/s² (zeroed before the force phase)"),
    "drho": (("n",), "dρ/dt, kg/m^d/s (zeroed before the density phase)"),
    "u": (("n", "d"), "drift velocity, m/s (set to v before the drift phase)"),
}
TARGETS = ("fluid", "all")

Params = tuple[float, ...]

#: Decorator for functions that term functions call (compiled, cached, inlined by LLVM).
#: Like the loops, helpers run without numba's reference counting: they allocate nothing.
helper = nb.njit(cache=True, nogil=True, error_model="numpy", _nrt=False)


def _phase(inst: Any, attr: Any, value: Any) -> None:
    if value not in PHASES:
        raise ConfigurationError(
            f"Term {inst.name!r}: phase must be one of {', '.join(PHASES)}, got {value!r}")


def _targets(inst: Any, attr: Any, value: Any) -> None:
    if value not in TARGETS:
        raise ConfigurationError(
            f"Term {inst.name!r}: targets must be 'fluid' or 'all', got {value!r}")


def _function(inst: Any, attr: Any, value: Any) -> None:
    if value is not None and not callable(value):
        raise ConfigurationError(
            f"Term {inst.name!r}: {attr.name} must be a function or None, got {value!r}")


def _flag(inst: Any, attr: Any, value: Any) -> None:
    if not isinstance(value, bool):
        raise ConfigurationError(
            f"Term {inst.name!r}: {attr.name} must be True or False, got {value!r}")


def _fields(value: Mapping[str, Any]) -> tuple[tuple[str, tuple[str | int, ...]], ...]:
    items = value.items() if isinstance(value, Mapping) else value
    return tuple(sorted((str(k), tuple(v)) for k, v in items))


def _check_fields(inst: Any, attr: Any, value: tuple) -> None:
    for name, shape in value:
        if not name.isidentifier() or name.startswith("_"):
            raise ConfigurationError(
                f"Term {inst.name!r}: field name {name!r} must be a Python identifier "
                "not starting with '_'")
        if name in CORE_FIELDS:
            raise ConfigurationError(
                f"Term {inst.name!r}: {name!r} is a core field; declare only new fields")
        if not shape or any(s not in ("n", "d") and not (isinstance(s, int) and s > 0)
                            for s in shape) or "n" in shape[1:]:
            raise ConfigurationError(
                f"Term {inst.name!r}: field {name!r} has shape {shape!r}; a shape holds 'd' "
                "and positive integers, with 'n' (one row per particle) only first")


def _params(value: Any) -> Any:
    if callable(value):
        return value
    try:
        return tuple(float(v) for v in value)
    except (TypeError, ValueError):
        raise ConfigurationError(
            f"Term params must be a sequence of numbers or a function of the evaluation, "
            f"got {value!r}") from None


@attrs.frozen
class Term:
    """One piece of compiled physics: a neighbour sum and the per-particle work around it.

    See the module docstring for the function signatures and the phases.

    Parameters
    ----------
    name:
        Short description, used in messages (``"summation density"``).
    phase:
        One of :data:`PHASES`.
    pair, begin, end:
        The term's functions (None where it has none).
    params:
        Floats handed to the functions as ``prm``; or a function
        ``params(ctx) -> tuple`` called at every evaluation (for values that
        change, such as the current largest speed).
    width:
        Accumulator columns per particle (0: none).
    fields:
        Arrays this term creates: name -> shape, e.g.
        ``{"grad_v": ("n", "d", "d")}`` (one row per particle; other terms may
        read it) or ``{"fit_A": (9, 9)}`` (one array: scratch space).
    targets:
        ``"fluid"`` or ``"all"``: which particles ``begin`` and ``end`` run for.
    requires:
        Terms that must run first, in this phase or an earlier one (an
        operator shared by several components, such as the quadratic fit,
        is one term however many components require it).
    prepare:
        Optional ``prepare(ctx, fields) -> None``, plain Python, called at
        every evaluation before the phase runs (e.g. to fill a field with a
        numpy expression).
    mirrored:
        True if ``pair`` adds to particle ``j`` exactly what it would add to ``i``
        with ``i`` and ``j`` exchanged and ``dx`` negated (true of every pair
        sum that is written once for both ends, e.g. ``+= V_j w s`` into ``i``
        and ``+= V_i w (-s)`` into ``j``). The pipeline may then run the phase
        as a *gather*: each particle visits all its neighbours and keeps only
        its own sums, which the compiler vectorises (see :doc:`/pipeline`).
        A phase is gathered only if all its pair terms are mirrored.
    owner:
        The component the term belongs to (named in messages).
    """

    name: str
    phase: str = attrs.field(validator=_phase)
    pair: Callable[..., None] | None = attrs.field(default=None, validator=_function)
    begin: Callable[..., None] | None = attrs.field(default=None, validator=_function)
    end: Callable[..., None] | None = attrs.field(default=None, validator=_function)
    params: Params | Callable[[Evaluation], Params] = attrs.field(default=(), converter=_params)
    width: int = attrs.field(default=0)
    fields: tuple[tuple[str, tuple[str | int, ...]], ...] = attrs.field(
        default=(), converter=_fields, validator=_check_fields)
    targets: str = attrs.field(default="fluid", validator=_targets)
    requires: tuple[Term, ...] = attrs.field(default=(), converter=tuple)
    prepare: Callable[..., None] | None = attrs.field(default=None, validator=_function)
    mirrored: bool = attrs.field(default=False, validator=_flag)
    owner: Any = attrs.field(default=None, eq=False, repr=False)

    def __attrs_post_init__(self) -> None:
        if not isinstance(self.width, int) or isinstance(self.width, bool) or self.width < 0:
            raise ConfigurationError(
                f"Term {self.name!r}: width must be an integer >= 0, got {self.width!r}")
        if self.pair is None and self.begin is None and self.end is None:
            raise ConfigurationError(f"Term {self.name!r} has no function (pair, begin or end)")
        for req in self.requires:
            if not isinstance(req, Term):
                raise ConfigurationError(
                    f"Term {self.name!r}: requires must hold Terms, got {req!r}")

    def functions(self) -> dict[str, Callable[..., None]]:
        """The term's functions by role (``pair``, ``begin``, ``end``)."""
        return {k: f for k, f in (("begin", self.begin), ("pair", self.pair),
                                  ("end", self.end)) if f is not None}

    def values(self, ctx: Evaluation) -> Params:
        """The parameter tuple for one evaluation."""
        if callable(self.params):
            return _params(self.params(ctx))
        return self.params

    @property
    def label(self) -> str:
        """``name`` with the owning component's class, for messages."""
        if self.owner is None:
            return self.name
        return f"{self.name} ({type(self.owner).__name__})"


@attrs.frozen
class Setup:
    """What a component knows when it builds its terms (fixed for a run).

    Attributes
    ----------
    dim:
        Number of space dimensions.
    kernel:
        The kernel.
    h:
        Smoothing length, m.
    eos:
        The equation of state.
    integrated_density:
        True if the density scheme integrates dρ/dt (so terms that correct
        the density rate, e.g. shifting, should do so).
    """

    dim: int
    kernel: Any
    h: float
    eos: Any = None
    integrated_density: bool = False

    @property
    def W0(self) -> float:
        """Kernel value at r = 0 (the self contribution), 1/m^d."""
        return float(self.kernel.W(0.0, self.h))


__all__ = ["CORE_FIELDS", "PHASES", "Params", "Setup", "Term", "helper"]
