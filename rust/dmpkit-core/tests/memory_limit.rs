//! The memory limit counts a batch's per-item state, not only its output. In a binary of its
//! own: the limit is process-wide, and lowering it would fail other tests running alongside.

use dmpkit_core::{DmpConfig, DmpError, ExecOptions, Formulation, PositionDmp};

fn demo() -> (Vec<f64>, Vec<f64>) {
    let t: Vec<f64> = (0..=500).map(|k| k as f64 * 0.002).collect();
    let y = t
        .iter()
        .flat_map(|&s| {
            let u = s * s * s * (10.0 - 15.0 * s + 6.0 * s * s);
            [0.3 * u, 0.2 * u + 0.05 * (3.0 * u).sin(), -0.1 * u]
        })
        .collect();
    (t, y)
}

fn config(f: Formulation) -> DmpConfig {
    DmpConfig::builder()
        .n_kernels(20)
        .gains(40.0, 10.0)
        .formulation(f)
        .build()
        .unwrap()
}

#[test]
fn a_batch_counts_each_items_state() {
    let (t, y) = demo();
    let mut dmp = PositionDmp::new(config(Formulation::Global));
    dmp.fit(&t, &y, None, None, None).unwrap();
    let b = 1000;
    let (s, g) = (vec![0.0; 3 * b], [0.3, 0.2, -0.1].repeat(b));
    let opts = ExecOptions {
        dt: 0.05,
        duration: Some(0.05),
        ..ExecOptions::default()
    };
    // 2 samples of output per item (a few dozen bytes) but ~800 bytes of state per item
    let limit = dmpkit_core::memory::set_memory_limit(200_000).unwrap();
    let e = dmp.rollout_batch(&s, &g, &opts);
    dmpkit_core::memory::set_memory_limit(limit).unwrap();
    assert!(matches!(e, Err(DmpError::TooLarge { .. })), "{e:?}");
    assert!(dmp.rollout_batch(&s, &g, &opts).is_ok());
}
