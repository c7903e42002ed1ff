"""pytest plugin of pysph_lite (entry point ``pytest11``): the conformance kit as fixtures.

Installed with pysph_lite, so any test suite can write::

    def test_my_kernel(check_conformance):
        check_conformance("kernels", "my_kernel")

Options: ``--conformance-examples=N`` sets the hypothesis examples of every
check (default: the loaded hypothesis profile's ``max_examples``). The test
report header lists the components that plugins add to the registry.

Nothing heavy is imported until a fixture is used, so the plugin costs
nothing in test suites that do not use it (and works without hypothesis).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import pytest


def pytest_addoption(parser: pytest.Parser) -> None:
    group = parser.getgroup("pysph_lite", "pysph_lite conformance kit")
    group.addoption("--conformance-examples", type=int, default=None, metavar="N",
                    help="hypothesis examples per pysph_lite conformance check")


def pytest_configure(config: pytest.Config) -> None:
    n = config.getoption("conformance_examples", default=None)
    if n is not None:
        from pysph_lite.testing import set_default_examples

        set_default_examples(n)


def pytest_report_header(config: pytest.Config) -> str | None:
    try:
        from pysph_lite import registry
    except Exception:  # pragma: no cover - a broken install must not stop pytest
        return None
    extra = []
    for group in registry.GROUPS:
        try:
            entries = registry.entries(group)
        except Exception:  # pragma: no cover
            continue
        extra += [f"{group}:{e.name} ({e.distribution})" for e in entries
                  if e.distribution != registry.OWN_DISTRIBUTION]
    return "pysph_lite plugins: " + (", ".join(extra) if extra else "none")


@pytest.fixture
def check_conformance() -> Callable[..., list[str]]:
    """``check_conformance(group, component, **options)``: run the kit's check for ``group``."""
    from pysph_lite.testing import check_component

    def run(group: str, component: Any, **options: Any) -> list[str]:
        return check_component(group, component, **options)

    return run
