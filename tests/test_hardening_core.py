"""Defects that used to hang, abort or silently corrupt: fork safety, the memory limit and
fallible allocation, Ctrl-C in long calls, non-finite results, inconsistent model files, the
parts of a Cartesian runner, empty batches. Whatever could hang or take the machine's memory runs
in a child process with a timeout and an address-space cap."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
import warnings

import numpy as np
import pytest
from helpers import BACKENDS, Q0, QG, Y0, G, Q, T, Y, fitted, params

import dmpkit
from dmpkit import _core

#: A child that does not finish within this many seconds is hung (the work itself takes < 5 s).
CHILD_TIMEOUT = 90
#: Address-space cap of children that must refuse before allocating: the interpreter, numpy and
#: the thread pool's stacks need well under 1.5 GiB; the refused requests need several GiB.
CHILD_ADDRESS_SPACE = 3 << 30

PRELUDE = """
import resource, sys, time, os, signal
import numpy as np
import dmpkit
t = np.linspace(0.0, 1.0, 501)
s = t**3 * (10 - 15 * t + 6 * t**2)
y = np.stack([s, 0.5 * s, 0.2 * np.sin(np.pi * s)], axis=1)
q = np.stack([np.cos(0.3 * s), 0 * s, np.sin(0.3 * s), 0 * s], axis=1)
"""


def run_child(body: str, address_space: int | None = None) -> subprocess.CompletedProcess:
    """Run ``body`` after PRELUDE in a fresh interpreter; optionally cap its address space."""
    cap = ""
    if address_space is not None:
        cap = f"resource.setrlimit(resource.RLIMIT_AS, ({address_space}, {address_space}))\n"
    code = PRELUDE + cap + textwrap.dedent(body)
    return subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=CHILD_TIMEOUT
    )


def assert_ok(res: subprocess.CompletedProcess) -> str:
    assert res.returncode == 0, (
        f"exit {res.returncode}\nstdout:\n{res.stdout}\nstderr:\n{res.stderr}"
    )
    return res.stdout


# -- fork safety ------------------------------------------------------------------------------
def test_forked_pool_workers_fit_and_batch():
    # The parent uses the thread pool first (fit, Cartesian fit, batches), then forks workers
    # that do the same: they used to wait forever for the parent's pool threads.
    out = assert_ok(
        run_child(
            """
            import multiprocessing as mp

            def job(i):
                d = dmpkit.PositionDMP(n_kernels=30).fit(t, y)
                c = dmpkit.CartesianDMP(n_kernels=30).fit(t, y, q)
                o = dmpkit.OrientationDMP(n_kernels=30).fit(t, q)
                b = d.rollout_batch(np.zeros((4, 3)), np.ones((4, 3)) * (i + 1))
                ob = o.rollout_batch(np.tile(q[0], (3, 1)), np.tile(q[-1], (3, 1)))
                return float(b.pos[:, -1].sum() + ob.quat[:, -1, 0].sum() + c.weights.sum())

            expected = [job(i) for i in range(4)]
            with mp.get_context("fork").Pool(2) as pool:
                got = pool.map(job, range(4))
            assert got == expected, (got, expected)
            print("ok")
            """
        )
    )
    assert out.strip() == "ok"


@pytest.mark.skipif(not hasattr(os, "fork"), reason="os.fork is POSIX only")
def test_os_fork_child_and_grandchild_fit():
    out = assert_ok(
        run_child(
            """
            def work():
                d = dmpkit.PositionDMP(n_kernels=30).fit(t, y)
                return d.rollout_batch(np.zeros((8, 3)), np.ones((8, 3))).pos[:, -1].sum()

            ref = work()
            pid = os.fork()
            if pid == 0:
                ok = work() == ref
                gpid = os.fork()  # a fork of a fork gets a pool of its own again
                if gpid == 0:
                    os._exit(0 if work() == ref else 3)
                _, st = os.waitpid(gpid, 0)
                os._exit(0 if ok and os.waitstatus_to_exitcode(st) == 0 else 4)
            _, status = os.waitpid(pid, 0)
            print(os.waitstatus_to_exitcode(status))
            """
        )
    )
    assert out.strip() == "0"


# -- memory limit -----------------------------------------------------------------------------
@pytest.mark.parametrize("backend", BACKENDS)
def test_oversized_calls_refused_before_allocating(backend):
    out = assert_ok(
        run_child(
            f"""
            d = dmpkit.PositionDMP(n_kernels=30, backend="{backend}").fit(t, y)
            c = dmpkit.CartesianDMP(n_kernels=30, backend="{backend}").fit(t, y, q)
            cases = {{
                # 4.4 GB of position samples from a mistyped dt
                "rollout": lambda: d.rollout(y[0], y[-1], dt=4e-8),
                # 5 GB of Cartesian samples
                "cartesian": lambda: c.rollout(y[0], y[-1], q[0], q[-1], dt=4e-8),
                # a million goals, 43 GB
                "batch": lambda: d.rollout_batch(np.zeros((10**6, 3)), np.ones((10**6, 3))),
                # least squares with 1e5 kernels: an 80 GB dense system
                "ls": lambda: dmpkit.PositionDMP(
                    n_kernels=100_000, train="ls", backend="{backend}"
                ).fit(t, y),
            }}
            for name, call in cases.items():
                try:
                    call()
                except dmpkit.DMPError as e:
                    m = str(e)
                    assert "memory" in m and "limit" in m and "bytes" in m, m
                    print(name, "refused:", m)
                else:
                    raise SystemExit(name + " was not refused")
            """,
            address_space=CHILD_ADDRESS_SPACE,
        )
    )
    assert out.count("refused") == 4
    assert "chunks of at most" in out  # the batch message says how to split it
    assert "fewer kernels" in out


def test_allocation_failure_within_the_limit_is_memory_error_not_abort():
    # The limit raised above what the child may map: the allocation itself fails and must come
    # back as MemoryError (Rust's default is to abort the whole interpreter).
    out = assert_ok(
        run_child(
            """
            d = dmpkit.PositionDMP(n_kernels=30).fit(t, y)
            dmpkit.set_memory_limit(1 << 40)
            for call in (
                lambda: d.rollout(y[0], y[-1], dt=1e-7),
                lambda: d.rollout_batch(np.zeros((200, 3)), np.ones((200, 3)), dt=1e-5),
            ):
                try:
                    call()
                except MemoryError as e:
                    print("MemoryError:", e)
                else:
                    raise SystemExit("allocated beyond the address-space cap?")
            print(d.rollout(y[0], y[-1]).pos.shape)  # still usable afterwards
            """,
            address_space=1 << 30,
        )
    )
    assert out.count("MemoryError") == 2 and "(501, 3)" in out


def test_memory_limit_is_adjustable_and_shared_by_backends():
    default = dmpkit.get_memory_limit()
    assert default == 2 << 30
    for backend in BACKENDS:
        d = fitted("position", backend)
        with dmpkit.memory_limit(10_000):
            with pytest.raises(dmpkit.DMPError, match="rollout of 301 samples.*limit"):
                d.rollout(Y0, G, dt=0.004)
            with pytest.raises(dmpkit.DMPError, match="batch of 3 rollouts"):
                d.rollout_batch(np.zeros((3, 3)), np.ones((3, 3)), dt=0.004)
        assert dmpkit.get_memory_limit() == default
        d.rollout(Y0, G, dt=0.004)
    for bad in (0, -1, 2**64, 1.5, "1GB", True):
        with pytest.raises(dmpkit.DMPError, match="nbytes"):
            dmpkit.set_memory_limit(bad)
    assert dmpkit.get_memory_limit() == default


# -- Ctrl-C -----------------------------------------------------------------------------------
#: SIGINT must stop a long call within this many seconds: the library's promise (README,
#: "Reliability"). Calls poll about every 50 ms; the longest pass between two looks at the clock
#: (a derivative of 2·10⁶ samples) takes up to ~100 ms, more on a loaded machine (measured
#: 7-240 ms on 2 cores while other work ran).
INTERRUPT_LATENCY = 0.5

INTERRUPT_CASES = {
    "rollout": "d.rollout(y[0], y[-1], dt=1e-7)",
    "batch": "d.rollout_batch(np.zeros((40, 3)), np.ones((40, 3)), dt=2e-6)",
    "cartesian_rollout": "c.rollout(y[0], y[-1], q[0], q[-1], dt=2e-7)",
    "fit": "dmpkit.PositionDMP(n_kernels=3000, kernel_width=20.0).fit(tt, yy)",
    "cartesian_fit": "dmpkit.CartesianDMP(n_kernels=3000, kernel_width=20.0).fit(tt, yy, qq)",
    # 200 000 samples: the two parts are fitted side by side on worker threads
    "cartesian_fit_side_by_side": (
        "dmpkit.CartesianDMP(n_kernels=3000, kernel_width=100.0).fit(tt[:m], yy[:m], qq[:m])"
    ),
    # few, expensive steps (8 000 of a 3000-D DMP): polled by the work, not the step count
    "wide_batch": "w.rollout_batch(yw[[0] * 4], yw[[-1] * 4], dt=5e-4)",
    # the compiled CLIK loop of a DH arm over 10⁶ samples (about 4 s)
    "clik": "clik.track(robot, q0, ctraj)",
}

#: What a case needs besides the shared models, made before the clock starts.
INTERRUPT_SETUP = {
    "clik": """
    from dmpkit import clik
    from dmpkit.robots import KukaLWR4
    robot = KukaLWR4()
    s5 = 10 * t**3 - 15 * t**4 + 6 * t**5
    yc = np.array([0.5, -0.1, 0.4]) + s5[:, None] * np.array([0.0, 0.2, 0.0])
    th = 0.4 * s5
    qc = np.stack([0 * th, -np.sin(th / 2), np.cos(th / 2), 0 * th], axis=1)
    cd = dmpkit.CartesianDMP(n_kernels=20).fit(t, yc, qc)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # a rollout of 10⁶ samples
        ctraj = cd.rollout(yc[0], [0.5, 0.2, 0.3], qc[0], qc[-1], dt=2e-6, duration=2.0)
    q0 = clik.initial_configuration(robot, ctraj.pos[0], ctraj.quat[0])
    """,
}


@pytest.mark.slow
@pytest.mark.parametrize("case", sorted(INTERRUPT_CASES))
def test_ctrl_c_stops_a_long_call(case):
    body = f"""
    d = dmpkit.PositionDMP(n_kernels=30).fit(t, y)
    c = dmpkit.CartesianDMP(n_kernels=30).fit(t, y, q)
    n = 2_000_000
    tt = np.arange(n) * 1e-4
    u = tt / tt[-1]
    ss = u**3 * (10 - 15 * u + 6 * u**2)
    yy = np.stack([ss, 0.5 * ss, 0.2 * np.sin(np.pi * ss)], axis=1)
    qq = np.stack([np.cos(0.3 * ss), 0 * ss, np.sin(0.3 * ss), 0 * ss], axis=1)
    m = 200_000
    tw = np.linspace(0, 1, 50)
    yw = np.outer(tw**2, np.linspace(0, 1, 3000) + 0.1)
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the original formulation's amplification warnings
        w = dmpkit.DMP(n_kernels=200, formulation="original").fit(tw, yw)
    {textwrap.dedent(INTERRUPT_SETUP.get(case, "")).replace(chr(10), chr(10) + "    ")}
    import threading
    sent = []

    def ctrl_c():  # another thread presses Ctrl-C while the call runs without the GIL
        sent.append(time.monotonic())
        os.kill(os.getpid(), signal.SIGINT)

    start = time.monotonic()
    threading.Timer(0.3, ctrl_c).start()
    try:
        {INTERRUPT_CASES[case]}
    except KeyboardInterrupt:
        print("interrupted", time.monotonic() - sent[0], time.monotonic() - start)
    else:
        print("finished", time.monotonic() - start)
    """
    out = assert_ok(run_child(body)).split()
    assert out[0] == "interrupted", out
    latency, total = float(out[1]), float(out[2])
    assert latency < INTERRUPT_LATENCY, f"KeyboardInterrupt {latency:.3f} s after SIGINT"
    assert total < 2.0


@pytest.mark.slow
def test_interrupted_fit_leaves_the_model_unchanged():
    out = assert_ok(
        run_child(
            """
            d = dmpkit.PositionDMP(n_kernels=3000, kernel_width=20.0).fit(t, y)
            w = d.weights.copy()
            n = 2_000_000
            tt = np.arange(n) * 1e-4
            yy = np.stack([tt, -tt, np.sin(tt)], axis=1)
            import threading
            threading.Timer(0.3, lambda: os.kill(os.getpid(), signal.SIGINT)).start()
            try:
                d.fit(tt, yy)
            except KeyboardInterrupt:
                print("interrupted", np.array_equal(d.weights, w))
            """
        )
    )
    assert out.split() == ["interrupted", "True"]


# -- non-finite results -----------------------------------------------------------------------
@pytest.mark.parametrize("backend", BACKENDS)
def test_overflowing_rollout_is_an_error_not_nan(backend):
    d = fitted("position", backend)
    far = np.array([1e307, -1e307, 1e307])
    with pytest.raises(dmpkit.DMPError, match="overflows the range of floating-point"):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # numpy's own overflow warnings
            d.rollout(-far, far, dt=0.004)


@pytest.mark.parametrize("backend", BACKENDS)
def test_runner_whose_start_or_goal_overflows_is_refused(backend):
    # (a step that overflows from a finite state keeps the state: a cargo unit test in system.rs)
    d = fitted("position", backend)
    far = np.array([1e307, -1e307, 1e307])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        with pytest.raises(dmpkit.DMPError, match="overflow"):
            d.start(-far, far)
        run = d.start(Y0, G)
        run.step(0.004)
        before = (run.pos.copy(), run.vel.copy(), run.acc.copy(), run.goal.copy())
        with pytest.raises(dmpkit.DMPError, match="goal is unchanged"):
            run.set_goal(far)
    after = (run.pos, run.vel, run.acc, run.goal)
    for a, b in zip(before, after):
        np.testing.assert_array_equal(a, b)
    c = fitted("cartesian", backend)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        with pytest.raises(dmpkit.DMPError, match="overflow"):
            c.start(-far, far, Q0, QG)


@pytest.mark.parametrize("backend", BACKENDS)
def test_stability_check_is_not_fooled_by_nan(backend):
    # rk4 with a step so large that the amplification overflows to inf/NaN: refused, and the
    # hint does not offer rk4 again
    d = fitted("position", backend, alpha_z=1e150, beta_z=2.5e149)
    with pytest.raises(dmpkit.DMPError, match="dt") as e:
        d.rollout(Y0, G, dt=0.004, integrator="rk4")
    msg = str(e.value)
    assert "'rk4'" not in msg and "dt <= 0 " not in msg and "dt <= 0.0" not in msg
    assert len(msg) < 400


def test_gains_whose_products_overflow_are_refused():
    for backend in BACKENDS:
        with pytest.raises(dmpkit.DMPError):
            dmpkit.PositionDMP(alpha_z=1e200, beta_z=1e200, backend=backend).fit(T, Y)
    with pytest.raises(dmpkit.DMPError, match="alpha_z"):
        _core.PositionEngine(params(20, 1e200, 1e200, 4.61, "global", "lwr", 0.0, 1.0))


def test_huge_floats_are_printed_with_an_exponent():
    d = fitted("position", "rust")
    with pytest.raises(dmpkit.DMPError) as e:
        d.start(Y0, G).step(1e308)
    assert "1e308" in str(e.value) and len(str(e.value)) < 400


# -- model files ------------------------------------------------------------------------------
def _doc(kind="cartesian"):
    return json.loads(dmpkit.dumps(fitted(kind, "rust")))


@pytest.mark.parametrize(
    "field, value",
    [("tau_demo", 0.5), ("duration_demo", 0.9), ("centers", None), ("widths", None)],
)
def test_cartesian_file_whose_parts_disagree_is_refused(field, value):
    doc = _doc()
    part = doc["orientation"]
    if field == "centers":
        part["centers"] = list(np.array(part["centers"]) * (1 + 1e-12))
    elif field == "widths":
        part["widths"] = list(np.array(part["widths"]) * (1 + 1e-12))
    else:
        part[field] = value
    with pytest.raises(dmpkit.DMPError):
        dmpkit.loads(json.dumps(doc))


@pytest.mark.parametrize(
    "edit, match",
    [
        # two huge weights: a column sum of |w| overflows, and so could F(x)
        (lambda p: p["weights"].__setitem__(slice(0, 2), [[1e308] * 3] * 2), "weights"),
        (lambda p: p["centers"].__setitem__(0, 2.0), "centers"),
        (lambda p: p["widths"].__setitem__(3, p["widths"][3] * 1e6), "widths"),
        (lambda p: p.__setitem__("plane_normal", [1e300, 0.0, 0.0]), "plane_normal"),
    ],
)
def test_model_file_values_that_overflow_in_use_are_refused(edit, match):
    doc = _doc("position")
    edit(doc["position"])
    with pytest.raises(dmpkit.DMPError, match=match):
        dmpkit.loads(json.dumps(doc))


def test_model_file_with_overflowing_gains_is_refused():
    doc = _doc("position")
    doc["params"]["alpha_z"] = 1e308
    with pytest.raises(dmpkit.DMPError, match="alpha_z"):
        dmpkit.loads(json.dumps(doc))


def test_model_text_with_a_byte_order_mark_loads():
    text = dmpkit.dumps(fitted("position", "rust"))
    engine = _core.model_from_json("\ufeff" + text)
    assert engine.to_json() == text


def test_huge_field_in_a_model_file_gives_a_short_message():
    doc = _doc("position")
    doc["params"]["formulation"] = "x" * 1_000_000
    with pytest.raises(dmpkit.DMPError) as e:
        _core.model_from_json(json.dumps(doc))
    assert len(str(e.value)) < 500
    doc = _doc("position")
    doc["y" * 1_000_000] = 1
    with pytest.raises(dmpkit.DMPError) as e:
        _core.model_from_json(json.dumps(doc))
    assert len(str(e.value)) < 500


# -- Cartesian runner parts -------------------------------------------------------------------
def test_cartesian_runner_parts_are_live_read_only_views():
    c = fitted("cartesian", "rust")
    run = c.start(Y0, G, Q0, QG)
    pos, ori = run.position, run.orientation
    for _ in range(5):
        run.step(0.004)
    np.testing.assert_array_equal(pos.pos, run.pos)
    np.testing.assert_array_equal(ori.quat, run.quat)
    assert pos.t == ori.t == run.t and pos.phase == run.phase
    np.testing.assert_array_equal(pos.goal, run.goal)
    np.testing.assert_array_equal(ori.goal, run.q_goal)
    assert pos.tau == ori.tau == run.tau
    for part in (pos, ori):
        for call in (
            lambda p: p.step(0.004),
            lambda p: p.step_into(0.004, np.zeros(10)),
            lambda p: p.set_goal(G),
        ):
            with pytest.raises(dmpkit.DMPError, match="read-only view"):
                call(part)
    np.testing.assert_array_equal(pos.pos, run.pos)  # nothing moved


# -- empty batches ----------------------------------------------------------------------------
@pytest.mark.parametrize("backend", BACKENDS)
def test_empty_batch_keeps_the_sample_axis(backend):
    d = fitted("position", backend)
    tr = d.rollout_batch(np.zeros((0, 3)), np.zeros((0, 3)), dt=0.004)
    k = d.rollout(Y0, G, dt=0.004).t.shape[0]
    assert tr.pos.shape == tr.vel.shape == tr.acc.shape == (0, k, 3)
    o = fitted("orientation", backend)
    ot = o.rollout_batch(np.zeros((0, 4)), np.zeros((0, 4)), dt=0.004)
    assert ot.quat.shape == (0, k, 4) and ot.omega.shape == (0, k, 3)


# -- runner inputs ----------------------------------------------------------------------------
@pytest.mark.parametrize(
    "goal, match",
    [
        (np.array([1 + 1j, 2, 3]), "complex"),
        ([1j, 0, 0], "complex"),
        (np.ma.masked_array([1.0, 2.0, 3.0], mask=[0, 1, 0]), "masked"),
    ],
)
def test_runner_set_goal_refuses_complex_and_masked(goal, match):
    run = fitted("position", "rust").start(Y0, G)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no ComplexWarning on the way
        with pytest.raises(dmpkit.DMPError, match=match):
            run.set_goal(goal)
    np.testing.assert_array_equal(run.goal, G)
    run.set_goal(np.ma.masked_array(G, mask=False))  # nothing masked: accepted


def test_core_refuses_near_duplicate_time_stamps():
    t = np.arange(501) * 0.002
    t[200] = t[199] + 1e-9
    y = np.stack([t, -t, t**2], axis=1)
    eng = _core.PositionEngine(params(20, 80.0, 20.0, 4.61, "global", "lwr", 0.0, 1.0))
    with pytest.raises(dmpkit.DMPError, match=r"t\[200\] - t\[199\].*median") as e:
        eng.fit(t, y)
    assert "drop sample 200" in str(e.value)
    t2 = np.arange(501) * 0.002 * (1 + 0.3 * np.sin(np.arange(501)))  # jitter is fine
    eng.fit(np.cumsum(np.abs(t2) + 1e-3), y)


def test_orientation_parts_share_time_stamps_rule():
    t = T.copy()
    t[5] = t[4] + (t[5] - t[4]) * 1e-6
    with pytest.raises(dmpkit.DMPError, match="median"):
        _core.OrientationEngine(params(20, 80.0, 20.0, 4.61, "global", "lwr", 0.0, 1.0)).fit(t, Q)


def test_signal_module_unaffected_after_long_calls():
    # the polling restores nothing it did not set: Python's own SIGINT handler stays in place
    d = fitted("position", "rust")
    d.rollout(Y0, G, dt=0.004)
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler or callable(
        signal.getsignal(signal.SIGINT)
    )


def test_ctrl_c_in_a_worker_thread_call_does_not_poll():
    # calls from other threads never see signals; they must simply complete
    import threading

    d = fitted("position", "rust")
    res = {}
    th = threading.Thread(target=lambda: res.update(tr=d.rollout(Y0, G, dt=1e-4)))
    start = time.monotonic()
    th.start()
    th.join(timeout=CHILD_TIMEOUT)
    assert not th.is_alive() and res["tr"].pos.shape[1] == 3
    assert time.monotonic() - start < CHILD_TIMEOUT
