"""dmpkit's options: the fixed choices as ``Literal`` types (for type checkers; the values are
checked at run time too, with a :class:`dmpkit.DMPError` naming the option), a model's
parameters, and :class:`ExecOptions`, the validated options of one execution.

The keyword arguments of ``rollout``, ``rollout_batch`` and ``start`` are gathered into one
:class:`ExecOptions`, checked once, and passed whole to the engine (the compiled core or the
NumPy reference), which reads the same fields. ARCHITECTURE.md ("Adding an execution option")
lists the places a new option touches.
"""

from __future__ import annotations

from dataclasses import InitVar, dataclass
from typing import Any, Literal, TypedDict

import numpy as np

from . import _validate as v
from ._constants import BRANCHES, INITIAL_VELOCITIES, INTEGRATORS
from .coupling import Obstacles
from .rotation import RotationArg, rotation_arg

__all__ = [
    "Backend",
    "Branch",
    "ExecOptions",
    "Formulation",
    "InitialVelocity",
    "Integrator",
    "ModelParams",
    "TrainMethod",
]

#: The transformation system (README "Formulations").
Formulation = Literal["original", "bio", "global"]
#: How the weights are learned: locally weighted regression or least squares.
TrainMethod = Literal["lwr", "ls"]
#: Forward Euler or classic RK4 (the phase exact in both).
Integrator = Literal["euler", "rk4"]
#: The scaled velocity at the start: zero, or the demonstration's mapped by the formulation.
InitialVelocity = Literal["zero", "demo"]
#: Which way an orientation turns: as the demonstration did, the short way, or the long way.
Branch = Literal["demo", "short", "long"]
#: The compiled core or the NumPy reference.
Backend = Literal["rust", "numpy"]

#: The step a rollout samples at when none is given (s).
DEFAULT_DT = 0.002

#: The engines' form of ``rotation="free"``.
FREE: RotationArg = ("free", None, None, None)


class ModelParams(TypedDict):
    """A model's parameters as :attr:`dmpkit.DMP.params` returns them, the model file stores them
    (FORMAT.md) and an engine is made from them: the constructor's keywords without
    ``backend``."""

    n_kernels: int
    alpha_z: float
    beta_z: float
    alpha_x: float
    formulation: str
    train: str
    ridge: float
    kernel_width: float


_KINDS = ("free", "workbench", "planar", "custom")


def _is_spec(x: Any) -> bool:
    """Whether ``x`` already is the engines' rotation tuple ``(kind, v1, v2, matrix)``."""
    return (
        isinstance(x, tuple)
        and len(x) == 4
        and x[0] in _KINDS
        and all(a is None or isinstance(a, np.ndarray) for a in x[1:])
    )


def _rotation(x: Any, name: str, dims: int | None) -> RotationArg:
    """A rotation spec (``"free"``, :class:`~dmpkit.Workbench`, :class:`~dmpkit.Planar`, a
    matrix) in the engines' tuple form, checked for dimension ``dims``; a tuple already in that
    form (an :class:`ExecOptions` field copied by :func:`dataclasses.replace`) is kept."""
    return x if _is_spec(x) else rotation_arg(x, name, dims)


def _obstacles(x: Any) -> Obstacles | None:
    """None, or :class:`~dmpkit.Obstacles` (centres ``(M, 3)`` get the default gains)."""
    return x if x is None or isinstance(x, Obstacles) else Obstacles(x)


@dataclass(frozen=True, eq=False)
class ExecOptions:
    """The options of one execution (docs/math.md §5, 7, 11), validated when made.

    ``rollout``, ``rollout_batch`` and ``start`` build one from their keywords and pass it to
    the engine; building one yourself gives the same checks. Rollouts read every field; a
    runner is stepped with its caller's ``dt`` and ignores ``dt`` and ``duration``.

    Parameters
    ----------
    dt : float, default 0.002
        Integration step and sample spacing of a rollout (s), > 0.
    tau : float, optional
        Temporal scaling; default the demonstration's ``tau_d``.
    duration : float, optional
        Length of a rollout (s); default ``T_d tau / tau_d``.
    rotation : "free", Workbench, Planar or ndarray (D, D), default "free"
        How ``global`` chooses ``R_g`` (a Cartesian model's position part). Stored in the
        engines' form ``(kind, v1, v2, matrix)``.
    orientation_rotation : same, default "free"
        A Cartesian model's orientation part (rotation-vector space); others ignore it.
    integrator : {"euler", "rk4"}, default "euler"
    initial_velocity : {"zero", "demo"}, default "zero"
    branch : {"demo", "short", "long"}, default "demo"
        Orientation only: which way to turn.
    phase_stop : float, default 0
        Phase stopping gain ``alpha_px >= 0`` of a runner (0: off).
    goal_filter : float, optional
        Goal filter gain ``alpha_g > 0`` of a runner (None: a goal change acts at once).
    obstacles : Obstacles or array_like (M, 3), optional
        Point obstacles the position steers around (3-D positions only).
    dims : int, optional
        The model's dimension D, for the rotation's checks (None: any square matrix; the engine
        checks it against the demonstration).
    """

    dt: float = DEFAULT_DT
    tau: float | None = None
    duration: float | None = None
    rotation: Any = FREE
    orientation_rotation: Any = FREE
    integrator: Integrator = "euler"
    initial_velocity: InitialVelocity = "zero"
    branch: Branch = "demo"
    phase_stop: float = 0.0
    goal_filter: float | None = None
    obstacles: Obstacles | None = None
    dims: InitVar[int | None] = None

    def __post_init__(self, dims: int | None) -> None:
        checked = {
            "dt": v.positive(self.dt, "dt"),
            "tau": v.optional_positive(self.tau, "tau"),
            "duration": v.optional_positive(self.duration, "duration"),
            "rotation": _rotation(self.rotation, "rotation", dims),
            "orientation_rotation": _rotation(self.orientation_rotation, "rotation[1]", 3),
            "integrator": v.option(self.integrator, "integrator", INTEGRATORS),
            "initial_velocity": v.option(
                self.initial_velocity, "initial_velocity", INITIAL_VELOCITIES
            ),
            "branch": v.option(self.branch, "branch", BRANCHES),
            "phase_stop": v.non_negative(self.phase_stop, "phase_stop"),
            "goal_filter": v.optional_positive(self.goal_filter, "goal_filter"),
            "obstacles": _obstacles(self.obstacles),
        }
        for name, value in checked.items():
            object.__setattr__(self, name, value)

    @property
    def estimates_demo_normal(self) -> bool:
        """Whether ``rotation`` is ``Planar`` without ``demo_normal`` (the demonstration plane's
        normal is then estimated from the demo, and its sign decides the side a pattern is seen
        from)."""
        return self.rotation[0] == "planar" and self.rotation[2] is None
