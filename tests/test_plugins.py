"""The distributions in plugins/: real packages, installed and registered, checked by the kit.

Installing a plugin makes its components appear in the registry (and so in
``pysph-lite plugins``, ``pysph_lite.create`` and ``--set``); the registry is
fed only by installed entry points, so uninstalling removes them.
"""

from __future__ import annotations

import importlib.metadata as md
import json
import os
import re
from pathlib import Path

import pytest

from pysph_lite import config as config_module
from pysph_lite import registry
from pysph_lite.cli import main

ROOT = Path(__file__).resolve().parents[1]
PLUGIN_DIRS = sorted(p for p in (ROOT / "plugins").iterdir() if (p / "pyproject.toml").is_file())


def _name(folder: Path) -> str:
    found = re.search(r'^name\s*=\s*"([^"]+)"', (folder / "pyproject.toml").read_text(), re.M)
    assert found, folder
    return found.group(1)


def _installed(folder: Path) -> md.Distribution | None:
    try:
        return md.distribution(_name(folder))
    except md.PackageNotFoundError:
        return None


def test_there_are_kernel_boundary_and_integrator_plugins():
    groups = set()
    for folder in PLUGIN_DIRS:
        text = (folder / "pyproject.toml").read_text()
        groups |= set(re.findall(r'\[project\.entry-points\."pysph_lite\.(\w+)"\]', text))
    assert {"kernels", "boundaries", "integrators"} <= groups


@pytest.mark.parametrize("folder", PLUGIN_DIRS, ids=lambda p: p.name)
def test_plugin_is_a_complete_distribution(folder):
    text = (folder / "pyproject.toml").read_text()
    assert "[project]" in text and 'build-backend = "setuptools.build_meta"' in text
    assert re.search(r'dependencies = \[[^\]]*"pysph-lite', text), "must depend on pysph-lite"
    assert (folder / "README.md").is_file()
    tests = list((folder / "tests").glob("test_*.py"))
    assert tests, f"{folder.name} has no tests/test_*.py"
    # Test files share one pytest session with the project's: basenames must be unique.
    others = {p.name for p in (ROOT / "tests").glob("test_*.py")}
    assert not {t.name for t in tests} & others


@pytest.mark.parametrize("folder", PLUGIN_DIRS, ids=lambda p: p.name)
def test_installed_plugin_is_registered(folder, capsys):
    dist = _installed(folder)
    if dist is None:
        if os.environ.get("CI") == "true":
            pytest.fail(f"{_name(folder)} is not installed on CI; the README's test command "
                        "installs ./plugins/*/")
        pytest.skip(f"{_name(folder)} is not installed (pip install {folder})")
    eps = [ep for ep in dist.entry_points if ep.group.startswith(registry.PREFIX)]
    assert eps
    assert main(["plugins"]) == 0
    listing = capsys.readouterr().out
    for ep in eps:
        group = ep.group[len(registry.PREFIX):]
        entry = {e.name: e for e in registry.entries(group)}[ep.name]
        assert entry.distribution == _name(folder) and entry.value == ep.value
        assert f"{ep.name}" in listing and f"({_name(folder)})" in listing


@pytest.mark.parametrize("folder", PLUGIN_DIRS, ids=lambda p: p.name)
def test_uninstalled_plugin_disappears(folder):
    # What uninstalling does to the registry: its entry points are no longer listed.
    dist = _installed(folder)
    if dist is None:
        pytest.skip(f"{_name(folder)} is not installed")
    own = {(ep.group, ep.name) for ep in dist.entry_points}

    def without(group):
        return [ep for ep in md.entry_points(group=group) if (ep.group, ep.name) not in own]

    registry.set_entry_point_source(without)
    try:
        for group, name in own:
            if group.startswith(registry.PREFIX):
                assert name not in registry.names(group[len(registry.PREFIX):])
    finally:
        registry.set_entry_point_source(None)


def test_readme_test_command_installs_the_plugins():
    readme = (ROOT / "README.md").read_text()
    cmd = re.search(r"<!-- quickstart:test -->\n```sh\n(.*?)\n```", readme).group(1)
    assert "./plugins/*/" in cmd and "pytest" in cmd


def test_plugin_components_in_a_configuration_file(tmp_path):
    # Configuration files name components through the same registry.
    wanted = {"kernel": "lucy", "integrator": "rk4", "viscosity": "strain_rate_corrected"}
    for kind, name in wanted.items():
        group = {"kernel": "kernels", "integrator": "integrators", "viscosity": "viscosity"}[kind]
        if name not in registry.names(group):
            pytest.skip(f"{name} is not installed")
    config = tmp_path / "run.toml"
    config.write_text(
        '[case]\nname = "poiseuille"\npreset = "seed"\n\n'
        "[case.parameters]\nny = 11\nnx = 11\n\n"
        + "".join(f'[components.{k}]\nname = "{v}"\n\n' for k, v in wanted.items())
        + "[run]\nt_end = 0.0225\n")
    out = tmp_path / "out"
    assert main(["run", str(config), "--out", str(out), "-q"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert {k: summary["components"][k] for k in wanted} == wanted
    # The corrected viscosity really corrects: it does not inherit the seed model's
    # correction = None when swapped in.
    _, sim = config_module.load(config).build()
    assert type(sim.viscosity.kernel_correction).__name__ == "GradientCorrection"
    # The resolved configuration names them too, and runs again as it is.
    resolved = (out / "config.resolved.toml").read_text()
    assert 'name = "lucy"' in resolved and 'name = "strain_rate_corrected"' in resolved
    again = tmp_path / "again"
    assert main(["run", str(out / "config.resolved.toml"), "--out", str(again), "-q"]) == 0
    assert json.loads((again / "summary.json").read_text())["errors"] == summary["errors"]
