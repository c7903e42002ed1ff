"""The documentation's tutorials run as written: their files are the ones the pages include."""

from __future__ import annotations

import importlib
import importlib.metadata as md
import re
from pathlib import Path

import attrs
import numpy as np
import pytest

import pysph_lite as sl
from pysph_lite import registry
from pysph_lite.boundaries import FixedWall
from pysph_lite.cases.poiseuille import PoiseuilleCase
from pysph_lite.runner import run_case
from pysph_lite.testing import ConformanceError, check_kernel
from pysph_lite.testing.boundaries import channel, channel_simulation

DOCS = Path(__file__).resolve().parents[1] / "docs"
TUTORIALS = DOCS / "tutorials"


@pytest.fixture
def tutorial(monkeypatch):
    """Import a tutorial folder's modules as its users would after installing it."""
    def load(folder: str, module: str):
        monkeypatch.syspath_prepend(str(TUTORIALS / folder))
        return importlib.import_module(module)

    yield load
    registry.set_entry_point_source(None)


def entry_point_of(folder: str) -> md.EntryPoint:
    text = (TUTORIALS / folder / "pyproject.toml").read_text()
    group = re.search(r'\[project\.entry-points\."(pysph_lite\.\w+)"\]', text).group(1)
    name, value = re.search(r'^(\w+) = "([\w.]+:\w+)"', text.split(group)[1], re.M).groups()
    return md.EntryPoint(name=name, value=value, group=group)


def register(ep: md.EntryPoint) -> None:
    """What installing the tutorial's distribution does to the registry."""
    def source(group):
        return [*md.entry_points(group=group), *([ep] if group == ep.group else [])]

    registry.set_entry_point_source(source)


def test_pages_include_existing_files():
    for page in ("kernel-plugin.md", "boundary-plugin.md"):
        text = (TUTORIALS / page).read_text()
        included = re.findall(r"```\{literalinclude\} (\S+)", text)
        assert len(included) == 3
        for rel in included:
            assert (TUTORIALS / rel).is_file(), rel


def test_kernel_tutorial(tutorial):
    tutorial("kernel_plugin", "test_my_kernels").test_poly6()
    Poly6 = tutorial("kernel_plugin", "my_kernels").Poly6
    ep = entry_point_of("kernel_plugin")
    assert ep.name == "poly6"
    register(ep)
    assert isinstance(sl.create("kernels", "poly6", dim=2), Poly6)
    summary = run_case(PoiseuilleCase(ny=21, nx=11, kernel="poly6"), t_end=0.0225)
    # A kernel of the cubic B-spline's reach: within 1 % of v0 like it (0.09 %).
    assert summary["errors"][-1]["l2"] < 0.01


def test_kernel_tutorial_error_message(tutorial):
    Poly6 = tutorial("kernel_plugin", "my_kernels").Poly6

    @attrs.frozen
    class Off(Poly6):
        def normalisation(self, dim):
            return 1.001 * super().normalisation(dim)

    with pytest.raises(ConformanceError, match=r"∫ W dV = 1\.001 at h = .*, not 1 \(off by "
                                               r"\+1\.000e-03; normalisation\(1\)"):
        check_kernel(Off, checks=["normalisation"], max_examples=3)


def test_boundary_tutorial(tutorial):
    tutorial("boundary_plugin", "test_slip_wall").test_slip_wall()
    SlipWall = tutorial("boundary_plugin", "slip_wall").SlipWall
    ep = entry_point_of("boundary_plugin")
    assert ep.name == "slip_wall"
    register(ep)
    assert registry.get("boundaries", "slip_wall") is SlipWall


def wall_friction(make_wall) -> float:
    """Largest viscous acceleration on a uniform stream U, relative to ν U / Δ²."""
    ch = channel()
    sim = channel_simulation(ch, make_wall(ch))
    U = 1e-3
    p = sim.particles
    p.v[p.fluid] = [U, 0.0]
    sim.accelerations()
    a = sim.viscosity.acceleration(sim.last_evaluation)[p.fluid]
    nu = sim.viscosity.mu / 1000.0
    return float(np.abs(a).max() / (nu * U / ch.spacing**2))


def test_slip_walls_exert_no_friction(tutorial):
    SlipWall = tutorial("boundary_plugin", "slip_wall").SlipWall
    slip = wall_friction(lambda ch: SlipWall(indices=ch.wall, surface_points=ch.surface_points))
    brake = wall_friction(lambda ch: FixedWall(indices=ch.wall))
    # Zero-velocity walls brake the rows next to them at O(ν U/Δ²); slip walls
    # give their particles the stream's velocity, so the viscous force vanishes
    # to round-off.
    assert slip < 1e-10 and brake > 0.1, (slip, brake)
