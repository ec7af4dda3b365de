"""Point DMP engines, written from math.md §2, 3, 6, 7 and 10: a position
(:class:`PositionEngine`, 3-D) or a point of any dimension (:class:`DMPEngine`, e.g. joint
angles).

The three transformation systems of math.md §3 are written out one by one; they hold verbatim in any
dimension (math.md §3). This is the readable statement of docs/math.md and the oracle for
the tests.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np

from dmpkit._constants import GLOBAL_REFUSE_REL
from dmpkit._errors import DMPError

from . import _checks
from ._engine import (
    EngineBase,
    check_dt,
    check_duration,
    check_kernels,
    check_out,
    check_tau,
    check_time,
    obstacles_of,
    readonly,
    tau_demo_value,
)
from .basis import centers, forcing_term, phase, widths
from .closed_loop import (
    check_loop_options,
    fed_velocity,
    filtered_goal,
    obstacle_coupling,
    stopped_alpha_x,
)
from .integrate import step as integrate_step
from .rotation import demo_plane_normal, scaling_rotation, scaling_rotation_nd
from .train import gradient, position_targets, weights

__all__ = ["DMPEngine", "DMPRunner", "PositionEngine", "PositionRunner"]


class _PositionLaw:
    """``τż`` of math.md §3 for one start and goal, with what math.md §7 fixes at the start.

    ``s_g``, ``R_g`` and ``diag(g − y₀)`` are computed here once; the global refusal of math.md §7
    (``||g − y₀|| <= GLOBAL_REFUSE_REL·||Δ||``) is raised here.
    """

    def __init__(self, engine: PositionEngine, fit, start, goal, rotation):
        self.formulation = engine.formulation
        self.alpha_z = engine.alpha_z
        self.beta_z = engine.beta_z
        self.w = fit.weights
        self.c = fit.centers
        self.h = fit.widths
        d = fit.start.shape[0]
        self.y0 = _checks.as_array("start", start, (d,))
        self.g = _checks.as_array("goal", goal, (d,))
        delta_d = fit.goal - fit.start  # g_d − y₀,d
        if self.formulation == "original":
            self.dg = self.g - self.y0  # diag(g − y₀)
            self.z0_map = np.diag(self.dg / delta_d)  # S_g = diag(g − y₀) diag(g_d − y₀,d)⁻¹
        elif self.formulation == "bio":
            self.z0_map = np.eye(d)
        elif self.formulation == "global":
            delta = self.g - self.y0
            norm = _checks.scaled_norm(delta)
            norm_d = _checks.scaled_norm(delta_d)
            if norm <= GLOBAL_REFUSE_REL * norm_d:
                raise _checks.DegenerateExecution(
                    "formulation='global' cannot execute with goal == start: ||goal - start|| = "
                    f"{norm!r} <= {GLOBAL_REFUSE_REL}·||g_d - y0_d|| = "
                    f"{GLOBAL_REFUSE_REL * norm_d!r}, so the direction n = (g - y0)/||g - y0|| "
                    "of the scaling rotation is undefined; move the goal away from the start"
                )
            self.s_g = norm / norm_d  # eq. 13
            if d == 3:
                self.r_g = scaling_rotation(
                    delta_d / norm_d, delta / norm, rotation, fit.plane_normal
                )
            else:  # math.md §5, any dimension
                self.r_g = scaling_rotation_nd(delta_d / norm_d, delta / norm, rotation)
            self.z0_map = self.s_g * self.r_g
        self.z0_demo = fit.tau_demo * fit.initial_velocity

    def rhs(self, y: np.ndarray, z: np.ndarray, x: float) -> np.ndarray:
        """``τż`` at state ``(y, z, x)`` (math.md §3 table)."""
        az, bz, g, y0 = self.alpha_z, self.beta_z, self.g, self.y0
        f = forcing_term(x, self.w, self.c, self.h)
        if self.formulation == "original":  # eq. 1
            return az * (bz * (g - y) - z) + self.dg * f
        if self.formulation == "bio":  # eq. 5
            return az * (bz * (g - y) - z) + az * bz * (-(g - y0) * x + f)
        # global, eq. 12
        return az * (bz * (g - y) - z) + self.s_g * (self.r_g @ f)

    def initial_z(self, mode: str) -> np.ndarray:
        """math.md §7 start state: ``z₀ = 0`` or ``M τ_d ẏ_d(t₀)``."""
        if mode == "zero":
            return np.zeros(self.y0.shape[0])
        return self.z0_map @ self.z0_demo


class PositionEngine(EngineBase):
    """Reference position DMP (math.md §2, 3, 6, 7): a point in 3-D space.

    Parameters
    ----------
    n_kernels : int
        Number of kernels ``N >= 2``.
    alpha_z, beta_z, alpha_x : float
        Gains of the transformation and canonical systems (> 0).
    formulation : {"original", "bio", "global"}
    train : {"lwr", "ls"}
    ridge : float
        Ridge ``λ >= 0`` of ``ls``.
    kernel_width : float
        ``κ > 0`` scaling the kernels' standard deviation.
    """

    #: The model file's ``kind`` of this engine (FORMAT.md).
    _DOC_KIND = "position"

    _fit_call = "fit(t, y)"
    #: The dimension D of the points (None: any, fixed by the demonstration).
    _dims: int | None = 3
    #: The runner class :meth:`start` returns (set below, after the runners are defined).
    _runner_class: type[PositionRunner]

    @property
    def n_dims(self) -> int | None:
        """D: 3 for positions; the demonstration's for a DMP of any dimension (None unfitted)."""
        if self._fit is not None:
            return int(self._fit.start.shape[0])
        return self._dims

    def _points(self, name: str, v, rows: int) -> np.ndarray:
        """``v`` checked to have shape ``(rows, D)`` (``rows = -1``: any number)."""
        return _checks.as_array(name, v, (rows, self._fitted().start.shape[0]))

    def fit(self, t, y, y_dot=None, y_ddot=None, tau_demo=None) -> list[str]:
        """Learn the weights from a demonstration (math.md §6).

        Parameters
        ----------
        t : array_like, shape (T,)
            Strictly increasing times, ``T >= 3``.
        y : array_like, shape (T, 3)
            Positions.
        y_dot, y_ddot : array_like, shape (T, 3), optional
            Velocities and accelerations; by default ``ẏ = D(y)``, ``ÿ = D(ẏ)``.
        tau_demo : float, optional
            ``τ_d``, default ``T_d = t_last − t_0``.

        Returns
        -------
        list of str
            Warnings (e.g. a nearly zero coordinate of ``g_d − y₀,d`` for ``original``).
        """
        t = check_time(t)
        n_samples = t.shape[0]
        y = _checks.as_array("y", y, (n_samples, -1 if self._dims is None else self._dims))
        d = y.shape[1]
        if d < 1:
            raise DMPError(f"y: expected shape (T, D) with D >= 1, got {y.shape}")
        _checks.fit_memory(n_samples, self.n_kernels, self.train, self.ridge, dims=d)
        duration = float(t[-1] - t[0])
        tau_d = tau_demo_value(tau_demo, duration)
        yd = gradient(y, t) if y_dot is None else _checks.as_array("y_dot", y_dot, (n_samples, d))
        if y_ddot is None:
            ydd = gradient(yd, t)
        else:
            ydd = _checks.as_array("y_ddot", y_ddot, (n_samples, d))
        x = phase(t, float(t[0]), self.alpha_x, tau_d)
        fd, warnings = position_targets(
            self.formulation, y, yd, ydd, x, tau_d, self.alpha_z, self.beta_z
        )
        c = centers(self.n_kernels, self.alpha_x, duration, tau_d)
        h = widths(c, self.kernel_width)
        check_kernels(c, h, self.n_kernels, self.kernel_width, self.alpha_x)
        what = "position" if type(self)._dims == 3 else "demonstrated"  # the core's words
        w, ls_warnings = weights(self.train, x, fd, c, h, self.ridge, what)
        warnings += ls_warnings
        normal = demo_plane_normal(y) if d == 3 else None  # a plane in space: 3-D only
        self._fit = SimpleNamespace(
            weights=readonly(w),
            centers=readonly(c),
            widths=readonly(h),
            tau_demo=tau_d,
            duration_demo=duration,
            start=readonly(y[0]),
            goal=readonly(y[-1]),
            initial_velocity=readonly(yd[0]),
            plane_normal=None if normal is None else readonly(normal),
        )
        return warnings

    @property
    def demo_start(self) -> np.ndarray:
        """``y₀,d``, shape (D,)."""
        return self._fitted().start

    @property
    def demo_goal(self) -> np.ndarray:
        """``g_d``, shape (D,)."""
        return self._fitted().goal

    def rollout(self, start, goal, options):
        """Integrate from ``start`` to ``goal`` on the grid ``t_k = k dt``, ``k = 0..K`` (math.md
        §7), with the options of ``options`` (an ``ExecOptions``).

        Returns
        -------
        t : numpy.ndarray, shape (K+1,)
        pos, vel, acc : numpy.ndarray, shape (K+1, D)
            ``y_k``, ``z_k/τ``, ``r_k/τ²``.
        phase : numpy.ndarray, shape (K+1,)
        """
        fit = self._fitted()
        d = fit.start.shape[0]
        # the compiled core's order of checks: the points, then the time grid, then the memory
        start = _checks.as_array("start", start, (d,))
        goal = _checks.as_array("goal", goal, (d,))
        dt = check_dt(options.dt)
        tau = check_tau(options.tau, fit.tau_demo)
        duration = check_duration(options.duration)
        k_steps = _checks.time_grid_size(fit.duration_demo, fit.tau_demo, dt, tau, duration)
        _checks.stable_step(
            self.alpha_z,
            self.beta_z,
            options.integrator,
            dt,
            tau,
            _checks.obstacle_gain(obstacles_of(options)),
        )
        _checks.execution_memory(1, d, self.formulation, False)
        state = _checks.execution_values(d, self.formulation, False)
        _checks.output_memory(1, k_steps + 1, 3 * d, 2, state)
        runner = self._runner(start, goal, options, closed_loop=False)
        return _run(runner, dt, k_steps)

    def rollout_batch(self, starts, goals, options, weights=None):
        """:meth:`rollout` for each of ``starts (B, D)``, ``goals (B, D)``, stacked; item ``b``
        with the weights ``weights[b]`` when ``weights (B, N, D)`` is given.

        Returns ``(t (K+1,), pos (B, K+1, D), vel, acc, phase (K+1,))``.
        """
        starts = self._points("starts", starts, -1)
        goals = self._points("goals", goals, starts.shape[0])
        d = starts.shape[1]
        engines = self._weight_copies(weights, starts.shape[0])
        fit = self._fitted()
        dt = check_dt(options.dt)
        tau_v = check_tau(options.tau, fit.tau_demo)
        dur = check_duration(options.duration)
        k_steps = _checks.time_grid_size(fit.duration_demo, fit.tau_demo, dt, tau_v, dur)
        nb = starts.shape[0]
        _checks.execution_memory(nb, d, self.formulation, False)
        state = _checks.execution_values(d, self.formulation, False)
        _checks.output_memory(nb, k_steps + 1, 3 * d, 2, state)
        t = np.arange(k_steps + 1) * dt
        ph = fit_phase_grid(self.alpha_x, tau_v, dt, k_steps)
        pos = np.empty((starts.shape[0], k_steps + 1, d))
        vel = np.empty_like(pos)
        acc = np.empty_like(pos)
        for b in range(starts.shape[0]):
            t, pos[b], vel[b], acc[b], ph = engines[b].rollout(starts[b], goals[b], options)
        return t, pos, vel, acc, ph

    def start(self, start, goal, options) -> PositionRunner:
        """A runner at the math.md §7 start state, with the options of ``options``."""
        _checks.execution_memory(1, self._fitted().start.shape[0], self.formulation, True)
        return self._runner(start, goal, options, closed_loop=True)

    def _runner(self, start, goal, options, closed_loop: bool) -> PositionRunner:
        """A runner from ``start`` to ``goal``; a rollout's (``closed_loop=False``) takes the
        obstacles of ``options`` but not a runner's phase stopping and goal filter."""
        fit = self._fitted()
        return self._runner_class(
            self,
            start,
            goal,
            check_tau(options.tau, fit.tau_demo),
            options.rotation,
            _checks.integrator(options.integrator),
            _checks.initial_velocity(options.initial_velocity),
            options.phase_stop if closed_loop else 0.0,
            options.goal_filter if closed_loop else None,
            obstacles_of(options),
        )


