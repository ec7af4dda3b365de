"""A Cartesian DMP in a 500 Hz control loop
========================================

Step a Cartesian DMP inside a (simulated) 500 Hz control loop and move the goal half way.

``run.step_into(dt, state)`` advances one step without allocating and writes
``pos (3), vel (3), acc (3), quat (4, w x y z), omega (3), omega_dot (3), phase`` into ``state``;
``run.set_goal`` changes position and orientation goals with position, velocity, orientation and
angular velocity continuous (math.md §7).

It saves a figure of the position and velocity around the goal change when matplotlib is
installed.

Run:  python examples/02_runner_goal_change.py [--out DIR]     (default DIR: a new temporary folder)
"""

import argparse
import tempfile
from pathlib import Path

import numpy as np

import dmpkit
from dmpkit import plotting
from dmpkit.scenarios import load_demo

parser = argparse.ArgumentParser(description=(__doc__ or "").partition("\n")[0])
parser.add_argument("--out", type=Path, help="folder for the figure (default: a temp folder)")
args = parser.parse_args()

demo = load_demo("pouring")
dmp = dmpkit.CartesianDMP(n_kernels=80, alpha_z=40.0, beta_z=10.0)
dmp.fit(demo.t, demo.pos, demo.quat)

run = dmp.start(demo.pos[0], demo.pos[-1], demo.quat[0], demo.quat[-1])
state = np.zeros(20)
dt, steps = 0.002, int(round(demo.t[-1] / 0.002))
new_goal = demo.pos[-1] + [0.1, -0.05, 0.0]
log = []  # t, pos (3), vel (3) after every step: the figure's samples
for k in range(steps):
    if k == steps // 2:
        before = state.copy()
        run.set_goal(new_goal, demo.quat[-1])
        t_change = run.t
    run.step_into(dt, state)
    log.append([run.t, *state[:6]])
    if k == steps // 2:
        jump = np.linalg.norm(state[:3] - before[:3])
        print(f"goal changed at t = {run.t:.3f} s; position moved {jump * 1e3:.2f} mm in that step")
for _ in range(3 * steps):  # let it settle
    run.step_into(dt, state)
    log.append([run.t, *state[:6]])
print(f"final distance to the new goal: {np.linalg.norm(state[:3] - new_goal):.2e} m")


def save_figure(out_dir: Path) -> Path:
    """Position and velocity over the motion (left) and within 0.1 s of the goal change
    (right, every control step a dot): both stay continuous."""
    plt = plotting.pyplot()
    samples = np.array(log)
    t, samples = samples[:, 0], samples[:, 1:]
    shown = t <= 1.25 * demo.t[-1]  # the settling tail is flat: leave most of it out
    near = np.abs(t - t_change) <= 0.1
    fig, axes = plt.subplots(2, 2, figsize=(11.0, 5.6), sharex="col")
    colors = plotting.COLORS["original"], "#2ca02c", plotting.COLORS["global"]
    for row, (offset, what, unit) in enumerate(((0, "position", "m"), (3, "velocity", "m/s"))):
        for col, mask in enumerate((shown, near)):
            ax = axes[row, col]
            for i, (name, color) in enumerate(zip("xyz", colors)):
                style = dict(color=color, lw=1.3, label=name)
                if col == 1:
                    style.update(marker=".", ms=3)
                ax.plot(t[mask], samples[mask, offset + i], **style)
            ax.axvline(t_change, color="k", lw=0.8, ls=":")
            ax.set_ylabel(f"{what} ({unit})")
            ax.grid(alpha=0.3)
    axes[0, 0].plot([t_change, t[shown][-1]], [new_goal, new_goal], "--", color="0.5", lw=0.8)
    axes[0, 0].set_title("the whole motion; dotted: the goal moves, dashed: new goal", fontsize=9)
    axes[0, 1].set_title("0.1 s either side of the change, one dot per 2 ms step", fontsize=9)
    axes[0, 0].legend(fontsize=8, loc="best")
    for ax in axes[1]:
        ax.set_xlabel("t (s)")
    shift = np.round(new_goal - demo.pos[-1], 2).tolist()
    fig.suptitle(f"Cartesian DMP at 500 Hz: the position goal moves by {shift} m half way")
    fig.tight_layout()
    path = out_dir / "runner_goal_change.png"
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
