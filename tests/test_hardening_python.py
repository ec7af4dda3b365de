"""Hardening of the pure-Python layer: time stamps (datetime/timedelta, near duplicates, masked
arrays), complex and huge inputs, truncated echoes of user values, scale-free plane normals,
atomic saves, bounded and UTF-8-checked loads, transactional fits, and copy/pickle of models.

Anything that could hang or exhaust memory runs in a child process with a timeout (and, where
memory could blow up, an address-space limit), so a regression fails the test instead of the
machine."""

from __future__ import annotations

import subprocess
import sys
import textwrap
import warnings

import numpy as np
import pytest
from conftest import BACKENDS, N_KERNELS, Q0, QG, Y0, G, Q, T, Y, fitted

import dmpkit
from dmpkit import _validate

#: A child process that has not finished after this long is hung (each does < 5 s of work).
CHILD_TIMEOUT_S = 120.0
#: Address space a memory-bounded child may add to what it has after its imports: far below the
#: gigabytes an unbounded read or allocation would take, far above what the work needs.
CHILD_EXTRA_ADDRESS_SPACE = 512 << 20
#: 500 Hz, the sample rate of the shipped demonstrations.
DT_500HZ = 0.002
#: Relative agreement of R_g for a unit normal and the same normal scaled by 1e±300: the scaled
#: normal is divided by its largest component first, which rounds at most once per component.
SCALE_FREE_RTOL = 4 * np.finfo(float).eps


def run_child(code: str, *, memory_bound: bool = False) -> str:
    """Runs ``code`` in a fresh interpreter (after ``import dmpkit``) and returns its stdout;
    fails the test on a non-zero exit or a timeout. With ``memory_bound`` the child's address
    space is capped at its size after the imports plus CHILD_EXTRA_ADDRESS_SPACE."""
    prelude = textwrap.dedent(
        f"""
        import os, resource, sys
        import numpy as np
        import dmpkit
        if {memory_bound!r}:
            with open("/proc/self/status") as fh:
                vm = next(int(line.split()[1]) * 1024 for line in fh if line.startswith("VmSize:"))
            cap = vm + {CHILD_EXTRA_ADDRESS_SPACE}
            resource.setrlimit(resource.RLIMIT_AS, (cap, cap))
        """
    )
    proc = subprocess.run(
        [sys.executable, "-c", prelude + textwrap.dedent(code)],
        capture_output=True,
        text=True,
        timeout=CHILD_TIMEOUT_S,
        cwd=str(__import__("pathlib").Path(__file__).parent),
    )
    assert proc.returncode == 0, f"child failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr}"
    return proc.stdout


def P(b, **kw):
    return dmpkit.PositionDMP(backend=b, **{"n_kernels": N_KERNELS, **kw})


def O(b, **kw):  # noqa: E743
    return dmpkit.OrientationDMP(backend=b, **{"n_kernels": N_KERNELS, **kw})


def C(b, **kw):
    return dmpkit.CartesianDMP(backend=b, **{"n_kernels": N_KERNELS, **kw})


def demo_at(t):
    """The conftest demo's shape resampled at the time stamps ``t`` (any spacing)."""
    s = (t - t[0]) / (t[-1] - t[0])
    mj = 10 * s**3 - 15 * s**4 + 6 * s**5
    y = Y0 + mj[:, None] * (G - Y0) + 0.05 * np.sin(np.pi * s)[:, None] * np.array([0, 1.0, 1])
    q = np.array([np.interp(s, T / T[-1], Q[:, j]) for j in range(4)]).T
    return y, q


# ==============================================================================================
# time stamps


def _500hz_with_inserted(after: int, stamp: float) -> np.ndarray:
    t = np.arange(501) * DT_500HZ
    return np.insert(t, after + 1, stamp)


NEAR_DUPLICATES = [
    pytest.param(_500hz_with_inserted(200, 200 * DT_500HZ + 1e-9), id="1ns-step"),
    pytest.param(_500hz_with_inserted(200, np.nextafter(200 * DT_500HZ, 1.0)), id="1ulp-step"),
]


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("t", NEAR_DUPLICATES)
@pytest.mark.parametrize("kind", ["position", "orientation", "cartesian"])
def test_near_duplicate_time_stamp_is_refused_naming_the_index(backend, t, kind):
    y, q = demo_at(t)
    fit = {
        "position": lambda: P(backend).fit(t, y),
        "orientation": lambda: O(backend).fit(t, q),
        "cartesian": lambda: C(backend).fit(t, y, q),
    }[kind]
    with pytest.raises(dmpkit.DMPError) as info:
        fit()
    msg = str(info.value)
    assert msg.startswith("t: the step from t[200] = 0.4 to t[201] = "), msg
    median = float(np.median(np.diff(t)))  # 0.002 up to the round-off of the stamps
    assert abs(median - DT_500HZ) < 1e-15
    assert f"median step {median!r} s" in msg and "drop the duplicate sample t[201]" in msg


