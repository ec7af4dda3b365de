"""Figures of the paper's scenarios (optional extra ``dmpkit[plot]``: matplotlib).

matplotlib is imported when a figure is drawn, not with ``dmpkit``, and always with the
non-interactive ``Agg`` backend (no display needed). :func:`available` says whether it is
installed.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ._errors import DMPError
from .metrics import angular_velocity
from .quaternion import quat_conj, quat_mul
from .scenarios import Demonstration, Outcome, Scenario

__all__ = [
    "COLORS",
    "INSTALL_HINT",
    "available",
    "plot_paths",
    "plot_speeds",
    "plot_trajectory",
    "save_figures",
]

#: Line colours of the demonstration and of each formulation.
COLORS = {"demo": "0.25", "original": "#d62728", "bio": "#ff7f0e", "global": "#1f77b4"}
INSTALL_HINT = "pip install 'dmpkit[plot]'"
_DPI = 90
#: Camera (elevation, azimuth) per scenario; matplotlib's default (30, -60) otherwise.
_VIEWS = {"planar_r": (15.0, -75.0)}


def available() -> bool:
    """Whether matplotlib can be imported."""
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        return False
    return True


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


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
    plt = _pyplot()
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
    fig.savefig(path, dpi=_DPI)
    plt.close(fig)
    return path


def plot_speeds(s: Scenario, demo: Demonstration, outcomes: Sequence[Outcome], path: Path) -> Path:
    """Linear (and, if the orientation moves, angular) speed over time: the demonstration and
    each formulation (the paper's Fig. 5)."""
    plt = _pyplot()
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
    fig.savefig(path, dpi=_DPI)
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


def _pos_of(x: Any, name: str) -> tuple[np.ndarray, np.ndarray]:
    """``(t, pos)`` of a trajectory-like object (``.t`` and ``.pos``) or a pair ``(t, pos)``;
    ``pos`` gains a leading batch axis: (B, T, D)."""
    if hasattr(x, "t") and hasattr(x, "pos"):
        t, pos = np.asarray(x.t, dtype=np.float64), np.asarray(x.pos, dtype=np.float64)
    elif isinstance(x, tuple) and len(x) == 2:
        t, pos = (np.asarray(a, dtype=np.float64) for a in x)
    else:
        raise DMPError(
            f"{name}: expected a trajectory (with .t and .pos) or a pair (t, pos), got "
            f"{type(x).__name__}"
        )
    if pos.ndim == 2:
        pos = pos[None]
    if pos.ndim != 3 or t.ndim != 1 or pos.shape[1] != t.shape[0] or t.shape[0] < 2:
        raise DMPError(
            f"{name}: expected t (T,) and pos (T, D) or (B, T, D) with T >= 2, got t "
            f"{t.shape} and pos {pos.shape}"
        )
    return t, pos


def plot_trajectory(traj: Any, demo: Any = None, path: Any = None, title: str | None = None) -> Any:
    """Any rollout at a glance: its path and its speed over time, beside the demonstration.

    The path panel is 3-D for ``D = 3``, planar for ``D = 2`` and coordinates over time
    otherwise; a batch draws every item. Speeds are ``‖vel‖`` (the rollout's own velocities;
    the demonstration's are central differences of its positions).

    Parameters
    ----------
    traj : Trajectory or CartesianTrajectory
        A rollout (``pos`` (K+1, D) or a batch (B, K+1, D)), or a pair ``(t, pos)``.
    demo : trajectory-like or (t, pos), optional
        The demonstration, drawn dashed (e.g. a :class:`dmpkit.scenarios.Demonstration`).
    path : str or Path, optional
        Write the figure to this file (PNG, SVG, ... by its suffix) and close it.
    title : str, optional
        The figure's title.

    Returns
    -------
    matplotlib.figure.Figure
        The figure (already closed when ``path`` is given).
    """
    plt = _pyplot()
    t, pos = _pos_of(traj, "traj")
    own = getattr(traj, "vel", None)
    vel = np.gradient(pos, t, axis=1) if own is None else np.asarray(own, dtype=np.float64)
    vel = vel.reshape(pos.shape)
    d = pos.shape[2]
    demo_tp = None if demo is None else _pos_of(demo, "demo")
    fig = plt.figure(figsize=(10.0, 4.2))
    ax = fig.add_subplot(1, 2, 1, projection="3d" if d == 3 else None)
    color = COLORS["global"]
    for b in range(pos.shape[0]):
        label = "rollout" if b == 0 else None
        if d == 3:
            ax.plot(*pos[b].T, color=color, lw=1.4, label=label)
        elif d == 2:
            ax.plot(*pos[b].T, color=color, lw=1.4, label=label)
        else:
            ax.plot(t, pos[b], color=color, lw=1.0, label=label)
    if demo_tp is not None:
        td, pd = demo_tp
        for p in pd:
            if p.shape[1] != d:
                raise DMPError(f"demo: {p.shape[1]} coordinates for a {d}-D rollout")
            args = p.T if d in (2, 3) else (td - td[0], p)
            ax.plot(*args, "--", color=COLORS["demo"], lw=1.2, label="demo")
    if d in (2, 3):
        ends = pos[:, [0, -1]].reshape(-1, d)
        ax.scatter(*ends[0::2].T, marker="o", color="k", s=18, label="start")
        ax.scatter(*ends[1::2].T, marker="*", color="k", s=40, label="goal")
        ax.set_xlabel("x")
        ax.set_ylabel("y")
        if d == 3:
            ax.set_zlabel("z")
        else:
            ax.set_aspect("equal", adjustable="datalim")
    else:
        ax.set_xlabel("t (s)")
        ax.set_ylabel(f"coordinates (D = {d})")
    ax.legend(fontsize=8, loc="best")
    ax2 = fig.add_subplot(1, 2, 2)
    for b in range(pos.shape[0]):
        ax2.plot(
            t, np.linalg.norm(vel[b], axis=1), color=color, label="rollout" if b == 0 else None
        )
    if demo_tp is not None:
        td, pd = demo_tp
        ax2.plot(
            td - td[0],
            np.linalg.norm(np.gradient(pd[0], td, axis=0), axis=1),
            "--",
            color=COLORS["demo"],
            label="demo",
        )
    ax2.set(xlabel="t (s)", ylabel="speed ‖vel‖")
    ax2.grid(alpha=0.3)
    ax2.legend(fontsize=8)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=_DPI)
        plt.close(fig)
    return fig
