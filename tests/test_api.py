"""Behaviour of the public API: time grid, runners, batches, derivatives, the Cartesian DMP,
constants, quaternion converters, scaling rotations, result types and the GIL."""

from __future__ import annotations

import dataclasses
import math
import sys
import threading
import time

import numpy as np
import pytest
from helpers import BACKENDS, N_KERNELS, Q0, QG, Y0, G, Q, T, Y, fitted, qconj, qexp, qmul

import dmpkit
from dmpkit import _constants, _core

# quat[0] is exp(−e₀/2) ⊗ Q_g', which reproduces the normalised start to a few ulps
# (observed 1.2e-16), not bit-for-bit.
QUAT0_TOL = 1e-15
# The NumPy runner and rollout share code but not necessarily the order of operations.
NUMPY_RUNNER_TOL = 1e-12
# Two independent implementations of the same formulas over ~100 steps (round-off only).
BACKEND_TOL = 1e-12
# set_goal re-expresses the state through log/exp and J_l⁻¹·J_l: exact to a few ulps.
CONTINUITY_TOL = 1e-12
# After 4·T_d the phase is exp(−4·4.61) ≈ 1e-8, so the forcing is negligible and the critically
# damped system has settled to round-off; 1e-6 leaves a wide margin.
CONVERGENCE_TOL = 1e-6
# Finite differences at dt = 1e-4 with RK4 (whose own error is O(dt⁴), negligible): central
# differences have O(dt²) truncation, dt²/6·|third derivative|; observed 1.5e-5·max|vel| for
# pos → vel and 9e-6·max|acc| for vel → acc, likewise for orientation. A wrong factor of τ
# or a first-order integrator (Euler gives 4e-3) fails this bound.
FD_DT = 1e-4
FD_REL_TOL = 1e-4
# ω from 2·vec(Q̇ ⊗ Q̄): the scalar part of that product must vanish to the same O(dt²) order.
FD_SCALAR_TOL = 1e-5
# scaling_rotation: R n_d = n and RᵀR = I from Rodrigues / frame products, to round-off.
ROTATION_TOL = 1e-12

DT = 0.01  # coarse grid for tests that only compare two computations


def starts_goals(b=3):
    rng = np.random.default_rng(7)
    starts = Y0 + 0.2 * rng.standard_normal((b, 3))
    goals = G + 0.2 * rng.standard_normal((b, 3))
    q_starts = qmul(qexp(0.2 * rng.standard_normal((b, 3))), Q0)
    q_goals = qmul(qexp(0.2 * rng.standard_normal((b, 3))), QG)
    return starts, goals, q_starts, q_goals


def assert_same(a, b, exact, tol=NUMPY_RUNNER_TOL):
    if exact:
        np.testing.assert_array_equal(a, b)
    else:
        np.testing.assert_allclose(a, b, rtol=0, atol=tol)


# -- time grid ------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "dt, tau_factor", [(0.002, 1), (0.007, 1), (0.05, 20), (0.5, 40), (0.48, 40)]
)
def test_time_grid(backend, dt, tau_factor):
    # large steps need a slow execution (large tau) to stay a stable integration
    m = fitted("position", backend)
    tau = tau_factor * m.tau_demo
    tr = m.rollout(Y0, G, dt, tau=tau)
    k = math.floor(m.duration_demo * tau / (m.tau_demo * dt) + 0.5)
    assert tr.t.shape == (k + 1,)
    assert tr.pos.shape == tr.vel.shape == tr.acc.shape == (k + 1, 3)
    assert tr.phase.shape == (k + 1,)
    np.testing.assert_array_equal(tr.t, np.arange(k + 1) * dt)
    assert tr.phase[0] == 1.0


@pytest.mark.parametrize("duration, dt, k", [(0.75, 0.5, 2), (1.25, 0.5, 3), (3.0, 0.01, 300)])
def test_duration_overrides_and_half_rounds_up(backend, duration, dt, k):
    tau = 100.0  # slow enough that dt = 0.5 is a stable step
    tr = fitted("position", backend).rollout(Y0, G, dt, duration=duration, tau=tau)
    assert tr.t.shape == (k + 1,)
    otr = fitted("orientation", backend).rollout(Q0, QG, dt, duration=duration, tau=tau)
    assert otr.quat.shape == (k + 1, 4)