@pytest.mark.parametrize("backend", BACKENDS)
def test_time_stamps_with_jitter_from_half_to_twice_the_step_are_accepted(backend):
    rng = np.random.default_rng(7)
    steps = DT_500HZ * rng.uniform(0.5, 2.0, 500)
    steps[:2] = (0.5 * DT_500HZ, 2.0 * DT_500HZ)  # both extremes present
    t = np.concatenate([[0.0], np.cumsum(steps)])
    y, q = demo_at(t)
    m = C(backend).fit(t, y, q)
    assert m.fitted and np.all(np.isfinite(m.weights))


@pytest.mark.parametrize("backend", BACKENDS)
def test_near_duplicate_threshold_is_min_step_rel_of_the_median(backend):
    from dmpkit._constants import MIN_STEP_REL

    for ratio, refused in ((0.99 * MIN_STEP_REL, True), (1.01 * MIN_STEP_REL, False)):
        t = _500hz_with_inserted(300, 300 * DT_500HZ + ratio * DT_500HZ)
        y, _ = demo_at(t)
        if refused:
            with pytest.raises(dmpkit.DMPError, match=r"^t: the step from t\[300\]"):
                P(backend).fit(t, y)
        else:
            assert P(backend).fit(t, y).fitted


def _stamps_ns():
    # 500 Hz with sub-microsecond offsets, in 2024: as float seconds since the epoch these
    # would round to ~240 ns, so only an integer-exact conversion reproduces them
    offsets = np.arange(301) * 2_000_000 + (np.arange(301) % 7) * 37
    return np.datetime64("2024-05-01T12:00:00", "ns") + offsets.astype("m8[ns]"), offsets


def test_datetime64_stamps_are_exact_seconds_from_the_first_sample():
    stamps, offsets = _stamps_ns()
    expected = offsets / 1e9
    np.testing.assert_array_equal(_validate.as_times(stamps), expected)
    np.testing.assert_array_equal(_validate.as_times(stamps - stamps[0]), expected)  # m8[ns]
    np.testing.assert_array_equal(_validate.as_times(list(stamps)), expected)
    days = np.array(["2020-01-01", "2020-01-02", "2020-01-04"], dtype="M8[D]")
    np.testing.assert_array_equal(_validate.as_times(days), [0.0, 86400.0, 259200.0])
    months = np.array(["2020-01", "2020-02", "2020-03"], dtype="M8[M]")  # 31 and 29 days
    np.testing.assert_array_equal(_validate.as_times(months), [0.0, 2678400.0, 5184000.0])
    ms10 = np.array([0, 1, 3], dtype="m8[10ms]")
    np.testing.assert_array_equal(_validate.as_times(ms10), [0.0, 0.01, 0.03])


@pytest.mark.parametrize("backend", BACKENDS)
def test_fit_on_datetime_stamps_equals_fit_on_their_seconds(backend):
    stamps, offsets = _stamps_ns()
    seconds = offsets / 1e9
    y, q = demo_at(seconds)
    a = C(backend).fit(stamps, y, q)
    b = C(backend).fit(seconds, y, q)
    np.testing.assert_array_equal(a.weights, b.weights)
    np.testing.assert_array_equal(a.orientation_weights, b.orientation_weights)
    assert a.duration_demo == b.duration_demo == offsets[-1] / 1e9


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize(
    "t, regex",
    [
        pytest.param(
            np.array(["2020-01-01", "NaT", "2020-01-03"], dtype="M8[D]"),
            r"^t: contains NaT \(a missing time stamp\) at index 1",
            id="NaT",
        ),
        pytest.param(
            np.array([0, 1, 2], dtype="m8[M]"),
            r"^t: a timedelta64\[M\] array has no fixed length in seconds",
            id="months",
        ),
        pytest.param(
            np.array([0, 1, 2], dtype="m8"),
            r"^t: a timedelta64 array has no fixed length in seconds",
            id="no-unit",
        ),
        pytest.param(
            np.array([__import__("datetime").datetime(2020, 1, 1, 0, 0, s) for s in range(3)]),
            r"(?s)^t: cannot be converted.*datetime64 / timedelta64 array",
            id="datetime-objects",
        ),
    ],
)
def test_bad_datetime_stamps_are_clear_errors(backend, t, regex):
    with pytest.raises(dmpkit.DMPError, match=regex):
        P(backend).fit(t, Y[:3])


