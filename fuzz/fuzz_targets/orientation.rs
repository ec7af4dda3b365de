//! Orientation and Cartesian DMPs: fit an arbitrary quaternion demonstration (sign flips,
//! zero-norm, non-normalised, random), then roll out, batch-roll-out, step a runner and change
//! its goal with arbitrary options and branches.
//!
//! Checks: no panic; outputs finite (see `dmpkit_fuzz` for when); a runner stepped with the
//! rollout's `dt` reproduces the rollout bit for bit; item 0 of a batch equals the single
//! rollout; a Cartesian rollout equals its two parts rolled out separately; output quaternions
//! are unit; a failed `set_goal` changes nothing; models survive `to_json`/`from_json`.
#![no_main]

use arbitrary::Unstructured;
use dmpkit_core::{
    from_json, to_json, CartesianDmp, DmpConfig, ExecOptions, Formulation, Model, OrientationDmp,
    OrientationFit,
};
use dmpkit_fuzz::{
    expect_finite, flat, pick_dt, rotation, rotation_cond, stat, strict, tr, unit, Cond, ConfigIn,
    Gen, OptsIn,
};
use libfuzzer_sys::fuzz_target;
use nalgebra::Vector3;

fuzz_target!(|data: &[u8]| {
    stat("input");
    let mut u = Unstructured::new(data);
    run(&mut Gen::new(&mut u));
});

fn same(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}

fn quat_norm(q: &[f64; 4]) -> f64 {
    q.iter().map(|c| c * c).sum::<f64>().sqrt()
}

/// A quaternion demonstration: arbitrary samples, or a noisy rotation path with random sign
/// flips and occasional non-unit / zero samples.
fn quat_demo(g: &mut Gen, n: usize) -> Vec<[f64; 4]> {
    match g.int(0, 3) {
        3 => (0..n).map(|_| g.quat()).collect(),
        _ => {
            let (r0, r1) = (g.vec3(), g.vec3());
            let noise = [0.0, 1e-3, 0.1, 1.0][g.usize(0, 3)];
            let defect = g.int(0, 3) == 3;
            (0..n)
                .map(|k| {
                    let s = k as f64 / (n - 1).max(1) as f64;
                    let d = Vector3::new(
                        g.int(-1000, 1000) as f64,
                        g.int(-1000, 1000) as f64,
                        g.int(-1000, 1000) as f64,
                    ) * 1e-3;
                    let r = r0 + (r1 - r0) * s + d * noise;
                    let q = dmpkit_core::quat_exp(r * 0.5).to_array();
                    let flip = g.int(0, 3) == 0;
                    let scale = if defect && g.int(0, 15) == 15 {
                        [0.0, 1e-7, 3.0, 1e-5][g.usize(0, 3)]
                    } else {
                        1.0
                    };
                    q.map(|c| c * scale * if flip { -1.0 } else { 1.0 })
                })
                .collect()
        }
    }
}

/// Well-conditioned orientation fit: quaternion norms near 1 and an initial error the
/// formulation can scale by.
fn orientation_cond(base: &mut Cond, ci: &ConfigIn, q: &[[f64; 4]], fit: &OrientationFit) {
    for a in q {
        base.within(quat_norm(a), 1e-3, 1e3);
    }
    let e0 = fit.initial_error;
    match ci.formulation {
        Formulation::Original => base.require(e0.iter().all(|c| c.abs() >= 1e-3)),
        Formulation::Global => base.require(e0.norm() >= 1e-3),
        Formulation::Bio => base,
    };
    if base.0 {
        stat("ori/cart fit ok, well-conditioned");
    }
    let s = &fit.sys;
    let ctx = ci;
    expect_finite(*base, "ori.weights", s.weights.as_slice(), ctx);
    expect_finite(*base, "ori.centers", &s.basis.centers, ctx);
    expect_finite(*base, "ori.widths", &s.basis.widths, ctx);
    expect_finite(
        *base,
        "ori.initial_velocity",
        s.initial_velocity.as_slice(),
        ctx,
    );
    expect_finite(*base, "ori.initial_error", e0.as_slice(), ctx);
    let mut v = fit.start.to_array().to_vec();
    v.extend_from_slice(&fit.goal.to_array());
    expect_finite(*base, "ori.start/goal", &v, ctx);
}

