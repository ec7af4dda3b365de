"""DMPs of any dimension D (``dmpkit.DMP``): the compiled core against the NumPy reference for
D = 1..7, runners and batches, the generalisation identities in R^D, the scaling rotation R_g in
R^D, a 3-D ``DMP`` equal to a ``PositionDMP``, the refusals specific to the dimension, and
persistence (including the committed format-1 files).

The laws being checked, in short. In R^D a DMP integrates ``tau y' = z`` and

* original: ``tau z' = a_z (b_z (g - y) - z) + diag(g - y0) f(x)``
* bio:      ``tau z' = a_z (b_z (g - y) - z) + a_z b_z (f(x) - (g - y0) x)``
* global:   ``tau z' = a_z (b_z (g - y) - z) + s_g R_g f(x)``

where ``s_g`` is the ratio of the new start-to-goal distance to the demonstrated one and ``R_g``
turns the demonstrated unit start-to-goal direction ``n_d`` onto the new one ``n`` inside the
plane the two span, leaving every direction orthogonal to that plane alone (in 1-D it is the sign
of the direction change, so global reduces to original; in 3-D it is the minimal "free"
rotation). All three systems are linear in (y, z), so a rollout to a new start and goal is an
exact affine image of the rollout ``r`` from the demonstration's own start and goal (for any
training error, with the same tau, dt, integrator and initial-velocity rule):

* global:   ``y = y0 + s_g R_g (r - y0_d)``
* original: ``y = y0 + diag(g - y0) diag(g_d - y0_d)^-1 (r - y0_d)``
* bio:      ``y = r + (g - g_d) - u(t) ((g - y0) - (g_d - y0_d))``, with ``u`` the solution of
  ``tau^2 u'' + a_z tau u' + a_z b_z u = a_z b_z x``, ``u(0) = 1``, ``u'(0) = 0``, integrated
  with the rollout's own scheme.
"""

from __future__ import annotations

import copy
import itertools
import json
import math
import os
import pickle

import numpy as np
import pytest
from helpers import bio_u

import dmpkit
import dmpkit._core as core
import dmpkit.reference as reference

# == tolerances ===================================================================================
#: Agreement of the two backends, relative to the size of the compared quantity. They implement
#: the same formulas in a different order (the core unifies the laws, the reference writes each
#: one out), so they differ by accumulated round-off, ~1e-13 over a few hundred steps; 1e-9 is the
#: project's parity bar (tests/test_parity.py) with room for least squares.
PARITY_RTOL = 1e-9
#: The generalisation identities are exact algebra on a linear system; what is left is the
#: round-off of ~300 integration steps on O(1) states, relative to the size of the motion.
IDENTITY_RTOL = 1e-9
#: R_g is a handful of floating-point operations on unit vectors: its properties (orthogonality,
#: det, R n_d = n, ...) hold to a few ulps, and the two backends' R_g agree to a few ulps.
ROTATION_TOL = 1e-12
#: A 3-D DMP against a PositionDMP on the NumPy backend: the same reference code runs for both
#: (they agree bit for bit today); 1e-12 leaves room for a harmless reordering of one product.
SAME_MATH_RTOL = 1e-12
#: A model saved by one backend and loaded by the other: the engines agree to round-off, as in
#: the parity tests.
CROSS_RTOL = 1e-9
#: The committed format-1 rollouts were computed by the Rust core of the release that wrote the
#: files; the Rust backend reproduces them bit for bit today and the NumPy one to ~3e-16, so 1e-12
#: relative only allows last-digit differences of a changed summation order.
V1_RTOL = 1e-12

# == shared set-up ================================================================================
BACKENDS = ("rust", "numpy")
FORMULATIONS = dmpkit.FORMULATIONS
INTEGRATORS = ("euler", "rk4")
#: ``(train, ridge)``: the paper's LWR, least squares, and ridge-regularised least squares.
TRAININGS = (("lwr", 0.0), ("ls", 0.0), ("ls", 1e-6))
#: Small enough that the NumPy backend stays fast (every step loops in Python).
PARAMS = dict(n_kernels=20, alpha_z=48.0, beta_z=12.0, alpha_x=4.61)
DT = 0.005  # rollout step: ~300 samples per rollout
TAU = 1.5  # execution tau (the demonstration's tau_d is its duration, 1.2 s)
DEMO_DURATION = 1.2
DEMO_SAMPLES = 241


