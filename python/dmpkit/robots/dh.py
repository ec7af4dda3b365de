"""Serial arms described by standard Denavit-Hartenberg parameters.

Forward kinematics and the geometric Jacobian are computed in closed form from the joint frames
(no finite differences): with ``z_{i-1}``, ``o_{i-1}`` the axis and origin of joint ``i`` in the
world frame and ``p`` the end-effector position, column ``i`` of the Jacobian is
``[z_{i-1} x (p - o_{i-1}); z_{i-1}]`` (revolute joints; Siciliano et al., *Robotics: Modelling,
Planning and Control*, 2009, eq. 3.30). Linear rows first, world frame, as ``dmpkit.clik`` expects.
Quaternions are scalar first, ``w, x, y, z``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .._errors import DMPError
from .._validate import as_array, as_vector
from ..quaternion import rotation_to_quat

__all__ = ["DHRobot"]


def _transform(t: Any, name: str) -> np.ndarray:
    if t is None:
        return np.eye(4)
    a = as_array(t, name)
    if a.shape == (3,):
        out = np.eye(4)
        out[:3, 3] = as_vector(a, name)
        return out
    if a.shape != (4, 4) or not np.all(np.isfinite(a)):
        raise DMPError(
            f"{name}: expected a finite homogeneous transform of shape (4, 4) or a translation "
            f"of shape (3,), got shape {a.shape}"
        )
    r = a[:3, :3]
    if (
        np.max(np.abs(r.T @ r - np.eye(3))) > 1e-9
        or abs(np.linalg.det(r) - 1.0) > 1e-9
        or np.any(a[3] != (0.0, 0.0, 0.0, 1.0))
    ):
        raise DMPError(
            f"{name}: the (4, 4) transform must have a proper rotation block (R^T R = I, det 1, "
            "to 1e-9) and last row [0, 0, 0, 1]"
        )
    return a.copy()


class DHRobot:
    """A serial arm of revolute joints described by standard (distal) Denavit-Hartenberg
    parameters; implements the robot protocol of :mod:`dmpkit.robots`.

    Link ``i`` is ``A_i = Rot_z(q_i + offset_i) Trans_z(d_i) Trans_x(a_i) Rot_x(alpha_i)``; the
    end-effector pose is ``base · A_1 ⋯ A_n · tool``.

    Parameters
    ----------
    d, a, alpha : array_like, shape (n,)
        DH link offsets (m), link lengths (m) and twists (rad).
    joint_limits : array_like, shape (n, 2)
        ``[lower, upper]`` per joint, rad.
    velocity_limits : array_like, shape (n,)
        Maximum joint speeds, rad/s (> 0).
    offset : array_like, shape (n,), optional
        Joint angle offsets (rad), default 0.
    base : array_like, shape (4, 4) or (3,), optional
        World pose of the robot's base frame (a translation alone is accepted); default identity.
    tool : array_like, shape (4, 4) or (3,), optional
        Tool (TCP) pose in the last DH frame; default identity (the flange).
    home : array_like, shape (n,), optional
        A well-conditioned configuration used as the default seed of inverse kinematics
        (rad); default the middle of each finite joint range (0 for an unbounded joint).
    name : str, default "DH robot"
        Display name, kept as the ``name`` attribute and shown by ``repr``.
    """

    def __init__(
        self,
        d: Any,
        a: Any,
        alpha: Any,
        joint_limits: Any,
        velocity_limits: Any,
        *,
        offset: Any = None,
        base: Any = None,
        tool: Any = None,
        home: Any = None,
        name: str = "DH robot",
    ) -> None:
        d_ = as_array(d, "d")
        if d_.ndim != 1 or d_.shape[0] < 1:
            raise DMPError(f"d: expected shape (n,) with n >= 1, got {d_.shape}")
        n = d_.shape[0]
        self._n = n
        self._d = as_vector(d_, "d", n)
        self._a = as_vector(a, "a", n)
        self._alpha = as_vector(alpha, "alpha", n)
        self._offset = np.zeros(n) if offset is None else as_vector(offset, "offset", n)
        lim = as_array(joint_limits, "joint_limits")
        if lim.shape != (n, 2) or np.any(np.isnan(lim)) or np.any(lim[:, 0] >= lim[:, 1]):
            raise DMPError(
                f"joint_limits: expected shape ({n}, 2) with lower < upper per joint, "
                f"got shape {lim.shape}"
            )
        vel = as_vector(velocity_limits, "velocity_limits", n)
        if np.any(vel <= 0):
            raise DMPError("velocity_limits: every joint speed limit must be > 0 (rad/s)")
        self._limits = lim.copy()
        self._vlimits = vel.copy()
        self._limits.setflags(write=False)
        self._vlimits.setflags(write=False)
        self._base = _transform(base, "base")
        self._tool = _transform(tool, "tool")
        self._ca = np.cos(self._alpha)
        self._sa = np.sin(self._alpha)
        if home is None:
            mid = np.where(np.isfinite(lim).all(axis=1), lim.mean(axis=1), 0.0)
            self._home = mid
        else:
            self._home = as_vector(home, "home", n)
        self._home.setflags(write=False)
        self.name = str(name)

    # -- protocol -------------------------------------------------------------------------------
    @property
    def n_joints(self) -> int:
        """Number of joints ``n``."""
        return self._n

    @property
    def joint_limits(self) -> np.ndarray:
        """Joint position limits ``[lower, upper]``, rad, shape (n, 2) (read-only)."""
        return self._limits

    @property
    def velocity_limits(self) -> np.ndarray:
        """Joint speed limits, rad/s, shape (n,) (read-only)."""
        return self._vlimits

    @property
    def home(self) -> np.ndarray:
        """Default seed configuration for inverse kinematics, shape (n,) (read-only)."""
        return self._home

    @property
    def base(self) -> np.ndarray:
        """World pose of the base frame, (4, 4)."""
        return self._base.copy()

    @property
    def tool(self) -> np.ndarray:
        """Tool pose in the last DH frame, (4, 4)."""
        return self._tool.copy()

    def _dh_table(self) -> np.ndarray:
        """``(n, 4)``: ``d, a, alpha, offset`` of each joint (the compiled CLIK loop's input)."""
        return np.ascontiguousarray(np.stack([self._d, self._a, self._alpha, self._offset], 1))

    def _q(self, q: Any) -> np.ndarray:
        return as_vector(q, "q", self._n)

    def _frames(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Joint axes ``z`` (n, 3) and origins ``o`` (n, 3) of joints 1..n, end-effector position
        (3,) and rotation (3, 3), all in the world frame. ``q`` must be a checked (n,) array."""
        n = self._n
        th = q + self._offset
        c = np.cos(th)
        s = np.sin(th)
        ca, sa = self._ca, self._sa
        # All link transforms at once (vectorised), then the chain product.
        a_links = np.empty((n, 4, 4))
        a_links[:, 0, 0] = c
        a_links[:, 0, 1] = -s * ca
        a_links[:, 0, 2] = s * sa
        a_links[:, 0, 3] = self._a * c
        a_links[:, 1, 0] = s
        a_links[:, 1, 1] = c * ca
        a_links[:, 1, 2] = -c * sa
        a_links[:, 1, 3] = self._a * s
        a_links[:, 2, 0] = 0.0
        a_links[:, 2, 1] = sa
        a_links[:, 2, 2] = ca
        a_links[:, 2, 3] = self._d
        a_links[:, 3, :] = (0.0, 0.0, 0.0, 1.0)
        z = np.empty((n, 3))
        o = np.empty((n, 3))
        t = self._base
        for i in range(n):
            z[i] = t[:3, 2]
            o[i] = t[:3, 3]
            t = t @ a_links[i]
        t = t @ self._tool
        return z, o, t[:3, 3].copy(), t[:3, :3].copy()

    def fk_matrix(self, q: Any) -> np.ndarray:
        """End-effector pose as a homogeneous transform, shape (4, 4), world frame.

        Parameters
        ----------
        q : array_like, shape (n,)
            Joint angles, rad.

        Returns
        -------
        ndarray, shape (4, 4)
            ``T = base · A_1 ⋯ A_n · tool``: rotation block ``T[:3, :3]`` (the end-effector axes
            in world coordinates), position ``T[:3, 3]`` (m), last row ``[0, 0, 0, 1]``.
        """
        _, _, p, r = self._frames(self._q(q))
        out = np.eye(4)
        out[:3, :3] = r
        out[:3, 3] = p
        return out

    def fk(self, q: Any) -> tuple[np.ndarray, np.ndarray]:
        """Forward kinematics.

        Parameters
        ----------
        q : array_like, shape (n,)
            Joint angles, rad.

        Returns
        -------
        p : ndarray, shape (3,)
            End-effector position, m, world frame.
        Q : ndarray, shape (4,)
            End-effector orientation, unit quaternion ``w, x, y, z`` with ``w >= 0``.
        """
        _, _, p, r = self._frames(self._q(q))
        return p, rotation_to_quat(r)

    def jacobian(self, q: Any) -> np.ndarray:
        """Geometric Jacobian, shape (6, n): rows ``v_x, v_y, v_z, w_x, w_y, w_z`` of the
        end-effector's linear and angular velocity in the world frame, per unit joint speed.

        Parameters
        ----------
        q : array_like, shape (n,)
            Joint angles, rad.

        Returns
        -------
        ndarray, shape (6, n)
            ``J`` with ``[v; ω] = J q̇`` (m/s and rad/s per rad/s); column ``i`` is
            ``[z_{i-1} x (p - o_{i-1}); z_{i-1}]`` (see the module doc).
        """
        return self.fk_jacobian(q)[2]

    def fk_jacobian(self, q: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`fk` and :meth:`jacobian` from one pass over the chain: ``(p, Q, J)``.

        Parameters
        ----------
        q : array_like, shape (n,)
            Joint angles, rad.

        Returns
        -------
        p : ndarray, shape (3,)
            End-effector position, m, world frame.
        Q : ndarray, shape (4,)
            End-effector orientation, unit quaternion ``w, x, y, z`` with ``w >= 0``.
        J : ndarray, shape (6, n)
            Geometric Jacobian, world frame, linear rows first (as :meth:`jacobian`).
        """
        z, o, p, r = self._frames(self._q(q))
        r_ = p - o  # (n, 3) joint origin to end effector
        zt, rt = z.T, r_.T
        jac = np.empty((6, self._n))
        # z x r column by column (written out: numpy.cross costs more than the whole chain)
        jac[0] = zt[1] * rt[2] - zt[2] * rt[1]
        jac[1] = zt[2] * rt[0] - zt[0] * rt[2]
        jac[2] = zt[0] * rt[1] - zt[1] * rt[0]
        jac[3:] = zt
        return p, rotation_to_quat(r), jac

    def joint_positions(self, q: Any) -> np.ndarray:
        """World positions of the joint origins ``o_0 .. o_{n-1}`` and the end effector,
        shape (n + 1, 3) (e.g. to draw the arm or check its links against obstacles).

        Parameters
        ----------
        q : array_like, shape (n,)
            Joint angles, rad.

        Returns
        -------
        ndarray, shape (n + 1, 3)
            Row ``i < n``: origin ``o_i`` of the frame joint ``i + 1`` turns about (row 0 is the
            base frame's origin); row ``n``: the end-effector (tool) position. World frame, m.
        """
        _, o, p, _ = self._frames(self._q(q))
        return np.vstack([o, p])

    def __repr__(self) -> str:
        return f"{type(self).__name__}(name={self.name!r}, n_joints={self._n})"
