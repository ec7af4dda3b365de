"""``dmpkit.reference``: the plain NumPy statement of docs/math.md and the oracle for the tests.

Written straight from the tables of docs/math.md, formulation by formulation (position and
orientation
separately, without the algebraic unification of the Rust core), so that agreement between the
two backends is a real check. It implements the engine interface of ARCHITECTURE.md and raises
:class:`dmpkit._errors.DMPError` for every refusal. Quaternions are ``w, x, y, z`` (scalar first).
It favours clarity over speed.
"""

from __future__ import annotations

from ._reader import model_from_json
from .cartesian import CartesianEngine, CartesianRunner
from .orientation import OrientationEngine, OrientationRunner
from .position import DMPEngine, DMPRunner, PositionEngine, PositionRunner
from .rotation import demo_plane_normal, free_rotation_nd, scaling_rotation, scaling_rotation_nd
from .so3 import (
    coefficients,
    demo_error_branch,
    jl,
    jl_inv,
    make_sign_continuous,
    omega_dot_from,
    omega_from,
    quat_conj,
    quat_exp,
    quat_log,
    quat_mul,
    quat_normalize,
    rodrigues,
    skew,
)

__all__ = [
    "CartesianEngine",
    "CartesianRunner",
    "DMPEngine",
    "DMPRunner",
    "OrientationEngine",
    "OrientationRunner",
    "PositionEngine",
    "PositionRunner",
    "coefficients",
    "demo_error_branch",
    "demo_plane_normal",
    "free_rotation_nd",
    "jl",
    "jl_inv",
    "make_sign_continuous",
    "model_from_json",
    "omega_dot_from",
    "omega_from",
    "quat_conj",
    "quat_exp",
    "quat_log",
    "quat_mul",
    "quat_normalize",
    "rodrigues",
    "scaling_rotation",
    "scaling_rotation_nd",
    "skew",
]
