"""Policy search over the weights (PI^BB)
======================================

Policy search over a DMP's weights: PI^BB makes a learned reach pass through a via-point.

A 2-D ``dmpkit.DMP`` learns a smooth reach from one demonstration. The task then asks for the
same start and goal but a path through a via-point the demonstration misses, with little
acceleration. The script improves the kernel weights by PI^BB (policy improvement with black-box
optimisation, Stulp & Sigaud, ICML 2012), written out below in a few lines of NumPy:

1. sample ``K`` weight sets ``θ + ε_k``, ``ε_k ~ N(0, σ² I)``;
2. roll all of them out at once with ``rollout_batch(start, goal, weights=W)`` (one call, all
   cores, the GIL released) and compute each one's cost;
3. average the samples weighted by ``exp(-h (c_k - c_min) / (c_max - c_min))``; shrink ``σ``.

The cost is ``VIA_WEIGHT · |y(t_v) - v|²`` (m²) plus ``ACC_WEIGHT · Σ |ÿ|² dt``. The script prints
the cost and the via-point distance before and after, whether the via-point is reached (within
``VIA_REACHED`` of it), and the time of one update with the weight batch against the same update
with a Python loop over ``with_weights(θ_k).rollout(...)`` (identical results, checked), measured
in this run (the rollouts alone: the cost and the update are the same NumPy code either way).
It saves a figure of the cost per update and the paths when matplotlib is installed.

Run:  python examples/06_policy_search.py [--out DIR] [--updates N]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

import dmpkit
from dmpkit import plotting

# -- the demonstration and the model ------------------------------------------------------------
DURATION = 2.0  # s
DT = 0.004  # s: the demonstration's sampling and the rollouts' step (250 Hz)
START = np.array([0.0, 0.0])
GOAL = np.array([0.5, 0.0])
N_KERNELS = 25

# -- the task -------------------------------------------------------------------------------------
VIA_TIME = 1.0  # s
VIA_POINT = np.array([0.25, 0.12])  # m; the demonstration passes 7 cm below it
VIA_WEIGHT = 1e4  # cost per m² of via-point miss
ACC_WEIGHT = 0.1  # cost per (m/s²)² s of acceleration
#: The via-point counts as reached within this distance (m).
VIA_REACHED = 0.005

# -- PI^BB -------------------------------------------------------------------------------------
SAMPLES = 24  # weight sets per update
UPDATES = 60
#: Initial exploration, relative to the spread of the fitted weights (std over kernels).
SIGMA0_REL = 0.3
SIGMA_DECAY = 0.95  # per update
ELITENESS = 10.0  # h of the exponential weighting
SEED = 1
#: Updates timed both ways (the batch and the Python loop) for the speed comparison.
TIMED_UPDATES = 10


def demonstration() -> tuple[np.ndarray, np.ndarray]:
    """A minimum-jerk reach from START to GOAL with a slight dip, ``(t (T,), y (T, 2))``."""
    t = np.arange(0.0, DURATION + DT / 2, DT)
    s = t / DURATION
    m = s**3 * (10 - 15 * s + 6 * s**2)
    y = START + m[:, None] * (GOAL - START)
    y[:, 1] += 0.05 * np.sin(np.pi * m)
    return t, y


def costs(traj: dmpkit.Trajectory) -> tuple[np.ndarray, np.ndarray]:
    """Per item of a batch: the total cost and the via-point distance (m)."""
    k = int(round(VIA_TIME / DT))
    miss = np.linalg.norm(traj.pos[:, k] - VIA_POINT, axis=-1)
    acc = np.sum(traj.acc**2, axis=(1, 2)) * DT
    return VIA_WEIGHT * miss**2 + ACC_WEIGHT * acc, miss


def cost_of(dmp: dmpkit.DMP, weights: np.ndarray) -> tuple[float, float]:
    """Cost and via-point distance of one weight set ``(N, 2)``."""
    c, miss = costs(dmp.rollout_batch(START, GOAL, DT, weights=weights[None]))
    return float(c[0]), float(miss[0])


def pibb_weights(c: np.ndarray) -> np.ndarray:
    """PI^BB's probability weights of the samples from their costs ``c (K,)``."""
    span = c.max() - c.min()
    p = np.exp(-ELITENESS * (c - c.min()) / (span if span > 0 else 1.0))
    return p / p.sum()


def update_batch(dmp: dmpkit.DMP, samples: np.ndarray) -> dmpkit.Trajectory:
    """All samples ``(K, N, 2)`` in one call."""
    return dmp.rollout_batch(START, GOAL, DT, weights=samples)


def update_loop(dmp: dmpkit.DMP, samples: np.ndarray) -> np.ndarray:
    """The same rollouts one by one from Python: positions and accelerations ``(K, K+1, 2)``."""
    runs = [dmp.with_weights(w).rollout(START, GOAL, DT) for w in samples]
    return np.stack([r.pos for r in runs]), np.stack([r.acc for r in runs])


