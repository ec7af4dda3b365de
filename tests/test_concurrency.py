"""Threads: many runners stepping in parallel Python threads, and many threads calling rollout /
rollout_batch / fit / save-load on shared or separate models, give exactly (bit for bit) the
serial results. The Rust runner's step holds the GIL for its whole call; rollouts, batches and
fits release it (tests/test_api.py checks that they do), so these are real races if the core
shared any mutable state."""

from __future__ import annotations

import pickle
import sys
import threading
import time

import numpy as np
import pytest
from helpers import Q0, QG, Y0, G, Q, T, Y, qexp, qmul

import dmpkit

N_THREADS = 8
STEPS = 300
DT = 0.004
#: A thread that has not finished after this long is hung (every job here takes < 1 s).
JOIN_TIMEOUT_S = 60.0
#: Switch threads as often as CPython allows, so Python-level interleaving is maximal.
SWITCH_INTERVAL_S = 1e-6


@pytest.fixture(autouse=True)
def _frequent_thread_switches():
    old = sys.getswitchinterval()
    sys.setswitchinterval(SWITCH_INTERVAL_S)
    try:
        yield
    finally:
        sys.setswitchinterval(old)


def in_threads(jobs):
    """Runs each zero-argument callable in its own thread, all released together by a barrier;
    returns the results in order and re-raises the first exception."""
    barrier = threading.Barrier(len(jobs))
    results, errors = [None] * len(jobs), [None] * len(jobs)

    def worker(i):
        try:
            barrier.wait()
            results[i] = jobs[i]()
        except BaseException as exc:  # re-raised in the main thread
            errors[i] = exc

    threads = [threading.Thread(target=worker, args=(i,)) for i in range(len(jobs))]
    for th in threads:
        th.start()
    for th in threads:
        th.join(JOIN_TIMEOUT_S)
        assert not th.is_alive(), "a worker thread hung"
    for exc in errors:
        if exc is not None:
            raise exc
    return results


def serially(jobs):
    return [job() for job in jobs]


def assert_identical(a, b) -> None:
    """Bit-for-bit equality of nested results (arrays, dataclasses, tuples, lists)."""
    if hasattr(a, "__dataclass_fields__"):
        for name in a.__dataclass_fields__:
            assert_identical(getattr(a, name), getattr(b, name))
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b)
        for x, y in zip(a, b):
            assert_identical(x, y)
    else:
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))


def _model(kind: str, backend: str = "rust"):
    params = dict(n_kernels=20, backend=backend)
    if kind == "position":
        return dmpkit.PositionDMP(**params).fit(T, Y)
    if kind == "orientation":
        return dmpkit.OrientationDMP(**params).fit(T, Q)
    return dmpkit.CartesianDMP(**params).fit(T, Y, Q)


def _case(i: int):
    """Thread i's start, goal and goal change (all different)."""
    off = 0.03 * i * np.array([1.0, -0.5, 0.7])
    turn = qexp(np.array([0.05 * i, -0.1, 0.02 * i]) / 2)
    return dict(
        y0=Y0 + off,
        g=G - off,
        g2=G + np.array([0.1, 0.05 * i, -0.1]),
        q0=qmul(turn, Q0),
        qg=qmul(turn, QG),
        qg2=qmul(qexp(np.array([0.2, 0.0, -0.05 * i]) / 2), QG),
        integrator="rk4" if i % 2 else "euler",
        rotation=dmpkit.Workbench((0.0, 0.1 * i, 1.0)) if i % 3 else "free",
    )


def _runner_job(model, kind: str, i: int):
    """Start a runner, step it with step_into, change the goal midway; returns every state."""
    c = _case(i)
    kw = dict(integrator=c["integrator"], rotation=c["rotation"])

    def job():
        if kind == "position":
            run, size = model.start(c["y0"], c["g"], **kw), 10
            new_goal = (c["g2"],)
        elif kind == "orientation":
            run, size = model.start(c["q0"], c["qg"], **kw), 11
            new_goal = (c["qg2"],)
        else:
            run, size = model.start(c["y0"], c["g"], c["q0"], c["qg"], **kw), 20
            new_goal = (c["g2"], c["qg2"])
        out = np.empty((STEPS, size))
        buf = np.empty(size)
        for k in range(STEPS):
            if k == STEPS // 2:
                run.set_goal(*new_goal)
            run.step_into(DT, buf)
            out[k] = buf
        return out

    return job


