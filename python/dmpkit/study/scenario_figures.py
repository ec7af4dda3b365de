"""Figures of the paper's scenarios: each formulation's execution beside the demonstration in
3-D (the paper's Figs. 2-4, 6-9) and their speeds, written by ``python -m dmpkit reproduce``.
Drawn with matplotlib (the ``plot`` extra) through :mod:`dmpkit.plotting`."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..metrics import angular_velocity
from ..plotting import COLORS, DPI, pyplot
from ..quaternion import quat_conj, quat_mul
from ..scenarios import Demonstration, Outcome, Scenario

__all__ = ["plot_paths", "plot_speeds", "save_figures"]

#: Camera (elevation, azimuth) per scenario; matplotlib's default (30, -60) otherwise.
_VIEWS = {"planar_r": (15.0, -75.0)}


def _tool_axis(quat: np.ndarray, axis: int) -> np.ndarray:
    """World direction of tool axis ``axis`` for each quaternion: ``vec(Q [0, e] Q_bar)``."""
    e = np.zeros(4)
    e[1 + axis] = 1.0
    return quat_mul(quat_mul(quat, e), quat_conj(quat))[:, 1:]


def _path(
    ax: Any, pos: np.ndarray, quat: np.ndarray, axis: int, size: float, color: str, **kw: Any
) -> None:
    """A 3-D path with start (o) and goal (*) markers and the tool axis (arrows ``size`` long)
    at a few samples."""
    ax.plot(pos[:, 0], pos[:, 1], pos[:, 2], color=color, **kw)
    ax.scatter(*pos[0], color=color, marker="o", s=18)
    ax.scatter(*pos[-1], color=color, marker="*", s=50)
    idx = np.linspace(0, pos.shape[0] - 1, 9).astype(int)
    d = _tool_axis(quat[idx], axis)
    ax.quiver(*pos[idx].T, *d.T, length=size, color=color, linewidth=0.8, alpha=0.8)


def _plane_patch(ax: Any, point: np.ndarray, normal: np.ndarray, lims: np.ndarray) -> None:
    """The part of a plane inside the axes box (drawn for axis-aligned planes)."""
    k = int(np.argmax(np.abs(normal)))
    u, v = [j for j in range(3) if j != k]
    gu, gv = np.meshgrid(lims[u], lims[v])
    gk = point[k] - (normal[u] * (gu - point[u]) + normal[v] * (gv - point[v])) / normal[k]
    grid = [None, None, None]
    grid[u], grid[v], grid[k] = gu, gv, gk
    ax.plot_surface(*grid, color="0.6", alpha=0.15, linewidth=0)


def _limits(arrays: Sequence[np.ndarray]) -> np.ndarray:
    """Axis limits (3, 2) around all points, with a margin of 5 % of the largest extent."""
    pts = np.concatenate(arrays)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    pad = 0.05 * float(np.max(hi - lo)) + 0.01
    return np.stack([lo - pad, hi + pad], axis=1)


def _panel(
    ax: Any, s: Scenario, demo: Demonstration, o: Outcome, lims: np.ndarray, arrow: float
) -> None:
    """One formulation's 3-D panel: the demo (dashed), the execution or why there is none."""
    from matplotlib.ticker import MaxNLocator

    color = COLORS[o.formulation]
    _path(
        ax, demo.pos, demo.quat, s.tool_axis, arrow, COLORS["demo"], ls="--", lw=1.2, label="demo"
    )
    if o.execution is None:
        text = "cannot encode this task:\n" + str(o.short_reason).replace(" (", "\n(")
        ax.text2D(0.45, 0.5, text, transform=ax.transAxes, ha="center", color=color)
        title = f"{o.formulation}: not encodable"
    else:
        ex = o.execution
        _path(ax, ex.pos, ex.quat, s.tool_axis, arrow, color, lw=1.8, label=o.formulation)
        title = f"{o.formulation}: shape distortion {o.metrics['shape_distortion']:.3f}"
    for plane in (s.workbench, s.task_plane):
        if plane is not None:
            _plane_patch(ax, plane.point, plane.normal, lims)
    for axis, name in zip((ax.xaxis, ax.yaxis, ax.zaxis), "xyz"):
        axis.set_major_locator(MaxNLocator(4))
        axis.set_label_text(f"{name} (m)", fontsize=8)
    ax.set(xlim=lims[0], ylim=lims[1], zlim=lims[2])
    ax.set_box_aspect(tuple(lims[:, 1] - lims[:, 0]))  # the same scale on the three axes
    ax.tick_params(labelsize=7)
    ax.view_init(*_VIEWS.get(s.name, (30.0, -60.0)))
    ax.set_title(title, fontsize=10, color=color)
    ax.legend(loc="upper left", fontsize=8)


