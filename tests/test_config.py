"""TOML run configurations: schema checks, building, the resolved file reproduces the run."""

from __future__ import annotations

import json
import textwrap

import numpy as np
import pytest

import pysph_lite as sl
from pysph_lite import checkpoint as ckpt
from pysph_lite import config
from pysph_lite.cases.poiseuille import PoiseuilleCase
from pysph_lite.cli import main
from pysph_lite.runner import run_case

BASE = """
[case]
name = "poiseuille"
preset = "morris"

[case.parameters]
ny = 11
nx = 11

[run]
t_end = 0.05
"""


def write(tmp_path, text: str, name: str = "run.toml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


def test_a_configuration_builds_the_case_with_its_overrides(tmp_path):
    cfg = config.load(write(tmp_path, BASE + """
        [components.viscosity]
        eta = 0.01

        [components.eos]
        name = "tait"
        gamma = 7.0

        [simulation]
        check_every = 3
        density_band = [0.8, 1.25]
    """))
    case, sim = cfg.build()
    assert case == PoiseuilleCase(preset="morris", ny=11, nx=11)
    assert type(sim.viscosity).__name__ == "MorrisViscosity" and sim.viscosity.eta == 0.01
    assert sim.viscosity.mu == pytest.approx(1e-3)  # kept from the case
    assert type(sim.eos).__name__ == "TaitEOS"
    # parameters not given come from the case's component where the names agree
    assert sim.eos.c == case.build().eos.c and sim.eos.rho0 == 1e3
    assert sim.check_every == 3 and sim.density_band == (0.8, 1.25)


def test_no_density_band_and_no_bounds(tmp_path):
    cfg = config.load(write(tmp_path, BASE + """
        [simulation]
        density_band = false
        bounds = false
    """))
    _, sim = cfg.build()
    assert sim.density_band is None and sim.bounds is None


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        ("[cases]\nname = 'x'\n", "unknown key 'cases' (did you mean 'case'?)"),
        ("[run]\nt_ned = 1.0\n", "unknown key 't_ned' (did you mean 't_end'?)"),
        ("[simulation]\ncheck_evry = 2\n", "did you mean 'check_every'?"),
        ("[output]\nsnapshot = {}\n", "did you mean 'snapshots'?"),
        ("[output.snapshots]\nevery_steps = 3\n", "unknown key 'every_steps'"),
        ("[checkpoint]\nevery_step = 3\n", "did you mean 'every_steps'?"),
        ("[components.viscosty]\neta = 1\n", "did you mean 'viscosity'?"),
        ("[components.viscosity]\netta = 0.1\n", "unknown key 'etta' (did you mean 'eta'?)"),
        ("[components.viscosity]\nname = 'moris'\n", "did you mean 'morris'?"),
        ("[components.kernel]\nname = 'cubic_spline'\ndim = 3\n",
         "the kernel is 3-D but the particles are 2-D"),
        ("[checkpoint]\n", "needs every_steps and/or every_seconds"),
        ("[output.snapshots]\nfields = ['rho', 'vel']\n", "unknown name 'vel'"),
        ("[output.snapshots]\ndirectory = '../../elsewhere'\n", "no '..'"),
        ("[output.snapshots]\ndirectory = '/etc'\n", "no absolute path"),
        ("[run]\nreport_times = [0.1]\n", "report_times go beyond t_end"),
    ],
)
def test_bad_keys_and_values_are_named(tmp_path, extra, message):
    text = BASE + extra
    if extra.startswith("[run]"):
        text = text.replace("[run]\nt_end = 0.05\n", "") + "t_end = 0.05\n"
    with pytest.raises(sl.ConfigurationError) as err:
        config.load(write(tmp_path, text)).build()
    assert message in str(err.value)


def test_unknown_case_parameter_gets_a_suggestion(tmp_path):
    text = BASE.replace("nx = 11", "nx = 11\nnyy = 3")
    with pytest.raises(sl.ConfigurationError, match=r"no parameter\(s\) nyy \(did you mean "
                                                    r"'ny' for 'nyy'\?\)"):
        config.load(write(tmp_path, text)).build()


