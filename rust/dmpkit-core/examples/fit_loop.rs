//! Repeated fits of the benchmark problem, 3-D and 7-D: a fixed amount of work whose instruction count
//! (`valgrind --tool=callgrind`) shows where training spends its time, independently of machine
//! load.

use dmpkit_core::{DmpConfig, DynDmp, PositionDmp};

fn main() {
    let t: Vec<f64> = (0..3851).map(|k| k as f64 * 0.002).collect();
    let curve = |d: usize| -> Vec<f64> {
        t.iter()
            .flat_map(|&s| {
                let u = s / 7.7;
                let m = u * u * u * (10.0 - 15.0 * u + 6.0 * u * u);
                (0..d).map(move |j| {
                    0.1 * j as f64 + (0.3 + 0.1 * j as f64) * m + 0.05 * (3.0 * m + j as f64).sin()
                })
            })
            .collect()
    };
    let (y3, y7) = (curve(3), curve(7));
    let cfg = DmpConfig::builder()
        .n_kernels(100)
        .build()
        .expect("valid parameters");
    let mut pos = PositionDmp::new(cfg);
    let mut joints = DynDmp::new(cfg);
    let mut sum = 0.0;
    // `fit_loop 3` or `fit_loop 7` profiles one of the two alone; a second argument sets the
    // number of fits (50)
    let which = std::env::args().nth(1).unwrap_or_default();
    let count: usize = std::env::args()
        .nth(2)
        .and_then(|a| a.parse().ok())
        .unwrap_or(50);
    for _ in 0..count {
        if which != "7" {
            pos.fit(&t, &y3, None, None, None).expect("fit");
            sum += pos.fitted().unwrap().sys.weights[(0, 0)];
        }
        if which != "3" {
            joints.fit(&t, &y7, None, None, None).expect("fit");
            sum += joints.fitted().unwrap().sys.weights[(0, 0)];
        }
    }
    println!("{sum}");
}
