"""The entry-point registry: look-up, unknown names, broken and duplicate plugins."""

from __future__ import annotations

import importlib.metadata as md
import warnings

import attrs
import pytest

from pysph_lite import registry
from pysph_lite.cli import main, plugins_table
from pysph_lite.errors import PluginWarning, UnknownComponentError
from pysph_lite.kernels import CubicSpline, Kernel


@attrs.define
class FakeDist:
    name: str


@attrs.define
class FakeEntryPoint:
    name: str
    value: str
    dist: FakeDist
    target: object = None
    error: Exception | None = None

    def load(self):
        if self.error is not None:
            raise self.error
        return self.target


@attrs.frozen
class OtherCubic(CubicSpline):
    """Same shape, different class: stands in for a third-party kernel."""


@pytest.fixture
def fake_registry():
    real = md.entry_points

    def install(extra_kernels):
        def source(group):
            eps = list(real(group=group))
            if group == "pysph_lite.kernels":
                eps += extra_kernels
            return eps

        registry.set_entry_point_source(source)

    yield install
    registry.set_entry_point_source(None)


def test_builtins_are_registered_through_entry_points():
    # The built-ins come from pysph-lite's own pyproject, not a hard-coded table.
    eps = {ep.name: ep for ep in md.entry_points(group="pysph_lite.kernels")}
    assert "cubic_spline" in eps
    entry = {e.name: e for e in registry.entries("kernels")}["cubic_spline"]
    assert entry.distribution == "pysph-lite"
    assert entry.cls is CubicSpline


def test_lookup_by_name_and_by_class():
    assert registry.get("kernels", "cubic_spline") is CubicSpline
    assert registry.get("kernels", CubicSpline) is CubicSpline
    assert registry.create("kernels", "cubic_spline", dim=3).dim == 3
    with pytest.raises(UnknownComponentError, match="not a Kernel subclass"):
        registry.get("kernels", dict)


def test_unknown_name_lists_the_available():
    with pytest.raises(UnknownComponentError) as err:
        registry.get("kernels", "cubic_splin")
    assert "cubic_spline" in str(err.value) and "cubic_splin" in str(err.value)
    with pytest.raises(UnknownComponentError, match="groups are"):
        registry.names("nonsense")


def test_broken_plugin_warns_and_the_rest_works(fake_registry):
    fake_registry([FakeEntryPoint("broken", "brokenpkg.mod:K", FakeDist("broken-plugin"),
                                  error=ImportError("No module named 'brokenpkg'"))])
    with pytest.warns(PluginWarning, match=r"broken-plugin.*No module named 'brokenpkg'"):
        names = registry.names("kernels")
    assert "broken" not in names and "cubic_spline" in names
    assert registry.get("kernels", "cubic_spline") is CubicSpline


def test_entry_point_of_wrong_type_is_ignored(fake_registry):
    fake_registry([FakeEntryPoint("notakernel", "x:y", FakeDist("odd-plugin"), target=dict)])
    with pytest.warns(PluginWarning, match="not a subclass of Kernel"):
        assert "notakernel" not in registry.names("kernels")


def test_duplicate_names_warn_and_choose_deterministically(fake_registry):
    fake = [
        FakeEntryPoint("cubic_spline", "zzz:OtherCubic", FakeDist("zzz-kernels"),
                       target=OtherCubic),
        FakeEntryPoint("shared", "bbb:OtherCubic", FakeDist("bbb-kernels"), target=OtherCubic),
        FakeEntryPoint("shared", "aaa:CubicSpline", FakeDist("aaa-kernels"), target=CubicSpline),
    ]
    for order in (fake, fake[::-1]):
        fake_registry(order)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            # The project's own distribution wins a clash with a plugin ...
            assert registry.get("kernels", "cubic_spline") is CubicSpline
            # ... and between plugins the first distribution name in sort order wins.
            assert registry.get("kernels", "shared") is CubicSpline
        messages = [str(w.message) for w in caught if issubclass(w.category, PluginWarning)]
        assert any("'cubic_spline'" in m and "zzz-kernels" in m for m in messages)
        assert any("'shared'" in m and "bbb-kernels" in m for m in messages)
        # The losers stay reachable by qualified name.
        assert registry.get("kernels", "zzz-kernels:cubic_spline") is OtherCubic
        assert registry.get("kernels", "bbb-kernels:shared") is OtherCubic


def test_plugins_command_lists_every_group(capsys):
    assert main(["plugins"]) == 0
    out = capsys.readouterr().out
    for group in registry.GROUPS:
        assert f"[pysph_lite.{group}]" in out
    assert "cubic_spline" in out and "pysph_lite.kernels.cubic:CubicSpline" in out
    assert "(pysph-lite)" in out
    assert plugins_table() in out


