"""Parameters and fitted state shared by the reference engines."""

from __future__ import annotations

import copy
import math
import numbers
from types import SimpleNamespace

import numpy as np

from dmpkit._errors import DMPError
from dmpkit._validate import show

from . import _checks
from ._checks import readonly


class EngineBase:
    """Constructor validation and the "fit first" guard of every engine."""

    _fit_call = "fit(t, y)"

    def __init__(self, params):
        """An unfitted engine of the model's parameters, a mapping (``model.params``, the
        model file's ``params``): ``n_kernels``, ``alpha_z``, ``beta_z``, ``alpha_x``,
        ``formulation``, ``train``, ``ridge``, ``kernel_width``."""
        try:
            n_kernels, alpha_z, beta_z, alpha_x = (
                params[k] for k in ("n_kernels", "alpha_z", "beta_z", "alpha_x")
            )
            formulation, train, ridge, kernel_width = (
                params[k] for k in ("formulation", "train", "ridge", "kernel_width")
            )
        except (KeyError, TypeError) as exc:
            raise DMPError(f"params: expected a mapping of the model's parameters, {exc}") from None
        if (
            isinstance(n_kernels, bool)
            or not isinstance(n_kernels, numbers.Integral)
            or int(n_kernels) < 2
        ):
            raise DMPError(f"n_kernels must be an integer >= 2, got {show(n_kernels)}")
        self._n_kernels = int(n_kernels)
        self._alpha_z = _checks.positive("alpha_z", alpha_z)
        self._beta_z = _checks.positive("beta_z", beta_z)
        if not (math.isfinite(self._alpha_z * self._beta_z) and math.isfinite(self._alpha_z**2)):
            # the integration multiplies the gains; their products must be numbers too
            raise DMPError(
                "alpha_z, beta_z must be small enough that alpha_z * beta_z and alpha_z**2 are "
                f"finite, got {self._alpha_z!r} and {self._beta_z!r}"
            )
        self._alpha_x = _checks.positive("alpha_x", alpha_x)
        self._formulation = _checks.formulation(formulation)
        self._train = _checks.train_method(train)
        self._ridge = _checks.positive("ridge", ridge, allow_zero=True)
        self._kernel_width = _checks.positive("kernel_width", kernel_width)
        self._fit = None

    def with_weights(self, weights):
        """A copy with other weights ``(N, D)``: the same demonstration, basis and gains."""
        fit = self._fitted()
        w = _checks.weight_set("weights", weights, fit.weights.shape)
        other = copy.copy(self)
        other._fit = SimpleNamespace(**{**vars(fit), "weights": readonly(w)})
        return other

    def _weight_copies(self, weights, items: int) -> list:
        """``items`` engines, one per weight set of ``weights (B, N, D)`` (``None``: this one)."""
        if weights is None:
            return [self] * items
        shape = self._fitted().weights.shape
        w = _checks.weight_set("weights", weights, (items,) + shape)
        copies = []
        for wi in w:
            other = copy.copy(self)
            other._fit = SimpleNamespace(**{**vars(self._fit), "weights": readonly(wi)})
            copies.append(other)
        return copies

    # -- parameters ---------------------------------------------------------------------------
    @property
    def n_kernels(self) -> int:
        return self._n_kernels

    @property
    def alpha_z(self) -> float:
        return self._alpha_z

    @property
    def beta_z(self) -> float:
        return self._beta_z

    @property
    def alpha_x(self) -> float:
        return self._alpha_x

    @property
    def formulation(self) -> str:
        return self._formulation

    @property
    def train(self) -> str:
        return self._train

    @property
    def ridge(self) -> float:
        return self._ridge

    @property
    def kernel_width(self) -> float:
        return self._kernel_width

    def to_json(self) -> str:
        """The model in the versioned JSON format of FORMAT.md (as the compiled engines)."""
        from ._document import to_json

        return to_json(self)

    # -- fitted state -------------------------------------------------------------------------
    @property
    def fitted(self) -> bool:
        """Whether :meth:`fit` has succeeded."""
        return self._fit is not None

    def _fitted(self):
        if self._fit is None:
            raise DMPError(f"{type(self).__name__} is not fitted yet: call {self._fit_call} first")
        return self._fit

    @property
    def weights(self) -> np.ndarray:
        """Forcing-term weights ``w_i``, shape (N, 3)."""
        return self._fitted().weights

    @property
    def centers(self) -> np.ndarray:
        """Kernel centres ``c_i``, shape (N,)."""
        return self._fitted().centers

    @property
    def widths(self) -> np.ndarray:
        """Kernel widths ``h_i``, shape (N,)."""
        return self._fitted().widths

    @property
    def tau_demo(self) -> float:
        """Temporal scaling ``τ_d`` of the demonstration."""
        return self._fitted().tau_demo

    @property
    def duration_demo(self) -> float:
        """Demonstration duration ``T_d = t_last − t_0``."""
        return self._fitted().duration_demo

    @property
    def demo_initial_velocity(self) -> np.ndarray:
        """The derivative used by training at ``t_0`` (``ẏ_d(t_0)`` or ``ė_d(t_0)``), shape (3,)."""
        return self._fitted().initial_velocity

    @property
    def demo_plane_normal(self) -> np.ndarray | None:
        """Oriented plane normal of the demo curve (math.md §5), shape (3,), or ``None``."""
        return self._fitted().plane_normal


def check_time(t) -> np.ndarray:
    """``t`` of shape (T,), ``T >= 3``, finite and strictly increasing (math.md §6)."""
    t = _checks.as_array("t", t, (-1,))
    if t.shape[0] < 3:
        raise DMPError(f"a demonstration needs at least 3 samples, got {t.shape[0]}")
    if not np.all(np.diff(t) > 0.0):
        raise DMPError("t must be strictly increasing")
    _checks.times(t)
    return t


def tau_demo_value(tau_demo, duration: float) -> float:
    """``τ_d``: the given value or ``T_d`` (math.md §6)."""
    if tau_demo is None:
        return duration
    return _checks.positive("tau_demo", tau_demo)


def check_dt(dt) -> float:
    return _checks.positive("dt", dt)


def check_tau(tau, tau_demo: float) -> float:
    """``τ`` of an execution: defaults to ``τ_d``."""
    if tau is None:
        return tau_demo
    return _checks.positive("tau", tau)


def check_duration(duration):
    if duration is None:
        return None
    return _checks.positive("duration", duration)


def obstacles_of(options):
    """The obstacles of ``options`` (an ``ExecOptions``) as ``(centers (M, 3), gamma, beta)``, or
    None."""
    o = options.obstacles
    return None if o is None else (o.centers, o.gamma, o.beta)


def check_out(out, size: int) -> np.ndarray:
    """A caller's writeable float64 buffer of shape (size,)."""
    if (
        not isinstance(out, np.ndarray)
        or out.dtype != np.float64
        or out.shape != (size,)
        or not out.flags.writeable
    ):
        raise DMPError(f"out must be a writeable float64 numpy array of shape ({size},)")
    return out


def check_kernels(c, h, n_kernels, kernel_width, alpha_x) -> None:
    """Refuse kernels whose widths or centres underflow (too narrow to represent)."""
    if not (np.all(np.isfinite(h)) and np.all(h > 0) and np.all(np.isfinite(c)) and np.all(c > 0)):
        raise DMPError(
            f"the kernels are too narrow to represent: kernel_width = {kernel_width} with "
            f"{n_kernels} kernels and alpha_x = {alpha_x} makes a kernel width or centre "
            "underflow; use a larger kernel_width, fewer kernels or a smaller alpha_x"
        )
