"""How the ``global`` formulation chooses its scaling rotation ``R_g`` (math.md §5, paper IV-A).

``rotation=`` accepts ``"free"`` (eq. 20), :class:`Workbench` (eqs. 22-23), :class:`Planar`
(eq. 21) or a ``(3, 3)`` rotation matrix (checked; a ``scipy.spatial.transform.Rotation`` is
taken as its matrix). For a :class:`~dmpkit.CartesianDMP` it may be
a pair ``(position_rotation, orientation_rotation)``; a single value serves both parts.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Optional, Union

import numpy as np

from ._errors import DMPError
from ._validate import as_array, as_vector, show

__all__ = ["Workbench", "Planar", "scaling_rotation", "RotationLike"]

#: The tuple form both engines take: ``(kind, v1, v2, matrix)``.
RotationArg = tuple[str, Optional[np.ndarray], Optional[np.ndarray], Optional[np.ndarray]]


@dataclass(frozen=True)
class Workbench:
    """Workbench rotation (eqs. 22-23): the rotation axis is the direction in the bisecting plane
    of ``n_d`` and ``n`` closest to the workbench normal, so a motion demonstrated above a table
    stays above it when start and goal change.

    Parameters
    ----------
    normal : array_like, shape (3,)
        Workbench normal ``p_W`` in the world frame (need not be unit), default ``+z``.
    """

    normal: Any = (0.0, 0.0, 1.0)


@dataclass(frozen=True)
class Planar:
    """Planar rotation (eq. 21): maps the demonstration plane onto the execution plane, so a
    pattern drawn on one plane (a letter on a table) is reproduced on another (a wall).

    Parameters
    ----------
    exec_normal : array_like, shape (3,)
        Normal of the execution plane. Oriented: flipping it turns the pattern over.
    demo_normal : array_like, shape (3,), optional
        Normal of the demonstration plane; by default estimated from the demonstration
        (smallest singular direction, signed so the demo turns counter-clockwise about it).
    """

    exec_normal: Any
    demo_normal: Any = None


RotationLike = Union[str, Workbench, Planar, np.ndarray]


def _direction(x: Any, name: str) -> np.ndarray:
    """A finite (3,) direction divided by its largest |component|.

    The engines normalise directions themselves; dividing by the largest component first (exact
    for a power of two, one rounding otherwise) keeps their norm from overflowing for a normal
    of length 1e300 or underflowing to 0 for one of length 1e-300, so ``R_g`` does not depend
    on the length of the normal. A zero vector is passed on unchanged for the engine to refuse.
    """
    a = as_vector(x, name)
    scale = float(np.max(np.abs(a)))
    return a / scale if scale > 0.0 else a


def rotation_arg(rotation: Any, name: str = "rotation", dims: int | None = 3) -> RotationArg:
    """Converts a user rotation spec to the engines' tuple form.

    ``dims`` is the model's dimension D: a custom matrix must be ``(D, D)``, and ``Workbench``
    and ``Planar`` (planes in space) need ``D = 3``. ``None`` (a model not fitted yet) accepts
    any square matrix; the engine checks it against the demonstration's dimension.
    """
    shape = "a square rotation matrix" if dims is None else f"a ({dims}, {dims}) rotation matrix"
    if isinstance(rotation, str):
        if rotation != "free":
            modes = "'free', " if dims != 3 else "'free', dmpkit.Workbench(normal), "
            extra = "" if dims != 3 else "dmpkit.Planar(exec_normal, demo_normal=None) or "
            raise DMPError(f"{name}: unknown rotation {show(rotation)}; use {modes}{extra}{shape}")
        return ("free", None, None, None)
    if isinstance(rotation, (Workbench, Planar)) and dims is not None and dims != 3:
        raise DMPError(
            f"{name}: {type(rotation).__name__} is a 3-D mode (a plane or a table in space); "
            f"this model has {dims} dimension{'' if dims == 1 else 's'}: use 'free' or {shape}"
        )
    if isinstance(rotation, Workbench):
        return ("workbench", _direction(rotation.normal, f"{name}.normal"), None, None)
    if isinstance(rotation, Planar):
        demo = (
            None
            if rotation.demo_normal is None
            else _direction(rotation.demo_normal, f"{name}.demo_normal")
        )
        return ("planar", _direction(rotation.exec_normal, f"{name}.exec_normal"), demo, None)
    if callable(getattr(rotation, "as_matrix", None)) and callable(
        getattr(rotation, "as_quat", None)
    ):
        # a scipy.spatial.transform.Rotation (or alike): its matrix, checked as any other
        rotation = rotation.as_matrix()
    m = None
    if not isinstance(rotation, (tuple, dict)):
        try:
            complex_ = bool(np.iscomplexobj(rotation))
        except (TypeError, ValueError, OverflowError):
            complex_ = False
        if complex_ or isinstance(rotation, np.ma.MaskedArray):
            # refused with the specific reason (complex values, masked elements); a masked
            # array without masked elements is its data
            m = as_array(rotation, name)
        else:
            try:
                m = np.asarray(rotation, dtype=np.float64)
            except (TypeError, ValueError, OverflowError):
                m = None  # not numeric: the list of accepted specs below says what is
    square = m is not None and m.ndim == 2 and m.shape[0] == m.shape[1] and m.shape[0] >= 1
    if square and (dims is None or m.shape == (dims, dims)):
        if not np.all(np.isfinite(m)):
            raise DMPError(f"{name}: a custom R_g must be finite")
        return ("custom", None, None, np.ascontiguousarray(m))
    modes = "'free', Workbench, Planar or " if dims in (3, None) else "'free' or "
    got = f"an array of shape {m.shape}" if m is not None else show(rotation)
    raise DMPError(f"{name}: expected {modes}{shape}, got {got}")


def _unit(v: Any, name: str) -> np.ndarray:
    a = as_vector(v, name)
    scale = float(np.max(np.abs(a)))
    if scale == 0.0:
        raise DMPError(f"{name}: a direction must be non-zero")
    # scaled first: the norm of a 1e300 or 1e-300 vector neither overflows nor underflows
    a = a / scale
    return a / float(np.linalg.norm(a))


def scaling_rotation(
    demo_dir: Any, new_dir: Any, rotation: RotationLike = "free", backend: str = "rust"
) -> np.ndarray:
    """The scaling rotation ``R_g`` of math.md §5, with ``R_g n_d = n``.

    Parameters
    ----------
    demo_dir : array_like, shape (3,)
        Demonstrated direction ``g_d - y0_d`` (normalised here).
    new_dir : array_like, shape (3,)
        New direction ``g - y0`` (normalised here).
    rotation : {"free"} or Workbench or Planar or ndarray (3, 3)
        How ``R_g`` is chosen. ``Planar`` needs ``demo_normal`` here (there is no demo to
        estimate it from).
    backend : {"rust", "numpy"}

    Returns
    -------
    ndarray, shape (3, 3)
        A proper rotation matrix.
    """
    from ._backend import engines

    n_d = _unit(demo_dir, "demo_dir")
    n = _unit(new_dir, "new_dir")
    return np.asarray(engines(backend).scaling_rotation(n_d, n, rotation_arg(rotation), None))
