"""Cartesian DMPs: a position and an orientation DMP sharing one phase, one tau and one time
grid (the paper's setting; docs/math.md §3-7)."""

from __future__ import annotations

from typing import Any, TypeVar, Union

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import _validate as v
from .._errors import DMPError
from ..options import Branch, ExecOptions, InitialVelocity, Integrator
from ..rotation import RotationLike, rotation_arg
from ..runners import CartesianRunner
from ..trajectory import CartesianTrajectory
from ._base import ModelBase, documented
from .point import ObstaclesLike

__all__ = ["CartesianDMP"]

_F = NDArray[np.float64]
_Self = TypeVar("_Self", bound="CartesianDMP")
#: One rotation spec for both parts, or a pair ``(position, orientation)``.
CartesianRotation = Union[RotationLike, "tuple[RotationLike, RotationLike]"]


@documented
class CartesianDMP(ModelBase, kind="cartesian"):
    """Position and orientation DMPs sharing one phase, one tau and one time grid.

    The paper's Cartesian DMP. ``rotation=`` is one spec for both parts or a pair
    ``(position_rotation, orientation_rotation)``; for orientation the directions live in
    rotation-vector space (math.md §5).

    Parameters
    ----------
    {parameters}
    """

    _engine_name = "CartesianEngine"

    def _part(self) -> Any:
        return self._engine.position

    def _options(self, rotation: CartesianRotation, **kw: Any) -> ExecOptions:
        """The options of an execution; ``rotation`` is one spec for both parts or a pair."""
        if isinstance(rotation, tuple) and len(rotation) == 2:
            pos, ori = rotation
        else:
            pos = ori = rotation
        return ExecOptions(
            rotation=rotation_arg(pos, "rotation[0]"),
            orientation_rotation=rotation_arg(ori, "rotation[1]"),
            dims=3,
            **kw,
        )

    @property
    def demo_start(self) -> tuple[_F, _F]:
        """The demonstration's start: position (3,) and quaternion (4,), ``w, x, y, z``."""
        e = self._engine
        return np.asarray(e.position.demo_start), np.asarray(e.orientation.demo_start)

    @property
    def demo_goal(self) -> tuple[_F, _F]:
        """The demonstration's goal: position (3,) and quaternion (4,) (sign-continuous with
        the start)."""
        e = self._engine
        return np.asarray(e.position.demo_goal), np.asarray(e.orientation.demo_goal)

    @property
    def demo_plane_normal(self) -> _F | None:
        """The position demonstration's plane normal that ``Planar`` uses when no
        ``demo_normal`` is given, shape (3,), or None (see :attr:`DMP.demo_plane_normal`)."""
        n = self._engine.position.demo_plane_normal
        return None if n is None else np.asarray(n)

    @property
    def demo_initial_error(self) -> _F:
        """``e_Q,0,d`` of the orientation part (rotation vector, rad), shape (3,)."""
        return np.asarray(self._engine.orientation.demo_initial_error)

    @property
    def orientation_weights(self) -> _F:
        """The orientation part's weights, shape (N, 3) (``weights`` are the position's)."""
        return np.asarray(self._engine.orientation.weights)

    def with_weights(
        self: _Self, position: ArrayLike | None = None, orientation: ArrayLike | None = None
    ) -> _Self:
        """A copy of this model with other kernel weights for either part.

        Parameters
        ----------
        position, orientation : array_like, shape (N, 3), optional
            As :attr:`weights` and :attr:`orientation_weights`; ``None`` keeps the part's own.

        Returns
        -------
        CartesianDMP
            A model of this class; this one is unchanged.
        """
        self._require_fit()
        n = self.n_kernels
        p = None if position is None else v.as_weights(position, "position", (n, 3))
        o = None if orientation is None else v.as_weights(orientation, "orientation", (n, 3))
        return self._with_engine(self._engine.with_weights(p, o))

    def fit(
        self: _Self,
        t: ArrayLike,
        y: ArrayLike,
        q: ArrayLike,
        y_dot: ArrayLike | None = None,
        y_ddot: ArrayLike | None = None,
        tau: float | None = None,
    ) -> _Self:
        """Learn a pose demonstration (math.md §6).

        Parameters
        ----------
        t : array_like, shape (T,)
            Time stamps, as for :meth:`PositionDMP.fit`.
        y : array_like, shape (T, 3)
            Positions.
        q : array_like, shape (T, 4)
            Quaternions ``w, x, y, z``.
        y_dot, y_ddot : array_like, shape (T, 3), optional
            Velocities and accelerations; default ``numpy.gradient`` (second order) of ``y``.
        tau : float, optional
            The demonstration's time constant ``tau_d``; default its duration.

        Returns
        -------
        CartesianDMP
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
        n = tt.shape[0]
        yy = v.as_rows(y, "y", 3, n)
        qq = v.as_quats(q, "q", n)
        yd = None if y_dot is None else v.as_rows(y_dot, "y_dot", 3, n)
        ydd = None if y_ddot is None else v.as_rows(y_ddot, "y_ddot", 3, n)
        tau_d = v.optional_positive(tau, "tau")
        return self._install_fit(lambda e: e.fit(tt, yy, qq, yd, ydd, tau_d))

    def fit_pqs(self: _Self, t: ArrayLike, pqs: ArrayLike, tau: float | None = None) -> _Self:
        """Learn a pose demonstration given in movement_primitives' and pytransform3d's (T, 7)
        layout (:meth:`fit` with ``y = pqs[:, :3]``, ``q = pqs[:, 3:]``).

        Parameters
        ----------
        t : array_like, shape (T,)
            Time stamps in seconds.
        pqs : array_like, shape (T, 7)
            ``x, y, z, qw, qx, qy, qz`` per sample (scalar-first quaternions, as
            pytransform3d writes them).
        tau : float, optional
            The demonstration's time constant ``tau_d``; default its duration.

        Returns
        -------
        CartesianDMP
            ``self``, fitted.
        """
        a = v.as_rows(pqs, "pqs", 7)
        return self.fit(t, a[:, :3], a[:, 3:], tau=tau)

    def rollout(
        self,
        start: ArrayLike,
        goal: ArrayLike,
        q_start: ArrayLike,
        q_goal: ArrayLike,
        dt: float = 0.002,
        *,
        tau: float | None = None,
        rotation: CartesianRotation = "free",
        integrator: Integrator = "euler",
        duration: float | None = None,
        initial_velocity: InitialVelocity = "zero",
        branch: Branch = "demo",
        obstacles: ObstaclesLike = None,
    ) -> CartesianTrajectory:
        """Execute a pose motion (math.md §7).

        Parameters
        ----------
        start, goal : array_like, shape (3,)
            New start and goal positions.
        q_start, q_goal : array_like, shape (4,)
            New start and goal orientations, ``w, x, y, z``.
        dt : float, default 0.002
            Integration step and sample spacing in seconds.
        tau : float, optional
            Temporal scaling; default the demo's ``tau_d`` (the demo's speed).
        rotation : spec or (position spec, orientation spec), default "free"
            How ``global`` chooses ``R_g`` (math.md §5): one spec ("free", Workbench, Planar, a
            (3, 3) matrix) for both parts, or a pair; ignored by ``original`` and ``bio``.
        integrator : {"euler", "rk4"}, default "euler"
            Forward Euler or classic RK4 with the phase exact at the stage times (math.md §7).
        duration : float, optional
            Length of the rollout in seconds; default ``T_d tau / tau_d``. The rollout has
            ``K + 1`` samples, ``K = floor(duration / dt + 0.5)``.
        initial_velocity : {"zero", "demo"}, default "zero"
            ``z0 = 0``, or the demo's initial velocity mapped by the formulation (math.md §7).
        branch : {"demo", "short", "long"}, default "demo"
            Turn the short way, the long way, or as the demonstration did (math.md §7).
        obstacles : Obstacles or array_like (M, 3), optional
            Point obstacles the position steers around (docs/math.md §11).

        Returns
        -------
        CartesianTrajectory
            ``t``, ``pos``, ``vel``, ``acc``, ``quat``, ``omega``, ``omega_dot``, ``phase`` and the
            orientation error ``error`` (K+1, 3).
        """
        opts = self._options(
            rotation,
            dt=dt,
            tau=tau,
            duration=duration,
            integrator=integrator,
            initial_velocity=initial_velocity,
            branch=branch,
            obstacles=obstacles,
        )
        self._warn_long(opts)
        out = self._engine.rollout(
            v.as_vector(start, "start"),
            v.as_vector(goal, "goal"),
            v.as_quat(q_start, "q_start"),
            v.as_quat(q_goal, "q_goal"),
            opts,
        )
        self._note_pair(opts)
        return CartesianTrajectory(*out)

    def rollout_batch(
        self,
        starts: ArrayLike,
        goals: ArrayLike,
        q_starts: ArrayLike,
        q_goals: ArrayLike,
        dt: float = 0.002,
        *,
        tau: float | None = None,
        rotation: CartesianRotation = "free",
        integrator: Integrator = "euler",
        duration: float | None = None,
        initial_velocity: InitialVelocity = "zero",
        branch: Branch = "demo",
        weights: ArrayLike | None = None,
        orientation_weights: ArrayLike | None = None,
    ) -> CartesianTrajectory:
        """Many pose executions at once (all cores, GIL released in the Rust backend): item
        ``b`` is exactly ``rollout(starts[b], goals[b], q_starts[b], q_goals[b], ...)``.

        Parameters
        ----------
        starts, goals : array_like, shape (B, 3) or (3,)
            Start and goal positions, one row per item; a single (3,) is shared by every item.
        q_starts, q_goals : array_like, shape (B, 4) or (4,)
            Start and goal orientations ``w, x, y, z`` (or ``Rotation`` stacks), per item or
            shared.
        dt : float, default 0.002
            Integration step and sample spacing in seconds, shared by every item.
        tau : float, optional
            Temporal scaling, shared; default the demo's ``tau_d``.
        rotation : spec or (position spec, orientation spec), default "free"
            As for :meth:`rollout`; each item's ``R_g`` by the same rule.
        integrator : {"euler", "rk4"}, default "euler"
            Forward Euler or classic RK4 with the phase exact at the stage times.
        duration : float, optional
            Length of the rollouts in seconds; default ``T_d tau / tau_d``.
        initial_velocity : {"zero", "demo"}, default "zero"
            ``z0 = 0``, or the demo's initial velocity mapped by the formulation.
        branch : {"demo", "short", "long"}, default "demo"
            Which way the orientation turns, as for :meth:`rollout`.
        weights, orientation_weights : array_like, shape (B, N, 3), optional
            One set of position / orientation kernel weights per item (policy search); item
            ``b`` is then the rollout of ``with_weights(weights[b], orientation_weights[b])``.

        Returns
        -------
        CartesianTrajectory
            ``pos``, ``vel``, ``acc``, ``quat``, ``omega``, ``omega_dot``, ``error`` with a
            leading batch axis B; ``t`` and ``phase`` (K+1,) shared.

        Notes
        -----
        Without obstacles or phase stopping the position and orientation parts of a pose
        rollout only share the phase, so the batch runs each part's batch on the same step
        plan; obstacles are not taken here (use :meth:`rollout` per item).
        """
        opts = self._options(
            rotation,
            dt=dt,
            tau=tau,
            duration=duration,
            integrator=integrator,
            initial_velocity=initial_velocity,
            branch=branch,
        )
        self._warn_long(opts)
        n = self.n_kernels
        wp = None if weights is None else v.as_weights(weights, "weights", (-1, n, 3))
        wo = (
            None
            if orientation_weights is None
            else v.as_weights(orientation_weights, "orientation_weights", (-1, n, 3))
        )
        if wp is not None and wo is not None and wp.shape[0] != wo.shape[0]:
            raise DMPError(
                f"orientation_weights: {wo.shape[0]} weight sets for {wp.shape[0]} position "
                "weight sets; give one of each per item"
            )
        # B is fixed by the weights, else by the first (B, .) argument; the others must agree
        items, fixed_by = None, "weights"
        if wp is not None or wo is not None:
            items = (wp if wp is not None else wo).shape[0]  # type: ignore[union-attr]
        else:
            pairs = (
                (starts, "starts"),
                (goals, "goals"),
                (q_starts, "q_starts"),
                (q_goals, "q_goals"),
            )
            for x, name in pairs:
                rows = v.leading_rows(x)
                if rows is not None:
                    items, fixed_by = rows, name
                    break
        s, g = v.batch_items(
            starts,
            goals,
            ("starts", "goals"),
            lambda a, name: v.as_vector(a, name),
            lambda a, name: v.as_rows(a, name),
            items,
            fixed_by,
        )
        qs, qg = v.batch_items(
            q_starts,
            q_goals,
            ("q_starts", "q_goals"),
            v.as_quat,
            v.as_quats,
            s.shape[0],
            fixed_by,
        )
        out = self._engine.rollout_batch(s, g, qs, qg, opts, (wp, wo))
        self._note_pair(opts)
        return CartesianTrajectory(*out)

    def start(
        self,
        start: ArrayLike,
        goal: ArrayLike,
        q_start: ArrayLike,
        q_goal: ArrayLike,
        *,
        tau: float | None = None,
        rotation: CartesianRotation = "free",
        integrator: Integrator = "euler",
        initial_velocity: InitialVelocity = "zero",
        branch: Branch = "demo",
        phase_stop: float = 0.0,
        goal_filter: float | None = None,
        obstacles: ObstaclesLike = None,
    ) -> CartesianRunner:
        """A runner stepping both parts: ``step(dt)``, every property of the position and
        orientation runners, ``step_into(dt, out)`` with a (20,) buffer
        (``pos, vel, acc, quat, omega, omega_dot, phase``), ``set_goal(goal, q_goal)``.

        Closed loop (docs/math.md §11): ``step(dt, y=None, yd=None, q=None, omega=None,
        actual=None, actual_q=None, coupling=None)`` (and ``step_into``) takes each part's
        measured state and the robot's actual pose; ``coupling`` (6,) is the position's term
        then the orientation error system's. Phase stopping acts on the one phase by
        ``1 + α_px(‖actual − y‖² + θ²)``, ``θ`` the angle (rad) between ``actual_q`` and the
        DMP's orientation (metres and radians weigh alike: scale ``phase_stop`` to the task).
        ``goal_filter`` filters both goals; ``obstacles`` steer the position.

        Parameters
        ----------
        start, goal : array_like, shape (3,)
            New start and goal positions.
        q_start, q_goal : array_like, shape (4,)
            New start and goal orientations, ``w, x, y, z``.
        tau : float, optional
            Temporal scaling; default the demo's ``tau_d`` (the demo's speed).
        rotation : spec or (position spec, orientation spec), default "free"
            How ``global`` chooses ``R_g`` (math.md §5): one spec ("free", Workbench, Planar, a
            (3, 3) matrix) for both parts, or a pair; ignored by ``original`` and ``bio``.
        integrator : {"euler", "rk4"}, default "euler"
            Forward Euler or classic RK4 with the phase exact at the stage times (math.md §7).
        initial_velocity : {"zero", "demo"}, default "zero"
            ``z0 = 0``, or the demo's initial velocity mapped by the formulation (math.md §7).
        branch : {"demo", "short", "long"}, default "demo"
            Turn the short way, the long way, or as the demonstration did (math.md §7).
        phase_stop : float, default 0
            ``alpha_px >= 0`` of phase stopping on the one phase (docs/math.md §11); 0: off.
        goal_filter : float, optional
            ``alpha_g > 0`` of the goal filter of both parts (docs/math.md §11).
        obstacles : Obstacles or array_like (M, 3), optional
            Point obstacles the position steers around.

        Returns
        -------
        CartesianRunner
            The runner of the backend (:class:`dmpkit.runners.CartesianRunner`).
        """
        opts = self._options(
            rotation,
            tau=tau,
            integrator=integrator,
            initial_velocity=initial_velocity,
            branch=branch,
            phase_stop=phase_stop,
            goal_filter=goal_filter,
            obstacles=obstacles,
        )
        run = self._engine.start(
            v.as_vector(start, "start"),
            v.as_vector(goal, "goal"),
            v.as_quat(q_start, "q_start"),
            v.as_quat(q_goal, "q_goal"),
            opts,
        )
        self._note_pair(opts)
        return run  # type: ignore[no-any-return]

    def _note_pair(self, opts: ExecOptions) -> None:
        self._note_estimated_normal(opts, self.demo_plane_normal, "rotation[0]")
        self._note_estimated_normal(opts, None, "rotation[1]")
