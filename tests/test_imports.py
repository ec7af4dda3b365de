"""The package's import structure: the modules of python/dmpkit import each other one way (no
cycle, counting imports inside functions too), and ``import dmpkit`` loads the DMP classes
only, not the robot execution, the reproduction or the NumPy reference."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import dmpkit

PACKAGE = Path(dmpkit.__file__).resolve().parent
#: Layers ``import dmpkit`` must not load (they load on first use).
LAZY = ("clik", "metrics", "plotting", "reference", "robots", "scenarios", "sim")
#: Packages ``import dmpkit`` never loads: the paper-reproduction study imports the library,
#: not the reverse (it is imported by name: ``dmpkit.study.claims``).
NEVER = ("study",)


def module_name(path: Path) -> str:
    rel = path.relative_to(PACKAGE.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def modules() -> dict[str, Path]:
    return {module_name(p): p for p in PACKAGE.rglob("*.py")}


#: The compiled extension (no Python source; it imports nothing of the package).
COMPILED = {"dmpkit._core"}


def imports_of(name: str, path: Path, known: set[str]) -> set[str]:
    """The dmpkit modules ``name`` imports anywhere in its file."""
    is_pkg = path.name == "__init__.py"
    base = name.split(".") if is_pkg else name.split(".")[:-1]
    out = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names if a.name.split(".")[0] == "dmpkit"}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                root = base[: len(base) - node.level + 1]
                target = ".".join(root + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target.split(".")[0] != "dmpkit":
                continue
            # `from . import x` imports the submodule x when there is one
            subs = {f"{target}.{a.name}" for a in node.names} & known
            out |= subs or {target}
    return {m for m in out if m in known and m != name}


def test_no_import_cycle_in_the_package():
    mods = modules()
    known = set(mods) | COMPILED
    graph = {name: imports_of(name, path, known) for name, path in mods.items()}
    graph.update({name: set() for name in COMPILED})
    # every package imports its parent package's __init__ implicitly; that is not an edge here
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(m: str) -> None:
        state[m] = 1
        stack.append(m)
        for n in sorted(graph[m]):
            if state.get(n) == 1:
                cycle = stack[stack.index(n) :] + [n]
                raise AssertionError("import cycle: " + " -> ".join(cycle))
            if n not in state:
                visit(n)
        stack.pop()
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m)
    assert "dmpkit.dmp" in graph and "dmpkit.persist" in graph
    assert "dmpkit.dmp" in graph["dmpkit.persist"]  # persist reads documents through dmp


def test_import_dmpkit_loads_the_dmp_classes_only():
    code = (
        "import sys, dmpkit; print(' '.join(m for m in "
        f"{LAZY + NEVER!r} if 'dmpkit.' + m in sys.modules))"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert res.stdout.strip() == ""


def test_star_import_gives_classes_and_functions_and_loads_no_layer():
    code = (
        "import sys, inspect\n"
        "from dmpkit import *\n"
        "import dmpkit\n"
        "bad = [n for n in dmpkit.__all__ if not (inspect.isclass(getattr(dmpkit, n)) or "
        "callable(getattr(dmpkit, n)))]\n"
        f"lazy = [m for m in {LAZY + NEVER!r} if 'dmpkit.' + m in sys.modules]\n"
        "print(bad, lazy)"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert res.stdout.strip() == "[] []", res.stdout


#: The paper's reproduction, a layer above the library: the modules of the library never import
#: it (the study and the reproduction import the library).
REPRODUCTION = ("dmpkit.study", "dmpkit.scenarios", "dmpkit.__main__", "dmpkit._task_metrics")


def test_the_library_never_imports_the_reproduction():
    mods = modules()
    known = set(mods) | COMPILED
    layer = {m for m in mods if m.startswith(REPRODUCTION)}
    for name, path in mods.items():
        if name in layer or name == "dmpkit.metrics":  # metrics re-exports the task metrics
            continue
        wrong = {m for m in imports_of(name, path, known) if m in layer}
        assert not wrong, f"{name} imports the reproduction layer: {sorted(wrong)}"


def test_lazy_layers_load_on_first_use():
    code = "import dmpkit; dmpkit.clik.track; dmpkit.robots.KukaLWR4; print(sorted(dir(dmpkit)))"
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    for name in LAZY:
        assert repr(name) in res.stdout
    try:
        dmpkit.no_such_layer  # noqa: B018
    except AttributeError as exc:
        assert "no_such_layer" in str(exc)
    else:
        raise AssertionError("an unknown attribute must raise AttributeError")


def test_the_reproduction_layers_do_not_load_the_reference_engines():
    code = (
        "import sys, dmpkit.metrics, dmpkit.scenarios, dmpkit.plotting, dmpkit.clik; "
        "print([m for m in sys.modules if m.startswith('dmpkit.reference')])"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert res.stdout.strip() == "[]"


def test_one_module_holds_the_quaternion_algebra():
    from dmpkit import quaternion
    from dmpkit.reference import so3
    from dmpkit.robots import quat_to_rotation, rotation_to_quat

    for name in ("quat_mul", "quat_conj", "quat_normalize", "make_sign_continuous"):
        assert getattr(so3, name) is getattr(quaternion, name)
    assert quat_to_rotation is quaternion.quat_to_rotation
    assert rotation_to_quat is quaternion.rotation_to_quat
