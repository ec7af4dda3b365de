"""Cartesian DMP engine: a position and an orientation DMP on one phase and one time grid.

This is the readable statement of docs/math.md and the oracle for the tests.
"""

from __future__ import annotations

import copy
import dataclasses

import numpy as np

from dmpkit._errors import DMPError

from . import _checks
from ._engine import check_dt, check_duration, check_out, check_tau, check_time
from .closed_loop import rotation_angle
from .orientation import OrientationEngine, OrientationRunner
from .position import PositionEngine, PositionRunner

__all__ = ["CartesianEngine", "CartesianRunner"]


class CartesianEngine:
    """Reference Cartesian DMP: a :class:`PositionEngine` and an :class:`OrientationEngine`
    sharing their parameters, ``τ_d`` and the time grid. Parameters as :class:`PositionEngine`.
    """

    #: The model file's ``kind`` of this engine (FORMAT.md).
    _DOC_KIND = "cartesian"

    def __init__(self, params):
        """An unfitted engine of the model's parameters (a mapping, see ``PositionEngine``)."""
        self._params = params
        self._position = PositionEngine(params)
        self._orientation = OrientationEngine(params)

    def fit(self, t, y, q, y_dot=None, y_ddot=None, tau_demo=None) -> list[str]:
        """Fit both parts on one demonstration (math.md §6).

        Parameters
        ----------
        t : array_like, shape (T,)
        y : array_like, shape (T, 3)
        q : array_like, shape (T, 4)
            ``w, x, y, z``.
        y_dot, y_ddot : array_like, shape (T, 3), optional
        tau_demo : float, optional

        Returns
        -------
        list of str
            Position warnings, then orientation warnings.
        """
        p = self._position
        _checks.fit_memory(check_time(t).shape[0], p.n_kernels, p.train, p.ridge, parts=2)
        position = PositionEngine(self._params)
        orientation = OrientationEngine(self._params)
        warnings = position.fit(t, y, y_dot, y_ddot, tau_demo)
        warnings += orientation.fit(t, q, tau_demo)
        # Replace both only when both succeeded.
        self._position, self._orientation = position, orientation
        return warnings

    def to_json(self) -> str:
        """The model in the versioned JSON format of FORMAT.md (as the compiled engines)."""
        from ._document import to_json

        return to_json(self)

    @property
    def fitted(self) -> bool:
        return self._position.fitted and self._orientation.fitted

    def _check_fitted(self) -> None:
        if not self.fitted:
            raise DMPError("CartesianEngine is not fitted yet: call fit(t, y, q) first")

    def with_weights(self, position=None, orientation=None):
        """A copy with other weights for either part (``(N, 3)`` each; ``None`` keeps the
        part's own)."""
        self._check_fitted()
        other = copy.copy(self)
        if position is not None:
            other._position = self._position.with_weights(position)
        if orientation is not None:
            other._orientation = self._orientation.with_weights(orientation)
        return other

    @property
    def position(self) -> PositionEngine:
        """The position part."""
        return self._position

    @property
    def orientation(self) -> OrientationEngine:
        """The orientation part."""
        return self._orientation

    @property
    def tau_demo(self) -> float:
        self._check_fitted()
        return self._position.tau_demo

    @property
    def duration_demo(self) -> float:
        self._check_fitted()
        return self._position.duration_demo

    def rollout(self, start, goal, q_start, q_goal, options):
        """Both rollouts on one grid (math.md §7; obstacles for the position, math.md §11), with
        the options of ``options`` (an ``ExecOptions``: ``rotation`` the position's,
        ``orientation_rotation`` the orientation's).

        Returns
        -------
        t (K+1,), pos, vel, acc (K+1, 3), quat (K+1, 4), omega, omega_dot (K+1, 3), phase (K+1,),
        error (K+1, 3)
        """
        self._check_fitted()
        fit = self._position._fitted()
        k_steps = _checks.time_grid_size(
            fit.duration_demo,
            fit.tau_demo,
            check_dt(options.dt),
            check_tau(options.tau, fit.tau_demo),
            check_duration(options.duration),
        )
        # position 9 and orientation 13 values per sample; time and phase for each part
        state = 2 * _checks.execution_values(3, self._position.formulation, False)
        _checks.output_memory(1, k_steps + 1, 22, 4, state)
        t, pos, vel, acc, ph = self._position.rollout(start, goal, options)
        _, quat, omega, omega_dot, _, error = self._orientation.rollout(
            q_start, q_goal, _orientation_part(options)
        )
        return t, pos, vel, acc, quat, omega, omega_dot, ph, error

    def rollout_batch(self, starts, goals, q_starts, q_goals, options, weights=None):
        """:meth:`rollout` for each item, stacked; ``weights`` is None or a pair of each part's
        weight sets ``(B, N, 3)`` (or None). Obstacles are refused (a batch does not avoid them).

        Returns the arrays of :meth:`rollout` with a leading axis B (``t`` and ``phase``
        shared)."""
        self._check_fitted()
        if options.obstacles is not None:
            raise DMPError(
                "obstacles: a batch does not avoid obstacles; roll out each item with "
                "rollout(..., obstacles=...)"
            )
        wp, wo = (None, None) if weights is None else weights
        t, pos, vel, acc, ph = self._position.rollout_batch(starts, goals, options, wp)
        _, quat, omega, omega_dot, _, error = self._orientation.rollout_batch(
            q_starts, q_goals, _orientation_part(options), wo
        )
        return t, pos, vel, acc, quat, omega, omega_dot, ph, error

    def start(self, start, goal, q_start, q_goal, options) -> CartesianRunner:
        """A :class:`CartesianRunner` at the math.md §7 start state (closed-loop options of
        math.md §11 for both parts; obstacles for the position)."""
        self._check_fitted()
        pos = self._position.start(start, goal, options)
        ori = self._orientation.start(q_start, q_goal, _orientation_part(options))
        return CartesianRunner(pos, ori)


