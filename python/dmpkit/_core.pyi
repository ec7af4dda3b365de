"""Type stubs of the compiled engines (``rust/dmpkit-py``). See ARCHITECTURE.md, "The engine
interface", for shapes; quaternions are ``w, x, y, z``."""

from typing import Any, final

import numpy as np
from numpy.typing import ArrayLike, NDArray

_F = NDArray[np.float64]
_Rotation = tuple[str, _F | None, _F | None, _F | None]
#: Point obstacles ``(centers (M, 3), gamma, beta)``.
_Obstacles = tuple[_F, float, float]

__all__ = [
    "PositionEngine",
    "PositionRunner",
    "DMPEngine",
    "DMPRunner",
    "OrientationEngine",
    "OrientationRunner",
    "CartesianEngine",
    "CartesianRunner",
    "CartesianPositionView",
    "CartesianOrientationView",
    "scaling_rotation",
    "free_rotation_nd",
    "clik_track_dh",
    "get_memory_limit",
    "set_memory_limit",
    "model_from_json",
    "__version__",
    "FORMULATIONS",
    "TRAIN_METHODS",
    "INTEGRATORS",
    "BRANCHES",
    "INITIAL_VELOCITIES",
    "CONSTANTS",
    "FORMAT_VERSION",
]

__version__: str
FORMULATIONS: list[str]
TRAIN_METHODS: list[str]
INTEGRATORS: list[str]
BRANCHES: list[str]
INITIAL_VELOCITIES: list[str]
CONSTANTS: dict[str, float]
FORMAT_VERSION: int

def get_memory_limit() -> int: ...
def set_memory_limit(nbytes: int) -> int: ...
def model_from_json(
    text: str,
) -> PositionEngine | OrientationEngine | CartesianEngine | DMPEngine: ...
def free_rotation_nd(n_d: _F, n: _F) -> _F: ...
def clik_track_dh(
    dh: _F,
    base: _F,
    tool: _F,
    q0: _F,
    pos: _F,
    vel: _F,
    quat: _F,
    omega: _F,
    dt: float,
    kp: float,
    ko: float,
    damping: float,
    clip: _F | None = None,
    clip_margin: float = 0.0,
) -> tuple[_F, _F, _F, _F, _F]: ...
def scaling_rotation(
    n_d: _F, n: _F, rotation_spec: _Rotation, demo_plane_normal: _F | None = None
) -> _F: ...

@final
class PositionRunner:
    def __repr__(self) -> str: ...
    def step(
        self,
        dt: float,
        y: ArrayLike | None = None,
        yd: ArrayLike | None = None,
        actual: ArrayLike | None = None,
        coupling: ArrayLike | None = None,
    ) -> None: ...
    def step_into(
        self,
        dt: float,
        out: _F,
        y: ArrayLike | None = None,
        yd: ArrayLike | None = None,
        actual: ArrayLike | None = None,
        coupling: ArrayLike | None = None,
    ) -> None: ...
    def set_goal(self, goal: ArrayLike) -> None: ...
    @property
    def pos(self) -> _F: ...
    @property
    def vel(self) -> _F: ...
    @property
    def acc(self) -> _F: ...
    @property
    def phase(self) -> float: ...
    @property
    def t(self) -> float: ...
    @property
    def goal(self) -> _F: ...
    @property
    def current_goal(self) -> _F: ...
    @property
    def tau(self) -> float: ...
    @property
    def n_dims(self) -> int: ...