@pytest.mark.parametrize("kind", ["position", "orientation", "cartesian"])
def test_threads_stepping_their_own_runners_equal_serial(kind):
    model = _model(kind)
    jobs = [_runner_job(model, kind, i) for i in range(N_THREADS)]
    expected = serially(jobs)
    for _ in range(5):  # a few rounds: different interleavings each time
        assert_identical(in_threads(jobs), expected)
    # the jobs really differ, so equality is not vacuous
    assert not np.array_equal(expected[0], expected[1])


@pytest.mark.parametrize("kind", ["position", "orientation", "cartesian"])
def test_one_runner_stepped_from_many_threads_equals_serial_steps(kind):
    """step holds the GIL for the whole call, so concurrent calls on one runner serialise: with
    one dt for all, N threads x k steps end exactly where N k serial steps end."""
    model = _model(kind)
    c = _case(1)
    if kind == "position":
        make = lambda: model.start(c["y0"], c["g"])  # noqa: E731
    elif kind == "orientation":
        make = lambda: model.start(c["q0"], c["qg"])  # noqa: E731
    else:
        make = lambda: model.start(c["y0"], c["g"], c["q0"], c["qg"])  # noqa: E731
    shared, serial = make(), make()
    per_thread = 50

    def job():
        for _ in range(per_thread):
            shared.step(DT)

    in_threads([job] * N_THREADS)
    for _ in range(per_thread * N_THREADS):
        serial.step(DT)
    names = [n for n in ("pos", "vel", "acc", "quat", "omega", "omega_dot") if hasattr(serial, n)]
    for name in names:
        np.testing.assert_array_equal(getattr(shared, name), getattr(serial, name), err_msg=name)
    assert shared.phase == serial.phase
    assert shared.t == pytest.approx(serial.t, rel=1e-12)


def _rollout_jobs(model, kind: str):
    jobs = []
    for i in range(N_THREADS):
        c = _case(i)
        kw = dict(dt=0.001, integrator=c["integrator"], rotation=c["rotation"])
        if kind == "position":
            if i % 2:
                jobs.append(lambda c=c, kw=kw: model.rollout(c["y0"], c["g"], **kw))
            else:
                starts = c["y0"] + 0.01 * np.arange(16)[:, None]
                goals = c["g"] - 0.02 * np.arange(16)[:, None]
                jobs.append(lambda s=starts, g=goals, kw=kw: model.rollout_batch(s, g, **kw))
        elif kind == "orientation":
            if i % 2:
                jobs.append(lambda c=c, kw=kw: model.rollout(c["q0"], c["qg"], **kw))
            else:
                rots = qexp(0.02 * np.outer(np.arange(16), [1.0, -1.0, 0.5]))
                qs, gs = qmul(rots, c["q0"]), qmul(rots, c["qg"])
                jobs.append(lambda s=qs, g=gs, kw=kw: model.rollout_batch(s, g, **kw))
        else:
            jobs.append(lambda c=c, kw=kw: model.rollout(c["y0"], c["g"], c["q0"], c["qg"], **kw))
    return jobs


@pytest.mark.parametrize("kind", ["position", "orientation", "cartesian"])
def test_concurrent_rollouts_on_a_shared_model_equal_serial(kind):
    model = _model(kind)
    jobs = _rollout_jobs(model, kind)
    expected = serially(jobs)
    for _ in range(5):
        assert_identical(in_threads(jobs), expected)
    # and the model is unchanged by all that
    assert_identical(serially(jobs), expected)


def test_concurrent_rollouts_and_runners_mixed():
    """Rollouts (GIL released) and runners (GIL held) on one model at the same time."""
    model = _model("cartesian")
    jobs = _rollout_jobs(model, "cartesian")[:4] + [
        _runner_job(model, "cartesian", i) for i in range(4)
    ]
    expected = serially(jobs)
    assert_identical(in_threads(jobs), expected)


