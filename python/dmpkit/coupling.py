"""Coupling terms of closed-loop execution (docs/math.md §11).

A coupling term ``C`` is added to the right-hand side of the transformation system,
``τż = α_z(β_z(g − y) − z) + M F(x) + x b + C``, and held over one step (also for RK4). A caller
passes its own per step (``runner.step(dt, coupling=C)``); the built-in ones are computed inside
the compiled loop from the state at the start of each step.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from . import _validate as v

__all__ = ["Obstacles"]

#: Default gain γ of the steering-angle term (Hoffmann et al., ICRA 2009).
DEFAULT_GAMMA = 1000.0
#: Default decay β of the steering angle (rad⁻¹): the term is largest at φ = 1/β ≈ 9°.
DEFAULT_BETA = 20.0 / math.pi


class Obstacles:
    """Point obstacles avoided by the position of a DMP.

    The steering-angle coupling term of Hoffmann, Pastor, Park & Schaal (ICRA 2009), one term
    per obstacle, summed: ``C = Σ_o γ R_o v φ_o exp(−β φ_o)`` with ``v = z = τẏ``, ``φ_o`` the
    angle between the direction to the obstacle ``o − y`` and ``v``, and ``R_o`` the rotation by
    +90° about ``(o − y) × v``: it turns the velocity away from the obstacle, most strongly when
    heading almost at it (``φ ≈ 1/β``), and fades as the heading turns away. Because ``v`` is
    ``τẏ``, the avoiding path does not depend on ``tau``.

    Limits: the obstacles are points (give a larger object as several points, or raise
    ``gamma``); heading exactly at an obstacle (``φ = 0``) gives no steering, and the term has
    local minima (e.g. an obstacle on the goal): nothing guarantees the path clears an obstacle
    by a given distance. Check the rollout (``metrics`` of the clearance are up to you).
    movement_primitives' ``obstacle_avoidance_acceleration_3d`` uses ``ẏ`` for ``v``; at
    ``tau = 1`` the two are the same term.

    Parameters
    ----------
    centers : array_like, shape (M, 3)
        Obstacle positions (metres, in the frame of the DMP's positions).
    gamma : float, default 1000
        Gain ``γ >= 0`` of the term.
    beta : float, default 20/π
        Decay ``β >= 0`` of the steering angle (per radian).
    """

    def __init__(
        self, centers: Any, gamma: float = DEFAULT_GAMMA, beta: float = DEFAULT_BETA
    ) -> None:
        c = v.as_array(centers, "centers")
        if c.ndim == 1 and c.shape == (3,):
            c = c[None, :]
        self.centers = v.as_rows(c, "centers", 3)
        self.centers.setflags(write=False)
        self.gamma = v.non_negative(gamma, "gamma")
        self.beta = v.non_negative(beta, "beta")

    def _arg(self) -> tuple[np.ndarray, float, float]:
        """The engine interface's ``(centers (M, 3), gamma, beta)``."""
        return (np.ascontiguousarray(self.centers), self.gamma, self.beta)

    def __repr__(self) -> str:
        return f"Obstacles({self.centers.tolist()!r}, gamma={self.gamma!r}, beta={self.beta!r})"


def obstacle_arg(obstacles: Any) -> tuple[np.ndarray, float, float] | None:
    """``None`` or the engine tuple of an :class:`Obstacles` (an (M, 3) array is accepted as
    obstacles with the default gains)."""
    if obstacles is None:
        return None
    if not isinstance(obstacles, Obstacles):
        obstacles = Obstacles(obstacles)
    return obstacles._arg()
