"""Edge cases the hardening issue lists: the half turn n = -n_d, the identity n = n_d, a workbench
normal parallel to the bisector, spatial scales from 1e-6 to 1e3, orientation demos turning more
than half a turn, 10^6-step runs, tau far from tau_d, dt from 1e-5 to 0.05, start == goal, goal
changes to the start, quaternion signs and norms, tiny rotations.

Expected values come from outside the execution under test: a reproduction rollout transformed by
a rotation built here (math.md §8), a closed-form property, or a second, differently parametrised
run.
"""

from __future__ import annotations

import numpy as np
import pytest
from helpers import Q0, QG, Y0, G, Q, T, Y, fitted, qconj, qexp, qmul

import dmpkit
from dmpkit import _constants

# -- tolerances ---------------------------------------------------------------------------------
#: math.md §8: a generalised rollout is a linear transform of the reproduction rollout, equal up to
#: round-off accumulated over a few hundred steps (observed ~1e-15); README's bar, relative to
#: the size of the compared quantity.
IDENTITY_RTOL = 1e-9
#: A rotation matrix built from unit vectors by a few products (observed ~2e-15).
ROTATION_TOL = 1e-12
#: After many time constants of the critically damped system the state sits at round-off around
#: the goal (observed |y - g| ~ 3e-15, |v| ~ 5e-14 after 10^6 steps); relative to ||g - y0||.
SETTLE_RTOL = 1e-9
#: Same rollout through inputs that differ by one rounding (a quaternion's sign, or its norm
#: before normalisation): the executions agree to a few ulps per step (observed ~1e-15).
ULP_TOL = 1e-12
#: tau -> c tau together with dt -> c dt leaves dt/tau (the only ratio the integration sees) equal
#: up to one rounding; observed bit-identical positions.
TIME_SCALING_RTOL = 1e-12
#: A demo scaled by lambda reproduces exactly lambda times the unit demo's execution (every
#: threshold of the method is relative), to round-off.
SCALE_RTOL = 1e-9
#: Reproduction at the demo's own start and goal, relative to the motion size (largest distance,
#: or turned angle): LWR with 20-30 kernels at alpha_z = 80 smooths the forcing term (observed
#: 5.3 % for the position demo, 2.9 % in angle and a 5.6 % longer turned path for the 1.6 pi demo).
REPRO_REL = 0.1
#: Euler at dt = 1e-5 vs RK4 at dt = 1e-3 (the continuous solution to ~1e-9): Euler's global
#: error is first order, observed 7.3e-6 over the 0.88 m motion; bound 1e-4 of the motion.
EULER_FINE_REL = 1e-4
#: Tiny rotations: e_Q / sigma differs between rotation scales sigma by the O(sigma) curvature of
#: log/exp, plus quaternion round-off ~1e-16 / sigma; for sigma <= 1e-5 both are below 1e-4.
TINY_ANGLE_RTOL = 1e-4

GAINS = dict(alpha_z=80.0, beta_z=20.0, alpha_x=4.61)  # the defaults conftest's models use
DT = T[1] - T[0]  # 4 ms, the demo's sampling
DELTA_D = Y[-1] - Y[0]


# -- helpers ------------------------------------------------------------------------------------
def unit(v) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


def half_turn(axis) -> np.ndarray:
    k = unit(axis)
    return 2.0 * np.outer(k, k) - np.eye(3)


def spec_free_half_turn_axis(n_d) -> np.ndarray:
    """math.md §5: k = n_d x e_j, j = argmin_j |n_d,j| (first index on ties)."""
    j = int(np.argmin(np.abs(n_d)))
    return unit(np.cross(n_d, np.eye(3)[j]))


def assert_close(actual, expected, what: str, rtol: float) -> None:
    a, b = np.asarray(actual, float), np.asarray(expected, float)
    assert a.shape == b.shape, f"{what}: shapes {a.shape} vs {b.shape}"
    scale = max(float(np.max(np.abs(b))), 1e-300)
    dev = float(np.max(np.abs(a - b)))
    assert dev <= rtol * scale, f"{what}: max deviation {dev:.3e} (scale {scale:.3e})"


def assert_proper_rotation(r) -> None:
    assert np.max(np.abs(r.T @ r - np.eye(3))) <= ROTATION_TOL
    assert abs(np.linalg.det(r) - 1.0) <= ROTATION_TOL


def angle_between(qa, qb) -> np.ndarray:
    """Rotation angle between (rows of) unit quaternions, sign-blind, accurate at small angles:
    2 atan2(|vec(qa conj(qb))|, |scalar|)."""
    d = qmul(np.asarray(qa, float), qconj(qb))
    return 2.0 * np.arctan2(np.linalg.norm(d[..., 1:], axis=-1), np.abs(d[..., 0]))


def path_angle(traj) -> float:
    """Total turned angle: integral of |omega| dt (trapezoid)."""
    w = np.linalg.norm(traj.omega, axis=1)
    return float(np.sum(0.5 * (w[1:] + w[:-1]) * np.diff(traj.t)))


