"""One run over many processes: :class:`DistributedSimulation`.

Every process builds the whole run (the same configuration gives the same
:class:`~pysph_lite.simulation.Simulation` everywhere) and keeps from it

* the *view* -- the whole Simulation, into which process 0 gathers the owned
  particles before every output (so the case's errors, profiles, tables,
  forces and snapshots are computed by the serial code, and the files are the
  serial run's), and whose boundaries define the walls; and
* the *local* Simulation -- the same components on this process's particles:
  those it owns (one box of the recursive bisection,
  :mod:`~pysph_lite.parallel.decomposition`) and copies of the others' within
  reach (:mod:`~pysph_lite.parallel.halo`), in the order of their global
  index. It runs the ordinary stepper, integrator and model.

The local model calls :meth:`DistributedSimulation.sync` at the points of an
evaluation after which a particle reads what another's phase wrote
(:mod:`pysph_lite.pipeline.model`): the halo's values are refreshed there with
exactly the fields written since -- positions and velocities at the start,
the density and the fields the density terms declare after the density phase,
the virtual particles' pressure and density after the walls set them, the
gradient terms' fields after the gradient phase, the walls' velocity
gradients after they are set, and the force terms' fields when the drift
phase reads neighbours. The halo's rows of the rates are zeroed, so copies
never move on their own. The time step (the maxima of sound speed, speed and
viscosity) and the divergence checks are global.

The halo is kept for as long as every particle has moved less than half its
skin ``halo_skin`` (default: the larger of the neighbour list's skin and
``h/2``); before a step that could take a particle past that, the particles
migrate to the processes whose boxes now hold them, the halo is rebuilt, and,
if the largest process holds more than ``1 + balance_tolerance`` times the
mean count, the bisection is recomputed first.

Walls are split like everything else: each process's copy of a wall owns the
wall's virtual particles that the process owns
(:meth:`~pysph_lite.boundaries.WallBoundary.restricted`), and the halo reaches
as far around them as the wall's hooks read
(:meth:`~pysph_lite.boundaries.WallBoundary.reach`). Rotating walls are
refused.
"""

from __future__ import annotations

import copy
import logging
import math
import time
from collections.abc import Callable, Sequence
from typing import Any

import attrs
import numpy as np

from ..boundaries.base import BoundaryCondition
from ..boundaries.walls import WallBoundary
from ..errors import ConfigurationError, SimulationDiverged
from ..neighbours import max_displacement2, max_displacement2_periodic
from ..particles import Particles
from ..simulation import Simulation
from .comm import World
from .decomposition import Bisection, bisect, bounding_box, imbalance, inside_any, wrapped
from .halo import HaloPlan

log = logging.getLogger(__name__)

#: Per-particle arrays that travel with a particle (besides the model's and integrator's).
PARTICLE_FIELDS = ("x", "v", "m", "rho", "p", "fluid")


def raw_particles(x: np.ndarray, v: np.ndarray, m: np.ndarray, rho: np.ndarray,
                  fluid: np.ndarray, p: np.ndarray) -> Particles:
    """A :class:`~pysph_lite.particles.Particles` of arrays already checked (a process's part
    of a checked set, which may hold no fluid particle)."""
    out = Particles.__new__(Particles)
    for name, arr in zip(PARTICLE_FIELDS, (x, v, m, rho, p, fluid), strict=True):
        setattr(out, name, np.ascontiguousarray(arr))
    return out


def _take(payload: dict[str, np.ndarray], rows: np.ndarray) -> dict[str, np.ndarray]:
    return {k: v[rows] for k, v in payload.items()}


def _concat(parts: Sequence[dict[str, np.ndarray]], template: dict[str, np.ndarray]
            ) -> dict[str, np.ndarray]:
    parts = [p for p in parts if p is not None]
    return {k: np.concatenate([p[k] for p in parts]) if parts else v[:0]
            for k, v in template.items()}


def mark_collective(exc: BaseException) -> BaseException:
    """Mark ``exc`` as raised by every process at the same point (no abort needed)."""
    exc.collective = True  # type: ignore[attr-defined]
    return exc