def search(dmp: dmpkit.DMP, updates: int) -> dict:
    rng = np.random.default_rng(SEED)
    theta, sigma = dmp.weights.copy(), SIGMA0_REL * float(np.std(dmp.weights))
    history, t_batch, t_loop = [], [], []
    for u in range(updates):
        samples = theta[None] + rng.normal(0.0, sigma, (SAMPLES,) + theta.shape)
        t0 = time.perf_counter()
        traj = update_batch(dmp, samples)
        t_batch.append(time.perf_counter() - t0)
        c, _ = costs(traj)
        theta = np.tensordot(pibb_weights(c), samples, axes=1)
        if u < TIMED_UPDATES:
            t0 = time.perf_counter()
            pos, acc = update_loop(dmp, samples)
            t_loop.append(time.perf_counter() - t0)
            # the loop computes exactly what the batch did
            assert np.array_equal(pos, traj.pos) and np.array_equal(acc, traj.acc)
        mean = dmp.rollout_batch(START, GOAL, DT, weights=theta[None])
        history.append(float(costs(mean)[0][0]))
        sigma *= SIGMA_DECAY
    return {
        "theta": theta,
        "history": history,
        "batch_s": float(np.median(t_batch)),
        "loop_s": float(np.median(t_loop)),
    }


def save_figure(demo: np.ndarray, before: np.ndarray, after: np.ndarray, history, out: Path):
    plt = plotting.pyplot()
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 4))
    ax1.semilogy(np.arange(1, len(history) + 1), history, color="k")
    ax1.set_xlabel("update")
    ax1.set_ylabel("cost of the mean weights")
    ax1.grid(alpha=0.3)
    ax2.plot(demo[:, 0], demo[:, 1], "--", color=plotting.COLORS["demo"], label="demonstration")
    ax2.plot(before[:, 0], before[:, 1], color="0.5", label="DMP before")
    ax2.plot(after[:, 0], after[:, 1], color=plotting.COLORS["global"], lw=1.8, label="after")
    ax2.plot(*VIA_POINT, "r*", ms=10, label=f"via-point at {VIA_TIME:g} s")
    ax2.set_aspect("equal", adjustable="datalim")
    ax2.set_xlabel("x (m)")
    ax2.set_ylabel("y (m)")
    ax2.grid(alpha=0.3)
    ax2.legend(fontsize=8)
    fig.suptitle(f"PI^BB over {N_KERNELS}x2 DMP weights, {SAMPLES} rollouts per update")
    fig.tight_layout()
    path = out / "policy_search.png"
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").partition("\n")[0])
    parser.add_argument("--out", type=Path, help="folder for the figure (default: a temp folder)")
    parser.add_argument("--updates", type=int, default=UPDATES, help=f"default {UPDATES}")
    args = parser.parse_args()

    t, y = demonstration()
    dmp = dmpkit.DMP(n_kernels=N_KERNELS).fit(t, y)
    before = dmp.rollout(START, GOAL, DT)
    c0, miss0 = cost_of(dmp, dmp.weights)
    res = search(dmp, max(args.updates, TIMED_UPDATES))
    improved = dmp.with_weights(res["theta"])
    after = improved.rollout(START, GOAL, DT)
    c1, miss1 = cost_of(dmp, res["theta"])

    print(
        f"{N_KERNELS} kernels x 2 dimensions, {SAMPLES} rollouts of {len(before.t)} samples per "
        f"update, {len(res['history'])} updates"
    )
    print(f"{'':<8}{'cost':>10}{'via-point distance (mm)':>26}")
    print(f"{'before':<8}{c0:>10.3f}{1e3 * miss0:>26.1f}")
    print(f"{'after':<8}{c1:>10.3f}{1e3 * miss1:>26.1f}")
    reached = miss1 <= VIA_REACHED
    print(f"via-point reached (within {1e3 * VIA_REACHED:g} mm): {'yes' if reached else 'NO'}")
    end = [float(np.linalg.norm(r.pos[-1] - GOAL)) for r in (before, after)]
    print(
        f"distance to the goal at the end of the rollout: {1e3 * end[1]:.2f} mm "
        f"(before: {1e3 * end[0]:.2f} mm)"
    )
    ratio = res["loop_s"] / res["batch_s"]
    print(
        f"one update: {1e3 * res['batch_s']:.2f} ms with rollout_batch(weights=...), "
        f"{1e3 * res['loop_s']:.2f} ms with a Python loop of with_weights().rollout() "
        f"({ratio:.1f}x; the rollouts of one update, medians, this machine, this run)"
    )

    if plotting.available():
        out_dir = args.out if args.out is not None else Path(tempfile.mkdtemp(prefix="dmpkit_"))
        out_dir.mkdir(parents=True, exist_ok=True)
        path = save_figure(y, before.pos, after.pos, res["history"], out_dir)
        # relative to --out, so that the output does not depend on where it was written
        print(f"figure: {path.relative_to(out_dir) if args.out is not None else path}")
    else:
        print(f"no figure: matplotlib is not installed ({plotting.INSTALL_HINT})")


if __name__ == "__main__":
    main()
