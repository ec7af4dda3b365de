"""One integration step of a transformation system and its phase (math.md §7 "Integrators").

The system is ``τ ẏ = z``, ``τ ż = r(y, z, x)`` with the phase integrated exactly,
``x ← x exp(−α_x dt/τ)`` (math.md §2). ``y`` is a position or an orientation error ``e_Q``.
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np

__all__ = ["step"]

Rhs = Callable[[np.ndarray, np.ndarray, float], np.ndarray]


def step(
    rhs: Rhs,
    y: np.ndarray,
    z: np.ndarray,
    x: float,
    dt: float,
    tau: float,
    alpha_x: float,
    integrator: str,
) -> tuple[np.ndarray, np.ndarray, float]:
    """Advance ``(y, z, x)`` by ``dt``.

    ``euler``: forward Euler ``y += (dt/τ) z``, ``z += (dt/τ) r(y, z, x)``.
    ``rk4``: the classic four stages on ``(y, z)`` with the exact phase at the stage times
    ``x``, ``x e^{−α_x dt/2τ}`` (twice), ``x e^{−α_x dt/τ}``.

    Parameters
    ----------
    rhs : callable
        ``rhs(y, z, x) -> τż`` (shape (3,)), the right-hand side of math.md §3 or 4.
    y, z : numpy.ndarray, shape (3,)
    x : float
        Phase.

    Returns
    -------
    (y, z, x) after the step.
    """
    x_next = x * math.exp(-alpha_x * dt / tau)
    if integrator == "euler":
        r = rhs(y, z, x)
        return y + (dt / tau) * z, z + (dt / tau) * r, x_next
    if integrator == "rk4":
        x_half = x * math.exp(-alpha_x * dt / (2.0 * tau))
        h = 0.5 * dt
        k1y = z / tau
        k1z = rhs(y, z, x) / tau
        k2y = (z + h * k1z) / tau
        k2z = rhs(y + h * k1y, z + h * k1z, x_half) / tau
        k3y = (z + h * k2z) / tau
        k3z = rhs(y + h * k2y, z + h * k2z, x_half) / tau
        k4y = (z + dt * k3z) / tau
        k4z = rhs(y + dt * k3y, z + dt * k3z, x_next) / tau
        y_new = y + (dt / 6.0) * (k1y + 2.0 * k2y + 2.0 * k3y + k4y)
        z_new = z + (dt / 6.0) * (k1z + 2.0 * k2z + 2.0 * k3z + k4z)
        return y_new, z_new, x_next
    raise ValueError(f"unknown integrator {integrator!r}")  # pragma: no cover
