//! The longest stretch between two interruption polls of a long Cartesian fit (2 000 000
//! samples, 3000 kernels): Ctrl-C from Python waits at most that long.

use std::time::Instant;

use dmpkit_core::{interrupt, CartesianDmp, DmpConfig};

fn main() {
    let n = 2_000_000;
    let t: Vec<f64> = (0..n).map(|k| k as f64 * 1e-4).collect();
    let (mut y, mut q) = (Vec::with_capacity(3 * n), Vec::with_capacity(n));
    for &s in &t {
        let u = s / t[n - 1];
        let m = u * u * u * (10.0 - 15.0 * u + 6.0 * u * u);
        y.extend([m, 0.5 * m, 0.2 * (std::f64::consts::PI * m).sin()]);
        q.push([(0.3 * m).cos(), 0.0, (0.3 * m).sin(), 0.0]);
    }
    let cfg = DmpConfig::builder()
        .n_kernels(3000)
        .kernel_width(20.0)
        .build()
        .expect("valid parameters");
    let mut dmp = CartesianDmp::new(cfg);
    let start = Instant::now();
    let stamps = std::sync::Arc::new(std::sync::Mutex::new(vec![0.0f64]));
    let s2 = std::sync::Arc::clone(&stamps);
    interrupt::with_poll(
        Box::new(move || {
            s2.lock().unwrap().push(start.elapsed().as_secs_f64());
            false
        }),
        || dmp.fit(&t, &y, &q, None, None, None).expect("fit"),
    );
    let total = start.elapsed().as_secs_f64();
    let mut s = stamps.lock().unwrap().clone();
    s.push(total);
    let (gap, at) = s
        .windows(2)
        .map(|w| (w[1] - w[0], w[0]))
        .fold((0.0, 0.0), |a, b| if b.0 > a.0 { b } else { a });
    println!(
        "{:?}",
        s.iter()
            .map(|v| (v * 1000.0).round() as i64)
            .collect::<Vec<_>>()
    );
    println!(
        "{} polls in {total:.3} s; longest gap {gap:.3} s from {at:.3} s",
        s.len() - 2
    );
}