def test_invalid_toml_and_missing_case(tmp_path):
    with pytest.raises(sl.ConfigurationError, match="is not valid TOML"):
        config.load(write(tmp_path, "[case\nname = 1"))
    with pytest.raises(sl.ConfigurationError, match=r"needs a \[case\] table"):
        config.load(write(tmp_path, "[run]\nt_end = 1.0\n"))
    with pytest.raises(sl.ConfigurationError, match="no cases component named 'channel'"):
        config.load(write(tmp_path, "[case]\nname = 'channel'\n"))
    with pytest.raises(sl.ConfigurationError, match="cannot read the configuration"):
        config.load(tmp_path / "missing.toml")


def final_state(out):
    return ckpt.read(out / ckpt.CHECKPOINT_NAME).simulation


def test_resolved_configuration_reproduces_the_run(tmp_path):
    path = write(tmp_path, BASE + """
        [components.viscosity]
        eta = 0.002

        [output]
        plot = false

        [checkpoint]
        every_steps = 1000
    """)
    first, second = tmp_path / "first", tmp_path / "second"
    assert main(["run", str(path), "--out", str(first), "-q"]) == 0
    resolved = first / "config.resolved.toml"
    text = resolved.read_text()
    data = config.tomllib.loads(text)
    # every parameter in force, every component with all its parameters, and versions
    assert data["case"]["parameters"]["ny"] == 11 and data["case"]["parameters"]["nu"] == 1e-6
    assert data["components"]["viscosity"] == {"name": "morris", "mu": 0.001, "eta": 0.002}
    assert data["components"]["kernel"] == {"name": "cubic_spline", "dim": 2}
    assert data["components"]["integrator"]["name"] == "leapfrog"
    assert data["simulation"]["xsph"] == 0.3 and data["simulation"]["cfl"] == 0.25
    assert data["run"] == {"t_end": 0.05, "report_times": [0.0225, 0.045, 0.05]}
    assert data["versions"]["pysph-lite"] == sl.__version__
    assert "plugins" in data["versions"]
    assert main(["run", str(resolved), "--out", str(second), "-q"]) == 0
    a, b = final_state(first), final_state(second)
    assert a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)
    # and the second run resolves to the same file (versions and all)
    assert (second / "config.resolved.toml").read_text() == text


def test_case_name_on_the_command_line_writes_a_resolved_config(tmp_path):
    out = tmp_path / "run"
    assert main(["run", "poiseuille", "--ny", "11", "--nx", "11", "--t-end", "0.02",
                 "--set", "xsph=0.1", "--out", str(out), "-q", "--no-plot"]) == 0
    data = config.tomllib.loads((out / "config.resolved.toml").read_text())
    assert data["case"]["parameters"]["xsph"] == 0.1
    assert data["simulation"]["xsph"] == 0.1


def test_command_line_options_override_the_file(tmp_path):
    path = write(tmp_path, BASE + "\n[output.snapshots]\nevery = 1000\nformats = ['npz']\n")
    args = ["run", str(path), "--ny", "13", "--t-end", "0.03", "--snapshot-every", "2",
            "--out", str(tmp_path / "o"), "-q", "--no-plot"]
    assert main(args) == 0
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert summary["n_fluid"] == 13 * 11 and summary["t"] == 0.03
    assert summary["snapshots"] == summary["steps"] // 2 + 1
    assert not (tmp_path / "o" / "particles.pvd").exists()  # formats kept from the file


def test_driver_gives_the_same_results_as_the_plain_runner(tmp_path):
    # Snapshots and checkpoints observe the run; they must not change it.
    case = PoiseuilleCase(ny=11, nx=11)
    plain = run_case(case, t_end=0.05, out=tmp_path / "plain", plot=False)
    assert main(["run", "poiseuille", "--ny", "11", "--nx", "11", "--t-end", "0.05",
                 "--snapshot-every", "3", "--checkpoint-every", "4", "--no-plot", "-q",
                 "--out", str(tmp_path / "full")]) == 0
    full = json.loads((tmp_path / "full" / "summary.json").read_text())
    assert full["errors"] == plain["errors"] and full["steps"] == plain["steps"]
    assert ((tmp_path / "full" / "profiles.csv").read_text()
            == (tmp_path / "plain" / "profiles.csv").read_text())


