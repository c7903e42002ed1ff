"""Open boundaries: fluid enters and leaves the domain through flat faces.

Each open boundary is a *buffer*: a layer of virtual particles, at least
one kernel support deep, on the far side of a flat face (Lastiwka et al.
2009, Int. J. Numer. Meth. Fluids 61:709; Tafuni et al. 2018, Comput.
Methods Appl. Mech. Engrg. 342:604). The buffer's particles carry the flow's
values continued through the face, so that fluid particles next to it see a
full kernel support; what they carry is what distinguishes an inlet from an
outlet:

* :class:`VelocityInlet` -- the velocity is prescribed (a profile, which may
  depend on time), the pressure continued from the fluid with zero normal
  gradient;
* :class:`PressureBoundary` -- the pressure on the face is prescribed and
  continued antisymmetrically (``p_b = 2 p_0 - p(x_m)``, exact for a linear
  pressure field), the velocity with zero normal gradient; an inlet or an
  outlet driven by a pressure difference. A fixed pressure reflects sound
  waves (reflection coefficient -1);
* :class:`NonReflectingOutlet` -- the "do-nothing" outlet that lets waves
  leave: the buffer takes the outgoing characteristic of the linearised
  Euler equations from the fluid and no incoming one (Lastiwka et al.'s
  ``J3 = 0``), about a reference state of pressure ``p_ref`` and the
  time-averaged outflow velocity (the running mean of Negi et al. 2020,
  Comput. Methods Appl. Mech. Engrg. 367:113119, which keeps the reference
  on the outflow profile, not on one uniform velocity).

Values "from the fluid" are taken at each buffer particle's mirror image
``x_m = x_b + 2 |s_b| n`` in the fluid (``s_b < 0`` its signed distance from
the face, ``n`` the face normal into the fluid) by the free quadratic
least-squares fit of :mod:`pysph_lite.sampling` over the fluid particles
within the kernel support (linear where too few, a kernel average where
fewer still).

A buffer moves with the velocity it carries (an inlet's prescribed one, a pressure
boundary's normal part of the fluid's), except a :class:`NonReflectingOutlet`'s, which
moves with the fluid's normal velocity at its sample points, the speed at which the fluid
that crosses the face fills it.

Particles cross the face both ways (:meth:`OpenBoundary.exchange`, between
steps):

* a buffer particle that crossed into the domain becomes fluid, and a new
  buffer particle takes its place one buffer depth behind it (so an inlet's
  buffer, a moving lattice, stays a lattice);
* a fluid particle that crossed into the buffer becomes a buffer particle;
* a buffer particle beyond the far end of the buffer is deleted.

The face is a plane: the whole half-space beyond it is the buffer, so it
must not cut the fluid domain elsewhere. ``lag`` lets particles go up to that
distance past a threshold before an exchange is made (then every particle
past its threshold is exchanged at once), so that a steady inflow changes
the particle set every few steps, not at every step; the buffer must then be
``lag`` deeper than the kernel support.

Under a shifting technique that keeps every particle in place (the Eulerian
frame, :attr:`~pysph_lite.shifting.base.ParticleShifting.fixed_points`) the
buffers do not move either: their points carry the same values, nothing
crosses a face, and the fluid's mass changes through the density of its
fixed points.
"""

from __future__ import annotations

import math
from typing import Any

import attrs
import numpy as np

from ..context import Evaluation
from ..errors import ConfigurationError
from ..particles import NewParticles, ParticleChange, Particles, Renumbering
from ..validators import boolean, finite, non_negative, one_of, positive
from .base import BoundaryCondition


def _indices(value: object) -> np.ndarray:
    arr = np.asarray(value)
    if arr.size == 0 and arr.ndim <= 1:
        return np.zeros(0, dtype=np.intp)
    if arr.ndim != 1 or not np.issubdtype(arr.dtype, np.integer):
        raise ConfigurationError(
            f"an open boundary's indices must be a 1-D integer array, got {value!r:.80}")
    return np.sort(arr.astype(np.intp))


def _vector(value: object) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        arr = np.full(1, np.nan)
    if arr.ndim != 1 or arr.size not in (1, 2, 3) or not np.all(np.isfinite(arr)):
        raise ConfigurationError(
            f"an open boundary's point and normal must be d finite numbers (m), got "
            f"{value!r:.80}")
    return arr


