"""DMPs of a point: :class:`DMP` in any dimension D (joint angles, a pen stroke) and
:class:`PositionDMP`, a point in 3-D space with every way of choosing ``R_g`` the paper describes
(docs/math.md §3, 5, 6, 7, 10)."""

from __future__ import annotations

from typing import ClassVar, TypeVar, Union

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import _validate as v
from ..coupling import Obstacles
from ..options import ExecOptions, InitialVelocity, Integrator
from ..rotation import RotationLike
from ..runners import PointRunner
from ..trajectory import PositionTrajectory, Trajectory
from ._base import ModelBase, documented

__all__ = ["DMP", "PositionDMP"]

_F = NDArray[np.float64]
#: What ``obstacles=`` takes: :class:`~dmpkit.Obstacles`, or centres (M, 3) with the default
#: gains.
ObstaclesLike = Union[Obstacles, ArrayLike, None]
#: The model's own class (a :class:`PositionDMP`'s methods return PositionDMPs).
_Self = TypeVar("_Self", bound="DMP")


@documented
class DMP(ModelBase, kind="dmp"):
    """A DMP of any dimension D >= 1: learn a motion of D values (joint angles, a 2-D pen
    stroke, a position) from one demonstration and replay it from new starts to new goals.

    D is fixed by the demonstration at :meth:`fit` (``y`` of shape ``(T, D)``). The
    formulations act as in 3-D: ``original`` and ``bio`` per coordinate, ``global`` by one
    magnitude ``s_g`` and the rotation ``R_g`` by the angle between the demonstrated and the new
    start-to-goal directions in the plane they span (identity on its complement; for D = 3 the
    minimal rotation of eq. 20, for D = 2 the planar rotation by the signed angle, for D = 1 the
    sign of the direction change, so that ``global`` equals ``original``).

    Parameters
    ----------
    {parameters}

    Examples
    --------
    >>> import numpy as np, dmpkit
    >>> t = np.linspace(0.0, 1.0, 201)
    >>> y = np.stack([t, np.sin(3 * t)], axis=1)           # a 2-D stroke, shape (T, 2)
    >>> dmp = dmpkit.DMP(n_kernels=20, formulation="original").fit(t, y)
    >>> dmp.n_dims
    2
    >>> dmp.rollout([0.0, 0.0], [2.0, 1.0], dt=0.005).pos.shape
    (201, 2)
    """

    _engine_name = "DMPEngine"
    #: A fixed dimension (3 for :class:`PositionDMP`), or None: the demonstration's.
    _fixed_dims: ClassVar[int | None] = None
    _trajectory: ClassVar[type[Trajectory]] = Trajectory

    @property
    def n_dims(self) -> int:
        """D, the number of values per sample: fixed by :meth:`fit` (3 for a
        :class:`PositionDMP`).

        Raises
        ------
        DMPError
            A :class:`DMP` that is not fitted yet (its dimension is the demonstration's).
        """
        d = self._engine.n_dims
        if d is None:
            self._require_fit()
        return int(d)

    def fit(
        self: _Self,
        t: ArrayLike,
        y: ArrayLike,
        y_dot: ArrayLike | None = None,
        y_ddot: ArrayLike | None = None,
        tau: float | None = None,
    ) -> _Self:
        """Learn the demonstration.

        Parameters
        ----------
        t : array_like, shape (T,)
            Strictly increasing time stamps (s), T >= 3, no step shorter than
            ``MIN_STEP_REL`` (1e-3) times the median step. ``numpy.datetime64`` /
            ``timedelta64`` stamps are converted to seconds from the first one.
        y : array_like, shape (T, D)
            The samples, D >= 1 values each (D = 3 for :class:`PositionDMP`). A 1-D motion is
            ``y[:, None]``, shape (T, 1).
        y_dot, y_ddot : array_like, shape (T, D), optional
            Velocities and accelerations; default ``numpy.gradient`` (second order) of ``y``.
        tau : float, optional
            The demonstration's time constant ``tau_d``; default its duration.

        Returns
        -------
        DMP
            ``self``, fitted.

        Raises
        ------
        DMPError
            Bad input (a shape, a time stamp, a non-finite value); ``original`` with a start and
            goal sharing a coordinate; ``global`` with a demonstration ending where it starts.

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
        yy = v.as_samples(y, "y", n, self._fixed_dims)
        d = yy.shape[1]
        yd = None if y_dot is None else v.as_rows(y_dot, "y_dot", d, n)
        ydd = None if y_ddot is None else v.as_rows(y_ddot, "y_ddot", d, n)
        tau_d = v.optional_positive(tau, "tau")
        return self._install_fit(lambda e: e.fit(tt, yy, yd, ydd, tau_d))

    @property
    def demo_start(self) -> _F:
        """The demonstration's start ``y0_d``, shape (D,)."""
        return np.asarray(self._engine.demo_start)

    @property
    def demo_goal(self) -> _F:
        """The demonstration's goal ``g_d``, shape (D,)."""
        return np.asarray(self._engine.demo_goal)

    @property
    def demo_plane_normal(self) -> _F | None:
        """The demonstration plane's unit normal that ``Planar`` uses when no ``demo_normal`` is
        given, shape (3,), or None (a straight demonstration, or D != 3).

        It is estimated from the demonstration as the direction of least spread of its
        samples (the last right singular vector of the centred positions), signed so that the
        demonstration turns counter-clockwise about it (docs/math.md §5): a letter written
        clockwise on a wall gets the normal pointing into the wall. Give ``Planar``'s
        ``demo_normal`` when you know the plane.
        """
        n = self._part().demo_plane_normal
        return None if n is None else np.asarray(n)

    def _point(self, x: ArrayLike, name: str) -> _F:
        return v.as_vector(x, name, self.n_dims)

    def rollout(
        self,
        start: ArrayLike,
        goal: ArrayLike,
        dt: float = 0.002,
        *,
        tau: float | None = None,
        rotation: RotationLike = "free",
        integrator: Integrator = "euler",
        duration: float | None = None,
        initial_velocity: InitialVelocity = "zero",
        obstacles: ObstaclesLike = None,
    ) -> Trajectory:
        """Execute from ``start`` to ``goal``.

        Parameters
        ----------
        start, goal : array_like, shape (D,)
            New start ``y0`` and goal ``g``.
        dt : float, default 0.002
            Integration step and sample spacing in seconds.
        tau : float, optional
            Temporal scaling; default the demo's ``tau_d`` (the demo's speed).
        rotation : "free" or ndarray (D, D), or (D = 3) Workbench or Planar, default "free"
            How ``global`` chooses ``R_g``; ignored by ``original`` and ``bio``. A matrix must be
            a rotation taking the demonstrated start-to-goal direction to the new one.
        integrator : {"euler", "rk4"}, default "euler"
            Forward Euler or classic RK4 with the phase exact at the stage times.
        duration : float, optional
            Length of the rollout in seconds; default ``T_d tau / tau_d``. The rollout has
            ``K + 1`` samples, ``K = floor(duration / dt + 0.5)``.
        initial_velocity : {"zero", "demo"}, default "zero"
            ``z0 = 0``, or the demo's initial velocity mapped by the formulation.
        obstacles : Obstacles or array_like (M, 3), optional
            Point obstacles to steer around (D = 3 only; docs/math.md §11): their coupling
            term is computed inside the compiled loop at every step. ``acc`` then includes the
            term held over the step that led to each sample.

        Returns
        -------
        Trajectory
            ``t`` (K+1,), ``pos``, ``vel``, ``acc`` (K+1, D), ``phase`` (K+1,); a
            :class:`PositionTrajectory` for a :class:`PositionDMP`.
        """
        d = self.n_dims
        opts = ExecOptions(
            dt=dt,
            tau=tau,
            duration=duration,
            rotation=rotation,
            integrator=integrator,
            initial_velocity=initial_velocity,
            obstacles=obstacles,
            dims=d,
        )
        self._warn_long(opts)
        out = self._engine.rollout(self._point(start, "start"), self._point(goal, "goal"), opts)
        self._note_estimated_normal(opts, self.demo_plane_normal)
        return self._trajectory(*out)

    def rollout_batch(
        self,
        starts: ArrayLike,
        goals: ArrayLike,
        dt: float = 0.002,
        *,
        tau: float | None = None,
        rotation: RotationLike = "free",
        integrator: Integrator = "euler",
        duration: float | None = None,
        initial_velocity: InitialVelocity = "zero",
        weights: ArrayLike | None = None,
    ) -> Trajectory:
        """Many executions at once: the Rust backend runs them on all cores with the GIL
        released.

        Parameters
        ----------
        starts, goals : array_like, shape (B, D) or (D,)
            One start and one goal per item (B may be 0); a single point (D,) is shared by
            every item.
        dt : float, default 0.002
            Integration step and sample spacing in seconds, shared by every item.
        tau : float, optional
            Temporal scaling, shared; default the demo's ``tau_d``.
        rotation : "free" or ndarray (D, D), or (D = 3) Workbench or Planar, default "free"
            How ``global`` chooses ``R_g`` (each item's own, by the same rule).
        integrator : {"euler", "rk4"}, default "euler"
            Forward Euler or classic RK4 with the phase exact at the stage times.
        duration : float, optional
            Length of the rollouts in seconds; default ``T_d tau / tau_d``.
        initial_velocity : {"zero", "demo"}, default "zero"
            ``z0 = 0``, or the demo's initial velocity mapped by the formulation.
        weights : array_like, shape (B, N, D), optional
            One set of kernel weights per item (policy search over the weights): item ``b``
            is exactly ``self.with_weights(weights[b]).rollout(starts[b], goals[b], ...)``.

        Returns
        -------
        Trajectory
            ``pos``, ``vel``, ``acc`` of shape (B, K+1, D); ``t`` and ``phase`` (K+1,) shared.
        """
        d = self.n_dims
        opts = ExecOptions(
            dt=dt,
            tau=tau,
            duration=duration,
            rotation=rotation,
            integrator=integrator,
            initial_velocity=initial_velocity,
            dims=d,
        )
        self._warn_long(opts)
        w = None
        if weights is not None:
            w = v.as_weights(weights, "weights", (-1, self.n_kernels, d))
        s, g = v.batch_items(
            starts,
            goals,
            ("starts", "goals"),
            lambda a, name: v.as_vector(a, name, d),
            lambda a, name: v.as_rows(a, name, d),
            None if w is None else w.shape[0],
        )
        out = self._engine.rollout_batch(s, g, opts, w)
        self._note_estimated_normal(opts, self.demo_plane_normal)
        return self._trajectory(*out)

    def with_weights(self: _Self, weights: ArrayLike) -> _Self:
        """A copy of this model with other kernel weights: the same demonstration, kernels,
        gains and backend (what policy search varies).

        Parameters
        ----------
        weights : array_like, shape (N, D)
            As :attr:`weights` (one row per kernel).

        Returns
        -------
        DMP
            A model of this class (a :class:`PositionDMP` stays one); this one is unchanged.
        """
        self._require_fit()
        w = v.as_weights(weights, "weights", (self.n_kernels, self.n_dims))
        return self._with_engine(self._engine.with_weights(w))

    def start(
        self,
        start: ArrayLike,
        goal: ArrayLike,
        *,
        tau: float | None = None,
        rotation: RotationLike = "free",
        integrator: Integrator = "euler",
        initial_velocity: InitialVelocity = "zero",
        phase_stop: float = 0.0,
        goal_filter: float | None = None,
        obstacles: ObstaclesLike = None,
    ) -> PointRunner:
        """A runner for a control loop.

        ``run.step(dt)`` advances one step without allocating; ``run.pos``, ``run.vel``,
        ``run.acc`` (D,), ``run.phase``, ``run.t``, ``run.goal``, ``run.tau`` read the state;
        ``run.step_into(dt, out)`` writes ``pos, vel, acc, phase`` into a float64 buffer of
        shape (3D + 1,); ``run.set_goal(goal)`` changes the goal on the fly (the law is
        recomputed from the original start; position and velocity stay continuous).

        Closed loop (docs/math.md §11): ``run.step(dt, y=None, yd=None, actual=None,
        coupling=None)`` (and ``step_into(dt, out, ...)``) takes, each optional and of shape
        (D,): the measured position ``y`` and velocity ``yd`` the step starts from instead of
        the runner's own (feeding back the runner's own state changes nothing, bit for bit);
        the robot's ``actual`` position, which drives phase stopping; a ``coupling`` term added
        to ``τż`` over this step. A refused step (wrong shape, not finite) changes nothing.

        Parameters
        ----------
        start, goal : array_like, shape (D,)
            New start ``y0`` and goal ``g``.
        tau : float, optional
            Temporal scaling; default the demo's ``tau_d``.
        rotation : "free" or ndarray (D, D), or (D = 3) Workbench or Planar, default "free"
            How ``global`` chooses ``R_g``, as for :meth:`rollout`.
        integrator : {"euler", "rk4"}, default "euler"
            Forward Euler or classic RK4 with the phase exact at the stage times.
        initial_velocity : {"zero", "demo"}, default "zero"
            ``z0 = 0``, or the demo's initial velocity mapped by the formulation.
        phase_stop : float, default 0
            ``α_px >= 0``: the phase runs at ``τẋ = −α_x x / (1 + α_px ‖actual − y‖²)`` while
            the robot lags the DMP (0: off; try ``1e3``-``1e4`` for errors of centimetres).
        goal_filter : float, optional
            ``α_g > 0``: ``set_goal`` then sets the commanded goal, and the goal in use
            follows it by ``τġ = α_g(g_cmd − g)`` (``run.current_goal``), so that position,
            velocity and acceleration stay continuous when the goal jumps; under ``global``,
            ``s_g`` and ``R_g`` follow the filtered goal. Default: a goal change acts at once.
        obstacles : Obstacles or array_like (M, 3), optional
            Point obstacles to steer around (D = 3 only), as for :meth:`rollout`.

        Returns
        -------
        dmpkit.runners.PointRunner
            The runner of the backend (the compiled one does not allocate per step).
        """
        d = self.n_dims
        opts = ExecOptions(
            tau=tau,
            rotation=rotation,
            integrator=integrator,
            initial_velocity=initial_velocity,
            phase_stop=phase_stop,
            goal_filter=goal_filter,
            obstacles=obstacles,
            dims=d,
        )
        run = self._engine.start(self._point(start, "start"), self._point(goal, "goal"), opts)
        self._note_estimated_normal(opts, self.demo_plane_normal)
        return run  # type: ignore[no-any-return]


