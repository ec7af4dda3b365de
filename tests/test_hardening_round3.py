"""What an adversarial user tries on the closed-loop, any-dimension, obstacle, batch and
interruption surfaces: every attempt ends in a clear DMPError (or MemoryError /
KeyboardInterrupt), a correct result, or a documented behaviour -- never an abort, a hang, a
PanicException or a silent NaN. Both backends where both have the surface."""

from __future__ import annotations

import math
import os
import re
import signal
import stat
import textwrap
import threading
import time
import warnings

import numpy as np
import pytest
from helpers import BACKENDS, Q0, QG, T, Y

import dmpkit
from dmpkit.study import generator

Y0, G = Y[0], Y[-1]


def position(backend: str = "rust", **kw) -> dmpkit.PositionDMP:
    return dmpkit.PositionDMP(n_kernels=15, backend=backend, **kw).fit(T, Y)


# -- inputs read as what they are -------------------------------------------------------------


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("name", ["y", "yd", "actual", "coupling"])
def test_a_masked_measurement_is_refused_and_changes_nothing(backend, name):
    run = position(backend).start(Y0, G)
    run.step(0.002)
    before = (run.pos.copy(), run.vel.copy(), run.t)
    dropout = np.ma.masked_array([0.2, 1000.0, 0.1], mask=[False, True, False])
    with pytest.raises(dmpkit.DMPError, match=f"^{name}: .*mask"):
        run.step(0.002, **{name: dropout})
    assert np.array_equal(run.pos, before[0]) and np.array_equal(run.vel, before[1])
    assert run.t == before[2]
    # a masked array without masked values is its data
    run.step(0.002, **{name: np.ma.masked_array(np.asarray(before[0]), mask=False)})


def cartesian() -> dmpkit.CartesianDMP:
    from helpers import Q

    return dmpkit.CartesianDMP(n_kernels=15).fit(T, Y, Q)


def test_a_masked_quaternion_is_refused():
    run = cartesian().start(Y0, G, Q0, QG)
    q = np.ma.masked_array(Q0, mask=[False, False, True, False])
    with pytest.raises(dmpkit.DMPError, match="^q: .*mask"):
        run.step(0.002, q=q)


@pytest.mark.parametrize("value", [b"abc", "abc", bytearray(b"abc"), memoryview(b"abc")])
def test_text_and_bytes_are_not_read_as_numbers(value):
    run = position().start(Y0, G)
    with pytest.raises(dmpkit.DMPError, match="^goal: .*text or bytes"):
        run.set_goal(value)
    assert np.array_equal(run.goal, G)


def test_obstacles_own_their_centres_and_are_read_only():
    centers = np.array([[0.3, 0.1, 0.2]])
    obst = dmpkit.Obstacles(centers, gamma=10.0)
    assert centers.flags.writeable, "the caller's array is not frozen"
    centers[0, 0] = 99.0
    assert obst.centers[0, 0] == 0.3, "a change of the caller's array does not reach them"
    with pytest.raises(ValueError):
        obst.centers[0, 0] = 1.0
    for name in ("centers", "gamma", "beta", "anything"):
        with pytest.raises(AttributeError, match="read-only"):
            setattr(obst, name, 1.0)
    with pytest.raises(dmpkit.DMPError, match=r"centers: expected shape \(M, 3\)"):
        dmpkit.Obstacles(np.zeros((2, 2)))


def test_generator_knobs_are_bounded_and_seeds_checked():
    for bad in (dict(curvature=1e6), dict(tremor=1.0), dict(tremor_band=(8.0, 1e4))):
        with pytest.raises(dmpkit.DMPError, match="Knobs"):
            generator.Knobs(**bad)
    for seed in (-1, 1.5, True, "1"):
        with pytest.raises(dmpkit.DMPError, match="seed must be an integer >= 0"):
            generator.generate("free", seed)
    assert generator.generate("free", np.int64(3)).pos.shape[1] == 3


def test_clik_refuses_a_runner_that_is_not_a_3d_position():
    from dmpkit import clik, robots

    joints = dmpkit.DMP(n_kernels=10).fit(T, Y[:, :2])
    with pytest.raises(dmpkit.DMPError, match="a runner of a 2-D DMP"):
        clik.track(robots.KukaLWR4(), np.full(7, 0.3), joints.start(Y0[:2], G[:2]), steps=5)


