"""A corpus of bad input: every case is refused with a clear message, no traceback, and no
file of an earlier run changes.

The earlier run (``victim``) is a finished ``morris`` run with checkpoints and
snapshots in both formats. Command-line arguments and configuration files
aim their output at it; damaged checkpoints, snapshots and snapshot indexes
are made from copies of it, which ``resume`` and ``plot`` are then asked to
read. Each case checks the exit status, that an error is printed without a
traceback, and that every file of the run directory is byte for byte what
it was (and no file was added or removed).
"""

from __future__ import annotations

import hashlib
import io
import json
import shutil
import zipfile
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from pysph_lite import resources
from pysph_lite.cli import main

SMALL = ["--ny", "11", "--nx", "11"]
VICTIM_ARGS = ["run", "poiseuille", "--preset", "morris", *SMALL, "--t-end", "0.02",
               "--checkpoint-every", "5", "--snapshot-every", "5", "--formats", "npz,vtk", "-q"]


def fingerprint(folder: Path) -> dict[str, str]:
    """Every file and folder under ``folder`` with the hash of its bytes."""
    out = {}
    for p in sorted(folder.rglob("*")):
        rel = str(p.relative_to(folder))
        out[rel] = "dir" if p.is_dir() else hashlib.sha256(p.read_bytes()).hexdigest()
    return out