def _profile(value: object) -> Any:
    if callable(value):
        return value
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        arr = np.full(1, np.nan)
    if arr.ndim != 1 or arr.size not in (1, 2, 3) or not np.all(np.isfinite(arr)):
        raise ConfigurationError(
            f"VelocityInlet.profile must be a velocity (d finite numbers, m/s) or a callable "
            f"profile(x, t) -> (M, d), got {value!r:.80}")
    return arr


@attrs.frozen
class ParabolicProfile:
    """A channel's parabolic inflow ``u = 4 U_max y (H - y)/H²`` along ``direction``.

    ``y`` is the coordinate along ``axis`` measured from ``lo``; ``H`` the channel
    width (m). With ``ramp`` > 0 (s) the profile starts from rest and reaches
    ``U_max`` smoothly, scaled by ``(1 - cos(π t/ramp))/2`` for ``t < ramp``, so that a
    weakly compressible fluid is not hit by the pressure wave of an impulsive start.
    Called as ``profile(x (M, d), t) -> (M, d)``, m/s.
    """

    U_max: float = attrs.field(validator=finite)
    H: float = attrs.field(validator=positive)
    axis: int = attrs.field(default=1, validator=one_of((0, 1, 2)))
    direction: int = attrs.field(default=0, validator=one_of((0, 1, 2)))
    lo: float = attrs.field(default=0.0, validator=finite)
    ramp: float = attrs.field(default=0.0, validator=non_negative)

    def scale(self, t: float) -> float:
        """The ramp factor at time ``t`` (s), 0 to 1."""
        if self.ramp <= 0.0 or t >= self.ramp:
            return 1.0
        return 0.5 * (1.0 - math.cos(math.pi * max(t, 0.0) / self.ramp))

    def __call__(self, x: np.ndarray, t: float) -> np.ndarray:
        y = np.clip(x[:, self.axis] - self.lo, 0.0, self.H)
        out = np.zeros_like(x)
        out[:, self.direction] = 4.0 * self.U_max * self.scale(t) * y * (self.H - y) / self.H**2
        return out