def demo(d: int, seed: int = 0, uniform: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """A smooth motion of ``d`` coordinates, ``(T,)`` times and ``(T, d)`` samples: minimum-jerk
    progress from a start to a goal that differ in every coordinate, plus sine bumps so that the
    forcing term has work to do (and a 3-D demo turns, so its plane normal is defined)."""
    rng = np.random.default_rng(100 + 10 * d + seed)
    if uniform:
        t = np.linspace(0.0, DEMO_DURATION, DEMO_SAMPLES)
    else:
        steps = rng.uniform(0.5, 1.5, DEMO_SAMPLES - 1)
        t = np.concatenate([[0.0], np.cumsum(steps)]) * (DEMO_DURATION / steps.sum())
    u = (t - t[0]) / (t[-1] - t[0])
    s = (u**3 * (10 - 15 * u + 6 * u**2))[:, None]
    j = np.arange(d)
    y0 = 0.1 * j - 0.2 + rng.uniform(-0.05, 0.05, d)
    delta = (0.3 + 0.1 * j) * rng.choice([-1.0, 1.0], d)
    bump = rng.normal(0.0, 0.06, d)
    return t, y0 + s * delta + bump * np.sin((1.0 + j) * 2.0 * s)


def endpoints(d: int) -> tuple[np.ndarray, np.ndarray]:
    """A new start and goal in R^d, far from the demo's (every coordinate of g - y0 non-zero)."""
    j = np.arange(d)
    start = 0.05 * j - 0.1
    goal = 0.4 - 0.07 * j + np.where(j % 2 == 0, 0.3, -0.5)
    return start, goal


_CACHE: dict = {}


def fitted(backend: str, d: int, formulation: str = "global", train: str = "lwr", **kw):
    """A fitted ``DMP`` (or ``cls=PositionDMP``) on ``demo(d)``, cached per arguments: rollouts
    and runners never change a fitted model, so sharing it is safe."""
    cls = kw.pop("cls", dmpkit.DMP)
    seed = kw.pop("seed", 0)
    uniform = kw.pop("uniform", True)
    key = (cls, backend, d, formulation, train, seed, uniform, tuple(sorted(kw.items())))
    if key not in _CACHE:
        t, y = demo(d, seed, uniform)
        model = cls(formulation=formulation, train=train, backend=backend, **PARAMS, **kw)
        _CACHE[key] = model.fit(t, y)
    return _CACHE[key]


def assert_close(a, b, rtol: float, what: str) -> None:
    """``|a - b| <= rtol * max(|b|, 1)`` elementwise-max, shapes equal."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    assert a.shape == b.shape, f"{what}: shape {a.shape} != {b.shape}"
    if a.size == 0:
        return
    scale = max(float(np.max(np.abs(b))), 1.0)
    dev = float(np.max(np.abs(a - b)))
    assert dev <= rtol * scale, f"{what}: max deviation {dev:.3e} (scale {scale:.3e})"


def unit(v) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


def fields(tr) -> dict[str, np.ndarray]:
    return {k: np.asarray(getattr(tr, k)) for k in ("t", "pos", "vel", "acc", "phase")}


# == 1. parity of the two backends ================================================================
PARITY_DIMS = (1, 2, 3, 6, 7)
#: The parity grid is 90 cases: a coarser step keeps the NumPy rollouts short (~250 samples).
PARITY_DT = 0.008


def _parity_scenario(d: int, formulation: str) -> tuple[np.ndarray, np.ndarray, float]:
    rng = np.random.default_rng(7 * d + FORMULATIONS.index(formulation))
    start = rng.uniform(-1.0, 1.0, d)
    goal = start + rng.uniform(0.2, 1.0, d) * rng.choice([-1.0, 1.0], d)
    return start, goal, float(rng.uniform(0.8, 1.6)) * DEMO_DURATION


@pytest.mark.parametrize("integrator", INTEGRATORS)
@pytest.mark.parametrize("train, ridge", TRAININGS)
@pytest.mark.parametrize("formulation", FORMULATIONS)
@pytest.mark.parametrize("d", PARITY_DIMS)
def test_backends_agree_in_any_dimension(d, formulation, train, ridge, integrator):
    # odd D: non-uniform time stamps, so the numerical derivatives of both are exercised too
    kw = dict(train=train, ridge=ridge, uniform=d % 2 == 0)
    rust, ref = (fitted(b, d, formulation, **kw) for b in BACKENDS)
    assert rust.n_dims == ref.n_dims == d
    assert rust.weights.shape == ref.weights.shape == (PARAMS["n_kernels"], d)
    for name in ("weights", "centers", "widths", "demo_start", "demo_goal"):
        assert_close(getattr(rust, name), getattr(ref, name), PARITY_RTOL, name)
    assert_close(rust.tau_demo, ref.tau_demo, PARITY_RTOL, "tau_demo")
    start, goal, tau = _parity_scenario(d, formulation)
    opts = dict(dt=PARITY_DT, tau=tau, integrator=integrator)
    a, b = fields(rust.rollout(start, goal, **opts)), fields(ref.rollout(start, goal, **opts))
    assert a["pos"].shape == (len(a["t"]), d)
    for name in a:
        assert_close(a[name], b[name], PARITY_RTOL, f"D={d} {name}")


@pytest.mark.parametrize("formulation", FORMULATIONS)
@pytest.mark.parametrize("d", (1, 2, 7))
def test_backends_agree_with_the_demo_initial_velocity(d, formulation):
    rust, ref = (fitted(b, d, formulation) for b in BACKENDS)
    start, goal, tau = _parity_scenario(d, formulation)
    opts = dict(dt=PARITY_DT, tau=tau, integrator="rk4", initial_velocity="demo")
    a, b = fields(rust.rollout(start, goal, **opts)), fields(ref.rollout(start, goal, **opts))
    assert np.any(a["vel"][0] != 0.0)  # the demo's initial velocity, mapped, really is used
    for name in a:
        assert_close(a[name], b[name], PARITY_RTOL, f"D={d} {name}")


# == 2. runners ===================================================================================
@pytest.mark.parametrize("integrator", INTEGRATORS)
@pytest.mark.parametrize("d", (1, 4))
@pytest.mark.parametrize("backend", BACKENDS)
def test_runner_steps_reproduce_the_rollout_bit_for_bit(backend, d, integrator):
    m = fitted(backend, d, "global")
    start, goal = endpoints(d)
    opts = dict(tau=TAU, integrator=integrator)
    tr = m.rollout(start, goal, DT, **opts)
    stepped, into = m.start(start, goal, **opts), m.start(start, goal, **opts)
    assert stepped.n_dims == d and stepped.tau == TAU
    np.testing.assert_array_equal(stepped.goal, goal)
    n = len(tr.t)
    got = {k: np.empty((n, d)) for k in ("pos", "vel", "acc")}
    phase = np.empty(n)
    buf = np.empty(3 * d + 1)
    rows = np.empty((n, 3 * d + 1))
    for k in range(n):
        if k > 0:
            stepped.step(DT)
            into.step_into(DT, buf)
            rows[k] = buf
        got["pos"][k], got["vel"][k], got["acc"][k] = stepped.pos, stepped.vel, stepped.acc
        phase[k] = stepped.phase
    for name, value in got.items():  # sample 0 is the runner's start state
        np.testing.assert_array_equal(value, getattr(tr, name), err_msg=f"step {name}")
    np.testing.assert_array_equal(phase, tr.phase, err_msg="step phase")
    rows = rows[1:]  # step_into writes the state after each step: samples 1..K
    np.testing.assert_array_equal(rows[:, :d], tr.pos[1:], err_msg="step_into pos")
    np.testing.assert_array_equal(rows[:, d : 2 * d], tr.vel[1:], err_msg="step_into vel")
    np.testing.assert_array_equal(rows[:, 2 * d : 3 * d], tr.acc[1:], err_msg="step_into acc")
    np.testing.assert_array_equal(rows[:, 3 * d], tr.phase[1:], err_msg="step_into phase")
    # the runner's clock accumulates dt; the rollout's grid is k dt: equal up to round-off
    assert stepped.t == pytest.approx(tr.t[-1], rel=1e-12)
    assert into.t == pytest.approx(tr.t[-1], rel=1e-12)


@pytest.mark.parametrize("formulation", FORMULATIONS)
@pytest.mark.parametrize("d", (2, 6))
def test_a_goal_change_gives_the_same_motion_on_both_backends(d, formulation):
    start, goal = endpoints(d)
    new_goal = goal + np.linspace(-0.3, 0.2, d)
    runs = [
        fitted(b, d, formulation).start(start, goal, tau=TAU, integrator="rk4") for b in BACKENDS
    ]
    outs = [np.empty(3 * d + 1), np.empty(3 * d + 1)]
    for k in range(200):
        if k == 80:
            for r in runs:
                r.set_goal(new_goal)
                np.testing.assert_array_equal(r.goal, new_goal)
        for r, o in zip(runs, outs):
            r.step_into(DT, o)
        assert_close(outs[0], outs[1], PARITY_RTOL, f"step {k}")
    # the new goal is really followed: the two runs end up nearer to it than to the old one
    pos = outs[0][:d]
    assert np.linalg.norm(pos - new_goal) < np.linalg.norm(pos - goal)


# == 3. batches ===================================================================================
@pytest.mark.parametrize("d", (2, 7))
@pytest.mark.parametrize("backend", BACKENDS)
def test_a_batch_equals_separate_rollouts(backend, d):
    m = fitted(backend, d, "global")
    rng = np.random.default_rng(d)
    starts = rng.uniform(-1.0, 1.0, (3, d))
    goals = starts + rng.uniform(0.2, 1.0, (3, d)) * rng.choice([-1.0, 1.0], (3, d))
    opts = dict(tau=TAU, integrator="rk4")
    batch = m.rollout_batch(starts, goals, DT, **opts)
    singles = [m.rollout(s, g, DT, **opts) for s, g in zip(starts, goals)]
    k1 = len(singles[0].t)
    assert batch.pos.shape == batch.vel.shape == batch.acc.shape == (3, k1, d)
    np.testing.assert_array_equal(batch.t, singles[0].t)
    np.testing.assert_array_equal(batch.phase, singles[0].phase)
    for b, single in enumerate(singles):
        for name in ("pos", "vel", "acc"):
            np.testing.assert_array_equal(
                getattr(batch, name)[b], getattr(single, name), err_msg=f"item {b} {name}"
            )


@pytest.mark.parametrize("d", (1, 5))
@pytest.mark.parametrize("backend", BACKENDS)
def test_an_empty_batch_has_shape_zero_by_samples_by_d(backend, d):
    m = fitted(backend, d, "global")
    batch = m.rollout_batch(np.empty((0, d)), np.empty((0, d)), DT, tau=TAU)
    k1 = len(m.rollout(*endpoints(d), DT, tau=TAU).t)
    assert batch.t.shape == batch.phase.shape == (k1,)
    for name in ("pos", "vel", "acc"):
        assert getattr(batch, name).shape == (0, k1, d), name


# == 4. generalisation identities in R^D ==========================================================
def _assert_identity(actual, expected, size: float, what: str) -> None:
    dev = float(np.max(np.abs(np.asarray(actual) - np.asarray(expected))))
    assert dev <= IDENTITY_RTOL * size, f"{what}: max deviation {dev:.3e} (motion size {size:.3e})"


@pytest.mark.parametrize("initial_velocity", ("zero", "demo"))
@pytest.mark.parametrize("integrator", INTEGRATORS)
@pytest.mark.parametrize("formulation", FORMULATIONS)
@pytest.mark.parametrize("d", (1, 2, 5, 7))
@pytest.mark.parametrize("backend", BACKENDS)
def test_generalisation_identities(backend, d, formulation, integrator, initial_velocity):
    m = fitted(backend, d, formulation, train="ls")  # any training error: least squares here
    y0d, gd = m.demo_start, m.demo_goal
    start, goal = endpoints(d)
    # a coarser step: the identities are exact for any step, and the NumPy backend is slow
    dt = 2 * DT
    opts = dict(tau=TAU, integrator=integrator, initial_velocity=initial_velocity)
    rep = m.rollout(y0d, gd, dt, **opts)  # r(t): the demo's own start and goal
    gen = m.rollout(start, goal, dt, **opts)
    delta, delta_d = goal - start, gd - y0d
    if formulation == "bio":
        u = bio_u(len(gen.t), dt, TAU, integrator, PARAMS)
        expected = rep.pos + (goal - gd) - np.outer(u, delta - delta_d)
        vel = acc = None
    else:
        if formulation == "global":
            s_g = np.linalg.norm(delta) / np.linalg.norm(delta_d)
            mat = s_g * reference.free_rotation_nd(unit(delta_d), unit(delta))
        else:
            mat = np.diag(delta / delta_d)
        expected = start + (rep.pos - y0d) @ mat.T
        vel, acc = rep.vel @ mat.T, rep.acc @ mat.T
    size = max(float(np.max(np.abs(expected - start))), float(np.max(np.abs(delta))))
    _assert_identity(gen.pos, expected, size, f"D={d} pos")
    if vel is not None:  # original and global map velocities and accelerations linearly too
        _assert_identity(gen.vel, vel, float(np.max(np.abs(vel))), f"D={d} vel")
        _assert_identity(gen.acc, acc, float(np.max(np.abs(acc))), f"D={d} acc")


# == 5. the scaling rotation R_g in R^D ===========================================================
ROTATION_IMPLS = {"rust": core.free_rotation_nd, "numpy": reference.free_rotation_nd}


def _rotation(impl: str, n_d, n) -> np.ndarray:
    return np.asarray(
        ROTATION_IMPLS[impl](np.asarray(n_d, dtype=float), np.asarray(n, dtype=float))
    )


def _complement(n_d: np.ndarray, n: np.ndarray) -> np.ndarray:
    """An orthonormal basis (columns) of the orthogonal complement of span(n_d, n)."""
    d = n_d.shape[0]
    q, _ = np.linalg.qr(np.column_stack([n_d, n, np.eye(d)]))
    return q[:, 2:d]


def _assert_rotation(r: np.ndarray, n_d: np.ndarray, n: np.ndarray, what: str) -> None:
    d = n_d.shape[0]
    assert r.shape == (d, d), what
    dev = float(np.max(np.abs(r.T @ r - np.eye(d))))
    assert dev <= ROTATION_TOL, f"{what}: max|R^T R - I| = {dev:.3e}"
    assert abs(np.linalg.det(r) - 1.0) <= ROTATION_TOL, f"{what}: det {np.linalg.det(r)!r}"
    dev = float(np.max(np.abs(r @ n_d - n)))
    assert dev <= ROTATION_TOL, f"{what}: max|R n_d - n| = {dev:.3e}"


def _pairs(d: int, count: int = 8):
    """Seeded random unit pairs, plus nearly parallel ones."""
    rng = np.random.default_rng(500 + d)
    for _ in range(count):
        yield unit(rng.normal(size=d)), unit(rng.normal(size=d))
    n_d = unit(rng.normal(size=d))
    for eps in (1e-6, 1e-10):
        yield n_d, unit(n_d + eps * unit(rng.normal(size=d)))


def _nearly_opposite_pairs(d: int):
    """``n`` about 1e-6, 1e-8 and 1e-10 rad from ``-n_d`` (``||n - c n_d||`` above the 1e-12
    threshold of the exact half turn, so the general formula is used)."""
    rng = np.random.default_rng(700 + d)
    n_d = unit(rng.normal(size=d))
    for eps in (1e-6, 1e-8, 1e-10):
        yield n_d, unit(-n_d + eps * unit(rng.normal(size=d)))


@pytest.mark.parametrize("d", (2, 3, 4, 7))
@pytest.mark.parametrize("impl", sorted(ROTATION_IMPLS))
def test_rg_is_the_rotation_in_the_plane_of_the_two_directions(impl, d):
    for i, (n_d, n) in enumerate(_pairs(d)):
        r = _rotation(impl, n_d, n)
        _assert_rotation(r, n_d, n, f"pair {i}")
        basis = _complement(n_d, n)
        dev = float(np.max(np.abs(r @ basis - basis))) if basis.size else 0.0
        assert dev <= ROTATION_TOL, f"pair {i}: not the identity on the complement ({dev:.3e})"
        # inside the plane it turns by theta = angle(n_d, n): v_hat -> cos(theta) v_hat - sin n_d
        c = float(n_d @ n)
        v = n - c * n_d
        if np.linalg.norm(v) > 1e-3:  # (v_hat itself is ill-conditioned for nearly parallel)
            v_hat = unit(v)
            theta = math.atan2(float(np.linalg.norm(v)), c)
            dev = float(
                np.max(np.abs(r @ v_hat - (math.cos(theta) * v_hat - math.sin(theta) * n_d)))
            )
            assert dev <= ROTATION_TOL, f"pair {i}: not the in-plane turn ({dev:.3e})"


@pytest.mark.parametrize("d", (2, 3, 5))
@pytest.mark.parametrize("impl", sorted(ROTATION_IMPLS))
def test_rg_for_equal_and_opposite_directions(impl, d):
    rng = np.random.default_rng(900 + d)
    n_d = unit(rng.normal(size=d))
    np.testing.assert_array_equal(_rotation(impl, n_d, n_d), np.eye(d))
    r = _rotation(impl, n_d, -n_d)
    _assert_rotation(r, n_d, -n_d, "half turn")
    # the half turn in the plane of n_d and v_hat = (e_j - n_d,j n_d)/||.||, j = argmin |n_d,j|
    j = int(np.argmin(np.abs(n_d)))
    v_hat = unit(np.eye(d)[j] - n_d[j] * n_d)
    expected = np.eye(d) - 2.0 * (np.outer(n_d, n_d) + np.outer(v_hat, v_hat))
    assert_close(r, expected, ROTATION_TOL, "half turn")
    # ties: the first smallest |component| is chosen (e_0 -> j = 1)
    e0 = np.eye(d)[0]
    expected = np.eye(d)
    expected[0, 0] = expected[1, 1] = -1.0
    assert_close(_rotation(impl, e0, -e0), expected, ROTATION_TOL, "half turn of e_0")


@pytest.mark.parametrize("d", (2, 3, 4, 7))
@pytest.mark.parametrize("impl", sorted(ROTATION_IMPLS))
def test_rg_is_accurate_for_nearly_opposite_directions(impl, d):
    # (only the properties: the plane of n_d and n itself is ill-conditioned here, so two
    # correct implementations, e.g. this one and eq. 20, may differ by ~eps/||v||)
    for i, (n_d, n) in enumerate(_nearly_opposite_pairs(d)):
        _assert_rotation(_rotation(impl, n_d, n), n_d, n, f"pair {i}")


@pytest.mark.parametrize("impl", sorted(ROTATION_IMPLS))
def test_rg_in_3d_is_the_free_rotation_of_eq_20(impl):
    for i, (n_d, n) in enumerate(list(_pairs(3)) + [(unit([1, 2, 3]), -unit([1, 2, 3]))]):
        free = dmpkit.scaling_rotation(n_d, n, "free", backend=impl)
        assert_close(_rotation(impl, n_d, n), free, ROTATION_TOL, f"pair {i}")
    e = np.array([0.0, 0.0, 1.0])
    free = dmpkit.scaling_rotation(e, -e, "free", backend=impl)
    assert_close(_rotation(impl, e, -e), free, ROTATION_TOL, "half turn of e_z")


@pytest.mark.parametrize("impl", sorted(ROTATION_IMPLS))
def test_rg_in_2d_is_the_planar_rotation_by_the_signed_angle(impl):
    rng = np.random.default_rng(2)
    for angle_d, angle in itertools.chain(
        rng.uniform(-math.pi, math.pi, (10, 2)), [(0.3, 0.3 + 3.0), (2.0, -2.5)]
    ):
        n_d = np.array([math.cos(angle_d), math.sin(angle_d)])
        n = np.array([math.cos(angle), math.sin(angle)])
        theta = math.atan2(n_d[0] * n[1] - n_d[1] * n[0], float(n_d @ n))  # signed, (-pi, pi]
        expected = np.array(
            [[math.cos(theta), -math.sin(theta)], [math.sin(theta), math.cos(theta)]]
        )
        assert_close(_rotation(impl, n_d, n), expected, ROTATION_TOL, f"{angle_d}, {angle}")


@pytest.mark.parametrize("impl", sorted(ROTATION_IMPLS))
def test_rg_in_1d_is_the_sign_of_the_direction_change(impl):
    for a, b, sign in ((1.0, 1.0, 1.0), (-1.0, -1.0, 1.0), (1.0, -1.0, -1.0), (-1.0, 1.0, -1.0)):
        np.testing.assert_array_equal(_rotation(impl, [a], [b]), [[sign]])


@pytest.mark.parametrize("d", (1, 2, 3, 4, 6, 8))
def test_rg_agrees_between_the_backends(d):
    pairs = list(_pairs(d)) + [(unit(np.arange(1.0, d + 1)), -unit(np.arange(1.0, d + 1)))]
    for i, (n_d, n) in enumerate(pairs):
        assert_close(_rotation("rust", n_d, n), _rotation("numpy", n_d, n), ROTATION_TOL, str(i))


# == 6. a 3-D DMP is a PositionDMP ================================================================
def _custom_rotation(m) -> np.ndarray:
    """A (3, 3) custom R_g for (START3, GOAL3) other than "free": the Workbench one."""
    return dmpkit.scaling_rotation(
        m.demo_goal - m.demo_start, GOAL3 - START3, dmpkit.Workbench((0.2, -0.1, 1.0))
    )


#: Section 6 compares two models' outputs only: a coarse step is enough (the NumPy backend is
#: slow).
DT3 = 2 * DT
START3, GOAL3 = np.array([0.1, -0.2, 0.3]), np.array([0.5, 0.4, -0.1])
STARTS3 = np.array([[0.1, -0.2, 0.3], [0.0, 0.0, 0.0]])
GOALS3 = np.array([[0.5, 0.4, -0.1], [-0.3, 0.2, 0.6]])


def _compare_3d(a, b, backend: str, what: str) -> None:
    if backend == "rust":
        np.testing.assert_array_equal(a, b, err_msg=what)
    else:
        assert_close(a, b, SAME_MATH_RTOL, what)


def _runner_trace(m, rotation, integrator: str, new_goal) -> np.ndarray:
    run = m.start(START3, GOAL3, rotation=rotation, integrator=integrator, tau=TAU)
    out = np.empty((120, 10))
    for k in range(120):
        if k == 60:
            run.set_goal(new_goal)
        run.step_into(DT3, out[k])
    return out


@pytest.mark.parametrize("integrator", INTEGRATORS)
@pytest.mark.parametrize("rotation", ("free", "custom"))
@pytest.mark.parametrize("formulation", FORMULATIONS)
@pytest.mark.parametrize("backend", BACKENDS)
def test_a_3d_dmp_equals_a_position_dmp(backend, formulation, rotation, integrator):
    any_d = fitted(backend, 3, formulation)
    pos = fitted(backend, 3, formulation, cls=dmpkit.PositionDMP)
    assert type(any_d) is dmpkit.DMP and type(pos) is dmpkit.PositionDMP
    assert any_d.n_dims == pos.n_dims == 3
    for name in ("weights", "centers", "widths", "demo_start", "demo_goal"):
        _compare_3d(getattr(any_d, name), getattr(pos, name), backend, name)
    rot = _custom_rotation(pos) if rotation == "custom" else "free"
    opts = dict(rotation=rot, integrator=integrator, tau=TAU)
    a, b = (
        fields(any_d.rollout(START3, GOAL3, DT3, **opts)),
        fields(pos.rollout(START3, GOAL3, DT3, **opts)),
    )
    for name in a:
        _compare_3d(a[name], b[name], backend, f"rollout {name}")
    if rotation == "free":  # a custom R_g fits one start and goal only
        a = fields(any_d.rollout_batch(STARTS3, GOALS3, DT3, **opts))
        b = fields(pos.rollout_batch(STARTS3, GOALS3, DT3, **opts))
        for name in a:
            _compare_3d(a[name], b[name], backend, f"batch {name}")
    # a goal change in the same direction keeps a custom R_g valid
    new_goal = START3 + 0.6 * (GOAL3 - START3) if rotation == "custom" else np.array([0.2] * 3)
    _compare_3d(
        _runner_trace(any_d, rot, integrator, new_goal),
        _runner_trace(pos, rot, integrator, new_goal),
        backend,
        "runner",
    )


@pytest.mark.parametrize(
    "rotation",
    [
        dmpkit.Workbench((0.2, -0.1, 1.0)),
        dmpkit.Planar((0.1, 0.2, 1.0)),
        dmpkit.Planar((0, 0, 1), (0, 1, 0.2)),
    ],
    ids=["workbench", "planar_auto", "planar_given"],
)
@pytest.mark.parametrize("backend", BACKENDS)
def test_a_3d_dmp_accepts_the_3d_modes_as_a_position_dmp(backend, rotation):
    any_d = fitted(backend, 3, "global")
    pos = fitted(backend, 3, "global", cls=dmpkit.PositionDMP)
    opts = dict(rotation=rotation, integrator="rk4", tau=TAU)
    a, b = (
        fields(any_d.rollout(START3, GOAL3, DT3, **opts)),
        fields(pos.rollout(START3, GOAL3, DT3, **opts)),
    )
    free = any_d.rollout(START3, GOAL3, DT3, integrator="rk4", tau=TAU).pos
    assert np.max(np.abs(a["pos"] - free)) > 1e-3  # the mode really changes R_g
    for name in a:
        _compare_3d(a[name], b[name], backend, f"rollout {name}")
    a = fields(any_d.rollout_batch(STARTS3, GOALS3, DT3, **opts))
    b = fields(pos.rollout_batch(STARTS3, GOALS3, DT3, **opts))
    for name in a:
        _compare_3d(a[name], b[name], backend, f"batch {name}")
    new_goal = np.array([0.2, 0.2, 0.2])
    _compare_3d(
        _runner_trace(any_d, rotation, "rk4", new_goal),
        _runner_trace(pos, rotation, "rk4", new_goal),
        backend,
        "runner",
    )


# == 7. global in 1-D is original =================================================================
@pytest.mark.parametrize("integrator", INTEGRATORS)
@pytest.mark.parametrize("backend", BACKENDS)
def test_global_in_one_dimension_equals_original(backend, integrator):
    g, o = fitted(backend, 1, "global"), fitted(backend, 1, "original")
    delta_d = float(g.demo_goal[0] - g.demo_start[0])
    # the same direction as the demo, and the reversed one (R_g = -1)
    for start, goal in ((0.0, 2.0 * delta_d), (1.0, 1.0 - 1.5 * delta_d)):
        opts = dict(tau=TAU, integrator=integrator)
        a = fields(g.rollout([start], [goal], DT, **opts))
        b = fields(o.rollout([start], [goal], DT, **opts))
        for name in ("pos", "vel", "acc"):
            assert_close(a[name], b[name], IDENTITY_RTOL, f"{start} -> {goal} {name}")


# == 8. refusals ==================================================================================
@pytest.mark.parametrize("backend", BACKENDS)
def test_y_must_have_shape_t_by_d(backend):
    t, y = demo(2)
    m = dmpkit.DMP(backend=backend, **PARAMS)
    with pytest.raises(dmpkit.DMPError, match=r"y\[:, None\]"):
        m.fit(t, y[:, 0])
    with pytest.raises(dmpkit.DMPError, match=r"D >= 1.*\(241, 0\)"):
        m.fit(t, np.empty((len(t), 0)))
    with pytest.raises(dmpkit.DMPError, match=r"expected shape \(T, D\).*\(241, 2, 1\)"):
        m.fit(t, y[:, :, None])
    with pytest.raises(dmpkit.DMPError, match="rows"):
        m.fit(t, y[:-1])
    with pytest.raises(dmpkit.DMPError, match=r"y_dot: expected shape \(T, 2\)"):
        m.fit(t, y, y_dot=np.zeros((len(t), 3)))
    assert not m.fitted
    with pytest.raises(dmpkit.DMPError, match="not fitted"):
        _ = m.n_dims
    m.fit(t, y)
    with pytest.raises(ValueError):  # DMPError is a ValueError
        m.fit(t, y[:, 0])
    assert m.fitted and m.n_dims == 2  # a refused fit leaves the model as it was
    with pytest.raises(dmpkit.DMPError, match=r"\(T, 3\)"):
        dmpkit.PositionDMP(backend=backend, **PARAMS).fit(t, y)


@pytest.mark.parametrize("backend", BACKENDS)
def test_start_and_goal_must_have_the_fitted_length(backend):
    m = fitted(backend, 2)
    with pytest.raises(dmpkit.DMPError, match=r"start: expected shape \(2,\), got \(3,\)"):
        m.rollout([0.0, 0.0, 0.0], [1.0, 1.0])
    with pytest.raises(dmpkit.DMPError, match=r"goal: expected shape \(2,\), got \(1,\)"):
        m.rollout([0.0, 0.0], [1.0])
    with pytest.raises(dmpkit.DMPError, match=r"goal: expected shape \(2,\), got \(\)"):
        m.rollout([0.0, 0.0], 1.0)
    with pytest.raises(dmpkit.DMPError, match=r"start: expected shape \(2,\)"):
        m.start([0.0], [1.0, 1.0])
    with pytest.raises(dmpkit.DMPError, match=r"goal: expected shape \(2,\)"):
        m.start([0.0, 0.0], [1.0, 1.0, 1.0])


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_batch_must_have_rows_of_the_fitted_length(backend):
    m = fitted(backend, 2)
    with pytest.raises(dmpkit.DMPError, match=r"starts: expected shape \(\w+, 2\), got \(2, 3\)"):
        m.rollout_batch(np.zeros((2, 3)), np.ones((2, 2)))
    with pytest.raises(dmpkit.DMPError, match=r"goals: expected shape \(\w+, 2\), got \(2, 3\)"):
        m.rollout_batch(np.zeros((2, 2)), np.ones((2, 3)))
    # one start and one goal for all items need a weight batch to say how many items there are
    with pytest.raises(dmpkit.DMPError, match=r"starts, goals: a batch needs \(B, \.\.\.\) arrays"):
        m.rollout_batch(np.zeros(2), np.ones(2))
    with pytest.raises(dmpkit.DMPError, match=r"starts: expected shape \(2,\), got \(3,\)"):
        m.rollout_batch(np.zeros(3), np.ones((2, 2)))
    with pytest.raises(dmpkit.DMPError, match=r"goals: 3 goals for 2 starts"):
        m.rollout_batch(np.zeros((2, 2)), np.ones((3, 2)))


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_batch_count_mismatch_message_speaks_of_items(backend):
    m = fitted(backend, 2)
    with pytest.raises(dmpkit.DMPError) as info:
        m.rollout_batch(np.zeros((2, 2)), np.ones((3, 2)))
    assert "time stamp" not in str(info.value), str(info.value)


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_custom_rotation_must_be_d_by_d(backend):
    m = fitted(backend, 2)
    for bad in (np.eye(3), np.zeros((2, 3)), np.eye(1)):
        with pytest.raises(dmpkit.DMPError, match=r"rotation: .*\(2, 2\) rotation matrix"):
            m.rollout([0.0, 0.0], [1.0, 1.0], rotation=bad)
    m4 = fitted(backend, 4)
    with pytest.raises(dmpkit.DMPError, match=r"\(4, 4\) rotation matrix.*\(3, 3\)"):
        m4.start(np.zeros(4), np.ones(4), rotation=np.eye(3))
    with pytest.raises(dmpkit.DMPError, match=r"\(4, 4\) rotation matrix"):
        m4.rollout_batch(np.zeros((1, 4)), np.ones((1, 4)), rotation=np.eye(5))
    # the right size, but not taking n_d to n
    with pytest.raises(dmpkit.DMPError, match="rotation"):
        m.rollout([0.0, 0.0], [1.0, -1.0], rotation=np.eye(2))


@pytest.mark.parametrize("d", (1, 2, 4))
@pytest.mark.parametrize("backend", BACKENDS)
def test_workbench_and_planar_are_3d_modes(backend, d):
    m = fitted(backend, d)
    start, goal = endpoints(d)
    for rot in (dmpkit.Workbench(), dmpkit.Planar((0.0, 0.0, 1.0))):
        msg = rf"{type(rot).__name__} is a 3-D mode.*{d} dimension"
        with pytest.raises(dmpkit.DMPError, match=msg):
            m.rollout(start, goal, DT, rotation=rot)
        with pytest.raises(dmpkit.DMPError, match=msg):
            m.rollout_batch(start[None], goal[None], DT, rotation=rot)
        with pytest.raises(dmpkit.DMPError, match=msg):
            m.start(start, goal, rotation=rot)


@pytest.mark.parametrize("backend", BACKENDS)
def test_runner_buffers_and_goals_must_have_the_fitted_length(backend):
    d = 2
    m = fitted(backend, d)
    start, goal = endpoints(d)
    run = m.start(start, goal)
    for size in (3 * d, 3 * d + 2, 3 * 3 + 1):
        with pytest.raises(dmpkit.DMPError, match=rf"out.*\({3 * d + 1},\)"):
            run.step_into(DT, np.zeros(size))
    with pytest.raises(dmpkit.DMPError, match=rf"out.*\({3 * d + 1},\)"):
        run.step_into(DT, np.zeros(3 * d + 1, dtype=np.int64))
    for bad in ([1.0, 1.0, 1.0], [1.0]):
        with pytest.raises(dmpkit.DMPError, match=r"goal.*shape \(2"):
            run.set_goal(bad)
    # a refused call changes nothing
    assert run.t == 0.0
    np.testing.assert_array_equal(run.goal, goal)
    np.testing.assert_array_equal(run.pos, start)


@pytest.mark.parametrize("backend", BACKENDS)
def test_an_unfitted_dmp_has_no_dimension_and_refuses_to_run(backend):
    m = dmpkit.DMP(backend=backend, **PARAMS)
    assert not m.fitted
    with pytest.raises(dmpkit.DMPError, match="not fitted"):
        _ = m.n_dims
    calls = {
        "rollout": lambda: m.rollout([0.0], [1.0]),
        "rollout_batch": lambda: m.rollout_batch([[0.0]], [[1.0]]),
        "start": lambda: m.start([0.0], [1.0]),
        "weights": lambda: m.weights,
        "demo_start": lambda: m.demo_start,
    }
    for name, call in calls.items():
        with pytest.raises(dmpkit.DMPError, match="not fitted") as info:
            call()
        assert "fit" in str(info.value).replace("not fitted", ""), name  # says what to call
    t, y = demo(3)
    m.fit(t, y)
    assert m.n_dims == 3 and m.fitted
    m.fit(*demo(5))  # a new demonstration fixes a new D
    assert m.n_dims == 5 and m.weights.shape == (PARAMS["n_kernels"], 5)
    assert dmpkit.PositionDMP(backend=backend).n_dims == 3  # fixed by the class


# == 9. persistence ===============================================================================
def _rollouts(m) -> np.ndarray:
    """A rollout (RK4) and a batch (Euler) of a model, stacked (a coarse step: only equality to
    another model's is checked, and the NumPy backend is slow)."""
    d = m.n_dims
    start, goal = endpoints(d)
    tr = m.rollout(start, goal, 2 * DT, tau=TAU, integrator="rk4")
    batch = m.rollout_batch(np.stack([goal]), np.stack([start]), 2 * DT, tau=TAU)
    return np.concatenate([tr.pos, tr.vel, tr.acc, batch.pos.reshape(-1, d)], axis=0)


def _copies(m, tmp_path):
    """The model through save/load, loads(dumps), pickle and deepcopy."""
    path = tmp_path / "model.json"
    m.save(path)
    return {
        "save/load": dmpkit.load(path, backend=m.backend),
        "dumps/loads": dmpkit.loads(dmpkit.dumps(m), backend=m.backend),
        "pickle": pickle.loads(pickle.dumps(m)),
        "deepcopy": copy.deepcopy(m),
    }


@pytest.mark.parametrize("d, formulation", [(1, "original"), (2, "global"), (6, "bio")])
@pytest.mark.parametrize("backend", BACKENDS)
def test_a_fitted_dmp_round_trips_bit_for_bit(tmp_path, backend, d, formulation):
    m = fitted(backend, d, formulation, train="ls", ridge=1e-6)
    doc = json.loads(dmpkit.dumps(m))
    assert doc["kind"] == "dmp" and doc["n_dims"] == d and doc["version"] == 2
    assert np.asarray(doc["dmp"]["weights"]).shape == (PARAMS["n_kernels"], d)
    assert len(doc["dmp"]["start"]) == len(doc["dmp"]["goal"]) == d
    expected = _rollouts(m)
    for how, back in _copies(m, tmp_path).items():
        assert type(back) is dmpkit.DMP, how
        assert back.backend == backend and back.params == m.params and back.n_dims == d, how
        for name in ("weights", "centers", "widths", "demo_start", "demo_goal"):
            np.testing.assert_array_equal(getattr(back, name), getattr(m, name), err_msg=how)
        assert back.tau_demo == m.tau_demo and back.duration_demo == m.duration_demo, how
        np.testing.assert_array_equal(_rollouts(back), expected, err_msg=how)


@pytest.mark.parametrize("backend", BACKENDS)
def test_an_unfitted_dmp_round_trips(tmp_path, backend):
    m = dmpkit.DMP(backend=backend, formulation="bio", train="ls", ridge=1e-3, **PARAMS)
    doc = json.loads(dmpkit.dumps(m))
    assert doc["kind"] == "dmp" and doc["version"] == 2 and "n_dims" not in doc
    assert doc.get("dmp") is None
    # nothing of a fit is in the document, so both backends write the very same text
    other = "numpy" if backend == "rust" else "rust"
    assert dmpkit.dumps(m) == dmpkit.dumps(dmpkit.DMP(backend=other, **m.params))
    t, y = demo(4)
    expected = _rollouts(dmpkit.DMP(backend=backend, **m.params).fit(t, y))
    for how, back in _copies(m, tmp_path).items():
        assert type(back) is dmpkit.DMP and back.backend == backend, how
        assert back.params == m.params and not back.fitted, how
        with pytest.raises(dmpkit.DMPError, match="not fitted"):
            _ = back.n_dims
        back.fit(t, y)  # a loaded unfitted model can learn any dimension
        assert back.n_dims == 4, how
        np.testing.assert_array_equal(_rollouts(back), expected, err_msg=how)


@pytest.mark.parametrize("d", (1, 3, 7))
@pytest.mark.parametrize("writer", BACKENDS)
def test_a_dmp_saved_by_one_backend_loads_on_the_other(tmp_path, writer, d):
    reader = "numpy" if writer == "rust" else "rust"
    m = fitted(writer, d, "global")
    path = tmp_path / "model.json"
    m.save(path)
    back = dmpkit.load(path, backend=reader)
    assert type(back) is dmpkit.DMP and back.backend == reader and back.n_dims == d
    np.testing.assert_array_equal(back.weights, m.weights)  # the file's bits, whoever reads it
    assert_close(_rollouts(back), _rollouts(m), CROSS_RTOL, f"{writer} -> {reader}")
    # both backends write the same document structure for the same model
    a = json.loads(dmpkit.dumps(m))
    b = json.loads(dmpkit.dumps(fitted(reader, d, "global")))
    assert a.keys() == b.keys() and a["dmp"].keys() == b["dmp"].keys()
    assert a["params"] == b["params"] and a["n_dims"] == b["n_dims"] == d


# -- the committed format-1 files ----------------------------------------------------------------
DATA = os.path.join(os.path.dirname(__file__), "data")
V1_FILES = sorted(f for f in os.listdir(DATA) if f.startswith("model_v1_") and f.endswith(".json"))
V1_START, V1_GOAL = [0.0, 0.1, 0.2], [0.4, 0.5, -0.3]
V1_Q_GOAL = [0.8, 0.0, 0.6, 0.0]
V1_DT = 0.004


def _v1_rollout(m, doc) -> np.ndarray:
    """The rollout tests/data/model_v1_rollouts.npz holds for this file (same call, same
    arguments as the release that wrote it)."""
    if doc["kind"] == "position":
        return m.rollout(V1_START, V1_GOAL, dt=V1_DT, integrator="rk4").pos
    q0 = np.asarray(doc["orientation"]["start"])  # the model's demo_start
    if doc["kind"] == "orientation":
        return m.rollout(q0, V1_Q_GOAL, dt=V1_DT).quat
    tr = m.rollout(V1_START, V1_GOAL, q0, V1_Q_GOAL, dt=V1_DT)
    return np.concatenate([tr.pos, tr.quat], axis=1)


def _v1_parts(m, doc):
    """``(engine part, document part, is orientation)`` for each part the file holds."""
    if doc["kind"] == "cartesian":
        return [(m._engine.position, doc["position"], False)] + [
            (m._engine.orientation, doc["orientation"], True)
        ]
    key = doc["kind"]
    return [(m._engine, doc[key], key == "orientation")]


@pytest.fixture(scope="module")
def v1_rollouts():
    with np.load(os.path.join(DATA, "model_v1_rollouts.npz")) as data:
        return {k: data[k] for k in data.files}


def test_the_format_1_files_are_all_there(v1_rollouts):
    assert len(V1_FILES) == 6 and sorted(v1_rollouts) == V1_FILES


@pytest.mark.parametrize("name", V1_FILES)
@pytest.mark.parametrize("backend", BACKENDS)
def test_format_1_files_still_load(tmp_path, v1_rollouts, backend, name):
    path = os.path.join(DATA, name)
    with open(path, encoding="utf-8") as fh:
        doc = json.load(fh)
    assert doc["version"] == 1
    m = dmpkit.load(path, backend=backend)
    cls = {
        "position": dmpkit.PositionDMP,
        "orientation": dmpkit.OrientationDMP,
        "cartesian": dmpkit.CartesianDMP,
    }[doc["kind"]]
    assert type(m) is cls and m.params == doc["params"] and m.fitted
    # every parameter is the file's value, bit for bit
    for engine, part, orientation in _v1_parts(m, doc):
        names = {
            "weights": "weights",
            "centers": "centers",
            "widths": "widths",
            "start": "demo_start",
            "goal": "demo_goal",
            "initial_velocity": "demo_initial_velocity",
            "plane_normal": "demo_plane_normal",
        }
        if orientation:
            names["initial_error"] = "demo_initial_error"
        assert set(part) == {*names, "tau_demo", "duration_demo"}  # every field is compared
        for key, attr in names.items():
            want = part[key]
            got = getattr(engine, attr)
            if want is None:
                assert got is None, key
            else:
                np.testing.assert_array_equal(np.asarray(got), np.asarray(want), err_msg=key)
        assert engine.tau_demo == part["tau_demo"]
        assert engine.duration_demo == part["duration_demo"]
    # the public accessors read the same values
    first = doc["position"] if doc["position"] is not None else doc["orientation"]
    np.testing.assert_array_equal(m.weights, np.asarray(first["weights"]))
    np.testing.assert_array_equal(m.centers, np.asarray(first["centers"]))
    assert m.tau_demo == first["tau_demo"]
    # a rollout reproduces the one the release that wrote the file computed
    out = _v1_rollout(m, doc)
    want = v1_rollouts[name]
    assert_close(out, want, V1_RTOL, name)
    # re-saving writes the current version, which reads back to the same model
    resaved = tmp_path / name
    m.save(resaved)
    with open(resaved, encoding="utf-8") as fh:
        new_doc = json.load(fh)
    assert new_doc["version"] == 2 and new_doc["kind"] == doc["kind"]
    back = dmpkit.load(resaved, backend=backend)
    np.testing.assert_array_equal(_v1_rollout(back, doc), out)
