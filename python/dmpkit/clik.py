"""Executing DMPs on a robot: closed-loop inverse kinematics (math.md §9; paper, section VI).

At control step ``k``, with DMP sample ``k`` (desired position ``p_d``, velocity ``ṗ_d``,
orientation ``Q_d``, angular velocity ``ω_d``) and the robot's pose ``p(q_k), Q(q_k)`` and
geometric Jacobian ``J(q_k)`` (6 x n, world frame, linear rows first)::

    e_p = p_d - p                               position error (m)
    e_o = 2 log(σ Q_d ⊗ Q̄)                      orientation error (rad, world frame), σ = ±1
                                                 making the scalar part of σ Q_d ⊗ Q̄ >= 0
    q̇_k = J⁺ [ṗ_d + K_p e_p ; ω_d + K_o e_o]     J⁺ = Jᵀ (J Jᵀ + λ² I₆)⁻¹  (damped inverse)
    q_{k+1} = q_k + q̇_k dt                      (forward Euler at the control period)

The damped least-squares inverse (Nakamura & Hanafusa 1986; Wampler 1986) is finite at every
configuration: its gain along a singular direction of ``J`` with singular value ``s`` is
``s / (s² + λ²) <= 1/(2λ)``. With constant ``λ`` and gains, the defaults are those of math.md §9:
``λ =
0.01`` (m, rad), ``K_p = K_o = 10 s⁻¹``. Nothing is clipped: the joint speeds the law asks for and
the joint positions it reaches are recorded as they are, and every excursion beyond the robot's
limits (and below an optional workbench plane) is reported with its time stamps. This is what
lets the paper's argument be checked: the ``original`` and ``bio`` DMPs ask for motions the
robot cannot do.

Quaternions are unit, scalar first: ``w, x, y, z``.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass
from typing import Any

import numpy as np

from . import _validate as v
from ._errors import DMPError
from .layout import CARTESIAN, POSITION
from .robots import check_robot

__all__ = [
    "TrackingResult",
    "Violation",
    "VIOLATION_KINDS",
    "damped_pinv",
    "initial_configuration",
    "orientation_error",
    "track",
]

#: The kinds of :class:`Violation`, in reporting order.
VIOLATION_KINDS = ("joint_limit", "velocity_limit", "workbench")

#: Default CLIK gains (s⁻¹) and damping (math.md §9).
DEFAULT_KP = 10.0
DEFAULT_KO = 10.0
DEFAULT_DAMPING = 0.01
#: Default tolerances of :attr:`TrackingResult.feasible` on the tracking error: beyond these the
#: robot did not follow the DMP (out of reach, singular, or the motion is too fast for the gains).
DEFAULT_POS_TOL = 0.01  # m
DEFAULT_ORI_TOL = 0.05  # rad (about 2.9 deg)
#: Doubles :func:`track` holds per control sample for an n-joint robot, ``TRACK_DOUBLES_PER_JOINT
#: * n + TRACK_DOUBLES_FIXED``: the result's t, q, qdot, pos, quat, pos_desired, quat_desired,
#: pos_error, ori_error, speed_ratio and workbench_height (3n + 18) and the desired velocity,
#: orientation and angular velocity it is computed from (10).
TRACK_DOUBLES_PER_JOINT = 3
TRACK_DOUBLES_FIXED = 28
#: Bounds of :func:`initial_configuration`'s iteration counts. Levenberg-Marquardt converges in
#: tens of iterations when it converges at all, so larger values only turn an unreachable pose
#: into a hang; they are refused instead.
MAX_IK_ITERATIONS = 1_000_000
MAX_IK_RESTARTS = 1_000_000


# --------------------------------------------------------------------------------------------
# small helpers


#: Relative margin below the speed limit of ``clip_speed``: round-off in the scaling must not
#: leave a joint a hair above its limit (and reported as a violation).
CLIP_MARGIN = 1e-12


def _ori_err(
    w1: float, x1: float, y1: float, z1: float, w2: float, x2: float, y2: float, z2: float
) -> tuple[float, float, float]:
    """``2 log(σ Q1 ⊗ Q̄2)`` in scalar arithmetic (the per-step path)."""
    pw = w1 * w2 + x1 * x2 + y1 * y2 + z1 * z2
    px = -w1 * x2 + x1 * w2 - y1 * z2 + z1 * y2
    py = -w1 * y2 + x1 * z2 + y1 * w2 - z1 * x2
    pz = -w1 * z2 - x1 * y2 + y1 * x2 + z1 * w2
    if pw < 0.0:
        pw, px, py, pz = -pw, -px, -py, -pz
    n = math.sqrt(px * px + py * py + pz * pz)
    if n == 0.0:
        return 0.0, 0.0, 0.0
    f = 2.0 * math.atan2(n, pw) / n
    return f * px, f * py, f * pz


def orientation_error(q_desired: Any, q_actual: Any) -> np.ndarray:
    """The CLIK orientation error ``e_o = 2 log(σ Q_d ⊗ Q̄)`` (math.md §9).

    Parameters
    ----------
    q_desired, q_actual : array_like, shape (4,)
        Quaternions ``w, x, y, z`` (normalised here). Their signs may differ.

    Returns
    -------
    ndarray, shape (3,)
        World-frame rotation vector (rad) taking ``Q`` to ``Q_d`` the short way; its norm is the
        angle between the two orientations, in ``[0, π]``.
    """
    a = v.as_quat(q_desired, "q_desired")
    b = v.as_quat(q_actual, "q_actual")
    a = a / np.linalg.norm(a)
    b = b / np.linalg.norm(b)
    return np.array(_ori_err(*a.tolist(), *b.tolist()))


def damped_pinv(jacobian: Any, damping: float = DEFAULT_DAMPING) -> np.ndarray:
    """Damped least-squares inverse ``J⁺ = Jᵀ (J Jᵀ + λ² I)⁻¹`` (math.md §9).

    Parameters
    ----------
    jacobian : array_like, shape (m, n)
    damping : float, default 0.01
        ``λ >= 0``. With ``λ > 0`` the result is finite at singular configurations and its
        norm is at most ``1/(2λ)``; ``λ = 0`` is the Moore-Penrose inverse of a full-row-rank
        ``J`` (an error at a singularity).

    Returns
    -------
    ndarray, shape (n, m)
    """
    jac = v.as_array(jacobian, "jacobian")
    if jac.ndim != 2 or not np.all(np.isfinite(jac)):
        raise DMPError(f"jacobian: expected a finite 2-D array, got shape {jac.shape}")
    lam = v.non_negative(damping, "damping")
    a = jac @ jac.T
    a[np.diag_indices_from(a)] += lam * lam
    try:
        return np.linalg.solve(a, jac).T
    except np.linalg.LinAlgError:
        raise DMPError(
            "damped_pinv: J Jᵀ + λ² I is singular (a singular configuration with damping = 0); "
            "use damping > 0"
        ) from None


# --------------------------------------------------------------------------------------------
# results


@dataclass(frozen=True)
class Violation:
    """One excursion beyond a limit: a maximal run of consecutive control samples over which one
    joint (or the end effector) is outside its admissible set.

    Attributes
    ----------
    kind : {"joint_limit", "velocity_limit", "workbench"}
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

    Attributes
    ----------
    t : ndarray, shape (K+1,)
        Control times (s), from 0.
    q, qdot : ndarray, shape (K+1, n)
        Joint positions ``q_k`` (rad) and the commanded joint speeds ``q̇_k`` (rad/s) of the law
        (``q_{k+1} = q_k + q̇_k dt``; never clipped).
    pos, quat : ndarray, shape (K+1, 3), (K+1, 4)
        Achieved end-effector poses ``p(q_k)``, ``Q(q_k)`` (quaternions ``w, x, y, z``, signed
        to agree with the desired ones).
    pos_desired, quat_desired : ndarray, shape (K+1, 3), (K+1, 4)
        The DMP's desired poses, sample by sample.
    pos_error, ori_error : ndarray, shape (K+1,)
        ``‖p_d − p‖`` (m) and ``‖2 log(σ Q_d ⊗ Q̄)‖`` (rad).
    speed_ratio : ndarray, shape (K+1, n)
        ``|q̇_k,i| / q̇_max,i``: above 1 is a speed violation.
    workbench_height : ndarray, shape (K+1,) or None
        Signed height of the end effector above the workbench plane (m), when a plane was given.
    violations : list of Violation
        Every excursion, sorted by onset time.
    joint_limits : ndarray, shape (n, 2)
    velocity_limits : ndarray, shape (n,)
    dt, kp, ko, damping : float
        The parameters used.
    pos_tol, ori_tol : float
        Tracking tolerances used by :attr:`feasible`.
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
        """A short human-readable verdict (one line, then one line per violation kind)."""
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