def bio_u(n_samples: int, dt: float, tau: float) -> np.ndarray:
    """math.md §8's u(t) for forward Euler: tau u' = v, tau v' = a_z b_z (x - u) - a_z v."""
    az, bz, ax = GAINS["alpha_z"], GAINS["beta_z"], GAINS["alpha_x"]
    h, decay = dt / tau, np.exp(-ax * dt / tau)
    out, u, v, x = np.empty(n_samples), 1.0, 0.0, 1.0
    for k in range(n_samples):
        out[k] = u
        u, v = u + h * v, v + h * (az * bz * (x - u) - az * v)
        x *= decay
    return out


def pos(formulation="global", backend="rust"):
    return fitted("position", backend, formulation=formulation)


def ori(formulation="global", backend="rust"):
    return fitted("orientation", backend, formulation=formulation)


def turning_demo(turns: float):
    """A demo turning `turns` * pi about one axis (min-jerk), from Q0."""
    s = (T / T[-1]) ** 3 * (10 - 15 * (T / T[-1]) + 6 * (T / T[-1]) ** 2)
    axis = unit([0.3, -0.5, 0.81])
    return qmul(qexp(turns * np.pi * s[:, None] * axis / 2), Q0)


# == n = -n_d: the half turn ======================================================================
HALF_TURN_DIRS = [
    [0.5, 0.6, -0.4],  # argmin at z
    [0.0, 0.0, 1.0],  # ties between x and y: first index, e_x
    [1.0, 1.0, 0.0],  # argmin at z (exact zero)
    [-0.2, 0.9, 0.3],  # argmin at x
]


@pytest.mark.parametrize("n_d", HALF_TURN_DIRS)
def test_half_turn_rotation_in_every_mode(n_d):
    n_d = unit(n_d)
    free = dmpkit.scaling_rotation(n_d, -n_d, "free")
    assert_proper_rotation(free)
    np.testing.assert_allclose(free, half_turn(spec_free_half_turn_axis(n_d)), atol=ROTATION_TOL)
    # workbench: the axis is p_W projected on the plane perpendicular to n_d (eq. 22), angle pi
    p_w = np.array([0.3, -0.2, 1.0])
    k = unit(p_w - n_d * (n_d @ p_w))
    wb = dmpkit.scaling_rotation(n_d, -n_d, dmpkit.Workbench(p_w))
    np.testing.assert_allclose(wb, half_turn(k), atol=ROTATION_TOL)
    # planar with p_e = p_d (both perpendicular to n_d): the half turn about the plane normal
    p = unit(np.cross(n_d, [0.7, 0.1, -0.3]))
    pl = dmpkit.scaling_rotation(n_d, -n_d, dmpkit.Planar(p, demo_normal=p))
    np.testing.assert_allclose(pl, half_turn(p), atol=ROTATION_TOL)
    for r in (free, wb, pl):
        np.testing.assert_allclose(r @ n_d, -n_d, atol=ROTATION_TOL)


@pytest.mark.parametrize("mode", ["free", "workbench"])
@pytest.mark.parametrize("length", [0.3, 1.0, 2.5])
def test_half_turn_execution_is_the_turned_reproduction(mode, length):
    """goal - start = -length * (g_d - y0_d): y = y0 + s_g R (r - y0_d) with R the half turn
    built here from math.md §5 (not from the library)."""
    m = pos()
    n_d = unit(DELTA_D)
    if mode == "free":
        rotation, r = "free", half_turn(spec_free_half_turn_axis(n_d))
    else:
        p_w = np.array([0.0, 0.0, 1.0])
        rotation, r = dmpkit.Workbench(p_w), half_turn(p_w - n_d * (n_d @ p_w))
    start = np.array([0.2, -0.1, 0.4])
    goal = start - length * DELTA_D
    gen = m.rollout(start, goal, DT, rotation=rotation)
    rep = m.rollout(Y[0], Y[-1], DT)
    assert_close(gen.pos, start + length * (rep.pos - Y[0]) @ r.T, "pos", IDENTITY_RTOL)
    assert_close(gen.vel, length * rep.vel @ r.T, "vel", IDENTITY_RTOL)
    settled = m.rollout(start, goal, DT, rotation=rotation, duration=10 * T[-1])
    assert np.linalg.norm(settled.pos[-1] - goal) <= SETTLE_RTOL * np.linalg.norm(goal - start)


@pytest.mark.parametrize("mode", ["free", "workbench"])
def test_half_turn_orientation_execution(mode):
    """e_Q,0 = -lambda e_Q,0,d: e_Q(t) = lambda R e_r(t) with R the math.md §5 half turn."""
    m = ori()
    e0d = m.demo_initial_error
    lam = 0.8
    q_goal = qmul(qexp(-lam * e0d / 2), Q0)  # 2 log(Q_g (x) conj(Q0)) = -lam e0d
    n_d = unit(e0d)
    if mode == "free":
        rotation, r = "free", half_turn(spec_free_half_turn_axis(n_d))
    else:
        p_w = np.array([0.0, 0.0, 1.0])
        rotation, r = dmpkit.Workbench(p_w), half_turn(p_w - n_d * (n_d @ p_w))
    gen = m.rollout(Q0, q_goal, DT, rotation=rotation)
    rep = m.rollout(Q[0], Q[-1], DT)
    assert_close(gen.error, lam * rep.error @ r.T, "e_Q", IDENTITY_RTOL)
    # the outputs follow the error: Q(t) = exp(-e_Q(t)/2) (x) Q_g', Q_g' = exp(e_Q,0/2) (x) Q0
    q_g = qmul(qexp(gen.error[0] / 2), Q0)
    assert_close(gen.quat, qmul(qexp(-gen.error / 2), q_g), "quat", ULP_TOL)
    assert np.all(np.isfinite(gen.omega)) and np.all(np.isfinite(gen.omega_dot))


