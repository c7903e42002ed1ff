"""The fast-path evaluation: the same steps as :meth:`Simulation.accelerations`, compiled."""

from __future__ import annotations

import logging
import math
from typing import TYPE_CHECKING, Any

import attrs
import numba as nb
import numpy as np

from ..context import Evaluation
from ..density.builtin import ContinuityDensity
from ..integrators.base import Rates
from ..viscosity.builtin import MorrisViscosity, StrainRateViscosity
from . import loops, loops2d
from . import threads as threads_mod
from .kernels import kernel_id
from .threads import chunk_bounds

if TYPE_CHECKING:
    from ..simulation import Simulation

log = logging.getLogger(__name__)


def _tree_half_list(x: np.ndarray, box_lo: np.ndarray, box_len: np.ndarray, radius: float,
                    group: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """CSR half list (j > i) from scipy's k-d tree, for boxes too small for the cell list."""
    from ..neighbours import Box, NeighbourSearch

    search = NeighbourSearch(radius, 0.0, Box(box_lo.copy(), box_len.copy()), group)
    search.build(x)
    assert search.i is not None and search.j is not None
    start = np.zeros(x.shape[0] + 1, dtype=np.int64)
    np.cumsum(np.bincount(search.i, minlength=x.shape[0]), out=start[1:])
    return start, search.j.astype(np.int32)


@attrs.define
class CellListNeighbours:
    """Half neighbour list from a compiled cell list, reused while particles move < skin/2."""

    cutoff: float
    skin: float
    box_lo: np.ndarray
    box_len: np.ndarray
    #: see :class:`~pysph_lite.neighbours.NeighbourSearch` ``group`` (None: all pairs)
    group: np.ndarray | None = None
    builds: int = 0
    start: np.ndarray | None = None
    nbr: np.ndarray | None = None
    _x_ref: np.ndarray | None = None

    def reset(self) -> None:
        """Forget the list."""
        self._x_ref = None

    def state_dict(self) -> dict[str, np.ndarray]:
        """The list as arrays (CSR rows, reference positions, build count)."""
        out: dict[str, np.ndarray] = {"builds": np.array(self.builds, dtype=np.int64)}
        if self.start is not None and self.nbr is not None:
            # Kept after a reset too: the latest evaluation's kernel data come from it.
            out.update(start=self.start.copy(), nbr=self.nbr.copy())
        if self._x_ref is not None:
            out["x_ref"] = self._x_ref.copy()
        return out

    def load_state_dict(self, data: dict[str, np.ndarray]) -> None:
        """Restore what :meth:`state_dict` returned."""
        self.builds = int(data.get("builds", 0))
        self.start = self.nbr = None
        if "start" in data:
            self.start = np.array(data["start"], dtype=np.int64)
            self.nbr = np.array(data["nbr"], dtype=np.int32)
        self._x_ref = np.array(data["x_ref"], dtype=float) if "x_ref" in data else None

    def needs_rebuild(self, x: np.ndarray) -> bool:
        """True if no list exists or a particle moved more than skin/2 since the build."""
        if self._x_ref is None or self._x_ref.shape != x.shape:
            return True
        return loops.max_displacement2(x, self._x_ref) > (0.5 * self.skin) ** 2

    def build(self, x: np.ndarray) -> None:
        """Build the list for ``x`` (inside the periodic cell)."""
        radius = self.cutoff + self.skin
        periodic = self.box_len > 0
        lo = x.min(axis=0)
        hi = x.max(axis=0)
        ncell = np.empty(x.shape[1], dtype=np.int64)
        size = np.empty(x.shape[1])
        for k in range(x.shape[1]):
            if periodic[k]:
                ncell[k] = max(1, math.floor(self.box_len[k] / radius))
                size[k] = self.box_len[k] / ncell[k]
            else:
                ncell[k] = math.floor((hi[k] - lo[k]) / radius) + 1
                size[k] = radius
        if np.any(periodic & (ncell < 3)):
            # Too few cells across a period for the 27-cell stencil: use the k-d tree.
            self.start, self.nbr = _tree_half_list(x, self.box_lo, self.box_len, radius,
                                                   self.group)
        else:
            group = self.group if self.group is not None else np.full(x.shape[0], -1, np.int64)
            self.start, self.nbr = loops.half_list(
                x, lo, size, ncell, periodic, self.box_lo, self.box_len, radius, group)
        self._x_ref = x.copy()
        self.builds += 1


@attrs.define(eq=False)
class FastEvaluator:
    """Compiled right-hand side for a :class:`~pysph_lite.simulation.Simulation`.

    ``threads > 1`` runs the 2-D passes on that many threads (numba's
    threading layer); other dimensions run on one.
    """

    sim: Simulation
    threads: int = 1
    neighbours: CellListNeighbours = attrs.field(init=False)
    _W: np.ndarray = attrs.field(init=False, factory=lambda: np.empty(0))
    _F: np.ndarray = attrs.field(init=False, factory=lambda: np.empty(0))
    _G: np.ndarray = attrs.field(init=False, factory=lambda: np.empty((0, 0)))
    _act: np.ndarray = attrs.field(init=False, factory=lambda: np.empty(0, np.int32))
    _beg: np.ndarray = attrs.field(init=False, factory=lambda: np.empty(0, np.int64))
    _end: np.ndarray = attrs.field(init=False, factory=lambda: np.empty(0, np.int64))
    _bounds: np.ndarray = attrs.field(init=False, factory=lambda: np.zeros(2, np.int64))
    _ctx: Evaluation | None = attrs.field(default=None, init=False)
    _compiled: bool = attrs.field(default=False, init=False)
    _kid: int = attrs.field(default=-1, init=False)
    _loops: Any = attrs.field(default=None, init=False)
    _parallel: bool = attrs.field(default=False, init=False)
    _W0: float = attrs.field(default=0.0, init=False)
    #: 1/h, σ/h^d, σ/h^(d+1) and the squared support radius.
    _kernel_constants: tuple[float, float, float, float] = attrs.field(default=(0.0,) * 4,
                                                                       init=False)
    _no_tau: np.ndarray = attrs.field(init=False, factory=lambda: np.zeros((1, 1, 1)))
    _fluid: np.ndarray = attrs.field(init=False, factory=lambda: np.empty(0, np.intp))
    _screen_limits: tuple | None = attrs.field(default=None, init=False)
    _virtual: np.ndarray = attrs.field(init=False, factory=lambda: np.empty(0, np.intp))

    def __attrs_post_init__(self) -> None:
        sim = self.sim
        self.neighbours = CellListNeighbours(
            sim.kernel.radius(sim.h), sim.skin * sim.h, sim.box.lo.copy(), sim.box.length.copy(),
            sim._group)
        k = sim.kernel
        d = sim.particles.dim
        kid = kernel_id(type(k))
        self._compiled = kid is not None
        self._kid = -1 if kid is None else kid
        self._loops = loops2d if d == 2 else loops
        self._parallel = self.threads > 1 and d == 2
        if self._parallel:
            nb.set_num_threads(min(self.threads, nb.config.NUMBA_NUM_THREADS))
        self._W0 = float(k.W(0.0, sim.h))
        s_w = k.sigma / sim.h**k.dim
        self._kernel_constants = (1.0 / sim.h, s_w, s_w / sim.h, k.radius(sim.h) ** 2)
        self._no_tau = np.zeros((1, d, d))
        self._fluid = np.flatnonzero(sim.particles.fluid)
        self._virtual = np.flatnonzero(~sim.particles.fluid)
        if not self._compiled:
            log.info("kernel %s has no compiled shape: its values are computed by numpy",
                     type(k).__name__)

    def reset(self) -> None:
        """Forget the neighbour list."""
        self.neighbours.reset()

    def state_dict(self) -> dict[str, np.ndarray]:
        """The neighbour list, for a checkpoint."""
        return self.neighbours.state_dict()

    def load_state_dict(self, data: dict[str, np.ndarray]) -> None:
        """Restore the neighbour list and size the per-pair caches for it."""
        self.neighbours.load_state_dict(data)
        if self.neighbours.start is not None:
            self._allocate()

    def restore_evaluation(self, t: float) -> Evaluation:
        """Kernel caches and boundary precomputation at the current positions, no field changed.

        Used after a restart to rebuild what the latest evaluation left
        behind (XSPH reads its kernel values).
        """
        sim = self.sim
        self._kernel_values()
        ctx = Evaluation(sim.particles, None, sim.kernel, sim.h, t, sim.body_force, sim.eos,
                         sim.box, sim.boundaries, fast=True)
        for bc in sim.boundaries:
            bc.update(ctx)
        self._ctx = ctx
        return ctx

    def _update_neighbours(self) -> None:
        sim, nb_ = self.sim, self.neighbours
        if nb_.start is None or nb_.needs_rebuild(sim.particles.x):
            sim.wrap()
            nb_.build(sim.particles.x)
            self._allocate()

    def _allocate(self) -> None:
        """Per-pair caches sized for the current candidate list."""
        sim, nb_ = self.sim, self.neighbours
        assert nb_.nbr is not None and nb_.start is not None
        P = nb_.nbr.size
        self._W = np.empty(P)
        # F = (dW/dr)/r per pair is needed by the Morris term only.
        keep_F = isinstance(sim.viscosity, MorrisViscosity) or not self._compiled
        self._F = np.empty(P if keep_F else 1)
        self._G = np.empty((sim.particles.dim, P))
        self._act = np.empty(P, dtype=nb_.nbr.dtype)
        self._beg = np.empty(sim.particles.n, dtype=np.int64)
        self._end = np.empty(sim.particles.n, dtype=np.int64)
        threads = self.threads if self._parallel else 1
        self._bounds = chunk_bounds(nb_.start, threads)

    def _run(self, name: str, args: tuple, out: np.ndarray) -> None:
        """Run pass ``name`` adding into ``out`` (zeroed by the caller), serially or threaded."""
        if self._parallel:
            bufs = np.empty((self._bounds.size - 1, *out.shape))
            getattr(threads_mod, name)(self._bounds, *args, bufs)
            threads_mod.reduce_into(bufs, out)
        else:
            getattr(self._loops, name)(0, self.sim.particles.n, *args, out)

    def _kernel_values(self) -> np.ndarray:
        """Active pairs with W, F and ∇W; return Σ_b m_b W_ab (no self term)."""
        sim, nb_ = self.sim, self.neighbours
        p = sim.particles
        h = sim.h
        k = sim.kernel
        rho_sum = np.zeros(p.n)
        if self._compiled:
            keep_F = self._F.size == self._W.size
            inv_h, s_w, s_dw, rc2 = self._kernel_constants
            args = (p.x, nb_.start, nb_.nbr, nb_.box_len, inv_h, s_w, s_dw, rc2,
                    p.m, self._W, self._F, self._G, self._act, self._beg, self._end, keep_F)
            if self._parallel:
                bufs = np.empty((self._bounds.size - 1, p.n))
                threads_mod.geometry_density(self._kid, self._bounds, *args, bufs)
                threads_mod.reduce_into(bufs, rho_sum)
            else:
                self._loops.geometry_density(self._kid, 0, p.n, *args, rho_sum)
        else:
            # Kernel values by numpy on all candidates, then kept like the compiled pass.
            r = np.empty(nb_.nbr.size)
            loops.pair_distances(p.x, nb_.start, nb_.nbr, nb_.box_len, r)
            W, dWdr = k.evaluate(r, h)
            loops.geometry_numpy_kernel(p.x, nb_.start, nb_.nbr, nb_.box_len, r,
                                        np.ascontiguousarray(W), np.ascontiguousarray(dWdr),
                                        self._W, self._F, self._G, self._act, self._beg,
                                        self._end)
            loops.mass_sum_W(self._beg, self._end, self._act, p.m, self._W, rho_sum)
        return rho_sum

    def accelerations(self) -> Rates:
        """One force evaluation (same order as the numpy path)."""
        sim = self.sim
        p = sim.particles
        self._update_neighbours()
        ctx = Evaluation(p, None, sim.kernel, sim.h, sim.t, sim.body_force, sim.eos, sim.box,
                         sim.boundaries, fast=True)
        for bc in sim.boundaries:
            bc.update(ctx)
        for bc in sim.boundaries:
            bc.set_velocity(ctx)
        rho_sum = self._kernel_values()
        pair = (self._beg, self._end, self._act)
        drhodt = None
        if isinstance(sim.density, ContinuityDensity):
            drhodt = np.zeros(p.n)
            self._run("continuity", (*pair, self._G, p.v, p.m), drhodt)
            drhodt[self._virtual] = 0.0
        else:
            rho_sum += p.m * self._W0
            p.rho[self._fluid] = rho_sum[self._fluid]
        p.p[:] = sim.eos.pressure(p.rho)
        for bc in sim.boundaries:
            bc.set_pressure(ctx)
        visc = sim.viscosity
        d = p.dim
        tau = self._no_tau
        mode, mu2, eta2 = 0, 0.0, 0.0
        if isinstance(visc, StrainRateViscosity):
            G = np.zeros((p.n, d, d))
            self._run("velocity_gradient", (*pair, self._G, p.v, p.m / p.rho), G)
            for bc in sim.boundaries:
                bc.set_velocity_gradient(ctx, G)
            tau = np.empty_like(G)
            loops.viscous_stress(G, visc.mu, visc.trace_factor, p.rho, tau)
            mode = 1
        elif isinstance(visc, MorrisViscosity):
            mode, mu2, eta2 = 2, 2.0 * visc.mu, (visc.eta * sim.h) ** 2
        a = np.zeros((p.n, d))
        prho2 = p.p / (p.rho * p.rho)
        self._run("momentum", (*pair, self._F, self._G, p.v, p.m, p.rho, prho2, tau, mode, mu2,
                               eta2), a)
        a += sim.body_force  # the virtual particles' rows are zeroed next
        a[self._virtual] = 0.0
        self._ctx = ctx
        return Rates(a, drhodt)

    def xsph(self, u: np.ndarray) -> None:
        """Add the XSPH correction (eq. 20) to ``u`` (holding v), using the cached kernel values."""
        sim = self.sim
        p = sim.particles
        self._run("xsph", (self._beg, self._end, self._act, self._W, p.v,
                           sim.xsph * p.m / p.rho), u)

    def screen(self) -> bool:
        """True if the fluid is finite, in the density band and in bounds (one compiled pass)."""
        sim = self.sim
        p = sim.particles
        if self._screen_limits is None:
            d = p.dim
            lo = np.full(d, -np.inf)
            hi = np.full(d, np.inf)
            if sim.bounds is not None:
                open_axes = ~sim.box.periodic
                lo[open_axes] = sim.bounds[0][open_axes]
                hi[open_axes] = sim.bounds[1][open_axes]
            rho_lo, rho_hi = -np.inf, np.inf
            if sim.density_band is not None:
                rho_lo = sim.density_band[0] * sim.eos.rho0
                rho_hi = sim.density_band[1] * sim.eos.rho0
            self._screen_limits = (rho_lo, rho_hi, lo, hi)
        return bool(loops.screen(p.x, p.v, p.rho, p.p, self._fluid, *self._screen_limits))

    def max_speed2(self) -> float:
        """Largest |v|² over the fluid, m²/s²."""
        return float(loops.max_speed2(self.sim.particles.v, self._fluid))

    @property
    def last_evaluation(self) -> Evaluation | None:
        """Context of the latest evaluation (``pairs`` is None on the fast path)."""
        return self._ctx
