//! Criterion benchmarks of the core on the reference problem: one 3-D demonstration of 3851
//! samples (7.7 s at 500 Hz) with 100 kernels, the same timing in 7 dimensions (a joint-space
//! motion), least squares up to 6000 samples x 1500 kernels, batches over goals and over
//! weight sets, and CLIK of the KUKA LWR 4+ tracking 3851 poses. Run `cargo bench --bench core`;
//! CI only compiles them.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use dmpkit_core::{
    clik_track, CartesianDmp, ClikGains, DhArm, DmpConfig, DynDmp, ExecOptions, Integrator,
    PoseReference, PositionDmp, RotationSpec, TrainMethod,
};
use nalgebra::Vector3;

mod common;

use common::{config, demo, joint_demo, long_demo, wobble_demo, DT, SAMPLES};

fn benches(c: &mut Criterion) {
    let (t, y, q) = demo();
    let (start, goal) = ([-0.1, 0.0, 0.05], [0.4, 0.05, 0.7]);
    let (qs, qg) = ([0.74, 0.51, -0.42, 0.13], [0.72, -0.39, 0.48, -0.31]);
    let opts = ExecOptions {
        dt: DT,
        rotation: RotationSpec::Workbench {
            normal: Vector3::z(),
        },
        // the Cartesian benches turn the orientation part with the same R_g mode
        orientation_rotation: RotationSpec::Workbench {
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
    let free = ExecOptions {
        dt: DT,
        ..ExecOptions::default()
    };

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
    let qw = wobble_demo(&t, &q);
    c.bench_function("train/cartesian_lwr_wobble", |b| {
        b.iter(|| cart.fit(black_box(&t), &y, &qw, None, None, None).unwrap())
    });
    let ls = DmpConfig::builder()
        .n_kernels(100)
        .train(TrainMethod::Ls)
        .build()
        .unwrap();
    let mut pos_ls = PositionDmp::new(ls);
    c.bench_function("train/position_ls", |b| {
        b.iter(|| pos_ls.fit(black_box(&t), &y, None, None, None).unwrap())
    });
    let mut cart_ls = CartesianDmp::new(ls);
    c.bench_function("train/cartesian_ls", |b| {
        b.iter(|| {
            cart_ls
                .fit(black_box(&t), &y, &q, None, None, None)
                .unwrap()
        })
    });
    let (t_long, y_long) = long_demo(6000);
    let big = DmpConfig::builder()
        .n_kernels(1500)
        .train(TrainMethod::Ls)
        .build()
        .unwrap();
    let mut pos_big = PositionDmp::new(big);
    let mut slow = c.benchmark_group("train_large");
    slow.sample_size(10);
    slow.bench_function("position_ls_6000x1500", |b| {
        b.iter(|| {
            pos_big
                .fit(black_box(&t_long), &y_long, None, None, None)
                .unwrap()
        })
    });
    slow.finish();

    c.bench_function("rollout/position_euler_3850", |b| {
        b.iter(|| pos.rollout(black_box(&start), &goal, &opts).unwrap())
    });
    let rk4 = ExecOptions {
        integrator: Integrator::Rk4,
        ..opts.clone()
    };
    c.bench_function("rollout/position_rk4_3850", |b| {
        b.iter(|| pos.rollout(black_box(&start), &goal, &rk4).unwrap())
    });
    c.bench_function("rollout/cartesian_euler_3850", |b| {
        b.iter(|| {
            cart.rollout(black_box(&start), &goal, qs, qg, &opts)
                .unwrap()
        })
    });
    c.bench_function("rollout/joints7_euler_3850", |b| {
        b.iter(|| joints.rollout(black_box(&js), &jg, &free).unwrap())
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
    let crun = cart.start(&start, &goal, qs, qg, &opts).unwrap();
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
            pos.rollout_batch(black_box(&starts), &goals, &opts)
                .unwrap()
        })
    });
    // policy search: 256 weight sets around the fitted ones, one start and goal
    let own = pos.fitted().unwrap().sys.weights.as_slice().to_vec();
    let weights: Vec<f64> = (0..256)
        .flat_map(|i| {
            own.iter()
                .enumerate()
                .map(move |(k, w)| w * (1.0 + 0.01 * ((i * 31 + k) % 17) as f64))
        })
        .collect();
    let (same_s, same_g) = (start.repeat(256), goal.repeat(256));
    group.bench_function("position_256_weight_sets", |b| {
        b.iter(|| {
            pos.rollout_batch_weights(black_box(&same_s), &same_g, &weights, &opts)
                .unwrap()
        })
    });
    group.finish();
}

/// CLIK of the LWR 4+ (DH table of `robots/kuka_lwr4.py`) tracking the poses of a smooth joint
/// path of 3851 samples at 500 Hz, from its first configuration (default gains and damping).
fn clik(c: &mut Criterion) {
    let h = std::f64::consts::FRAC_PI_2;
    let eye = [
        1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0,
    ];
    let arm = DhArm::new(
        &[0.3105, 0.0, 0.40, 0.0, 0.39, 0.0, 0.078],
        &[0.0; 7],
        &[h, -h, -h, h, h, -h, 0.0],
        &[0.0; 7],
        &eye,
        &eye,
    )
    .unwrap();
    let q_at = |k: usize| -> Vec<f64> {
        let s = k as f64 / (SAMPLES - 1) as f64;
        let mj = s * s * s * (10.0 - 15.0 * s + 6.0 * s * s);
        (0..7)
            .map(|i| 0.2 + 0.1 * i as f64 - 0.5 * mj * (1.0 + 0.2 * i as f64))
            .collect()
    };
    let (mut pos, mut quat) = (Vec::new(), Vec::new());
    for k in 0..SAMPLES {
        let (p, q) = arm.pose(&q_at(k)).unwrap();
        pos.extend(p);
        quat.extend(q);
    }
    let zeros = vec![0.0; 3 * SAMPLES];
    let reference = PoseReference {
        pos: &pos,
        vel: &zeros,
        quat: &quat,
        omega: &zeros,
    };
    let gains = ClikGains {
        kp: 10.0,
        ko: 10.0,
        damping: 0.01,
    };
    let q0 = q_at(0);
    c.bench_function("clik/lwr4_3851_poses", |b| {
        b.iter(|| clik_track(&arm, black_box(&q0), &reference, DT, gains, None).unwrap())
    });
}

criterion_group!(core, benches, clik);
criterion_main!(core);
