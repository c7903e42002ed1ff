"""Conformance check for the terms a component declares ``mirrored``.

A term with ``mirrored=True`` (:class:`~pysph_lite.pipeline.terms.Term`)
promises that its pair function adds to particle ``j`` what it would add to
``i`` with the two exchanged and ``dx`` negated; the pipeline then runs its
phase as a gather, in which each particle visits all its neighbours and keeps
only its own sums. :func:`check_mirrored` holds the promise to account:

``mirrored[dim=d]``
    On disordered particle sets (a fifth of them virtual; random velocities,
    densities and pressures; open boundaries, so that supports are truncated),
    every field the term (with what it requires) writes is the same when its
    phase runs as a gather and as a sweep over each pair once, to 1e-12 of the
    field's largest value: the two differ only in the order of the sums.
"""

from __future__ import annotations

from typing import Any

import attrs
import numpy as np
from hypothesis import given

from .. import registry
from ..eos.builtin import LinearEOS
from ..pipeline.probe import run_terms
from ..pipeline.terms import Setup, Term
from ._support import build_evaluation, describe, fail, hypothesis_settings
from .strategies import ParticleSet, disordered_particles

#: Largest difference allowed, relative to the field's largest absolute value.
TOLERANCE = 1e-12
#: Support radius in spacings (as the density checks: the seed's h = 2.2 Δ; 3 Δ in 3-D).
REACH = {1: 4.4, 2: 4.4, 3: 3.0}


def mirrored_terms(terms: Any) -> list[Term]:
    """The mirrored terms among ``terms`` and what they require, each once."""
    out: list[Term] = []
    stack = list(terms)
    while stack:
        t = stack.pop(0)
        if t in out:
            continue
        stack.extend(t.requires)
        if t.mirrored and t.pair is not None:
            out.append(t)
    return out


def _compare(label: str, term: Term, ps: ParticleSet, kernel: Any, seed: int) -> None:
    p = ps.particles
    rng = np.random.default_rng(seed)
    p.v[:] = rng.normal(0.0, 1.0, p.v.shape)
    p.p[:] = rng.normal(0.0, 1.0, p.n)
    p.fluid[:] = rng.uniform(size=p.n) > 0.2
    h = REACH[p.dim] * ps.spacing / kernel.support
    ctx = build_evaluation(p, kernel, h, LinearEOS(c=1.0, rho0=1000.0), box=ps.box)
    gathered = run_terms(ctx, [term], gather=True)
    paired = run_terms(ctx, [term], gather=False)
    for name, value in gathered.items():
        ref = paired[name]
        scale = float(np.max(np.abs(ref))) if ref.size else 0.0
        diff = float(np.max(np.abs(value - ref))) if ref.size else 0.0
        if not np.all(np.isfinite(value)) or diff > TOLERANCE * max(scale, 1e-300):
            fail(label, f"term {term.label!r}: field {name!r} differs between the gather and "
                        f"the pair sweep by {diff:.3g} (largest value {scale:.3g}; allowed "
                        f"{TOLERANCE:g} of it): its pair function does not add to j what it "
                        "adds to i with i and j exchanged")


def _runs(component: Any, setup: Setup, label: str, max_examples: int | None) -> Any:
    """The hypothesis-driven comparison for one dimension."""
    k = setup.kernel

    @hypothesis_settings(max_examples if max_examples is not None else 3)
    @given(ps=disordered_particles(dim=setup.dim, wall=False))
    def run(ps: ParticleSet) -> None:
        h = REACH[setup.dim] * ps.spacing / k.support
        for n, term in enumerate(mirrored_terms(component.terms(attrs.evolve(setup, h=h)))):
            _compare(label, term, ps, k, seed=n)

    return run


def check_mirrored(component: Any, *, dims: tuple[int, ...] = (1, 2, 3),
                   kernel: Any = "cubic_spline", max_examples: int | None = None) -> list[str]:
    """Check every mirrored term of ``component`` (an instance with ``terms(setup)``).

    Returns the checks done (none if the component declares no mirrored term);
    raises :class:`~pysph_lite.testing.ConformanceError` naming the term and field
    that break the promise.
    """
    done: list[str] = []
    name = describe(component)
    for dim in dims:
        k = registry.create("kernels", kernel, dim=dim) if isinstance(kernel, str) else kernel
        setup = Setup(dim=dim, kernel=k, h=1.0, eos=LinearEOS(c=1.0, rho0=1000.0),
                      integrated_density=bool(getattr(component, "integrated", False)))
        if not mirrored_terms(component.terms(setup)):
            continue
        _runs(component, setup, f"{name}: mirrored[dim={dim}]", max_examples)()
        done.append(f"mirrored[dim={dim}]")
    return done


__all__ = ["TOLERANCE", "check_mirrored", "mirrored_terms"]
