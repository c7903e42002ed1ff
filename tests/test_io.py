"""Snapshots: what is written reads back equal, in numpy and VTK form; ParaView's index."""

from __future__ import annotations

import json
import os
import xml.etree.ElementTree as ET

import numpy as np
import pytest

import pysph_lite as sl
from pysph_lite.cases.poiseuille import PoiseuilleCase
from pysph_lite.io import SnapshotWriter, inside, load, series, write_npz

meshio = pytest.importorskip("meshio")


def run_with(writer: SnapshotWriter, t_end: float = 0.05) -> sl.Simulation:
    sim = PoiseuilleCase(ny=11, nx=11).build()
    writer.start(sim)
    sim.run(t_end, output_times=writer.times, observers=[writer],
            step_observers=[writer.on_step])
    return sim


def test_round_trip_npz_and_vtu_equal_the_state(tmp_path):
    seen = {}
    writer = SnapshotWriter(tmp_path, every=4, times=(0.0123,), fields=("v", "rho", "p", "m"))

    def keep(sim):  # what the writer saw, copied at the same moments
        if sim.step_count % 4 == 0 or sim.t == 0.0123:
            p = sim.particles
            seen[sim.step_count] = (sim.t, p.x.copy(), p.v.copy(), p.rho.copy(), p.p.copy(),
                                    p.m.copy(), p.fluid.copy())

    sim = PoiseuilleCase(ny=11, nx=11).build()
    writer.start(sim)
    keep(sim)
    sim.run(0.05, output_times=writer.times, observers=[writer, keep],
            step_observers=[writer.on_step, keep])
    entries = series(tmp_path)
    assert [e.step for e in entries] == sorted(seen)
    assert 0.0123 in [e.t for e in entries]
    for e in entries:
        t, x, v, rho, p, m, fluid = seen[e.step]
        for f in e.files:
            snap = load(tmp_path / f)
            assert snap.t == t and snap.step == e.step
            assert np.array_equal(snap.x, x) and np.array_equal(snap.fluid, fluid)
            for name, want in (("v", v), ("rho", rho), ("p", p), ("m", m)):
                assert snap.fields[name].shape == want.shape
                assert np.array_equal(snap.fields[name], want), (f, name)


def test_vtu_is_what_vtk_readers_expect(tmp_path):
    run_with(SnapshotWriter(tmp_path, every=10))
    entry = series(tmp_path)[-1]
    vtu = next(f for f in entry.files if f.endswith(".vtu"))
    mesh = meshio.read(tmp_path / vtu)
    n = mesh.points.shape[0]
    assert mesh.points.shape == (n, 3) and np.all(mesh.points[:, 2] == 0.0)
    assert mesh.cells[0].type == "vertex" and mesh.cells[0].data.shape == (n, 1)
    assert mesh.point_data["v"].shape == (n, 3)
    assert set(mesh.point_data) == {"v", "rho", "p", "fluid", "index"}
    assert np.array_equal(mesh.point_data["index"], np.arange(n))
    root = ET.parse(tmp_path / "snapshots" / os.path.basename(vtu)).getroot()
    assert root.get("type") == "UnstructuredGrid"


def test_pvd_lists_every_vtu_in_time_order(tmp_path):
    run_with(SnapshotWriter(tmp_path, every=3, times=(0.02,)))
    root = ET.parse(tmp_path / "particles.pvd").getroot()
    assert root.get("type") == "Collection"
    sets = root.find("Collection").findall("DataSet")
    times = [float(d.get("timestep")) for d in sets]
    assert times == sorted(times) and times[0] == 0.0 and 0.02 in times
    assert times == [e.t for e in series(tmp_path)]
    for d in sets:
        assert (tmp_path / d.get("file")).is_file()


def test_npz_only_needs_no_vtk_and_loads_without_pickle(tmp_path):
    run_with(SnapshotWriter(tmp_path, every=5, formats=("npz",), fields=("rho",)))
    assert not (tmp_path / "particles.pvd").exists()
    entry = series(tmp_path)[-1]
    with np.load(tmp_path / entry.files[0], allow_pickle=False) as z:
        assert set(z.files) == {"t", "step", "x", "fluid", "fields", "rho"}
    snap = load(tmp_path / entry.files[0])
    assert list(snap.fields) == ["rho"]
    with pytest.raises(sl.ConfigurationError, match="no quantity 'vx'; available: rho"):
        snap.quantity("vx")


