"""The public API's types, checked by mypy --strict the way a user's editor would: a correct
script passes (tests/typing/user_script.py), and the mistakes types exist to catch are caught."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

pytest.importorskip("mypy")

HERE = Path(__file__).resolve().parent


def mypy(path: Path) -> subprocess.CompletedProcess[str]:
    # follow-imports=silent: dmpkit's types are used, its own modules are not reported on
    return subprocess.run(
        [sys.executable, "-m", "mypy", "--strict", "--follow-imports=silent", str(path)],
        capture_output=True,
        text=True,
    )


@pytest.mark.slow
def test_a_correct_user_script_passes_mypy_strict():
    res = mypy(HERE / "typing" / "user_script.py")
    assert res.returncode == 0, res.stdout + res.stderr


def test_mypy_catches_typos_and_wrong_options(tmp_path):
    script = tmp_path / "mistakes.py"
    script.write_text(
        textwrap.dedent(
            """
            import numpy as np
            import dmpkit

            t = np.linspace(0.0, 1.0, 101)
            y = np.stack([t, t, t], axis=1)
            dmp = dmpkit.PositionDMP(formulation="globl").fit(t, y)   # line 7: not a formulation
            run = dmp.start(y[0], y[-1])
            run.stepp(0.002)                                          # line 9: no such method
            dmp.rollout(y[0], y[-1], integrator="rk5")                # line 10: not an integrator
            ori = dmpkit.OrientationDMP(n_kernels=10)
            ori.start([1, 0, 0, 0], [1, 0, 0, 0], branch="shortest")  # line 12: not a branch
            """
        )
    )
    res = mypy(script)
    assert res.returncode != 0
    lines = {int(line.split(":")[1]) for line in res.stdout.splitlines() if ": error:" in line}
    assert {7, 9, 10, 12} <= lines, res.stdout


def test_public_model_signatures_name_their_types():
    """The model classes' public methods and properties are typed without ``Any`` (inputs are
    ``ArrayLike``, outputs ``NDArray[np.float64]``), so an editor can check a user's call."""
    import inspect

    import dmpkit

    loose = []
    for cls in (dmpkit.DMP, dmpkit.PositionDMP, dmpkit.OrientationDMP, dmpkit.CartesianDMP):
        for name, member in inspect.getmembers(cls):
            if name.startswith("_") and name != "__init__":
                continue
            fn = member.fget if isinstance(member, property) else member
            if not callable(fn) or not hasattr(fn, "__annotations__"):
                continue
            for arg, annotation in fn.__annotations__.items():
                if "Any" in str(annotation):
                    loose.append(f"{cls.__name__}.{name}({arg}: {annotation})")
    assert not loose, loose
