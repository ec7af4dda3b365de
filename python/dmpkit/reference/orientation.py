"""Orientation DMP engine (unit quaternions), written from math.md §1, 2, 4, 6 and 7.

The three transformation systems of math.md §4 are written out one by one in the orientation error
``e_Q = 2 log(Q_g' ⊗ Q̄)`` — deliberately not rewritten in the position form the Rust core uses.
This is the readable statement of docs/math.md and the oracle for the tests.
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
    readonly,
    tau_demo_value,
)
from .basis import centers, forcing_term, phase, widths
from .closed_loop import check_loop_options, fed_velocity, rotation_angle, stopped_alpha_x
from .integrate import step as integrate_step
from .position import fit_phase_grid
from .rotation import demo_plane_normal, scaling_rotation
from .so3 import (
    demo_error_branch,
    jl_inv,
    make_sign_continuous,
    omega_dot_from,
    omega_from,
    quat_conj,
    quat_exp,
    quat_log,
    quat_mul,
)
from .train import gradient, orientation_targets, weights

__all__ = ["OrientationEngine", "OrientationRunner"]


def goal_sign(q_goal: np.ndarray, q_start: np.ndarray, e0d_norm: float, branch: str) -> float:
    """``σ = ±1`` of math.md §7 "Orientation sign and branch".

    The scalar part of ``σ Q_g ⊗ Q̄₀`` is made non-negative (short way) or non-positive (long
    way); ``branch="demo"`` takes the short way when ``||e_Q,0,d|| <= π``. When the scalar part
    is exactly 0 both signs qualify and ``σ = +1``. When ``Q_g = ±Q₀`` exactly (vector part 0)
    there is no axis for a long way: ``σ`` keeps ``Q(0) = Q₀`` in the caller's sign (a nearly
    equal goal has an axis given only by round-off; the rule is applied as written).
    """
    p = quat_mul(q_goal, quat_conj(q_start))
    pw = float(p[0])
    if branch == "long":
        long_way = True
    elif branch == "short":
        long_way = False
    else:  # "demo"
        long_way = e0d_norm > math.pi
    if long_way and np.any(p[1:] != 0.0):
        return 1.0 if pw <= 0.0 else -1.0
    return 1.0 if pw >= 0.0 else -1.0


class _OrientationLaw:
    """``τż`` of math.md §4 for one start and goal, with what math.md §7 fixes at the start."""

    def __init__(self, engine: OrientationEngine, fit, q_start, q_goal, rotation, branch):
        self.formulation = engine.formulation
        self.alpha_z = engine.alpha_z
        self.beta_z = engine.beta_z
        self.w = fit.weights
        self.c = fit.centers
        self.h = fit.widths
        self.q0 = _checks.as_quaternion("q_start", q_start)
        self.qg = _checks.as_quaternion("q_goal", q_goal)
        e0d = fit.initial_error  # e_Q,0,d
        norm_d = _checks.scaled_norm(e0d)
        self.sigma = goal_sign(self.qg, self.q0, norm_d, branch)
        self.qg_prime = self.sigma * self.qg  # Q_g' = σ Q_g
        self.e0 = 2.0 * quat_log(quat_mul(self.qg_prime, quat_conj(self.q0)))  # e_Q,0
        if self.formulation == "original":
            # diag(e_Q,0); z₀ map diag(e_Q,0) diag(e_Q,0,d)⁻¹
            self.z0_map = np.diag(self.e0 / e0d)
        elif self.formulation == "bio":
            self.z0_map = np.eye(3)
        elif self.formulation == "global":
            norm = _checks.scaled_norm(self.e0)
            if norm <= GLOBAL_REFUSE_REL * norm_d:
                raise _checks.DegenerateExecution(
                    "formulation='global' cannot execute with q_goal == q_start: ||e_Q,0|| = "
                    f"{norm!r} <= {GLOBAL_REFUSE_REL}·||e_Q,0,d|| = "
                    f"{GLOBAL_REFUSE_REL * norm_d!r}, "
                    "so the direction of the scaling rotation is undefined; choose a goal "
                    "orientation that differs from the start"
                )
            self.s_g = norm / norm_d  # eq. 17
            self.r_g = scaling_rotation(e0d / norm_d, self.e0 / norm, rotation, fit.plane_normal)
            self.z0_map = self.s_g * self.r_g
        self.z0_demo = fit.tau_demo * fit.initial_velocity

    def rhs(self, e: np.ndarray, z: np.ndarray, x: float) -> np.ndarray:
        """``τż`` at state ``(e_Q, z, x)`` (math.md §4 table)."""
        az, bz, e0 = self.alpha_z, self.beta_z, self.e0
        f = forcing_term(x, self.w, self.c, self.h)
        if self.formulation == "original":  # eq. 4
            return -az * (bz * e + z) + e0 * f
        if self.formulation == "bio":  # eq. 6
            return -az * (bz * e + z) + az * bz * (e0 * x + f)
        # global, eq. 16
        return -az * (bz * e + z) + self.s_g * (self.r_g @ f)

    def initial_z(self, mode: str) -> np.ndarray:
        """math.md §7 start state: ``z₀ = 0`` or ``M τ_d ė_d(t₀)``."""
        if mode == "zero":
            return np.zeros(3)
        return self.z0_map @ self.z0_demo


class OrientationEngine(EngineBase):
    """Reference unit-quaternion DMP (math.md §1, 2, 4, 6, 7). Parameters as
    :class:`PositionEngine`.

    Quaternions are ``w, x, y, z`` (scalar first).
    """

    #: The model file's ``kind`` of this engine (FORMAT.md).
    _DOC_KIND = "orientation"

    _fit_call = "fit(t, q)"

    def fit(self, t, q, tau_demo=None) -> list[str]:
        """Learn the weights from an orientation demonstration (math.md §6).

        Parameters
        ----------
        t : array_like, shape (T,)
        q : array_like, shape (T, 4)
            Quaternions ``w, x, y, z`` (normalised, then made sign-continuous).
        tau_demo : float, optional

        Returns
        -------
        list of str
            Warnings.
        """
        t = check_time(t)
        n_samples = t.shape[0]
        q = _checks.as_quaternions("q", q)
        if q.shape[0] != n_samples:
            raise DMPError(f"q must have shape ({n_samples}, 4), got {q.shape}")
        _checks.fit_memory(n_samples, self.n_kernels, self.train, self.ridge)
        duration = float(t[-1] - t[0])
        tau_d = tau_demo_value(tau_demo, duration)
        qc = make_sign_continuous(q)
        e = demo_error_branch(qc)
        ed = gradient(e, t)
        edd = gradient(ed, t)
        x = phase(t, float(t[0]), self.alpha_x, tau_d)
        fd, warnings = orientation_targets(
            self.formulation, e, ed, edd, x, tau_d, self.alpha_z, self.beta_z
        )
        c = centers(self.n_kernels, self.alpha_x, duration, tau_d)
        h = widths(c, self.kernel_width)
        check_kernels(c, h, self.n_kernels, self.kernel_width, self.alpha_x)
        w, ls_warnings = weights(self.train, x, fd, c, h, self.ridge, "orientation")
        warnings += ls_warnings
        normal = demo_plane_normal(e)
        self._fit = SimpleNamespace(
            weights=readonly(w),
            centers=readonly(c),
            widths=readonly(h),
            tau_demo=tau_d,
            duration_demo=duration,
            start=readonly(qc[0]),
            goal=readonly(qc[-1]),
            initial_error=readonly(e[0]),
            initial_velocity=readonly(ed[0]),
            plane_normal=None if normal is None else readonly(normal),
        )
        return warnings

    @property
    def demo_start(self) -> np.ndarray:
        """First demo quaternion (normalised), shape (4,)."""
        return self._fitted().start

    @property
    def demo_goal(self) -> np.ndarray:
        """Last demo quaternion ``Q_g,d`` (normalised, sign-continuous with the start), (4,)."""
        return self._fitted().goal

    @property
    def demo_initial_error(self) -> np.ndarray:
        """``e_Q,0,d``, shape (3,); its norm exceeds π when the demo turns over half a turn."""
        return self._fitted().initial_error

    def rollout(self, q_start, q_goal, options):
        """Integrate from ``q_start`` to ``q_goal`` on ``t_k = k dt``, ``k = 0..K`` (math.md §7),
        with the options of ``options`` (an ``ExecOptions``).

        Returns
        -------
        t : numpy.ndarray, shape (K+1,)
        quat : numpy.ndarray, shape (K+1, 4)
            ``Q_k = exp(−e_k/2) ⊗ Q_g'`` (``w, x, y, z``).
        omega, omega_dot : numpy.ndarray, shape (K+1, 3)
            World-frame angular velocity and acceleration.
        phase : numpy.ndarray, shape (K+1,)
        error : numpy.ndarray, shape (K+1, 3)
            ``e_Q``.
        """
        runner = self._runner(q_start, q_goal, options, closed_loop=False)
        dt = check_dt(options.dt)
        duration = check_duration(options.duration)
        fit = self._fitted()
        k_steps = _checks.time_grid_size(fit.duration_demo, fit.tau_demo, dt, runner._tau, duration)
        _checks.stable_step(self.alpha_z, self.beta_z, runner._integrator, dt, runner._tau)
        _checks.output_memory(
            1, k_steps + 1, 13, 2, _checks.execution_values(3, self.formulation, False)
        )
        return _run(runner, dt, k_steps)

    def rollout_batch(self, q_starts, q_goals, options, weights=None):
        """:meth:`rollout` for each of ``q_starts (B, 4)``, ``q_goals (B, 4)``, stacked; item
        ``b`` with the weights ``weights[b]`` when ``weights (B, N, 3)`` is given.

        Returns ``(t, quat (B, K+1, 4), omega (B, K+1, 3), omega_dot, phase (K+1,), error)``.
        """
        q_starts = _checks.as_array("q_starts", q_starts, (-1, 4))
        q_goals = _checks.as_array("q_goals", q_goals, (q_starts.shape[0], 4))
        engines = self._weight_copies(weights, q_starts.shape[0])
        fit = self._fitted()
        dt = check_dt(options.dt)
        tau_v = check_tau(options.tau, fit.tau_demo)
        dur = check_duration(options.duration)
        k_steps = _checks.time_grid_size(fit.duration_demo, fit.tau_demo, dt, tau_v, dur)
        nb = q_starts.shape[0]
        _checks.output_memory(
            nb, k_steps + 1, 13, 2, _checks.execution_values(3, self.formulation, False)
        )
        t = np.arange(k_steps + 1) * dt
        ph = fit_phase_grid(self.alpha_x, tau_v, dt, k_steps)
        quat = np.empty((nb, k_steps + 1, 4))
        omega = np.empty((nb, k_steps + 1, 3))
        omega_dot = np.empty_like(omega)
        error = np.empty_like(omega)
        for b in range(nb):
            t, quat[b], omega[b], omega_dot[b], ph, error[b] = engines[b].rollout(
                q_starts[b], q_goals[b], options
            )
        return t, quat, omega, omega_dot, ph, error

    def start(self, q_start, q_goal, options) -> OrientationRunner:
        """An :class:`OrientationRunner` at the math.md §7 start state, with the options of
        ``options``."""
        return self._runner(q_start, q_goal, options, closed_loop=True)

    def _runner(self, q_start, q_goal, options, closed_loop: bool) -> OrientationRunner:
        if options.obstacles is not None:
            raise DMPError(
                "obstacles: obstacle avoidance steers a position; an orientation DMP has none"
            )
        fit = self._fitted()
        return OrientationRunner(
            self,
            q_start,
            q_goal,
            check_tau(options.tau, fit.tau_demo),
            options.rotation,
            _checks.integrator(options.integrator),
            _checks.initial_velocity(options.initial_velocity),
            _checks.branch(options.branch),
            options.phase_stop if closed_loop else 0.0,
            options.goal_filter if closed_loop else None,
        )


def _run(runner, dt: float, k_steps: int):
    """Sample a fresh orientation runner on ``k = 0..K``."""
    n = k_steps + 1
    t = np.arange(n) * dt
    quat = np.empty((n, 4))
    omega = np.empty((n, 3))
    omega_dot = np.empty((n, 3))
    error = np.empty((n, 3))
    ph = np.empty(n)
    for k in range(n):
        if k > 0:
            runner.step(dt)
        quat[k] = runner.quat
        omega[k] = runner.omega
        omega_dot[k] = runner.omega_dot
        error[k] = runner.error
        ph[k] = runner.phase
    _checks.finite_output((quat, omega, omega_dot, error), dt)
    return t, quat, omega, omega_dot, ph, error


class OrientationRunner:
    """Step-by-step execution of an :class:`OrientationEngine` (math.md §7).

    State ``(e_Q, z, x, t)`` and the signed goal ``Q_g'``.
    """

    def __init__(
        self,
        engine,
        q_start,
        q_goal,
        tau,
        rotation,
        integrator,
        initial_velocity,
        branch,
        phase_stop=0.0,
        goal_filter=None,
    ):
        self._engine = engine
        self._fit = engine._fitted()  # a snapshot: refitting the engine does not affect a runner
        self._phase_stop, self._goal_filter, _ = check_loop_options(
            phase_stop, goal_filter, None, 3
        )
        self._c = np.zeros(3)  # the coupling held over the last step (math.md §11)
        self._rotation = rotation
        self._branch = branch
        self._tau = tau
        self._alpha_x = engine.alpha_x
        self._integrator = integrator
        self._law = _OrientationLaw(engine, self._fit, q_start, q_goal, rotation, branch)
        self._qg_prime = self._law.qg_prime
        self._goal_cmd = self._qg_prime.copy()
        # the goal filter's state: the goal in use, but while it passes the start orientation
        # under global (no law there: the last one stays in use)
        self._filtered = self._qg_prime.copy()
        self._e = self._law.e0.copy()
        self._z = self._law.initial_z(initial_velocity)
        self._x = 1.0
        self._t = 0.0
        _checks.finite_state(
            self._law.rhs, self._e, self._z, 1.0, _checks.OVERFLOW_AT_START, tau=self._tau
        )
        if not self._outputs_ok():
            raise DMPError(_checks.OVERFLOW_AT_START)

    def _check_stable(self, dt: float) -> None:
        if dt != getattr(self, "_stable_dt", None):  # checked once per step size
            eng = self._engine
            _checks.stable_step(eng.alpha_z, eng.beta_z, self._integrator, dt, self._tau)
            self._stable_dt = dt

    def step(self, dt, q=None, omega=None, actual_q=None, coupling=None) -> None:
        """Advance the state by ``dt > 0`` with the selected integrator (math.md §7), in a
        closed loop when given (math.md §11): from the measured ``q`` (on the branch of ``e_Q``
        nearest the runner's) and ``omega``; with phase stopping by the angle to ``actual_q``;
        with ``coupling`` added to the error system's ``τż``; then the filtered goal turns
        toward the commanded one along the geodesic."""
        self._step(dt, q, omega, actual_q, coupling, None)

    def _step(self, dt, q, omega, actual_q, coupling, stop_error2) -> None:
        """:meth:`step`; ``stop_error2`` (a Cartesian runner's squared error of both parts)
        replaces the angle to ``actual_q`` in phase stopping when it is not None."""
        own_q = self.quat
        qm = None
        if q is not None:
            raw = _checks.as_array("q", q, (4,))
            if not np.array_equal(raw, own_q):
                qm = _checks.as_quaternion("q", raw)
        w = None if omega is None else _checks.as_array("omega", omega, (3,))
        act = None if actual_q is None else _checks.as_quaternion("actual_q", actual_q)
        c = np.zeros(3) if coupling is None else _checks.as_array("coupling", coupling, (3,))
        dt = check_dt(dt)
        self._check_stable(dt)
        e0 = self._e if qm is None else self._measured_error(qm)
        z0 = self._z
        if w is not None and (qm is not None or not np.array_equal(w, self.omega)):
            z0 = fed_velocity(self._z, -(jl_inv(-e0) @ w), self._tau)
        alpha_x = self._alpha_x
        if stop_error2 is not None:
            alpha_x = stopped_alpha_x(alpha_x, self._phase_stop, stop_error2)
        elif self._phase_stop > 0.0 and act is not None:
            angle = rotation_angle(act, own_q if qm is None else qm)
            alpha_x = stopped_alpha_x(alpha_x, self._phase_stop, angle * angle)
        goal_next = self._next_goal(dt)
        law = self._law

        def rhs(ee, zz, xx):
            return law.rhs(ee, zz, xx) + c

        e, z, x = integrate_step(rhs, e0, z0, self._x, dt, self._tau, alpha_x, self._integrator)
        _checks.finite_state(rhs, e, z, x, tau=self._tau)
        saved = dict(self.__dict__)
        self._e, self._z, self._x, self._c = e, z, x, c
        self._t += dt
        if goal_next is not None:
            try:
                self._apply_goal(self._prepare_goal(goal_next))
                self._filtered = self._qg_prime.copy()
            except _checks.DegenerateExecution:
                self._filtered = goal_next  # at the start orientation: the law in use stays
            except DMPError:
                self.__dict__.update(saved)
                raise
        if not self._outputs_ok():
            self.__dict__.update(saved)
            raise DMPError(_checks.OVERFLOW_IN_STEP)

    def _outputs_ok(self) -> bool:
        """Whether ``quat``, ``omega``, ``omega_dot`` are finite and ``e_Q`` within
        ``ORIENTATION_ERROR_MAX`` (the compiled runners refuse a step otherwise)."""
        with np.errstate(all="ignore"):
            # the range first: beyond it (or at inf) ``quat`` is not even computable
            if not float(np.linalg.norm(self._e)) <= _checks.ORIENTATION_ERROR_MAX:
                return False
            return _checks.usable_orientation(self._e, self.quat, self.omega, self.omega_dot)

    def _measured_error(self, q: np.ndarray) -> np.ndarray:
        """``e_Q = 2 log(Q_g' ⊗ q̄)`` lifted to ``(θ + 2πm)u`` nearest the current ``e_Q``."""
        r = 2.0 * quat_log(quat_mul(self._qg_prime, quat_conj(q)))
        theta = float(np.linalg.norm(r))
        if theta == 0.0:
            return r
        u = r / theta
        m = math.floor((float(u @ self._e) - theta) / (2.0 * math.pi) + 0.5)
        return u * (theta + 2.0 * math.pi * m)

    def _next_goal(self, dt: float):
        """With a goal filter, the goal of the next step: ``exp(s log(σ g_c ⊗ ḡ)) ⊗ g`` with
        ``s = 1 − e^{−α_g dt/τ}`` (the geodesic, math.md §11); None when there is nothing to do."""
        if self._goal_filter is None:
            return None
        g, gc = self._filtered, self._goal_cmd
        if np.array_equal(g, gc) or np.array_equal(g, -gc):
            return None
        p = quat_mul(gc, quat_conj(g))
        if p[0] < 0.0:
            p = -p
        s = 1.0 - math.exp(-self._goal_filter * dt / self._tau)
        return quat_mul(quat_exp(s * quat_log(p)), g)

    def step_into(self, dt, out, q=None, omega=None, actual_q=None, coupling=None) -> None:
        """:meth:`step`, then write ``quat (4), omega (3), omega_dot (3), phase (1)`` into
        ``out (11,)``."""
        check_out(out, 11)
        self.step(dt, q, omega, actual_q, coupling)
        out[0:4] = self.quat
        out[4:7] = self.omega
        out[7:10] = self.omega_dot
        out[10] = self.phase

    def _prepare_goal(self, q_goal):
        """Everything :meth:`set_goal` changes, computed without changing the runner."""
        law = _OrientationLaw(
            self._engine, self._fit, self._law.q0, q_goal, self._rotation, self._branch
        )
        q_now = self.quat
        omega_now = self.omega
        p = quat_mul(law.qg, quat_conj(q_now))  # P = Q_g,new ⊗ Q̄(t)
        sigma = 1.0 if float(p[0]) >= 0.0 else -1.0
        qg_prime = sigma * law.qg
        e = 2.0 * quat_log(sigma * p)
        z = -self._tau * (jl_inv(-e) @ omega_now)
        c = self._c
        _checks.finite_state(
            lambda ee, zz, xx: law.rhs(ee, zz, xx) + c,
            e,
            z,
            self._x,
            _checks.OVERFLOW_AT_GOAL,
            tau=self._tau,
        )
        return law, qg_prime, e, z

    def _apply_goal(self, prepared) -> None:
        self._law, self._qg_prime, self._e, self._z = prepared

    def set_goal(self, q_goal) -> None:
        """Change the goal keeping ``Q`` and ``ω`` continuous (math.md §7 "Goal change").

        ``s_g``, ``R_g``, ``e_Q,0`` are recomputed as a fresh start from the original ``Q₀`` to
        the new goal (math.md §7 branch rule); the state is re-expressed: ``P = Q_g,new ⊗ Q̄(t)``,
        ``σ`` makes ``P``'s scalar part >= 0, ``Q_g' ← σ Q_g,new``, ``e_Q ← 2 log(σP)``,
        ``z ← −τ J_l⁻¹(−e_Q) ω``. With a goal filter (math.md §11) only the commanded goal
        changes; the goal in use follows it step by step.
        """
        prepared = self._prepare_goal(q_goal)
        if self._goal_filter is None:
            saved = dict(self.__dict__)
            self._apply_goal(prepared)
            if not self._outputs_ok():
                self.__dict__.update(saved)
                raise DMPError(_checks.OVERFLOW_AT_GOAL)
            self._goal_cmd = self._qg_prime.copy()
            self._filtered = self._qg_prime.copy()
        else:
            self._goal_cmd = prepared[0].qg.copy()

    @property
    def quat(self) -> np.ndarray:
        """``Q = exp(−e_Q/2) ⊗ Q_g'``, shape (4,), ``w, x, y, z``."""
        return quat_mul(quat_exp(-0.5 * self._e), self._qg_prime)

    @property
    def omega(self) -> np.ndarray:
        """``ω = J_l(−e_Q)(−z/τ)``, shape (3,)."""
        return omega_from(-self._e, -self._z / self._tau)

    @property
    def omega_dot(self) -> np.ndarray:
        """``ω̇`` of math.md §1 with ``φ = −e_Q``, ``φ̇ = −z/τ``, ``φ̈ = −r/τ²``, shape (3,)."""
        r = self._law.rhs(self._e, self._z, self._x) + self._c
        return omega_dot_from(-self._e, -self._z / self._tau, -r / self._tau**2)

    @property
    def error(self) -> np.ndarray:
        """``e_Q``, shape (3,)."""
        return self._e.copy()

    @property
    def phase(self) -> float:
        return self._x

    @property
    def t(self) -> float:
        return self._t

    @property
    def goal(self) -> np.ndarray:
        """The commanded goal (in the output's sign ``Q_g'`` without a goal filter), shape
        (4,), ``w, x, y, z``."""
        return self._goal_cmd.copy()

    @property
    def current_goal(self) -> np.ndarray:
        """The goal in use now, ``Q_g'`` (the filtered one with a goal filter), shape (4,)."""
        return self._qg_prime.copy()

    @property
    def tau(self) -> float:
        """Temporal scaling ``τ``."""
        return self._tau

    def __repr__(self) -> str:
        return (
            f"OrientationRunner(t={self._t} s, phase={self._x:.4f}, goal={self._goal_cmd.tolist()})"
        )
