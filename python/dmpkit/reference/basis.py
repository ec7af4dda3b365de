"""Canonical system and forcing term, written from math.md §2.

This is the readable statement of docs/math.md and the oracle for the tests.
"""

from __future__ import annotations

import numpy as np

__all__ = ["centers", "forcing_term", "kernels", "phase", "shifted_kernels", "widths"]


def centers(n_kernels: int, alpha_x: float, duration_demo: float, tau_demo: float) -> np.ndarray:
    """Kernel centres ``c_i = exp(−α_x (T_d/τ_d)(i−1)/(N−1))``, ``i = 1..N`` (math.md §2).

    Returns
    -------
    numpy.ndarray, shape (N,)
        Decreasing from ``c_1 = 1``.
    """
    i = np.arange(n_kernels, dtype=np.float64)
    return np.exp(-alpha_x * (duration_demo / tau_demo) * i / (n_kernels - 1))


def widths(c: np.ndarray, kernel_width: float) -> np.ndarray:
    """Kernel widths ``h_i = 1/(κ (c_{i+1} − c_i))²``, ``h_N = h_{N−1}`` (math.md §2). Shape
    (N,)."""
    h = np.empty_like(c)
    with np.errstate(over="ignore", divide="ignore"):  # too narrow kernels: refused by the caller
        h[:-1] = 1.0 / (kernel_width * (c[1:] - c[:-1])) ** 2
    h[-1] = h[-2]
    return h


def phase(t, t0: float, alpha_x: float, tau: float) -> np.ndarray:
    """Exact phase ``x(t) = exp(−α_x (t − t0)/τ)`` of ``τ ẋ = −α_x x``, ``x(t0) = 1`` (math.md
    §2)."""
    return np.exp(-alpha_x * (np.asarray(t, dtype=np.float64) - t0) / tau)


def kernels(x, c: np.ndarray, h: np.ndarray) -> np.ndarray:
    """Unshifted activations ``Ψ_i(x) = exp(−h_i (x − c_i)²)`` (math.md §2).

    Parameters
    ----------
    x : float or array_like, shape (T,)

    Returns
    -------
    numpy.ndarray, shape (N,) or (T, N)
    """
    x = np.asarray(x, dtype=np.float64)
    return np.exp(-h * (x[..., None] - c) ** 2)


def shifted_kernels(x: float, c: np.ndarray, h: np.ndarray) -> np.ndarray:
    """Shifted activations ``Ψ̃_i = exp(−h_i (x − c_i)² + m)``, ``m = min_i h_i (x − c_i)²``.

    The largest is exactly 1, so ``Σ_i Ψ̃_i ≥ 1`` never underflows (math.md §2). Shape (N,).
    """
    d = h * (float(x) - c) ** 2
    m = float(np.min(d))
    return np.exp(-d + m)


def forcing_term(x: float, w: np.ndarray, c: np.ndarray, h: np.ndarray) -> np.ndarray:
    """Forcing term ``F(x) = x Σ_i w_i Ψ̃_i(x) / Σ_i Ψ̃_i(x)`` (math.md §2, eq. 2).

    All kernels are summed (no truncation).

    Parameters
    ----------
    x : float
        Phase.
    w : numpy.ndarray, shape (N, 3)
        Weights.
    c, h : numpy.ndarray, shape (N,)
        Centres and widths.

    Returns
    -------
    numpy.ndarray, shape (3,)
    """
    psi = shifted_kernels(x, c, h)
    return float(x) * (psi @ w) / float(np.sum(psi))
