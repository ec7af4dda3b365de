"""The one exception family of dmpkit, and its one warning."""

from __future__ import annotations

__all__ = ["DMPError", "DMPWarning"]


class DMPError(ValueError):
    """Raised for every invalid input or impossible request.

    It subclasses :class:`ValueError`, so ``except ValueError`` catches it. The message says what
    was wrong (naming the argument) and how to fix it. The compiled backend raises this very
    class (its error mapping imports it), so both backends share one family.
    """


class DMPWarning(UserWarning):
    """An input that is accepted but probably not what was meant: a demonstration that will
    generalise poorly (e.g. ``original`` with a nearly equal start and goal coordinate, amplified
    more than 100x), or a quaternion argument whose norm is far from 1."""