def test_every_registered_component_derives_from_its_base():
    bases = registry._base_classes()
    for group in registry.GROUPS:
        for entry in registry.entries(group):
            assert issubclass(entry.cls, bases[group])
    assert issubclass(registry.get("kernels", "cubic_spline"), Kernel)


def test_failed_and_shadowed_plugins_have_rows_with_their_reason(fake_registry, capsys):
    fake_registry([
        FakeEntryPoint("broken", "brokenpkg.mod:K", FakeDist("broken-plugin"),
                       error=ImportError("No module named 'brokenpkg'")),
        FakeEntryPoint("notakernel", "odd:thing", FakeDist("odd-plugin"), target=dict),
        FakeEntryPoint("cubic_spline", "zzz:OtherCubic", FakeDist("zzz-kernels"),
                       target=OtherCubic),
    ])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert main(["plugins"]) == 0
    out = capsys.readouterr().out
    rows = {line.split()[0] + " " + line.split()[1]: line for line in out.splitlines()
            if line.startswith("  ")}
    assert "FAILED: failed to load: ImportError: No module named 'brokenpkg'" in \
        rows["broken brokenpkg.mod:K"] and "(broken-plugin)" in rows["broken brokenpkg.mod:K"]
    assert "NOT A SUBCLASS: loads <class 'dict'>" in rows["notakernel odd:thing"]
    assert ("SHADOWED: shadowed by pysph-lite (pysph_lite.kernels.cubic:CubicSpline); use "
            "'zzz-kernels:cubic_spline'") in rows["cubic_spline zzz:OtherCubic"]
    kinds = {p.name: p.kind for p in registry.problems("kernels")}
    assert kinds == {"broken": "failed", "notakernel": "not a subclass",
                     "cubic_spline": "shadowed"}


def test_unknown_name_says_that_it_failed_to_load(fake_registry):
    fake_registry([FakeEntryPoint("broken", "brokenpkg.mod:K", FakeDist("broken-plugin"),
                                  error=ImportError("No module named 'brokenpkg'"))])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with pytest.raises(UnknownComponentError,
                           match=r"no kernels component named 'broken': plugin 'broken-plugin' "
                                 r"registers it \(brokenpkg\.mod:K\) but it failed to load: "
                                 r"ImportError: No module named 'brokenpkg'; available: "):
            registry.get("kernels", "broken")


@pytest.fixture
def plugin_module(tmp_path, monkeypatch):
    """A real module on sys.path that fails at import on line 3, behind a real EntryPoint."""
    source = '"""A plugin."""\n\nraise RuntimeError("boom")\n'
    (tmp_path / "failing_plugin_mod.py").write_text(source)
    monkeypatch.syspath_prepend(str(tmp_path))
    ep = md.EntryPoint(name="failing", value="failing_plugin_mod:K", group="pysph_lite.kernels")
    return tmp_path / "failing_plugin_mod.py", ep


def test_plugin_warning_points_at_the_plugin(fake_registry, plugin_module):
    path, ep = plugin_module
    fake_registry([ep])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        registry.names("kernels")
    ours = [w for w in caught if issubclass(w.category, PluginWarning)]
    assert len(ours) == 1 and "RuntimeError: boom" in str(ours[0].message)
    assert ours[0].filename == str(path) and ours[0].lineno == 3


def test_warnings_as_errors_do_not_let_a_broken_plugin_break_the_rest(fake_registry, caplog,
                                                                      plugin_module):
    fake_registry([plugin_module[1]])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert registry.get("kernels", "cubic_spline") is CubicSpline
        assert "failing" not in registry.names("kernels")
    assert any("failing_plugin_mod:K" in r.getMessage() and r.levelname == "ERROR"
               for r in caplog.records)


def test_distributions_come_from_metadata_without_importing_a_component(fake_registry):
    # A run records the versions of every distribution offering components; reading them
    # must not import the components (nor fail on one that cannot be imported).
    loaded = []

    @attrs.define
    class Watched(FakeEntryPoint):
        def load(self):
            loaded.append(self.name)
            return super().load()

    broken = Watched("broken", "nowhere:K", FakeDist("pysph-lite-broken"),
                     error=ImportError("no module named nowhere"))
    fake_registry([broken])
    found = registry.distributions()
    assert loaded == []
    assert found["pysph-lite-broken"] == "unknown"  # the fake distribution has no version
    assert found["pysph-lite"] == md.version("pysph-lite")
    assert list(found) == sorted(found)
