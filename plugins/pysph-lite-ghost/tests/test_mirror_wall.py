"""The mirror wall passes pysph_lite's boundary conformance checks and works by name."""

from __future__ import annotations

import numpy as np
import pytest
from pysph_lite import registry
from pysph_lite.cases.poiseuille import PoiseuilleCase
from pysph_lite.errors import ConfigurationError
from pysph_lite.runner import run_case
from pysph_lite.testing import ConformanceError, check_boundary

from pysph_lite_ghost import MirrorWall


def test_mirror_wall_conforms():
    check_boundary("mirror_wall", reproduces=1)


def test_shepard_interpolation_conforms_too():
    # On the kit's staggered channel the mirror points sit on fluid particles'
    # rows, where Shepard's weights are symmetric enough for linear fields.
    check_boundary(MirrorWall, factory=lambda ch: MirrorWall(
        indices=ch.wall, surface_points=ch.surface_points, order=0), checks=["locality", "rest",
                                                                            "galilean"])


def test_quadratics_are_not_continued():
    # The odd reflection flips the y² part: the kit must say so for degree 2.
    with pytest.raises(ConformanceError, match="degree 2"):
        check_boundary("mirror_wall", reproduces=2, max_examples=3)


def test_registered_from_this_distribution():
    entry = {e.name: e for e in registry.entries("boundaries")}["mirror_wall"]
    assert entry.cls is MirrorWall and entry.distribution == "pysph-lite-ghost"


def test_bad_surface_points_are_named():
    case = PoiseuilleCase(ny=11, nx=11, wall="mirror_wall")
    sim = case.build()
    wall = sim.boundaries[1]
    with pytest.raises(ConfigurationError, match=r"MirrorWall.surface_points must have shape"):
        MirrorWall(indices=wall.indices, surface_points=np.zeros((3, 2))).prepare(sim.particles)


def test_poiseuille_between_fixed_and_extrapolated_walls():
    # Start-up Poiseuille (default preset otherwise) at 21 x 11 particles to t = 0.045 s.
    # Zero-velocity walls (the seed paper's) leave an error of several per cent;
    # the mirror wall continues the linear part of the profile, the quadratic fit
    # (mls_wall) the whole steady parabola. The mirror wall must land in between,
    # and within 1 % of v0.
    errs = {}
    for wall in ("fixed_wall", "mirror_wall", "mls_wall"):
        s = run_case(PoiseuilleCase(ny=21, nx=11, wall=wall), t_end=0.045)
        errs[wall] = s["errors"][-1]["l2"]
    assert errs["mls_wall"] < errs["mirror_wall"] < errs["fixed_wall"], errs
    assert errs["mirror_wall"] < 0.01, errs
