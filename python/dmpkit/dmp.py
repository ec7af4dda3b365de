"""The public DMP classes: one API over two engines (the compiled Rust core, or the NumPy
reference), chosen by ``backend=``.

Every array argument is coerced to float64 and checked here, once, for both backends; the
engines check everything again that depends on the math (math.md §5–7 refusals).
"""

from __future__ import annotations

import json
import math
import warnings
from typing import Any

import numpy as np

from . import _validate as v
from ._backend import BACKENDS, engines
from ._constants import BRANCHES, FORMULATIONS, INITIAL_VELOCITIES, INTEGRATORS, TRAIN_METHODS
from ._errors import DMPError, DMPWarning
from ._files import write_atomic
from .coupling import obstacle_arg
from .options import Backend, Branch, Formulation, InitialVelocity, Integrator, TrainMethod
from .rotation import Planar, RotationLike, rotation_arg
from .runners import CartesianRunner, OrientationRunner, PointRunner
from .trajectory import CartesianTrajectory, OrientationTrajectory, PositionTrajectory, Trajectory

__all__ = ["DMP", "PositionDMP", "OrientationDMP", "CartesianDMP", "DMPWarning"]


#: Rollouts longer than this many samples draw a DMPWarning (a unit mistake, usually: a
#: 2-s demonstration stamped in milliseconds replays for 2000 s, 10^6 samples at 2 ms).
LONG_ROLLOUT_SAMPLES = 1_000_000