@pytest.mark.parametrize("kind", ["position", "orientation", "cartesian"])
def test_a_diverging_step_is_refused_not_returned(backend, kind):
    m = fitted(kind, backend)
    args = {"position": (Y0, G), "orientation": (Q0, QG), "cartesian": (Y0, G, Q0, QG)}[kind]
    with pytest.raises(dmpkit.DMPError, match=r"would diverge; use dt <= "):
        m.rollout(*args, 0.5)
    run = m.start(*args)
    with pytest.raises(dmpkit.DMPError, match=r"would diverge"):
        run.step(0.5)
    run.step(DT)  # the runner is unchanged and usable


def test_tau_doubles_the_number_of_steps(backend):
    m = fitted("position", backend)
    base = m.rollout(Y0, G, DT)
    slow = m.rollout(Y0, G, DT, tau=2 * m.tau_demo)
    assert len(slow.t) - 1 == 2 * (len(base.t) - 1)
    # the phase at the end of the slow run equals that at the end of the normal one
    np.testing.assert_allclose(slow.phase[-1], base.phase[-1], rtol=1e-12)
    o = fitted("orientation", backend)
    assert len(o.rollout(Q0, QG, DT, tau=2 * o.tau_demo).t) == len(slow.t)


def test_tau_demo_and_duration_demo(backend):
    m = fitted("position", backend)
    assert m.duration_demo == pytest.approx(T[-1] - T[0], rel=1e-15)
    assert m.tau_demo == pytest.approx(m.duration_demo, rel=1e-15)
    m2 = dmpkit.PositionDMP(n_kernels=N_KERNELS, backend=backend).fit(T, Y, tau=2.4)
    assert m2.tau_demo == 2.4
    # K = round(T_d·τ/(τ_d·dt)): the default τ = τ_d = 2.4 still gives the demo's duration
    assert len(m2.rollout(Y0, G, DT).t) == len(m.rollout(Y0, G, DT).t)


def test_first_sample_is_the_start(backend):
    start = np.array([0.3, -0.7, 1.1])
    tr = fitted("position", backend).rollout(start, G, DT)
    np.testing.assert_array_equal(tr.pos[0], start)
    np.testing.assert_array_equal(tr.vel[0], 0.0)


@pytest.mark.parametrize("scale", [1.0, 3.0, -1.0, -0.25])
def test_first_quaternion_is_the_start_in_the_callers_sign(backend, scale):
    q_start = scale * Q[50]
    tr = fitted("orientation", backend).rollout(q_start, QG, DT)
    expected = q_start / np.linalg.norm(q_start)
    np.testing.assert_allclose(tr.quat[0], expected, rtol=0, atol=QUAT0_TOL)
    assert np.sign(tr.quat[0, 0]) == np.sign(scale)
    # sign-continuous and unit
    assert np.all(np.sum(tr.quat[1:] * tr.quat[:-1], axis=1) > 0)
    np.testing.assert_allclose(np.linalg.norm(tr.quat, axis=1), 1.0, rtol=0, atol=1e-14)


def test_rollout_reaches_the_goal(backend):
    tr = fitted("position", backend).rollout(Y0, G, DT, duration=4 * T[-1])
    np.testing.assert_allclose(tr.pos[-1], G, rtol=0, atol=CONVERGENCE_TOL)
    otr = fitted("orientation", backend).rollout(Q0, -QG, DT, duration=4 * T[-1])
    err = min(np.linalg.norm(otr.quat[-1] - QG), np.linalg.norm(otr.quat[-1] + QG))
    assert err < CONVERGENCE_TOL


# -- runners ------------------------------------------------------------------------------------
def _check_runner_matches(run, tr, fields, exact, loose=()):
    """Step ``run`` through every sample of ``tr``; fields in ``loose`` are compared to
    NUMPY_RUNNER_TOL (relative) even when ``exact``."""
    for k in range(len(tr.t)):
        if k:
            run.step(DT)
        for name in fields:
            got, want = getattr(run, name), getattr(tr, name)[k]
            if name in loose:
                np.testing.assert_allclose(got, want, rtol=NUMPY_RUNNER_TOL, atol=0, err_msg=name)
            else:
                assert_same(got, want, exact)
        assert_same(run.phase, tr.phase[k], exact)
        np.testing.assert_allclose(run.t, tr.t[k], rtol=1e-12, atol=1e-15)


_ACC_BUG = (
    "rust/dmpkit-core/src/position.rs: the rollout's write_sample stores acc as "
    "r * inv_tau2 with inv_tau2 = 1/(tau*tau), while PositionRunner::acc computes "
    "r / (tau*tau): the runner's acc differs from the rollout's by 1 ulp at most samples"
)


