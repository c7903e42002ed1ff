"""A free-slip wall for pysph_lite: the fluid slides along it without friction."""

from __future__ import annotations

import attrs
import numpy as np
from pysph_lite.boundaries import WallBoundary
from pysph_lite.context import Evaluation
from pysph_lite.errors import ConfigurationError
from pysph_lite.particles import Particles


@attrs.define(eq=False)
class SlipWall(WallBoundary):
    """Free-slip wall of virtual particles.

    Each virtual particle takes the kernel average ``ṽ`` of the fluid velocity
    around it and reflects its wall-normal part about the wall's:
    ``v_w = ṽ - 2 ((ṽ - v_wall)·n) n``. Tangential velocity is kept (no
    friction), normal velocity is mirrored (no penetration). Pressure is the
    kernel average of the fluid pressure; density follows from the EOS.

    Parameters
    ----------
    surface_points:
        Each virtual particle's foot point on the wall, shape (len(indices), d), m.
    """

    surface_points: np.ndarray = attrs.field(kw_only=True,
                                             converter=lambda a: np.asarray(a, dtype=float))
    _normal: np.ndarray | None = attrs.field(default=None, init=False, repr=False)
    _mine: np.ndarray | None = attrs.field(default=None, init=False, repr=False)
    _near: tuple[np.ndarray, np.ndarray, np.ndarray] | None = attrs.field(
        default=None, init=False, repr=False)

    def prepare(self, particles: Particles) -> None:
        super().prepare(particles)  # checks indices and velocity
        if self.surface_points.shape != (self.indices.size, particles.dim):
            raise ConfigurationError(
                f"SlipWall.surface_points must have shape {(self.indices.size, particles.dim)}, "
                f"got {self.surface_points.shape}")
        towards = self.surface_points - particles.x[self.indices]
        self._normal = towards / np.linalg.norm(towards, axis=1, keepdims=True)
        self._mine = np.full(particles.n, -1)
        self._mine[self.indices] = np.arange(self.indices.size)

    def update(self, ctx: Evaluation) -> None:
        # Wall-fluid pairs of this evaluation, each pair once: (wall row, fluid index, W).
        pairs, fluid = ctx.pairs, ctx.particles.fluid
        a = (self._mine[pairs.i] >= 0) & fluid[pairs.j]
        b = (self._mine[pairs.j] >= 0) & fluid[pairs.i]
        self._near = (np.concatenate([self._mine[pairs.i[a]], self._mine[pairs.j[b]]]),
                      np.concatenate([pairs.j[a], pairs.i[b]]),
                      np.concatenate([pairs.W[a], pairs.W[b]]))

    def _average(self, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Kernel average of fluid ``values`` around each virtual particle, and where it exists."""
        w, f, W = self._near
        nw = self.indices.size
        den = np.bincount(w, W, minlength=nw)
        num = (np.bincount(w, W * values[f], minlength=nw) if values.ndim == 1 else
               np.stack([np.bincount(w, W * values[f, c], minlength=nw)
                         for c in range(values.shape[1])], axis=1))
        has = den > 0
        safe = np.where(has, den, 1.0)
        return (num / safe if values.ndim == 1 else num / safe[:, None]), has

    def set_velocity(self, ctx: Evaluation) -> None:
        v_avg, has = self._average(ctx.particles.v)
        rel = np.einsum("ak,ak->a", v_avg - self.velocity, self._normal)
        ghost = v_avg - 2.0 * rel[:, None] * self._normal
        ctx.particles.v[self.indices] = np.where(has[:, None], ghost, self.velocity)

    def set_pressure(self, ctx: Evaluation) -> None:
        p_avg, has = self._average(ctx.particles.p)
        p_ref = float(ctx.eos.pressure(np.array(ctx.eos.rho0)))
        p_w = np.where(has, p_avg, p_ref)
        ctx.particles.p[self.indices] = p_w
        if ctx.eos.has_inverse:
            ctx.particles.rho[self.indices] = ctx.eos.density(p_w)
