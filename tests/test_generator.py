"""The generator of human-like demonstrations (dmpkit.study.generator): deterministic per seed,
exactly at the scenario's poses and at rest at both ends, bell-shaped speeds whose peak follows
the asymmetry knob, tremor within its knob, the "R" on the table with its bowl meeting its stem,
the bottle upright while carried (paper, section VI), the base path when the variations are off,
and demonstrations every formulation can learn."""

from __future__ import annotations

import dataclasses
import inspect
import subprocess
import sys
import warnings

import numpy as np
import pytest

import dmpkit
from dmpkit import metrics
from dmpkit._constants import ORIGINAL_REFUSE_REL
from dmpkit.scenarios import DEMO_RATE_HZ, SCENARIOS
from dmpkit.study import generator as gen

NAMES = ("free", "planar_r", "pouring")
SEEDS = (0, 1, 7, 2024)
FORMULATIONS = ("original", "bio", "global")
#: Start and goal poses are built exactly (curves evaluated at their ends, exp of the total
#: rotation); what is left is round-off of sums of ~1 m values (observed <= 2e-16).
POSE_TOL = 1e-9
#: Unit norm of the quaternions: one exp and one or two products of unit quaternions (~1e-16).
UNIT_TOL = 1e-12
#: "At rest": speed at the first and last sample relative to the peak. The progress's rate is
#: ``u^p`` with p >= 1.6 near the ends and the tremor is tapered; observed <= 2e-5.
REST_REL = 1e-3
#: Acceleration at the ends relative to the peak: the rate's slope goes as ``u^(p-1)`` (p - 1 >=
#: 0.6), so at the first 2 ms sample it is still a few tenths of a percent; observed <= 0.5 %.
REST_ACC_REL = 1e-2
#: The bell check's slack on the path speed (no tremor): round-off and the arc-length grid
#: only, as for the shipped demos (scripts/make_demos.py).
BELL_TOL_REL = 1e-3
#: The orientation's random bow bends the turn, so the angular speed is one dominant bell whose
#: dips stay below this fraction of its peak (observed <= 4 % over 400 seeds).
ANGULAR_DIP_REL = 0.05
#: The peak speed's time, as a fraction of the motion, matches the drawn fraction to the arc-
#: length grid and one 2 ms sample (of 3.5-9.6 s): 1e-3 is a few samples.
PEAK_TIME_TOL = 1e-3
#: Bernstein's inequality bounds a band-limited signal's speed by 2 pi f_high times its peak; the
#: taper adds its slope (1.875 / TREMOR_TAPER per unit) and the untapered sum may peak above the
#: tapered one near the ends: 25 % margin (observed <= 0.86 of the bound alone).
TREMOR_SPEED_MARGIN = 1.25
#: Share of the tremor's energy within 1 Hz of its band (the taper widens the spectrum a little;
#: observed >= 0.999).
TREMOR_BAND_SHARE = 0.99
#: The "R"'s bowl meets its stem: the stroke comes back within this of its first pass (observed
#: 1.0-2.2 mm over 200 seeds, 1.8 mm for the base letter; a pen line is ~0.5 mm wide, a gap of
#: 5 mm is a visibly open letter).
STROKE_GAP_MAX = 5e-3
#: The bottle's tilt while carried never grows beyond the start's: the transport turns it about
#: the vertical only, so its tilt is unchanged to round-off (observed 3e-16 rad).
TILT_GROWTH_TOL = 1e-9
#: Knobs.off() uses a 20 001-point arc-length grid, base_demo the 200 001-point one: the points
#: agree to the coarse grid's interpolation error (observed 7e-10 m).
ARC_GRID_TOL = 1e-8
#: A path with its variations off but another timing lies on the base path: its distance to the
#: base demo's polyline (samples <= 0.4 mm apart) is the chord error, ~1e-7 m.
ON_PATH_TOL = 1e-6


def _no_tremor(**changes) -> gen.Knobs:
    return dataclasses.replace(gen.Knobs(), tremor=0.0, **changes)


def _speed(d) -> np.ndarray:
    return np.linalg.norm(np.gradient(d.pos, d.t, axis=0), axis=1)


