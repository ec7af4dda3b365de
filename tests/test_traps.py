"""Inputs that look valid but are probably not what was meant get a word: a warning or an
accepted conversion, never a silently wrong result."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from helpers import BACKENDS, Q0, QG, Q, T, fitted

import dmpkit


class FakeRotation:
    """Duck-typed like ``scipy.spatial.transform.Rotation``: ``as_quat()`` is scalar last."""

    def __init__(self, q_wxyz):
        self.q = np.asarray(q_wxyz, float)

    def as_quat(self):
        return np.concatenate([self.q[..., 1:], self.q[..., :1]], axis=-1)

    def as_matrix(self):  # only its presence matters here
        return np.eye(3)


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_quaternion_far_from_unit_norm_is_warned_about_and_normalised(backend):
    m = fitted("orientation", backend)
    ref = m.rollout(Q0, QG, dt=0.01).quat
    with pytest.warns(dmpkit.DMPWarning, match=r"q_goal: quaternion norm 2 .*not 1"):
        got = m.rollout(Q0, 2.0 * QG, dt=0.01).quat
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12)
    with pytest.warns(dmpkit.DMPWarning, match=r"q: quaternion norm .* \(row 0\)"):
        dmpkit.OrientationDMP(n_kernels=10, backend=backend).fit(T, np.vstack([Q[:1] * 1.1, Q[1:]]))
    # round-off of a unit quaternion stays silent
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        m.rollout(Q0, QG * (1 + 1e-7), dt=0.01)


@pytest.mark.parametrize("backend", BACKENDS)
def test_rotation_objects_are_read_in_their_scalar_last_order(backend):
    m = fitted("orientation", backend)
    ref = m.rollout(Q0, QG, dt=0.01)
    got = m.rollout(FakeRotation(Q0), FakeRotation(QG), dt=0.01)
    np.testing.assert_array_equal(got.quat, ref.quat)
    fit_ref = dmpkit.OrientationDMP(n_kernels=10, backend=backend).fit(T, Q)
    fit_rot = dmpkit.OrientationDMP(n_kernels=10, backend=backend).fit(T, FakeRotation(Q))
    np.testing.assert_array_equal(fit_rot.weights, fit_ref.weights)


def test_scipy_rotations_when_installed():
    transform = pytest.importorskip("scipy.spatial.transform")
    r = transform.Rotation.from_rotvec([0.0, 0.0, np.pi / 2])
    q = dmpkit.quaternion.to_scalar_first(r.as_quat())
    m = fitted("orientation", "rust")
    a = m.rollout(Q0, r, dt=0.01).quat
    b = m.rollout(Q0, q, dt=0.01).quat
    np.testing.assert_array_equal(a, b)
    np.testing.assert_allclose(abs(a[-1] @ q), 1.0, atol=1e-3)


@pytest.mark.parametrize("backend", BACKENDS)
def test_time_stamps_in_milliseconds_are_warned_about(backend):
    y = np.stack([T, T**2, np.sin(T)], axis=1)
    with pytest.warns(dmpkit.DMPWarning, match=r"t: the time stamps look like milliseconds"):
        dmpkit.PositionDMP(n_kernels=10, backend=backend).fit(T * 1000 * 60, y)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        dmpkit.PositionDMP(n_kernels=10, backend=backend).fit(T, y)  # seconds: silent


def test_a_rollout_of_more_than_a_million_samples_is_warned_about():
    m = fitted("position", "rust")
    with pytest.warns(dmpkit.DMPWarning, match=r"1000001 samples.*milliseconds"):
        m.rollout(m.demo_start, m.demo_goal, dt=1e-3, duration=1000.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        m.rollout(m.demo_start, m.demo_goal, dt=1e-3, duration=10.0)


@pytest.mark.parametrize("backend", BACKENDS)
def test_the_estimated_demo_plane_normal_is_exposed(backend):
    t = np.linspace(0.0, 1.0, 201)
    ccw = np.stack([np.cos(np.pi * t), np.sin(np.pi * t), 0 * t], axis=1)  # about +z
    cw = ccw * [1.0, -1.0, 1.0]  # the same arc, clockwise about +z
    up = dmpkit.PositionDMP(n_kernels=10, backend=backend).fit(t, ccw).demo_plane_normal
    down = dmpkit.PositionDMP(n_kernels=10, backend=backend).fit(t, cw).demo_plane_normal
    np.testing.assert_allclose(up, [0, 0, 1], atol=1e-12)
    np.testing.assert_allclose(down, [0, 0, -1], atol=1e-12)  # signed by the turning sense
    assert dmpkit.DMP(n_kernels=10, backend=backend).fit(t, ccw[:, :2]).demo_plane_normal is None
    m = fitted("cartesian", backend)
    np.testing.assert_array_equal(
        m.demo_plane_normal, fitted("position", backend).demo_plane_normal
    )
    pos, quat = m.demo_start
    assert pos.shape == (3,) and quat.shape == (4,)


@pytest.mark.parametrize("backend", BACKENDS)
def test_the_step_size_hint_suggests_rk4_only_when_euler_is_in_use(backend):
    m = fitted("position", backend)
    start, goal = np.zeros(3), np.full(3, 0.1)
    with pytest.raises(dmpkit.DMPError, match=r"dt = 1\.0 s is too large") as euler:
        m.rollout(start, goal, dt=1.0)
    assert "(or integrator='rk4' or a larger tau)" in str(euler.value)
    with pytest.raises(dmpkit.DMPError, match=r"dt = 1\.0 s is too large") as rk4:
        m.rollout(start, goal, dt=1.0, integrator="rk4")
    assert str(rk4.value).endswith("(or a larger tau)"), str(rk4.value)
