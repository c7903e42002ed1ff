"""Solid walls made of layers of virtual particles.

Three treatments, differing in what the virtual particles carry:

* :class:`FixedWall` -- the seed paper's reading: virtual particles fixed in
  place, their velocity the wall's at every step, their density constant.
* :class:`AdamiWall` -- Adami, Hu & Adams (2012), J. Comput. Phys. 231:7057:
  velocity ``2 v_wall - ṽ`` with ``ṽ`` the kernel average of the fluid
  velocity, pressure from the fluid plus the hydrostatic correction,
  density from the inverse EOS.
* :class:`ExtrapolatedWall` -- the fluid velocity field continued into the
  wall by a weighted least-squares polynomial of degree 1 or 2 that takes the
  wall velocity exactly on the wall surface; its gradient gives the virtual
  particles' velocity gradient (hence strain rate). A quadratic is exact for the steady Poiseuille
  profile, which is what lets the viscous operator see no wall at all.
"""

from __future__ import annotations

import itertools

import attrs
import numpy as np

from ..context import Evaluation
from ..errors import ConfigurationError
from ..neighbours import CrossSearch
from ..particles import Particles
from ..validators import one_of, positive
from .base import BoundaryCondition


def _index_array(value: object) -> np.ndarray:
    arr = np.asarray(value)
    if arr.ndim != 1 or arr.size == 0 or not np.issubdtype(arr.dtype, np.integer):
        raise ConfigurationError(
            f"wall indices must be a non-empty 1-D integer array, got {np.asarray(value)!r:.80}"
        )
    return arr.astype(np.intp)


def _vector(value: object) -> np.ndarray | None:
    if value is None:
        return None
    try:
        return np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ConfigurationError(f"a wall velocity must be d numbers (m/s), got {value!r:.80}"
                                 ) from None


def _points(value: object) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        arr = np.full(1, np.nan)
    if arr.ndim != 2 or not np.all(np.isfinite(arr)):
        raise ConfigurationError(
            f"ExtrapolatedWall.surface_points must be an (M, d) array of finite numbers (m), "
            f"got {value!r:.80}")
    return arr


@attrs.define(eq=False)
class WallBoundary(BoundaryCondition):
    """Common part of virtual-particle walls.

    Parameters
    ----------
    indices:
        Indices of the virtual particles this wall owns (they must not be fluid).
    velocity:
        Velocity of the wall, shape (d,), m/s (default: at rest). The virtual
        particles move with it.
    """

    uses_pairs = False

    indices: np.ndarray = attrs.field(converter=_index_array)
    velocity: np.ndarray | None = attrs.field(default=None, converter=_vector)
    _owner: np.ndarray | None = attrs.field(default=None, init=False, repr=False)

    def prepare(self, particles: Particles) -> None:
        n, d = particles.n, particles.dim
        if self.indices.min() < 0 or self.indices.max() >= n:
            raise ConfigurationError(
                f"{type(self).__name__}.indices must lie in [0, {n}), got values from "
                f"{self.indices.min()} to {self.indices.max()}"
            )
        if np.unique(self.indices).size != self.indices.size:
            raise ConfigurationError(f"{type(self).__name__}.indices contains duplicates")
        fluid = np.flatnonzero(particles.fluid[self.indices])
        if fluid.size:
            raise ConfigurationError(
                f"{type(self).__name__}: particle(s) {self.indices[fluid[:10]].tolist()} are "
                "fluid particles; walls own virtual (fluid = False) particles only"
            )
        if self.velocity is None:
            self.velocity = np.zeros(d)
        if self.velocity.shape != (d,) or not np.all(np.isfinite(self.velocity)):
            raise ConfigurationError(
                f"{type(self).__name__}.velocity must be {d} finite numbers, got "
                f"{self.velocity.tolist()}"
            )
        self._owner = np.zeros(n, dtype=bool)
        self._owner[self.indices] = True

    def drift_velocity(self, particles: Particles) -> tuple[np.ndarray, np.ndarray]:
        assert self.velocity is not None
        return self.indices, self.velocity