# -- files ----------------------------------------------------------------------------------


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no named pipes on this platform")
def test_save_refuses_a_named_pipe_and_leaves_it(tmp_path):
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    with pytest.raises(dmpkit.DMPError, match="named pipe"):
        position().save(fifo)
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)
    assert [p.name for p in tmp_path.iterdir()] == ["pipe"], "no temporary file is left"


def test_save_refuses_the_null_device_and_leaves_it():
    with pytest.raises(dmpkit.DMPError, match="character device"):
        position().save(os.devnull)
    assert stat.S_ISCHR(os.stat(os.devnull).st_mode)


# -- the memory limit ------------------------------------------------------------------------


def test_overlapping_memory_limit_blocks_in_two_threads_restore_the_limit():
    before = dmpkit.get_memory_limit()
    a_in, b_in, a_out = threading.Event(), threading.Event(), threading.Event()
    seen = {}

    def first():
        with dmpkit.memory_limit(1 << 20):
            a_in.set()
            b_in.wait(5)
        a_out.set()

    def second():
        a_in.wait(5)
        with dmpkit.memory_limit(1 << 21):
            b_in.set()
            a_out.wait(5)  # the first block ends while this one is open
            seen["inside"] = dmpkit.get_memory_limit()

    threads = [threading.Thread(target=first), threading.Thread(target=second)]
    for th in threads:
        th.start()
    for th in threads:
        th.join(10)
    assert seen["inside"] == 1 << 21, "the open block's limit applies"
    assert dmpkit.get_memory_limit() == before, "not stuck at one block's value"


# -- re-entrancy ------------------------------------------------------------------------------


def test_reading_a_cartesian_part_while_it_steps_is_an_error_not_a_panic():
    run = cartesian().start(Y0, G, Q0, QG)

    class Sneaky:
        def __array__(self, dtype=None, copy=None):
            run.position.pos  # noqa: B018 (read while the runner is borrowed by step)
            return np.asarray(Y0, dtype=dtype)

    with pytest.raises(RuntimeError, match="being stepped"):
        run.step(0.002, y=Sneaky())
    run.step(0.002)  # the runner is fine afterwards


@pytest.mark.skipif(threading.current_thread() is not threading.main_thread(), reason="signals")
def test_a_signal_handler_that_calls_the_library_during_a_long_fit():
    t = np.linspace(0.0, 60.0, 400_001)
    y = np.stack([np.sin(t), np.cos(t), t / 60], axis=1)
    calls = []

    def handler(signum, frame):
        # a nested call while the long fit polls for signals: it runs, unpolled
        calls.append(position().rollout(Y0, G).pos.shape)

    old = signal.signal(signal.SIGALRM, handler)
    try:
        signal.setitimer(signal.ITIMER_REAL, 0.02, 0.05)
        dmpkit.PositionDMP(n_kernels=2000, kernel_width=3.0).fit(t, y)
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)
    assert calls, "the handler ran during the fit"


def test_ctrl_c_during_a_rollout_of_expensive_steps_is_answered_quickly():
    dims = 1500
    t = np.linspace(0.0, 1.0, 50)
    y = np.cumsum(np.random.default_rng(0).normal(size=(50, dims)), axis=0) * 0.01
    dmp = dmpkit.DMP(n_kernels=20).fit(t, y)  # global: a dense 1500 x 1500 law per step

    def interrupt_soon():
        time.sleep(0.3)
        signal.pthread_kill(threading.main_thread().ident, signal.SIGINT)

    threading.Thread(target=interrupt_soon, daemon=True).start()
    start = time.monotonic()
    with pytest.raises(KeyboardInterrupt):
        dmp.rollout(y[0], y[-1] + 0.1, dt=1e-4, duration=1.0)  # 10^4 steps of ~1 ms
    assert time.monotonic() - start < 0.3 + 0.5 + 0.5  # the poll within 0.5 s, slack for CI


