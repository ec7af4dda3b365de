"""Figures a reviewer of the claims expects: joint speeds against their limits, the bottle's
tilt while carried and its mouth over the glass, the "R" in its planes with the stroke's return
point, and the study's distributions. Drawn with matplotlib (the ``plot`` extra), Agg backend.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from .. import metrics as m
from ..plotting import COLORS, DPI, pyplot
from ..quaternion import quat_conj, quat_mul
from ..scenarios import SCENARIOS, Demonstration, Outcome
from . import evidence as ev

__all__ = [
    "joint_speed_figure",
    "pour_figure",
    "r_figure",
    "reach_figure",
    "save_study_figures",
    "study_figure",
]


def joint_speed_figure(name: str, outcomes: dict[str, Outcome], path: Path) -> Path | None:
    """Largest joint speed over its limit against time, each formulation tracked by CLIK from
    the first start configuration of the robot check, the 100 % line and its violations marked.

    Parameters
    ----------
    name : str
        The scenario.
    outcomes : dict
        Formulation -> its outcome on the scenario.
    path : Path
        The PNG file to write.

    Returns
    -------
    Path or None
        ``path``, or None when the scenario's start is unreachable.
    """
    from .. import clik
    from ..robots import KukaLWR4
    from ..scenarios import robot_placement

    s = SCENARIOS[name]
    base, _, starts = robot_placement(s)
    if starts.shape[0] == 0:
        return None
    robot = KukaLWR4(base=base, tool=s.tool)
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8.0, 3.4))
    for f, o in outcomes.items():
        if o.execution is None:
            continue
        res = clik.track(robot, starts[0], o.execution)
        ratio = res.speed_ratio.max(axis=1) * 100.0
        ax.plot(res.t, ratio, color=COLORS[f], label=f)
        over = ratio > 100.0
        if over.any():
            ax.plot(res.t[over], ratio[over], "x", color=COLORS[f], ms=3)
    ax.axhline(100.0, color="k", lw=1.0, ls="--", label="limit")
    ax.set(xlabel="t (s)", ylabel="max_i |q̇_i| / q̇_max,i (%)")
    ax.set_title(f"{s.title}: joint speed over its limit (first start configuration)", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def pour_figure(outcomes: dict[str, Outcome], path: Path) -> Path:
    """The bottle's tilt against time (transport band shaded, the critical angles drawn) and
    the mouth's path in 3-D with the glass.

    Parameters
    ----------
    outcomes : dict
        Formulation -> its outcome on the pouring scenario.
    path : Path
        The PNG file to write.

    Returns
    -------
    Path
        ``path``, written.
    """
    s = SCENARIOS["pouring"]
    g = ev.pour_geometry(s)
    plt = pyplot()
    fig = plt.figure(figsize=(11.0, 4.2))
    ax = fig.add_subplot(1, 2, 1)
    ax3 = fig.add_subplot(1, 2, 2, projection="3d")
    for f, o in outcomes.items():
        ex = o.execution
        if ex is None:
            continue
        tilt = np.degrees(m.tool_tilt(ex.quat, g.axis))
        carried = np.linalg.norm(ex.pos - s.goal, axis=1) > m.TRANSPORT_DISTANCE
        ax.plot(ex.t, tilt, color=COLORS[f], label=f)
        if f == "global":
            ax.fill_between(ex.t, 0, 180, where=carried, color="0.9", label="carried")
        pure = np.concatenate([[0.0], g.mouth_offset])
        mouth = ex.pos + quat_mul(quat_mul(ex.quat, pure), quat_conj(ex.quat))[:, 1:]
        ax3.plot(*mouth.T, color=COLORS[f], label=f)
    for a in m.SPILL_ANGLES_DEG:
        ax.axhline(a, color="k", lw=0.8, ls=":")
    ax.set(xlabel="t (s)", ylabel="bottle tilt from vertical (deg)", ylim=(0, 180))
    ax.set_title("tilt while carried (shaded) and the critical angles", fontsize=10)
    ax.legend(fontsize=8)
    th = np.linspace(0, 2 * math.pi, 60)
    ax3.plot(
        g.cup[0] + ev.CUP_RADIUS * np.cos(th),
        g.cup[1] + ev.CUP_RADIUS * np.sin(th),
        np.full_like(th, g.cup[2]),
        color="k",
        label="glass",
    )
    ax3.set_title("the bottle mouth's path and the glass", fontsize=10)
    ax3.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def r_figure(demo: Demonstration, outcomes: dict[str, Outcome], path: Path) -> Path:
    """The "R" in its own plane: the demo on the table, each execution in its best-fit plane
    (``global`` on the wall), the points where the stroke returns to itself marked.

    Parameters
    ----------
    demo : Demonstration
        The "R" demonstration.
    outcomes : dict
        Formulation -> its outcome on the planar_r scenario.
    path : Path
        The PNG file to write.

    Returns
    -------
    Path
        ``path``, written.
    """
    plt = pyplot()
    shown = {"demo": demo.pos, **{f: o.execution.pos for f, o in outcomes.items() if o.execution}}
    fig, axes = plt.subplots(1, len(shown), figsize=(3.2 * len(shown), 3.4))
    for ax, (label, pos) in zip(np.atleast_1d(axes), shown.items()):
        c = pos - pos.mean(axis=0)
        _, _, vt = np.linalg.svd(c, full_matrices=False)
        # drawn in the world plane closest to the stroke's own (x right, y up on the table, z
        # up on the wall), in the plane of largest spread when it is tilted
        k = int(np.argmax(np.abs(vt[2])))
        axes2 = np.eye(3)[[i for i in range(3) if i != k]] if abs(vt[2, k]) > 0.9 else vt[:2]
        uv = c @ axes2.T
        ax.plot(*uv.T, color=COLORS.get(label, COLORS["demo"]))
        if label != "demo":
            gap = m.stroke_gap(demo.pos, pos)
            ax.plot(*uv[[gap.i, gap.j]].T, "o", color="k", ms=4)
            ax.set_title(f"{label}: opens {gap.opening * 1e3:.1f} mm", fontsize=9)
        else:
            ax.set_title("demo (table)", fontsize=9)
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xticks([])
        ax.set_yticks([])
    fig.suptitle('"R" in its own plane; dots: where the stroke returns to itself', fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def reach_figure(name: str, outcomes: dict[str, Outcome], path: Path) -> Path:
    """The tool's distance from the robot's shoulder against time, each formulation, with the
    reach boundary (the arm stretched) of :func:`dmpkit.study.evidence.reach_report`.

    Parameters
    ----------
    name : str
        The scenario.
    outcomes : dict
        Formulation -> its outcome on the scenario.
    path : Path
        The PNG file to write.

    Returns
    -------
    Path
        ``path``, written.
    """
    from ..robots.kuka_lwr4 import LWR4_D
    from ..scenarios import robot_placement

    s = SCENARIOS[name]
    shoulder = robot_placement(s)[0] + np.array([0.0, 0.0, LWR4_D[0]])
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8.0, 3.2))
    radius = None
    for f, o in outcomes.items():
        if o.execution is None:
            continue
        radius = ev.reach_report(s, o.execution)["radius"]
        dist = np.linalg.norm(o.execution.pos - shoulder, axis=1)
        ax.plot(o.execution.t, dist, color=COLORS[f], label=f)
    if radius is not None:
        ax.axhline(radius, color="k", ls="--", lw=1.0, label="reach (arm stretched)")
    ax.set(xlabel="t (s)", ylabel="distance from the shoulder (m)")
    ax.set_title(f"{s.title}: the tool against the arm's reach", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def study_figure(study: Any, path: Path) -> Path:
    """Box plots of the study's metrics per scenario and formulation.

    Parameters
    ----------
    study : dmpkit.study.mc.StudyResult
        The study.
    path : Path
        The PNG file to write.

    Returns
    -------
    Path
        ``path``, written.
    """
    keys = ("shape_distortion", "peak_speed_ratio", "feasible_starts")
    plt = pyplot()
    names = list(study.metrics)
    fig, axes = plt.subplots(len(keys), len(names), figsize=(3.4 * len(names), 2.6 * len(keys)))
    for i, key in enumerate(keys):
        for j, name in enumerate(names):
            ax = axes[i, j]
            data, labels = [], []
            for f, by_k in study.metrics[name].items():
                v = [float(x) for x in by_k[key] if x is not None]
                if v:
                    data.append(v)
                    labels.append(f)
            if data:
                ax.boxplot(data, tick_labels=labels, showfliers=True)
            ax.set_title(f"{name}: {key}", fontsize=9)
            ax.tick_params(labelsize=8)
            ax.grid(alpha=0.3)
    fig.suptitle(f"study over {study.n} generated demonstrations per scenario", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def save_study_figures(
    results: dict[str, dict[str, Outcome]],
    demos: dict[str, Demonstration],
    out_dir: Path,
    study: Any = None,
) -> list[Path]:
    """The claim figures of one run (and the study's, when given) into ``out_dir``.

    Parameters
    ----------
    results : dict
        ``results[scenario][formulation]``.
    demos : dict
        The demonstrations by scenario.
    out_dir : Path
        The folder to write into.
    study : dmpkit.study.mc.StudyResult, optional
        The study, for its distributions figure.

    Returns
    -------
    list of Path
        The files written.
    """
    out = [
        pour_figure(results["pouring"], out_dir / "claims_pouring_tilt.png"),
        r_figure(demos["planar_r"], results["planar_r"], out_dir / "claims_r_planes.png"),
    ]
    for name in ("free", "pouring"):
        p = joint_speed_figure(name, results[name], out_dir / f"claims_{name}_joint_speed.png")
        if p is not None:
            out.append(p)
    out.append(reach_figure("free", results["free"], out_dir / "claims_free_reach.png"))
    if study is not None:
        out.append(study_figure(study, out_dir / "study_distributions.png"))
    return out
