"""The Monte-Carlo study: every claim measured over many generated demonstrations with the
paper's start and goal poses (:mod:`.generator`), so that a claim about "demonstrations" rests
on how often its event happens, with a Wilson 95 % interval, rather than on one hand-made demo.

Each generated demonstration goes through exactly what the single-demo reproduction does: the
three formulations trained and executed on every scenario, the robot check from several start
configurations, the task metrics and every claim's verdict. The study reports, per claim, the
share of demonstrations on which it is ``shown``; per scenario, formulation and metric, the
median and the 5-95 % range, and where the shipped demonstration falls in that distribution; and
the shown-rates again with the generator's path curvature halved and doubled.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
import sys
import time
from collections.abc import Callable, Iterable
from typing import Any

import numpy as np

from .. import scenarios as sc
from .._errors import DMPError
from ..metrics import wilson_interval
from . import claims as cl
from .generator import Knobs, generate

__all__ = [
    "CURVATURE_FACTORS",
    "DISTRIBUTION_KEYS",
    "SENSITIVITY_SHARE",
    "StudyResult",
    "as_json",
    "distribution",
    "percentile_of",
    "run_demo",
    "run_study",
    "study_cells",
    "to_markdown",
]

#: Curvature scales of the sensitivity runs, relative to the generator's default.
CURVATURE_FACTORS = (0.5, 2.0)
#: Share of the main study's demonstrations each sensitivity run uses (at least 10).
SENSITIVITY_SHARE = 0.2
#: Metrics whose distributions the study reports (per scenario and formulation).
DISTRIBUTION_KEYS = (
    "shape_distortion",
    "orientation_distortion",
    "plane_deviation",
    "peak_speed_ratio",
    "peak_angular_speed_ratio",
    "peak_joint_speed_ratio",
    "feasible_starts",
)
FORMULATIONS = ("original", "bio", "global")


@dataclasses.dataclass
class StudyResult:
    """What :func:`run_study` measured.

    Parameters
    ----------
    n : int
        Demonstrations per scenario in the main study.
    seed : int
        The first seed: demo ``i`` of every scenario is generated with ``seed + i``.
    verdicts : dict
        Claim id -> list of its verdicts, one per demonstration, in seed order.
    metrics : dict
        ``metrics[scenario][formulation][key]`` -> list of values, one per demonstration, for
        each key of :data:`DISTRIBUTION_KEYS` (``None`` where the metric does not apply or the
        demo was not encodable).
    sensitivity : dict
        Curvature factor (:data:`CURVATURE_FACTORS`) -> claim id -> share (0 to 1) of that
        run's demonstrations on which the claim is shown; empty when not run.
    seconds : float
        Wall-clock time of the whole study (s), the sensitivity runs included.
    """

    n: int
    seed: int
    verdicts: dict[str, list[str]]
    metrics: dict[str, dict[str, dict[str, list[Any]]]]
    sensitivity: dict[float, dict[str, float]]
    seconds: float

    def shown(self, claim_id: str) -> tuple[int, int, tuple[float, float]]:
        """Demonstrations on which a claim is shown, of how many, and the Wilson interval.

        Parameters
        ----------
        claim_id : str
            The claim's id in :data:`dmpkit.study.claims.CLAIMS`, e.g. ``"III.5"``.

        Returns
        -------
        tuple
            ``(k, n, (low, high))``: shown on ``k`` of the ``n`` demonstrations, and the
            Wilson 95 % interval of that share (fractions, 0 to 1).
        """
        v = self.verdicts[claim_id]
        k = sum(x == cl.SHOWN for x in v)
        return k, len(v), wilson_interval(k, len(v))


def run_demo(
    demos: dict[str, sc.Demonstration], clik: bool = True
) -> tuple[list[cl.ClaimResult], dict[str, dict[str, sc.Outcome]]]:
    """Every claim measured on one set of demonstrations (one per scenario).

    Parameters
    ----------
    demos : dict
        Scenario name -> its demonstration.
    clik : bool, default True
        Run the robot check.

    Returns
    -------
    tuple
        The claim rows and the outcomes ``results[scenario][formulation]``.
    """
    results = {
        name: {f: sc.run(sc.SCENARIOS[name], f, clik, demo) for f in FORMULATIONS}
        for name, demo in demos.items()
    }
    return cl.evaluate(cl.collect(results, demos)), results


class _Progress:
    """A progress line with an ETA on stderr: tqdm's bar when installed, else a plain line."""

    def __init__(self, total: int, label: str) -> None:
        self.total, self.label, self.done, self.t0 = total, label, 0, time.perf_counter()
        try:
            from tqdm import tqdm

            self.bar: Any = tqdm(total=total, desc=label, unit="demo", file=sys.stderr)
        except ImportError:
            self.bar = None

    def step(self) -> None:
        self.done += 1
        if self.bar is not None:
            self.bar.update(1)
            return
        el = time.perf_counter() - self.t0
        eta = el / self.done * (self.total - self.done)
        print(
            f"\r{self.label}: {self.done}/{self.total} demos, {el:.0f} s, ETA {eta:.0f} s",
            end="" if self.done < self.total else "\n",
            file=sys.stderr,
            flush=True,
        )

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _demos(seed: int, knobs: Knobs) -> dict[str, sc.Demonstration]:
    return {name: generate(name, seed, knobs) for name in sc.SCENARIOS}


