//! Criterion benchmarks of the core on the reference problem: one 3-D demonstration of 3851
//! samples (7.7 s at 500 Hz) with 100 kernels, and the same timing in 7 dimensions (a joint-space
//! motion). Run `cargo bench`; CI only compiles them.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use dmpkit_core::{
    quat_exp, CartesianDmp, DmpConfig, DynDmp, ExecOptions, Integrator, PositionDmp, Quat,
    RotationSpec,
};
use nalgebra::Vector3;

const SAMPLES: usize = 3851;
const DT: f64 = 0.002;

/// Minimum-jerk progress at sample time `s` of a demo of length `tf`.
fn progress(s: f64, tf: f64) -> f64 {
    let u = s / tf;
    u * u * u * (10.0 - 15.0 * u + 6.0 * u * u)
}

fn demo() -> (Vec<f64>, Vec<f64>, Vec<[f64; 4]>) {
    let t: Vec<f64> = (0..SAMPLES).map(|k| k as f64 * DT).collect();
    let tf = t[SAMPLES - 1];
    let (y0, g) = (
        Vector3::new(-0.32, 0.54, 0.18),
        Vector3::new(0.11, 0.75, 0.4),
    );
    let q0 = Quat::new(0.37, 0.6263, -0.67, -0.14);
    let q0 = q0.scale(1.0 / q0.norm());
    let mut y = Vec::with_capacity(3 * SAMPLES);
    let mut q = Vec::with_capacity(SAMPLES);
    for &s in &t {
        let m = progress(s, tf);
        let bump = (std::f64::consts::PI * m).sin();
        y.extend((y0 + (g - y0) * m + Vector3::new(0.0, -0.12, 0.15) * bump).iter());
        q.push((quat_exp(Vector3::new(1.1, -0.6, 0.9) * (0.5 * m)) * q0).to_array());
    }
    (t, y, q)
}

/// Seven joints moving from one configuration to another with a different bump each.
fn joint_demo(t: &[f64]) -> Vec<f64> {
    let tf = t[t.len() - 1];
    let (q0, qg) = (
        [0.1, -0.4, 0.2, 1.1, -0.3, 0.6, 0.0],
        [0.9, 0.3, -0.5, 1.6, 0.4, -0.2, 1.2],
    );
    t.iter()
        .flat_map(|&s| {
            let m = progress(s, tf);
            (0..7).map(move |j| {
                q0[j] + (qg[j] - q0[j]) * m + 0.1 * (j as f64 + 1.0).sqrt() * (3.0 * m).sin()
            })
        })
        .collect()
}

fn config() -> DmpConfig {
    DmpConfig::builder().n_kernels(100).build().unwrap()
}

fn benches(c: &mut Criterion) {
    let (t, y, q) = demo();
    let (start, goal) = ([-0.1, 0.0, 0.05], [0.4, 0.05, 0.7]);
    let (qs, qg) = ([0.74, 0.51, -0.42, 0.13], [0.72, -0.39, 0.48, -0.31]);
    let opts = ExecOptions {
        rotation: RotationSpec::Workbench {
            normal: Vector3::z(),
        },
        ..ExecOptions::default()
    };

    // Fitted up front so that any subset of the benches can be run with a filter.
    let mut pos = PositionDmp::new(config());
    pos.fit(&t, &y, None, None, None).unwrap();
    let mut cart = CartesianDmp::new(config());
    cart.fit(&t, &y, &q, None, None, None).unwrap();
    let yj = joint_demo(&t);
    let mut joints = DynDmp::new(config());
    joints.fit(&t, &yj, None, None, None).unwrap();
    let (js, jg) = (
        vec![0.0, -0.3, 0.3, 1.0, -0.2, 0.5, 0.1],
        vec![1.0, 0.2, -0.6, 1.5, 0.5, -0.1, 1.4],
    );
    let free = ExecOptions::default();

    c.bench_function("train/position_lwr", |b| {
        b.iter(|| {
            pos.fit(black_box(&t), black_box(&y), None, None, None)
                .unwrap()
        })
    });
    c.bench_function("train/cartesian_lwr", |b| {
        b.iter(|| cart.fit(black_box(&t), &y, &q, None, None, None).unwrap())
    });
    c.bench_function("train/joints7_lwr", |b| {
        b.iter(|| joints.fit(black_box(&t), &yj, None, None, None).unwrap())
    });

    c.bench_function("rollout/position_euler_3850", |b| {
        b.iter(|| {
            pos.rollout(black_box(&start), &goal, DT, None, &opts)
                .unwrap()
        })
    });
    let rk4 = ExecOptions {
        integrator: Integrator::Rk4,
        ..opts.clone()
    };
    c.bench_function("rollout/position_rk4_3850", |b| {
        b.iter(|| {
            pos.rollout(black_box(&start), &goal, DT, None, &rk4)
                .unwrap()
        })
    });
    let orot = opts.rotation.clone();
    c.bench_function("rollout/cartesian_euler_3850", |b| {
        b.iter(|| {
            cart.rollout(black_box(&start), &goal, qs, qg, DT, None, &opts, &orot)
                .unwrap()
        })
    });
    c.bench_function("rollout/joints7_euler_3850", |b| {
        b.iter(|| {
            joints
                .rollout(black_box(&js), &jg, DT, None, &free)
                .unwrap()
        })
    });

    // Steps averaged over a whole execution (3850 steps from the start, so the phase and the
    // active kernels sweep their full range): divide the figure by 3850 for one step.
    let run = pos.start(&start, &goal, &opts).unwrap();
    c.bench_function("step/position_x3850", |b| {
        b.iter(|| {
            let mut r = run.clone();
            for _ in 0..SAMPLES - 1 {
                r.step(black_box(DT)).unwrap();
            }
            r
        })
    });
    let crun = cart.start(&start, &goal, qs, qg, &opts, &orot).unwrap();
    c.bench_function("step/cartesian_x3850", |b| {
        b.iter(|| {
            let mut r = crun.clone();
            for _ in 0..SAMPLES - 1 {
                r.step(black_box(DT)).unwrap();
            }
            r
        })
    });
    let jrun = joints.start(&js, &jg, &free).unwrap();
    c.bench_function("step/joints7_x3850", |b| {
        b.iter(|| {
            let mut r = jrun.clone();
            for _ in 0..SAMPLES - 1 {
                r.step(black_box(DT)).unwrap();
            }
            r
        })
    });

    let starts: Vec<f64> = (0..256)
        .flat_map(|i| [start[0] + 0.001 * i as f64, start[1], start[2]])
        .collect();
    let goals: Vec<f64> = (0..256)
        .flat_map(|i| [goal[0], goal[1] + 0.002 * i as f64, goal[2]])
        .collect();
    let mut group = c.benchmark_group("batch");
    group.sample_size(10);
    group.bench_function("position_256_goals", |b| {
        b.iter(|| {
            pos.rollout_batch(black_box(&starts), &goals, DT, None, &opts)
                .unwrap()
        })
    });
    group.finish();
}

criterion_group!(core, benches);
criterion_main!(core);
