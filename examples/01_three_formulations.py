"""Three formulations, one demonstration
=====================================

Train the three formulations on one demonstration and execute them to a new start and goal.

The demonstration is the paper's free-space reach (shipped with dmpkit). ``global`` keeps its
shape (rotated and scaled as a whole); ``original`` stretches each axis by its own ratio; ``bio``
keeps the forcing unscaled, so the shape bends for large changes.

It saves a figure of the demonstration and the three executions (in space, and each relative to
its own start and goal, where a kept shape is the demonstration's curve) when matplotlib is
installed.

Run:  python examples/01_three_formulations.py [--out DIR]     (default DIR: a new temporary folder)
"""

import argparse
import tempfile
from pathlib import Path

import numpy as np

import dmpkit
from dmpkit import plotting
from dmpkit.metrics import shape_distortion
from dmpkit.scenarios import load_demo

parser = argparse.ArgumentParser(description=(__doc__ or "").partition("\n")[0])
parser.add_argument("--out", type=Path, help="folder for the figure (default: a temp folder)")
args = parser.parse_args()

demo = load_demo("free")  # t (T,), pos (T, 3), quat (T, 4) w x y z
start, goal = np.array([-0.1, 0.0, 0.05]), np.array([0.4, 0.05, 0.7])

paths, distortions = {}, {}
for formulation in dmpkit.FORMULATIONS:
    dmp = dmpkit.PositionDMP(n_kernels=100, alpha_z=80.0, beta_z=20.0, formulation=formulation)
    dmp.fit(demo.t, demo.pos)
    traj = dmp.rollout(start, goal, dt=0.002, rotation=dmpkit.Workbench(normal=(0, 0, 1)))
    miss = np.linalg.norm(traj.pos[-1] - goal)
    distortion = shape_distortion(demo.pos, traj.pos)
    print(f"{formulation:>8}: ends {miss:.1e} m from the goal, shape distortion {distortion:.4f}")
    paths[formulation], distortions[formulation] = traj.pos, distortion


def in_task_frame(pos: np.ndarray, y0: np.ndarray, g: np.ndarray) -> np.ndarray:
    """The path relative to its own start and goal: progress along ``g - y0`` and distance from
    the start-goal line, both divided by ``|g - y0|``. A path that is another one moved, turned
    and scaled has the same curve."""
    span = np.linalg.norm(g - y0)
    rel = (pos - y0) / span
    along = rel @ ((g - y0) / span)
    return np.stack([along, np.linalg.norm(rel - along[:, None] * (g - y0) / span, axis=1)], 1)


def save_figure(out_dir: Path) -> Path:
    """The demonstration and the three executions in 3-D, and each in its start-goal frame."""
    plt = plotting.pyplot()
    fig = plt.figure(figsize=(11.0, 4.8))
    ax3 = fig.add_subplot(1, 2, 1, projection="3d")
    ax2 = fig.add_subplot(1, 2, 2)
    demo_color = plotting.COLORS["demo"]
    ax3.plot(*demo.pos.T, "--", color=demo_color, label="demonstration")
    shape = in_task_frame(demo.pos, demo.pos[0], demo.pos[-1])
    ax2.plot(*shape.T, "--", color=demo_color, lw=2.2, label="demonstration")
    for formulation, pos in paths.items():
        color = plotting.COLORS[formulation]
        ax3.plot(*pos.T, color=color, lw=1.6, label=formulation)
        label = f"{formulation}: shape distortion {distortions[formulation]:.3f}"
        ax2.plot(*in_task_frame(pos, start, goal).T, color=color, lw=1.4, label=label)
    for y0, g in ((demo.pos[0], demo.pos[-1]), (start, goal)):
        ax3.scatter(*y0, color="k", marker="o", s=16)
        ax3.scatter(*g, color="k", marker="*", s=50)
    every = np.concatenate([demo.pos, *paths.values()])
    ax3.set_box_aspect(np.ptp(every, axis=0))  # metres alike on the three axes
    ax3.set(xlabel="x (m)", ylabel="y (m)", zlabel="z (m)")
    ax3.tick_params(labelsize=7)
    ax3.set_title("paths in space (o: start, *: goal)", fontsize=10)
    ax3.legend(fontsize=8, loc="upper left")
    ax2.set_xlabel("progress along start → goal (fraction of the distance)")
    ax2.set_ylabel("distance from the start-goal line\n(fraction of the distance)")
    ax2.set_title("each path relative to its own start and goal", fontsize=10)
    ax2.grid(alpha=0.3)
    ax2.legend(fontsize=8, loc="best")
    fig.suptitle("The free-space reach (dashed) executed from a new start to a new goal")
    fig.tight_layout()
    path = out_dir / "three_formulations.png"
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