def test_numpy_backend_in_threads_equals_serial():
    """The reference engines too (sparingly: they are slow)."""
    model = _model("position", backend="numpy")

    def rollout_job(c):
        return lambda: model.rollout(c["y0"], c["g"], 0.01, integrator=c["integrator"])

    jobs = [rollout_job(_case(i)) for i in range(4)]
    run_model = _model("orientation", backend="numpy")

    def runner_job():
        run = run_model.start(Q0, QG)
        out = []
        for _ in range(40):
            run.step(0.01)
            out.append(np.array(run.quat, copy=True))
        return out

    jobs.append(runner_job)
    expected = serially(jobs)
    assert_identical(in_threads(jobs), expected)


def test_concurrent_fits_on_separate_models_equal_serial():
    def job(i):
        def fit():
            m = dmpkit.CartesianDMP(n_kernels=20 + i, train="ls" if i % 2 else "lwr")
            m.fit(T, Y + 0.01 * i, Q)
            return m.weights, m.orientation_weights, m.rollout(Y0, G, Q0, QG, 0.01).pos

        return fit

    jobs = [job(i) for i in range(N_THREADS)]
    expected = serially(jobs)
    assert_identical(in_threads(jobs), expected)


def test_concurrent_save_load_and_pickle(tmp_path):
    """Persistence from many threads: every thread's reloaded copy (JSON string, file, pickle)
    rolls out bit for bit like the original."""
    models = [_model("position"), _model("orientation"), _model("cartesian")]

    def roll(m):
        if isinstance(m, dmpkit.PositionDMP):
            return m.rollout(Y0, G, 0.01).pos
        if isinstance(m, dmpkit.OrientationDMP):
            return m.rollout(Q0, QG, 0.01).quat
        return m.rollout(Y0, G, Q0, QG, 0.01).quat

    expected = [roll(m) for m in models]

    def job(i):
        def work():
            m = models[i % len(models)]
            path = tmp_path / f"model_{i}.json"
            m.save(path)
            copies = [
                dmpkit.loads(dmpkit.dumps(m)),
                dmpkit.load(path),
                pickle.loads(pickle.dumps(m)),
            ]
            return [roll(c) for c in copies]

        return work

    results = in_threads([job(i) for i in range(N_THREADS)])
    for i, res in enumerate(results):
        for r in res:
            np.testing.assert_array_equal(r, expected[i % len(models)])


def test_refit_while_another_thread_rolls_out():
    """Expected: the refit either waits for the rollout or is refused with DMPError; the
    in-flight rollout returns the old model's result."""
    m = dmpkit.PositionDMP(n_kernels=20).fit(T, Y)
    kw = dict(dt=1e-4, duration=60.0)  # ~600k samples, a few hundred ms
    expected = m.rollout(Y0, G, **kw).pos[-1]
    started, out = threading.Event(), {}

    def roll():
        started.set()
        out["pos"] = m.rollout(Y0, G, **kw).pos[-1]

    th = threading.Thread(target=roll)
    th.start()
    started.wait()
    time.sleep(0.05)  # the rollout is inside the core now, GIL released
    try:
        try:
            m.fit(T, Y + 0.1)
        except dmpkit.DMPError:
            pass
    finally:
        th.join(JOIN_TIMEOUT_S)
    np.testing.assert_array_equal(out["pos"], expected)


def test_reading_weights_while_a_fit_runs():
    """Properties read during a fit in another thread see the old or the new model, whole."""
    m = dmpkit.PositionDMP(n_kernels=20).fit(T, Y)
    w_old = m.weights
    big_t = np.linspace(0.0, T[-1], 200_001)
    big_y = np.stack([np.interp(big_t, T, Y[:, j]) for j in range(3)], axis=1)
    th = threading.Thread(target=lambda: m.fit(big_t, big_y))
    th.start()
    seen = [m.weights for _ in range(50)]
    th.join(JOIN_TIMEOUT_S)
    w_new = m.weights
    for w in seen:
        assert np.array_equal(w, w_old) or np.array_equal(w, w_new)
