"""Result types: trajectories with named fields (time along axis 0; a batch adds a leading axis)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Trajectory", "PositionTrajectory", "OrientationTrajectory", "CartesianTrajectory"]


class _Samples:
    """What every trajectory says about itself: its length, step and duration, and a short
    ``repr`` (the shapes, not the arrays)."""

    t: np.ndarray

    def __len__(self) -> int:
        """Number of samples ``K + 1``."""
        return int(self.t.shape[0])

    @property
    def dt(self) -> float:
        """The sample spacing (s); 0 for a single sample."""
        return float(self.t[1] - self.t[0]) if len(self) > 1 else 0.0

    @property
    def duration(self) -> float:
        """``t[-1]`` (s)."""
        return float(self.t[-1]) if len(self) else 0.0

    def __repr__(self) -> str:
        arrays = ", ".join(
            f"{name}={tuple(getattr(self, name).shape)}"
            for name in self.__dataclass_fields__  # type: ignore[attr-defined]
            if name != "t"
        )
        batch = ""
        first = getattr(self, "pos", None)
        if first is None:
            first = self.quat
        if first.ndim == 3:
            batch = f"{first.shape[0]} items, "
        return (
            f"{type(self).__name__}({batch}{len(self)} samples, dt={self.dt:g} s, "
            f"duration={self.duration:g} s; {arrays})"
        )


@dataclass(frozen=True, repr=False)
class Trajectory(_Samples):
    """A rollout of a DMP of dimension D, samples ``k = 0..K`` at ``t_k = k dt``.

    Parameters
    ----------
    t : ndarray, shape (K+1,)
        Time stamps in seconds, starting at 0.
    pos : ndarray, shape (K+1, D) or (B, K+1, D)
        Positions ``y_k`` (the DMP's values: joint angles for a joint-space DMP).
    vel : ndarray, same shape as ``pos``
        Velocities ``z_k / tau``.
    acc : ndarray, same shape as ``pos``
        Accelerations ``tau z_dot / tau**2`` at each sample.
    phase : ndarray, shape (K+1,)
        Canonical phase ``x_k``.
    """

    t: np.ndarray
    pos: np.ndarray
    vel: np.ndarray
    acc: np.ndarray
    phase: np.ndarray


@dataclass(frozen=True, repr=False)
class PositionTrajectory(Trajectory):
    """A position rollout: a :class:`Trajectory` with ``D = 3``, in metres.

    Parameters
    ----------
    t : ndarray, shape (K+1,)
        Time stamps in seconds, starting at 0.
    pos : ndarray, shape (K+1, 3) or (B, K+1, 3)
        Positions ``y_k`` (m).
    vel : ndarray, same shape as ``pos``
        Velocities ``z_k / tau`` (m/s).
    acc : ndarray, same shape as ``pos``
        Accelerations (m/s^2).
    phase : ndarray, shape (K+1,)
        Canonical phase ``x_k``.
    """


@dataclass(frozen=True, repr=False)
class OrientationTrajectory(_Samples):
    """An orientation rollout (math.md §7).

    Parameters
    ----------
    t : ndarray, shape (K+1,)
        Time stamps in seconds, starting at 0.
    quat : ndarray, shape (K+1, 4) or (B, K+1, 4)
        Unit quaternions, ``w, x, y, z``; ``quat[0]`` equals the start in the caller's sign and
        the sequence is sign-continuous.
    omega : ndarray, shape (K+1, 3) or (B, K+1, 3)
        World-frame angular velocity, rad/s.
    omega_dot : ndarray, same shape as ``omega``
        World-frame angular acceleration, rad/s^2.
    phase : ndarray, shape (K+1,)
        Canonical phase ``x_k``.
    error : ndarray, same shape as ``omega``
        The integrated orientation error ``e_Q = 2 log(Q_g' * conj(Q))`` (rotation vector, rad).
    """

    t: np.ndarray
    quat: np.ndarray
    omega: np.ndarray
    omega_dot: np.ndarray
    phase: np.ndarray
    error: np.ndarray


@dataclass(frozen=True, repr=False)
class CartesianTrajectory(_Samples):
    """Position and orientation on one time grid and one phase.

    Parameters
    ----------
    t : ndarray, shape (K+1,)
        Time stamps in seconds, starting at 0.
    pos : ndarray, shape (K+1, 3)
        Positions (m).
    vel : ndarray, shape (K+1, 3)
        Velocities (m/s).
    acc : ndarray, shape (K+1, 3)
        Accelerations (m/s^2).
    quat : ndarray, shape (K+1, 4)
        Unit quaternions ``w, x, y, z``, sign-continuous, ``quat[0]`` the start.
    omega : ndarray, shape (K+1, 3)
        World-frame angular velocity (rad/s).
    omega_dot : ndarray, shape (K+1, 3)
        World-frame angular acceleration (rad/s^2).
    phase : ndarray, shape (K+1,)
        The one canonical phase ``x_k`` of both parts.
    error : ndarray, shape (K+1, 3)
        The integrated orientation error ``e_Q`` (rotation vector, rad).
    """

    t: np.ndarray
    pos: np.ndarray
    vel: np.ndarray
    acc: np.ndarray
    quat: np.ndarray
    omega: np.ndarray
    omega_dot: np.ndarray
    phase: np.ndarray
    error: np.ndarray

    def as_pqs(self) -> np.ndarray:
        """The poses in movement_primitives' and pytransform3d's layout.

        Returns
        -------
        ndarray, shape (K+1, 7) or (B, K+1, 7)
            ``x, y, z, qw, qx, qy, qz`` per sample (a new array).
        """
        return np.concatenate([self.pos, self.quat], axis=-1)