# --------------------------------------------------------------------------------------------
# violation bookkeeping (vectorised, after the loop)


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


# --------------------------------------------------------------------------------------------
# the reference to track


def _fixed_quat(quat: Any, robot: Any, q0: np.ndarray) -> np.ndarray:
    if quat is None:
        return np.asarray(robot.fk(q0)[1], dtype=np.float64)
    a = v.as_quat(quat, "quat")
    return a / np.linalg.norm(a)


def _is_runner(obj: Any) -> bool:
    return callable(getattr(obj, "step", None)) and hasattr(obj, "pos") and hasattr(obj, "vel")


def _trajectory_arrays(
    traj: Any, dt: float | None, quat: Any, robot: Any, q0: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, float]:
    for name in ("t", "pos", "vel"):
        if not hasattr(traj, name):
            raise DMPError(
                f"trajectory: {type(traj).__name__} has no attribute {name!r}; pass a "
                "CartesianTrajectory or PositionTrajectory (a rollout), or a runner "
                "(CartesianDMP.start(...)) with steps="
            )
    t = v.as_array(traj.t, "trajectory.t")
    if t.ndim != 1 or t.shape[0] < 2:
        raise DMPError(f"trajectory.t: expected shape (K+1,) with K >= 1, got {t.shape}")
    k1 = t.shape[0]
    pos = v.as_array(traj.pos, "trajectory.pos")
    if pos.ndim == 3:
        raise DMPError(
            "trajectory: a batch rollout (leading batch axis) cannot be tracked at once; "
            "track one item at a time"
        )
    pos = v.as_rows(pos, "trajectory.pos", 3, k1)
    vel = v.as_rows(traj.vel, "trajectory.vel", 3, k1)
    spacing = np.diff(t)
    h = float(spacing[0])
    if h <= 0 or np.max(np.abs(spacing - h)) > 1e-9 * max(1.0, float(t[-1])):
        raise DMPError(
            "trajectory.t: samples must be equally spaced (one per control period); got "
            f"spacings from {float(np.min(spacing)):.6g} to {float(np.max(spacing)):.6g} s"
        )
    if dt is None:
        dt = h
    elif abs(dt - h) > 1e-9 * max(1.0, h):
        raise DMPError(
            f"dt = {dt:g} s differs from the trajectory's sample spacing {h:g} s: roll the DMP "
            f"out with dt={dt:g} (one sample per control step), or leave dt=None"
        )
    has_quat = hasattr(traj, "quat")
    if has_quat:
        if quat is not None:
            raise DMPError(
                "quat: the trajectory has its own orientation (quat, omega); quat= is only for "
                "position-only trajectories"
            )
        qd = v.as_quats(traj.quat, "trajectory.quat", k1)
        qd = qd / np.linalg.norm(qd, axis=1, keepdims=True)
        if not hasattr(traj, "omega"):
            raise DMPError("trajectory: has quat but no omega (angular velocity, rad/s)")
        wd = v.as_rows(traj.omega, "trajectory.omega", 3, k1)
    else:
        qd = np.tile(_fixed_quat(quat, robot, q0), (k1, 1))
        wd = np.zeros((k1, 3))
    return pos, vel, qd, wd, float(dt)


