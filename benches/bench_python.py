"""Side-by-side timings from Python: the Rust backend, the NumPy reference backend and, when it
is installed, movement_primitives, on the reference problem: one 3-D demonstration of 3851
samples at 500 Hz with 100 kernels, and a 7-joint motion with the same timing.

    python benches/bench_python.py            # full run (~1 min)
    python benches/bench_python.py --quick    # fewer repeats, smaller batch

Figures are medians of repeated runs; they drift from run to run and machine to machine, so read
the ratios (measured in this one run), not the absolute numbers.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import subprocess
import sys
import time
from typing import Callable

import numpy as np

import dmpkit
from dmpkit.layout import CARTESIAN, POSITION

SAMPLES = 3851
#: Memory limit for the batch measurement (bytes): the default bound of one call is 2 GiB.
BATCH_MEMORY = 8 << 30
DT = 0.002
N_KERNELS = 100
#: Weight sets of one policy-search update (PI^BB and CMA-ES typically sample 10-50).
WEIGHT_SETS = 24


def demo() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The paper's free-space demo path (section V), minimum-jerk timing, 7.7 s at 500 Hz."""
    t = np.arange(SAMPLES) * DT
    u = t / t[-1]
    s = u**3 * (10 - 15 * u + 6 * u**2)
    y0, g = np.array([-0.32, 0.54, 0.18]), np.array([0.11, 0.75, 0.4])
    y = y0 + s[:, None] * (g - y0) + np.sin(np.pi * s)[:, None] * np.array([0.0, -0.12, 0.15])
    r = s[:, None] * np.array([1.1, -0.6, 0.9])
    th = np.linalg.norm(r, axis=1, keepdims=True)
    half = np.hstack([np.cos(th / 2), np.sin(th / 2) * r / np.where(th > 0, th, 1)])
    q0 = np.array([0.37, 0.6263, -0.67, -0.14])
    q0 /= np.linalg.norm(q0)
    w1, v1 = half[:, :1], half[:, 1:]
    q = np.hstack([w1 * q0[0] - v1 @ q0[1:, None], w1 * q0[1:] + q0[0] * v1 + np.cross(v1, q0[1:])])
    return t, y, q


def joint_demo(t: np.ndarray) -> np.ndarray:
    """Seven joints from one configuration to another, each with its own bump, shape (T, 7)."""
    u = t / t[-1]
    s = u**3 * (10 - 15 * u + 6 * u**2)
    q0 = np.array([0.1, -0.4, 0.2, 1.1, -0.3, 0.6, 0.0])
    qg = np.array([0.9, 0.3, -0.5, 1.6, 0.4, -0.2, 1.2])
    bump = 0.1 * np.sqrt(np.arange(1, 8))[None, :] * np.sin(3 * s)[:, None]
    return q0 + s[:, None] * (qg - q0) + bump


J_START = np.array([0.0, -0.3, 0.3, 1.0, -0.2, 0.5, 0.1])
J_GOAL = np.array([1.0, 0.2, -0.6, 1.5, 0.5, -0.1, 1.4])

START, GOAL = np.array([-0.1, 0.0, 0.05]), np.array([0.4, 0.05, 0.7])
Q_START, Q_GOAL = np.array([0.74, 0.51, -0.42, 0.13]), np.array([0.72, -0.39, 0.48, -0.31])


def median_time(fn: Callable[[], object], repeats: int, per: int = 1) -> float:
    """Median wall time of ``fn`` over ``repeats`` runs, divided by ``per`` (seconds)."""
    fn()  # warm-up
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times) / per


def step_loop(run: object, n: int) -> Callable[[], None]:
    step = run.step  # type: ignore[attr-defined]

    def go() -> None:
        for _ in range(n):
            step(DT)

    return go


def fresh_steps(make_runner: Callable[[], object], n: int) -> Callable[[], None]:
    """n steps of a fresh runner: the phase sweeps a whole execution, like a real run."""

    def go() -> None:
        step = make_runner().step  # type: ignore[attr-defined]
        for _ in range(n):
            step(DT)

    return go


