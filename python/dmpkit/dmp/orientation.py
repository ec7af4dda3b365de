"""Unit-quaternion orientation DMPs (docs/math.md §4, 6, 7); quaternions are ``w, x, y, z``."""

from __future__ import annotations

from typing import TypeVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import _validate as v
from ..options import Branch, ExecOptions, InitialVelocity, Integrator
from ..rotation import RotationLike
from ..runners import OrientationRunner
from ..trajectory import OrientationTrajectory
from ._base import ModelBase, documented

__all__ = ["OrientationDMP"]

_F = NDArray[np.float64]
_Self = TypeVar("_Self", bound="OrientationDMP")


@documented
class OrientationDMP(ModelBase, kind="orientation"):
    """A unit-quaternion orientation DMP (math.md §4, 6, 7); quaternions are ``w, x, y, z``.

    The demonstration may contain sign flips (they are removed); it may turn more than half a
    turn (the long way is kept by ``branch="demo"``).

    Parameters
    ----------
    {parameters}
    """

    _engine_name = "OrientationEngine"

    def fit(self: _Self, t: ArrayLike, q: ArrayLike, tau: float | None = None) -> _Self:
        """Learn the demonstration (math.md §6).

        Parameters
        ----------
        t : array_like, shape (T,)
            Strictly increasing time stamps (s), T >= 3, no step shorter than
            ``MIN_STEP_REL`` (1e-3) times the median step. ``numpy.datetime64`` /
            ``timedelta64`` stamps are converted to seconds from the first one.
        q : array_like, shape (T, 4)
            Quaternions ``w, x, y, z`` (normalised here; sign flips allowed).
        tau : float, optional
            ``tau_d``; default the duration.

        Returns
        -------
        OrientationDMP
            ``self``, fitted.

        Raises
        ------
        DMPError
            Bad input, or a demonstration the formulation cannot encode.

        Warns
        -----
        DMPWarning
            ``train="ls"`` without ridge on an ill-conditioned least-squares system (condition
            number above 1e8: samples bunched in time or with gaps): the weights are not
            determined by the demonstration; pass ``ridge=1e-6`` (or larger), fewer kernels, or
            samples spread over the motion. ``original`` with a nearly zero coordinate of the
            start-goal difference (its forcing term amplified more than 100x).

        Notes
        -----
        The model is replaced only by a successful fit: if the demonstration is refused, or a
        :class:`DMPWarning` is turned into an exception (``warnings.simplefilter("error")``),
        the model keeps its previous state, fitted or not.

        With the Rust backend the arrays are read in place, without a copy (when they already
        are float64 and C-contiguous), while the GIL is released: they must not be modified by
        another thread during the call.
        """
        tt = v.as_times(t)
        qq = v.as_quats(q, "q", tt.shape[0])
        tau_d = v.optional_positive(tau, "tau")
        return self._install_fit(lambda e: e.fit(tt, qq, tau_d))

    @property
    def demo_start(self) -> _F:
        """The demonstration's first quaternion (normalised), shape (4,), ``w, x, y, z``."""
        return np.asarray(self._engine.demo_start)

    @property
    def demo_goal(self) -> _F:
        """The demonstration's last quaternion (sign-continuous with the first), shape (4,)."""
        return np.asarray(self._engine.demo_goal)

    @property
    def demo_initial_error(self) -> _F:
        """``e_Q,0,d``, the demo's initial orientation error (rotation vector), shape (3,)."""
        return np.asarray(self._engine.demo_initial_error)

    def rollout(
        self,
        q_start: ArrayLike,
        q_goal: ArrayLike,
        dt: float = 0.002,
        *,
        tau: float | None = None,
        rotation: RotationLike = "free",
        integrator: Integrator = "euler",
        duration: float | None = None,
        initial_velocity: InitialVelocity = "zero",
        branch: Branch = "demo",
    ) -> OrientationTrajectory:
        """Execute from ``q_start`` to ``q_goal`` (math.md §7).

        Parameters
        ----------
        q_start, q_goal : array_like, shape (4,)
            Quaternions ``w, x, y, z`` (normalised here).
        dt : float, default 0.002
            Integration step and sample spacing in seconds.
        tau : float, optional
            Temporal scaling; default the demo's ``tau_d`` (the demo's speed).
        rotation : "free" or Workbench or Planar or ndarray (3, 3), default "free"
            How ``global`` chooses ``R_g`` (math.md §5); ignored by ``original`` and ``bio``.
        integrator : {"euler", "rk4"}, default "euler"
            Forward Euler or classic RK4 with the phase exact at the stage times (math.md §7).
        duration : float, optional
            Length of the rollout in seconds; default ``T_d tau / tau_d``. The rollout has
            ``K + 1`` samples, ``K = floor(duration / dt + 0.5)``.
        initial_velocity : {"zero", "demo"}, default "zero"
            ``z0 = 0``, or the demo's initial velocity mapped by the formulation (math.md §7).
        branch : {"demo", "short", "long"}, default "demo"
            Turn the short way, the long way, or as the demonstration did (math.md §7).

        Returns
        -------
        OrientationTrajectory
            ``t``, ``quat`` (K+1, 4), ``omega``, ``omega_dot``, ``error`` (K+1, 3), ``phase``.
        """
        opts = ExecOptions(
            dt=dt,
            tau=tau,
            duration=duration,
            rotation=rotation,
            integrator=integrator,
            initial_velocity=initial_velocity,
            branch=branch,
            dims=3,
        )
        self._warn_long(opts)
        out = self._engine.rollout(v.as_quat(q_start, "q_start"), v.as_quat(q_goal, "q_goal"), opts)
        self._note_estimated_normal(opts, None)
        return OrientationTrajectory(*out)

    def rollout_batch(
        self,
        q_starts: ArrayLike,
        q_goals: ArrayLike,
        dt: float = 0.002,
        *,
        tau: float | None = None,
        rotation: RotationLike = "free",
        integrator: Integrator = "euler",
        duration: float | None = None,
        initial_velocity: InitialVelocity = "zero",
        branch: Branch = "demo",
        weights: ArrayLike | None = None,
    ) -> OrientationTrajectory:
        """Many executions at once (all cores, GIL released in the Rust backend).

        Parameters
        ----------
        q_starts, q_goals : array_like, shape (B, 4) or (4,)
            ``w, x, y, z``; a single quaternion (4,) is shared by every item.
        dt : float, default 0.002
            Integration step and sample spacing in seconds, shared by every item.
        tau : float, optional
            Temporal scaling; default the demo's ``tau_d`` (the demo's speed).
        rotation : "free" or Workbench or Planar or ndarray (3, 3), default "free"
            How ``global`` chooses ``R_g`` (math.md §5); ignored by ``original`` and ``bio``.
        integrator : {"euler", "rk4"}, default "euler"
            Forward Euler or classic RK4 with the phase exact at the stage times (math.md §7).
        duration : float, optional
            Length of the rollout in seconds; default ``T_d tau / tau_d``. The rollout has
            ``K + 1`` samples, ``K = floor(duration / dt + 0.5)``.
        initial_velocity : {"zero", "demo"}, default "zero"
            ``z0 = 0``, or the demo's initial velocity mapped by the formulation (math.md §7).
        branch : {"demo", "short", "long"}, default "demo"
            Turn the short way, the long way, or as the demonstration did (math.md §7).
        weights : array_like, shape (B, N, 3), optional
            One set of kernel weights per item, as in :meth:`DMP.rollout_batch`.

        Returns
        -------
        OrientationTrajectory
            Arrays with a leading batch axis B; ``t`` and ``phase`` shared.
        """
        opts = ExecOptions(
            dt=dt,
            tau=tau,
            duration=duration,
            rotation=rotation,
            integrator=integrator,
            initial_velocity=initial_velocity,
            branch=branch,
            dims=3,
        )
        self._warn_long(opts)
        w = None
        if weights is not None:
            w = v.as_weights(weights, "weights", (-1, self.n_kernels, 3))
        a, b = v.batch_items(
            q_starts,
            q_goals,
            ("q_starts", "q_goals"),
            v.as_quat,
            v.as_quats,
            None if w is None else w.shape[0],
        )
        out = self._engine.rollout_batch(a, b, opts, w)
        self._note_estimated_normal(opts, None)
        return OrientationTrajectory(*out)

    def with_weights(self: _Self, weights: ArrayLike) -> _Self:
        """A copy of this model with other kernel weights (see :meth:`DMP.with_weights`).

        Parameters
        ----------
        weights : array_like, shape (N, 3)
            As :attr:`weights` (one row per kernel).

        Returns
        -------
        OrientationDMP
            A model of this class; this one is unchanged.
        """
        self._require_fit()
        w = v.as_weights(weights, "weights", (self.n_kernels, 3))
        return self._with_engine(self._engine.with_weights(w))

    def start(
        self,
        q_start: ArrayLike,
        q_goal: ArrayLike,
        *,
        tau: float | None = None,
        rotation: RotationLike = "free",
        integrator: Integrator = "euler",
        initial_velocity: InitialVelocity = "zero",
        branch: Branch = "demo",
        phase_stop: float = 0.0,
        goal_filter: float | None = None,
    ) -> OrientationRunner:
        """A runner for a control loop: ``step(dt)``, ``quat``, ``omega``, ``omega_dot``,
        ``error``, ``phase``, ``t``, ``step_into(dt, out)`` with a (11,) buffer
        (``quat, omega, omega_dot, phase``) and ``set_goal(q_goal)`` keeping Q and omega
        continuous (math.md §7).

        Closed loop (docs/math.md §11): ``step(dt, q=None, omega=None, actual_q=None,
        coupling=None)`` (and ``step_into(dt, out, ...)``): the measured orientation ``q``
        (4,) ``w, x, y, z`` and angular velocity ``omega`` (3,) the step starts from; the
        robot's ``actual_q`` (4,), whose angle to the DMP's orientation drives phase stopping;
        a ``coupling`` (3,) added to the error system's ``τż`` (``e_Q = 2 log(Q_g' ⊗ Q̄)``).
        The filtered goal turns toward the commanded one along the geodesic
        (``run.current_goal``).

        Parameters
        ----------
        q_start, q_goal : array_like, shape (4,)
            Quaternions ``w, x, y, z``.
        tau : float, optional
            Temporal scaling; default the demo's ``tau_d`` (the demo's speed).
        rotation : "free" or Workbench or Planar or ndarray (3, 3), default "free"
            How ``global`` chooses ``R_g`` (math.md §5); ignored by ``original`` and ``bio``.
        integrator : {"euler", "rk4"}, default "euler"
            Forward Euler or classic RK4 with the phase exact at the stage times (math.md §7).
        initial_velocity : {"zero", "demo"}, default "zero"
            ``z0 = 0``, or the demo's initial velocity mapped by the formulation (math.md §7).
        branch : {"demo", "short", "long"}, default "demo"
            Turn the short way, the long way, or as the demonstration did (math.md §7).
        phase_stop : float, default 0
            ``alpha_px >= 0`` of phase stopping (docs/math.md §11); 0: off.
        goal_filter : float, optional
            ``alpha_g > 0`` of the goal filter (docs/math.md §11); default: a goal change acts at
            once.

        Returns
        -------
        OrientationRunner
            The runner of the backend (:class:`dmpkit.runners.OrientationRunner`).
        """
        opts = ExecOptions(
            tau=tau,
            rotation=rotation,
            integrator=integrator,
            initial_velocity=initial_velocity,
            branch=branch,
            phase_stop=phase_stop,
            goal_filter=goal_filter,
            dims=3,
        )
        run = self._engine.start(v.as_quat(q_start, "q_start"), v.as_quat(q_goal, "q_goal"), opts)
        self._note_estimated_normal(opts, None)
        return run  # type: ignore[no-any-return]