def fit_phase_grid(alpha_x: float, tau: float, dt: float, k_steps: int) -> np.ndarray:
    """Phase samples ``x_k`` as the integrator produces them (``x ← x e^{−α_x dt/τ}``)."""
    out = np.empty(k_steps + 1)
    x = 1.0
    factor = math.exp(-alpha_x * dt / tau)
    for k in range(k_steps + 1):
        out[k] = x
        x = x * factor
    return out


def _run(runner, dt: float, k_steps: int):
    """Sample a fresh position runner on ``k = 0..K``."""
    t = np.arange(k_steps + 1) * dt
    pos = np.empty((k_steps + 1, runner.n_dims))
    vel = np.empty_like(pos)
    acc = np.empty_like(pos)
    ph = np.empty(k_steps + 1)
    for k in range(k_steps + 1):
        if k > 0:
            runner.step(dt)
        pos[k] = runner.pos
        vel[k] = runner.vel
        acc[k] = runner.acc
        ph[k] = runner.phase
    _checks.finite_output((pos, vel, acc), dt)
    return t, pos, vel, acc, ph


class PositionRunner:
    """Step-by-step execution of a :class:`PositionEngine` (math.md §7).

    State ``(y, z, x, t)``; the properties report the current sample as :meth:`rollout` does.
    """

    def __init__(
        self,
        engine,
        start,
        goal,
        tau,
        rotation,
        integrator,
        initial_velocity,
        phase_stop=0.0,
        goal_filter=None,
        obstacles=None,
    ):
        self._engine = engine
        self._fit = engine._fitted()  # a snapshot: refitting the engine does not affect a runner
        d = self._fit.start.shape[0]
        self._phase_stop, self._goal_filter, self._obstacles = check_loop_options(
            phase_stop, goal_filter, obstacles, d
        )
        self._law = _PositionLaw(engine, self._fit, start, goal, rotation)
        self._goal_cmd = self._law.g.copy()
        # the goal filter's state: the goal in use, but while it passes the start under global
        # (no law there: the last one stays in use)
        self._filtered = self._law.g.copy()
        self._c = np.zeros(d)  # the coupling held over the last step (math.md §11)
        self._rotation = rotation
        self._tau = tau
        self._alpha_x = engine.alpha_x
        self._integrator = integrator
        self._y = self._law.y0.copy()
        self._z = self._law.initial_z(initial_velocity)
        self._x = 1.0
        self._t = 0.0
        _checks.finite_state(
            self._law.rhs, self._y, self._z, 1.0, _checks.OVERFLOW_AT_START, tau=self._tau
        )

    def _check_stable(self, dt: float) -> None:
        if dt != getattr(self, "_stable_dt", None):  # checked once per step size
            eng = self._engine
            _checks.stable_step(
                eng.alpha_z,
                eng.beta_z,
                self._integrator,
                dt,
                self._tau,
                _checks.obstacle_gain(self._obstacles),
            )
            self._stable_dt = dt

    def step(self, dt, y=None, yd=None, actual=None, coupling=None) -> None:
        """Advance the state by ``dt > 0`` with the selected integrator (math.md §7), in a
        closed loop when given (math.md §11): from the measured ``y``, ``yd``; with phase
        stopping driven by ``actual``; with ``coupling`` (and the obstacles') added to ``τż``,
        held over the step; then the filtered goal moves toward the commanded one."""
        self._step(dt, y, yd, actual, coupling, None)

    def _step(self, dt, y, yd, actual, coupling, stop_error2) -> None:
        """:meth:`step`; ``stop_error2`` (a Cartesian runner's squared error of both parts)
        replaces the error of ``actual`` in phase stopping when it is not None."""
        d = self.n_dims
        vecs = {}
        for name, val in (("y", y), ("yd", yd), ("actual", actual), ("coupling", coupling)):
            vecs[name] = None if val is None else _checks.as_array(name, val, (d,))
        dt = check_dt(dt)
        self._check_stable(dt)
        law_next = filtered = None
        if self._goal_filter is not None and np.any(self._filtered != self._goal_cmd):
            filtered = filtered_goal(
                self._filtered, self._goal_cmd, self._goal_filter, dt, self._tau
            )
            try:
                law_next = _PositionLaw(
                    self._engine, self._fit, self._law.y0, filtered, self._rotation
                )
            except _checks.DegenerateExecution:
                law_next = None  # the filtered goal is at the start: the law in use stays
        y0 = self._y if vecs["y"] is None else vecs["y"]
        z0 = self._z if vecs["yd"] is None else fed_velocity(self._z, vecs["yd"], self._tau)
        c = np.zeros(d) if vecs["coupling"] is None else vecs["coupling"]
        if self._obstacles is not None:
            c = c + obstacle_coupling(y0, z0, self._obstacles)
        alpha_x = self._alpha_x
        if stop_error2 is not None:  # a Cartesian runner's error of both parts
            alpha_x = stopped_alpha_x(alpha_x, self._phase_stop, stop_error2)
        elif self._phase_stop > 0.0 and vecs["actual"] is not None:
            err = vecs["actual"] - y0
            alpha_x = stopped_alpha_x(alpha_x, self._phase_stop, float(err @ err))
        law = self._law

        def rhs(yy, zz, xx):
            return law.rhs(yy, zz, xx) + c

        y1, z1, x1 = integrate_step(rhs, y0, z0, self._x, dt, self._tau, alpha_x, self._integrator)
        _checks.finite_state(rhs, y1, z1, x1, tau=self._tau)
        if law_next is not None:
            _checks.finite_state(
                lambda yy, zz, xx: law_next.rhs(yy, zz, xx) + c,
                y1,
                z1,
                x1,
                _checks.OVERFLOW_AT_GOAL,
                tau=self._tau,
            )
            self._law = law_next
        if filtered is not None:
            self._filtered = filtered
        self._y, self._z, self._x, self._c = y1, z1, x1, c
        self._t += dt

    @property
    def n_dims(self) -> int:
        """D."""
        return int(self._y.shape[0])

    def step_into(self, dt, out, y=None, yd=None, actual=None, coupling=None) -> None:
        """:meth:`step`, then write ``pos, vel, acc (D each), phase`` into ``out (3D+1,)``."""
        d = self.n_dims
        check_out(out, 3 * d + 1)
        self.step(dt, y, yd, actual, coupling)
        out[0:d] = self.pos
        out[d : 2 * d] = self.vel
        out[2 * d : 3 * d] = self.acc
        out[3 * d] = self.phase

    def set_goal(self, goal) -> None:
        """Change the goal (math.md §7 "Goal change").

        What is fixed at the start is recomputed as a fresh start from the original start to the
        new goal; the state ``(y, z, x)`` is kept (positions are absolute). With a goal filter
        (math.md §11) only the commanded goal changes; the goal in use follows it step by step.
        """
        law = self._prepare_goal(goal)
        if self._goal_filter is None:
            self._apply_goal(law)
            self._filtered = law.g.copy()
        self._goal_cmd = law.g.copy()

    def _prepare_goal(self, goal):
        """The law for a new goal, computed without changing the runner."""
        law = _PositionLaw(self._engine, self._fit, self._law.y0, goal, self._rotation)
        if self._goal_filter is None:
            c = self._c
            _checks.finite_state(
                lambda y, z, x: law.rhs(y, z, x) + c,
                self._y,
                self._z,
                self._x,
                _checks.OVERFLOW_AT_GOAL,
                tau=self._tau,
            )
        return law

    def _apply_goal(self, law) -> None:
        self._law = law

    @property
    def pos(self) -> np.ndarray:
        """``y``, shape (D,)."""
        return self._y.copy()

    @property
    def vel(self) -> np.ndarray:
        """``z/τ``, shape (D,)."""
        return self._z / self._tau

    @property
    def acc(self) -> np.ndarray:
        """``(r(y, z, x) + C)/τ²``, shape (D,), ``C`` the coupling held over the last step."""
        return (self._law.rhs(self._y, self._z, self._x) + self._c) / self._tau**2

    @property
    def phase(self) -> float:
        return self._x

    @property
    def t(self) -> float:
        return self._t

    @property
    def goal(self) -> np.ndarray:
        """The commanded goal (the last ``set_goal``, or the start's), shape (D,)."""
        return self._goal_cmd.copy()

    @property
    def current_goal(self) -> np.ndarray:
        """The goal the system uses now (the filtered one with a goal filter), shape (D,)."""
        return self._law.g.copy()

    @property
    def tau(self) -> float:
        """Temporal scaling ``τ``."""
        return self._tau

    def __repr__(self) -> str:
        return (
            f"{type(self).__name__}(D={self.n_dims}, t={self._t} s, phase={self._x:.4f}, "
            f"goal={self._goal_cmd.tolist()})"
        )


class DMPRunner(PositionRunner):
    """Step-by-step execution of a :class:`DMPEngine` (math.md §7, 10)."""


class DMPEngine(PositionEngine):
    """Reference DMP of a point of any dimension D >= 1, fixed by the demonstration
    (math.md §3).

    The laws of math.md §3 hold verbatim with ``y, z, g, w_i`` in R^D; ``global``'s ``R_g`` is the
    rotation in the plane of ``n_d`` and ``n`` (math.md §5), and in 3-D every
    mode of the 3-D rotations.
    """

    #: The model file's ``kind`` of this engine (FORMAT.md).
    _DOC_KIND = "dmp"

    _dims = None
    _runner_class = DMPRunner


PositionEngine._runner_class = PositionRunner
