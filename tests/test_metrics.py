"""dmpkit.metrics: each metric on inputs whose answer is known in closed form, and cross-checked
against what the DMPs themselves report (orientation error, initial error, R_g)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import dmpkit
from dmpkit import metrics
from dmpkit.reference.so3 import quat_conj, quat_exp, quat_mul, rodrigues

# Closed-form quantities (similarity transforms, plane distances, rotations) computed in float64:
# round-off only (observed ~1e-15).
ROUND_OFF = 1e-12
# Angular velocity by numpy.gradient of quaternions sampled at 500 Hz: second-order differences
# have truncation error ~(h w)^2/6 relative (h = 2 ms, w = 1.3 rad/s: ~1e-6), larger at the two
# one-sided ends; observed 3e-6.
FD_OMEGA_TOL = 1e-5


def _rot(axis, angle):
    a = np.asarray(axis, float)
    return rodrigues(a / np.linalg.norm(a), angle)


def _curve(n=400):
    """A non-planar 3-D curve (a helix turn): no proper similarity maps it onto its mirror."""
    s = np.linspace(0.0, 1.0, n)
    return np.stack([np.cos(6 * s), np.sin(6 * s), 1.5 * s], axis=1)


# -- shape_distortion ------------------------------------------------------------------------


def test_shape_distortion_is_zero_for_a_similarity_transform():
    a = _curve()
    b = 2.7 * a @ _rot([1, -2, 0.5], 2.1).T + np.array([0.3, -1.0, 4.0])
    assert metrics.shape_distortion(a, b) <= ROUND_OFF


def test_shape_distortion_is_invariant_to_moving_the_execution():
    # global executions are similarity transforms of the reproduction (math.md §8): same value.
    a = _curve()
    b = a + 0.05 * np.sin(7 * a)
    c = 0.4 * b @ _rot([0, 1, 1], -0.7).T + 3.0
    assert metrics.shape_distortion(a, c) == pytest.approx(
        metrics.shape_distortion(a, b), rel=ROUND_OFF
    )


def test_shape_distortion_sees_per_axis_scaling_and_mirrors():
    a = _curve()
    # Like the original DMP's S_g = diag(1.16, 0.24, 2.95) on the free-space scenario.
    assert metrics.shape_distortion(a, a * np.array([1.16, 0.24, 2.95])) > 0.1
    # A mirror image of a non-planar curve is not a proper similarity.
    assert metrics.shape_distortion(a, a * np.array([-1.0, 1.0, 1.0])) > 0.1


def test_shape_distortion_cannot_see_the_mirror_of_a_planar_curve():
    # Documented limitation: a planar curve mirrored equals the curve turned over.
    a = _curve() * np.array([1.0, 1.0, 0.0])
    assert metrics.shape_distortion(a, a * np.array([-1.0, 1.0, 1.0])) <= ROUND_OFF


def test_shape_distortion_needs_corresponding_samples():
    with pytest.raises(dmpkit.DMPError, match="rows"):
        metrics.shape_distortion(_curve(10), _curve(11))


# -- planes ----------------------------------------------------------------------------------


def test_plane_deviation_and_workbench_penetration():
    p = np.array([[0.0, 0.0, 0.3], [1.0, 2.0, -0.02], [0.0, 1.0, 0.1], [5.0, 0.0, -0.05]])
    # Plane z = 0.1, normal given unnormalised and with either sign.
    assert metrics.plane_deviation(p, [0, 0, 0.1], [0, 0, 3.0]) == pytest.approx(0.2)
    assert metrics.plane_deviation(p, [7, 7, 0.1], [0, 0, -1.0]) == pytest.approx(0.2)
    assert metrics.workbench_penetration(p, [0, 0, 0], [0, 0, 2.0]) == pytest.approx(0.05)
    assert metrics.workbench_penetration(p, [0, 0, -0.1], [0, 0, 1.0]) == 0.0
    # A tilted plane: distance along the unit normal.
    n = np.array([1.0, 1.0, 0.0])
    assert metrics.plane_deviation(p[:1], [0, 0, 0], n) == 0.0
    assert metrics.plane_deviation(p[1:2], [0, 0, 0], n) == pytest.approx(3 / math.sqrt(2))
    with pytest.raises(dmpkit.DMPError, match="non-zero"):
        metrics.plane_deviation(p, [0, 0, 0], [0, 0, 0])


def test_peak_speed_ratio():
    v = np.array([[0.0, 0.0, 0.0], [0.3, 0.4, 0.0], [0.1, 0.0, 0.0]])
    assert metrics.peak_speed_ratio(v, 2.5 * v[::-1]) == pytest.approx(2.5)
    assert metrics.peak_speed_ratio(np.zeros((3, 3)), v) == math.inf


# -- orientation -----------------------------------------------------------------------------


def _spin(t, axis, rate, q0):
    """Q(t) = exp(rate t axis / 2) Q0: constant world-frame angular velocity rate * axis."""
    return np.array([quat_mul(quat_exp(0.5 * rate * tk * axis), q0) for tk in t])


def test_angular_velocity_of_a_constant_spin_ignores_sign_flips():
    t = np.arange(1001) / 500.0
    axis = np.array([2.0, -1.0, 2.0]) / 3.0
    q0 = np.array([0.5, 0.5, -0.5, 0.5])
    q = _spin(t, axis, 1.3, q0)
    q[::7] *= -1.0  # recordings may flip sign
    w = metrics.angular_velocity(t, q)
    assert np.max(np.abs(w - 1.3 * axis)) <= FD_OMEGA_TOL
    # Quaternions are normalised first, like every quaternion input of dmpkit.
    assert np.allclose(metrics.angular_velocity(t, 3.0 * q), w, rtol=0, atol=ROUND_OFF)


def test_orientation_error_curve_matches_the_dmp_state():
    # The rollout integrates e_Q as a state and reports it: recovering it from the output
    # quaternions must agree to round-off.
    t = np.linspace(0.0, 1.0, 301)
    s = 10 * t**3 - 15 * t**4 + 6 * t**5
    q_demo = _spin(s, np.array([0.0, 0.6, 0.8]), 1.5, np.array([1.0, 0.0, 0.0, 0.0]))
    dmp = dmpkit.OrientationDMP(n_kernels=20, formulation="global").fit(t, q_demo)
    q_start, q_goal = np.array([0.2, 0.9, 0.1, -0.3]), np.array([-0.6, 0.1, 0.7, 0.2])
    tr = dmp.rollout(q_start, q_goal)
    e = metrics.orientation_error_curve(tr.quat, q_goal)
    assert np.max(np.abs(e - tr.error)) <= ROUND_OFF
    e0 = metrics.initial_orientation_error(q_start, q_goal)
    assert np.max(np.abs(e0 - tr.error[0])) <= ROUND_OFF
    # The caller's quaternions need not be unit (the DMP normalises them too).
    assert np.allclose(metrics.orientation_error_curve(2 * tr.quat, 5 * q_goal), e, atol=ROUND_OFF)


@pytest.mark.parametrize("long_way", [False, True])
def test_initial_orientation_error_turns_the_requested_way(long_way):
    q0 = np.array([0.74, 0.51, -0.42, 0.13])
    qg = np.array([0.72, -0.39, 0.48, -0.31])
    q0, qg = q0 / np.linalg.norm(q0), qg / np.linalg.norm(qg)
    e = metrics.initial_orientation_error(q0, qg, long_way)
    assert (np.linalg.norm(e) > math.pi) == long_way
    turned = quat_mul(quat_exp(0.5 * e), q0)  # exp(e/2) Q0 = +-Q_g (math.md §1, 7)
    assert abs(abs(float(turned @ qg)) - 1.0) <= ROUND_OFF


# -- scaling ---------------------------------------------------------------------------------


def test_global_scaling_matches_scaling_rotation():
    d, n = np.array([0.43, 0.21, 0.22]), np.array([0.5, 0.05, 0.65])
    s_g, r_g = metrics.global_scaling(d, n, dmpkit.Workbench((0, 0, 1)))
    assert s_g == pytest.approx(np.linalg.norm(n) / np.linalg.norm(d), rel=ROUND_OFF)
    assert np.allclose(r_g, dmpkit.scaling_rotation(d, n, dmpkit.Workbench((0, 0, 1))))
    assert np.allclose(s_g * r_g @ d, n, atol=ROUND_OFF)


@pytest.mark.parametrize("angle", [0.0, 1e-7, 0.3, 2.0, math.pi - 1e-6, math.pi])
def test_axis_angle_inverts_rodrigues(angle):
    axis = np.array([-0.36, -0.58, -0.73])
    axis /= np.linalg.norm(axis)
    k, a = metrics.axis_angle(_rot(axis, angle))
    assert a == pytest.approx(angle, abs=1e-9)
    if 1e-6 < angle < 3.0:  # at a half turn the axis' sign is arbitrary
        assert np.allclose(k, axis, atol=1e-6)
    assert np.allclose(_rot(k, a), _rot(axis, angle), atol=1e-9)


def test_original_scaling_is_per_axis():
    s = metrics.original_scaling([0.43, 0.21, 0.22], [0.5, 0.05, 0.65])
    assert np.allclose(s, [0.5 / 0.43, 0.05 / 0.21, 0.65 / 0.22])
    assert math.isinf(metrics.original_scaling([0.1, 0.01, 0.0], [0.15, 0.0, 0.1])[2])


def test_quaternion_helpers_agree_with_the_reference():
    # orientation_error uses the same Hamilton product and conjugate as dmpkit.reference.
    q = np.array([[0.5, 0.5, 0.5, 0.5]])
    g = np.array([0.0, 1.0, 0.0, 0.0])
    want = quat_mul(g, quat_conj(q[0]))
    r = metrics.orientation_error_curve(q, g)[0]
    assert np.allclose(quat_exp(0.5 * r), want if want[0] >= 0 else -want, atol=ROUND_OFF)
