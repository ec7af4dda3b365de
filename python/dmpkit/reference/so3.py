"""Unit quaternions and rotation vectors, written from math.md §1.

Quaternions are scalar first, ``Q = [eta, eps] = [w, x, y, z]``; the product is Hamilton's.
``2 log(Q)`` is the rotation vector of ``Q`` and ``exp(r/2)`` the quaternion of rotation vector
``r``. ``J_l`` is the left Jacobian of the rotation-vector exponential, so that the world-frame
angular velocity of ``Exp(phi)`` is ``J_l(phi) phi_dot``.

This is the readable statement of docs/math.md and the oracle for the tests; it is not fast.
The quaternion algebra (product, conjugate, normalisation, sign continuity) is
:mod:`dmpkit.quaternion`'s, re-exported here.
"""

from __future__ import annotations

import math

import numpy as np

from dmpkit._constants import SERIES_ANGLE
from dmpkit.quaternion import make_sign_continuous, quat_conj, quat_mul, quat_normalize

__all__ = [
    "coefficients",
    "demo_error_branch",
    "jl",
    "jl_inv",
    "make_sign_continuous",
    "omega_dot_from",
    "omega_from",
    "quat_conj",
    "quat_exp",
    "quat_log",
    "quat_mul",
    "quat_normalize",
    "rodrigues",
    "skew",
]


def quat_log(q) -> np.ndarray:
    """``log(Q) = atan2(||eps||, eta) eps/||eps||``, ``0`` when ``eps = 0`` (math.md §1).

    Parameters
    ----------
    q : array_like, shape (4,)
        Unit quaternion ``w, x, y, z``.

    Returns
    -------
    numpy.ndarray, shape (3,)
        Half the rotation vector; its norm is in ``[0, pi]`` (``> pi/2`` when ``eta < 0``).
    """
    q = np.asarray(q, dtype=np.float64)
    eta = float(q[0])
    eps = q[1:4]
    n = float(np.linalg.norm(eps))
    if n == 0.0:
        return np.zeros(3)
    return math.atan2(n, eta) * eps / n


def quat_exp(r) -> np.ndarray:
    """``exp(r) = [cos||r||, sin||r|| r/||r||]``, ``[1, 0, 0, 0]`` at ``r = 0`` (math.md §1).

    Parameters
    ----------
    r : array_like, shape (3,)

    Returns
    -------
    numpy.ndarray, shape (4,)
        Unit quaternion ``w, x, y, z`` (the rotation by the rotation vector ``2 r``).
    """
    r = np.asarray(r, dtype=np.float64)
    n = float(np.linalg.norm(r))
    if n == 0.0:
        return np.array([1.0, 0.0, 0.0, 0.0])
    out = np.empty(4)
    out[0] = math.cos(n)
    out[1:] = math.sin(n) * r / n
    return out


def skew(v) -> np.ndarray:
    """Cross-product matrix ``[v]x`` (shape (3, 3)) with ``[v]x u = v × u``."""
    v = np.asarray(v, dtype=np.float64)
    return np.array(
        [
            [0.0, -v[2], v[1]],
            [v[2], 0.0, -v[0]],
            [-v[1], v[0], 0.0],
        ]
    )


def rodrigues(k, theta: float) -> np.ndarray:
    """Rodrigues' formula ``R = I + S(k) sin(theta) + S(k)^2 (1 - cos(theta))`` (math.md §5, eq.
    20).

    Parameters
    ----------
    k : array_like, shape (3,)
        Unit rotation axis.
    theta : float
        Angle in radians (right-hand rule about ``k``).
    """
    s = skew(k)
    return np.eye(3) + s * math.sin(theta) + (s @ s) * (1.0 - math.cos(theta))


def coefficients(theta: float) -> tuple[float, float, float, float, float]:
    """The scalar coefficients ``(a, b, gamma, c1, c2)`` of math.md §1 at angle ``theta = ||phi||``.

    ``a = ½ (sin(θ/2)/(θ/2))²`` needs no series (its value at ``θ = 0`` is the limit ½);
    ``b``, ``gamma``, ``c1``, ``c2`` use the math.md §1 series through ``θ⁴`` for
    ``θ < SERIES_ANGLE`` and the closed forms otherwise. ``gamma`` is singular at ``θ = 2π``.
    """
    t = float(theta)
    if t == 0.0:
        a = 0.5
    else:
        h = 0.5 * t
        a = 0.5 * (math.sin(h) / h) ** 2
    if t < SERIES_ANGLE:
        t2 = t * t
        t4 = t2 * t2
        b = 1.0 / 6.0 - t2 / 120.0 + t4 / 5040.0
        gamma = 1.0 / 12.0 + t2 / 720.0 + t4 / 30240.0
        c1 = -1.0 / 12.0 + t2 / 180.0 - t4 / 6720.0
        c2 = -1.0 / 60.0 + t2 / 1260.0 - t4 / 60480.0
    else:
        s = math.sin(t)
        c = math.cos(t)
        # products, not ``**``: a float product saturates to inf, ``t**4`` raises OverflowError
        t3 = t * t * t
        t4 = t3 * t
        b = (t - s) / t3
        gamma = 1.0 / (t * t) - (1.0 + c) / (2.0 * t * s)
        c1 = (t * s - 2.0 * (1.0 - c)) / t4
        c2 = (3.0 * s - 2.0 * t - t * c) / (t4 * t)
    return a, b, gamma, c1, c2


