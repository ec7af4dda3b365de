"""Inputs found by the cargo-fuzz targets (fuzz/): each once broke the core's contract."""

from __future__ import annotations

import numpy as np
import pytest

import dmpkit

BACKENDS = ["rust", "numpy"]


def _demo(n: int = 101):
    t = np.linspace(0.0, 1.0, n)
    s = t**3 * (10 - 15 * t + 6 * t**2)
    y = np.stack([0.3 * s, 0.2 * s + 0.05 * np.sin(np.pi * s), 0.1 * s + 0.2], axis=1)
    ang = 1.0 * s
    axis = np.array([0.48, 0.6, 0.64])
    q = np.hstack([np.cos(ang / 2)[:, None], np.sin(ang / 2)[:, None] * axis])
    return t, y, q


@pytest.mark.parametrize("backend", BACKENDS)
def test_huge_quaternions_normalise_instead_of_vanishing(backend):
    t, _, q = _demo()
    dmp = dmpkit.OrientationDMP(n_kernels=10, alpha_z=40.0, beta_z=10.0, backend=backend)
    dmp.fit(t, q * 1e200)  # normalised per sample: the same demonstration
    np.testing.assert_allclose(dmp.demo_goal, q[-1], atol=1e-12)
    tr = dmp.rollout([1e200, 0.0, 0.0, 0.0], q[-1], 0.01)
    np.testing.assert_allclose(tr.quat[0], [1.0, 0.0, 0.0, 0.0], atol=1e-15)
    assert np.all(np.isfinite(tr.quat))


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_large_phase_jump_in_one_step_stays_finite(backend):
    # alpha_x dt / tau = 100 in one RK4 step: the kernel search meets exponents that round to
    # equal values far from every centre; the forcing term must not become inf/inf.
    t, y, _ = _demo()
    dmp = dmpkit.PositionDMP(
        n_kernels=10, alpha_z=1.0, beta_z=0.25, alpha_x=100.0, kernel_width=0.01,
        formulation="bio", backend=backend,
    )  # fmt: skip
    dmp.fit(t, y)
    tr = dmp.rollout(y[0], y[-1], 1.0, integrator="rk4")
    for a in (tr.pos, tr.vel, tr.acc):
        assert np.all(np.isfinite(a))


@pytest.mark.parametrize("backend", BACKENDS)
def test_kernels_too_narrow_to_represent_are_refused(backend):
    t = np.array([0.0, 0.066, 0.067])
    y = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, -0.1, 0.07]])
    dmp = dmpkit.PositionDMP(n_kernels=49, alpha_x=93.2, formulation="global", backend=backend)
    with pytest.raises(dmpkit.DMPError, match="too narrow"):
        dmp.fit(t, y, tau=0.01)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_long_way_to_the_start_itself_keeps_the_callers_sign(backend, sign):
    t, _, q = _demo()
    # bio: `global` refuses a goal equal to the start
    kw = dict(n_kernels=10, alpha_z=40.0, beta_z=10.0, formulation="bio", backend=backend)
    dmp = dmpkit.OrientationDMP(**kw).fit(t, q)
    q0 = np.array([0.5, 0.5, -0.5, 0.5])
    tr = dmp.rollout(q0, sign * q0, 0.01, branch="long")
    np.testing.assert_allclose(tr.quat[0], q0, atol=1e-15)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("formulation", ["original", "global"])
def test_a_fit_that_saves_also_loads(backend, formulation):
    # alpha_z * beta_z = 1e307 (finite, accepted): the weights reach ~1e307 and their sum over
    # 64 kernels overflows. The fit used to succeed with a model whose file the reader refuses.
    t, y, _ = _demo()
    dmp = dmpkit.PositionDMP(
        n_kernels=64, alpha_z=1.0, beta_z=1e307, formulation=formulation, backend=backend
    )
    try:
        with np.errstate(all="ignore"):
            dmp.fit(t, y)
    except dmpkit.DMPError as e:
        assert "too large" in str(e) or "non-finite" in str(e)
    else:
        back = dmpkit.loads(dmpkit.dumps(dmp), backend=backend)
        np.testing.assert_array_equal(back.weights, dmp.weights)
