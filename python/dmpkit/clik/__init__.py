"""Executing DMPs on a robot: closed-loop inverse kinematics (math.md §9; paper, section VI).

At control step ``k``, with DMP sample ``k`` (desired position ``p_d``, velocity ``ṗ_d``,
orientation ``Q_d``, angular velocity ``ω_d``) and the robot's pose ``p(q_k), Q(q_k)`` and
geometric Jacobian ``J(q_k)`` (6 x n, world frame, linear rows first)::

    e_p = p_d - p                               position error (m)
    e_o = 2 log(σ Q_d ⊗ Q̄)                      orientation error (rad, world frame), σ = ±1
                                                 making the scalar part of σ Q_d ⊗ Q̄ >= 0
    q̇_k = J⁺ [ṗ_d + K_p e_p ; ω_d + K_o e_o]     J⁺ = Jᵀ (J Jᵀ + λ² I₆)⁻¹  (damped inverse)
    q_{k+1} = q_k + q̇_k dt                      (forward Euler at the control period)

The damped least-squares inverse (Nakamura & Hanafusa 1986; Wampler 1986) is finite at every
configuration: its gain along a singular direction of ``J`` with singular value ``s`` is ``s /
(s² + λ²) <= 1/(2λ)``. With constant ``λ`` and gains, the defaults are those of math.md §9: ``λ
= 0.01`` (m, rad), ``K_p = K_o = 10 s⁻¹``. By default nothing is clipped (``clip_speed=True``
saturates the joint speeds as a speed-limited controller does): the joint speeds the law asks
for and the joint positions it reaches are recorded as they are, and every excursion beyond the
robot's limits (and below an optional workbench plane) is reported with its time stamps. This is
what lets the paper's argument be checked: the ``original`` and ``bio`` DMPs ask for motions the
robot cannot do.

Quaternions are unit, scalar first: ``w, x, y, z``.

The package: ``loop.py`` (:func:`track`), ``references.py`` (what is tracked: a rollout or a
runner stepped in the loop, one small class each), ``results.py`` (:class:`TrackingResult`,
:class:`Violation`), ``ik.py`` (:func:`initial_configuration`), ``_common.py`` (gains, tolerances,
the pose error and the damped inverse), ``starts.py`` (:func:`start_configurations` along the
self-motion, :func:`feasibility` over them, :func:`place_base`).
"""

from __future__ import annotations

from ._common import (
    CLIP_MARGIN,
    DEFAULT_DAMPING,
    DEFAULT_KO,
    DEFAULT_KP,
    DEFAULT_ORI_TOL,
    DEFAULT_POS_TOL,
    MAX_IK_ITERATIONS,
    MAX_IK_RESTARTS,
    TRACK_DOUBLES_FIXED,
    TRACK_DOUBLES_PER_JOINT,
    VIOLATION_KINDS,
    damped_pinv,
    orientation_error,
)
from .ik import initial_configuration
from .loop import track
from .results import TrackingResult, Violation
from .results import _runs as _runs  # the helper's unit test imports it from here
from .starts import (
    FeasibilityReport,
    StartSummary,
    arm_angle,
    feasibility,
    place_base,
    start_configurations,
)

__all__ = [
    "CLIP_MARGIN",
    "FeasibilityReport",
    "StartSummary",
    "arm_angle",
    "feasibility",
    "place_base",
    "start_configurations",
    "DEFAULT_DAMPING",
    "DEFAULT_KO",
    "DEFAULT_KP",
    "DEFAULT_ORI_TOL",
    "DEFAULT_POS_TOL",
    "MAX_IK_ITERATIONS",
    "MAX_IK_RESTARTS",
    "TRACK_DOUBLES_FIXED",
    "TRACK_DOUBLES_PER_JOINT",
    "TrackingResult",
    "VIOLATION_KINDS",
    "Violation",
    "damped_pinv",
    "initial_configuration",
    "orientation_error",
    "track",
]
