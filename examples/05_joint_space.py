"""A joint-space DMP on the KUKA LWR 4+
====================================

A joint-space DMP on the KUKA LWR 4+: learn a 7-joint motion as a 7-D ``dmpkit.DMP``, replay
it to a new joint goal and check the replay against the robot's joint and joint-speed limits.

The demonstration is the joint path of the arm following a Cartesian reach (a reach with a lift,
the flange pointing down, as in ``03_clik_lwr4.py``) through closed-loop inverse kinematics at
500 Hz (Koutras & Doulgeri, RO-MAN 2020, section VI). The joint DMP is then sent to new final
joints: the demonstrated ones with joint 2 raised and joint 4 lowered by 0.3 rad. In joint
space the formulations differ as in Cartesian space: ``original`` scales each joint's forcing
term by that joint's own ratio of new to demonstrated motion (section III), so a joint that
barely moved in the demonstration (joint 2 here) has its excursion amplified and mirrored;
``global`` scales the whole forcing term by one magnitude and one rotation in the plane of the
demonstrated and the new start-to-goal directions (eq. 12, in 7 dimensions), so no joint's
motion is amplified on its own. The script prints, per formulation, the reproduction error,
how close the replay ends to the new goal, its peak joint speed relative to the speed limits,
its closest approach to a joint limit, and whether the limits hold; then the end-effector path
(forward kinematics of the replay): its start, end and length. It saves the joint angles and speeds
over time when matplotlib is installed.

Run:  python examples/05_joint_space.py [--out DIR]     (default DIR: a new temporary folder)
"""

from __future__ import annotations

import argparse
import tempfile
import warnings
from pathlib import Path

import numpy as np

import dmpkit
from dmpkit import clik, plotting
from dmpkit.robots import KukaLWR4

DT = 0.002  # s, the control period (500 Hz, the paper's)
N_KERNELS = 50
FORMULATIONS = ("original", "global")
#: The new final joints: the demonstration's shifted by this (rad) joint by joint.
GOAL_SHIFT = np.array([0.0, 0.3, 0.0, -0.3, 0.0, 0.0, 0.0])
#: A replay respects the limits when its joint speeds stay within this fraction of the speed
#: limits and its joints at least this far (rad) inside the joint ranges: the data-sheet
#: limits themselves; raise the margin or lower the ratio to ask for a safety reserve.
SPEED_RATIO_MAX = 1.0
POSITION_MARGIN_MIN = 0.0


def demonstration(robot: KukaLWR4) -> tuple[np.ndarray, np.ndarray, str]:
    """The joint path of the robot following a 2 s Cartesian reach through CLIK.

    Returns
    -------
    t : ndarray, shape (K+1,)
        s, at ``DT``.
    q : ndarray, shape (K+1, 7)
        rad.
    report : str
        The CLIK verdict on the tracking (it must have been followed to be a demonstration).
    """
    t = np.linspace(0.0, 2.0, 1001)
    s = 10 * (t / 2) ** 3 - 15 * (t / 2) ** 4 + 6 * (t / 2) ** 5
    start, goal = np.array([0.55, -0.2, 0.45]), np.array([0.45, 0.25, 0.30])
    y = start + s[:, None] * (goal - start) + 0.08 * np.sin(np.pi * s)[:, None] * [0, 0, 1]
    th = 0.5 * s  # flange down, turning 0.5 rad about the vertical; quaternions w, x, y, z
    quat = np.stack([0 * th, -np.sin(th / 2), np.cos(th / 2), 0 * th], axis=1)
    cdmp = dmpkit.CartesianDMP(n_kernels=N_KERNELS).fit(t, y, quat)
    ctraj = cdmp.rollout(y[0], y[-1], quat[0], quat[-1], dt=DT)
    q0 = clik.initial_configuration(robot, ctraj)  # IK to the start pose
    res = clik.track(robot, q0, ctraj)
    return res.t, res.q, res.report().splitlines()[0]


