"""The Monte-Carlo study and the claim figures: deterministic per seed, summaries computed
from the verdicts (Wilson intervals, percentiles), and every figure written."""

from __future__ import annotations

import json
import time

import numpy as np
import pytest

import dmpkit
from dmpkit import plotting
from dmpkit import scenarios as sc
from dmpkit.__main__ import main
from dmpkit.metrics import wilson_interval
from dmpkit.study import claims as cl
from dmpkit.study import mc


@pytest.fixture(scope="module")
def study():
    return mc.run_study(2, seed=5, sensitivity=False)


@pytest.mark.slow
def test_the_study_is_deterministic_per_seed(study):
    again = mc.run_study(2, seed=5, sensitivity=False)
    assert again.verdicts == study.verdicts
    for name, by_f in study.metrics.items():
        for f, by_k in by_f.items():
            assert by_k == again.metrics[name][f]
    other = mc.run_study(1, seed=6, sensitivity=False)
    assert set(other.verdicts) == {c.id for c in cl.CLAIMS}


@pytest.mark.slow
def test_worker_processes_give_the_same_study(study):
    parallel = mc.run_study(2, seed=5, sensitivity=False, jobs=2)
    assert parallel.verdicts == study.verdicts
    assert parallel.metrics == study.metrics


def test_shown_rates_are_counted_from_the_verdicts(study):
    for cid, verdicts in study.verdicts.items():
        k, n, ci = study.shown(cid)
        assert n == 2 and k == sum(v == cl.SHOWN for v in verdicts)
        assert ci == wilson_interval(k, n)
    doc = json.loads(json.dumps(mc.as_json(study)))  # plain JSON values
    assert set(doc["claims"]) == set(study.verdicts)
    cell = mc.study_cells(study)("IV.1")
    assert cell.startswith(f"shown {study.shown('IV.1')[0]}/2 (")


def test_distribution_and_percentile_on_known_values():
    xs = [0.0, 1.0, 2.0, 3.0, 4.0, None]
    med, p5, p95 = mc.distribution(xs)
    assert med == 2.0 and p5 == pytest.approx(0.2) and p95 == pytest.approx(3.8)
    assert mc.percentile_of(2.0, xs) == pytest.approx(50.0)
    assert mc.percentile_of(10.0, xs) == 100.0 and mc.percentile_of(None, xs) is None
    assert mc.distribution([None]) is None


@pytest.mark.slow
def test_reproduce_mc_writes_the_study(tmp_path, monkeypatch):
    # one sensitivity run of one demo (the real minimum, 10, takes ~15 s)
    monkeypatch.setattr(mc, "CURVATURE_FACTORS", (2.0,))
    monkeypatch.setattr(mc, "_sensitivity_size", lambda n: 1)
    monkeypatch.setattr(plotting, "available", lambda: False)
    assert main(["reproduce", "--out", str(tmp_path), "--mc", "1", "--seed", "3"]) == 0
    data = json.loads((tmp_path / "metrics.json").read_text())
    assert data["study"]["n"] == 1 and data["study"]["seed"] == 3
    assert (
        "shipped_percentile" in data["study"]["distributions"]["free"]["global"]["shape_distortion"]
    )
    md = (tmp_path / "claims.md").read_text(encoding="utf-8")
    assert "shown 1/1 (" in md or "shown 0/1 (" in md
    assert (tmp_path / "study.md").read_text().startswith("Study over 1 generated")


@pytest.mark.slow
@pytest.mark.skipif(not plotting.available(), reason="matplotlib not installed")
def test_the_claim_figures_are_written(tmp_path, study):
    from dmpkit.study.figures import save_study_figures

    results = {
        name: {f: sc.run(s, f, clik=False) for f in ("original", "bio", "global")}
        for name, s in sc.SCENARIOS.items()
    }
    demos = {name: sc.load_demo(name) for name in sc.SCENARIOS}
    paths = save_study_figures(results, demos, tmp_path, study)
    names = {p.name for p in paths}
    assert {"claims_pouring_tilt.png", "claims_r_planes.png", "study_distributions.png"} <= names
    assert "claims_free_joint_speed.png" in names  # reachable with the placed base
    for p in paths:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and p.stat().st_size < 400_000
    assert np.isfinite(study.seconds)


@pytest.mark.parametrize(("flag", "value"), [("--mc", "-1"), ("--jobs", "-2"), ("--seed", "-1")])
def test_negative_study_options_are_one_line_errors(tmp_path, capsys, flag, value):
    args = ["reproduce", "--out", str(tmp_path), "--no-figures", flag, value]
    if flag != "--mc":
        args += ["--mc", "1"]
    start = time.monotonic()
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {flag}: ") and err.count("\n") == 1
    # refused before the paper's scenarios run (they take seconds), not after the whole run
    assert time.monotonic() - start < 1.0
    assert not any(tmp_path.iterdir())


@pytest.mark.parametrize(("n", "seed"), [(0, 0), (1, -1), (1, 1.5), (True, 0)])
def test_run_study_refuses_bad_sizes_and_seeds_before_it_runs(n, seed):
    with pytest.raises(dmpkit.DMPError, match="n must be|seed must be"):
        mc.run_study(n, seed)
