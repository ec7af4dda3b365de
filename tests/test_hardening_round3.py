"""What an adversarial user tries on the closed-loop, any-dimension, obstacle, batch and
interruption surfaces: every attempt ends in a clear DMPError (or MemoryError /
KeyboardInterrupt), a correct result, or a documented behaviour -- never an abort, a hang, a
PanicException or a silent NaN. Both backends where both have the surface."""

from __future__ import annotations

import os
import signal
import stat
import threading
import time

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
