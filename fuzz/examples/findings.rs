//! Minimal reproducers of what the fuzz targets found, written against the public API so they
//! stay valid when the targets' input encoding changes. Each case runs on its own thread with a
//! time limit and is reported as `Ok`, `Err`, `PANIC`, `HANG` or `DIFFERS`; the exit status is 1
//! when any case panics, hangs or differs (all of them did at 84e5662; 47a6ba3 fixed them).
//!
//! cd fuzz && cargo run --release --example findings
//!
//! (a plain stable build: no sanitizer, no RUSTC_BOOTSTRAP needed)

use std::sync::mpsc;
use std::time::{Duration, Instant};

use dmpkit_core::{
    from_json, to_json, Formulation, Model, OrientationDmp, PositionDmp, TrainMethod,
};
use nalgebra::Vector3;

const LIMIT: Duration = Duration::from_secs(20);

static FAILED: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

fn run<F: FnOnce() -> String + Send + 'static>(name: &str, f: F) {
    let (tx, rx) = mpsc::channel();
    let t0 = Instant::now();
    std::thread::spawn(move || {
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(f));
        let _ = tx.send(r);
    });
    let verdict = match rx.recv_timeout(LIMIT) {
        Ok(Ok(s)) => s,
        Ok(Err(p)) => {
            let msg = p
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| p.downcast_ref::<String>().cloned())
                .unwrap_or_default();
            format!("PANIC: {msg}")
        }
        Err(_) => format!("HANG: no answer after {} s", LIMIT.as_secs()),
    };
    if ["PANIC", "HANG", "DIFFERS"]
        .iter()
        .any(|w| verdict.starts_with(w))
    {
        FAILED.store(true, std::sync::atomic::Ordering::SeqCst);
    }
    println!("{name} ({:.2} s): {verdict}", t0.elapsed().as_secs_f64());
}

#[allow(clippy::too_many_arguments)]
fn fit_position(
    n_kernels: usize,
    alpha_z: f64,
    beta_z: f64,
    alpha_x: f64,
    formulation: Formulation,
    kernel_width: f64,
    t: Vec<f64>,
    y: Vec<Vector3<f64>>,
    y_dot: Option<Vec<Vector3<f64>>>,
    tau_demo: Option<f64>,
) -> String {
    let cfg = dmpkit_fuzz::config(
        n_kernels,
        alpha_z,
        beta_z,
        alpha_x,
        formulation,
        TrainMethod::Ls,
        0.0,
        kernel_width,
    )
    .expect("valid parameters");
    let mut d = PositionDmp::new(cfg);
    let z = y_dot.clone();
    let (yf, ydf, zf) = (
        dmpkit_fuzz::flat(&y),
        y_dot.as_deref().map(dmpkit_fuzz::flat),
        z.as_deref().map(dmpkit_fuzz::flat),
    );
    match d.fit(&t, &yf, ydf.as_deref(), zf.as_deref(), tau_demo) {
        Ok(w) => format!("Ok (warnings: {w:?})"),
        Err(e) => format!("Err: {e}"),
    }
}

