"""What :func:`dmpkit.clik.track` follows: a rollout sampled in advance, or a runner stepped in
the loop; and the robot-side helpers (forward kinematics with the Jacobian, a workbench plane)."""

from __future__ import annotations

from typing import Any

import numpy as np

from .. import _validate as v
from .._errors import DMPError
from ..layout import CARTESIAN, POSITION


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


class TrajectoryReference:
    """A rollout sampled in advance: sample ``k`` is the reference of control step ``k``.

    ``pos``, ``vel`` (K+1, 3), ``quat`` (K+1, 4), ``omega`` (K+1, 3) are the desired samples
    (a position-only rollout holds the orientation ``quat`` fixed with ``omega = 0``).
    """

    def __init__(self, traj: Any, dt: float | None, quat: Any, robot: Any, q0: np.ndarray):
        self.pos, self.vel, self.quat, self.omega, self.dt = _trajectory_arrays(
            traj, dt, quat, robot, q0
        )
        self.samples = self.pos.shape[0]

    def read(self, k: int) -> None:
        """Sample ``k`` is already in the arrays."""

    def advance(self, p: np.ndarray, qa: np.ndarray) -> None:
        """Nothing to advance: the rollout does not react to the robot's pose ``p``, ``qa``."""


class RunnerReference:
    """A runner stepped inside the loop, as a real controller would: its state is read at each
    control step, then it is advanced by ``dt``, given the robot's pose when ``feedback``.

    The arrays are filled as the loop reads them; ``step_into`` with a preallocated buffer
    (laid out as :mod:`dmpkit.layout` says) keeps the loop free of allocations.
    """

    def __init__(
        self,
        runner: Any,
        dt: float,
        samples: int,
        quat: Any,
        robot: Any,
        q0: np.ndarray,
        feedback: bool,
    ):
        self.runner, self.dt, self.samples, self.feedback = runner, dt, samples, feedback
        dims = np.shape(getattr(runner, "pos", None))
        if dims != (3,):
            raise DMPError(
                f"trajectory: a runner of a {dims[0] if len(dims) == 1 else '?'}-D DMP; CLIK "
                "tracks a 3-D position (and orientation): start a PositionDMP or CartesianDMP "
                "(a joint-space DMP's output is a joint command, not an end-effector pose)"
            )
        self.has_ori = hasattr(runner, "quat") and hasattr(runner, "omega")
        if self.has_ori and quat is not None:
            raise DMPError("quat: the runner has its own orientation; quat= is for position only")
        self.pos = np.empty((samples, 3))
        self.vel = np.empty((samples, 3))
        self.quat = np.empty((samples, 4))
        self.omega = np.empty((samples, 3))
        if not self.has_ori:
            self.quat[:] = _fixed_quat(quat, robot, q0)
            self.omega[:] = 0.0
        self.layout = CARTESIAN if self.has_ori else POSITION
        self.buf = (
            np.empty(self.layout.size) if callable(getattr(runner, "step_into", None)) else None
        )

    def read(self, k: int) -> None:
        """Sample ``k`` from the runner's state (after ``k`` steps)."""
        lay, buf, run = self.layout, self.buf, self.runner
        if buf is not None and k > 0:
            self.pos[k] = buf[lay.pos]
            self.vel[k] = buf[lay.vel]
            if self.has_ori:
                self.quat[k] = buf[lay.quat]
                self.omega[k] = buf[lay.omega]
        else:
            self.pos[k] = run.pos
            self.vel[k] = run.vel
            if self.has_ori:
                self.quat[k] = run.quat
                self.omega[k] = run.omega

    def advance(self, p: np.ndarray, qa: np.ndarray) -> None:
        """One step of the runner; with feedback it gets the robot's pose at this control step
        (``actual=p``, and ``actual_q=qa`` for a Cartesian runner), against its own state at
        this step."""
        fb = {}
        if self.feedback:
            fb = {"actual": p, "actual_q": qa} if self.has_ori else {"actual": p}
        if self.buf is not None:
            self.runner.step_into(self.dt, self.buf, **fb)
        else:
            self.runner.step(self.dt, **fb)
