"""Hypothesis strategies for checking SPH components.

Every strategy draws values a real run could meet: smoothing lengths across
eight decades, particle sets on regular lattices and disordered ones (random
displacements of up to ``jitter`` spacings, masses and densities varied by
up to ±10 %), optionally cut by a wall so that supports are truncated.
"""

from __future__ import annotations

from typing import Any

import attrs
import numpy as np
from hypothesis import strategies as st

from ..neighbours import Box
from ..particles import Particles, lattice


@attrs.frozen
class ParticleSet:
    """A drawn particle arrangement.

    Attributes
    ----------
    particles:
        The particles (all fluid), with masses and densities set.
    spacing:
        The lattice spacing Δ the set was built from, m.
    box:
        Periodic axes (all open unless the set was drawn periodic).
    interior:
        Indices of particles at least ``margin`` away from every open edge.
    """

    particles: Particles
    spacing: float
    box: Box
    interior: np.ndarray
    cut: bool = False


def dims(min_dim: int = 1, max_dim: int = 3) -> st.SearchStrategy[int]:
    """Space dimensions in ``[min_dim, max_dim]``."""
    return st.integers(min_dim, max_dim)


def smoothing_lengths(lo: float = 1e-4, hi: float = 10.0) -> st.SearchStrategy[float]:
    """Smoothing lengths h (m), log-uniform-ish over ``[lo, hi]``."""
    return st.floats(np.log10(lo), np.log10(hi)).map(lambda e: float(10.0**e))


def sound_speeds(lo: float = 1e-7, hi: float = 1e3) -> st.SearchStrategy[float]:
    """Reference sound speeds c (m/s), from the seed paper's 2.2·10⁻⁶ to fast flows."""
    return st.floats(lo, hi)


def reference_densities(lo: float = 1.0, hi: float = 1e4) -> st.SearchStrategy[float]:
    """Reference densities ρ0 (kg/m³)."""
    return st.floats(lo, hi)


def density_ratios(min_size: int = 2, max_size: int = 40, lo: float = 0.5, hi: float = 2.0
                   ) -> st.SearchStrategy[list[float]]:
    """Lists of ρ/ρ0, within the simulation's default density band."""
    return st.lists(st.floats(lo, hi), min_size=min_size, max_size=max_size)


def unit_offsets(dim: int) -> st.SearchStrategy[np.ndarray]:
    """A point inside the unit cell, shape (dim,): shifts lattices off their symmetric position."""
    return st.lists(st.floats(0.0, 1.0), min_size=dim, max_size=dim).map(np.asarray)


def _counts(dim: int, periodic: bool = False) -> tuple[int, ...]:
    # Periodic sets must span more than twice the support radius (4.4 spacings, 3 in 3-D).
    if periodic:
        return {1: (32,), 2: (16, 16), 3: (8, 8, 8)}[dim]
    return {1: (24,), 2: (12, 12), 3: (7, 7, 7)}[dim]


def _interior(x: np.ndarray, lo: np.ndarray, hi: np.ndarray, margin: float, box: Box
              ) -> np.ndarray:
    keep = np.ones(len(x), bool)
    for a in range(x.shape[1]):
        if box.length[a] > 0:
            continue
        keep &= (x[:, a] >= lo[a] + margin) & (x[:, a] <= hi[a] - margin)
    return np.flatnonzero(keep)


@st.composite
def lattices(draw: Any, dim: int | None = None, spacing: float = 1.0, rho0: float = 1000.0,
             periodic: bool = False, margin: float = 3.0, counts: tuple[int, ...] | None = None
             ) -> ParticleSet:
    """A regular lattice of ``{1: 24, 2: 12², 3: 7³}`` particles (periodic:
    ``{32, 16², 8³}``, or ``counts``), m = ρ0 Δ^d.

    ``periodic`` makes every axis periodic; ``interior`` then holds all
    particles, otherwise those ``margin`` spacings from the edges.
    """
    d = dim if dim is not None else draw(dims())
    counts = counts if counts is not None else _counts(d, periodic)
    x = lattice(spacing, counts)
    n = len(x)
    length = np.asarray(counts, float) * spacing
    box = Box(np.zeros(d), length.copy()) if periodic else Box.open(d)
    parts = Particles(x=x, v=np.zeros_like(x), m=np.full(n, rho0 * spacing**d),
                      rho=np.full(n, rho0), fluid=np.ones(n, bool))
    return ParticleSet(parts, spacing, box, _interior(x, np.zeros(d), length, margin * spacing,
                                                      box))


@st.composite
def disordered_particles(draw: Any, dim: int | None = None, spacing: float = 1.0,
                         rho0: float = 1000.0, jitter: float = 0.3, wall: bool | None = None,
                         margin: float = 3.0, periodic: bool = False) -> ParticleSet:
    """A lattice with each particle displaced by up to ``jitter`` Δ per axis.

    Masses and densities vary by up to ±10 % (volumes by up to ±20 %). With
    ``wall`` (drawn if None) the set is cut by a plane through the box at a
    random height and angle: particles beyond it are removed, so supports
    near the cut are truncated as next to a wall without virtual particles.
    ``periodic`` (which excludes a cut) wraps the set into a periodic box.
    """
    d = dim if dim is not None else draw(dims())
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    counts = _counts(d, periodic)
    x = lattice(spacing, counts) + rng.uniform(-jitter, jitter, (int(np.prod(counts)), d)) * spacing
    cut = (draw(st.booleans()) if wall is None else wall) and not periodic
    length = np.asarray(counts, float) * spacing
    if periodic:
        x = np.mod(x, length)
    if cut:
        normal = rng.normal(size=d)
        normal /= np.linalg.norm(normal)
        centre = 0.5 * length
        level = draw(st.floats(-0.15, 0.15)) * float(length.min())
        x = x[(x - centre) @ normal <= level]
    n = len(x)
    m = rho0 * spacing**d * rng.uniform(0.9, 1.1, n)
    rho = rho0 * rng.uniform(0.9, 1.1, n)
    parts = Particles(x=x, v=np.zeros_like(x), m=m, rho=rho, fluid=np.ones(n, bool))
    box = Box(np.zeros(d), length.copy()) if periodic else Box.open(d)
    return ParticleSet(parts, spacing, box,
                       _interior(x, np.zeros(d), length, margin * spacing, box), cut=cut)


__all__ = [
    "ParticleSet", "density_ratios", "dims", "disordered_particles", "lattices",
    "reference_densities", "smoothing_lengths", "sound_speeds", "unit_offsets",
]