def fed_steps(make_runner: Callable[[], object], n: int, kind: int) -> Callable[[], None]:
    """``n`` steps of a fresh runner, each fed back the runner's measured state: ``kind`` 3 a
    position (``y``, ``yd``), 7 a pose (``y``, ``yd``, ``q``, ``omega``), from a preallocated
    state buffer as a control loop would."""

    def go() -> None:
        run = make_runner()
        lay = CARTESIAN if kind == 7 else POSITION
        buf = np.zeros(lay.size)
        run.step_into(DT, buf)
        s = run.step_into
        if kind == 7:
            for _ in range(n):
                s(DT, buf, y=buf[lay.pos], yd=buf[lay.vel], q=buf[lay.quat], omega=buf[lay.omega])
        else:
            for _ in range(n):
                s(DT, buf, y=buf[lay.pos], yd=buf[lay.vel])

    return go


def dmpkit_rows(backend: str, repeats: int, batch: int) -> dict[str, float]:
    t, y, q = demo()
    pos = dmpkit.PositionDMP(n_kernels=N_KERNELS, backend=backend)
    cart = dmpkit.CartesianDMP(n_kernels=N_KERNELS, backend=backend)
    slow = backend == "numpy"
    reps = max(3, repeats // 10) if slow else repeats
    steps = 385 if slow else SAMPLES - 1
    out: dict[str, float] = {}
    out["train, position"] = median_time(lambda: pos.fit(t, y), reps)
    out["train, position + orientation"] = median_time(lambda: cart.fit(t, y, q), reps)
    pos_ls = dmpkit.PositionDMP(n_kernels=N_KERNELS, train="ls", backend=backend)
    cart_ls = dmpkit.CartesianDMP(n_kernels=N_KERNELS, train="ls", backend=backend)
    out["train least squares, position"] = median_time(lambda: pos_ls.fit(t, y), reps)
    out["train least squares, position + orientation"] = median_time(
        lambda: cart_ls.fit(t, y, q), reps
    )
    out["one step from Python, position"] = median_time(
        fresh_steps(lambda: pos.start(START, GOAL), steps), reps, steps
    )
    out["one step from Python, position + orientation"] = median_time(
        fresh_steps(lambda: cart.start(START, GOAL, Q_START, Q_GOAL), steps), reps, steps
    )
    if not slow:
        buf = np.zeros(10)
        run = pos.start(START, GOAL)

        def into() -> None:
            s = run.step_into
            for _ in range(steps):
                s(DT, buf)

        out["one step_into(dt, buffer), position"] = median_time(into, reps, steps)
    out["rollout 3850 steps, position"] = median_time(lambda: pos.rollout(START, GOAL, DT), reps)
    out["rollout 3850 steps, position + orientation"] = median_time(
        lambda: cart.rollout(START, GOAL, Q_START, Q_GOAL, DT), reps
    )
    # a 7-D joint-space DMP on the same timing
    yj = joint_demo(t)
    joints = dmpkit.DMP(n_kernels=N_KERNELS, backend=backend)
    out["train, 7 joints"] = median_time(lambda: joints.fit(t, yj), reps)
    out["one step from Python, 7 joints"] = median_time(
        fresh_steps(lambda: joints.start(J_START, J_GOAL), steps), reps, steps
    )
    if not slow:
        jbuf = np.zeros(22)
        jrun = joints.start(J_START, J_GOAL)

        def jinto() -> None:
            s = jrun.step_into
            for _ in range(steps):
                s(DT, jbuf)

        out["one step_into(dt, buffer), 7 joints"] = median_time(jinto, reps, steps)
    out["rollout 3850 steps, 7 joints"] = median_time(
        lambda: joints.rollout(J_START, J_GOAL, DT), reps
    )
    # closed loop: a measured state fed back every step, one obstacle; a rollout with 10
    obstacle = dmpkit.Obstacles([y[len(y) // 2] + [0.0, 0.02, 0.02]])
    out["one closed-loop step (y, yd, 1 obstacle), position"] = median_time(
        fed_steps(lambda: pos.start(START, GOAL, obstacles=obstacle), steps, 3), reps, steps
    )
    cart.fit(t, y, q)
    out["one closed-loop step (y, yd, q, omega, 1 obstacle), position + orientation"] = median_time(
        fed_steps(lambda: cart.start(START, GOAL, Q_START, Q_GOAL, obstacles=obstacle), steps, 7),
        reps,
        steps,
    )
    ten = dmpkit.Obstacles(y[:: len(y) // 10][:10] + [0.0, 0.02, 0.02])
    out["rollout 3850 steps, 10 obstacles, position"] = median_time(
        lambda: pos.rollout(START, GOAL, DT, obstacles=ten), reps
    )
    out["rollout 3850 steps, 1 obstacle, position"] = median_time(
        lambda: pos.rollout(START, GOAL, DT, obstacles=obstacle), reps
    )
    if not slow:
        rng = np.random.default_rng(0)
        starts = START + rng.normal(0, 0.05, (batch, 3))
        goals = GOAL + rng.normal(0, 0.05, (batch, 3))
        # 10 000 rollouts of 3851 samples hold 2.8 GB: above the default limit of one call
        with dmpkit.memory_limit(BATCH_MEMORY):
            out[f"rollout_batch, {batch} goals"] = median_time(
                lambda: pos.rollout_batch(starts, goals, DT), max(1, repeats // 20)
            )
        out[f"{batch} rollouts in a Python loop"] = median_time(
            lambda: [pos.rollout(s, g, DT) for s, g in zip(starts, goals)], 1
        )
        # policy search: one update's rollouts, WEIGHT_SETS perturbed weight sets of the 7-joint
        # DMP, through rollout_batch(weights=...) and through a Python loop of copies
        joints.fit(t, yj)
        w = joints.weights[None] + rng.normal(0, 5.0, (WEIGHT_SETS, *joints.weights.shape))
        out[f"rollout_batch, {WEIGHT_SETS} weight sets, 7 joints"] = median_time(
            lambda: joints.rollout_batch(J_START, J_GOAL, DT, weights=w), reps
        )
        out[f"{WEIGHT_SETS} with_weights().rollout() in a Python loop, 7 joints"] = median_time(
            lambda: [joints.with_weights(wi).rollout(J_START, J_GOAL, DT) for wi in w],
            max(3, reps // 5),
        )
    return out


def single_thread_batch(batch: int) -> float | None:
    """rollout_batch with one rayon thread (a subprocess: the pool size is fixed at start)."""
    code = f"import runpy; m = runpy.run_path({__file__!r}); print(m['batch_only']({batch}))"
    env = dict(os.environ, RAYON_NUM_THREADS="1")
    try:
        res = subprocess.run(
            [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
        )
    except subprocess.CalledProcessError:
        return None
    return float(res.stdout.strip().splitlines()[-1])


def batch_only(batch: int) -> float:
    t, y, _ = demo()
    pos = dmpkit.PositionDMP(n_kernels=N_KERNELS).fit(t, y)
    rng = np.random.default_rng(0)
    starts = START + rng.normal(0, 0.05, (batch, 3))
    goals = GOAL + rng.normal(0, 0.05, (batch, 3))
    with dmpkit.memory_limit(BATCH_MEMORY):
        return median_time(lambda: pos.rollout_batch(starts, goals, DT), 2)


def movement_primitives_rows(repeats: int) -> dict[str, float] | None:
    try:
        from movement_primitives.dmp import DMP, CartesianDMP
    except ImportError:
        return None
    t, y, q = demo()
    T = float(t[-1])
    out: dict[str, float] = {}
    pos = DMP(n_dims=3, execution_time=T, dt=DT, n_weights_per_dim=N_KERNELS)
    cart = CartesianDMP(execution_time=T, dt=DT, n_weights_per_dim=N_KERNELS)
    yq = np.hstack([y, q])
    reps = max(3, repeats // 10)
    out["train, position"] = median_time(lambda: pos.imitate(t, y), reps)
    out["train, position + orientation"] = median_time(lambda: cart.imitate(t, yq), reps)
    # movement_primitives' imitation is itself a (ridge) least-squares fit: the same measurement
    # is the reference for dmpkit's train="ls" rows
    out["train least squares, position"] = out["train, position"]
    out["train least squares, position + orientation"] = out["train, position + orientation"]
    pos.configure(start_y=START, goal_y=GOAL)
    cart.configure(start_y=np.hstack([START, Q_START]), goal_y=np.hstack([GOAL, Q_GOAL]))
    n = 385
    # position: the same integrator as dmpkit's default (mp's default is RK4); Cartesian: mp's
    # default integrators (its CartesianDMP.step takes no integrator name)
    euler = "euler-cython"

    def psteps() -> None:
        pos.reset()
        yy, yd = START.copy(), np.zeros(3)
        for _ in range(n):
            yy, yd = pos.step(yy, yd, step_function=euler)

    def csteps() -> None:
        cart.reset()
        yy, yd = np.hstack([START, Q_START]), np.zeros(6)
        for _ in range(n):
            yy, yd = cart.step(yy, yd)  # mp's default integrators

    out["one step from Python, position"] = median_time(psteps, reps, n)
    out["one step from Python, position + orientation"] = median_time(csteps, reps, n)
    out["rollout 3850 steps, position"] = median_time(
        lambda: pos.open_loop(step_function=euler), reps
    )
    out["rollout 3850 steps, position + orientation"] = median_time(cart.open_loop, reps)
    from movement_primitives.dmp import CouplingTermObstacleAvoidance3D

    obstacle = CouplingTermObstacleAvoidance3D(y[len(y) // 2] + [0.0, 0.02, 0.02])
    out["rollout 3850 steps, 1 obstacle, position"] = median_time(
        lambda: pos.open_loop(step_function=euler, coupling_term=obstacle), reps
    )
    joints = DMP(n_dims=7, execution_time=T, dt=DT, n_weights_per_dim=N_KERNELS)
    yj = joint_demo(t)
    out["train, 7 joints"] = median_time(lambda: joints.imitate(t, yj), reps)
    joints.configure(start_y=J_START, goal_y=J_GOAL)

    def jsteps() -> None:
        joints.reset()
        yy, yd = J_START.copy(), np.zeros(7)
        for _ in range(n):
            yy, yd = joints.step(yy, yd, step_function=euler)

    out["one step from Python, 7 joints"] = median_time(jsteps, reps, n)
    out["rollout 3850 steps, 7 joints"] = median_time(
        lambda: joints.open_loop(step_function=euler), reps
    )
    return out


def fmt(seconds: float) -> str:
    if seconds < 1e-3:
        return f"{seconds * 1e6:.2f} µs"
    if seconds < 1.0:
        return f"{seconds * 1e3:.2f} ms"
    return f"{seconds:.2f} s"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="fewer repeats, batch of 1000")
    ap.add_argument("--batch", type=int, default=None, help="batch size (default 10000)")
    args = ap.parse_args()
    repeats = 10 if args.quick else 50
    batch = args.batch or (1000 if args.quick else 10000)
    print(
        f"machine: {platform.machine()}, {os.cpu_count()} cores, Python "
        f"{platform.python_version()}, numpy {np.__version__}, dmpkit {dmpkit.__version__}"
    )
    rust = dmpkit_rows("rust", repeats, batch)
    ref = dmpkit_rows("numpy", repeats, batch)
    mp = movement_primitives_rows(repeats)
    one = single_thread_batch(batch)
    head = "| work | rust | numpy reference | numpy / rust |"
    sep = "| --- | --- | --- | --- |"
    if mp is not None:
        head += " movement_primitives | mp / rust |"
        sep += " --- | --- |"
    print(head)
    print(sep)
    for key, r in rust.items():
        row = f"| {key} | {fmt(r)} |"
        row += f" {fmt(ref[key])} | {ref[key] / r:.0f}x |" if key in ref else " | |"
        if mp is not None:
            row += f" {fmt(mp[key])} | {mp[key] / r:.0f}x |" if key in mp else " | |"
        print(row)
    if one is not None:
        par = rust[f"rollout_batch, {batch} goals"]
        print(
            f"\nrollout_batch with 1 thread: {fmt(one)}; with all {os.cpu_count()} cores: "
            f"{fmt(par)} (speed-up {one / par:.2f}x)"
        )


if __name__ == "__main__":
    main()
