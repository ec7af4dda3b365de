//! The core against golden data produced by the NumPy reference (`scripts/make_golden.py`):
//! the same weights from the same demonstration, and the same rollout of the reference's model,
//! for every formulation, position (Euler) and orientation (RK4). No Python involved.

use dmpkit_core::{
    from_json, DmpConfig, ExecOptions, Formulation, Integrator, Model, OrientationDmp, PositionDmp,
    RotationSpec,
};
use nalgebra::Vector3;
use serde_json::Value;

/// Two independent implementations of the same formulas: round-off apart (observed ~1e-13).
const GOLDEN_RTOL: f64 = 1e-9;

fn golden() -> Vec<Value> {
    let text = include_str!("golden/golden.json");
    let doc: Value = serde_json::from_str(text).expect("golden.json is JSON");
    doc["cases"].as_array().expect("cases").clone()
}

fn floats(v: &Value) -> Vec<f64> {
    match v {
        Value::Array(a) => a.iter().flat_map(floats).collect(),
        Value::Number(n) => vec![n.as_f64().expect("a float")],
        other => panic!("not numeric: {other}"),
    }
}

fn rows<const N: usize>(v: &Value) -> Vec<[f64; N]> {
    floats(v)
        .chunks(N)
        .map(|c| <[f64; N]>::try_from(c).expect("row"))
        .collect()
}

fn assert_close(a: &[f64], b: &[f64], what: &str) {
    assert_eq!(a.len(), b.len(), "{what}: lengths");
    let scale = b.iter().fold(1.0f64, |m, x| m.max(x.abs()));
    let dev = a
        .iter()
        .zip(b)
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
    assert!(
        dev <= GOLDEN_RTOL * scale,
        "{what}: deviation {dev:e} (scale {scale:e})"
    );
}

fn config(case: &Value) -> DmpConfig {
    let p = &case["model"]["params"];
    DmpConfig::builder()
        .n_kernels(p["n_kernels"].as_u64().unwrap() as usize)
        .gains(
            p["alpha_z"].as_f64().unwrap(),
            p["beta_z"].as_f64().unwrap(),
        )
        .alpha_x(p["alpha_x"].as_f64().unwrap())
        .formulation(Formulation::parse(case["formulation"].as_str().unwrap()).unwrap())
        .build()
        .unwrap()
}

#[test]
fn core_matches_the_numpy_reference_golden_data() {
    let cases = golden();
    assert_eq!(cases.len(), 6);
    for case in &cases {
        let name = format!("{} {}", case["kind"], case["formulation"]);
        let t = floats(&case["t"]);
        let opts = ExecOptions {
            dt: case["dt"].as_f64().unwrap(),
            integrator: Integrator::parse(case["integrator"].as_str().unwrap()).unwrap(),
            rotation: RotationSpec::Workbench {
                normal: Vector3::from_vec(floats(&case["workbench_normal"])),
            },
            ..ExecOptions::default()
        };
        let model_text = case["model"].to_string();
        let expect = &case["expect"];
        match from_json(&model_text).expect("the reference's model file loads") {
            Model::Position(reference_model) => {
                let y = floats(&case["samples"]);
                let mut own = PositionDmp::new(config(case));
                own.fit(&t, &y, None, None, None).unwrap();
                let ref_w = floats(&case["model"]["position"]["weights"]);
                // one column per kernel: the row-major (N, 3) of the file
                let own_w = own.fitted().unwrap().sys.weights.as_slice().to_vec();
                assert_close(&own_w, &ref_w, &format!("{name}: fitted weights"));
                let (s, g) = (floats(&case["start"]), floats(&case["goal"]));
                let tr = reference_model.rollout(&s, &g, &opts).unwrap();
                assert_close(&tr.pos, &floats(&expect["pos"]), &format!("{name}: pos"));
                assert_close(&tr.vel, &floats(&expect["vel"]), &format!("{name}: vel"));
                assert_close(&tr.acc, &floats(&expect["acc"]), &format!("{name}: acc"));
            }
            Model::Orientation(reference_model) => {
                let q = rows::<4>(&case["samples"]);
                let mut own = OrientationDmp::new(config(case));
                own.fit(&t, &q, None).unwrap();
                let ref_w = floats(&case["model"]["orientation"]["weights"]);
                let own_w = own.fitted().unwrap().sys.weights.as_slice().to_vec();
                assert_close(&own_w, &ref_w, &format!("{name}: fitted weights"));
                let s = <[f64; 4]>::try_from(floats(&case["start"]).as_slice()).unwrap();
                let g = <[f64; 4]>::try_from(floats(&case["goal"]).as_slice()).unwrap();
                let tr = reference_model.rollout(s, g, &opts).unwrap();
                assert_close(&tr.quat, &floats(&expect["quat"]), &format!("{name}: quat"));
                assert_close(
                    &tr.omega,
                    &floats(&expect["omega"]),
                    &format!("{name}: omega"),
                );
                let wd = floats(&expect["omega_dot"]);
                assert_close(&tr.omega_dot, &wd, &format!("{name}: omega_dot"));
            }
            Model::Cartesian(_) | Model::Dmp(_) => {
                panic!("{name}: only position and orientation cases in the golden file")
            }
        }
    }
}
