"""Execution of the NumPy reference engines: math.md §7 and the math.md §8 generalisation
identities."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import opts, params, raw_opts

from dmpkit._errors import DMPError
from dmpkit.reference import (
    CartesianEngine,
    OrientationEngine,
    PositionEngine,
    jl_inv,
    quat_conj,
    quat_exp,
    quat_log,
    quat_mul,
    scaling_rotation,
)
from dmpkit.reference.basis import forcing_term

ALPHA_Z, BETA_Z, ALPHA_X = 20.0, 5.0, 2.0  # critically damped (α_z = 4β_z)
N_KERNELS = 30
T_DEMO = np.linspace(0.0, 1.5, 151)
DT = 0.01

# math.md §8: the generalised rollout is a linear transform of the reproduction rollout, so the two
# agree to round-off accumulated over a few hundred steps (observed ~1e-14 relative).
IDENTITY_RTOL = 1e-9
# Reproduction at the demo's own start/goal is limited by the training error: LWR with 30
# kernels smooths the forcing term (observed 3e-3·||Δ||), least squares fits it closely
# (observed 9e-5·||Δ||); the bounds leave a margin of 3-5x.
REPRO_LWR_REL = 1e-2
REPRO_LS_REL = 5e-4
# Orientation reproduction with LWR, in radians between rollout and demo (observed 5e-3 for
# the 1.2 rad demo, 1.4e-2 for the 1.4π one).
REPRO_ANGLE_LWR = 3e-2
# Goal change: Q and ω are re-expressed through log/exp and J_l⁻¹J_l, exact to a few ulps.
CONTINUITY_TOL = 1e-12

FORMULATIONS = ["original", "bio", "global"]
INTEGRATORS = ["euler", "rk4"]


def _unit(v):
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


def _profiles(t):
    s = (t - t[0]) / (t[-1] - t[0])
    mj = 10 * s**3 - 15 * s**4 + 6 * s**5  # minimum jerk
    bump = 16 * s**2 * (1 - s) ** 2
    kick = s * (1 - s) ** 2  # non-zero initial velocity, so that z₀ = "demo" matters
    return mj, bump, kick


Y0_D = np.array([0.1, 0.2, 0.3])
G_D = np.array([0.6, -0.2, 0.5])


def position_demo(t=T_DEMO):
    mj, bump, kick = _profiles(t)
    return (
        Y0_D
        + np.outer(mj, G_D - Y0_D)
        + np.outer(bump, [0.05, 0.08, -0.04])
        + np.outer(kick, [0.1, -0.05, 0.2])
    )


Q_BASE = _unit([0.8, 0.2, -0.4, 0.4])


def orientation_demo(phi1, t=T_DEMO):
    """Q(t) = exp(φ(t)/2) ⊗ Q_base with a smooth rotation-vector curve φ from 0 to φ1."""
    mj, bump, kick = _profiles(t)
    phi = np.outer(mj, phi1) + np.outer(bump, [0.1, 0.15, -0.2]) + np.outer(kick, [-0.2, 0.3, 0.1])
    return np.array([quat_mul(quat_exp(0.5 * p), Q_BASE) for p in phi])


PHI_SHORT = np.array([0.6, -0.5, 0.9])  # ~1.2 rad
PHI_LONG = 1.4 * math.pi * _unit([0.4, -0.5, 0.77])  # more than half a turn


def fitted_position(formulation, train="lwr"):
    eng = PositionEngine(params(N_KERNELS, ALPHA_Z, BETA_Z, ALPHA_X, formulation, train))
    eng.fit(T_DEMO, position_demo())
    return eng


def fitted_orientation(formulation, phi1=PHI_SHORT, train="lwr"):
    eng = OrientationEngine(params(N_KERNELS, ALPHA_Z, BETA_Z, ALPHA_X, formulation, train))
    eng.fit(T_DEMO, orientation_demo(phi1))
    return eng


def u_curve(tau, dt, k_steps, integrator):
    """math.md §8 bio: τ²ü + α_zτu̇ + α_zβ_zu = α_zβ_z x, u(0) = 1, u̇(0) = 0, same scheme."""

    def acc(u, v, x):  # τ v̇ with v = τ u̇
        return ALPHA_Z * BETA_Z * (x - u) - ALPHA_Z * v

    u, v, x = 1.0, 0.0, 1.0
    out = [u]
    for _ in range(k_steps):
        xh = x * math.exp(-ALPHA_X * dt / (2 * tau))
        x1 = x * math.exp(-ALPHA_X * dt / tau)
        if integrator == "euler":
            u, v = u + dt / tau * v, v + dt / tau * acc(u, v, x)
        else:
            k1 = (v / tau, acc(u, v, x) / tau)
            k2 = ((v + dt / 2 * k1[1]) / tau, acc(u + dt / 2 * k1[0], v + dt / 2 * k1[1], xh) / tau)
            k3 = ((v + dt / 2 * k2[1]) / tau, acc(u + dt / 2 * k2[0], v + dt / 2 * k2[1], xh) / tau)
            k4 = ((v + dt * k3[1]) / tau, acc(u + dt * k3[0], v + dt * k3[1], x1) / tau)
            u = u + dt / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
            v = v + dt / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
        x = x1
        out.append(u)
    return np.array(out)


def _assert_close_rel(a, b, rtol):
    scale = max(1.0, float(np.max(np.abs(b))))
    err = float(np.max(np.abs(a - b)))
    assert err <= rtol * scale, f"max error {err:.3e} > {rtol * scale:.3e}"


# --------------------------------------------------------------------------------------------
# math.md §8, position
# --------------------------------------------------------------------------------------------
NEW_STARTS_GOALS = [
    (np.array([-0.3, 0.5, 0.1]), np.array([0.4, 0.9, -0.6])),
    (np.array([1.0, -1.0, 0.5]), np.array([0.2, -1.3, 0.6])),  # reverses x
]


@pytest.mark.parametrize("formulation", FORMULATIONS)
@pytest.mark.parametrize("integrator", INTEGRATORS)
@pytest.mark.parametrize("initial_velocity", ["zero", "demo"])
@pytest.mark.parametrize("case", range(len(NEW_STARTS_GOALS)))
def test_spec8_position(formulation, integrator, initial_velocity, case):
    eng = fitted_position(formulation)
    y0, g = NEW_STARTS_GOALS[case]
    tau = 1.3 * eng.tau_demo
    rotation = ("workbench", np.array([0.0, 0.0, 1.0]), None, None) if case else None
    kw = opts(
        dt=DT,
        tau=tau,
        rotation="free" if rotation is None else rotation,
        integrator=integrator,
        initial_velocity=initial_velocity,
    )
    _, r, r_vel, _, _ = eng.rollout(Y0_D, G_D, kw)
    t, y, vel, _, _ = eng.rollout(y0, g, kw)
    delta_d = G_D - Y0_D
    if formulation == "global":
        n_d = delta_d / np.linalg.norm(delta_d)
        n = (g - y0) / np.linalg.norm(g - y0)
        m = np.linalg.norm(g - y0) / np.linalg.norm(delta_d) * scaling_rotation(n_d, n, rotation)
        expected = y0 + (r - Y0_D) @ m.T
        expected_vel = r_vel @ m.T
    elif formulation == "original":
        s = (g - y0) / delta_d
        expected = y0 + s * (r - Y0_D)
        expected_vel = s * r_vel
    else:
        u = u_curve(tau, DT, len(t) - 1, integrator)
        expected = r + (g - G_D) - u[:, None] * ((g - y0) - delta_d)
        expected_vel = None
    assert np.array_equal(y[0], y0)
    _assert_close_rel(y, expected, IDENTITY_RTOL)
    if expected_vel is not None:
        _assert_close_rel(vel, expected_vel, IDENTITY_RTOL)


@pytest.mark.slow
@pytest.mark.parametrize("formulation", FORMULATIONS)
def test_generalisations_converge_to_the_goal(formulation):
    eng = fitted_position(formulation)
    for y0, g in NEW_STARTS_GOALS:
        _, y, vel, _, _ = eng.rollout(y0, g, opts(dt=DT, duration=5 * eng.duration_demo))
        assert np.linalg.norm(y[-1] - g) < 1e-3 * np.linalg.norm(g - y0)
        assert np.linalg.norm(vel[-1]) < 1e-2
    oeng = fitted_orientation(formulation)
    for q0, qg in ORI_CASES:
        _, quat, omega, _, _, e = oeng.rollout(q0, qg, opts(dt=DT, duration=5 * oeng.duration_demo))
        assert np.linalg.norm(e[-1]) < 1e-3 * np.linalg.norm(e[0])
        assert abs(abs(quat[-1] @ qg) - 1) < 1e-6 and np.linalg.norm(omega[-1]) < 1e-2


# --------------------------------------------------------------------------------------------
# math.md §8, orientation
# --------------------------------------------------------------------------------------------
def _short_error(q_goal, q_start):
    p = quat_mul(q_goal, quat_conj(q_start))
    sigma = 1.0 if p[0] >= 0 else -1.0
    return sigma, 2 * quat_log(sigma * p)


ORI_CASES = [
    (_unit([0.2, 0.9, 0.3, -0.2]), _unit([-0.5, 0.4, 0.6, 0.45])),
    (_unit([0.9, -0.1, 0.3, 0.2]), _unit([0.85, 0.35, 0.2, -0.3])),
]


@pytest.mark.parametrize("formulation", FORMULATIONS)
@pytest.mark.parametrize("integrator", INTEGRATORS)
@pytest.mark.parametrize("initial_velocity", ["zero", "demo"])
@pytest.mark.parametrize("case", range(len(ORI_CASES)))
def test_spec8_orientation(formulation, integrator, initial_velocity, case):
    eng = fitted_orientation(formulation)
    q0, qg = ORI_CASES[case]
    tau = 0.8 * eng.tau_demo
    rotation = ("workbench", np.array([0.0, 0.0, 1.0]), None, None) if case else None
    kw = opts(
        dt=DT,
        tau=tau,
        rotation="free" if rotation is None else rotation,
        integrator=integrator,
        initial_velocity=initial_velocity,
    )
    _, _, _, _, _, e_r = eng.rollout(eng.demo_start, eng.demo_goal, kw)
    t, quat, _, _, _, e = eng.rollout(q0, qg, kw)
    e0d = eng.demo_initial_error
    sigma, e0 = _short_error(qg, q0)
    assert np.allclose(e_r[0], e0d, rtol=0, atol=1e-15)
    assert np.allclose(e[0], e0, rtol=0, atol=1e-15)
    if formulation == "global":
        m = (
            np.linalg.norm(e0)
            / np.linalg.norm(e0d)
            * scaling_rotation(_unit(e0d), _unit(e0), rotation)
        )
        expected = e_r @ m.T
    elif formulation == "original":
        expected = (e0 / e0d) * e_r
    else:
        u = u_curve(tau, DT, len(t) - 1, integrator)
        expected = e_r + u[:, None] * (e0 - e0d)
    _assert_close_rel(e, expected, IDENTITY_RTOL)
    # The output is exp(−e/2) ⊗ σQ_g, starts at Q₀ in the caller's sign, is sign-continuous.
    rebuilt = np.array([quat_mul(quat_exp(-0.5 * ek), sigma * qg) for ek in e])
    assert np.allclose(quat, rebuilt, rtol=0, atol=1e-15)
    assert np.allclose(quat[0], q0, rtol=0, atol=1e-15)
    assert np.all(np.sum(quat[1:] * quat[:-1], axis=1) > 0)


def test_spec8_orientation_long_branch():
    """The identity also holds on the long branch (||e_Q,0|| > π for the new start and goal)."""
    eng = fitted_orientation("global", PHI_LONG)
    assert np.linalg.norm(eng.demo_initial_error) > math.pi
    q0 = Q_BASE
    qg = quat_mul(quat_exp(0.5 * 1.2 * math.pi * _unit([0.1, 0.9, -0.3])), Q_BASE)
    euler = opts(dt=DT, integrator="euler")
    _, _, _, _, _, e_r = eng.rollout(eng.demo_start, eng.demo_goal, euler)
    _, quat, _, _, _, e = eng.rollout(q0, qg, euler)
    assert np.linalg.norm(e[0]) > math.pi  # the demo went the long way, so does the execution
    e0d = eng.demo_initial_error
    m = np.linalg.norm(e[0]) / np.linalg.norm(e0d) * scaling_rotation(_unit(e0d), _unit(e[0]), None)
    _assert_close_rel(e, e_r @ m.T, IDENTITY_RTOL)
    assert np.allclose(quat[0], q0, atol=1e-15)


# --------------------------------------------------------------------------------------------
# Reproduction, bio's initial acceleration, convergence
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("formulation", FORMULATIONS)
@pytest.mark.parametrize("train, rel", [("lwr", REPRO_LWR_REL), ("ls", REPRO_LS_REL)])
def test_position_reproduces_demo(formulation, train, rel):
    eng = fitted_position(formulation, train)
    dt = T_DEMO[1] - T_DEMO[0]
    t, pos, _, _, _ = eng.rollout(Y0_D, G_D, opts(dt=dt, integrator="rk4", initial_velocity="demo"))
    assert len(t) == len(T_DEMO)
    err = np.max(np.linalg.norm(pos - position_demo(), axis=1))
    assert err <= rel * np.linalg.norm(G_D - Y0_D)


def _angle_between(qa, qb):
    return np.array(
        [2 * np.linalg.norm(quat_log(quat_mul(a, quat_conj(b)))) for a, b in zip(qa, qb)]
    )


@pytest.mark.parametrize("formulation", FORMULATIONS)
@pytest.mark.parametrize("phi1", [PHI_SHORT, PHI_LONG], ids=["short", "long"])
def test_orientation_reproduces_demo(formulation, phi1):
    eng = fitted_orientation(formulation, phi1)
    demo = orientation_demo(phi1)
    dt = T_DEMO[1] - T_DEMO[0]
    _, quat, omega, _, _, e = eng.rollout(demo[0], demo[-1], opts(dt=dt, initial_velocity="demo"))
    ang = _angle_between(quat, demo)
    ang = np.minimum(ang, 2 * math.pi - ang)  # q and −q are the same rotation
    assert np.max(ang) <= REPRO_ANGLE_LWR
    assert np.allclose(e[0], eng.demo_initial_error, atol=1e-15)


@pytest.mark.slow
def test_long_turn_goes_the_long_way():
    """A demo turning 1.4π reproduces by turning 1.4π, not the 0.6π short way (math.md §7
    branch)."""
    eng = fitted_orientation("global", PHI_LONG)
    demo = orientation_demo(PHI_LONG)
    assert np.linalg.norm(eng.demo_initial_error) > math.pi
    dt = 0.002
    kw = dict(duration=4 * eng.duration_demo, integrator="rk4")
    _, quat, omega, _, _, e = eng.rollout(demo[0], demo[-1], opts(dt=dt, **kw))
    travelled = np.sum(np.linalg.norm(omega, axis=1)) * dt  # total angle turned
    demo_travel = np.sum(_angle_between(demo[1:], demo[:-1]))  # ≈ 1.42π
    assert np.linalg.norm(e[0]) > math.pi
    assert abs(abs(quat[-1] @ demo[-1]) - 1) < 1e-8
    assert abs(travelled - demo_travel) < 0.05 * demo_travel
    _, _, omega_s, _, _, e_s = eng.rollout(demo[0], demo[-1], opts(dt=dt, branch="short", **kw))
    assert np.linalg.norm(e_s[0]) < math.pi
    assert np.sum(np.linalg.norm(omega_s, axis=1)) * dt < 0.8 * math.pi


def test_bio_initial_acceleration_is_independent_of_start_and_goal():
    eng = fitted_position("bio")
    tau = eng.tau_demo
    f1 = forcing_term(1.0, eng.weights, eng.centers, eng.widths)
    for y0, g in [(Y0_D, G_D)] + NEW_STARTS_GOALS:
        _, _, _, acc, _ = eng.rollout(y0, g, opts(dt=DT))
        assert np.allclose(acc[0], ALPHA_Z * BETA_Z * f1 / tau**2, rtol=1e-13, atol=1e-13)
    oeng = fitted_orientation("bio")
    f1 = forcing_term(1.0, oeng.weights, oeng.centers, oeng.widths)
    for q0, qg in [(oeng.demo_start, oeng.demo_goal)] + ORI_CASES:
        _, _, _, omega_dot, _, e = oeng.rollout(q0, qg, opts(dt=DT))
        # φ̇(0) = 0, so ω̇(0) = J_l(−e₀) φ̈(0) with φ̈(0) = −τż(0)/τ² = −α_zβ_z F(1)/τ².
        phi_ddot = jl_inv(-e[0]) @ omega_dot[0]
        assert np.allclose(phi_ddot, -ALPHA_Z * BETA_Z * f1 / tau**2, rtol=1e-12, atol=1e-12)


@pytest.mark.slow
@pytest.mark.parametrize("part", ["position", "orientation"])
def test_euler_and_rk4_converge(part):
    """Halving dt halves Euler's error and divides RK4's by ~16; both reach the same limit."""
    if part == "position":
        eng = fitted_position("global")

        def run(dt, integrator):
            o = opts(dt=dt, duration=1.5, integrator=integrator)
            out = eng.rollout([0.0, 0.1, 0.0], [0.5, -0.4, 0.3], o)
            return out[1]
    else:
        eng = fitted_orientation("global")

        def run(dt, integrator):
            out = eng.rollout(*ORI_CASES[0], opts(dt=dt, duration=1.5, integrator=integrator))
            return out[5]

    dts = [0.01, 0.005, 0.0025, 0.00125]
    sol = {(dt, m): run(dt, m) for dt in dts for m in INTEGRATORS}

    def diff(m, i):
        coarse, fine = sol[(dts[i], m)], sol[(dts[i + 1], m)]
        step = round(dts[i] / dts[-1])
        ref = sol[(dts[-1], "rk4")][::step]
        fine_on_coarse = fine[::2]
        return np.max(np.abs(coarse - ref)), np.max(np.abs(coarse - fine_on_coarse))

    e_euler = [diff("euler", i)[0] for i in range(3)]
    assert 1.6 < e_euler[0] / e_euler[1] < 2.4 and 1.6 < e_euler[1] / e_euler[2] < 2.6
    d_rk4 = [diff("rk4", i)[1] for i in range(2)]
    assert d_rk4[0] / d_rk4[1] > 10
    assert d_rk4[1] < 1e-3 * e_euler[1]


# --------------------------------------------------------------------------------------------
# Runners
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_runners_equal_rollouts(integrator):
    y0, g = NEW_STARTS_GOALS[0]
    q0, qg = ORI_CASES[0]
    eng = CartesianEngine(params(N_KERNELS, ALPHA_Z, BETA_Z, ALPHA_X, "global"))
    assert eng.fit(T_DEMO, position_demo(), orientation_demo(PHI_SHORT)) == []
    args = opts(dt=DT, tau=1.1, integrator=integrator, initial_velocity="demo")
    t, pos, vel, acc, quat, omega, omega_dot, ph, err = eng.rollout(y0, g, q0, qg, args)
    p_out = eng.position.rollout(y0, g, args)
    o_out = eng.orientation.rollout(q0, qg, args)
    for a, b in zip((t, pos, vel, acc, ph), p_out):
        assert np.array_equal(a, b)
    for a, b in zip((quat, omega, omega_dot), o_out[1:4]):
        assert np.array_equal(a, b)
    assert np.array_equal(o_out[4], ph)  # one phase
    assert np.array_equal(o_out[5], err)

    runner = eng.start(y0, g, q0, qg, args)
    buf = np.empty(20)
    first = np.concatenate(
        [runner.pos, runner.vel, runner.acc, runner.quat, runner.omega, runner.omega_dot,
         [runner.phase]]
    )  # fmt: skip
    expected = np.column_stack([pos, vel, acc, quat, omega, omega_dot, ph])
    assert np.array_equal(first, expected[0])
    for k in range(1, len(t)):
        runner.step_into(DT, buf)
        assert np.array_equal(buf, expected[k])
    assert math.isclose(runner.t, t[-1], rel_tol=1e-12)

    p_runner = eng.position.start(y0, g, args)
    o_runner = eng.orientation.start(q0, qg, args)
    pbuf, obuf = np.empty(10), np.empty(11)
    for k in range(1, 20):
        p_runner.step_into(DT, pbuf)
        o_runner.step_into(DT, obuf)
        assert np.array_equal(pbuf, expected[k, [0, 1, 2, 3, 4, 5, 6, 7, 8, 19]])
        assert np.array_equal(obuf, expected[k, 9:20])
        assert np.array_equal(o_runner.error, o_out[5][k])
    with pytest.raises(DMPError, match="out"):
        p_runner.step_into(DT, np.empty(11))
    with pytest.raises(DMPError, match="out"):
        o_runner.step_into(DT, np.empty(11, dtype=np.float32))


def test_batch_equals_loop():
    eng = fitted_position("global")
    starts = np.array([s for s, _ in NEW_STARTS_GOALS])
    goals = np.array([g for _, g in NEW_STARTS_GOALS])
    t, pos, vel, acc, ph = eng.rollout_batch(starts, goals, opts(dt=DT, integrator="euler"))
    for b in range(2):
        single = eng.rollout(starts[b], goals[b], opts(dt=DT, integrator="euler"))
        assert np.array_equal(pos[b], single[1]) and np.array_equal(acc[b], single[3])
        assert np.array_equal(ph, single[4])
    oeng = fitted_orientation("bio")
    qs = np.array([a for a, _ in ORI_CASES])
    qg = np.array([b for _, b in ORI_CASES])
    out = oeng.rollout_batch(qs, qg, opts(dt=DT))
    assert out[1].shape == (2, len(t), 4) and out[5].shape == (2, len(t), 3)
    assert np.array_equal(out[1][1], oeng.rollout(qs[1], qg[1], opts(dt=DT))[1])


@pytest.mark.parametrize("formulation", FORMULATIONS)
def test_goal_change_at_start_is_a_fresh_start(formulation):
    y0, g = NEW_STARTS_GOALS[0]
    eng = fitted_position(formulation)
    runner = eng.start(y0, G_D, opts())
    runner.set_goal(g)
    _, pos, vel, _, _ = eng.rollout(y0, g, opts(dt=DT))
    for k in range(1, 30):
        runner.step(DT)
        assert np.allclose(runner.pos, pos[k], rtol=0, atol=1e-14)
    oeng = fitted_orientation(formulation)
    q0, qg = ORI_CASES[0]
    orunner = oeng.start(q0, ORI_CASES[1][1], opts())
    orunner.set_goal(qg)
    _, quat, omega, _, _, e = oeng.rollout(q0, qg, opts(dt=DT))
    assert np.allclose(orunner.error, e[0], atol=1e-15)
    for k in range(1, 30):
        orunner.step(DT)
        assert np.allclose(orunner.quat, quat[k], rtol=0, atol=1e-13)


@pytest.mark.slow
@pytest.mark.parametrize("formulation", FORMULATIONS)
@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_goal_change_keeps_q_and_omega_continuous(formulation, integrator):
    eng = fitted_orientation(formulation)
    q0, qg = ORI_CASES[0]
    q_new = _unit([-0.1, -0.7, 0.6, -0.3])
    dt = 0.002
    runner = eng.start(q0, qg, opts(integrator=integrator))
    quats = []
    for _ in range(300):
        runner.step(dt)
        quats.append(runner.quat)
    q_before, w_before = runner.quat, runner.omega
    assert np.linalg.norm(w_before) > 0.1  # moving when the goal changes
    runner.set_goal(q_new)
    assert np.allclose(runner.quat, q_before, rtol=0, atol=CONTINUITY_TOL)
    assert np.allclose(runner.omega, w_before, rtol=0, atol=CONTINUITY_TOL)
    assert np.linalg.norm(runner.error) <= math.pi + 1e-12
    for _ in range(3000):
        runner.step(dt)
        quats.append(runner.quat)
    quats = np.array(quats)
    steps = np.linalg.norm(np.diff(quats, axis=0), axis=1)
    assert np.max(steps) < 0.01  # sign-continuous, no jump at the change
    assert abs(abs(quats[-1] @ q_new) - 1) < 1e-6


def test_position_goal_change_and_atomic_cartesian_refusal():
    eng = CartesianEngine(params(N_KERNELS, ALPHA_Z, BETA_Z, ALPHA_X, "global"))
    eng.fit(T_DEMO, position_demo(), orientation_demo(PHI_SHORT))
    y0, g = NEW_STARTS_GOALS[0]
    q0, qg = ORI_CASES[0]
    runner = eng.start(y0, g, q0, qg, opts())
    for _ in range(40):
        runner.step(DT)
    state = (runner.pos, runner.vel, runner.acc, runner.quat, runner.omega, runner.error)
    with pytest.raises(DMPError):
        runner.set_goal(y0, [0.1, 0.2, 0.3, 0.4])  # position goal at the start: refused
    after = (runner.pos, runner.vel, runner.acc, runner.quat, runner.omega, runner.error)
    for a, b in zip(state, after):
        assert np.array_equal(a, b)
    g_new = g + np.array([0.2, -0.3, 0.1])
    runner.set_goal(g_new, qg)
    assert np.array_equal(runner.pos, state[0]) and np.array_equal(runner.vel, state[1])
    assert not np.allclose(runner.acc, state[2])
    for _ in range(600):
        runner.step(DT)
    assert np.linalg.norm(runner.pos - g_new) < 1e-3
    assert abs(abs(runner.quat @ qg) - 1) < 1e-6


def test_orientation_branch_rule_and_caller_sign():
    eng = fitted_orientation("bio")
    q0, qg = ORI_CASES[0]
    for q_goal in (qg, -qg):
        for q_start in (q0, -q0):
            _, quat, _, _, _, e = eng.rollout(q_start, q_goal, opts(dt=DT))
            assert np.allclose(quat[0], q_start, atol=1e-15)  # the caller's sign
            assert np.linalg.norm(e[0]) <= math.pi
            _, quat_l, _, _, _, e_l = eng.rollout(q_start, q_goal, opts(dt=DT, branch="long"))
            assert np.linalg.norm(e_l[0]) >= math.pi
            assert np.allclose(quat_l[0], q_start, atol=1e-15)
    with pytest.raises(DMPError, match="branch"):
        eng.rollout(q0, qg, raw_opts(dt=DT, branch="demo2"))