@pytest.mark.parametrize("integ", ["euler", "rk4"])
@pytest.mark.parametrize("iv", ["zero", "demo"])
def test_position_runner_reproduces_rollout(backend, integ, iv):
    m = fitted("position", backend)
    tr = m.rollout(Y0, G, DT, integrator=integ, initial_velocity=iv)
    run = m.start(Y0, G, integrator=integ, initial_velocity=iv)
    _check_runner_matches(run, tr, ("pos", "vel", "acc"), backend == "rust", loose=("acc",))


@pytest.mark.parametrize("kind", ["position", "cartesian"])
def test_rust_runner_acc_is_bit_identical_to_rollout(kind):
    m = fitted(kind, "rust")
    args = (Y0, G) if kind == "position" else (Y0, G, Q0, QG)
    tr = m.rollout(*args, DT)
    _check_runner_matches(m.start(*args), tr, ("acc",), exact=True)


def test_orientation_runner_reproduces_rollout(backend):
    m = fitted("orientation", backend)
    for integ in ("euler", "rk4"):
        tr = m.rollout(Q0, QG, DT, integrator=integ)
        run = m.start(Q0, QG, integrator=integ)
        fields = ("quat", "omega", "omega_dot", "error")
        _check_runner_matches(run, tr, fields, exact=backend == "rust")


def test_cartesian_runner_reproduces_rollout(backend):
    m = fitted("cartesian", backend)
    tr = m.rollout(Y0, G, Q0, QG, DT, integrator="rk4")
    run = m.start(Y0, G, Q0, QG, integrator="rk4")
    fields = ("pos", "vel", "acc", "quat", "omega", "omega_dot")
    _check_runner_matches(run, tr, fields, exact=backend == "rust", loose=("acc",))


@pytest.mark.parametrize(
    "kind, size, layout",
    [
        ("position", 10, [("pos", 3), ("vel", 3), ("acc", 3), ("phase", 1)]),
        ("orientation", 11, [("quat", 4), ("omega", 3), ("omega_dot", 3), ("phase", 1)]),
        (
            "cartesian",
            20,
            [
                ("pos", 3),
                ("vel", 3),
                ("acc", 3),
                ("quat", 4),
                ("omega", 3),
                ("omega_dot", 3),
                ("phase", 1),
            ],
        ),
    ],
)
def test_step_into_layout(backend, kind, size, layout):
    assert sum(n for _, n in layout) == size
    m = fitted(kind, backend)
    args = {"position": (Y0, G), "orientation": (Q0, QG), "cartesian": (Y0, G, Q0, QG)}[kind]
    run_a, run_b = m.start(*args), m.start(*args)
    out = np.full(size, np.nan)
    for _ in range(7):
        assert run_a.step_into(DT, out) is None
        run_b.step(DT)
        i = 0
        for name, n in layout:
            np.testing.assert_array_equal(out[i : i + n], np.ravel(getattr(run_a, name)))
            np.testing.assert_array_equal(out[i : i + n], np.ravel(getattr(run_b, name)))
            i += n


def test_runner_time_accumulates(backend):
    run = fitted("position", backend).start(Y0, G)
    assert run.t == 0.0
    total = 0.0
    for dt in (0.01, 0.002, 0.005, 0.01):
        run.step(dt)
        total += dt
        assert run.t == pytest.approx(total, rel=1e-14)
    assert run.phase == pytest.approx(math.exp(-4.61 * total / T[-1]), rel=1e-12)


def test_runner_step_returns_none_and_properties_are_arrays(backend):
    run = fitted("position", backend).start(Y0, G)
    assert run.step(DT) is None
    for name in ("pos", "vel", "acc"):
        assert np.asarray(getattr(run, name)).shape == (3,)
    assert isinstance(run.phase, float)
    orun = fitted("orientation", backend).start(Q0, QG)
    assert np.asarray(orun.quat).shape == (4,)
    assert np.asarray(orun.error).shape == (3,)


def test_position_set_goal_is_continuous_and_converges(backend):
    run = fitted("position", backend).start(Y0, G)
    for _ in range(30):
        run.step(DT)
    pos, vel = np.array(run.pos), np.array(run.vel)
    new_goal = np.array([0.9, -0.3, 0.2])
    run.set_goal(new_goal)
    np.testing.assert_allclose(run.pos, pos, rtol=0, atol=CONTINUITY_TOL)
    np.testing.assert_allclose(run.vel, vel, rtol=0, atol=CONTINUITY_TOL)
    while run.t < 4 * T[-1]:
        run.step(DT)
    np.testing.assert_allclose(run.pos, new_goal, rtol=0, atol=CONVERGENCE_TOL)
    np.testing.assert_allclose(run.vel, 0.0, rtol=0, atol=CONVERGENCE_TOL)