# == near n = -n_d: conditioning of the free rotation =============================================
_ND = unit([0.6, 0.3, 0.2])
_PERP = unit(np.cross(_ND, [0.0, 0.0, 1.0]))


@pytest.mark.parametrize("eps", [1e-3, 1e-6, 1e-9, 1e-11, 1e-12, 1e-13])
@pytest.mark.parametrize("sign", [1.0, -1.0])
@pytest.mark.parametrize("mode", ["workbench", "planar"])
def test_near_degenerate_directions_map_n_d_to_n(eps, sign, mode):
    """Workbench and planar R_g stay accurate arbitrarily close to n = +-n_d."""
    n = unit(sign * _ND + eps * _PERP)
    rot = (
        dmpkit.Workbench((0.1, 0.2, 1.0))
        if mode == "workbench"
        else dmpkit.Planar((0.1, 0.2, 1.0), demo_normal=(1.0, 0.0, 0.3))
    )
    for backend in ("rust", "numpy"):
        r = dmpkit.scaling_rotation(_ND, n, rot, backend=backend)
        assert_proper_rotation(r)
        assert np.linalg.norm(r @ _ND - n) <= ROTATION_TOL


@pytest.mark.parametrize("eps", [1e-3, 1e-6, 1e-9, 1e-11, 1e-12, 1e-13])
def test_free_rotation_near_parallel_is_accurate(eps):
    n = unit(_ND + eps * _PERP)
    r = dmpkit.scaling_rotation(_ND, n, "free")
    assert_proper_rotation(r)
    assert np.linalg.norm(r @ _ND - n) <= ROTATION_TOL


@pytest.mark.parametrize("eps", [1e-11, 3e-12])
def test_free_rotation_near_antiparallel_maps_n_d_to_n(eps):
    n = unit(-_ND + eps * _PERP)
    r = dmpkit.scaling_rotation(_ND, n, "free")
    assert_proper_rotation(r)
    assert np.linalg.norm(r @ _ND - n) <= _constants.CUSTOM_DIRECTION_TOL


# == n = n_d: the identity ========================================================================
@pytest.mark.parametrize("length", [1e-3, 0.5, 1.0, 40.0])
def test_identity_rotation_when_directions_agree(length):
    n_d = unit(DELTA_D)
    for rot in ("free", dmpkit.Workbench((0.3, 0.4, 1.0))):
        np.testing.assert_array_equal(
            dmpkit.scaling_rotation(DELTA_D, length * DELTA_D, rot), np.eye(3)
        )
    p = unit(np.cross(n_d, [1.0, 0.0, 0.0]))
    r = dmpkit.scaling_rotation(DELTA_D, length * DELTA_D, dmpkit.Planar(p, demo_normal=p))
    np.testing.assert_allclose(r, np.eye(3), atol=ROTATION_TOL)


@pytest.mark.parametrize(
    "rotation",
    ["free", dmpkit.Workbench((0.3, 0.4, 1.0)), "planar"],
    ids=["free", "workbench", "planar"],
)
@pytest.mark.parametrize("length", [0.2, 3.0])
def test_identity_execution_is_the_scaled_reproduction(rotation, length):
    if rotation == "planar":
        p = unit(np.cross(DELTA_D, [1.0, 0.0, 0.0]))
        rotation = dmpkit.Planar(p, demo_normal=p)
    m = pos()
    start = np.array([-1.0, 0.5, 2.0])
    gen = m.rollout(start, start + length * DELTA_D, DT, rotation=rotation)
    rep = m.rollout(Y[0], Y[-1], DT)
    assert_close(gen.pos, start + length * (rep.pos - Y[0]), "pos", IDENTITY_RTOL)
    assert_close(gen.acc, length * rep.acc, "acc", IDENTITY_RTOL)


# == workbench normal parallel to the bisector: fallback to free ==================================
@pytest.mark.parametrize("factor", [1.0, -3.0, 1e-4])
def test_workbench_normal_along_the_bisector_falls_back_to_free(factor):
    m = pos()
    start = np.array([0.1, 0.1, 0.1])
    goal = start + np.array([-0.3, 0.5, 0.6])
    n_d, n = unit(DELTA_D), unit(goal - start)
    bisector = factor * (n - n_d)
    np.testing.assert_allclose(
        dmpkit.scaling_rotation(n_d, n, dmpkit.Workbench(bisector)),
        dmpkit.scaling_rotation(n_d, n, "free"),
        atol=ROTATION_TOL,
    )
    a = m.rollout(start, goal, DT, rotation=dmpkit.Workbench(bisector))
    b = m.rollout(start, goal, DT, rotation="free")
    assert_close(a.pos, b.pos, "pos", ULP_TOL)
    # a real workbench rotation differs from the free one, so the comparison is not vacuous
    c = m.rollout(start, goal, DT, rotation=dmpkit.Workbench((0.0, 0.0, 1.0)))
    assert np.max(np.abs(c.pos - b.pos)) > 1e-3