def _dip(v: np.ndarray) -> float:
    """Largest turn back of a profile before and after its peak, relative to the peak."""
    k = int(np.argmax(v))
    rise, fall = v[: k + 1], v[k:]
    back = max(
        np.max(np.maximum.accumulate(rise) - rise), np.max(fall - np.minimum.accumulate(fall))
    )
    return float(back / v.max())


def _approach_end(d) -> float:
    return gen.POURING_APPROACH_END * d.t[-1] / SCENARIOS["pouring"].demo_duration


# -- determinism -----------------------------------------------------------------------------


@pytest.mark.parametrize("name", NAMES)
def test_the_same_seed_gives_the_same_arrays_and_other_seeds_differ(name):
    a, b = gen.generate(name, 5), gen.generate(name, 5)
    for x, y in ((a.t, b.t), (a.pos, b.pos), (a.quat, b.quat)):
        assert np.array_equal(x, y)
    c = gen.generate(name, 6)
    n = min(a.t.shape[0], c.t.shape[0])
    assert not np.array_equal(a.pos[:n], c.pos[:n])
    # numpy's legacy global generator is neither used nor advanced
    before = np.random.get_state()[1].copy()  # noqa: NPY002 (the state under test)
    gen.generate(name, 5)
    assert np.array_equal(np.random.get_state()[1], before)  # noqa: NPY002


def test_a_knob_at_zero_removes_only_its_variation():
    # every variate is drawn whatever the knobs: the same seed without tremor is the same path
    with_tremor = gen.generate("free", 3)
    without = gen.generate("free", 3, _no_tremor())
    diff = np.linalg.norm(with_tremor.pos - without.pos, axis=1)
    assert 0 < diff.max() <= gen.Knobs().tremor
    assert np.array_equal(with_tremor.quat, without.quat)


# -- poses, rest, quaternions, sampling ------------------------------------------------------


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("name", NAMES)
def test_starts_and_ends_exactly_at_the_scenarios_poses_at_rest(name, seed):
    s, d = SCENARIOS[name], gen.generate(name, seed)
    assert np.max(np.abs(d.pos[0] - s.demo_start)) <= POSE_TOL
    assert np.max(np.abs(d.pos[-1] - gen.goal_position(name))) <= POSE_TOL
    for q, ref in ((d.quat[0], s.demo_q_start), (d.quat[-1], s.demo_q_goal)):
        assert abs(abs(float(q @ ref)) - 1.0) <= POSE_TOL
    # sampled at the demo rate over the duration with its jitter
    assert d.t[0] == 0.0 and np.allclose(np.diff(d.t), 1.0 / DEMO_RATE_HZ, rtol=0, atol=1e-12)
    jitter = gen.Knobs().duration_jitter
    assert abs(d.t[-1] / s.demo_duration - 1.0) <= jitter + 1.0 / (DEMO_RATE_HZ * s.demo_duration)
    v = _speed(d)
    acc = np.linalg.norm(np.gradient(np.gradient(d.pos, d.t, axis=0), d.t, axis=0), axis=1)
    assert max(v[0], v[-1]) <= REST_REL * v.max()
    assert max(acc[0], acc[-1]) <= REST_ACC_REL * acc.max()
    if not s.orientation_fixed:
        w = np.linalg.norm(metrics.angular_velocity(d.t, d.quat), axis=1)
        assert max(w[0], w[-1]) <= REST_REL * w.max()


def test_the_planar_r_goal_is_the_documented_offset_above_the_scenarios():
    offset = gen.goal_position("planar_r") - SCENARIOS["planar_r"].demo_goal
    assert np.array_equal(offset, [0.0, 0.0, gen.R_GOAL_Z])
    assert np.array_equal(gen.goal_position("free"), SCENARIOS["free"].demo_goal)
    # larger than original's refusal threshold by far, and sub-millimetre
    delta = np.linalg.norm(gen.goal_position("planar_r") - SCENARIOS["planar_r"].demo_start)
    assert 1e3 * ORIGINAL_REFUSE_REL * delta < gen.R_GOAL_Z < 1e-3


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("name", NAMES)
def test_quaternions_are_unit_and_sign_continuous(name, seed):
    q = gen.generate(name, seed).quat
    assert np.max(np.abs(np.linalg.norm(q, axis=1) - 1.0)) <= UNIT_TOL
    assert np.all(np.sum(q[1:] * q[:-1], axis=1) > 0)


