//! Rollouts with other weights (policy search): a batch over weight sets gives, item by item,
//! the rollouts of `with_weights` copies bit for bit, the model's own weights give its own
//! rollouts, and bad weight sets are refused by item.

use dmpkit_core::{
    CartesianDmp, DmpConfig, DmpError, DynDmp, ExecOptions, Formulation, Integrator,
    OrientationDmp, PositionDmp,
};

const DT: f64 = 0.004;
const N_KERNELS: usize = 20;

fn config(f: Formulation) -> DmpConfig {
    DmpConfig::builder()
        .n_kernels(N_KERNELS)
        .formulation(f)
        .build()
        .unwrap()
}

/// `(t, y)` of a smooth `d`-dimensional motion, `y` row-major `(T, d)`.
fn demo(d: usize) -> (Vec<f64>, Vec<f64>) {
    let t: Vec<f64> = (0..400).map(|k| k as f64 * DT).collect();
    let tf = t[t.len() - 1];
    let y = t
        .iter()
        .flat_map(|&s| {
            let u = s / tf;
            let m = u * u * u * (10.0 - 15.0 * u + 6.0 * u * u);
            (0..d)
                .map(move |j| 0.1 * j as f64 + (0.2 + 0.05 * j as f64) * m + 0.03 * (5.0 * m).sin())
        })
        .collect();
    (t, y)
}

/// `b` weight sets: the model's own, perturbed differently per item (item 0 unperturbed).
fn perturbed(own: &[f64], b: usize) -> Vec<f64> {
    (0..b)
        .flat_map(|i| {
            own.iter()
                .enumerate()
                .map(move |(k, w)| w + 5.0 * i as f64 * ((k * 7 + i * 3) as f64).sin())
        })
        .collect()
}

fn opts(integrator: Integrator) -> ExecOptions {
    ExecOptions {
        dt: DT,
        integrator,
        ..ExecOptions::default()
    }
}

#[test]
fn point_batch_over_weights_equals_separate_rollouts() {
    for f in [Formulation::Original, Formulation::Bio, Formulation::Global] {
        for integrator in [Integrator::Euler, Integrator::Rk4] {
            let o = opts(integrator);
            for d in [1usize, 3, 7] {
                let (t, y) = demo(d);
                let mut dmp = DynDmp::new(config(f));
                dmp.fit(&t, &y, None, None, None).unwrap();
                let own = dmp.fitted().unwrap().sys.weights.as_slice().to_vec();
                let b = 4;
                let w = perturbed(&own, b);
                let starts: Vec<f64> = (0..b * d).map(|k| 0.01 * k as f64).collect();
                let goals: Vec<f64> = (0..b * d).map(|k| 0.5 + 0.02 * k as f64).collect();
                let batch = dmp.rollout_batch_weights(&starts, &goals, &w, &o).unwrap();
                let n = batch.t.len();
                for i in 0..b {
                    let copy = dmp
                        .with_weights(&w[i * own.len()..(i + 1) * own.len()])
                        .unwrap();
                    let (s, g) = (&starts[i * d..(i + 1) * d], &goals[i * d..(i + 1) * d]);
                    let single = copy.rollout(s, g, &o).unwrap();
                    let item = i * n * d..(i + 1) * n * d;
                    assert_eq!(single.pos, batch.pos[item.clone()], "{f:?} D={d} item {i}");
                    assert_eq!(single.vel, batch.vel[item.clone()]);
                    assert_eq!(single.acc, batch.acc[item]);
                }
                // item 0 carries the model's own weights: the model's own rollout
                let plain = dmp.rollout(&starts[..d], &goals[..d], &o).unwrap();
                assert_eq!(plain.pos, batch.pos[..n * d], "{f:?} D={d}");
            }
        }
    }
}

#[test]
fn position_batch_over_weights_matches_position_dmp() {
    let (t, y) = demo(3);
    let mut dmp = PositionDmp::new(config(Formulation::Global));
    dmp.fit(&t, &y, None, None, None).unwrap();
    let own = dmp.fitted().unwrap().sys.weights.as_slice().to_vec();
    let w = perturbed(&own, 3);
    let starts = [0.0; 9];
    let goals = [0.3, 0.1, 0.2, -0.2, 0.4, 0.1, 0.5, 0.5, 0.5];
    let o = opts(Integrator::Euler);
    let batch = dmp.rollout_batch_weights(&starts, &goals, &w, &o).unwrap();
    let n = batch.t.len();
    for i in 0..3 {
        let copy = dmp
            .with_weights(&w[i * own.len()..(i + 1) * own.len()])
            .unwrap();
        let single = copy
            .rollout(&starts[3 * i..3 * i + 3], &goals[3 * i..3 * i + 3], &o)
            .unwrap();
        assert_eq!(single.pos, batch.pos[i * n * 3..(i + 1) * n * 3]);
    }
    // other weights change the motion (the forcing term is not ignored)
    assert_ne!(batch.pos[..n * 3], batch.pos[n * 3..2 * n * 3]);
}

