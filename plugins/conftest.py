"""Collect a plugin's tests only where the plugin is installed.

Each folder here is a separate distribution; its tests import it as installed
(``pip install ./plugins/<name>``; the README's test command installs all of
them). A folder whose distribution is not installed is skipped at collection
and named in the summary; on CI (``CI=true``) tests/test_plugins.py fails
instead, so a missing install cannot pass unnoticed.
"""

from __future__ import annotations

import importlib.metadata as md
import re
from pathlib import Path

HERE = Path(__file__).resolve().parent
_missing: list[str] = []


def distribution_name(folder: Path) -> str | None:
    """The ``[project] name`` of a plugin folder's pyproject.toml."""
    pyproject = folder / "pyproject.toml"
    if not pyproject.is_file():
        return None
    found = re.search(r'^name\s*=\s*"([^"]+)"', pyproject.read_text(), flags=re.M)
    return found.group(1) if found else None


def pytest_ignore_collect(collection_path: Path, config) -> bool | None:
    path = Path(collection_path).resolve()
    if path.parent != HERE or not path.is_dir():
        return None
    name = distribution_name(path)
    if name is None:
        return None
    try:
        md.distribution(name)
    except md.PackageNotFoundError:
        _missing.append(name)
        return True
    return None


def pytest_terminal_summary(terminalreporter) -> None:
    if _missing:
        terminalreporter.write_line(
            "plugins not installed, their tests were not collected: " + ", ".join(_missing)
            + " (pip install ./plugins/*/)")