def test_orientation_set_goal_is_continuous_and_converges(backend):
    run = fitted("orientation", backend).start(Q0, QG)
    for _ in range(30):
        run.step(DT)
    quat, omega = np.array(run.quat), np.array(run.omega)
    new_goal = -qmul(qexp(np.array([0.3, -0.2, 0.4])), QG)  # negative sign on purpose
    run.set_goal(new_goal)
    np.testing.assert_allclose(run.quat, quat, rtol=0, atol=CONTINUITY_TOL)
    np.testing.assert_allclose(run.omega, omega, rtol=0, atol=CONTINUITY_TOL)
    while run.t < 4 * T[-1]:
        run.step(DT)
    q = np.asarray(run.quat)
    assert min(np.linalg.norm(q - new_goal), np.linalg.norm(q + new_goal)) < CONVERGENCE_TOL
    np.testing.assert_allclose(run.omega, 0.0, rtol=0, atol=CONVERGENCE_TOL)


def test_cartesian_set_goal_is_continuous(backend):
    run = fitted("cartesian", backend).start(Y0, G, Q0, QG)
    for _ in range(20):
        run.step(DT)
    before = {n: np.array(getattr(run, n)) for n in ("pos", "vel", "quat", "omega")}
    run.set_goal(np.array([0.9, -0.3, 0.2]), qmul(qexp(np.array([0.1, 0.2, 0.3])), QG))
    for n, v in before.items():
        np.testing.assert_allclose(getattr(run, n), v, rtol=0, atol=CONTINUITY_TOL, err_msg=n)


# -- batches --------------------------------------------------------------------------------------
def test_position_rollout_batch_equals_individual_rollouts(backend):
    m = fitted("position", backend)
    starts, goals, _, _ = starts_goals(3)
    bt = m.rollout_batch(starts, goals, DT, integrator="rk4")
    k1 = len(bt.t)
    assert bt.pos.shape == bt.vel.shape == bt.acc.shape == (3, k1, 3)
    assert bt.t.shape == bt.phase.shape == (k1,)
    for i in range(3):
        tr = m.rollout(starts[i], goals[i], DT, integrator="rk4")
        np.testing.assert_array_equal(bt.t, tr.t)
        np.testing.assert_array_equal(bt.phase, tr.phase)
        for name in ("pos", "vel", "acc"):
            assert_same(getattr(bt, name)[i], getattr(tr, name), backend == "rust")


def test_orientation_rollout_batch_equals_individual_rollouts(backend):
    m = fitted("orientation", backend)
    _, _, q_starts, q_goals = starts_goals(3)
    bt = m.rollout_batch(q_starts, q_goals, DT)
    k1 = len(bt.t)
    assert bt.quat.shape == (3, k1, 4)
    assert bt.omega.shape == bt.omega_dot.shape == bt.error.shape == (3, k1, 3)
    for i in range(3):
        tr = m.rollout(q_starts[i], q_goals[i], DT)
        np.testing.assert_array_equal(bt.phase, tr.phase)
        for name in ("quat", "omega", "omega_dot", "error"):
            assert_same(getattr(bt, name)[i], getattr(tr, name), backend == "rust")


def test_backends_agree_on_a_batch():
    starts, goals, q_starts, q_goals = starts_goals(2)
    a = fitted("position", "rust").rollout_batch(starts, goals, DT)
    b = fitted("position", "numpy").rollout_batch(starts, goals, DT)
    scale = np.abs(a.pos).max()
    np.testing.assert_allclose(a.pos, b.pos, rtol=0, atol=BACKEND_TOL * max(1.0, scale))
    oa = fitted("orientation", "rust").rollout_batch(q_starts, q_goals, DT)
    ob = fitted("orientation", "numpy").rollout_batch(q_starts, q_goals, DT)
    np.testing.assert_allclose(oa.quat, ob.quat, rtol=0, atol=BACKEND_TOL)


# -- finite differences -------------------------------------------------------------------------
def _rel_err(approx, exact):
    return np.abs(approx[1:-1] - exact[1:-1]).max() / np.abs(exact).max()


@pytest.mark.parametrize("tau", [None, 2.4])
def test_position_derivatives_match_finite_differences(tau):
    tr = fitted("position", "rust").rollout(
        Y0 + [0.1, 0.0, 0.0], G + [0.0, 0.2, 0.0], FD_DT, integrator="rk4", tau=tau
    )
    assert _rel_err(np.gradient(tr.pos, FD_DT, axis=0), tr.vel) < FD_REL_TOL
    assert _rel_err(np.gradient(tr.vel, FD_DT, axis=0), tr.acc) < FD_REL_TOL