@attrs.define(eq=False)
class FixedWall(WallBoundary):
    """Virtual particles with the wall's velocity and their initial density (seed paper).

    The virtual particles' pressure is what the EOS gives for that density;
    with a strain-rate viscosity their strain rate comes from eq. (13) like
    any other particle's (pairs of two virtual particles, at one velocity,
    add exactly nothing to it, so the neighbour lists leave them out).
    """

    virtual_pairs = False

    _rho: np.ndarray | None = attrs.field(default=None, init=False, repr=False)

    def prepare(self, particles: Particles) -> None:
        super().prepare(particles)
        self._rho = particles.rho[self.indices].copy()

    def state_dict(self) -> dict[str, np.ndarray]:
        return {} if self._rho is None else {"rho": self._rho.copy()}

    def load_state_dict(self, data: dict[str, np.ndarray]) -> None:
        if "rho" in data:
            self._rho = np.array(data["rho"], dtype=float)

    def set_velocity(self, ctx: Evaluation) -> None:
        ctx.particles.v[self.indices] = self.velocity

    def set_pressure(self, ctx: Evaluation) -> None:
        ctx.particles.rho[self.indices] = self._rho
        ctx.particles.p[self.indices] = ctx.eos.pressure(self._rho)


def _hydrostatic_pressure(ctx: Evaluation, w: np.ndarray, f: np.ndarray, weight: np.ndarray,
                          dx: np.ndarray, owned: np.ndarray, normal: np.ndarray | None = None
                          ) -> tuple[np.ndarray, np.ndarray]:
    """Adami et al. (2012) eq. (27): weighted fluid pressure plus ρ g·(x_w - x_f).

    ``dx`` is ``x_w - x_f`` per pair (M, d). With ``normal`` (per pair, unit,
    zero where unknown) only the wall-normal part of the body force enters:
    ``ρ (g·n)(n·(x_w - x_f))``, falling back to the full vector where the
    normal is zero. Returns the weighted sum and the sum of weights per
    owned particle.
    """
    p = ctx.particles
    n = p.n
    hydro = p.rho[f] * (dx @ ctx.body_force)
    if normal is not None:
        known = np.any(normal != 0.0, axis=1)
        gn = normal @ ctx.body_force
        proj = gn * np.einsum("pk,pk->p", normal, dx)
        hydro = np.where(known, p.rho[f] * proj, hydro)
    num = np.bincount(w, weight * (p.p[f] + hydro), minlength=n)[owned]
    den = np.bincount(w, weight, minlength=n)[owned]
    return num, den


def _set_pressure_and_density(ctx: Evaluation, owned: np.ndarray, num: np.ndarray,
                              den: np.ndarray) -> None:
    p = ctx.particles
    has = den > 0
    idx = owned[has]
    p.p[idx] = num[has] / den[has]
    if ctx.eos.has_inverse:
        rho = ctx.eos.density(p.p[idx])
        p.rho[idx] = np.where(rho > 0, rho, ctx.eos.rho0)
    # Virtual particles with no fluid in reach interact with no fluid either;
    # give them the reference state.
    lonely = owned[~has]
    p.rho[lonely] = ctx.eos.rho0
    p.p[lonely] = ctx.eos.pressure(np.full(lonely.size, ctx.eos.rho0))


@attrs.define(eq=False)
class AdamiWall(WallBoundary):
    """Generalised wall of Adami, Hu & Adams (2012).

    Velocity ``v_w = 2 v_wall - Σ_f v_f W_wf / Σ_f W_wf`` (their eq. 23),
    pressure ``p_w = Σ_f (p_f + ρ_f g·(x_w - x_f)) W_wf / Σ_f W_wf`` (eq. 27;
    walls at constant velocity), density from the inverse EOS. The sums run
    over the fluid particles within the kernel support of each virtual
    particle, found by the wall's own search.
    """

    _pairs: tuple[np.ndarray, ...] | None = attrs.field(default=None, init=False, repr=False)
    _search: CrossSearch | None = attrs.field(default=None, init=False, repr=False)

    def update(self, ctx: Evaluation) -> None:
        p = ctx.particles
        rc = ctx.kernel.radius(ctx.h)
        if self._search is None:
            self._search = CrossSearch(rc, 0.1 * rc, ctx.box)
        fluid_idx = np.flatnonzero(p.fluid)
        k, fl = self._search.candidates(p.x[self.indices], p.x[fluid_idx])
        w, f = self.indices[k], fluid_idx[fl]
        dx = p.x[w] - p.x[f]
        ctx.box.minimum_image(dx)
        W = ctx.kernel.W(np.sqrt(np.einsum("pk,pk->p", dx, dx)), ctx.h)
        self._pairs = (w, f, W, dx)

    def set_velocity(self, ctx: Evaluation) -> None:
        assert self._pairs is not None and self.velocity is not None
        w, f, W, _ = self._pairs
        p = ctx.particles
        den = np.bincount(w, W, minlength=p.n)[self.indices]
        vt = np.stack([np.bincount(w, W * p.v[f, k], minlength=p.n)[self.indices]
                       for k in range(p.dim)], axis=1)
        safe = np.where(den > 0, den, 1.0)[:, None]
        ghost = np.where(den[:, None] > 0, 2.0 * self.velocity - vt / safe, self.velocity)
        p.v[self.indices] = ghost

    def set_pressure(self, ctx: Evaluation) -> None:
        assert self._pairs is not None
        w, f, W, dx = self._pairs
        num, den = _hydrostatic_pressure(ctx, w, f, W, dx, self.indices)
        _set_pressure_and_density(ctx, self.indices, num, den)


