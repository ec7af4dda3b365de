"""What the test suites share: the backends, a demonstration (position and orientation), fitted
models of it, and quaternion helpers written independently of the library's (so the tests do
not check the library against itself)."""

from __future__ import annotations

import math

import numpy as np

BACKENDS = ["rust", "numpy"]
N_KERNELS = 20  # small, so the NumPy backend stays fast


def qmul(a, b):
    """Hamilton product of (..., 4) quaternions, w x y z."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    w1, x1, y1, z1 = np.moveaxis(a, -1, 0)
    w2, x2, y2, z2 = np.moveaxis(b, -1, 0)
    return np.stack(
        [
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
        ],
        axis=-1,
    )


def qconj(q):
    return np.asarray(q, float) * np.array([1.0, -1.0, -1.0, -1.0])


def qexp(r):
    """exp of (..., 3) vectors: [cos|r|, sin|r| r/|r|] (math.md §1); qexp(v/2) rotates by v."""
    r = np.asarray(r, float)
    th = np.linalg.norm(r, axis=-1, keepdims=True)
    safe = np.where(th > 0, th, 1.0)
    return np.concatenate([np.cos(th), np.sin(th) * r / safe], axis=-1)


# 301 samples over 1.2 s: minimum-jerk progress plus a sine bump; start and goal differ in every
# coordinate. The orientation demo is exp of a smooth rotation-vector curve.
T = np.linspace(0.0, 1.2, 301)
_S = T / T[-1]
MJ = 10 * _S**3 - 15 * _S**4 + 6 * _S**5
BUMP = np.sin(np.pi * _S)
Y0 = np.array([0.1, -0.2, 0.3])
G = np.array([0.6, 0.4, -0.1])
Y = Y0 + MJ[:, None] * (G - Y0) + 0.05 * BUMP[:, None] * np.array([0.0, 1.0, 1.0])
_R0 = np.array([0.1, 0.2, -0.1])
_R1 = np.array([0.8, -0.4, 0.6])
Q = qexp((_R0 + MJ[:, None] * (_R1 - _R0) + 0.1 * BUMP[:, None] * np.array([1.0, 0.0, -1.0])) / 2)
Q0, QG = Q[0].copy(), Q[-1].copy()


_CACHE: dict = {}


def fitted(kind: str, backend: str, **params):
    """A fitted PositionDMP / OrientationDMP / CartesianDMP on the demo, cached per arguments.
    Rollouts and runners do not change a fitted model, so sharing it is safe."""
    import dmpkit

    key = (kind, backend, tuple(sorted(params.items())))
    if key not in _CACHE:
        params = {"n_kernels": N_KERNELS, **params}
        if kind == "position":
            m = dmpkit.PositionDMP(backend=backend, **params).fit(T, Y)
        elif kind == "orientation":
            m = dmpkit.OrientationDMP(backend=backend, **params).fit(T, Q)
        else:
            m = dmpkit.CartesianDMP(backend=backend, **params).fit(T, Y, Q)
        _CACHE[key] = m
    return _CACHE[key]


def bio_u(n_samples: int, dt: float, tau: float, integrator: str, gains: dict) -> np.ndarray:
    """``u`` of the bio identity (math.md §8): ``tau^2 u'' + a_z tau u' + a_z b_z u = a_z b_z x``,
    ``u(0) = 1``, ``u'(0) = 0``, integrated with the rollout's scheme (forward Euler, or RK4 with
    the phase exact at the stage times), sampled like a rollout. ``gains`` holds ``alpha_z``,
    ``beta_z``, ``alpha_x``."""
    az, bz, ax = gains["alpha_z"], gains["beta_z"], gains["alpha_x"]
    h, half, full = dt / tau, math.exp(-ax * dt / (2 * tau)), math.exp(-ax * dt / tau)

    def f(u: float, v: float, x: float) -> tuple[float, float]:  # (tau u', tau v') with v = tau u'
        return v, az * bz * (x - u) - az * v

    out = np.empty(n_samples)
    u, v, x = 1.0, 0.0, 1.0
    for k in range(n_samples):
        out[k] = u
        if integrator == "euler":
            du, dv = f(u, v, x)
            u, v = u + h * du, v + h * dv
        else:
            k1 = f(u, v, x)
            k2 = f(u + h / 2 * k1[0], v + h / 2 * k1[1], x * half)
            k3 = f(u + h / 2 * k2[0], v + h / 2 * k2[1], x * half)
            k4 = f(u + h * k3[0], v + h * k3[1], x * full)
            u += h / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
            v += h / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
        x *= full
    return out


def P(b: str, **kw):
    """A PositionDMP on backend ``b`` with the suites' small kernel count (unless given)."""
    import dmpkit

    return dmpkit.PositionDMP(backend=b, **{"n_kernels": N_KERNELS, **kw})


def O(b: str, **kw):  # noqa: E743
    """An OrientationDMP on backend ``b`` with the suites' small kernel count (unless given)."""
    import dmpkit

    return dmpkit.OrientationDMP(backend=b, **{"n_kernels": N_KERNELS, **kw})


def C(b: str, **kw):
    """A CartesianDMP on backend ``b`` with the suites' small kernel count (unless given)."""
    import dmpkit

    return dmpkit.CartesianDMP(backend=b, **{"n_kernels": N_KERNELS, **kw})


def params(
    n_kernels, alpha_z, beta_z, alpha_x, formulation, train="lwr", ridge=0.0, kernel_width=1.0
) -> dict:
    """The parameter mapping an engine is made from (a ``dmpkit.options.ModelParams``), from the
    values the engines used to take one by one."""
    return {
        "n_kernels": n_kernels,
        "alpha_z": alpha_z,
        "beta_z": beta_z,
        "alpha_x": alpha_x,
        "formulation": formulation,
        "train": train,
        "ridge": ridge,
        "kernel_width": kernel_width,
    }


def opts(**kw):
    """``dmpkit.options.ExecOptions(**kw)``: the validated options an engine method takes whole."""
    from dmpkit.options import ExecOptions

    return ExecOptions(**kw)


def raw_opts(**kw):
    """An ``ExecOptions`` carrying ``kw`` unvalidated: bad values reach the engine itself (as they
    did when the engines took them one by one), so that the engine's own checks are tested rather
    than ``ExecOptions``' validation."""
    from dmpkit.options import ExecOptions

    o = ExecOptions()
    for name, value in kw.items():
        object.__setattr__(o, name, value)
    return o
