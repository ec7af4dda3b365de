"""Command line.

``python -m dmpkit reproduce --out DIR`` reproduces the paper's three scenarios (free-space
motion, the letter "R" moved from a table to a wall, pouring): it trains the ``original``,
``bio`` and ``global`` formulations on each demonstration, executes them to the new start and
goal (open loop, and through CLIK on the KUKA LWR 4+ model from 10 start configurations),
measures every claim of the paper it can (``dmpkit.study.claims``), and writes
``DIR/metrics.json``, ``DIR/table.txt`` (also printed), ``DIR/claims.md`` and PNG figures.
``--mc N [--seed S] [--jobs J]`` repeats it on ``N`` generated demonstrations per scenario and
adds the study to the claim table, ``DIR/study.md`` and ``metrics.json``.

``python -m dmpkit demo`` trains the three formulations on the free-space demonstration and
prints how each keeps the demonstrated shape, with fit and rollout times.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import textwrap
import time
from pathlib import Path
from typing import Any

import numpy as np

from . import FORMULATIONS, DMPError, PositionDMP
from . import scenarios as sc
from .metrics import peak_speed_ratio, shape_distortion


def demo(args: argparse.Namespace) -> int:
    s = sc.SCENARIOS["free"]
    d = sc.load_demo(s.name)
    t, y = d.t, d.pos
    print(
        f"demo: {len(t)} samples over {t[-1]:.2f} s from {np.round(y[0], 3)} to "
        f"{np.round(y[-1], 3)} ({s.paper})"
    )
    print(f"execution: from {s.start} to {s.goal}, backend={args.backend}\n")
    print(
        f"{'formulation':<12}{'fit ms':>8}{'rollout ms':>12}{'goal err m':>12}"
        f"{'distortion':>12}{'peak speed x':>14}"
    )
    for f in FORMULATIONS:
        dmp = PositionDMP(
            n_kernels=s.n_kernels,
            alpha_z=s.alpha_z,
            beta_z=s.beta_z,
            alpha_x=s.alpha_x,
            formulation=f,
            backend=args.backend,
        )
        t0 = time.perf_counter()
        dmp.fit(t, y)
        t1 = time.perf_counter()
        tr = dmp.rollout(s.start, s.goal, dt=0.002, rotation=s.rotation, duration=1.5 * t[-1])
        t2 = time.perf_counter()
        n = len(t)
        dist = shape_distortion(y, tr.pos[:n])
        speed = peak_speed_ratio(np.gradient(y, t, axis=0), tr.vel)
        err = float(np.linalg.norm(tr.pos[-1] - s.goal))
        print(
            f"{f:<12}{1e3 * (t1 - t0):>8.2f}{1e3 * (t2 - t1):>12.2f}{err:>12.2e}"
            f"{dist:>12.4f}{speed:>14.2f}"
        )
    print(
        "\ndistortion: residual of the best similarity transform of the demo onto the "
        "execution (0 = same shape)."
    )
    return 0


# ------------------------------------------------------------------------------------------
# reproduce


def _fmt(value: Any, spec: str, scale: float = 1.0) -> str:
    return "-" if value is None else format(value * scale, spec)


def _robot_cell(mt: dict[str, Any]) -> str:
    if mt["robot_label"] is None:
        return "n/a"
    if not mt["robot_starts"]:
        return mt["robot_label"]
    faults = [
        f"{label} {mt[key]}"
        for key, label in (
            ("joint_limit_starts", "joint limit"),
            ("velocity_limit_starts", "speed"),
        )
        if mt[key]
    ]
    extra = f"; {', '.join(faults)}" if faults else ""
    return f"{mt['robot_label']} ({100 * mt['peak_joint_speed_ratio']:.0f}%{extra})"


def _axis(v: list[float]) -> str:
    return "(" + ", ".join(f"{x:+.2f}" for x in v) + ")"


def _scaling_cell(mt: dict[str, Any], suffix: str) -> str:
    if mt.get("s_g" + suffix) is not None:
        return (
            f"s_g = {mt['s_g' + suffix]:.3f}, R_g = {mt['R_g' + suffix + '_angle_deg']:.1f} deg "
            f"about {_axis(mt['R_g' + suffix + '_axis'])}"
        )
    if mt.get("S_g" + suffix) is not None:
        return "S_g = diag" + _axis(mt["S_g" + suffix])
    return "- (orientation fixed)" if suffix else "-"


def _metric_rows(results: dict[str, dict[str, sc.Outcome]], notes: list[str]) -> list[str]:
    head = (
        f"{'scenario':<10}{'formulation':<12}{'shape':>8}{'orient.':>9}{'off plane':>11}"
        f"{'below table':>13}{'peak v':>8}{'peak w':>8}  robot: starts feasible (CLIK, LWR 4+)"
    )
    unit = f"{'':<22}{'dist.':>8}{'dist.':>9}{'mm':>11}{'mm':>13}{'x demo':>8}{'x demo':>8}"
    lines = [head, unit, "-" * _WIDTH]
    for name, by_f in results.items():
        for i, (f, o) in enumerate(by_f.items()):
            label = f"{name if i == 0 else '':<10}{f:<12}"
            mt = o.metrics
            if not o.encodable:
                notes.append(f"{name}/{f}: {o.reason}")
                lines.append(f"{label}  cannot encode: {o.short_reason} (note {len(notes)})")
                continue
            notes.extend(f"{name}/{f}: warning: {w}" for w in o.warnings)
            lines.append(
                f"{label}{_fmt(mt['shape_distortion'], '.4f'):>8}"
                f"{_fmt(mt['orientation_distortion'], '.4f'):>9}"
                f"{_fmt(mt['plane_deviation'], '.1f', 1e3):>11}"
                f"{_fmt(mt['workbench_penetration'], '.1f', 1e3):>13}"
                f"{_fmt(mt['peak_speed_ratio'], '.2f'):>8}"
                f"{_fmt(mt['peak_angular_speed_ratio'], '.2f'):>8}  {_robot_cell(mt)}"
            )
    return lines


def _scaling_rows(results: dict[str, dict[str, sc.Outcome]]) -> list[str]:
    lines = [f"{'scenario':<10}{'formulation':<12}{'position':<58}orientation", "-" * _WIDTH]
    for name, by_f in results.items():
        shown = [(f, o) for f, o in by_f.items() if f != "bio" and o.encodable]
        for i, (f, o) in enumerate(shown):
            pos, ori = _scaling_cell(o.metrics, ""), _scaling_cell(o.metrics, "_orientation")
            lines.append(f"{name if i == 0 else '':<10}{f:<12}{pos:<58}{ori}")
    return lines


_WIDTH = 112


def format_table(results: dict[str, dict[str, sc.Outcome]]) -> str:
    """The readable table of ``reproduce`` (what it prints and writes to ``table.txt``)."""
    notes: list[str] = []
    lines = _metric_rows(results, notes) + [""] + _scaling_rows(results) + [""]
    train = ", ".join(
        f"{name} {o.metrics['reproduction_distortion']:.4f}"
        for name, by_f in results.items()
        for o in list(by_f.values())[-1:]
        if o.encodable
    )
    legend = (
        "shape dist.: residual of the best similarity transform (rotation, uniform scale, "
        "translation) of the demo onto the execution, relative to its size: 0 = the demonstrated "
        "shape. Training error (shape dist. of the reproduction, the DMP run from the demo's "
        f"own start to its goal): {train}. orient. dist.: the same for the orientation error "
        "curve e_Q(t). "
        "off plane: largest distance from the task plane. below table: deepest point under the "
        "table z = 0. peak v, peak w: peak linear and angular speed over the demo's. robot: "
        f"CLIK tracking (math.md §9) with the task's tool from {sc.ROBOT_STARTS} start "
        "configurations spread along the arm's self-motion; feasible from f/m = from f of the "
        "m starts no joint-limit or speed-limit violation and tracked within 1 cm / 0.05 rad; "
        "(%) = median peak joint speed over its limit; joint limit n, speed n = starts with "
        "such a violation."
    )
    lines.extend(textwrap.wrap(legend, _WIDTH))
    for s in (sc.SCENARIOS[name] for name in results):
        notes.extend(f"{s.name}: {n}" for n in s.notes)
    robot_notes = {
        o.metrics["robot_note"]
        for by_f in results.values()
        for o in by_f.values()
        if o.metrics["robot_note"]
    }
    notes.extend(f"robot: {n}" for n in sorted(robot_notes))
    for i, n in enumerate(notes, 1):
        lines.extend(textwrap.wrap(f"note {i}: {n}", _WIDTH, subsequent_indent="    "))
    return "\n".join(lines)


def _jsonable(x: Any) -> Any:
    if isinstance(x, dict):
        return {k: _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    if isinstance(x, (int, np.integer)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        return float(x) if math.isfinite(x) else None
    return x


def _usable_folder(name: str) -> Path:
    """The folder ``name``, created (with its parents) and checked to be writable, or a
    DMPError saying why not: an empty name, an existing file, no permission."""
    if name.strip() == "":
        raise DMPError("--out: an empty folder name; give the folder to write into, e.g. out")
    out = Path(name)
    if out.exists() and not out.is_dir():
        raise DMPError(f"--out: {str(out)!r} is a file, not a folder; give a folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / ".dmpkit-write-test"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as exc:
        raise DMPError(f"--out: cannot write into {str(out)!r} ({exc.strerror or exc})") from None
    return out


def reproduce(args: argparse.Namespace) -> int:
    from . import plotting

    out = _usable_folder(args.out)
    if args.mc < 0:
        raise DMPError(f"--mc: {args.mc} demonstrations; give N >= 1 (or leave it out)")
    if args.jobs < 0:
        raise DMPError(f"--jobs: {args.jobs} worker processes; give 1 or more (0: one per core)")
    if args.seed < 0:  # checked before the run, which takes minutes, not after it
        raise DMPError(f"--seed: {args.seed}; seeds are integers >= 0 (numpy.random.default_rng)")
    t_start = time.perf_counter()
    results: dict[str, dict[str, sc.Outcome]] = {}
    runs = []
    for i, (name, s) in enumerate(sc.SCENARIOS.items(), 1):
        t0 = time.perf_counter()
        demo = sc.load_demo(name)
        by_f = {f: sc.run(s, f, not args.no_clik, demo) for f in FORMULATIONS}
        results[name] = by_f
        runs.append((s, demo, list(by_f.values())))
        status = ", ".join(
            f"{f} {o.metrics['shape_distortion']:.4f}" if o.encodable else f"{f} not encodable"
            for f, o in by_f.items()
        )
        print(
            f"[{i}/{len(sc.SCENARIOS)}] {name}: {s.title}, {len(demo.t)} samples / "
            f"{demo.t[-1]:.2f} s; shape distortion {status} ({time.perf_counter() - t0:.2f} s)",
            flush=True,
        )
    from .study import claims as cl  # the claims read the outcomes through the public API

    t0 = time.perf_counter()
    evidence = cl.collect(results)
    rows = cl.evaluate(evidence)
    metrics: dict[str, Any] = {
        name: {f: o.metrics for f, o in by_f.items()} for name, by_f in results.items()
    }
    metrics["claims"] = [cl.as_json(r) for r in rows]
    table = format_table(results)
    (out / "table.txt").write_text(table + "\n", encoding="utf-8")
    print()
    print(table)
    print()
    print(f"claims ({time.perf_counter() - t0:.1f} s): " + cl.summary(rows))
    print()
    extra_files = ["claims.md"]
    cell = None
    study = None
    if args.mc:
        from .study import mc

        print(f"study: {args.mc} generated demonstrations per scenario, seed {args.seed}")
        if args.jobs < 0:
            raise DMPError(
                f"--jobs: {args.jobs} worker processes; give 1 or more (0: one per core)"
            )
        jobs = args.jobs or os.cpu_count() or 1
        study = mc.run_study(args.mc, args.seed, clik=not args.no_clik, jobs=jobs)
        shipped = {name: {f: o.metrics for f, o in by_f.items()} for name, by_f in results.items()}
        metrics["study"] = mc.as_json(study, shipped)
        (out / "study.md").write_text(mc.to_markdown(study, shipped) + "\n", encoding="utf-8")
        extra_files.append("study.md")
        cell = mc.study_cells(study)
        print(f"study done in {study.seconds:.0f} s")
    (out / "claims.md").write_text(cl.to_markdown(rows, cell) + "\n", encoding="utf-8")
    (out / "metrics.json").write_text(json.dumps(_jsonable(metrics), indent=2) + "\n")
    if args.no_figures:
        figures: list[Path] = []
    elif plotting.available():
        from .study.figures import save_study_figures
        from .study.scenario_figures import save_figures

        figures = save_figures(runs, out)
        demos = {s.name: demo for s, demo, _ in runs}
        figures += save_study_figures(results, demos, out, study)
    else:
        figures = []
        print(
            "figures skipped: matplotlib is not installed; to draw them, install the plot "
            f"extra: {plotting.INSTALL_HINT}"
        )
    written = ["metrics.json", "table.txt", *extra_files] + [p.name for p in figures]
    print(f"wrote {', '.join(written)} to {out} in {time.perf_counter() - t_start:.1f} s")
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m dmpkit",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    from . import __version__

    parser.add_argument("--version", action="version", version=f"dmpkit {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("demo", help="train the three formulations and compare them")
    p.add_argument("--backend", choices=("rust", "numpy"), default="rust")
    p.set_defaults(func=demo)
    r = sub.add_parser(
        "reproduce",
        help="the paper's three scenarios: metrics.json, a table and figures",
        description="Train, execute and measure the three formulations on the paper's "
        "scenarios, and every claim of the paper; write DIR/metrics.json, DIR/table.txt, "
        "DIR/claims.md and PNG figures (with --mc N, also DIR/study.md).",
    )
    r.add_argument("--out", required=True, metavar="DIR", help="output directory")
    r.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    r.add_argument("--no-clik", action="store_true", help="skip the robot (CLIK) check")
    r.add_argument(
        "--mc",
        type=int,
        default=0,
        metavar="N",
        help="also run the study over N generated demonstrations per scenario",
    )
    r.add_argument("--seed", type=int, default=0, metavar="S", help="first seed of the study")
    r.add_argument(
        "--jobs",
        type=int,
        default=0,
        metavar="J",
        help="worker processes of the study (default: one per core; the result is the same)",
    )
    r.set_defaults(func=reproduce)
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except DMPError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
