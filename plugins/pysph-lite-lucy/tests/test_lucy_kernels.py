"""The plugin's kernels pass pysph_lite's conformance kit and work by name."""

from __future__ import annotations

import json

import numpy as np
import pysph_lite as sl
import pytest
from pysph_lite import registry
from pysph_lite.cli import main
from pysph_lite.testing import check_kernel
from scipy import integrate

from pysph_lite_lucy import Lucy, SuperBump


def test_lucy_conforms():
    check_kernel("lucy")


def test_super_bump_conforms_to_its_declared_order():
    check_kernel("super_bump")


def test_registered_from_this_distribution():
    entries = {e.name: e for e in registry.entries("kernels")}
    assert entries["lucy"].cls is Lucy and entries["super_bump"].cls is SuperBump
    assert entries["lucy"].distribution == "pysph-lite-lucy"
    assert isinstance(sl.create("kernels", "super_bump", dim=3), SuperBump)


def test_smoothing_order():
    # Smoothing f(x) = cos(x) in 1-D gives Ŵ(h) cos(x) with 1 - Ŵ = μ2 h²/2 + O(h⁴):
    # halving h divides the error by 4 for Lucy, and by 16 for the super-kernel
    # whose second moment vanishes. 5 % absorbs the next term at h = 0.1-0.05.
    def error(kernel, h):
        R = kernel.support * h
        val, _ = integrate.quad(lambda x: kernel.W(abs(x), h) * np.cos(x), -R, R,
                                epsabs=1e-15, epsrel=1e-13, limit=200)
        return abs(val - 1.0)

    for cls, ratio in ((Lucy, 4.0), (SuperBump, 16.0)):
        k = cls(dim=1)
        e1, e2 = error(k, 0.1), error(k, 0.05)
        assert e1 / e2 == pytest.approx(ratio, rel=0.05), (cls.__name__, e1, e2)


def test_poiseuille_runs_with_lucy_by_name(tmp_path):
    code = main(["run", "poiseuille", "--set", "kernel=lucy", "--ny", "21", "--nx", "11",
                 "--t-end", "0.045", "-q", "--out", str(tmp_path)])
    assert code == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["components"]["kernel"] == "lucy"
    # The default preset (cubic B-spline) reaches 0.13 % at this resolution and time;
    # a kernel of the same reach must stay within 1 % of v0.
    assert summary["errors"][-1]["l2"] < 0.01