class CollectiveStop(OSError):
    """Raised on the processes whose part succeeded when another's failed to write a file:
    every process stops together (process 0's error says what happened)."""


@attrs.define(eq=False)
class DistributedStateCheck:
    """:class:`~pysph_lite.monitors.StateCheck` over all processes: the owned fluid is
    screened, the verdict shared, and a failure names the particles by global index."""

    owner: DistributedSimulation
    every: int
    band: tuple[float, float] | None
    bounds: np.ndarray | None

    def after_step(self, sim: Simulation, at_target: bool) -> None:
        if sim.step_count % self.every == 0 or at_target:
            self.check(sim)

    def check(self, sim: Simulation) -> None:
        from ..monitors import StateCheck

        serial = StateCheck(self.every, self.band, self.bounds)
        error: tuple[str, str, list[int]] | None = None
        try:
            serial.check(sim)
        except SimulationDiverged as exc:
            # Only owned particles count: the halo's copies are checked by their owners.
            mine = exc.indices[self.owner.owned[exc.indices]]
            if mine.size:
                error = (exc.quantity, exc.reason, self.owner.gid[mine].tolist())
        w = self.owner.world
        if not w.any(error is not None):
            return
        # The first quantity in the serial check's order that failed anywhere, with the
        # global indices of its particles on every process.
        order = ("x", "v", "rho", "p")
        found = [f for f in w.allgather(error) if f is not None]
        first = min(found, key=lambda f: order.index(f[0]) if f[0] in order else len(order))
        everyone = sorted({g for f in found if f[:2] == first[:2] for g in f[2]})
        raise mark_collective(SimulationDiverged(sim.step_count, sim.t, first[0],
                                                 np.array(everyone), reason=first[1]))


