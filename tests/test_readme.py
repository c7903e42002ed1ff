"""The README's Python examples run as written, and its quick-start commands are the CI's."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()
BLOCKS = re.findall(r"```python\n(.*?)```", README, flags=re.S)


@pytest.mark.parametrize("index", range(len(BLOCKS)))
def test_python_block_runs(index, tmp_path):
    script = tmp_path / f"block{index}.py"
    script.write_text(BLOCKS[index])
    proc = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                          cwd=tmp_path, timeout=300)
    assert proc.returncode == 0, proc.stderr


def test_quick_start_has_exactly_two_commands():
    cmds = re.findall(r"<!-- quickstart:(\w+) -->\n```sh\n(.*?)\n```", README)
    assert [name for name, _ in cmds] == ["run", "test"]
    run, test = (c for _, c in cmds)
    assert "pysph-lite run poiseuille" in run and "pytest" in test
    ci = (ROOT / ".ci" / "run").read_text()
    assert "quickstart:test" in ci


def test_lucy_kernel_from_readme_passes_the_moment_checks():
    # The README's subclass example is a real kernel: check its normalisation.
    import math

    from scipy import integrate

    ns: dict = {}
    exec(BLOCKS[1], ns)
    Lucy = ns["Lucy"]
    for dim, area in ((1, 2.0), (2, 2 * math.pi), (3, 4 * math.pi)):
        k = Lucy(dim=dim)
        def integrand(r, k=k, dim=dim, area=area):
            return k.W(r, 0.7) * area * r ** (dim - 1)

        val, _ = integrate.quad(integrand, 0, 0.7)
        assert val == pytest.approx(1.0, abs=1e-10)
