//! How far the core is from the limit: the same work as `rollout/position_euler_3850`,
//! `step/position_x3850` and `batch/position_256_goals`, next to a minimal hand-written loop doing
//! the same arithmetic (no checks, no options, fixed-size arrays) and, for the batch, next to only
//! writing its outputs (the memory-bandwidth floor). Each pair runs in the same process, one after
//! the other, so their ratio is what to read. Run `cargo bench --bench limits`.

mod common;

use std::hint::black_box;

use common::{config, demo, DT, SAMPLES};
use criterion::{criterion_group, criterion_main, Criterion};
use dmpkit_core::{ExecOptions, FittedSystem, PositionDmp, RotationSpec, U3};
use nalgebra::Vector3;

/// Round-off between the hand-written loop and the core (same formulas; the core's summation
/// order of the forcing term differs only in where it starts the walk over the kernels).
const SAME_ARITHMETIC_RTOL: f64 = 1e-12;
const BATCH: usize = 256;

/// Everything the loop needs, in plain arrays: the fitted kernels and weights, the gains and the
/// law `τż = α_z(β_z(g − y) − z) + M F(x)` of the `global` formulation (`b = 0`).
struct Plain {
    centers: Vec<f64>,
    widths: Vec<f64>,
    /// `w_i` as `[f64; 3]` per kernel.
    weights: Vec<[f64; 3]>,
    alpha_z: f64,
    beta_z: f64,
    decay: f64,
    h: f64,
    tau: f64,
    m: [[f64; 3]; 3],
    y0: [f64; 3],
    g: [f64; 3],
}

impl Plain {
    fn new(sys: &FittedSystem<U3>, m: [[f64; 3]; 3], y0: [f64; 3], g: [f64; 3]) -> Self {
        let tau = sys.tau_demo;
        Plain {
            centers: sys.basis.centers.clone(),
            widths: sys.basis.widths.clone(),
            weights: sys
                .weights
                .column_iter()
                .map(|c| [c[0], c[1], c[2]])
                .collect(),
            alpha_z: sys.gains.alpha_z,
            beta_z: sys.gains.beta_z,
            decay: (-sys.alpha_x * DT / tau).exp(),
            h: DT / tau,
            tau,
            m,
            y0,
            g,
        }
    }

    /// `F(x)`: from the nearest kernel (found by descent from `near`) outwards while the
    /// activation, relative to the largest, stays above 1e-16.
    #[inline]
    fn forcing(&self, x: f64, near: &mut usize) -> [f64; 3] {
        let e = |i: usize| self.widths[i] * (x - self.centers[i]) * (x - self.centers[i]);
        let n = self.centers.len();
        let mut i0 = *near;
        while i0 + 1 < n && e(i0 + 1) < e(i0) {
            i0 += 1;
        }
        while i0 > 0 && e(i0 - 1) < e(i0) {
            i0 -= 1;
        }
        *near = i0;
        let (m, cut) = (e(i0), e(i0) + 36.841_361_487_904_734);
        let (mut f, mut den) = (self.weights[i0], 1.0);
        let add = |i: usize, f: &mut [f64; 3], den: &mut f64| {
            let psi = (m - e(i)).exp();
            for (fj, wj) in f.iter_mut().zip(&self.weights[i]) {
                *fj += psi * wj;
            }
            *den += psi;
        };
        for i in (0..i0).rev().take_while(|&i| e(i) <= cut) {
            add(i, &mut f, &mut den);
        }
        for i in (i0 + 1..n).take_while(|&i| e(i) <= cut) {
            add(i, &mut f, &mut den);
        }
        f.map(|v| v * x / den)
    }

    #[inline]
    fn rhs(&self, y: &[f64; 3], z: &[f64; 3], f: &[f64; 3]) -> [f64; 3] {
        let mut r = [0.0; 3];
        for j in 0..3 {
            let mf = self.m[j][0] * f[0] + self.m[j][1] * f[1] + self.m[j][2] * f[2];
            r[j] = self.alpha_z * (self.beta_z * (self.g[j] - y[j]) - z[j]) + mf;
        }
        r
    }

    /// Euler from the start; `out(k, y, z, r)` for each of the `steps + 1` states.
    #[inline]
    fn run(&self, steps: usize, mut out: impl FnMut(usize, &[f64; 3], &[f64; 3], &[f64; 3])) {
        let (mut y, mut z, mut x, mut near) = (self.y0, [0.0; 3], 1.0, 0);
        let mut r = self.rhs(&y, &z, &self.forcing(x, &mut near));
        for k in 0..=steps {
            out(k, &y, &z, &r);
            if k == steps {
                break;
            }
            for j in 0..3 {
                y[j] += z[j] * self.h;
                z[j] += r[j] * self.h;
            }
            x *= self.decay;
            r = self.rhs(&y, &z, &self.forcing(x, &mut near));
        }
    }

