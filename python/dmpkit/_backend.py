"""Backend selection: the compiled engines (``dmpkit._core``) or the NumPy reference."""

from __future__ import annotations

from types import ModuleType

from ._errors import DMPError

BACKENDS = ("rust", "numpy")


def engines(backend: str) -> ModuleType:
    """The module providing the engine classes of ARCHITECTURE.md for ``backend``."""
    if backend == "rust":
        from . import _core

        return _core
    if backend == "numpy":
        from . import reference

        return reference
    from ._validate import show

    raise DMPError(f"backend must be 'rust' or 'numpy', got {show(backend)}")