fn pick_quat(g: &mut Gen, fitted: [f64; 4]) -> [f64; 4] {
    match g.int(0, 3) {
        0 => fitted,
        1 => fitted.map(|c| -c),
        _ => g.quat(),
    }
}

fn check_unit(c: Cond, quat: &[f64], what: &str) {
    if c.0 || strict() {
        for (k, q) in quat.chunks(4).enumerate() {
            let n = q.iter().map(|v| v * v).sum::<f64>().sqrt();
            assert!(
                (n - 1.0).abs() < 1e-9,
                "{what}: quaternion {k} has norm {n}: {q:?}"
            );
        }
    }
}

/// math.md §7: the output starts at the caller's `Q₀` (normalised), in the caller's sign.
///
/// Known exception (reported): when the long way round is taken (`branch = "long"`, or "demo"
/// after a demo that turned more than half a turn) and the goal is the start's rotation
/// (`Q_g = ±Q₀`), the "long way" is a full turn about an undefined axis; the library takes
/// `e_Q,0 = 2 log(−1) = 0` and the output is `−Q₀` throughout. That one case is accepted here.
fn check_starts_at(c: Cond, quat: &[f64], q0: &[f64; 4], qg: &[f64; 4], what: &str) {
    if !(c.0 || strict()) {
        return;
    }
    let (Some(u), Some(v)) = (unit(q0), unit(qg)) else {
        return;
    };
    let miss = |sign: f64| {
        quat[..4]
            .iter()
            .zip(&u)
            .map(|(a, b)| (a - sign * b).abs())
            .fold(0.0, f64::max)
    };
    let same_rotation =
        (u.iter().zip(&v).map(|(a, b)| a * b).sum::<f64>().abs() - 1.0).abs() <= 1e-12;
    let flipped_ok = same_rotation && miss(-1.0) <= 1e-9;
    assert!(
        miss(1.0) <= 1e-9 || flipped_ok,
        "{what}: Q(0) = {:?} but the start is {q0:?} (unit {u:?})",
        &quat[..4]
    );
}

fn run(g: &mut Gen) {
    let ci = ConfigIn::gen(g);
    let n = if g.int(0, 15) == 15 {
        g.usize(0, 2)
    } else {
        g.usize(3, 64)
    };
    let t = g.times(n);
    let nq = if g.int(0, 15) == 15 {
        g.usize(0, 65)
    } else {
        n
    };
    let q = quat_demo(g, nq);
    let tau_demo = g.opt_pos();
    tr!("config: {ci:?}\nt = {t:?}\nq = {q:?}\ntau_demo = {tau_demo:?}");
    let Ok(cfg) = ci.build() else { return };
    if g.bool() {
        orientation_only(g, cfg, &ci, &t, &q, tau_demo);
    } else {
        cartesian(g, cfg, &ci, &t, &q, tau_demo);
    }
}

