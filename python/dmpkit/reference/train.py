"""Training: derivatives, forcing targets and weights, written from math.md §6.

Targets are written formulation by formulation exactly as math.md §6 prints them, separately for
position and orientation. This is the readable statement of docs/math.md and the oracle for tests.
"""

from __future__ import annotations

import math

import numpy as np

from dmpkit._constants import (
    GLOBAL_REFUSE_REL,
    ILL_CONDITIONED_COND,
    ORIGINAL_REFUSE_REL,
    ORIGINAL_WARN_REL,
)
from dmpkit._errors import DMPError

from .basis import kernels, shifted_kernels

__all__ = [
    "gradient",
    "ill_conditioned_warnings",
    "ls_weights",
    "lwr_weights",
    "orientation_targets",
    "position_targets",
    "weights",
]

_AXES = ("x", "y", "z")


def gradient(v, t) -> np.ndarray:
    """The derivative operator ``D(v)`` of math.md §6: ``numpy.gradient(v, t, axis=0,
    edge_order=2)``.

    Parameters
    ----------
    v : array_like, shape (T, ...)
    t : array_like, shape (T,)
    """
    return np.gradient(np.asarray(v, dtype=np.float64), t, axis=0, edge_order=2)


#: The amplified coordinates ``original`` warns about one by one; more get one summary (as the
#: compiled core does).
SHOWN_COORDINATE_WARNINGS = 3


def _check_original(delta: np.ndarray, what: str, delta_name: str) -> list[str]:
    """math.md §6 `original` refusal and warning on the coordinates of ``delta``."""
    norm = float(np.linalg.norm(delta))
    warnings: list[str] = []
    amplified: list[float] = []
    axes = _AXES if delta.shape[0] == 3 else tuple(str(j) for j in range(delta.shape[0]))
    for j in range(delta.shape[0]):
        dj = abs(float(delta[j]))
        if dj <= ORIGINAL_REFUSE_REL * norm:
            raise DMPError(
                f"formulation='original' cannot encode this {what} demonstration: coordinate "
                f"{axes[j]} (index {j}) of {delta_name} is {float(delta[j])!r} "
                f"(|Δ_{axes[j]}| <= {ORIGINAL_REFUSE_REL}·||Δ|| with ||Δ|| = {norm!r}). The "
                "original DMP scales the forcing term by diag(Δ), so a coordinate without a "
                "start-goal difference has no forcing term to learn (Koutras & Doulgeri 2020, "
                "section III). Use formulation='global', which scales by the whole vector."
            )
        if dj < ORIGINAL_WARN_REL * norm:
            ratio = norm / dj
            amplified.append(ratio)
            if len(warnings) >= SHOWN_COORDINATE_WARNINGS:
                continue
            warnings.append(
                f"formulation='original': coordinate {axes[j]} (index {j}) of the {what} "
                f"{delta_name} is only {dj / norm:.3g} of ||Δ||, so its learned forcing term is "
                f"amplified {ratio:.3g}x by diag(Δ)^-1 and will be scaled erratically for new "
                "goals; consider formulation='global'."
            )
    if len(amplified) > SHOWN_COORDINATE_WARNINGS:
        warnings.append(
            f"formulation='original': {len(amplified) - SHOWN_COORDINATE_WARNINGS} more "
            f"coordinates of the {what} {delta_name} (of {delta.shape[0]}) are amplified more "
            f"than {1 / ORIGINAL_WARN_REL:.0f}x (up to {max(amplified):.3g}x); consider "
            "formulation='global'."
        )
    return warnings