@pytest.mark.parametrize("tau", [None, 2.4])
def test_orientation_derivatives_match_finite_differences(tau):
    q_start = qmul(qexp(np.array([0.1, -0.1, 0.2])), Q0)
    tr = fitted("orientation", "rust").rollout(q_start, QG, FD_DT, integrator="rk4", tau=tau)
    q_dot = np.gradient(tr.quat, FD_DT, axis=0)
    w = 2.0 * qmul(q_dot, qconj(tr.quat))  # world-frame ω = 2 vec(Q̇ ⊗ Q̄)
    assert np.abs(w[1:-1, 0]).max() < FD_SCALAR_TOL
    assert _rel_err(w[:, 1:], tr.omega) < FD_REL_TOL
    assert _rel_err(np.gradient(tr.omega, FD_DT, axis=0), tr.omega_dot) < FD_REL_TOL
    # the integrated error is consistent with the output: Q = exp(−e/2) ⊗ Q_g'
    rec = qmul(qexp(-tr.error[::500] / 2), np.sign(np.dot(tr.quat[-1], QG)) * QG)
    np.testing.assert_allclose(rec, tr.quat[::500], rtol=0, atol=1e-12)


# -- Cartesian DMP ------------------------------------------------------------------------------
def test_cartesian_equals_its_parts(backend):
    c = fitted("cartesian", backend)
    p = fitted("position", backend)
    o = fitted("orientation", backend)
    exact = backend == "rust"
    starts, goals, q_starts, q_goals = starts_goals(1)
    for integ in ("euler", "rk4"):
        ct = c.rollout(starts[0], goals[0], q_starts[0], q_goals[0], DT, integrator=integ)
        pt = p.rollout(starts[0], goals[0], DT, integrator=integ)
        ot = o.rollout(q_starts[0], q_goals[0], DT, integrator=integ)
        np.testing.assert_array_equal(ct.t, pt.t)
        np.testing.assert_array_equal(ct.t, ot.t)
        np.testing.assert_array_equal(ct.phase, pt.phase)
        np.testing.assert_array_equal(ct.phase, ot.phase)
        for name in ("pos", "vel", "acc"):
            assert_same(getattr(ct, name), getattr(pt, name), exact)
        for name in ("quat", "omega", "omega_dot"):
            assert_same(getattr(ct, name), getattr(ot, name), exact)


def test_cartesian_rotation_pair(backend):
    """A pair (position_rotation, orientation_rotation) applies each to its own part."""
    c = fitted("cartesian", backend)
    wb = dmpkit.Workbench((0.0, 0.0, 1.0))
    ct = c.rollout(Y0, G + [0.3, 0, 0], Q0, QG, DT, rotation=(wb, "free"))
    pt = fitted("position", backend).rollout(Y0, G + [0.3, 0, 0], DT, rotation=wb)
    ot = fitted("orientation", backend).rollout(Q0, QG, DT)
    assert_same(ct.pos, pt.pos, backend == "rust")
    assert_same(ct.quat, ot.quat, backend == "rust")


def test_cartesian_properties(backend):
    c = fitted("cartesian", backend)
    p = fitted("position", backend)
    o = fitted("orientation", backend)
    assert c.weights.shape == c.orientation_weights.shape == (N_KERNELS, 3)
    assert_same(c.weights, p.weights, backend == "rust")
    assert_same(c.orientation_weights, o.weights, backend == "rust")
    np.testing.assert_array_equal(c.centers, p.centers)
    np.testing.assert_array_equal(c.widths, p.widths)
    assert c.tau_demo == p.tau_demo and c.duration_demo == p.duration_demo
    assert c.centers.shape == c.widths.shape == (N_KERNELS,)
    assert c.fitted and c.formulation == "global" and c.backend == backend


def test_demo_properties(backend):
    p = fitted("position", backend)
    np.testing.assert_array_equal(p.demo_start, Y[0])
    np.testing.assert_array_equal(p.demo_goal, Y[-1])
    o = fitted("orientation", backend)
    np.testing.assert_allclose(o.demo_start, Q0, rtol=0, atol=1e-15)
    np.testing.assert_allclose(o.demo_goal, QG, rtol=0, atol=1e-15)
    # e_Q,0,d = 2 log(Q_g,d ⊗ Q̄_0) is the rotation vector taking the start to the goal
    e0 = o.demo_initial_error
    np.testing.assert_allclose(qmul(qexp(e0 / 2), Q0), QG, rtol=0, atol=1e-12)
    np.testing.assert_allclose(p.centers[0], 1.0, rtol=1e-15)
    np.testing.assert_allclose(p.centers[-1], math.exp(-4.61), rtol=1e-12)