def _monomial_exponents(dim: int, order: int) -> np.ndarray:
    """Exponents of all monomials of total degree 1..order in ``dim`` variables."""
    exps = [e for e in itertools.product(range(order + 1), repeat=dim) if 1 <= sum(e) <= order]
    exps.sort(key=lambda e: (sum(e), tuple(-k for k in e)))
    return np.array(exps, dtype=int)


def _basis(q: np.ndarray, exps: np.ndarray) -> np.ndarray:
    """Monomials of ``q`` (M, d): shape (M, nb)."""
    out = np.ones((q.shape[0], exps.shape[0]))
    for b, e in enumerate(exps):
        for k, ek in enumerate(e):
            if ek:
                out[:, b] *= q[:, k] ** ek
    return out


def _basis_gradient(q: np.ndarray, exps: np.ndarray) -> np.ndarray:
    """Derivatives of the monomials: shape (M, d, nb)."""
    M, d = q.shape
    out = np.zeros((M, d, exps.shape[0]))
    for b, e in enumerate(exps):
        for k in range(d):
            if e[k] == 0:
                continue
            term = e[k] * q[:, k] ** (e[k] - 1)
            for m_, em in enumerate(e):
                if m_ != k and em:
                    term = term * q[:, m_] ** em
            out[:, k, b] = term
    return out