def position_targets(
    formulation: str,
    y: np.ndarray,
    y_dot: np.ndarray,
    y_ddot: np.ndarray,
    x: np.ndarray,
    tau_demo: float,
    alpha_z: float,
    beta_z: float,
) -> tuple[np.ndarray, list[str]]:
    """Position forcing targets ``F_d`` (math.md §6).

    ``f_k = τ_d² ÿ_k + α_z τ_d ẏ_k + α_zβ_z (y_k − g_d)``, ``Δ = g_d − y₀,d``.

    Parameters
    ----------
    y, y_dot, y_ddot : numpy.ndarray, shape (T, 3)
    x : numpy.ndarray, shape (T,)
        Phase at the samples.

    Returns
    -------
    F_d : numpy.ndarray, shape (T, 3)
    warnings : list of str
    """
    y0d = y[0]
    gd = y[-1]
    delta = gd - y0d
    f = tau_demo * tau_demo * y_ddot + alpha_z * tau_demo * y_dot + alpha_z * beta_z * (y - gd)
    warnings: list[str] = []
    if formulation == "original":
        # F_d = diag(g_d − y₀,d)⁻¹ f
        warnings = _check_original(delta, "position", "g_d - y0_d")
        fd = f / delta
    elif formulation == "bio":
        # F_d = f/(α_zβ_z) + (g_d − y₀,d) x
        fd = f / (alpha_z * beta_z) + delta[None, :] * x[:, None]
    elif formulation == "global":
        # F_d = f; refuse ||Δ|| <= GLOBAL_REFUSE_REL max_k ||y_k − y₀,d||
        spread = float(np.max(np.linalg.norm(y - y0d, axis=1)))
        norm = float(np.linalg.norm(delta))
        if norm <= GLOBAL_REFUSE_REL * spread:
            raise DMPError(
                "formulation='global' cannot encode this position demonstration: its goal equals "
                f"its start (||g_d - y0_d|| = {norm!r} <= {GLOBAL_REFUSE_REL}·max_k||y_k - y0_d|| "
                f"= {GLOBAL_REFUSE_REL * spread!r}), so the scaling "
                "s_g = ||g - y0||/||g_d - y0_d|| and the direction n_d are undefined. Record a "
                "demonstration whose end differs from its start, or use formulation='bio'."
            )
        fd = f.copy()
    else:  # pragma: no cover - checked by the engine constructor
        raise DMPError(f"unknown formulation {formulation!r}")
    return fd, warnings


def orientation_targets(
    formulation: str,
    e: np.ndarray,
    e_dot: np.ndarray,
    e_ddot: np.ndarray,
    x: np.ndarray,
    tau_demo: float,
    alpha_z: float,
    beta_z: float,
) -> tuple[np.ndarray, list[str]]:
    """Orientation forcing targets ``F_d`` (math.md §6).

    ``f_k = τ_d² ë_k + α_z τ_d ė_k + α_zβ_z e_k``, ``e_Q,0,d = e_0``.

    Parameters
    ----------
    e, e_dot, e_ddot : numpy.ndarray, shape (T, 3)
        Demo orientation errors (rotation vectors, world frame) and derivatives.
    x : numpy.ndarray, shape (T,)

    Returns
    -------
    F_d : numpy.ndarray, shape (T, 3)
    warnings : list of str
    """
    e0d = e[0]
    f = tau_demo * tau_demo * e_ddot + alpha_z * tau_demo * e_dot + alpha_z * beta_z * e
    warnings: list[str] = []
    if formulation == "original":
        # F_d = diag(e_Q,0,d)⁻¹ f
        warnings = _check_original(e0d, "orientation", "e_Q,0,d")
        fd = f / e0d
    elif formulation == "bio":
        # F_d = f/(α_zβ_z) − e_Q,0,d x
        fd = f / (alpha_z * beta_z) - e0d[None, :] * x[:, None]
    elif formulation == "global":
        # F_d = f; the same refusal as for position in goal-centred coordinates
        # (y := e_Q, g := 0): ||e_Q,0,d|| <= GLOBAL_REFUSE_REL max_k ||e_k − e_0||.
        spread = float(np.max(np.linalg.norm(e - e0d, axis=1)))
        norm = float(np.linalg.norm(e0d))
        if norm <= GLOBAL_REFUSE_REL * spread:
            raise DMPError(
                "formulation='global' cannot encode this orientation demonstration: its final "
                f"orientation equals its initial one (||e_Q,0,d|| = {norm!r} <= "
                f"{GLOBAL_REFUSE_REL}·max_k||e_k - e_0|| = {GLOBAL_REFUSE_REL * spread!r}), so "
                "the scaling s_g = ||e_Q,0||/||e_Q,0,d|| is undefined. Record a demonstration "
                "that ends in a different orientation, or use formulation='bio'."
            )
        fd = f.copy()
    else:  # pragma: no cover - checked by the engine constructor
        raise DMPError(f"unknown formulation {formulation!r}")
    return fd, warnings


def lwr_weights(x: np.ndarray, fd: np.ndarray, c: np.ndarray, h: np.ndarray) -> np.ndarray:
    """Locally weighted regression ``w_i = Σ_k Ψ_i(x_k) x_k F_d,k / Σ_k Ψ_i(x_k) x_k²`` (math.md
    §6).

    Unshifted kernels; ``w_i = 0`` when the denominator is exactly 0. Returns shape (N, 3).
    """
    psi = kernels(x, c, h)  # (T, N)
    num = psi.T @ (x[:, None] * fd)  # (N, 3)
    den = psi.T @ (x * x)  # (N,)
    w = np.zeros((c.shape[0], fd.shape[1]))
    nz = den != 0.0
    w[nz] = num[nz] / den[nz, None]
    return w


