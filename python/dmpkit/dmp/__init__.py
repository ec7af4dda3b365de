"""The public DMP classes: one API over two engines (the compiled Rust core, or the NumPy
reference), chosen by ``backend=``: :class:`DMP` and :class:`PositionDMP` (``point.py``),
:class:`OrientationDMP` (``orientation.py``), :class:`CartesianDMP` (``cartesian.py``), on the
shared part of ``_base.py``.

Every array argument is coerced to float64 and checked here, once, for both backends, and the
execution keywords become one :class:`~dmpkit.options.ExecOptions`; the engines check
everything again that depends on the math (math.md §5–7 refusals).
"""

from __future__ import annotations

from .._errors import DMPWarning
from ._base import LONG_ROLLOUT_SAMPLES, ModelBase, _restore, model_from_json
from .cartesian import CartesianDMP
from .orientation import OrientationDMP
from .point import DMP, PositionDMP

__all__ = [
    "CartesianDMP",
    "DMP",
    "DMPWarning",
    "LONG_ROLLOUT_SAMPLES",
    "ModelBase",
    "OrientationDMP",
    "PositionDMP",
    "model_from_json",
]

# pickles name dmpkit.dmp._restore (and earlier ones dmpkit.persist._restore)
_restore = _restore
