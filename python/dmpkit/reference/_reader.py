"""Reading a model file into a reference engine: the core's reader checks the text first, so
both backends accept and refuse exactly the same files (FORMAT.md)."""

from __future__ import annotations

import json
from typing import Any

from dmpkit import _core

from ._document import fit_from_part
from .cartesian import CartesianEngine
from .orientation import OrientationEngine
from .position import DMPEngine, PositionEngine

__all__ = ["model_from_json"]


def model_from_json(text: str) -> Any:
    """A reference engine from a model file's text, checked by the core's reader first."""
    _core.model_from_json(text)  # validates everything, or raises DMPError
    doc = json.loads(text.lstrip("\ufeff"))
    params = doc["params"]
    kind = doc["kind"]
    if kind == "cartesian":
        engine = CartesianEngine(params)
        if doc["position"] is not None:
            engine.position._fit = fit_from_part(doc["position"])
            engine.orientation._fit = fit_from_part(doc["orientation"])
        return engine
    cls, key = {
        "position": (PositionEngine, "position"),
        "orientation": (OrientationEngine, "orientation"),
        "dmp": (DMPEngine, "dmp"),
    }[kind]
    engine = cls(params)
    if doc.get(key) is not None:
        engine._fit = fit_from_part(doc[key])
    return engine
