"""Least squares without ridge on an ill-conditioned system warns (math.md §6): samples with a gap
or bunched in time leave combinations of the weights that the demonstration does not determine.
Both backends give the same warning; the warned fits are indeed bad; well-conditioned fits and
fits with a ridge do not warn."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from helpers import BACKENDS, N_KERNELS, Q, T, Y

import dmpkit
from dmpkit._constants import ILL_CONDITIONED_COND

#: The usual demonstration without the 45 samples from 0.5 s to 0.676 s (a logger that dropped a
#: seventh of the motion): 256 samples, cond(Φ) ≈ 4e9 with 50 kernels.
GAP = np.r_[0:125, 170:301]
#: Its samples in the first 0.3 s and the last 0.2 s only: the kernels between have no sample
#: (cond(Φ) at round-off's limit).
BUNCHED = np.r_[0:76, 250:301]
#: The kernels of the gap case: 20 would bridge the gap (cond ≈ 400).
GAP_KERNELS = 50
#: A warned fit is bad when its reproduction from the demonstration's start to its goal is
#: farther from some sample than the whole demonstration spans (0.65 m): it has left it.
LEFT_THE_DEMO = float(np.max(np.linalg.norm(Y - Y[0], axis=1)))
#: A warned fit's weights are huge when they exceed this many times the largest weight of the
#: well-conditioned fit of the whole demonstration (the size of the forcing targets, ~4e3): the
#: forcing term is then a near cancellation of terms a thousand times its size.
HUGE_WEIGHTS = 1e3
#: A well-conditioned fit reproduces the demonstration to a few millimetres (the kernels'
#: resolution and the rollout's step).
REPRODUCES_THE_DEMO = 0.01
DT = 0.002


def fit(backend: str, idx, ridge: float = 0.0, n_kernels: int = GAP_KERNELS, cls=None):
    """A least-squares fit of the demo's samples ``idx``, and the DMPWarnings it drew."""
    cls = cls or dmpkit.PositionDMP
    model = cls(n_kernels=n_kernels, train="ls", ridge=ridge, backend=backend)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        if cls is dmpkit.OrientationDMP:
            model.fit(T[idx], Q[idx])
        elif cls is dmpkit.CartesianDMP:
            model.fit(T[idx], Y[idx], Q[idx])
        else:
            model.fit(T[idx], Y[idx])
    return model, [str(w.message) for w in caught if issubclass(w.category, dmpkit.DMPWarning)]


def reproduction_error(model, idx) -> float:
    """The largest distance of the reproduction (demo start to demo goal) to a sample."""
    r = model.rollout(Y[0], Y[-1], dt=DT)
    k = np.minimum(np.round(T[idx] / DT).astype(int), r.t.shape[0] - 1)
    with np.errstate(over="ignore", invalid="ignore"):
        return float(np.max(np.linalg.norm(r.pos[k] - Y[idx], axis=1)))


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_gap_in_the_samples_warns_and_the_fit_is_bad(backend):
    model, messages = fit(backend, GAP)
    assert len(messages) == 1, messages
    assert messages[0].startswith(
        "least squares (train='ls') on 256 position samples with 50 kernels is ill-conditioned "
        "(condition number 4e9): "
    ), messages
    assert "ridge=1e-6" in messages[0]
    # the warning is justified: the weights dwarf those of the whole demonstration's fit and the
    # reproduction leaves the demonstration
    whole, _ = fit(backend, np.arange(T.shape[0]))
    assert np.max(np.abs(model.weights)) > HUGE_WEIGHTS * np.max(np.abs(whole.weights))
    assert reproduction_error(model, GAP) > LEFT_THE_DEMO
    # fewer kernels bridge the gap
    model, messages = fit(backend, GAP, n_kernels=N_KERNELS)
    assert not messages
    assert reproduction_error(model, GAP) < REPRODUCES_THE_DEMO


@pytest.mark.parametrize("backend", BACKENDS)
def test_bunched_samples_warn_of_a_singular_system(backend):
    model, messages = fit(backend, BUNCHED, n_kernels=N_KERNELS)
    assert len(messages) == 1, messages
    assert "is ill-conditioned (singular to round-off): " in messages[0], messages
    assert "ridge=" in messages[0]
    whole, _ = fit(backend, np.arange(T.shape[0]), n_kernels=N_KERNELS)
    assert np.max(np.abs(model.weights)) > HUGE_WEIGHTS * np.max(np.abs(whole.weights))
    assert reproduction_error(model, BUNCHED) > LEFT_THE_DEMO


def test_both_backends_give_the_same_warnings():
    for idx, n in [(GAP, GAP_KERNELS), (BUNCHED, N_KERNELS)]:
        for cls in (dmpkit.PositionDMP, dmpkit.DMP, dmpkit.OrientationDMP, dmpkit.CartesianDMP):
            rust = fit("rust", idx, n_kernels=n, cls=cls)[1]
            numpy = fit("numpy", idx, n_kernels=n, cls=cls)[1]
            assert rust == numpy, (cls, rust, numpy)
            assert rust, cls


@pytest.mark.parametrize("backend", BACKENDS)
def test_each_part_names_its_samples(backend):
    _, messages = fit(backend, BUNCHED, n_kernels=N_KERNELS, cls=dmpkit.CartesianDMP)
    assert [m.split(" with ")[0] for m in messages] == [
        "least squares (train='ls') on 127 position samples",
        "least squares (train='ls') on 127 orientation samples",
    ]
    _, messages = fit(backend, BUNCHED, n_kernels=N_KERNELS, cls=dmpkit.DMP)
    assert messages[0].startswith("least squares (train='ls') on 127 demonstrated samples")


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("n_kernels", [N_KERNELS, 100])
def test_the_usual_demonstration_does_not_warn(backend, n_kernels):
    # cond(Φ) ≈ 250 (20 kernels) and 500 (100), far below ILL_CONDITIONED_COND
    with warnings.catch_warnings():
        warnings.simplefilter("error", dmpkit.DMPWarning)
        model = dmpkit.PositionDMP(n_kernels=n_kernels, train="ls", backend=backend).fit(T, Y)
        dmpkit.CartesianDMP(n_kernels=n_kernels, train="ls", backend=backend).fit(T, Y, Q)
    assert reproduction_error(model, np.arange(T.shape[0])) < REPRODUCES_THE_DEMO


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("idx", [GAP, BUNCHED], ids=["gap", "bunched"])
def test_a_ridge_or_lwr_does_not_warn(backend, idx):
    with warnings.catch_warnings():
        warnings.simplefilter("error", dmpkit.DMPWarning)
        dmpkit.PositionDMP(n_kernels=GAP_KERNELS, train="ls", ridge=1e-6, backend=backend).fit(
            T[idx], Y[idx]
        )
        dmpkit.PositionDMP(n_kernels=GAP_KERNELS, backend=backend).fit(T[idx], Y[idx])


@pytest.mark.parametrize("backend", BACKENDS)
def test_the_warning_can_be_an_error_and_keeps_the_model(backend):
    model = dmpkit.PositionDMP(n_kernels=GAP_KERNELS, train="ls", backend=backend)
    with warnings.catch_warnings():
        warnings.simplefilter("error", dmpkit.DMPWarning)
        with pytest.raises(dmpkit.DMPWarning, match="ridge="):
            model.fit(T[GAP], Y[GAP])
    assert not model.fitted


def test_the_threshold_is_the_documented_one():
    assert ILL_CONDITIONED_COND == 1e8
