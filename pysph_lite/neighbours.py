"""O(N) neighbour search: a compiled cell list with Verlet-list reuse.

:class:`CellList` bins particles into cells at least the candidate radius
wide and pairs each particle with the later-indexed particles of its own and
the adjacent cells (``3^d`` of them, fewer across a short periodic axis),
giving a *half list* in CSR form: the partners ``j > i`` of particle ``i``
are ``nbr[start[i]:start[i + 1]]``, ascending. Candidates lie within
``cutoff + skin``; the list is kept until a particle has moved more than
``skin / 2`` since the build (then no pair can have come into the cutoff
from outside the candidate radius), so for the slow flows this package
targets it is rebuilt rarely.

:class:`CrossSearch` pairs two point sets (wall points with fluid
particles) through the same cells: each query point meets the sources of its
own and the adjacent cells.
"""
from __future__ import annotations

import attrs
import numba as nb
import numpy as np

from .validators import non_negative, positive


def _intp(a: np.ndarray | None) -> np.ndarray | None:
    return None if a is None else np.ascontiguousarray(a, dtype=np.intp)


@attrs.define
class Box:
    """Periodic axes of the domain: ``length[a] > 0`` makes axis ``a`` periodic on
    ``[lo[a], lo[a] + length[a])``; ``length[a] == 0`` means not periodic."""

    lo: np.ndarray
    length: np.ndarray

    @classmethod
    def open(cls, dim: int) -> Box:
        """No periodic axis."""
        return cls(np.zeros(dim), np.zeros(dim))

    @property
    def periodic(self) -> np.ndarray:
        """Boolean mask of periodic axes."""
        return self.length > 0

    def wrap(self, x: np.ndarray) -> None:
        """Map positions into the periodic cell, in place."""
        for a in np.flatnonzero(self.periodic):
            x[:, a] = self.lo[a] + np.mod(x[:, a] - self.lo[a], self.length[a])
            # np.mod can return exactly length for tiny negative inputs
            x[x[:, a] >= self.lo[a] + self.length[a], a] = self.lo[a]

    def minimum_image(self, dx: np.ndarray) -> None:
        """Replace separations by their nearest periodic image, in place."""
        for a in np.flatnonzero(self.periodic):
            L = self.length[a]
            dx[:, a] -= L * np.round(dx[:, a] / L)


_jit = nb.njit(cache=True, nogil=True)


@_jit
def _cell_coords(x, lo, size, ncell, periodic, box_lo, box_len, coords):
    n, d = x.shape
    for i in range(n):
        for k in range(d):
            if periodic[k]:
                t = (x[i, k] - box_lo[k]) / box_len[k]
                t -= np.floor(t)
                c = int(t * ncell[k])
            else:
                c = int((x[i, k] - lo[k]) / size[k])
                c = max(c, 0)
            coords[i, k] = min(c, ncell[k] - 1)


@_jit
def _separation2(x, i, j, box_len):
    # Nearest periodic image by comparison: listed pairs are closer than half a period.
    r2 = 0.0
    for k in range(x.shape[1]):
        s = x[i, k] - x[j, k]
        L = box_len[k]
        if L > 0.0:
            if s > 0.5 * L:
                s -= L
            elif s < -0.5 * L:
                s += L
        r2 += s * s
    return r2


