"""``train="ls"``: the compiled core's banded QR solve (with its truncated-SVD fallback for
singular and ill-conditioned systems) against the NumPy reference's dense ``numpy.linalg.lstsq``
of the whole ``[Φ; √λ I]`` system."""

from __future__ import annotations

import numpy as np
import pytest

import dmpkit
from dmpkit.reference.basis import phase, shifted_kernels

#: Weights of a well-conditioned system agree to this, relative to the largest weight: both
#: solve the same least-squares problem (QR vs SVD), differing by round-off times its condition
#: number (at most ~1e5 here).
WEIGHT_RTOL = 1e-9
#: The fitted forcing values ``Φw`` at the samples (unique even where ``w`` is not) agree to
#: this relative to the targets' size...
FIT_RTOL = 1e-9
#: ...except where lstsq truncates singular values (cond ~ 1e15): which directions fall below
#: the cut-off ``ε·rows·σ_max`` differs in the last bits between LAPACK and the core's SVD of
#: ``R``, and the fit inherits that (observed 4e-9).
FIT_RTOL_TRUNCATED = 1e-7


def demo(n_samples: int, seed: int = 0, uniform: bool = True):
    rng = np.random.default_rng(seed)
    if uniform:
        t = np.linspace(0.0, 2.0, n_samples)
    else:
        t = np.cumsum(rng.uniform(0.5, 1.5, n_samples))
        t = 2.0 * (t - t[0]) / (t[-1] - t[0])
    s = t / t[-1]
    mj = 10 * s**3 - 15 * s**4 + 6 * s**5
    y = np.stack(
        [0.4 * mj, 0.3 * mj + 0.1 * np.sin(3 * np.pi * s), -0.2 * mj + 0.05 * np.cos(5 * s)],
        axis=1,
    )
    return t, y


def design(dmp, t):
    """``Φ`` of the fitted model at the demo's phases (the reference's formula)."""
    x = phase(t, float(t[0]), dmp.params["alpha_x"], dmp.tau_demo)
    c, h = dmp.centers, dmp.widths
    rows = [xk * shifted_kernels(xk, c, h) / np.sum(shifted_kernels(xk, c, h)) for xk in x]
    return np.asarray(rows)


def fitted_pair(t, y, **params):
    a = dmpkit.PositionDMP(train="ls", backend="rust", **params).fit(t, y)
    b = dmpkit.PositionDMP(train="ls", backend="numpy", **params).fit(t, y)
    return a, b


@pytest.mark.parametrize(
    "n_samples, n_kernels, kernel_width, ridge, uniform",
    [
        (1001, 50, 1.0, 0.0, True),  # the default kind of model (cond ~ 500)
        (1001, 50, 1.0, 0.0, False),  # uneven time stamps
        (1001, 50, 0.5, 0.0, True),  # narrow kernels
        (1501, 100, 2.0, 0.0, True),  # wide kernels: cond ~ 1e5
        (1001, 50, 1.0, 1e-6, True),  # ridge
        (1001, 50, 2.0, 1e-2, True),  # strong ridge, wide kernels
        (40, 60, 1.0, 1e-3, True),  # more kernels than samples, made regular by the ridge
    ],
)
def test_weights_match_numpy_lstsq(n_samples, n_kernels, kernel_width, ridge, uniform):
    t, y = demo(n_samples, uniform=uniform)
    a, b = fitted_pair(t, y, n_kernels=n_kernels, kernel_width=kernel_width, ridge=ridge)
    scale = np.max(np.abs(b.weights))
    np.testing.assert_allclose(a.weights, b.weights, rtol=0, atol=WEIGHT_RTOL * scale)


@pytest.mark.parametrize(
    "n_samples, n_kernels, kernel_width",
    [
        (30, 60, 1.0),  # fewer samples than kernels: lstsq's minimum-norm answer
        (1001, 60, 8.0),  # nearly collinear kernels: cond ~ 1e15, truncated by rcond
    ],
)
def test_singular_systems_give_the_lstsq_fit(n_samples, n_kernels, kernel_width):
    t, y = demo(n_samples)
    a, b = fitted_pair(t, y, n_kernels=n_kernels, kernel_width=kernel_width)
    phi = design(b, t)
    fa, fb = phi @ a.weights, phi @ b.weights
    tol = FIT_RTOL if n_samples < n_kernels else FIT_RTOL_TRUNCATED
    np.testing.assert_allclose(fa, fb, rtol=0, atol=tol * np.max(np.abs(fb)))
    if n_samples < n_kernels:  # minimum-norm weights are well determined here
        scale = np.max(np.abs(b.weights))
        np.testing.assert_allclose(a.weights, b.weights, rtol=0, atol=WEIGHT_RTOL * scale)


def test_large_least_squares_is_fast_enough_to_be_interruptible_and_bounded():
    # 6000 samples x 1500 kernels took 87 s through a dense SVD; the banded solve takes
    # milliseconds (timed in benches/, not here) and needs O(N·b) memory
    t, y = demo(6000)
    with dmpkit.memory_limit(64 << 20):  # far below the 216 MB the dense system would need
        dmp = dmpkit.PositionDMP(n_kernels=1500, train="ls").fit(t, y)
    tr = dmp.rollout(y[0], y[-1], dt=0.002)
    assert np.max(np.abs(tr.pos[-1] - y[-1])) < 1e-2
