//! Model files: arbitrary bytes (valid UTF-8, else decoded lossily) into `from_json`.
//!
//! Checks: no panic; an accepted document re-serialises to a text that loads again and
//! serialises to the same text; a loaded fitted model rolls out (about 50 steps), starts a
//! runner, steps it and changes its goal, with finite outputs (see `dmpkit_fuzz` for when) or
//! an `Err`.
#![no_main]

use std::borrow::Cow;

use dmpkit_core::{
    from_json, to_json, CartesianDmp, Dim, Dmp, DynDmp, ExecOptions, FittedSystem, Formulation,
    Integrator, Model, OrientationDmp,
};
use dmpkit_fuzz::{expect_finite, stat, Cond};
use libfuzzer_sys::fuzz_target;
use nalgebra::allocator::Allocator;
use nalgebra::{DefaultAllocator, Dyn};

fuzz_target!(|data: &[u8]| {
    stat("input");
    let text = match std::str::from_utf8(data) {
        Ok(s) => Cow::Borrowed(s),
        Err(_) => String::from_utf8_lossy(data),
    };
    let Ok(model) = from_json(&text) else { return };
    stat(match &model {
        Model::Position(d) if d.fitted().is_some() => "loaded fitted position",
        Model::Orientation(d) if d.fitted().is_some() => "loaded fitted orientation",
        Model::Cartesian(d) if d.position.fitted().is_some() => "loaded fitted cartesian",
        Model::Dmp(d) if d.fitted().is_some() => "loaded fitted dmp",
        _ => "loaded unfitted",
    });
    let j1 = to_json(&model).expect("to_json of a loaded model");
    let again =
        from_json(&j1).unwrap_or_else(|e| panic!("re-serialised model does not load: {e}\n{j1}"));
    let j2 = to_json(&again).expect("to_json of a reloaded model");
    assert!(
        j1 == j2,
        "to_json(from_json(to_json(m))) != to_json(m):\n{j1}\n{j2}"
    );
    for integrator in [Integrator::Euler, Integrator::Rk4] {
        exercise(&model, integrator);
    }
});

/// Conditions under which a loaded model's outputs must be finite by default: moderate gains,
/// kernels near the phase range, bounded weights and demo values.
fn model_cond<D: Dim>(cfg: &dmpkit_core::DmpConfig, sys: &FittedSystem<D>) -> Cond
where
    DefaultAllocator: Allocator<D> + Allocator<D, D> + Allocator<D, Dyn>,
{
    let mut c = Cond::new();
    c.within(cfg.gains().alpha_z, 1e-2, 1e3)
        .within(cfg.gains().beta_z, 1e-2, 1e3)
        .within(cfg.alpha_x(), 1e-2, 50.0)
        .within(sys.tau_demo, 1e-3, 1e3)
        .within(sys.duration_demo, 1e-3, 1e3)
        .bounded(&sys.basis.centers, 10.0)
        .bounded(&sys.basis.widths, 1e100)
        .bounded(sys.weights.as_slice(), 1e100)
        .bounded(sys.initial_velocity.as_slice(), 1e6);
    c
}

/// dt for about 50 steps over the demo's duration, shortened (up to 2000 steps) so that
/// `dt/τ` stays in the integrators' stability region when it can.
fn pick_dt(cfg: &dmpkit_core::DmpConfig, tau: f64, dur: f64, c: &mut Cond) -> f64 {
    let g = cfg.gains();
    let stable = (tau / g.alpha_z).min(0.5 * tau / g.beta_z);
    let dt = (dur / 50.0).min(stable);
    let dt = if dur / dt <= 2000.0 { dt } else { dur / 50.0 };
    let h = dt / tau;
    c.require(h * g.alpha_z <= 1.0 && h * g.beta_z <= 0.5);
    dt
}

fn opts(integrator: Integrator) -> ExecOptions {
    ExecOptions {
        integrator,
        ..ExecOptions::default()
    }
}

/// [`opts`] for a rollout at step `dt`.
fn opts_dt(integrator: Integrator, dt: f64) -> ExecOptions {
    ExecOptions {
        dt,
        ..opts(integrator)
    }
}

fn exercise(model: &Model, integrator: Integrator) {
    match model {
        Model::Position(d) => point(d, integrator),
        Model::Dmp(d) => any_dim(d, integrator),
        Model::Orientation(d) => orientation(d, integrator),
        Model::Cartesian(d) => {
            point(&d.position, integrator);
            orientation(&d.orientation, integrator);
            cartesian(d, integrator);
        }
    }
}

fn any_dim(d: &DynDmp, integrator: Integrator) {
    if d.fitted().is_none() {
        assert!(d.start(&[0.0], &[1.0], &opts(integrator)).is_err());
        return;
    }
    point(d, integrator);
}