@_jit
def half_list(x, lo, size, ncell, periodic, box_lo, box_len, radius, group, halo):
    """CSR half list ``(start (N+1,), nbr)`` of pairs ``j > i`` with ``|x_i - x_j| < radius``.

    Pairs of two particles with the same ``group`` number >= 0 are left out, and
    so are pairs of two particles marked in ``halo`` (one flag per particle, or an
    empty array: none marked; a distributed run's copies of other processes'
    particles, whose sums nobody reads).
    Each row is sorted. Across a periodic axis of fewer than three cells every
    neighbouring cell is visited once.
    """
    n, d = x.shape
    skip_halo = halo.shape[0] > 0
    coords, stride, count, order = _bin(x, lo, size, ncell, periodic, box_lo, box_len)
    r2max = radius * radius
    near = np.empty((d, 3), dtype=np.int64)  # distinct neighbouring cell coordinates per axis
    nnear = np.empty(d, dtype=np.int64)
    idx = np.empty(d, dtype=np.int64)
    deg = np.zeros(n, dtype=np.int64)
    start = np.zeros(n + 1, dtype=np.int64)
    nbr = np.empty(0, dtype=np.int32)
    pos = np.empty(0, dtype=np.int64)
    for sweep in range(2):  # count the partners, then fill
        if sweep == 1:
            for i in range(n):
                start[i + 1] = start[i] + deg[i]
            nbr = np.empty(start[n], dtype=np.int32)
            pos = start[:-1].copy()
        for i in range(n):
            _near_cells(coords, i, ncell, periodic, near, nnear, idx)
            while True:
                cell = _cell_at(near, idx, stride)
                for q in range(count[cell], count[cell + 1]):
                    j = order[q]
                    if j <= i or (group[i] >= 0 and group[i] == group[j]):
                        continue
                    if skip_halo and halo[i] and halo[j]:
                        continue
                    if _separation2(x, i, j, box_len) < r2max:
                        if sweep == 0:
                            deg[i] += 1
                        else:
                            nbr[pos[i]] = j
                            pos[i] += 1
                if not _next_cell(idx, nnear):
                    break
    _sort_rows(start, nbr)
    return start, nbr


@_jit
def cross_list(q, s, lo, size, ncell, periodic, box_lo, box_len, radius):
    """Pairs ``(a, b)`` of query ``q[a]`` and source ``s[b]`` with ``|q[a] - s[b]| < radius``
    (nearest periodic image), sorted by ``a`` then ``b``; one grid (``lo``, ``size``,
    ``ncell``) holds both sets."""
    nq, d = q.shape
    _, stride, count, order = _bin(s, lo, size, ncell, periodic, box_lo, box_len)
    q_coords = np.empty((nq, d), dtype=np.int64)
    _cell_coords(q, lo, size, ncell, periodic, box_lo, box_len, q_coords)
    r2max = radius * radius
    near = np.empty((d, 3), dtype=np.int64)
    nnear = np.empty(d, dtype=np.int64)
    idx = np.empty(d, dtype=np.int64)
    start = np.zeros(nq + 1, dtype=np.int64)
    src = np.empty(0, dtype=np.int64)
    for sweep in range(2):  # count the partners, then fill
        if sweep == 1:
            src = np.empty(start[nq], dtype=np.int64)
        for a in range(nq):
            _near_cells(q_coords, a, ncell, periodic, near, nnear, idx)
            m = start[a]
            while True:
                cell = _cell_at(near, idx, stride)
                for t in range(count[cell], count[cell + 1]):
                    b = order[t]
                    if _image_distance2(q, a, s, b, box_len) < r2max:
                        if sweep == 1:
                            src[m] = b
                        m += 1
                if not _next_cell(idx, nnear):
                    break
            if sweep == 0:
                start[a + 1] = m
    _sort_rows(start, src)
    qry = np.empty(start[nq], dtype=np.int64)
    for a in range(nq):
        qry[start[a]:start[a + 1]] = a
    return qry, src


@_jit
def _bin(x, lo, size, ncell, periodic, box_lo, box_len):
    """Cell coordinates of ``x``, the cells' strides, and the points by cell: those of cell
    ``c`` are ``order[count[c]:count[c + 1]]``, ascending."""
    n, d = x.shape
    coords = np.empty((n, d), dtype=np.int64)
    _cell_coords(x, lo, size, ncell, periodic, box_lo, box_len, coords)
    stride = np.ones(d, dtype=np.int64)
    for k in range(d - 2, -1, -1):
        stride[k] = stride[k + 1] * ncell[k + 1]
    total = stride[0] * ncell[0]
    cell_of = np.empty(n, dtype=np.int64)
    count = np.zeros(total + 1, dtype=np.int64)
    for i in range(n):
        c = 0
        for k in range(d):
            c += coords[i, k] * stride[k]
        cell_of[i] = c
        count[c + 1] += 1
    for c in range(total):
        count[c + 1] += count[c]
    order = np.empty(n, dtype=np.int64)
    fill = count[:-1].copy()
    for i in range(n):
        c = cell_of[i]
        order[fill[c]] = i
        fill[c] += 1
    return coords, stride, count, order