class _DMPBase:
    _engine_name = ""

    def __init__(
        self,
        n_kernels: int = 100,
        alpha_z: float = 80.0,
        beta_z: float = 20.0,
        alpha_x: float = 4.61,
        formulation: Formulation = "global",
        train: TrainMethod = "lwr",
        ridge: float = 0.0,
        kernel_width: float = 1.0,
        backend: Backend = "rust",
    ) -> None:
        self._params = dict(
            n_kernels=v.kernel_count(n_kernels),
            alpha_z=v.positive(alpha_z, "alpha_z"),
            beta_z=v.positive(beta_z, "beta_z"),
            alpha_x=v.positive(alpha_x, "alpha_x"),
            formulation=v.option(formulation, "formulation", FORMULATIONS),
            train=v.option(train, "train", TRAIN_METHODS),
            ridge=v.non_negative(ridge, "ridge"),
            kernel_width=v.positive(kernel_width, "kernel_width"),
        )
        self._backend = v.option(backend, "backend", BACKENDS)
        self._engine = self._new_engine()

    def _new_engine(self) -> Any:
        """An unfitted engine of this model's class, parameters and backend."""
        return getattr(engines(self._backend), self._engine_name)(**self._params)

    def _fresh_fit(self, fit: Any) -> tuple[Any, list[str]]:
        """``fit(engine)`` on a fresh engine: the engine and its warnings. The caller emits the
        warnings and only then installs the engine, so a refused demonstration, or a warning
        turned into an exception (``warnings.simplefilter("error")``), leaves the model as it
        was, and a concurrent reader sees the old model or the new one, whole."""
        engine = self._new_engine()
        return engine, list(fit(engine))

    # -- read-only information -------------------------------------------------------------
    @property
    def formulation(self) -> str:
        """``"original"``, ``"bio"`` or ``"global"``."""
        return str(self._params["formulation"])

    @property
    def backend(self) -> str:
        """``"rust"`` or ``"numpy"``."""
        return self._backend

    @property
    def params(self) -> dict[str, Any]:
        """The constructor's parameters (without ``backend``)."""
        return dict(self._params)

    @property
    def fitted(self) -> bool:
        """Whether :meth:`fit` has succeeded."""
        return bool(self._engine.fitted)

    def _part(self) -> Any:
        return self._engine

    @property
    def weights(self) -> np.ndarray:
        """Kernel weights ``w_i``, shape (N, D) (N, 3 for the 3-D classes)."""
        return np.asarray(self._part().weights)

    @property
    def centers(self) -> np.ndarray:
        """Kernel centres ``c_i`` in phase, shape (N,)."""
        return np.asarray(self._part().centers)

    @property
    def widths(self) -> np.ndarray:
        """Kernel inverse widths ``h_i``, shape (N,)."""
        return np.asarray(self._part().widths)

    @property
    def tau_demo(self) -> float:
        """The demonstration's time constant ``tau_d`` (default its duration)."""
        return float(self._part().tau_demo)

    @property
    def duration_demo(self) -> float:
        """The demonstration's duration ``T_d`` in seconds."""
        return float(self._part().duration_demo)

    def to_json(self) -> str:
        """The model as the versioned JSON document of FORMAT.md (what :meth:`save` writes and
        :func:`dmpkit.loads` reads); both backends write the same text."""
        return str(self._engine.to_json())

    def _with_engine(self, engine: Any) -> Any:
        """A model like this one (class, parameters, backend, the attributes you set) around
        ``engine``."""
        model = object.__new__(type(self))
        model.__dict__.update(self.__dict__)
        model._params = dict(self._params)
        model._engine = engine
        return model

    @property
    def _n_kernels(self) -> int:
        n = self._params["n_kernels"]
        assert isinstance(n, int)
        return n

    def _require_fit(self) -> None:
        if not self.fitted:
            raise DMPError(
                f"the {type(self).__name__} is not fitted: call fit(...) with a demonstration first"
            )

    @classmethod
    def _from_engine(cls, params: dict[str, Any], backend: str, engine: Any) -> Any:
        """A model of this class around an engine read from a document (:func:`dmpkit.loads`)."""
        model = cls(**params, backend=backend)
        model._engine = engine
        return model

    def save(self, path: Any) -> None:
        """Write the model as versioned JSON (FORMAT.md); :func:`dmpkit.load` reads it back and
        reproduces rollouts bit for bit. The Rust core reads the same file without Python."""
        write_atomic(path, self.to_json().encode("utf-8"))

    #: Instance attributes that are the model itself (carried by the JSON document), not
    #: attributes a user set.
    _INTERNAL = frozenset({"_engine", "_params", "_backend"})

    def __reduce__(self) -> tuple[Any, tuple[type, str, str], dict[str, Any]]:
        # copy, deepcopy and pickle go through the documented JSON format (fitted and unfitted
        # models alike, bit for bit); the class is passed so that a subclass stays one, and
        # the attributes a user set travel as the state
        state = {k: val for k, val in self.__dict__.items() if k not in self._INTERNAL}
        return (_restore, (type(self), str(self.to_json()), self._backend), state)

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update({k: val for k, val in state.items() if k not in self._INTERNAL})

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={val!r}" for k, val in self._params.items())
        state = "fitted" if self.fitted else "not fitted"
        return f"{type(self).__name__}({args}, backend={self._backend!r})  # {state}"

    @staticmethod
    def _warn(messages: list[str]) -> None:
        for m in messages:
            warnings.warn(m, DMPWarning, stacklevel=3)

    def _note_estimated_normal(
        self, rotation: Any, normal: np.ndarray | None, name: str = "rotation"
    ) -> None:
        """A DMPWarning when ``global`` uses ``Planar`` without ``demo_normal``: the
        demonstration plane's normal is then estimated, and its sign (set by the direction the
        demonstration turns, docs/math.md §5) decides whether the motion comes out mirrored on
        the execution plane -- a clockwise letter would be written mirror-inverted on a wall
        were the normal signed otherwise."""
        if (
            not isinstance(rotation, Planar)
            or rotation.demo_normal is not None
            or self._params["formulation"] != "global"
        ):
            return
        shown = (
            "" if normal is None else f" ({np.array2string(normal, precision=3, separator=', ')})"
        )
        warnings.warn(
            f"{name}: Planar without demo_normal uses the demonstration plane's normal "
            f"estimated from the demo{shown}, signed so that the demo turns counter-clockwise "
            "about it; if the demo was drawn on a known plane, pass "
            "Planar(exec_normal, demo_normal=...) to fix the side it is seen from",
            DMPWarning,
            stacklevel=3,
        )

    @staticmethod
    def _start_options(
        tau: Any, integrator: Any, initial_velocity: Any
    ) -> tuple[float | None, str, str]:
        """The checked options of a runner (no dt or duration: the caller steps it)."""
        return (
            v.optional_positive(tau, "tau"),
            v.option(integrator, "integrator", INTEGRATORS),
            v.option(initial_velocity, "initial_velocity", INITIAL_VELOCITIES),
        )

    def _warn_long(self, dt: float, tau: float | None, duration: float | None) -> None:
        """A DMPWarning before a rollout of more than LONG_ROLLOUT_SAMPLES samples: such a run
        is usually a unit mistake (time stamps in milliseconds, dt in ms) rather than intended.
        """
        if not self.fitted:
            return  # the engine refuses it with its own message
        if duration is None:
            duration = self.duration_demo * (self.tau_demo if tau is None else tau) / self.tau_demo
        samples = math.floor(duration / dt + 0.5) + 1
        if samples > LONG_ROLLOUT_SAMPLES:
            warnings.warn(
                f"this rollout has {samples} samples ({duration:g} s at dt = {dt:g} s): if that "
                "is not meant, check the units (time stamps and dt in seconds, not "
                "milliseconds); a control loop can step a runner instead (start())",
                DMPWarning,
                stacklevel=3,
            )

    @staticmethod
    def _exec(
        dt: Any, tau: Any, duration: Any, integrator: Any, initial_velocity: Any
    ) -> tuple[float, float | None, float | None, str, str]:
        tau_, integ, iv = _DMPBase._start_options(tau, integrator, initial_velocity)
        return v.positive(dt, "dt"), tau_, v.optional_positive(duration, "duration"), integ, iv


