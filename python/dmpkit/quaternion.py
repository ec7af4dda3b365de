"""Unit quaternions, scalar first ``w, x, y, z`` as everywhere in dmpkit: the algebra (Hamilton
product, conjugate, normalisation, sign continuity), rotation matrix conversions, and the order
conversions. SciPy's ``Rotation.as_quat()`` and many robotics tools use scalar-last
``x, y, z, w``; this module is the one place where the order changes."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ._errors import DMPError
from ._validate import as_array, as_vector

__all__ = [
    "make_sign_continuous",
    "quat_conj",
    "quat_mul",
    "quat_normalize",
    "quat_to_rotation",
    "rotation_to_quat",
    "to_scalar_first",
    "to_scalar_last",
]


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


def quat_mul(p, q) -> np.ndarray:
    """Hamilton product ``p ⊗ q`` (math.md §1).

    Parameters
    ----------
    p, q : array_like, shape (..., 4)
        Quaternions ``w, x, y, z``; leading dimensions broadcast.

    Returns
    -------
    numpy.ndarray, shape (..., 4)
        ``p ⊗ q``: the rotation ``q`` followed by ``p``.
    """
    p = np.asarray(p, dtype=np.float64)
    q = np.asarray(q, dtype=np.float64)
    pw, px, py, pz = p[..., 0], p[..., 1], p[..., 2], p[..., 3]
    qw, qx, qy, qz = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return np.stack(
        [
            pw * qw - px * qx - py * qy - pz * qz,
            pw * qx + px * qw + py * qz - pz * qy,
            pw * qy - px * qz + py * qw + pz * qx,
            pw * qz + px * qy - py * qx + pz * qw,
        ],
        axis=-1,
    )


def quat_conj(q) -> np.ndarray:
    """Conjugate ``Q̄ = [eta, -eps]`` (the inverse rotation of a unit quaternion).

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Quaternions ``w, x, y, z``.

    Returns
    -------
    numpy.ndarray, shape (..., 4)
        A copy with the vector part negated.
    """
    q = np.array(q, dtype=np.float64)
    q[..., 1:] = -q[..., 1:]
    return q


def quat_normalize(q) -> np.ndarray:
    """Quaternions divided by their norms (no threshold check here).

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Quaternions ``w, x, y, z``, none of norm 0.

    Returns
    -------
    numpy.ndarray, shape (..., 4)
        Unit quaternions.
    """
    q = np.asarray(q, dtype=np.float64)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def make_sign_continuous(q) -> np.ndarray:
    """Flip ``Q_k ← −Q_k`` when ``Q_kᵀ Q_{k−1} < 0`` (math.md §6), against the corrected previous.

    Parameters
    ----------
    q : array_like, shape (T, 4)
        A quaternion sequence ``w, x, y, z`` (a demonstration's samples).

    Returns
    -------
    numpy.ndarray, shape (T, 4)
        A copy; the first sample keeps its sign.
    """
    q = np.array(q, dtype=np.float64)
    for k in range(1, q.shape[0]):
        if float(q[k] @ q[k - 1]) < 0.0:
            q[k] = -q[k]
    return q


def rotation_to_quat(r: Any) -> np.ndarray:
    """Unit quaternion ``w, x, y, z`` (``w >= 0``) of a rotation matrix.

    Shepperd's method: the largest of ``w, x, y, z`` is computed from the trace-like sums, the
    others from off-diagonal differences, so the result is accurate for every rotation.

    Parameters
    ----------
    r : array_like, shape (3, 3)
        A rotation matrix (proper, orthonormal; not checked).

    Returns
    -------
    ndarray, shape (4,)
        The unit quaternion with a non-negative scalar part.
    """
    m = as_array(r, "r")
    if m.shape != (3, 3):
        raise DMPError(f"r: expected a rotation matrix of shape (3, 3), got {m.shape}")
    m00, m01, m02 = float(m[0, 0]), float(m[0, 1]), float(m[0, 2])
    m10, m11, m12 = float(m[1, 0]), float(m[1, 1]), float(m[1, 2])
    m20, m21, m22 = float(m[2, 0]), float(m[2, 1]), float(m[2, 2])
    tr = m00 + m11 + m22
    if tr >= max(m00, m11, m22):
        s = 2.0 * math.sqrt(max(1.0 + tr, 0.0))
        w, x, y, z = 0.25 * s, (m21 - m12) / s, (m02 - m20) / s, (m10 - m01) / s
    elif m00 >= m11 and m00 >= m22:
        s = 2.0 * math.sqrt(max(1.0 + m00 - m11 - m22, 0.0))
        w, x, y, z = (m21 - m12) / s, 0.25 * s, (m01 + m10) / s, (m02 + m20) / s
    elif m11 >= m22:
        s = 2.0 * math.sqrt(max(1.0 + m11 - m00 - m22, 0.0))
        w, x, y, z = (m02 - m20) / s, (m01 + m10) / s, 0.25 * s, (m12 + m21) / s
    else:
        s = 2.0 * math.sqrt(max(1.0 + m22 - m00 - m11, 0.0))
        w, x, y, z = (m10 - m01) / s, (m02 + m20) / s, (m12 + m21) / s, 0.25 * s
    n = math.sqrt(w * w + x * x + y * y + z * z)
    if w < 0.0:
        n = -n
    return np.array([w / n, x / n, y / n, z / n])


def quat_to_rotation(q: Any) -> np.ndarray:
    """Rotation matrix of a quaternion (normalised first).

    Parameters
    ----------
    q : array_like, shape (4,)
        A quaternion ``w, x, y, z`` of norm at least 1e-6.

    Returns
    -------
    ndarray, shape (3, 3)
        The proper rotation matrix ``R`` with ``R v = q ⊗ [0, v] ⊗ q̄``.
    """
    a = as_vector(q, "q", 4)
    n = float(np.linalg.norm(a))
    if n < 1e-6:
        raise DMPError(f"q: quaternion norm {n:.3g} < 1e-06; give a unit quaternion w, x, y, z")
    w, x, y, z = a / n
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )
