"""Metrics that compare an execution with its demonstration, for the paper's scenarios
(``python -m dmpkit reproduce``) and for your own tasks.

Shape: :func:`shape_distortion` (position paths, or orientation error curves from
:func:`orientation_error_curve`). Safety: :func:`plane_deviation`, :func:`workbench_penetration`.
Speed: :func:`peak_speed_ratio` with :func:`angular_velocity` for a recorded quaternion sequence.
Scaling: :func:`global_scaling` (``s_g``, ``R_g``), :func:`axis_angle`, :func:`original_scaling`
(``S_g``), :func:`initial_orientation_error` (``e_Q,0``, math.md §7). Robot feasibility comes
from :func:`dmpkit.clik.track` (``TrackingResult.counts``, ``.feasible``).

Arrays are float64 with time along axis 0; quaternions ``w, x, y, z``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ._errors import DMPError
from ._task_metrics import (
    CRITICAL_TILT,
    EARLY_FRACTION,
    MIN_SEPARATION,
    SPILL_ANGLES_DEG,
    TRANSPORT_DISTANCE,
    WILSON_CONFIDENCE,
    EarlyBurst,
    SpillReport,
    StrokeGap,
    TransportTilt,
    early_burst,
    reach_violations,
    spill,
    spill_at_angles,
    stroke_gap,
    tool_tilt,
    transport_tilt,
    wilson_interval,
)
from ._validate import as_array, as_quat, as_quats, as_rows, as_times, as_vector
from .quaternion import make_sign_continuous, quat_conj, quat_mul, quat_normalize
from .rotation import RotationLike, scaling_rotation

__all__ = [
    "CRITICAL_TILT",
    "EARLY_FRACTION",
    "MIN_SEPARATION",
    "SPILL_ANGLES_DEG",
    "TRANSPORT_DISTANCE",
    "WILSON_CONFIDENCE",
    "EarlyBurst",
    "SpillReport",
    "StrokeGap",
    "TransportTilt",
    "angular_velocity",
    "axis_angle",
    "early_burst",
    "global_scaling",
    "initial_orientation_error",
    "orientation_error_curve",
    "original_scaling",
    "peak_speed_ratio",
    "plane_deviation",
    "reach_violations",
    "shape_distortion",
    "spill",
    "spill_at_angles",
    "stroke_gap",
    "tool_tilt",
    "transport_tilt",
    "wilson_interval",
    "workbench_penetration",
]


def shape_distortion(demo: Any, execution: Any) -> float:
    """Residual of the best similarity transform of the demo onto the execution, relative to
    the execution's size.

    The best rotation, uniform scale and translation (Umeyama 1991) mapping ``demo[k]`` onto
    ``execution[k]`` is found in closed form; the RMS residual is divided by the RMS distance of
    the execution from its mean. 0 means the execution is the demonstration moved, turned and
    scaled; the original DMP's per-axis scaling gives large values. The value does not change
    when the execution is moved, turned or scaled, so a ``global`` execution (an exact
    similarity transform of the reproduction, math.md §8) has the reproduction's value: the
    training error.

    Only proper rotations are allowed, but a mirrored *planar* curve equals the curve turned
    over, so a mirror image of a planar path does not count as distortion.

    Parameters
    ----------
    demo, execution : array_like, shape (T, 3)
        Paths sampled at corresponding instants (same T): positions, or orientation error
        curves (rotation vectors, :func:`orientation_error_curve`).

    Returns
    -------
    float
        Relative residual, >= 0.
    """
    a = as_rows(demo, "demo")
    b = as_rows(execution, "execution", 3, a.shape[0])
    ca, cb = a - a.mean(axis=0), b - b.mean(axis=0)
    u, s, vt = np.linalg.svd(cb.T @ ca)
    d = np.sign(np.linalg.det(u @ vt))
    d = 1.0 if d == 0 else d
    fix = np.diag([1.0, 1.0, d])
    rot = u @ fix @ vt
    var_a = float(np.sum(ca * ca))
    scale = float(np.sum(s * np.diag(fix))) / var_a if var_a > 0 else 0.0
    resid = cb - scale * ca @ rot.T
    size = float(np.sqrt(np.mean(np.sum(cb * cb, axis=1))))
    rms = float(np.sqrt(np.mean(np.sum(resid * resid, axis=1))))
    return rms / size if size > 0 else 0.0


def peak_speed_ratio(demo_vel: Any, exec_vel: Any) -> float:
    """Peak speed of the execution divided by the demonstration's.

    Parameters
    ----------
    demo_vel, exec_vel : array_like, shape (T, 3) and (K, 3)
        Velocities (linear, m/s, or angular, rad/s).

    Returns
    -------
    float
        ``max_k ||exec_vel_k|| / max_k ||demo_vel_k||``; ``inf`` when the demo never moves.
    """
    d = as_rows(demo_vel, "demo_vel")
    e = as_rows(exec_vel, "exec_vel")
    peak = float(np.max(np.linalg.norm(d, axis=1)))
    return float(np.max(np.linalg.norm(e, axis=1))) / peak if peak > 0 else float("inf")


def _scaled_norm(a: np.ndarray) -> float:
    """``||a||`` without overflow or underflow: computed on ``a`` divided by its largest
    |component| (a direction of length 1e300 or 1e-300 is as good as a unit one)."""
    s = float(np.max(np.abs(a)))
    return s * float(np.linalg.norm(a / s)) if s > 0.0 else 0.0


def _unit_normal(normal: Any, name: str) -> np.ndarray:
    n = as_vector(normal, name)
    s = float(np.max(np.abs(n)))
    if s == 0.0:
        raise DMPError(f"{name}: a plane normal must be non-zero")
    n = n / s
    return n / float(np.linalg.norm(n))


def plane_deviation(positions: Any, point: Any, normal: Any) -> float:
    """Largest distance of a path from a plane (e.g. the intended plane of a planar task).

    Parameters
    ----------
    positions : array_like, shape (T, 3)
        Points of the path, one row per sample (e.g. end-effector positions, m).
    point : array_like, shape (3,)
        Any point of the plane.
    normal : array_like, shape (3,)
        Plane normal (need not be unit; its sign does not matter).

    Returns
    -------
    float
        ``max_k |n . (p_k - point)|`` in the units of ``positions``.
    """
    p = as_rows(positions, "positions")
    n = _unit_normal(normal, "normal")
    return float(np.max(np.abs((p - as_vector(point, "point")) @ n)))


def workbench_penetration(positions: Any, point: Any, normal: Any) -> float:
    """Deepest penetration of a path below a workbench plane.

    Parameters
    ----------
    positions : array_like, shape (T, 3)
        Points of the path, one row per sample (e.g. end-effector positions, m).
    point : array_like, shape (3,)
        A point of the workbench surface.
    normal : array_like, shape (3,)
        The workbench normal, pointing to the free side (need not be unit).

    Returns
    -------
    float
        ``max(0, max_k -n . (p_k - point))``: 0 when the path never goes below the surface.
    """
    p = as_rows(positions, "positions")
    n = _unit_normal(normal, "normal")
    return max(0.0, float(np.max(-(p - as_vector(point, "point")) @ n)))


def _rotation_vectors(q: np.ndarray) -> np.ndarray:
    """``2 log(Q)`` row by row (math.md §1): norm in ``[0, 2 pi]``, ``> pi`` when ``eta < 0``."""
    eps = q[:, 1:]
    s = np.linalg.norm(eps, axis=1)
    angle = np.arctan2(s, q[:, 0])
    scale = np.divide(2.0 * angle, s, out=np.zeros_like(s), where=s > 0)
    return eps * scale[:, None]


def angular_velocity(t: Any, quat: Any) -> np.ndarray:
    """World-frame angular velocity of a recorded quaternion sequence, ``omega = 2 vec(Q_dot
    Q_bar)`` (math.md §1) with ``Q_dot`` by ``numpy.gradient`` (second order, as training uses).

    Parameters
    ----------
    t : array_like, shape (T,)
        Strictly increasing time stamps.
    quat : array_like, shape (T, 4)
        Quaternions ``w, x, y, z`` (normalised here; sign flips allowed).

    Returns
    -------
    ndarray, shape (T, 3)
        rad/s.
    """
    tt = as_times(t)
    q = make_sign_continuous(quat_normalize(as_quats(quat, "quat", tt.shape[0])))
    q_dot = np.gradient(q, tt, axis=0, edge_order=2)
    return 2.0 * quat_mul(q_dot, quat_conj(q))[:, 1:]


def orientation_error_curve(quat: Any, q_goal: Any) -> np.ndarray:
    """The orientation error curve ``e_Q(t) = 2 log(Q_g' Q_bar(t))`` (math.md §1, 7): the rotation
    vector still to turn, 0 at the goal.

    The sequence is made sign-continuous and the goal's sign is chosen so that the first error
    is the short way (``|e_Q(0)| <= pi``); the curve is then continuous while ``|e_Q| < 2 pi``.

    Parameters
    ----------
    quat : array_like, shape (T, 4)
        Orientations ``w, x, y, z`` along the motion (normalised here; sign flips allowed).
    q_goal : array_like, shape (4,)
        The goal ``Q_g`` (normalised here).

    Returns
    -------
    ndarray, shape (T, 3)
        Rotation vectors, rad.
    """
    q = quat_normalize(as_quats(quat, "quat"))
    g = quat_normalize(as_quat(q_goal, "q_goal"))
    p = make_sign_continuous(quat_mul(g, quat_conj(q)))
    if p[0, 0] < 0.0:
        p = -p
    return _rotation_vectors(p)


def initial_orientation_error(q_start: Any, q_goal: Any, long_way: bool = False) -> np.ndarray:
    """``e_Q,0 = 2 log(sigma Q_g Q_bar_0)`` (math.md §7): the rotation vector an orientation DMP
    turns through, the short way (norm <= pi), or the long way (norm >= pi) when ``long_way``.

    The default DMP branch (``branch="demo"``) turns the long way exactly when the
    demonstration did (its ``demo_initial_error`` has norm > pi).

    Parameters
    ----------
    q_start, q_goal : array_like, shape (4,)
        Quaternions ``w, x, y, z`` (normalised here).
    long_way : bool, default False
        Return the long-way rotation vector (norm >= pi) instead of the short-way one (norm
        <= pi); the two have opposite directions and norms adding up to 2 pi (both are 0 when
        the orientations are equal).

    Returns
    -------
    ndarray, shape (3,)
        ``e_Q,0`` (rad), the world-frame rotation vector turning ``q_start`` into ``q_goal``:
        its direction is the rotation axis and its norm the angle.
    """
    g = quat_normalize(as_quat(q_goal, "q_goal"))
    p = quat_mul(g, quat_conj(quat_normalize(as_quat(q_start, "q_start"))))
    if (p[0] < 0.0) != bool(long_way):
        p = -p
    return _rotation_vectors(p[None, :])[0]


def global_scaling(
    demo_dir: Any, new_dir: Any, rotation: RotationLike = "free"
) -> tuple[float, np.ndarray]:
    """The ``global`` formulation's ``s_g`` and ``R_g`` (eqs. 13, 17 and math.md §5).

    Parameters
    ----------
    demo_dir : array_like, shape (3,)
        ``g_d - y0_d`` (orientation: ``e_Q,0,d``, the demo's ``demo_initial_error``).
    new_dir : array_like, shape (3,)
        ``g - y0`` (orientation: ``e_Q,0``, :func:`initial_orientation_error`).
    rotation : "free" or Workbench or Planar or ndarray (3, 3), default "free"
        As given to ``rollout`` (``Planar`` needs its ``demo_normal`` here).

    Returns
    -------
    s_g : float
        ``||new_dir|| / ||demo_dir||``.
    R_g : ndarray, shape (3, 3)
        Proper rotation matrix with ``R_g n_d = n`` (``n_d``, ``n`` the unit directions of
        ``demo_dir`` and ``new_dir``): with ``"free"`` the minimal one (about ``n_d x n``),
        otherwise the one ``rotation`` prescribes (:func:`dmpkit.scaling_rotation`).

    Raises
    ------
    DMPError
        ``demo_dir`` or ``new_dir`` is zero or not finite, or ``rotation`` is invalid.
    """
    d = as_vector(demo_dir, "demo_dir")
    n = as_vector(new_dir, "new_dir")
    d_norm = _scaled_norm(d)
    if d_norm == 0.0:
        raise DMPError("demo_dir: a direction must be non-zero")
    return _scaled_norm(n) / d_norm, scaling_rotation(d, n, rotation)


def axis_angle(rotation_matrix: Any) -> tuple[np.ndarray, float]:
    """Axis and angle of a rotation matrix (angle in ``[0, pi]``, radians).

    Parameters
    ----------
    rotation_matrix : array_like, shape (3, 3)
        A proper rotation matrix ``R`` (finite; orthonormality is not checked).

    Returns
    -------
    axis : ndarray, shape (3,)
        Unit axis (``[0, 0, 1]`` for the identity), from the skew part ``R - Rᵀ``; for a half
        turn (where that part vanishes), from the largest column of ``R + I`` (sign arbitrary).
    angle : float
        Rotation angle about ``axis`` (rad), in ``[0, pi]``:
        ``atan2(‖vee(R - Rᵀ)‖ / 2, (trace R - 1) / 2)``.
    """
    r = as_array(rotation_matrix, "rotation_matrix")
    if r.shape != (3, 3):
        raise DMPError(f"rotation_matrix: expected shape (3, 3), got {r.shape}")
    if not np.all(np.isfinite(r)):
        raise DMPError("rotation_matrix: contains NaN or inf")
    w = np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])
    angle = math.atan2(0.5 * float(np.linalg.norm(w)), 0.5 * (float(np.trace(r)) - 1.0))
    if np.linalg.norm(w) > 1e-9:
        return w / np.linalg.norm(w), angle
    if angle < 1.0:
        return np.array([0.0, 0.0, 1.0]), angle
    # A half turn: R = 2 k k^T - I, take the largest column of R + I.
    m = r + np.eye(3)
    k = m[:, int(np.argmax(np.linalg.norm(m, axis=0)))]
    return k / np.linalg.norm(k), angle


def original_scaling(demo_dir: Any, new_dir: Any) -> np.ndarray:
    """The ``original`` formulation's per-axis scaling ``S_g = diag(g - y0) diag(g_d - y0_d)^-1``
    (math.md §8), as its diagonal.

    Parameters
    ----------
    demo_dir, new_dir : array_like, shape (3,)
        ``g_d - y0_d`` and ``g - y0`` (orientation: ``e_Q,0,d`` and ``e_Q,0``).

    Returns
    -------
    ndarray, shape (3,)
        ``new_dir / demo_dir``; ``inf`` or ``nan`` where a demo coordinate is 0 (such a demo
        cannot be encoded by ``original``).
    """
    d = as_vector(demo_dir, "demo_dir")
    n = as_vector(new_dir, "new_dir")
    with np.errstate(divide="ignore", invalid="ignore"):
        return n / d