@attrs.define(eq=False)
class ExtrapolatedWall(WallBoundary):
    """Wall whose virtual particles carry the fluid field continued by a constrained polynomial.

    For each virtual particle ``w`` with surface point ``s_w`` (its foot on
    the wall surface), the fluid velocities within ``radius · support · h`` of
    ``s_w`` are fitted by weighted least squares with
    ``v(x) = v_wall + Σ_k c_k φ_k((x - s_w)/h)``, the ``φ_k`` all monomials of
    degree 1..``order``. The fit takes the wall velocity on the wall exactly
    (no-slip) and reproduces any polynomial field of degree ``order``. The
    virtual particle gets ``v(x_w)``, and with a strain-rate viscosity the
    velocity gradient ``∇v(x_w)``. Pressure follows Adami et al. (2012) with
    the same weights, but with only the wall-normal component of the body
    force in the hydrostatic term: a force along the wall (the channel's
    driving force) is not balanced by a pressure gradient, and its tangential
    term would only add noise ``ρ F δx`` that the inverse of a soft EOS
    (the paper's c² = 5·10⁻¹²) turns into large density errors. Density
    follows from the inverse EOS.

    Parameters
    ----------
    surface_points:
        Shape (len(indices), d): the point of the wall surface nearest to
        each virtual particle, m. They move with the wall.
    order:
        Polynomial degree, 1 or 2.
    radius:
        Fit radius in units of the kernel support radius.
    ghost_velocity:
        ``"extrapolated"``: virtual particles carry the fitted velocity (default);
        ``"wall"``: they carry the wall velocity (as :class:`FixedWall`), while
        the fit still supplies pressure and velocity gradient.
    ghost_gradient:
        ``"extrapolated"``: with a strain-rate viscosity, virtual particles get
        the gradient of the fitted polynomial (default); ``"sph"``: they keep
        the SPH estimate (eq. 13) from their neighbours' velocities.
    """

    #: Its fit and ghost sums have compiled versions (:mod:`pysph_lite.fast.walls`).
    fast_native = True

    surface_points: np.ndarray = attrs.field(kw_only=True, converter=_points)
    order: int = attrs.field(default=2, kw_only=True, validator=one_of((1, 2)))
    radius: float = attrs.field(default=1.0, kw_only=True, validator=positive)
    ghost_velocity: str = attrs.field(default="extrapolated", kw_only=True,
                                      validator=one_of(("extrapolated", "wall")))
    ghost_gradient: str = attrs.field(default="extrapolated", kw_only=True,
                                      validator=one_of(("extrapolated", "sph")))
    _offset: np.ndarray | None = attrs.field(default=None, init=False, repr=False)
    _normal: np.ndarray | None = attrs.field(default=None, init=False, repr=False)
    _fluid_idx: np.ndarray | None = attrs.field(default=None, init=False, repr=False)
    _exps: np.ndarray | None = attrs.field(default=None, init=False, repr=False)
    _search: CrossSearch | None = attrs.field(default=None, init=False, repr=False)
    _coef: tuple[np.ndarray, ...] | None = attrs.field(default=None, init=False, repr=False)

    @property
    def virtual_pairs(self) -> bool:  # type: ignore[override]
        """Pairs of two virtual particles matter only to an SPH velocity gradient of
        non-uniform virtual velocities (``ghost_gradient="sph"``); pressure and density
        come from the fit."""
        return self.ghost_gradient == "sph" and self.ghost_velocity != "wall"

    def prepare(self, particles: Particles) -> None:
        super().prepare(particles)
        d = particles.dim
        if self.surface_points.shape != (self.indices.size, d):
            raise ConfigurationError(
                f"ExtrapolatedWall.surface_points must have shape {(self.indices.size, d)}, "
                f"got {self.surface_points.shape}"
            )
        self._offset = self.surface_points - particles.x[self.indices]
        depth = np.linalg.norm(self._offset, axis=1)
        self._normal = np.zeros_like(self._offset)
        deep = depth > 0
        self._normal[deep] = self._offset[deep] / depth[deep, None]
        self._search = None
        self._fluid_idx = np.flatnonzero(particles.fluid)
        self._exps = _monomial_exponents(d, self.order)

    def state_dict(self) -> dict[str, np.ndarray]:
        out: dict[str, np.ndarray] = {}
        if self._offset is not None and self._normal is not None:
            out.update(offset=self._offset.copy(), normal=self._normal.copy())
        if self._search is not None:
            out["search/radius"] = np.array(self._search.radius)
            out["search/skin"] = np.array(self._search.skin)
            out.update({f"search/{k}": v for k, v in self._search.state_dict().items()})
        return out

    def load_state_dict(self, data: dict[str, np.ndarray]) -> None:
        if "offset" in data:
            self._offset = np.array(data["offset"], dtype=float)
            self._normal = np.array(data["normal"], dtype=float)
        self._search = None
        if "search/radius" in data:
            # The box is the simulation's; it is attached at the next update.
            self._search = CrossSearch(float(data["search/radius"]), float(data["search/skin"]))
            self._search.load_state_dict({k[7:]: v for k, v in data.items()
                                          if k.startswith("search/")})

    def update(self, ctx: Evaluation) -> None:
        assert self._offset is not None
        p, kernel, h = ctx.particles, ctx.kernel, ctx.h
        d = p.dim
        r_fit = self.radius * kernel.radius(h)
        if self._search is None:
            self._search = CrossSearch(r_fit, 0.1 * r_fit, ctx.box)
        elif self._search.box is None:
            self._search.box = ctx.box
        fluid_idx = self._fluid_idx
        xw = p.x[self.indices]
        s = xw + self._offset
        k, fl = self._search.candidates(s, p.x[fluid_idx])
        f = fluid_idx[fl]
        exps = self._exps
        nb = exps.shape[0]
        h_fit = r_fit / kernel.support
        kid = None
        if ctx.fast:
            from ..fast.kernels import kernel_id

            kid = kernel_id(type(kernel))
        if kid is not None:
            from ..fast.walls import mls_fit

            s_w = kernel.sigma / h_fit**d
            weight, alpha, beta, x_wf, counts = mls_fit(
                kid, k, f, p.x, s, xw, ctx.box.length,
                h, h_fit, s_w, (kernel.support * h_fit) ** 2, exps)
            self._check_counts(counts, nb, r_fit)
        else:
            weight, alpha, beta, x_wf = self._fit(ctx, k, f, s, exps, h_fit, r_fit)
        self._coef = (k, f, alpha, beta, weight, x_wf)

    def _check_counts(self, counts: np.ndarray, nb: int, r_fit: float) -> None:
        too_few = np.flatnonzero(counts < nb)
        if too_few.size:
            raise ConfigurationError(
                f"ExtrapolatedWall: virtual particle(s) {self.indices[too_few[:10]].tolist()} "
                f"have fewer than {nb} fluid particles within the fit radius {r_fit:.4g} m; "
                "raise `radius` or lower `order`"
            )

    def _fit(self, ctx: Evaluation, k: np.ndarray, f: np.ndarray, s: np.ndarray,
             exps: np.ndarray, h_fit: float, r_fit: float) -> tuple[np.ndarray, ...]:
        """Fit weights by numpy: (w, α, β, x_w - x_f) per (virtual, fluid) pair."""
        p, kernel, h = ctx.particles, ctx.kernel, ctx.h
        nb = exps.shape[0]
        nw = self.indices.size
        dq = p.x[f] - s[k]
        ctx.box.minimum_image(dq)
        dist = np.sqrt(np.einsum("pk,pk->p", dq, dq))
        weight = kernel.W(dist, h_fit)
        phi = _basis(dq / h, exps)
        self._check_counts(np.bincount(k, weight > 0, minlength=nw), nb, r_fit)
        # Moment matrices A_w = Σ_f w φ φᵀ, one segment of sorted pairs per virtual particle.
        starts = np.searchsorted(k, np.arange(nw))
        outer = (weight[:, None, None] * phi[:, :, None] * phi[:, None, :]).reshape(-1, nb * nb)
        A = np.add.reduceat(outer, starts, axis=0).reshape(nw, nb, nb)
        qw = (p.x[self.indices] - s) / h
        rhs = np.concatenate([_basis(qw, exps)[:, :, None],
                              np.swapaxes(_basis_gradient(qw, exps), 1, 2)], axis=2)
        try:
            y = np.linalg.solve(A, rhs)
        except np.linalg.LinAlgError:
            y = np.linalg.pinv(A) @ rhs
        # α_wf = w φ_fᵀ A⁻¹ φ(q_w): value weights; β_wf: gradient weights (1/m).
        yk = y[k]
        alpha = weight * np.einsum("pb,pb->p", phi, yk[:, :, 0])
        beta = weight[:, None] * np.einsum("pb,pbk->pk", phi, yk[:, :, 1:]) / h
        x_wf = p.x[self.indices][k] - p.x[f]
        ctx.box.minimum_image(x_wf)
        return weight, alpha, beta, x_wf

    def _ghost_sums(self, ctx: Evaluation, coef: np.ndarray) -> np.ndarray:
        assert self._coef is not None and self.velocity is not None
        k, f = self._coef[0], self._coef[1]
        nw = self.indices.size
        dv = ctx.particles.v[f] - self.velocity
        return np.stack([np.bincount(k, coef * dv[:, c], minlength=nw)
                         for c in range(dv.shape[1])], axis=1)

    def set_velocity(self, ctx: Evaluation) -> None:
        assert self._coef is not None
        if self.ghost_velocity == "wall":
            ctx.particles.v[self.indices] = self.velocity
            return
        if ctx.fast:
            from ..fast.walls import ghost_velocity

            k, f, alpha = self._coef[:3]
            ghost_velocity(k, f, alpha, ctx.particles.v, self.velocity, self.indices)
            return
        ctx.particles.v[self.indices] = self.velocity + self._ghost_sums(ctx, self._coef[2])

    def set_pressure(self, ctx: Evaluation) -> None:
        assert self._coef is not None and self._normal is not None
        k, f, _, _, weight, x_wf = self._coef
        if ctx.fast:
            from ..fast.walls import ghost_pressure_sums

            p = ctx.particles
            num, den = ghost_pressure_sums(k, f, weight, x_wf, self._normal, p.rho, p.p,
                                           ctx.body_force, self.indices.size)
        else:
            num, den = _hydrostatic_pressure(ctx, self.indices[k], f, weight, x_wf,
                                             self.indices, self._normal[k])
        _set_pressure_and_density(ctx, self.indices, num, den)

    def set_velocity_gradient(self, ctx: Evaluation, G: np.ndarray) -> None:
        assert self._coef is not None and self.velocity is not None
        if self.ghost_gradient == "sph":
            return
        k, f, _, beta = self._coef[:4]
        if ctx.fast:
            from ..fast.walls import ghost_gradient

            ghost_gradient(k, f, beta, ctx.particles.v, self.velocity, self.indices, G)
            return
        d = ctx.particles.dim
        nw = self.indices.size
        dv = ctx.particles.v[f] - self.velocity
        for a in range(d):
            for b in range(d):
                G[self.indices, a, b] = np.bincount(k, beta[:, a] * dv[:, b], minlength=nw)


__all__ = ["AdamiWall", "ExtrapolatedWall", "FixedWall", "WallBoundary"]
