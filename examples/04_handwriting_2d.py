"""Handwriting in 2-D
==================

Handwriting in 2-D: four letter-like strokes learned by a 2-D ``dmpkit.DMP`` with each
formulation, reproduced, then written from a new start to a new goal.

The strokes are in the style of the LASA handwriting data set (smooth pen paths of a few
seconds, at rest at both ends, in mm) but generated here, so that nothing is downloaded: a "U"
whose start and goal are at the same height, an "S", a "W"-like zigzag and an "L". For every
stroke and formulation the script prints

* whether the formulation can encode the stroke at all (``original`` scales the forcing term of
  each coordinate by that coordinate's start-goal difference, Koutras & Doulgeri, RO-MAN 2020,
  section III, so a "U" is refused),
* the reproduction error: the largest distance of the rollout from its own start to its own goal
  to the demonstration (mm),
* the shape distortion at a new start and goal (the start-goal direction turned by 90 degrees
  and 1.5 times longer): the residual of the best rotation + uniform scale + translation mapping
  the demonstration onto the execution (reflections not allowed), relative to the execution's
  size. ``global`` scales the forcing term by one magnitude and one rotation (eq. 12), so its
  distortion stays at the reproduction's; ``original`` stretches and mirrors each axis on its
  own and ``bio`` leaves the forcing term unscaled, so both bend the letter.

It saves one figure panel per stroke (demonstration and the three executions) when matplotlib
is installed.

Run:  python examples/04_handwriting_2d.py [--out DIR]     (default DIR: a new temporary folder)
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np

import dmpkit
from dmpkit import plotting

# -- the demonstrations -----------------------------------------------------------------------
DURATION = 3.0  # s, one stroke
N_SAMPLES = 1000  # samples per stroke (333 Hz)
#: Control points (mm) each stroke passes through, in writing order. The "U" starts and ends at
#: y = 100 exactly: a start and goal sharing a coordinate, which ``original`` cannot learn.
STROKES = {
    "U": [(0, 100), (2, 50), (12, 12), (30, 0), (48, 12), (58, 50), (60, 100)],
    "S": [(45, 100), (15, 98), (0, 78), (20, 52), (42, 28), (32, 4), (0, 0)],
    "W": [(0, 100), (18, 0), (40, 60), (62, 0), (84, 80)],
    "L": [(0, 100), (1, 50), (6, 10), (22, 0), (60, 0)],
}

# -- the model and the new task -----------------------------------------------------------------
N_KERNELS = 50
NEW_TURN_DEG = 90.0  # the new start-goal direction is the demonstrated one turned by this,
NEW_SCALE = 1.5  # this many times longer,
NEW_START_SHIFT = np.array([30.0, -20.0])  # and starts here relative to the demo's start (mm)

# -- the measurement ----------------------------------------------------------------------------
#: Points both paths are resampled to (at equal fractions of their durations) before comparing.
N_COMPARE = 200
#: The shape counts as kept when the distortion at the new goal exceeds the reproduction's own
#: (the kernel fit's error, 0.01-0.02 here) by at most this fraction of the execution's size:
#: 1 % of a letter 150 mm tall is 1.5 mm, a pen line's width.
SHAPE_KEPT_TOL = 0.01


def natural_cubic_spline(knots: np.ndarray, points: np.ndarray, u: np.ndarray) -> np.ndarray:
    """The natural cubic spline through ``points`` at parameters ``knots``, evaluated at ``u``.

    Parameters
    ----------
    knots : ndarray, shape (n,)
        Strictly increasing parameters of the control points.
    points : ndarray, shape (n, D)
    u : ndarray, shape (m,)
        Parameters in ``[knots[0], knots[-1]]``.

    Returns
    -------
    ndarray, shape (m, D)
        Twice continuously differentiable (the DMP is trained on second derivatives), with zero
        curvature at both ends.
    """
    n = len(knots)
    h = np.diff(knots)
    # second derivatives m_i at the knots: tridiagonal system, m_0 = m_{n-1} = 0
    a = np.zeros((n, n))
    rhs = np.zeros((n, points.shape[1]))
    a[0, 0] = a[-1, -1] = 1.0
    for i in range(1, n - 1):
        a[i, i - 1 : i + 2] = h[i - 1], 2.0 * (h[i - 1] + h[i]), h[i]
        slope = (points[i + 1] - points[i]) / h[i] - (points[i] - points[i - 1]) / h[i - 1]
        rhs[i] = 6.0 * slope
    m = np.linalg.solve(a, rhs)
    i = np.clip(np.searchsorted(knots, u, side="right") - 1, 0, n - 2)
    hi, s = h[i][:, None], (u - knots[i])[:, None]
    b = (points[i + 1] - points[i]) / hi - hi * (2.0 * m[i] + m[i + 1]) / 6.0
    return points[i] + b * s + m[i] / 2.0 * s**2 + (m[i + 1] - m[i]) / (6.0 * hi) * s**3


def make_stroke(control_points: list[tuple[float, float]]) -> tuple[np.ndarray, np.ndarray]:
    """A pen stroke through the control points, at rest at both ends.

    Returns
    -------
    t : ndarray, shape (N_SAMPLES,)
    y : ndarray, shape (N_SAMPLES, 2)
        mm.
    """
    p = np.asarray(control_points, dtype=float)
    # chord-length knots: the pen moves at a similar speed along short and long segments
    knots = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
    t = np.linspace(0.0, DURATION, N_SAMPLES)
    r = t / DURATION
    # a minimum-jerk time law: zero velocity and acceleration at both ends
    s = r**3 * (10.0 - 15.0 * r + 6.0 * r**2)
    y = natural_cubic_spline(knots, p, s * knots[-1])
    # the end points exactly (the cubic's value at its last knot is off by round-off), so that
    # the "U" really starts and ends at the same height
    y[0], y[-1] = p[0], p[-1]
    return t, y


def resample(path: np.ndarray, n: int) -> np.ndarray:
    """``n`` points at equal fractions of the path's duration, shape (n, D) (the samples are
    equally spaced in time): a demonstration and an execution of any length are compared at
    corresponding instants, i.e. at the same phase of the DMP."""
    at = np.linspace(0.0, path.shape[0] - 1.0, n)
    k = np.arange(path.shape[0])
    return np.stack([np.interp(at, k, path[:, j]) for j in range(path.shape[1])], axis=1)


def shape_distortion_2d(demo: np.ndarray, execution: np.ndarray) -> float:
    """Residual of the best similarity transform of ``demo`` onto ``execution``, relative to the
    execution's size.

    Umeyama (1991): the rotation (``det = +1``: a mirrored letter is a different letter, so no
    reflection), uniform scale and translation minimising the squared distances between
    corresponding points, in closed form; the RMS residual is divided by the execution's RMS
    distance from its centroid. Both paths are first resampled to ``N_COMPARE`` points.
    (:func:`dmpkit.metrics.shape_distortion` is the same measure for 3-D paths, where a planar
    curve's mirror image is the curve turned over, so it cannot refuse reflections in 2-D.)

    Parameters
    ----------
    demo, execution : ndarray, shape (T, 2) and (K, 2)
        Samples equally spaced in time.

    Returns
    -------
    float
        0 when the execution is the demonstration moved, turned and scaled.
    """
    a = resample(demo, N_COMPARE)
    b = resample(execution, N_COMPARE)
    ca, cb = a - a.mean(axis=0), b - b.mean(axis=0)
    u, sv, vt = np.linalg.svd(cb.T @ ca)
    fix = np.ones(a.shape[1])
    fix[-1] = 1.0 if np.linalg.det(u @ vt) >= 0.0 else -1.0  # the best proper rotation
    rot = u @ np.diag(fix) @ vt
    scale = float(np.sum(sv * fix)) / float(np.sum(ca * ca))
    resid = cb - scale * ca @ rot.T
    size = np.sqrt(np.mean(np.sum(cb * cb, axis=1)))
    return float(np.sqrt(np.mean(np.sum(resid * resid, axis=1))) / size)


def new_task(y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The new start and goal: the start shifted, the start-goal direction turned and scaled."""
    c, s = np.cos(np.radians(NEW_TURN_DEG)), np.sin(np.radians(NEW_TURN_DEG))
    turn = np.array([[c, -s], [s, c]])
    start = y[0] + NEW_START_SHIFT
    return start, start + NEW_SCALE * turn @ (y[-1] - y[0])


def first_words(err: Exception) -> str:
    """The reason of a refusal, without the formulation's name and the numbers after it."""
    reason = str(err).split(": ", 1)[-1]
    return reason.split(", ")[0]


def save_figure(results: dict, out_dir: Path) -> Path:
    """One panel per stroke: the demonstration (dashed) and each execution at the new task."""
    import matplotlib

    matplotlib.use("Agg", force=True)  # no display needed
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(results), figsize=(3.6 * len(results), 4.0))
    for ax, (name, res) in zip(axes, results.items()):
        demo, start, goal = res["demo"], res["start"], res["goal"]
        ax.plot(demo[:, 0], demo[:, 1], "--", color=plotting.COLORS["demo"], label="demo")
        for formulation in dmpkit.FORMULATIONS:
            color = plotting.COLORS[formulation]
            path = res["executions"].get(formulation)
            if path is None:
                ax.plot([], [], color=color, label=f"{formulation}: cannot encode")
                continue
            ax.plot(path[:, 0], path[:, 1], color=color, lw=1.6, label=formulation)
        ax.plot(*start, "ko", ms=4)
        ax.plot(*goal, "k*", ms=8)
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_title(f'"{name}"', fontsize=10)
        ax.set_xlabel("x (mm)", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="best")
    axes[0].set_ylabel("y (mm)", fontsize=8)
    fig.suptitle(
        f"Demonstrations (dashed) and executions from a new start (o) to a new goal (*): "
        f"direction turned {NEW_TURN_DEG:g} deg, {NEW_SCALE:g}x longer",
        fontsize=10,
    )
    fig.tight_layout()
    path = out_dir / "handwriting_2d.png"
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").partition("\n")[0])
    parser.add_argument("--out", type=Path, help="folder for the figure (default: a temp folder)")
    args = parser.parse_args()

    print(
        f"{N_KERNELS} kernels; new task: start shifted by {NEW_START_SHIFT.tolist()} mm, the "
        f"start-goal direction turned {NEW_TURN_DEG:g} deg and {NEW_SCALE:g}x longer\n"
    )
    header = (
        f"{'stroke':<7}{'formulation':<12}{'encodable':<10}{'reprod. error':>14}"
        f"{'distortion':>12}{'distortion':>12}{'added':>9}  shape kept"
    )
    print(header)
    print(
        f"{'':<29}{'mm':>14}{'reprod.':>12}{'new goal':>12}{'':>9}  (added <= {SHAPE_KEPT_TOL:g})"
    )
    print("-" * (len(header) + 8))
    results = {}
    for name, control_points in STROKES.items():
        t, y = make_stroke(control_points)
        dt = float(t[1] - t[0])  # rollouts on the demo's own time grid: compared sample by sample
        start, goal = new_task(y)
        results[name] = {"demo": y, "start": start, "goal": goal, "executions": {}}
        for i, formulation in enumerate(dmpkit.FORMULATIONS):
            label = name if i == 0 else ""
            dmp = dmpkit.DMP(n_kernels=N_KERNELS, formulation=formulation)
            try:
                dmp.fit(t, y)
            except dmpkit.DMPError as err:
                print(f"{label:<7}{formulation:<12}{'no':<10}cannot encode: {first_words(err)}")
                continue
            repro = dmp.rollout(y[0], y[-1], dt=dt).pos
            error = float(np.max(np.linalg.norm(repro - y, axis=1)))
            execution = dmp.rollout(start, goal, dt=dt).pos
            results[name]["executions"][formulation] = execution
            # the reproduction's own distortion is the kernel fit's; what the new task adds to
            # it is what the formulation does to the shape
            d_repro = shape_distortion_2d(y, repro)
            d_new = shape_distortion_2d(y, execution)
            kept = "yes" if d_new - d_repro <= SHAPE_KEPT_TOL else "NO"
            print(
                f"{label:<7}{formulation:<12}{'yes':<10}{error:>14.2f}{d_repro:>12.4f}"
                f"{d_new:>12.4f}{d_new - d_repro:>9.1e}  {kept}"
            )

    if plotting.available():
        out_dir = args.out if args.out is not None else Path(tempfile.mkdtemp(prefix="dmpkit_"))
        out_dir.mkdir(parents=True, exist_ok=True)
        path = save_figure(results, out_dir)
        # relative to --out, so that the output does not depend on where it was written
        print(f"\nfigure: {path.relative_to(out_dir) if args.out is not None else path}")
    else:
        print(f"\nno figure: matplotlib is not installed ({plotting.INSTALL_HINT})")


if __name__ == "__main__":
    main()