# == spatial scale ================================================================================
@pytest.mark.parametrize("formulation", dmpkit.FORMULATIONS)
@pytest.mark.parametrize("lam", [1e-6, 1e-3, 1e3])
def test_tiny_and_huge_demos_scale_exactly(formulation, lam):
    """A demo ~1e-6 m or ~1e3 m: fitting and every rollout are lambda times the unit demo's
    (every threshold is relative), so the reproduction error is the same fraction of the size."""
    unit_m = pos(formulation)
    m = dmpkit.PositionDMP(n_kernels=unit_m.params["n_kernels"], formulation=formulation)
    m.fit(T, lam * Y)
    start, goal = np.array([0.2, -0.4, 0.1]), np.array([-0.3, 0.3, 0.5])
    rotation = dmpkit.Workbench((0, 0, 1))
    for s, g in ((Y[0], Y[-1]), (start, goal)):
        a = m.rollout(lam * s, lam * g, DT, rotation=rotation, integrator="rk4")
        b = unit_m.rollout(s, g, DT, rotation=rotation, integrator="rk4")
        for field in ("pos", "vel", "acc"):
            assert_close(getattr(a, field) / lam, getattr(b, field), field, SCALE_RTOL)
    # the reproduction error is the same fraction of the size at every scale
    errs = [
        np.max(np.linalg.norm(model.rollout(k * Y[0], k * Y[-1], DT).pos - k * Y, axis=1)) / k
        for model, k in ((m, lam), (unit_m, 1.0))
    ]
    assert errs[0] == pytest.approx(errs[1], rel=SCALE_RTOL)
    assert errs[1] < REPRO_REL * np.linalg.norm(DELTA_D)


def test_tiny_rotation_demos_are_linear_in_their_size():
    """Demos turning ~1e-6 and ~1e-5 rad: the execution scales with the demo (the small-angle
    series of math.md §1 take over), finite and without round-off blow-up."""
    s = (T / T[-1]) ** 3 * (10 - 15 * (T / T[-1]) + 6 * (T / T[-1]) ** 2)
    phi = np.outer(s, [0.8, -0.4, 0.6]) + np.outer(np.sin(np.pi * s), [0.1, 0.0, -0.1])
    runs = {}
    for sigma in (1e-6, 1e-5):
        q = qmul(qexp(sigma * phi / 2), Q0)
        m = dmpkit.OrientationDMP(n_kernels=20).fit(T, q)
        tr = m.rollout(q[0], q[-1], DT)
        assert all(np.all(np.isfinite(getattr(tr, f))) for f in ("quat", "omega", "omega_dot"))
        assert np.max(angle_between(tr.quat, q)) < REPRO_REL * sigma * np.linalg.norm(phi[-1])
        runs[sigma] = tr
    for field in ("error", "omega", "omega_dot"):
        assert_close(
            getattr(runs[1e-6], field) / 1e-6,
            getattr(runs[1e-5], field) / 1e-5,
            field,
            TINY_ANGLE_RTOL,
        )


# == orientation demos beyond half a turn =========================================================
def test_demo_turning_more_than_half_a_turn():
    q = turning_demo(1.6)
    m = dmpkit.OrientationDMP(n_kernels=30).fit(T, q)
    assert abs(np.linalg.norm(m.demo_initial_error) - 1.6 * np.pi) <= ULP_TOL * 10
    demo = m.rollout(q[0], q[-1], DT)
    long = m.rollout(q[0], q[-1], DT, branch="long")
    short = m.rollout(q[0], q[-1], DT, branch="short")
    for f in ("quat", "omega", "omega_dot", "error"):  # "demo" keeps the long way: same run
        np.testing.assert_array_equal(getattr(demo, f), getattr(long, f))
    assert np.max(angle_between(demo.quat, q)) < REPRO_REL * 1.6 * np.pi  # follows the demo
    assert np.linalg.norm(short.error[0]) == pytest.approx(0.4 * np.pi, abs=1e-12)
    assert 1.6 * np.pi <= path_angle(demo) < 1.6 * np.pi * (1 + REPRO_REL)  # the long way
    assert 0.4 * np.pi <= path_angle(short) < 0.4 * np.pi * (1 + REPRO_REL)
    for branch in ("demo", "short"):
        tr = m.rollout(q[0], q[-1], DT, branch=branch, duration=10 * T[-1])
        assert angle_between(tr.quat[-1], q[-1]) <= SETTLE_RTOL
        assert np.linalg.norm(tr.error[-1]) <= SETTLE_RTOL
        assert np.linalg.norm(tr.omega[-1]) <= SETTLE_RTOL


