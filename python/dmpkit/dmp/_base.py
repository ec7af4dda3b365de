"""What every public model class shares: parameters and backend, the engine it holds, the
read-only information of a fit, the model file, pickling, warnings, and the one place the
execution keywords become an :class:`~dmpkit.options.ExecOptions`."""

from __future__ import annotations

import json
import math
import os
import warnings
from typing import Any, ClassVar, TypeVar, Union

import numpy as np
from numpy.typing import NDArray

from .. import _validate as v
from .._backend import BACKENDS, engines
from .._constants import FORMULATIONS, TRAIN_METHODS
from .._errors import DMPError, DMPWarning
from .._files import write_atomic
from ..options import Backend, ExecOptions, Formulation, ModelParams, TrainMethod

#: Rollouts longer than this many samples draw a DMPWarning (a unit mistake, usually: a
#: 2-s demonstration stamped in milliseconds replays for 2000 s, 10^6 samples at 2 ms).
LONG_ROLLOUT_SAMPLES = 1_000_000

#: A model class, for methods returning a model of the caller's own class.
M = TypeVar("M", bound="ModelBase")

_F = NDArray[np.float64]
#: What ``save`` writes to.
PathLike = Union[str, "os.PathLike[str]"]

#: The constructor's parameters, written once for every model class's docstring (the
#: ``{parameters}`` field of the class docstrings).
PARAMETERS = """\
    n_kernels : int, default 100
        Number of Gaussian kernels N >= 2, centres equally spaced in time (math.md §2).
    alpha_z, beta_z : float, default 80, 20
        Transformation-system gains (``alpha_z = 4 beta_z`` is critically damped).
    alpha_x : float, default 4.61
        Phase decay: ``x`` falls to ``exp(-alpha_x) ~ 0.01`` over the demonstration.
    formulation : {"original", "bio", "global"}, default "global"
        ``original``: Ijspeert et al. 2013, forcing scaled per axis by ``diag(g - y0)``
        (eqs. 1, 4). ``bio``: Hoffmann et al. 2009 (eqs. 5, 6). ``global``: Koutras & Doulgeri
        2020, forcing scaled by ``s_g R_g`` (eqs. 12, 16), the shape kept globally.
    train : {"lwr", "ls"}, default "lwr"
        Locally weighted regression (the paper's) or least squares (math.md §6).
    ridge : float, default 0
        Ridge regularisation lambda >= 0 for ``train="ls"``. Without it, a fit whose
        least-squares system is ill-conditioned (condition number above 1e8: samples bunched
        in time or with gaps, whose weights the demonstration does not determine) warns with a
        :class:`~dmpkit.DMPWarning`; pass ``ridge=1e-6`` (or larger), fewer kernels, or samples
        spread over the motion (math.md §6).
    kernel_width : float, default 1
        Scales every kernel's standard deviation (kappa of math.md §2).
    backend : {"rust", "numpy"}, default "rust"
        The compiled core, or the pure-NumPy reference (slow; for checking)."""


def documented(cls: type[M]) -> type[M]:
    """Fills the ``{parameters}`` field of a model class's docstring with :data:`PARAMETERS`."""
    if cls.__doc__:
        cls.__doc__ = cls.__doc__.replace("{parameters}", PARAMETERS.strip("\n").lstrip())
    return cls