def test_a_child_forked_from_another_thread_answers_ctrl_c():
    # the forking thread is the child's main thread: the child must poll there, not wait for
    # the thread that was the parent's main one (which the child does not have)
    code = textwrap.dedent(
        """
        import os, signal, sys, threading, time
        import numpy as np
        import dmpkit
        t = np.linspace(0.0, 1.0, 501)
        y = np.stack([t, 0.5 * t, np.sin(t)], axis=1)
        dmp = dmpkit.PositionDMP(n_kernels=30).fit(t, y)  # the parent uses the library first

        def fork_here():
            pid = os.fork()
            if pid == 0:
                def press():
                    time.sleep(0.3)
                    os.kill(os.getpid(), signal.SIGINT)
                threading.Thread(target=press, daemon=True).start()
                start = time.monotonic()
                try:
                    dmp.rollout(y[0], y[-1], dt=1e-7)
                except KeyboardInterrupt:
                    os.write(1, f"interrupted {time.monotonic() - start:.3f}\\n".encode())
                    os._exit(0)
                os.write(1, b"finished\\n")
                os._exit(1)
            _, status = os.waitpid(pid, 0)
            sys.exit(os.waitstatus_to_exitcode(status))

        th = threading.Thread(target=fork_here)
        th.start()
        th.join()
        """
    )
    import subprocess
    import sys

    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stdout + res.stderr
    word, seconds = res.stdout.split()
    assert word == "interrupted" and float(seconds) < 0.3 + 0.5, res.stdout


# -- the goal filter under global ----------------------------------------------------------------


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_filtered_goal_passing_through_the_start_keeps_the_last_law(backend):
    dmp = position(backend, formulation="global")
    alpha_g, dt = 10.0, 0.002
    run = dmp.start(Y0, G, goal_filter=alpha_g)
    # the commanded goal whose filtered goal lands on the start at the 5th step
    d5 = math.exp(-alpha_g * dt / run.tau) ** 5
    gc = (Y0 - G * d5) / (1.0 - d5)
    run.set_goal(gc)
    goals = []
    for _ in range(2000):
        run.step(dt)  # never refused
        goals.append(run.current_goal)
    assert np.array_equal(goals[4], goals[3]), "no law at the start: the last one stays"
    assert not np.array_equal(goals[5], goals[4]), "the filter moves on"
    assert np.max(np.abs(run.current_goal - gc)) < 1e-6


def test_the_filtered_goal_passing_the_start_is_the_same_on_both_backends():
    out = []
    for backend in BACKENDS:
        run = position(backend, formulation="global").start(Y0, G, goal_filter=10.0)
        d5 = math.exp(-10.0 * 0.002 / run.tau) ** 5
        run.set_goal((Y0 - G * d5) / (1.0 - d5))
        out.append(np.array([(run.step(0.002), run.pos.copy())[1] for _ in range(40)]))
    assert np.max(np.abs(out[0] - out[1])) <= 1e-9


# -- sizes ------------------------------------------------------------------------------------


def _wide(d: int) -> tuple[np.ndarray, np.ndarray]:
    """3 samples of ``d`` values: the data of a 2.7 MB model file for d = 20 000."""
    t = np.array([0.0, 0.5, 1.0])
    return t, np.outer(np.arange(3.0), 1.0 + np.arange(d) % 7)


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_global_law_beyond_the_memory_limit_is_refused_on_both_backends(backend):
    t, y = _wide(20_000)
    dmp = dmpkit.DMP(n_kernels=10, backend=backend).fit(t, y)
    # a rollout holds one law of 20000² values (the README's 3.2 GB), a runner a spare too
    for call, size in (
        (lambda: dmp.rollout(y[0], y[-1], dt=0.05), "3.20 GB"),
        (lambda: dmp.start(y[0], y[-1]), "6.41 GB"),
        (lambda: dmp.rollout_batch(y[None, 0], y[None, -1], dt=0.05), "GB"),
    ):
        with pytest.raises(
            dmpkit.DMPError, match=r"20000-dimensional DMP \(global\).*formulation='original'"
        ) as info:
            call()
        assert size in str(info.value)


def test_diagonal_laws_run_in_20000_dimensions():
    t, y = _wide(20_000)
    for formulation in ("original", "bio"):
        dmp = dmpkit.DMP(n_kernels=10, formulation=formulation).fit(t, y)
        tr = dmp.rollout(y[0], y[-1], dt=0.05)
        assert tr.pos.shape == (21, 20_000) and np.isfinite(tr.pos).all()
        run = dmp.start(y[0], y[-1])
        run.step(0.05)


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_batch_counts_its_items_state_on_both_backends(backend):
    dmp = position(backend)
    goals = G + np.zeros((1000, 3))
    with dmpkit.memory_limit(200_000):  # the outputs fit, the 1000 executions' state does not
        with pytest.raises(dmpkit.DMPError, match="1000 executions"):
            dmp.rollout_batch(Y0, goals, dt=0.01, duration=0.01)
    assert dmp.rollout_batch(Y0, goals, dt=0.01, duration=0.01).pos.shape == (1000, 2, 3)