def _orientation_part(options):
    """The options of the orientation part: its own ``R_g`` mode, no obstacles."""
    return dataclasses.replace(options, rotation=options.orientation_rotation, obstacles=None)


class CartesianRunner:
    """Steps a position and an orientation runner with one phase (the same ``τ``, ``α_x``)."""

    def __init__(self, position: PositionRunner, orientation: OrientationRunner):
        self._pos = position
        self._ori = orientation

    def step(
        self, dt, y=None, yd=None, q=None, omega=None, actual=None, actual_q=None, coupling=None
    ) -> None:
        """Advance both parts by ``dt > 0``, in a closed loop when given (math.md §11): each
        part's measured state and coupling (``coupling`` (6,): position, then orientation);
        phase stopping on the one phase by ``1 + α_px(‖ỹ − y‖² + θ²)``."""
        for name, val, n in (("y", y, 3), ("yd", yd, 3), ("actual", actual, 3)):
            if val is not None:
                _checks.as_array(name, val, (n,))
        for name, val in (("q", q), ("actual_q", actual_q)):
            if val is not None:
                _checks.as_quaternion(name, val)
        if omega is not None:
            _checks.as_array("omega", omega, (3,))
        c = None if coupling is None else _checks.as_array("coupling", coupling, (6,))
        dt = check_dt(dt)
        error2 = None
        if actual is not None or actual_q is not None:
            error2 = 0.0
            if actual is not None:
                d = np.asarray(actual, float) - (self._pos._y if y is None else np.asarray(y))
                error2 += float(d @ d)
            if actual_q is not None:
                own = self._ori.quat if q is None else _checks.as_quaternion("q", q)
                angle = rotation_angle(_checks.as_quaternion("actual_q", actual_q), own)
                error2 += angle * angle
        saved = dict(self._pos.__dict__)
        self._pos._step(dt, y, yd, None, None if c is None else c[:3], error2)
        try:
            self._ori._step(dt, q, omega, None, None if c is None else c[3:], error2)
        except DMPError:
            # both parts step or neither
            self._pos.__dict__.update(saved)
            raise

    def step_into(
        self,
        dt,
        out,
        y=None,
        yd=None,
        q=None,
        omega=None,
        actual=None,
        actual_q=None,
        coupling=None,
    ) -> None:
        """:meth:`step`, then write ``pos (3), vel (3), acc (3), quat (4), omega (3),
        omega_dot (3), phase (1)`` into ``out (20,)``."""
        check_out(out, 20)
        self.step(dt, y, yd, q, omega, actual, actual_q, coupling)
        out[0:3] = self.pos
        out[3:6] = self.vel
        out[6:9] = self.acc
        out[9:13] = self.quat
        out[13:16] = self.omega
        out[16:19] = self.omega_dot
        out[19] = self.phase

    def set_goal(self, goal, q_goal) -> None:
        """Change both goals (math.md §7 "Goal change"; with a goal filter the commanded ones,
        math.md §11); nothing changes if either is refused."""
        self._pos._prepare_goal(goal)  # each raises if refused, before anything changes
        self._ori._prepare_goal(q_goal)
        self._pos.set_goal(goal)
        self._ori.set_goal(q_goal)

    @property
    def pos(self) -> np.ndarray:
        return self._pos.pos

    @property
    def vel(self) -> np.ndarray:
        return self._pos.vel

    @property
    def acc(self) -> np.ndarray:
        return self._pos.acc

    @property
    def quat(self) -> np.ndarray:
        return self._ori.quat

    @property
    def omega(self) -> np.ndarray:
        return self._ori.omega

    @property
    def omega_dot(self) -> np.ndarray:
        return self._ori.omega_dot

    @property
    def error(self) -> np.ndarray:
        return self._ori.error

    @property
    def phase(self) -> float:
        return self._pos.phase

    @property
    def t(self) -> float:
        return self._pos.t

    @property
    def goal(self) -> np.ndarray:
        """The position goal, shape (3,)."""
        return self._pos.goal

    @property
    def q_goal(self) -> np.ndarray:
        """The commanded orientation goal (``Q_g'`` without a goal filter), shape (4,)."""
        return self._ori.goal

    @property
    def current_goal(self) -> np.ndarray:
        """The position goal in use (the filtered one with a goal filter), shape (3,)."""
        return self._pos.current_goal

    @property
    def current_q_goal(self) -> np.ndarray:
        """The orientation goal in use, ``Q_g'``, shape (4,)."""
        return self._ori.current_goal

    @property
    def tau(self) -> float:
        return self._pos.tau

    def __repr__(self) -> str:
        return (
            f"CartesianRunner(t={self._pos._t} s, phase={self._pos._x:.4f}, "
            f"goal={self._pos._goal_cmd.tolist()}, q_goal={self._ori._goal_cmd.tolist()})"
        )

    @property
    def position(self) -> _PartView:
        """A live, read-only view of the position part."""
        return _PartView(self._pos, "position", ("pos", "vel", "acc", "phase", "t", "goal", "tau"))

    @property
    def orientation(self) -> _PartView:
        """A live, read-only view of the orientation part."""
        names = ("quat", "omega", "omega_dot", "error", "phase", "t", "goal", "tau")
        return _PartView(self._ori, "orientation", names)


class _PartView:
    """Read-only view of one part of a :class:`CartesianRunner`: its properties show the part's
    current state; stepping or changing the goal through it is refused (the parts share one
    phase and are stepped together)."""

    def __init__(self, part, name: str, fields: tuple):
        self._part, self._name, self._fields = part, name, fields

    def __getattr__(self, attr):
        if attr in self._fields:
            return getattr(self._part, attr)
        if attr in ("step", "step_into", "set_goal"):
            return self._refuse
        raise AttributeError(attr)

    def _refuse(self, *args, **kwargs):
        raise DMPError(
            f"{self._name}: this is a read-only view of a CartesianRunner's part; step(), "
            "step_into() and set_goal() belong to the CartesianRunner itself (both parts share "
            "one phase)"
        )