# -- timing ----------------------------------------------------------------------------------


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("name", ["free", "pouring"])
def test_the_speed_is_one_bell_and_the_angular_speed_one_per_wrist_motion(name, seed):
    d = gen.generate(name, seed, _no_tremor())
    v = _speed(d)
    assert _dip(v) <= BELL_TOL_REL
    w = np.linalg.norm(metrics.angular_velocity(d.t, d.quat), axis=1)
    if name == "free":
        assert _dip(w) <= ANGULAR_DIP_REL
    else:
        # the yaw while carried, the tilt over the glass: one bell each, at rest between
        k = int(np.searchsorted(d.t, _approach_end(d)))
        assert w[k] <= REST_REL * w.max()
        assert _dip(w[: k + 1] / w.max()) <= BELL_TOL_REL and _dip(w[k:]) <= ANGULAR_DIP_REL


@pytest.mark.parametrize("peak", [0.42, 0.5, 0.58])
@pytest.mark.parametrize("name", ["free", "pouring"])
def test_the_peak_speed_time_follows_the_asymmetry_knob(name, peak):
    d = gen.generate(name, 11, _no_tremor(asymmetry=(peak, peak)))
    motion = d.t[-1] if name == "free" else _approach_end(d)
    assert d.t[np.argmax(_speed(d))] / motion == pytest.approx(peak, abs=PEAK_TIME_TOL)


def test_peak_times_fall_in_the_asymmetry_range():
    lo, hi = gen.Knobs().asymmetry
    fractions = []
    for seed in range(20):
        d = gen.generate("free", seed, _no_tremor())
        fractions.append(d.t[np.argmax(_speed(d))] / d.t[-1])
    assert lo - PEAK_TIME_TOL <= min(fractions) and max(fractions) <= hi + PEAK_TIME_TOL
    assert max(fractions) - min(fractions) > 0.5 * (hi - lo)  # drawn across the range


def test_bell_progress_is_minimum_jerk_at_the_middle_and_peaks_where_asked():
    u = np.linspace(0.0, 1.0, 4001)
    assert np.array_equal(gen.bell_progress(u, 0.5), gen.min_jerk(u))
    for peak in (0.3, 0.45, 0.7):
        s = gen.bell_progress(u, peak)
        assert s[0] == 0.0 and s[-1] == 1.0 and np.all(np.diff(s) >= 0)
        assert u[np.argmax(np.gradient(s, u))] == pytest.approx(peak, abs=1e-3)
    # close to the closed form just off the middle: the trapezoid rule's error is tiny
    assert np.max(np.abs(gen.bell_progress(u, 0.5 + 1e-12) - gen.min_jerk(u))) < 1e-6


# -- tremor ----------------------------------------------------------------------------------


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("name", NAMES)
def test_the_tremor_stays_within_its_knob_and_its_band(name, seed):
    knobs = gen.Knobs()
    d, smooth = gen.generate(name, seed), gen.generate(name, seed, _no_tremor())
    tremor = d.pos - smooth.pos
    size = np.linalg.norm(tremor, axis=1)
    assert gen.TREMOR_MIN_FRACTION * knobs.tremor * (1 - 1e-9) <= size.max() <= knobs.tremor
    assert size[0] == 0.0 and size[-1] < 1e-12  # tapered: at rest at both ends
    lo, hi = knobs.tremor_band
    bound = (2 * np.pi * hi + 1.875 / gen.TREMOR_TAPER) * knobs.tremor
    dv = np.linalg.norm(np.gradient(tremor, d.t, axis=0), axis=1)
    assert dv.max() <= TREMOR_SPEED_MARGIN * bound
    power = np.abs(np.fft.rfft(tremor, axis=0)) ** 2
    f = np.fft.rfftfreq(tremor.shape[0], 1.0 / DEMO_RATE_HZ)
    band = (f >= lo - 1.0) & (f <= hi + 1.0)
    assert power[band].sum() >= TREMOR_BAND_SHARE * power.sum()
    if name == "planar_r":
        assert np.all(tremor[:, 2] == 0.0)  # the table holds the pen's height