def _ls_solve(
    x: np.ndarray, fd: np.ndarray, c: np.ndarray, h: np.ndarray, ridge: float
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`ls_weights` and the singular values of the system ``lstsq`` solved."""
    n = c.shape[0]
    phi = np.empty((x.shape[0], n))
    for k in range(x.shape[0]):
        psi = shifted_kernels(x[k], c, h)
        phi[k] = x[k] * psi / np.sum(psi)
    if ridge == 0.0:
        a, b = phi, fd
    else:
        a = np.vstack([phi, math.sqrt(ridge) * np.eye(n)])
        b = np.vstack([fd, np.zeros((n, fd.shape[1]))])
    w, _, _, s = np.linalg.lstsq(a, b, rcond=None)
    return w, s


def ls_weights(
    x: np.ndarray, fd: np.ndarray, c: np.ndarray, h: np.ndarray, ridge: float
) -> np.ndarray:
    """Least squares over ``Φ_ki = x_k Ψ̃_i(x_k)/Σ_j Ψ̃_j(x_k)`` with ridge ``λ`` (math.md §6).

    ``lstsq([Φ; √λ I] w = [F_d; 0])`` with the default ``rcond`` (ARCHITECTURE.md); plain
    ``lstsq(Φ, F_d)`` when ``λ = 0``. Returns shape (N, 3).
    """
    return _ls_solve(x, fd, c, h, ridge)[0]


def _magnitude(v: float) -> str:
    """``3e12``, ``inf``: one significant digit (the core's ``display::show_magnitude``)."""
    text = f"{v:.0e}"
    if "e" not in text:  # inf
        return text
    mantissa, exponent = text.split("e")
    return f"{mantissa}e{int(exponent)}"


def ill_conditioned_warnings(what: str, n_samples: int, n_kernels: int, cond: float) -> list[str]:
    """The warning of least squares without ridge whose ``cond(Φ)`` exceeds
    ``ILL_CONDITIONED_COND`` (math.md §6), for ``n_samples`` ``what`` samples ("position").

    At ``lstsq``'s cut-off ``cond ≥ 1/(ε·max(T, N))`` the system is singular to round-off and
    the value, round-off itself, is not shown; below it one significant digit is.
    """
    if not cond > ILL_CONDITIONED_COND:
        return []
    if cond * np.finfo(np.float64).eps * max(n_samples, n_kernels) >= 1.0:
        shown = "singular to round-off"
    else:
        shown = f"condition number {_magnitude(cond)}"
    return [
        f"least squares (train='ls') on {n_samples} {what} samples with {n_kernels} kernels is "
        f"ill-conditioned ({shown}): the weights are not determined by the demonstration, so "
        "they can be huge and a reproduction can leave the demonstration by far between its "
        "samples; pass ridge=1e-6 (or larger), use fewer kernels, or record samples spread over "
        "the whole motion"
    ]


def weights(
    method: str,
    x: np.ndarray,
    fd: np.ndarray,
    c: np.ndarray,
    h: np.ndarray,
    ridge: float,
    what: str,
) -> tuple[np.ndarray, list[str]]:
    """Weights by ``method`` (``"lwr"`` or ``"ls"``, math.md §6), shape (N, 3), and the warning
    of an ill-conditioned least-squares fit without ridge (``what`` names the samples in it).

    Without ridge ``lstsq`` solves ``Φ`` itself, so ``cond(Φ) = σ_1/σ_r`` over its
    ``r = min(T, N)`` singular values (``numpy.linalg.cond``'s) is read off its answer.
    """
    messages: list[str] = []
    if method == "lwr":
        w = lwr_weights(x, fd, c, h)
    elif method == "ls":
        w, s = _ls_solve(x, fd, c, h, ridge)
        if ridge == 0.0:
            with np.errstate(divide="ignore"):
                cond = float(s[0] / s[-1]) if s[-1] > 0.0 else math.inf
            messages = ill_conditioned_warnings(what, x.shape[0], c.shape[0], cond)
    else:
        raise DMPError(f"train must be one of ('lwr', 'ls'), got {method!r}")  # pragma: no cover
    if not np.all(np.isfinite(w)):
        i = int(np.argmax(~np.all(np.isfinite(w), axis=1)))
        raise DMPError(
            f"training produced a non-finite weight for kernel {i}; the demonstration's "
            "derivatives overflow (check its units and time stamps)"
        )
    # F(x) is a convex combination of the weights times x <= 1: finite column sums of |w| keep
    # every forcing value finite (the model file reader refuses other weights too)
    with np.errstate(over="ignore"):
        sums = np.sum(np.abs(w), axis=0)
    if not np.all(np.isfinite(sums)):
        j = int(np.argmax(~np.isfinite(sums)))
        raise DMPError(
            "training produced weights too large to use (the absolute values in coordinate "
            f"{j} sum beyond the floating-point range, so the forcing term could overflow); "
            "check the demonstration's units and the gains"
        )
    return w, messages