def test_backends_agree_on_weights():
    for kind in ("position", "orientation"):
        a, b = fitted(kind, "rust"), fitted(kind, "numpy")
        scale = np.abs(a.weights).max()
        np.testing.assert_allclose(a.weights, b.weights, rtol=0, atol=BACKEND_TOL * scale)
        np.testing.assert_allclose(a.centers, b.centers, rtol=1e-14)
        np.testing.assert_allclose(a.widths, b.widths, rtol=1e-12)


# -- constants --------------------------------------------------------------------------------
def test_core_constants_equal_python_constants():
    names = [
        n
        for n in dir(_constants)
        if n.isupper() and isinstance(getattr(_constants, n), (int, float))
    ]
    assert set(_core.CONSTANTS) == set(names)
    for name in names:
        assert _core.CONSTANTS[name] == getattr(_constants, name), name


@pytest.mark.parametrize(
    "name", ["FORMULATIONS", "TRAIN_METHODS", "INTEGRATORS", "BRANCHES", "INITIAL_VELOCITIES"]
)
def test_core_option_names_equal_python_tuples(name):
    assert tuple(getattr(_core, name)) == getattr(_constants, name)


def test_public_constants():
    assert dmpkit.FORMULATIONS == ("original", "bio", "global")
    assert _core.__version__ == dmpkit.__version__


# -- quaternion converters --------------------------------------------------------------------
def test_quaternion_converters_order_and_round_trip():
    half = 0.3
    wxyz = np.array([math.cos(half), 0.0, 0.0, math.sin(half)])  # 0.6 rad about +z
    np.testing.assert_array_equal(dmpkit.to_scalar_last(wxyz), [0.0, 0.0, math.sin(half), wxyz[0]])
    np.testing.assert_array_equal(dmpkit.to_scalar_first([1.0, 2.0, 3.0, 4.0]), [4.0, 1, 2, 3])
    np.testing.assert_array_equal(dmpkit.to_scalar_last(Q), Q[:, [1, 2, 3, 0]])
    np.testing.assert_array_equal(dmpkit.to_scalar_first(dmpkit.to_scalar_last(Q)), Q)
    batch = Q[:6].reshape(2, 3, 4)
    out = dmpkit.to_scalar_last(batch)
    assert out.shape == (2, 3, 4)
    np.testing.assert_array_equal(dmpkit.to_scalar_first(out), batch)
    # the input is not modified
    q = Q0.copy()
    dmpkit.to_scalar_last(q)
    np.testing.assert_array_equal(q, Q0)


# -- scaling rotation ----------------------------------------------------------------------------
_DIRS = {
    "generic": ([0.5, 0.6, -0.4], [-0.2, 0.9, 0.3]),
    "parallel": ([1.0, 2.0, 3.0], [2.0, 4.0, 6.0]),
    "antiparallel": ([0.0, 1.0, 0.0], [0.0, -3.0, 0.0]),
    "antiparallel-generic": ([0.3, -0.5, 0.8], [-0.3, 0.5, -0.8]),
}
_ROTS = {
    "free": "free",
    "workbench": dmpkit.Workbench(),
    "workbench-tilted": dmpkit.Workbench((0.2, -0.1, 1.0)),
    "planar": dmpkit.Planar((0.0, 0.0, 1.0), demo_normal=(1.0, 0.0, 0.2)),
}


@pytest.mark.parametrize("rot", list(_ROTS), ids=list(_ROTS))
@pytest.mark.parametrize("dirs", list(_DIRS), ids=list(_DIRS))
def test_scaling_rotation_maps_demo_direction(rot, dirs):
    n_d, n = (np.asarray(v) / np.linalg.norm(v) for v in _DIRS[dirs])
    rs = {b: dmpkit.scaling_rotation(*_DIRS[dirs], _ROTS[rot], backend=b) for b in BACKENDS}
    for r in rs.values():
        assert r.shape == (3, 3)
        np.testing.assert_allclose(r @ n_d, n, rtol=0, atol=ROTATION_TOL)
        np.testing.assert_allclose(r.T @ r, np.eye(3), rtol=0, atol=ROTATION_TOL)
        assert np.linalg.det(r) == pytest.approx(1.0, abs=ROTATION_TOL)
    np.testing.assert_allclose(rs["rust"], rs["numpy"], rtol=0, atol=ROTATION_TOL)