class ModelBase:
    """The part every model class shares (see :class:`dmpkit.DMP`)."""

    #: The engine class of the backend's module (ARCHITECTURE.md, "The engine interface").
    _engine_name: ClassVar[str] = ""
    #: The model file's ``kind`` (FORMAT.md).
    _kind: ClassVar[str] = ""
    #: The model classes by kind, for reading documents (filled by the subclasses).
    _kinds: ClassVar[dict[str, type[ModelBase]]] = {}

    def __init_subclass__(cls, kind: str = "", **kw: Any) -> None:
        super().__init_subclass__(**kw)
        if kind:
            cls._kind = kind
            ModelBase._kinds[kind] = cls

    def __init__(
        self,
        n_kernels: int = 100,
        alpha_z: float = 80.0,
        beta_z: float = 20.0,
        alpha_x: float = 4.61,
        formulation: Formulation = "global",
        train: TrainMethod = "lwr",
        ridge: float = 0.0,
        kernel_width: float = 1.0,
        backend: Backend = "rust",
    ) -> None:
        self._params = ModelParams(
            n_kernels=v.kernel_count(n_kernels),
            alpha_z=v.positive(alpha_z, "alpha_z"),
            beta_z=v.positive(beta_z, "beta_z"),
            alpha_x=v.positive(alpha_x, "alpha_x"),
            formulation=v.option(formulation, "formulation", FORMULATIONS),
            train=v.option(train, "train", TRAIN_METHODS),
            ridge=v.non_negative(ridge, "ridge"),
            kernel_width=v.positive(kernel_width, "kernel_width"),
        )
        self._backend = v.option(backend, "backend", BACKENDS)
        self._engine = self._new_engine()

    def _new_engine(self) -> Any:
        """An unfitted engine of this model's class, parameters and backend."""
        return getattr(engines(self._backend), self._engine_name)(self._params)

    def _fresh_fit(self, fit: Any) -> tuple[Any, list[str]]:
        """``fit(engine)`` on a fresh engine: the engine and its warnings. The caller emits the
        warnings and only then installs the engine, so a refused demonstration, or a warning
        turned into an exception (``warnings.simplefilter("error")``), leaves the model as it
        was, and a concurrent reader sees the old model or the new one, whole."""
        engine = self._new_engine()
        return engine, list(fit(engine))

    def _install_fit(self: M, fit: Any) -> M:
        """Fits a fresh engine by ``fit(engine)``, emits its warnings, then installs it."""
        engine, messages = self._fresh_fit(fit)
        self._warn(messages)
        self._engine = engine
        return self

    # -- read-only information -------------------------------------------------------------
    @property
    def formulation(self) -> str:
        """``"original"``, ``"bio"`` or ``"global"``."""
        return str(self._params["formulation"])

    @property
    def backend(self) -> str:
        """``"rust"`` or ``"numpy"``."""
        return self._backend

    @property
    def params(self) -> ModelParams:
        """The constructor's parameters (without ``backend``)."""
        return ModelParams(**self._params)

    @property
    def n_kernels(self) -> int:
        """The number of kernels N."""
        return int(self._params["n_kernels"])

    @property
    def fitted(self) -> bool:
        """Whether :meth:`fit` has succeeded."""
        return bool(self._engine.fitted)

    def _part(self) -> Any:
        return self._engine

    @property
    def weights(self) -> _F:
        """Kernel weights ``w_i``, shape (N, D) (N, 3 for the 3-D classes)."""
        return np.asarray(self._part().weights)

    @property
    def centers(self) -> _F:
        """Kernel centres ``c_i`` in phase, shape (N,)."""
        return np.asarray(self._part().centers)

    @property
    def widths(self) -> _F:
        """Kernel inverse widths ``h_i``, shape (N,)."""
        return np.asarray(self._part().widths)

    @property
    def tau_demo(self) -> float:
        """The demonstration's time constant ``tau_d`` (default its duration)."""
        return float(self._part().tau_demo)

    @property
    def duration_demo(self) -> float:
        """The demonstration's duration ``T_d`` in seconds."""
        return float(self._part().duration_demo)

    def to_json(self) -> str:
        """The model as the versioned JSON document of FORMAT.md (what :meth:`save` writes and
        :func:`dmpkit.loads` reads). Both backends write the same document (the same fields and
        values; a loaded model rolls out bit for bit alike), not always the same text: floats
        may be spelled differently."""
        return str(self._engine.to_json())

    def _with_engine(self: M, engine: Any) -> M:
        """A model like this one (class, parameters, backend, the attributes you set) around
        ``engine``."""
        model = object.__new__(type(self))
        model.__dict__.update(self.__dict__)
        model._params = ModelParams(**self._params)
        model._engine = engine
        return model

    def _require_fit(self) -> None:
        if not self.fitted:
            raise DMPError(
                f"the {type(self).__name__} is not fitted: call fit(...) with a demonstration first"
            )

    @classmethod
    def _from_engine(cls: type[M], params: ModelParams, backend: str, engine: Any) -> M:
        """A model of this class around an engine read from a document (:func:`dmpkit.loads`)."""
        model = cls(**params, backend=backend)  # type: ignore[arg-type]
        model._engine = engine
        return model

    def save(self, path: PathLike) -> None:
        """Write the model as versioned JSON (FORMAT.md), atomically (as :func:`dmpkit.save`:
        a regular file only; other hard links keep the old content); :func:`dmpkit.load`
        reads it back and reproduces rollouts bit for bit. The Rust core reads the same file
        without Python."""
        write_atomic(path, self.to_json().encode("utf-8"))

    #: Instance attributes that are the model itself (carried by the JSON document), not
    #: attributes a user set.
    _INTERNAL = frozenset({"_engine", "_params", "_backend"})

    def __reduce__(self) -> tuple[Any, tuple[type, str, str], dict[str, Any]]:
        # copy, deepcopy and pickle go through the documented JSON format (fitted and unfitted
        # models alike, bit for bit); the class is passed so that a subclass stays one, and
        # the attributes a user set travel as the state
        state = {k: val for k, val in self.__dict__.items() if k not in self._INTERNAL}
        return (_restore, (type(self), str(self.to_json()), self._backend), state)

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update({k: val for k, val in state.items() if k not in self._INTERNAL})

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={val!r}" for k, val in self._params.items())
        state = "fitted" if self.fitted else "not fitted"
        return f"{type(self).__name__}({args}, backend={self._backend!r})  # {state}"

    @staticmethod
    def _warn(messages: list[str]) -> None:
        for m in messages:
            warnings.warn(m, DMPWarning, stacklevel=4)

    def _note_estimated_normal(
        self, opts: ExecOptions, normal: _F | None, part: str = "rotation"
    ) -> None:
        """A DMPWarning when ``global`` uses ``Planar`` without ``demo_normal`` (``part``:
        ``opts.rotation``, or ``"rotation[1]"`` for a Cartesian model's orientation part): the
        demonstration plane's normal is then estimated, and its sign (set by the direction the
        demonstration turns, docs/math.md §5) decides whether the motion comes out mirrored on
        the execution plane -- a clockwise letter would be written mirror-inverted on a wall
        were the normal signed otherwise."""
        spec = opts.orientation_rotation if part == "rotation[1]" else opts.rotation
        if spec[0] != "planar" or spec[2] is not None or self.formulation != "global":
            return
        shown = (
            "" if normal is None else f" ({np.array2string(normal, precision=3, separator=', ')})"
        )
        warnings.warn(
            f"{part}: Planar without demo_normal uses the demonstration plane's normal "
            f"estimated from the demo{shown}, signed so that the demo turns counter-clockwise "
            "about it; if the demo was drawn on a known plane, pass "
            "Planar(exec_normal, demo_normal=...) to fix the side it is seen from",
            DMPWarning,
            stacklevel=3,
        )

    def _warn_long(self, opts: ExecOptions) -> None:
        """A DMPWarning before a rollout of more than LONG_ROLLOUT_SAMPLES samples: such a run
        is usually a unit mistake (time stamps in milliseconds, dt in ms) rather than intended.
        """
        if not self.fitted:
            return  # the engine refuses it with its own message
        duration = opts.duration
        if duration is None:
            tau = self.tau_demo if opts.tau is None else opts.tau
            duration = self.duration_demo * tau / self.tau_demo
        samples = math.floor(duration / opts.dt + 0.5) + 1
        if samples > LONG_ROLLOUT_SAMPLES:
            warnings.warn(
                f"this rollout has {samples} samples ({duration:g} s at dt = {opts.dt:g} s): if "
                "that is not meant, check the units (time stamps and dt in seconds, not "
                "milliseconds); a control loop can step a runner instead (start())",
                DMPWarning,
                stacklevel=3,
            )