@pytest.mark.parametrize("formulation", dmpkit.FORMULATIONS)
def test_long_and_short_branches_on_a_short_demo(formulation):
    """For a demo below half a turn: `demo` = `short`; `long` starts 2 pi - theta away along the
    opposite axis, turns further, and still ends at the goal."""
    m = ori(formulation)
    q0, qg = Q0, qmul(qexp(np.array([0.4, -0.9, 0.7]) / 2), Q0)
    kw = dict(duration=8 * T[-1])
    short, long, demo = (m.rollout(q0, qg, DT, branch=b, **kw) for b in ("short", "long", "demo"))
    np.testing.assert_array_equal(demo.quat, short.quat)
    th_s, th_l = np.linalg.norm(short.error[0]), np.linalg.norm(long.error[0])
    assert th_s + th_l == pytest.approx(2 * np.pi, abs=ULP_TOL)
    assert unit(short.error[0]) @ unit(long.error[0]) == pytest.approx(-1.0, abs=ULP_TOL)
    np.testing.assert_allclose(long.quat[0], q0, atol=ULP_TOL)
    assert th_l <= path_angle(long) and th_s <= path_angle(short) < th_l
    for tr in (short, long):
        assert angle_between(tr.quat[-1], qg) <= SETTLE_RTOL
        assert np.linalg.norm(tr.error[-1]) <= SETTLE_RTOL


# == very long runs ===============================================================================
N_STEPS = 10**6


@pytest.mark.parametrize("formulation", dmpkit.FORMULATIONS)
def test_million_step_position_runner_settles(formulation):
    run = pos(formulation).start(Y0, G)
    for _ in range(N_STEPS):
        run.step(1e-3)
    assert run.t == pytest.approx(N_STEPS * 1e-3, rel=1e-9)
    assert np.all(np.isfinite(run.pos)) and np.all(np.isfinite(run.acc))
    size = np.linalg.norm(G - Y0)
    assert np.linalg.norm(run.pos - G) <= SETTLE_RTOL * size
    assert np.linalg.norm(run.vel) <= SETTLE_RTOL * size
    assert run.phase == pytest.approx(0.0, abs=1e-300)