# ==============================================================================================
# masked arrays


def _masked(a, index):
    m = np.ma.masked_array(np.array(a, dtype=float), mask=False)
    m[index] = np.ma.masked
    return m


MASKED = [
    ("t", r"^t: a masked array .*first at index 7", lambda b: P(b).fit(_masked(T, 7), Y)),
    ("y", r"^y: .*first at index \(4, 2\)", lambda b: P(b).fit(T, _masked(Y, (4, 2)))),
    ("q", r"^q: .*first at index \(9, 0\)", lambda b: O(b).fit(T, _masked(Q, (9, 0)))),
    ("start", r"^start: .*index 1", lambda b: fitted("position", b).rollout(_masked(Y0, 1), G)),
    ("goal", r"^goal: .*index 0", lambda b: fitted("position", b).start(Y0, _masked(G, 0))),
    (
        "starts",
        r"^starts: .*index \(1, 1\)",
        lambda b: fitted("position", b).rollout_batch(_masked([Y0, Y0], (1, 1)), [G, G]),
    ),
    (
        "q_goal",
        r"^q_goal: .*index 3",
        lambda b: fitted("orientation", b).rollout(Q0, _masked(QG, 3)),
    ),
    (
        "workbench-normal",
        r"^rotation\.normal: .*index 2",
        lambda b: fitted("position", b).rollout(
            Y0, G, rotation=dmpkit.Workbench(_masked([0, 0, 1], 2))
        ),
    ),
    (
        "rotation-matrix",
        r"^rotation: .*index \(0, 1\)",
        lambda b: fitted("position", b).rollout(Y0, G, rotation=_masked(np.eye(3), (0, 1))),
    ),
    (
        "scaling_rotation",
        r"^new_dir: .*index 0",
        lambda b: dmpkit.scaling_rotation([1, 0, 0], _masked([0, 1, 0], 0), backend=b),
    ),
]


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("regex, call", [pytest.param(r, c, id=i) for i, r, c in MASKED])
def test_masked_elements_are_refused_naming_the_argument(backend, regex, call):
    with pytest.raises(dmpkit.DMPError, match=regex) as info:
        call(backend)
    assert "fill or drop masked samples" in str(info.value)


@pytest.mark.parametrize("backend", BACKENDS)
def test_masked_arrays_without_masked_elements_are_their_data(backend):
    def ma(a):
        return np.ma.masked_array(np.array(a, dtype=float), mask=False)

    a = C(backend).fit(ma(T), ma(Y), ma(Q)).rollout(ma(Y0), ma(G), ma(Q0), ma(QG), 0.01)
    b = fitted("cartesian", backend).rollout(Y0, G, Q0, QG, 0.01)
    np.testing.assert_array_equal(a.pos, b.pos)
    np.testing.assert_array_equal(a.quat, b.quat)


# ==============================================================================================
# complex input


COMPLEX = [
    (
        "custom-matrix",
        lambda b: fitted("position", b).rollout(Y0, G, rotation=np.eye(3) * (1 + 0j)),
    ),
    (
        "custom-matrix-list",
        lambda b: fitted("position", b).rollout(Y0, G, rotation=(np.eye(3) * (1 + 0j)).tolist()),
    ),
    (
        "workbench-normal",
        lambda b: fitted("position", b).rollout(Y0, G, rotation=dmpkit.Workbench([0, 0, 1 + 0j])),
    ),
    (
        "planar-exec-normal",
        lambda b: fitted("position", b).rollout(
            Y0, G, rotation=dmpkit.Planar(np.array([0, 0, 1], dtype=complex))
        ),
    ),
    (
        "planar-demo-normal",
        lambda b: fitted("position", b).rollout(
            Y0, G, rotation=dmpkit.Planar([0, 0, 1], np.array([0, 1j, 1]))
        ),
    ),
    (
        "orientation-workbench",
        lambda b: fitted("orientation", b).rollout(Q0, QG, rotation=dmpkit.Workbench([1j, 0, 1])),
    ),
    (
        "scaling_rotation-matrix",
        lambda b: dmpkit.scaling_rotation([1, 0, 0], [1, 0, 0], np.eye(3) + 0j, backend=b),
    ),
    ("t", lambda b: P(b).fit(T + 0j, Y)),
]


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("call", [pytest.param(c, id=i) for i, c in COMPLEX])
def test_complex_input_is_refused_without_a_complex_warning(backend, call):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a ComplexWarning would fail here
        with pytest.raises(dmpkit.DMPError, match=r"complex values are not accepted"):
            call(backend)