def model_from_json(text: str, backend: Backend = "rust") -> ModelBase:
    """The model a JSON document (FORMAT.md) describes, on ``backend``: the engine of the
    backend reads the document (the compiled core checks every file, for both backends), and
    the class is the document's ``kind``. :func:`dmpkit.loads` checks the text first."""
    engine = engines(backend).model_from_json(text)
    doc = json.loads(text)
    cls = ModelBase._kinds[doc["kind"]]
    return cls._from_engine(doc["params"], backend, engine)


def _restore(*args: Any) -> Any:
    """Pickle and copy support: rebuild a model from its JSON text.

    ``_restore(cls, text, backend)`` makes an instance of ``cls`` (a user subclass stays one,
    without calling its ``__init__``, as pickle does for plain objects); ``_restore(text,
    backend)`` is the form written by earlier versions.
    """
    if len(args) == 2:
        return model_from_json(*args)
    cls, text, backend = args
    model = model_from_json(text, backend)
    if type(model) is cls:
        return model
    if not (isinstance(cls, type) and issubclass(cls, type(model))):
        raise DMPError(
            f"pickle: the document holds a {type(model).__name__}, which cannot be restored as "
            f"a {getattr(cls, '__name__', v.show(cls))}"
        )
    out: Any = object.__new__(cls)  # as pickle does: no __init__, whose signature may differ
    out.__dict__.update(model.__dict__)
    return out
