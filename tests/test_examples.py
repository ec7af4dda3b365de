"""The numbered examples run to completion (they are documentation; they must not rot)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = sorted((Path(__file__).resolve().parents[1] / "examples").glob("[0-9][0-9]_*.py"))


def test_examples_exist() -> None:
    assert len(EXAMPLES) >= 3


@pytest.mark.slow
@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.name)
def test_example_runs(path: Path, tmp_path: Path) -> None:
    # examples that write figures take --out; give them the test's own temporary folder
    extra = ["--out", str(tmp_path)] if "--out" in path.read_text(encoding="utf-8") else []
    res = subprocess.run(
        [sys.executable, str(path), *extra], capture_output=True, text=True, timeout=120
    )
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip(), "an example should print what it shows"