def test_unstable_dt_needs_the_override(tmp_path, caplog):
    args = ["run", "poiseuille", "--ny", "11", "--nx", "11", "--t-end", "0.01", "--dt",
            "0.02", "-q", "--no-plot", "--out", str(tmp_path / "o")]
    assert main(args) == 2
    with caplog.at_level("WARNING"):
        code = main([*args, "--allow-unstable-dt"])
    assert code in (0, 3)
    assert "exceeds the stability limit" in caplog.text and "running anyway" in caplog.text
    data = config.tomllib.loads((tmp_path / "o" / "config.resolved.toml").read_text())
    assert data["simulation"]["allow_unstable_dt"] is True
    assert data["simulation"]["dt"] == 0.02
    # the resolved file carries the override, so it runs again
    _case, sim = config.load(tmp_path / "o" / "config.resolved.toml").build()
    assert sim.dt == 0.02 and sim.allow_unstable_dt


def test_example_configuration_in_the_docs_runs(tmp_path):
    import re
    from pathlib import Path

    doc = (Path(__file__).resolve().parents[1] / "docs" / "running.md").read_text()
    blocks = re.findall(r"```toml\n(.*?)```", doc, flags=re.S)
    assert blocks
    cfg = config.loads(blocks[0])
    _case, sim = cfg.build()
    assert isinstance(sim, sl.Simulation)


def test_a_configuration_from_another_version_is_run_with_a_warning(tmp_path, caplog):
    path = write(tmp_path, BASE + '\n[output]\nplot = false\n\n[versions]\npysph-lite = "0.0.1"\n')
    with caplog.at_level("WARNING"):
        assert main(["run", str(path), "--out", str(tmp_path / "o"), "-q"]) == 0
    assert "resolved by pysph_lite 0.0.1" in caplog.text


# A value other than the case's for every [simulation] setting (TOML spelling).
SETTINGS = {"h": "1.0e-4", "body_force": "[3e-4, 0.0]", "xsph": "0.1", "dt": "1e-4",
            "cfl": "0.2", "viscous_factor": "0.1", "force_factor": "0.2",
            "allow_unstable_dt": "true", "skin": "0.07", "density_band": "[0.25, 4.0]",
            "check_every": "3", "backend": '"python"', "bounds": "[[-1.0, -1.0], [1.0, 1.0]]",
            "pressure_form": '"tensile_control"'}
COMPONENT_CHOICES = {"kernel": "wendland_c2", "eos": "linear", "density": "continuity",
                     "integrator": "verlet", "viscosity": "morris", "shifting": "fickian"}


def test_every_simulation_field_is_configurable_or_deliberately_excluded(tmp_path):
    import attrs

    from pysph_lite.simulation import Simulation

    fields = {f.name for f in attrs.fields(Simulation) if f.init}
    assert fields == set(config.EXCLUDED) | set(config.COMPONENTS) | set(config.SIMULATION_KEYS)
    assert set(SETTINGS) == set(config.SIMULATION_KEYS)
    assert set(COMPONENT_CHOICES) == set(config.COMPONENTS)
    for key, value in SETTINGS.items():
        _, sim = config.load(write(tmp_path, BASE + f"[simulation]\n{key} = {value}\n")).build()
        expected = config.tomllib.loads(f"v = {value}")["v"]
        got = getattr(sim, key)
        text = key in ("backend", "pressure_form")
        assert np.array_equal(np.asarray(got, dtype=object if text else float),
                              np.asarray(expected, dtype=object if text else float)),\
            (key, got)
    for kind, name in COMPONENT_CHOICES.items():
        _, sim = config.load(write(tmp_path, BASE + f"[components.{kind}]\nname = \"{name}\"\n")
                             ).build()
        assert type(getattr(sim, kind)) is sl.registry.get(config.COMPONENTS[kind], name), kind
