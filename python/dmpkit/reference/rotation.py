"""The scaling rotation ``R_g`` of the `global` formulation, written from math.md §5.

This is the readable statement of docs/math.md and the oracle for the tests.
"""

from __future__ import annotations

import math

import numpy as np

from dmpkit._constants import (
    CUSTOM_DIRECTION_TOL,
    CUSTOM_ORTHONORMAL_TOL,
    FREE_PARALLEL_TOL,
    PLANAR_PROJECTION_TOL,
    PLANAR_TURN_TOL,
    WORKBENCH_FALLBACK_TOL,
    WORKBENCH_IDENTITY_TOL,
)
from dmpkit._errors import DMPError
from dmpkit._validate import show

from ._checks import as_array
from .so3 import rodrigues

__all__ = ["demo_plane_normal", "free_rotation_nd", "scaling_rotation", "scaling_rotation_nd"]

ROTATION_KINDS = ("free", "workbench", "planar", "custom")


def _free(n_d: np.ndarray, n: np.ndarray) -> np.ndarray:
    """math.md §5 `free` (eq. 20) with its degenerate cases."""
    cr = np.cross(n_d, n)
    s = float(np.linalg.norm(cr))
    if s <= FREE_PARALLEL_TOL:
        if float(n_d @ n) > 0.0:
            return np.eye(3)
        # Half turn about k = n_d × e_j/||·||, j = argmin_j |n_d,j| (first index on ties).
        j = int(np.argmin(np.abs(n_d)))
        e_j = np.zeros(3)
        e_j[j] = 1.0
        k = np.cross(n_d, e_j)
        k = k / np.linalg.norm(k)
        return rodrigues(k, math.pi)
    k = cr / s
    # k ⊥ n_d in exact arithmetic; re-impose it, because near n = −n_d the cross product's
    # round-off (relative eps/s) would otherwise leave R n_d − n ~ eps/s (1e-5 at s = 1e-11).
    k = k - n_d * float(n_d @ k)
    k = k / np.linalg.norm(k)
    theta = math.atan2(s, float(n_d @ n))
    return rodrigues(k, theta)


def _scaled(v: np.ndarray) -> np.ndarray:
    """``v`` divided by its largest |component| (``v`` itself when zero).

    A plane normal's length carries no meaning; scaling it to a largest component of 1 before
    any norm keeps a normal of length 1e300 from overflowing and one of length 1e-300 from
    underflowing, so R_g is the same for every length.
    """
    s = float(np.max(np.abs(v)))
    return v / s if s > 0.0 else v


def _unit_plane_normal(p, axis: np.ndarray, name: str) -> np.ndarray:
    """Project ``p`` onto the plane orthogonal to the unit ``axis`` and normalise (math.md §5)."""
    p = _scaled(np.asarray(p, dtype=np.float64))
    proj = p - axis * float(axis @ p)
    pn = float(np.linalg.norm(proj))
    if pn <= PLANAR_PROJECTION_TOL * float(np.linalg.norm(p)):
        raise DMPError(
            f"rotation='planar': {name} is (nearly) parallel to the start-goal direction, so it "
            f"does not define a plane through it (||(I - n n^T) p|| = {pn!r} <= "
            f"{PLANAR_PROJECTION_TOL}·||p||); give a normal that is not along the motion"
        )
    return proj / pn


def _planar(n_d, n, exec_normal, demo_normal) -> np.ndarray:
    """math.md §5 `planar` (eq. 21): ``R_g = [n, p̂_e, n × p̂_e][n_d, p̂_d, n_d × p̂_d]ᵀ``."""
    pe = _unit_plane_normal(exec_normal, n, "the execution plane normal")
    pd = _unit_plane_normal(demo_normal, n_d, "the demonstration plane normal")
    a = np.column_stack([n, pe, np.cross(n, pe)])
    b = np.column_stack([n_d, pd, np.cross(n_d, pd)])
    return a @ b.T


def _workbench(n_d, n, p_w) -> np.ndarray:
    """math.md §5 `workbench` (eqs. 22–23)."""
    p_w = _scaled(np.asarray(p_w, dtype=np.float64))
    pw_norm = float(np.linalg.norm(p_w))
    if pw_norm == 0.0:
        raise DMPError("rotation='workbench': the workbench normal must be non-zero")
    p_w = p_w / pw_norm
    diff = n - n_d
    dn = float(np.linalg.norm(diff))
    if dn <= WORKBENCH_IDENTITY_TOL:
        return np.eye(3)
    p_hat = diff / dn  # normal of the bisecting plane
    k = p_w - p_hat * float(p_hat @ p_w)  # (I − p̂p̂ᵀ) p̂_W
    kn = float(np.linalg.norm(k))
    if kn <= WORKBENCH_FALLBACK_TOL:
        return _free(n_d, n)
    k = k / kn
    theta = math.atan2(
        float(k @ np.cross(n_d, n)),
        float(n_d @ n) - float(k @ n_d) * float(k @ n),
    )
    return rodrigues(k, theta)


