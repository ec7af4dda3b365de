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

#[test]
fn a_goal_filter_passing_through_the_start_under_global_does_not_get_stuck() {
    let (t, y) = demo();
    let mut dmp = PositionDmp::new(config(Formulation::Global));
    dmp.fit(&t, &y, None, None, None).unwrap();
    let (s, g0) = ([0.0, 0.0, 0.0], [0.3, 0.2, -0.1]);
    let alpha_g = 10.0;
    let mut run = dmp
        .start(
            &s,
            &g0,
            &ExecOptions {
                goal_filter: Some(alpha_g),
                ..ExecOptions::default()
            },
        )
        .unwrap();
    // a commanded goal whose filtered goal lands on the start after 5 steps:
    // g_k − g_c = (g_0 − g_c) d^k with d = e^{−α_g dt/τ}, so g_5 = s
    let d5 = (-alpha_g * DT / run.tau()).exp().powi(5);
    let gc: Vec<f64> = (0..3).map(|i| (s[i] - g0[i] * d5) / (1.0 - d5)).collect();
    run.set_goal(&gc).unwrap();
    let mut goals = Vec::new();
    for k in 0..2000 {
        run.step(DT)
            .unwrap_or_else(|e| panic!("step {k} refused: {e}"));
        goals.push(*run.current_goal());
    }
    // at the 5th step the filtered goal is the start, which has no law: the 4th's stays
    assert_eq!(
        goals[4], goals[3],
        "the law of the last admissible goal is kept"
    );
    assert_ne!(goals[5], goals[4], "and the filter moves on past the start");
    let reached: f64 = (0..3)
        .map(|i| (run.current_goal()[i] - gc[i]).abs())
        .fold(0.0, f64::max);
    assert!(
        reached < 1e-6,
        "the filtered goal reached the commanded one ({reached})"
    );
}

#[test]
fn an_orientation_goal_filter_passing_through_the_start_does_not_get_stuck() {
    let t: Vec<f64> = (0..=300).map(|k| k as f64 * DT).collect();
    let q: Vec<[f64; 4]> = t
        .iter()
        .map(|&s| [(0.4 * s).cos(), 0.0, (0.4 * s).sin(), 0.0])
        .collect();
    let mut dmp = OrientationDmp::new(config(Formulation::Global));
    dmp.fit(&t, &q, None).unwrap();
    let alpha_g = 10.0;
    let q0 = [1.0, 0.0, 0.0, 0.0];
    // the goal a quarter turn about +y, the commanded one a quarter turn about −y: the
    // geodesic filter passes through the start orientation on its way
    let h = std::f64::consts::FRAC_PI_4;
    let mut run = dmp
        .start(
            q0,
            [h.cos(), 0.0, h.sin(), 0.0],
            &ExecOptions {
                goal_filter: Some(alpha_g),
                branch: dmpkit_core::Branch::Short,
                ..ExecOptions::default()
            },
        )
        .unwrap();
    // the filter turns the goal by 1 − d of the remaining angle per step (the short way):
    // half-angles h_k = h_c + (h − h_c) d^k about y reach 0, the start, at step 60
    let dk = (-alpha_g * DT / run.tau()).exp().powi(60);
    let hc = -h * dk / (1.0 - dk);
    let gc = [hc.cos(), 0.0, hc.sin(), 0.0];
    run.set_goal(gc).unwrap();
    let mut goals = Vec::new();
    for k in 0..2000 {
        run.step(DT)
            .unwrap_or_else(|e| panic!("step {k} refused: {e}"));
        goals.push(run.current_goal());
    }
    assert_eq!(
        goals[59], goals[58],
        "the law of the last admissible goal is kept"
    );
    assert_ne!(
        goals[60], goals[59],
        "and the filter moves on past the start"
    );
    let now = run.current_goal().to_array();
    let dot: f64 = now.iter().zip(gc).map(|(a, b)| a * b).sum();
    assert!(
        dot.abs() > 1.0 - 1e-9,
        "the filtered goal reached the commanded one ({now:?})"
    );
}

/// A demonstration of `d` values at 3 samples (what a 2.7 MB model file holds for d = 20 000).
fn wide(d: usize) -> (Vec<f64>, Vec<f64>) {
    let t = vec![0.0, 0.5, 1.0];
    let y = (0..3)
        .flat_map(|k| (0..d).map(move |j| (k as f64) * (1.0 + (j % 7) as f64)))
        .collect();
    (t, y)
}

#[test]
fn a_global_law_beyond_the_memory_limit_is_refused_and_diagonal_laws_run() {
    let (t, y) = wide(20_000);
    let (s, g): (Vec<f64>, Vec<f64>) = ((0..20_000).map(|_| 0.0).collect(), y[40_000..].to_vec());
    let opts = ExecOptions {
        dt: 0.05,
        ..ExecOptions::default()
    };
    let mut global = dmpkit_core::DynDmp::new(config(Formulation::Global));
    global.fit(&t, &y, None, None, None).unwrap();
    // s_g R_g is 20 000 x 20 000 (3.2 GB): refused before it is allocated
    for e in [
        global.rollout(&s, &g, &opts).unwrap_err(),
        global.start(&s, &g, &opts).unwrap_err(),
        global.rollout_batch(&s, &g, &opts).unwrap_err(),
    ] {
        assert!(matches!(e, DmpError::TooLarge { .. }), "{e}");
        assert!(e.to_string().contains("20000-dimensional"), "{e}");
    }
    for f in [Formulation::Original, Formulation::Bio] {
        let mut dmp = dmpkit_core::DynDmp::new(config(f));
        dmp.fit(&t, &y, None, None, None).unwrap();
        let tr = dmp.rollout(&s, &g, &opts).unwrap();
        assert_eq!(tr.pos.len(), 21 * 20_000);
        let mut run = dmp.start(&s, &g, &opts).unwrap();
        run.step(0.05).unwrap();
    }
}
