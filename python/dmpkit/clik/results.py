"""The result of :func:`dmpkit.clik.track`: the joint trajectory, tracking errors and limit
violations, with a summary and a verdict computed from fixed tolerances."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ._common import DEFAULT_ORI_TOL, DEFAULT_POS_TOL, VIOLATION_KINDS


@dataclass(frozen=True)
class Violation:
    """One excursion beyond a limit: a maximal run of consecutive control samples over which one
    joint (or the end effector) is outside its admissible set.

    Parameters
    ----------
    kind : {"joint_limit", "velocity_limit", "workbench"}
        The limit crossed: a joint's position range, a joint's speed limit, or the workbench
        plane (the end effector below it).
    joint : int or None
        Joint index (0-based); ``None`` for ``"workbench"``.
    time : float
        Onset (s): the first sample outside. For ``"velocity_limit"`` the time ``t_k`` of the
        commanded speed ``q̇_k``; for ``"joint_limit"`` the time ``t_{k+1}`` at which ``q_{k+1}``
        is outside (math.md §9; ``t_0`` if ``q0`` itself is); for ``"workbench"`` the time of the
        first pose below the plane.
    value : float
        The worst sample of the run: the signed joint speed (rad/s), the joint position (rad),
        or the end effector's signed height above the plane (m, negative).
    limit : float
        The limit crossed: the speed limit (rad/s, positive), the joint bound that was crossed
        (rad), or 0 (the plane).
    end_time : float
        Last sample outside (s).
    peak_time : float
        Time of ``value`` (s).
    samples : int
        Number of samples outside in this run.
    """

    kind: str
    joint: int | None
    time: float
    value: float
    limit: float
    end_time: float
    peak_time: float
    samples: int

    @property
    def excess(self) -> float:
        """How far beyond the limit the worst sample went (rad/s, rad or m; positive)."""
        if self.kind == "velocity_limit":
            return abs(self.value) - self.limit
        return abs(self.value - self.limit)


@dataclass(frozen=True)
class TrackingResult:
    """The outcome of :func:`track`: ``K + 1`` control samples at ``t_k = k dt``.

    Parameters
    ----------
    t : ndarray, shape (K+1,)
        Control times (s), from 0.
    q, qdot : ndarray, shape (K+1, n)
        Joint positions ``q_k`` (rad) and the commanded joint speeds ``q̇_k`` (rad/s) of the law
        (``q_{k+1} = q_k + q̇_k dt``; never clipped to the speed limits unless ``track`` was
        called with ``clip_speed=True``). The last row of ``qdot`` is the command computed at
        the final sample, not integrated.
    pos, quat : ndarray, shape (K+1, 3), (K+1, 4)
        Achieved end-effector poses ``p(q_k)``, ``Q(q_k)`` (quaternions ``w, x, y, z``, signed
        to agree with the desired ones).
    pos_desired, quat_desired : ndarray, shape (K+1, 3), (K+1, 4)
        The DMP's desired poses, sample by sample: positions (m) and unit quaternions
        ``w, x, y, z``.
    pos_error, ori_error : ndarray, shape (K+1,)
        ``‖p_d − p‖`` (m) and ``‖2 log(σ Q_d ⊗ Q̄)‖`` (rad): the distance between the desired
        and achieved positions, and the angle between the desired and achieved orientations
        (in ``[0, π]``).
    speed_ratio : ndarray, shape (K+1, n)
        ``|q̇_k,i| / q̇_max,i``, the commanded speed of joint ``i`` divided by its speed limit:
        above 1 is a speed violation.
    workbench_height : ndarray, shape (K+1,) or None
        Signed height of the end effector above the workbench plane (m), ``normalᵀ (p − point)``
        with a unit normal pointing to the free side (negative below the plane); ``None`` when
        no plane was given.
    violations : list of Violation
        Every excursion, sorted by onset time (then by kind in the order of
        ``VIOLATION_KINDS`` and by joint).
    joint_limits : ndarray, shape (n, 2)
        The robot's joint position limits ``[lower, upper]`` (rad) the samples were checked
        against.
    velocity_limits : ndarray, shape (n,)
        The robot's joint speed limits ``q̇_max`` (rad/s), the denominators of ``speed_ratio``.
    dt, kp, ko, damping : float
        The parameters used: control period (s), position and orientation feedback gains
        ``K_p``, ``K_o`` (s⁻¹) and the damping ``λ`` of the damped inverse.
    pos_tol, ori_tol : float, default 0.01, 0.05
        Tracking tolerances used by :attr:`tracked` and :attr:`feasible`: the largest
        admissible ``pos_error`` (m) and ``ori_error`` (rad).
    """

    t: np.ndarray
    q: np.ndarray
    qdot: np.ndarray
    pos: np.ndarray
    quat: np.ndarray
    pos_desired: np.ndarray
    quat_desired: np.ndarray
    pos_error: np.ndarray
    ori_error: np.ndarray
    speed_ratio: np.ndarray
    workbench_height: np.ndarray | None
    violations: list[Violation]
    joint_limits: np.ndarray
    velocity_limits: np.ndarray
    dt: float
    kp: float
    ko: float
    damping: float
    pos_tol: float = DEFAULT_POS_TOL
    ori_tol: float = DEFAULT_ORI_TOL

    @property
    def counts(self) -> dict[str, int]:
        """Number of violations (runs) by kind, every kind present (0 when none)."""
        out = {kind: 0 for kind in VIOLATION_KINDS}
        for viol in self.violations:
            out[viol.kind] += 1
        return out

    @property
    def within_limits(self) -> bool:
        """No joint-limit, joint-speed or workbench violation."""
        return not self.violations

    @property
    def tracked(self) -> bool:
        """The robot followed the DMP: every tracking error is within ``pos_tol``/``ori_tol``."""
        return bool(
            float(np.max(self.pos_error)) <= self.pos_tol
            and float(np.max(self.ori_error)) <= self.ori_tol
        )

    @property
    def feasible(self) -> bool:
        """The robot can execute the motion: :attr:`within_limits` and :attr:`tracked`."""
        return self.within_limits and self.tracked

    @property
    def peak_speed_ratio(self) -> np.ndarray:
        """``max_k |q̇_k,i| / q̇_max,i`` per joint, shape (n,)."""
        return np.max(self.speed_ratio, axis=0)

    def summary(self) -> dict[str, Any]:
        """A JSON-ready digest (plain Python types) for reports.

        Keys: ``feasible``, ``within_limits``, ``tracked``, ``counts`` (by kind),
        ``peak_speed_ratio`` (max over joints and time), ``peak_speed_ratio_per_joint`` (list),
        ``first_violation_time`` (s or None), ``max_joint_limit_excess`` (rad),
        ``min_workbench_height`` (m or None), ``max_pos_error`` (m), ``max_ori_error`` (rad),
        ``final_pos_error`` (m), ``final_ori_error`` (rad), ``duration`` (s), ``dt`` (s).

        Returns
        -------
        dict of str to object
            The keys above, with ``bool``, ``int``, ``float``, ``list`` of ``float``, ``dict``
            of ``int`` or ``None`` values (``json.dumps`` accepts it as is).
        """
        jl_excess = [viol.excess for viol in self.violations if viol.kind == "joint_limit"]
        per_joint = self.peak_speed_ratio
        return {
            "feasible": self.feasible,
            "within_limits": self.within_limits,
            "tracked": self.tracked,
            "counts": self.counts,
            "peak_speed_ratio": float(np.max(per_joint)),
            "peak_speed_ratio_per_joint": [float(x) for x in per_joint],
            "first_violation_time": (float(self.violations[0].time) if self.violations else None),
            "max_joint_limit_excess": float(max(jl_excess)) if jl_excess else 0.0,
            "min_workbench_height": (
                None if self.workbench_height is None else float(np.min(self.workbench_height))
            ),
            "max_pos_error": float(np.max(self.pos_error)),
            "max_ori_error": float(np.max(self.ori_error)),
            "final_pos_error": float(self.pos_error[-1]),
            "final_ori_error": float(self.ori_error[-1]),
            "duration": float(self.t[-1]),
            "dt": self.dt,
        }

    def report(self) -> str:
        """A short human-readable verdict (one line, then one line per violation kind).

        Returns
        -------
        str
            Lines joined by newlines: ``FEASIBLE`` or ``NOT FEASIBLE`` with the largest tracking
            errors (mm, deg) and the peak joint speed (% of the limit); then, indented, one line
            per violation kind that occurred (count, joints numbered from 1, first onset time in
            s), and one when the tracking tolerances are exceeded.
        """
        s = self.summary()
        verdict = "FEASIBLE" if s["feasible"] else "NOT FEASIBLE"
        lines = [
            f"{verdict}: max tracking error {s['max_pos_error'] * 1e3:.3g} mm, "
            f"{math.degrees(s['max_ori_error']):.3g} deg; peak joint speed "
            f"{100 * s['peak_speed_ratio']:.0f}% of the limit"
        ]
        for kind in VIOLATION_KINDS:
            runs = [viol for viol in self.violations if viol.kind == kind]
            if runs:
                joints = sorted({viol.joint for viol in runs if viol.joint is not None})
                where = f" (joints {', '.join(str(j + 1) for j in joints)})" if joints else ""
                lines.append(
                    f"  {kind}: {len(runs)} violation(s){where}, first at t = {runs[0].time:.3f} s"
                )
        if not s["tracked"]:
            lines.append(
                f"  tracking: errors exceed {self.pos_tol * 1e3:g} mm / "
                f"{math.degrees(self.ori_tol):.3g} deg (out of reach, singular, or too fast)"
            )
        return "\n".join(lines)


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """Maximal runs ``[start, stop)`` of True in a 1-D boolean array."""
    if not mask.any():
        return []
    m = np.concatenate([[False], mask, [False]]).astype(np.int8)
    d = np.diff(m)
    starts = np.flatnonzero(d == 1)
    stops = np.flatnonzero(d == -1)
    return list(zip(starts.tolist(), stops.tolist()))


def _violations(
    t: np.ndarray,
    q: np.ndarray,
    qdot: np.ndarray,
    limits: np.ndarray,
    vlimits: np.ndarray,
    height: np.ndarray | None,
) -> list[Violation]:
    out: list[Violation] = []
    n = q.shape[1]
    for i in range(n):
        for side, bound in ((0, limits[i, 0]), (1, limits[i, 1])):
            mask = q[:, i] < bound if side == 0 else q[:, i] > bound
            for a, b in _runs(mask):
                seg = q[a:b, i]
                j = int(np.argmin(seg) if side == 0 else np.argmax(seg))
                out.append(
                    Violation(
                        "joint_limit",
                        i,
                        float(t[a]),
                        float(seg[j]),
                        float(bound),
                        float(t[b - 1]),
                        float(t[a + j]),
                        b - a,
                    )
                )
        speed = np.abs(qdot[:, i])
        for a, b in _runs(speed > vlimits[i]):
            j = int(np.argmax(speed[a:b]))
            out.append(
                Violation(
                    "velocity_limit",
                    i,
                    float(t[a]),
                    float(qdot[a + j, i]),
                    float(vlimits[i]),
                    float(t[b - 1]),
                    float(t[a + j]),
                    b - a,
                )
            )
    if height is not None:
        for a, b in _runs(height < 0.0):
            j = int(np.argmin(height[a:b]))
            out.append(
                Violation(
                    "workbench",
                    None,
                    float(t[a]),
                    float(height[a + j]),
                    0.0,
                    float(t[b - 1]),
                    float(t[a + j]),
                    b - a,
                )
            )
    order = {kind: r for r, kind in enumerate(VIOLATION_KINDS)}
    out.sort(key=lambda x: (x.time, order[x.kind], -1 if x.joint is None else x.joint))
    return out