def plot_paths(s: Scenario, demo: Demonstration, outcomes: Sequence[Outcome], path: Path) -> Path:
    """The demonstration and each formulation's execution in 3-D, one panel per formulation
    (the paper's Figs. 2-4, 6-9): start ``o``, goal ``*``, the tool axis along the path, the
    workbench or task plane shaded; a formulation that cannot encode the task says so in its
    panel.

    Parameters
    ----------
    s : Scenario
    demo : Demonstration
    outcomes : sequence of Outcome
        One per formulation, in panel order.
    path : Path
        PNG file to write.
    """
    plt = pyplot()
    lims = _limits([demo.pos] + [o.execution.pos for o in outcomes if o.execution is not None])
    arrow = 0.08 * float(np.max(lims[:, 1] - lims[:, 0]))
    fig = plt.figure(figsize=(4.2 * len(outcomes), 5.0))
    for i, o in enumerate(outcomes):
        _panel(fig.add_subplot(1, len(outcomes), i + 1, projection="3d"), s, demo, o, lims, arrow)
    fig.suptitle(
        f"{s.title} ({s.paper}): demonstration (dashed) and executions; "
        f"arrows: tool {'xyz'[s.tool_axis]}-axis",
        fontsize=11,
    )
    fig.tight_layout(rect=(0, 0, 1, 0.95))
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def plot_speeds(s: Scenario, demo: Demonstration, outcomes: Sequence[Outcome], path: Path) -> Path:
    """Linear (and, if the orientation moves, angular) speed over time: the demonstration and
    each formulation (the paper's Fig. 5)."""
    plt = pyplot()
    rows = 1 if s.orientation_fixed else 2
    fig, axes = plt.subplots(rows, 1, figsize=(7.5, 2.6 * rows + 0.4), sharex=True, squeeze=False)
    demo_speeds = [np.gradient(demo.pos, demo.t, axis=0)]
    if rows == 2:
        demo_speeds.append(angular_velocity(demo.t, demo.quat))
    labels = ("linear speed (m/s)", "angular speed (rad/s)")
    for r in range(rows):
        ax = axes[r, 0]
        ax.plot(
            demo.t - demo.t[0],
            np.linalg.norm(demo_speeds[r], axis=1),
            "--",
            color=COLORS["demo"],
            label="demo",
        )
        for o in outcomes:
            if o.execution is None:
                ax.plot(
                    [], [], color=COLORS[o.formulation], label=f"{o.formulation}: not encodable"
                )
                continue
            v = o.execution.vel if r == 0 else o.execution.omega
            ax.plot(
                o.execution.t,
                np.linalg.norm(v, axis=1),
                color=COLORS[o.formulation],
                label=o.formulation,
            )
        ax.set_ylabel(labels[r], fontsize=9)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="upper right")
    axes[-1, 0].set_xlabel("t (s)", fontsize=9)
    fig.suptitle(f"{s.title}: speed norms", fontsize=11)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def save_figures(
    runs: Sequence[tuple[Scenario, Demonstration, Sequence[Outcome]]], out_dir: Path
) -> list[Path]:
    """``<scenario>_3d.png`` and ``<scenario>_speed.png`` for every scenario into ``out_dir``."""
    out = []
    for s, demo, outcomes in runs:
        out.append(plot_paths(s, demo, outcomes, out_dir / f"{s.name}_3d.png"))
        out.append(plot_speeds(s, demo, outcomes, out_dir / f"{s.name}_speed.png"))
    return out