# ==============================================================================================
# scale-free plane normals


def _r_g(backend, normal_scale, kind):
    n_d, n = [1.0, 0.2, -0.1], [0.3, 1.0, 0.4]
    if kind == "workbench":
        rot = dmpkit.Workbench(normal_scale * np.array([0.1, 0.2, 1.0]))
    else:
        rot = dmpkit.Planar(
            normal_scale * np.array([0.3, -0.2, 1.0]), normal_scale * np.array([0.0, 0.1, 1.0])
        )
    return dmpkit.scaling_rotation(n_d, n, rot, backend=backend)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("kind", ["workbench", "planar"])
@pytest.mark.parametrize("scale", [1e300, 1e-300])
def test_scaling_rotation_does_not_depend_on_the_normal_length(backend, kind, scale):
    unit = _r_g(backend, 1.0, kind)
    scaled = _r_g(backend, scale, kind)
    np.testing.assert_allclose(scaled, unit, rtol=0, atol=SCALE_FREE_RTOL)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("scale", [1e300, 1e-300])
def test_scaling_rotation_does_not_depend_on_the_direction_lengths(backend, scale):
    unit = dmpkit.scaling_rotation([1.0, 0.2, -0.1], [0.3, 1.0, 0.4], backend=backend)
    scaled = dmpkit.scaling_rotation(
        scale * np.array([1.0, 0.2, -0.1]), scale * np.array([0.3, 1.0, 0.4]), backend=backend
    )
    np.testing.assert_allclose(scaled, unit, rtol=0, atol=SCALE_FREE_RTOL)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("scale", [1e300, 1e-300])
def test_rollouts_do_not_depend_on_the_normal_length(backend, scale):
    m = fitted("cartesian", backend)
    goal = G + [0.0, 0.2, 0.3]
    for rot in (dmpkit.Workbench, lambda n: dmpkit.Planar(n, [0.0, 0.0, 1.0])):
        a = m.rollout(Y0, goal, Q0, QG, 0.01, rotation=rot(np.array([0.2, -0.3, 1.0])))
        b = m.rollout(Y0, goal, Q0, QG, 0.01, rotation=rot(scale * np.array([0.2, -0.3, 1.0])))
        np.testing.assert_allclose(b.pos, a.pos, rtol=0, atol=SCALE_FREE_RTOL * 10)
        np.testing.assert_allclose(b.quat, a.quat, rtol=0, atol=SCALE_FREE_RTOL * 10)


def test_reference_rotation_is_scale_free_when_called_directly():
    from dmpkit.reference import scaling_rotation as ref

    n_d, n = np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.6, 0.8])
    for spec in (
        lambda s: ("workbench", s * np.array([0.1, 0.2, 1.0]), None, None),
        lambda s: ("planar", s * np.array([0.3, -0.2, 1.0]), s * np.array([0, 0.1, 1.0]), None),
    ):
        unit = ref(n_d, n, spec(1.0))
        for scale in (1e300, 1e-300):
            np.testing.assert_allclose(ref(n_d, n, spec(scale)), unit, rtol=0, atol=1e-15)


@pytest.mark.parametrize(
    "backend",
    [
        pytest.param("rust", marks=pytest.mark.xfail(strict=False, reason="core side pending")),
        "numpy",
    ],
)
@pytest.mark.parametrize("dt", [1e30, 1e300])
def test_a_huge_runner_step_suggests_the_largest_stable_step(backend, dt):
    """The refusal of a huge step names the largest stable one (4 tau / alpha_z for critically
    damped Euler), not 0, so following the advice works."""
    m = fitted("position", backend)
    with pytest.raises(dmpkit.DMPError, match=r"use dt <= ") as info:
        m.start(Y0, G).step(dt)
    suggested = float(str(info.value).split("use dt <= ")[1].split(" ")[0])
    assert suggested == pytest.approx(4 * m.tau_demo / m.params["alpha_z"], rel=1e-3)
    m.start(Y0, G).step(suggested)