#[test]
fn orientation_batch_over_weights_equals_separate_rollouts() {
    let (t, _) = demo(1);
    let tf = t[t.len() - 1];
    let q: Vec<[f64; 4]> = t
        .iter()
        .map(|&s| {
            let a = 0.8 * s / tf + 0.1 * (6.0 * s / tf).sin();
            let (c, sn) = ((a / 2.0).cos(), (a / 2.0).sin());
            [c, 0.3 * sn, 0.2 * sn, (1.0f64 - 0.13).sqrt() * sn]
        })
        .collect();
    for f in [Formulation::Original, Formulation::Bio, Formulation::Global] {
        let mut dmp = OrientationDmp::new(config(f));
        dmp.fit(&t, &q, None).unwrap();
        let own = dmp.fitted().unwrap().sys.weights.as_slice().to_vec();
        let w = perturbed(&own, 3);
        let q0s = [[1.0, 0.0, 0.0, 0.0]; 3];
        let qgs = [
            [0.9, 0.1, 0.0, 0.42],
            [0.8, 0.0, 0.3, 0.5],
            [0.7, 0.2, 0.2, 0.6],
        ];
        let o = opts(Integrator::Rk4);
        let batch = dmp.rollout_batch_weights(&q0s, &qgs, &w, &o).unwrap();
        let n = batch.phase.len();
        for i in 0..3 {
            let copy = dmp
                .with_weights(&w[i * own.len()..(i + 1) * own.len()])
                .unwrap();
            let single = copy.rollout(q0s[i], qgs[i], &o).unwrap();
            assert_eq!(
                single.quat,
                batch.quat[i * 4 * n..(i + 1) * 4 * n],
                "{f:?} {i}"
            );
            assert_eq!(single.omega, batch.omega[i * 3 * n..(i + 1) * 3 * n]);
        }
    }
}

#[test]
fn own_weights_reproduce_the_model() {
    let (t, y) = demo(3);
    let q: Vec<[f64; 4]> = t
        .iter()
        .map(|&s| [(0.2 * s).cos(), 0.0, 0.0, (0.2 * s).sin()])
        .collect();
    let mut cart = CartesianDmp::new(config(Formulation::Global));
    cart.fit(&t, &y, &q, None, None, None).unwrap();
    let pw = cart
        .position
        .fitted()
        .unwrap()
        .sys
        .weights
        .as_slice()
        .to_vec();
    let ow = cart
        .orientation
        .fitted()
        .unwrap()
        .sys
        .weights
        .as_slice()
        .to_vec();
    let same = cart.with_weights(Some(&pw), Some(&ow)).unwrap();
    let o = opts(Integrator::Euler);
    let args = (
        [0.0, 0.1, 0.0],
        [0.4, 0.3, 0.2],
        [1.0, 0.0, 0.0, 0.0],
        [0.9, 0.0, 0.0, 0.43],
    );
    let a = cart.rollout(&args.0, &args.1, args.2, args.3, &o).unwrap();
    let b = same.rollout(&args.0, &args.1, args.2, args.3, &o).unwrap();
    assert_eq!(a.0.pos, b.0.pos);
    assert_eq!(a.1.quat, b.1.quat);
    // one part replaced, the other kept
    let moved: Vec<f64> = pw.iter().map(|w| w * 1.5).collect();
    let c = cart.with_weights(Some(&moved), None).unwrap();
    let c = c.rollout(&args.0, &args.1, args.2, args.3, &o).unwrap();
    assert_ne!(a.0.pos, c.0.pos);
    assert_eq!(a.1.quat, c.1.quat);
}

fn invalid(e: DmpError) -> (String, String) {
    match e {
        DmpError::InvalidInput { name, reason } => (name.to_string(), reason),
        e => panic!("expected InvalidInput, got {e:?}"),
    }
}

#[test]
fn bad_weights_are_refused_by_item() {
    let (t, y) = demo(2);
    let mut dmp = DynDmp::new(config(Formulation::Global));
    let unfitted = dmp.with_weights(&[0.0; 2 * N_KERNELS]).unwrap_err();
    assert!(matches!(unfitted, DmpError::NotFitted { .. }));
    dmp.fit(&t, &y, None, None, None).unwrap();
    let own = dmp.fitted().unwrap().sys.weights.as_slice().to_vec();

    let (name, reason) = invalid(dmp.with_weights(&own[1..]).unwrap_err());
    assert_eq!(name, "weights");
    assert!(
        reason.contains("(20, 2)") && reason.contains("got 39"),
        "{reason}"
    );

    let mut nan = own.clone();
    nan[7] = f64::NAN;
    let (_, reason) = invalid(dmp.with_weights(&nan).unwrap_err());
    assert!(reason.contains("kernel 3, coordinate 1"), "{reason}");

    let mut huge = own.clone();
    huge[0] = f64::MAX;
    huge[2] = f64::MAX;
    let (_, reason) = invalid(dmp.with_weights(&huge).unwrap_err());
    assert!(
        reason.contains("coordinate 0") && reason.contains("sum"),
        "{reason}"
    );

    let o = opts(Integrator::Euler);
    let mut two = [own.clone(), nan].concat();
    let (name, reason) = invalid(
        dmp.rollout_batch_weights(&[0.0; 4], &[1.0; 4], &two, &o)
            .unwrap_err(),
    );
    assert_eq!(name, "weights");
    assert!(reason.starts_with("item 1: kernel 3"), "{reason}");
    two.pop();
    let (_, reason) = invalid(
        dmp.rollout_batch_weights(&[0.0; 4], &[1.0; 4], &two, &o)
            .unwrap_err(),
    );
    assert!(
        reason.contains("for 2 items") && reason.contains("(2, 20, 2)"),
        "{reason}"
    );
}