# -- the scenarios' own requirements ---------------------------------------------------------


@pytest.mark.parametrize("seed", range(6))
def test_planar_r_stays_on_the_table_and_its_bowl_meets_its_stem(seed):
    d = gen.generate("planar_r", seed)
    assert np.max(np.abs(d.pos[:, 2])) <= gen.R_OUT_OF_PLANE_MAX
    assert np.all(d.quat == SCENARIOS["planar_r"].demo_q_start)  # the pen's orientation is fixed
    assert metrics.stroke_gap(d.pos, d.pos).demo_gap < STROKE_GAP_MAX
    # still an "R": its height (along y) and width are the base letter's within 50 %
    base = gen.base_demo("planar_r")
    for axis in (0, 1):
        assert np.ptp(d.pos[:, axis]) == pytest.approx(np.ptp(base.pos[:, axis]), rel=0.5)
    # and original can encode it (start and goal z differ by R_GOAL_Z)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", dmpkit.DMPWarning)  # z is amplified: expected
        dmpkit.PositionDMP(formulation="original").fit(d.t, d.pos)


def test_an_exactly_planar_r_is_refused_by_original():
    d = gen.generate("planar_r", 0)
    with pytest.raises(dmpkit.DMPError, match="coordinate z"):
        dmpkit.PositionDMP(formulation="original").fit(d.t, d.pos * [1.0, 1.0, 0.0])


@pytest.mark.parametrize("seed", SEEDS)
def test_pouring_carries_the_bottle_upright_then_tilts_it_over_the_glass(seed):
    s, d = SCENARIOS["pouring"], gen.generate("pouring", seed)
    axis = np.eye(3)[s.tool_axis]
    tilt = metrics.transport_tilt(d.pos, d.quat, s.demo_goal, axis)
    assert tilt.max_tilt - tilt.tilt[0] <= TILT_GROWTH_TOL
    # the tilt to pour happens after the approach, at the glass
    k = int(np.searchsorted(d.t, _approach_end(d)))
    assert np.max(tilt.tilt[:k]) - tilt.tilt[0] <= TILT_GROWTH_TOL
    assert np.max(np.linalg.norm(d.pos[k:] - s.demo_goal, axis=1)) <= gen.Knobs().tremor
    assert tilt.tilt[-1] > np.radians(90.0)


def test_swing_twist_splits_a_rotation_into_yaw_then_tilt():
    s = SCENARIOS["pouring"]
    r_twist, r_swing = gen.swing_twist(s.demo_q_start, s.demo_q_goal)
    assert np.allclose(r_twist[:2], 0.0, atol=1e-15) and abs(r_swing[2]) < 1e-15
    q = gen.rotate(gen.rotate(s.demo_q_start, r_twist[None])[0], r_swing[None])[0]
    assert abs(abs(float(q @ s.demo_q_goal)) - 1.0) < 1e-12
    with pytest.raises(dmpkit.DMPError, match="half turn"):
        gen.swing_twist(np.array([1.0, 0, 0, 0]), np.array([0.0, 1.0, 0, 0]))


# -- variations off --------------------------------------------------------------------------


@pytest.mark.parametrize("name", NAMES)
def test_with_every_variation_off_it_is_the_base_demonstration(name):
    base, d = gen.base_demo(name), gen.generate(name, 123, gen.Knobs.off())
    assert np.array_equal(base.t, d.t)
    assert np.max(np.abs(base.pos - d.pos)) <= ARC_GRID_TOL
    assert np.max(np.abs(base.quat - d.quat)) <= ARC_GRID_TOL