def jl(phi) -> np.ndarray:
    """Left Jacobian ``J_l(phi) = I + a S + b S²``, ``S = [phi]x`` (math.md §1). Shape (3, 3)."""
    phi = np.asarray(phi, dtype=np.float64)
    a, b, _, _, _ = coefficients(float(np.linalg.norm(phi)))
    s = skew(phi)
    return np.eye(3) + a * s + b * (s @ s)


def jl_inv(phi) -> np.ndarray:
    """Inverse left Jacobian ``J_l⁻¹(phi) = I − ½ S + gamma S²`` (math.md §1; singular at 2π)."""
    phi = np.asarray(phi, dtype=np.float64)
    _, _, gamma, _, _ = coefficients(float(np.linalg.norm(phi)))
    s = skew(phi)
    return np.eye(3) - 0.5 * s + gamma * (s @ s)


def omega_from(phi, phi_dot) -> np.ndarray:
    """World-frame angular velocity ``omega = J_l(phi) phi_dot`` of ``Exp(phi)`` (math.md §1)."""
    return jl(phi) @ np.asarray(phi_dot, dtype=np.float64)


def omega_dot_from(phi, phi_dot, phi_ddot) -> np.ndarray:
    """World-frame angular acceleration (math.md §1).

    ``omega_dot = J_l(phi) phi_ddot + c1 c (phi × phi_dot) + c2 c phi × (phi × phi_dot)
    + b phi_dot × (phi × phi_dot)`` with ``c = phiᵀ phi_dot``.

    Parameters
    ----------
    phi, phi_dot, phi_ddot : array_like, shape (3,)
        Rotation vector and its first two time derivatives.
    """
    phi = np.asarray(phi, dtype=np.float64)
    phi_dot = np.asarray(phi_dot, dtype=np.float64)
    phi_ddot = np.asarray(phi_ddot, dtype=np.float64)
    _, b, _, c1, c2 = coefficients(float(np.linalg.norm(phi)))
    c = float(phi @ phi_dot)
    pxd = np.cross(phi, phi_dot)
    return (
        jl(phi) @ phi_ddot + c1 * c * pxd + c2 * c * np.cross(phi, pxd) + b * np.cross(phi_dot, pxd)
    )


def demo_error_branch(q_cont) -> np.ndarray:
    """Demo errors ``e_k = 2 log(Q_g,d ⊗ Q̄_k)`` on the branch that is continuous and 0 at the end.

    math.md §6 with the ARCHITECTURE.md choice: built backwards from ``e_last = 0``; with the
    principal ``r = 2 log(Q_g,d ⊗ Q̄_k) = θ u``, ``e_k = (θ + 2πm) u``,
    ``m = floor((u·e_{k+1} − θ)/(2π) + 0.5)`` (the lift nearest the later sample).

    Parameters
    ----------
    q_cont : array_like, shape (T, 4)
        Unit, sign-continuous quaternions; ``Q_g,d`` is the last one.

    Returns
    -------
    numpy.ndarray, shape (T, 3)
    """
    q_cont = np.asarray(q_cont, dtype=np.float64)
    n = q_cont.shape[0]
    q_gd = q_cont[-1]
    e = np.zeros((n, 3))
    # e_last = 2 log(Q_g,d ⊗ Q̄_g,d) = 0 exactly.
    for k in range(n - 2, -1, -1):
        r = 2.0 * quat_log(quat_mul(q_gd, quat_conj(q_cont[k])))
        theta = float(np.linalg.norm(r))
        if theta > 0.0:
            u = r / theta
            m = math.floor((float(u @ e[k + 1]) - theta) / (2.0 * math.pi) + 0.5)
            e[k] = (theta + 2.0 * math.pi * m) * u
        else:
            e[k] = r
    return e