def test_scaling_rotation_special_cases(backend):
    r = dmpkit.scaling_rotation([1.0, 2.0, 3.0], [2.0, 4.0, 6.0], backend=backend)
    np.testing.assert_allclose(r, np.eye(3), rtol=0, atol=ROTATION_TOL)
    r = dmpkit.scaling_rotation([0.0, 1.0, 0.0], [0.0, -1.0, 0.0], backend=backend)
    # half turn about n_d × e_j/‖·‖ with j = argmin |n_d,j| = 0 (first on ties): axis −z
    np.testing.assert_allclose(r, np.diag([-1.0, -1.0, 1.0]), rtol=0, atol=ROTATION_TOL)
    # free = Rodrigues about n_d × n: the axis is fixed by R
    n_d, n = np.array([1.0, 0, 0]), np.array([0.0, 1, 0])
    r = dmpkit.scaling_rotation(n_d, n, backend=backend)
    np.testing.assert_allclose(r @ [0, 0, 1.0], [0, 0, 1.0], rtol=0, atol=ROTATION_TOL)
    # a valid custom matrix is returned unchanged
    np.testing.assert_array_equal(dmpkit.scaling_rotation(n_d, n, r, backend=backend), r)


def test_planar_rotation_maps_the_planes():
    n_d, n = np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])
    p_d, p_e = np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0])
    for b in BACKENDS:
        r = dmpkit.scaling_rotation(n_d, n, dmpkit.Planar(p_e, demo_normal=p_d), backend=b)
        np.testing.assert_allclose(r @ p_d, p_e, rtol=0, atol=ROTATION_TOL)


def test_rotation_changes_the_global_rollout(backend):
    m = fitted("position", backend)
    goal = G + np.array([0.0, 0.0, 0.5])
    free = m.rollout(Y0, goal, DT)
    wb = m.rollout(Y0, goal, DT, rotation=dmpkit.Workbench())
    n_d = (G - Y0) / np.linalg.norm(G - Y0)
    r = dmpkit.scaling_rotation(n_d, goal - Y0, "free", backend=backend)
    custom = m.rollout(Y0, goal, DT, rotation=r)
    np.testing.assert_allclose(custom.pos, free.pos, rtol=0, atol=1e-12)
    assert np.abs(wb.pos - free.pos).max() > 1e-4
    for tr in (free, wb):
        np.testing.assert_array_equal(tr.pos[0], Y0)


# -- result types and models ---------------------------------------------------------------------
@pytest.mark.parametrize(
    "cls, fields",
    [
        (dmpkit.PositionTrajectory, ["t", "pos", "vel", "acc", "phase"]),
        (dmpkit.OrientationTrajectory, ["t", "quat", "omega", "omega_dot", "phase", "error"]),
        (
            dmpkit.CartesianTrajectory,
            ["t", "pos", "vel", "acc", "quat", "omega", "omega_dot", "phase", "error"],
        ),
    ],
)
def test_trajectories_are_frozen_dataclasses(cls, fields):
    assert dataclasses.is_dataclass(cls)
    assert [f.name for f in dataclasses.fields(cls)] == fields
    inst = cls(*[np.zeros(1)] * len(fields))
    with pytest.raises(dataclasses.FrozenInstanceError):
        inst.t = np.ones(1)


def test_rollouts_return_the_documented_types(backend):
    assert isinstance(fitted("position", backend).rollout(Y0, G, DT), dmpkit.PositionTrajectory)
    o = fitted("orientation", backend).rollout(Q0, QG, DT)
    assert isinstance(o, dmpkit.OrientationTrajectory)
    c = fitted("cartesian", backend).rollout(Y0, G, Q0, QG, DT)
    assert isinstance(c, dmpkit.CartesianTrajectory)
    for tr in (o, c):
        for f in dataclasses.fields(tr):
            a = getattr(tr, f.name)
            assert isinstance(a, np.ndarray) and a.dtype == np.float64, f.name


@pytest.mark.parametrize("cls", [dmpkit.PositionDMP, dmpkit.OrientationDMP, dmpkit.CartesianDMP])
def test_fit_returns_self_and_repr_shows_state(backend, cls):
    m = cls(n_kernels=N_KERNELS, formulation="bio", train="ls", ridge=0.5, backend=backend)
    assert not m.fitted
    r = repr(m)
    assert r.startswith(cls.__name__ + "(") and "not fitted" in r
    assert "formulation='bio'" in r and f"backend={backend!r}" in r and "n_kernels=20" in r
    data = {dmpkit.PositionDMP: (T, Y), dmpkit.OrientationDMP: (T, Q)}.get(cls, (T, Y, Q))
    assert m.fit(*data) is m
    assert m.fitted and "not fitted" not in repr(m) and "fitted" in repr(m)
    assert m.params == dict(
        n_kernels=N_KERNELS,
        alpha_z=80.0,
        beta_z=20.0,
        alpha_x=4.61,
        formulation="bio",
        train="ls",
        ridge=0.5,
        kernel_width=1.0,
    )
    assert m.formulation == "bio" and m.backend == backend


