//! 200 position rollouts of the benchmark problem: a fixed amount of work whose instruction
//! count (`perf stat -e instructions`, `valgrind --tool=callgrind`) compares implementations
//! independently of machine load.

use dmpkit_core::{DmpConfig, ExecOptions, PositionDmp};

fn main() {
    let t: Vec<f64> = (0..3851).map(|k| k as f64 * 0.002).collect();
    let y: Vec<f64> = t
        .iter()
        .flat_map(|&s| {
            let u = s / 7.7;
            let m = u * u * u * (10.0 - 15.0 * u + 6.0 * u * u);
            let b = (std::f64::consts::PI * m).sin();
            [
                -0.32 + 0.43 * m,
                0.54 + 0.21 * m - 0.12 * b,
                0.18 + 0.22 * m + 0.15 * b,
            ]
        })
        .collect();
    let cfg = DmpConfig::builder()
        .n_kernels(100)
        .build()
        .expect("valid parameters");
    let mut dmp = PositionDmp::new(cfg);
    dmp.fit(&t, &y, None, None, None).expect("fit");
    let mut sum = 0.0;
    for i in 0..200 {
        let g = [0.4, 0.05 + 1e-3 * i as f64, 0.7];
        let tr = dmp
            .rollout(&[-0.1, 0.0, 0.05], &g, &ExecOptions::default())
            .expect("rollout");
        sum += tr.pos[tr.pos.len() - 1];
    }
    println!("{sum}");
}