fn main() {
    // 1. train="ls" with a kernel_width so small that the widths overflow to inf: the
    //    least-squares matrix holds NaN (inf·0) and nalgebra's SVD::new panics sorting NaN
    //    singular values.
    run("1 ls, kernel_width=1e-320, 2 kernels", || {
        let t = vec![0.0, 0.01, 0.02];
        let y = vec![Vector3::zeros(); 3];
        fit_position(
            2,
            25.0,
            6.25,
            4.61,
            Formulation::Bio,
            1e-320,
            t,
            y,
            None,
            None,
        )
    });

    // 2. Same cause through a large alpha_x (c_{N-1} - c_N underflows): the SVD never ends.
    run("2 ls, alpha_x=710, 3 kernels", || {
        let t = vec![0.0, 0.5, 1.0];
        let y = (0..3).map(|k| Vector3::repeat(k as f64 * 0.5)).collect();
        fit_position(
            3,
            25.0,
            6.25,
            710.0,
            Formulation::Global,
            1.0,
            t,
            y,
            None,
            None,
        )
    });
    run("2b ls, alpha_x=400, 50 kernels", || {
        let t = vec![0.0, 0.5, 1.0];
        let y = (0..3).map(|k| Vector3::repeat(k as f64 * 0.5)).collect();
        fit_position(
            50,
            25.0,
            6.25,
            400.0,
            Formulation::Global,
            1.0,
            t,
            y,
            None,
            None,
        )
    });
    run("2c ls, kernel_width=1e-160, 3 kernels", || {
        let t = vec![0.0, 0.5, 1.0];
        let y = (0..3).map(|k| Vector3::repeat(k as f64 * 0.5)).collect();
        fit_position(
            3,
            25.0,
            6.25,
            4.61,
            Formulation::Global,
            1e-160,
            t,
            y,
            None,
            None,
        )
    });

    // 3. A finite but extremely ill-conditioned least-squares matrix on which nalgebra's SVD
    //    (no iteration limit in `svd()`) never converges: a 3.8 µs demo with tau_demo = 0.01 s,
    //    35 narrow kernels (all finite: widths ~1.2e16).
    run("3 ls, finite ill-conditioned matrix", || {
        let t = vec![
            -8.7,
            -8.699999745,
            -8.699999559,
            -8.699999501,
            -8.699999315000001,
            -8.699999280000002,
            -8.699999272000001,
            -8.699999264,
            -8.699999256,
            -8.699999007,
            -8.699998760000001,
            -8.699998513000002,
            -8.699998266000003,
            -8.699998258000003,
            -8.699998250000002,
            -8.699998240000001,
            -8.699998232,
            -8.699998224,
            -8.699998216,
            -8.699998207999998,
            -8.699998199999998,
            -8.699998191999997,
            -8.699998155999998,
            -8.699998147999997,
            -8.699997892999997,
            -8.699997637999997,
            -8.699997382999998,
            -8.699997127999998,
            -8.699996872999998,
            -8.699996617999998,
            -8.699996362999999,
            -8.699996329,
            -8.699996309,
            -8.699996289,
            -8.699996269,
            -8.699996249,
            -8.699996229,
            -8.699996209,
        ];
        let n = t.len();
        let mut y = vec![Vector3::zeros(); n];
        y[0] = Vector3::new(-0.01, -0.01, 7.67);
        y[1] = Vector3::new(149.06, 0.0, 0.0);
        let zeros = vec![Vector3::zeros(); n];
        fit_position(
            35,
            97.11906525472254,
            24.279766313680636,
            0.01,
            Formulation::Bio,
            0.08124636163623622,
            t,
            y,
            Some(zeros),
            Some(0.01),
        )
    });

    // 4. Save -> load -> save is not a fixpoint for orientation models: from_json re-normalises
    //    the stored start/goal quaternions, and q/|q| flips between two neighbouring values.
    run("4 orientation model save/load/save", || {
        let t: Vec<f64> = (0..21).map(|k| k as f64 * 0.05).collect();
        let q: Vec<[f64; 4]> = t
            .iter()
            .map(|&s| dmpkit_core::quat_exp(Vector3::new(0.4 * s, -0.3 * s, 0.2 * s)).to_array())
            .collect();
        let cfg = dmpkit_fuzz::config(
            3,
            25.0,
            6.25,
            3.0,
            Formulation::Global,
            TrainMethod::Lwr,
            0.0,
            1.0,
        )
        .unwrap();
        let mut d = OrientationDmp::new(cfg);
        d.fit(&t, &q, None).unwrap();
        let j1 = to_json(&Model::Orientation(d.clone())).unwrap();
        let m2 = from_json(&j1).unwrap();
        let j2 = to_json(&m2).unwrap();
        let Model::Orientation(d2) = m2 else {
            unreachable!()
        };
        let (g1, g2) = (d.fitted().unwrap().goal, d2.fitted().unwrap().goal);
        if j1 == j2 {
            "Ok: identical".into()
        } else {
            format!(
                "DIFFERS: fitted goal {:?}, reloaded goal {:?}",
                g1.to_array(),
                g2.to_array()
            )
        }
    });
    // 5. A finite quaternion whose norm overflows (a component above ~1.3e154) passes
    //    Quat::checked_unit (norm = inf >= 1e-6) and is "normalised" to [0, 0, 0, 0]: from_json
    //    accepts such a model, to_json writes the zero quaternion, and that file does not load.
    run(
        "5 model with orientation.goal[0] = -1.8e308: save/load",
        || {
            let t: Vec<f64> = (0..21).map(|k| k as f64 * 0.05).collect();
            let q: Vec<[f64; 4]> = t
                .iter()
                .map(|&s| {
                    dmpkit_core::quat_exp(Vector3::new(0.4 * s, -0.3 * s, 0.2 * s)).to_array()
                })
                .collect();
            let cfg = dmpkit_fuzz::config(
                3,
                25.0,
                6.25,
                3.0,
                Formulation::Bio,
                TrainMethod::Lwr,
                0.0,
                1.0,
            )
            .unwrap();
            let mut d = OrientationDmp::new(cfg);
            d.fit(&t, &q, None).unwrap();
            let text = to_json(&Model::Orientation(d)).unwrap();
            // replace the goal's scalar part by -f64::MAX
            let mut doc: dmpkit_core::ModelDoc = serde_json::from_str(&text).unwrap();
            doc.orientation.as_mut().unwrap().goal[0] = -f64::MAX;
            let text = serde_json::to_string(&doc).unwrap();
            let Ok(m) = from_json(&text) else {
                return "Err on load (refused)".into();
            };
            let saved = to_json(&m).unwrap();
            match from_json(&saved) {
                Ok(_) => "Ok: reloads".into(),
                Err(e) => format!("DIFFERS: accepted on load, but its own save does not load: {e}"),
            }
        },
    );
    run("5b rollout from q0 = [1e200, 0, 0, 0]", || {
        let t: Vec<f64> = (0..21).map(|k| k as f64 * 0.05).collect();
        let q: Vec<[f64; 4]> = t
            .iter()
            .map(|&s| dmpkit_core::quat_exp(Vector3::new(0.4 * s, -0.3 * s, 0.2 * s)).to_array())
            .collect();
        let cfg = dmpkit_fuzz::config(
            10,
            25.0,
            6.25,
            3.0,
            Formulation::Bio,
            TrainMethod::Lwr,
            0.0,
            1.0,
        )
        .unwrap();
        let mut d = OrientationDmp::new(cfg);
        d.fit(&t, &q, None).unwrap();
        let o = dmpkit_core::ExecOptions {
            dt: 0.01,
            ..Default::default()
        };
        match d.rollout([1e200, 0.0, 0.0, 0.0], q[20], &o) {
            Err(e) => format!("Err: {e}"),
            Ok(tr) => {
                // math.md §7: Q(0) = Q0 exactly, in the caller's sign: here the identity
                let q0 = &tr.quat[..4];
                let miss = (q0[0] - 1.0).abs() + q0[1].abs() + q0[2].abs() + q0[3].abs();
                if miss < 1e-9 {
                    format!("Ok: Q(0) = {q0:?}")
                } else {
                    format!("DIFFERS: Q(0) = {q0:?}, expected the start [1, 0, 0, 0]")
                }
            }
        }
    });
    run("5c fit on q_k = [1e200, 0, 0, 0] · exp(...)", || {
        let t: Vec<f64> = (0..21).map(|k| k as f64 * 0.05).collect();
        let q: Vec<[f64; 4]> = t
            .iter()
            .map(|&s| {
                dmpkit_core::quat_exp(Vector3::new(0.4 * s, -0.3 * s, 0.2 * s))
                    .to_array()
                    .map(|c| c * 1e200)
            })
            .collect();
        let cfg = dmpkit_fuzz::config(
            10,
            25.0,
            6.25,
            3.0,
            Formulation::Bio,
            TrainMethod::Lwr,
            0.0,
            1.0,
        )
        .unwrap();
        let mut d = OrientationDmp::new(cfg);
        match d.fit(&t, &q, None) {
            Err(e) => format!("Err: {e}"),
            Ok(_) => {
                let f = d.fitted().unwrap();
                let n = f.goal.norm();
                if (n - 1.0).abs() < 1e-9 {
                    format!("Ok: goal {:?}", f.goal.to_array())
                } else {
                    format!(
                        "DIFFERS: fitted goal {:?} (norm {n}), initial error {:?}",
                        f.goal.to_array(),
                        f.initial_error.as_slice()
                    )
                }
            }
        }
    });

    // 6. branch = "long" with the goal equal to the start: e_Q,0 = 2 log(-1) = 0 and the whole
    //    output is -Q0, although math.md §7 says Q(0) = Q0 in the caller's sign.
    run("6 branch=long, q_goal = q_start", || {
        let t = vec![0.0, 0.01, 0.02];
        let q = vec![
            [-1.0, 0.0, 0.0, 0.0],
            [-1.0, 0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0, 0.0],
        ];
        let cfg = dmpkit_fuzz::config(
            5,
            25.0,
            6.25,
            3.0,
            Formulation::Bio,
            TrainMethod::Lwr,
            0.0,
            1.0,
        )
        .unwrap();
        let mut d = OrientationDmp::new(cfg);
        d.fit(&t, &q, None).unwrap();
        let o = dmpkit_core::ExecOptions {
            dt: 0.001,
            branch: dmpkit_core::Branch::Long,
            ..Default::default()
        };
        let id = [1.0, 0.0, 0.0, 0.0];
        match d.rollout(id, id, &o) {
            Err(e) => format!("Err: {e}"),
            Ok(tr) if tr.quat[..4] == id => "Ok: Q(0) = Q0".into(),
            Ok(tr) => format!("DIFFERS: Q(0) = {:?} for Q0 = {id:?}", &tr.quat[..4]),
        }
    });

    // 7. NaN from a rollout with ordinary magnitudes: one step that moves the phase across many
    //    narrow kernels. Basis::nearest descends from the previous step's kernel and stops on a
    //    plateau (for x ≪ c_i every exponent h_i(x − c_i)² rounds to the same value), so the
    //    shift m is not the minimum, exp(m − e) overflows for the true nearest kernel and
    //    F = (w·inf)/inf = NaN. Needs alpha_x·dt/τ ≳ 37 in one step (allowed by the stability
    //    check when alpha_z is small).
    run("7 one-step rollout, alpha_x=100, kernel_width=0.01", || {
        let t: Vec<f64> = (0..101).map(|k| k as f64 * 0.01).collect();
        let y: Vec<Vector3<f64>> = t
            .iter()
            .map(|&s| Vector3::new(s, 0.5 * s * s, (3.0 * s).sin()))
            .collect();
        let cfg = dmpkit_fuzz::config(
            10,
            1.0,
            0.25,
            100.0,
            Formulation::Bio,
            TrainMethod::Lwr,
            0.0,
            0.01,
        )
        .unwrap();
        let mut d = PositionDmp::new(cfg);
        d.fit(&t, &dmpkit_fuzz::flat(&y), None, None, None).unwrap();
        let o = dmpkit_core::ExecOptions {
            dt: 1.0,
            integrator: dmpkit_core::Integrator::Rk4,
            ..Default::default()
        };
        match d.rollout(&[0.0; 3], &[1.0, 0.5, 0.1], &o) {
            Err(e) => format!("Err: {e}"),
            Ok(tr) if tr.acc.iter().all(|v| v.is_finite()) => "Ok: finite".into(),
            Ok(tr) => format!("DIFFERS: non-finite output, acc = {:?}", tr.acc),
        }
    });

    // 8. A fit that succeeds (lwr) with kernel widths that overflowed to inf (large
    //    alpha_x·T_d/τ_d = 624: (c_{i+1} − c_i)² underflows): the model holds non-finite numbers
    //    and its own save does not load (to_json writes inf as null).
    run(
        "8 lwr fit, alpha_x=93.2, tau_demo=0.01, 49 kernels: save/load",
        || {
            let t = vec![0.0, 0.066, 0.067];
            let y = vec![
                Vector3::zeros(),
                Vector3::zeros(),
                Vector3::new(0.0, -0.1, 0.07),
            ];
            let cfg = dmpkit_fuzz::config(
                49,
                25.0,
                6.25,
                93.20107467723389,
                Formulation::Global,
                TrainMethod::Lwr,
                0.0,
                1.0,
            )
            .unwrap();
            let mut d = PositionDmp::new(cfg);
            if let Err(e) = d.fit(&t, &dmpkit_fuzz::flat(&y), None, None, Some(0.01)) {
                return format!("Err: {e}");
            }
            let f = d.fitted().unwrap();
            let bad = f.sys.basis.widths.iter().filter(|h| !h.is_finite()).count();
            let reload = from_json(&to_json(&Model::Position(d.clone())).unwrap());
            match (bad, reload) {
                (0, Ok(_)) => "Ok: finite widths, reloads".into(),
                (b, r) => format!(
                    "DIFFERS: fit Ok with {b} non-finite kernel widths; reload: {:?}",
                    r.map(|_| ()).map_err(|e| e.to_string())
                ),
            }
        },
    );

    // exit explicitly: a hung case's thread would otherwise keep the process alive
    std::process::exit(i32::from(FAILED.load(std::sync::atomic::Ordering::SeqCst)));
}