    /// The rollout's three outputs `(K + 1, 3)`.
    fn rollout(&self, steps: usize) -> [Vec<f64>; 3] {
        let n = 3 * (steps + 1);
        let mut o = [vec![0.0; n], vec![0.0; n], vec![0.0; n]];
        let inv = 1.0 / (self.tau * self.tau);
        let [pos, vel, acc] = &mut o;
        self.run(steps, |k, y, z, r| {
            for j in 0..3 {
                pos[3 * k + j] = y[j];
                vel[3 * k + j] = z[j] / self.tau;
                acc[3 * k + j] = r[j] * inv;
            }
        });
        o
    }
}

fn limits(c: &mut Criterion) {
    let (t, y, _) = demo();
    let cfg = config();
    let mut pos = PositionDmp::new(cfg);
    pos.fit(&t, &y, None, None, None).unwrap();
    let (start, goal) = ([-0.1, 0.0, 0.05], [0.4, 0.05, 0.7]);
    let opts = ExecOptions {
        dt: DT,
        rotation: RotationSpec::Workbench {
            normal: Vector3::z(),
        },
        ..ExecOptions::default()
    };
    let fit = pos.fitted().unwrap();
    let (new, demo_dir) = (
        Vector3::from(goal) - Vector3::from(start),
        fit.goal - fit.start,
    );
    let r = dmpkit_core::scaling_rotation(
        &demo_dir.normalize(),
        &new.normalize(),
        &opts.rotation,
        fit.sys.plane_normal.as_ref(),
    )
    .unwrap()
        * (new.norm() / demo_dir.norm());
    let m = [0, 1, 2].map(|i| [r[(i, 0)], r[(i, 1)], r[(i, 2)]]);
    let plain = Plain::new(&fit.sys, m, start, goal);
    let steps = SAMPLES - 1;

    // the loop computes what the core computes
    let core = pos.rollout(&start, &goal, &opts).unwrap();
    let hand = plain.rollout(steps);
    for (a, b) in [
        (&core.pos, &hand[0]),
        (&core.vel, &hand[1]),
        (&core.acc, &hand[2]),
    ] {
        let scale = b.iter().fold(1.0f64, |m, v| m.max(v.abs()));
        let dev = a
            .iter()
            .zip(b)
            .fold(0.0f64, |m, (p, q)| m.max((p - q).abs()));
        assert!(
            dev <= SAME_ARITHMETIC_RTOL * scale,
            "hand-written loop differs by {dev:e}"
        );
    }

    let mut g = c.benchmark_group("limit");
    g.bench_function("rollout_core", |b| {
        b.iter(|| pos.rollout(black_box(&start), &goal, &opts).unwrap())
    });
    g.bench_function("rollout_handwritten", |b| {
        b.iter(|| black_box(&plain).rollout(steps))
    });
    let run = pos.start(&start, &goal, &opts).unwrap();
    g.bench_function("steps_core", |b| {
        b.iter(|| {
            let mut r = run.clone();
            for _ in 0..steps {
                r.step(black_box(DT)).unwrap();
            }
            r
        })
    });
    g.bench_function("steps_handwritten", |b| {
        b.iter(|| {
            let mut last = [0.0; 3];
            black_box(&plain).run(steps, |_, y, _, _| last = *y);
            last
        })
    });
    let starts: Vec<f64> = (0..BATCH)
        .flat_map(|i| [start[0] + 0.001 * i as f64, start[1], start[2]])
        .collect();
    let goals: Vec<f64> = (0..BATCH)
        .flat_map(|i| [goal[0], goal[1] + 0.002 * i as f64, goal[2]])
        .collect();
    g.sample_size(10);
    g.bench_function("batch_256_core", |b| {
        b.iter(|| {
            pos.rollout_batch(black_box(&starts), &goals, &opts)
                .unwrap()
        })
    });
    // the floor: only producing the outputs (fresh pages, one write per value)
    let values = BATCH * 3 * SAMPLES;
    g.bench_function("batch_256_write_outputs", |b| {
        b.iter(|| {
            let fill = |s: f64| -> Vec<f64> { (0..values).map(|i| i as f64 * s).collect() };
            black_box([fill(1.0), fill(2.0), fill(3.0)])
        })
    });
    g.finish();
}

criterion_group!(limit, limits);
criterion_main!(limit);
