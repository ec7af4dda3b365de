"""Closed-loop execution of point DMPs (docs/math.md §11): measured state, phase stopping,
coupling terms, obstacle avoidance and the goal filter, on both backends."""

from __future__ import annotations

import numpy as np
import pytest

import dmpkit

#: Rust vs NumPy reference: the same formulas in a different order (observed ~1e-13).
PARITY_RTOL = 1e-9
DT = 0.002
BACKENDS = ("rust", "numpy")


def demo(d: int = 3, n: int = 501):
    t = np.linspace(0.0, 1.0, n)
    s = t**3 * (10 - 15 * t + 6 * t**2)
    base = np.stack([s, 0.5 * s, 0.2 * np.sin(np.pi * s) + 0.1 * s], axis=1)
    if d == 3:
        return t, base
    cols = [s * (j + 1) / d + 0.1 * np.sin((j + 1) * np.pi * s) for j in range(d)]
    return t, np.stack(cols, axis=1)


def model(backend="rust", d=3, formulation="global", cls=None, **kw):
    t, y = demo(d)
    cls = cls or (dmpkit.PositionDMP if d == 3 else dmpkit.DMP)
    return cls(n_kernels=30, formulation=formulation, backend=backend, **kw).fit(t, y), y


def close(a, b, rtol=PARITY_RTOL):
    a, b = np.asarray(a), np.asarray(b)
    scale = max(1.0, float(np.abs(b).max()))
    assert np.abs(a - b).max() <= rtol * scale, np.abs(a - b).max()


def feed_loop(run, steps, feedback):
    """Step ``run`` ``steps`` times with ``feedback(k, run) -> dict`` of keywords; the samples."""
    out = []
    for k in range(steps):
        run.step(DT, **feedback(k, run))
        out.append(np.concatenate([run.pos, run.vel, run.acc, [run.phase]]))
    return np.array(out)


# -- measured state ----------------------------------------------------------------------------


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("integrator", ["euler", "rk4"])
@pytest.mark.parametrize("d", [2, 3, 7])
def test_feeding_back_the_own_state_is_the_open_loop_run_bit_for_bit(backend, integrator, d):
    dmp, y = model(backend, d)
    start, goal = y[0] + 0.1, y[-1] - 0.2
    traj = dmp.rollout(start, goal, dt=DT, integrator=integrator)
    run = dmp.start(start, goal, integrator=integrator)
    got = feed_loop(run, len(traj.t) - 1, lambda k, r: {"y": r.pos, "yd": r.vel})
    assert np.array_equal(got[:, :d], traj.pos[1:])
    assert np.array_equal(got[:, d : 2 * d], traj.vel[1:])
    assert np.array_equal(got[:, 2 * d : 3 * d], traj.acc[1:])
    assert np.array_equal(got[:, -1], traj.phase[1:])


@pytest.mark.parametrize("integrator", ["euler", "rk4"])
@pytest.mark.parametrize("formulation", ["original", "bio", "global"])
@pytest.mark.parametrize("d", [2, 3])
def test_measured_state_coupling_and_phase_stop_match_the_reference(integrator, formulation, d):
    rng = np.random.default_rng(3)
    noise = rng.normal(0.0, 1e-3, (400, 4, d))
    runs = []
    for backend in BACKENDS:
        dmp, y = model(backend, d, formulation)
        run = dmp.start(y[0], y[-1] + 0.1, integrator=integrator, phase_stop=500.0)

        def fb(k, r):
            kw = {"actual": r.pos + noise[k, 0]}
            if k % 3 == 0:
                kw["y"] = r.pos + noise[k, 1]
            if k % 5 == 0:
                kw["yd"] = r.vel + noise[k, 2]
            if k % 2 == 0:
                kw["coupling"] = 50.0 * noise[k, 3]
            return kw

        runs.append(feed_loop(run, 400, fb))
    close(runs[0], runs[1])


