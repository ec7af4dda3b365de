//! Position DMPs: fit an arbitrary small demonstration with arbitrary parameters, then roll out,
//! batch-roll-out, step a runner and change its goal with arbitrary execution options.
//!
//! Checks: no panic; outputs finite (see `dmpkit_fuzz` for when); a runner stepped with the
//! rollout's `dt` reproduces the rollout bit for bit; item 0 of a batch equals the single
//! rollout; a fitted model survives `to_json`/`from_json` and rolls out identically.
#![no_main]

use arbitrary::Unstructured;
use dmpkit_core::{from_json, to_json, ExecOptions, Formulation, Model, PositionDmp};
use dmpkit_fuzz::{
    expect_finite, flat, pick_dt, rotation, rotation_cond, stat, strict, tr, Cond, ConfigIn, Gen,
    OptsIn,
};
use libfuzzer_sys::fuzz_target;
use nalgebra::Vector3;

fuzz_target!(|data: &[u8]| {
    stat("input");
    let mut u = Unstructured::new(data);
    run(&mut Gen::new(&mut u));
});

/// Bit-level equality (NaN equal to NaN).
fn same(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}

fn run(g: &mut Gen) {
    let ci = ConfigIn::gen(g);
    let n = if g.int(0, 15) == 15 {
        g.usize(0, 2)
    } else {
        g.usize(3, 64)
    };
    let t = g.times(n);
    let ny = if g.int(0, 15) == 15 {
        g.usize(0, 65)
    } else {
        n
    };
    let y = g.curve(ny);
    let y_dot = (g.int(0, 7) == 7).then(|| g.curve(n));
    let y_ddot = (g.int(0, 7) == 7).then(|| g.curve(n));
    let tau_demo = g.opt_pos();

    tr!("config: {ci:?}\nt = {t:?}\ny = {y:?}\ny_dot = {y_dot:?}\ny_ddot = {y_ddot:?}\ntau_demo = {tau_demo:?}");
    let Ok(cfg) = ci.build() else { return };
    let mut dmp = PositionDmp::new(cfg);
    assert!(dmp
        .rollout(
            &[0.0; 3],
            &[1.0, 0.0, 0.0],
            &ExecOptions {
                dt: 0.01,
                ..ExecOptions::default()
            }
        )
        .is_err());
    let (yf, ydf, yddf) = (
        flat(&y),
        y_dot.as_deref().map(flat),
        y_ddot.as_deref().map(flat),
    );
    if let Err(e) = dmp.fit(&t, &yf, ydf.as_deref(), yddf.as_deref(), tau_demo) {
        tr!("fit: {e}");
        return;
    }
    let fit = dmp.fitted().expect("fit returned Ok").clone();
    stat("fit ok");

    // The fit's own numbers.
    let mut base = Cond::new();
    base.config(&ci).times(&t, tau_demo, ci.alpha_x);
    base.bounded(&flat(&y), 1e4);
    if let Some(v) = &y_dot {
        base.bounded(&flat(v), 1e6);
    }
    if let Some(v) = &y_ddot {
        base.bounded(&flat(v), 1e6);
    }
    let delta_d: Vector3<f64> = fit.goal - fit.start;
    match ci.formulation {
        Formulation::Original => base.require(delta_d.iter().all(|c| c.abs() >= 1e-3)),
        Formulation::Global => base.require(delta_d.norm() >= 1e-3),
        Formulation::Bio => &mut base,
    };
    if base.0 {
        stat("fit ok, well-conditioned");
    }
    let s = &fit.sys;
    expect_finite(base, "weights", s.weights.as_slice(), ci);
    expect_finite(base, "basis.centers", &s.basis.centers, ci);
    expect_finite(base, "basis.widths", &s.basis.widths, ci);
    expect_finite(base, "initial_velocity", s.initial_velocity.as_slice(), ci);
    let mut scalars = vec![s.tau_demo, s.duration_demo];
    if let Some(p) = s.plane_normal {
        scalars.extend_from_slice(p.as_slice());
    }
    expect_finite(base, "tau/duration/plane_normal", &scalars, ci);

    // Persistence of a model fitted from finite accepted input.
    let model = Model::Position(dmp.clone());
    let text = to_json(&model).expect("to_json of a fitted model");
    let loaded = match from_json(&text) {
        Ok(Model::Position(d)) => Some(d),
        Ok(_) => panic!("from_json changed the model kind"),
        Err(e) => {
            if base.0 || strict() {
                panic!("a model fitted from finite accepted input does not reload: {e}; {ci:?}");
            }
            None
        }
    };

    for _ in 0..g.usize(1, 3) {
        let start = match g.int(0, 3) {
            0 => fit.start,
            1 => g.vec3(),
            _ => fit.start + Vector3::new(g.num(), g.num(), g.num()) * 0.01,
        };
        let goal = match g.int(0, 3) {
            0 => fit.goal,
            1 => g.vec3(),
            _ => fit.goal + Vector3::new(g.num(), g.num(), g.num()) * 0.01,
        };
        let oi = OptsIn::gen(g);
        let rot = rotation(g, Some((delta_d, goal - start)));
        let (tau, dur) = oi.grid(s.tau_demo, s.duration_demo);
        let Some(dt) = pick_dt(g, dur) else { continue };
        let opts = oi.exec(rot.clone(), dt);

        let mut c = base;
        c.bounded(start.as_slice(), 1e4)
            .bounded(goal.as_slice(), 1e4)
            .step(&ci, dt, tau);
        rotation_cond(&mut c, &rot);

        tr!("rollout: start = {start:?}, goal = {goal:?}, dt = {dt:e}, duration = {:?}, opts = {opts:?}", oi.duration);
        let traj = dmp.rollout(start.as_slice(), goal.as_slice(), &opts);
        if let Ok(tr) = &traj {
            stat(if c.0 {
                "rollout ok, well-conditioned"
            } else {
                "rollout ok"
            });
            let k1 = tr.t.len();
            assert!(k1 >= 1 && tr.pos.len() == 3 * k1 && tr.phase.len() == k1);
            let ctx = (&ci, start, goal, dt, &opts);
            expect_finite(c, "rollout.t", &tr.t, ctx);
            expect_finite(c, "rollout.pos", &tr.pos, ctx);
            expect_finite(c, "rollout.vel", &tr.vel, ctx);
            expect_finite(c, "rollout.acc", &tr.acc, ctx);
            expect_finite(c, "rollout.phase", &tr.phase, ctx);

            // A runner stepped with the same dt gives the same samples.
            let mut run = dmp
                .start(start.as_slice(), goal.as_slice(), &opts)
                .expect("start refused what rollout accepted");
            let mut st = [0.0; 10];
            for k in 0..k1.min(2000) {
                run.write_state(&mut st);
                let want = [
                    &tr.pos[3 * k..3 * k + 3],
                    &tr.vel[3 * k..3 * k + 3],
                    &tr.acc[3 * k..3 * k + 3],
                    &tr.phase[k..k + 1],
                ]
                .concat();
                assert!(
                    same(&st, &want),
                    "runner differs from rollout at sample {k}: {st:?} vs {want:?}"
                );
                run.step(dt).expect("step with the rollout's dt");
            }

            // A reloaded model reproduces the rollout.
            if let Some(d) = &loaded {
                let back = d
                    .rollout(start.as_slice(), goal.as_slice(), &opts)
                    .expect("reloaded model refused a rollout");
                assert!(
                    same(&back.pos, &tr.pos) && same(&back.vel, &tr.vel),
                    "reloaded model rolls out differently"
                );
            }
        }

        // Batch: item 0 is (start, goal).
        let b = g.usize(0, 3);
        let starts: Vec<_> = (0..b)
            .map(|i| if i == 0 { start } else { g.vec3() })
            .collect();
        let nb = if g.int(0, 7) == 7 { g.usize(0, 3) } else { b };
        let goals: Vec<_> = (0..nb)
            .map(|i| if i == 0 { goal } else { g.vec3() })
            .collect();
        if let Ok(bt) = dmp.rollout_batch(&flat(&starts), &flat(&goals), &opts) {
            let k1 = bt.t.len();
            assert_eq!(bt.pos.len(), 3 * k1 * b);
            let mut cb = c;
            for (s0, g0) in starts.iter().zip(&goals) {
                cb.bounded(s0.as_slice(), 1e4).bounded(g0.as_slice(), 1e4);
            }
            let ctx = (&ci, &starts, &goals, dt, &opts);
            expect_finite(cb, "batch.pos", &bt.pos, ctx);
            expect_finite(cb, "batch.vel", &bt.vel, ctx);
            expect_finite(cb, "batch.acc", &bt.acc, ctx);
            expect_finite(cb, "batch.phase", &bt.phase, ctx);
            if let Ok(tr) = &traj {
                if b > 0 {
                    assert!(
                        same(&bt.pos[..3 * k1], &tr.pos) && same(&bt.phase, &tr.phase),
                        "batch item 0 differs from the single rollout"
                    );
                }
            }
        }

        // A runner driven by arbitrary steps and goal changes.
        let Ok(mut run) = dmp.start(start.as_slice(), goal.as_slice(), &opts) else {
            continue;
        };
        stat("runner");
        let mut cr = c;
        let mut steps = 0.0;
        for _ in 0..g.usize(0, 24) {
            if g.int(0, 3) == 0 {
                let ng = if g.bool() { g.vec3() } else { goal * g.num() };
                let snap = |r: &dmpkit_core::PositionRunner| {
                    let mut st = [0.0; 10];
                    r.write_state(&mut st);
                    [&st[..], r.goal().as_slice()].concat()
                };
                let before = snap(&run);
                if run.set_goal(ng.as_slice()).is_ok() {
                    cr.bounded(ng.as_slice(), 1e4);
                } else {
                    assert!(
                        same(&before, &snap(&run)),
                        "failed set_goal changed the runner"
                    );
                }
            } else {
                let h = if g.int(0, 3) == 3 { g.num() } else { dt };
                let n_rep = g.usize(1, 64);
                for _ in 0..n_rep {
                    if run.step(h).is_err() {
                        break;
                    }
                    steps += 1.0;
                    cr.step(&ci, h, tau);
                }
            }
            let mut st = [0.0; 10];
            run.write_state(&mut st);
            expect_finite(
                cr,
                "runner.state",
                &st,
                (&ci, start, goal, dt, steps, &opts),
            );
            let tm = [run.time()];
            expect_finite(cr, "runner.time", &tm, ci);
        }
    }
}