def test_million_step_rollout_settles():
    tr = pos().rollout(Y0, G, 1e-3, duration=N_STEPS * 1e-3, integrator="rk4")
    assert len(tr.t) == N_STEPS + 1
    assert all(np.all(np.isfinite(getattr(tr, f))) for f in ("pos", "vel", "acc", "phase"))
    size = np.linalg.norm(G - Y0)
    assert np.max(np.linalg.norm(tr.pos[N_STEPS // 2 :] - G, axis=1)) <= SETTLE_RTOL * size


@pytest.mark.slow
def test_million_step_orientation_and_cartesian_runners_settle():
    runs = [ori().start(Q0, QG), fitted("cartesian", "rust").start(Y0, G, Q0, QG)]
    for run in runs:
        for _ in range(N_STEPS):
            run.step(1e-3)
        assert np.all(np.isfinite(run.quat)) and np.all(np.isfinite(run.omega_dot))
        assert angle_between(run.quat, QG) <= SETTLE_RTOL
        assert np.linalg.norm(run.error) <= SETTLE_RTOL
        assert np.linalg.norm(run.omega) <= SETTLE_RTOL
    assert np.linalg.norm(runs[1].pos - G) <= SETTLE_RTOL * np.linalg.norm(G - Y0)


# == tau far from tau_d ===========================================================================
@pytest.mark.parametrize("c", [0.01, 0.05, 20.0, 100.0])
def test_time_scaling_is_exact(c):
    """Execution with tau = c tau_d and dt = c dt_0 is the tau_d execution slowed by c:
    positions equal, velocities / c, accelerations / c^2 (math.md §7: only dt/tau is integrated)."""
    tau_d = pos().tau_demo
    for integrator in ("euler", "rk4"):
        a = pos().rollout(Y0, G, DT, integrator=integrator)
        b = pos().rollout(Y0, G, c * DT, tau=c * tau_d, integrator=integrator)
        assert len(a.t) == len(b.t)
        assert_close(b.t / c, a.t, "t", TIME_SCALING_RTOL)
        assert_close(b.pos, a.pos, "pos", TIME_SCALING_RTOL)
        assert_close(b.vel * c, a.vel, "vel", TIME_SCALING_RTOL)
        assert_close(b.acc * c**2, a.acc, "acc", TIME_SCALING_RTOL)
        assert_close(b.phase, a.phase, "phase", TIME_SCALING_RTOL)
        oa = ori().rollout(Q0, QG, DT, integrator=integrator)
        ob = ori().rollout(Q0, QG, c * DT, tau=c * tau_d, integrator=integrator)
        assert_close(ob.quat, oa.quat, "quat", TIME_SCALING_RTOL)
        assert_close(ob.omega * c, oa.omega, "omega", TIME_SCALING_RTOL)
        assert_close(ob.omega_dot * c**2, oa.omega_dot, "omega_dot", TIME_SCALING_RTOL)


@pytest.mark.parametrize("factor", [0.05, 20.0])
@pytest.mark.parametrize("formulation", dmpkit.FORMULATIONS)
def test_tau_far_from_tau_demo_with_the_default_dt(factor, formulation):
    """tau = 0.05 tau_d and 20 tau_d at dt = 2 ms: finite, K = round(tau/dt), settles at the
    goal after ten time constants. (0.05 tau_d keeps dt/tau inside Euler's stability bound for
    alpha_z = 80; a smaller tau is refused with the largest stable dt.)"""
    m = pos(formulation)
    tau = factor * m.tau_demo
    tr = m.rollout(Y0, G, 0.002, tau=tau)
    assert len(tr.t) == int(np.floor(tau / 0.002 + 0.5)) + 1
    assert np.all(np.isfinite(tr.pos))
    settled = m.rollout(Y0, G, 0.002, tau=tau, duration=10 * tau)
    assert np.linalg.norm(settled.pos[-1] - G) <= SETTLE_RTOL * np.linalg.norm(G - Y0)
    otr = ori(formulation).rollout(Q0, QG, 0.002, tau=tau, duration=10 * tau)
    assert np.all(np.isfinite(otr.omega)) and angle_between(otr.quat[-1], QG) <= SETTLE_RTOL


# == dt extremes and long durations ===============================================================
@pytest.mark.parametrize("dt", [1e-5, 0.05])
@pytest.mark.parametrize("integrator", ["euler", "rk4"])
@pytest.mark.parametrize("formulation", dmpkit.FORMULATIONS)
def test_extreme_dt_stays_finite(dt, integrator, formulation):
    tr = pos(formulation).rollout(Y0, G, dt, integrator=integrator)
    otr = ori(formulation).rollout(Q0, QG, dt, integrator=integrator)
    assert all(np.all(np.isfinite(getattr(tr, f))) for f in ("pos", "vel", "acc"))
    assert all(np.all(np.isfinite(getattr(otr, f))) for f in ("quat", "omega", "omega_dot"))
    np.testing.assert_allclose(np.linalg.norm(otr.quat, axis=1), 1.0, atol=ULP_TOL)
    if dt == 0.05:  # 24 steps per demo; still converges to the goal
        long = pos(formulation).rollout(Y0, G, dt, integrator=integrator, duration=20 * T[-1])
        assert np.linalg.norm(long.pos[-1] - G) <= SETTLE_RTOL * np.linalg.norm(G - Y0)


def test_fine_euler_converges_to_rk4_at_first_order():
    m = pos()
    ref = m.rollout(Y0, G, 1e-3, integrator="rk4")
    size = np.linalg.norm(G - Y0)
    errs = []
    for dt in (1e-4, 1e-5):
        tr = m.rollout(Y0, G, dt, duration=T[-1])
        stride = int(round(1e-3 / dt))
        errs.append(np.max(np.linalg.norm(tr.pos[::stride] - ref.pos, axis=1)) / size)
    assert errs[1] < EULER_FINE_REL
    assert 8.0 < errs[0] / errs[1] < 12.0  # first order: 10x smaller dt, 10x smaller error


@pytest.mark.parametrize("formulation", dmpkit.FORMULATIONS)
def test_duration_much_longer_than_the_demo_settles(formulation):
    tr = pos(formulation).rollout(Y0, G, DT, duration=20 * T[-1], integrator="rk4")
    size = np.linalg.norm(G - Y0)
    assert np.linalg.norm(tr.pos[-1] - G) <= SETTLE_RTOL * size
    assert np.linalg.norm(tr.vel[-1]) <= SETTLE_RTOL * size
    assert np.linalg.norm(tr.acc[-1]) <= SETTLE_RTOL * size
    otr = ori(formulation).rollout(Q0, QG, DT, duration=20 * T[-1])
    assert np.linalg.norm(otr.error[-1]) <= SETTLE_RTOL
    assert np.linalg.norm(otr.omega[-1]) <= SETTLE_RTOL


# == start == goal ================================================================================
def test_original_start_equal_goal_stays_at_the_start():
    """`original` with g = y0: every coordinate's forcing is diag(0) F = 0 and the state starts
    at rest on the goal, so nothing moves (exactly)."""
    tr = pos("original").rollout(Y0, Y0, DT)
    np.testing.assert_array_equal(tr.pos, np.broadcast_to(Y0, tr.pos.shape))
    assert not np.any(tr.vel) and not np.any(tr.acc)
    otr = ori("original").rollout(Q0, Q0, DT)
    np.testing.assert_allclose(otr.quat, np.broadcast_to(Q0, otr.quat.shape), atol=ULP_TOL)
    assert not np.any(otr.omega)


def test_original_one_shared_coordinate_follows_spec8_in_the_others():
    m = pos("original")
    goal = np.array([0.5, Y0[1], -0.6])  # g_y = y0_y: that coordinate's forcing is zero
    gen = m.rollout(Y0, goal, DT)
    rep = m.rollout(Y[0], Y[-1], DT)
    np.testing.assert_array_equal(gen.pos[:, 1], Y0[1])
    scale = (goal - Y0) / DELTA_D
    assert_close(gen.pos, Y0 + (rep.pos - Y[0]) * scale, "pos", IDENTITY_RTOL)


def test_bio_start_equal_goal_moves_and_returns():
    """`bio` does not scale the forcing: with g = y0 it still performs the demo's bump and comes
    back; math.md §8: y = r + (g - g_d) + u(t) (g_d - y0_d)."""
    m = pos("bio")
    gen = m.rollout(Y0, Y0, DT)
    rep = m.rollout(Y[0], Y[-1], DT)
    u = bio_u(len(gen.t), DT, m.tau_demo)
    assert_close(gen.pos, rep.pos + (Y0 - Y[-1]) + np.outer(u, DELTA_D), "pos", IDENTITY_RTOL)
    assert np.max(np.linalg.norm(gen.pos - Y0, axis=1)) > 0.01  # it does move
    back = m.rollout(Y0, Y0, DT, duration=10 * T[-1])
    assert np.linalg.norm(back.pos[-1] - Y0) <= SETTLE_RTOL * np.linalg.norm(DELTA_D)
    o = ori("bio")
    otr = o.rollout(Q0, Q0, DT, duration=10 * T[-1])
    orep = o.rollout(Q[0], Q[-1], DT, duration=10 * T[-1])
    u = bio_u(len(otr.t), DT, o.tau_demo)
    assert_close(otr.error, orep.error - np.outer(u, o.demo_initial_error), "e_Q", IDENTITY_RTOL)
    assert angle_between(otr.quat[-1], Q0) <= SETTLE_RTOL


def test_global_refuses_start_equal_goal_everywhere():
    m, o, c = pos(), ori(), fitted("cartesian", "rust")
    calls = [
        lambda: m.rollout(Y0, Y0, DT),
        lambda: m.start(Y0, Y0),
        lambda: m.rollout_batch(np.stack([Y0, Y0]), np.stack([G, Y0]), DT),
        lambda: o.rollout(Q0, Q0, DT),
        lambda: o.rollout(Q0, -Q0, DT),  # the same rotation in the other sign
        lambda: o.rollout(Q0, 2.5 * Q0, DT),
        lambda: o.start(Q0, Q0),
        lambda: o.rollout_batch(np.stack([Q0, Q0]), np.stack([QG, -Q0]), DT),
        lambda: c.rollout(Y0, Y0, Q0, QG, DT),
        lambda: c.rollout(Y0, G, Q0, Q0, DT),
        lambda: c.start(Y0, G, Q0, -Q0),
    ]
    for call in calls:
        with pytest.raises(dmpkit.DMPError, match="goal equals the new start"):
            call()


def test_global_refusal_threshold_is_relative():
    """math.md §7: ||g - y0|| <= 1e-6 ||g_d - y0_d|| is refused; just above, the execution is the
    tiny scaled reproduction."""
    m = pos()
    with pytest.raises(dmpkit.DMPError):
        m.rollout(Y0, Y0 + 0.5e-6 * DELTA_D, DT)
    lam = 2e-6
    gen = m.rollout(Y0, Y0 + lam * DELTA_D, DT)
    rep = m.rollout(Y[0], Y[-1], DT)
    assert_close(gen.pos - Y0, lam * (rep.pos - Y[0]), "pos", IDENTITY_RTOL)


# == goal change to the start =====================================================================
def _state(run) -> dict:
    names = [
        n for n in ("pos", "vel", "acc", "quat", "omega", "omega_dot", "error") if hasattr(run, n)
    ]
    out = {n: np.array(getattr(run, n), copy=True) for n in names}
    out["phase"], out["t"] = run.phase, run.t
    for part in ("position", "orientation"):
        if hasattr(run, part):
            out[part + ".goal"] = np.array(getattr(run, part).goal, copy=True)
    if hasattr(run, "goal"):
        out["goal"] = np.array(run.goal, copy=True)
    return out


def _assert_same_state(a: dict, b: dict) -> None:
    assert a.keys() == b.keys()
    for k in a:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)


@pytest.mark.parametrize(
    "kind, make, bad_goal",
    [
        ("position", lambda: pos().start(Y0, G), (Y0,)),
        ("orientation", lambda: ori().start(Q0, QG), (Q0,)),
        ("orientation_sign", lambda: ori().start(Q0, QG), (-3.0 * Q0,)),
        ("cartesian_pos", lambda: fitted("cartesian", "rust").start(Y0, G, Q0, QG), (Y0, QG)),
        (
            "cartesian_ori",
            lambda: fitted("cartesian", "rust").start(Y0, G, Q0, QG),
            (G + 0.1, Q0),
        ),
        (
            "cartesian_pos_new_ori",
            lambda: fitted("cartesian", "rust").start(Y0, G, Q0, QG),
            (Y0, qmul(qexp([0.0, 0.0, 0.4]), QG)),
        ),
    ],
)
def test_global_goal_change_to_the_start_is_refused_and_harmless(kind, make, bad_goal):
    """The refusal leaves the runner exactly as it was (both parts of a Cartesian runner), and it
    keeps stepping exactly like a runner that never saw the call."""
    run, fresh = make(), make()
    for _ in range(60):
        run.step(DT)
        fresh.step(DT)
    before = _state(run)
    with pytest.raises(dmpkit.DMPError, match="goal equals the new start"):
        run.set_goal(*bad_goal)
    _assert_same_state(_state(run), before)
    for _ in range(100):
        run.step(DT)
        fresh.step(DT)
    _assert_same_state(_state(run), _state(fresh))


@pytest.mark.parametrize("formulation", ["original", "bio"])
def test_goal_change_to_the_start_is_allowed_for_original_and_bio(formulation):
    run = pos(formulation).start(Y0, G)
    for _ in range(60):
        run.step(DT)
    run.set_goal(Y0)
    for _ in range(3000):
        run.step(DT)
    assert np.linalg.norm(run.pos - Y0) <= SETTLE_RTOL * np.linalg.norm(G - Y0)


# == quaternion signs and norms ===================================================================
@pytest.mark.parametrize("formulation", dmpkit.FORMULATIONS)
@pytest.mark.parametrize("branch", ["demo", "long"])
def test_opposite_quaternion_signs_give_the_same_rotations(formulation, branch):
    """+-Q0 and +-Q_g are the same rotations: the output is the same up to its sign, which is the
    caller's start sign (Q(0) = Q0 exactly), and omega, omega_dot, e_Q are identical."""
    m = ori(formulation)
    q0, qg = Q0, qmul(qexp(np.array([0.9, 0.3, -0.5]) / 2), Q0)
    ref = m.rollout(q0, qg, DT, branch=branch)
    for s0 in (1.0, -1.0):
        for sg in (1.0, -1.0):
            tr = m.rollout(s0 * q0, sg * qg, DT, branch=branch)
            assert_close(tr.quat, s0 * ref.quat, "quat", ULP_TOL)
            for f in ("omega", "omega_dot", "error"):
                assert_close(getattr(tr, f), getattr(ref, f), f, ULP_TOL)
    batch = m.rollout_batch(np.stack([q0, -q0]), np.stack([-qg, qg]), DT, branch=branch)
    assert_close(batch.quat[1], -ref.quat, "batch quat", ULP_TOL)
    assert_close(batch.omega[0], ref.omega, "batch omega", ULP_TOL)


def test_sign_flipped_demo_is_the_same_demo():
    flipped = Q * np.where(np.arange(len(Q)) % 3 == 0, -1.0, 1.0)[:, None]
    a = ori().rollout(Q0, QG, DT)
    b = dmpkit.OrientationDMP(n_kernels=20).fit(T, flipped).rollout(Q0, QG, DT)
    for f in ("quat", "omega", "omega_dot", "error"):
        assert_close(getattr(b, f), getattr(a, f), f, ULP_TOL)


def test_unnormalised_quaternions_equal_normalised_ones():
    """Inputs scaled by 3.7 (and the demo by a different factor per sample) are normalised
    before use: fit, rollout, batch, runner and the Cartesian model all give the same result."""
    rng = np.random.default_rng(4)
    scales = rng.uniform(0.2, 6.0, len(Q))[:, None]
    qg = qmul(qexp(np.array([-0.5, 0.8, 0.2]) / 2), Q0)
    clean = dmpkit.OrientationDMP(n_kernels=20).fit(T, Q)
    dirty = dmpkit.OrientationDMP(n_kernels=20).fit(T, scales * Q)
    a, b = clean.rollout(Q0, qg, DT), dirty.rollout(3.7 * Q0, 3.7 * qg, DT)
    for f in ("quat", "omega", "omega_dot", "error"):
        assert_close(getattr(b, f), getattr(a, f), f, ULP_TOL)
    np.testing.assert_allclose(np.linalg.norm(b.quat, axis=1), 1.0, atol=ULP_TOL)
    batch = dirty.rollout_batch(3.7 * np.stack([Q0, qg]), np.stack([qg, 0.01 * Q0]), DT)
    assert_close(batch.quat[0], a.quat, "batch", ULP_TOL)
    run_a, run_b = clean.start(Q0, qg), dirty.start(3.7 * Q0, 3.7 * qg)
    for _ in range(100):
        run_a.step(DT)
        run_b.step(DT)
    assert_close(run_b.quat, run_a.quat, "runner", ULP_TOL)
    run_a.set_goal(QG)
    run_b.set_goal(3.7 * QG)
    run_a.step(DT)
    run_b.step(DT)
    assert_close(run_b.omega, run_a.omega, "runner after set_goal", ULP_TOL)
    c_clean = dmpkit.CartesianDMP(n_kernels=20).fit(T, Y, Q)
    c_dirty = dmpkit.CartesianDMP(n_kernels=20).fit(T, Y, scales * Q)
    ca = c_clean.rollout(Y0, G, Q0, qg, DT)
    cb = c_dirty.rollout(Y0, G, 3.7 * Q0, 3.7 * qg, DT)
    assert_close(cb.quat, ca.quat, "cartesian", ULP_TOL)
    assert_close(cb.pos, ca.pos, "cartesian pos", ULP_TOL)
