"""A conformance kit for pysph_lite components: check any class against its contract.

Each ``check_*`` function takes a component class (or its registered name, or
a factory), draws inputs with hypothesis, and raises
:class:`ConformanceError` naming the violated condition and the values found.
The strategies it draws from are exported in :mod:`pysph_lite.testing.strategies`.

A plugin author's test is one line::

    from pysph_lite.testing import check_kernel

    def test_my_kernel():
        check_kernel("my_kernel")

or, with the pytest plugin that pysph_lite installs, the fixture
``check_conformance("kernels", "my_kernel")``. Needs hypothesis
(``pip install "pysph-lite[test]"``).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

try:
    import hypothesis  # noqa: F401
except ImportError as exc:  # pragma: no cover - depends on the environment
    raise ImportError(
        "pysph_lite.testing needs hypothesis: pip install 'pysph-lite[test]'") from exc

from . import strategies
from ._support import ConformanceError, build_evaluation, build_pairs, set_default_examples
from .boundaries import BOUNDARY_CHECKS, Channel, channel, check_boundary
from .cases import CASE_CHECKS, check_case
from .corrections import CORRECTION_CHECKS, check_correction
from .density import DENSITY_CHECKS, check_density_scheme
from .eos import EOS_CHECKS, check_eos
from .integrators import INTEGRATOR_CHECKS, OscillatorSystem, check_integrator
from .kernels import KERNEL_CHECKS, check_kernel
from .terms import check_mirrored

#: The check function of each registry group that has one.
CHECKS: dict[str, Callable[..., list[str]]] = {
    "kernels": check_kernel,
    "eos": check_eos,
    "density": check_density_scheme,
    "boundaries": check_boundary,
    "integrators": check_integrator,
    "corrections": check_correction,
    "cases": check_case,
}


def check_component(group: str, component: Any, **options: Any) -> list[str]:
    """Run the check of ``group`` (a key of :data:`CHECKS`) on ``component``."""
    try:
        check = CHECKS[group]
    except KeyError:
        raise ValueError(f"no conformance check for group {group!r}; groups with checks: "
                         f"{', '.join(CHECKS)}") from None
    return check(component, **options)


__all__ = [
    "BOUNDARY_CHECKS", "CASE_CHECKS", "CHECKS", "CORRECTION_CHECKS", "DENSITY_CHECKS", "EOS_CHECKS",
    "INTEGRATOR_CHECKS", "KERNEL_CHECKS", "Channel", "ConformanceError", "OscillatorSystem",
    "build_evaluation", "build_pairs", "channel", "check_boundary", "check_case", "check_component",
    "check_correction", "check_density_scheme", "check_eos", "check_integrator", "check_kernel",
    "check_mirrored",
    "set_default_examples", "strategies",
]