@documented
class PositionDMP(DMP, kind="position"):
    """A position DMP: a :class:`DMP` of a point in 3-D space (D = 3), with every way of
    choosing ``R_g`` the paper describes: ``rotation="free"`` (eq. 20), ``Workbench(normal)``
    (eqs. 22-23), ``Planar(exec_normal, demo_normal=None)`` (eq. 21) or a (3, 3) matrix.

    The methods are those of :class:`DMP`, with shapes (T, 3) and (3,); rollouts are
    :class:`PositionTrajectory` and runners ``PositionRunner``.

    Parameters
    ----------
    {parameters}

    Examples
    --------
    >>> import numpy as np, dmpkit
    >>> t = np.linspace(0.0, 1.0, 501)
    >>> s = t**3 * (10 - 15 * t + 6 * t**2)
    >>> y = np.stack([s, 0.5 * s, 0.2 * np.sin(np.pi * s)], axis=1)
    >>> dmp = dmpkit.PositionDMP(n_kernels=30, alpha_z=40.0, beta_z=10.0).fit(t, y)
    >>> traj = dmp.rollout([0.0, 0.0, 0.0], [0.0, 2.0, 1.0])
    >>> traj.pos.shape
    (501, 3)
    """

    _engine_name = "PositionEngine"
    _fixed_dims = 3
    _trajectory = PositionTrajectory