fn orientation_only(
    g: &mut Gen,
    cfg: DmpConfig,
    ci: &ConfigIn,
    t: &[f64],
    q: &[[f64; 4]],
    tau_demo: Option<f64>,
) {
    let mut dmp = OrientationDmp::new(cfg);
    assert!(dmp
        .start(
            [1.0, 0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0, 0.0],
            &Default::default()
        )
        .is_err());
    if let Err(e) = dmp.fit(t, q, tau_demo) {
        tr!("fit: {e}");
        return;
    }
    let fit = dmp.fitted().expect("fit returned Ok").clone();
    stat("ori fit ok");
    let mut base = Cond::new();
    base.config(ci).times(t, tau_demo, ci.alpha_x);
    orientation_cond(&mut base, ci, q, &fit);

    let loaded = match from_json(&to_json(&Model::Orientation(dmp.clone())).unwrap()) {
        Ok(Model::Orientation(d)) => Some(d),
        Ok(_) => panic!("from_json changed the model kind"),
        Err(e) => {
            if base.0 || strict() {
                panic!(
                    "an orientation model fitted from finite accepted input does not reload: {e}"
                );
            }
            None
        }
    };

    for _ in 0..g.usize(1, 3) {
        let q0 = pick_quat(g, fit.start.to_array());
        let qg = pick_quat(g, fit.goal.to_array());
        let oi = OptsIn::gen(g);
        // R_g directions for a valid custom rotation: e_Q,0,d and the new e_Q,0.
        let dirs = dmpkit_core::Quat::checked_unit(q0, "q0")
            .and_then(|a| dmpkit_core::Quat::checked_unit(qg, "qg").map(|b| (a, b)))
            .ok()
            .map(|(a, b)| (fit.initial_error, fit.exec_frame(a, b, oi.branch).1));
        let rot = rotation(g, dirs);
        let (tau, dur) = oi.grid(fit.sys.tau_demo, fit.sys.duration_demo);
        let Some(dt) = pick_dt(g, dur) else { continue };
        let opts = oi.exec(rot.clone(), dt);
        let mut c = base;
        c.within(quat_norm(&q0), 1e-3, 1e3)
            .within(quat_norm(&qg), 1e-3, 1e3)
            .step(ci, dt, tau);
        rotation_cond(&mut c, &rot);
        let ctx = (ci, q0, qg, dt, &opts);

        tr!(
            "rollout: q0 = {q0:?}, qg = {qg:?}, dt = {dt:e}, duration = {:?}, opts = {opts:?}",
            oi.duration
        );
        let traj = dmp.rollout(q0, qg, &opts);
        if let Ok(tr) = &traj {
            stat(if c.0 {
                "ori rollout ok, well-conditioned"
            } else {
                "ori rollout ok"
            });
            let k1 = tr.t.len();
            assert!(tr.quat.len() == 4 * k1 && tr.omega.len() == 3 * k1);
            expect_finite(c, "ori.quat", &tr.quat, ctx);
            expect_finite(c, "ori.omega", &tr.omega, ctx);
            expect_finite(c, "ori.omega_dot", &tr.omega_dot, ctx);
            expect_finite(c, "ori.error", &tr.error, ctx);
            expect_finite(c, "ori.phase", &tr.phase, ctx);
            check_unit(c, &tr.quat, "ori.quat");
            check_starts_at(c, &tr.quat, &q0, &qg, "ori.quat");
            let mut run = dmp
                .start(q0, qg, &opts)
                .expect("start refused what rollout accepted");
            let mut st = [0.0; 11];
            for k in 0..k1.min(2000) {
                run.write_state(&mut st);
                let want = [
                    &tr.quat[4 * k..4 * k + 4],
                    &tr.omega[3 * k..3 * k + 3],
                    &tr.omega_dot[3 * k..3 * k + 3],
                    &tr.phase[k..k + 1],
                ]
                .concat();
                assert!(
                    same(&st, &want),
                    "runner differs from rollout at {k}: {st:?} vs {want:?}"
                );
                run.step(dt).expect("step with the rollout's dt");
            }
            if let Some(d) = &loaded {
                let back = d
                    .rollout(q0, qg, &opts)
                    .expect("reloaded model refused a rollout");
                assert!(
                    same(&back.quat, &tr.quat),
                    "reloaded model rolls out differently"
                );
            }
        }

        let b = g.usize(0, 3);
        let q0s: Vec<_> = (0..b).map(|i| if i == 0 { q0 } else { g.quat() }).collect();
        let nb = if g.int(0, 7) == 7 { g.usize(0, 3) } else { b };
        let qgs: Vec<_> = (0..nb)
            .map(|i| if i == 0 { qg } else { g.quat() })
            .collect();
        if let Ok(bt) = dmp.rollout_batch(&q0s, &qgs, &opts) {
            let k1 = bt.t.len();
            assert_eq!(bt.quat.len(), 4 * k1 * b);
            let mut cb = c;
            for (a, z) in q0s.iter().zip(&qgs) {
                cb.within(quat_norm(a), 1e-3, 1e3)
                    .within(quat_norm(z), 1e-3, 1e3);
            }
            let ctx = (ci, &q0s, &qgs, dt, &opts);
            expect_finite(cb, "batch.quat", &bt.quat, ctx);
            expect_finite(cb, "batch.omega", &bt.omega, ctx);
            expect_finite(cb, "batch.omega_dot", &bt.omega_dot, ctx);
            expect_finite(cb, "batch.error", &bt.error, ctx);
            if let (Ok(tr), true) = (&traj, b > 0) {
                assert!(
                    same(&bt.quat[..4 * k1], &tr.quat) && same(&bt.omega[..3 * k1], &tr.omega),
                    "batch item 0 differs from the single rollout"
                );
            }
        }

        let Ok(mut run) = dmp.start(q0, qg, &opts) else {
            continue;
        };
        let mut cr = c;
        for _ in 0..g.usize(0, 24) {
            if g.int(0, 3) == 0 {
                let ng = pick_quat(g, qg);
                let snap = |r: &dmpkit_core::OrientationRunner| {
                    let mut st = [0.0; 11];
                    r.write_state(&mut st);
                    [&st[..], &r.goal().to_array(), r.error().as_slice()].concat()
                };
                let before = snap(&run);
                if run.set_goal(ng).is_ok() {
                    cr.within(quat_norm(&ng), 1e-3, 1e3);
                } else {
                    assert!(
                        same(&before, &snap(&run)),
                        "failed set_goal changed the runner"
                    );
                }
            } else {
                let h = if g.int(0, 3) == 3 { g.num() } else { dt };
                for _ in 0..g.usize(1, 64) {
                    if run.step(h).is_err() {
                        break;
                    }
                    cr.step(ci, h, tau);
                }
            }
            let mut st = [0.0; 11];
            run.write_state(&mut st);
            expect_finite(cr, "ori.runner", &st, (ci, q0, qg, dt, &opts));
            check_unit(cr, &st[..4], "ori.runner.quat");
            expect_finite(cr, "ori.runner.error", run.error().as_slice(), ci);
        }
    }
}

