"""dmpkit: Rust-accelerated Cartesian Dynamic Movement Primitives.

Three formulations behind one switch (``formulation=``): ``"original"`` (Ijspeert et al. 2013),
``"bio"`` (Hoffmann et al. 2009) and ``"global"`` (Koutras & Doulgeri, RO-MAN 2020), for position
and unit-quaternion orientation (scalar first: ``w, x, y, z``). The math is the project's
docs/math.md; the compiled core (``backend="rust"``) and the NumPy reference (``backend="numpy"``,
``dmpkit.reference``) implement it independently and are tested against each other.
"""

from __future__ import annotations

from . import layout as layout  # a module: an attribute, not in __all__
from ._constants import FORMULATIONS as FORMULATIONS
from ._errors import DMPError
from .coupling import Obstacles
from .dmp import DMP, CartesianDMP, DMPWarning, OrientationDMP, PositionDMP
from .limits import get_memory_limit, memory_limit, set_memory_limit
from .persist import dumps, load, loads
from .quaternion import to_scalar_first, to_scalar_last
from .rotation import Planar, Workbench, scaling_rotation
from .trajectory import CartesianTrajectory, OrientationTrajectory, PositionTrajectory, Trajectory

__version__ = "0.2.0"

#: Layers loaded on first use, so that ``import dmpkit`` costs only the DMP classes: the robot
#: execution (``clik``, ``robots``, ``sim``), the paper's reproduction (``metrics``,
#: ``scenarios``, ``plotting``) and the NumPy reference engines (``reference``).
_LAZY = ("clik", "metrics", "plotting", "reference", "robots", "scenarios", "sim")


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        module = importlib.import_module(f".{name}", __name__)
        globals()[name] = module
        return module
    raise AttributeError(f"module 'dmpkit' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))


#: What ``from dmpkit import *`` gives: the classes and functions of the library. The
#: modules (``layout``, ``options``, ``runners`` and the layers above) stay attributes.
__all__ = [
    "CartesianDMP",
    "CartesianTrajectory",
    "DMP",
    "DMPError",
    "DMPWarning",
    "Obstacles",
    "OrientationDMP",
    "OrientationTrajectory",
    "Planar",
    "PositionDMP",
    "PositionTrajectory",
    "Trajectory",
    "Workbench",
    "dumps",
    "get_memory_limit",
    "load",
    "loads",
    "memory_limit",
    "scaling_rotation",
    "set_memory_limit",
    "to_scalar_first",
    "to_scalar_last",
]