def _custom(n_d, n, m) -> np.ndarray:
    """math.md §5 `custom`: validate a caller-given ``R_g``."""
    if m is None:
        raise DMPError("rotation='custom' needs the matrix R (3, 3)")
    r = as_array("the custom rotation matrix", m, (3, 3))
    ortho = float(np.max(np.abs(r.T @ r - np.eye(3))))
    if ortho > CUSTOM_ORTHONORMAL_TOL:
        raise DMPError(
            f"rotation='custom': R is not orthonormal (max|R^T R - I| = {ortho!r} > "
            f"{CUSTOM_ORTHONORMAL_TOL})"
        )
    det = float(np.linalg.det(r))
    if abs(det - 1.0) > CUSTOM_ORTHONORMAL_TOL:
        raise DMPError(
            f"rotation='custom': R is not a proper rotation (det R = {det!r}, needs 1 within "
            f"{CUSTOM_ORTHONORMAL_TOL})"
        )
    miss = float(np.linalg.norm(r @ n_d - n))
    if miss > CUSTOM_DIRECTION_TOL:
        raise DMPError(
            "rotation='custom': R must map the demonstrated start-goal direction n_d to the new "
            f"one n (||R n_d - n|| = {miss!r} > {CUSTOM_DIRECTION_TOL})"
        )
    return r


def scaling_rotation(n_d, n, rotation, demo_plane_normal=None) -> np.ndarray:
    """The rotation ``R_g`` with ``R_g n_d = n`` (math.md §5).

    Parameters
    ----------
    n_d, n : array_like, shape (3,)
        Unit demonstrated and new start-goal directions (position) or initial-error directions
        (orientation, in rotation-vector space).
    rotation : tuple
        ``(kind, v1, v2, m)``: ``("free", None, None, None)``, ``("workbench", normal, None,
        None)``, ``("planar", exec_normal, demo_normal_or_None, None)`` or ``("custom", None,
        None, R)``. ``None`` means ``free``.
    demo_plane_normal : array_like, shape (3,), optional
        The demo's plane normal, used by `planar` when the tuple gives none.

    Returns
    -------
    numpy.ndarray, shape (3, 3)
    """
    n_d = as_array("n_d", n_d, (3,))
    n = as_array("n", n, (3,))
    if rotation is None:
        rotation = ("free", None, None, None)
    try:
        kind, v1, v2, m = rotation
    except (TypeError, ValueError) as exc:
        raise DMPError(
            f"rotation must be a tuple (kind, v1, v2, m) with kind in {ROTATION_KINDS}"
        ) from exc
    if kind == "free":
        return _free(n_d, n)
    if kind == "planar":
        if v1 is None:
            raise DMPError("rotation='planar' needs the execution plane normal")
        pe = as_array("the execution plane normal", v1, (3,))
        if v2 is not None:
            pd = as_array("demo_normal", v2, (3,))
        elif demo_plane_normal is not None:
            pd = as_array("the demo plane normal", demo_plane_normal, (3,))
        else:
            raise DMPError(
                "rotation='planar': the demonstration's plane normal is undefined (the demo is a "
                "straight line or does not turn, so its turning sense is at round-off level); "
                "pass demo_normal explicitly"
            )
        return _planar(n_d, n, pe, pd)
    if kind == "workbench":
        if v1 is None:
            raise DMPError("rotation='workbench' needs the workbench normal")
        return _workbench(n_d, n, as_array("the workbench normal", v1, (3,)))
    if kind == "custom":
        return _custom(n_d, n, m)
    raise DMPError(f"rotation kind must be one of {ROTATION_KINDS}, got {show(kind)}")


def demo_plane_normal(y) -> np.ndarray | None:
    """Oriented plane normal of a demo curve, or ``None`` when its turning sense is undefined.

    math.md §5 / ARCHITECTURE.md: ``p`` = last right singular vector of the mean-centred curve,
    ``A = Σ_k (y_k − y_0) × (y_{k+1} − y_k)``, ``scale = Σ_k ||y_k − y_0|| ||y_{k+1} − y_k||``;
    ``None`` when ``scale == 0`` or ``|pᵀA| <= PLANAR_TURN_TOL·scale``, else ``sign(pᵀA) p``
    (the curve turns counter-clockwise seen from the returned normal).

    Parameters
    ----------
    y : array_like, shape (T, 3)

    Returns
    -------
    numpy.ndarray, shape (3,), or None
    """
    y = np.asarray(y, dtype=np.float64)
    _, _, vt = np.linalg.svd(y - y.mean(axis=0), full_matrices=False)
    p = vt[-1]
    rel = y[:-1] - y[0]
    step = y[1:] - y[:-1]
    a = np.sum(np.cross(rel, step), axis=0)
    scale = float(np.sum(np.linalg.norm(rel, axis=1) * np.linalg.norm(step, axis=1)))
    pa = float(p @ a)
    if scale == 0.0 or abs(pa) <= PLANAR_TURN_TOL * scale:
        return None
    return math.copysign(1.0, pa) * p


