"""Small argument checks shared by the reference engines.

The public classes validate shapes before calling an engine; the reference checks again so it
can be used (and tested) on its own. Every refusal is a :class:`dmpkit._errors.DMPError` whose
message names the argument.
"""

from __future__ import annotations

import math
import numbers

import numpy as np

from dmpkit._constants import (
    BRANCHES,
    FORMULATIONS,
    INITIAL_VELOCITIES,
    INTEGRATORS,
    MAX_ROLLOUT_SAMPLES,
    QUAT_MIN_NORM,
    TRAIN_METHODS,
)
from dmpkit._errors import DMPError
from dmpkit._validate import as_array as as_float_array
from dmpkit._validate import show

#: Every eigenvalue ``μ`` with ``|hμ|`` beyond this is outside the Euler and RK4 stability regions.
STABILITY_RADIUS = 4.0

__all__ = [
    "as_array",
    "as_quaternion",
    "as_quaternions",
    "choice",
    "positive",
    "stable_step",
    "time_grid_size",
]


def positive(name: str, value, allow_zero: bool = False) -> float:
    """Return ``value`` as a float after checking it is finite and > 0 (>= 0 with allow_zero)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise DMPError(f"{name} must be a real number, got {show(value)}")
    try:
        v = float(value)
    except OverflowError:  # an int beyond float64's range
        raise DMPError(f"{name} must be finite, got {show(value)}") from None
    if not math.isfinite(v):
        raise DMPError(f"{name} must be finite, got {v!r}")
    if allow_zero:
        if v < 0.0:
            raise DMPError(f"{name} must be >= 0, got {v!r}")
    elif v <= 0.0:
        raise DMPError(f"{name} must be > 0, got {v!r}")
    return v


def choice(name: str, value, allowed: tuple) -> str:
    """Check that ``value`` is one of ``allowed``."""
    if not isinstance(value, str) or value not in allowed:
        raise DMPError(f"{name} must be one of {allowed}, got {show(value)}")
    return value


def formulation(value) -> str:
    return choice("formulation", value, FORMULATIONS)


def train_method(value) -> str:
    return choice("train", value, TRAIN_METHODS)


def integrator(value) -> str:
    return choice("integrator", value, INTEGRATORS)


def initial_velocity(value) -> str:
    return choice("initial_velocity", value, INITIAL_VELOCITIES)


def branch(value) -> str:
    return choice("branch", value, BRANCHES)


def as_array(name: str, value, shape: tuple) -> np.ndarray:
    """Return a finite float64 copy of ``value`` with the given shape (``-1`` = any length)."""
    # the public layer's conversion: complex values, masked elements, ragged nesting and ints
    # beyond float64 are refused rather than cast (a runner's set_goal reaches here directly)
    a = np.array(as_float_array(value, name))
    if a.ndim != len(shape) or any(s != -1 and s != n for s, n in zip(shape, a.shape)):
        want = "(" + ", ".join("T" if s == -1 else str(s) for s in shape) + ")"
        raise DMPError(f"{name} must have shape {want}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise DMPError(f"{name} must contain only finite values")
    return a


def as_quaternion(name: str, value) -> np.ndarray:
    """A finite (4,) quaternion ``w, x, y, z`` with norm >= QUAT_MIN_NORM, normalised (SPEC 1)."""
    q = as_array(name, value, (4,))
    s = float(np.max(np.abs(q)))
    n = s * float(np.linalg.norm(q / s)) if s > 0 else 0.0  # scaled: no overflow at 1e200
    if n < QUAT_MIN_NORM:
        raise DMPError(
            f"{name} must be a quaternion with norm >= {QUAT_MIN_NORM} (w, x, y, z), got norm {n!r}"
        )
    return (q / s) / np.linalg.norm(q / s)


def as_quaternions(name: str, value) -> np.ndarray:
    """A finite (T, 4) quaternion sequence, each row normalised (SPEC 1)."""
    q = as_array(name, value, (-1, 4))
    s = np.max(np.abs(q), axis=1, keepdims=True)
    q = q / np.where(s > 0, s, 1.0)  # scaled first: no overflow for huge components
    n = np.linalg.norm(q, axis=1) * s[:, 0]
    bad = np.flatnonzero(n < QUAT_MIN_NORM)
    if bad.size:
        raise DMPError(
            f"{name}[{int(bad[0])}] has norm {float(n[bad[0]])!r}; quaternions must have norm "
            f">= {QUAT_MIN_NORM}"
        )
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def stable_step(alpha_z: float, beta_z: float, integrator: str, dt: float, tau: float) -> None:
    """Refuse a step for which Euler / RK4 would diverge on the linear part of the system.

    ``d/dt (y, z) = (1/τ) M (y, z)`` with ``M = [[0, 1], [−α_zβ_z, −α_z]]``: the integration is
    stable when the amplification ``|R(hμ)|`` (``R(z) = 1 + z`` for Euler, the degree-4 Taylor
    polynomial for RK4, ``h = dt/τ``) is at most 1 for both eigenvalues ``μ`` of ``M``.
    """

    def amplification(h: float) -> float:
        mus = np.roots([1.0, alpha_z, alpha_z * beta_z]).astype(complex)
        z = h * mus
        r = 1 + z if integrator == "euler" else 1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24
        return float(np.max(np.abs(r)))

    if amplification(dt / tau) <= 1.0 + 1e-12:  # the marginal |R| = 1 does not grow
        return
    # Both stability regions lie inside |hμ| < 4 (Euler: the disc |1 + z| <= 1; RK4 reaches
    # |z| ~ 2.8), so the bisection starts at most there: from a huge dt the 60 halvings would
    # not reach the boundary and would report 0 as the largest stable step.
    mu_max = float(np.max(np.abs(np.roots([1.0, alpha_z, alpha_z * beta_z]))))
    lo, hi = 0.0, min(dt / tau, STABILITY_RADIUS / mu_max)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if amplification(mid) <= 1.0 + 1e-12 else (lo, mid)
    raise DMPError(
        f"dt: dt = {dt} s is too large for tau = {tau} s with alpha_z = {alpha_z}, beta_z = "
        f"{beta_z}: the {integrator} integration would diverge; use dt <= {lo * tau:.4e} s "
        "(or integrator='rk4', or a larger tau)"
    )


def time_grid_size(duration_demo, tau_demo, dt, tau, duration) -> int:
    """Number of steps K of a rollout (ARCHITECTURE.md: ``K = floor(T_d tau/(tau_d dt) + 0.5)``).

    With ``duration`` given, ``K = floor(duration/dt + 0.5)`` (SPEC 7 "Time grid").
    """
    if duration is None:
        k = duration_demo * tau / (tau_demo * dt) + 0.5
    else:
        k = duration / dt + 0.5
    if not (k < MAX_ROLLOUT_SAMPLES):
        raise DMPError(
            f"dt: a rollout of {k:.3g} samples is too long to return at once (limit "
            f"{MAX_ROLLOUT_SAMPLES}); use a larger dt, or step a runner from start(...)"
        )
    return int(math.floor(k))