def test_measured_state_moves_the_runner_and_a_plain_step_drops_the_coupling():
    dmp, y = model()
    a, b = dmp.start(y[0], y[-1]), dmp.start(y[0], y[-1])
    for _ in range(50):
        a.step(DT)
        b.step(DT)
    b.step(DT, y=a.pos + 0.01)
    a.step(DT)
    assert np.abs(b.pos - a.pos).max() > 0.009
    # a coupling acts only on the step it is given to
    c = dmp.start(y[0], y[-1])
    ref = dmp.start(y[0], y[-1])
    c.step(DT, coupling=[5.0, 0.0, 0.0])
    ref.step(DT)
    assert c.vel[0] > ref.vel[0]
    assert c.acc[0] > ref.acc[0]  # acc includes the coupling held over the step
    # a plain step after a coupled one runs without the coupling: the same as feeding back
    # the own state with no coupling
    again = dmp.start(y[0], y[-1])
    again.step(DT, coupling=[5.0, 0.0, 0.0])
    before = again.vel.copy()
    again.step(DT, y=again.pos, yd=again.vel)  # the own state, no coupling
    plain = dmp.start(y[0], y[-1])
    plain.step(DT, coupling=[5.0, 0.0, 0.0])
    plain.step(DT)
    assert np.array_equal(again.pos, plain.pos)
    assert np.array_equal(again.vel, plain.vel)
    assert not np.array_equal(before, again.vel)


# -- phase stopping ----------------------------------------------------------------------------


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_held_robot_makes_the_dmp_wait_and_it_resumes_when_released(backend):
    dmp, y = model(backend)
    start, goal = y[0], y[-1]
    held_steps = 500  # 1 s, the whole demonstrated duration
    free = dmp.start(start, goal)
    for _ in range(held_steps):
        free.step(DT)
    run = dmp.start(start, goal, phase_stop=1e5)
    for _ in range(held_steps):
        run.step(DT, actual=start)  # the robot does not move
    # open loop the phase is at exp(-alpha_x) ~ 0.01 by now; held, it has barely moved
    assert free.phase < 0.02
    assert run.phase > 0.8
    # the DMP does not move on toward the goal (it settles where its spring balances the
    # forcing term at the held phase, near the start)
    direction = goal - start
    progress = (run.pos - start) @ direction / (direction @ direction)
    assert progress < 0.05
    # released: the robot follows the DMP exactly, the phase runs again and the goal is reached
    for _ in range(4 * held_steps):
        run.step(DT, actual=run.pos)
    assert run.phase < 1e-3
    assert np.linalg.norm(run.pos - goal) < 1e-3


@pytest.mark.parametrize("backend", BACKENDS)
def test_phase_stop_zero_or_no_actual_is_the_open_loop_run(backend):
    dmp, y = model(backend)
    a = dmp.start(y[0], y[-1])
    b = dmp.start(y[0], y[-1], phase_stop=0.0)
    c = dmp.start(y[0], y[-1], phase_stop=1e4)
    for _ in range(100):
        a.step(DT)
        b.step(DT, actual=y[0])
        c.step(DT)
    assert a.phase == b.phase == c.phase
    assert np.array_equal(a.pos, c.pos)


# -- goal filter -------------------------------------------------------------------------------


