"""CLIK on the KUKA LWR 4+
=======================

Train a Cartesian DMP on one demonstration, execute it to a new goal on the KUKA LWR 4+ through
closed-loop inverse kinematics at 500 Hz, and ask whether the robot can do it.

It saves a figure of the joint trajectory, the joint speeds over their limits and the tracking
error when matplotlib is installed.

Run:  python examples/03_clik_lwr4.py [--out DIR]     (default DIR: a new temporary folder)
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np

import dmpkit
from dmpkit import clik, plotting
from dmpkit.robots import KukaLWR4

parser = argparse.ArgumentParser(description=(__doc__ or "").partition("\n")[0])
parser.add_argument("--out", type=Path, help="folder for the figure (default: a temp folder)")
args = parser.parse_args()

# A smooth 2 s demonstration in front of the robot (metres, base frame): a reach with an 8 cm
# lift; the flange points down and turns 0.5 rad about the vertical. Quaternions are w, x, y, z.
t = np.linspace(0.0, 2.0, 1001)
s = 10 * (t / 2) ** 3 - 15 * (t / 2) ** 4 + 6 * (t / 2) ** 5
start, demo_goal = np.array([0.55, -0.2, 0.45]), np.array([0.45, 0.25, 0.30])
y = start + s[:, None] * (demo_goal - start) + 0.08 * np.sin(np.pi * s)[:, None] * [0, 0, 1]
th = 0.5 * s
q = np.stack([0 * th, -np.sin(th / 2), np.cos(th / 2), 0 * th], axis=1)

robot = KukaLWR4()
new_goal = [0.35, 0.35, 0.25]
table = ((0.0, 0.0, 0.2), (0.0, 0.0, 1.0))  # a workbench plane 20 cm above the robot's base

results = {}  # (formulation, label) -> clik.TrackingResult: the figure's data
for formulation in ("original", "bio", "global"):
    try:
        dmp = dmpkit.CartesianDMP(n_kernels=50, formulation=formulation).fit(t, y, q)
    except dmpkit.DMPError as err:  # 'original' cannot learn a turn about one axis only
        print(f"{formulation:>8}: cannot encode the demonstration ({str(err).split(';')[0]})")
        continue
    for label, tau in (("demo speed", None), ("5x faster", 0.4)):
        ctraj = dmp.rollout(start, new_goal, q[0], q[-1], dt=0.002, tau=tau)
        q0 = clik.initial_configuration(robot, ctraj)  # IK to the DMP's start pose
        res = clik.track(robot, q0, ctraj, workbench=table)
        print(f"{formulation:>8}, {label}: {res.report()}")
        results[formulation, label] = res


def save_figure(out_dir: Path) -> Path:
    """The joint angles of one execution, and for every execution the fastest joint's speed over
    its limit and the position tracking error, over the fraction of the motion done."""
    plt = plotting.pyplot()
    fig, (ax_q, ax_v, ax_e) = plt.subplots(1, 3, figsize=(13.0, 4.2))
    shown = ("global", "demo speed")
    res = results[shown]
    for j in range(robot.n_joints):
        line = ax_q.plot(res.t, res.q[:, j], lw=1.4, label=f"q{j + 1}")[0]
        for bound in robot.joint_limits[j]:  # the limits of the joints that come near them
            if np.abs(res.q[:, j] - bound).min() < 0.5:
                ax_q.axhline(bound, color=line.get_color(), lw=0.8, ls=":")
    ax_q.set(xlabel="t (s)", ylabel="joint angle (rad)")
    ax_q.set_title(f"joint trajectory: {shown[0]}, {shown[1]}", fontsize=10)
    ax_q.legend(fontsize=7, ncol=2, loc="best")
    for (formulation, label), r in results.items():
        style = dict(
            color=plotting.COLORS[formulation],
            ls="-" if label == "demo speed" else "--",
            lw=1.4,
            label=f"{formulation}, {label}",
        )
        progress = r.t / r.t[-1]
        ax_v.plot(progress, r.speed_ratio.max(axis=1), **style)
        ax_e.plot(progress, 1e3 * r.pos_error, **style)
    ax_v.axhline(1.0, color="k", lw=0.8, ls=":")
    ax_v.set(xlabel="fraction of the motion", ylabel="fastest joint's speed / its limit")
    ax_v.set_title("joint speeds (dotted: the limit)", fontsize=10)
    ax_e.set_yscale("log")
    ax_e.set_ylim(bottom=1e-3)  # the first sample starts on the path (IK): error ~0
    ax_e.set(xlabel="fraction of the motion", ylabel="position tracking error (mm)")
    ax_e.set_title("CLIK tracking error", fontsize=10)
    for ax in (ax_q, ax_v, ax_e):
        ax.grid(alpha=0.3)
    ax_v.legend(fontsize=8, loc="best")
    fig.suptitle(f"KUKA LWR 4+ through CLIK at 500 Hz, to the new goal {new_goal} m")
    fig.tight_layout()
    path = out_dir / "clik_lwr4.png"
    fig.savefig(path, dpi=plotting.DPI)
    plt.close(fig)
    return path


if plotting.available():
    out_dir = args.out if args.out is not None else Path(tempfile.mkdtemp(prefix="dmpkit_"))
    out_dir.mkdir(parents=True, exist_ok=True)
    path = save_figure(out_dir)
    # relative to --out, so that the output does not depend on where it was written
    print(f"figure: {path.relative_to(out_dir) if args.out is not None else path}")
else:
    print(f"no figure: matplotlib is not installed ({plotting.INSTALL_HINT})")
