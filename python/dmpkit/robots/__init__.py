"""Kinematic robot models for executing DMPs (:mod:`dmpkit.clik`).

A *robot* is any object with

* ``n_joints`` (int),
* ``fk(q) -> (p, Q)``: end-effector position ``(3,)`` (m) and orientation ``(4,)`` (unit
  quaternion, scalar first ``w, x, y, z``) in the world frame, for joint angles ``q (n,)``,
* ``jacobian(q) -> (6, n)``: the geometric Jacobian in the world frame, linear rows first
  (``[v; ω] = J q̇``),
* ``joint_limits``: ``(n, 2)`` array ``[lower, upper]`` (rad),
* ``velocity_limits``: ``(n,)`` array of joint speed limits (rad/s).

Optionally ``fk_jacobian(q) -> (p, Q, J)`` (both from one pass; :func:`dmpkit.clik.track` uses it
when present) and ``home`` (a seed for inverse kinematics).

Built in: :class:`KukaLWR4` (the paper's robot, DH model) and :class:`DHRobot` (any revolute DH
chain). :class:`URDFRobot` builds a robot from a URDF file through Pinocchio (optional extra
``dmpkit[urdf]``; Pinocchio is imported only when a ``URDFRobot`` is created).
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np

from .._errors import DMPError
from .._validate import as_array, show
from ..quaternion import quat_to_rotation, rotation_to_quat
from .dh import DHRobot
from .kuka_lwr4 import KukaLWR4
from .urdf import URDFRobot

__all__ = [
    "DHRobot",
    "KukaLWR4",
    "Robot",
    "URDFRobot",
    "check_robot",
    "quat_to_rotation",
    "rotation_to_quat",
]


@runtime_checkable
class Robot(Protocol):
    """The robot protocol (structural: no base class needed). Shapes as in the module doc.

    ``isinstance(obj, Robot)`` checks only that the members exist; :func:`check_robot` also
    checks their values.
    """

    @property
    def n_joints(self) -> int:
        """Number of joints ``n`` (an int >= 1)."""
        ...

    @property
    def joint_limits(self) -> np.ndarray:
        """Joint position limits ``[lower, upper]`` per joint, rad, shape (n, 2), lower < upper."""
        ...

    @property
    def velocity_limits(self) -> np.ndarray:
        """Joint speed limits, rad/s, shape (n,), every one > 0."""
        ...

    def fk(self, q: Any) -> tuple[np.ndarray, np.ndarray]:
        """Forward kinematics: the end-effector pose in the world frame.

        Parameters
        ----------
        q : array_like, shape (n,)
            Joint angles, rad.

        Returns
        -------
        p : ndarray, shape (3,)
            End-effector position, m.
        Q : ndarray, shape (4,)
            End-effector orientation, unit quaternion ``w, x, y, z``.
        """
        ...

    def jacobian(self, q: Any) -> np.ndarray:
        """Geometric Jacobian of the end effector in the world frame.

        Parameters
        ----------
        q : array_like, shape (n,)
            Joint angles, rad.

        Returns
        -------
        ndarray, shape (6, n)
            ``J`` with ``[v; ω] = J q̇``: rows ``v_x, v_y, v_z`` (linear velocity of the end
            effector, m/s) then ``ω_x, ω_y, ω_z`` (angular velocity, rad/s), per unit joint
            speed.
        """
        ...


def check_robot(robot: Any) -> tuple[int, np.ndarray, np.ndarray]:
    """Check that ``robot`` follows the protocol and return ``(n, joint_limits, velocity_limits)``
    as float64 copies.

    Parameters
    ----------
    robot : robot
        The object to check: it needs ``n_joints``, ``fk``, ``jacobian``, ``joint_limits`` and
        ``velocity_limits`` (see the module doc).

    Returns
    -------
    n : int
        Number of joints, >= 1.
    joint_limits : ndarray, shape (n, 2)
        Copy of ``robot.joint_limits``, ``[lower, upper]`` per joint (rad), lower < upper.
    velocity_limits : ndarray, shape (n,)
        Copy of ``robot.velocity_limits`` (rad/s), every one > 0.

    Raises
    ------
    DMPError
        A missing attribute, or limits of the wrong shape or value.
    """
    missing = [
        name
        for name in ("n_joints", "fk", "jacobian", "joint_limits", "velocity_limits")
        if not hasattr(robot, name)
    ]
    if missing:
        raise DMPError(
            f"robot: {type(robot).__name__} lacks {', '.join(missing)}; a robot needs n_joints, "
            "fk(q) -> (p, Q), jacobian(q) -> (6, n), joint_limits (n, 2), velocity_limits (n,) "
            "(see dmpkit.robots)"
        )
    n = robot.n_joints
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or int(n) < 1:
        raise DMPError(f"robot.n_joints must be an integer >= 1, got {show(n)}")
    n = int(n)
    lim = np.array(as_array(robot.joint_limits, "robot.joint_limits"))
    if lim.shape != (n, 2) or np.any(np.isnan(lim)) or np.any(lim[:, 0] >= lim[:, 1]):
        raise DMPError(
            f"robot.joint_limits: expected shape ({n}, 2) with lower < upper, got {lim.shape}"
        )
    vel = np.array(as_array(robot.velocity_limits, "robot.velocity_limits"))
    if vel.shape != (n,) or np.any(np.isnan(vel)) or np.any(vel <= 0):
        raise DMPError(
            f"robot.velocity_limits: expected shape ({n},) with every limit > 0 (rad/s), "
            f"got shape {vel.shape}"
        )
    return n, lim, vel
