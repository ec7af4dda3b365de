//! The reference problem shared by the criterion benches: one 3-D demonstration of 3851
//! samples (7.7 s at 500 Hz) with a turning orientation, a 7-joint motion on the same time
//! stamps, and the model parameters.

#![allow(dead_code)] // each bench binary uses its own subset

use dmpkit_core::{quat_exp, DmpConfig, Quat};
use nalgebra::Vector3;

pub const SAMPLES: usize = 3851;
pub const DT: f64 = 0.002;

/// Minimum-jerk progress at sample time `s` of a demo of length `tf`.
pub fn progress(s: f64, tf: f64) -> f64 {
    let u = s / tf;
    u * u * u * (10.0 - 15.0 * u + 6.0 * u * u)
}

pub fn demo() -> (Vec<f64>, Vec<f64>, Vec<[f64; 4]>) {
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
pub fn joint_demo(t: &[f64]) -> Vec<f64> {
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

pub fn config() -> DmpConfig {
    DmpConfig::builder().n_kernels(100).build().unwrap()
}

/// The orientation of [`demo`] with a mid-course wobble: the same start and goal, and on the
/// way a turn of up to 0.35 rad about an axis that itself turns (a non-trivial path on SO(3)).
pub fn wobble_demo(t: &[f64], q: &[[f64; 4]]) -> Vec<[f64; 4]> {
    let tf = t[t.len() - 1];
    t.iter()
        .zip(q)
        .map(|(&s, q)| {
            let m = progress(s, tf);
            let amp = 0.35 * (std::f64::consts::PI * m).sin();
            let axis = Vector3::new((6.0 * m).cos(), (6.0 * m).sin(), 0.5).normalize();
            (quat_exp(axis * (0.5 * amp)) * Quat::from_array(*q)).to_array()
        })
        .collect()
}

/// `n` samples over the same 7.7 s of the position demo's shape (for large least-squares fits).
pub fn long_demo(n: usize) -> (Vec<f64>, Vec<f64>) {
    let tf = DT * (SAMPLES - 1) as f64;
    let t: Vec<f64> = (0..n).map(|k| tf * k as f64 / (n - 1) as f64).collect();
    let y = t
        .iter()
        .flat_map(|&s| {
            let m = progress(s, tf);
            let bump = (std::f64::consts::PI * m).sin();
            [
                -0.32 + 0.43 * m,
                0.54 + 0.21 * m - 0.12 * bump,
                0.18 + 0.22 * m + 0.15 * bump,
            ]
        })
        .collect();
    (t, y)
}
