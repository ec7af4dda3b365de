"""The paper's scenarios: shipped demonstrations, what math.md §8 predicts for each formulation, and
``python -m dmpkit reproduce`` end to end."""

from __future__ import annotations

import importlib.util
import json
import math
from pathlib import Path

import numpy as np
import pytest

import dmpkit
from dmpkit import metrics, plotting
from dmpkit import scenarios as sc
from dmpkit.__main__ import format_table, main
from dmpkit.reference.so3 import rodrigues
from dmpkit.study.claims import CLAIMS
from dmpkit.study.generator import POURING_APPROACH_END, R_GOAL_Z, R_OUT_OF_PLANE_MAX

ROOT = Path(__file__).resolve().parents[1]

# math.md §8: a generalised rollout is an exact transform of the reproduction rollout, to round-off
# (README tolerance table: 1e-9 of the motion size; observed ~1e-15).
IDENTITY_TOL = 1e-9
# Training error of the LWR fit, measured as the shape distortion of the reproduction (the DMP
# from the demo's own start to its goal): observed 0.002 (free, N = 100), 0.010 ("R", N = 80,
# its sharp turns are smoothed), 0.003 (pouring). 0.02 bounds a fit that reproduces the shape.
TRAINING_TOL = 0.02
# The original's per-axis scaling S_g (free: diag(1.16, 0.24, 2.95)) stretches the demo's shape
# far beyond the training error: observed 100x (free), 27x (pouring). 10x is a clear margin.
ORIGINAL_DISTORTION_FACTOR = 10.0
# The shipped demos store positions and quaternions as float32 (resolution ~6e-8 m / rad).
FLOAT32_TOL = 1e-6
# Finite-difference speeds of float32 data carry noise ~6e-8 / 2 ms = 3e-5 m/s; "at rest" and the
# bell shape are checked to 1e-3 of the peak speed (0.09-0.17 m/s), 5x above that noise.
REST_REL = 1e-3

FORMULATIONS = ("original", "bio", "global")


@pytest.fixture(scope="module")
def outcomes():
    """Every scenario x formulation, open loop (CLIK is exercised by the command tests)."""
    return {
        name: {f: sc.run(s, f, clik=False) for f in FORMULATIONS}
        for name, s in sc.SCENARIOS.items()
    }


def _rotation(axis, angle_deg):
    return rodrigues(np.asarray(axis, float), math.radians(angle_deg))


# -- the shipped demonstrations --------------------------------------------------------------


@pytest.mark.parametrize("name", sorted(sc.SCENARIOS))
def test_demo_matches_its_scenario(name):
    s, d = sc.SCENARIOS[name], sc.load_demo(name)
    assert d.t[0] == 0.0 and d.t[-1] == pytest.approx(s.demo_duration, abs=1e-12)
    assert np.allclose(np.diff(d.t), 1.0 / sc.DEMO_RATE_HZ, rtol=0, atol=1e-12)
    assert np.allclose(d.pos[0], s.demo_start, atol=FLOAT32_TOL)
    # The "R" ends R_GOAL_Z (0.5 mm) above the scenario's goal: a real pen is never exactly on the
    # table's plane (scripts/make_demos.py); every other coordinate is the scenario's.
    offset = np.array([0.0, 0.0, R_GOAL_Z if name == "planar_r" else 0.0])
    assert np.allclose(d.pos[-1], s.demo_goal + offset, atol=FLOAT32_TOL)
    assert np.allclose(np.linalg.norm(d.quat, axis=1), 1.0, atol=1e-12)
    assert np.all(np.sum(d.quat[1:] * d.quat[:-1], axis=1) > 0)  # sign-continuous
    for q, ref in ((d.quat[0], s.demo_q_start), (d.quat[-1], s.demo_q_goal)):
        assert abs(abs(float(q @ ref)) - 1.0) <= FLOAT32_TOL  # same rotation, either sign


def _is_bell(v, tol):
    k = int(np.argmax(v))
    rise, fall = v[: k + 1], v[k:]
    return bool(
        np.all(rise >= np.maximum.accumulate(rise) - tol)
        and np.all(fall <= np.minimum.accumulate(fall) + tol)
    )