def limit_check(robot: KukaLWR4, q: np.ndarray, qdot: np.ndarray) -> dict:
    """Peak speed ratio and joint-limit margin of a joint trajectory.

    Parameters
    ----------
    robot : KukaLWR4
    q, qdot : ndarray, shape (K+1, 7)
        Joint angles (rad) and speeds (rad/s).

    Returns
    -------
    dict
        ``speed_ratio`` (K+1, 7) ``|q̇| / q̇_max``; ``peak_ratio`` and ``margin`` (rad, negative
        beyond a limit) with the 1-based joints they occur at (``peak_joint``,
        ``margin_joint``); ``hold``: both within ``SPEED_RATIO_MAX`` and ``POSITION_MARGIN_MIN``.
    """
    lower, upper = robot.joint_limits[:, 0], robot.joint_limits[:, 1]
    ratio = np.abs(qdot) / robot.velocity_limits
    margin = np.minimum(q - lower, upper - q)
    peak, low = ratio.max(axis=0), margin.min(axis=0)
    return {
        "speed_ratio": ratio,
        "peak_ratio": float(peak.max()),
        "peak_joint": int(peak.argmax()) + 1,
        "margin": float(low.min()),
        "margin_joint": int(low.argmin()) + 1,
        "hold": bool(peak.max() <= SPEED_RATIO_MAX and low.min() >= POSITION_MARGIN_MIN),
    }


