"""Closed-loop execution of orientation and Cartesian runners (docs/math.md §11), on both
backends."""

from __future__ import annotations

import numpy as np
import pytest

import dmpkit

#: Rust vs NumPy reference: the same formulas in a different order (observed ~1e-13).
PARITY_RTOL = 1e-9
DT = 0.002
BACKENDS = ("rust", "numpy")


def demo(n: int = 501):
    t = np.linspace(0.0, 1.0, n)
    s = t**3 * (10 - 15 * t + 6 * t**2)
    y = np.stack([s, 0.5 * s, 0.2 * np.sin(np.pi * s) + 0.1 * s], axis=1)
    ang = 1.2 * s
    axis = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    q = np.hstack([np.cos(ang / 2)[:, None], np.sin(ang / 2)[:, None] * axis])
    return t, y, q


def close(a, b, rtol=PARITY_RTOL):
    a, b = np.asarray(a), np.asarray(b)
    scale = max(1.0, float(np.abs(b).max()))
    assert np.abs(a - b).max() <= rtol * scale, np.abs(a - b).max()


def ori_model(backend):
    t, _, q = demo()
    return dmpkit.OrientationDMP(n_kernels=30, backend=backend).fit(t, q), q


def cart_model(backend):
    t, y, q = demo()
    return dmpkit.CartesianDMP(n_kernels=30, backend=backend).fit(t, y, q), y, q


def turned(q, angle, axis=(0.0, 0.0, 1.0)):
    axis = np.asarray(axis) / np.linalg.norm(axis)
    r = np.concatenate([[np.cos(angle / 2)], np.sin(angle / 2) * axis])
    w1, v1, w2, v2 = r[0], r[1:], q[0], q[1:]
    return np.concatenate([[w1 * w2 - v1 @ v2], w1 * v2 + w2 * v1 + np.cross(v1, v2)])


def ori_samples(run):
    return np.concatenate([run.quat, run.omega, run.omega_dot, run.error, [run.phase]])


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("integrator", ["euler", "rk4"])
def test_orientation_own_state_fed_back_is_the_open_loop_run(backend, integrator):
    dmp, q = ori_model(backend)
    qg = turned(q[-1], 0.3)
    traj = dmp.rollout(q[0], qg, dt=DT, integrator=integrator)
    run = dmp.start(q[0], qg, integrator=integrator)
    for k in range(1, len(traj.t)):
        run.step(DT, q=run.quat, omega=run.omega)
        assert np.array_equal(run.quat, traj.quat[k])
        assert np.array_equal(run.omega, traj.omega[k])
        assert np.array_equal(run.omega_dot, traj.omega_dot[k])


@pytest.mark.parametrize("integrator", ["euler", "rk4"])
def test_orientation_feedback_coupling_phase_stop_and_goal_filter_match_the_reference(integrator):
    rng = np.random.default_rng(5)
    noise = rng.normal(0.0, 2e-3, (300, 4, 3))
    rows = []
    for backend in BACKENDS:
        dmp, q = ori_model(backend)
        run = dmp.start(q[0], q[-1], integrator=integrator, phase_stop=200.0, goal_filter=10.0)
        out = []
        for k in range(300):
            if k == 100:
                run.set_goal(turned(q[-1], 0.4, (1.0, 0.0, 0.0)))
            kw = {"actual_q": turned(run.quat, 0.02 + noise[k, 0, 0])}
            if k % 3 == 0:
                kw["q"] = turned(run.quat, noise[k, 1, 0], noise[k, 1] + [0, 0, 1])
            if k % 4 == 0:
                kw["omega"] = run.omega + noise[k, 2]
            if k % 2 == 0:
                kw["coupling"] = 20.0 * noise[k, 3]
            run.step(DT, **kw)
            out.append(np.concatenate([ori_samples(run), run.current_goal, run.goal]))
        rows.append(np.array(out))
    close(rows[0], rows[1])


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_held_orientation_waits(backend):
    dmp, q = ori_model(backend)
    run = dmp.start(q[0], q[-1], phase_stop=1e4)
    for _ in range(500):
        run.step(DT, actual_q=q[0])
    assert run.phase > 0.5
    free = dmp.start(q[0], q[-1])
    for _ in range(500):
        free.step(DT)
    assert free.phase < 0.02


@pytest.mark.parametrize("backend", BACKENDS)
def test_the_orientation_goal_filter_moves_along_the_geodesic(backend):
    dmp, q = ori_model(backend)
    run = dmp.start(q[0], q[-1], goal_filter=20.0)
    old = run.current_goal
    new = turned(q[-1], 0.5, (0.0, 1.0, 0.0))
    run.set_goal(new)
    assert np.array_equal(run.current_goal, old)  # nothing moves before a step
    from dmpkit.reference.closed_loop import rotation_angle

    to_new, from_old = [], []
    for _ in range(400):
        run.step(DT)
        g = run.current_goal
        to_new.append(rotation_angle(g, new))
        from_old.append(rotation_angle(g, old))
    to_new, from_old = np.array(to_new), np.array(from_old)
    # monotonic, and on the geodesic: the two angles add up to the whole turn (0.5 rad)
    assert np.all(np.diff(to_new) <= 1e-12)
    assert np.abs(to_new + from_old - 0.5).max() < 1e-9
    assert to_new[-1] < 0.01 * 0.5


