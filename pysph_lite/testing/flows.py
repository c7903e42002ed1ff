"""Small flows built for measurements of boundary conditions (tests and docs figures)."""

from __future__ import annotations

import math

import numpy as np

from ..boundaries.open import NonReflectingOutlet, PressureBoundary
from ..boundaries.periodic import PeriodicBoundary
from ..kernels.base import Kernel
from ..particles import Particles
from ..registry import create
from ..simulation import Simulation


def strip_lattice(n: int, ny: int) -> tuple[float, Kernel, int, np.ndarray]:
    """The lattice of the strip [0, 1] m, ``n`` spacings long and ``ny`` across, with ``nb``
    columns beyond each end for the open boundaries' buffers: ``(Δ, kernel, nb, x)``, the
    quintic spline at h = Δ."""
    d = 1.0 / n
    k = create("kernels", "quintic_spline", dim=2)
    nb = math.ceil((k.radius(d) + 0.25 * d) / d)
    X, Y = np.meshgrid((np.arange(-nb, n + nb) + 0.5) * d, (np.arange(ny) + 0.5) * d,
                       indexing="xy")
    return d, k, nb, np.column_stack([X.ravel(), Y.ravel()])


def acoustic_pulse(kind: str, n: int = 100, ny: int = 8, A: float = 1e-3, x0: float = 0.5,
                   w: float = 0.05) -> Simulation:
    """A right-going acoustic pulse ``p' = ρ0 c u'`` (Gaussian, amplitude ``A`` Pa, width
    ``w`` m, centred at ``x0`` m) in the strip [0, 1] m, ``n`` spacings long and ``ny``
    across (periodic), between two open ends of one ``kind``: ``"nonreflecting"``
    (:class:`~pysph_lite.boundaries.open.NonReflectingOutlet`) or ``"pressure"``
    (:class:`~pysph_lite.boundaries.open.PressureBoundary`); c = 1 m/s, ρ0 = 1 kg/m³."""
    if kind not in ("nonreflecting", "pressure"):
        raise ValueError(f"kind must be 'nonreflecting' or 'pressure', got {kind!r}")
    L, c, rho0 = 1.0, 1.0, 1.0
    d, k, nb, x = strip_lattice(n, ny)
    pr = A * np.exp(-((x[:, 0] - x0) / w) ** 2)
    v = np.zeros_like(x)
    v[:, 0] = pr / (rho0 * c)
    parts = Particles(x=x, v=v, m=np.full(len(x), rho0 * d * d), rho=rho0 + pr / c**2,
                      fluid=(x[:, 0] > 0) & (x[:, 0] < L), p=pr)
    left, right = np.flatnonzero(x[:, 0] < 0), np.flatnonzero(x[:, 0] > L)
    cls = NonReflectingOutlet if kind == "nonreflecting" else PressureBoundary
    kw = {"relaxation": 1.0} if kind == "nonreflecting" else {}
    bcs = [cls(left, (0.0, 0.0), (1.0, 0.0), nb * d, lag=0.25 * d, pressure=0.0, **kw),
           cls(right, (L, 0.0), (-1.0, 0.0), nb * d, lag=0.25 * d, pressure=0.0, **kw),
           PeriodicBoundary(1, 0.0, ny * d)]
    return Simulation(
        particles=parts, kernel=k, h=d, eos=create("eos", "linear", c=c, rho0=rho0),
        density=create("density", "continuity"),
        viscosity=create("viscosity", "morris", mu=1e-4), boundaries=bcs,
        integrator=create("integrators", "leapfrog"),
        bounds=(np.array([-nb * d, -np.inf]), np.array([L + nb * d, np.inf])))


__all__ = ["acoustic_pulse", "strip_lattice"]