def test_refit_replaces_the_demo(backend):
    m = dmpkit.PositionDMP(n_kernels=N_KERNELS, backend=backend).fit(T, Y)
    m.fit(T, 2.0 * Y)
    np.testing.assert_array_equal(m.demo_goal, 2.0 * Y[-1])


@pytest.mark.parametrize("formulation", ["original", "bio", "global"])
def test_reproduction_follows_the_demo(backend, formulation):
    m = fitted("position", backend, formulation=formulation)
    tr = m.rollout(Y[0], Y[-1], T[1] - T[0])
    assert tr.pos.shape == Y.shape
    # LWR with 20 kernels smooths the forcing term: the reproduction stays close to the demo
    assert np.abs(tr.pos - Y).max() < 0.05 * np.linalg.norm(Y[-1] - Y[0])


# -- the GIL ------------------------------------------------------------------------------------
def test_gil_is_released_during_a_long_rollout():
    """A Python thread counts while the main thread runs a long Rust rollout. The switch interval
    is raised to 2 s so that, were the GIL held, the waiting counter thread could not force a
    switch before the ~0.25 s call returns; it yields by itself (sleep) so the main thread gets
    the GIL back promptly when the call ends. Released, the counter advances during the call."""
    m = fitted("position", "rust")
    stop = threading.Event()
    counter = [0]

    def count():
        while not stop.is_set():
            counter[0] += 1
            if counter[0] % 1000 == 0:
                time.sleep(1e-5)

    old = sys.getswitchinterval()
    th = threading.Thread(target=count, daemon=True)
    th.start()
    try:
        while counter[0] == 0:  # the thread is running
            time.sleep(0.001)
        sys.setswitchinterval(2.0)
        t0 = time.perf_counter()
        c0 = counter[0]
        m.rollout(Y0, G, 1e-4, duration=60.0, integrator="rk4")  # ~0.25 s, 600k samples
        c1 = counter[0]
        elapsed = time.perf_counter() - t0
    finally:
        sys.setswitchinterval(old)
        stop.set()
        th.join()
    assert elapsed > 0.05, "the rollout was too short to tell"
    assert c1 - c0 > 0, f"the counter did not advance during a {elapsed:.3f} s rollout"


@pytest.mark.parametrize("backend", BACKENDS)
def test_cartesian_error_matches_orientation_part(backend):
    t, y, q = T, Y, Q
    kw = dict(n_kernels=12, alpha_z=40.0, beta_z=10.0, backend=backend)
    c = dmpkit.CartesianDMP(**kw).fit(t, y, q)
    o = dmpkit.OrientationDMP(**kw).fit(t, q)
    ct = c.rollout(y[0], y[-1] + 0.1, q[0], q[-1], 0.01)
    ot = o.rollout(q[0], q[-1], 0.01)
    np.testing.assert_allclose(ct.error, ot.error, rtol=0, atol=1e-15)
    np.testing.assert_allclose(c.demo_initial_error, o.demo_initial_error, rtol=0, atol=0)


# -- objects that explain themselves -----------------------------------------------------------


@pytest.mark.parametrize("backend", BACKENDS)
def test_trajectories_and_runners_print_short(backend):
    m = fitted("cartesian", backend)
    tr = m.rollout(Y0, G, Q0, QG, dt=0.01)
    assert len(tr) == tr.t.shape[0] and tr.dt == pytest.approx(0.01)
    assert tr.duration == pytest.approx(tr.t[-1])
    text = repr(tr)
    assert text.startswith("CartesianTrajectory(") and f"{len(tr)} samples" in text
    assert "quat=(" in text and len(text) < 400  # shapes, not the arrays
    pos = fitted("position", backend)
    batch = pos.rollout_batch(np.zeros((40, 3)), np.ones((40, 3)), dt=0.01)
    assert repr(batch).startswith("PositionTrajectory(40 items,") and "\n" not in repr(batch)
    run = pos.start(Y0, G)
    run.step(0.01)
    assert repr(run) == (f"PositionRunner(D=3, t=0.01 s, phase={run.phase:.4f}, goal={G.tolist()})")
    crun = m.start(Y0, G, Q0, QG)
    assert repr(crun).startswith("CartesianRunner(t=0.0 s, phase=1.0000")