@pytest.mark.parametrize("integrator", ["euler", "rk4"])
def test_cartesian_closed_loop_matches_the_reference(integrator):
    rng = np.random.default_rng(7)
    noise = rng.normal(0.0, 1e-3, (300, 6, 3))
    rows = []
    for backend in BACKENDS:
        dmp, y, q = cart_model(backend)
        obs = dmpkit.Obstacles([y[250] + [0.0, 0.0, 0.02]])
        run = dmp.start(
            y[0],
            y[-1],
            q[0],
            q[-1],
            integrator=integrator,
            phase_stop=300.0,
            goal_filter=12.0,
            obstacles=obs,
        )
        out = []
        for k in range(300):
            if k == 80:
                run.set_goal(y[-1] + 0.1, turned(q[-1], 0.3))
            kw = {"actual": run.pos + noise[k, 0], "actual_q": turned(run.quat, 0.01)}
            if k % 3 == 0:
                kw["y"] = run.pos + noise[k, 1]
                kw["q"] = turned(run.quat, noise[k, 2, 0])
            if k % 4 == 0:
                kw["yd"] = run.vel + noise[k, 3]
                kw["omega"] = run.omega + noise[k, 4]
            if k % 2 == 0:
                kw["coupling"] = 10.0 * noise[k, 5].repeat(2)
            run.step(DT, **kw)
            out.append(
                np.concatenate(
                    [run.pos, run.vel, run.acc, run.quat, run.omega, run.omega_dot, [run.phase]]
                )
            )
        rows.append(np.array(out))
    close(rows[0], rows[1])


@pytest.mark.parametrize("backend", BACKENDS)
def test_cartesian_rollout_with_obstacles_is_the_runner_with_them(backend):
    dmp, y, q = cart_model(backend)
    # beside the path, not straight ahead of it: heading almost at an obstacle, the steering
    # plane (o - y) x v is ill-conditioned and round-off differences grow (docs/math.md §11)
    obs = dmpkit.Obstacles([y[250] + [0.0, 0.03, 0.02]])
    tr = dmp.rollout(y[0], y[-1], q[0], q[-1], dt=DT, obstacles=obs)
    plain = dmp.rollout(y[0], y[-1], q[0], q[-1], dt=DT)
    run = dmp.start(y[0], y[-1], q[0], q[-1], obstacles=obs)
    for k in range(1, len(tr.t)):
        run.step(DT)
        close(run.pos, tr.pos[k], 1e-12)
        close(run.quat, tr.quat[k], 1e-12)
    # the position steers around it; the orientation is the plain one
    assert np.abs(tr.pos - plain.pos).max() > 1e-3
    close(tr.quat, plain.quat, 1e-12)
    cross = dmpkit.CartesianDMP(n_kernels=30, backend="numpy" if backend == "rust" else "rust")
    t, _, _ = demo()
    other = cross.fit(t, y, q).rollout(y[0], y[-1], q[0], q[-1], dt=DT, obstacles=obs)
    close(other.pos, tr.pos)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize(
    "name, bad",
    [
        ("q", [np.nan, 0, 0, 1]),
        ("q", [0.0, 0.0, 0.0, 0.0]),
        ("omega", [0.0, np.inf, 0.0]),
        ("omega", [0.0, 0.0]),
        ("actual_q", [1.0, 0.0, 0.0]),
        ("coupling", [np.nan, 0.0, 0.0]),
    ],
)
def test_a_refused_orientation_step_names_the_argument_and_changes_nothing(backend, name, bad):
    dmp, q = ori_model(backend)
    run = dmp.start(q[0], q[-1], phase_stop=5.0)
    for _ in range(5):
        run.step(DT)
    before = ori_samples(run)
    with pytest.raises(dmpkit.DMPError, match=name):
        run.step(DT, **{name: bad})
    assert np.array_equal(ori_samples(run), before)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize(
    "name, bad",
    [
        ("y", [np.nan, 0.0, 0.0]),
        ("yd", [0.0, 0.0]),
        ("q", [0.0, 0.0, 0.0, 0.0]),
        ("omega", [np.inf, 0.0, 0.0]),
        ("actual", [0.0, np.nan, 0.0]),
        ("actual_q", [np.nan, 0.0, 0.0, 1.0]),
        ("coupling", [0.0, 0.0, 0.0]),
    ],
)
def test_a_refused_cartesian_step_names_the_argument_and_changes_nothing(backend, name, bad):
    dmp, y, q = cart_model(backend)
    run = dmp.start(y[0], y[-1], q[0], q[-1], goal_filter=5.0)
    for _ in range(5):
        run.step(DT)
    state = (run.pos, run.vel, run.acc, run.quat, run.omega, run.phase, run.t)
    with pytest.raises(dmpkit.DMPError, match=name):
        run.step(DT, **{name: bad})
    for a, b in zip(state, (run.pos, run.vel, run.acc, run.quat, run.omega, run.phase, run.t)):
        assert np.array_equal(a, b)


@pytest.mark.parametrize("backend", BACKENDS)
def test_orientation_options_are_checked(backend):
    dmp, q = ori_model(backend)
    with pytest.raises(dmpkit.DMPError, match="phase_stop"):
        dmp.start(q[0], q[-1], phase_stop=-0.5)
    with pytest.raises(dmpkit.DMPError, match="goal_filter"):
        dmp.start(q[0], q[-1], goal_filter=-1.0)
