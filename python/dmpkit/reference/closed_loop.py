"""Closed-loop execution, written from math.md §11: obstacle avoidance, phase stopping and the
goal filter, in plain NumPy (the oracle of the compiled runners).
"""

from __future__ import annotations

import math

import numpy as np

from dmpkit._errors import DMPError

from . import _checks

__all__ = [
    "check_loop_options",
    "fed_velocity",
    "filtered_goal",
    "obstacle_coupling",
    "rotation_angle",
    "stopped_alpha_x",
]


def check_loop_options(phase_stop, goal_filter, obstacles, dims: int):
    """The closed-loop options of a start: ``phase_stop >= 0``, ``goal_filter > 0`` or None,
    obstacles ``(centers (M, 3), gamma >= 0, beta >= 0)`` or None (3-D positions only)."""
    ps = float(phase_stop)
    if not (math.isfinite(ps) and ps >= 0.0):
        raise DMPError(f"phase_stop must be a finite number >= 0 (0: off), got {ps!r}")
    gf = None
    if goal_filter is not None:
        gf = float(goal_filter)
        if not (math.isfinite(gf) and gf > 0.0):
            raise DMPError(f"goal_filter must be a finite number > 0, got {gf!r}")
    obs = None
    if obstacles is not None:
        if dims != 3:
            raise DMPError(
                f"obstacles: obstacle avoidance steers a 3-D position; this model has {dims} "
                "dimensions"
            )
        centers, gamma, beta = obstacles
        centers = _checks.as_array("centers", centers, (-1, 3))
        for name, val in (("gamma", gamma), ("beta", beta)):
            if not (math.isfinite(val) and val >= 0.0):
                raise DMPError(f"{name} must be a finite number >= 0, got {val!r}")
        obs = (centers, float(gamma), float(beta))
    return ps, gf, obs


def obstacle_coupling(y: np.ndarray, z: np.ndarray, obstacles) -> np.ndarray:
    """``C = Σ_o γ R_o v φ_o exp(−β φ_o)`` with ``v = z`` (Hoffmann et al., ICRA 2009): ``φ_o``
    the angle between ``o − y`` and ``v``, ``R_o`` the rotation by +90° about ``(o − y) × v``
    (Rodrigues' formula written out). Nothing from an obstacle with ``(o − y) × v = 0``."""
    centers, gamma, beta = obstacles
    c = np.zeros(3)
    for o in centers:
        d = o - y
        r = np.cross(d, z)
        rn = np.linalg.norm(r)
        if rn == 0.0:
            continue
        k = r / rn
        kx = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
        rot = np.eye(3) + kx + kx @ kx  # I + sin(π/2) K + (1 − cos(π/2)) K²
        phi = math.atan2(rn, float(d @ z))
        c += gamma * (rot @ z) * phi * math.exp(-beta * phi)
    return c


def stopped_alpha_x(alpha_x: float, phase_stop: float, error2: float) -> float:
    """Phase stopping: ``τẋ = −α_x x / (1 + α_px ‖ỹ − y‖²)``, the rate held over a step."""
    return alpha_x / (1.0 + phase_stop * error2)


def fed_velocity(z: np.ndarray, yd: np.ndarray, tau: float) -> np.ndarray:
    """``z = τ ẏ`` from a measured ``ẏ``; components equal to the runner's own ``z/τ`` keep
    ``z`` (so feeding back the runner's own velocity changes nothing)."""
    return np.where(yd == z / tau, z, yd * tau)


def filtered_goal(g: np.ndarray, g_cmd: np.ndarray, alpha_g: float, dt: float, tau: float):
    """``τġ = α_g(g_cmd − g)`` over ``dt``, exactly: ``g_cmd + (g − g_cmd) e^{−α_g dt/τ}``."""
    decay = math.exp(-alpha_g * dt / tau)
    return g_cmd + decay * g - decay * g_cmd


def rotation_angle(a: np.ndarray, b: np.ndarray) -> float:
    """The angle in ``[0, π]`` of the rotation between unit quaternions ``a`` and ``b`` (either
    sign): ``2 atan2(‖v‖, |w|)`` of ``a ⊗ b̄``."""
    w = a[0] * b[0] + a[1:] @ b[1:]  # scalar part of a ⊗ b̄
    v = b[0] * a[1:] - a[0] * b[1:] - np.cross(a[1:], b[1:])
    return 2.0 * math.atan2(float(np.linalg.norm(v)), abs(float(w)))