@nb.njit(cache=True, nogil=True, inline="always")
def _near_cells(coords, i, ncell, periodic, near, nnear, idx):
    """The distinct cell coordinates next to point ``i``'s along each axis (``near[k, :nnear[k]]``;
    fewer than three across a short periodic axis); ``idx`` reset to the first combination."""
    for k in range(coords.shape[1]):
        m = 0
        for o in range(-1, 2):
            c = coords[i, k] + o
            if periodic[k]:
                c %= ncell[k]
            elif c < 0 or c >= ncell[k]:
                continue
            seen = False
            for t in range(m):
                if near[k, t] == c:
                    seen = True
            if not seen:
                near[k, m] = c
                m += 1
        nnear[k] = m
        idx[k] = 0


@nb.njit(cache=True, nogil=True, inline="always")
def _cell_at(near, idx, stride):
    """The flat index of the neighbouring cell combination ``idx``."""
    cell = 0
    for k in range(idx.shape[0]):
        cell += near[k, idx[k]] * stride[k]
    return cell


@nb.njit(cache=True, nogil=True, inline="always")
def _next_cell(idx, nnear):
    """Advance ``idx`` to the next combination of neighbouring cells; False after the last."""
    k = idx.shape[0] - 1
    while k >= 0:
        idx[k] += 1
        if idx[k] < nnear[k]:
            return True
        idx[k] = 0
        k -= 1
    return False


@nb.njit(cache=True, nogil=True, inline="always")
def _sort_rows(start, col):
    """Sort each CSR row ``col[start[i]:start[i + 1]]`` in place (insertion sort: short rows)."""
    for i in range(start.shape[0] - 1):
        a, b = start[i], start[i + 1]
        for p in range(a + 1, b):
            v = col[p]
            q = p - 1
            while q >= a and col[q] > v:
                col[q + 1] = col[q]
                q -= 1
            col[q + 1] = v


@_jit
def max_displacement2(x, x_ref):
    """Largest squared displacement between ``x`` and ``x_ref``, m²."""
    n, d = x.shape
    worst = 0.0
    for i in range(n):
        s = 0.0
        for k in range(d):
            t = x[i, k] - x_ref[i, k]
            s += t * t
        worst = max(worst, s)
    return worst


@nb.njit(cache=True, nogil=True, inline="always")
def _image_distance2(x, i, x_ref, a, box_len):
    """Squared distance from ``x[i]`` to ``x_ref[a]``, nearest periodic image, m²."""
    s = 0.0
    for k in range(x.shape[1]):
        t = x[i, k] - x_ref[a, k]
        L = box_len[k]
        if L > 0.0:
            t -= L * np.round(t / L)
        s += t * t
    return s


@_jit
def max_displacement2_periodic(x, x_ref, box_len):
    """Largest squared displacement between ``x`` and ``x_ref`` (nearest image), m²."""
    worst = 0.0
    for i in range(x.shape[0]):
        worst = max(worst, _image_distance2(x, i, x_ref, i, box_len))
    return worst


@_jit
def max_displacement2_indexed(x, index, x_ref, box_len):
    """Largest squared displacement between ``x[index]`` and ``x_ref`` (nearest image), m²."""
    worst = 0.0
    for a in range(index.shape[0]):
        worst = max(worst, _image_distance2(x, index[a], x_ref, a, box_len))
    return worst


_NO_HALO = np.zeros(0, dtype=np.bool_)


