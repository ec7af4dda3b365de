"""The model file of FORMAT.md for the reference engines: their ``to_json`` and
:func:`model_from_json`, the same engine interface the compiled core provides.

Documents are read only after the core's reader has checked them (``dmpkit._core.
model_from_json``), so that both backends accept and refuse exactly the same files.
"""

from __future__ import annotations

import json
from types import SimpleNamespace
from typing import Any

import numpy as np

from dmpkit import _core

from ._checks import readonly

__all__ = ["document", "to_json"]

_SCALARS = ("tau_demo", "duration_demo")


def _part(fit: Any, orientation: bool) -> dict[str, Any]:
    doc = {
        "weights": np.asarray(fit.weights).tolist(),
        "centers": np.asarray(fit.centers).tolist(),
        "widths": np.asarray(fit.widths).tolist(),
        "tau_demo": float(fit.tau_demo),
        "duration_demo": float(fit.duration_demo),
        "start": np.asarray(fit.start).tolist(),
        "goal": np.asarray(fit.goal).tolist(),
        "initial_velocity": np.asarray(fit.initial_velocity).tolist(),
        "plane_normal": None if fit.plane_normal is None else np.asarray(fit.plane_normal).tolist(),
    }
    if orientation:
        doc["initial_error"] = np.asarray(fit.initial_error).tolist()
    return doc


def _params(engine: Any) -> dict[str, Any]:
    return {
        "n_kernels": engine.n_kernels,
        "alpha_z": engine.alpha_z,
        "beta_z": engine.beta_z,
        "alpha_x": engine.alpha_x,
        "formulation": engine.formulation,
        "train": engine.train,
        "ridge": engine.ridge,
        "kernel_width": engine.kernel_width,
    }


def document(engine: Any) -> dict[str, Any]:
    """The FORMAT.md document of a reference engine (fitted or not), in the current version."""
    doc: dict[str, Any] = {
        "format": "dmpkit-model",
        "version": int(_core.FORMAT_VERSION),
        "kind": "",
        "n_dims": 3,
        "params": None,
        "position": None,
        "orientation": None,
    }
    kind = engine._DOC_KIND
    if kind == "cartesian":
        doc["kind"] = "cartesian"
        doc["params"] = _params(engine.position)
        if engine.fitted:
            doc["position"] = _part(engine.position._fit, False)
            doc["orientation"] = _part(engine.orientation._fit, True)
    elif kind == "orientation":
        doc["kind"] = "orientation"
        doc["params"] = _params(engine)
        if engine.fitted:
            doc["orientation"] = _part(engine._fit, True)
    elif kind == "dmp":
        doc["kind"] = "dmp"
        doc["params"] = _params(engine)
        if engine.fitted:
            doc["n_dims"] = engine.n_dims
            doc["dmp"] = _part(engine._fit, False)
        else:
            del doc["n_dims"]  # an unfitted DMP has no dimension yet
    else:
        doc["kind"] = "position"
        doc["params"] = _params(engine)
        if engine.fitted:
            doc["position"] = _part(engine._fit, False)
    return doc


def to_json(engine: Any) -> str:
    """The document as JSON text; ``repr`` of a float is its shortest round-trip form, as the
    core writes it, so both backends write the same text."""
    return json.dumps(document(engine), indent=2)


def fit_from_part(part: dict[str, Any]) -> SimpleNamespace:
    ns: dict[str, Any] = {k: float(part[k]) for k in _SCALARS}
    for k, v in part.items():
        if k not in _SCALARS:
            ns[k] = None if v is None else readonly(v)
    return SimpleNamespace(**ns)