def goal_jump_acc(backend, goal_filter, formulation="global"):
    dmp, y = model(backend, formulation=formulation)
    run = dmp.start(y[0], y[-1], goal_filter=goal_filter)
    accs, goals = [], []
    for k in range(600):
        if k == 200:
            run.set_goal(y[-1] + np.array([0.0, 0.3, 0.2]))
        run.step(DT)
        accs.append(run.acc)
        goals.append(run.current_goal)
    return np.array(accs), np.array(goals), run


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("formulation", ["original", "bio", "global"])
def test_the_goal_filter_keeps_the_acceleration_continuous_at_a_goal_jump(backend, formulation):
    plain, _, _ = goal_jump_acc(backend, None, formulation)
    smooth, goals, run = goal_jump_acc(backend, 20.0, formulation)
    # around the jump (step 200), away from the start's own transient
    window = slice(190, 400)
    jump_plain = np.abs(np.diff(plain[window], axis=0)).max()
    jump_smooth = np.abs(np.diff(smooth[window], axis=0)).max()
    assert jump_smooth * 10 <= jump_plain, (jump_smooth, jump_plain)
    # the filtered goal moves monotonically from the old goal toward the commanded one
    target = run.goal
    dist = np.linalg.norm(goals[200:] - target, axis=1)
    assert np.all(np.diff(dist) <= 1e-15)
    assert dist[-1] < 0.01 * dist[0]


@pytest.mark.parametrize("integrator", ["euler", "rk4"])
def test_the_goal_filter_matches_the_reference(integrator):
    rows = []
    for backend in BACKENDS:
        dmp, y = model(backend, 2)
        run = dmp.start(y[0], y[-1], goal_filter=15.0, integrator=integrator)
        out = []
        for k in range(300):
            if k in (50, 120):
                run.set_goal(y[-1] + 0.1 * k / 50)
            run.step(DT)
            out.append(np.concatenate([run.pos, run.acc, run.current_goal, run.goal]))
        rows.append(np.array(out))
    close(rows[0], rows[1])


# -- obstacles ---------------------------------------------------------------------------------