@pytest.mark.parametrize("name", sorted(sc.SCENARIOS))
def test_demo_is_human_like(name):
    d = sc.load_demo(name)
    profiles = [(np.linalg.norm(np.gradient(d.pos, d.t, axis=0), axis=1), False)]
    if not sc.SCENARIOS[name].orientation_fixed:
        omega = np.linalg.norm(metrics.angular_velocity(d.t, d.quat), axis=1)
        profiles.append((omega, True))
    for v, angular in profiles:
        peak = float(v.max())
        assert max(v[0], v[-1]) <= REST_REL * peak, "starts and ends at rest"
        if name == "planar_r":
            # Handwriting: one continuous stroke that slows in the letter's turns.
            inner = v[(d.t > 0.1 * d.t[-1]) & (d.t < 0.9 * d.t[-1])]
            assert inner.min() > 0.05 * peak
        elif name == "pouring" and angular:
            # Two motions of the wrist: the yaw while the bottle is carried upright, then the
            # tilt over the glass; one bell each, at rest between them.
            k = int(np.searchsorted(d.t, POURING_APPROACH_END))
            assert v[k] <= REST_REL * peak
            assert _is_bell(v[: k + 1], REST_REL * peak) and _is_bell(v[k:], REST_REL * peak)
        else:
            assert _is_bell(v, REST_REL * peak)


def test_the_pouring_demo_carries_the_bottle_upright():
    # A person keeps the bottle upright until it is over the glass: while it is carried (farther
    # than 10 cm from the glass) it only turns about the vertical, so its tilt stays the start's
    # (4.1 deg); it tilts to pour at the glass.
    s, d = sc.SCENARIOS["pouring"], sc.load_demo("pouring")
    tilt = metrics.transport_tilt(d.pos, d.quat, s.demo_goal, np.eye(3)[s.tool_axis])
    assert tilt.max_tilt - tilt.tilt[0] < math.radians(0.1)  # float32 rounding only
    assert tilt.tilt[-1] > math.radians(90.0)


def test_demo_files_are_small_and_regenerable():
    data = ROOT / "python" / "dmpkit" / "data"
    assert sum(p.stat().st_size for p in data.glob("*.npz")) < 400_000
    spec = importlib.util.spec_from_file_location("make_demos", ROOT / "scripts" / "make_demos.py")
    make_demos = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(make_demos)
    assert make_demos.main(["--check"]) == 0


def test_unknown_scenario_is_a_clear_error():
    with pytest.raises(dmpkit.DMPError, match="planar_r"):
        sc.load_demo("letter_r")


# -- what math.md §8 predicts --------------------------------------------------------------------


@pytest.mark.parametrize("name", sorted(sc.SCENARIOS))
def test_global_keeps_the_demonstrated_shape(outcomes, name):
    o = outcomes[name]["global"]
    mt = o.metrics
    # y = y0 + s_g R_g (r - y0_d) is a similarity transform of the reproduction r, so its
    # distortion is the reproduction's: the training error.
    assert mt["reproduction_distortion"] < TRAINING_TOL
    assert mt["shape_distortion"] == pytest.approx(mt["reproduction_distortion"], rel=IDENTITY_TOL)
    if not sc.SCENARIOS[name].orientation_fixed:
        demo = sc.load_demo(name)
        e_demo = metrics.orientation_error_curve(demo.quat, demo.quat[-1])
        e_rep = metrics.orientation_error_curve(o.reproduction.quat, demo.quat[-1])
        assert mt["orientation_distortion"] == pytest.approx(
            metrics.shape_distortion(e_demo, e_rep), rel=1e-6
        )


@pytest.mark.parametrize("name", sorted(sc.SCENARIOS))
def test_reported_global_scaling_is_the_one_executed(outcomes, name):
    s, demo = sc.SCENARIOS[name], sc.load_demo(name)
    o = outcomes[name]["global"]
    mt = o.metrics
    m = mt["s_g"] * _rotation(mt["R_g_axis"], mt["R_g_angle_deg"])
    predicted = s.start + (o.reproduction.pos - demo.pos[0]) @ m.T  # math.md §8
    size = float(np.max(np.abs(o.execution.pos - s.start)))
    assert np.max(np.abs(o.execution.pos - predicted)) <= IDENTITY_TOL * size
    assert mt["s_g"] == pytest.approx(
        np.linalg.norm(s.goal - s.start) / np.linalg.norm(demo.pos[-1] - demo.pos[0]), rel=1e-12
    )
    # Speeds scale by s_g exactly (the velocity is s_g R_g times the reproduction's).
    demo_peak = np.max(np.linalg.norm(np.gradient(demo.pos, demo.t, axis=0), axis=1))
    rep_peak = np.max(np.linalg.norm(o.reproduction.vel, axis=1))
    assert mt["peak_speed_ratio"] == pytest.approx(
        mt["s_g"] * rep_peak / demo_peak, rel=IDENTITY_TOL
    )


@pytest.mark.parametrize("name", ["free", "pouring"])
def test_original_distorts_and_its_scaling_is_per_axis(outcomes, name):
    s, demo = sc.SCENARIOS[name], sc.load_demo(name)
    o = outcomes[name]["original"]
    mt = o.metrics
    # y = y0 + S_g (r - y0_d) with S_g = diag(g - y0) diag(g_d - y0_d)^-1 (math.md §8).
    predicted = s.start + (o.reproduction.pos - demo.pos[0]) * np.array(mt["S_g"])
    size = float(np.max(np.abs(o.execution.pos - s.start)))
    assert np.max(np.abs(o.execution.pos - predicted)) <= IDENTITY_TOL * size
    assert mt["shape_distortion"] > ORIGINAL_DISTORTION_FACTOR * mt["reproduction_distortion"]