@final
class PositionEngine:
    def __new__(
        cls,
        n_kernels: int,
        alpha_z: float,
        beta_z: float,
        alpha_x: float,
        formulation: str,
        train: str,
        ridge: float,
        kernel_width: float,
    ) -> PositionEngine: ...
    def fit(
        self,
        t: _F,
        y: _F,
        y_dot: _F | None = None,
        y_ddot: _F | None = None,
        tau_demo: float | None = None,
    ) -> list[str]: ...
    def to_json(self) -> str: ...
    @property
    def fitted(self) -> bool: ...
    @property
    def n_dims(self) -> int | None: ...
    @property
    def weights(self) -> _F: ...
    @property
    def centers(self) -> _F: ...
    @property
    def widths(self) -> _F: ...
    @property
    def tau_demo(self) -> float: ...
    @property
    def duration_demo(self) -> float: ...
    @property
    def demo_start(self) -> _F: ...
    @property
    def demo_goal(self) -> _F: ...
    @property
    def demo_initial_velocity(self) -> _F: ...
    @property
    def demo_plane_normal(self) -> _F | None: ...
    def rollout(
        self,
        start: _F,
        goal: _F,
        dt: float,
        tau: float | None,
        duration: float | None,
        rotation: _Rotation,
        integrator: str,
        initial_velocity: str,
        obstacles: _Obstacles | None = None,
    ) -> tuple[_F, _F, _F, _F, _F]: ...
    def rollout_batch(
        self,
        starts: _F,
        goals: _F,
        dt: float,
        tau: float | None,
        duration: float | None,
        rotation: _Rotation,
        integrator: str,
        initial_velocity: str,
        weights: _F | None = None,
    ) -> tuple[_F, _F, _F, _F, _F]: ...
    def with_weights(self, weights: _F) -> PositionEngine: ...
    def start(
        self,
        start: _F,
        goal: _F,
        tau: float | None,
        rotation: _Rotation,
        integrator: str,
        initial_velocity: str,
        phase_stop: float = 0.0,
        goal_filter: float | None = None,
        obstacles: _Obstacles | None = None,
    ) -> PositionRunner: ...

@final
class DMPRunner:
    def __repr__(self) -> str: ...
    def step(
        self,
        dt: float,
        y: ArrayLike | None = None,
        yd: ArrayLike | None = None,
        actual: ArrayLike | None = None,
        coupling: ArrayLike | None = None,
    ) -> None: ...
    def step_into(
        self,
        dt: float,
        out: _F,
        y: ArrayLike | None = None,
        yd: ArrayLike | None = None,
        actual: ArrayLike | None = None,
        coupling: ArrayLike | None = None,
    ) -> None: ...
    def set_goal(self, goal: ArrayLike) -> None: ...
    @property
    def pos(self) -> _F: ...
    @property
    def vel(self) -> _F: ...
    @property
    def acc(self) -> _F: ...
    @property
    def phase(self) -> float: ...
    @property
    def t(self) -> float: ...
    @property
    def goal(self) -> _F: ...
    @property
    def current_goal(self) -> _F: ...
    @property
    def tau(self) -> float: ...
    @property
    def n_dims(self) -> int: ...

@final
class DMPEngine:
    def __new__(
        cls,
        n_kernels: int,
        alpha_z: float,
        beta_z: float,
        alpha_x: float,
        formulation: str,
        train: str,
        ridge: float,
        kernel_width: float,
    ) -> DMPEngine: ...
    def fit(
        self,
        t: _F,
        y: _F,
        y_dot: _F | None = None,
        y_ddot: _F | None = None,
        tau_demo: float | None = None,
    ) -> list[str]: ...
    def to_json(self) -> str: ...
    @property
    def fitted(self) -> bool: ...
    @property
    def n_dims(self) -> int | None: ...
    @property
    def weights(self) -> _F: ...
    @property
    def centers(self) -> _F: ...
    @property
    def widths(self) -> _F: ...
    @property
    def tau_demo(self) -> float: ...
    @property
    def duration_demo(self) -> float: ...
    @property
    def demo_start(self) -> _F: ...
    @property
    def demo_goal(self) -> _F: ...
    @property
    def demo_initial_velocity(self) -> _F: ...
    @property
    def demo_plane_normal(self) -> _F | None: ...
    def rollout(
        self,
        start: _F,
        goal: _F,
        dt: float,
        tau: float | None,
        duration: float | None,
        rotation: _Rotation,
        integrator: str,
        initial_velocity: str,
        obstacles: _Obstacles | None = None,
    ) -> tuple[_F, _F, _F, _F, _F]: ...
    def rollout_batch(
        self,
        starts: _F,
        goals: _F,
        dt: float,
        tau: float | None,
        duration: float | None,
        rotation: _Rotation,
        integrator: str,
        initial_velocity: str,
        weights: _F | None = None,
    ) -> tuple[_F, _F, _F, _F, _F]: ...
    def with_weights(self, weights: _F) -> DMPEngine: ...
    def start(
        self,
        start: _F,
        goal: _F,
        tau: float | None,
        rotation: _Rotation,
        integrator: str,
        initial_velocity: str,
        phase_stop: float = 0.0,
        goal_filter: float | None = None,
        obstacles: _Obstacles | None = None,
    ) -> DMPRunner: ...