# --------------------------------------------------------------------------------------------
# CLIK


def _fk_jac(robot: Any) -> Any:
    f = getattr(robot, "fk_jacobian", None)
    if callable(f):
        return f

    def both(q: np.ndarray) -> tuple[Any, Any, Any]:
        p, quat = robot.fk(q)
        return p, quat, robot.jacobian(q)

    return both


def _workbench(workbench: Any) -> tuple[np.ndarray, np.ndarray] | None:
    if workbench is None:
        return None
    try:
        point, normal = workbench
    except (TypeError, ValueError):
        raise DMPError(
            "workbench: expected a pair (point, normal) of (3,) arrays: a point on the plane "
            "and its normal pointing to the free side (m, world frame)"
        ) from None
    p = v.as_vector(point, "workbench point")
    nrm = v.as_vector(normal, "workbench normal")
    # only the direction matters: scaled by its largest component first, a normal of any
    # length (1e300 or 1e-300) is normalised without overflow or underflow
    scale = float(np.max(np.abs(nrm)))
    if scale == 0.0:
        raise DMPError("workbench normal: must be a non-zero vector")
    nrm = nrm / scale
    return p, nrm / float(np.linalg.norm(nrm))


def track(
    robot: Any,
    q0: Any,
    trajectory: Any,
    dt: float | None = None,
    *,
    kp: float = DEFAULT_KP,
    ko: float = DEFAULT_KO,
    damping: float = DEFAULT_DAMPING,
    steps: int | None = None,
    duration: float | None = None,
    quat: Any = None,
    workbench: Any = None,
    pos_tol: float = DEFAULT_POS_TOL,
    ori_tol: float = DEFAULT_ORI_TOL,
    feedback: bool = False,
    clip_speed: bool = False,
) -> TrackingResult:
    """Execute a DMP on a robot through closed-loop inverse kinematics (math.md §9).

    Implements, at every control step ``k``, ``q̇_k = J⁺ [ṗ_d + K_p (p_d − p); ω_d + K_o e_o]``
    with ``e_o = 2 log(σ Q_d ⊗ Q̄)``, ``J⁺ = Jᵀ (J Jᵀ + λ² I₆)⁻¹`` and ``q_{k+1} = q_k + q̇_k dt``
    (paper, section VI). Joint speeds and positions are never clipped: limit excursions are
    reported in :attr:`TrackingResult.violations`.

    Parameters
    ----------
    robot : robot
        Anything following the :mod:`dmpkit.robots` protocol, e.g. ``dmpkit.robots.KukaLWR4()``.
    q0 : array_like, shape (n,)
        Initial joint angles (rad); see :func:`initial_configuration` to compute them from the
        DMP's start pose.
    trajectory : CartesianTrajectory, PositionTrajectory, or a runner
        What to track, sample ``k`` at control step ``k``:

        * a :class:`~dmpkit.CartesianTrajectory` (``pos``, ``vel``, ``quat``, ``omega``);
        * a :class:`~dmpkit.PositionTrajectory`: position only, the orientation is held fixed
          at ``quat`` (default: the robot's orientation at ``q0``) with ``ω_d = 0``;
        * a running DMP (``CartesianDMP.start(...)``, or ``PositionDMP.start(...)`` with the
          fixed orientation as above), stepped inside the control loop as a real controller
          would: its state is read at every step, then it is advanced by ``dt``. Give ``steps``
          (or ``duration``): the result has ``steps + 1`` samples.
    dt : float, optional
        Control period (s). For a trajectory, its sample spacing (the default; if given it
        must match). For a runner, default 0.002 (500 Hz, the paper's).
    kp, ko : float, default 10
        Position and orientation feedback gains ``K_p``, ``K_o`` (s⁻¹, >= 0).
    damping : float, default 0.01
        ``λ >= 0`` of the damped inverse (m and rad weighted alike).
    steps : int, optional
        Runner only: number of control steps ``K``.
    duration : float, optional
        Runner only, instead of ``steps``: ``K = floor(duration/dt + 0.5)``.
    quat : array_like, shape (4,), optional
        Position-only references: the fixed desired orientation, ``w, x, y, z``.
    workbench : (point, normal), optional
        A workbench plane (world frame, m): a point on it and its normal pointing to the free
        side. The end effector below it (``normalᵀ (p − point) < 0``) is a violation.
    pos_tol, ori_tol : float, default 0.01 m, 0.05 rad
        Tracking tolerances of :attr:`TrackingResult.feasible`.
    feedback : bool, default False
        Runner only: pass the robot's actual end-effector pose to the runner at every step
        (``actual=`` position, and ``actual_q=`` orientation for a Cartesian runner,
        docs/math.md §11), so that a runner started with ``phase_stop > 0`` slows its phase
        while the robot lags behind it instead of running away from it.
    clip_speed : bool, default False
        Scale the commanded joint speeds down, all joints by one factor (the direction kept),
        so that none exceeds the robot's speed limit, as a speed-limited joint controller does.
        The robot then falls behind a motion that is too fast for it (tracking errors grow
        instead of speed violations). Off by default: nothing is clipped and excursions are
        reported.

    Returns
    -------
    TrackingResult
        Joint trajectory, achieved poses, tracking errors, speed ratios, violations and a
        :meth:`~TrackingResult.summary`.

    Raises
    ------
    DMPError
        Bad shapes or values (``q0`` of the wrong length, ``dt <= 0``, unequal sample spacing,
        negative gains...), or a singular ``J Jᵀ`` with ``damping = 0``.

    Examples
    --------
    >>> import numpy as np, dmpkit
    >>> from dmpkit import clik
    >>> from dmpkit.robots import KukaLWR4
    >>> robot = KukaLWR4()
    >>> t = np.linspace(0.0, 1.0, 201)
    >>> s = 10 * t**3 - 15 * t**4 + 6 * t**5
    >>> y = np.array([0.5, -0.1, 0.4]) + s[:, None] * np.array([0.0, 0.2, 0.0])
    >>> th = 0.4 * s                          # flange down, turning 0.4 rad about the vertical
    >>> q = np.stack([0 * th, -np.sin(th / 2), np.cos(th / 2), 0 * th], axis=1)
    >>> dmp = dmpkit.CartesianDMP(n_kernels=20).fit(t, y, q)
    >>> ctraj = dmp.rollout(y[0], [0.5, 0.2, 0.3], q[0], q[-1], dt=0.002)
    >>> q0 = clik.initial_configuration(robot, ctraj.pos[0], ctraj.quat[0])
    >>> res = clik.track(robot, q0, ctraj)
    >>> res.feasible, bool(res.pos_error.max() < 1e-4)
    (True, True)
    """
    n, limits, vlimits = check_robot(robot)
    q = v.as_vector(q0, "q0", n).copy()
    kp_ = v.non_negative(kp, "kp")
    ko_ = v.non_negative(ko, "ko")
    lam = v.non_negative(damping, "damping")
    ptol = v.positive(pos_tol, "pos_tol")
    otol = v.positive(ori_tol, "ori_tol")
    plane = _workbench(workbench)
    dt_: float | None = None if dt is None else v.positive(dt, "dt")

    if not isinstance(feedback, (bool, np.bool_)):
        raise DMPError(f"feedback must be True or False, got {v.show(feedback)}")
    if not isinstance(clip_speed, (bool, np.bool_)):
        raise DMPError(f"clip_speed must be True or False, got {v.show(clip_speed)}")
    runner = trajectory if _is_runner(trajectory) else None
    if runner is None and feedback:
        raise DMPError(
            "feedback: a trajectory is fixed in advance and cannot react to the robot; give a "
            "runner (dmp.start(..., phase_stop=...)) to close the loop"
        )
    if runner is None:
        if steps is not None or duration is not None:
            raise DMPError(
                "steps/duration are for runners only; a trajectory is tracked over all its samples"
            )
        pd, vd, qd, wd, dt_ = _trajectory_arrays(trajectory, dt_, quat, robot, q)
        k1 = pd.shape[0]
        has_ori = True
    else:
        if dt_ is None:
            dt_ = 0.002
        if steps is not None and duration is not None:
            raise DMPError("give steps or duration, not both")
        if steps is None and duration is None:
            raise DMPError(
                "steps: a runner has no end; give steps=K (control steps) or duration= (s)"
            )
        if steps is not None:
            if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or steps < 1:
                raise DMPError(f"steps must be an integer >= 1, got {v.show(steps)}")
            k = int(steps)
            what = "steps"
        else:
            kf = v.positive(duration, "duration") / dt_ + 0.5
            if not math.isfinite(kf):  # duration / dt overflows for duration=1e300, dt=1e-300
                raise DMPError(
                    f"duration: {v.show(duration)} s at dt = {dt_!r} s is more control steps "
                    "than can be counted; give a shorter duration or a larger dt"
                )
            k = math.floor(kf)
            if k < 1:
                raise DMPError(f"duration: shorter than one control period dt = {dt_:g} s")
            what = "duration"
        # checked before anything is allocated: the result holds (steps + 1) samples
        per_sample = 8 * (TRACK_DOUBLES_PER_JOINT * n + TRACK_DOUBLES_FIXED)
        v.check_allocation(
            (k + 1) * per_sample, what, f"{v.show(k + 1)} control samples of {per_sample} bytes"
        )
        k1 = k + 1
        has_ori = hasattr(runner, "quat") and hasattr(runner, "omega")
        if has_ori and quat is not None:
            raise DMPError("quat: the runner has its own orientation; quat= is for position only")
        pd = np.empty((k1, 3))
        vd = np.empty((k1, 3))
        qd = np.empty((k1, 4))
        wd = np.empty((k1, 3))
        if not has_ori:
            qd[:] = _fixed_quat(quat, robot, q)
            wd[:] = 0.0
    assert dt_ is not None

    # Preallocated outputs; the loop below allocates only small (<= 6 x n) temporaries.
    q_out = np.empty((k1, n))
    qdot_out = np.empty((k1, n))
    pos_out = np.empty((k1, 3))
    quat_out = np.empty((k1, 4))
    ori_err = np.empty(k1)
    rhs = np.empty(6)
    lam2 = lam * lam
    diag = np.diag_indices(6)
    fkj = _fk_jac(robot)

    # Runner state buffer: step_into(dt, out) writes the new state without allocating
    lay = CARTESIAN if has_ori else POSITION
    buf = None
    if runner is not None and callable(getattr(runner, "step_into", None)):
        buf = np.empty(lay.size)

    def read_runner(k: int) -> None:
        assert runner is not None
        if buf is not None and k > 0:
            pd[k] = buf[lay.pos]
            vd[k] = buf[lay.vel]
            if has_ori:
                qd[k] = buf[lay.quat]
                wd[k] = buf[lay.omega]
        else:
            pd[k] = runner.pos
            vd[k] = runner.vel
            if has_ori:
                qd[k] = runner.quat
                wd[k] = runner.omega

    for k in range(k1):
        if runner is not None:
            read_runner(k)
        p, qa, jac = fkj(q)
        q_out[k] = q
        pos_out[k] = p
        quat_out[k] = qa
        qdk = qd[k]
        ex, ey, ez = _ori_err(qdk[0], qdk[1], qdk[2], qdk[3], qa[0], qa[1], qa[2], qa[3])
        ori_err[k] = math.sqrt(ex * ex + ey * ey + ez * ez)
        rhs[0:3] = vd[k] + kp_ * (pd[k] - p)
        w = wd[k]
        rhs[3] = w[0] + ko_ * ex
        rhs[4] = w[1] + ko_ * ey
        rhs[5] = w[2] + ko_ * ez
        a = jac @ jac.T
        a[diag] += lam2
        try:
            qdot = jac.T @ np.linalg.solve(a, rhs)
        except np.linalg.LinAlgError:
            raise DMPError(
                f"track: J Jᵀ + λ² I is singular at t = {k * dt_:.6g} s (a singular "
                f"configuration with damping = {lam:g}); use damping > 0"
            ) from None
        if clip_speed:
            # one factor for all joints: the commanded direction in joint space is kept
            over = float(np.max(np.abs(qdot) / vlimits))
            if over > 1.0:
                qdot = qdot / (over * (1.0 + CLIP_MARGIN))
        qdot_out[k] = qdot
        if k + 1 < k1:
            q = q + qdot * dt_
            if runner is not None:
                # the robot's pose at this step, against the DMP's state at this step
                fb = {}
                if feedback:
                    fb = {"actual": p, "actual_q": qa} if has_ori else {"actual": p}
                if buf is not None:
                    runner.step_into(dt_, buf, **fb)
                else:
                    runner.step(dt_, **fb)

    if not (np.all(np.isfinite(q_out)) and np.all(np.isfinite(qdot_out))):
        raise DMPError("track: the joint trajectory diverged (NaN or inf); use damping > 0")

    # Vectorised post-processing.
    t = np.arange(k1) * dt_
    quat_d = qd / np.linalg.norm(qd, axis=1, keepdims=True)
    flip = np.sum(quat_out * quat_d, axis=1) < 0.0
    quat_out[flip] *= -1.0
    pos_error = np.linalg.norm(pd - pos_out, axis=1)
    speed_ratio = np.abs(qdot_out) / vlimits
    height = None
    if plane is not None:
        height = (pos_out - plane[0]) @ plane[1]
    viols = _violations(t, q_out, qdot_out, limits, vlimits, height)
    return TrackingResult(
        t=t,
        q=q_out,
        qdot=qdot_out,
        pos=pos_out,
        quat=quat_out,
        pos_desired=pd.copy() if runner is None else pd,
        quat_desired=quat_d,
        pos_error=pos_error,
        ori_error=ori_err,
        speed_ratio=speed_ratio,
        workbench_height=height,
        violations=viols,
        joint_limits=limits,
        velocity_limits=vlimits,
        dt=float(dt_),
        kp=kp_,
        ko=ko_,
        damping=lam,
        pos_tol=ptol,
        ori_tol=otol,
    )