class DMP(_DMPBase):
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
    n_kernels : int, default 100
        Number of Gaussian kernels N >= 2, centres equally spaced in time.
    alpha_z, beta_z : float, default 80, 20
        Transformation-system gains (``alpha_z = 4 beta_z`` is critically damped).
    alpha_x : float, default 4.61
        Phase decay: ``x`` falls to ``exp(-alpha_x) ~ 0.01`` over the demonstration.
    formulation : {"original", "bio", "global"}, default "global"
        ``original``: Ijspeert et al. 2013, forcing scaled per coordinate by ``diag(g - y0)``
        (eq. 1). ``bio``: Hoffmann et al. 2009 (eq. 5). ``global``: Koutras & Doulgeri 2020,
        forcing scaled by ``s_g R_g`` (eq. 12).
    train : {"lwr", "ls"}, default "lwr"
        Locally weighted regression (the paper's) or least squares.
    ridge : float, default 0
        Ridge regularisation lambda >= 0 for ``train="ls"``.
    kernel_width : float, default 1
        Scales every kernel's standard deviation.
    backend : {"rust", "numpy"}, default "rust"
        The compiled core, or the pure-NumPy reference (slow; for checking).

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
    _fixed_dims: int | None = None
    _trajectory = Trajectory

    @property
    def n_dims(self) -> int | None:
        """D, the number of values per sample: fixed by :meth:`fit` (``None`` before, unless
        the class fixes it)."""
        d = self._engine.n_dims
        return None if d is None else int(d)

    def _dims(self) -> int:
        """D of a fitted model (the engine refuses calls on an unfitted one)."""
        d = self.n_dims
        if d is None:
            # the engine's own "not fitted" error, for the same message on both backends
            self._engine.demo_start  # noqa: B018 (raises DMPError)
        return int(d)  # type: ignore[arg-type]

    def fit(
        self,
        t: Any,
        y: Any,
        y_dot: Any = None,
        y_ddot: Any = None,
        tau: float | None = None,
    ) -> DMP:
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

        Notes
        -----
        The model is replaced only by a successful fit: if the demonstration is refused, or a
        :class:`DMPWarning` is turned into an exception (``warnings.simplefilter("error")``),
        the model keeps its previous state, fitted or not.

        With the Rust backend the arrays are read in place, without a copy (when they already
        are float64 and C-contiguous), while the GIL is released: they must not be modified by
        another thread during the call.
        """
        t = v.as_times(t)
        n = t.shape[0]
        y = v.as_samples(y, "y", n, self._fixed_dims)
        d = y.shape[1]
        yd = None if y_dot is None else v.as_rows(y_dot, "y_dot", d, n)
        ydd = None if y_ddot is None else v.as_rows(y_ddot, "y_ddot", d, n)
        tau_d = v.optional_positive(tau, "tau")
        engine, messages = self._fresh_fit(lambda e: e.fit(t, y, yd, ydd, tau_d))
        self._warn(messages)
        self._engine = engine
        return self

    @property
    def demo_start(self) -> np.ndarray:
        """The demonstration's start ``y0_d``, shape (D,)."""
        return np.asarray(self._engine.demo_start)

    @property
    def demo_goal(self) -> np.ndarray:
        """The demonstration's goal ``g_d``, shape (D,)."""
        return np.asarray(self._engine.demo_goal)

    @property
    def demo_plane_normal(self) -> np.ndarray | None:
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

    def rollout(
        self,
        start: Any,
        goal: Any,
        dt: float = 0.002,
        *,
        tau: float | None = None,
        rotation: RotationLike = "free",
        integrator: Integrator = "euler",
        duration: float | None = None,
        initial_velocity: InitialVelocity = "zero",
        obstacles: Any = None,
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
        d = self._dims()
        dt_, tau_, dur, integ, iv = self._exec(dt, tau, duration, integrator, initial_velocity)
        self._warn_long(dt_, tau_, dur)
        out = self._engine.rollout(
            v.as_vector(start, "start", d),
            v.as_vector(goal, "goal", d),
            dt_,
            tau_,
            dur,
            rotation_arg(rotation, dims=d),
            integ,
            iv,
            obstacles=obstacle_arg(obstacles),
        )
        self._note_estimated_normal(rotation, self.demo_plane_normal)
        return self._trajectory(*out)

    def rollout_batch(
        self,
        starts: Any,
        goals: Any,
        dt: float = 0.002,
        *,
        tau: float | None = None,
        rotation: RotationLike = "free",
        integrator: Integrator = "euler",
        duration: float | None = None,
        initial_velocity: InitialVelocity = "zero",
        weights: Any = None,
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
        d = self._dims()
        dt_, tau_, dur, integ, iv = self._exec(dt, tau, duration, integrator, initial_velocity)
        self._warn_long(dt_, tau_, dur)
        w = None
        if weights is not None:
            w = v.as_weights(weights, "weights", (-1, self._n_kernels, d))
        s, g = v.batch_items(
            starts,
            goals,
            ("starts", "goals"),
            lambda a, name: v.as_vector(a, name, d),
            lambda a, name: v.as_rows(a, name, d),
            None if w is None else w.shape[0],
        )
        rot = rotation_arg(rotation, dims=d)
        out = self._engine.rollout_batch(s, g, dt_, tau_, dur, rot, integ, iv, w)
        self._note_estimated_normal(rotation, self.demo_plane_normal)
        return self._trajectory(*out)

    def with_weights(self, weights: Any) -> Any:
        """A copy of this model with other kernel weights: the same demonstration, kernels,
        gains and backend (what policy search varies).

        Parameters
        ----------
        weights : array_like, shape (N, D)
            As :attr:`weights` (one row per kernel).

        Returns
        -------
        DMP
            A model of this class; this one is unchanged.
        """
        self._require_fit()
        w = v.as_weights(weights, "weights", (self._n_kernels, self._dims()))
        return self._with_engine(self._engine.with_weights(w))

    def start(
        self,
        start: Any,
        goal: Any,
        *,
        tau: float | None = None,
        rotation: RotationLike = "free",
        integrator: Integrator = "euler",
        initial_velocity: InitialVelocity = "zero",
        phase_stop: float = 0.0,
        goal_filter: float | None = None,
        obstacles: Any = None,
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
        DMPRunner or PositionRunner
            The runner of the backend (the compiled one does not allocate per step).
        """
        d = self._dims()
        tau_, integ, iv = self._start_options(tau, integrator, initial_velocity)
        run = self._engine.start(
            v.as_vector(start, "start", d),
            v.as_vector(goal, "goal", d),
            tau_,
            rotation_arg(rotation, dims=d),
            integ,
            iv,
            phase_stop=v.non_negative(phase_stop, "phase_stop"),
            goal_filter=v.optional_positive(goal_filter, "goal_filter"),
            obstacles=obstacle_arg(obstacles),
        )
        self._note_estimated_normal(rotation, self.demo_plane_normal)
        return run


class PositionDMP(DMP):
    """A position DMP: a :class:`DMP` of a point in 3-D space (D = 3), with every way of
    choosing ``R_g`` the paper describes: ``rotation="free"`` (eq. 20), ``Workbench(normal)``
    (eqs. 22-23), ``Planar(exec_normal, demo_normal=None)`` (eq. 21) or a (3, 3) matrix.

    The methods are those of :class:`DMP`, with shapes (T, 3) and (3,); rollouts are
    :class:`PositionTrajectory` and runners ``PositionRunner``.

    Parameters
    ----------
    n_kernels : int, default 100
        Number of Gaussian kernels N >= 2, centres equally spaced in time (math.md §2).
    alpha_z, beta_z : float, default 80, 20
        Transformation-system gains (``alpha_z = 4 beta_z`` is critically damped).
    alpha_x : float, default 4.61
        Phase decay: ``x`` falls to ``exp(-alpha_x) ~ 0.01`` over the demonstration.
    formulation : {"original", "bio", "global"}, default "global"
        ``original``: Ijspeert et al. 2013, forcing scaled per axis by ``diag(g - y0)``
        (eqs. 1, 4). ``bio``: Hoffmann et al. 2009 (eqs. 5, 6). ``global``: Koutras & Doulgeri
        2020, forcing scaled by ``s_g R_g`` (eqs. 12, 16), the shape kept globally.
    train : {"lwr", "ls"}, default "lwr"
        Locally weighted regression (the paper's) or least squares (math.md §6).
    ridge : float, default 0
        Ridge regularisation lambda >= 0 for ``train="ls"``.
    kernel_width : float, default 1
        Scales every kernel's standard deviation (kappa of math.md §2).
    backend : {"rust", "numpy"}, default "rust"
        The compiled core, or the pure-NumPy reference (slow; for checking).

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


class OrientationDMP(_DMPBase):
    """A unit-quaternion orientation DMP (math.md §4, 6, 7); quaternions are ``w, x, y, z``.

    The demonstration may contain sign flips (they are removed); it may turn more than half a
    turn (the long way is kept by ``branch="demo"``).

    Parameters
    ----------
    n_kernels : int, default 100
        Number of Gaussian kernels N >= 2, centres equally spaced in time (math.md §2).
    alpha_z, beta_z : float, default 80, 20
        Transformation-system gains (``alpha_z = 4 beta_z`` is critically damped).
    alpha_x : float, default 4.61
        Phase decay: ``x`` falls to ``exp(-alpha_x) ~ 0.01`` over the demonstration.
    formulation : {"original", "bio", "global"}, default "global"
        ``original``: Ijspeert et al. 2013, forcing scaled per axis by ``diag(g - y0)``
        (eqs. 1, 4). ``bio``: Hoffmann et al. 2009 (eqs. 5, 6). ``global``: Koutras & Doulgeri
        2020, forcing scaled by ``s_g R_g`` (eqs. 12, 16), the shape kept globally.
    train : {"lwr", "ls"}, default "lwr"
        Locally weighted regression (the paper's) or least squares (math.md §6).
    ridge : float, default 0
        Ridge regularisation lambda >= 0 for ``train="ls"``.
    kernel_width : float, default 1
        Scales every kernel's standard deviation (kappa of math.md §2).
    backend : {"rust", "numpy"}, default "rust"
        The compiled core, or the pure-NumPy reference (slow; for checking).
    """

    _engine_name = "OrientationEngine"

    def fit(self, t: Any, q: Any, tau: float | None = None) -> OrientationDMP:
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

        Notes
        -----
        The model is replaced only by a successful fit: if the demonstration is refused, or a
        :class:`DMPWarning` is turned into an exception (``warnings.simplefilter("error")``),
        the model keeps its previous state, fitted or not.

        With the Rust backend the arrays are read in place, without a copy (when they already
        are float64 and C-contiguous), while the GIL is released: they must not be modified by
        another thread during the call.
        """
        t = v.as_times(t)
        q = v.as_quats(q, "q", t.shape[0])
        tau_d = v.optional_positive(tau, "tau")
        engine, messages = self._fresh_fit(lambda e: e.fit(t, q, tau_d))
        self._warn(messages)
        self._engine = engine
        return self

    @property
    def demo_start(self) -> np.ndarray:
        """The demonstration's first quaternion (normalised), shape (4,), ``w, x, y, z``."""
        return np.asarray(self._engine.demo_start)

    @property
    def demo_goal(self) -> np.ndarray:
        """The demonstration's last quaternion (sign-continuous with the first), shape (4,)."""
        return np.asarray(self._engine.demo_goal)

    @property
    def demo_initial_error(self) -> np.ndarray:
        """``e_Q,0,d``, the demo's initial orientation error (rotation vector), shape (3,)."""
        return np.asarray(self._engine.demo_initial_error)

    def rollout(
        self,
        q_start: Any,
        q_goal: Any,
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
        dt_, tau_, dur, integ, iv = self._exec(dt, tau, duration, integrator, initial_velocity)
        self._warn_long(dt_, tau_, dur)
        out = self._engine.rollout(
            v.as_quat(q_start, "q_start"),
            v.as_quat(q_goal, "q_goal"),
            dt_,
            tau_,
            dur,
            rotation_arg(rotation),
            integ,
            iv,
            v.option(branch, "branch", BRANCHES),
        )
        self._note_estimated_normal(rotation, None)
        return OrientationTrajectory(*out)

    def rollout_batch(
        self,
        q_starts: Any,
        q_goals: Any,
        dt: float = 0.002,
        *,
        tau: float | None = None,
        rotation: RotationLike = "free",
        integrator: Integrator = "euler",
        duration: float | None = None,
        initial_velocity: InitialVelocity = "zero",
        branch: Branch = "demo",
        weights: Any = None,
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
        dt_, tau_, dur, integ, iv = self._exec(dt, tau, duration, integrator, initial_velocity)
        self._warn_long(dt_, tau_, dur)
        w = None
        if weights is not None:
            w = v.as_weights(weights, "weights", (-1, self._n_kernels, 3))
        a, b = v.batch_items(
            q_starts,
            q_goals,
            ("q_starts", "q_goals"),
            v.as_quat,
            v.as_quats,
            None if w is None else w.shape[0],
        )
        out = self._engine.rollout_batch(
            a,
            b,
            dt_,
            tau_,
            dur,
            rotation_arg(rotation),
            integ,
            iv,
            v.option(branch, "branch", BRANCHES),
            w,
        )
        self._note_estimated_normal(rotation, None)
        return OrientationTrajectory(*out)

    def with_weights(self, weights: Any) -> OrientationDMP:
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
        w = v.as_weights(weights, "weights", (self._n_kernels, 3))
        return self._with_engine(self._engine.with_weights(w))  # type: ignore[no-any-return]

    def start(
        self,
        q_start: Any,
        q_goal: Any,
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
        tau_, integ, iv = self._start_options(tau, integrator, initial_velocity)
        run = self._engine.start(
            v.as_quat(q_start, "q_start"),
            v.as_quat(q_goal, "q_goal"),
            tau_,
            rotation_arg(rotation),
            integ,
            iv,
            v.option(branch, "branch", BRANCHES),
            phase_stop=v.non_negative(phase_stop, "phase_stop"),
            goal_filter=v.optional_positive(goal_filter, "goal_filter"),
        )
        self._note_estimated_normal(rotation, None)
        return run


def _pair(rotation: Any) -> tuple[Any, Any]:
    if isinstance(rotation, tuple) and len(rotation) == 2:
        return rotation[0], rotation[1]
    return rotation, rotation


class CartesianDMP(_DMPBase):
    """Position and orientation DMPs sharing one phase, one tau and one time grid.

    The paper's Cartesian DMP. ``rotation=`` is one spec for both parts or a pair
    ``(position_rotation, orientation_rotation)``; for orientation the directions live in
    rotation-vector space (math.md §5).

    Parameters
    ----------
    n_kernels : int, default 100
        Number of Gaussian kernels N >= 2, centres equally spaced in time (math.md §2).
    alpha_z, beta_z : float, default 80, 20
        Transformation-system gains (``alpha_z = 4 beta_z`` is critically damped).
    alpha_x : float, default 4.61
        Phase decay: ``x`` falls to ``exp(-alpha_x) ~ 0.01`` over the demonstration.
    formulation : {"original", "bio", "global"}, default "global"
        ``original``: Ijspeert et al. 2013, forcing scaled per axis by ``diag(g - y0)``
        (eqs. 1, 4). ``bio``: Hoffmann et al. 2009 (eqs. 5, 6). ``global``: Koutras & Doulgeri
        2020, forcing scaled by ``s_g R_g`` (eqs. 12, 16), the shape kept globally.
    train : {"lwr", "ls"}, default "lwr"
        Locally weighted regression (the paper's) or least squares (math.md §6).
    ridge : float, default 0
        Ridge regularisation lambda >= 0 for ``train="ls"``.
    kernel_width : float, default 1
        Scales every kernel's standard deviation (kappa of math.md §2).
    backend : {"rust", "numpy"}, default "rust"
        The compiled core, or the pure-NumPy reference (slow; for checking).
    """

    _engine_name = "CartesianEngine"

    def _part(self) -> Any:
        return self._engine.position

    @property
    def demo_start(self) -> tuple[np.ndarray, np.ndarray]:
        """The demonstration's start: position (3,) and quaternion (4,), ``w, x, y, z``."""
        e = self._engine
        return np.asarray(e.position.demo_start), np.asarray(e.orientation.demo_start)

    @property
    def demo_goal(self) -> tuple[np.ndarray, np.ndarray]:
        """The demonstration's goal: position (3,) and quaternion (4,) (sign-continuous with
        the start)."""
        e = self._engine
        return np.asarray(e.position.demo_goal), np.asarray(e.orientation.demo_goal)

    @property
    def demo_plane_normal(self) -> np.ndarray | None:
        """The position demonstration's plane normal that ``Planar`` uses when no
        ``demo_normal`` is given, shape (3,), or None (see :attr:`DMP.demo_plane_normal`)."""
        n = self._engine.position.demo_plane_normal
        return None if n is None else np.asarray(n)

    @property
    def demo_initial_error(self) -> np.ndarray:
        """``e_Q,0,d`` of the orientation part (rotation vector, rad), shape (3,)."""
        return np.asarray(self._engine.orientation.demo_initial_error)

    @property
    def orientation_weights(self) -> np.ndarray:
        """The orientation part's weights, shape (N, 3) (``weights`` are the position's)."""
        return np.asarray(self._engine.orientation.weights)

    def with_weights(self, position: Any = None, orientation: Any = None) -> CartesianDMP:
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
        n = self._n_kernels
        p = None if position is None else v.as_weights(position, "position", (n, 3))
        o = None if orientation is None else v.as_weights(orientation, "orientation", (n, 3))
        return self._with_engine(self._engine.with_weights(p, o))  # type: ignore[no-any-return]

    def fit(
        self,
        t: Any,
        y: Any,
        q: Any,
        y_dot: Any = None,
        y_ddot: Any = None,
        tau: float | None = None,
    ) -> CartesianDMP:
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

        Notes
        -----
        The model is replaced only by a successful fit: if the demonstration is refused, or a
        :class:`DMPWarning` is turned into an exception (``warnings.simplefilter("error")``),
        the model keeps its previous state, fitted or not.

        With the Rust backend the arrays are read in place, without a copy (when they already
        are float64 and C-contiguous), while the GIL is released: they must not be modified by
        another thread during the call.
        """
        t = v.as_times(t)
        n = t.shape[0]
        y = v.as_rows(y, "y", 3, n)
        q = v.as_quats(q, "q", n)
        yd = None if y_dot is None else v.as_rows(y_dot, "y_dot", 3, n)
        ydd = None if y_ddot is None else v.as_rows(y_ddot, "y_ddot", 3, n)
        tau_d = v.optional_positive(tau, "tau")
        engine, messages = self._fresh_fit(lambda e: e.fit(t, y, q, yd, ydd, tau_d))
        self._warn(messages)
        self._engine = engine
        return self

    def fit_pqs(self, t: Any, pqs: Any, tau: float | None = None) -> CartesianDMP:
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
        start: Any,
        goal: Any,
        q_start: Any,
        q_goal: Any,
        dt: float = 0.002,
        *,
        tau: float | None = None,
        rotation: Any = "free",
        integrator: Integrator = "euler",
        duration: float | None = None,
        initial_velocity: InitialVelocity = "zero",
        branch: Branch = "demo",
        obstacles: Any = None,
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
        dt_, tau_, dur, integ, iv = self._exec(dt, tau, duration, integrator, initial_velocity)
        self._warn_long(dt_, tau_, dur)
        pr, orr = _pair(rotation)
        out = self._engine.rollout(
            v.as_vector(start, "start"),
            v.as_vector(goal, "goal"),
            v.as_quat(q_start, "q_start"),
            v.as_quat(q_goal, "q_goal"),
            dt_,
            tau_,
            dur,
            rotation_arg(pr, "rotation[0]"),
            rotation_arg(orr, "rotation[1]"),
            integ,
            iv,
            v.option(branch, "branch", BRANCHES),
            obstacles=obstacle_arg(obstacles),
        )
        self._note_pair(pr, orr)
        return CartesianTrajectory(*out)

    def rollout_batch(
        self,
        starts: Any,
        goals: Any,
        q_starts: Any,
        q_goals: Any,
        dt: float = 0.002,
        *,
        tau: float | None = None,
        rotation: Any = "free",
        integrator: Integrator = "euler",
        duration: float | None = None,
        initial_velocity: InitialVelocity = "zero",
        branch: Branch = "demo",
        weights: Any = None,
        orientation_weights: Any = None,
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
        dt_, tau_, dur, integ, iv = self._exec(dt, tau, duration, integrator, initial_velocity)
        self._warn_long(dt_, tau_, dur)
        n = self._n_kernels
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
        pr, orr = _pair(rotation)
        e = self._engine
        t, pos, vel, acc, phase = e.position.rollout_batch(
            s, g, dt_, tau_, dur, rotation_arg(pr, "rotation[0]"), integ, iv, wp
        )
        _, quat, omega, omega_dot, _, error = e.orientation.rollout_batch(
            qs,
            qg,
            dt_,
            tau_,
            dur,
            rotation_arg(orr, "rotation[1]"),
            integ,
            iv,
            v.option(branch, "branch", BRANCHES),
            wo,
        )
        self._note_pair(pr, orr)
        return CartesianTrajectory(t, pos, vel, acc, quat, omega, omega_dot, phase, error)

    def start(
        self,
        start: Any,
        goal: Any,
        q_start: Any,
        q_goal: Any,
        *,
        tau: float | None = None,
        rotation: Any = "free",
        integrator: Integrator = "euler",
        initial_velocity: InitialVelocity = "zero",
        branch: Branch = "demo",
        phase_stop: float = 0.0,
        goal_filter: float | None = None,
        obstacles: Any = None,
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
        tau_, integ, iv = self._start_options(tau, integrator, initial_velocity)
        pr, orr = _pair(rotation)
        run = self._engine.start(
            v.as_vector(start, "start"),
            v.as_vector(goal, "goal"),
            v.as_quat(q_start, "q_start"),
            v.as_quat(q_goal, "q_goal"),
            tau_,
            rotation_arg(pr, "rotation[0]"),
            rotation_arg(orr, "rotation[1]"),
            integ,
            iv,
            v.option(branch, "branch", BRANCHES),
            phase_stop=v.non_negative(phase_stop, "phase_stop"),
            goal_filter=v.optional_positive(goal_filter, "goal_filter"),
            obstacles=obstacle_arg(obstacles),
        )
        self._note_pair(pr, orr)
        return run

    def _note_pair(self, position: Any, orientation: Any) -> None:
        self._note_estimated_normal(position, self.demo_plane_normal, "rotation[0]")
        self._note_estimated_normal(orientation, None, "rotation[1]")


def model_from_json(text: str, backend: Backend = "rust") -> DMP | OrientationDMP | CartesianDMP:
    """The model a JSON document (FORMAT.md) describes, on ``backend``: the engine of the
    backend reads the document (the compiled core checks every file, for both backends), and
    the class is the document's ``kind``. :func:`dmpkit.loads` checks the text first."""
    engine = engines(backend).model_from_json(text)
    doc = json.loads(text)
    cls: type[_DMPBase] = _KINDS[doc["kind"]]
    return cls._from_engine(doc["params"], backend, engine)


_KINDS: dict[str, type[_DMPBase]] = {
    "position": PositionDMP,
    "orientation": OrientationDMP,
    "cartesian": CartesianDMP,
    "dmp": DMP,
}


def _restore(*args: Any) -> Any:
    """Pickle and copy support: rebuild a model from its JSON text.

    ``_restore(cls, text, backend)`` makes an instance of ``cls`` (a user subclass stays one,
    without calling its ``__init__``, as pickle does for plain objects); ``_restore(text,
    backend)`` is the form written by earlier versions.
    """
    if len(args) == 2:
        return model_from_json(*args)
    cls, text, backend = args
    model = model_from_json(text, backend)
    if type(model) is cls:
        return model
    if not (isinstance(cls, type) and issubclass(cls, type(model))):
        raise DMPError(
            f"pickle: the document holds a {type(model).__name__}, which cannot be restored as "
            f"a {getattr(cls, '__name__', v.show(cls))}"
        )
    out: Any = object.__new__(cls)  # as pickle does: no __init__, whose signature may differ
    out.__dict__.update(model.__dict__)
    return out