def free_rotation_nd(n_d, n) -> np.ndarray:
    """The minimal rotation taking unit ``n_d`` to unit ``n`` in R^D (math.md §5).

    With ``c = n_dᵀn`` and ``v = n − c n_d``: if ``||v|| > FREE_PARALLEL_TOL``, ``v̂ = v/||v||``,
    ``θ = atan2(||v||, c)`` and ``R = I + sin θ (v̂ n_dᵀ − n_d v̂ᵀ) + (cos θ − 1)(n_d n_dᵀ + v̂ v̂ᵀ)``;
    else ``R = I`` if ``c > 0``; else (``n = −n_d``) the half turn ``R = I − 2(n_d n_dᵀ + v̂ v̂ᵀ)``
    with ``v̂ = (e_j − n_d,j n_d)/||·||``, ``j = argmin_j |n_d,j|`` (first index on ties).
    In one dimension ``R = sign(n n_d)``.

    Parameters
    ----------
    n_d, n : array_like, shape (D,)
        Unit directions.

    Returns
    -------
    numpy.ndarray, shape (D, D)
    """
    n_d = np.asarray(n_d, dtype=np.float64)
    n = np.asarray(n, dtype=np.float64)
    d = n_d.shape[0]
    if d == 1:
        return np.array([[-1.0 if float(n[0] * n_d[0]) < 0.0 else 1.0]])
    c = float(n_d @ n)
    v = n - c * n_d
    vn = float(np.linalg.norm(v))
    if vn > FREE_PARALLEL_TOL:
        v = v / vn
        # v̂ ⊥ n_d in exact arithmetic; re-impose it: near n = −n_d the cancellation in n − c n_d
        # leaves v̂·n_d ~ eps/||v||, which would spoil R's orthogonality and R n_d = n
        v = v - n_d * float(n_d @ v)
        v = v / np.linalg.norm(v)
        theta = math.atan2(vn, c)
        return (
            np.eye(d)
            + math.sin(theta) * (np.outer(v, n_d) - np.outer(n_d, v))
            + (math.cos(theta) - 1.0) * (np.outer(n_d, n_d) + np.outer(v, v))
        )
    if c > 0.0:
        return np.eye(d)
    j = int(np.argmin(np.abs(n_d)))
    v = -n_d[j] * n_d
    v[j] += 1.0
    v = v / np.linalg.norm(v)
    return np.eye(d) - 2.0 * (np.outer(n_d, n_d) + np.outer(v, v))


def scaling_rotation_nd(n_d, n, rotation) -> np.ndarray:
    """``R_g`` in R^D, ``D != 3`` (math.md §5): ``free`` is :func:`free_rotation_nd`, ``custom`` a
    checked ``(D, D)`` rotation; ``planar`` and ``workbench`` are 3-D modes and refused.

    Parameters
    ----------
    n_d, n : array_like, shape (D,)
    rotation : tuple or None
        ``(kind, v1, v2, m)`` as for :func:`scaling_rotation`.

    Returns
    -------
    numpy.ndarray, shape (D, D)
    """
    n_d = np.asarray(n_d, dtype=np.float64)
    d = n_d.shape[0]
    n = as_array("n", n, (d,))
    kind, _, _, m = rotation if rotation is not None else ("free", None, None, None)
    if kind == "free":
        return free_rotation_nd(n_d, n)
    if kind == "custom":
        r = as_array("rotation", m, (-1, -1))
        if r.shape != (d, d):
            raise DMPError(
                f"rotation='custom': R must have shape ({d}, {d}) (the model's dimension), got "
                f"{r.shape}"
            )
        ortho = float(np.max(np.abs(r.T @ r - np.eye(d))))
        det = float(np.linalg.det(r))
        if ortho > CUSTOM_ORTHONORMAL_TOL or abs(det - 1.0) > CUSTOM_ORTHONORMAL_TOL:
            raise DMPError(
                f"rotation='custom': R must be a proper rotation (max|RᵀR − I| = {ortho:.2e}, "
                f"det R = {det!r})"
            )
        miss = float(np.linalg.norm(r @ n_d - n))
        if miss > CUSTOM_DIRECTION_TOL:
            raise DMPError(
                "rotation='custom': R must map the demonstrated start-goal direction n_d to the "
                f"new one n (||R n_d - n|| = {miss!r} > {CUSTOM_DIRECTION_TOL})"
            )
        return r
    if kind in ("planar", "workbench"):
        raise DMPError(
            "rotation: Planar and Workbench are 3-D modes (a plane or a table in space); this "
            f"model has {d} dimension{'' if d == 1 else 's'}: use 'free' or a custom ({d}, {d}) "
            "rotation"
        )
    raise DMPError(f"rotation kind must be one of {ROTATION_KINDS}, got {show(kind)}")