# --------------------------------------------------------------------------------------------
# inverse kinematics for the start pose


def _pose_error(robot_fkj: Any, q: np.ndarray, pd: np.ndarray, qd: np.ndarray) -> Any:
    p, qa, jac = robot_fkj(q)
    e = np.empty(6)
    e[:3] = pd - p
    e[3:] = _ori_err(qd[0], qd[1], qd[2], qd[3], qa[0], qa[1], qa[2], qa[3])
    return e, jac


def initial_configuration(
    robot: Any,
    pos: Any,
    quat: Any = None,
    q_seed: Any = None,
    *,
    tol: float = 1e-9,
    max_iter: int = 200,
    restarts: int = 20,
    margin: float = 0.05,
    seed: int = 0,
) -> np.ndarray:
    """Joint angles putting the end effector at a pose (inverse kinematics), within the joint
    limits: the ``q0`` for :func:`track`.

    Levenberg-Marquardt on the 6-D pose error ``[p_d − p; 2 log(σ Q_d ⊗ Q̄)]`` with the damping
    ``½‖e‖² + 1e-3`` of Sugihara (IEEE T-RO 27(5), 2011, "Solvability-unconcerned inverse
    kinematics by the Levenberg-Marquardt method"), steps kept ``margin`` inside the joint limits.
    For a redundant arm the solution is the one the iteration reaches from ``q_seed`` (steps of
    minimal norm), so it stays close to the seed's posture. If the seed fails, random seeds
    within the limits are tried (``restarts``, reproducible with ``seed``).

    Parameters
    ----------
    robot : robot
    pos : array_like, shape (3,), or a trajectory
        Desired position (m). A trajectory (anything with ``pos`` of shape (K+1, 3) and
        ``quat``) stands for its first pose.
    quat : array_like, shape (4,), optional
        Desired orientation ``w, x, y, z``; required unless ``pos`` is a trajectory with ``quat``.
    q_seed : array_like, shape (n,), optional
        Start of the iteration; default ``robot.home`` if the robot has one, else mid-range.
    tol : float, default 1e-9
        Convergence: position error <= ``tol`` m and orientation error <= ``tol`` rad.
    max_iter, restarts : int, default 200, 20
        Iterations per attempt (1 to ``MAX_IK_ITERATIONS``); attempts from random seeds after
        the first (0 to ``MAX_IK_RESTARTS``).
    margin : float, default 0.05
        Distance (rad) kept from the joint limits.
    seed : int, default 0
        Random seed of the restarts (an integer >= 0).

    Returns
    -------
    ndarray, shape (n,)

    Raises
    ------
    DMPError
        The pose is not reached within ``tol`` from any seed (out of reach, or only reachable
        beyond the joint limits).
    """
    n, limits, _ = check_robot(robot)
    if hasattr(pos, "pos") and not isinstance(pos, np.ndarray):
        traj = pos
        p_arr = v.as_array(traj.pos, "pos")
        pos = p_arr[0] if p_arr.ndim == 2 else p_arr
        if quat is None:
            if not hasattr(traj, "quat"):
                raise DMPError("quat: the trajectory has no orientation; give quat=")
            q_arr = v.as_array(traj.quat, "quat")
            quat = q_arr[0] if q_arr.ndim == 2 else q_arr
    pd = v.as_vector(pos, "pos")
    if quat is None:
        raise DMPError("quat: give the desired orientation (w, x, y, z)")
    qd = v.as_quat(quat, "quat")
    qd = qd / np.linalg.norm(qd)
    tol_ = v.positive(tol, "tol")
    iterations = v.integer(max_iter, "max_iter", 1, MAX_IK_ITERATIONS)
    attempts = v.integer(restarts, "restarts", 0, MAX_IK_RESTARTS) + 1
    marg = v.non_negative(margin, "margin")
    lo = limits[:, 0] + marg
    hi = limits[:, 1] - marg
    if np.any(lo >= hi):
        raise DMPError("margin: larger than half a joint range")
    if q_seed is None:
        home = getattr(robot, "home", None)
        start = np.zeros(n) if home is None else v.as_vector(home, "robot.home", n)
    else:
        start = v.as_vector(q_seed, "q_seed", n)
    fkj = _fk_jac(robot)
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral) or seed < 0:
        raise DMPError(f"seed must be an integer >= 0, got {v.show(seed)}")
    rng = np.random.default_rng(int(seed))
    lo_f = np.where(np.isfinite(lo), lo, -math.pi)
    hi_f = np.where(np.isfinite(hi), hi, math.pi)
    eye = np.eye(n)
    best = (math.inf, start)
    for attempt in range(attempts):
        q = np.clip(start if attempt == 0 else rng.uniform(lo_f, hi_f), lo, hi)
        e, jac = _pose_error(fkj, q, pd, qd)
        err = 0.5 * float(e @ e)
        for _ in range(iterations):
            if max(float(np.linalg.norm(e[:3])), float(np.linalg.norm(e[3:]))) <= tol_:
                return q
            h = jac.T @ jac + (err + 1e-3) * eye
            q_new = np.clip(q + np.linalg.solve(h, jac.T @ e), lo, hi)
            e_new, jac_new = _pose_error(fkj, q_new, pd, qd)
            err_new = 0.5 * float(e_new @ e_new)
            if err_new >= err and np.allclose(q_new, q, rtol=0.0, atol=1e-14):
                break  # stuck on a limit
            q, e, jac, err = q_new, e_new, jac_new, err_new
        if err < best[0]:
            best = (err, q)
    e, _ = _pose_error(fkj, best[1], pd, qd)
    raise DMPError(
        f"initial_configuration: pose not reached within the joint limits (best errors "
        f"{np.linalg.norm(e[:3]):.3g} m, {np.linalg.norm(e[3:]):.3g} rad after "
        f"{attempts} attempts); the pose may be out of reach: move it closer to the "
        "robot, or give q_seed="
    )