# -- a step never writes NaN or garbage --------------------------------------------------------


def _orientation(backend: str):
    from helpers import Q

    return dmpkit.OrientationDMP(n_kernels=15, backend=backend).fit(T, Q)


def _state(run) -> tuple:
    names = ("quat", "omega", "omega_dot", "phase", "t") if hasattr(run, "quat") else ()
    names += ("pos", "vel", "acc", "phase", "t") if hasattr(run, "pos") else ()
    return tuple(np.array(getattr(run, n), dtype=float).tobytes() for n in names)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("omega", [1e20, 1e100, 1e200])
def test_a_huge_measured_angular_velocity_is_refused_and_changes_nothing(backend, omega):
    run = _orientation(backend).start(Q0, QG)
    run.step(0.002)
    before = _state(run)
    out = np.zeros(11)
    with pytest.raises(dmpkit.DMPError, match="range of floating-point numbers"):
        run.step_into(0.002, out, omega=[omega, 0.0, 0.0])
    assert _state(run) == before and not out.any(), "nothing written, nothing changed"
    for _ in range(50):  # the runner goes on
        run.step_into(0.002, out)
    assert np.isfinite(out).all() and abs(np.linalg.norm(out[:4]) - 1.0) < 1e-12


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_huge_coupling_is_refused_by_every_runner_kind(backend):
    from helpers import Q

    # a position's outputs stay meaningful as long as they are finite (a length has no natural
    # range): its coupling must overflow the acceleration; a rotation's error leaves its range
    runs = [
        (position(backend).start(Y0, G, tau=0.5), dict(coupling=[1.7e308, 0.0, 0.0])),
        (_orientation(backend).start(Q0, QG), dict(coupling=[1e300, 0.0, 0.0])),
        (
            dmpkit.CartesianDMP(n_kernels=15, backend=backend).fit(T, Y, Q).start(Y0, G, Q0, QG),
            dict(coupling=[0.0] * 3 + [1e300, 0.0, 0.0]),
        ),
    ]
    for run, kw in runs:
        run.step(0.002)
        before = _state(run)
        for _ in range(3):
            with pytest.raises(dmpkit.DMPError, match="floating-point"):
                run.step(0.002, **kw)
            assert _state(run) == before


@pytest.mark.parametrize("backend", BACKENDS)
def test_extreme_weights_never_give_a_nan_quaternion(backend):
    odmp = _orientation(backend)
    wild = odmp.with_weights(odmp.weights * 1e150)
    try:
        run = wild.start(Q0, QG, tau=0.1)
    except dmpkit.DMPError:
        return  # refused at the start: also fine
    out = np.zeros(11)
    for _ in range(200):
        try:
            run.step_into(0.002, out)
        except dmpkit.DMPError as exc:
            assert "floating-point" in str(exc)
            break
        assert np.isfinite(out).all() and np.linalg.norm(run.error) <= 1e6


@pytest.mark.parametrize("backend", BACKENDS)
def test_an_acceleration_that_overflows_only_when_divided_by_tau_is_refused(backend):
    # yd = 1e306 at tau = 0.01: z = tau yd and tau z-dot = -alpha_z z are finite (1e304,
    # 2.5e305), the acceleration a runner reports, tau z-dot / tau^2, is not
    run = position(backend).start(Y0, G, tau=0.01)
    run.step(0.0001)
    before = _state(run)
    with pytest.raises(dmpkit.DMPError, match="floating-point"):
        run.step(0.0001, yd=[1e306, 0.0, 0.0])
    assert _state(run) == before
    run.step(0.0001, yd=[1e3, 0.0, 0.0])  # a finite measurement is taken again
    assert np.isfinite(run.vel).all() and np.isfinite(run.acc).all()


# -- the step-size check counts the obstacles' term -------------------------------------------

# At the edge of the stability region a rollout may overshoot its goal (over 500 random obstacle
# scenes at the largest accepted step we measured at most 2.9 times the start-goal distance); a
# divergent one leaves by orders of magnitude (38 m to 79 km from a 0.9 m reach before the
# check counted obstacles).
ACCEPTED_OVERSHOOT = 5.0


def _advised_dt(message: str) -> float:
    m = re.search(r"use dt <= ([0-9.e+-]+) s", message)
    assert m, message
    return float(m.group(1))


