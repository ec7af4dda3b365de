"""Basis functions, training (math.md §2, 6) and argument checks of the NumPy reference."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import opts, params, raw_opts

from dmpkit._constants import ORIGINAL_WARN_REL
from dmpkit._errors import DMPError
from dmpkit.reference import OrientationEngine, PositionEngine, quat_exp, quat_mul
from dmpkit.reference.basis import centers, forcing_term, kernels, widths
from dmpkit.reference.train import gradient, ls_weights, lwr_weights

# Closed-form quantities recomputed independently: a few ulps.
EXACT_RTOL = 1e-13
# Least squares on an exactly representable target: limited by cond(Φ)·eps (Φ has cond ~1e3).
LS_RECOVERY_TOL = 1e-9

PARAMS = dict(n_kernels=15, alpha_z=24.0, beta_z=6.0, alpha_x=3.0)


def _demo(t, y0, g):
    s = (t - t[0]) / (t[-1] - t[0])
    mj = 10 * s**3 - 15 * s**4 + 6 * s**5
    bump = 16 * s**2 * (1 - s) ** 2
    return y0 + np.outer(mj, g - y0) + np.outer(bump, [0.05, -0.04, 0.03])


T = np.linspace(0.0, 1.2, 121)
Y0 = np.array([0.1, 0.2, 0.3])
G = np.array([0.6, -0.2, 0.5])


def test_centres_and_widths():
    c = centers(6, 3.0, 2.0, 4.0)
    assert c[0] == 1.0
    assert math.isclose(c[-1], math.exp(-3.0 * 2.0 / 4.0), rel_tol=EXACT_RTOL)
    assert np.allclose(np.diff(np.log(c)), -3.0 * 0.5 / 5, rtol=EXACT_RTOL)  # equal in time
    h = widths(c, 2.0)
    assert np.allclose(h[:-1], 1.0 / (2.0 * np.diff(c)) ** 2, rtol=EXACT_RTOL)
    assert h[-1] == h[-2]


def test_forcing_term_shift_is_exact_and_robust():
    c = centers(10, 3.0, 1.0, 1.0)
    h = widths(c, 1.0)
    w = np.random.default_rng(1).normal(size=(10, 3))
    for x in [1.0, 0.7, 0.31, 0.05]:
        psi = kernels(x, c, h)
        plain = x * (psi @ w) / psi.sum()
        assert np.allclose(forcing_term(x, w, c, h), plain, rtol=EXACT_RTOL, atol=1e-15)
    # Very narrow kernels: every unshifted activation underflows midway between two centres.
    h_narrow = widths(c, 1e-3)
    x = 0.5 * (c[3] + c[4])
    assert kernels(x, c, h_narrow).sum() == 0.0
    f = forcing_term(x, w, c, h_narrow)
    assert np.all(np.isfinite(f))
    lo = x * np.minimum(w[3], w[4])
    hi = x * np.maximum(w[3], w[4])
    assert np.all((f >= lo - 1e-15) & (f <= hi + 1e-15))


def test_gradient_is_numpy_gradient_applied_twice():
    y = _demo(T, Y0, G)
    assert np.array_equal(gradient(y, T), np.gradient(y, T, axis=0, edge_order=2))


def test_lwr_recovers_a_constant_target():
    c = centers(8, 3.0, 1.0, 1.0)
    h = widths(c, 1.0)
    x = np.exp(-3.0 * np.linspace(0, 1, 50))
    w_true = np.array([0.3, -1.2, 2.0])
    w = lwr_weights(x, np.outer(x, w_true), c, h)
    assert np.allclose(w, w_true, rtol=EXACT_RTOL)


def test_lwr_zero_denominator_gives_zero_weight():
    c = np.array([1.0, 0.5])
    h = np.array([1e6, 1e6])
    x = np.array([1.0, 0.99, 0.98])  # kernel 2 underflows at every sample
    w = lwr_weights(x, np.ones((3, 3)), c, h)
    assert np.array_equal(w[1], np.zeros(3))
    assert np.all(np.isfinite(w))


def test_ls_recovers_weights_and_ridge_shrinks():
    c = centers(12, 3.0, 1.0, 1.0)
    h = widths(c, 1.0)
    x = np.exp(-3.0 * np.linspace(0, 1, 200))
    w_true = np.random.default_rng(3).normal(size=(12, 3))
    fd = np.array([forcing_term(xk, w_true, c, h) for xk in x])
    w = ls_weights(x, fd, c, h, 0.0)
    assert np.allclose(w, w_true, rtol=0, atol=LS_RECOVERY_TOL)
    w_ridge = ls_weights(x, fd, c, h, 10.0)
    assert np.linalg.norm(w_ridge) < 0.9 * np.linalg.norm(w)


@pytest.mark.parametrize(
    "kwargs, name",
    [
        (dict(n_kernels=1), "n_kernels"),
        (dict(n_kernels=3.0), "n_kernels"),
        (dict(n_kernels=True), "n_kernels"),
        (dict(alpha_z=0.0), "alpha_z"),
        (dict(beta_z=-1.0), "beta_z"),
        (dict(alpha_x=float("nan")), "alpha_x"),
        (dict(kernel_width=0.0), "kernel_width"),
        (dict(ridge=-1e-3), "ridge"),
        (dict(formulation="new"), "formulation"),
        (dict(train="gd"), "train"),
    ],
)
def test_constructor_validation(kwargs, name):
    args = dict(PARAMS, formulation="global", train="lwr", ridge=0.0, kernel_width=1.0)
    args.update(kwargs)
    with pytest.raises(DMPError, match=name):
        PositionEngine(args)
    with pytest.raises(DMPError, match=name):
        OrientationEngine(args)


def _engine(formulation, train="lwr"):
    return PositionEngine(params(**PARAMS, formulation=formulation, train=train))


def test_use_before_fit():
    eng = _engine("global")
    assert not eng.fitted
    with pytest.raises(DMPError, match=r"call fit\(t, y\) first"):
        eng.rollout(Y0, G, opts(dt=0.01))
    with pytest.raises(DMPError, match=r"call fit\(t, y\) first"):
        _ = eng.weights
    oeng = OrientationEngine(params(**PARAMS, formulation="global"))
    with pytest.raises(DMPError, match=r"call fit\(t, q\) first"):
        oeng.start([1.0, 0, 0, 0], [1.0, 0, 0, 0], opts())


def test_fit_input_validation():
    eng = _engine("bio")
    y = _demo(T, Y0, G)
    with pytest.raises(DMPError, match="at least 3"):
        eng.fit(T[:2], y[:2])
    with pytest.raises(DMPError, match="increasing"):
        eng.fit(T[::-1], y)
    bad = y.copy()
    bad[5, 1] = np.nan
    with pytest.raises(DMPError, match="finite"):
        eng.fit(T, bad)
    with pytest.raises(DMPError, match="shape"):
        eng.fit(T, y[:, :2])
    with pytest.raises(DMPError, match="tau_demo"):
        eng.fit(T, y, tau_demo=0.0)
    q = np.tile([1.0, 0.0, 0.0, 0.0], (len(T), 1))
    q[3] = 1e-7
    with pytest.raises(DMPError, match="norm"):
        OrientationEngine(params(**PARAMS, formulation="bio")).fit(T, q)


def test_fit_stores_demo_quantities():
    eng = _engine("global")
    y = _demo(T, Y0, G)
    assert eng.fit(T + 3.0, y, tau_demo=2.0) == []
    assert eng.tau_demo == 2.0
    assert math.isclose(eng.duration_demo, 1.2, rel_tol=1e-15)
    assert np.array_equal(eng.demo_start, Y0) and np.allclose(eng.demo_goal, G, atol=1e-15)
    assert np.array_equal(eng.demo_initial_velocity, gradient(y, T + 3.0)[0])
    assert eng.weights.shape == (15, 3) and eng.centers.shape == (15,)
    assert math.isclose(eng.centers[-1], math.exp(-3.0 * 1.2 / 2.0), rel_tol=EXACT_RTOL)
    # Given derivatives are used as they are.
    yd = np.gradient(y, T, axis=0) + 0.5
    eng.fit(T, y, y_dot=yd)
    assert np.array_equal(eng.demo_initial_velocity, yd[0])
    w_given = eng.weights.copy()
    eng.fit(T, y)
    assert not np.allclose(w_given, eng.weights)


def test_original_refuses_a_zero_coordinate_and_warns_on_small_ones():
    g = G.copy()
    g[2] = Y0[2]
    y = _demo(T, Y0, g)
    with pytest.raises(DMPError) as info:
        _engine("original").fit(T, y)
    msg = str(info.value)
    assert "coordinate z (index 2)" in msg and "section III" in msg and "global" in msg
    # bio and global encode it fine.
    assert _engine("bio").fit(T, y) == []
    assert _engine("global").fit(T, y) == []
    # A coordinate at 0.5% of ||Δ|| is encoded, with a warning naming it.
    g = G.copy()
    delta = G - Y0
    g[1] = Y0[1] + 0.5 * ORIGINAL_WARN_REL * np.linalg.norm(delta[[0, 2]])
    warnings = _engine("original").fit(T, _demo(T, Y0, g))
    assert len(warnings) == 1 and "coordinate y (index 1)" in warnings[0]


def test_global_refuses_a_closed_demo():
    s = np.linspace(0, 2 * math.pi, len(T))
    loop = Y0 + 0.2 * np.column_stack([np.sin(s), 1 - np.cos(s), 0.1 * np.sin(2 * s)])
    with pytest.raises(DMPError, match="goal equals"):
        _engine("global").fit(T, loop)
    assert _engine("bio").fit(T, loop) == []


def test_global_execution_refuses_goal_at_start():
    eng = _engine("global")
    eng.fit(T, _demo(T, Y0, G))
    with pytest.raises(DMPError, match="goal == start"):
        eng.rollout(Y0, Y0, opts(dt=0.01))
    # original with one coordinate of g − y0 equal to zero is allowed (that forcing is zero).
    eng = _engine("original")
    eng.fit(T, _demo(T, Y0, G))
    g = G.copy()
    g[0] = Y0[0]
    _, pos, _, _, _ = eng.rollout(Y0, g, opts(dt=0.01))
    assert np.all(np.isfinite(pos))


def _orientation_demo(phi0, phi1):
    s = T / T[-1]
    mj = 10 * s**3 - 15 * s**4 + 6 * s**5
    base = np.array([0.8, 0.2, -0.4, 0.4]) / np.linalg.norm([0.8, 0.2, -0.4, 0.4])
    return np.array([quat_mul(quat_exp(0.5 * (phi0 + m * (phi1 - phi0))), base) for m in mj])


def test_orientation_refusals():
    # A rotation about e_x only: e_Q,0,d has zero y and z coordinates.
    q = _orientation_demo(np.zeros(3), np.array([1.0, 0.0, 0.0]))
    with pytest.raises(DMPError, match="coordinate y"):
        OrientationEngine(params(**PARAMS, formulation="original")).fit(T, q)
    OrientationEngine(params(**PARAMS, formulation="global")).fit(T, q)
    # No net rotation: global cannot encode it.
    s = T / T[-1]
    q_loop = np.array([quat_exp(0.5 * 0.4 * math.sin(2 * math.pi * v) * np.array([0, 1.0, 0]))
                       for v in s])  # fmt: skip
    q_loop[-1] = q_loop[0]
    with pytest.raises(DMPError, match="orientation"):
        OrientationEngine(params(**PARAMS, formulation="global")).fit(T, q_loop)
    eng = OrientationEngine(params(**PARAMS, formulation="global"))
    q = _orientation_demo(np.zeros(3), np.array([0.5, -0.3, 0.8]))
    eng.fit(T, q)
    with pytest.raises(DMPError, match="q_goal == q_start"):
        eng.rollout(q[0], q[0], opts(dt=0.01))


def test_orientation_fit_normalises_and_makes_sign_continuous():
    q = _orientation_demo(np.zeros(3), np.array([0.5, -0.3, 0.8]))
    scrambled = q * np.where(np.arange(len(q)) % 3 == 1, -2.0, 0.5)[:, None]
    a = OrientationEngine(params(**PARAMS, formulation="bio"))
    b = OrientationEngine(params(**PARAMS, formulation="bio"))
    a.fit(T, q)
    b.fit(T, scrambled)
    assert np.allclose(a.weights, b.weights, rtol=0, atol=1e-9)
    assert np.allclose(b.demo_start, q[0], atol=1e-15)
    assert np.allclose(b.demo_goal, q[-1], atol=1e-15)
    assert np.allclose(a.demo_initial_error, [0.5, -0.3, 0.8], rtol=0, atol=1e-12)


def test_time_grid_rounding():
    eng = _engine("bio")
    eng.fit(T, _demo(T, Y0, G))
    # dt = 0.25 s is stable for RK4 only at these gains
    rk4 = opts(dt=0.25, duration=2.625, integrator="rk4")
    assert len(eng.rollout(Y0, G, rk4)[0]) == 12  # K = 11
    assert len(eng.rollout(Y0, G, opts(dt=0.25, duration=2.5, integrator="rk4"))[0]) == 11
    t, *_ = eng.rollout(Y0, G, opts(dt=0.1, tau=2.4))  # K = round(1.2·2.4/(1.2·0.1)) = 24
    assert len(t) == 25 and np.array_equal(t, np.arange(25) * 0.1)
    for bad in [dict(dt=0.0), dict(dt=-1.0), dict(dt=0.1, tau=0.0), dict(dt=0.1, duration=-1.0)]:
        with pytest.raises(DMPError):
            eng.rollout(Y0, G, raw_opts(**bad))
    with pytest.raises(DMPError, match="integrator"):
        eng.rollout(Y0, G, raw_opts(dt=0.1, integrator="leapfrog"))
    with pytest.raises(DMPError, match="initial_velocity"):
        eng.rollout(Y0, G, raw_opts(dt=0.1, initial_velocity="fast"))
