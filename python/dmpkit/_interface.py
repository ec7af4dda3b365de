"""The engine interface, written once: what the public model classes (``dmpkit.dmp``) call on
an engine of either backend, the compiled one (``dmpkit._core``, typed by ``_core.pyi``) or the
NumPy reference (``dmpkit.reference``). The runners an engine starts are the protocols of
:mod:`dmpkit.runners`.

``tests/test_engine_interface.py`` checks the compiled classes, their stub and the reference
engines against these protocols (member names, parameter names and defaults), so the four
stay one interface. Arrays are float64, C-contiguous and shape-checked by the model classes;
quaternions are ``w, x, y, z``; ``options`` is a :class:`~dmpkit.options.ExecOptions`, read by
attribute; ``params`` a :class:`~dmpkit.options.ModelParams` mapping. Shapes are those of
ARCHITECTURE.md, "The engine interface".
"""

from __future__ import annotations

from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from .options import ExecOptions, ModelParams
from .runners import CartesianRunner, OrientationRunner, PointRunner

__all__ = ["CartesianEngine", "OrientationEngine", "PointEngine", "ENGINES"]

_F = NDArray[np.float64]
#: ``t (K+1,), pos, vel, acc (K+1, D) or (B, K+1, D), phase (K+1,)``.
PointSamples = tuple[_F, _F, _F, _F, _F]
#: ``t, quat (·, 4), omega, omega_dot (·, 3), phase, error (·, 3)``.
OrientationSamples = tuple[_F, _F, _F, _F, _F, _F]
#: ``t, pos, vel, acc, quat, omega, omega_dot, phase, error``.
CartesianSamples = tuple[_F, _F, _F, _F, _F, _F, _F, _F, _F]


class _Fitted(Protocol):
    """What every engine tells of its fit (each raises ``DMPError`` before a fit)."""

    def to_json(self) -> str:
        """The model file's text (FORMAT.md)."""

    @property
    def fitted(self) -> bool:
        """Whether a fit succeeded."""


class _Part(_Fitted, Protocol):
    """The fitted system of one part: kernels, weights, the demonstration's timing."""

    @property
    def weights(self) -> _F:
        """``(N, D)``."""

    @property
    def centers(self) -> _F:
        """``(N,)``."""

    @property
    def widths(self) -> _F:
        """``(N,)``."""

    @property
    def tau_demo(self) -> float:
        """``τ_d``."""

    @property
    def duration_demo(self) -> float:
        """``T_d``."""

    @property
    def demo_initial_velocity(self) -> _F:
        """``ẏ_d(t₀)`` (orientation ``ė_d(t₀)``), ``(D,)``."""

    @property
    def demo_plane_normal(self) -> _F | None:
        """The demonstration plane's normal ``(3,)`` (3-D parts), or None."""


class PointEngine(_Part, Protocol):
    """``PositionEngine`` (D = 3) and ``DMPEngine`` (D fixed by the fit)."""

    def __init__(self, params: ModelParams) -> None:
        """An unfitted engine."""

    def fit(
        self,
        t: _F,
        y: _F,
        y_dot: _F | None = None,
        y_ddot: _F | None = None,
        tau_demo: float | None = None,
    ) -> list[str]:
        """Fits ``t (T,)``, ``y (T, D)``; returns the warnings."""

    def rollout(self, start: _F, goal: _F, options: ExecOptions) -> PointSamples:
        """One rollout from ``start`` to ``goal (D,)``."""

    def rollout_batch(
        self, starts: _F, goals: _F, options: ExecOptions, weights: _F | None = None
    ) -> PointSamples:
        """``B`` rollouts (``starts``, ``goals (B, D)``, ``weights (B, N, D)``)."""

    def start(self, start: _F, goal: _F, options: ExecOptions) -> PointRunner:
        """A runner at the start state."""

    def with_weights(self, weights: _F) -> PointEngine:
        """A copy with other weights ``(N, D)``."""

    @property
    def n_dims(self) -> int | None:
        """D (None before the fit of a ``DMPEngine``)."""

    @property
    def demo_start(self) -> _F:
        """``y₀,d (D,)``."""

    @property
    def demo_goal(self) -> _F:
        """``g_d (D,)``."""