@attrs.define(eq=False)
class DistributedSimulation:
    """This process's part of a run split over ``world`` (see the module docstring).

    Reads like the whole :class:`~pysph_lite.simulation.Simulation` it was made from
    (attributes it does not define come from the view), so the driver runs it as it
    runs a serial one.
    """

    world: World
    view: Simulation
    halo_skin: float
    balance_tolerance: float = 0.05
    local: Simulation = attrs.field(init=False)
    gid: np.ndarray = attrs.field(init=False)
    owned: np.ndarray = attrs.field(init=False)
    owned_fluid: np.ndarray = attrs.field(init=False)
    plan: HaloPlan = attrs.field(init=False)
    tree: Bisection | None = attrs.field(init=False, default=None)
    #: Halo builds (with migration) and re-balancings so far, and the seconds they took.
    rebuilds: int = attrs.field(init=False, default=0)
    rebalances: int = attrs.field(init=False, default=0)
    rebuild_seconds: float = attrs.field(init=False, default=0.0)
    _own: np.ndarray = attrs.field(init=False)
    _halo_rows: np.ndarray = attrs.field(init=False)
    _x_ref: np.ndarray = attrs.field(init=False)
    _x_prev: np.ndarray = attrs.field(init=False)
    _group: np.ndarray | None = attrs.field(init=False, default=None)
    #: Owned particles' positions at the latest build the serial run would have made (None:
    #: the next evaluation makes one), and the neighbour-list resets seen so far.
    _wrap_ref: np.ndarray | None = attrs.field(init=False, default=None)
    _resets: int = attrs.field(init=False, default=0)
    _wrap_due: bool = attrs.field(init=False, default=False)
    _points: dict[str, tuple[list[str], bool]] = attrs.field(init=False, factory=dict)
    _reach: dict[int, float] = attrs.field(init=False, factory=dict)

    # ---- construction -------------------------------------------------------------------
    @classmethod
    def distribute(cls, world: World, sim: Simulation, *, halo_skin: float | None = None,
                   balance_tolerance: float = 0.05) -> DistributedSimulation:
        """Split ``sim`` (built identically on every process, at its start) over ``world``.
        Collective."""
        if sim.skin <= 0:
            raise ConfigurationError(
                "a distributed run needs a neighbour-list skin > 0 (Simulation.skin, in "
                f"units of h; got {sim.skin!r}): the halo is kept while particles move less "
                "than half of it")
        for k, bc in enumerate(sim.boundaries):
            if getattr(bc, "indices", None) is not None and not isinstance(bc, WallBoundary):
                raise ConfigurationError(
                    f"boundary {k} ({type(bc).__name__}) owns particles but is not a "
                    "WallBoundary: it cannot be split between the processes of a "
                    "distributed run; run it serially")
            if isinstance(bc, WallBoundary) and bc.rotating:
                bc.restricted(np.zeros(0, np.intp), np.zeros(0, np.intp), sim.particles)
        skin = max(sim.skin, 0.5) * sim.h if halo_skin is None else float(halo_skin)
        out = cls(world, sim, skin, balance_tolerance)
        out._start()
        return out

    def _start(self) -> None:
        sim = self.view
        self._group = sim._pair_groups()
        support = sim.kernel.radius(sim.h)
        self._reach = {k: bc.reach(support) for k, bc in enumerate(sim.boundaries)
                       if isinstance(bc, WallBoundary)}
        n, P, r = sim.particles.n, self.world.size, self.world.rank
        block = np.arange(r * n // P, (r + 1) * n // P)
        p = sim.particles
        payload = {"gid": block.astype(np.int64),
                   **{k: getattr(p, k)[block].copy() for k in PARTICLE_FIELDS}}
        layout = self._layout(payload, rebalance=True)
        parts = self._arrays(layout)
        gid, owned = parts["gid"], parts["owned"]
        local_p = raw_particles(*(parts[k] for k in ("x", "v", "m", "rho", "fluid", "p")))
        self.gid, self.owned = gid, owned
        bcs = self._local_boundaries(local_p)
        local = attrs.evolve(sim, particles=local_p, boundaries=bcs,
                             integrator=copy.deepcopy(sim.integrator))
        self.local = local
        self._install(parts, layout["plan"], fresh=False)
        self._plan_points()
        local.model.exchange = self
        local.monitor = DistributedStateCheck(self, sim.check_every, sim.density_band,
                                              sim.bounds)

    def _plan_points(self) -> None:
        """Which fields each synchronisation point refreshes (the same on every process)."""
        model = self.local.model
        integrated = model.setup.integrated_density
        hooks = [bc for bc in self.view.boundaries if getattr(bc, "indices", None) is not None]

        def overrides(name: str) -> bool:
            base = getattr(BoundaryCondition, name)
            return any(getattr(type(bc), name) is not base for bc in hooks)

        start = ["x", "v"] + (["rho"] if integrated else [])
        drift = model.phases.get("drift")
        drift_reads = drift is not None and any(t.pair is not None for t in drift.terms)
        density = ([] if integrated else ["rho"]) + model.written_fields("density")
        self._points = {
            "start": (start, False),
            "velocity": (["v"] if overrides("set_velocity") else [], True),
            "density": (density, False),
            "pressure": (["p", "rho"] if overrides("set_pressure") else [], True),
            "gradient": (model.written_fields("gradient"), False),
            "velocity_gradient": (["grad_v"] if overrides("set_velocity_gradient") else [],
                                  True),
            "force": (model.written_fields("force") if drift_reads else [], False),
            "drift_start": (start[1:], False),
            "drift": ([], False),
        }

    # ---- the layout: migration and halo ---------------------------------------------------
    def _payload(self, rows: np.ndarray) -> dict[str, np.ndarray]:
        """Everything that travels with the particles at local ``rows``."""
        local = self.local
        p, model = local.particles, local.model
        out = {"gid": self.gid[rows], **{k: getattr(p, k)[rows] for k in PARTICLE_FIELDS}}
        if model._ctx_x is not None:
            out["xe"] = model._ctx_x[rows]
        if self._wrap_ref is not None:  # rows are the owned ones, in order
            out["wr"] = self._wrap_ref
        for name in model.written_fields("density") + model.written_fields("gradient") \
                + model.written_fields("force") + model.written_fields("drift"):
            out[f"f/{name}"] = model.fields[name][rows]
        for key, arr in local.integrator.state_dict().items():
            arr = np.asarray(arr)
            if arr.ndim >= 1 and arr.shape[0] == p.n:
                out[f"i/{key}"] = arr[rows]
        return out

    def _layout(self, owned: dict[str, np.ndarray], rebalance: bool) -> dict[str, Any]:
        """Migrate the owned ``payload`` to the processes whose boxes hold it (re-balancing
        first when asked or when needed) and gather the halo. Collective."""
        w, box = self.world, self.view.box
        for attempt in range(2):
            xw = wrapped(owned["x"], box)
            if rebalance or self.tree is None:
                self.tree = bisect(w, xw)
                self.rebalances += 1
            dest = self.tree.owner(xw)
            parts = [_take(owned, np.flatnonzero(dest == q)) for q in range(w.size)]
            moved = _concat(w.alltoall(parts), owned)
            counts = np.array(w.allgather(moved["gid"].size), dtype=float)
            if attempt == 1 or imbalance(counts) <= 1.0 + self.balance_tolerance \
                    or rebalance:
                owned = moved
                break
            owned, rebalance = moved, True
        order = np.argsort(owned["gid"], kind="stable")
        owned = _take(owned, order)
        xw = wrapped(owned["x"], box)
        boxes = self._need_boxes(xw, owned)
        everyone = w.allgather(boxes)
        send_rows: dict[int, np.ndarray] = {}
        out: list[Any] = []
        for q in range(w.size):
            if q == w.rank or not everyone[q]:
                out.append(None)
                continue
            rows = np.flatnonzero(inside_any(xw, everyone[q], box))
            send_rows[q] = rows
            out.append(_take(owned, rows) if rows.size else None)
        got = w.alltoall(out)
        n_own = owned["gid"].size
        pieces = [owned]
        offsets = {}
        k = n_own
        for q in range(w.size):
            if got[q] is not None and got[q]["gid"].size:
                offsets[q] = (k, got[q]["gid"].size)
                k += got[q]["gid"].size
                pieces.append(got[q])
        merged = _concat(pieces, owned)
        order = np.argsort(merged["gid"], kind="stable")
        inv = np.empty_like(order)
        inv[order] = np.arange(order.size)
        merged = _take(merged, order)
        own_mask = np.zeros(order.size, dtype=bool)
        own_mask[inv[:n_own]] = True
        send = {q: inv[r] for q, r in send_rows.items() if r.size}
        recv = {q: inv[a:a + m] for q, (a, m) in offsets.items()}
        merged["owned"] = own_mask
        plan = HaloPlan.build(w, send, recv, merged["fluid"].astype(bool))
        return {"arrays": merged, "plan": plan}

    def _arrays(self, layout: dict[str, Any]) -> dict[str, np.ndarray]:
        return layout["arrays"]

    def _need_boxes(self, xw: np.ndarray, owned: dict[str, np.ndarray]
                    ) -> list[tuple[np.ndarray, np.ndarray]]:
        """Where this process needs copies of others' particles: around its owned particles
        by the kernel's support plus the halo skin, and around the virtual particles of each
        wall by the wall's reach plus the skin."""
        sim = self.view
        support = sim.kernel.radius(sim.h)
        boxes = []
        bb = bounding_box(xw, support + self.halo_skin)
        if bb is not None:
            boxes.append(bb)
        for k, reach in self._reach.items():
            if reach <= support:
                continue
            members = np.isin(owned["gid"], sim.boundaries[k].indices)
            bb = bounding_box(xw[members], reach + self.halo_skin)
            if bb is not None:
                boxes.append(bb)
        return boxes

    def _local_boundaries(self, particles: Particles) -> tuple[BoundaryCondition, ...]:
        """Each boundary for this process: walls cut to the virtual particles it owns (those
        with none here are left out); boundaries that own no particles as they are."""
        out: list[BoundaryCondition] = []
        for bc in self.view.boundaries:
            idx = getattr(bc, "indices", None)
            if idx is None:
                out.append(bc)
                continue
            if self.gid.size == 0:
                continue
            pos = np.searchsorted(self.gid, idx)
            pos = np.minimum(pos, self.gid.size - 1)
            here = (self.gid[pos] == idx) & self.owned[pos]
            members = np.flatnonzero(here)
            if members.size:
                out.append(bc.restricted(members, pos[members].astype(np.intp), particles))
        return tuple(out)

    def _install(self, parts: dict[str, np.ndarray], plan: HaloPlan, fresh: bool = True
                 ) -> None:
        """Make ``parts`` (the merged, ordered arrays) this process's particles."""
        local = self.local
        model = local.model
        self.gid = np.asarray(parts["gid"], dtype=np.int64)
        self.owned = np.asarray(parts["owned"], dtype=bool)
        if fresh:
            p = raw_particles(*(parts[k] for k in ("x", "v", "m", "rho", "fluid", "p")))
            local.particles = p
            bcs = self._local_boundaries(p)
            local.boundaries = bcs
            model.boundaries = bcs
        p = local.particles
        model.prepare(p, force=True)
        model._ctx = None
        model._ctx_x = np.array(parts["xe"]) if "xe" in parts else None
        model._packed = None
        for key, arr in parts.items():
            if key.startswith("f/") and key[2:] in model.fields:
                model.fields[key[2:]][...] = arr
        nb_ = model.neighbours
        nb_.reset()
        nb_.group = None if self._group is None else self._group[self.gid]
        nb_.halo = ~self.owned
        integ = {k[2:]: v for k, v in parts.items() if k.startswith("i/")}
        if integ:
            state = {k: v for k, v in local.integrator.state_dict().items()
                     if not (np.ndim(v) >= 1 and k in integ)}
            local.integrator.load_state_dict({**state, **integ})
        self.plan = plan
        self._own = np.flatnonzero(self.owned)
        self._halo_rows = np.flatnonzero(~self.owned)
        self.owned_fluid = np.flatnonzero(self.owned & p.fluid)
        self._x_ref = p.x[self._own].copy()
        self._x_prev = self._x_ref.copy()
        self._wrap_ref = np.array(parts["wr"][self.owned]) if "wr" in parts else None
        self._resets = nb_.resets
        if fresh and model._ctx_x is not None:
            self._restore_evaluation(model._ctx_x)

    def _restore_evaluation(self, xe: np.ndarray) -> None:
        """The geometry and the boundaries' precomputation of the latest evaluation (at the
        positions ``xe``), as a serial run has them when its integrator next asks for the
        drift velocity without a new evaluation."""
        local = self.local
        model, p = local.model, local.particles
        x_now = p.x.copy()
        p.x[...] = xe
        nb_ = model.neighbours
        nb_.build(p.x)
        if model._act.size < nb_.nbr.size:
            model._grow(nb_.nbr.size)
        model._geometry(p)
        ctx = model.evaluation(p, local.t)
        for bc in model.boundaries:
            bc.update(ctx)
        model._ctx_x = p.x.copy()
        p.x[...] = x_now
        model._ctx = ctx

    def rebuild(self, rebalance: bool = False) -> None:
        """Migrate, re-balance if needed and rebuild the halo now. Collective."""
        start = time.perf_counter()
        layout = self._layout(self._payload(self._own), rebalance)
        self._install(layout["arrays"], layout["plan"])
        self.rebuilds += 1
        self.rebuild_seconds += time.perf_counter() - start

    # ---- hooks called by the local model and stepper --------------------------------------
    def _array(self, state: Particles, name: str) -> np.ndarray:
        if name in PARTICLE_FIELDS:
            return getattr(state, name)
        return self.local.model.fields[name]

    def sync(self, point: str, state: Particles) -> None:
        """Refresh the halo's copies of what was written up to ``point`` of an evaluation
        (:mod:`pysph_lite.pipeline.model`). Collective."""
        names, virtual = self._points[point]
        if point == "start":
            self._check_motion(state)
        if names:
            self.plan.refresh([self._array(state, n) for n in names], virtual=virtual)
        if point == "force":
            f = self.local.model.fields
            f["a"][self._halo_rows] = 0.0
            f["drho"][self._halo_rows] = 0.0
        elif point == "drift":
            self.local.model.fields["u"][self._halo_rows] = 0.0

    def _check_motion(self, state: Particles) -> None:
        """At the start of an evaluation: how far the owned particles moved since the halo
        was built (it must be less than half the halo skin, which the checks before every
        step ensure unless a step moves a particle that far: then the run is diverging and
        stops as diverged), and since the serial run's latest neighbour-list build (whether
        it would wrap the positions now). One reduction."""
        x = state.x[self._own]
        L = self.view.box.length
        # Squared distances, compared as the serial list compares them (same decision).
        halo = max_displacement2_periodic(x, self._x_ref, L) if x.size else 0.0
        wrap = (max_displacement2(x, self._wrap_ref)
                if x.size and self._wrap_ref is not None else 0.0)
        far, wrap = self.world.maxima([halo, wrap])
        self._wrap_due = bool(wrap > (0.5 * self.local.model.neighbours.skin) ** 2)
        if far > (0.5 * self.halo_skin) ** 2:
            d2 = np.sum((x - self._x_ref) ** 2, axis=1) if x.size else np.zeros(0)
            mine = self.gid[self._own][d2 > (0.5 * self.halo_skin) ** 2].tolist()
            every = sorted(g for part in self.world.allgather(mine) for g in part)
            raise mark_collective(SimulationDiverged(
                self.local.step_count, self.local.t, "x", every,
                reason=f"moved more than {0.5 * self.halo_skin:.4g} m (half the halo skin) "
                       "within one step"))

    def update_neighbours(self, state: Particles) -> bool:
        """Whether the local neighbour list must be rebuilt now; wraps the positions into the
        periodic cell exactly when the serial run would (after a reset of the list, or once a
        particle has moved half the skin since its latest build), so that every position
        takes the same values as in the serial run. Collective."""
        model = self.local.model
        nb_ = model.neighbours
        reset = nb_.resets != self._resets or self._wrap_ref is None or self._wrap_due
        if reset:
            for bc in model.boundaries:
                bc.wrap(state)
            self._wrap_ref = state.x[self._own].copy()
            nb_.reset()
            self._resets = nb_.resets
            return True
        return nb_.needs_rebuild(state.x)

    def maximum(self, value: float) -> float:
        """The largest ``value`` over every process. Collective."""
        return float(self.world.maxima([value])[0])

    def maxima(self, *values: float) -> tuple[float, ...]:
        """The largest of each of ``values`` over every process. Collective."""
        return tuple(float(v) for v in self.world.maxima(values))

    def before_step(self, sim: Simulation) -> None:
        """Rebuild the halo (and migrate) if the coming step could take a particle past half
        the halo skin; called by the stepper before every step. Collective."""
        x = sim.particles.x[self._own]
        L = self.view.box.length
        moved = max_displacement2_periodic(x, self._x_ref, L) if x.size else 0.0
        last = max_displacement2_periodic(x, self._x_prev, L) if x.size else 0.0
        self._x_prev = x
        far, step = self.world.maxima([math.sqrt(moved), math.sqrt(last)])
        if far + 2.0 * step >= 0.5 * self.halo_skin:
            self.rebuild()

    # ---- what the driver sees -----------------------------------------------------------
    @property
    def t(self) -> float:
        """Simulated time, s."""
        return self.local.t

    @property
    def step_count(self) -> int:
        """Steps taken."""
        return self.local.step_count

    @property
    def last_dt(self) -> float:
        """The latest step's dt, s."""
        return self.local.last_dt

    @property
    def particles(self) -> Particles:
        """All particles as gathered at the latest output (on process 0; see :meth:`collect`)."""
        return self.view.particles

    @property
    def neighbour_builds(self) -> int:
        """Neighbour-list builds of process 0's part."""
        return self.local.neighbour_builds

    @property
    def backend_in_use(self) -> str:
        """How the local model runs (see :attr:`Simulation.backend_in_use`)."""
        return self.local.backend_in_use

    @property
    def fallbacks(self) -> list[str]:
        """Components that run uncompiled."""
        return self.local.fallbacks

    @property
    def is_root(self) -> bool:
        """Whether this is process 0 (which writes the files)."""
        return self.world.root

    def __getattr__(self, name: str) -> Any:
        if name.startswith("__") or name in ("view", "local", "world"):
            raise AttributeError(name)
        return getattr(self.view, name)

    def counts(self) -> dict[str, Any]:
        """Particles per process (owned, halo), for the summary and the benchmarks."""
        mine = [int(self._own.size), int(self._halo_rows.size)]
        everyone = self.world.allgather(mine)
        return {"ranks": self.world.size, "owned": [e[0] for e in everyone],
                "halo": [e[1] for e in everyone], "rebuilds": self.rebuilds,
                "rebalances": self.rebalances}

    def collect(self) -> None:
        """Gather the owned particles into the view on process 0 (and the clock on all).
        Collective."""
        own = self._own
        p, model = self.local.particles, self.local.model
        part = {"gid": self.gid[own], "x": p.x[own], "v": p.v[own], "rho": p.rho[own],
                "p": p.p[own]}
        if model._ctx_x is not None:
            part["xe"] = model._ctx_x[own]
        builds = self.world.maxima([self.local.neighbour_builds])[0]
        parts = self.world.gather(part)
        view = self.view
        view.stepper.t = self.local.t
        view.stepper.step_count = self.local.step_count
        view.stepper.last_dt = self.local.last_dt
        view.model.neighbours.builds = int(builds)
        if parts is None:
            return
        vp = view.particles
        xe = None
        for part in parts:
            g = part["gid"]
            for name in ("x", "v", "rho", "p"):
                getattr(vp, name)[g] = part[name]
            if "xe" in part:
                if xe is None:
                    xe = vp.x.copy()
                xe[g] = part["xe"]
        # Walls with a surface quadrature: their pose at the latest evaluation, as a serial
        # run's update() leaves it (forces.csv).
        for bc in view.boundaries:
            if isinstance(bc, WallBoundary) and bc.quadrature is not None and xe is not None:
                bc.follow(_Positions(xe))

    def barrier(self) -> None:
        """Wait for every process."""
        self.world.barrier()

    # ---- running ----------------------------------------------------------------------
    def run(self, t_end: float, *, output_times: Sequence[float] = (),
            observers: Sequence[Callable[[Simulation], Any]] = (), progress: bool = False,
            step_observers: Sequence[Callable[[Any], Any]] = ()) -> None:
        """:meth:`Simulation.run <pysph_lite.simulation.Simulation.run>` over all processes.

        At each output time the particles are gathered and process 0 calls the
        ``observers`` with the whole view. Step observers are called on every process with
        this object, except that snapshot writers' act on process 0 after a gather, and a
        Ctrl-C (:class:`~pysph_lite.interrupt.StepInterrupt`) stops every process after the
        same step. An error on one process only ends the job (MPI abort); divergence and
        interrupts stop every process together.
        """
        from ..interrupt import StepInterrupt, StepStop
        from ..io import SnapshotWriter

        world = self.world
        view = self.view

        def outputs(local: Simulation) -> None:
            self.collect()
            error: BaseException | None = None
            if world.root:
                try:
                    for obs in observers:
                        obs(view)
                except Exception as exc:
                    error = exc
            self._agree(error)

        stops = [o for o in step_observers if isinstance(o, StepInterrupt)]
        others = [o for o in step_observers if not isinstance(o, StepInterrupt)]

        def after_step(local: Simulation) -> None:
            if stops and world.any(any(s.requested for s in stops)):
                raise mark_collective(StepStop())
            for obs in others:
                owner = getattr(obs, "__self__", None)
                if isinstance(owner, SnapshotWriter):
                    if owner.every is not None and local.step_count % owner.every == 0:
                        self.collect()
                        error = None
                        if world.root:
                            try:
                                obs(view)
                            except Exception as exc:
                                error = exc
                        self._agree(error)
                else:
                    obs(self)

        try:
            self.local.run(t_end, output_times=output_times, observers=[outputs],
                           progress=progress and world.root, step_observers=[after_step])
        except SimulationDiverged as exc:
            if not getattr(exc, "collective", False):
                self._abort(exc)
            self.collect()
            raise
        except BaseException as exc:
            if getattr(exc, "collective", False):
                raise
            self._abort(exc)
            raise

    def _agree(self, error: BaseException | None) -> None:
        """After work that one process did alone: stop every process if it failed."""
        if self.world.any(error is not None):
            if error is not None:
                raise mark_collective(error)
            raise mark_collective(CollectiveStop(
                "process 0 could not write the run's files; every process stops"))

    def _abort(self, exc: BaseException) -> None:  # pragma: no cover - ends the job
        """An error on this process alone: say so, and end every process of the job."""
        from .. import parallel

        parallel.report(f"process {self.world.rank} of {self.world.size}: "
                        f"{type(exc).__name__}: {exc}")
        self.world.abort(1)

    # ---- checkpoints --------------------------------------------------------------------
    def state_dict(self) -> dict[str, np.ndarray]:
        """This process's part: the local Simulation's state, its particles' global indices,
        the halo plan and the bisection."""
        out = self.local.state_dict()
        out["parallel/ranks"] = np.array(self.world.size, dtype=np.int64)
        out["parallel/rank"] = np.array(self.world.rank, dtype=np.int64)
        out["parallel/gid"] = self.gid.copy()
        out["parallel/owned"] = self.owned.copy()
        out["parallel/x_ref"] = self._x_ref.copy()
        out["parallel/x_prev"] = self._x_prev.copy()
        if self._wrap_ref is not None:
            out["parallel/wrap_ref"] = self._wrap_ref.copy()
        out["parallel/rebuilds"] = np.array([self.rebuilds, self.rebalances], dtype=np.int64)
        for k, v in self.plan.state_dict().items():
            out[f"parallel/plan/{k}"] = v
        if self.tree is not None:
            for k, v in self.tree.state_dict().items():
                out[f"parallel/tree/{k}"] = v
        return out

    def load_state_dict(self, data: dict[str, np.ndarray]) -> None:
        """Restore :meth:`state_dict` of this process (same number of processes)."""
        try:
            ranks, rank = int(data["parallel/ranks"]), int(data["parallel/rank"])
        except KeyError:
            raise ConfigurationError(
                "the saved state is not a part of a distributed run (it was written by a "
                "serial run): resume it without mpiexec") from None
        if ranks != self.world.size or rank != self.world.rank:
            raise ConfigurationError(
                f"the saved state is process {rank}'s part of a run over {ranks} processes; "
                f"this is process {self.world.rank} of {self.world.size}: resume it with "
                f"mpiexec -n {ranks}")
        parts = {k: np.asarray(data[f"particles/{k}"]) for k in PARTICLE_FIELDS}
        parts["fluid"] = parts["fluid"].astype(bool)
        parts["gid"] = np.asarray(data["parallel/gid"])
        parts["owned"] = np.asarray(data["parallel/owned"])
        plan = HaloPlan.from_state(self.world, {k[14:]: v for k, v in data.items()
                                                if k.startswith("parallel/plan/")},
                                   parts["fluid"])
        self._install(parts, plan)
        tree = {k[14:]: v for k, v in data.items() if k.startswith("parallel/tree/")}
        self.tree = Bisection.from_state(tree) if tree else None
        self.local.load_state_dict({k: v for k, v in data.items()
                                    if not k.startswith("parallel/")})
        self._x_ref = np.array(data["parallel/x_ref"])
        self._x_prev = np.array(data["parallel/x_prev"])
        self._wrap_ref = (np.array(data["parallel/wrap_ref"]) if "parallel/wrap_ref" in data
                          else None)
        self._resets = self.local.model.neighbours.resets
        self.rebuilds, self.rebalances = (int(v) for v in data["parallel/rebuilds"])

    def stability_limits(self) -> dict[str, float]:
        """The time-step limits over all processes (s). Collective."""
        return self.local.stability_limits()


@attrs.define
class _Positions:
    x: np.ndarray


__all__ = ["CollectiveStop", "DistributedSimulation", "DistributedStateCheck",
           "mark_collective", "raw_particles"]
