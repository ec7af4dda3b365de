"""Rollouts with other kernel weights (policy search): ``rollout_batch(..., weights=W)`` and
``with_weights``. Each batch item equals the rollout of a ``with_weights`` copy, the two backends
agree, the model's own weights reproduce the model, and bad weight sets are refused clearly."""

from __future__ import annotations

import pickle

import numpy as np
import pytest
from helpers import BACKENDS, N_KERNELS, Q0, QG, Y0, G, T, fitted

import dmpkit

#: Rust vs NumPy reference: the same formulas evaluated in a different order (observed ~1e-13).
PARITY_RTOL = 1e-9
DT = 0.006
#: Weight perturbations of the size policy search uses: comparable to the fitted weights.
NOISE = 30.0


def assert_close(a, b, rtol: float, what: str) -> None:
    """``|a - b| <= rtol * max(|b|, 1)`` elementwise-max, shapes equal."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    assert a.shape == b.shape, f"{what}: shape {a.shape} != {b.shape}"
    scale = max(float(np.max(np.abs(b))), 1.0)
    dev = float(np.max(np.abs(a - b)))
    assert dev <= rtol * scale, f"{what}: max deviation {dev:.3e} (scale {scale:.3e})"


def weight_batch(w: np.ndarray, b: int, seed: int = 0) -> np.ndarray:
    """``b`` weight sets around ``w`` (N, D); item 0 is ``w`` itself."""
    noise = np.random.default_rng(seed).normal(0.0, NOISE, (b,) + w.shape)
    noise[0] = 0.0
    return w[None] + noise


def joint_model(backend: str, d: int, formulation: str = "global") -> dmpkit.DMP:
    s = (T / T[-1]) ** 3 * (10 - 15 * (T / T[-1]) + 6 * (T / T[-1]) ** 2)
    y = 0.1 * np.arange(d) + s[:, None] * np.linspace(0.3, 0.9, d) + 0.05 * np.sin(3 * s)[:, None]
    model = dmpkit.DMP(n_kernels=N_KERNELS, formulation=formulation, backend=backend)
    return model.fit(T, y)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("d", [1, 2, 7])
@pytest.mark.parametrize("formulation", ["original", "bio", "global"])
def test_each_item_is_the_rollout_of_a_weight_copy(backend, d, formulation):
    m = joint_model(backend, d, formulation)
    w = weight_batch(m.weights, 3)
    starts = np.linspace(0.0, 0.2, 3 * d).reshape(3, d)
    goals = 1.0 + np.linspace(0.0, 0.3, 3 * d).reshape(3, d)
    batch = m.rollout_batch(starts, goals, DT, weights=w, integrator="rk4")
    assert batch.pos.shape == (3, len(batch.t), d)
    for i in range(3):
        one = m.with_weights(w[i]).rollout(starts[i], goals[i], DT, integrator="rk4")
        np.testing.assert_array_equal(batch.pos[i], one.pos)
        np.testing.assert_array_equal(batch.vel[i], one.vel)
        np.testing.assert_array_equal(batch.acc[i], one.acc)
    # item 0 holds the model's own weights
    own = m.rollout(starts[0], goals[0], DT, integrator="rk4")
    np.testing.assert_array_equal(batch.pos[0], own.pos)
    # other weights change the motion
    assert np.max(np.abs(batch.pos[1] - batch.pos[0])) > 1e-3


@pytest.mark.parametrize("d", [1, 3, 7])
@pytest.mark.parametrize("formulation", ["original", "bio", "global"])
@pytest.mark.parametrize("integrator", ["euler", "rk4"])
def test_weight_batches_agree_between_backends(d, formulation, integrator):
    rust, ref = (joint_model(b, d, formulation) for b in BACKENDS)
    w = weight_batch(rust.weights, 3, seed=d)
    start, goals = np.zeros(d), 0.8 + 0.1 * np.arange(3 * d).reshape(3, d)
    a = rust.rollout_batch(start, goals, DT, weights=w, integrator=integrator)
    b = ref.rollout_batch(start, goals, DT, weights=w, integrator=integrator)
    for name in ("pos", "vel", "acc"):
        assert_close(getattr(a, name), getattr(b, name), PARITY_RTOL, name)
    c = rust.with_weights(w[2]).rollout(start, goals[2], DT, integrator=integrator)
    e = ref.with_weights(w[2]).rollout(start, goals[2], DT, integrator=integrator)
    assert_close(c.pos, e.pos, PARITY_RTOL, "with_weights pos")


@pytest.mark.parametrize("backend", BACKENDS)
def test_position_and_orientation_batches(backend):
    p = fitted("position", backend)
    w = weight_batch(p.weights, 4)
    batch = p.rollout_batch(Y0, G, DT, weights=w, rotation=dmpkit.Workbench((0, 0, 1)))
    assert batch.pos.shape[0] == 4
    one = p.with_weights(w[3]).rollout(Y0, G, DT, rotation=dmpkit.Workbench((0, 0, 1)))
    np.testing.assert_array_equal(batch.pos[3], one.pos)

    o = fitted("orientation", backend)
    wo = weight_batch(o.weights, 3, seed=1) * 0.2 + o.weights * 0.8
    ob = o.rollout_batch(Q0, np.tile(QG, (3, 1)), DT, weights=wo, integrator="rk4")
    assert ob.quat.shape == (3, len(ob.t), 4)
    for i in range(3):
        single = o.with_weights(wo[i]).rollout(Q0, QG, DT, integrator="rk4")
        np.testing.assert_array_equal(ob.quat[i], single.quat)
        np.testing.assert_array_equal(ob.omega[i], single.omega)


def test_orientation_batches_agree_between_backends():
    rust, ref = (fitted("orientation", b) for b in BACKENDS)
    w = rust.weights[None] * np.array([1.0, 0.7, 1.3])[:, None, None]
    a = rust.rollout_batch(Q0, QG, DT, weights=w)
    b = ref.rollout_batch(Q0, QG, DT, weights=w)
    for name in ("quat", "omega", "omega_dot", "error"):
        assert_close(getattr(a, name), getattr(b, name), PARITY_RTOL, name)


@pytest.mark.parametrize("backend", BACKENDS)
def test_with_weights_is_a_copy(backend):
    m = joint_model(backend, 2)
    m.label = "mine"
    own = m.weights.copy()
    other = m.with_weights(2 * own)
    assert type(other) is type(m) and other.label == "mine" and other.backend == backend
    np.testing.assert_array_equal(other.weights, 2 * own)
    np.testing.assert_array_equal(m.weights, own)  # the original is unchanged
    np.testing.assert_array_equal(other.centers, m.centers)
    assert other.tau_demo == m.tau_demo and other.n_dims == 2
    # the copy saves, loads and pickles with its own weights
    back = dmpkit.loads(other.to_json(), backend=backend)
    np.testing.assert_array_equal(
        back.rollout([0, 0], [1, 1]).pos, other.rollout([0, 0], [1, 1]).pos
    )
    again = pickle.loads(pickle.dumps(other))
    np.testing.assert_array_equal(again.weights, 2 * own)
    # the model's own weights give the model's rollouts
    same = m.with_weights(own)
    np.testing.assert_array_equal(same.rollout([0, 0], [1, 1]).pos, m.rollout([0, 0], [1, 1]).pos)


@pytest.mark.parametrize("backend", BACKENDS)
def test_cartesian_with_weights_replaces_either_part(backend):
    c = fitted("cartesian", backend)
    args = (Y0, G, Q0, QG)
    base = c.rollout(*args, dt=DT)
    moved = c.with_weights(position=1.5 * c.weights)
    r = moved.rollout(*args, dt=DT)
    assert np.max(np.abs(r.pos - base.pos)) > 1e-3
    np.testing.assert_array_equal(r.quat, base.quat)
    turned = c.with_weights(orientation=0.5 * c.orientation_weights)
    r = turned.rollout(*args, dt=DT)
    np.testing.assert_array_equal(r.pos, base.pos)
    assert np.max(np.abs(r.quat - base.quat)) > 1e-4
    np.testing.assert_array_equal(c.with_weights().rollout(*args, dt=DT).pos, base.pos)


@pytest.mark.parametrize("backend", BACKENDS)
def test_starts_and_goals_broadcast_over_a_weight_batch(backend):
    m = joint_model(backend, 3)
    w = weight_batch(m.weights, 2)
    goals = np.array([[1.0, 1.0, 1.0], [0.5, 1.5, 1.0]])
    a = m.rollout_batch(np.zeros(3), goals, DT, weights=w)
    b = m.rollout_batch(np.zeros((2, 3)), goals, DT, weights=w)
    np.testing.assert_array_equal(a.pos, b.pos)
    c = m.rollout_batch(np.zeros(3), goals[0], DT, weights=w)
    np.testing.assert_array_equal(c.pos[0], a.pos[0])
    # broadcasting without weights: one goal for many starts
    d = m.rollout_batch(np.zeros((2, 3)), goals[1], DT)
    np.testing.assert_array_equal(d.pos[1], m.rollout(np.zeros(3), goals[1], DT).pos)
    # an empty weight batch is an empty batch
    e = m.rollout_batch(np.zeros(3), goals[0], DT, weights=np.zeros((0,) + m.weights.shape))
    assert e.pos.shape == (0, len(e.t), 3)


@pytest.mark.parametrize("backend", BACKENDS)
def test_bad_weights_are_refused(backend):
    m = joint_model(backend, 2)
    w = weight_batch(m.weights, 3)
    n = N_KERNELS
    cases = [
        (lambda: m.with_weights(w[0].T), rf"weights: expected shape \({n}, 2\).*got \(2, {n}\)"),
        (lambda: m.with_weights(w[0, :-1]), rf"weights: expected shape \({n}, 2\)"),
        (lambda: m.rollout_batch([0, 0], [1, 1], weights=w[0]), rf"expected shape \(B, {n}, 2\)"),
        (lambda: m.rollout_batch([0, 0], [1, 1], weights=w[:, :, :1]), r"got \(3, 20, 1\)"),
        (lambda: m.rollout_batch(np.zeros((2, 2)), [1, 1], weights=w), "3 weight sets for 2 rows"),
        (lambda: m.rollout_batch([0, 0], [1, 1]), r"starts, goals: a batch needs"),
        (lambda: m.with_weights(np.full((n, 2), np.nan)), "weights: contains NaN"),
    ]
    huge = w.copy()
    huge[1, :2, 1] = 1e308
    cases.append(
        (
            lambda: m.rollout_batch([0, 0], [1, 1], weights=huge),
            "weights: item 1: the absolute weights of coordinate 1 sum beyond",
        )
    )
    for call, pattern in cases:
        with pytest.raises(dmpkit.DMPError, match=pattern):
            call()
    unfitted = dmpkit.DMP(n_kernels=n, backend=backend)
    with pytest.raises(dmpkit.DMPError, match="not fitted"):
        unfitted.with_weights(np.zeros((n, 2)))
    with pytest.raises(dmpkit.DMPError, match="not fitted"):
        dmpkit.CartesianDMP(n_kernels=n, backend=backend).with_weights(position=np.zeros((n, 3)))
    with pytest.raises(dmpkit.DMPError, match=r"orientation: expected shape \(20, 3\)"):
        fitted("cartesian", backend).with_weights(orientation=np.zeros((n, 4)))
    assert np.all(np.isfinite(m.weights))


def test_a_weight_batch_equals_a_loop_over_copies():
    m = fitted("position", "rust")
    w = weight_batch(m.weights, 16)
    batch = m.rollout_batch(Y0, G, DT, weights=w)
    loop = np.stack([m.with_weights(wi).rollout(Y0, G, DT).pos for wi in w])
    np.testing.assert_array_equal(batch.pos, loop)
