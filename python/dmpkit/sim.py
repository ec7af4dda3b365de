"""Physics check: play a CLIK joint trajectory on a simulated arm (optional extra ``dmpkit[sim]``).

`pybullet <https://pybullet.org>`_ runs headless (``pybullet.DIRECT``, no window, no network).
Its data package ships a URDF of the KUKA LBR iiwa 14 R820 (``pybullet_data/kuka_iiwa/
model.urdf``, 7 joints, the LWR 4+'s successor; :func:`iiwa_urdf`). The same file loads in
Pinocchio, so :class:`dmpkit.robots.URDFRobot` on it gives the kinematic model for
:func:`dmpkit.clik.track`, and :func:`simulate` then runs the resulting joint commands under
pybullet's position control with gravity and the URDF's masses, inertias and effort limits, and
reports the end-effector path the simulated arm actually achieved next to the commanded one (the
forward kinematics of the commanded joints, computed by pybullet on the same URDF).

pybullet is imported when :func:`simulate` or :func:`iiwa_urdf` is called, not with ``dmpkit``.
Quaternions are ``w, x, y, z`` (pybullet's own are ``x, y, z, w``; converted here).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any

import numpy as np

from . import _validate as v
from ._errors import DMPError

__all__ = ["IIWA_EE_LINK", "SimulationResult", "iiwa_urdf", "simulate"]

#: End-effector (flange) link of pybullet's ``kuka_iiwa/model.urdf``.
IIWA_EE_LINK = "lbr_iiwa_link_7"

#: pybullet position-control gains used by default. pybullet's joint motor is a velocity
#: constraint whose target is ``positionGain · erp · (q_target − q)/Δt + q̇ + velocityGain ·
#: (q̇_target − q̇)``, clamped to ``maxVelocity`` and limited by the motor force (bullet3,
#: ``btMultiBodyJointMotor::createConstraintRows``). On the tests' iiwa motion the deviation
#: from the commanded path was insensitive to the gains (0.29 mm for positionGain 0.2..1,
#: velocityGain 0..1, 4 substeps); 1 and 1 are kept.
DEFAULT_POSITION_GAIN = 1.0
DEFAULT_VELOCITY_GAIN = 1.0

_INSTALL_HINT = (
    "dmpkit.sim needs pybullet: install the optional extra with `pip install dmpkit[sim]` "
    "(or `pip install pybullet`)"
)


def _import_pybullet() -> Any:
    try:
        import pybullet
    except ImportError as exc:
        raise ImportError(f"{_INSTALL_HINT} ({exc})") from exc
    return pybullet


def iiwa_urdf() -> str:
    """Path of pybullet's KUKA LBR iiwa URDF, ``pybullet_data/kuka_iiwa/model.urdf``.

    Its joint ranges are the iiwa's (±170, ±120, ±170, ±120, ±170, ±120, ±175 deg); its
    ``<limit velocity>`` is a placeholder (10 rad/s for every joint): give real speed limits to
    :class:`~dmpkit.robots.URDFRobot` (``velocity_limits=``) when they matter.

    Returns
    -------
    str
        Absolute path of ``kuka_iiwa/model.urdf`` in the installed ``pybullet_data`` package
        (7 revolute joints, end-effector link :data:`IIWA_EE_LINK`).

    Raises
    ------
    ImportError
        pybullet is not installed (the message names the extra ``dmpkit[sim]``).
    DMPError
        The installed ``pybullet_data`` has no ``kuka_iiwa/model.urdf``.
    """
    _import_pybullet()
    import pybullet_data

    path = os.path.join(pybullet_data.getDataPath(), "kuka_iiwa", "model.urdf")
    if not os.path.isfile(path):
        raise DMPError(f"pybullet_data has no kuka_iiwa/model.urdf (looked for {path})")
    return path


@dataclass(frozen=True)
class SimulationResult:
    """Commanded vs simulated motion, ``K + 1`` samples at ``t_k = k dt``.

    Parameters
    ----------
    t : ndarray, shape (K+1,)
        Control times ``t_k = k dt`` (s), from 0.
    q_cmd, q : ndarray, shape (K+1, n)
        Commanded joint positions and the simulated ones (rad), recorded at each control
        time (``q[0]`` is the rest state at the first command).
    qdot : ndarray, shape (K+1, n)
        Simulated joint speeds (rad/s).
    pos_cmd, quat_cmd : ndarray, shape (K+1, 3), (K+1, 4)
        End-effector pose of the commanded joints (pybullet's forward kinematics of the URDF),
        quaternions ``w, x, y, z``.
    pos, quat : ndarray, shape (K+1, 3), (K+1, 4)
        End-effector pose the simulated arm achieved (signed like ``quat_cmd``).
    pos_deviation, ori_deviation : ndarray, shape (K+1,)
        ``‖pos − pos_cmd‖`` (m) and the angle between ``quat`` and ``quat_cmd``,
        ``2 arccos |quatᵀ quat_cmd|`` (rad, in ``[0, π]``).
    joint_error : ndarray, shape (K+1, n)
        ``q − q_cmd`` (rad).
    dt : float
        Control period (s) of the commands; each control step ran ``substeps`` physics steps.
    """

    t: np.ndarray
    q_cmd: np.ndarray
    q: np.ndarray
    qdot: np.ndarray
    pos_cmd: np.ndarray
    quat_cmd: np.ndarray
    pos: np.ndarray
    quat: np.ndarray
    pos_deviation: np.ndarray
    ori_deviation: np.ndarray
    joint_error: np.ndarray
    dt: float

    def summary(self) -> dict[str, float]:
        """Maxima and final values of the deviations (plain floats: m, rad).

        Returns
        -------
        dict of str to float
            ``max_pos_deviation`` and ``final_pos_deviation`` (m), ``max_ori_deviation`` and
            ``final_ori_deviation`` (rad), and ``max_joint_error`` (rad), the largest
            ``|q − q_cmd|`` over joints and time.
        """
        return {
            "max_pos_deviation": float(np.max(self.pos_deviation)),
            "max_ori_deviation": float(np.max(self.ori_deviation)),
            "final_pos_deviation": float(self.pos_deviation[-1]),
            "final_ori_deviation": float(self.ori_deviation[-1]),
            "max_joint_error": float(np.max(np.abs(self.joint_error))),
        }


def _xyzw_to_wxyz(q: Any) -> tuple[float, float, float, float]:
    return float(q[3]), float(q[0]), float(q[1]), float(q[2])


def simulate(
    commands: Any,
    urdf: str | os.PathLike[str],
    ee_link: str | None = None,
    *,
    dt: float | None = None,
    qdot: Any = None,
    joint_names: Any = None,
    base_position: Any = (0.0, 0.0, 0.0),
    gravity: float = 9.81,
    substeps: int = 4,
    position_gain: float = DEFAULT_POSITION_GAIN,
    velocity_gain: float = DEFAULT_VELOCITY_GAIN,
    max_forces: Any = None,
    velocity_limits: Any = None,
) -> SimulationResult:
    """Run joint commands on a simulated arm under position control (pybullet, headless).

    The arm starts at rest at the first command. Over control step ``k`` pybullet integrates
    ``substeps`` physics steps of ``dt/substeps``; before each, the motors get the target
    interpolated linearly from ``q_k`` to ``q_{k+1}`` and the feed-forward speed ``q̇_k``. The
    achieved joint state and end-effector pose are recorded at every control step.

    Parameters
    ----------
    commands : TrackingResult or array_like, shape (K+1, n)
        A :class:`dmpkit.clik.TrackingResult` (its ``q``, ``qdot`` and ``dt``), or joint
        positions (rad), one row per control step.
    urdf : str or os.PathLike
        URDF of the arm, e.g. :func:`iiwa_urdf` (the one the CLIK robot model was built from).
    ee_link : str, optional
        End-effector link; default the last movable joint's child link.
    dt : float, optional
        Control period (s); required with an array, taken from a ``TrackingResult``.
    qdot : array_like, shape (K+1, n), optional
        Joint speed commands (rad/s) fed forward to the motors; default the
        ``TrackingResult``'s, or finite differences of ``commands``.
    joint_names : sequence of str, optional
        The URDF joints the columns of ``commands`` drive, in order; default every non-fixed
        joint in URDF order (``URDFRobot.joint_names`` gives Pinocchio's order).
    base_position : array_like, shape (3,), default origin
        World position of the URDF's root (a fixed base); keep it equal to the base of the
        robot model the commands were computed with.
    gravity : float, default 9.81
        m/s², along −z.
    substeps : int, default 4
        Physics steps per control step.
    position_gain, velocity_gain : float, default 1, 1
        pybullet ``positionGain``/``velocityGain`` of ``POSITION_CONTROL``.
    max_forces : array_like, shape (n,), optional
        Motor effort limits (N m); default the URDF's ``<limit effort>``.
    velocity_limits : array_like, shape (n,), optional
        If given, the motors are capped at these speeds (rad/s; pybullet ``maxVelocity``;
        gravity can still push a joint slightly beyond): a faster command is *not* followed,
        and the deviation shows it.

    Returns
    -------
    SimulationResult
        The commanded joints with their end-effector path (pybullet's forward kinematics) and
        the simulated joint states and end-effector path, recorded at every control step, with
        the deviations between them.

    Raises
    ------
    ImportError
        pybullet is not installed (the message names the extra ``dmpkit[sim]``).
    DMPError
        Bad commands or options (shapes, ``dt``, ``substeps``, gains), a missing URDF file, or
        joints and links that are not in the URDF.
    """
    pb = _import_pybullet()
    q_cmd, qd_cmd, dt_ = _commands(commands, dt, qdot)
    k1, n = q_cmd.shape
    sub = substeps
    if isinstance(sub, bool) or not isinstance(sub, (int, np.integer)) or sub < 1:
        raise DMPError(f"substeps must be an integer >= 1, got {v.show(substeps)}")
    kp = v.positive(position_gain, "position_gain")
    kd = v.non_negative(velocity_gain, "velocity_gain")
    g = v.non_negative(gravity, "gravity")
    base = v.as_vector(base_position, "base_position")
    path = os.fspath(urdf)
    if not os.path.isfile(path):
        raise DMPError(f"urdf: no such file {v.show(path)}")

    cid = pb.connect(pb.DIRECT)
    try:
        body = pb.loadURDF(path, base.tolist(), useFixedBase=True, physicsClientId=cid)
        movable: dict[str, int] = {}
        child: dict[str, int] = {}
        efforts: dict[int, float] = {}
        for j in range(pb.getNumJoints(body, physicsClientId=cid)):
            info = pb.getJointInfo(body, j, physicsClientId=cid)
            child[info[12].decode()] = j
            if info[2] != pb.JOINT_FIXED:
                movable[info[1].decode()] = j
                efforts[j] = float(info[10])
        if joint_names is None:
            if len(movable) != n:
                raise DMPError(
                    f"commands have {n} joints but the URDF has {len(movable)} movable joints; "
                    "pass joint_names="
                )
            idx = sorted(movable.values())
        else:
            names = [str(x) for x in joint_names]
            if len(names) != n:
                raise DMPError(f"joint_names: expected {n} names, got {len(names)}")
            unknown = [x for x in names if x not in movable]
            if unknown:
                raise DMPError(f"joint_names: not movable joints of the URDF: {unknown}")
            idx = [movable[x] for x in names]
        if ee_link is None:
            ee = max(idx)
        else:
            if ee_link not in child:
                raise DMPError(
                    f"ee_link: no link {v.show(ee_link)} in the URDF; links: {sorted(child)}"
                )
            ee = child[ee_link]
        if max_forces is None:
            forces = [efforts[j] if efforts[j] > 0 else 1e3 for j in idx]
        else:
            forces = v.as_vector(max_forces, "max_forces", n).tolist()
        vmax = (
            None if velocity_limits is None else v.as_vector(velocity_limits, "velocity_limits", n)
        )

        # Commanded end-effector path: kinematics only (reset, no physics).
        pos_cmd = np.empty((k1, 3))
        quat_cmd = np.empty((k1, 4))
        for k in range(k1):
            for i, j in enumerate(idx):
                pb.resetJointState(body, j, float(q_cmd[k, i]), physicsClientId=cid)
            st = pb.getLinkState(body, ee, computeForwardKinematics=True, physicsClientId=cid)
            pos_cmd[k] = st[4]
            quat_cmd[k] = _xyzw_to_wxyz(st[5])

        # Dynamics: start at rest on the first command.
        pb.setGravity(0.0, 0.0, -g, physicsClientId=cid)
        pb.setTimeStep(dt_ / sub, physicsClientId=cid)
        for i, j in enumerate(idx):
            pb.resetJointState(body, j, float(q_cmd[0, i]), 0.0, physicsClientId=cid)
        q_sim = np.empty((k1, n))
        qd_sim = np.empty((k1, n))
        pos = np.empty((k1, 3))
        quat = np.empty((k1, 4))

        def record(k: int) -> None:
            states = pb.getJointStates(body, idx, physicsClientId=cid)
            for i, s in enumerate(states):
                q_sim[k, i] = s[0]
                qd_sim[k, i] = s[1]
            st = pb.getLinkState(body, ee, computeForwardKinematics=True, physicsClientId=cid)
            pos[k] = st[4]
            quat[k] = _xyzw_to_wxyz(st[5])

        record(0)
        gains_p = [kp] * n
        gains_d = [kd] * n
        for k in range(k1 - 1):
            # Targets interpolated along the control step, so each physics substep gets its
            # share of the motion; the feed-forward speed is the CLIK's q̇_k for the step.
            tvel = qd_cmd[k].tolist()
            if vmax is not None:
                tvel = np.clip(qd_cmd[k], -vmax, vmax).tolist()
            for sstep in range(sub):
                frac = (sstep + 1) / sub
                target = (q_cmd[k] + frac * (q_cmd[k + 1] - q_cmd[k])).tolist()
                if vmax is None:
                    pb.setJointMotorControlArray(
                        body,
                        idx,
                        pb.POSITION_CONTROL,
                        targetPositions=target,
                        targetVelocities=tvel,
                        forces=forces,
                        positionGains=gains_p,
                        velocityGains=gains_d,
                        physicsClientId=cid,
                    )
                else:
                    for i, j in enumerate(idx):
                        pb.setJointMotorControl2(
                            body,
                            j,
                            pb.POSITION_CONTROL,
                            targetPosition=target[i],
                            targetVelocity=tvel[i],
                            force=forces[i],
                            positionGain=kp,
                            velocityGain=kd,
                            maxVelocity=float(vmax[i]),
                            physicsClientId=cid,
                        )
                pb.stepSimulation(physicsClientId=cid)
            record(k + 1)
    finally:
        pb.disconnect(cid)

    flip = np.sum(quat * quat_cmd, axis=1) < 0.0
    quat[flip] *= -1.0
    dots = np.clip(np.abs(np.sum(quat * quat_cmd, axis=1)), 0.0, 1.0)
    return SimulationResult(
        t=np.arange(k1) * dt_,
        q_cmd=q_cmd,
        q=q_sim,
        qdot=qd_sim,
        pos_cmd=pos_cmd,
        quat_cmd=quat_cmd,
        pos=pos,
        quat=quat,
        pos_deviation=np.linalg.norm(pos - pos_cmd, axis=1),
        ori_deviation=2.0 * np.arccos(dots),
        joint_error=q_sim - q_cmd,
        dt=float(dt_),
    )


def _commands(commands: Any, dt: Any, qdot: Any) -> tuple[np.ndarray, np.ndarray, float]:
    if hasattr(commands, "q") and hasattr(commands, "qdot") and hasattr(commands, "dt"):
        q = np.array(v.as_array(commands.q, "commands.q"))
        if dt is not None and abs(v.positive(dt, "dt") - float(commands.dt)) > 1e-12:
            raise DMPError(f"dt = {dt} differs from the TrackingResult's dt = {commands.dt}")
        dt_ = float(commands.dt)
        if qdot is None:
            qdot = commands.qdot
    else:
        q = np.array(v.as_array(commands, "commands"))
        if dt is None:
            raise DMPError("dt: give the control period (s) of the joint commands")
        dt_ = v.positive(dt, "dt")
    if q.ndim != 2 or q.shape[0] < 2 or q.shape[1] < 1:
        raise DMPError(f"commands: expected joint positions of shape (K+1, n), got {q.shape}")
    if not np.all(np.isfinite(q)):
        raise DMPError("commands: contain NaN or inf")
    if qdot is None:
        qd = np.gradient(q, dt_, axis=0)
    else:
        qd = v.as_rows(qdot, "qdot", q.shape[1], q.shape[0])
    return q, np.array(qd, dtype=np.float64), dt_
