"""The :class:`Model`: one force evaluation, written once, run compiled.

Order of one evaluation (:meth:`Model.rates`), each step at the state's own
positions and velocities:

1. neighbour list: rebuilt (after wrapping positions into the periodic
   cell) when a particle has moved more than half the skin;
2. pair geometry: the pairs inside the kernel support with ``W`` and
   ``F = (dW/dr)/r`` (eqs. 10, 15);
3. boundary hooks ``update``, then ``set_velocity``;
4. ``density`` phase (eq. 11, or dρ/dt);
5. equation of state for every particle (eq. 19), then the boundaries'
   ``set_pressure``;
6. ``gradient`` phase (velocity gradients, correction moments, shift
   velocities), then the boundaries' ``set_velocity_gradient`` when a
   component provides the field ``grad_v``;
7. ``force`` phase: the pressure term of eq. (12), the viscous term, the
   shifting correction; then the body force on the fluid.

:meth:`Model.drift_velocity` (after the kick) calls ``set_velocity`` again
and runs the ``drift`` phase (XSPH, eq. 20; the shift velocity), on the
geometry of the latest evaluation.

Each phase is one generated, compiled loop over the pairs into which the
terms of every component are fused (:mod:`pysph_lite.pipeline.loops`). A
term that numba cannot compile runs uncompiled on ``backend="auto"`` (with a
warning naming it and the reason) and is refused on ``backend="numba"``;
``backend="python"`` runs everything uncompiled, as a reference.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Sequence
from typing import Any

import attrs
import numpy as np

from ..context import Evaluation, PairView
from ..errors import ConfigurationError
from ..integrators.base import Rates
from ..neighbours import Box, CellList
from ..particles import Particles
from . import codegen, loops
from .terms import CORE_FIELDS, PHASES, Setup, Term

log = logging.getLogger(__name__)

BACKENDS = ("auto", "numba", "python")


def _numba_error() -> tuple[type[BaseException], ...]:
    try:
        from numba.core.errors import NumbaError
    except ImportError:  # pragma: no cover - numba is a dependency
        return ()
    return (NumbaError,)


def schedule(terms: Sequence[Term]) -> dict[str, list[Term]]:
    """Terms by phase, each required term once, ahead of the first term that needs it.

    A required term runs in the earliest phase among the terms requiring it
    (its own ``phase`` is used when it is listed directly).
    """
    placed: dict[Term, int] = {}
    order: list[Term] = []

    def place(term: Term, phase: int) -> None:
        # Terms are frozen, so requirements cannot form a cycle.
        for req in term.requires:
            place(req, phase)
        if term in placed:
            placed[term] = min(placed[term], phase)
            return
        placed[term] = phase
        order.append(term)

    for term in terms:
        place(term, PHASES.index(term.phase))
    out: dict[str, list[Term]] = {ph: [] for ph in PHASES}
    for term in order:
        out[PHASES[placed[term]]].append(term)
    # A term moved to an earlier phase keeps its dependents after it: requirements were
    # placed before their dependents, and phases only move earlier.
    return out


def _per_particle(spec: tuple[str | int, ...]) -> bool:
    return bool(spec) and spec[0] == "n"


def _shape(spec: tuple[str | int, ...], n: int, d: int) -> tuple[int, ...]:
    return tuple(n if s == "n" else d if s == "d" else int(s) for s in spec)


@attrs.define(eq=False, on_setattr=attrs.setters.NO_OP)
class Phase:
    """One phase's compiled (and, where a term could not be compiled, uncompiled) sweeps."""

    name: str
    terms: list[Term]
    #: (sweep function, indices into ``terms``) pairs, run in order.
    sweeps: list[tuple[Callable[..., Any], list[int]]] = attrs.field(factory=list)
    #: Terms that run uncompiled, with the reason.
    fallbacks: list[tuple[Term, str]] = attrs.field(factory=list)
    #: What one evaluation of the phase does, bound to the current arrays (see
    #: ``Model._bind``): the sweeps with their argument tuples, the accumulators to zero,
    #: the terms whose parameters change, with their arrays, and the ``prepare`` hooks.
    plan: tuple[Any, ...] | None = None