@pytest.mark.parametrize("backend", BACKENDS)
def test_default_obstacles_at_a_coarse_step_are_refused_with_a_step_that_works(backend):
    dmp = position(backend)
    obstacles = dmpkit.Obstacles([0.5 * (Y0 + G)])
    dmp.rollout(Y0, G, dt=0.04)  # without obstacles the step is stable
    with pytest.raises(dmpkit.DMPError, match="obstacles of steering gain") as info:
        dmp.rollout(Y0, G, dt=0.04, obstacles=obstacles)
    dt = _advised_dt(str(info.value))
    out = dmp.rollout(Y0, G, dt=dt, obstacles=obstacles, duration=3.0)
    reach = np.linalg.norm(G - Y0)
    assert np.linalg.norm(out.pos - G, axis=1).max() <= ACCEPTED_OVERSHOOT * reach
    run = dmp.start(Y0, G, obstacles=obstacles)  # a runner checks its steps the same way
    with pytest.raises(dmpkit.DMPError, match="obstacles of steering gain"):
        run.step(0.04)
    run.step(dt)


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_huge_obstacle_gain_is_refused_at_a_control_step(backend):
    # gamma = 3e7 at dt = 0.002 went 1e34 m away before
    obstacles = dmpkit.Obstacles([0.5 * (Y0 + G)], gamma=3e7)
    with pytest.raises(dmpkit.DMPError, match="would diverge"):
        position(backend).rollout(Y0, G, dt=0.002, obstacles=obstacles)


@pytest.mark.parametrize(("integrator", "per_tau"), [("euler", 0.0144), ("rk4", 0.0486)])
def test_one_default_obstacle_limits_the_step_as_the_readme_says(integrator, per_tau):
    dmp = position()
    with pytest.raises(dmpkit.DMPError) as info:
        dmp.rollout(Y0, G, dt=1.0, obstacles=dmpkit.Obstacles([G]), integrator=integrator)
    tau = dmp.rollout(Y0, G).t[-1]  # the demonstration's duration: tau_d
    assert _advised_dt(str(info.value)) / tau == pytest.approx(per_tau, abs=1e-4)


def test_both_backends_advise_the_same_largest_step():
    scenes = [(1, 1e3, 20 / np.pi), (8, 1e3, 20 / np.pi), (2, 1e3, 0.5), (1, 1e2, 0.0), (3, 3e7, 1)]
    for integrator in ("euler", "rk4"):
        for m, gamma, beta in scenes:
            obstacles = dmpkit.Obstacles(np.tile(0.5 * (Y0 + G), (m, 1)), gamma=gamma, beta=beta)
            advised = []
            for backend in BACKENDS:
                with pytest.raises(dmpkit.DMPError) as info:
                    position(backend).rollout(
                        Y0, G, dt=10.0, obstacles=obstacles, integrator=integrator
                    )
                advised.append(_advised_dt(str(info.value)))
            # both bisect the same map to 60 halvings and print 5 digits rounded down
            assert advised[0] == pytest.approx(advised[1], rel=1e-4), (integrator, m, gamma, beta)


@pytest.mark.slow
@pytest.mark.parametrize("integrator", ["euler", "rk4"])
def test_random_obstacle_scenes_stay_bounded_at_the_largest_accepted_step(integrator):
    dmp = dmpkit.PositionDMP(n_kernels=30).fit(T, Y)
    reach = np.linalg.norm(G - Y0)
    rng = np.random.default_rng(11)
    checked = 0
    while checked < 60:
        m = int(rng.integers(1, 9))
        gamma = float(rng.choice([1e2, 1e3, 1e4]))
        beta = float(rng.choice([20 / np.pi, 3.0, 0.5, 0.0]))
        centers = Y0 + (G - Y0) * rng.uniform(0.1, 0.9) + rng.normal(0, 0.05, 3)
        obstacles = dmpkit.Obstacles(centers + rng.normal(0, 0.01, (m, 3)), gamma=gamma, beta=beta)
        try:
            dmp.rollout(Y0, G, dt=0.05, obstacles=obstacles, integrator=integrator)
            dt = 0.05
        except dmpkit.DMPError as exc:
            dt = _advised_dt(str(exc))
        if 3.0 / dt > 3e5:
            continue  # too fine a step to roll out here
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", dmpkit.DMPWarning)  # long rollouts
            out = dmp.rollout(Y0, G, dt=dt, obstacles=obstacles, integrator=integrator, duration=3)
        far = np.linalg.norm(out.pos - G, axis=1).max()
        assert far <= ACCEPTED_OVERSHOOT * reach, (m, gamma, beta, dt, far)
        checked += 1
