"""The validate and convergence commands."""

from __future__ import annotations

import json

import pytest

from pysph_lite.cases.base import ValidationRun
from pysph_lite.cases.poiseuille import PoiseuilleCase
from pysph_lite.cli import main
from pysph_lite.validation import validation_runs


def test_quick_validation_passes(capsys):
    # CI runs the quick validation: every registered case with an exact solution.
    code = main(["validate", "--quick"])
    out = capsys.readouterr().out
    assert code == 0, out
    assert "poiseuille" in out and "couette" in out and "FAIL" not in out
    names = {name for name, _, _ in validation_runs(quick=True)}
    assert {"poiseuille", "couette"} <= names


def test_validation_fails_when_a_tolerance_is_missed(monkeypatch, capsys):
    runs = (ValidationRun("default", 0.0225, "l2", 1e-9, "impossible on purpose",
                          params={"ny": 11, "nx": 11}, quick=True),)
    monkeypatch.setattr(PoiseuilleCase, "validation", classmethod(lambda cls: runs))
    code = main(["validate", "--quick"])
    out = capsys.readouterr().out
    assert code == 1
    assert "FAIL" in out


def test_convergence_command_writes_table_plot_and_json(tmp_path, capsys):
    out = tmp_path / "conv"
    code = main(["convergence", "poiseuille", "--levels", "2", "--ny", "11", "--nx", "8",
                 "--t-end", "0.0225", "--out", str(out), "--quiet"])
    assert code == 0
    printed = capsys.readouterr().out
    assert "order" in printed
    study = json.loads((out / "convergence.json").read_text())
    levels = study["levels"]
    assert [lv["parameters"]["ny"] for lv in levels] == [11, 22]
    assert levels[1]["spacing"] == pytest.approx(levels[0]["spacing"] / 2)
    e0, e1 = levels[0]["errors"][0]["l2"], levels[1]["errors"][0]["l2"]
    assert e1 < e0
    assert study["orders"][0]["l2"] == pytest.approx(
        __import__("math").log2(e0 / e1))
    assert (out / "convergence.png").read_bytes()[:4] == b"\x89PNG"


def test_convergence_needs_two_levels(capsys):
    assert main(["convergence", "poiseuille", "--levels", "1"]) == 2
    assert "levels must be an integer >= 2" in capsys.readouterr().err