def test_global_stays_above_the_workbench_when_pouring(outcomes):
    for name in ("pouring", "free"):
        assert outcomes[name]["global"].metrics["workbench_penetration"] == 0.0
        assert outcomes[name]["global"].execution.pos[:, 2].min() > 0.0


def test_planar_r_global_writes_on_the_wall_bio_on_a_table(outcomes):
    s, demo = sc.SCENARIOS["planar_r"], sc.load_demo("planar_r")
    by_f = outcomes["planar_r"]
    mt = by_f["global"].metrics
    # R_g maps the demo's plane (normal: the table's e_z, made perpendicular to the start-goal
    # chord, which rises 0.5 mm over 0.1 m) onto the wall y = 0.67 (math.md §5, planar).
    n_d = (demo.pos[-1] - demo.pos[0]) / np.linalg.norm(demo.pos[-1] - demo.pos[0])
    p_d = np.array([0.0, 0.0, 1.0]) - n_d[2] * n_d
    p_d /= np.linalg.norm(p_d)
    r_g = _rotation(mt["R_g_axis"], mt["R_g_angle_deg"])
    assert np.allclose(r_g @ p_d, [0, -1, 0], atol=1e-12)  # table normal -> wall normal
    # So the execution is off the wall only by the demo's own sub-millimetre departure from that
    # plane, scaled by s_g: exactly (round-off) what the reproduction's is.
    rep = by_f["global"].reproduction.pos
    rep_off = mt["s_g"] * float(np.max(np.abs((rep - demo.pos[0]) @ p_d)))
    assert mt["plane_deviation"] == pytest.approx(rep_off, rel=IDENTITY_TOL, abs=IDENTITY_TOL)
    assert mt["plane_deviation"] <= mt["s_g"] * R_OUT_OF_PLANE_MAX
    assert mt["shape_distortion"] < TRAINING_TOL
    # The letter stays upright and readable (not mirrored): its up (+y on the table) maps to +z
    # up to the in-plane turn of the start-goal chord (5.7 deg on the table, 0 on the wall).
    assert float(r_g[2, 1]) > math.cos(math.radians(6.0))
    # bio cannot turn the plane: it writes the R horizontally, off the wall by its height.
    letter_height = float(np.ptp(demo.pos[:, 1]))
    assert by_f["bio"].metrics["plane_deviation"] > 0.9 * letter_height
    # original encodes the real (not exactly planar) demo, warning that it amplifies z 201x, and
    # then fails (paper, section III): the execution's start and goal share y and z, so its
    # S_g = diag(g - y0) diag(g_d - y0_d)^-1 is diag(1.5, 0, 0) and the letter collapses onto a
    # straight line along x on the wall.
    o = by_f["original"]
    assert o.encodable and any("coordinate z" in w and "amplified" in w for w in o.warnings)
    assert o.metrics["S_g"] == pytest.approx([1.5, 0.0, 0.0], rel=FLOAT32_TOL, abs=0.0)
    assert np.ptp(o.execution.pos[:, 1]) == 0.0 and np.ptp(o.execution.pos[:, 2]) == 0.0
    assert o.metrics["shape_distortion"] > ORIGINAL_DISTORTION_FACTOR * TRAINING_TOL
    # The orientation is held fixed, normal to the wall (tool z-axis along +y).
    q = by_f["global"].execution.quat
    assert np.allclose(q, s.q_start)
    assert by_f["global"].metrics["peak_angular_speed_ratio"] is None


def test_original_refuses_an_exactly_planar_r():
    # A stroke whose start and goal share z exactly (the "R" flattened onto z = 0) cannot be
    # encoded by original at all: its forcing term in z is scaled by g_d - y0_d = 0 (paper,
    # section III; refused when |dz| <= ORIGINAL_REFUSE_REL |delta|, math.md §6). The run says
    # so, and the table prints the refusal in a few words.
    d = sc.load_demo("planar_r")
    flat = sc.Demonstration(d.t, d.pos * [1.0, 1.0, 0.0], d.quat)
    o = sc.run(sc.SCENARIOS["planar_r"], "original", clik=False, demo=flat)
    assert not o.encodable and o.execution is None
    assert "coordinate z" in o.reason and "z" in o.short_reason
    assert o.metrics["encodable"] is False and o.metrics["shape_distortion"] is None
    assert "cannot encode: start and goal share z" in format_table({"planar_r": {"original": o}})
    # global and bio encode it, and global writes it exactly on the wall (round-off only).
    g = sc.run(sc.SCENARIOS["planar_r"], "global", clik=False, demo=flat)
    assert g.encodable and g.metrics["plane_deviation"] <= IDENTITY_TOL


