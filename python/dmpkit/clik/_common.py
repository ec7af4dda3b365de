"""CLIK's constants and the pose-error and damped-inverse helpers (math.md §9)."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from .. import _validate as v
from .._errors import DMPError

#: The kinds of :class:`Violation`, in reporting order.
VIOLATION_KINDS = ("joint_limit", "velocity_limit", "workbench")

#: Default CLIK gains (s⁻¹) and damping (math.md §9).
DEFAULT_KP = 10.0
DEFAULT_KO = 10.0
DEFAULT_DAMPING = 0.01
#: Default tolerances of :attr:`TrackingResult.feasible` on the tracking error: beyond these the
#: robot did not follow the DMP (out of reach, singular, or the motion is too fast for the gains).
DEFAULT_POS_TOL = 0.01  # m
DEFAULT_ORI_TOL = 0.05  # rad (about 2.9 deg)
#: Doubles :func:`track` holds per control sample for an n-joint robot, ``TRACK_DOUBLES_PER_JOINT
#: * n + TRACK_DOUBLES_FIXED``: the result's t, q, qdot, pos, quat, pos_desired, quat_desired,
#: pos_error, ori_error, speed_ratio and workbench_height (3n + 18) and the desired velocity,
#: orientation and angular velocity it is computed from (10).
TRACK_DOUBLES_PER_JOINT = 3
TRACK_DOUBLES_FIXED = 28
#: Bounds of :func:`initial_configuration`'s iteration counts. Levenberg-Marquardt converges in
#: tens of iterations when it converges at all, so larger values only turn an unreachable pose
#: into a hang; they are refused instead.
MAX_IK_ITERATIONS = 1_000_000
MAX_IK_RESTARTS = 1_000_000

#: Relative margin below the speed limit of ``clip_speed``: round-off in the scaling must not
#: leave a joint a hair above its limit (and reported as a violation).
CLIP_MARGIN = 1e-12


def _ori_err(
    w1: float, x1: float, y1: float, z1: float, w2: float, x2: float, y2: float, z2: float
) -> tuple[float, float, float]:
    """``2 log(σ Q1 ⊗ Q̄2)`` in scalar arithmetic (the per-step path)."""
    pw = w1 * w2 + x1 * x2 + y1 * y2 + z1 * z2
    px = -w1 * x2 + x1 * w2 - y1 * z2 + z1 * y2
    py = -w1 * y2 + x1 * z2 + y1 * w2 - z1 * x2
    pz = -w1 * z2 - x1 * y2 + y1 * x2 + z1 * w2
    if pw < 0.0:
        pw, px, py, pz = -pw, -px, -py, -pz
    n = math.sqrt(px * px + py * py + pz * pz)
    if n == 0.0:
        return 0.0, 0.0, 0.0
    f = 2.0 * math.atan2(n, pw) / n
    return f * px, f * py, f * pz


def orientation_error(q_desired: Any, q_actual: Any) -> np.ndarray:
    """The CLIK orientation error ``e_o = 2 log(σ Q_d ⊗ Q̄)`` (math.md §9).

    Parameters
    ----------
    q_desired, q_actual : array_like, shape (4,)
        Quaternions ``w, x, y, z`` (normalised here). Their signs may differ.

    Returns
    -------
    ndarray, shape (3,)
        World-frame rotation vector (rad) taking ``Q`` to ``Q_d`` the short way; its norm is the
        angle between the two orientations, in ``[0, π]``.
    """
    a = v.as_quat(q_desired, "q_desired")
    b = v.as_quat(q_actual, "q_actual")
    a = a / np.linalg.norm(a)
    b = b / np.linalg.norm(b)
    return np.array(_ori_err(*a.tolist(), *b.tolist()))


#: ``q -> (p (3,), Q (4,), J (6, n))``: a robot's forward kinematics and Jacobian at once.
FkJacobian = Callable[[np.ndarray], tuple[Any, Any, Any]]


def fk_jacobian(robot: Any) -> FkJacobian:
    """The robot's ``fk_jacobian`` when it has one (one pass over the chain), else ``fk`` and
    ``jacobian`` called in turn."""
    f = getattr(robot, "fk_jacobian", None)
    if callable(f):
        return f  # type: ignore[no-any-return]

    def both(q: np.ndarray) -> tuple[Any, Any, Any]:
        p, quat = robot.fk(q)
        return p, quat, robot.jacobian(q)

    return both


def pose_error(p: Any, quat: Any, pd: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """``[p_d − p; e_o]`` (6,) of math.md §9, ``e_o`` the short-way orientation error from the
    unit quaternion ``quat`` to ``qd``."""
    e = np.empty(6)
    e[:3] = pd - np.asarray(p)
    qa = np.asarray(quat, dtype=np.float64)
    e[3:] = _ori_err(qd[0], qd[1], qd[2], qd[3], qa[0], qa[1], qa[2], qa[3])
    return e


def damped_pinv(jacobian: Any, damping: float = DEFAULT_DAMPING) -> np.ndarray:
    """Damped least-squares inverse ``J⁺ = Jᵀ (J Jᵀ + λ² I)⁻¹`` (math.md §9).

    Parameters
    ----------
    jacobian : array_like, shape (m, n)
        The Jacobian ``J``, finite: ``m`` task-space rows (6 for a pose, linear rows first) by
        ``n`` joint columns, as returned by a robot's ``jacobian(q)``.
    damping : float, default 0.01
        ``λ >= 0``. With ``λ > 0`` the result is finite at singular configurations and its
        norm is at most ``1/(2λ)``; ``λ = 0`` is the Moore-Penrose inverse of a full-row-rank
        ``J`` (an error at a singularity).

    Returns
    -------
    ndarray, shape (n, m)
        The damped inverse ``J⁺``, mapping a task-space velocity ``v`` to the joint speeds
        ``q̇ = J⁺ v`` that achieve it in the damped least-squares sense (minimising
        ``‖J q̇ − v‖² + λ² ‖q̇‖²``).

    Raises
    ------
    DMPError
        ``jacobian`` is not a finite 2-D array, ``damping`` is negative or not finite, or
        ``J Jᵀ + λ² I`` is singular (only possible with ``damping = 0``).
    """
    jac = v.as_array(jacobian, "jacobian")
    if jac.ndim != 2 or not np.all(np.isfinite(jac)):
        raise DMPError(f"jacobian: expected a finite 2-D array, got shape {jac.shape}")
    lam = v.non_negative(damping, "damping")
    a = jac @ jac.T
    a[np.diag_indices_from(a)] += lam * lam
    try:
        return np.linalg.solve(a, jac).T
    except np.linalg.LinAlgError:
        raise DMPError(
            "damped_pinv: J Jᵀ + λ² I is singular (a singular configuration with damping = 0); "
            "use damping > 0"
        ) from None