@attrs.define(eq=False, on_setattr=attrs.setters.NO_OP)
class Model:
    """The right-hand side of the SPH equations for one set of components.

    Parameters are those of :class:`~pysph_lite.simulation.Simulation` with the
    same names; ``group`` marks particles whose pairs among themselves the
    neighbour list may leave out (see ``BoundaryCondition.virtual_pairs``).
    """

    kernel: Any
    h: float
    eos: Any
    density: Any
    viscosity: Any
    boundaries: tuple[Any, ...]
    body_force: np.ndarray
    xsph: float
    shifting: Any
    box: Box
    skin: float
    backend: str = "auto"
    group: np.ndarray | None = None
    pressure_form: str = "symmetric"
    #: The terms to run instead of the components' (and the pressure term): for probing
    #: a component on its own (:func:`pysph_lite.pipeline.probe.run_terms`).
    terms: tuple[Term, ...] | None = None
    #: Which phases of mirrored terms run as gathers: None where it pays, True all,
    #: False none (:func:`pysph_lite.pipeline.loops.gathers`).
    gather: bool | None = None

    neighbours: CellList = attrs.field(init=False)
    setup: Setup = attrs.field(init=False)
    phases: dict[str, Phase] = attrs.field(init=False)
    fields: dict[str, np.ndarray] = attrs.field(init=False, factory=dict)
    #: Components that run uncompiled: (label, reason).
    fallbacks: list[tuple[str, str]] = attrs.field(init=False, factory=list)
    _field_specs: dict[str, tuple[str | int, ...]] = attrs.field(init=False, factory=dict)
    _accs: dict[Term, np.ndarray] = attrs.field(init=False, factory=dict)
    _field_names: list[str] = attrs.field(init=False, factory=list)
    _params: dict[Term, np.ndarray] = attrs.field(init=False, factory=dict)
    _geometry_fn: Any = attrs.field(init=False, default=None)
    _geo_mod: Any = attrs.field(init=False, default=None)
    _kernel_compiled: bool = attrs.field(init=False, default=True)
    _beg: np.ndarray = attrs.field(init=False, factory=lambda: np.zeros(0, np.uint64))
    _end: np.ndarray = attrs.field(init=False, factory=lambda: np.zeros(0, np.uint64))
    _act: np.ndarray = attrs.field(init=False, factory=lambda: np.zeros(0, np.uint32))
    _W: np.ndarray = attrs.field(init=False, factory=lambda: np.zeros(0))
    _F: np.ndarray = attrs.field(init=False, factory=lambda: np.zeros(0))
    _DX: np.ndarray = attrs.field(init=False, factory=lambda: np.zeros((1, 1)))
    #: For gather phases: the active pairs listed from their second member (loops.transpose).
    _gather: bool = attrs.field(init=False, default=False)
    _tbeg: np.ndarray = attrs.field(init=False, factory=lambda: np.zeros(1, np.uint64))
    _tq: np.ndarray = attrs.field(init=False, factory=lambda: np.zeros(0, np.uint32))
    _tk: np.ndarray = attrs.field(init=False, factory=lambda: np.zeros(0, np.uint32))
    #: Kernel constants (1/h, σ/h^d, σ/h^(d+1)) for sweeps that recompute W and F.
    _kc: np.ndarray = attrs.field(init=False, factory=lambda: np.zeros(3))
    _active: int = attrs.field(init=False, default=0)
    _geo_consts: tuple[float, ...] | None = attrs.field(init=False, default=None)
    _ctx: Evaluation | None = attrs.field(init=False, default=None)
    _ctx_x: np.ndarray | None = attrs.field(init=False, default=None)
    _n: int = attrs.field(init=False, default=-1)
    _dummy: np.ndarray = attrs.field(init=False, factory=lambda: np.zeros((1, 0)))
    _packed: tuple[Any, ...] | None = attrs.field(init=False, default=None)
    _fluid_index: np.ndarray | None = attrs.field(init=False, default=None)
    _flow_index: np.ndarray | None = attrs.field(init=False, default=None)
    #: In a distributed run (:mod:`pysph_lite.parallel`), this process's exchange with the
    #: others: called at the points of an evaluation after which other particles read what
    #: was written (``sync(point, state)``), it refreshes the copies of other processes'
    #: particles (the halo). None in a serial run, which then does nothing extra.
    exchange: Any = attrs.field(init=False, default=None)

    def __attrs_post_init__(self) -> None:
        if self.gather not in (None, True, False):
            raise ConfigurationError(
                f"gather must be None, True or False, got {self.gather!r}")
        if self.backend not in BACKENDS:
            hint = (" ('numpy' is gone: the physics has one implementation; 'python' runs it "
                    "uncompiled)") if self.backend == "numpy" else ""
            raise ConfigurationError(
                f"backend must be one of {', '.join(BACKENDS)}, got {self.backend!r}{hint}")
        d = self.kernel.dim
        s_w = self.kernel.sigma / self.h**d
        self._kc = np.array([1.0 / self.h, s_w, s_w / self.h])
        self.setup = Setup(dim=d, kernel=self.kernel, h=self.h, eos=self.eos,
                           integrated_density=bool(getattr(self.density, "integrated", False)))
        self.neighbours = CellList(self.kernel.radius(self.h), self.skin, self.box, self.group)
        terms = self._collect_terms() if self.terms is None else list(self.terms)
        by_phase = schedule(terms)
        from ..motion import closing_terms

        for ph, closing in closing_terms(self.body_force).items():
            by_phase[ph].append(closing)
        specs: dict[str, tuple[str | int, ...]] = {}
        owners: dict[str, str] = {}
        for term in (t for ts in by_phase.values() for t in ts):
            for name, shape in term.fields:
                if name in specs and specs[name] != shape:
                    raise ConfigurationError(
                        f"field {name!r} is declared with shape {specs[name]} by "
                        f"{owners[name]} and {shape} by {term.label}")
                specs[name] = shape
                owners.setdefault(name, term.label)
        self._field_specs = specs
        self._field_names = list(CORE_FIELDS) + sorted(specs)
        engine = "python" if self.backend == "python" else "numba"
        self._load_geometry(engine)
        self.phases = {ph: self._build_phase(ph, ts, engine) for ph, ts in by_phase.items()
                       if ts}
        self._gather = any(_gathered(fn) for ph in self.phases.values() for fn, _ in ph.sweeps)

    # ---- building ---------------------------------------------------------------------
    def _collect_terms(self) -> list[Term]:
        from ..motion import pressure_term, xsph_term

        terms: list[Term] = []

        def add(component: Any, kind: str) -> None:
            made = component.terms(self.setup)
            for t in made:
                if not isinstance(t, Term):
                    raise ConfigurationError(
                        f"{type(component).__name__}.terms() must return Terms, got {t!r}")
            terms.extend(attrs.evolve(t, owner=component) if t.owner is None else t
                         for t in made)

        add(self.density, "density")
        terms.append(pressure_term(self.pressure_form))
        if self.viscosity is not None:
            add(self.viscosity, "viscosity")
        if self.shifting is not None:
            add(self.shifting, "shifting")
        if self.xsph > 0:
            terms.append(xsph_term(self.xsph))
        return terms

    def _periodic(self) -> list[bool]:
        return [bool(b) for b in self.box.periodic]

    def _load_geometry(self, engine: str) -> None:
        d = self.kernel.dim
        shape = self.kernel.compiled_shape()
        if shape is None:
            self._kernel_compiled = False
            self._fallback(f"kernel {type(self.kernel).__name__}",
                           "it defines no scalar(q); its values come from its numpy methods")
            shape = _no_shape
        src = loops.geometry_source(d, self._periodic(), engine, self._store_kernel)
        self._geo_mod = codegen.load(src, {"shape": shape}, tag="geometry")
        self._geometry_fn = self._geo_mod.geometry

    def _build_phase(self, name: str, terms: list[Term], engine: str) -> Phase:
        phase = Phase(name, terms)
        mod = self._sweep_module(name, terms, engine)
        phase.sweeps = [(mod.sweep, list(range(len(terms))))]
        return phase

    @property
    def _store_kernel(self) -> bool:
        """Whether the geometry pass keeps W and F per pair (else the sweeps recompute them,
        saving 16 bytes per pair: in 3-D with a compiled kernel)."""
        return loops.cache_separations(self.kernel.dim) or not self._kernel_compiled

    def _sweep_module(self, name: str, terms: Sequence[Term], engine: str) -> Any:
        shape = None if self._store_kernel else self.kernel.compiled_shape()
        src, inject = loops.sweep_source(name, terms, self._field_names, self.kernel.dim,
                                         self._periodic(), engine, shape, self.gather)
        return codegen.load(src, inject, tag=name)

    def _fallback(self, label: str, reason: str) -> None:
        if self.backend == "numba":
            raise ConfigurationError(f"backend='numba' is not possible: {label}: {reason}")
        self.fallbacks.append((label, reason))
        if self.backend == "auto":
            log.warning("%s runs uncompiled: %s", label, reason)

    # ---- fields and arrays ------------------------------------------------------------
    def _allocate(self, n: int) -> None:
        d = self.kernel.dim
        self.fields = {k: np.zeros((n, d)) for k in ("a", "u")}
        self.fields["drho"] = np.zeros(n)
        self.fields["V"] = np.zeros(n)
        for name, spec in self._field_specs.items():
            self.fields[name] = np.zeros(_shape(spec, n, d))
        self._allocate_accs(n)
        # Unsigned indices: numba then emits no negative-index wraparound in the loops.
        self._beg = np.zeros(n, np.uint64)
        self._end = np.zeros(n, np.uint64)
        self._tbeg = np.zeros(n + 1, np.uint64)
        self._n = n

    def _allocate_accs(self, n: int) -> None:
        """The terms' accumulators (one shared row for a gather's row accumulators)."""
        self._accs = {}
        self._packed = None
        for phase in self.phases.values():
            phase.plan = None
            for fn, idx in phase.sweeps:
                for t in (phase.terms[i] for i in idx):
                    if t.width == 0:
                        continue
                    if _gathered(fn) and loops.row_accumulator(t):
                        # one row, seen as (n, width) with rows sharing it
                        row = np.zeros((1, t.width))
                        self._accs[t] = np.lib.stride_tricks.as_strided(
                            row, (n, t.width), (0, row.itemsize))
                    else:
                        self._accs[t] = np.zeros((n, t.width))
        self._gather = any(_gathered(fn) for ph in self.phases.values() for fn, _ in ph.sweeps)

    def _pack(self, state: Particles) -> tuple[np.ndarray, ...]:
        """The field arrays in the order the loops take them."""
        key = (id(state), id(state.x), id(state.v), id(state.m), id(state.rho), id(state.p),
               id(state.fluid), id(self.fields.get("a")))
        if self._packed is not None and self._packed[0] == key:
            return self._packed[1]
        values = []
        for name in self._field_names:
            if name in ("x", "v", "m", "rho", "p", "fluid"):
                arr = getattr(state, name)
                if not arr.flags.c_contiguous:
                    raise ConfigurationError(
                        f"particles.{name} must be a C-contiguous array (it is modified in "
                        "place; replace its values with arr[...] = ..., not the array)")
                values.append(arr)
            else:
                values.append(self.fields[name])
        self._packed = (key, tuple(values))
        return self._packed[1]

    # ---- neighbours and geometry ------------------------------------------------------
    def prepare(self, state: Particles, force: bool = False) -> None:
        """Size the arrays for ``state`` (called when the particle count changes, or with
        ``force`` when the set of particles was replaced)."""
        if state.n != self._n or force:
            self._allocate(state.n)
            self.neighbours.reset()
            self._fluid_index = self._flow_index = None

    def fluid_index(self, state: Particles) -> np.ndarray:
        """Indices of the fluid particles (cached; :meth:`prepare` refreshes it); in a
        distributed run, of the fluid particles this process owns."""
        if self.exchange is not None:
            return self.exchange.owned_fluid
        if self._fluid_index is None or self._fluid_index.size > state.n:
            self._fluid_index = np.flatnonzero(state.fluid)
        return self._fluid_index

    def flow_index(self, state: Particles) -> np.ndarray:
        """Indices of the particles that carry the flow: the fluid and the particles of
        boundaries that declare ``carries_flow`` (open-boundary buffers); cached."""
        if self._flow_index is None or self._flow_index.size > state.n:
            owners = [np.asarray(bc.indices) for bc in self.boundaries
                      if bc.carries_flow and getattr(bc, "indices", None) is not None]
            if not owners:
                # every fluid particle this process sees (in a distributed run, the copies
                # of other processes' particles too: walls fit them)
                self._flow_index = np.flatnonzero(state.fluid)
            else:
                mask = state.fluid.copy()
                for idx in owners:
                    mask[idx] = True
                self._flow_index = np.flatnonzero(mask)
        return self._flow_index

    def renumber(self, r: Any, state: Particles) -> None:
        """Follow a change of the particle set (:class:`~pysph_lite.particles.Renumbering`
        ``r``): the caches of indices and of the latest evaluation are dropped, and unless
        the indices stayed as they were the neighbour list is rebuilt at the next
        evaluation. The next :meth:`rates` sizes the arrays for the new count."""
        self._fluid_index = self._flow_index = None
        self._packed = None
        self._ctx = self._ctx_x = None
        if not r.identity:
            self.neighbours.reset()
            # the latest rates stay readable between steps (latest_acceleration); the next
            # evaluation overwrites them, or re-sizes every field when the count changed
            for key in ("a", "u"):
                if self.fields[key].shape[0] == r.new_index.size:
                    self.fields[key] = r.rows(self.fields[key])

    def set_groups(self, group: np.ndarray | None) -> None:
        """New pair groups (see the class docstring) after a change of the particle set."""
        self.group = group
        self.neighbours.group = group

    def _update_neighbours(self, state: Particles) -> None:
        nb_ = self.neighbours
        if self.exchange is not None:
            # Distributed: positions are wrapped when the serial run would wrap them, and the
            # list is also rebuilt when this process's set of particles changed.
            build = self.exchange.update_neighbours(state)
        else:
            build = nb_.needs_rebuild(state.x)
            if build:
                for bc in self.boundaries:
                    bc.wrap(state)
        if build:
            nb_.build(state.x)
            size = nb_.nbr.size if nb_.nbr is not None else 0
            if self._act.size < size:
                self._grow(size)

    def _grow(self, size: int) -> None:
        """Per-pair arrays for at least ``size`` candidate pairs."""
        grow = int(size * 1.1) + 16
        self._act = np.empty(grow, np.uint32)
        if self._store_kernel:
            self._W = np.empty(grow)
            self._F = np.empty(grow)
        if loops.cache_separations(self.kernel.dim):
            self._DX = np.empty((self.kernel.dim, grow))

    def _geometry(self, state: Particles) -> None:
        nb_ = self.neighbours
        assert nb_.start is not None and nb_.nbr is not None
        k = self.kernel
        h = self.h
        L = self.box.length
        if self._kernel_compiled:
            consts = self._geo_consts
            if consts is None or consts[0] != h:  # (h, 1/h, σ/h^d, σ/h^(d+1), (support h)²)
                s_w = k.sigma / h**k.dim
                consts = self._geo_consts = (h, 1.0 / h, s_w, s_w / h, k.radius(h) ** 2)
            self._active = int(self._geometry_fn(
                state.x, L, nb_.start, nb_.nbr, *consts[1:], self._beg, self._end, self._act,
                self._W, self._F, self._DX, self._tbeg, self._gather))
            self._transpose(state.n)
            return
        r = np.empty(nb_.nbr.size)
        self._geo_mod.distances(state.x, L, nb_.start, nb_.nbr, r)
        W, dWdr = k.evaluate(r, h)
        self._active = int(self._geo_mod.select(
            state.x, L, nb_.start, nb_.nbr, r, np.ascontiguousarray(W, dtype=float),
            np.ascontiguousarray(dWdr, dtype=float), k.radius(h), self._beg, self._end,
            self._act, self._W, self._F, self._DX, self._tbeg, self._gather))
        self._transpose(state.n)

    def _transpose(self, n: int) -> None:
        """The active pairs by their second member, for the gather phases (sized to the
        active pairs, about three quarters of the candidates in 3-D)."""
        if not self._gather:
            return
        if self._tk.size < self._active:
            grow = int(self._active * 1.1) + 16
            self._tk = np.empty(grow, np.uint32)
            if self._store_kernel:  # a gather reads W and F (and the separation) by pair
                self._tq = np.empty(grow, np.uint32)
        self._geo_mod.transpose(n, self._beg, self._end, self._act, self._tbeg, self._tq,
                                self._tk, self._store_kernel)

    def pair_view(self, state: Particles) -> PairView:
        """The active pairs of the latest geometry pass as numpy arrays."""
        n = state.n
        beg = self._beg.astype(np.int64)
        counts = self._end.astype(np.int64) - beg
        i = np.repeat(np.arange(n), counts)
        first = np.cumsum(counts) - counts
        sel = np.repeat(beg - first, counts) + np.arange(int(counts.sum()))
        j = self._act[sel].astype(np.int64)
        dx = (state.x[i] - state.x[j]).T.copy()
        self.box.minimum_image(dx.T)
        r = np.sqrt(np.einsum("kp,kp->p", dx, dx))
        return PairView(i, j, dx, r, self._W[sel].copy(), self._F[sel].copy(),
                        float(self.kernel.W(0.0, self.h)))

    # ---- compiling ------------------------------------------------------------------------
    def _prm(self, term: Term, ctx: Evaluation) -> np.ndarray:
        """The term's parameter array (one per term, refilled in place when they change)."""
        prm = self._params.get(term)
        if prm is None:
            values = term.values(ctx) if callable(term.params) else term.params
            prm = self._params[term] = np.array(values, dtype=float)
        return prm

    def _args(self, state: Particles, P: tuple[np.ndarray, ...], terms: Sequence[Term],
              ctx: Evaluation) -> tuple[Any, ...]:
        extra: list[np.ndarray] = []
        for t in terms:
            extra.append(self._prm(t, ctx))
            extra.append(self._accs.get(t, self._dummy))
        return (self.box.length, self._kc, self._beg, self._end, self._act, self._W, self._F,
                self._DX, self._tbeg, self._tq, self._tk, *P, *extra)

    def compile(self, state: Particles, t: float = 0.0) -> float:
        """Compile every loop for ``state``'s array types now; returns the seconds it took.

        A term numba cannot compile is moved, with the terms that require it, to an
        uncompiled sweep after the others of its phase (``backend="auto"``, with a
        warning), or refused (``backend="numba"``). Loaded from the disk cache when
        compiled before.
        """
        if self.backend == "python":
            return 0.0
        self.prepare(state)
        import numba

        start = time.perf_counter()
        if self._kernel_compiled:
            nb_ = self.neighbours
            start_, nbr = ((nb_.start, nb_.nbr) if nb_.start is not None
                           else (np.zeros(state.n + 1, np.int64), np.zeros(0, np.int32)))
            sig = tuple(numba.typeof(a) for a in (
                state.x, self.box.length, start_, nbr, 1.0, 1.0, 1.0, 1.0, self._beg,
                self._end, self._act, self._W, self._F, self._DX, self._tbeg, self._gather))
            try:
                self._geometry_fn.compile(sig)
            except _numba_error() as exc:
                self._kernel_compiled = False
                self._fallback(f"kernel {type(self.kernel).__name__}",
                               f"numba cannot compile its scalar(q): {_first_line(exc)}")
                # Kernel values from numpy from now on: loops that read them, not compute them.
                self._geo_mod = codegen.load(
                    loops.geometry_source(self.kernel.dim, self._periodic(), "numba", True),
                    {"shape": _no_shape}, tag="geometry")
                self.phases = {name: self._build_phase(name, ph.terms, "numba")
                               for name, ph in self.phases.items()}
                self._grow(self._act.size)
        ctx = self.evaluation(state, t)
        np.divide(state.m, state.rho, out=self.fields["V"])
        P = self._pack(state)
        for phase in self.phases.values():
            k = 0
            while k < len(phase.sweeps):
                fn, idx = phase.sweeps[k]
                terms = [phase.terms[i] for i in idx]
                sig = tuple(numba.typeof(a) for a in self._args(state, P, terms, ctx))
                try:
                    if hasattr(fn, "compile"):
                        fn.compile(sig)
                except _numba_error() as exc:
                    self._split(phase, k, sig, exc)
                    P = self._pack(state)  # the accumulators may have been replaced
                    fn, idx = phase.sweeps[k]
                    if hasattr(fn, "compile"):  # the reduced loop
                        fn.compile(tuple(numba.typeof(a) for a in self._args(
                            state, P, [phase.terms[i] for i in idx], ctx)))
                k += 1
        return time.perf_counter() - start

    def _split(self, phase: Phase, k: int, sig: tuple[Any, ...], exc: BaseException) -> None:
        """Find the terms of sweep ``k`` numba cannot compile; run them (and the terms that
        require them) uncompiled after the others."""
        _, idx = phase.sweeps[k]
        failed: dict[int, str] = {}
        for pos, i in enumerate(idx):
            one = self._sweep_module(phase.name, [phase.terms[i]], "numba").sweep
            base = 11 + len(self._field_names)
            one_sig = (*sig[:base], *sig[base + 2 * pos: base + 2 * pos + 2])
            try:
                one.compile(one_sig)
            except _numba_error() as err:
                failed[i] = f"numba cannot compile it: {_first_line(err)}"
        if not failed:  # each compiles alone, the fused loop does not
            failed = {i: f"numba cannot compile the fused loop: {_first_line(exc)}"
                      for i in idx}
        changed = True
        while changed:
            changed = False
            for i in idx:
                if i in failed:
                    continue
                needs = _all_requirements(phase.terms[i])
                culprit = next((f for f in failed if phase.terms[f] in needs), None)
                if culprit is not None:
                    failed[i] = f"it requires {phase.terms[culprit].label}, which runs uncompiled"
                    changed = True
        good = [i for i in idx if i not in failed]
        bad = [i for i in idx if i in failed]
        new: list[tuple[Callable[..., Any], list[int]]] = []
        if good:
            mod = self._sweep_module(phase.name, [phase.terms[i] for i in good], "numba")
            new.append((mod.sweep, good))
        mod = self._sweep_module(phase.name, [phase.terms[i] for i in bad], "python")
        new.append((mod.sweep, bad))
        for i in bad:
            self._fallback(phase.terms[i].label, failed[i])
        phase.sweeps[k:k + 1] = new
        phase.plan = None
        phase.fallbacks.extend((phase.terms[i], failed[i]) for i in bad)
        # The new sweeps may gather where the old one did not (or the reverse).
        self._allocate_accs(self._n)

    # ---- evaluation ----------------------------------------------------------------------
    def _bind(self, phase: Phase, state: Particles, P: tuple[np.ndarray, ...],
              ctx: Evaluation) -> tuple[Any, ...]:
        """The phase's plan for these arrays (cached while none of them is replaced)."""
        # The plan holds what it was made for, so identity is a safe test (_pack returns the
        # same tuple while none of the arrays is replaced).
        plan = phase.plan
        if (plan is not None and plan[0][0] is P and plan[0][1] is self._act
                and plan[0][2] is self._DX and plan[0][3] is self._tk):
            return plan
        key = (P, self._act, self._DX, self._tk)
        calls = [(fn, self._args(state, P, [phase.terms[i] for i in idx], ctx))
                 for fn, idx in phase.sweeps]
        accs = [self._accs[t] for t in phase.terms if t in self._accs]
        dynamic = [(t, self._prm(t, ctx)) for t in phase.terms if callable(t.params)]
        hooks = [t.prepare for t in phase.terms if t.prepare is not None]
        phase.plan = (key, calls, accs, dynamic, hooks)
        return phase.plan

    def _run(self, name: str, ctx: Evaluation, P: tuple[np.ndarray, ...]) -> None:
        phase = self.phases.get(name)
        if phase is None:
            return
        state = ctx.particles
        np.divide(state.m, state.rho, out=self.fields["V"])
        _, calls, accs, dynamic, hooks = self._bind(phase, state, P, ctx)
        for prepare in hooks:
            prepare(ctx, self.fields)
        for acc in accs:
            acc.fill(0.0)
        for term, prm in dynamic:
            values = term.values(ctx)
            if len(values) != prm.size:
                raise ConfigurationError(
                    f"{term.label}: its params gave {len(values)} numbers, earlier {prm.size}")
            prm[:] = values
        for fn, args in calls:
            fn(*args)

    def evaluation(self, state: Particles, t: float) -> Evaluation:
        """A context for the hooks at ``state`` (positions as they are)."""
        ex = self.exchange
        mu = float(getattr(self.viscosity, "mu", 0.0)) if self.viscosity is not None else 0.0
        return Evaluation(state, self.kernel, self.h, t, self.body_force, self.eos, self.box,
                          self.boundaries, self.fields, lambda: self.pair_view(state),
                          None if ex is None else ex.maximum, mu=mu,
                          flow=self.flow_index(state))

    def written_fields(self, phase: str) -> list[str]:
        """The per-particle fields the terms of ``phase`` declare (and so write)."""
        ph = self.phases.get(phase)
        if ph is None:
            return []
        names = {name for t in ph.terms for name, spec in t.fields if _per_particle(spec)}
        return sorted(names)

    def rates(self, state: Particles, t: float) -> Rates:
        """One force evaluation at ``state``'s positions and velocities (module docstring)."""
        self.prepare(state)
        ex = self.exchange
        if ex is not None:  # a distributed run: other processes' particles as they are now
            ex.sync("start", state)
        self._update_neighbours(state)
        self._geometry(state)
        ctx = self.evaluation(state, t)
        for bc in self.boundaries:
            bc.update(ctx)
        for bc in self.boundaries:
            bc.set_velocity(ctx)
        if ex is not None:
            ex.sync("velocity", state)
        P = self._pack(state)
        f = self.fields
        f["drho"].fill(0.0)
        self._run("density", ctx, P)
        if ex is not None:
            ex.sync("density", state)
        state.p[:] = self.eos.pressure(state.rho)
        for bc in self.boundaries:
            bc.set_pressure(ctx)
        if ex is not None:
            ex.sync("pressure", state)
        self._run("gradient", ctx, P)
        if ex is not None:
            ex.sync("gradient", state)
        if "grad_v" in f:
            for bc in self.boundaries:
                bc.set_velocity_gradient(ctx, f["grad_v"])
            if ex is not None:
                ex.sync("velocity_gradient", state)
        f["a"].fill(0.0)
        self._run("force", ctx, P)  # ends with the body force; virtual rows zero
        if ex is not None:
            ex.sync("force", state)
        a = f["a"]
        drho = f["drho"].copy() if self.setup.integrated_density else None
        self._ctx = ctx
        self._ctx_x = state.x.copy()
        return Rates(a.copy(), drho)

    @property
    def latest_acceleration(self) -> np.ndarray:
        """The acceleration of the latest force evaluation, (N, d), m/s² (zeros before the
        first, and for particles added since; the model's own array, so read it, do not
        keep it)."""
        return self.fields["a"]

    @property
    def latest_drift_velocity(self) -> np.ndarray:
        """The velocity the positions moved with in the latest drift, (N, d), m/s (as
        :attr:`latest_acceleration`)."""
        return self.fields["u"]

    def drift_velocity(self, state: Particles, t: float) -> np.ndarray:
        """Velocity the positions move with: v + XSPH + shift for the fluid, prescribed for
        virtual particles, on the geometry of the latest evaluation."""
        if self._ctx is None or self._ctx.particles is not state:
            self.rates(state, t)
        ctx = self._ctx
        assert ctx is not None
        ex = self.exchange
        if ex is not None:  # the velocities after the kick
            ex.sync("drift_start", state)
        u = self.fields["u"]
        u[...] = state.v
        phase = self.phases["drift"]
        if any(term.pair is not None for term in phase.terms):
            for bc in self.boundaries:
                bc.set_velocity(ctx)
            if ex is not None:
                ex.sync("velocity", state)
        self._run("drift", ctx, self._pack(state))  # ends with virtual rows zero
        fixed = bool(getattr(self.shifting, "fixed_points", False))
        for bc in self.boundaries:
            if fixed and bc.carries_flow:
                continue  # a buffer stays where it is when no particle moves
            moving = bc.drift_velocity(state)
            if moving is not None and np.count_nonzero(moving[1]):
                u[moving[0]] = moving[1]
        if ex is not None:
            ex.sync("drift", state)
        return u.copy()

    # ---- restart --------------------------------------------------------------------------
    def state_dict(self) -> dict[str, np.ndarray]:
        """Neighbour list, and where the latest evaluation was (its positions and fields)."""
        out = {f"neighbours/{k}": v for k, v in self.neighbours.state_dict().items()}
        if self._ctx_x is not None:
            out["evaluation/x"] = self._ctx_x.copy()
            out["evaluation/t"] = np.array(self._ctx.t if self._ctx is not None else 0.0)
            for name, spec in self._field_specs.items():
                if _per_particle(spec):
                    out[f"fields/{name}"] = self.fields[name].copy()
        return out

    def load_state_dict(self, data: dict[str, np.ndarray], state: Particles) -> None:
        """Restore :meth:`state_dict` for ``state`` (same particle count)."""
        self.prepare(state)
        self._fluid_index = self._flow_index = None
        self._packed = None
        self.neighbours.load_state_dict({k[11:]: v for k, v in data.items()
                                         if k.startswith("neighbours/")})
        nb_ = self.neighbours
        if nb_.nbr is not None and self._act.size < nb_.nbr.size:
            self._grow(nb_.nbr.size)
        self._ctx = self._ctx_x = None
        for name in self._field_specs:
            key = f"fields/{name}"
            if key in data:
                self.fields[name][...] = data[key]
        if "evaluation/x" in data and nb_.start is not None:
            # Rebuild the latest evaluation's geometry and the boundaries' position-only
            # precomputation at the positions it had, without touching any field.
            x_now = state.x.copy()
            state.x[...] = data["evaluation/x"]
            self._geometry(state)
            ctx = self.evaluation(state, float(data["evaluation/t"]))
            for bc in self.boundaries:
                bc.update(ctx)
            self._ctx_x = state.x.copy()
            state.x[...] = x_now
            self._ctx = ctx

    @property
    def last_evaluation(self) -> Evaluation | None:
        """The context of the most recent force evaluation."""
        return self._ctx

    @property
    def backend_in_use(self) -> str:
        """``"numba"`` if every phase ran compiled, ``"python"`` if none did, else ``"mixed"``."""
        if self.backend == "python":
            return "python"
        return "numba" if not self.fallbacks else "mixed"


def _gathered(sweep: Any) -> bool:
    """Whether a generated sweep is a gather (its module says so)."""
    return bool(getattr(sweep, "py_func", sweep).__globals__["GATHER"])


def _no_shape(q: float) -> tuple[float, float]:  # pragma: no cover - never called
    return 0.0, 0.0


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return text[0] if text else type(exc).__name__


def _all_requirements(term: Term) -> set[Term]:
    out: set[Term] = set()
    stack = list(term.requires)
    while stack:
        t = stack.pop()
        if t not in out:
            out.add(t)
            stack.extend(t.requires)
    return out


__all__ = ["BACKENDS", "Model", "schedule"]