@pytest.mark.parametrize("name", NAMES)
def test_curvature_zero_gives_the_base_path_plus_the_tremor(name):
    off = gen.Knobs.off()
    base = gen.base_demo(name)
    d = gen.generate(name, 9, dataclasses.replace(off, tremor=gen.Knobs().tremor))
    assert 0 < np.max(np.linalg.norm(d.pos - base.pos, axis=1)) <= gen.Knobs().tremor
    # with another timing (asymmetry drawn) the points still lie on the base path
    d = gen.generate(name, 9, dataclasses.replace(off, asymmetry=(0.4, 0.55)))
    a, b = base.pos[:-1], base.pos[1:]
    seg = b - a
    length2 = np.maximum(np.einsum("ij,ij->i", seg, seg), 1e-300)
    worst = 0.0
    for p in d.pos[::7]:
        w = np.clip(np.einsum("ij,ij->i", p - a, seg) / length2, 0.0, 1.0)
        worst = max(worst, float(np.min(np.linalg.norm(a + w[:, None] * seg - p, axis=1))))
    assert worst <= ON_PATH_TOL


def test_the_base_demonstrations_are_the_shipped_files():
    from dmpkit.scenarios import load_demo

    for name in NAMES:
        base, shipped = gen.base_demo(name), load_demo(name)
        assert np.array_equal(base.t, shipped.t)
        assert np.max(np.abs(base.pos - shipped.pos)) <= 1e-6  # float32 storage
        assert np.max(np.abs(base.quat - shipped.quat)) <= 1e-6


# -- learnable, fast, checked inputs ---------------------------------------------------------


@pytest.mark.parametrize("seed", SEEDS[:2])
@pytest.mark.parametrize("name", ["free", "pouring"])
@pytest.mark.parametrize("formulation", FORMULATIONS)
def test_every_formulation_can_learn_a_generated_demo(formulation, name, seed):
    d = gen.generate(name, seed)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", dmpkit.DMPWarning)
        dmp = dmpkit.CartesianDMP(formulation=formulation).fit(d.t, d.pos, d.quat)
    rep = dmp.rollout(d.pos[0], d.pos[-1], d.quat[0], d.quat[-1], 1.0 / DEMO_RATE_HZ)
    assert np.linalg.norm(rep.pos[-1] - d.pos[-1]) < 1e-2


def test_bad_inputs_are_clear_errors():
    with pytest.raises(dmpkit.DMPError, match="planar_r"):
        gen.generate("letter_r", 0)
    with pytest.raises(dmpkit.DMPError, match="Knobs"):
        gen.generate("free", 0, knobs={"tremor": 0.0})
    for bad in (
        {"curvature": -0.1},
        {"tremor": float("nan")},
        {"asymmetry": (0.2, 0.5)},
        {"asymmetry": (0.6, 0.5)},
        {"asymmetry": 0.5},
        {"tremor_band": (0.0, 12.0)},
        {"duration_jitter": 1.0},
    ):
        with pytest.raises(dmpkit.DMPError, match="Knobs"):
            gen.Knobs(**bad)


# -- layering and documentation --------------------------------------------------------------


def test_import_dmpkit_does_not_load_the_study_and_the_generator_is_light():
    code = (
        "import sys, dmpkit; a = [m for m in sys.modules if m.startswith('dmpkit.study')]; "
        "import dmpkit.study.generator; "
        "b = [m for m in sys.modules if m.split('.')[:2] in (['dmpkit', 'reference'], "
        "['dmpkit', 'clik'], ['dmpkit', 'robots'], ['dmpkit', 'plotting'])]; print(a, b)"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert res.stdout.strip() == "[] []"


def test_the_generators_public_api_is_documented():
    validate = pytest.importorskip("numpydoc.validate").validate
    from test_docstrings import CONTENT_CHECKS

    names = []
    for name in gen.__all__:
        obj = getattr(gen, name)
        if inspect.isfunction(obj) or inspect.isclass(obj):
            names.append(f"{obj.__module__}.{obj.__qualname__}")
    names.append("dmpkit.study.generator.Knobs.off")
    for name in names:
        errors = [(c, m) for c, m in validate(name)["errors"] if c in CONTENT_CHECKS]
        assert not errors, (name, errors)
