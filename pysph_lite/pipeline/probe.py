"""Running a few terms on their own: how a component is checked outside a simulation."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..context import Evaluation, PairView
from ..kernels.base import Kernel
from ..neighbours import Box, CellList
from ..particles import Particles
from .model import Model
from .terms import Term


def run_terms(ctx: Evaluation, terms: Sequence[Term], *, integrated: bool = False,
              backend: str = "auto", fields: dict[str, np.ndarray] | None = None,
              v: np.ndarray | None = None, gather: bool | None = None
              ) -> dict[str, np.ndarray]:
    """Run ``terms`` (with what they require) for the particles of ``ctx``; return the fields.

    The particles are copied first (with velocities ``v`` if given), so
    ``ctx`` is not changed. One force evaluation runs with only these terms
    (no pressure term, no body force, no boundary hooks: the virtual
    particles keep the values they have), then the drift phase. The result holds
    every field by name (``a``, ``drho``, ``u``, the terms' own fields) and the
    state after the evaluation (``rho``, ``p``, ``v``). ``fields`` gives
    initial values of declared fields (a shift velocity to differentiate along,
    say). ``gather`` is the model's policy for phases of mirrored terms
    (:func:`pysph_lite.pipeline.loops.gathers`).
    """
    p = ctx.particles.copy()
    if v is not None:
        p.v[...] = v
    model = Model(kernel=ctx.kernel, h=ctx.h, eos=ctx.eos, density=_Integrated(integrated),
                  viscosity=None, boundaries=(), body_force=np.zeros(p.dim), xsph=0.0,
                  shifting=None, box=ctx.box, skin=0.0, backend=backend, terms=tuple(terms),
                  gather=gather)
    model.compile(p, ctx.t)
    for name, value in (fields or {}).items():
        model.fields[name][...] = value
    rates = model.rates(p, ctx.t)
    out = {k: v.copy() for k, v in model.fields.items()}
    out["a"] = rates.dvdt
    out["drho"] = model.fields["drho"].copy()
    if "drift" in model.phases:
        out["u"] = model.drift_velocity(p, ctx.t)
    out.update(rho=p.rho.copy(), p=p.p.copy(), v=p.v.copy())
    return out


def pair_view(particles: Particles, kernel: Kernel, h: float, box: Box | None = None
              ) -> PairView:
    """Every pair within the kernel support of ``particles`` (each once, ``i < j``) with its
    kernel values, as numpy arrays; ``box`` makes axes periodic."""
    box = box if box is not None else Box.open(particles.dim)
    x = particles.x.copy()
    box.wrap(x)
    cells = CellList(kernel.radius(h), 0.0, box)
    cells.build(x)
    assert cells.start is not None and cells.nbr is not None
    i = np.repeat(np.arange(particles.n), np.diff(cells.start))
    j = cells.nbr.astype(np.int64)
    dx = x[i] - x[j]
    box.minimum_image(dx)
    r = np.sqrt(np.einsum("pk,pk->p", dx, dx))
    keep = (r < kernel.radius(h)) & (r > 0)
    i, j, dx, r = i[keep], j[keep], dx[keep], r[keep]
    W, dWdr = kernel.evaluate(r, h)
    return PairView(i, j, np.ascontiguousarray(dx.T), r, W, dWdr / r,
                    float(kernel.W(0.0, h)))


class _Integrated:
    """Stands in for a density scheme: only says whether density is integrated."""

    def __init__(self, integrated: bool) -> None:
        self.integrated = integrated


__all__ = ["pair_view", "run_terms"]
