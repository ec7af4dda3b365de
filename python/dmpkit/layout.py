"""Where a runner's ``step_into(dt, out)`` writes each quantity in its float64 buffer, named once
for every kind of runner (quaternions ``w, x, y, z``)."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["CARTESIAN", "ORIENTATION", "POSITION", "StateLayout", "point"]


@dataclass(frozen=True)
class StateLayout:
    """The slices of a runner's state buffer; ``None`` for what the runner does not have.

    Parameters
    ----------
    size : int
        Length of the buffer ``out`` of ``step_into(dt, out)``.
    phase : int
        Index of the phase ``x``.
    pos, vel, acc : slice or None
        Position ``y``, velocity ``z/τ`` and acceleration ``τż/τ²`` (D values each).
    quat : slice or None
        Orientation (4 values, ``w, x, y, z``).
    omega, omega_dot : slice or None
        World-frame angular velocity and acceleration (3 values each).
    """

    size: int
    phase: int
    pos: slice | None = None
    vel: slice | None = None
    acc: slice | None = None
    quat: slice | None = None
    omega: slice | None = None
    omega_dot: slice | None = None


def point(d: int) -> StateLayout:
    """The layout of a point runner of dimension ``d`` (``DMP``, ``PositionDMP``).

    Parameters
    ----------
    d : int
        The dimension D of the DMP.

    Returns
    -------
    StateLayout
        ``pos, vel, acc`` (D values each), then the phase: ``3d + 1`` values.
    """
    return StateLayout(
        size=3 * d + 1,
        pos=slice(0, d),
        vel=slice(d, 2 * d),
        acc=slice(2 * d, 3 * d),
        phase=3 * d,
    )


#: ``PositionDMP`` runners: ``pos, vel, acc, phase`` (10 values).
POSITION = point(3)
#: ``OrientationDMP`` runners: ``quat, omega, omega_dot, phase`` (11 values).
ORIENTATION = StateLayout(
    size=11, quat=slice(0, 4), omega=slice(4, 7), omega_dot=slice(7, 10), phase=10
)
#: ``CartesianDMP`` runners: ``pos, vel, acc, quat, omega, omega_dot, phase`` (20 values).
CARTESIAN = StateLayout(
    size=20,
    pos=slice(0, 3),
    vel=slice(3, 6),
    acc=slice(6, 9),
    quat=slice(9, 13),
    omega=slice(13, 16),
    omega_dot=slice(16, 19),
    phase=19,
)
