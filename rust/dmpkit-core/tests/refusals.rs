//! What the core refuses, through its public API only: options a call cannot honour, sizes
//! beyond the memory limit, steps whose outputs would not be finite. Each refusal is a
//! `DmpError` naming the problem, and a refused runner step changes nothing.

use std::sync::Arc;

use dmpkit_core::{
    DmpConfig, DmpError, ExecOptions, Formulation, Obstacles, OrientationDmp, PositionDmp,
};

const DT: f64 = 0.002;

fn config(f: Formulation) -> DmpConfig {
    DmpConfig::builder()
        .n_kernels(20)
        .gains(40.0, 10.0)
        .formulation(f)
        .build()
        .unwrap()
}

/// A 1-s position demonstration, `(T, 3)` row-major, and its time stamps.
fn demo() -> (Vec<f64>, Vec<f64>) {
    let t: Vec<f64> = (0..=500).map(|k| k as f64 * DT).collect();
    let y = t
        .iter()
        .flat_map(|&s| {
            let u = s * s * s * (10.0 - 15.0 * s + 6.0 * s * s);
            [0.3 * u, 0.2 * u + 0.05 * (3.0 * u).sin(), -0.1 * u]
        })
        .collect();
    (t, y)
}

fn obstacles() -> Option<Arc<Obstacles>> {
    Some(Arc::new(
        Obstacles::new(&[0.15, 0.1, -0.05], 1000.0, 6.0).unwrap(),
    ))
}

fn name_of(e: &DmpError) -> &'static str {
    match e {
        DmpError::InvalidInput { name, .. } | DmpError::InvalidParameter { name, .. } => name,
        _ => "",
    }
}

#[test]
fn a_point_batch_refuses_obstacles_and_bad_loop_options() {
    let (t, y) = demo();
    let mut dmp = PositionDmp::new(config(Formulation::Global));
    dmp.fit(&t, &y, None, None, None).unwrap();
    let (s, g) = (
        [0.0, 0.0, 0.0, 0.1, 0.0, 0.0],
        [0.3, 0.2, -0.1, 0.3, 0.3, 0.0],
    );
    // a batch does not run the obstacles' term: it refuses them instead of ignoring them
    let o = ExecOptions {
        obstacles: obstacles(),
        ..ExecOptions::default()
    };
    let e = dmp.rollout_batch(&s, &g, &o).unwrap_err();
    assert_eq!(name_of(&e), "obstacles", "{e}");
    let e = dmp.rollout_batch_weights(&s, &g, &[], &o).unwrap_err();
    assert_eq!(name_of(&e), "obstacles", "{e}");
    for o in [
        ExecOptions {
            phase_stop: -1.0,
            ..ExecOptions::default()
        },
        ExecOptions {
            goal_filter: Some(-1.0),
            ..ExecOptions::default()
        },
    ] {
        assert!(dmp.rollout_batch(&s, &g, &o).is_err());
        assert!(dmp.rollout(&s[..3], &g[..3], &o).is_err());
    }
}

#[test]
fn an_orientation_rollout_refuses_obstacles_as_its_runner_does() {
    let t: Vec<f64> = (0..=300).map(|k| k as f64 * DT).collect();
    let q: Vec<[f64; 4]> = t
        .iter()
        .map(|&s| {
            let a = 0.4 * s;
            [a.cos(), 0.0, a.sin(), 0.0]
        })
        .collect();
    let mut dmp = OrientationDmp::new(config(Formulation::Global));
    dmp.fit(&t, &q, None).unwrap();
    let (q0, qg) = ([1.0, 0.0, 0.0, 0.0], [0.9, 0.1, 0.3, 0.0]);
    let o = ExecOptions {
        obstacles: obstacles(),
        ..ExecOptions::default()
    };
    for e in [
        dmp.rollout(q0, qg, &o).unwrap_err(),
        dmp.rollout_batch(&[q0], &[qg], &o).unwrap_err(),
        dmp.start(q0, qg, &o).unwrap_err(),
    ] {
        assert_eq!(name_of(&e), "obstacles", "{e}");
    }
    let bad = ExecOptions {
        phase_stop: f64::NAN,
        ..ExecOptions::default()
    };
    assert!(dmp.rollout(q0, qg, &bad).is_err());
}
