"""The engine interface is written once (python/dmpkit/_interface.py for the engines,
dmpkit.runners for the runners), and the three places that implement or describe it are
checked against that one definition: the compiled classes (dmpkit._core, through their
signatures), their stub (_core.pyi, parsed) and the NumPy reference engines (dmpkit.reference).
A member, a parameter name or a default that differs anywhere fails here; mypy.stubtest then
ties the stub to the compiled module in CI."""

from __future__ import annotations

import ast
import inspect
from pathlib import Path

import pytest

import dmpkit
import dmpkit.runners
from dmpkit import _core, _interface, reference

STUB = Path(dmpkit.__file__).parent / "_core.pyi"
CLASSES = {**_interface.ENGINES, **_interface.RUNNERS}


def members(proto: type) -> dict[str, object]:
    """The protocol's methods and properties (its bases' too), without the constructor."""
    out: dict[str, object] = {}
    for klass in reversed(proto.__mro__):
        if klass in (object,) or klass.__name__ in ("Protocol", "Generic"):
            continue
        for name, value in vars(klass).items():
            if name.startswith("_"):
                continue
            if callable(value) or isinstance(value, property):
                out[name] = value
    return out


def parameters(fn: object, drop: str = "self") -> list[tuple[str, object]]:
    """``(name, default)`` of each parameter after ``self`` (``inspect.Parameter.empty`` when
    there is none); defaults are compared by their ``repr``."""
    sig = inspect.signature(fn)  # type: ignore[arg-type]
    out = []
    for p in sig.parameters.values():
        if p.name == drop or p.kind is p.VAR_KEYWORD:
            continue
        default = "<none>" if p.default is p.empty else repr(p.default)
        out.append((p.name, default))
    return out


def stub_classes() -> dict[str, dict[str, list[tuple[str, object]] | None]]:
    """Each class of the stub: its methods' ``(name, default)`` lists and its properties
    (None)."""
    tree = ast.parse(STUB.read_text(encoding="utf-8"))
    out: dict[str, dict[str, list[tuple[str, object]] | None]] = {}
    for node in tree.body:
        if not isinstance(node, ast.ClassDef):
            continue
        entry: dict[str, list[tuple[str, object]] | None] = {}
        for fn in node.body:
            if not isinstance(fn, ast.FunctionDef):
                continue
            if any(isinstance(d, ast.Name) and d.id == "property" for d in fn.decorator_list):
                entry[fn.name] = None
                continue
            args = fn.args.args
            defaults = [None] * (len(args) - len(fn.args.defaults)) + list(fn.args.defaults)
            params = []
            for a, d in zip(args[1:], defaults[1:]):
                params.append((a.arg, "<none>" if d is None else repr(ast.literal_eval(d))))
            entry[fn.name] = params
        out[node.name] = entry
    return out


STUB_CLASSES = stub_classes()


def test_every_engine_and_runner_class_is_covered() -> None:
    compiled = {n for n in dir(_core) if n.endswith(("Engine", "Runner"))}
    assert compiled == set(CLASSES)
    assert {n for n in dir(reference) if n.endswith(("Engine", "Runner"))} == set(CLASSES)


@pytest.mark.parametrize("name", sorted(CLASSES))
def test_the_compiled_class_has_the_interface(name: str) -> None:
    proto, cls = CLASSES[name], getattr(_core, name)
    for member, spec in members(proto).items():
        got = getattr(cls, member, None)
        assert got is not None, f"_core.{name} lacks {member}"
        if isinstance(spec, property):
            assert not callable(got) or isinstance(got, property) or hasattr(got, "__get__"), (
                f"_core.{name}.{member} must be a property"
            )
            continue
        assert parameters(got) == parameters(spec), f"_core.{name}.{member}"


@pytest.mark.parametrize("name", sorted(CLASSES))
def test_the_stub_describes_the_interface(name: str) -> None:
    proto, stub = CLASSES[name], STUB_CLASSES[name]
    want = members(proto)
    public = {m for m in stub if not m.startswith("_")}
    assert public == set(want), f"_core.pyi {name}: {sorted(public ^ set(want))}"
    for member, spec in want.items():
        if isinstance(spec, property):
            assert stub[member] is None, f"_core.pyi {name}.{member} must be a property"
        else:
            assert stub[member] == parameters(spec), f"_core.pyi {name}.{member}"
    if name in _interface.ENGINES:
        init = parameters(proto.__init__)  # type: ignore[misc]
        assert stub["__new__"] is not None and stub["__new__"] == init, f"{name}.__new__"


@pytest.mark.parametrize("name", sorted(CLASSES))
def test_the_reference_class_has_the_interface(name: str) -> None:
    proto, cls = CLASSES[name], getattr(reference, name)
    for member, spec in members(proto).items():
        got = inspect.getattr_static(cls, member, None)
        assert got is not None, f"reference.{name} lacks {member}"
        if isinstance(spec, property):
            assert isinstance(got, property), f"reference.{name}.{member} must be a property"
        else:
            assert parameters(getattr(cls, member)) == parameters(spec), (
                f"reference.{name}.{member}"
            )
    if name in _interface.ENGINES:
        assert parameters(cls.__init__) == parameters(proto.__init__), f"reference.{name}()"


@pytest.mark.parametrize(
    "name, proto",
    [
        ("CartesianPositionView", dmpkit.runners.PositionPart),
        ("CartesianOrientationView", dmpkit.runners.OrientationPart),
    ],
)
def test_the_part_views_have_the_interface(name: str, proto: type) -> None:
    stub = STUB_CLASSES[name]
    for member in members(proto):
        assert stub.get(member, 0) is None, f"_core.pyi {name}.{member} must be a property"
        assert hasattr(getattr(_core, name), member), f"_core.{name} lacks {member}"


def test_a_missing_parameter_would_be_caught() -> None:
    """The comparison itself can fail: a protocol method against a shorter signature."""

    def rollout(self, start, goal):  # noqa: ANN001, ANN202
        return None

    assert parameters(rollout) != parameters(_interface.PointEngine.rollout)
