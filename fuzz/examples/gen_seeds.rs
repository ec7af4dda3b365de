//! Writes the seed corpus of the `model_json` target: real model files of every kind,
//! formulation and training method, fitted and unfitted, small enough to mutate quickly.
//!
//! cd fuzz && cargo run --example gen_seeds -- seeds/model_json
//!
//! (a plain stable build: no sanitizer, no RUSTC_BOOTSTRAP needed)

use dmpkit_core::{
    to_json, CartesianDmp, Formulation, Model, OrientationDmp, PositionDmp, TrainMethod,
};
use nalgebra::Vector3;

fn main() {
    let dir = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "seeds/model_json".into());
    std::fs::create_dir_all(&dir).expect("create the seed directory");
    let t: Vec<f64> = (0..21).map(|k| k as f64 * 0.05).collect();
    let y: Vec<Vector3<f64>> = t
        .iter()
        .map(|&s| Vector3::new(s, (3.0 * s).sin() * 0.2 + 0.3 * s, 0.5 * s * s + 0.1 * s))
        .collect();
    let q: Vec<[f64; 4]> = t
        .iter()
        .map(|&s| dmpkit_core::quat_exp(Vector3::new(0.4 * s, -0.3 * s, 0.2 * s)).to_array())
        .collect();
    let mut count = 0;
    let mut write = |name: String, m: Model| {
        let text = to_json(&m).expect("serialise");
        std::fs::write(format!("{dir}/{name}.json"), text).expect("write a seed");
        count += 1;
    };
    for (fi, f) in [Formulation::Original, Formulation::Bio, Formulation::Global]
        .into_iter()
        .enumerate()
    {
        for (ti, tr) in [TrainMethod::Lwr, TrainMethod::Ls].into_iter().enumerate() {
            let n = if ti == 0 { 3 } else { 5 };
            let cfg =
                dmpkit_fuzz::config(n, 25.0, 6.25, 3.0, f, tr, 1e-3 * ti as f64, 1.0).unwrap();
            let fname = f.name();
            let tname = tr.name();
            let mut p = PositionDmp::new(cfg);
            if fi == 0 && ti == 0 {
                write("position_unfitted".into(), Model::Position(p.clone()));
                write(
                    "orientation_unfitted".into(),
                    Model::Orientation(OrientationDmp::new(cfg)),
                );
                write(
                    "cartesian_unfitted".into(),
                    Model::Cartesian(CartesianDmp::new(cfg)),
                );
            }
            p.fit(&t, &dmpkit_fuzz::flat(&y), None, None, None).unwrap();
            write(format!("position_{fname}_{tname}"), Model::Position(p));
            let mut o = OrientationDmp::new(cfg);
            o.fit(&t, &q, None).unwrap();
            write(
                format!("orientation_{fname}_{tname}"),
                Model::Orientation(o),
            );
            let mut c = CartesianDmp::new(cfg);
            c.fit(&t, &dmpkit_fuzz::flat(&y), &q, None, None, Some(1.5))
                .unwrap();
            write(format!("cartesian_{fname}_{tname}"), Model::Cartesian(c));
        }
    }
    println!("wrote {count} seeds to {dir}");
}
