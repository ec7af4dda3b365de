"""SO(3) helpers of the NumPy reference (math.md §1 and the math.md §6 demo branch)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dmpkit._constants import SERIES_ANGLE
from dmpkit.reference import (
    coefficients,
    demo_error_branch,
    jl,
    jl_inv,
    make_sign_continuous,
    omega_dot_from,
    omega_from,
    quat_conj,
    quat_exp,
    quat_log,
    quat_mul,
)

# log/exp closed forms are accurate to a few ulps of the angle, whatever its size.
ROUND_TRIP_RTOL = 1e-12
# Central differences with step H_FD: truncation ~H_FD² (1e-12) plus round-off eps/H_FD (1e-10).
H_FD = 1e-6
FD_TOL = 1e-7
# Series (through θ⁴) and closed forms differ at SERIES_ANGLE by the series' truncation
# (~θ⁶/9! ≈ 3e-12) and the closed forms' cancellation error (≲ 1e-10 relative for c2).
SERIES_JUMP_RTOL = 1e-9
# Where both expressions are usable (0.02 <= θ < 0.1) the closed forms lose up to
# eps/θ⁴ ≈ 4e-8 relative to cancellation.
OVERLAP_RTOL = 1e-6
# J_l⁻¹ J_l = I in floating point, away from the singularity at 2π.
INVERSE_TOL = 1e-11

RNG = np.random.default_rng(20200831)


def _unit(v):
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


def _rotvec_of(q):
    """2 log(q): the rotation vector."""
    return 2.0 * quat_log(q)


def test_hamilton_product_basics():
    i = np.array([0.0, 1.0, 0.0, 0.0])
    j = np.array([0.0, 0.0, 1.0, 0.0])
    k = np.array([0.0, 0.0, 0.0, 1.0])
    assert np.array_equal(quat_mul(i, j), k)  # ij = k (Hamilton)
    assert np.array_equal(quat_mul(j, i), -k)
    q = _unit(RNG.normal(size=4))
    assert np.allclose(quat_mul(q, quat_conj(q)), [1.0, 0.0, 0.0, 0.0], atol=1e-15)


def test_exp_log_at_zero():
    assert np.array_equal(quat_exp(np.zeros(3)), [1.0, 0.0, 0.0, 0.0])
    assert np.array_equal(quat_log(np.array([1.0, 0.0, 0.0, 0.0])), np.zeros(3))


@pytest.mark.parametrize(
    "angle",
    [1e-12, 1e-9, 1e-4, 0.5, math.pi / 2 - 1e-7, math.pi / 2, math.pi / 2 + 1e-7, 2.0,
     math.pi - 1e-6, math.pi - 1e-9],
)  # fmt: skip
def test_log_exp_round_trip(angle):
    """log(exp(r)) = r for ||r|| < π (rotation angles 2||r|| up to just below 2π)."""
    for _ in range(5):
        r = angle * _unit(RNG.normal(size=3))
        back = quat_log(quat_exp(r))
        assert np.linalg.norm(back - r) <= ROUND_TRIP_RTOL * angle


@pytest.mark.parametrize("rotation_angle", [1e-9, 1e-3, 1.0, math.pi - 1e-7, math.pi,
                                            math.pi + 1e-7, 2 * math.pi - 1e-6])  # fmt: skip
def test_exp_log_round_trip_quaternion(rotation_angle):
    """exp(log(q)) = q, including η < 0 (rotation angles above π, up to nearly 2π)."""
    for _ in range(5):
        axis = _unit(RNG.normal(size=3))
        q = np.concatenate([[math.cos(rotation_angle / 2)], math.sin(rotation_angle / 2) * axis])
        r = _rotvec_of(q)
        assert abs(np.linalg.norm(r) - rotation_angle) <= ROUND_TRIP_RTOL * rotation_angle
        assert np.allclose(quat_exp(0.5 * r), q, rtol=0, atol=1e-15)


def _poly_curve(theta0):
    """φ(t) = a + b t + c t² with ||a|| = θ0, and its exact derivatives."""
    a = theta0 * _unit([0.3, -0.5, 0.8])
    b = np.array([0.4, 0.7, -0.2])
    c = np.array([-0.3, 0.2, 0.5])

    def phi(t):
        return a + b * t + c * t * t

    def phi_dot(t):
        return b + 2.0 * c * t

    return phi, phi_dot, 2.0 * c


THETAS = [0.0, 1e-5, 1e-3, 0.05, SERIES_ANGLE - 1e-3, SERIES_ANGLE + 1e-3, 0.5, 2.0, 3.0,
          math.pi + 0.3, 5.0]  # fmt: skip


@pytest.mark.parametrize("theta0", THETAS)
def test_jl_matches_finite_difference_of_exp(theta0):
    """ω = J_l(φ) φ̇ equals 2 vec(Q̇ ⊗ Q̄) for Q = exp(φ/2) (math.md §1)."""
    phi, phi_dot, _ = _poly_curve(theta0)
    q_plus = quat_exp(0.5 * phi(H_FD))
    q_minus = quat_exp(0.5 * phi(-H_FD))
    q_dot = (q_plus - q_minus) / (2 * H_FD)
    omega_fd = 2.0 * quat_mul(q_dot, quat_conj(quat_exp(0.5 * phi(0.0))))
    assert abs(omega_fd[0]) < FD_TOL  # Q̇ ⊗ Q̄ is pure for unit Q
    omega = omega_from(phi(0.0), phi_dot(0.0))
    assert np.allclose(omega, omega_fd[1:], rtol=0, atol=FD_TOL)
    assert np.allclose(omega, jl(phi(0.0)) @ phi_dot(0.0), rtol=0, atol=1e-15)


@pytest.mark.parametrize("theta0", THETAS)
def test_omega_dot_matches_finite_difference_of_omega(theta0):
    """ω̇ of math.md §1 equals the time derivative of ω = J_l(φ) φ̇ along a smooth φ(t)."""
    phi, phi_dot, phi_ddot = _poly_curve(theta0)
    h = 1e-5  # ω is evaluated in closed form: a slightly larger step keeps round-off small
    w_plus = omega_from(phi(h), phi_dot(h))
    w_minus = omega_from(phi(-h), phi_dot(-h))
    fd = (w_plus - w_minus) / (2 * h)
    analytic = omega_dot_from(phi(0.0), phi_dot(0.0), phi_ddot)
    assert np.allclose(analytic, fd, rtol=0, atol=FD_TOL)


def test_coefficients_continuous_at_series_angle():
    below = np.array(coefficients(np.nextafter(SERIES_ANGLE, 0.0)))
    at = np.array(coefficients(SERIES_ANGLE))
    assert np.all(np.abs(below - at) <= SERIES_JUMP_RTOL * np.abs(at))


@pytest.mark.parametrize("theta", [0.02, 0.05, 0.08, np.nextafter(SERIES_ANGLE, 0.0)])
def test_series_agree_with_closed_forms(theta):
    """Independent restatement of the math.md §1 closed forms vs the series used below 0.1."""
    s, c = math.sin(theta), math.cos(theta)
    closed = np.array(
        [
            0.5 * (math.sin(theta / 2) / (theta / 2)) ** 2,
            (theta - s) / theta**3,
            1 / theta**2 - (1 + c) / (2 * theta * s),
            (theta * s - 2 * (1 - c)) / theta**4,
            (3 * s - 2 * theta - theta * c) / theta**5,
        ]
    )
    assert np.allclose(coefficients(theta), closed, rtol=OVERLAP_RTOL, atol=0)


def test_coefficient_limits_at_zero():
    assert coefficients(0.0) == (0.5, 1 / 6, 1 / 12, -1 / 12, -1 / 60)


@pytest.mark.parametrize("theta", [0.0, 1e-8, 0.05, 0.1, 1.0, 3.0, math.pi, 4.0, 6.0])
def test_jl_inverse(theta):
    phi = theta * _unit([1.0, 2.0, -0.5])
    assert np.allclose(jl_inv(phi) @ jl(phi), np.eye(3), rtol=0, atol=INVERSE_TOL)


def test_make_sign_continuous():
    angles = np.linspace(0.0, 5.0, 60)
    axis = _unit([0.2, 0.9, -0.4])
    q = np.array([np.concatenate([[math.cos(a / 2)], math.sin(a / 2) * axis]) for a in angles])
    flips = RNG.choice([-1.0, 1.0], size=len(q))
    flips[0] = 1.0
    qc = make_sign_continuous(q * flips[:, None])
    assert np.allclose(qc, q, atol=0)  # the original smooth sequence is recovered exactly
    assert np.all(np.sum(qc[1:] * qc[:-1], axis=1) >= 0)


@pytest.mark.parametrize(
    "total", [0.5, math.pi - 0.1, math.pi + 0.1, 1.5 * math.pi, 1.9 * math.pi, 2.5 * math.pi,
              3.7 * math.pi]
)  # fmt: skip
def test_demo_error_branch_unwraps_long_turns(total):
    """A single-axis demo turning `total` rad gives e_k = (total − θ_k) u (math.md §6 branch).

    Up to 2π the principal 2 log already has the right norm (above π when η < 0); beyond 2π
    only the unwrapping by 2π along the axis recovers it.
    """
    axis = _unit([0.3, -0.2, 0.9])
    base = _unit([0.9, 0.1, -0.3, 0.2])
    theta = total * np.linspace(0.0, 1.0, 120) ** 2
    q = np.array([quat_mul(quat_exp(0.5 * a * axis), base) for a in theta])
    e = demo_error_branch(make_sign_continuous(q))
    expected = (total - theta)[:, None] * axis
    assert np.array_equal(e[-1], np.zeros(3))
    assert np.allclose(e, expected, rtol=0, atol=1e-12)
    assert np.all(np.linalg.norm(np.diff(e, axis=0), axis=1) < 0.2)  # continuous


def test_demo_error_branch_principal_is_kept_when_short():
    """A demo within half a turn keeps the principal rotation vectors."""
    phis = np.array([[0.3 * s, -0.2 * s, 0.5 * s * s] for s in np.linspace(0, 1, 40)])
    q = np.array([quat_exp(0.5 * p) for p in phis])
    qc = make_sign_continuous(q)
    e = demo_error_branch(qc)
    for k in range(len(q)):
        principal = 2 * quat_log(quat_mul(qc[-1], quat_conj(qc[k])))
        assert np.allclose(e[k], principal, rtol=0, atol=1e-15)