def _one(args: tuple[int, Knobs, bool]) -> tuple[dict[str, str], dict[str, Any]]:
    """One seed's verdicts and metrics (plain values: a worker process returns them)."""
    seed, knobs, clik = args
    rows, results = run_demo(_demos(seed, knobs), clik)
    verdicts = {r.id: r.verdict for r in rows}
    metrics = {
        name: {f: {k: o.metrics.get(k) for k in DISTRIBUTION_KEYS} for f, o in by_f.items()}
        for name, by_f in results.items()
    }
    return verdicts, metrics


def _collect(
    seeds: Iterable[int], knobs: Knobs, label: str, clik: bool, total: int, jobs: int = 1
) -> tuple[dict[str, list[str]], dict[str, dict[str, dict[str, list[Any]]]]]:
    """Every seed's verdicts and metrics, in seed order whatever the number of workers."""
    tasks = [(seed, knobs, clik) for seed in seeds]
    done: list[Any] = [None] * len(tasks)
    bar = _Progress(total, label)
    try:
        if jobs <= 1:
            for i, task in enumerate(tasks):
                done[i] = _one(task)
                bar.step()
        else:
            import concurrent.futures as cf
            import multiprocessing

            # spawned, not forked: a fork of a process whose compiled core runs threads is not
            # safe; each worker imports dmpkit afresh
            ctx = multiprocessing.get_context("spawn")
            with cf.ProcessPoolExecutor(max_workers=jobs, mp_context=ctx) as pool:
                futures = {pool.submit(_one, task): i for i, task in enumerate(tasks)}
                for fut in cf.as_completed(futures):
                    done[futures[fut]] = fut.result()
                    bar.step()
    finally:
        bar.close()
    verdicts: dict[str, list[str]] = {c.id: [] for c in cl.CLAIMS}
    metrics: dict[str, dict[str, dict[str, list[Any]]]] = {
        name: {f: {k: [] for k in DISTRIBUTION_KEYS} for f in FORMULATIONS} for name in sc.SCENARIOS
    }
    for v, mt in done:
        for cid, verdict in v.items():
            verdicts[cid].append(verdict)
        for name, by_f in mt.items():
            for f, by_k in by_f.items():
                for k, x in by_k.items():
                    metrics[name][f][k].append(x)
    return verdicts, metrics


def _sensitivity_size(n: int) -> int:
    """Demonstrations of each sensitivity run: a share of the main study's, at least 10."""
    return max(10, int(math.ceil(SENSITIVITY_SHARE * n)))


