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

Moving walls
------------
Every treatment takes the same rigid-body motion (:class:`WallBoundary`): a
translation ``velocity`` V and an ``angular_velocity`` ω about the axis
through ``centre``, so the wall velocity at a point x is
``v_w(x) = V + ω × (x - c)`` (in 2-D ω is a number, the rotation about z).
ω may be a function of time, ``omega(t)`` (:class:`AngularPulse`: one short spin),
evaluated at every evaluation of the run.
This local velocity is what each treatment uses: :class:`FixedWall` gives it
to each virtual particle, :class:`AdamiWall` mirrors the fluid about it, and
:class:`ExtrapolatedWall` imposes it at each virtual particle's surface
point. ``moves`` says whether the wall's particles are displaced by it:

* ``moves=True`` (default): the virtual particles (and their surface points
  and normals) move rigidly with the body, and the centre with them. A
  rotating wall puts its particles back on the rigid motion fitted to them
  (Kabsch's least-squares rotation) at every evaluation, so the integrator's
  error along circular paths does not deform the body.
* ``moves=False``: velocity without displacement -- the surface slides along
  itself and stays where it is: a lid moving along its own plane, a cylinder
  spinning about its own axis. The particles keep their positions.

With a rotating wall, Adami et al.'s hydrostatic term uses the wall's
acceleration too, ``(g - a_w)·(x_w - x_f)`` with
``a_w = ω × (ω × (x_w - c)) + dω/dt × (x_w - c)`` (their eq. 27 with a moving wall).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, ClassVar

import attrs
import numba as nb
import numpy as np

from ..context import Evaluation
from ..errors import ConfigurationError
from ..forces import SurfaceQuadrature
from ..neighbours import CrossSearch
from ..particles import Particles, Renumbering
from ..validators import boolean, finite, non_negative, one_of, positive
from . import fitting
from .base import BoundaryCondition


def _index_array(value: object) -> np.ndarray:
    arr = np.asarray(value)
    if arr.ndim != 1 or arr.size == 0 or not np.issubdtype(arr.dtype, np.integer):
        raise ConfigurationError(
            f"wall indices must be a non-empty 1-D integer array, got {np.asarray(value)!r:.80}"
        )
    return arr.astype(np.intp)


def _vector(what: str) -> Callable[[object], np.ndarray | None]:
    """Converter for a wall's ``what`` (e.g. ``"velocity (m/s)"``): d finite numbers, or None
    (a text that reads as a number is not one)."""
    def convert(value: object) -> np.ndarray | None:
        if value is None:
            return None
        try:
            if isinstance(value, (str, bytes)):
                raise TypeError
            arr = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            arr = None
        if arr is None or arr.ndim != 1 or not np.all(np.isfinite(arr)):
            raise ConfigurationError(f"a wall's {what} must be d finite numbers, "
                                     f"got {value!r:.80}")
        return arr

    return convert


def _angular(value: object) -> Any:
    if value is None or callable(value):
        return value
    try:
        arr = np.atleast_1d(np.asarray(value, dtype=float))
    except (TypeError, ValueError):
        raise ConfigurationError(
            f"a wall's angular_velocity must be a number (2-D, rad/s about z) or 3 numbers "
            f"(3-D, rad/s), got {value!r:.80}") from None
    return arr


@attrs.frozen
class AngularPulse:
    """A wall's angular velocity that rises and falls once: ``ω(t) = peak sin²(π (t -
    start)/duration)`` for ``start <= t <= start + duration``, zero otherwise.

    ``peak`` in rad/s (2-D, counter-clockwise positive), ``start`` and ``duration`` in s.
    The sin² makes ω and its rate continuous at both ends, so the fluid gets no impulse.
    A short spin of a bluff body breaks the symmetry of its wake at once, where the
    round-off and the particles' disorder take seconds to (docs/open_boundaries.md).
    Called as ``pulse(t) -> ω`` (rad/s); :meth:`rate` is ``dω/dt`` (rad/s²).
    """

    peak: float = attrs.field(validator=finite)
    start: float = attrs.field(validator=non_negative)
    duration: float = attrs.field(validator=positive)

    def _phase(self, t: float) -> float | None:
        s = (t - self.start) / self.duration
        return None if s <= 0.0 or s >= 1.0 else math.pi * s

    def __call__(self, t: float) -> float:
        ph = self._phase(t)
        return 0.0 if ph is None else self.peak * math.sin(ph) ** 2

    def rate(self, t: float) -> float:
        """``dω/dt`` at ``t`` (s), rad/s²."""
        ph = self._phase(t)
        return 0.0 if ph is None else self.peak * math.pi / self.duration * math.sin(2 * ph)


def _cross(w: np.ndarray, r: np.ndarray) -> np.ndarray:
    """``ω × r`` for rows ``r`` (M, d): ω one number in 2-D (about z), three in 3-D."""
    if r.shape[1] == 2:
        return w[0] * np.column_stack([-r[:, 1], r[:, 0]])
    return np.cross(w, r)


def kabsch(ref: np.ndarray, cur: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The rigid motion that best maps points ``ref`` to ``cur`` (both (M, d)), by least squares.

    Returns ``(R, c_ref, c_cur)`` with ``cur ≈ c_cur + (ref - c_ref) Rᵀ``: the
    rotation of Kabsch (1976, Acta Cryst. A32:922) from the SVD of the
    cross-covariance, with the reflection removed.
    """
    c_ref, c_cur = ref.mean(axis=0), cur.mean(axis=0)
    H = (ref - c_ref).T @ (cur - c_cur)
    U, _, Vt = np.linalg.svd(H)
    D = np.eye(ref.shape[1])
    D[-1, -1] = np.sign(np.linalg.det(Vt.T @ U.T)) or 1.0
    return Vt.T @ D @ U.T, c_ref, c_cur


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
    """Common part of virtual-particle walls: the particles a wall owns and its rigid motion.

    The wall velocity at a point x is ``V + ω × (x - c)`` with ``c`` the
    current centre (:meth:`velocity_at`).

    Parameters
    ----------
    indices:
        Indices of the virtual particles this wall owns (they must not be fluid).
    velocity:
        Translation velocity V of the wall, shape (d,), m/s (default: at rest).
    angular_velocity:
        ω, rad/s: one number in 2-D (rotation about z, counter-clockwise
        positive), three in 3-D (the axis direction times the rate); or a callable
        ``omega(t) -> ω`` of the time t (s), evaluated at every evaluation (e.g.
        :class:`AngularPulse`), whose ``rate(t)`` method, if it has one, gives ``dω/dt``
        for the wall's acceleration. Default: none.
    centre:
        A point on the rotation axis, (d,), m (required with a non-zero ω).
    moves:
        True: the particles move with the wall (rigidly); False: the wall has
        the velocity but keeps its particles in place (a surface sliding
        along itself). See the module docstring.
    quadrature:
        Surface points with normals and lengths/areas
        (:class:`~pysph_lite.forces.SurfaceQuadrature`) over which the
        fluid's traction on this wall is integrated (None: no force is
        reported); they move with the wall.
    body:
        Name of the body this wall belongs to in ``forces.csv`` (walls of one
        name add up); by default ``wall<k>``, k its place among the boundaries.
    """

    indices: np.ndarray = attrs.field(converter=_index_array)
    velocity: np.ndarray | None = attrs.field(default=None,
                                               converter=_vector("velocity (m/s)"))
    angular_velocity: Any = attrs.field(default=None, kw_only=True, converter=_angular)
    centre: np.ndarray | None = attrs.field(default=None, kw_only=True,
                                             converter=_vector("centre (m)"))
    moves: bool = attrs.field(default=True, kw_only=True, validator=boolean)
    quadrature: SurfaceQuadrature | None = attrs.field(default=None, kw_only=True)
    body: str | None = attrs.field(default=None, kw_only=True)
    _pose: tuple[np.ndarray | None, np.ndarray, np.ndarray] | None = attrs.field(
        default=None, init=False, repr=False,
        on_setattr=attrs.setters.NO_OP)
    #: Whether ``indices`` changed since :meth:`prepare` (open boundaries renumber the
    #: particles): then they go into the checkpoint.
    _renumbered: bool = attrs.field(default=False, init=False, repr=False,
        on_setattr=attrs.setters.NO_OP)
    #: The hydrostatic term's g of a wall that does not rotate, with the body force it is of.
    _g: tuple[bytes, np.ndarray] | None = attrs.field(default=None, init=False, repr=False,
        on_setattr=attrs.setters.NO_OP)
    _x0: np.ndarray | None = attrs.field(default=None, init=False, repr=False,
        on_setattr=attrs.setters.NO_OP)
    _axis: np.ndarray | None = attrs.field(default=None, init=False, repr=False,
        on_setattr=attrs.setters.NO_OP)
    _R: np.ndarray | None = attrs.field(default=None, init=False, repr=False,
        on_setattr=attrs.setters.NO_OP)
    #: ω and dω/dt at the latest evaluation's time (rad/s, rad/s²); None without rotation.
    _omega: np.ndarray | None = attrs.field(default=None, init=False, repr=False,
        on_setattr=attrs.setters.NO_OP)
    _omega_rate: np.ndarray | None = attrs.field(default=None, init=False, repr=False,
        on_setattr=attrs.setters.NO_OP)
    _dim: int = attrs.field(default=2, init=False, repr=False, on_setattr=attrs.setters.NO_OP)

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
        self._dim = d
        w = self.angular_velocity
        self._omega = self._omega_rate = None
        if callable(w):
            self.at_time(0.0)
        elif w is not None:
            self._omega = self._checked_omega(w, "")
            self._omega_rate = np.zeros_like(self._omega)
            if not np.any(w):
                self.angular_velocity = w = self._omega = self._omega_rate = None
        if w is not None:
            if self.centre is None or self.centre.shape != (d,) \
                    or not np.all(np.isfinite(self.centre)):
                got = None if self.centre is None else self.centre.tolist()
                raise ConfigurationError(
                    f"{type(self).__name__}: a rotating wall needs centre, a point on the axis "
                    f"({d} finite numbers, m), got {got}")
        elif self.centre is not None and self.centre.shape != (d,):
            raise ConfigurationError(
                f"{type(self).__name__}.centre must be {d} numbers (m), got "
                f"{self.centre.tolist()}")
        if self.quadrature is not None and (
                not isinstance(self.quadrature, SurfaceQuadrature) or self.quadrature.dim != d):
            raise ConfigurationError(
                f"{type(self).__name__}.quadrature must be a {d}-D SurfaceQuadrature, got "
                f"{self.quadrature!r:.80}")
        if self.body is not None and (not isinstance(self.body, str) or not self.body):
            raise ConfigurationError(
                f"{type(self).__name__}.body must be a non-empty name, got {self.body!r}")
        self._g = None
        self._x0 = particles.x[self.indices].copy()
        self._pose = None
        self._axis = None if self.centre is None else self.centre.copy()
        self._R = None

    def _checked_omega(self, w: object, when: str) -> np.ndarray:
        d = self._dim
        want = 1 if d == 2 else 3
        try:
            arr = np.atleast_1d(np.asarray(w, dtype=float))
        except (TypeError, ValueError):
            arr = np.full(0, np.nan)
        if arr.shape != (want,) or not np.all(np.isfinite(arr)):
            raise ConfigurationError(
                f"{type(self).__name__}.angular_velocity{when} must be "
                f"{'one number (rad/s about z)' if d == 2 else '3 numbers (rad/s)'} in "
                f"{d}-D, got {w!r:.80}")
        return arr

    def at_time(self, t: float) -> None:
        """Set ω (and dω/dt) to their values at time ``t`` (s) when ω is a function of time;
        called at every evaluation, before the wall's velocity is used."""
        w = self.angular_velocity
        if not callable(w):
            return
        self._omega = self._checked_omega(w(t), f"({t:g})")
        rate = getattr(w, "rate", None)
        self._omega_rate = (np.zeros_like(self._omega) if rate is None
                            else self._checked_omega(rate(t), f".rate({t:g})"))

    @property
    def rotating(self) -> bool:
        """Whether the wall has an angular velocity (non-zero, or a function of time)."""
        return self.angular_velocity is not None

    @property
    def omega(self) -> np.ndarray | None:
        """ω at the latest evaluation, rad/s (None: no rotation)."""
        return self._omega

    @property
    def uniform(self) -> bool:
        """Whether the wall velocity is the same everywhere (no rotation)."""
        return not self.rotating

    def follow(self, particles: Particles) -> np.ndarray | None:
        """Find the wall's current rigid pose and put its particles on it; the rotation
        from the reference (prepare-time) positions, or None if nothing rotates.

        Only a wall that rotates and moves does anything: its particles are fitted
        (:func:`kabsch`) and reset to the fitted rigid motion, and the centre is
        carried with them. Called at each evaluation from :meth:`update`.
        """
        if not self.moves:
            return None
        assert self._x0 is not None
        if not self.rotating:
            if self.quadrature is not None and self.indices.size:
                # A rigid translation: every particle is displaced as the first one.
                c0 = self._pose[1] if self._pose is not None else self._x0.mean(axis=0)
                self._pose = (None, c0,
                              c0 + (particles.x[self.indices[0]] - self._x0[0]))
            return None
        assert self.centre is not None
        x = particles.x[self.indices]
        R, c0, c = kabsch(self._x0, x)
        particles.x[self.indices] = c + (self._x0 - c0) @ R.T
        self._axis = c + (self.centre - c0) @ R.T
        self._R = R
        self._pose = (R, c0, c)
        return R

    def current_quadrature(self) -> SurfaceQuadrature | None:
        """:attr:`quadrature` where the wall is at the latest evaluation."""
        if self.quadrature is None or not self.moves or self._pose is None:
            return self.quadrature
        R, c0, c = self._pose
        return self.quadrature.moved(R, c0, c)

    def velocity_at(self, x: np.ndarray) -> np.ndarray:
        """Wall velocity ``V + ω × (x - c)`` at points ``x`` (M, d), m/s, shape (M, d)."""
        assert self.velocity is not None
        x = np.asarray(x, dtype=float)
        out = np.empty_like(x)
        out[:] = self.velocity
        if self.rotating:
            assert self._axis is not None and self._omega is not None
            out += _cross(self._omega, x - self._axis)
        return out

    def acceleration_at(self, x: np.ndarray) -> np.ndarray:
        """Acceleration of the wall material at ``x`` (M, d), m/s²: the centripetal
        ``ω × (ω × (x - c))`` plus ``dω/dt × (x - c)`` (zero without rotation)."""
        x = np.asarray(x, dtype=float)
        if not self.rotating:
            return np.zeros_like(x)
        assert self._axis is not None and self._omega is not None
        w, r = self._omega, x - self._axis
        out = _cross(w, _cross(w, r))
        if self._omega_rate is not None and np.any(self._omega_rate):
            out += _cross(self._omega_rate, r)
        return out

    def _gravity(self, ctx: Evaluation) -> np.ndarray:
        """Body force less the wall's acceleration at its virtual particles (M, d), m/s²:
        the ``g`` of the hydrostatic term in the wall's frame."""
        shape = (self.indices.size, ctx.particles.dim)
        if not self.rotating:  # one value for all, kept while the body force stays
            key = ctx.body_force.tobytes()
            if self._g is None or self._g[0] != key or self._g[1].shape != shape:
                g = np.empty(shape)
                g[:] = ctx.body_force
                self._g = (key, g)
            return self._g[1]
        g = np.empty(shape)
        g[:] = ctx.body_force
        g -= self.acceleration_at(ctx.particles.x[self.indices])
        return g

    def update(self, ctx: Evaluation) -> None:
        self.at_time(ctx.t)
        self.follow(ctx.particles)

    def renumber(self, r: Renumbering, particles: Particles, added: np.ndarray) -> None:
        # The wall's own particles are never deleted; the searches around them are rebuilt.
        self.indices = r.indices(self.indices)
        self._renumbered = True
        if hasattr(self, "_search"):
            self._search = None

    def state_dict(self) -> dict[str, np.ndarray]:
        return {"indices": self.indices.copy()} if self._renumbered else {}

    def load_state_dict(self, data: dict[str, np.ndarray]) -> None:
        if "indices" in data:
            idx = np.asarray(data["indices"], dtype=np.intp)
            if idx.shape != self.indices.shape:
                raise ConfigurationError(
                    f"{type(self).__name__}: the saved wall has {idx.size} particles, this one "
                    f"{self.indices.size}: the state belongs to another configuration")
            self.indices = idx
            self._renumbered = True

    # ---- distributed runs (pysph_lite.parallel) ------------------------------------------
    #: Constructor arguments holding one position per virtual particle that moves with the
    #: wall (shifted with it when the wall is split between processes).
    member_points: ClassVar[tuple[str, ...]] = ("surface_points",)

    def reach(self, support: float) -> float:
        """How far from its virtual particles this wall's hooks read other particles, m.

        ``support`` is the kernel's support radius. The default covers a fit around
        each particle's surface point ``s`` within ``radius · support`` of it (the
        attribute ``radius``, if the wall has one) and a mirror point ``2 s - x``: twice
        the deepest particle's distance to its surface point plus the fit radius. A
        distributed run keeps copies of other processes' particles that far around the
        virtual particles it owns.
        """
        depth = 0.0
        sp = getattr(self, "surface_points", None)
        if isinstance(sp, np.ndarray) and self._x0 is not None and sp.shape == self._x0.shape:
            depth = float(np.max(np.linalg.norm(sp - self._x0, axis=1)))
        factor = max(1.0, float(getattr(self, "radius", 1.0)))
        return 2.0 * depth + factor * support

    def restricted(self, members: np.ndarray, indices: np.ndarray, particles: Particles
                   ) -> WallBoundary:
        """This wall for the part of a distributed run that owns its virtual particles
        ``members`` (positions in :attr:`indices`), which sit at ``indices`` of
        ``particles``: a new wall of the same class, prepared for ``particles``.

        Constructor arrays with one row per virtual particle are cut to ``members``
        (those of :attr:`member_points` moved by the wall's displacement so far); the
        surface quadrature stays with the whole wall (forces are computed from the
        gathered particles). A rotating wall is refused: its rigid-body fit needs all of
        its particles at once.
        """
        if self.rotating:
            raise ConfigurationError(
                f"{type(self).__name__}: a rotating wall cannot be split between the "
                "processes of a distributed run (its rigid-body fit needs all its particles "
                "at once); run it serially")
        m = self.indices.size
        changes: dict[str, object] = {"indices": indices, "quadrature": None}
        shift = None
        if self.moves and self._x0 is not None:
            shift = particles.x[indices] - self._x0[members]
        skip = {"indices", "velocity", "centre", "angular_velocity", "quadrature"}
        for f in attrs.fields(type(self)):
            name = getattr(f, "alias", None) or f.name.lstrip("_")
            if not f.init or name in skip:
                continue
            value = getattr(self, f.name)
            if isinstance(value, np.ndarray) and value.ndim >= 1 and value.shape[0] == m:
                part = value[members]
                if name in self.member_points and shift is not None and np.any(shift):
                    part = part + shift
                changes[name] = part
        new = attrs.evolve(self, **changes)
        new.prepare(particles)
        return new

    def drift_velocity(self, particles: Particles) -> tuple[np.ndarray, np.ndarray] | None:
        assert self.velocity is not None
        if not self.moves:
            return None
        if self.uniform:
            return self.indices, self.velocity
        return self.indices, self.velocity_at(particles.x[self.indices])


@attrs.define(eq=False)
class FixedWall(WallBoundary):
    """Virtual particles with the wall's velocity and their initial density (seed paper).

    The virtual particles' pressure is what the EOS gives for that density;
    with a strain-rate viscosity their strain rate comes from eq. (13) like
    any other particle's (pairs of two virtual particles, at one velocity,
    add exactly nothing to it, so the neighbour lists leave them out).
    """

    runs = "numpy (whole arrays)"

    _rho: np.ndarray | None = attrs.field(default=None, init=False, repr=False,
        on_setattr=attrs.setters.NO_OP)

    def prepare(self, particles: Particles) -> None:
        super().prepare(particles)
        self._rho = particles.rho[self.indices].copy()

    @property
    def virtual_pairs(self) -> bool:  # type: ignore[override]
        """Pairs of two virtual particles add nothing at one velocity; a rotating wall's
        virtual particles differ in velocity, so their pairs count."""
        return self.rotating

    def state_dict(self) -> dict[str, np.ndarray]:
        out = super().state_dict()
        if self._rho is not None:
            out["rho"] = self._rho.copy()
        return out

    def load_state_dict(self, data: dict[str, np.ndarray]) -> None:
        super().load_state_dict(data)
        if "rho" in data:
            self._rho = np.array(data["rho"], dtype=float)

    def set_velocity(self, ctx: Evaluation) -> None:
        if self.uniform:
            ctx.particles.v[self.indices] = self.velocity
        else:
            ctx.particles.v[self.indices] = self.velocity_at(ctx.particles.x[self.indices])

    def set_pressure(self, ctx: Evaluation) -> None:
        ctx.particles.rho[self.indices] = self._rho
        ctx.particles.p[self.indices] = ctx.eos.pressure(self._rho)


_jit = nb.njit(cache=True, nogil=True, error_model="numpy")


@nb.njit(cache=True, nogil=True, inline="always")
def _has_normal(normal, w_):
    """Whether wall particle ``w_`` has a normal (a zero row means unknown)."""
    for c in range(normal.shape[1]):  # noqa: SIM110 - numba compiles the loop, not any()
        if normal[w_, c] != 0.0:
            return True
    return False


@_jit
def _hydrostatic_sums(k, f, weight, x_wf, normal, rho, p, g, nw):
    """Adami et al. (2012) eq. (27): ``Σ_f w (p_f + ρ_f g·(x_w - x_f))`` and ``Σ_f w`` per
    wall particle ``k`` (index into the wall's own list); ``g`` (nw, d) is each wall
    particle's body force less its own acceleration.

    With a per-wall-particle unit ``normal`` only the wall-normal part of the
    body force enters, ``ρ_f (g·n)(n·(x_w - x_f))``; where the normal is zero
    (unknown) the full ``g·(x_w - x_f)`` is used.
    """
    d = x_wf.shape[1]
    num = np.zeros(nw)
    den = np.zeros(nw)
    for q in range(k.shape[0]):
        w_ = k[q]
        fi = f[q]
        if _has_normal(normal, w_):
            gn = 0.0
            nx = 0.0
            for c in range(d):
                gn += g[w_, c] * normal[w_, c]
                nx += normal[w_, c] * x_wf[q, c]
            hydro = rho[fi] * gn * nx
        else:
            s = 0.0
            for c in range(d):
                s += g[w_, c] * x_wf[q, c]
            hydro = rho[fi] * s
        num[w_] += weight[q] * (p[fi] + hydro)
        den[w_] += weight[q]
    return num, den


@_jit
def _weighted_velocity(k, f, weight, v, nw):
    """``Σ_f w v_f`` and ``Σ_f w`` per wall particle."""
    d = v.shape[1]
    num = np.zeros((nw, d))
    den = np.zeros(nw)
    for q in range(k.shape[0]):
        w_ = k[q]
        for c in range(d):
            num[w_, c] += weight[q] * v[f[q], c]
        den[w_] += weight[q]
    return num, den


@_jit
def _separations(k, f, xw, x, box_len, out):
    """``out[q] = x_w[k[q]] - x[f[q]]`` (nearest periodic image); returns the distances."""
    d = x.shape[1]
    r = np.empty(k.shape[0])
    for q in range(k.shape[0]):
        s2 = 0.0
        for c in range(d):
            t = xw[k[q], c] - x[f[q], c]
            L = box_len[c]
            if L > 0.0:
                if t > 0.5 * L:
                    t -= L
                elif t < -0.5 * L:
                    t += L
            out[q, c] = t
            s2 += t * t
        r[q] = np.sqrt(s2)
    return r


def _set_pressure_and_density(ctx: Evaluation, owned: np.ndarray, num: np.ndarray,
                              den: np.ndarray) -> None:
    p = ctx.particles
    if den.size and _all_positive(den):  # every virtual particle has fluid in reach
        pw = num / den
        if ctx.eos.has_inverse:
            rho = np.asarray(ctx.eos.density(pw), dtype=float)
            if rho.shape != pw.shape:  # an EOS may give one value for all
                rho = np.broadcast_to(rho, pw.shape).copy()
            _store_pressure_density(owned, pw, rho, ctx.eos.rho0, p.p, p.rho)
        else:
            p.p[owned] = pw
        return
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
    pressure ``p_w = Σ_f (p_f + ρ_f (g - a_w)·(x_w - x_f)) W_wf / Σ_f W_wf``
    (eq. 27), density from the inverse EOS; ``v_wall`` and ``a_w`` are the
    wall's velocity and acceleration at the virtual particle. The sums run
    over the fluid particles within the kernel support of each virtual
    particle, found by the wall's own search.
    """

    runs = "compiled"

    _pairs: tuple[np.ndarray, ...] | None = attrs.field(default=None, init=False, repr=False,
        on_setattr=attrs.setters.NO_OP)
    _search: CrossSearch | None = attrs.field(default=None, init=False, repr=False,
        on_setattr=attrs.setters.NO_OP)

    def update(self, ctx: Evaluation) -> None:
        self.at_time(ctx.t)
        self.follow(ctx.particles)
        p = ctx.particles
        rc = ctx.kernel.radius(ctx.h)
        if self._search is None:
            self._search = CrossSearch(rc, 0.1 * rc, ctx.box)
        fluid_idx = ctx.flow_index
        xw = p.x[self.indices]
        k, fl = self._search.candidates(xw, p.x[fluid_idx])
        f = fluid_idx[fl]
        dx = np.empty((k.size, p.dim))
        r = _separations(k, f, xw, p.x, ctx.box.length, dx)
        self._pairs = (k, f, ctx.kernel.W(r, ctx.h), dx)

    def set_velocity(self, ctx: Evaluation) -> None:
        assert self._pairs is not None and self.velocity is not None
        k, f, W, _ = self._pairs
        num, den = _weighted_velocity(k, f, W, ctx.particles.v, self.indices.size)
        safe = np.where(den > 0, den, 1.0)[:, None]
        vw = (self.velocity if self.uniform
              else self.velocity_at(ctx.particles.x[self.indices]))
        ghost = np.where(den[:, None] > 0, 2.0 * vw - num / safe, vw)
        ctx.particles.v[self.indices] = ghost

    def set_pressure(self, ctx: Evaluation) -> None:
        assert self._pairs is not None
        k, f, W, dx = self._pairs
        p = ctx.particles
        num, den = _hydrostatic_sums(k, f, W, dx, np.zeros((self.indices.size, p.dim)), p.rho,
                                     p.p, self._gravity(ctx),
                                     self.indices.size)
        _set_pressure_and_density(ctx, self.indices, num, den)


@_jit
def _ghost_velocity(b, y, foot_of, v_wall, widx, v):
    """v[w] = v_wall + yᵀ b of the particle's foot, for the wall's virtual particles
    (``v_wall`` (nw, d): the wall velocity at each one's surface point)."""
    nw, nb_ = y.shape
    d = v.shape[1]
    for w_ in range(nw):
        a = foot_of[w_]
        for c in range(d):
            s = v_wall[w_, c]
            for r in range(nb_):
                s += y[w_, r] * b[a, r, c]
            v[widx[w_], c] = s


@_jit
def _extrapolated_velocity(k, f, wphi, v, v_feet, b, y, foot_of, v_wall, widx):
    """The fit's moments of the flow velocities into ``b`` (:func:`fitting.foot_moments_into`),
    then :func:`_ghost_velocity` from them: one call for :meth:`ExtrapolatedWall.set_velocity`."""
    fitting.foot_moments_into(k, f, wphi, v, v_feet, b)
    _ghost_velocity(b, y, foot_of, v_wall, widx, v)


@_jit
def _store_pressure_density(owned, pw, rho, rho0, p, rho_out):
    """``p[owned] = pw`` and ``rho_out[owned] = rho`` where it is > 0, else ``rho0``."""
    for a in range(owned.shape[0]):
        i = owned[a]
        p[i] = pw[a]
        rho_out[i] = rho[a] if rho[a] > 0.0 else rho0


@_jit
def _all_positive(a):
    """Whether every entry of ``a`` is > 0 (True for none)."""
    for i in range(a.shape[0]):  # noqa: SIM110 - numba compiles the loop, not all()
        if not a[i] > 0.0:
            return False
    return True


@_jit
def _ghost_gradient(b, Y, foot_of, inv_h, widx, G):
    """G[w, k, l] = Σ_r Y[w, r, k] b[foot, r, l] / h for the wall's virtual particles."""
    nw, nb_, d = Y.shape
    for w_ in range(nw):
        a = foot_of[w_]
        for kk in range(d):
            for ll in range(d):
                s = 0.0
                for r in range(nb_):
                    s += Y[w_, r, kk] * b[a, r, ll]
                G[widx[w_], kk, ll] = s * inv_h


@_jit
def _foot_pressure(k, f, weight, q, h, rho, p, nfeet):
    """Per foot ``Σ w``, ``Σ w p_f``, ``Σ w ρ_f`` and ``Σ w ρ_f (s - x_f)`` (m)."""
    P, d = q.shape
    den = np.zeros(nfeet)
    sp = np.zeros(nfeet)
    sr = np.zeros(nfeet)
    srv = np.zeros((nfeet, d))
    for m in range(P):
        a = k[m]
        wt = weight[m]
        rf = rho[f[m]]
        den[a] += wt
        sp[a] += wt * p[f[m]]
        sr[a] += wt * rf
        for c in range(d):
            srv[a, c] -= wt * rf * h * q[m, c]
    return den, sp, sr, srv


@_jit
def _wall_pressure(den, sp, sr, srv, foot_of, to_foot, normal, g):
    """Adami et al. (2012) eq. (27) per virtual particle from its foot's sums: the weighted
    fluid pressure plus ``ρ g·(x_w - x_f)`` (only its wall-normal part where the normal is
    known), with ``x_w - x_f = (x_w - s) + (s - x_f)``; ``to_foot = s - x_w``."""
    nw, d = normal.shape
    num = np.empty(nw)
    out_den = np.empty(nw)
    for w_ in range(nw):
        a = foot_of[w_]
        if _has_normal(normal, w_):
            gn = 0.0
            nd = 0.0
            nv = 0.0
            for c in range(d):
                gn += g[w_, c] * normal[w_, c]
                nd -= normal[w_, c] * to_foot[w_, c]
                nv += normal[w_, c] * srv[a, c]
            num[w_] = sp[a] + gn * (nd * sr[a] + nv)
        else:
            s = sp[a]
            for c in range(d):
                s += g[w_, c] * (sr[a] * (-to_foot[w_, c]) + srv[a, c])
            num[w_] = s
        out_den[w_] = den[a]
    return num, out_den


@_jit
def _fitted_wall_pressure(k, f, weight, q, h, rho, p, nfeet, foot_of, to_foot, normal, g):
    """:func:`_wall_pressure` from the sums of :func:`_foot_pressure`, in one call."""
    den, sp, sr, srv = _foot_pressure(k, f, weight, q, h, rho, p, nfeet)
    return _wall_pressure(den, sp, sr, srv, foot_of, to_foot, normal, g)


@_jit
def _foot_laplacian(chol, ok, exps, inv_h):
    """Per surface point ``z = A⁻¹ ℓ``, zero where there is no fit: ``ℓ_r = 2/h²`` for the
    monomials q_k² (0 otherwise), so that ``zᵀ b`` is the Laplacian of the fitted
    polynomial there (``b`` the fit's moments, as in :func:`_foot_moments`)."""
    nfeet, nb_, _ = chol.shape
    d = exps.shape[1]
    z = np.zeros((nfeet, nb_))
    rhs = np.empty(nb_)
    for a in range(nfeet):
        if not ok[a]:
            continue
        for r in range(nb_):
            square = False
            total = 0
            for k in range(d):
                total += exps[r, k]
                if exps[r, k] == 2:
                    square = True
            rhs[r] = 2.0 * inv_h * inv_h if (square and total == 2) else 0.0
        L = chol[a]
        for i in range(nb_):
            t = rhs[i]
            for m in range(i):
                t -= L[i, m] * rhs[m]
            rhs[i] = t / L[i, i]
        for i in range(nb_ - 1, -1, -1):
            t = rhs[i]
            for m in range(i + 1, nb_):
                t -= L[m, i] * rhs[m]
            rhs[i] = t / L[i, i]
        for r in range(nb_):
            z[a, r] = rhs[r]
    return z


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
        Fit radius in units of the kernel support radius. The virtual particles lie up to
        a support deep in the wall, outside the fitted data, and the extrapolation
        multiplies the fluid's particle-scale noise by the norm of its weights: on a
        lattice next to a flat wall with the Wendland C2 kernel at ``h = 1.5 Δ``, the
        quadratic fit over one support (13 fluid particles for 5 coefficients) multiplies
        independent noise by 6 (rms) at 1.5 Δ deep, over 1.5 supports (30 particles) by
        2. With one support the noise fed back through the virtual particles grew into a
        particle-scale oscillation along the plates of a channel with a cylinder in a
        flow ramped from rest (the DFG benchmark at D/Δ = 10, from t ≈ 1 s to divergence
        at 2.4 s); with 1.5 supports it did not. A wider fit resolves a curved wall less
        well, though: the periodic cylinder array at n = 20 (cylinder radius 5 Δ) gives
        K 1.4 % low with 1.5 supports, 0.04 % with one, so the default stays 1.
    ghost_velocity:
        ``"extrapolated"``: virtual particles carry the fitted velocity (default);
        ``"wall"``: they carry the wall velocity (as :class:`FixedWall`), while
        the fit still supplies pressure and velocity gradient.
    ghost_gradient:
        ``"extrapolated"``: with a strain-rate viscosity, virtual particles get
        the gradient of the fitted polynomial (default); ``"sph"``: they keep
        the SPH estimate (eq. 13) from their neighbours' velocities.
    pressure:
        ``"hydrostatic"`` (default): the hydrostatic term above, which takes
        ``∂p/∂n = ρ (g - a_w)·n`` at the wall; ``"momentum"``: the wall-normal
        momentum balance with the viscous term, ``∂p/∂n = ρ (g - a_w)·n + μ
        n·∇²v``, ``∇²v`` from the same quadratic fit at the surface point
        (needs ``order = 2``). The two agree where the viscous stress has no
        wall-normal divergence -- a flat wall, or a flow along the wall (the
        channels, the pipe) -- but in Stokes flow past a body the viscous term
        is as large as the body force, and without it the pressure in the
        last spacing before the wall is off by that much (the wall's
        pressure force with it).
    """

    runs = "compiled"

    surface_points: np.ndarray = attrs.field(kw_only=True, converter=_points)
    order: int = attrs.field(default=2, kw_only=True, validator=one_of((1, 2)))
    radius: float = attrs.field(default=1.0, kw_only=True, validator=positive)
    ghost_velocity: str = attrs.field(default="extrapolated", kw_only=True,
                                      validator=one_of(("extrapolated", "wall")))
    ghost_gradient: str = attrs.field(default="extrapolated", kw_only=True,
                                      validator=one_of(("extrapolated", "sph")))
    pressure: str = attrs.field(default="hydrostatic", kw_only=True,
                                validator=one_of(("hydrostatic", "momentum")))
    _offset: np.ndarray | None = attrs.field(default=None, init=False, repr=False,
        on_setattr=attrs.setters.NO_OP)
    _normal: np.ndarray | None = attrs.field(default=None, init=False, repr=False,
        on_setattr=attrs.setters.NO_OP)
    _fit_fn: object = attrs.field(default=None, init=False, repr=False,
        on_setattr=attrs.setters.NO_OP)
    _search: CrossSearch | None = attrs.field(default=None, init=False, repr=False,
        on_setattr=attrs.setters.NO_OP)
    #: Virtual particles that share a surface point (the layers under one foot of the wall)
    #: share its fit: one representative per foot, and each particle's foot.
    _feet: np.ndarray | None = attrs.field(default=None, init=False, repr=False,
        on_setattr=attrs.setters.NO_OP)
    _foot_of: np.ndarray | None = attrs.field(default=None, init=False, repr=False,
        on_setattr=attrs.setters.NO_OP)
    #: Fit of the latest update: pairs (foot, fluid), weights, w φ, per-particle solves.
    _fit: tuple[np.ndarray, ...] | None = attrs.field(default=None, init=False, repr=False,
        on_setattr=attrs.setters.NO_OP)
    #: Surface points, normals and wall velocity there at the latest evaluation; the
    #: offsets ``s - x_w`` and the wall velocity at the feet.
    _surface: tuple[np.ndarray, np.ndarray, np.ndarray] | None = attrs.field(
        default=None, init=False, repr=False,
        on_setattr=attrs.setters.NO_OP)
    _to_foot: np.ndarray | None = attrs.field(default=None, init=False, repr=False,
        on_setattr=attrs.setters.NO_OP)
    _v_feet: np.ndarray | None = attrs.field(default=None, init=False, repr=False,
        on_setattr=attrs.setters.NO_OP)
    #: Per surface point, ``A⁻¹ ℓ`` with ``ℓ·c = ∇²`` of the fitted polynomial
    #: (``pressure="momentum"``).
    _laplacian: np.ndarray | None = attrs.field(default=None, init=False, repr=False,
        on_setattr=attrs.setters.NO_OP)
    #: A wall at rest: ``((h, velocity, moves, rotating), feet, (x_w - s)/h, the fit's
    #: constants)``, from the first update.
    _static: tuple[Any, ...] | None = attrs.field(
        default=None, init=False, repr=False, on_setattr=attrs.setters.NO_OP)
    #: The fit's fluid particles for the current candidate list and flow particles:
    #: ``(list, flow indices, indices)``.
    _sources: tuple[np.ndarray, np.ndarray, np.ndarray] | None = attrs.field(
        default=None, init=False, repr=False, on_setattr=attrs.setters.NO_OP)
    #: ``(evaluation, moments)`` of the latest :meth:`_moments`.
    _moment_cache: tuple[Evaluation, np.ndarray] | None = attrs.field(
        default=None, init=False, repr=False, on_setattr=attrs.setters.NO_OP)
    #: Where the fit is written (:meth:`_fit_arrays`).
    _fit_out: tuple[np.ndarray, ...] | None = attrs.field(default=None, init=False, repr=False,
        on_setattr=attrs.setters.NO_OP)
    #: Where the moments are written (one array, rewritten at every evaluation).
    _b: np.ndarray | None = attrs.field(default=None, init=False, repr=False,
        on_setattr=attrs.setters.NO_OP)

    @property
    def virtual_pairs(self) -> bool:  # type: ignore[override]
        """Pairs of two virtual particles matter only to an SPH velocity gradient of
        non-uniform virtual velocities (``ghost_gradient="sph"``); pressure and density
        come from the fit (or of a rotating wall's differing velocities)."""
        return self.ghost_gradient == "sph" and (self.ghost_velocity != "wall" or self.rotating)

    def prepare(self, particles: Particles) -> None:
        super().prepare(particles)
        self._static = self._sources = self._moment_cache = None
        self._fit_out = self._b = None  # sized for this order
        d = particles.dim
        if self.surface_points.shape != (self.indices.size, d):
            raise ConfigurationError(
                f"ExtrapolatedWall.surface_points must have shape {(self.indices.size, d)}, "
                f"got {self.surface_points.shape}"
            )
        if self.pressure == "momentum" and self.order != 2:
            raise ConfigurationError(
                f"ExtrapolatedWall: pressure='momentum' takes ∇²v from the quadratic fit; it "
                f"needs order = 2, got order = {self.order}")
        self._offset = self.surface_points - particles.x[self.indices]
        depth = np.linalg.norm(self._offset, axis=1)
        self._normal = np.zeros_like(self._offset)
        deep = depth > 0
        self._normal[deep] = self._offset[deep] / depth[deep, None]
        self._search = None
        self._fit_fn = None
        _, first, inverse = np.unique(self.surface_points, axis=0, return_index=True,
                                      return_inverse=True)
        self._feet = first.astype(np.intp)
        self._foot_of = inverse.reshape(-1).astype(np.intp)

    def state_dict(self) -> dict[str, np.ndarray]:
        out = super().state_dict()
        if self._offset is not None and self._normal is not None:
            out.update(offset=self._offset.copy(), normal=self._normal.copy())
        if self._search is not None:
            out["search/radius"] = np.array(self._search.radius)
            out["search/skin"] = np.array(self._search.skin)
            out.update({f"search/{k}": v for k, v in self._search.state_dict().items()})
        return out

    def load_state_dict(self, data: dict[str, np.ndarray]) -> None:
        super().load_state_dict(data)
        self._static = self._moment_cache = None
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
        assert self._feet is not None and self._foot_of is not None
        self.at_time(ctx.t)
        p, kernel, h = ctx.particles, ctx.kernel, ctx.h
        if self._search is None:
            r_fit = self.radius * kernel.radius(h)
            self._search = CrossSearch(r_fit, 0.1 * r_fit, ctx.box)
        elif self._search.box is None:
            self._search.box = ctx.box
        if self._fit_fn is None:
            self._fit_fn = fitting.fit_function(p.dim, self.order, kernel, into=True)
        # The fluid and the buffers of open boundaries, which carry the flow's values too.
        fluid_idx = ctx.flow_index
        # A wall at rest (no displacement, or none to make): its surface, velocity and
        # evaluation points stay as they were while h and its velocity (ω included) do.
        key = (h, np.asarray(self.velocity).tobytes(), self.moves,
               None if self._omega is None else self._omega.tobytes())
        static = self._static
        at_rest_as_before = static is not None and static[0] == key
        if at_rest_as_before:
            _, feet, qw, consts = static
        else:
            at_rest = not self.moves or (not self.rotating and (
                self.velocity is None or np.count_nonzero(self.velocity) == 0))
            R = self.follow(p)
            xw = p.x[self.indices]
            if R is None:
                s, normal, offset = xw + self._offset, self._normal, self._offset
            else:
                offset = self._offset @ R.T
                s, normal = xw + offset, self._normal @ R.T
            vs = self.velocity_at(s)
            self._surface = (s, normal, vs)
            self._to_foot = offset
            self._v_feet = vs[self._feet]
            feet = s[self._feet]  # the surface moves with the wall
            qw = -offset / h
            r_fit = self.radius * kernel.radius(h)
            h_fit = r_fit / kernel.support
            # The fit's scalars, and its weights when the compiled fit computes them (else
            # None: from the kernel's numpy methods at every update).
            consts = (r_fit, h_fit, 1.0 / h, 1.0 / h_fit, kernel.sigma / h_fit**p.dim,
                      kernel.support,
                      np.zeros(0) if kernel.compiled_shape() is not None else None)
            self._static = (key, feet, qw, consts) if at_rest else None
        k, fl = self._search.candidates(feet, p.x, fluid_idx, fixed_queries=at_rest_as_before)
        if (self._sources is None or self._sources[0] is not fl
                or self._sources[1] is not fluid_idx):
            self._sources = (fl, fluid_idx, fluid_idx[fl])
        f = self._sources[2]
        L = ctx.box.length
        r_fit, h_fit, inv_h, inv_hf, s_f, q_max, w_in = consts
        if w_in is None:
            w_in = fitting.fit_weights(kernel, k, f, p.x, feet, L, h_fit)
        out = self._fit_arrays(k.size, qw.shape[0], p.dim)
        short = self._fit_fn(k, f, p.x, feet, L, inv_h, inv_hf,  # type: ignore[operator]
                             s_f, q_max, w_in, qw, self._foot_of, *out)
        wphi, weight, q, ok, counts, y, Y, chol = out
        nb_ = wphi.shape[1]
        if short:
            too_few = np.flatnonzero(counts < nb_)
            bad = self.indices[np.isin(self._foot_of, too_few)]
            raise ConfigurationError(
                f"ExtrapolatedWall: virtual particle(s) {bad[:10].tolist()} have fewer than "
                f"{nb_} fluid particles within the fit radius {r_fit:.4g} m of their surface "
                "point; raise `radius` or lower `order`")
        self._fit = (k, f, weight, q, wphi, y, Y)
        self._moment_cache = None
        if self.pressure == "momentum":
            exps = np.array(fitting.monomial_exponents(p.dim, self.order), dtype=np.int64)
            self._laplacian = _foot_laplacian(chol, ok, exps, 1.0 / h)

    def _fit_arrays(self, P: int, nw: int, d: int) -> tuple[np.ndarray, ...]:
        """The arrays the fit writes (kept while the number of pairs stays): ``(wφ, weight,
        q, ok, counts, y, Y, A)`` for ``P`` pairs and ``nw`` virtual particles."""
        assert self._feet is not None
        nfeet = self._feet.size
        out = self._fit_out
        if (out is None or out[0].shape[0] != P or out[5].shape[0] != nw
                or out[3].shape[0] != nfeet or out[2].shape[1] != d):
            nb_ = len(fitting.monomial_exponents(d, self.order))
            out = self._fit_out = (np.empty((P, nb_)), np.empty(P), np.empty((P, d)),
                                   np.empty(nfeet, np.bool_), np.empty(nfeet, np.int64),
                                   np.empty((nw, nb_)), np.empty((nw, nb_, d)),
                                   np.empty((nfeet, nb_, nb_)))
        return out

    def _moments(self, ctx: Evaluation) -> np.ndarray:
        """The fit's moments of the flow velocities: computed by :meth:`set_velocity` and
        reused by the later hooks of the same evaluation, between which no hook or phase
        changes the flow's velocities (computed here if :meth:`set_velocity` did not run)."""
        assert self._fit is not None and self._feet is not None and self._surface is not None
        cached = self._moment_cache
        if cached is not None and cached[0] is ctx:
            return cached[1]
        k, f, _, _, wphi = self._fit[:5]
        b = self._moment_buffer(wphi.shape[1], ctx.particles.dim)
        fitting.foot_moments_into(k, f, wphi, ctx.particles.v, self._v_feet, b)
        self._moment_cache = (ctx, b)
        return b

    def _moment_buffer(self, nb_: int, d: int) -> np.ndarray:
        """The array the moments of every evaluation are written into (nfeet, nb, d)."""
        assert self._feet is not None
        shape = (self._feet.size, nb_, d)
        if self._b is None or self._b.shape != shape:
            self._b = np.empty(shape)
        return self._b

    def set_velocity(self, ctx: Evaluation) -> None:
        assert self._fit is not None and self._surface is not None
        if self.ghost_velocity == "wall":
            ctx.particles.v[self.indices] = (
                self.velocity if self.uniform
                else self.velocity_at(ctx.particles.x[self.indices]))
            return
        k, f, _, _, wphi, y = self._fit[:6]
        b = self._moment_buffer(wphi.shape[1], ctx.particles.dim)
        _extrapolated_velocity(k, f, wphi, ctx.particles.v, self._v_feet, b, y, self._foot_of,
                               self._surface[2], self.indices)
        self._moment_cache = (ctx, b)

    def set_pressure(self, ctx: Evaluation) -> None:
        assert self._fit is not None and self._surface is not None and self._feet is not None
        k, f, weight, q = self._fit[:4]
        p = ctx.particles
        normal = self._surface[1]
        g = self._gravity(ctx)
        if self.pressure == "momentum":
            # ∂p/∂n = ρ (g - a_w)·n + μ n·∇²v: the viscous term as an acceleration ν ∇²v
            # at each particle's surface point (ρ_f ≈ ρ0 to O(Ma²)).
            assert self._laplacian is not None
            lap = np.einsum("ar,arc->ac", self._laplacian, self._moments(ctx))
            g = g + (ctx.mu / ctx.eos.rho0) * lap[self._foot_of]  # g may be cached
        num, den_w = _fitted_wall_pressure(k, f, weight, q, ctx.h, p.rho, p.p, self._feet.size,
                                           self._foot_of, self._to_foot, normal, g)
        _set_pressure_and_density(ctx, self.indices, num, den_w)

    def set_velocity_gradient(self, ctx: Evaluation, G: np.ndarray) -> None:
        assert self._fit is not None and self._surface is not None
        if self.ghost_gradient == "sph":
            return
        _ghost_gradient(self._moments(ctx), self._fit[6], self._foot_of, 1.0 / ctx.h,
                        self.indices, G)


__all__ = ["AdamiWall", "ExtrapolatedWall", "FixedWall", "WallBoundary"]
