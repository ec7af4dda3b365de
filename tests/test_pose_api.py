"""CartesianDMP level with the other models (batches), (T, 7) pose helpers, rotation objects
taken as matrices, the warning when Planar estimates the demonstration's normal, and the
general trajectory figure."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from helpers import BACKENDS, Q0, QG, Y0, G, T, Y, fitted, qexp

import dmpkit

FIELDS = ("pos", "vel", "acc", "quat", "omega", "omega_dot", "error")


def _batch_inputs(b: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    starts = Y0 + rng.normal(0.0, 0.05, (b, 3))
    goals = G + rng.normal(0.0, 0.05, (b, 3))
    q_goals = np.array([qexp(r) for r in rng.normal(0.0, 0.2, (b, 3))])
    return starts, goals, q_goals


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("integrator", ["euler", "rk4"])
def test_cartesian_batch_items_are_the_single_rollouts_bit_for_bit(backend, integrator):
    m = fitted("cartesian", backend)
    starts, goals, q_goals = _batch_inputs(3)
    rot = (dmpkit.Workbench(), "free")
    batch = m.rollout_batch(
        starts, goals, Q0, q_goals, dt=0.01, integrator=integrator, rotation=rot
    )
    assert batch.pos.shape == (3, len(batch), 3) and batch.quat.shape == (3, len(batch), 4)
    for b in range(3):
        one = m.rollout(
            starts[b], goals[b], Q0, q_goals[b], 0.01, integrator=integrator, rotation=rot
        )
        for f in FIELDS:
            np.testing.assert_array_equal(getattr(batch, f)[b], getattr(one, f), err_msg=f)
        np.testing.assert_array_equal(batch.phase, one.phase)
        np.testing.assert_array_equal(batch.t, one.t)


@pytest.mark.parametrize("backend", BACKENDS)
def test_cartesian_weight_batch_is_with_weights_rollouts(backend):
    m = fitted("cartesian", backend)
    rng = np.random.default_rng(1)
    wp = m.weights + rng.normal(0.0, 5.0, (2,) + m.weights.shape)
    wo = m.orientation_weights + rng.normal(0.0, 5.0, (2,) + m.orientation_weights.shape)
    batch = m.rollout_batch(Y0, G, Q0, QG, dt=0.01, weights=wp, orientation_weights=wo)
    for b in range(2):
        one = m.with_weights(wp[b], wo[b]).rollout(Y0, G, Q0, QG, 0.01)
        for f in FIELDS:
            np.testing.assert_array_equal(getattr(batch, f)[b], getattr(one, f), err_msg=f)
    # orientation weights alone fix the batch size; the position keeps its own weights
    only = m.rollout_batch(Y0, G, Q0, QG, dt=0.01, orientation_weights=wo)
    np.testing.assert_array_equal(only.pos[1], m.rollout(Y0, G, Q0, QG, 0.01).pos)
    np.testing.assert_array_equal(only.quat[1], batch.quat[1])


@pytest.mark.parametrize("backend", BACKENDS)
def test_cartesian_batch_refuses_disagreeing_sizes_with_the_reason(backend):
    m = fitted("cartesian", backend)
    starts, goals, q_goals = _batch_inputs(4)
    with pytest.raises(dmpkit.DMPError, match=r"q_goals: 2 rows for a batch of 4 items \(starts"):
        m.rollout_batch(starts, goals, Q0, q_goals[:2], dt=0.01)
    with pytest.raises(dmpkit.DMPError, match=r"a batch needs \(B, \.\.\.\) arrays"):
        m.rollout_batch(Y0, G, Q0, QG, dt=0.01)
    w = np.zeros((2,) + m.weights.shape)
    with pytest.raises(dmpkit.DMPError, match=r"orientation_weights: 3 weight sets for 2"):
        m.rollout_batch(Y0, G, Q0, QG, weights=w, orientation_weights=np.zeros((3,) + w.shape[1:]))
    # a quaternion batch alone sets B for the shared position start and goal
    out = m.rollout_batch(Y0, G, Q0, q_goals, dt=0.01)
    assert out.pos.shape[0] == 4
    np.testing.assert_array_equal(out.pos[0], out.pos[3])


@pytest.mark.parametrize("backend", BACKENDS)
def test_pqs_poses_round_trip(backend):
    pqs = np.concatenate([Y, fitted("cartesian", backend).rollout(Y0, G, Q0, QG, 0.004).quat], 1)
    pqs = pqs[: len(T)]
    a = dmpkit.CartesianDMP(n_kernels=20, backend=backend).fit(T, pqs[:, :3], pqs[:, 3:])
    b = dmpkit.CartesianDMP(n_kernels=20, backend=backend).fit_pqs(T, pqs)
    ra, rb = a.rollout(Y0, G, Q0, QG, 0.01), b.rollout(Y0, G, Q0, QG, 0.01)
    np.testing.assert_array_equal(ra.as_pqs(), rb.as_pqs())
    np.testing.assert_array_equal(ra.as_pqs()[:, :3], ra.pos)
    np.testing.assert_array_equal(ra.as_pqs()[:, 3:], ra.quat)  # scalar first, as pytransform3d
    starts, goals, q_goals = _batch_inputs(2)
    assert b.rollout_batch(starts, goals, Q0, q_goals, 0.01).as_pqs().shape == (2, len(ra), 7)
    with pytest.raises(dmpkit.DMPError, match=r"pqs: expected shape \(T, 7\)"):
        b.fit_pqs(T, Y)


class _Rotation:
    """Duck-typed like ``scipy.spatial.transform.Rotation`` (a single rotation)."""

    def __init__(self, matrix):
        self.m = np.asarray(matrix, float)

    def as_matrix(self):
        return self.m

    def as_quat(self):  # presence marks the type; unused for a rotation= argument
        raise AssertionError("a rotation= argument is read as a matrix")


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_rotation_object_is_taken_as_its_matrix(backend):
    m = fitted("position", backend)
    r = dmpkit.scaling_rotation(Y[-1] - Y[0], G + [0, 0, 0.2] - Y0, "free")
    want = m.rollout(Y0, G + [0, 0, 0.2], 0.01, rotation=r)
    got = m.rollout(Y0, G + [0, 0, 0.2], 0.01, rotation=_Rotation(r))
    np.testing.assert_array_equal(got.pos, want.pos)
    np.testing.assert_array_equal(
        dmpkit.scaling_rotation([1, 0, 0], [0, 1, 0], _Rotation(np.eye(3)[[1, 0, 2]] * [1, -1, 1])),
        dmpkit.scaling_rotation([1, 0, 0], [0, 1, 0], np.eye(3)[[1, 0, 2]] * [1, -1, 1]),
    )
    with pytest.raises(dmpkit.DMPError, match="rotation"):
        m.rollout(Y0, G, 0.01, rotation=_Rotation(2.0 * np.eye(3)))  # not a rotation: refused


def test_scipy_rotation_objects_work_where_installed():
    rot = pytest.importorskip("scipy.spatial.transform").Rotation
    m = fitted("cartesian", "rust")
    r = rot.from_rotvec([0.0, 0.0, 0.3])
    q = np.concatenate([r.as_quat()[3:], r.as_quat()[:3]])  # scalar first
    want = m.rollout(Y0, G, q, QG, 0.01)
    got = m.rollout(Y0, G, r, QG, 0.01)
    np.testing.assert_array_equal(got.quat, want.quat)
    stack = rot.from_rotvec([[0.0, 0.0, 0.3], [0.1, 0.0, 0.0]])
    assert m.rollout_batch(Y0, G, Q0, stack, 0.01).quat.shape[0] == 2
    n = dmpkit.scaling_rotation([1, 0, 0], [0, 1, 0], rot.from_rotvec([0, 0, np.pi / 2]))
    np.testing.assert_allclose(n @ [1, 0, 0], [0, 1, 0], atol=1e-15)


@pytest.mark.parametrize("backend", BACKENDS)
def test_planar_warns_when_it_estimates_the_demonstration_normal(backend):
    m = fitted("position", backend)
    normal = m.demo_plane_normal
    with pytest.warns(dmpkit.DMPWarning, match=r"Planar without demo_normal .*estimated"):
        m.rollout(Y0, G, 0.01, rotation=dmpkit.Planar([0.0, 1.0, 0.0]))
    with pytest.warns(dmpkit.DMPWarning, match=r"rotation\[0\]: Planar without demo_normal"):
        fitted("cartesian", backend).start(
            Y0, G, Q0, QG, rotation=(dmpkit.Planar([0, 1, 0]), "free")
        )
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        # given explicitly, or a formulation that ignores R_g: nothing to say
        m.rollout(Y0, G, 0.01, rotation=dmpkit.Planar([0.0, 1.0, 0.0], normal))
        m.rollout_batch(Y0, G[None], 0.01, rotation=dmpkit.Planar([0.0, 1.0, 0.0], normal))
        fitted("position", backend, formulation="bio").rollout(
            Y0, G, 0.01, rotation=dmpkit.Planar([0.0, 1.0, 0.0])
        )


plotting = pytest.importorskip("dmpkit.plotting")


@pytest.mark.skipif(not plotting.available(), reason="matplotlib not installed")
@pytest.mark.parametrize("dims", [2, 3, 7])
def test_plot_trajectory_draws_any_dimension_and_batches(tmp_path, dims):
    y = np.concatenate([Y, Y, Y], axis=1)[:, :dims]
    m = dmpkit.DMP(n_kernels=15).fit(T, y)
    one = m.rollout(y[0], y[-1] + 0.1, 0.01)
    path = tmp_path / "one.png"
    fig = plotting.plot_trajectory(one, demo=(T, y), path=path, title="one")
    assert path.stat().st_size > 1000 and fig.axes
    starts = y[0] + np.zeros((3, dims))
    batch = m.rollout_batch(starts, y[-1], 0.01)
    fig = plotting.plot_trajectory(batch)
    assert len(fig.axes[1].lines) == 3  # one speed line per item
    with pytest.raises(dmpkit.DMPError, match="demo: 1 coordinates"):
        plotting.plot_trajectory(one, demo=(T, y[:, :1]))
    with pytest.raises(dmpkit.DMPError, match=r"traj: expected a trajectory"):
        plotting.plot_trajectory(np.zeros((3, 3)))