def run_study(
    n: int, seed: int = 0, clik: bool = True, sensitivity: bool = True, jobs: int = 1
) -> StudyResult:
    """The study over ``n`` generated demonstrations per scenario.

    Parameters
    ----------
    n : int
        Demonstrations per scenario (>= 1); demo ``i`` of every scenario uses seed ``seed + i``.
    seed : int, default 0
        The first demonstration's seed; the sensitivity runs use the same first seed.
    clik : bool, default True
        Run the robot check on every execution.
    sensitivity : bool, default True
        Also run :data:`CURVATURE_FACTORS` with ``max(10, SENSITIVITY_SHARE * n)`` demos each.
    jobs : int, default 1
        Worker processes; the result is the same for any number (each seed is computed alone
        and the results are put in seed order).

    Returns
    -------
    StudyResult
        Every demonstration's verdicts and metric values, the sensitivity runs' shown shares
        and the time taken.
    """
    if isinstance(n, bool) or not isinstance(n, numbers.Integral) or n < 1:
        raise DMPError(f"n must be an integer >= 1 (demonstrations per scenario), got {n!r}")
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral) or seed < 0:
        raise DMPError(f"seed must be an integer >= 0, got {seed!r}")
    t0 = time.perf_counter()
    base = Knobs()
    verdicts, metrics = _collect(range(seed, seed + n), base, "study", clik, n, jobs)
    sens: dict[float, dict[str, float]] = {}
    if sensitivity:
        m = _sensitivity_size(n)
        for factor in CURVATURE_FACTORS:
            knobs = dataclasses.replace(base, curvature=base.curvature * factor)
            v, _ = _collect(range(seed, seed + m), knobs, f"curvature x{factor:g}", clik, m, jobs)
            sens[factor] = {cid: sum(x == cl.SHOWN for x in xs) / len(xs) for cid, xs in v.items()}
    return StudyResult(n, seed, verdicts, metrics, sens, time.perf_counter() - t0)


def _values(xs: list[Any]) -> np.ndarray:
    return np.array([float(x) for x in xs if x is not None and math.isfinite(float(x))])


def distribution(xs: list[Any]) -> tuple[float, float, float] | None:
    """Median and 5-95 % range of a metric's values (``None`` entries skipped).

    Parameters
    ----------
    xs : list
        A metric's values over the demonstrations; ``None`` and non-finite ones are skipped.

    Returns
    -------
    tuple of float or None
        ``(median, p5, p95)``, or None without a value.
    """
    v = _values(xs)
    if v.size == 0:
        return None
    p5, med, p95 = np.percentile(v, [5, 50, 95])
    return float(med), float(p5), float(p95)


def percentile_of(value: Any, xs: list[Any]) -> float | None:
    """Where ``value`` falls among ``xs``: the share of values below it plus half the ties (%).

    Parameters
    ----------
    value : float or None
        The value to place, e.g. the shipped demonstration's metric.
    xs : list
        The metric's values over the study's demonstrations; ``None`` and non-finite ones are
        skipped.

    Returns
    -------
    float or None
        The percentile (0 to 100), or None when ``value`` is None or ``xs`` has no finite
        value.
    """
    v = _values(xs)
    if value is None or v.size == 0:
        return None
    x = float(value)
    return float(100.0 * (np.sum(v < x) + 0.5 * np.sum(v == x)) / v.size)


def _distributions(
    study: StudyResult, shipped: dict[str, dict[str, dict[str, Any]]] | None
) -> Iterable[tuple[str, str, str, tuple[float, float, float], Any, float | None]]:
    """Every metric's distribution with the shipped demo's value and percentile (None without
    ``shipped``)."""
    for name, by_f in study.metrics.items():
        for f, by_k in by_f.items():
            for key, xs in by_k.items():
                d = distribution(xs)
                if d is None:
                    continue
                value = None if shipped is None else shipped[name][f].get(key)
                yield name, f, key, d, value, percentile_of(value, xs)


