"""Inverse kinematics of the start pose: the joint angles at which a DMP's first sample is
reached (damped Levenberg-Marquardt with restarts)."""

from __future__ import annotations

import math
import numbers
from typing import Any

import numpy as np

from .. import _validate as v
from .._errors import DMPError
from ..robots import check_robot
from ._common import MAX_IK_ITERATIONS, MAX_IK_RESTARTS, FkJacobian, fk_jacobian, pose_error


def _pose_error(robot_fkj: FkJacobian, q: np.ndarray, pd: np.ndarray, qd: np.ndarray) -> Any:
    p, qa, jac = robot_fkj(q)
    return pose_error(p, qa, pd, qd), jac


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
        Any object following the robot protocol of :mod:`dmpkit.robots` (``n_joints``, ``fk``,
        ``jacobian``, ``joint_limits``, ``velocity_limits``); its ``fk_jacobian`` is used when
        present and its ``home`` as the default seed.
    pos : array_like, shape (3,), or a trajectory
        Desired position (m). A trajectory (anything with ``pos`` of shape (K+1, 3) and
        ``quat``) stands for its first pose.
    quat : array_like, shape (4,), optional
        Desired orientation ``w, x, y, z``; required unless ``pos`` is a trajectory with ``quat``.
    q_seed : array_like, shape (n,), optional
        Start of the iteration (rad); default ``robot.home`` if the robot has one, else zeros
        (clipped, like any seed, to the limits shrunk by ``margin``).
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
        Joint angles ``q`` (rad), each at least ``margin`` inside its joint limits, at which the
        end effector's position error ``‖p_d − p(q)‖`` is at most ``tol`` m and its orientation
        error ``‖2 log(σ Q_d ⊗ Q̄(q))‖`` at most ``tol`` rad.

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
    fkj = fk_jacobian(robot)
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