@final
class OrientationRunner:
    def __repr__(self) -> str: ...
    def step(
        self,
        dt: float,
        q: ArrayLike | None = None,
        omega: ArrayLike | None = None,
        actual_q: ArrayLike | None = None,
        coupling: ArrayLike | None = None,
    ) -> None: ...
    def step_into(
        self,
        dt: float,
        out: _F,
        q: ArrayLike | None = None,
        omega: ArrayLike | None = None,
        actual_q: ArrayLike | None = None,
        coupling: ArrayLike | None = None,
    ) -> None: ...
    def set_goal(self, q_goal: ArrayLike) -> None: ...
    @property
    def quat(self) -> _F: ...
    @property
    def omega(self) -> _F: ...
    @property
    def omega_dot(self) -> _F: ...
    @property
    def error(self) -> _F: ...
    @property
    def phase(self) -> float: ...
    @property
    def t(self) -> float: ...
    @property
    def goal(self) -> _F: ...
    @property
    def current_goal(self) -> _F: ...
    @property
    def tau(self) -> float: ...

@final
class OrientationEngine:
    def __new__(
        cls,
        n_kernels: int,
        alpha_z: float,
        beta_z: float,
        alpha_x: float,
        formulation: str,
        train: str,
        ridge: float,
        kernel_width: float,
    ) -> OrientationEngine: ...
    def fit(self, t: _F, q: _F, tau_demo: float | None = None) -> list[str]: ...
    def to_json(self) -> str: ...
    @property
    def fitted(self) -> bool: ...
    @property
    def weights(self) -> _F: ...
    @property
    def centers(self) -> _F: ...
    @property
    def widths(self) -> _F: ...
    @property
    def tau_demo(self) -> float: ...
    @property
    def duration_demo(self) -> float: ...
    @property
    def demo_start(self) -> _F: ...
    @property
    def demo_goal(self) -> _F: ...
    @property
    def demo_initial_error(self) -> _F: ...
    @property
    def demo_initial_velocity(self) -> _F: ...
    @property
    def demo_plane_normal(self) -> _F | None: ...
    def rollout(
        self,
        q_start: _F,
        q_goal: _F,
        dt: float,
        tau: float | None,
        duration: float | None,
        rotation: _Rotation,
        integrator: str,
        initial_velocity: str,
        branch: str,
    ) -> tuple[_F, _F, _F, _F, _F, _F]: ...
    def rollout_batch(
        self,
        q_starts: _F,
        q_goals: _F,
        dt: float,
        tau: float | None,
        duration: float | None,
        rotation: _Rotation,
        integrator: str,
        initial_velocity: str,
        branch: str,
        weights: _F | None = None,
    ) -> tuple[_F, _F, _F, _F, _F, _F]: ...
    def with_weights(self, weights: _F) -> OrientationEngine: ...
    def start(
        self,
        q_start: _F,
        q_goal: _F,
        tau: float | None,
        rotation: _Rotation,
        integrator: str,
        initial_velocity: str,
        branch: str,
        phase_stop: float = 0.0,
        goal_filter: float | None = None,
    ) -> OrientationRunner: ...