def as_json(
    study: StudyResult, shipped: dict[str, dict[str, dict[str, Any]]] | None = None
) -> dict[str, Any]:
    """The study as plain JSON values (``metrics.json``'s ``study``).

    Parameters
    ----------
    study : StudyResult
        The study's verdicts, metric values, sensitivity shares and time.
    shipped : dict, optional
        The shipped demonstrations' metrics ``[scenario][formulation]``, to place them in the
        distributions.

    Returns
    -------
    dict
        ``n``, ``seed``, ``seconds``; ``claims`` (claim id -> ``shown``, ``n``, ``share``,
        ``wilson95``, ``verdicts`` counted by verdict and ``sensitivity`` by curvature factor);
        ``distributions`` (``[scenario][formulation][metric]`` -> ``median``, ``p5``, ``p95``
        and, with ``shipped``, ``shipped`` and ``shipped_percentile``).
    """
    claims = {}
    for cid in study.verdicts:
        k, n, (lo, hi) = study.shown(cid)
        claims[cid] = {
            "shown": k,
            "n": n,
            "share": k / n if n else None,
            "wilson95": [lo, hi],
            "verdicts": {v: study.verdicts[cid].count(v) for v in sorted(set(study.verdicts[cid]))},
            "sensitivity": {f"{f:g}": s.get(cid) for f, s in study.sensitivity.items()},
        }
    dists: dict[str, Any] = {}
    for name, f, key, d, value, pct in _distributions(study, shipped):
        entry: dict[str, Any] = {"median": d[0], "p5": d[1], "p95": d[2]}
        if shipped is not None:
            entry["shipped"] = value
            entry["shipped_percentile"] = pct
        dists.setdefault(name, {}).setdefault(f, {})[key] = entry
    return {
        "n": study.n,
        "seed": study.seed,
        "seconds": study.seconds,
        "claims": claims,
        "distributions": dists,
    }


def study_cells(study: StudyResult) -> Callable[[str], str]:
    """A function giving a claim's study cell: the share shown with its Wilson interval, the
    other verdicts' counts, and the shown-rates of the curvature sensitivity runs.

    Parameters
    ----------
    study : StudyResult
        The study to summarise.

    Returns
    -------
    callable
        Claim id -> its cell text, e.g. ``"shown 35/100 (26-45 %); depends on ... 64"``.
    """

    def cell(cid: str) -> str:
        k, n, (lo, hi) = study.shown(cid)
        others = {v: study.verdicts[cid].count(v) for v in set(study.verdicts[cid])}
        others.pop(cl.SHOWN, None)
        rest = "".join(f"; {v} {c}" for v, c in sorted(others.items(), key=lambda x: -x[1]))
        sens = ", ".join(
            f"x{f:g}: {100 * s[cid]:.0f} %" for f, s in study.sensitivity.items() if cid in s
        )
        text = f"shown {k}/{n} ({100 * lo:.0f}-{100 * hi:.0f} %){rest}"
        return text + (f"; shown with curvature {sens}" if sens else "")

    return cell


def to_markdown(study: StudyResult, shipped: dict[str, dict[str, dict[str, Any]]]) -> str:
    """The metric distributions as a Markdown table (``study.md``), with the shipped demo's
    value and percentile.

    Parameters
    ----------
    study : StudyResult
        The study whose metric distributions are tabulated.
    shipped : dict
        ``[scenario][formulation]`` metrics of the shipped demonstrations.

    Returns
    -------
    str
        A line on the study's size, seeds and time, a blank line, then the table: one row per
        scenario, formulation and metric with a value; lines joined by newlines.
    """
    lines = [
        f"Study over {study.n} generated demonstrations per scenario (seeds {study.seed}-"
        f"{study.seed + study.n - 1}), {study.seconds:.0f} s.",
        "",
        "| scenario | formulation | metric | median | 5-95 % | shipped demo | its percentile |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for name, f, key, d, value, pct in _distributions(study, shipped):
        lines.append(
            f"| {name} | {f} | {key} | {d[0]:.4g} | {d[1]:.4g}-{d[2]:.4g} | "
            f"{'-' if value is None else format(float(value), '.4g')} | "
            f"{'-' if pct is None else format(pct, '.0f')} |"
        )
    return "\n".join(lines)
