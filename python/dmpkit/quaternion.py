"""Quaternion order conversions: dmpkit uses scalar-first ``w, x, y, z`` everywhere; SciPy's
``Rotation.as_quat()`` and many robotics tools use scalar-last ``x, y, z, w``. This module is the
one place where the order changes."""

from __future__ import annotations

from typing import Any

import numpy as np

from ._errors import DMPError
from ._validate import as_array

__all__ = ["to_scalar_last", "to_scalar_first"]


def _quats(q: Any, name: str) -> np.ndarray:
    a = as_array(q, name)
    if a.shape[-1:] != (4,):
        raise DMPError(f"{name}: expected shape (..., 4), got {a.shape}")
    return a


def to_scalar_last(q: Any) -> np.ndarray:
    """``w, x, y, z`` -> ``x, y, z, w``.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Quaternions, scalar first.

    Returns
    -------
    ndarray, shape (..., 4)
        The same quaternions, scalar last (SciPy's order).
    """
    return np.roll(_quats(q, "q"), -1, axis=-1)


def to_scalar_first(q: Any) -> np.ndarray:
    """``x, y, z, w`` -> ``w, x, y, z``.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Quaternions, scalar last (e.g. ``scipy.spatial.transform.Rotation.as_quat()``).

    Returns
    -------
    ndarray, shape (..., 4)
        The same quaternions, scalar first (dmpkit's order).
    """
    return np.roll(_quats(q, "q"), 1, axis=-1)
