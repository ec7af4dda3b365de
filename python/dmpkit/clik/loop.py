"""The CLIK control loop (math.md §9)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .. import _validate as v
from .._errors import DMPError
from ..robots import check_robot
from ._common import (
    CLIP_MARGIN,
    DEFAULT_DAMPING,
    DEFAULT_KO,
    DEFAULT_KP,
    DEFAULT_ORI_TOL,
    DEFAULT_POS_TOL,
    TRACK_DOUBLES_FIXED,
    TRACK_DOUBLES_PER_JOINT,
    _ori_err,
    fk_jacobian,
)
from .references import RunnerReference, TrajectoryReference, _is_runner, _workbench
from .results import TrackingResult, _violations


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
    (paper, section VI). By default joint speeds and positions are not clipped: limit
    excursions are reported in :attr:`TrackingResult.violations` (``clip_speed=True`` scales
    a too-fast command down instead).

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
    ref: TrajectoryReference | RunnerReference
    if not _is_runner(trajectory):
        if feedback:
            raise DMPError(
                "feedback: a trajectory is fixed in advance and cannot react to the robot; "
                "give a runner (dmp.start(..., phase_stop=...)) to close the loop"
            )
        if steps is not None or duration is not None:
            raise DMPError(
                "steps/duration are for runners only; a trajectory is tracked over all its samples"
            )
        ref = TrajectoryReference(trajectory, dt_, quat, robot, q)
    else:
        dt_ = 0.002 if dt_ is None else dt_
        k = _control_steps(steps, duration, dt_)
        # checked before anything is allocated: the result holds (steps + 1) samples
        per_sample = 8 * (TRACK_DOUBLES_PER_JOINT * n + TRACK_DOUBLES_FIXED)
        what = "steps" if steps is not None else "duration"
        v.check_allocation(
            (k + 1) * per_sample, what, f"{v.show(k + 1)} control samples of {per_sample} bytes"
        )
        ref = RunnerReference(trajectory, dt_, k + 1, quat, robot, q, bool(feedback))
    dt_, k1 = ref.dt, ref.samples
    pd, vd, qd, wd = ref.pos, ref.vel, ref.quat, ref.omega

    arm = _compiled_arm(robot) if isinstance(ref, TrajectoryReference) else None
    if arm is not None:
        # a DH arm tracking a sampled trajectory: the same loop, compiled (GIL released)
        from .._core import clik_track_dh

        dh, base, tool = arm
        reference = tuple(np.ascontiguousarray(a, dtype=np.float64) for a in (pd, vd, qd, wd))
        clip = (np.ascontiguousarray(vlimits, dtype=np.float64), CLIP_MARGIN)
        q_out, qdot_out, pos_out, quat_out, ori_err = clik_track_dh(
            (dh, base, tool), q, reference, dt_, (kp_, ko_, lam), clip if clip_speed else None
        )
    else:
        q_out, qdot_out, pos_out, quat_out, ori_err = _numpy_loop(
            robot, ref, q, kp_, ko_, lam, bool(clip_speed), vlimits
        )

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
        pos_desired=pd.copy() if isinstance(ref, TrajectoryReference) else pd,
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


def _compiled_arm(robot: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """The DH table ``(n, 4)`` (``d, a, alpha, offset`` per joint), base and tool of a robot
    whose kinematics are :class:`~dmpkit.robots.DHRobot`'s own (a subclass that overrides them
    is tracked by the NumPy loop), or None."""
    from ..robots.dh import DHRobot

    if not isinstance(robot, DHRobot):
        return None
    cls = type(robot)
    if cls._frames is not DHRobot._frames or cls.fk_jacobian is not DHRobot.fk_jacobian:
        return None
    return robot._dh_table(), robot.base, robot.tool


def _numpy_loop(
    robot: Any,
    ref: Any,
    q: np.ndarray,
    kp_: float,
    ko_: float,
    lam: float,
    clip_speed: bool,
    vlimits: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The tracking loop in NumPy: any robot, trajectories and runners alike."""
    dt_, k1, n = ref.dt, ref.samples, q.shape[0]
    pd, vd, qd, wd = ref.pos, ref.vel, ref.quat, ref.omega
    # Preallocated outputs; the loop below allocates only small (<= 6 x n) temporaries.
    q_out = np.empty((k1, n))
    qdot_out = np.empty((k1, n))
    pos_out = np.empty((k1, 3))
    quat_out = np.empty((k1, 4))
    ori_err = np.empty(k1)
    rhs = np.empty(6)
    lam2 = lam * lam
    diag = np.diag_indices(6)
    fkj = fk_jacobian(robot)

    for k in range(k1):
        ref.read(k)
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
            ref.advance(p, qa)

    if not (np.all(np.isfinite(q_out)) and np.all(np.isfinite(qdot_out))):
        raise DMPError("track: the joint trajectory diverged (NaN or inf); use damping > 0")
    return q_out, qdot_out, pos_out, quat_out, ori_err


def _control_steps(steps: Any, duration: Any, dt: float) -> int:
    """A runner's number of control steps ``K``: ``steps``, or ``floor(duration/dt + 0.5)``."""
    if steps is not None and duration is not None:
        raise DMPError("give steps or duration, not both")
    if steps is None and duration is None:
        raise DMPError("steps: a runner has no end; give steps=K (control steps) or duration= (s)")
    if steps is not None:
        if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or steps < 1:
            raise DMPError(f"steps must be an integer >= 1, got {v.show(steps)}")
        return int(steps)
    kf = v.positive(duration, "duration") / dt + 0.5
    if not math.isfinite(kf):  # duration / dt overflows for duration=1e300, dt=1e-300
        raise DMPError(
            f"duration: {v.show(duration)} s at dt = {dt!r} s is more control steps than can "
            "be counted; give a shorter duration or a larger dt"
        )
    k = math.floor(kf)
    if k < 1:
        raise DMPError(f"duration: shorter than one control period dt = {dt:g} s")
    return k