def save_figure(
    robot: KukaLWR4, t: np.ndarray, q: np.ndarray, replays: dict, out_dir: Path
) -> Path:
    """Per joint: angle (demo, replays, joint limits) and speed over its limit, against time."""
    import matplotlib

    matplotlib.use("Agg", force=True)  # no display needed
    import matplotlib.pyplot as plt

    n = robot.n_joints
    fig, axes = plt.subplots(n, 2, figsize=(10.0, 1.6 * n + 0.8), sharex=True)
    demo_ratio = np.abs(np.gradient(q, t, axis=0)) / robot.velocity_limits
    for j in range(n):
        ax_q, ax_v = axes[j]
        ax_q.plot(t, q[:, j], "--", color=plotting.COLORS["demo"], label="demo")
        ax_v.plot(t, demo_ratio[:, j], "--", color=plotting.COLORS["demo"])
        for formulation, (traj, check) in replays.items():
            color = plotting.COLORS[formulation]
            ax_q.plot(traj.t, traj.pos[:, j], color=color, label=f"{formulation} replay")
            ax_v.plot(traj.t, check["speed_ratio"][:, j], color=color)
        for bound in robot.joint_limits[j]:
            ax_q.axhline(bound, color="k", lw=0.8, ls=":")
        ax_v.axhline(SPEED_RATIO_MAX, color="k", lw=0.8, ls=":")
        ax_q.set_ylabel(f"q{j + 1} (rad)", fontsize=8)
        ax_v.set_ylabel(f"|q̇{j + 1}| / limit", fontsize=8)
        for ax in (ax_q, ax_v):
            ax.tick_params(labelsize=7)
            ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=7, loc="upper right", ncol=3)
    axes[0, 0].set_title("joint angles; dotted: joint limits", fontsize=9)
    axes[0, 1].set_title("joint speed over its limit; dotted: the limit", fontsize=9)
    axes[-1, 0].set_xlabel("t (s)", fontsize=8)
    axes[-1, 1].set_xlabel("t (s)", fontsize=8)
    fig.suptitle(
        f"KUKA LWR 4+ joint-space DMP: demonstration (dashed), replays to the demo's final "
        f"joints + {np.round(GOAL_SHIFT, 2).tolist()} rad",
        fontsize=9,
    )
    fig.tight_layout()
    path = out_dir / "joint_space.png"
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").partition("\n")[0])
    parser.add_argument("--out", type=Path, help="folder for the figure (default: a temp folder)")
    args = parser.parse_args()

    robot = KukaLWR4()
    t, q, report = demonstration(robot)
    goal = q[-1] + GOAL_SHIFT
    lower, upper = robot.joint_limits[:, 0], robot.joint_limits[:, 1]
    demo_check = limit_check(robot, q, np.gradient(q, t, axis=0))
    print(f"demonstration: CLIK on the LWR 4+, {len(t)} samples at {1 / DT:g} Hz; {report}")
    print(f"  start joints (rad)   {np.round(q[0], 3).tolist()}")
    print(f"  final joints (rad)   {np.round(q[-1], 3).tolist()}")
    print(f"  new goal joints      {np.round(goal, 3).tolist()}")
    print(f"  demonstrated motion  {np.round(q[-1] - q[0], 3).tolist()} (final - start)")
    inside = bool(np.all((goal > lower) & (goal < upper)))
    peak, joint = demo_check["peak_ratio"], demo_check["peak_joint"]
    print(f"  demo peak |qdot|/limit {peak:.3f} (joint {joint})")
    print(f"  new goal inside the joint ranges: {inside}")
    # what each formulation does to the learned forcing term for this goal (section III and
    # eqs. 12-13): original multiplies joint j's by its own ratio, global all of them by s_g
    # after turning them by the angle between the two start-to-goal directions
    demo_dir, new_dir = q[-1] - q[0], goal - q[0]
    s_g = np.linalg.norm(new_dir) / np.linalg.norm(demo_dir)
    cos = demo_dir @ new_dir / (np.linalg.norm(demo_dir) * np.linalg.norm(new_dir))
    angle = np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))
    ratio = np.round(new_dir / demo_dir, 2).tolist()
    print(f"  original: per-joint scaling (g - q0) / (g_d - q0_d) = {ratio}")
    print(
        f"  global: s_g = {s_g:.3f}, R_g turns by {angle:.1f} deg in the plane of the directions\n"
    )

    header = (
        f"{'formulation':<12}{'reprod. error':>14}{'final error':>13}{'peak |qdot|/limit':>19}"
        f"{'joint-limit margin':>20}  limits hold"
    )
    print(header)
    print(
        f"{'':<12}{'rad':>14}{'rad':>13}{'(joint)':>19}{'rad (joint)':>20}"
        f"  (ratio <= {SPEED_RATIO_MAX:g}, margin >= {POSITION_MARGIN_MIN:g})"
    )
    print("-" * (len(header) + 14))
    replays = {}
    for formulation in FORMULATIONS:
        dmp = dmpkit.DMP(n_kernels=N_KERNELS, formulation=formulation)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", dmpkit.DMPWarning)
            try:
                dmp.fit(t, q)
            except dmpkit.DMPError as err:
                reason = str(err).split(": ", 1)[-1].split(", ")[0]
                print(f"{formulation:<12}cannot encode: {reason}")
                continue
        # on the demo's own time grid; the error is largest just after the start, where the
        # locally weighted fit of the forcing term is least accurate (train="ls" fits closer)
        repro = dmp.rollout(q[0], q[-1], dt=DT)
        error = float(np.max(np.abs(repro.pos - q)))
        traj = dmp.rollout(q[0], goal, dt=DT)
        final = float(np.max(np.abs(traj.pos[-1] - goal)))
        check = limit_check(robot, traj.pos, traj.vel)
        replays[formulation] = (traj, check)
        print(
            f"{formulation:<12}{error:>14.4f}{final:>13.1e}"
            f"{check['peak_ratio']:>14.3f} ({check['peak_joint']})"
            f"{check['margin']:>15.3f} ({check['margin_joint']})  "
            f"{'yes' if check['hold'] else 'NO'}"
        )
        for w in caught:
            print(f"{'':<12}warning: {w.message}")

    print("\nend-effector path (forward kinematics of the joints), m:")
    print(f"  {'path':<17}{'start':<26}{'end':<26}length")
    paths = [("demo", q)] + [(f"{f} replay", tr.pos) for f, (tr, _) in replays.items()]
    for label, joints in paths:
        p = np.array([robot.fk(qk)[0] for qk in joints])
        length = float(np.sum(np.linalg.norm(np.diff(p, axis=0), axis=1)))
        ends = [str(np.round(x, 3).tolist()) for x in (p[0], p[-1])]
        print(f"  {label:<17}{ends[0]:<26}{ends[1]:<26}{length:.3f}")

    if plotting.available():
        out_dir = args.out if args.out is not None else Path(tempfile.mkdtemp(prefix="dmpkit_"))
        out_dir.mkdir(parents=True, exist_ok=True)
        path = save_figure(robot, t, q, replays, out_dir)
        # relative to --out, so that the output does not depend on where it was written
        print(f"\nfigure: {path.relative_to(out_dir) if args.out is not None else path}")
    else:
        print(f"\nno figure: matplotlib is not installed ({plotting.INSTALL_HINT})")


if __name__ == "__main__":
    main()
