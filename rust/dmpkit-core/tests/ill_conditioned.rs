//! Least squares without ridge on a system whose `cond(Φ)` exceeds `ILL_CONDITIONED_COND`
//! (math.md §6) warns, naming `ridge=`; the warned fits are indeed bad (huge weights, a
//! reproduction far from the demonstration), and well-conditioned fits or fits with a ridge do
//! not warn.

use dmpkit_core::{DmpConfig, DynDmp, ExecOptions, PositionDmp, TrainMethod};

const N_KERNELS: usize = 20;
/// Rollout step.
const DT: f64 = 0.002;
/// A warned fit is bad when its reproduction, from the demonstration's start to its goal, is
/// farther from some sample than the whole demonstration spans (0.65 m): it has left it.
const LEFT_THE_DEMO: f64 = 0.65;
/// A fit of the evenly sampled demonstration reproduces it to a few millimetres (the rollout's
/// discretisation and the kernels' resolution).
const REPRODUCES_THE_DEMO: f64 = 0.01;

/// The suites' demonstration (tests/helpers.py) over 1.2 s at the time stamps `t`: a
/// minimum-jerk motion plus a sine bump, row-major `(T, 3)`.
fn demo(t: &[f64]) -> Vec<f64> {
    let (y0, g) = ([0.1, -0.2, 0.3], [0.6, 0.4, -0.1]);
    t.iter()
        .flat_map(|&s| {
            let u = s / 1.2;
            let mj = u * u * u * (10.0 - 15.0 * u + 6.0 * u * u);
            let bump = (std::f64::consts::PI * u).sin();
            (0..3).map(move |j| y0[j] + mj * (g[j] - y0[j]) + 0.05 * bump * [0.0, 1.0, 1.0][j])
        })
        .collect()
}

/// 301 evenly spaced time stamps over 1.2 s.
fn even() -> Vec<f64> {
    (0..301).map(|k| k as f64 * 1.2 / 300.0).collect()
}

/// The even stamps without the 45 from 0.5 s to 0.676 s: a logger that dropped a seventh of
/// the motion. 256 samples.
fn with_gap() -> Vec<f64> {
    let t = even();
    [&t[..125], &t[170..]].concat()
}

/// 62 samples bunched at both ends (40 in the first 0.3 s, 20 in the last 0.2 s): the kernels
/// between have no sample.
fn bunched() -> Vec<f64> {
    let mut t = vec![0.0];
    t.extend((1..=40).map(|k| 0.3 * k as f64 / 41.0));
    t.extend((0..20).map(|k| 1.0 + 0.2 * k as f64 / 20.0));
    t.push(1.2);
    t
}

fn ls(n_kernels: usize, ridge: f64) -> DmpConfig {
    DmpConfig::builder()
        .n_kernels(n_kernels)
        .train(TrainMethod::Ls)
        .ridge(ridge)
        .build()
        .unwrap()
}

/// The largest distance of the reproduction from start to goal to a sample of the demo.
fn reproduction_error(dmp: &PositionDmp, t: &[f64], y: &[f64]) -> f64 {
    let n = t.len();
    let opts = ExecOptions {
        dt: DT,
        ..ExecOptions::default()
    };
    let r = dmp.rollout(&y[..3], &y[3 * (n - 1)..], &opts).unwrap();
    t.iter()
        .enumerate()
        .map(|(j, &s)| {
            let k = ((s / DT).round() as usize).min(r.t.len() - 1);
            (0..3)
                .map(|c| (r.pos[3 * k + c] - y[3 * j + c]).powi(2))
                .sum::<f64>()
                .sqrt()
        })
        .fold(0.0, f64::max)
}

fn largest_weight(dmp: &PositionDmp) -> f64 {
    let w = &dmp.fitted().unwrap().sys.weights;
    w.iter().fold(0.0f64, |a, v| a.max(v.abs()))
}

#[test]
fn a_gap_in_the_samples_warns_and_the_fit_is_bad() {
    let t = with_gap();
    let y = demo(&t);
    let mut dmp = PositionDmp::new(ls(50, 0.0));
    let warnings = dmp.fit(&t, &y, None, None, None).unwrap();
    let (err, w) = (reproduction_error(&dmp, &t, &y), largest_weight(&dmp));
    println!("gap: {warnings:?}\n  |w| ≤ {w:e}, reproduction error {err:e} m");
    assert_eq!(warnings.len(), 1, "{warnings:?}");
    let msg = &warnings[0];
    assert!(msg
        .contains("on 256 position samples with 50 kernels is ill-conditioned (condition number "));
    assert!(msg.contains("ridge=1e-6"), "{msg}");
    assert!(err > LEFT_THE_DEMO, "the warning is justified: {err} m");
    // with a ridge: no warning
    let mut dmp = PositionDmp::new(ls(50, 1e-6));
    assert_eq!(
        dmp.fit(&t, &y, None, None, None).unwrap(),
        Vec::<String>::new()
    );
    println!(
        "  ridge 1e-6: reproduction error {:e} m",
        reproduction_error(&dmp, &t, &y)
    );
}

#[test]
fn bunched_samples_warn_of_a_singular_system() {
    let t = bunched();
    let y = demo(&t);
    let mut dmp = PositionDmp::new(ls(N_KERNELS, 0.0));
    let warnings = dmp.fit(&t, &y, None, None, None).unwrap();
    let (err, w) = (reproduction_error(&dmp, &t, &y), largest_weight(&dmp));
    println!("bunched: {warnings:?}\n  |w| ≤ {w:e}, reproduction error {err:e} m");
    assert_eq!(warnings.len(), 1, "{warnings:?}");
    assert!(
        warnings[0].contains("is ill-conditioned (singular to round-off): "),
        "{warnings:?}"
    );
    assert!(warnings[0].contains("ridge="));
    assert!(err > LEFT_THE_DEMO, "the warning is justified: {err} m");
    // any dimension: the same check, its samples named as such
    let mut dmp = DynDmp::new(ls(N_KERNELS, 0.0));
    let warnings = dmp.fit(&t, &y, None, None, None).unwrap();
    assert!(
        warnings[0].starts_with("least squares (train='ls') on 62 demonstrated samples"),
        "{warnings:?}"
    );
    let mut dmp = PositionDmp::new(ls(N_KERNELS, 1e-6));
    assert!(dmp.fit(&t, &y, None, None, None).unwrap().is_empty());
}

#[test]
fn evenly_sampled_fits_do_not_warn() {
    let t = even();
    let y = demo(&t);
    // the suites' model, the default kernel count, nearly as many kernels as samples
    for n in [N_KERNELS, 100, 250] {
        let mut dmp = PositionDmp::new(ls(n, 0.0));
        let warnings = dmp.fit(&t, &y, None, None, None).unwrap();
        assert!(warnings.is_empty(), "N = {n}: {warnings:?}");
        let err = reproduction_error(&dmp, &t, &y);
        assert!(err < REPRODUCES_THE_DEMO, "N = {n}: {err} m");
    }
    // more kernels than samples: rank deficient, but lstsq's minimum-norm weights are well
    // determined (cond(Φ) over its 41 singular values is moderate) and reproduce the demo
    let t: Vec<f64> = (0..41).map(|k| k as f64 * 1.2 / 40.0).collect();
    let y = demo(&t);
    let mut dmp = PositionDmp::new(ls(60, 0.0));
    assert!(dmp.fit(&t, &y, None, None, None).unwrap().is_empty());
    let err = reproduction_error(&dmp, &t, &y);
    assert!(err < REPRODUCES_THE_DEMO, "{err} m");
}