def test_a_pickled_file_is_refused(tmp_path):
    path = tmp_path / "evil.npz"
    np.savez(path, t=0.0, step=0, x=np.zeros((1, 2)), fluid=np.ones(1, bool),
             fields=np.array(["v"]), v=np.array([object()], dtype=object))
    with pytest.raises(sl.ConfigurationError, match="not a pysph_lite snapshot"):
        load(path)


def test_derived_quantities(tmp_path):
    x = np.array([[0.0, 0.0], [1.0, 0.0]])
    v = np.array([[3.0, 4.0], [0.0, -1.0]])
    write_npz(tmp_path / "s.npz", 0.5, 7, x, np.array([True, False]), {"v": v})
    snap = load(tmp_path / "s.npz")
    assert np.array_equal(snap.quantity("vx"), [3.0, 0.0])
    assert np.array_equal(snap.quantity("vy"), [4.0, -1.0])
    assert np.array_equal(snap.quantity("speed"), [5.0, 1.0])
    with pytest.raises(sl.ConfigurationError, match="no quantity 'vz'"):
        snap.quantity("vz")


def test_one_snapshot_per_step_and_none_left_half_written(tmp_path):
    # `every` and `times` meeting at one step give one snapshot
    sim = PoiseuilleCase(ny=11, nx=11).build()
    sim.run(0.01)
    writer = SnapshotWriter(tmp_path, every=sim.step_count, times=(0.01,))
    run_with(writer, t_end=0.01)
    steps = [e.step for e in series(tmp_path)]
    assert len(steps) == len(set(steps))
    assert not [p for p in tmp_path.rglob("*") if p.name.startswith(".")]
    index = json.loads((tmp_path / "snapshots" / "index.json").read_text())
    assert index["dim"] == 2


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"fields": ("velocity",)}, "unknown name 'velocity'"),
        ({"fields": ("rhoo",)}, "did you mean 'rho'"),
        ({"formats": ("vtk", "hdf5")}, "unknown name 'hdf5'"),
        ({"formats": ()}, "at least one"),
        ({"every": 0}, "every must be an integer >= 1"),
        ({"every": 2.5}, "every must be an integer >= 1"),
        ({"times": (-1.0,)}, "finite times > 0"),
        ({"subdir": "../outside"}, "no absolute path, no '..'"),
        ({"subdir": "/etc"}, "no absolute path"),
        ({"prefix": "../x"}, "plain file name"),
        ({"prefix": "a/b"}, "plain file name"),
    ],
)
def test_writer_settings_are_checked(tmp_path, kwargs, message):
    with pytest.raises(sl.ConfigurationError) as err:
        SnapshotWriter(tmp_path, **kwargs)
    assert message in str(err.value)


def test_paths_cannot_escape_the_output_directory(tmp_path):
    root = tmp_path / "out"
    root.mkdir()
    (tmp_path / "elsewhere").mkdir()
    os.symlink(tmp_path / "elsewhere", root / "link")
    assert inside(root, "snapshots/a.npz") == root.resolve() / "snapshots" / "a.npz"
    for bad in ("../x", "a/../../x", "/tmp/x", "~/x", "", "link/x", "link"):
        with pytest.raises(sl.ConfigurationError):
            inside(root, bad)


def test_missing_vtk_library_is_named(tmp_path, monkeypatch):
    import builtins

    real = builtins.__import__

    def no_meshio(name, *args, **kwargs):
        if name == "meshio":
            raise ImportError("No module named 'meshio'")
        return real(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_meshio)
    with pytest.raises(sl.ConfigurationError, match=r"pip install 'pysph-lite\[vtk\]'"):
        SnapshotWriter(tmp_path, formats=("vtk",))
    SnapshotWriter(tmp_path, formats=("npz",))  # numpy output needs nothing more
    from pysph_lite.config import SnapshotSpec

    assert SnapshotSpec().formats == ("npz",)  # the default falls back to numpy only