def test_metric_keys(outcomes):
    for by_f in outcomes.values():
        for o in by_f.values():
            assert tuple(o.metrics) == sc.METRIC_KEYS


# -- the command -----------------------------------------------------------------------------

DESIGN_KEYS = {
    "encodable",
    "shape_distortion",
    "plane_deviation",
    "workbench_penetration",
    "peak_speed_ratio",
    "peak_angular_speed_ratio",
}


def _clik_available() -> bool:
    return importlib.util.find_spec("dmpkit.clik") is not None


@pytest.mark.slow
def test_reproduce_end_to_end(tmp_path, capsys):
    assert main(["reproduce", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    for i, name in enumerate(("free", "planar_r", "pouring"), 1):
        assert f"[{i}/3] {name}:" in out  # a progress line per scenario
    data = json.loads((tmp_path / "metrics.json").read_text())
    assert set(data) == {"free", "planar_r", "pouring", "claims"}
    assert [c["id"] for c in data.pop("claims")] == [c.id for c in CLAIMS]
    claims_md = (tmp_path / "claims.md").read_text(encoding="utf-8")
    assert claims_md.count("\n") == len(CLAIMS) + 2  # header, rule, a row per claim
    for by_f in data.values():
        assert set(by_f) == set(FORMULATIONS)
        for mt in by_f.values():
            assert DESIGN_KEYS <= set(mt) and set(mt) == set(sc.METRIC_KEYS)
    # original encodes the real "R" (not exactly planar) and flattens it to a line on the wall
    assert data["planar_r"]["original"]["encodable"] is True
    assert data["planar_r"]["original"]["S_g"][1:] == [0.0, 0.0]
    r_global = data["planar_r"]["global"]
    assert r_global["plane_deviation"] <= r_global["s_g"] * R_OUT_OF_PLANE_MAX
    assert data["pouring"]["global"]["workbench_penetration"] == 0.0
    table = (tmp_path / "table.txt").read_text(encoding="utf-8")
    assert table in out and "planar_r/original: warning" in table  # amplified z, as a note
    if _clik_available():
        robot = data["pouring"]["global"]
        assert isinstance(robot["feasible"], bool)
        assert isinstance(robot["joint_limit_starts"], int)
        assert robot["robot_starts"] == sc.ROBOT_STARTS and robot["base_rule"] == "origin"
        assert robot["robot_label"].startswith("feasible from ")
        # out of reach from the origin: the base is placed by the task's reach margin
        free = data["free"]["global"]
        assert free["base_rule"] == "placed" and "reach-margin rule" in free["robot_note"]
    else:
        assert "CLIK not available" in out
    if plotting.available():
        for name in ("free", "planar_r", "pouring"):
            for kind in ("3d", "speed"):
                png = tmp_path / f"{name}_{kind}.png"
                assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
                assert png.stat().st_size < 300_000
    else:
        assert "figures skipped" in out and "dmpkit[plot]" in out


@pytest.mark.slow
def test_reproduce_without_matplotlib_or_clik(tmp_path, capsys, monkeypatch):
    # without matplotlib the figures are skipped with the install hint; --no-clik leaves the
    # robot columns null
    monkeypatch.setattr(plotting, "available", lambda: False)
    assert main(["reproduce", "--out", str(tmp_path), "--no-clik"]) == 0
    out = capsys.readouterr().out
    assert "figures skipped" in out and "dmpkit[plot]" in out
    assert not list(tmp_path.glob("*.png"))
    data = json.loads((tmp_path / "metrics.json").read_text())
    data.pop("claims")
    for by_f in data.values():
        for mt in by_f.values():
            assert all(mt[k] is None for k in sc.CLIK_KEYS)


def test_demo_command_still_runs(capsys):
    assert main(["demo"]) == 0
    out = capsys.readouterr().out
    assert all(f in out for f in FORMULATIONS)


@pytest.mark.parametrize("kind", ["empty", "file", "below_a_file"])
def test_an_unusable_out_folder_is_one_line_and_exit_code_2(tmp_path, capsys, kind):
    a_file = tmp_path / "f.txt"
    a_file.write_text("x")
    out = {"empty": "", "file": str(a_file), "below_a_file": str(a_file / "sub")}[kind]
    assert main(["reproduce", "--out", out, "--no-figures", "--no-clik"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: --out") and err.count("\n") == 1 and "Traceback" not in err


def test_version(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out.strip() == f"dmpkit {dmpkit.__version__}"
