"""Figures of rollouts (optional extra ``dmpkit[plot]``: matplotlib): :func:`plot_trajectory`,
and the colours and the matplotlib handle the reproduction's figures share
(``dmpkit.study.scenario_figures``, ``dmpkit.study.figures``).

matplotlib is imported when a figure is drawn, not with ``dmpkit``, and always with the
non-interactive ``Agg`` backend (no display needed). :func:`available` says whether it is
installed.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ._errors import DMPError

__all__ = ["COLORS", "DPI", "INSTALL_HINT", "available", "plot_trajectory", "pyplot"]

#: Line colours of the demonstration and of each formulation.
COLORS = {"demo": "0.25", "original": "#d62728", "bio": "#ff7f0e", "global": "#1f77b4"}
INSTALL_HINT = "pip install 'dmpkit[plot]'"
#: Resolution of the figures written (dots per inch).
DPI = 90


def available() -> bool:
    """Whether matplotlib can be imported."""
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        return False
    return True


def pyplot() -> Any:
    """``matplotlib.pyplot`` on the non-interactive ``Agg`` backend."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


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
    plt = pyplot()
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
        fig.savefig(path, dpi=DPI)
        plt.close(fig)
    return fig