fn point<D: Dim>(d: &Dmp<D>, integrator: Integrator)
where
    DefaultAllocator: Allocator<D> + Allocator<D, D> + Allocator<D, Dyn>,
    nalgebra::OVector<f64, D>: Send + Sync,
    nalgebra::OMatrix<f64, D, D>: Send + Sync,
    nalgebra::OMatrix<f64, D, Dyn>: Send + Sync,
{
    let Some(fit) = d.fitted() else {
        assert!(d
            .start(&[0.0; 3], &[1.0, 0.0, 0.0], &opts(integrator))
            .is_err());
        return;
    };
    let cfg = d.config();
    let mut c = model_cond(cfg, &fit.sys);
    c.bounded(fit.start.as_slice(), 1e4)
        .bounded(fit.goal.as_slice(), 1e4);
    if cfg.formulation() == Formulation::Global {
        c.require((&fit.goal - &fit.start).norm() >= 1e-3);
    }
    let dt = pick_dt(cfg, fit.sys.tau_demo, fit.sys.duration_demo, &mut c);
    let o = opts_dt(integrator, dt);
    let start: Vec<f64> = fit.start.iter().copied().collect();
    let goal0: Vec<f64> = fit.goal.iter().copied().collect();
    let shifted: Vec<f64> = goal0
        .iter()
        .enumerate()
        .map(|(j, v)| v + [0.1, -0.2, 0.3][j % 3])
        .collect();
    for goal in [&goal0, &shifted] {
        if let Ok(tr) = d.rollout(&start, goal, &o) {
            stat(if c.0 {
                "pos rollout ok, well-conditioned"
            } else {
                "pos rollout ok"
            });
            expect_finite(c, "pos.pos", &tr.pos, (fit, dt));
            expect_finite(c, "pos.vel", &tr.vel, (fit, dt));
            expect_finite(c, "pos.acc", &tr.acc, (fit, dt));
        }
    }
    if let Ok(mut run) = d.start(&start, &goal0, &o) {
        let mut st = vec![0.0; 3 * start.len() + 1];
        for k in 0..20 {
            if k == 10 {
                let _ = run.set_goal(&shifted);
            }
            if run.step(dt).is_err() {
                break; // e.g. refused as unstable: an Err is an answer
            }
            run.write_state(&mut st);
            expect_finite(c, "pos.runner", &st, (fit, dt));
        }
    }
}

fn orientation(d: &OrientationDmp, integrator: Integrator) {
    let Some(fit) = d.fitted() else {
        let q = [1.0, 0.0, 0.0, 0.0];
        assert!(d.start(q, q, &opts(integrator)).is_err());
        return;
    };
    let cfg = d.config();
    let mut c = model_cond(cfg, &fit.sys);
    c.bounded(fit.initial_error.as_slice(), 1e3);
    let dt = pick_dt(cfg, fit.sys.tau_demo, fit.sys.duration_demo, &mut c);
    let o = opts_dt(integrator, dt);
    let (q0, qg) = (fit.start.to_array(), fit.goal.to_array());
    let other = [qg[0], -qg[2], qg[1], qg[3]];
    for goal in [qg, other] {
        if let Ok(tr) = d.rollout(q0, goal, &o) {
            stat(if c.0 {
                "ori rollout ok, well-conditioned"
            } else {
                "ori rollout ok"
            });
            expect_finite(c, "ori.quat", &tr.quat, (fit, dt));
            expect_finite(c, "ori.omega", &tr.omega, (fit, dt));
            expect_finite(c, "ori.omega_dot", &tr.omega_dot, (fit, dt));
            expect_finite(c, "ori.error", &tr.error, (fit, dt));
        }
    }
    if let Ok(mut run) = d.start(q0, qg, &o) {
        let mut st = [0.0; 11];
        for k in 0..20 {
            if k == 10 {
                let _ = run.set_goal(other);
            }
            if run.step(dt).is_err() {
                break; // e.g. refused as unstable: an Err is an answer
            }
            run.write_state(&mut st);
            expect_finite(c, "ori.runner", &st, (fit, dt));
        }
    }
}

fn cartesian(d: &CartesianDmp, integrator: Integrator) {
    let (Some(pf), Some(of)) = (d.position.fitted(), d.orientation.fitted()) else {
        return;
    };
    let cfg = d.position.config();
    let mut c = model_cond(cfg, &pf.sys);
    c.require(model_cond(cfg, &of.sys).0)
        .bounded(pf.start.as_slice(), 1e4)
        .bounded(pf.goal.as_slice(), 1e4)
        .bounded(of.initial_error.as_slice(), 1e3);
    if cfg.formulation() == Formulation::Global {
        c.require((pf.goal - pf.start).norm() >= 1e-3);
    }
    let dt = pick_dt(cfg, pf.sys.tau_demo, pf.sys.duration_demo, &mut c);
    // the orientation part runs on the position's τ and grid
    c.require(of.sys.tau_demo == pf.sys.tau_demo);
    // both parts with the free R_g (the default `rotation` and `orientation_rotation`)
    let o = opts_dt(integrator, dt);
    let (q0, qg) = (of.start.to_array(), of.goal.to_array());
    if let Ok((p, q)) = d.rollout(pf.start.as_slice(), pf.goal.as_slice(), q0, qg, &o) {
        expect_finite(c, "cart.pos", &p.pos, dt);
        expect_finite(c, "cart.quat", &q.quat, dt);
        expect_finite(c, "cart.omega", &q.omega, dt);
        expect_finite(c, "cart.omega_dot", &q.omega_dot, dt);
    }
}
