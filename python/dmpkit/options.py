"""The fixed choices of dmpkit's options as ``Literal`` types, for type checkers (the values are
checked at run time too, with a :class:`dmpkit.DMPError` naming the option)."""

from __future__ import annotations

from typing import Literal

__all__ = ["Backend", "Branch", "Formulation", "InitialVelocity", "Integrator", "TrainMethod"]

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
