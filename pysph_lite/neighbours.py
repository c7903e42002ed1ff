"""O(N) neighbour search with Verlet-list reuse.

Candidate pairs are found with :class:`scipy.spatial.cKDTree`, which handles
periodic axes natively (``boxsize``), within ``cutoff + skin``. The list is
kept until some particle has moved more than ``skin / 2`` since it was built
(then no pair can have come from outside the candidate radius into the
cutoff), so for the slow flows this package targets it is rebuilt rarely.
"""

from __future__ import annotations

import attrs
import numpy as np
from scipy.spatial import cKDTree

from .errors import ConfigurationError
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


@attrs.define
class NeighbourSearch:
    """Unordered pairs closer than ``cutoff`` (m), from a reusable Verlet list.

    Positions must lie in the periodic cell when the list is built; between
    builds they may drift out of it (by less than ``skin / 2``): the periodic
    image of each pair is fixed at build time and kept in :attr:`shift`, so
    ``x_i - x_j + shift`` is the nearest-image separation without any
    per-step wrapping.

    Parameters
    ----------
    cutoff:
        Interaction radius, m (the kernel support radius).
    skin:
        Extra radius kept in the candidate list, m. 0 rebuilds every call.
    box:
        Periodic axes.
    """

    cutoff: float = attrs.field(validator=positive)
    skin: float = attrs.field(validator=non_negative)
    box: Box | None = None
    #: Per particle: a group number >= 0, or -1; pairs of two particles of the same
    #: group are left out of the list (None: keep every pair).
    group: np.ndarray | None = None
    builds: int = attrs.field(default=0, init=False)
    i: np.ndarray | None = attrs.field(default=None, init=False, repr=False)
    j: np.ndarray | None = attrs.field(default=None, init=False, repr=False)
    #: Per-pair periodic image offsets, shape (d, P), m (zeros on open axes).
    shift: np.ndarray | None = attrs.field(default=None, init=False, repr=False)
    _x_ref: np.ndarray | None = attrs.field(default=None, init=False, repr=False)

    def reset(self) -> None:
        """Forget the candidate list (the next :meth:`needs_rebuild` says True)."""
        self._x_ref = None

    def state_dict(self) -> dict[str, np.ndarray]:
        """The list as arrays: pairs, shifts, reference positions (if any), build count."""
        out: dict[str, np.ndarray] = {"builds": np.array(self.builds, dtype=np.int64)}
        for key, val in (("i", self.i), ("j", self.j), ("shift", self.shift),
                         ("x_ref", self._x_ref)):
            if val is not None:
                out[key] = val.copy()
        return out

    def load_state_dict(self, data: dict[str, np.ndarray]) -> None:
        """Restore what :meth:`state_dict` returned."""
        self.builds = int(data.get("builds", 0))
        self.i = _intp(data.get("i"))
        self.j = _intp(data.get("j"))
        self.shift = None if data.get("shift") is None else np.array(data["shift"], dtype=float)
        self._x_ref = None if data.get("x_ref") is None else np.array(data["x_ref"], dtype=float)

    def needs_rebuild(self, x: np.ndarray) -> bool:
        """True if no list exists or some particle moved more than ``skin / 2`` since the build."""
        if self._x_ref is None or self._x_ref.shape != x.shape:
            return True
        d = x - self._x_ref
        return float(np.max(np.einsum("ij,ij->i", d, d))) > (0.5 * self.skin) ** 2

    def candidates(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Candidate pairs ``(i, j)`` for positions ``x`` (N, d), rebuilding if needed."""
        if self.needs_rebuild(x):
            self.build(x)
        assert self.i is not None and self.j is not None
        return self.i, self.j

    def _tree(self, x: np.ndarray) -> cKDTree:
        if self.box is None or not self.box.periodic.any():
            return cKDTree(x)
        per = self.box.periodic
        shifted = x - np.where(per, self.box.lo, 0.0)
        span = np.where(per, self.box.length, 0.0)
        if self.skin + self.cutoff >= 0.5 * np.min(span[per]):
            raise ConfigurationError(
                f"the periodic length {np.min(span[per]):.6g} m must exceed twice "
                f"the interaction radius plus skin ({self.cutoff + self.skin:.6g} m)"
            )
        outside = np.flatnonzero(np.any((shifted[:, per] < 0) | (shifted[:, per] >= span[per]),
                                        axis=1))
        if outside.size:
            raise ConfigurationError(
                f"particle(s) {outside[:10].tolist()} lie outside the periodic box "
                f"[{self.box.lo.tolist()}, {(self.box.lo + self.box.length).tolist()})"
            )
        return cKDTree(shifted, boxsize=span)

    def build(self, x: np.ndarray) -> None:
        """Build the candidate list for ``x`` (inside the periodic cell)."""
        tree = self._tree(x)
        pairs = tree.query_pairs(self.cutoff + self.skin, output_type="ndarray")
        if self.group is not None:
            # pairs inside one group of virtual particles contribute nothing (see Simulation)
            gi, gj = self.group[pairs[:, 0]], self.group[pairs[:, 1]]
            pairs = pairs[(gi < 0) | (gi != gj)]
        # Sorting by (i, j) keeps the sparse sums cache-friendly.
        order = np.lexsort((pairs[:, 1], pairs[:, 0]))
        self.i = np.ascontiguousarray(pairs[order, 0], dtype=np.intp)
        self.j = np.ascontiguousarray(pairs[order, 1], dtype=np.intp)
        shift = np.zeros((x.shape[1], self.i.size))
        if self.box is not None:
            for a in np.flatnonzero(self.box.periodic):
                L = self.box.length[a]
                shift[a] = -L * np.round((x[self.i, a] - x[self.j, a]) / L)
        self.shift = shift
        self._x_ref = x.copy()
        self.builds += 1


@attrs.define
class CrossSearch:
    """Pairs between fixed query points and moving source points within ``radius`` (m).

    Used by wall treatments that gather fluid data around wall points. The
    list is reused while sources and queries move less than ``skin / 2``.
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

    def candidates(self, queries: np.ndarray, sources: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray]:
        """``(q, s)`` index pairs with ``|queries[q] - sources[s]| < radius + skin`` at build time.

        Sorted by query index.
        """
        if (self._q_ref is None or self._q_ref.shape != queries.shape
                or self._s_ref is None or self._s_ref.shape != sources.shape
                or self._moved(queries, self._q_ref) or self._moved(sources, self._s_ref)):
            self._build(queries, sources)
        assert self._pairs is not None
        return self._pairs

    def _moved(self, x: np.ndarray, ref: np.ndarray) -> bool:
        d = x - ref
        if self.box is not None:
            self.box.minimum_image(d)
        return float(np.max(np.einsum("ij,ij->i", d, d), initial=0.0)) > (0.25 * self.skin) ** 2

    def _build(self, queries: np.ndarray, sources: np.ndarray) -> None:
        if self.box is not None and self.box.periodic.any():
            lo = np.where(self.box.periodic, self.box.lo, 0.0)
            span = np.where(self.box.periodic, self.box.length, 0.0)
            q = queries - lo
            s = sources - lo
            for a in np.flatnonzero(self.box.periodic):
                q[:, a] = np.mod(q[:, a], span[a])
                s[:, a] = np.mod(s[:, a], span[a])
                q[q[:, a] >= span[a], a] = 0.0
                s[s[:, a] >= span[a], a] = 0.0
            tq, ts = cKDTree(q, boxsize=span), cKDTree(s, boxsize=span)
        else:
            tq, ts = cKDTree(queries), cKDTree(sources)
        sdm = tq.sparse_distance_matrix(ts, self.radius + self.skin, output_type="ndarray")
        order = np.lexsort((sdm["j"], sdm["i"]))
        self._pairs = (np.ascontiguousarray(sdm["i"][order], dtype=np.intp),
                       np.ascontiguousarray(sdm["j"][order], dtype=np.intp))
        self._q_ref = queries.copy()
        self._s_ref = sources.copy()
        self.builds += 1