class OrientationEngine(_Part, Protocol):
    """``OrientationEngine``."""

    def __init__(self, params: ModelParams) -> None:
        """An unfitted engine."""

    def fit(self, t: _F, q: _F, tau_demo: float | None = None) -> list[str]:
        """Fits ``t (T,)``, ``q (T, 4)``; returns the warnings."""

    def rollout(self, q_start: _F, q_goal: _F, options: ExecOptions) -> OrientationSamples:
        """One rollout from ``q_start`` to ``q_goal (4,)``."""

    def rollout_batch(
        self, q_starts: _F, q_goals: _F, options: ExecOptions, weights: _F | None = None
    ) -> OrientationSamples:
        """``B`` rollouts (``q_starts``, ``q_goals (B, 4)``, ``weights (B, N, 3)``)."""

    def start(self, q_start: _F, q_goal: _F, options: ExecOptions) -> OrientationRunner:
        """A runner at the start state."""

    def with_weights(self, weights: _F) -> OrientationEngine:
        """A copy with other weights ``(N, 3)``."""

    @property
    def demo_start(self) -> _F:
        """``Q₀,d (4,)``."""

    @property
    def demo_goal(self) -> _F:
        """``Q_g,d (4,)``."""

    @property
    def demo_initial_error(self) -> _F:
        """``e_Q,0,d (3,)``."""


class CartesianEngine(_Fitted, Protocol):
    """``CartesianEngine``: both parts on one phase; ``options.rotation`` is the position's R_g
    mode, ``options.orientation_rotation`` the orientation's."""

    def __init__(self, params: ModelParams) -> None:
        """An unfitted engine."""

    def fit(
        self,
        t: _F,
        y: _F,
        q: _F,
        y_dot: _F | None = None,
        y_ddot: _F | None = None,
        tau_demo: float | None = None,
    ) -> list[str]:
        """Fits ``t (T,)``, ``y (T, 3)``, ``q (T, 4)``; returns the warnings of both parts."""

    def rollout(
        self, start: _F, goal: _F, q_start: _F, q_goal: _F, options: ExecOptions
    ) -> CartesianSamples:
        """One pose rollout."""

    def rollout_batch(
        self,
        starts: _F,
        goals: _F,
        q_starts: _F,
        q_goals: _F,
        options: ExecOptions,
        weights: tuple[_F | None, _F | None] | None = None,
    ) -> CartesianSamples:
        """``B`` pose rollouts; ``weights`` a pair of each part's ``(B, N, 3)`` or None."""

    def start(
        self, start: _F, goal: _F, q_start: _F, q_goal: _F, options: ExecOptions
    ) -> CartesianRunner:
        """A runner of both parts at the start state."""

    def with_weights(
        self, position: _F | None = None, orientation: _F | None = None
    ) -> CartesianEngine:
        """A copy with other weights ``(N, 3)`` for either part."""

    @property
    def position(self) -> PointEngine:
        """The position part (a read-only view)."""

    @property
    def orientation(self) -> OrientationEngine:
        """The orientation part (a read-only view)."""


#: Each engine class name of a backend module and its protocol; each runner class name and its
#: protocol (:mod:`dmpkit.runners`).
ENGINES: dict[str, type] = {
    "PositionEngine": PointEngine,
    "DMPEngine": PointEngine,
    "OrientationEngine": OrientationEngine,
    "CartesianEngine": CartesianEngine,
}
RUNNERS: dict[str, type] = {
    "PositionRunner": PointRunner,
    "DMPRunner": PointRunner,
    "OrientationRunner": OrientationRunner,
    "CartesianRunner": CartesianRunner,
}
