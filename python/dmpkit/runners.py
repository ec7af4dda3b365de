"""The runners ``start(...)`` returns, as typed protocols: the compiled runners
(``dmpkit._core``) and the NumPy reference's have these methods and properties.

Arrays are float64; quaternions ``w, x, y, z``; the buffers of ``step_into`` are laid out as
:mod:`dmpkit.layout` names them. The closed-loop keywords are docs/math.md §11.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "CartesianRunner",
    "OrientationPart",
    "OrientationRunner",
    "PointRunner",
    "PositionPart",
]

_F = NDArray[np.float64]


class PointRunner(Protocol):
    """A running point DMP (:meth:`dmpkit.DMP.start`, :meth:`dmpkit.PositionDMP.start`)."""

    def step(
        self,
        dt: float,
        y: ArrayLike | None = None,
        yd: ArrayLike | None = None,
        actual: ArrayLike | None = None,
        coupling: ArrayLike | None = None,
    ) -> None:
        """Advance by ``dt`` seconds, optionally in a closed loop (docs/math.md §11).

        Parameters
        ----------
        dt : float
            The step (s), > 0.
        y, yd : array_like, shape (D,), optional
            The measured position and velocity the step starts from (default: the runner's own).
        actual : array_like, shape (D,), optional
            The robot's actual position; drives phase stopping.
        coupling : array_like, shape (D,), optional
            A term added to ``τż`` over this step.
        """

    def step_into(
        self,
        dt: float,
        out: _F,
        y: ArrayLike | None = None,
        yd: ArrayLike | None = None,
        actual: ArrayLike | None = None,
        coupling: ArrayLike | None = None,
    ) -> None:
        """:meth:`step`, then write ``pos, vel, acc, phase`` into ``out``.

        Parameters
        ----------
        dt : float
            The step (s), > 0.
        out : ndarray of float64, shape (3D + 1,)
            The buffer written, laid out as :mod:`dmpkit.layout` says.
        y, yd : array_like, shape (D,), optional
            The measured position and velocity the step starts from (default: the runner's own).
        actual : array_like, shape (D,), optional
            The robot's actual position; drives phase stopping.
        coupling : array_like, shape (D,), optional
            A term added to ``τż`` over this step.
        """

    def set_goal(self, goal: ArrayLike) -> None:
        """Change the goal; with a goal filter, the commanded goal.

        Parameters
        ----------
        goal : array_like, shape (D,)
            The new goal.
        """

    @property
    def pos(self) -> _F:
        """Position ``y``, shape (D,)."""

    @property
    def vel(self) -> _F:
        """Velocity ``z/τ``, shape (D,)."""

    @property
    def acc(self) -> _F:
        """Acceleration, shape (D,)."""

    @property
    def phase(self) -> float:
        """Phase ``x``."""

    @property
    def t(self) -> float:
        """Time since the start (s)."""

    @property
    def goal(self) -> _F:
        """The commanded goal, shape (D,)."""

    @property
    def current_goal(self) -> _F:
        """The goal in use (the filtered one with a goal filter), shape (D,)."""

    @property
    def tau(self) -> float:
        """Temporal scaling ``τ``."""

    @property
    def n_dims(self) -> int:
        """The dimension D."""


class OrientationRunner(Protocol):
    """A running orientation DMP (:meth:`dmpkit.OrientationDMP.start`)."""

    def step(
        self,
        dt: float,
        q: ArrayLike | None = None,
        omega: ArrayLike | None = None,
        actual_q: ArrayLike | None = None,
        coupling: ArrayLike | None = None,
    ) -> None:
        """Advance by ``dt`` seconds, optionally in a closed loop (docs/math.md §11).

        Parameters
        ----------
        dt : float
            The step (s), > 0.
        q : array_like, shape (4,), optional
            The measured orientation ``w, x, y, z`` the step starts from.
        omega : array_like, shape (3,), optional
            The measured angular velocity (world frame, rad/s).
        actual_q : array_like, shape (4,), optional
            The robot's actual orientation; its angle to the DMP's drives phase stopping.
        coupling : array_like, shape (3,), optional
            A term added to the orientation error system's ``τż`` over this step.
        """

    def step_into(
        self,
        dt: float,
        out: _F,
        q: ArrayLike | None = None,
        omega: ArrayLike | None = None,
        actual_q: ArrayLike | None = None,
        coupling: ArrayLike | None = None,
    ) -> None:
        """:meth:`step`, then write ``quat, omega, omega_dot, phase`` into ``out``.

        Parameters
        ----------
        dt : float
            The step (s), > 0.
        out : ndarray of float64, shape (11,)
            The buffer written, laid out as :mod:`dmpkit.layout` says.
        q : array_like, shape (4,), optional
            The measured orientation ``w, x, y, z`` the step starts from.
        omega : array_like, shape (3,), optional
            The measured angular velocity (world frame, rad/s).
        actual_q : array_like, shape (4,), optional
            The robot's actual orientation; its angle to the DMP's drives phase stopping.
        coupling : array_like, shape (3,), optional
            A term added to the orientation error system's ``τż`` over this step.
        """

    def set_goal(self, q_goal: ArrayLike) -> None:
        """Change the goal orientation keeping ``Q`` and ``ω`` continuous.

        Parameters
        ----------
        q_goal : array_like, shape (4,)
            The new goal, ``w, x, y, z``.
        """

    @property
    def quat(self) -> _F:
        """Orientation, shape (4,)."""

    @property
    def omega(self) -> _F:
        """Angular velocity (world frame), shape (3,)."""

    @property
    def omega_dot(self) -> _F:
        """Angular acceleration, shape (3,)."""

    @property
    def error(self) -> _F:
        """Orientation error ``e_Q``, shape (3,)."""

    @property
    def phase(self) -> float:
        """Phase ``x``."""

    @property
    def t(self) -> float:
        """Time since the start (s)."""

    @property
    def goal(self) -> _F:
        """The commanded goal orientation, shape (4,)."""

    @property
    def current_goal(self) -> _F:
        """The goal orientation in use, shape (4,)."""

    @property
    def tau(self) -> float:
        """Temporal scaling ``τ``."""


class PositionPart(Protocol):
    """The position part of a :class:`CartesianRunner`: a live, read-only view of its state
    (``step``, ``step_into`` and ``set_goal`` raise: both parts share one phase)."""

    @property
    def pos(self) -> _F:
        """Position, shape (3,)."""

    @property
    def vel(self) -> _F:
        """Velocity, shape (3,)."""

    @property
    def acc(self) -> _F:
        """Acceleration, shape (3,)."""

    @property
    def goal(self) -> _F:
        """The commanded position goal, shape (3,)."""

    @property
    def phase(self) -> float:
        """Phase ``x``."""

    @property
    def t(self) -> float:
        """Time since the start (s)."""

    @property
    def tau(self) -> float:
        """Temporal scaling ``τ``."""


class OrientationPart(Protocol):
    """The orientation part of a :class:`CartesianRunner`: a live, read-only view of its state."""

    @property
    def quat(self) -> _F:
        """Orientation, shape (4,)."""

    @property
    def omega(self) -> _F:
        """Angular velocity, shape (3,)."""

    @property
    def omega_dot(self) -> _F:
        """Angular acceleration, shape (3,)."""

    @property
    def error(self) -> _F:
        """Orientation error ``e_Q``, shape (3,)."""

    @property
    def goal(self) -> _F:
        """The commanded orientation goal, shape (4,)."""

    @property
    def phase(self) -> float:
        """Phase ``x``."""

    @property
    def t(self) -> float:
        """Time since the start (s)."""

    @property
    def tau(self) -> float:
        """Temporal scaling ``τ``."""


class CartesianRunner(Protocol):
    """A running Cartesian DMP (:meth:`dmpkit.CartesianDMP.start`): both parts on one phase."""

    def step(
        self,
        dt: float,
        y: ArrayLike | None = None,
        yd: ArrayLike | None = None,
        q: ArrayLike | None = None,
        omega: ArrayLike | None = None,
        actual: ArrayLike | None = None,
        actual_q: ArrayLike | None = None,
        coupling: ArrayLike | None = None,
    ) -> None:
        """Advance both parts by ``dt`` seconds, optionally in a closed loop.

        Parameters
        ----------
        dt : float
            The step (s), > 0.
        y, yd : array_like, shape (3,), optional
            The measured position and velocity the step starts from.
        q : array_like, shape (4,), optional
            The measured orientation ``w, x, y, z``.
        omega : array_like, shape (3,), optional
            The measured angular velocity (world frame, rad/s).
        actual : array_like, shape (3,), optional
            The robot's actual position (phase stopping).
        actual_q : array_like, shape (4,), optional
            The robot's actual orientation (phase stopping).
        coupling : array_like, shape (6,), optional
            Terms added over this step: the position's ``τż``, then the orientation error system's.
        """

    def step_into(
        self,
        dt: float,
        out: _F,
        y: ArrayLike | None = None,
        yd: ArrayLike | None = None,
        q: ArrayLike | None = None,
        omega: ArrayLike | None = None,
        actual: ArrayLike | None = None,
        actual_q: ArrayLike | None = None,
        coupling: ArrayLike | None = None,
    ) -> None:
        """:meth:`step`, then write ``pos, vel, acc, quat, omega, omega_dot, phase``.

        Parameters
        ----------
        dt : float
            The step (s), > 0.
        out : ndarray of float64, shape (20,)
            The buffer written, laid out as :mod:`dmpkit.layout` says.
        y, yd : array_like, shape (3,), optional
            The measured position and velocity the step starts from.
        q : array_like, shape (4,), optional
            The measured orientation ``w, x, y, z``.
        omega : array_like, shape (3,), optional
            The measured angular velocity (world frame, rad/s).
        actual : array_like, shape (3,), optional
            The robot's actual position (phase stopping).
        actual_q : array_like, shape (4,), optional
            The robot's actual orientation (phase stopping).
        coupling : array_like, shape (6,), optional
            Terms added over this step: the position's ``τż``, then the orientation error system's.
        """

    def set_goal(self, goal: ArrayLike, q_goal: ArrayLike) -> None:
        """Change both goals (each as its part's ``set_goal``).

        Parameters
        ----------
        goal : array_like, shape (3,)
            The new position goal.
        q_goal : array_like, shape (4,)
            The new orientation goal, ``w, x, y, z``.
        """

    @property
    def pos(self) -> _F:
        """Position, shape (3,)."""

    @property
    def vel(self) -> _F:
        """Velocity, shape (3,)."""

    @property
    def acc(self) -> _F:
        """Acceleration, shape (3,)."""

    @property
    def quat(self) -> _F:
        """Orientation, shape (4,)."""

    @property
    def omega(self) -> _F:
        """Angular velocity, shape (3,)."""

    @property
    def omega_dot(self) -> _F:
        """Angular acceleration, shape (3,)."""

    @property
    def error(self) -> _F:
        """Orientation error ``e_Q``, shape (3,)."""

    @property
    def phase(self) -> float:
        """Phase ``x`` (shared by both parts)."""

    @property
    def t(self) -> float:
        """Time since the start (s)."""

    @property
    def goal(self) -> _F:
        """The commanded position goal, shape (3,)."""

    @property
    def q_goal(self) -> _F:
        """The commanded orientation goal, shape (4,)."""

    @property
    def current_goal(self) -> _F:
        """The position goal in use, shape (3,)."""

    @property
    def current_q_goal(self) -> _F:
        """The orientation goal in use, shape (4,)."""

    @property
    def tau(self) -> float:
        """Temporal scaling ``τ``."""

    @property
    def position(self) -> PositionPart:
        """The position part, a live read-only view."""

    @property
    def orientation(self) -> OrientationPart:
        """The orientation part, a live read-only view."""