@attrs.define(eq=False)
class OpenBoundary(BoundaryCondition):
    """A buffer of virtual particles beyond a flat face through which fluid crosses.

    Subclasses say what the buffer's particles carry (module docstring).

    Parameters
    ----------
    indices:
        The buffer's particles at the start (virtual, ``fluid = False``); each must lie
        in the buffer, ``-thickness <= (x - point)·normal < 0``. May be empty.
    point:
        A point on the face, (d,), m.
    normal:
        The face's normal pointing into the fluid, (d,) (normalised).
    thickness:
        Depth of the buffer, m: at least the kernel's support radius plus ``lag``.
    lag:
        How far (m) a particle may be past a threshold before the exchange is made
        (module docstring); 0 exchanges after every step in which a particle crossed.
    order:
        Degree of the least-squares fit of the fluid values at the mirror points (1 or 2).
    inset:
        The fluid's values are taken at least ``inset · h`` inside the face: a buffer
        particle closer to the face than that takes them at that distance (see
        :meth:`face_extension`).
    feeds:
        Whether the buffer feeds the domain (an inlet): its particles form a lattice
        carried into the domain, each one that crosses the face is replaced one buffer
        depth behind it, and fluid pushed back into the buffer is deleted (it would
        crowd the lattice and add to the inflow). An outlet's buffer (False) takes the
        fluid that crosses the face over and adds nothing.
    """

    runs = "compiled"
    carries_flow = True

    indices: np.ndarray = attrs.field(converter=_indices)
    point: np.ndarray = attrs.field(converter=_vector)
    normal: np.ndarray = attrs.field(converter=_vector)
    thickness: float = attrs.field(validator=positive)
    lag: float = attrs.field(default=0.0, kw_only=True, validator=non_negative)
    order: int = attrs.field(default=2, kw_only=True, validator=one_of((1, 2)))
    inset: float = attrs.field(default=0.5, kw_only=True, validator=non_negative)
    feeds: bool = attrs.field(default=True, kw_only=True, validator=boolean)
    #: Mirror points, their distances from the face, and the fit there (latest update).
    _mirror: np.ndarray | None = attrs.field(default=None, init=False, repr=False)
    _depth: np.ndarray | None = attrs.field(default=None, init=False, repr=False)
    _s: np.ndarray | None = attrs.field(default=None, init=False, repr=False)
    _fit: tuple[Any, ...] | None = attrs.field(default=None, init=False, repr=False)
    #: What the latest exchange did (old indices), for :meth:`renumber`.
    _pending: ParticleChange | None = attrs.field(default=None, init=False, repr=False)
    #: Kernel and smoothing length seen at the latest update (for fits between steps).
    _kernel: Any = attrs.field(default=None, init=False, repr=False)
    _h: float = attrs.field(default=0.0, init=False, repr=False)
    #: The buffer's velocities from the latest :meth:`set_velocity`.
    _velocity: np.ndarray | None = attrs.field(default=None, init=False, repr=False)
    #: The buffer's pressures and densities from the latest :meth:`set_pressure` (the
    #: density None where the equation of state has no inverse).
    _pressure: np.ndarray | None = attrs.field(default=None, init=False, repr=False)
    _density: np.ndarray | None = attrs.field(default=None, init=False, repr=False)

    def __attrs_post_init__(self) -> None:
        norm = float(np.linalg.norm(self.normal))
        if norm == 0.0:
            raise ConfigurationError(f"{type(self).__name__}.normal must not be zero")
        self.normal = self.normal / norm
        if self.point.shape != self.normal.shape:
            raise ConfigurationError(
                f"{type(self).__name__}: point {self.point.tolist()} and normal "
                f"{self.normal.tolist()} must have the same dimension")

    # ---- geometry ---------------------------------------------------------------------
    def signed_distance(self, x: np.ndarray) -> np.ndarray:
        """``(x - point)·normal`` (m): > 0 in the domain, < 0 in the buffer."""
        return (x - self.point) @ self.normal

    def prepare(self, particles: Particles) -> None:
        n, d = particles.n, particles.dim
        name = type(self).__name__
        if self.normal.size != d:
            raise ConfigurationError(
                f"{name}: point and normal must be {d} numbers for {d}-D particles, got "
                f"{self.normal.size}")
        idx = self.indices
        if idx.size:
            if idx.min() < 0 or idx.max() >= n:
                raise ConfigurationError(
                    f"{name}.indices must lie in [0, {n}), got values from {idx.min()} to "
                    f"{idx.max()}")
            if np.unique(idx).size != idx.size:
                raise ConfigurationError(f"{name}.indices contains duplicates")
            fluid = idx[particles.fluid[idx]]
            if fluid.size:
                raise ConfigurationError(
                    f"{name}: particle(s) {fluid[:10].tolist()} are fluid particles; a buffer "
                    "owns virtual (fluid = False) particles")
            s = self.signed_distance(particles.x[idx])
            tol = 1e-9 * self.thickness
            out = idx[(s >= tol) | (s < -self.thickness - tol)]
            if out.size:
                raise ConfigurationError(
                    f"{name}: particle(s) {out[:10].tolist()} lie outside the buffer "
                    f"-{self.thickness:g} m <= (x - point)·normal < 0 (point "
                    f"{self.point.tolist()}, normal {self.normal.tolist()})")

    # ---- fits at the mirror points ----------------------------------------------------
    def update(self, ctx: Evaluation) -> None:
        kernel, h = ctx.kernel, ctx.h
        reach = kernel.radius(h)
        if self.thickness < reach + self.lag - 1e-9 * reach:
            raise ConfigurationError(
                f"{type(self).__name__}.thickness = {self.thickness:.6g} m is less than the "
                f"kernel's support radius {reach:.6g} m plus lag {self.lag:.6g} m: fluid next "
                "to the face would see an empty part of its support")
        self._kernel, self._h = kernel, h
        p = ctx.particles
        x = p.x[self.indices]
        s = self.signed_distance(x)
        # The mirror point, but at least `inset` h inside: a fit at a point on the face is
        # an extrapolation from one side whose weights, fed back through the fluid next to
        # the face, make a mode that grows from step to step.
        depth = self.sample_depth(s, h)
        self._s, self._depth = s, depth
        self._mirror = x + (depth - s)[:, None] * self.normal
        self._fit = self._stencil(p, self._mirror, self.thickness + reach)

    def sample_depth(self, s: np.ndarray, h: float) -> np.ndarray:
        """Distances (m) inside the face at which the buffer particles at signed distances
        ``s`` (m, < 0) take the fluid's values: the mirror image ``-s``, but at least
        ``inset · h``."""
        return np.maximum(-s, self.inset * h)

    def _stencil(self, p: Particles, points: np.ndarray, depth: float) -> tuple[Any, ...]:
        """The fit at ``points`` from the fluid within ``depth`` of the face (quadratic, linear
        where that fails, a kernel average where that fails too)."""
        from ..sampling import fit_stencil

        kernel, h = self._kernel, self._h
        reach = kernel.radius(h)
        fl = np.flatnonzero(p.fluid)
        near = fl[self.signed_distance(p.x[fl]) < depth + reach]
        src = p.x[near]
        m = points.shape[0]
        if m == 0 or near.size == 0:
            return (near, None, None, np.zeros(m, dtype=bool), None)
        first = fit_stencil(points, src, kernel=kernel, h=h, radius=reach, order=self.order)
        ok = first.ok.copy()
        second = None
        if not ok.all() and self.order == 2:
            second = fit_stencil(points[~ok], src, kernel=kernel, h=h, radius=reach, order=1)
        # kernel averages, for points where no polynomial fit can be solved
        from scipy.spatial import cKDTree

        lonely = np.flatnonzero(~ok) if second is None else np.flatnonzero(~ok)[~second.ok]
        average = None
        if lonely.size:
            tree = cKDTree(src)
            rows = tree.query_ball_point(points[lonely], reach)
            average = []
            for q, js in zip(lonely, rows, strict=True):
                js = np.asarray(sorted(js), dtype=np.intp)
                if js.size:
                    w = kernel.W(np.linalg.norm(src[js] - points[q], axis=1), h)
                    if w.sum() > 0:
                        average.append((q, js, w / w.sum()))
        return (near, first, second, ok, average)

    def face_extension(self, face: float | np.ndarray, inside: np.ndarray) -> np.ndarray:
        """The linear field through the value ``face`` on the face and ``inside`` at the
        sample points, at the buffer particles: ``face + (face - inside) |s_b| / δ_b``
        (``δ_b`` the sample point's distance from the face, ``|s_b|`` the particle's).
        Exact for a field linear along the normal; ``2 face - inside`` at the mirror point."""
        assert self._depth is not None and self._s is not None
        ratio = -self._s / self._depth
        ratio = ratio.reshape((-1,) + (1,) * (np.ndim(inside) - 1))
        return face + (face - inside) * ratio

    def fluid_values(self, f: np.ndarray, fit: tuple[Any, ...] | None = None,
                     offset: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """``(values (M, k), found (M,))``: the field ``f`` (N, k) of all particles fitted at
        the mirror points (or at the points ``fit`` was made for); ``found`` is False where
        no fluid particle was in reach (values there are 0). With ``offset`` (M, d, m) the
        fitted field is continued linearly from each point by that displacement (value plus
        ``offset · ∇f``; a kernel average, the last resort, has no gradient)."""
        near, first, second, ok, average = self._fit if fit is None else fit
        f = np.asarray(f, dtype=float)
        if f.ndim == 1:
            f = f[:, None]
        m = ok.size
        out = np.zeros((m, f.shape[1]))
        found = ok.copy()
        if first is None:
            return out, found
        fs = f[near]

        def fitted(stencil: Any, rows: np.ndarray) -> np.ndarray:
            if offset is None:
                return stencil.apply(fs)
            val, grad = stencil.values_and_gradients(fs)
            return val + np.einsum("ma,mac->mc", offset[rows], grad)

        out[ok] = fitted(first, np.arange(m))[ok]
        if second is not None:
            sub = np.flatnonzero(~ok)
            vals = fitted(second, sub)
            out[sub[second.ok]] = vals[second.ok]
            found[sub[second.ok]] = True
        for q, js, w in average or ():
            out[q] = w @ fs[js]
            found[q] = True
        return out, found

    # ---- the buffer's values ------------------------------------------------------------
    def buffer_velocity(self, ctx: Evaluation) -> np.ndarray:
        """Velocities (M, d) of the buffer's particles, m/s."""
        raise NotImplementedError

    def buffer_pressure(self, ctx: Evaluation) -> np.ndarray:
        """Pressures (M,) of the buffer's particles, Pa."""
        raise NotImplementedError

    def set_velocity(self, ctx: Evaluation) -> None:
        if self.indices.size:
            v = self.buffer_velocity(ctx)
            ctx.particles.v[self.indices] = v
            # Kept for the drift: integrators restore every particle's velocity from the
            # start of the step (virtual particles get no acceleration), so the value in
            # the particle set is not the latest one.
            self._velocity = np.array(v, copy=True)

    def set_pressure(self, ctx: Evaluation) -> None:
        if not self.indices.size:
            return
        p = ctx.particles
        pb = self.buffer_pressure(ctx)
        p.p[self.indices] = pb
        self._pressure = np.array(pb, dtype=float, copy=True)
        self._density = None
        if ctx.eos.has_inverse:
            rho = ctx.eos.density(pb)
            p.rho[self.indices] = np.where(rho > 0, rho, ctx.eos.rho0)
            # Kept for the exchange, like the velocity: the integrators advance every
            # particle's density from its value at the start of the step (a virtual one
            # gets no rate), so between steps the particle set holds the buffer's density
            # of its creation, not the latest one.
            self._density = p.rho[self.indices].copy()

    def drift_velocity(self, particles: Particles) -> tuple[np.ndarray, np.ndarray] | None:
        # The buffer's particles move with the velocity of the latest evaluation.
        if not self.indices.size:
            return None
        return self.indices, self._latest_velocity(particles)

    def _latest_velocity(self, particles: Particles) -> np.ndarray:
        v = self._velocity
        if v is None or v.shape != (self.indices.size, particles.dim):
            return particles.v[self.indices].copy()
        return v.copy()

    # ---- particles crossing -----------------------------------------------------------------
    def between_steps(self, particles: Particles, t: float, dt: float) -> None:
        """Update what accumulates over time, before the exchange (default: nothing)."""

    def exchange(self, particles: Particles, t: float, dt: float) -> ParticleChange | None:
        self._pending = None
        own = self.indices
        if own.size:
            # the buffer's particles carry their latest velocity, pressure and density into
            # the state (and into the fluid, for those that cross: a particle released with
            # the density it was created with, not the flow's, enters as a column of wrong
            # pressure, a sound pulse at every release)
            particles.v[own] = self._latest_velocity(particles)
            if self._pressure is not None and self._pressure.shape == own.shape:
                particles.p[own] = self._pressure
            if self._density is not None and self._density.shape == own.shape:
                particles.rho[own] = self._density
        self.between_steps(particles, t, dt)
        x = particles.x
        s_own = self.signed_distance(x[own])
        fl = np.flatnonzero(particles.fluid)
        s_fl = self.signed_distance(x[fl])
        lag = self.lag
        due = (bool(np.any(s_own >= lag)) or bool(np.any(s_own < -self.thickness - lag))
               or bool(np.any(s_fl < -lag)))
        if not due:
            return None
        release = own[s_own >= 0.0]
        remove = own[s_own < -self.thickness]
        claim = fl[s_fl < 0.0]
        if self.feeds and claim.size:
            # fluid pushed back into an inlet's lattice leaves the run (booked as outflow)
            remove = np.union1d(remove, claim)
        add = None
        if release.size and self.feeds:
            p = particles
            # the released particle's place in the buffer is taken one buffer depth behind
            xn = x[release] - self.thickness * self.normal
            add = NewParticles(x=xn, v=p.v[release], m=p.m[release], rho=p.rho[release],
                               p=p.p[release])
        change = ParticleChange(release=release, claim=claim, remove=remove, add=add)
        if change.empty:
            return None
        self._pending = change
        return change

    def renumber(self, r: Renumbering, particles: Particles, added: np.ndarray) -> None:
        ch = self._pending
        self._pending = None
        own = self.indices
        if ch is None:
            self.indices = r.indices(own)
        else:
            gone = np.union1d(ch.release, ch.remove)
            stay = np.setdiff1d(own, gone, assume_unique=True)
            joined = np.setdiff1d(ch.claim, ch.remove, assume_unique=True)
            self.indices = np.sort(np.concatenate(
                [r.indices(stay), r.indices(joined), np.asarray(added, dtype=np.intp)]))
        self._fit = self._mirror = None
        self._velocity = self._pressure = self._density = None

    # ---- restart ------------------------------------------------------------------------
    def state_dict(self) -> dict[str, np.ndarray]:
        out = {"indices": self.indices.copy()}
        for key in ("velocity", "pressure", "density"):
            val = getattr(self, "_" + key)
            if val is not None:
                out[key] = val.copy()
        return out

    def load_state_dict(self, data: dict[str, np.ndarray]) -> None:
        if "indices" in data:
            self.indices = np.asarray(data["indices"], dtype=np.intp).reshape(-1)
        self._fit = self._mirror = None
        self._pending = None
        for key in ("velocity", "pressure", "density"):
            setattr(self, "_" + key,
                    np.array(data[key], dtype=float) if key in data else None)


@attrs.define(eq=False)
class VelocityInlet(OpenBoundary):
    """An inlet with a prescribed velocity: ``v_b = profile(x_b, t)``; the pressure is the
    fluid's at the mirror point (zero normal gradient).

    Parameters (besides :class:`OpenBoundary`'s)
    ---------------------------------------------
    profile:
        The velocity, m/s: d numbers, or a callable ``profile(x (M, d), t) -> (M, d)``
        (e.g. :class:`ParabolicProfile`), evaluated at the buffer particles' positions.
    """

    profile: Any = attrs.field(kw_only=True, converter=_profile)

    def prepare(self, particles: Particles) -> None:
        super().prepare(particles)
        if not callable(self.profile) and self.profile.shape != (particles.dim,):
            raise ConfigurationError(
                f"VelocityInlet.profile must be {particles.dim} numbers (m/s), got "
                f"{self.profile.tolist()}")

    def velocity_at(self, x: np.ndarray, t: float) -> np.ndarray:
        """The prescribed velocity at points ``x`` (M, d) and time ``t``, m/s."""
        if callable(self.profile):
            v = np.asarray(self.profile(x, t), dtype=float)
            if v.shape != x.shape or not np.all(np.isfinite(v)):
                raise ConfigurationError(
                    f"VelocityInlet.profile(x, t) must return finite velocities of shape "
                    f"{x.shape}, got shape {v.shape}")
            return v
        out = np.empty_like(x)
        out[:] = self.profile
        return out

    def buffer_velocity(self, ctx: Evaluation) -> np.ndarray:
        return self.velocity_at(ctx.particles.x[self.indices], ctx.t)

    def buffer_pressure(self, ctx: Evaluation) -> np.ndarray:
        p, found = self.fluid_values(ctx.particles.p)
        return np.where(found, p[:, 0], 0.0)

    def exchange(self, particles: Particles, t: float, dt: float) -> ParticleChange | None:
        change = super().exchange(particles, t, dt)
        if change is not None and change.add is not None and change.add.n:
            # the new particles start with the inflow velocity where they are
            change.add.v[...] = self.velocity_at(change.add.x, t)
        return change


@attrs.define(eq=False)
class PressureBoundary(OpenBoundary):
    """An opening at a prescribed pressure (inlet or outlet): ``p_b = 2 p_0 - p(x_m)``, so that
    the pressure is ``p_0`` on the face and a linear pressure field continues exactly; the
    velocity is the fluid's at the mirror point (zero normal gradient, exact for fully
    developed flow). Reflects sound (coefficient -1): see :class:`NonReflectingOutlet`.

    Parameters (besides :class:`OpenBoundary`'s)
    ---------------------------------------------
    pressure:
        ``p_0``, the pressure on the face, Pa.
    """

    pressure: float = attrs.field(default=0.0, kw_only=True, validator=finite)

    def buffer_velocity(self, ctx: Evaluation) -> np.ndarray:
        v, found = self.fluid_values(ctx.particles.v)
        keep = ctx.particles.v[self.indices]
        v = np.where(found[:, None], v, keep)
        # Only the normal component is continued: the flow crosses the face along its
        # normal (continuing the tangential one too feeds a growing transverse mode
        # through the fluid next to the face).
        return np.outer(v @ self.normal, self.normal)

    def buffer_pressure(self, ctx: Evaluation) -> np.ndarray:
        p, found = self.fluid_values(ctx.particles.p)
        return np.where(found, self.face_extension(self.pressure, p[:, 0]), self.pressure)


@attrs.define(eq=False)
class NonReflectingOutlet(OpenBoundary):
    """An outlet that lets sound waves leave: the buffer carries the outgoing characteristic
    and no incoming one (Lastiwka et al. 2009), about the reference pressure ``p_ref`` and
    the running mean ``Ū_n`` of the outflow velocity.

    With the fluid's values at the mirror point ``(v_f, p_f)``, the outward normal
    ``e = -normal``, ``u_f = v_f·e`` and the impedance ``Z = ρ0 c`` of the equation of
    state, the outgoing characteristic ``J = Z (u_f - Ū_n) + (p_f - p_ref)`` (the
    wave that travels out at ``u + c``) is kept and the incoming one set to zero, so

        p_b = p_ref + J/2,     u_b = Ū_n + J/(2 Z),

    and the tangential velocity is the fluid's. The fluid's values are not mirrored but
    continued linearly from the mirror point to the buffer particle (value plus the fitted
    gradient times the displacement): a mirror image would meet a leaving wave with its own
    reflection (a pulse measured 13 % reflected that way, 5 % with the linear continuation;
    tests/test_open_boundaries.py). A sound wave ``p' = Z u'`` arriving at the face meets
    buffer values that continue it, so, up to the continuation's error, nothing is
    reflected; a steady outflow relaxes towards ``p_ref`` on the face, slowly when
    ``relaxation`` is long (the mean follows the outflow only over that time). ``Ū_n`` is the mean
    of ``u_f`` over the last ``relaxation`` seconds (an exponential running mean updated
    after every step) at probe points on the face, one for each row of the buffer's
    initial particles; each buffer particle takes the nearest probe's. It must be long
    against the waves to let out and short against the changes of the flow itself.

    Parameters (besides :class:`OpenBoundary`'s)
    ---------------------------------------------
    pressure:
        ``p_ref``, Pa.
    relaxation:
        Time constant of the running mean, s.
    """

    pressure: float = attrs.field(default=0.0, kw_only=True, validator=finite)
    relaxation: float = attrs.field(default=0.1, kw_only=True, validator=positive)
    feeds: bool = attrs.field(default=False, kw_only=True, validator=boolean)
    _probes: np.ndarray | None = attrs.field(default=None, init=False, repr=False)
    _mean: np.ndarray | None = attrs.field(default=None, init=False, repr=False)
    _nearest: np.ndarray | None = attrs.field(default=None, init=False, repr=False)
    _state: tuple[np.ndarray, np.ndarray] | None = attrs.field(default=None, init=False,
                                                               repr=False)
    #: The buffer's drift velocity from the latest :meth:`set_velocity` (see
    #: :meth:`drift_velocity`).
    _drift: np.ndarray | None = attrs.field(default=None, init=False, repr=False)

    def prepare(self, particles: Particles) -> None:
        super().prepare(particles)
        if not self.indices.size:
            raise ConfigurationError(
                "NonReflectingOutlet needs the buffer's initial particles: its probes for "
                "the mean outflow velocity are placed on the face, one per row of them")
        x = particles.x[self.indices]
        face = x - self.signed_distance(x)[:, None] * self.normal
        scale = max(self.thickness, 1e-300)
        key = np.round(face / (1e-6 * scale)).astype(np.int64)
        _, first = np.unique(key, axis=0, return_index=True)
        self._probes = face[np.sort(first)]
        self._mean = None

    @property
    def probes(self) -> np.ndarray:
        """The probe points on the face, (P, d), m."""
        assert self._probes is not None
        return self._probes

    @property
    def mean_velocity(self) -> np.ndarray | None:
        """The running mean of the outward normal velocity at the probes, (P,), m/s."""
        return self._mean

    def _probe_velocity(self, p: Particles) -> np.ndarray:
        fit = self._stencil(p, self.probes, 0.0)
        v, found = self.fluid_values(p.v, fit)
        un = -(v @ self.normal)
        if self._mean is not None:
            un = np.where(found, un, self._mean)
        return np.where(found, un, 0.0)

    def between_steps(self, particles: Particles, t: float, dt: float) -> None:
        if self._kernel is None:
            return
        un = self._probe_velocity(particles)
        if self._mean is None:
            self._mean = un
            return
        w = min(1.0, dt / self.relaxation)
        self._mean = self._mean + w * (un - self._mean)

    def update(self, ctx: Evaluation) -> None:
        super().update(ctx)
        if self._mean is None:
            self._mean = self._probe_velocity(ctx.particles)
        from scipy.spatial import cKDTree

        x = ctx.particles.x[self.indices]
        face = x - self.signed_distance(x)[:, None] * self.normal
        self._nearest = (cKDTree(self.probes).query(face)[1].astype(np.intp) if len(x)
                         else np.zeros(0, np.intp))

    def _characteristic(self, ctx: Evaluation) -> tuple[np.ndarray, np.ndarray]:
        assert self._mean is not None and self._nearest is not None
        p = ctx.particles
        eos = ctx.eos
        # The fluid's pressure from its current density (the EOS runs after this hook).
        pf_all = eos.pressure(p.rho)
        # The characteristic's values continued linearly from the sample points to the
        # buffer particles: a wave leaving through the face continues into the buffer as it
        # would in the fluid (a mirror image of the field would meet the wave with its own
        # reflection).
        offset = p.x[self.indices] - self._mirror
        vals, found = self.fluid_values(np.column_stack([p.v, pf_all]), offset=offset)
        d = p.dim
        vf, pf = vals[:, :d], vals[:, d]
        e = -self.normal
        uf = vf @ e
        ubar = self._mean[self._nearest]
        Z = eos.rho0 * eos.c
        J = Z * (uf - ubar) + (pf - self.pressure)
        pb = self.pressure + 0.5 * J
        ub = ubar + 0.5 * J / Z
        vb = vf - np.outer(uf, e) + np.outer(ub, e)
        keep = p.v[self.indices]
        vb = np.where(found[:, None], vb, keep)
        pb = np.where(found, pb, self.pressure)
        return vb, pb

    def buffer_velocity(self, ctx: Evaluation) -> np.ndarray:
        vb, pb = self._characteristic(ctx)
        self._state = (vb, pb)
        self._drift = self._fluid_drift(ctx.particles, vb)
        return vb

    def _fluid_drift(self, p: Particles, vb: np.ndarray) -> np.ndarray:
        """The fluid's velocity along the normal at the sample points (the characteristic's
        ``vb`` where no fluid is in reach), (M, d), m/s."""
        vf, found = self.fluid_values(p.v)
        un = np.where(found, vf @ self.normal, vb @ self.normal)
        return np.outer(un, self.normal)

    def drift_velocity(self, particles: Particles) -> tuple[np.ndarray, np.ndarray] | None:
        """The buffer's particles move with the fluid's normal velocity at their sample
        points, not with the characteristic's ``u_b``: the buffer is filled by the fluid that
        crosses the face at the fluid's speed, and ``u_b`` differs from it by
        ``(p_f - p_ref)/(2 Z)`` and by half the departure from the running mean. Next to a
        wall, where the fluid is slow, that difference is of the fluid's own speed, and a
        buffer moving with ``u_b`` emptied its row next to the wall (then a fluid particle
        at the corner of the face and the wall went through the wall: DFG 2D-2 at
        D/Δ = 10, t = 12.3 s, docs/open_boundaries.md). Along the normal only, so that no
        buffer particle is carried into a wall."""
        if not self.indices.size:
            return None
        u = self._drift
        if u is None or u.shape != (self.indices.size, particles.dim):
            v = self._latest_velocity(particles)
            u = np.outer(v @ self.normal, self.normal)
        return self.indices, u.copy()

    def buffer_pressure(self, ctx: Evaluation) -> np.ndarray:
        if self._state is None or self._state[1].shape != self.indices.shape:
            self._state = self._characteristic(ctx)
        return self._state[1]

    def renumber(self, r: Renumbering, particles: Particles, added: np.ndarray) -> None:
        super().renumber(r, particles, added)
        self._state = None
        self._nearest = None
        self._drift = None

    def state_dict(self) -> dict[str, np.ndarray]:
        out = super().state_dict()
        if self._mean is not None:
            out["mean"] = self._mean.copy()
        return out

    def load_state_dict(self, data: dict[str, np.ndarray]) -> None:
        super().load_state_dict(data)
        self._mean = np.array(data["mean"], dtype=float) if "mean" in data else None
        self._state = None
        self._nearest = None
        self._drift = None  # from the first evaluation after the restart, before any drift



__all__ = ["NonReflectingOutlet", "OpenBoundary", "ParabolicProfile", "PressureBoundary",
           "VelocityInlet"]
