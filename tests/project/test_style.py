"""The code's style is ruff's, as configured in pyproject.toml (lint and format): this runs both on the whole tree,
so that CI (``.ci/run``, the README's test command) fails on a file that breaks them, naming it."""

from __future__ import annotations

import importlib.util
import subprocess
import sys

import pytest
from conftest import REPO

pytestmark = pytest.mark.skipif(importlib.util.find_spec("ruff") is None, reason="ruff is in the dev extra")


@pytest.mark.parametrize("command", [["check", "."], ["format", "--check", "."]], ids=["lint", "format"])
def test_ruff_passes(command: list[str]) -> None:
    done = subprocess.run(
        [sys.executable, "-m", "ruff", *command], cwd=REPO, capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-2000:]


def test_ruff_fails_on_a_file_that_breaks_it(tmp_path) -> None:
    """Both halves: an unused import and an unformatted line are each refused, naming the file."""
    bad = tmp_path / "bad.py"
    bad.write_text("import os\nx = ( 1,2 )\n")
    config = ["--config", str(REPO / "pyproject.toml")]
    lint = subprocess.run([sys.executable, "-m", "ruff", "check", *config, str(bad)], capture_output=True, text=True)
    fmt = subprocess.run(
        [sys.executable, "-m", "ruff", "format", "--check", *config, str(bad)], capture_output=True, text=True
    )
    assert lint.returncode == 1 and "F401" in lint.stdout and "bad.py" in lint.stdout
    assert fmt.returncode == 1 and "bad.py" in fmt.stdout + fmt.stderr