@final
class CartesianPositionView:
    """Live, read-only view of a CartesianRunner's position part; step/set_goal raise."""

    def step(self, *_args: Any, **_kwargs: Any) -> None: ...
    def step_into(self, *_args: Any, **_kwargs: Any) -> None: ...
    def set_goal(self, *_args: Any, **_kwargs: Any) -> None: ...
    @property
    def pos(self) -> _F: ...
    @property
    def vel(self) -> _F: ...
    @property
    def acc(self) -> _F: ...
    @property
    def phase(self) -> float: ...
    @property
    def t(self) -> float: ...
    @property
    def goal(self) -> _F: ...
    @property
    def tau(self) -> float: ...

@final
class CartesianOrientationView:
    """Live, read-only view of a CartesianRunner's orientation part; step/set_goal raise."""

    def step(self, *_args: Any, **_kwargs: Any) -> None: ...
    def step_into(self, *_args: Any, **_kwargs: Any) -> None: ...
    def set_goal(self, *_args: Any, **_kwargs: Any) -> None: ...
    @property
    def quat(self) -> _F: ...
    @property
    def omega(self) -> _F: ...
    @property
    def omega_dot(self) -> _F: ...
    @property
    def error(self) -> _F: ...
    @property
    def phase(self) -> float: ...
    @property
    def t(self) -> float: ...
    @property
    def goal(self) -> _F: ...
    @property
    def tau(self) -> float: ...

@final
class CartesianRunner:
    def __repr__(self) -> str: ...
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
    ) -> None: ...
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
    ) -> None: ...
    def set_goal(self, goal: ArrayLike, q_goal: ArrayLike) -> None: ...
    @property
    def position(self) -> CartesianPositionView: ...
    @property
    def orientation(self) -> CartesianOrientationView: ...
    @property
    def goal(self) -> _F: ...
    @property
    def q_goal(self) -> _F: ...
    @property
    def current_goal(self) -> _F: ...
    @property
    def current_q_goal(self) -> _F: ...
    @property
    def tau(self) -> float: ...
    @property
    def pos(self) -> _F: ...
    @property
    def vel(self) -> _F: ...
    @property
    def acc(self) -> _F: ...
    @property
    def quat(self) -> _F: ...
    @property
    def omega(self) -> _F: ...
    @property
    def omega_dot(self) -> _F: ...
    @property
    def error(self) -> _F: ...
    @property
    def phase(self) -> float: ...
    @property
    def t(self) -> float: ...

@final
class CartesianEngine:
    def __new__(
        cls,
        n_kernels: int,
        alpha_z: float,
        beta_z: float,
        alpha_x: float,
        formulation: str,
        train: str,
        ridge: float,
        kernel_width: float,
    ) -> CartesianEngine: ...
    def fit(
        self,
        t: _F,
        y: _F,
        q: _F,
        y_dot: _F | None = None,
        y_ddot: _F | None = None,
        tau_demo: float | None = None,
    ) -> list[str]: ...
    def to_json(self) -> str: ...
    @property
    def fitted(self) -> bool: ...
    @property
    def position(self) -> PositionEngine: ...
    @property
    def orientation(self) -> OrientationEngine: ...
    def with_weights(
        self, position: _F | None = None, orientation: _F | None = None
    ) -> CartesianEngine: ...
    def rollout(
        self,
        start: _F,
        goal: _F,
        q_start: _F,
        q_goal: _F,
        dt: float,
        tau: float | None,
        duration: float | None,
        pos_rotation: _Rotation,
        ori_rotation: _Rotation,
        integrator: str,
        initial_velocity: str,
        branch: str,
        obstacles: _Obstacles | None = None,
    ) -> tuple[_F, _F, _F, _F, _F, _F, _F, _F, _F]: ...
    def start(
        self,
        start: _F,
        goal: _F,
        q_start: _F,
        q_goal: _F,
        tau: float | None,
        pos_rotation: _Rotation,
        ori_rotation: _Rotation,
        integrator: str,
        initial_velocity: str,
        branch: str,
        phase_stop: float = 0.0,
        goal_filter: float | None = None,
        obstacles: _Obstacles | None = None,
    ) -> CartesianRunner: ...
