"""The paper's claims, each measured: a table of claim, section, metric, value and a verdict
computed from the value with a threshold fixed here before anything runs.

Verdicts: ``shown`` (the measured number supports the claim), ``not shown`` (the event the claim
predicts does not happen here), ``contradicted`` (the opposite of a positive claim is measured),
``depends on ...`` (it holds under one reading or setting and not another, named in the note).
The study over many generated demonstrations adds, per claim, how often its event happens.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._task_metrics import EARLY_FRACTION
from ..metrics import stroke_gap
from ..scenarios import SCENARIOS, Demonstration, Outcome, load_demo
from . import evidence as ev

__all__ = [
    "CLAIMS",
    "Claim",
    "ClaimResult",
    "Evidence",
    "as_json",
    "collect",
    "evaluate",
    "summary",
    "to_markdown",
]

SHOWN, NOT_SHOWN, CONTRADICTED = "shown", "not shown", "contradicted"

# -- thresholds, fixed before any run -----------------------------------------------------------
#: A shape is kept when its distortion is within this of the reproduction's own (the training
#: error): global's execution is the reproduction moved, turned and scaled (docs/math.md §8).
KEPT_SHAPE_MARGIN = 0.005
#: A shape is distorted when its distortion exceeds this: about 5 % of the motion's size out of
#: place after the best similarity fit, ten times the training errors seen here.
DISTORTED = 0.05
#: ``original``'s per-axis scaling is axis-wise when its largest and smallest ratio differ by
#: more than this factor (1 would be a uniform scaling).
AXISWISE_RATIO = 1.5
#: A pattern is lost along a coordinate when the execution's extent there falls below this
#: fraction of the demonstration's.
LOST_EXTENT = 0.05
#: Poor tracking: the execution is farther than this from its goal at the nominal end (m).
GOAL_MISS = 0.01
#: Off the plane: the path leaves the execution plane by more than this (m).
OFF_PLANE = 0.01
#: The orientation pattern is kept when the distortion of the orientation-error curve is below
#: this (a few times the position training errors seen here).
ORIENTATION_KEPT = 0.01
FORMULATIONS = ("original", "bio", "global")
#: A frame change moves a frame-independent execution by round-off only (m).
FRAME_TOL = 1e-9
#: An early burst: the speed's peak in the first 20 % of the motion is at least this fraction
#: of the whole motion's peak (a bell-shaped reach has about 0.4 there).
EARLY_BURST_RATIO = 0.9
#: The stroke of the "R" is broken ("unconnected") when its return point opens by more than this
#: fraction of the demonstrated stroke's length (a 20 cm stroke: 1 cm).
OPEN_STROKE = 0.05
#: Small and large displacements of the section III sweep (fractions of the demonstrated
#: start-to-goal distance).
SMALL_DISPLACEMENT, LARGE_DISPLACEMENT = 0.1, 1.0
#: The bottle is kept upright while carried when its tilt grows by less than this (degrees).
UPRIGHT_GAIN_DEG = 15.0
#: A robot event is shown when it happens from at least this share of the start configurations
#: (from fewer but some, the verdict depends on the start).
MAJORITY = 0.5
#: Critical tilt (degrees) at which a spill verdict is read; the note gives the others.
SPILL_VERDICT_DEG = 75
#: The paper's printed orientation numbers of the free-space simulation (section V).
PAPER_S_G_Q, PAPER_THETA_Q = 1.58, 0.25


@dataclass
class Evidence:
    """What the claims are measured on: the reproduction's outcomes per scenario and
    formulation, the demonstrations, and the extra measurements of :mod:`.evidence`.

    Parameters
    ----------
    results : dict
        ``results[scenario][formulation]``: the reproduction's :class:`Outcome` of each
        formulation on each scenario (its execution, its metrics, or its refusal).
    demos : dict
        Scenario name -> the :class:`Demonstration` the formulations were trained on.
    extra : dict, optional
        The measurements of :mod:`.evidence` the claims read besides the outcomes' metrics, as
        :func:`collect` fills them: ``sweep``, ``shared_z``, ``frame``, ``printed`` (``short``
        and ``long``), ``eq6``, ``pour`` and ``stroke`` (by formulation); empty by default.
    """

    results: dict[str, dict[str, Outcome]]
    demos: dict[str, Demonstration]
    extra: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class ClaimResult:
    """One row of the claim table.

    Parameters
    ----------
    id : str
        The claim's id, its section and number, e.g. ``"III.1"``.
    section : str
        The paper's section the claim is made in (``"III"`` to ``"VI"``).
    claim : str
        The claim, in words.
    metric : str
        What is measured to check it (and, where it matters, in which scenario).
    value : str
        The measured value(s) as text, for the table.
    verdict : str
        ``"shown"``, ``"not shown"``, ``"contradicted"`` or ``"depends on ..."``: read from
        the measured numbers with the thresholds of this module.
    note : str
        How the value was measured and the threshold the verdict was read with.
    numbers : dict
        The numbers behind the value and the verdict (written to ``metrics.json`` as plain
        JSON values by :func:`as_json`).
    study : str or None, default None
        The claim's cell from the study over generated demonstrations (as
        :func:`dmpkit.study.mc.study_cells` words it); ``None`` when no study is attached.
    """

    id: str
    section: str
    claim: str
    metric: str
    value: str
    verdict: str
    note: str
    numbers: dict[str, Any]
    study: str | None = None


@dataclass(frozen=True)
class Claim:
    """A claim of the paper and how it is measured: ``measure(evidence)`` returns the value
    text, the verdict, a note and the numbers behind them.

    Parameters
    ----------
    id : str
        The claim's id, its section and number, e.g. ``"III.1"``.
    section : str
        The paper's section the claim is made in (``"III"`` to ``"VI"``).
    claim : str
        The claim, in words.
    metric : str
        What is measured to check it (and, where it matters, in which scenario).
    measure : callable
        :class:`Evidence` -> ``(value, verdict, note, numbers)``: the value as text, the
        verdict read from it, a note on how it was measured and the numbers behind them.
    """

    id: str
    section: str
    claim: str
    metric: str
    measure: Callable[[Evidence], tuple[str, str, str, dict[str, Any]]]

    def evaluate(self, e: Evidence) -> ClaimResult:
        """This claim's row, measured on ``e``.

        Parameters
        ----------
        e : Evidence
            The outcomes and extra measurements the claim is read from.

        Returns
        -------
        ClaimResult
            The claim's id, section, text and metric with the measured value, verdict, note
            and numbers; its ``study`` is left ``None``.
        """
        value, verdict, note, numbers = self.measure(e)
        return ClaimResult(
            self.id, self.section, self.claim, self.metric, value, verdict, note, numbers
        )


def collect(
    results: dict[str, dict[str, Outcome]], demos: dict[str, Demonstration] | None = None
) -> Evidence:
    """The evidence of the claims: the outcomes and the extra measurements.

    Parameters
    ----------
    results : dict
        ``results[scenario][formulation]``, the reproduction's :class:`Outcome` objects.
    demos : dict, optional
        The demonstrations they were trained on, by scenario; default the shipped ones.

    Returns
    -------
    Evidence
        ``results`` and ``demos`` with ``extra`` filled: the displacement sweep, the execution
        to a goal sharing the start's ``z``, the frame change, the printed numbers' ranges and
        eq. 6 as printed (all on the free-space scenario), the pouring reports and the "R"'s
        stroke gaps, by formulation.
    """
    demos = {name: load_demo(name) for name in results} if demos is None else demos
    e = Evidence(results, demos)
    free, pour = SCENARIOS["free"], SCENARIOS["pouring"]
    e.extra["sweep"] = ev.displacement_sweep(free, demos["free"])
    e.extra["gains"] = ev.gain_sweep(free, demos["free"])
    e.extra["shared_z"] = ev.shared_coordinate_execution(free, demos["free"])
    e.extra["frame"] = ev.frame_independence(free, demos["free"])
    e.extra["printed"] = {
        way: ev.printed_numbers_range(free, demos["free"], way == "long")
        for way in ("short", "long")
    }
    e.extra["eq6"] = ev.bio_eq6_as_printed(free, demos["free"])
    e.extra["eq6_robot"] = ev.bio_eq6_on_robot(free, e.extra["eq6"])
    e.extra["pour"] = {
        f: ev.pour_report(pour, o.execution)
        for f, o in results["pouring"].items()
        if o.execution is not None
    }
    e.extra["reach"] = {
        name: {
            f: ev.reach_report(SCENARIOS[name], o.execution) for f, o in by_f.items() if o.execution
        }
        for name, by_f in results.items()
        if name in ("free", "pouring")
    }
    r = results["planar_r"]
    e.extra["stroke"] = {
        f: stroke_gap(demos["planar_r"].pos, o.execution.pos) for f, o in r.items() if o.encodable
    }
    return e


def _m(e: Evidence, scenario: str, f: str, key: str) -> Any:
    return e.results[scenario][f].metrics.get(key)


def _fmt(x: Any, spec: str = ".3g") -> str:
    return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else format(x, spec)


# -- section III --------------------------------------------------------------------------------


def _axiswise(e: Evidence) -> tuple[str, str, str, dict[str, Any]]:
    s_g = np.abs(np.array(_m(e, "free", "original", "S_g")))
    ratio = float(s_g.max() / s_g.min())
    dist = _m(e, "free", "original", "shape_distortion")
    verdict = SHOWN if ratio > AXISWISE_RATIO and dist > DISTORTED else NOT_SHOWN
    value = f"S_g = diag({', '.join(f'{v:.2f}' for v in s_g)}); distortion {dist:.3f}"
    note = f"largest/smallest axis ratio {ratio:.1f} (> {AXISWISE_RATIO}), distortion > {DISTORTED}"
    return value, verdict, note, {"S_g": s_g.tolist(), "ratio": ratio, "distortion": dist}


def _cannot_encode(e: Evidence) -> tuple[str, str, str, dict[str, Any]]:
    o = e.results["planar_r"]["original"]
    demo = e.demos["planar_r"]
    dz = float(abs(demo.pos[-1, 2] - demo.pos[0, 2]))
    if not o.encodable:
        return (
            "refused: " + str(o.short_reason),
            SHOWN,
            f"the shipped demo's start and goal z differ by {dz * 1e3:.2g} mm",
            {"encodable": False, "dz": dz},
        )
    s_g = _m(e, "planar_r", "original", "S_g")
    return (
        f"encoded (start/goal z differ by {dz * 1e3:.2g} mm)",
        "depends on exact equality",
        "an exactly shared coordinate is refused (tested); a real demo's sub-mm difference is "
        f"encoded and amplified: S_g = diag({', '.join(f'{v:.3g}' for v in s_g)})",
        {"encodable": True, "dz": dz, "S_g": s_g},
    )


def _cannot_execute(e: Evidence) -> tuple[str, str, str, dict[str, Any]]:
    x = e.extra["shared_z"]
    r = x["original"]["z_extent_ratio"]
    verdict = SHOWN if r < LOST_EXTENT else NOT_SHOWN
    value = (
        f"z extent / demo's: original {r:.3f}, bio {x['bio']['z_extent_ratio']:.2f}, "
        f"global {x['global']['z_extent_ratio']:.2f}"
    )
    note = f"goal sharing the start's z; pattern lost along z below {LOST_EXTENT} of the demo's"
    return value, verdict, note, x


def _workbench(e: Evidence) -> tuple[str, str, str, dict[str, Any]]:
    depth = {
        s: _m(e, s, "original", "workbench_penetration")
        for s in ("free", "pouring")
        if _m(e, s, "original", "workbench_penetration") is not None
    }
    worst = max(depth.values())
    verdict = SHOWN if worst > 0.0 else NOT_SHOWN
    value = ", ".join(f"{s} {d * 1e3:.1f} mm" for s, d in depth.items())
    return value, verdict, "depth below the table of original's executions", depth


def _workspace(e: Evidence) -> tuple[str, str, str, dict[str, Any]]:
    x = e.extra["reach"]
    value = ", ".join(
        f"{name}: {r['original']['outside']} samples out ({r['original']['max_distance']:.2f} of "
        f"{r['original']['radius']:.2f} m)"
        for name, r in x.items()
        if "original" in r
    )
    out = any(r["original"]["outside"] > 0 for r in x.values() if "original" in r)
    note = "original's tool points beyond the stretched arm's reach from the shoulder"
    return value, SHOWN if out else NOT_SHOWN, note, x


def _bio_small(e: Evidence) -> tuple[str, str, str, dict[str, Any]]:
    sw = e.extra["sweep"]
    fr = sw["fractions"]
    small = sw["bio"][fr.index(SMALL_DISPLACEMENT)]
    large = sw["bio"][fr.index(LARGE_DISPLACEMENT)]
    verdict = SHOWN if small < DISTORTED < large else NOT_SHOWN
    value = (
        f"bio distortion {small:.3f} at {SMALL_DISPLACEMENT:g}, "
        f"{large:.3f} at {LARGE_DISPLACEMENT:g}"
    )
    note = (
        "displacement of the start-to-goal vector as a fraction of the demo's; global "
        + ", ".join(_fmt(v) for v in sw["global"])
        + " over "
        + ", ".join(f"{f:g}" for f in fr)
    )
    return value, verdict, note, sw


def _bio_burst(e: Evidence) -> tuple[str, str, str, dict[str, Any]]:
    x = e.extra["eq6"]
    law, printed = x["law"], x["printed"]
    shown_law = law["early_ratio"] >= EARLY_BURST_RATIO
    shown_printed = printed["early_ratio"] >= EARLY_BURST_RATIO
    if shown_law == shown_printed:
        verdict = SHOWN if shown_law else NOT_SHOWN
    else:
        verdict = "depends on eq. 6's sign"
    value = (
        f"early/overall angular peak: {law['early_ratio']:.2f} (law), "
        f"{printed['early_ratio']:.2f} (eq. 6 as printed)"
    )
    note = (
        f"peak angular speed x demo: {law['peak_angular_speed_ratio']:.2f} / "
        f"{printed['peak_angular_speed_ratio']:.2f}; initial angular acceleration "
        f"{law['initial_angular_acceleration']:.3g} / {printed['initial_angular_acceleration']:.3g}"
        " rad/s² (free-space orientation)"
    )
    nums = {k: {kk: vv for kk, vv in v.items() if kk != "trajectory"} for k, v in x.items()}
    return value, verdict, note, nums


def _bio_limits(e: Evidence) -> tuple[str, str, str, dict[str, Any]]:
    keys = ("peak_joint_speed_ratio", "velocity_limit_starts", "early_velocity_starts")
    measured = {
        s: [_m(e, s, "bio", k) for k in keys]
        for s in e.results
        if _m(e, s, "bio", "robot_label") is not None and _m(e, s, "bio", "robot_starts")
    }
    if not measured:
        return "no CLIK run", NOT_SHOWN, "the robot check did not run", {}
    early_law = any(n_early > 0 for _, _, n_early in measured.values())
    printed = e.extra["eq6_robot"]["printed"]
    early_printed = printed.get("early_velocity_starts", 0) > 0
    if early_law == early_printed:
        verdict = SHOWN if early_law else NOT_SHOWN
    else:
        verdict = "depends on eq. 6's sign: " + ("the law" if early_law else "as printed")
    value = (
        "law: "
        + ", ".join(
            f"{s} {r * 100:.0f} % ({n_early} of {n or 0} over early)"
            for s, (r, n, n_early) in measured.items()
        )
        + f"; eq. 6 as printed, free: {printed.get('median_peak_speed_ratio', 0) * 100:.0f} % "
        f"({printed.get('early_velocity_starts', 0)} of {printed.get('starts', 0)} over early)"
    )
    note = (
        "median peak joint speed of bio's execution through CLIK (% of the LWR 4+'s limits); "
        f"the claim's event: a speed violation starting in the first {EARLY_FRACTION:.0%} of "
        "the motion, from any start configuration"
    )
    return value, verdict, note, {"law": measured, "printed": printed}


def _bio_gains(e: Evidence) -> tuple[str, str, str, dict[str, Any]]:
    g = e.extra["gains"]
    hi_ratio, hi_time = g["early_ratio"][-1], g["early_time"][-1]
    lo_miss = g["goal_error"][0]
    early = hi_ratio >= EARLY_BURST_RATIO
    poor = lo_miss > GOAL_MISS
    verdict = SHOWN if early and poor else NOT_SHOWN
    if early != poor:
        verdict = "depends on the gain: " + ("large ones only" if early else "small ones only")
    value = (
        f"α_z {g['gains'][-1]:g}: speed peak at {hi_time:.2f} s (early ratio {hi_ratio:.2f}); "
        f"α_z {g['gains'][0]:g}: {lo_miss * 1e3:.0f} mm from the goal at the end"
    )
    note = (
        f"early peak: ratio >= {EARLY_BURST_RATIO}; poor tracking: more than "
        f"{GOAL_MISS * 1e3:.0f} mm from the goal at the nominal end (free-space reach)"
    )
    return value, verdict, note, g


# -- section IV / V: global ---------------------------------------------------------------------


def _global_keeps(e: Evidence) -> tuple[str, str, str, dict[str, Any]]:
    gaps = {}
    for s, by_f in e.results.items():
        mt = by_f["global"].metrics
        gaps[s] = (mt["shape_distortion"], mt["reproduction_distortion"])
    ok = all(d - r <= KEPT_SHAPE_MARGIN for d, r in gaps.values())
    value = ", ".join(f"{s} {d:.4f} (training {r:.4f})" for s, (d, r) in gaps.items())
    note = f"distortion within {KEPT_SHAPE_MARGIN} of the training error in every scenario"
    return value, SHOWN if ok else CONTRADICTED, note, gaps


def _global_keeps_orientation(e: Evidence) -> tuple[str, str, str, dict[str, Any]]:
    d = {
        s: {f: _m(e, s, f, "orientation_distortion") for f in FORMULATIONS}
        for s in ("free", "pouring")
    }
    ok = all(v["global"] is not None and v["global"] <= ORIENTATION_KEPT for v in d.values())
    value = ", ".join(
        f"{s}: " + ", ".join(f"{f} {_fmt(x, '.4f')}" for f, x in v.items()) for s, v in d.items()
    )
    note = f"orientation-error curve distortion of global within {ORIENTATION_KEPT}"
    return value, SHOWN if ok else CONTRADICTED, note, d


def _frame(e: Evidence) -> tuple[str, str, str, dict[str, Any]]:
    x = e.extra["frame"]
    ok = x["global"] <= FRAME_TOL and x["original"] > FRAME_TOL
    value = ", ".join(f"{f} {d:.2g} m" for f, d in x.items())
    note = "largest move of the execution under a random frame change (free rotation)"
    return value, SHOWN if ok else CONTRADICTED, note, x


def _paper_numbers(e: Evidence) -> tuple[str, str, str, dict[str, Any]]:
    p = e.extra["printed"]
    rows = []
    hits = {}
    for way in ("short", "long"):
        s_g, ang = p[way]["s_g"], p[way]["angle"]
        hits[way] = s_g[1] <= PAPER_S_G_Q <= s_g[2] and ang[1] <= PAPER_THETA_Q <= ang[2]
        rows.append(
            f"{way}: s_g,Q {s_g[0]:.3f} [{s_g[1]:.3f}, {s_g[2]:.3f}], "
            f"θ_Q {ang[0]:.3f} [{ang[1]:.3f}, {ang[2]:.3f}] rad"
        )
    if hits["long"] and not hits["short"]:
        verdict = "depends on the branch: long"
    else:
        verdict = SHOWN if hits["short"] else NOT_SHOWN
    note = (
        f"paper: s_g,Q = {PAPER_S_G_Q}, θ_Q = {PAPER_THETA_Q}; ranges over the rounding of the "
        f"printed quaternions (±{ev.PRINT_ROUNDING}); the execution's error taken the short or "
        "the long way, the demo's the short way"
    )
    return "; ".join(rows), verdict, note, {"ranges": p, "hits": hits}


# -- section VI: the "R" ------------------------------------------------------------------------


def _r_on_wall(e: Evidence) -> tuple[str, str, str, dict[str, Any]]:
    dev = _m(e, "planar_r", "global", "plane_deviation")
    gap = e.extra["stroke"].get("global")
    ok = dev <= OFF_PLANE and gap is not None and gap.relative <= OPEN_STROKE
    value = (
        f"off the wall {dev * 1e3:.2f} mm; stroke opens {gap.relative * 100:.1f} % of its length"
    )
    return value, SHOWN if ok else CONTRADICTED, "global on the wall", {"plane_deviation": dev}


def _r_bio_off(e: Evidence) -> tuple[str, str, str, dict[str, Any]]:
    dev = _m(e, "planar_r", "bio", "plane_deviation")
    value = f"bio leaves the wall by up to {dev * 1e3:.0f} mm"
    return (
        value,
        SHOWN if dev > OFF_PLANE else NOT_SHOWN,
        f"> {OFF_PLANE * 1e3:.0f} mm",
        {"dev": dev},
    )


def _r_unconnected(e: Evidence) -> tuple[str, str, str, dict[str, Any]]:
    g = e.extra["stroke"]["bio"]
    value = (
        f"return point opens by {g.opening * 1e3:.1f} mm ({g.relative * 100:.1f} % of the stroke)"
    )
    verdict = SHOWN if g.relative > OPEN_STROKE else NOT_SHOWN
    nums = {f: {"opening": s.opening, "relative": s.relative} for f, s in e.extra["stroke"].items()}
    return value, verdict, f"broken above {OPEN_STROKE * 100:.0f} % of the stroke's length", nums


# -- section VI: pouring ------------------------------------------------------------------------


def _spill(f: str, positive: bool) -> Callable[[Evidence], tuple[str, str, str, dict[str, Any]]]:
    def measure(e: Evidence) -> tuple[str, str, str, dict[str, Any]]:
        r = e.extra["pour"].get(f)
        if r is None:
            return "not encodable", NOT_SHOWN, "", {}
        spills = {a: v["spilled"] for a, v in r["spill"].items()}
        spilled = spills[SPILL_VERDICT_DEG]
        value = ", ".join(f"{a}°: {'spills' if s else 'no spill'}" for a, s in spills.items())
        if positive:  # "global pours into the cup"
            verdict = SHOWN if not spilled else CONTRADICTED
        else:
            verdict = SHOWN if spilled else NOT_SHOWN
        if len(set(spills.values())) > 1:
            verdict = f"depends on the fill level ({verdict} at {SPILL_VERDICT_DEG}°)"
        note = (
            f"tilt while carried {r['transport_tilt_deg']:.0f}° "
            f"(start {r['start_tilt_deg']:.0f}°); "
            f"glass of radius {ev.CUP_RADIUS * 100:.0f} cm under the mouth at the goal pose"
        )
        return value, verdict, note, r

    return measure


def _pour_robot(
    f: str, key: str, what: str
) -> Callable[[Evidence], tuple[str, str, str, dict[str, Any]]]:
    def measure(e: Evidence) -> tuple[str, str, str, dict[str, Any]]:
        mt = e.results["pouring"][f].metrics
        if mt.get("robot_label") is None:
            return "no CLIK run", NOT_SHOWN, "the robot check did not run", {}
        n, m_ = mt[key], mt["robot_starts"]
        share = n / m_ if m_ else 1.0
        value = f"{n} of {m_} starts exceed {what}; {mt['robot_label']}"
        verdict = SHOWN if share >= MAJORITY else NOT_SHOWN
        if 0 < share < MAJORITY:
            verdict = "depends on the start configuration"
        note = f"{f}'s pouring through CLIK from {m_} starts along the self-motion"
        return value, verdict, note, {k: mt[k] for k in ("robot_label", key, "robot_starts")}

    return measure


def _global_on_robot(e: Evidence) -> tuple[str, str, str, dict[str, Any]]:
    rows = {}
    for name in ("planar_r", "pouring"):
        mt = e.results[name]["global"].metrics
        if mt.get("robot_label") is None:
            return "no CLIK run", NOT_SHOWN, "the robot check did not run", {}
        rows[name] = (mt["feasible_starts"], mt["robot_starts"])
    shares = [f / m if m else 0.0 for f, m in rows.values()]
    if all(x >= MAJORITY for x in shares):
        verdict = SHOWN
    elif all(x > 0 for x in shares):
        verdict = "depends on the start configuration"
    else:
        verdict = CONTRADICTED
    value = ", ".join(f"{n} feasible from {f}/{m}" for n, (f, m) in rows.items())
    note = f"shown when feasible from at least {MAJORITY:.0%} of the starts in both tasks"
    return value, verdict, note, {n: list(r) for n, r in rows.items()}


def _upright(e: Evidence) -> tuple[str, str, str, dict[str, Any]]:
    r = e.extra["pour"]["global"]
    ok = r["tilt_gain_deg"] < UPRIGHT_GAIN_DEG
    value = (
        f"tilt while carried {r['transport_tilt_deg']:.0f}° "
        f"from a start of {r['start_tilt_deg']:.0f}°"
    )
    note = f"kept upright when the tilt grows by less than {UPRIGHT_GAIN_DEG:.0f}°"
    return value, SHOWN if ok else CONTRADICTED, note, r


CLAIMS: tuple[Claim, ...] = (
    Claim(
        "III.1",
        "III",
        "original scales the forcing term axis by axis",
        "S_g, shape distortion (free)",
        _axiswise,
    ),
    Claim(
        "III.2",
        "III",
        "original cannot encode a demo whose start and goal share a coordinate",
        "fit of the R (z shared)",
        _cannot_encode,
    ),
    Claim(
        "III.3",
        "III",
        "original cannot execute a task whose new start and goal share a coordinate",
        "z extent, goal at the start's z",
        _cannot_execute,
    ),
    Claim(
        "III.4", "III", "original may penetrate the workbench", "depth below the table", _workbench
    ),
    Claim(
        "III.5",
        "III",
        "bio is good only for small displacements",
        "bio distortion vs displacement",
        _bio_small,
    ),
    Claim(
        "III.6",
        "III",
        "bio's velocity peaks at the start of the motion",
        "early-phase burst (orientation)",
        _bio_burst,
    ),
    Claim(
        "III.7",
        "III",
        "bio's early velocity may exceed the robot's limits",
        "peak joint speed (CLIK)",
        _bio_limits,
    ),
    Claim(
        "III.8",
        "III",
        "bio: large gains peak early, small gains track poorly",
        "early burst and goal error vs gain",
        _bio_gains,
    ),
    Claim(
        "III.9",
        "III",
        "original exceeds the robot's workspace",
        "samples beyond the arm's reach",
        _workspace,
    ),
    Claim(
        "IV.1",
        "IV",
        "global keeps the demonstrated pattern",
        "distortion vs training error",
        _global_keeps,
    ),
    Claim(
        "IV.2",
        "IV",
        "global is frame independent (original is not)",
        "move under a frame change",
        _frame,
    ),
    Claim(
        "IV.3",
        "IV",
        "global keeps the demonstrated orientation pattern",
        "orientation-error distortion",
        _global_keeps_orientation,
    ),
    Claim(
        "V.1",
        "V",
        "the printed s_g,Q and θ_Q of the simulation",
        "global's orientation scaling",
        _paper_numbers,
    ),
    Claim(
        "VI.1", "VI", "global writes the R on the wall", "plane deviation, stroke gap", _r_on_wall
    ),
    Claim("VI.2", "VI", "bio writes the R off the wall", "plane deviation", _r_bio_off),
    Claim("VI.3", "VI", "bio leaves an unconnected line in the R", "stroke gap", _r_unconnected),
    Claim("VI.4", "VI", "global pours into the cup", "spill", _spill("global", True)),
    Claim("VI.5", "VI", "original spills", "spill", _spill("original", False)),
    Claim("VI.6", "VI", "bio spills", "spill", _spill("bio", False)),
    Claim(
        "VI.7",
        "VI",
        "original violates the workspace while pouring",
        "joint limits (CLIK)",
        _pour_robot("original", "joint_limit_starts", "a joint range"),
    ),
    Claim(
        "VI.8",
        "VI",
        "bio violates the velocity limits while pouring",
        "joint speed (CLIK)",
        _pour_robot("bio", "velocity_limit_starts", "a speed limit"),
    ),
    Claim(
        "VI.9",
        "VI",
        "global carries the bottle upright until the glass",
        "tilt while carried",
        _upright,
    ),
    Claim(
        "VI.10",
        "VI",
        "global is executable on the LWR 4+ (the R and the pour)",
        "starts feasible (CLIK)",
        _global_on_robot,
    ),
)


def evaluate(e: Evidence) -> list[ClaimResult]:
    """Every claim of :data:`CLAIMS` measured on ``e``.

    Parameters
    ----------
    e : Evidence
        The outcomes and extra measurements the claims are read from (:func:`collect`'s).

    Returns
    -------
    list of ClaimResult
        One row per claim, in the order of :data:`CLAIMS`.
    """
    return [c.evaluate(e) for c in CLAIMS]


def to_markdown(rows: list[ClaimResult], study: Callable[[str], str] | None = None) -> str:
    """The claim table as Markdown (what ``reproduce`` writes to ``claims.md``).

    Parameters
    ----------
    rows : list of ClaimResult
        The claim rows (:func:`evaluate`'s), one table row each, in their order.
    study : callable, optional
        A claim id -> the study's cell (:func:`dmpkit.study.mc.study_cells`); without it the
        study column says how to run it.

    Returns
    -------
    str
        The table: a header line, a separator line and one line per row, joined by newlines,
        with ``|`` in a cell escaped and the verdict in bold.
    """
    lines = [
        "| claim | section | metric | value (shipped demo) | verdict | study | note |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in rows:
        cell = "run `reproduce --mc N`" if study is None else study(r.id)
        cells = [
            f"{r.id} {r.claim}",
            r.section,
            r.metric,
            r.value,
            f"**{r.verdict}**",
            cell,
            r.note,
        ]
        lines.append("| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |")
    return "\n".join(lines)


def summary(rows: list[ClaimResult]) -> str:
    """How many claims got each verdict, in one line.

    Parameters
    ----------
    rows : list of ClaimResult
        The claim rows whose verdicts are counted (every ``depends on ...`` under one heading).

    Returns
    -------
    str
        E.g. ``"12 shown, 5 not shown, 1 contradicted, 1 depends on ..."``.
    """
    counts: dict[str, int] = {}
    for r in rows:
        key = "depends on ..." if r.verdict.startswith("depends") else r.verdict
        counts[key] = counts.get(key, 0) + 1
    order = (SHOWN, NOT_SHOWN, CONTRADICTED, "depends on ...")
    return ", ".join(f"{counts[k]} {k}" for k in order if k in counts)


def _plain(x: Any) -> Any:
    if isinstance(x, dict):
        return {str(k): _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, (np.bool_, bool)):
        return bool(x)
    if isinstance(x, (np.integer, int)):
        return int(x)
    if isinstance(x, (np.floating, float)):
        return float(x)
    if hasattr(x, "__dataclass_fields__"):
        return {k: _plain(getattr(x, k)) for k in x.__dataclass_fields__}
    return x


def as_json(r: ClaimResult) -> dict[str, Any]:
    """A claim row as plain JSON values (``metrics.json``'s ``claims``).

    Parameters
    ----------
    r : ClaimResult
        The claim row; its ``numbers`` become plain dicts, lists, floats, ints and bools.

    Returns
    -------
    dict
        ``id``, ``section``, ``claim``, ``metric``, ``value``, ``verdict``, ``note``,
        ``numbers`` and ``study``.
    """
    return {
        "id": r.id,
        "section": r.section,
        "claim": r.claim,
        "metric": r.metric,
        "value": r.value,
        "verdict": r.verdict,
        "note": r.note,
        "numbers": _plain(r.numbers),
        "study": r.study,
    }