def grid(lo: np.ndarray, hi: np.ndarray, n: int, radius: float, box: Box
         ) -> tuple[np.ndarray, np.ndarray]:
    """Cells at least ``radius`` (m) wide over ``[lo, hi]`` (the periodic cell on periodic
    axes) for ``n`` points: ``(ncell, size)`` per axis, at most ``4 n + 64`` cells in all."""
    d = lo.shape[0]
    periodic = box.periodic
    ncell = np.empty(d, dtype=np.int64)
    size = np.empty(d)
    for k in range(d):
        if periodic[k]:
            ncell[k] = max(1, int(box.length[k] // radius))
            size[k] = box.length[k] / ncell[k]
        else:
            # Cells of at least the candidate radius; their count is bounded by n per
            # axis, which keeps a sparse cloud from asking for a huge grid.
            span = float(hi[k] - lo[k])
            ncell[k] = max(1, min(int(span // radius) + 1, n))
            size[k] = max(radius, span / ncell[k] * (1 + 1e-12))
    # Bound the grid by the particle count: a sparse cloud must not ask for a huge one.
    while int(np.prod(ncell)) > 4 * n + 64:
        k = int(np.argmax(ncell))
        ncell[k] = max(1, ncell[k] // 2)
        span = float(hi[k] - lo[k])
        size[k] = max(radius, span / ncell[k] * (1 + 1e-12))
        if periodic[k]:
            size[k] = box.length[k] / ncell[k]
    return ncell, size


@attrs.define
class CellList:
    """Half neighbour list within ``cutoff + skin``, reused while particles move < skin/2.

    Parameters
    ----------
    cutoff:
        Interaction radius, m (the kernel support radius).
    skin:
        Extra radius kept in the candidate list, m (0: rebuilt at every call).
    box:
        Periodic axes; positions must lie in the periodic cell when the list is built.
    group:
        Per particle a group number >= 0, or -1; pairs of two particles of one
        group are left out (None: keep every pair).
    halo:
        Per particle True for a copy of another process's particle in a
        distributed run (:mod:`pysph_lite.parallel`): pairs of two such copies
        are left out (None: none).
    """

    cutoff: float = attrs.field(validator=positive)
    skin: float = attrs.field(validator=non_negative)
    box: Box
    group: np.ndarray | None = None
    halo: np.ndarray | None = None
    builds: int = attrs.field(default=0, init=False)
    #: How many times :meth:`reset` was called (a distributed run tells its own resets
    #: from the run's).
    resets: int = attrs.field(default=0, init=False)
    start: np.ndarray | None = attrs.field(default=None, init=False, repr=False)
    nbr: np.ndarray | None = attrs.field(default=None, init=False, repr=False)
    _x_ref: np.ndarray | None = attrs.field(default=None, init=False, repr=False)

    @property
    def radius(self) -> float:
        """Candidate radius ``cutoff + skin``, m."""
        return self.cutoff + self.skin

    def reset(self) -> None:
        """Forget the reference positions (the next :meth:`needs_rebuild` says True)."""
        self._x_ref = None
        self.resets += 1

    def needs_rebuild(self, x: np.ndarray) -> bool:
        """True if no list exists or a particle moved more than ``skin / 2`` since the build."""
        if self._x_ref is None or self._x_ref.shape != x.shape or self.start is None:
            return True
        return float(max_displacement2(x, self._x_ref)) > (0.5 * self.skin) ** 2

    def build(self, x: np.ndarray) -> None:
        """Build the list for positions ``x`` (N, d) inside the periodic cell."""
        n = x.shape[0]
        radius = self.radius
        periodic = self.box.periodic
        if n == 0:
            self.start, self.nbr = np.zeros(1, np.int64), np.empty(0, np.int32)
        else:
            lo = x.min(axis=0)
            ncell, size = grid(lo, x.max(axis=0), n, radius, self.box)
            group = self.group if self.group is not None else np.full(n, -1, np.int64)
            halo = self.halo if self.halo is not None else _NO_HALO
            self.start, self.nbr = half_list(x, lo, size, ncell, periodic, self.box.lo,
                                             self.box.length, radius, group, halo)
        self._x_ref = x.copy()
        self.builds += 1

    def state_dict(self) -> dict[str, np.ndarray]:
        """The list as arrays (CSR rows, reference positions, build count)."""
        out: dict[str, np.ndarray] = {"builds": np.array(self.builds, dtype=np.int64)}
        if self.start is not None and self.nbr is not None:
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


@attrs.define
class CrossSearch:
    """Pairs between fixed query points and moving source points within ``radius`` (m).

    Used by wall treatments that gather fluid data around wall points. The
    list is reused while sources and queries each move less than ``skin / 4``
    (together less than ``skin / 2``). A pair exactly ``radius + skin`` apart
    is not listed.
    """

    radius: float = attrs.field(validator=positive)
    skin: float = attrs.field(validator=non_negative)
    box: Box | None = None
    builds: int = attrs.field(default=0, init=False)
    _q_ref: np.ndarray | None = attrs.field(default=None, init=False, repr=False)
    _s_ref: np.ndarray | None = attrs.field(default=None, init=False, repr=False)
    _pairs: tuple[np.ndarray, np.ndarray] | None = attrs.field(default=None, init=False, repr=False)

    def reset(self) -> None:
        """Forget the candidate list."""
        self._q_ref = None

    def state_dict(self) -> dict[str, np.ndarray]:
        """The list as arrays (see :meth:`NeighbourSearch.state_dict`)."""
        out: dict[str, np.ndarray] = {"builds": np.array(self.builds, dtype=np.int64)}
        if self._q_ref is not None and self._s_ref is not None and self._pairs is not None:
            out.update(q_ref=self._q_ref.copy(), s_ref=self._s_ref.copy(),
                       q=self._pairs[0].copy(), s=self._pairs[1].copy())
        return out

    def load_state_dict(self, data: dict[str, np.ndarray]) -> None:
        """Restore what :meth:`state_dict` returned."""
        self.builds = int(data.get("builds", 0))
        if "q_ref" in data:
            self._q_ref = np.array(data["q_ref"], dtype=float)
            self._s_ref = np.array(data["s_ref"], dtype=float)
            q, s = _intp(data["q"]), _intp(data["s"])
            assert q is not None and s is not None
            self._pairs = (q, s)
        else:
            self._q_ref = self._s_ref = None
            self._pairs = None

    def candidates(self, queries: np.ndarray, sources: np.ndarray,
                   index: np.ndarray | None = None, *, fixed_queries: bool = False
                   ) -> tuple[np.ndarray, np.ndarray]:
        """``(q, s)`` index pairs with ``|queries[q] - sources[s]| < radius + skin`` at build time.

        Sorted by query index. With ``index`` the sources are ``sources[index]`` (and ``s``
        indexes ``index``), gathered only when the list is rebuilt. ``fixed_queries``: the
        caller knows the queries are where they were at the last call (their displacement
        is not checked).
        """
        length = self.box.length if self.box is not None else np.zeros(queries.shape[1])
        limit = (0.25 * self.skin) ** 2
        n_src = sources.shape[0] if index is None else index.shape[0]
        if (self._q_ref is None or self._q_ref.shape != queries.shape
                or self._s_ref is None or self._s_ref.shape != (n_src, queries.shape[1])
                or (not fixed_queries
                    and max_displacement2_periodic(queries, self._q_ref, length) > limit)
                or (max_displacement2_periodic(sources, self._s_ref, length) if index is None
                    else max_displacement2_indexed(sources, index, self._s_ref, length))
                > limit):
            self._build(queries, sources if index is None else sources[index])
        assert self._pairs is not None
        return self._pairs

    def _build(self, queries: np.ndarray, sources: np.ndarray) -> None:
        d = queries.shape[1]
        box = self.box if self.box is not None else Box.open(d)
        radius = self.radius + self.skin
        if queries.shape[0] == 0 or sources.shape[0] == 0:
            self._pairs = (np.zeros(0, np.intp), np.zeros(0, np.intp))
        else:
            both = np.concatenate((queries, sources))
            lo = both.min(axis=0)
            ncell, size = grid(lo, both.max(axis=0), both.shape[0], radius, box)
            qa, sb = cross_list(queries, sources, lo, size, ncell, box.periodic, box.lo,
                                box.length, radius)
            self._pairs = (qa.astype(np.intp, copy=False), sb.astype(np.intp, copy=False))
        self._q_ref = queries.copy()
        self._s_ref = sources.copy()
        self.builds += 1
