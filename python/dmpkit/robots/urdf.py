"""A robot built from a URDF file through Pinocchio (optional extra ``dmpkit[urdf]``).

Pinocchio (https://github.com/stack-of-tasks/pinocchio, PyPI package ``pin``) parses the URDF and
computes forward kinematics and the frame Jacobian. ``pinocchio.LOCAL_WORLD_ALIGNED`` is the
reference frame that gives the geometric Jacobian ``dmpkit.clik`` needs: the linear velocity of
the frame's origin and the angular velocity, both expressed in world axes, linear rows first
(Pinocchio API documentation of ``getFrameJacobian``: with ``LOCAL_WORLD_ALIGNED`` "the Jacobian
of the frame centered on the frame origin and expressed in a coordinate system aligned with the
WORLD"; ``computeJointJacobians`` must be called first, and it also computes the placements).
Pinocchio is imported when a :class:`URDFRobot` is created, not when ``dmpkit`` is.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from .._errors import DMPError
from .._validate import as_array, as_vector, show
from ..quaternion import rotation_to_quat
from .dh import _transform

__all__ = ["URDFRobot"]

_INSTALL_HINT = (
    "URDFRobot needs Pinocchio: install the optional extra with `pip install dmpkit[urdf]` "
    "(or `pip install pin`)"
)


def _import_pinocchio() -> Any:
    try:
        import pinocchio
    except ImportError as exc:
        raise ImportError(f"{_INSTALL_HINT} ({exc})") from exc
    return pinocchio


class URDFRobot:
    """A fixed-base serial arm read from a URDF; implements the :mod:`dmpkit.robots` protocol.

    Parameters
    ----------
    urdf : str or os.PathLike
        Path to a URDF file, or the URDF XML itself (a string starting with ``<``).
    ee_frame : str, optional
        Name of the end-effector link or frame; default the last frame of the model (for a
        serial chain, the last link).
    velocity_limits : array_like, shape (n,), optional
        Joint speed limits (rad/s) overriding the URDF's ``<limit velocity=...>`` (many URDFs
        carry placeholders; pybullet's ``kuka_iiwa/model.urdf`` says 10 rad/s for every joint).
    joint_limits : array_like, shape (n, 2), optional
        Joint position limits overriding the URDF's.
    base : array_like, shape (4, 4) or (3,), optional
        World pose of the URDF's root frame; default identity.

    Raises
    ------
    ImportError
        Pinocchio is not installed (the message names the extra ``dmpkit[urdf]``).
    DMPError
        The file cannot be parsed, the frame does not exist, the model has joints other than
        one-degree-of-freedom ones (continuous joints have two configuration coordinates in
        Pinocchio), or limits are missing or invalid.

    Examples
    --------
    >>> import pybullet_data, os                                   # doctest: +SKIP
    >>> path = os.path.join(pybullet_data.getDataPath(), "kuka_iiwa/model.urdf")  # doctest: +SKIP
    >>> robot = URDFRobot(path, "lbr_iiwa_link_7")                 # doctest: +SKIP
    """

    def __init__(
        self,
        urdf: str | os.PathLike[str],
        ee_frame: str | None = None,
        *,
        velocity_limits: Any = None,
        joint_limits: Any = None,
        base: Any = None,
    ) -> None:
        pin = _import_pinocchio()
        self._pin = pin
        text = os.fspath(urdf)
        try:
            if text.lstrip().startswith("<"):
                model = pin.buildModelFromXML(text)
                self.source = "<xml string>"
            else:
                if not os.path.isfile(text):
                    raise DMPError(f"urdf: no such file {show(text)}")
                model = pin.buildModelFromUrdf(text)
                self.source = text
        except DMPError:
            raise
        except Exception as exc:  # Pinocchio raises ValueError/RuntimeError on bad files
            raise DMPError(f"urdf: Pinocchio could not build a model ({exc})") from None
        if model.nq != model.nv:
            raise DMPError(
                f"urdf: the model has {model.nq} configuration coordinates but {model.nv} "
                "velocities (a continuous, floating or spherical joint); only revolute and "
                "prismatic joints are supported"
            )
        if model.nq < 1:
            raise DMPError("urdf: the model has no movable joint")
        n = int(model.nq)
        if ee_frame is None:
            fid = model.nframes - 1
        else:
            if not model.existFrame(ee_frame):
                names = ", ".join(repr(f.name) for f in model.frames)
                raise DMPError(f"ee_frame: no frame {show(ee_frame)} in the URDF; frames: {names}")
            fid = model.getFrameId(ee_frame)
        self._model = model
        self._data = model.createData()
        self._fid = int(fid)
        self.ee_frame = str(model.frames[fid].name)
        self.joint_names = [str(model.names[i]) for i in range(1, model.njoints)]
        self.name = str(model.name)
        if joint_limits is None:
            lim = np.stack(
                [np.asarray(model.lowerPositionLimit), np.asarray(model.upperPositionLimit)],
                axis=1,
            ).astype(np.float64)
        else:
            lim = np.array(as_array(joint_limits, "joint_limits"))
        if lim.shape != (n, 2) or np.any(np.isnan(lim)) or np.any(lim[:, 0] >= lim[:, 1]):
            raise DMPError(
                f"joint_limits: expected shape ({n}, 2) with lower < upper per joint (from the "
                "URDF or the argument)"
            )
        if velocity_limits is None:
            vel = np.asarray(model.velocityLimit, dtype=np.float64).copy()
            if np.any(~np.isfinite(vel)) or np.any(vel <= 0):
                raise DMPError(
                    "urdf: some joints have no positive velocity limit; pass velocity_limits="
                )
        else:
            vel = as_vector(velocity_limits, "velocity_limits", n)
            if np.any(vel <= 0):
                raise DMPError("velocity_limits: every joint speed limit must be > 0 (rad/s)")
        self._limits = lim
        self._vlimits = vel
        self._limits.setflags(write=False)
        self._vlimits.setflags(write=False)
        if base is None:
            self._base_r = np.eye(3)
            self._base_p = np.zeros(3)
            self._has_base = False
        else:
            t = _transform(base, "base")
            self._base_r = t[:3, :3].copy()
            self._base_p = t[:3, 3].copy()
            self._has_base = True
        finite = np.isfinite(lim).all(axis=1)
        self._home = np.where(finite, lim.mean(axis=1), 0.0)
        self._home.setflags(write=False)

    @property
    def n_joints(self) -> int:
        """Number of joints ``n`` (Pinocchio's ``model.nq``)."""
        return int(self._model.nq)

    @property
    def joint_limits(self) -> np.ndarray:
        """``[lower, upper]`` per joint, rad, shape (n, 2) (read-only)."""
        return self._limits

    @property
    def velocity_limits(self) -> np.ndarray:
        """Joint speed limits, rad/s, shape (n,) (read-only)."""
        return self._vlimits

    @property
    def home(self) -> np.ndarray:
        """Mid-range configuration, the default IK seed, shape (n,) (read-only)."""
        return self._home

    @property
    def model(self) -> Any:
        """The underlying ``pinocchio.Model``."""
        return self._model

    def _q(self, q: Any) -> np.ndarray:
        return as_vector(q, "q", self.n_joints)

    def _pose(self) -> tuple[np.ndarray, np.ndarray]:
        m = self._data.oMf[self._fid]
        r = np.asarray(m.rotation)
        p = np.asarray(m.translation)
        if self._has_base:
            return self._base_p + self._base_r @ p, self._base_r @ r
        return p.copy(), r

    def fk(self, q: Any) -> tuple[np.ndarray, np.ndarray]:
        """End-effector position (3,) and quaternion ``w, x, y, z`` (4,), world frame.

        Parameters
        ----------
        q : array_like, shape (n,)
            Joint positions in Pinocchio's joint order (the ``joint_names`` attribute): rad for
            revolute joints, m for prismatic ones.

        Returns
        -------
        p : ndarray, shape (3,)
            Position of the ``ee_frame`` origin, m, world frame (the ``base`` pose applied).
        Q : ndarray, shape (4,)
            Orientation of ``ee_frame``, unit quaternion ``w, x, y, z`` with ``w >= 0``.
        """
        self._pin.framesForwardKinematics(self._model, self._data, self._q(q))
        p, r = self._pose()
        return p, rotation_to_quat(r)

    def jacobian(self, q: Any) -> np.ndarray:
        """Geometric Jacobian (6, n), world frame, linear rows first.

        Parameters
        ----------
        q : array_like, shape (n,)
            Joint positions in Pinocchio's joint order (the ``joint_names`` attribute): rad for
            revolute joints, m for prismatic ones.

        Returns
        -------
        ndarray, shape (6, n)
            ``J`` with ``[v; ω] = J q̇``: the linear velocity of the ``ee_frame`` origin (rows
            0-2) and the angular velocity (rows 3-5), in world axes (Pinocchio's
            ``LOCAL_WORLD_ALIGNED`` Jacobian, rotated by ``base``).
        """
        return self.fk_jacobian(q)[2]

    def fk_jacobian(self, q: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(p, Q, J)`` from one kinematics pass.

        Parameters
        ----------
        q : array_like, shape (n,)
            Joint positions in Pinocchio's joint order (the ``joint_names`` attribute): rad for
            revolute joints, m for prismatic ones.

        Returns
        -------
        p : ndarray, shape (3,)
            End-effector position, m, world frame (as :meth:`fk`).
        Q : ndarray, shape (4,)
            End-effector orientation, unit quaternion ``w, x, y, z`` with ``w >= 0``.
        J : ndarray, shape (6, n)
            Geometric Jacobian, world frame, linear rows first (as :meth:`jacobian`).
        """
        pin = self._pin
        qq = self._q(q)
        pin.computeJointJacobians(self._model, self._data, qq)
        pin.updateFramePlacements(self._model, self._data)
        jac = np.array(
            pin.getFrameJacobian(self._model, self._data, self._fid, pin.LOCAL_WORLD_ALIGNED)
        )
        p, r = self._pose()
        if self._has_base:
            jac[:3] = self._base_r @ jac[:3]
            jac[3:] = self._base_r @ jac[3:]
        return p, rotation_to_quat(r), jac

    def __repr__(self) -> str:
        return (
            f"URDFRobot(name={self.name!r}, n_joints={self.n_joints}, ee_frame={self.ee_frame!r})"
        )