@pytest.fixture(scope="module")
def victim_source(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("corpus")
    out = root / "victim"
    assert main([*VICTIM_ARGS, "--out", str(out)]) == 0
    assert (out / "checkpoint.npz").is_file() and (out / "particles.pvd").is_file()
    return out


@pytest.fixture
def work(tmp_path, victim_source, monkeypatch) -> Path:
    """A working directory with a copy of the earlier run as ``victim`` and a file ``afile``."""
    shutil.copytree(victim_source, tmp_path / "victim")
    (tmp_path / "afile").write_text("a file, not a directory\n")
    monkeypatch.chdir(tmp_path)
    # The memory cases must not depend on the machine running the tests.
    monkeypatch.setattr(resources, "available_memory", lambda: 8 * 10**9)
    return tmp_path


def refused(argv: list[str], work: Path, capsys, codes=(2,), message: str = "error") -> str:
    """Run ``argv``; it must fail with one of ``codes``, a message and no traceback, and
    leave the earlier run (and the rest of the working directory) unchanged."""
    before = fingerprint(work)
    capsys.readouterr()
    code = main(argv)
    captured = capsys.readouterr()
    err = captured.err
    assert code in codes, (code, err)
    assert "Traceback" not in err + captured.out
    assert message in err, err
    assert fingerprint(work) == before
    return err


# ---- command-line arguments ----------------------------------------------------------------
RUN = ["run", "poiseuille", *SMALL, "--t-end", "0.01", "-q"]
CLI_CASES: list[tuple[list[str], str]] = [
    # end times, all aimed at the earlier run
    *[(["run", "poiseuille", "--preset", "morris", f"--t-end={t}", "--out", "victim"],
       "--t-end must be a finite time > 0") for t in ("nan", "0", "-1", "-inf", "inf", "-0")],
    (["run", "poiseuille", "--t-end", "1e300", "--out", "victim"], "steps is refused"),
    (["run", "poiseuille", "--t-end", "abc", "--out", "victim"], "invalid float value"),
    (["run", "poiseuille", "--dt", "1e-30", "--out", "victim"], "steps is refused"),
    *[(["run", "poiseuille", f"--dt={dt}", "--out", "victim"], "dt must be a finite number > 0")
      for dt in ("0", "-1", "nan", "inf")],
    (["run", "poiseuille", "--dt", "0.01", "--out", "victim"], "exceeds the stability limit"),
    # a valid run into the earlier run's directory, without --overwrite
    ([*RUN, "--out", "victim"], "holds the files of another run"),
    ([*RUN, "--preset", "morris", "--out", "victim"], "pysph-lite resume victim"),
    (["run", "couette", *SMALL, "--t-end", "0.01", "--out", "victim"], "--overwrite"),
    (["run", "taylor_green", "--nx", "16", "--t-end", "0.01", "--out", "victim"], "--overwrite"),
    ([*RUN, "--dt", "1", "--allow-unstable-dt", "--out", "victim"], "holds the files"),
    ([*RUN, "--snapshot-every", "1", "--out", "victim"], "holds the files"),
    ([*RUN, "--checkpoint-every", "1", "--out", "victim"], "holds the files"),
    ([*RUN, "--out", "victim/"], "holds the files"),
    ([*RUN, "--out", "./victim"], "holds the files"),
    # output directories that cannot be
    ([*RUN, "--out", ""], "--out must name a directory, got ''"),
    ([*RUN, "--out", "afile"], "is a file, not a directory"),
    ([*RUN, "--out", "afile/sub"], "is a file, so no directory can be made inside it"),
    ([*RUN, "--out", "afile/sub/deeper"], "is a file"),
    ([*RUN, "--out", "victim/summary.json"], "is a file, not a directory"),
    ([*RUN, "--out", "/proc/x"], "cannot create the directory"),
    # sizes
    (["run", "poiseuille", "--ny", "3000", "--nx", "3000", "--out", "victim"], "of memory"),
    (["run", "poiseuille", "--set", "nx=100000000", "--out", "victim"], "of memory"),
    (["run", "poiseuille", "--set", "ny=10000000000000000000000", "--out", "victim"],
     "of memory"),
    (["run", "poiseuille", "--nx", "1e8", "--out", "victim"], "invalid int value"),
    (["run", "poiseuille", "--set", "ny=1e22", "--out", "victim"], "ny must be an integer"),
    (["run", "poiseuille", "--set", "h_factor=1e-9", "--out", "victim"], "no particle would"),
    (["run", "poiseuille", "--set", "h_factor=1e-3", "--out", "victim"], "no particle would"),
    (["run", "poiseuille", "--preset", "morris", "--set", "h_factor=1e-9", "--out", "victim"],
     "error"),
    (["run", "poiseuille", "--set", "h_factor=1e6", "--out", "victim"], "of memory"),
    (["run", "poiseuille", "--preset", "morris", "--set", "rho0=1e-300", "--out", "victim"],
     "Particles.rho must lie in"),
    (["run", "poiseuille", "--set", "rho0=1e300", "--out", "victim"], "must lie in"),
    # snapshot times beyond t_end, unknown names, bad numbers
    ([*RUN, "--snapshot-times", "5", "--out", "victim"], "lie beyond t_end"),
    ([*RUN, "--snapshot-times", "0.005,0.5", "--out", "victim"], "lie beyond t_end"),
    ([*RUN, "--snapshot-times", "0.1,x", "--out", "victim"], "comma-separated times"),
    ([*RUN, "--snapshot-times", "-1", "--out", "victim"], "finite number > 0"),
    ([*RUN, "--snapshot-times", "nan", "--out", "victim"], "finite number > 0"),
    ([*RUN, "--snapshot-every", "0", "--out", "victim"], "integer >= 1"),
    ([*RUN, "--snapshot-every", "-3", "--out", "victim"], "integer >= 1"),
    ([*RUN, "--fields", "v,vorticity", "--out", "victim"], "unknown name 'vorticity'"),
    ([*RUN, "--formats", "png", "--out", "victim"], "unknown name 'png'"),
    ([*RUN, "--formats", "", "--out", "victim"], "at least one of"),
    ([*RUN, "--checkpoint-every", "0", "--out", "victim"], "every_steps must be an integer"),
    ([*RUN, "--checkpoint-interval", "0", "--out", "victim"], "every_seconds"),
    ([*RUN, "--checkpoint-interval", "nan", "--out", "victim"], "every_seconds"),
    (["run", "poiseuille", "--preset", "fast", "--out", "victim"], "unknown preset 'fast'"),
    (["run", "nocase", "--out", "victim"], "no cases component named 'nocase'"),
    (["run", "", "--out", "victim"], "no cases component named ''"),
    (["run", "victim", "--out", "victim"], "no cases component named 'victim'"),
    (["run", "missing.toml", "--out", "victim"], "cannot read the configuration"),
    (["run", "afile", "--out", "victim"], "not valid TOML"),
    ([*RUN, "--set", "kernel=nope", "--out", "victim"], "no kernels component named 'nope'"),
    ([*RUN, "--set", "wall=periodic", "--out", "victim"], "must name a wall"),
    ([*RUN, "--set", "wall=nope", "--out", "victim"], "no boundaries component named"),
    ([*RUN, "--set", "viscosity=nope", "--out", "victim"], "no viscosity component"),
    ([*RUN, "--set", "colour=3", "--out", "victim"], "has no parameter(s) colour"),
    ([*RUN, "--set", "x", "--out", "victim"], "--set expects KEY=VALUE"),
    ([*RUN, "--set", "l=0", "--out", "victim"], "l must be a finite number > 0"),
    ([*RUN, "--set", "nu=-1", "--out", "victim"], "nu must be a finite number > 0"),
    ([*RUN, "--set", "F=nan", "--out", "victim"], "F must be a finite number > 0"),
    ([*RUN, "--set", "c=0", "--out", "victim"], "c must be a finite number > 0"),
    ([*RUN, "--set", "xsph=2", "--out", "victim"], "xsph must lie in [0, 1]"),
    ([*RUN, "--set", "placement=diagonal", "--out", "victim"], "placement must be one of"),
    ([*RUN, "--set", "layers=0", "--out", "victim"], "layers must be an integer >= 1"),
    ([*RUN, "--set", "backend=gpu", "--out", "victim"], "backend must be one of"),
    ([*RUN, "--ny", "1", "--out", "victim"], "ny must be an integer >= 3"),
    (["run", "dfg", "--set", "density=summation", "--set", "diffusion=0.1", "--out",
      "victim"], "'summation' has none"),
    (["run", "dfg", "--set", "wall=velocity_inlet", "--out", "victim"], "must name a wall"),
    (["run", "dfg", "--set", "plate_wall=periodic", "--out", "victim"],
     "plate_wall must name a wall"),
    (["run", "dfg", "--set", "density_rate=mass", "--out", "victim"],
     "density_rate must be one of"),
    (["run", "dfg", "--set", "shifting=none", "--set", "density_rate=volume", "--out",
      "victim"], "shifting 'none' has none"),
    (["run", "dfg", "--preset", "eulerian", "--set", "density_rate=volume", "--out",
      "victim"], "density_rate must be 'field'"),
    ([*RUN, "--nx", "0", "--out", "victim"], "nx must be an integer >= 1"),
    # resume and plot arguments
    (["resume", "nowhere"], "no run directory"),
    (["resume", "afile"], "no run directory"),
    (["plot", "victim", "--field", "temperature"], "unknown field 'temperature'"),
    (["plot", "victim", "--time", "nan"], "--time must be a finite time"),
    (["plot", "victim", "--time", "inf"], "--time must be a finite time"),
    (["plot", "victim", "--out", "victim"], "is a directory, not a file"),
    (["plot", "victim", "--out", "victim/snapshots"], "is a directory, not a file"),
    (["plot", "victim", "--out", "afile/x.png"], "is a file, so no file can be made inside it"),
    (["plot", "victim", "--out", ""], "--out must name a file"),
    (["plot", "nowhere"], "has no snapshots"),
    # convergence studies
    (["convergence", "poiseuille", "--levels", "30", "--out", "victim"], "of memory"),
    (["convergence", "poiseuille", "--levels", "1", "--out", "victim"], "levels must be"),
    (["convergence", "poiseuille", "--levels", "2", *SMALL, "--t-end", "0.01", "--out",
      "victim"], "holds the files of another run"),
    (["convergence", "poiseuille", "--levels", "2", *SMALL, "--t-end=nan", "--out", "victim"],
     "--t-end must be a finite time"),
    (["convergence", "poiseuille", "--levels", "2", *SMALL, "--out", "afile"], "is a file"),
    (["convergence", "poiseuille", "--levels", "2", *SMALL, "--out", ""], "must name a"),
    (["convergence", "poiseuille", "--levels", "2", *SMALL, "--resume", "--overwrite",
      "--out", "x"], "give one of the two"),
]


@pytest.mark.parametrize(("argv", "message"), CLI_CASES, ids=[" ".join(a) for a, _ in CLI_CASES])
def test_bad_command_line(argv, message, work, capsys):
    # argparse refuses some on its own (exit status 2, its usage message)
    try:
        refused(argv, work, capsys, message=message)
    except SystemExit as exc:
        assert exc.code == 2
        err = capsys.readouterr().err
        assert message in err and "Traceback" not in err


def test_bad_plot_target_that_fails_on_writing(work, capsys):
    refused(["plot", "victim", "--out", "/proc/x.png"], work, capsys, codes=(4,),
            message="cannot write /proc/x.png")


# ---- configuration files -------------------------------------------------------------------
BASE_TOML = """
[case]
name = "poiseuille"
preset = "morris"
[case.parameters]
ny = 11
nx = 11
[run]
t_end = 0.01
[output]
plot = false
directory = "{directory}"
"""
TOML_CASES: list[tuple[str, str]] = [
    # the configuration's output directory is another run's
    (BASE_TOML.format(directory="../victim"), "holds the files of another run"),
    (BASE_TOML.format(directory="../victim/"), "holds the files of another run"),
    (BASE_TOML.format(directory="../victim/snapshots/.."), "holds the files of another run"),
    (BASE_TOML.format(directory="../afile"), "is a file, not a directory"),
    (BASE_TOML.format(directory="../afile/x"), "is a file"),
    (BASE_TOML.format(directory=""), "[output] directory must be a non-empty string"),
    (BASE_TOML.format(directory="x").replace('directory = "x"', "directory = 3"),
     "[output] directory must be"),
    # bad end times through a configuration
    *[(BASE_TOML.format(directory="../victim").replace("t_end = 0.01", f"t_end = {t}"),
       "t_end must be a finite number > 0") for t in ("nan", "0", "-1", "-inf", "inf")],
    (BASE_TOML.format(directory="../victim").replace("t_end = 0.01", "t_end = 1e300"),
     "steps is refused"),
    (BASE_TOML.format(directory="../victim").replace("t_end = 0.01", 't_end = "1"'),
     "t_end must be a finite number > 0"),
    (BASE_TOML.format(directory="../victim") + "[simulation]\ndt = 1e-30\n", "steps"),
    (BASE_TOML.format(directory="../victim").replace("[run]\n", "[run]\nreport_times = [5.0]\n"),
     "report_times go beyond t_end"),
    (BASE_TOML.format(directory="../victim") + "[output.snapshots]\ntimes = [5.0]\n",
     "lie beyond t_end"),
    (BASE_TOML.format(directory="../victim") + '[output.snapshots]\ndirectory = "../x"\n',
     "must be a relative path inside the output directory"),
    (BASE_TOML.format(directory="../victim") + '[output.snapshots]\nprefix = "a/b"\n',
     "prefix must be a plain file name"),
    (BASE_TOML.format(directory="../victim") + "[output.snapshots]\nevery = 0\n",
     "every must be an integer >= 1"),
    (BASE_TOML.format(directory="../victim") + '[output.snapshots]\nformats = []\n',
     "at least one of"),
    (BASE_TOML.format(directory="../victim") + "[checkpoint]\nevery_steps = 0\n",
     "every_steps must be an integer >= 1"),
    (BASE_TOML.format(directory="../victim") + "[checkpoint]\n", "needs every_steps"),
    (BASE_TOML.format(directory="../victim") + "[components.kernel]\ndim = 4\n", "dim"),
    (BASE_TOML.format(directory="../victim") + '[components.viscosity]\nname = "nope"\n',
     "no viscosity component named 'nope'"),
    (BASE_TOML.format(directory="../victim") + "[components.eos]\nc = -1.0\n", "c must be"),
    (BASE_TOML.format(directory="../victim") + "[simulation]\ndensity_band = [2.0, 3.0]\n",
     "density_band must be"),
    (BASE_TOML.format(directory="../victim") + "[simulation]\nt_ned = 1\n", "unknown key"),
    (BASE_TOML.format(directory="../victim") + "[bogus]\n", "unknown key 'bogus'"),
    (BASE_TOML.format(directory="../victim").replace("ny = 11", "ny = 10000000000000000000000"),
     "of memory"),
    (BASE_TOML.format(directory="../victim").replace("ny = 11", "ny = 1e22"),
     "ny must be an integer"),
    (BASE_TOML.format(directory="../victim").replace("ny = 11", "h_factor = 1e-9"),
     "error"),
    (BASE_TOML.format(directory="../victim").replace('name = "poiseuille"', 'name = "nope"'),
     "no cases component named 'nope'"),
    (BASE_TOML.format(directory="../victim").replace('preset = "morris"', 'preset = 3'),
     "preset must be a string"),
    ("[case\nname=", "is not valid TOML"),
    ("", "needs a [case] table"),
    ("case = 3\n", "[case] must be a table"),
    ("[case]\n", "[case] needs name"),
    ("\x00\x01\x02binary", "is not valid TOML"),
]


@pytest.mark.parametrize(("text", "message"), TOML_CASES,
                         ids=[f"toml{k}" for k in range(len(TOML_CASES))])
def test_bad_configuration_file(text, message, work, capsys):
    folder = work / "cfgs"
    folder.mkdir()
    path = folder / "run.toml"
    path.write_text(text)
    # from another working directory too: the output directory is the file's
    refused(["run", str(path), "-q"], work, capsys, message=message)


def test_configuration_that_is_not_text_or_not_a_file(work, capsys):
    (work / "cfgs").mkdir()
    (work / "cfgs" / "utf16.toml").write_bytes("[case]\n".encode("utf-16"))
    refused(["run", "cfgs/utf16.toml"], work, capsys, message="cannot read the configuration")
    (work / "cfgs" / "dir.toml").mkdir()
    refused(["run", "cfgs/dir.toml"], work, capsys, message="cannot read the configuration")


# ---- checkpoint files ------------------------------------------------------------------------
def _arrays(path: Path) -> dict[str, np.ndarray]:
    with np.load(path, allow_pickle=False) as z:
        return {k: z[k] for k in z.files}


def _save(path: Path, arrays: dict[str, np.ndarray]) -> None:
    buf = io.BytesIO()
    np.savez_compressed(buf, **arrays)
    path.write_bytes(buf.getvalue())


def _meta_change(**change) -> Callable[[dict], None]:
    def edit(a: dict) -> None:
        meta = json.loads(str(a["meta"]))
        for k, v in change.items():
            if v is _DROP:
                meta.pop(k, None)
            else:
                meta[k] = v
        a["meta"] = np.array(json.dumps(meta))

    return edit


_DROP = object()


def _set(key: str, value) -> Callable[[dict], None]:
    def edit(a: dict) -> None:
        if value is _DROP:
            for k in [k for k in a if k == key or k.startswith(key + "/")]:
                del a[k]
        else:
            a[key] = value

    return edit


def _other_case_config(a: dict) -> None:
    meta = json.loads(str(a["meta"]))
    meta["config"] = meta["config"].replace("ny = 11", "ny = 13")
    a["meta"] = np.array(json.dumps(meta))


CRAFTED: dict[str, tuple[Callable[[dict], None], str]] = {
    "no meta": (_set("meta", _DROP), "metadata are missing"),
    "meta a list": (_set("meta", np.array("[1, 2]")), "not a JSON object"),
    "meta not JSON": (_set("meta", np.array("{not json")), "metadata are missing"),
    "meta a number": (_set("meta", np.array(3.0)), "metadata are missing"),
    "meta of strings": (_set("meta", np.array(["a", "b"])), "metadata are missing"),
    "no config": (_meta_change(config=_DROP), "hold no configuration"),
    "config a number": (_meta_change(config=3), "hold no configuration"),
    "config not TOML": (_meta_change(config="[case"), "is not valid TOML"),
    "config of no case": (_meta_change(config="[run]\nt_end = 1.0\n"), "needs a [case]"),
    "config of another size": (_other_case_config, "another configuration"),
    "format 0": (_meta_change(format=0), "checkpoint format 0"),
    "no format": (_meta_change(format=_DROP), "checkpoint format None"),
    "restarts a word": (_meta_change(restarts="x"), "'restarts' must be an integer >= 0"),
    "restarts negative": (_meta_change(restarts=-1), "'restarts' must be an integer >= 0"),
    "checkpoints fractional": (_meta_change(checkpoints=1.5), "'checkpoints' must be"),
    "wall time a word": (_meta_change(wall_time_s="x"), "'wall_time_s' must be a number"),
    "checkpoint time negative": (_meta_change(checkpoint_time_s=-1.0), "'checkpoint_time_s'"),
    "no recorder": (_set("observers/recorder", _DROP), "holds no recorder state"),
    "records not JSON": (_set("observers/recorder/records", np.array("[{")),
                         "'records' is not valid JSON"),
    "records a dict": (_set("observers/recorder/records", np.array('{"a": 1}')),
                       "must be a list of"),
    "records without t": (_set("observers/recorder/records", np.array('[{"errors": {}}]')),
                          "must be a list of"),
    "records a number": (_set("observers/recorder/records", np.array(1.0)), "has no 'records'"),
    "summary a list": (_set("observers/recorder/summary", np.array("[]")),
                       "must be a JSON object"),
    "summary without errors": (_set("observers/recorder/summary", np.array('{"a": 1}')),
                               "must be a JSON object with a list of errors"),
    "no summary": (_set("observers/recorder/summary", _DROP), "has no 'summary'"),
    "summary errors not numbers": (_set("observers/recorder/summary",
                                        np.array('{"errors": [{"t": "x"}]}')),
                                   "each {\"t\": ..., metric: number}"),
    "record errors not numbers": (_set("observers/recorder/records",
                                       np.array('[{"t": 0.02, "errors": {"l2": "bad"}}]')),
                                  "with numbers"),
    "profile of two lengths": (_set("observers/recorder/profile/0/vx", np.zeros(3)),
                               "the recorded profile 0 must hold"),
    "no positions": (_set("sim/particles/x", _DROP), "lacks 'particles/x'"),
    "positions of another shape": (_set("sim/particles/x", np.zeros((10, 2))),
                                   "another configuration"),
    "fluid mask flipped": (lambda a: a.__setitem__("sim/particles/fluid",
                                                   ~a["sim/particles/fluid"]),
                           "fluid mask differs"),
    "no time": (_set("sim/t", _DROP), "lacks 't'"),
    "time a word": (_set("sim/t", np.array("soon")), "does not hold a state"),
    "snapshot list not JSON": (_set("observers/snapshots/index", np.array("[")),
                               "is not valid JSON"),
    "snapshot list a dict": (_set("observers/snapshots/index", np.array('{"a": 1}')),
                             "must be a JSON list"),
    "snapshot outside": (_set("observers/snapshots/index",
                              np.array('[{"step": 0, "t": 0.0, "files": ["../../evil"]}]')),
                         "must be a relative path inside"),
    "snapshot entry bad": (_set("observers/snapshots/index",
                                np.array('[{"step": "0", "t": 0.0, "files": ["a"]}]')),
                           "snapshot entry 0 must be"),
    "snapshot dim 7": (_set("observers/snapshots/dim", np.array(7)), "dim must be"),
}


def _truncate(size: int | Callable[[int], int]) -> Callable[[Path], None]:
    def edit(path: Path) -> None:
        data = path.read_bytes()
        n = size(len(data)) if callable(size) else size
        path.write_bytes(data[:n])

    return edit


def _flip_member(index: int) -> Callable[[Path], None]:
    """Flip one byte in the middle of the compressed data of member ``index``."""
    def edit(path: Path) -> None:
        data = bytearray(path.read_bytes())
        with zipfile.ZipFile(path) as zf:
            info = zf.infolist()[index % len(zf.infolist())]
        header = data[info.header_offset:info.header_offset + 30]
        name_len = int.from_bytes(header[26:28], "little")
        extra_len = int.from_bytes(header[28:30], "little")
        start = info.header_offset + 30 + name_len + extra_len
        data[start + info.compress_size // 2] ^= 0x5A
        path.write_bytes(bytes(data))

    return edit


def _random_bytes(n: int, prefix: bytes = b"") -> Callable[[Path], None]:
    def edit(path: Path) -> None:
        rng = np.random.default_rng(n)
        path.write_bytes(prefix + rng.integers(0, 256, n, dtype=np.uint8).tobytes())

    return edit


def _object_array(path: Path) -> None:
    a = _arrays(path)
    buf = io.BytesIO()
    np.savez(buf, **a, evil=np.array([{"a": 1}], dtype=object))
    path.write_bytes(buf.getvalue())


DAMAGED: dict[str, tuple[Callable[[Path], None], str]] = {
    **{f"truncated to {n} bytes": (_truncate(n), "checkpoint")
       for n in (0, 1, 3, 4, 22, 100, 1000, 10000)},
    **{f"truncated to {f:.0%}": (_truncate(lambda n, f=f: int(n * f)), "damaged")
       for f in (0.3, 0.6, 0.9)},
    "truncated by one byte": (_truncate(lambda n: n - 1), "damaged"),
    "truncated to half": (_truncate(lambda n: n // 2), "damaged"),
    "truncated to a tenth": (_truncate(lambda n: n // 10), "damaged"),
    **{f"byte flipped in member {k}": (_flip_member(k), "damaged") for k in range(0, 43, 3)},
    **{f"{n} random bytes": (_random_bytes(n), "is not a pysph_lite checkpoint")
       for n in (1, 64, 5000)},
    "random bytes after a zip header": (_random_bytes(5000, b"PK\x03\x04"), "damaged"),
    "an empty zip": (lambda p: p.write_bytes(b"PK\x05\x06" + bytes(18)), "metadata"),
    "a text file": (lambda p: p.write_text("checkpoint\n"), "not a pysph_lite checkpoint"),
    "a pickled object": (_object_array, "Python objects"),
}


def _crafted(edit: Callable[[dict], None]) -> Callable[[Path], None]:
    def apply(path: Path) -> None:
        a = _arrays(path)
        edit(a)
        _save(path, a)

    return apply


CHECKPOINT_CASES = {**DAMAGED, **{k: (_crafted(e), m) for k, (e, m) in CRAFTED.items()}}


@pytest.mark.parametrize("name", list(CHECKPOINT_CASES))
def test_bad_checkpoint(name, work, capsys):
    damage, message = CHECKPOINT_CASES[name]
    damage(work / "victim" / "checkpoint.npz")
    err = refused(["resume", "victim"], work, capsys, message=message)
    assert "checkpoint" in err and "allow_pickle" not in err


def test_missing_or_odd_checkpoint(work, capsys):
    (work / "victim" / "checkpoint.npz").unlink()
    refused(["resume", "victim"], work, capsys, message="no checkpoint at")
    (work / "victim" / "checkpoint.npz").mkdir()
    refused(["resume", "victim"], work, capsys, message="no checkpoint at")


# ---- snapshot files and index.json -------------------------------------------------------------
def _last_snapshot(work: Path, suffix: str) -> Path:
    index = json.loads((work / "victim" / "snapshots" / "index.json").read_text())
    return work / "victim" / next(f for f in index["snapshots"][-1]["files"]
                                  if f.endswith(suffix))


def _only_vtu(work: Path) -> None:
    """Make the index list the .vtu file of the last snapshot only (so plot reads it)."""
    path = work / "victim" / "snapshots" / "index.json"
    index = json.loads(path.read_text())
    last = index["snapshots"][-1]
    last["files"] = [f for f in last["files"] if f.endswith(".vtu")]
    path.write_text(json.dumps(index))


def _npz_crafted(edit: Callable[[dict], None]) -> Callable[[Path], None]:
    return _crafted(edit)


SNAPSHOT_CASES: dict[str, tuple[str, Callable[[Path], None], str]] = {
    **{f"npz truncated to {n}": (".npz", _truncate(n), "snapshot") for n in (0, 10, 200, 2000)},
    "npz truncated by one": (".npz", _truncate(lambda n: n - 1), "damaged"),
    **{f"npz byte flipped in member {k}": (".npz", _flip_member(k), "damaged")
       for k in range(0, 8)},
    "npz random bytes": (".npz", _random_bytes(3000), "is not a pysph_lite snapshot"),
    "npz pickled object": (".npz", _object_array, "Python objects"),
    "npz without x": (".npz", _npz_crafted(_set("x", _DROP)), "it lacks x"),
    "npz without fields": (".npz", _npz_crafted(_set("fields", _DROP)), "it lacks fields"),
    "npz x 1-D": (".npz", _npz_crafted(_set("x", np.zeros(5))), "positions x must be"),
    "npz x 4 columns": (".npz", _npz_crafted(_set("x", np.zeros((5, 4)))), "positions x"),
    "npz x of strings": (".npz", _npz_crafted(_set("x", np.array([["a", "b"]]))), "positions"),
    "npz fluid short": (".npz", _npz_crafted(_set("fluid", np.ones(3, bool))), "fluid mask"),
    "npz lists an absent field": (".npz", _npz_crafted(_set("fields", np.array(["v", "w"]))),
                                  "does not hold them"),
    "npz field of other rows": (".npz", _npz_crafted(_set("v", np.zeros((3, 2)))),
                                "field 'v' must be"),
    "npz t a word": (".npz", _npz_crafted(_set("t", np.array("now"))), "wrong type"),
    "npz step fractional": (".npz", _npz_crafted(_set("step", np.array(1.5))), "wrong type"),
    "vtu truncated": (".vtu", _truncate(lambda n: n // 2), "not a readable .vtu"),
    "vtu empty": (".vtu", _truncate(0), "not a readable .vtu"),
    "vtu random bytes": (".vtu", _random_bytes(4000), "not a readable .vtu"),
    "vtu byte flipped": (".vtu", lambda p: p.write_bytes(p.read_bytes().replace(b"<Piece",
                                                                              b"<Pieco", 1)),
                         "not a readable .vtu"),
}


@pytest.mark.parametrize("name", list(SNAPSHOT_CASES))
def test_bad_snapshot(name, work, capsys):
    suffix, damage, message = SNAPSHOT_CASES[name]
    if suffix == ".vtu":
        _only_vtu(work)
    damage(_last_snapshot(work, suffix))
    err = refused(["plot", "victim"], work, capsys, message=message)
    assert "snap_" in err


INDEX_CASES: dict[str, tuple[bytes, str]] = {
    "empty": (b"", "not valid JSON"),
    "garbage": (b"{[", "not valid JSON"),
    "not UTF-8": (b"\xff\xfe\x00", "not UTF-8 text"),
    "a list": (b"[]", "must be a JSON object"),
    "no snapshots": (b'{"dim": 2}', "must be a JSON object with a \"snapshots\" list"),
    "snapshots a string": (b'{"snapshots": "x"}', "must be a JSON list"),
    "entry a number": (b'{"snapshots": [3]}', "snapshot entry 0 must be"),
    "entry without files": (b'{"snapshots": [{"step": 0, "t": 0.0}]}', "entry 0 must be"),
    "no files": (b'{"snapshots": [{"step": 0, "t": 0.0, "files": []}]}', "entry 0 must be"),
    "file a number": (b'{"snapshots": [{"step": 0, "t": 0.0, "files": [1]}]}', "entry 0"),
    "file outside": (b'{"snapshots": [{"step": 0, "t": 0.0, "files": ["../../x.npz"]}]}',
                     "inside the output directory"),
    "file absolute": (b'{"snapshots": [{"step": 0, "t": 0.0, "files": ["/etc/passwd"]}]}',
                      "relative path"),
    "file missing": (b'{"snapshots": [{"step": 0, "t": 0.0, "files": ["snapshots/x.npz"]}]}',
                     "no snapshot file"),
    "file not a snapshot": (b'{"snapshots": [{"step": 0, "t": 0.0, "files": ["summary.json"]}]}',
                            "snapshots are .npz or .vtu files"),
    "step negative": (b'{"snapshots": [{"step": -1, "t": 0.0, "files": ["a.npz"]}]}', "entry 0"),
    "step a word": (b'{"snapshots": [{"step": "1", "t": 0.0, "files": ["a.npz"]}]}', "entry 0"),
    "t a word": (b'{"snapshots": [{"step": 1, "t": "soon", "files": ["a.npz"]}]}', "entry 0"),
    "t NaN": (b'{"snapshots": [{"step": 1, "t": NaN, "files": ["a.npz"]}]}', "entry 0"),
    "dim 7": (b'{"dim": 7, "snapshots": []}', "dim must be 1, 2 or 3"),
    "dim a word": (b'{"dim": "2", "snapshots": []}', "dim must be 1, 2 or 3"),
    "no entries": (b'{"dim": 2, "snapshots": []}', "has no snapshots yet"),
}


@pytest.mark.parametrize("name", list(INDEX_CASES))
def test_bad_snapshot_index(name, work, capsys):
    text, message = INDEX_CASES[name]
    (work / "victim" / "snapshots" / "index.json").write_bytes(text)
    refused(["plot", "victim"], work, capsys, message=message)


def test_bad_index_beside_a_vtu(work, capsys):
    _only_vtu(work)
    index = work / "victim" / "snapshots" / "index.json"
    index.write_text(index.read_text().replace('"dim": 2', '"dim": 9'))
    refused(["plot", "victim"], work, capsys, message="dim must be 1, 2 or 3")


def test_the_corpus_is_large_enough():
    total = (len(CLI_CASES) + len(TOML_CASES) + len(CHECKPOINT_CASES) + len(SNAPSHOT_CASES)
             + len(INDEX_CASES) + 2 + 2 + 2 + 1)
    assert total >= 150, total
