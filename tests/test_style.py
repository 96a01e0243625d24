"""The code is formatted and linted: ``ruff format --check`` and ``ruff check`` pass, and
``mypy`` type-checks the package."""

import importlib.util
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("command", [["format", "--check"], ["check"]])
def test_ruff(command):
    ruff = shutil.which("ruff")
    if ruff is None:
        pytest.fail("ruff is not installed: pip install '.[test]'")
    p = subprocess.run([ruff, *command, "."], cwd=ROOT, capture_output=True, text=True)
    assert p.returncode == 0, (p.stdout + p.stderr)[-4000:]


@pytest.mark.slow
def test_mypy():
    """The type checker passes on the package (settings in pyproject.toml, [tool.mypy])."""
    if importlib.util.find_spec("mypy") is None:
        pytest.fail("mypy is not installed: pip install '.[test]'")
    p = subprocess.run(
        [sys.executable, "-m", "mypy", "src/vivjax"], cwd=ROOT, capture_output=True, text=True
    )
    if p.returncode != 0:
        pytest.fail(
            "mypy src/vivjax found errors:\n" + (p.stdout + p.stderr)[-4000:], pytrace=False
        )
