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
from numpy.typing import ArrayLike, NDArray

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

    __slots__ = ("_centers", "_gamma", "_beta")

    def __init__(
        self, centers: ArrayLike, gamma: float = DEFAULT_GAMMA, beta: float = DEFAULT_BETA
    ) -> None:
        c = v.as_array(centers, "centers")
        if c.ndim == 1 and c.shape == (3,):
            c = c[None, :]
        # a copy of its own, read-only: the caller's array stays writeable and may change
        # without changing these obstacles
        own = np.array(v.as_rows(c, "centers", 3, rows="M"), dtype=np.float64, order="C")
        own.setflags(write=False)
        object.__setattr__(self, "_centers", own)
        object.__setattr__(self, "_gamma", v.non_negative(gamma, "gamma"))
        object.__setattr__(self, "_beta", v.non_negative(beta, "beta"))

    @property
    def centers(self) -> NDArray[np.float64]:
        """Obstacle positions, shape (M, 3) (read-only)."""
        return self._centers  # type: ignore[no-any-return]

    @property
    def gamma(self) -> float:
        """The gain ``γ``."""
        return float(self._gamma)

    @property
    def beta(self) -> float:
        """The decay ``β`` (per radian)."""
        return float(self._beta)

    def __setattr__(self, name: str, value: Any) -> None:
        raise AttributeError(
            f"Obstacles are read-only (cannot set {name!r}); make new ones: "
            "dmpkit.Obstacles(centers, gamma=..., beta=...)"
        )

    def __reduce__(self) -> tuple[type, tuple[Any, float, float]]:
        return (Obstacles, (self._centers.copy(), self._gamma, self._beta))

    def __repr__(self) -> str:
        return f"Obstacles({self.centers.tolist()!r}, gamma={self.gamma!r}, beta={self.beta!r})"
