"""Closed-loop execution
=====================

Closed-loop execution (docs/math.md §11): an obstacle on the path, a goal that moves, a robot
that is held back, and a speed-limited KUKA LWR 4+ that the DMP waits for.

Four experiments on one learned reach, each printed with its verdict (thresholds fixed below):

1. **Obstacle**: a point obstacle placed 5 mm beside the path. ``rollout(...,
   obstacles=dmpkit.Obstacles([c]))`` steers around it (Hoffmann et al.'s steering-angle term)
   and still ends at the goal.
2. **Moving goal**: the goal jumps 20 cm at t = 0.4 s (a tracked object moved). Without a goal
   filter the acceleration jumps; with ``start(..., goal_filter=20)`` it stays continuous.
3. **Held robot**: the robot is held at the start for 1 s and then released; with
   ``start(..., phase_stop=1e5)`` and ``step(dt, actual=...)`` the DMP's phase waits and the
   motion resumes when the robot is free.
4. **Speed-limited robot**: the reach at 5x the demonstrated speed on the LWR 4+ through CLIK
   with joint speeds clipped to the robot's limits: open loop the robot falls behind the DMP;
   with ``clik.track(..., feedback=True)`` and phase stopping the DMP waits for it.

Run:  python examples/07_closed_loop.py [--out DIR]     (figures need matplotlib)
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np

import dmpkit
from dmpkit import clik, plotting
from dmpkit.robots import KukaLWR4

DT = 0.002  # s, 500 Hz
DURATION = 2.0  # s, the demonstration
#: An obstacle counts as avoided when the path's clearance grows at least this much (m) and the
#: goal is still reached within GOAL_TOL.
MIN_CLEARANCE_GAIN = 0.01
GOAL_TOL = 1e-3  # m
#: The goal filter must make the largest acceleration change between two samples at the jump at
#: least this many times smaller.
ACC_JUMP_RATIO = 10.0
#: Held robot: the phase must stay above this while held, and the goal be reached after release.
HELD_PHASE_MIN = 0.8
#: Speed-limited robot: feedback must cut the largest tracking error at least this many times.
TRACKING_GAIN = 5.0


def demonstration():
    t = np.linspace(0.0, DURATION, int(DURATION / DT) + 1)
    s = 10 * (t / DURATION) ** 3 - 15 * (t / DURATION) ** 4 + 6 * (t / DURATION) ** 5
    y = (
        np.array([0.5, -0.2, 0.4])
        + s[:, None] * np.array([0.0, 0.4, -0.1])
        + np.sin(np.pi * s)[:, None] * np.array([0.1, 0.0, 0.1])
    )
    th = 0.6 * s  # flange down, turning about the vertical
    q = np.stack([0 * th, -np.sin(th / 2), np.cos(th / 2), 0 * th], axis=1)
    return t, y, q


def obstacle(dmp, y):
    plain = dmp.rollout(y[0], y[-1], dt=DT, duration=3.0)
    center = plain.pos[len(plain.t) // 3] + np.array([0.0, 0.0, 0.005])  # 5 mm above the path
    # beta = 3 (default 20/pi) widens the cone of headings that steer: the path is almost
    # straight at the obstacle, where the default term acts late
    obs = dmpkit.Obstacles([center], gamma=1000.0, beta=3.0)
    avoid = dmp.rollout(y[0], y[-1], dt=DT, duration=3.0, obstacles=obs)
    c0 = float(np.linalg.norm(plain.pos - center, axis=1).min())
    c1 = float(np.linalg.norm(avoid.pos - center, axis=1).min())
    end = float(np.linalg.norm(avoid.pos[-1] - y[-1]))
    ok = c1 - c0 >= MIN_CLEARANCE_GAIN and end <= GOAL_TOL
    return {"plain": plain, "avoid": avoid, "center": center, "c0": c0, "c1": c1, "end": end}, ok


def moving_goal(dmp, y):
    jump_at, new_goal = 200, y[-1] + np.array([0.0, 0.2, 0.0])
    out = {}
    for name, gf in (("no filter", None), ("goal_filter=20", 20.0)):
        run = dmp.start(y[0], y[-1], goal_filter=gf)
        acc = []
        for k in range(1500):
            if k == jump_at:
                run.set_goal(new_goal)
            run.step(DT)
            acc.append(run.acc)
        out[name] = np.array(acc)
    window = slice(jump_at - 10, jump_at + 200)
    jumps = {n: float(np.abs(np.diff(a[window], axis=0)).max()) for n, a in out.items()}
    ratio = jumps["no filter"] / jumps["goal_filter=20"]
    return {"acc": out, "jumps": jumps, "ratio": ratio, "jump_at": jump_at}, ratio >= ACC_JUMP_RATIO


def held_robot(dmp, y):
    held, total = 500, 2500
    run = dmp.start(y[0], y[-1], phase_stop=1e5)
    phase, pos = [], []
    for k in range(total):
        actual = y[0] if k < held else run.pos  # held at the start, then it follows the DMP
        run.step(DT, actual=actual)
        phase.append(run.phase)
        pos.append(run.pos)
    phase, pos = np.array(phase), np.array(pos)
    free = dmp.rollout(y[0], y[-1], dt=DT, duration=total * DT)
    ok = phase[held - 1] >= HELD_PHASE_MIN and np.linalg.norm(pos[-1] - y[-1]) <= GOAL_TOL
    return {"phase": phase, "pos": pos, "free": free, "held": held}, ok


def speed_limited(cart, y, q):
    robot = KukaLWR4()
    tau = 0.4  # 5x faster than demonstrated: above the LWR 4+'s joint speed limits
    ref = cart.rollout(y[0], y[-1], q[0], q[-1], dt=DT, tau=tau)
    q0 = clik.initial_configuration(robot, ref.pos[0], ref.quat[0])
    steps = int(3 * tau / DT)
    res = {}
    for name, fb in (("open loop", False), ("feedback + phase_stop", True)):
        run = cart.start(y[0], y[-1], q[0], q[-1], tau=tau, phase_stop=3e4 if fb else 0.0)
        res[name] = clik.track(robot, q0, run, steps=steps, clip_speed=True, feedback=fb)
    peak = float(clik.track(robot, q0, ref).peak_speed_ratio.max())
    errs = {n: float(r.pos_error.max()) for n, r in res.items()}
    ok = errs["open loop"] >= TRACKING_GAIN * errs["feedback + phase_stop"]
    return {"res": res, "errs": errs, "peak": peak}, ok


def figures(out_dir: Path, y, obs, goal, held, speed) -> list[Path]:
    plt = plotting.pyplot()
    paths = []
    fig = plt.figure(figsize=(6, 5))
    ax = fig.add_subplot(projection="3d")
    ax.plot(*y.T, "--", color=plotting.COLORS["demo"], label="demonstration")
    ax.plot(*obs["plain"].pos.T, color="0.5", label="rollout")
    ax.plot(*obs["avoid"].pos.T, color=plotting.COLORS["global"], label="with the obstacle")
    ax.scatter(*obs["center"], color="r", s=40, label="obstacle")
    ax.legend(fontsize=8)
    ax.set_title("Obstacle avoidance (Hoffmann et al. 2009)")
    paths.append(out_dir / "closed_loop_obstacle.png")
    fig.savefig(paths[-1], dpi=90)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(7, 3.5))
    t = (np.arange(len(goal["acc"]["no filter"])) + 1) * DT
    for name, a in goal["acc"].items():
        ax.plot(t, np.linalg.norm(a, axis=1), label=name)
    ax.axvline((goal["jump_at"] + 1) * DT, color="k", lw=0.5)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("|acceleration| (m/s²)")
    ax.set_title("The goal jumps 20 cm at the vertical line")
    ax.legend()
    fig.tight_layout()
    paths.append(out_dir / "closed_loop_moving_goal.png")
    fig.savefig(paths[-1], dpi=90)
    plt.close(fig)

    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    t = (np.arange(len(held["phase"])) + 1) * DT
    a1.plot(t, held["phase"], label="held for 1 s, then free")
    a1.plot(held["free"].t, held["free"].phase, "--", label="open loop")
    a1.set_ylabel("phase x")
    a1.legend()
    a2.plot(t, held["pos"][:, 1], label="held, then free")
    a2.plot(held["free"].t, held["free"].pos[:, 1], "--", label="open loop")
    a2.set_ylabel("y (m)")
    a2.set_xlabel("t (s)")
    fig.tight_layout()
    paths.append(out_dir / "closed_loop_held_robot.png")
    fig.savefig(paths[-1], dpi=90)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(7, 3.5))
    for name, r in speed["res"].items():
        ax.plot(r.t, 1e3 * r.pos_error, label=name)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("tracking error (mm)")
    ax.set_title("LWR 4+ with joint speeds clipped to its limits, 5x the demo speed")
    ax.legend()
    fig.tight_layout()
    paths.append(out_dir / "closed_loop_speed_limited.png")
    fig.savefig(paths[-1], dpi=90)
    plt.close(fig)
    return paths


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").partition("\n")[0])
    parser.add_argument("--out", type=Path, help="folder for the figures (default: a temp folder)")
    args = parser.parse_args()
    t, y, q = demonstration()
    dmp = dmpkit.PositionDMP(n_kernels=30).fit(t, y)
    cart = dmpkit.CartesianDMP(n_kernels=30).fit(t, y, q)

    obs, ok1 = obstacle(dmp, y)
    goal, ok2 = moving_goal(dmp, y)
    held, ok3 = held_robot(dmp, y)
    speed, ok4 = speed_limited(cart, y, q)
    yes = {True: "yes", False: "NO"}
    print(
        f"1. obstacle 5 mm beside the path: clearance {1e3 * obs['c0']:.1f} -> "
        f"{1e3 * obs['c1']:.1f} mm, goal missed by {1e3 * obs['end']:.3f} mm; "
        f"avoided: {yes[ok1]}"
    )
    j = goal["jumps"]
    print(
        f"2. goal jump: largest acceleration change between samples {j['no filter']:.2f} -> "
        f"{j['goal_filter=20']:.2f} m/s² with the filter ({goal['ratio']:.0f}x); "
        f"continuous: {yes[ok2]}"
    )
    print(
        f"3. held for 1 s: phase {held['phase'][held['held'] - 1]:.3f} at release "
        f"(open loop {held['free'].phase[held['held']]:.3f}); goal reached after release: "
        f"{yes[ok3]}"
    )
    e = speed["errs"]
    print(
        f"4. LWR 4+ at {speed['peak']:.2f}x its joint speed limits, speeds clipped: largest "
        f"tracking error {1e3 * e['open loop']:.1f} mm open loop, "
        f"{1e3 * e['feedback + phase_stop']:.1f} mm with feedback; the DMP waits: {yes[ok4]}"
    )
    if plotting.available():
        out_dir = args.out if args.out is not None else Path(tempfile.mkdtemp(prefix="dmpkit_"))
        out_dir.mkdir(parents=True, exist_ok=True)
        for path in figures(out_dir, y, obs, goal, held, speed):
            # relative to --out, so that the output does not depend on where it was written
            print(f"figure: {path.relative_to(out_dir) if args.out is not None else path}")
    else:
        print(f"no figures: matplotlib is not installed ({plotting.INSTALL_HINT})")


if __name__ == "__main__":
    main()