def obstacle_case(backend, integrator="euler"):
    dmp, y = model(backend)
    mid = dmp.rollout(y[0], y[-1], dt=DT).pos
    center = mid[len(mid) // 2] + np.array([0.0, 0.0, 0.01])  # 1 cm off the path
    return dmp, y, center


@pytest.mark.parametrize("backend", BACKENDS)
def test_an_obstacle_on_the_path_is_avoided_and_the_goal_still_reached(backend):
    dmp, y, center = obstacle_case(backend)
    plain = dmp.rollout(y[0], y[-1], dt=DT, duration=2.0).pos
    avoid = dmp.rollout(y[0], y[-1], dt=DT, duration=2.0, obstacles=dmpkit.Obstacles([center])).pos
    clearance_plain = np.linalg.norm(plain - center, axis=1).min()
    clearance = np.linalg.norm(avoid - center, axis=1).min()
    assert clearance_plain < 0.011
    assert clearance > 2 * clearance_plain
    assert np.linalg.norm(avoid[-1] - y[-1]) < 1e-3


@pytest.mark.parametrize("integrator", ["euler", "rk4"])
def test_obstacle_rollouts_match_the_reference_and_the_runner(integrator):
    outs = []
    for backend in BACKENDS:
        dmp, y, center = obstacle_case(backend)
        obs = dmpkit.Obstacles([center, center + [0.1, -0.05, 0.0]], gamma=500.0, beta=5.0)
        tr = dmp.rollout(y[0], y[-1], dt=DT, integrator=integrator, obstacles=obs)
        run = dmp.start(y[0], y[-1], integrator=integrator, obstacles=obs)
        got = feed_loop(run, len(tr.t) - 1, lambda k, r: {})
        assert np.array_equal(got[:, :3], tr.pos[1:]) or backend == "numpy"
        close(got[:, :3], tr.pos[1:], 1e-12)
        close(got[:, 6:9], tr.acc[1:], 1e-12)
        outs.append(np.hstack([tr.pos, tr.vel, tr.acc]))
    close(outs[0], outs[1])


def test_the_obstacle_term_is_hoffmanns_steering_angle_term():
    # one obstacle straight ahead but slightly to the side: the term turns v away from it
    from dmpkit.reference.closed_loop import obstacle_coupling

    y, z = np.zeros(3), np.array([1.0, 0.0, 0.0])
    o = np.array([[1.0, 0.1, 0.0]])
    c = obstacle_coupling(y, z, (o, 1000.0, 20.0 / np.pi))
    phi = np.arctan2(0.1, 1.0)
    assert np.isclose(np.linalg.norm(c), 1000.0 * phi * np.exp(-20.0 / np.pi * phi))
    assert c[1] < 0 and abs(c[0]) < 1e-12 and abs(c[2]) < 1e-12  # away from the obstacle
    # heading straight at it, or standing still: no steering (the term's blind spot)
    assert np.all(obstacle_coupling(y, z, (np.array([[2.0, 0.0, 0.0]]), 1e3, 1.0)) == 0)
    assert np.all(obstacle_coupling(y, np.zeros(3), (o, 1e3, 1.0)) == 0)


# -- bad input ---------------------------------------------------------------------------------


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("name", ["y", "yd", "actual", "coupling"])
@pytest.mark.parametrize("bad", [[np.nan, 0.0, 0.0], [0.0, np.inf, 0.0], [0.0, 0.0]])
def test_a_refused_feedback_names_the_argument_and_changes_nothing(backend, name, bad):
    dmp, y = model(backend)
    run = dmp.start(y[0], y[-1], phase_stop=10.0, obstacles=[y[250]])
    for _ in range(10):
        run.step(DT)
    state = (run.pos, run.vel, run.acc, run.phase, run.t)
    with pytest.raises(dmpkit.DMPError, match=name):
        run.step(DT, **{name: bad})
    with pytest.raises(dmpkit.DMPError, match=name):
        run.step_into(DT, np.zeros(10), **{name: bad})
    after = (run.pos, run.vel, run.acc, run.phase, run.t)
    for a, b in zip(state, after):
        assert np.array_equal(a, b)


@pytest.mark.parametrize("backend", BACKENDS)
def test_bad_closed_loop_options_are_refused(backend):
    dmp, y = model(backend)
    s, g = y[0], y[-1]
    with pytest.raises(dmpkit.DMPError, match="phase_stop"):
        dmp.start(s, g, phase_stop=-1.0)
    with pytest.raises(dmpkit.DMPError, match="goal_filter"):
        dmp.start(s, g, goal_filter=0.0)
    with pytest.raises(dmpkit.DMPError, match="goal_filter"):
        dmp.start(s, g, goal_filter=np.nan)
    with pytest.raises(dmpkit.DMPError, match="gamma"):
        dmpkit.Obstacles([[0, 0, 0]], gamma=-1.0)
    with pytest.raises(dmpkit.DMPError, match="beta"):
        dmpkit.Obstacles([[0, 0, 0]], beta=np.inf)
    with pytest.raises(dmpkit.DMPError, match="centers"):
        dmpkit.Obstacles([[0, 0, np.nan]])
    with pytest.raises(dmpkit.DMPError, match="centers"):
        dmpkit.Obstacles([[0, 0]])
    joints, yj = model(backend, 2)
    with pytest.raises(dmpkit.DMPError, match="obstacles"):
        joints.start(yj[0], yj[-1], obstacles=[[0.0, 0.0, 0.0]])
    with pytest.raises(dmpkit.DMPError, match="obstacles"):
        joints.rollout(yj[0], yj[-1], obstacles=[[0.0, 0.0, 0.0]])


def test_an_obstacle_array_is_accepted_as_obstacles_with_default_gains():
    o = dmpkit.Obstacles([0.1, 0.2, 0.3])
    assert o.centers.shape == (1, 3)
    assert o.gamma == 1000.0 and np.isclose(o.beta, 20 / np.pi)
    dmp, y = model()
    a = dmp.rollout(y[0], y[-1], obstacles=[[0.5, 0.25, 0.1]]).pos
    b = dmp.rollout(y[0], y[-1], obstacles=dmpkit.Obstacles([[0.5, 0.25, 0.1]])).pos
    assert np.array_equal(a, b)


# -- CLIK with feedback ------------------------------------------------------------------------


def lwr_case():
    from dmpkit import clik
    from dmpkit.robots import KukaLWR4

    robot = KukaLWR4()
    t = np.linspace(0.0, 2.0, 1001)
    s = 10 * (t / 2) ** 3 - 15 * (t / 2) ** 4 + 6 * (t / 2) ** 5
    y = np.array([0.5, -0.2, 0.4]) + s[:, None] * np.array([0.0, 0.4, -0.1])
    th = 0.6 * s
    q = np.stack([0 * th, -np.sin(th / 2), np.cos(th / 2), 0 * th], axis=1)
    cart = dmpkit.CartesianDMP(n_kernels=30).fit(t, y, q)
    ref = cart.rollout(y[0], y[-1], q[0], q[-1], dt=DT, tau=0.4)
    q0 = clik.initial_configuration(robot, ref.pos[0], ref.quat[0])
    return clik, robot, cart, y, q, ref, q0


def test_clik_feedback_lets_phase_stopping_wait_for_a_speed_limited_robot():
    clik, robot, cart, y, q, ref, q0 = lwr_case()
    assert clik.track(robot, q0, ref).peak_speed_ratio.max() > 1.2  # too fast for the robot
    res = {}
    for fb in (False, True):
        run = cart.start(y[0], y[-1], q[0], q[-1], tau=0.4, phase_stop=3e4 if fb else 0.0)
        res[fb] = clik.track(robot, q0, run, steps=600, clip_speed=True, feedback=fb)
        assert res[fb].peak_speed_ratio.max() <= 1.0  # clipped: no speed violation
        assert res[fb].counts["velocity_limit"] == 0
    assert res[False].pos_error.max() > 5 * res[True].pos_error.max()
    # feedback without phase stopping changes nothing
    run = cart.start(y[0], y[-1], q[0], q[-1], tau=0.4)
    same = clik.track(robot, q0, run, steps=600, clip_speed=True, feedback=True)
    assert np.array_equal(same.q, res[False].q)


def test_clik_feedback_needs_a_runner():
    clik, robot, cart, y, q, ref, q0 = lwr_case()
    with pytest.raises(dmpkit.DMPError, match="feedback"):
        clik.track(robot, q0, ref, feedback=True)
    run = cart.start(y[0], y[-1], q[0], q[-1])
    with pytest.raises(dmpkit.DMPError, match="clip_speed"):
        clik.track(robot, q0, run, steps=5, clip_speed="yes")


# -- the state buffer's layout -----------------------------------------------------------------


@pytest.mark.parametrize("backend", BACKENDS)
def test_the_named_layouts_are_where_step_into_writes(backend):
    from dmpkit import layout

    dmp, y = model(backend, 2)
    run = dmp.start(y[0], y[-1])
    lay = layout.point(2)
    buf = np.full(lay.size, np.nan)
    run.step_into(DT, buf)
    for name in ("pos", "vel", "acc"):
        assert np.array_equal(buf[getattr(lay, name)], getattr(run, name))
    assert buf[lay.phase] == run.phase
    t, yq = demo()
    axis = np.array([0.0, 0.6, 0.8])
    q = np.hstack([np.cos(0.5 * t)[:, None], np.sin(0.5 * t)[:, None] * axis])
    cart = dmpkit.CartesianDMP(n_kernels=20, backend=backend).fit(t, yq, q)
    for lay, r in (
        (layout.CARTESIAN, cart.start(yq[0], yq[-1], q[0], q[-1])),
        (
            layout.ORIENTATION,
            dmpkit.OrientationDMP(n_kernels=20, backend=backend).fit(t, q).start(q[0], q[-1]),
        ),
    ):
        buf = np.full(lay.size, np.nan)
        r.step_into(DT, buf)
        for name in ("pos", "vel", "acc", "quat", "omega", "omega_dot"):
            where = getattr(lay, name)
            if where is not None:
                assert np.array_equal(buf[where], getattr(r, name)), name
        assert buf[lay.phase] == r.phase
        assert not np.isnan(buf).any()