fn cartesian(
    g: &mut Gen,
    cfg: DmpConfig,
    ci: &ConfigIn,
    t: &[f64],
    q: &[[f64; 4]],
    tau_demo: Option<f64>,
) {
    let y = g.curve(t.len());
    tr!("cartesian: y = {y:?}");
    let mut dmp = CartesianDmp::new(cfg);
    if let Err(e) = dmp.fit(t, &flat(&y), q, None, None, tau_demo) {
        tr!("fit: {e}");
        assert!(dmp.position.fitted().is_none() && dmp.orientation.fitted().is_none());
        return;
    }
    stat("cart fit ok");
    let pfit = dmp.position.fitted().expect("fit returned Ok").clone();
    let ofit = dmp.orientation.fitted().expect("fit returned Ok").clone();
    let mut base = Cond::new();
    base.config(ci).times(t, tau_demo, ci.alpha_x);
    base.bounded(&flat(&y), 1e4);
    let dd = pfit.goal - pfit.start;
    match ci.formulation {
        Formulation::Original => base.require(dd.iter().all(|c| c.abs() >= 1e-3)),
        Formulation::Global => base.require(dd.norm() >= 1e-3),
        Formulation::Bio => &mut base,
    };
    orientation_cond(&mut base, ci, q, &ofit);
    expect_finite(base, "pos.weights", pfit.sys.weights.as_slice(), ci);

    let loaded = match from_json(&to_json(&Model::Cartesian(dmp.clone())).unwrap()) {
        Ok(Model::Cartesian(d)) => Some(d),
        Ok(_) => panic!("from_json changed the model kind"),
        Err(e) => {
            if base.0 || strict() {
                panic!("a Cartesian model fitted from finite accepted input does not reload: {e}");
            }
            None
        }
    };

    for _ in 0..g.usize(1, 2) {
        let start = if g.bool() { pfit.start } else { g.vec3() };
        let goal = if g.bool() { pfit.goal } else { g.vec3() };
        let q0 = pick_quat(g, ofit.start.to_array());
        let qg = pick_quat(g, ofit.goal.to_array());
        let oi = OptsIn::gen(g);
        let prot = rotation(g, Some((dd, goal - start)));
        let dirs = dmpkit_core::Quat::checked_unit(q0, "q0")
            .and_then(|a| dmpkit_core::Quat::checked_unit(qg, "qg").map(|b| (a, b)))
            .ok()
            .map(|(a, b)| (ofit.initial_error, ofit.exec_frame(a, b, oi.branch).1));
        let orot = rotation(g, dirs);
        let (tau, dur) = oi.grid(pfit.sys.tau_demo, pfit.sys.duration_demo);
        let Some(dt) = pick_dt(g, dur) else { continue };
        let opts = ExecOptions {
            orientation_rotation: orot.clone(),
            ..oi.exec(prot.clone(), dt)
        };
        let mut c = base;
        c.bounded(start.as_slice(), 1e4)
            .bounded(goal.as_slice(), 1e4)
            .within(quat_norm(&q0), 1e-3, 1e3)
            .within(quat_norm(&qg), 1e-3, 1e3)
            .step(ci, dt, tau);
        rotation_cond(&mut c, &prot);
        rotation_cond(&mut c, &orot);
        let ctx = (ci, start, goal, q0, qg, dt, &opts);

        tr!("cartesian rollout: start = {start:?}, goal = {goal:?}, q0 = {q0:?}, qg = {qg:?}, dt = {dt:e}, opts = {opts:?}");
        if let Ok((p, o)) = dmp.rollout(start.as_slice(), goal.as_slice(), q0, qg, &opts) {
            stat(if c.0 {
                "cart rollout ok, well-conditioned"
            } else {
                "cart rollout ok"
            });
            expect_finite(c, "cart.pos", &p.pos, ctx);
            expect_finite(c, "cart.vel", &p.vel, ctx);
            expect_finite(c, "cart.acc", &p.acc, ctx);
            expect_finite(c, "cart.quat", &o.quat, ctx);
            expect_finite(c, "cart.omega", &o.omega, ctx);
            expect_finite(c, "cart.omega_dot", &o.omega_dot, ctx);
            check_unit(c, &o.quat, "cart.quat");
            check_starts_at(c, &o.quat, &q0, &qg, "cart.quat");
            // The two parts rolled out separately give the same values.
            let sp = dmp
                .position
                .rollout(start.as_slice(), goal.as_slice(), &opts)
                .expect("position part refused what the Cartesian rollout accepted");
            let o_opts = ExecOptions {
                rotation: orot.clone(),
                ..opts.clone()
            };
            let so = dmp
                .orientation
                .rollout(q0, qg, &o_opts)
                .expect("orientation part refused what the Cartesian rollout accepted");
            assert!(
                same(&sp.pos, &p.pos) && same(&sp.acc, &p.acc),
                "Cartesian position part differs"
            );
            assert!(
                same(&so.quat, &o.quat) && same(&so.omega_dot, &o.omega_dot),
                "Cartesian orientation part differs"
            );
            if let Some(d) = &loaded {
                let (bp, bo) = d
                    .rollout(start.as_slice(), goal.as_slice(), q0, qg, &opts)
                    .expect("reloaded Cartesian model refused a rollout");
                assert!(
                    same(&bp.pos, &p.pos) && same(&bo.quat, &o.quat),
                    "reloaded model differs"
                );
            }
        }

        let Ok(mut run) = dmp.start(start.as_slice(), goal.as_slice(), q0, qg, &opts) else {
            continue;
        };
        let mut cr = c;
        for _ in 0..g.usize(0, 16) {
            if g.int(0, 3) == 0 {
                let ng = if g.bool() { g.vec3() } else { goal };
                let nq = pick_quat(g, qg);
                let mut before = [0.0; 20];
                run.write_state(&mut before);
                if run.set_goal(ng.as_slice(), nq).is_ok() {
                    cr.bounded(ng.as_slice(), 1e4)
                        .within(quat_norm(&nq), 1e-3, 1e3);
                } else {
                    let mut after = [0.0; 20];
                    run.write_state(&mut after);
                    assert!(same(&before, &after), "failed set_goal changed the runner");
                }
            } else {
                let h = if g.int(0, 3) == 3 { g.num() } else { dt };
                for _ in 0..g.usize(1, 64) {
                    if run.step(h).is_err() {
                        break;
                    }
                    cr.step(ci, h, tau);
                }
            }
            let mut st = [0.0; 20];
            run.write_state(&mut st);
            expect_finite(cr, "cart.runner", &st, ctx);
            check_unit(cr, &st[9..13], "cart.runner.quat");
        }
    }
}
