//! math.md §8: a generalised rollout is an exact transform of the reproduction rollout, to
//! round-off, for every formulation, position and orientation, Euler and RK4.

use dmpkit_core::{
    phase_decay, quat_exp, scaling_rotation, DmpConfig, ExecOptions, Formulation, InitialVelocity,
    Integrator, OrientationDmp, PositionDmp, Quat, RotationSpec,
};
use nalgebra::{Matrix3, Vector3};

/// Round-off of ~4000 integration steps on O(1) states: relative to the motion's size.
const IDENTITY_TOL: f64 = 1e-9;

const ALPHA_Z: f64 = 40.0;
const BETA_Z: f64 = 10.0;
const ALPHA_X: f64 = 4.61;

fn demo_times(n: usize, dt: f64) -> Vec<f64> {
    (0..n).map(|k| k as f64 * dt).collect()
}

/// Minimum-jerk progress with a bump: smooth, curved, at rest at both ends.
fn demo_positions(t: &[f64]) -> Vec<Vector3<f64>> {
    let tf = *t.last().unwrap();
    t.iter()
        .map(|&s| {
            let u = s / tf;
            let m = u * u * u * (10.0 - 15.0 * u + 6.0 * u * u);
            let bump = (std::f64::consts::PI * m).sin();
            Vector3::new(
                -0.3 + 0.4 * m,
                0.5 + 0.2 * m + 0.15 * bump,
                0.2 + 0.2 * m * m,
            )
        })
        .collect()
}

fn demo_quats(t: &[f64]) -> Vec<[f64; 4]> {
    let tf = *t.last().unwrap();
    t.iter()
        .map(|&s| {
            let u = s / tf;
            let m = u * u * u * (10.0 - 15.0 * u + 6.0 * u * u);
            let r = Vector3::new(
                0.9 * m,
                -0.4 * m + 0.3 * (std::f64::consts::PI * m).sin(),
                0.5 * m,
            );
            let q = quat_exp(r * 0.5) * Quat::new(0.37, 0.6263, -0.67, -0.14);
            let q = q.scale(1.0 / q.norm());
            q.to_array()
        })
        .collect()
}

fn config(f: Formulation) -> DmpConfig {
    DmpConfig::builder()
        .n_kernels(40)
        .gains(ALPHA_Z, BETA_Z)
        .alpha_x(ALPHA_X)
        .formulation(f)
        .build()
        .unwrap()
}

/// `(T, 3)` row-major values of a curve.
fn flat(v: &[Vector3<f64>]) -> Vec<f64> {
    v.iter().flat_map(|p| p.iter().copied()).collect()
}

fn rows(v: &[f64]) -> Vec<Vector3<f64>> {
    v.chunks(3)
        .map(|c| Vector3::new(c[0], c[1], c[2]))
        .collect()
}

/// `u` of math.md §8 (bio): `τ²ü + α_zτu̇ + α_zβ_z u = α_zβ_z x`, `u(0) = 1`, same scheme.
fn bio_u(integrator: Integrator, dt: f64, tau: f64, steps: usize) -> Vec<f64> {
    let ab = ALPHA_Z * BETA_Z;
    let rhs = |u: f64, v: f64, x: f64| ALPHA_Z * (BETA_Z * (0.0 - u) - v) + ab * x;
    let (mut u, mut v, mut x) = (1.0, 0.0, 1.0);
    let h = dt / tau;
    let mut out = Vec::with_capacity(steps + 1);
    for _ in 0..=steps {
        out.push(u);
        let x1 = x * phase_decay(ALPHA_X, dt, tau);
        match integrator {
            Integrator::Euler => {
                let r = rhs(u, v, x);
                u += v * h;
                v += r * h;
            }
            Integrator::Rk4 => {
                let xh = x * phase_decay(ALPHA_X, 0.5 * dt, tau);
                let (u1, v1) = (u, v);
                let r1 = rhs(u1, v1, x);
                let (u2, v2) = (u1 + v1 * 0.5 * h, v1 + r1 * 0.5 * h);
                let r2 = rhs(u2, v2, xh);
                let (u3, v3) = (u1 + v2 * 0.5 * h, v1 + r2 * 0.5 * h);
                let r3 = rhs(u3, v3, xh);
                let (u4, v4) = (u1 + v3 * h, v1 + r3 * h);
                let r4 = rhs(u4, v4, x1);
                u = u1 + (v1 + 2.0 * v2 + 2.0 * v3 + v4) * h / 6.0;
                v = v1 + (r1 + 2.0 * r2 + 2.0 * r3 + r4) * h / 6.0;
            }
        }
        x = x1;
    }
    out
}

fn max_dev(a: &[Vector3<f64>], b: &[Vector3<f64>]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(p, q)| (p - q).norm())
        .fold(0.0, f64::max)
}

#[test]
fn position_identities_hold_for_every_formulation_and_integrator() {
    let t = demo_times(1501, 0.002);
    let y = demo_positions(&t);
    let (y0d, gd) = (y[0], y[y.len() - 1]);
    let (start, goal) = (Vector3::new(-0.1, 0.0, 0.05), Vector3::new(0.4, 0.05, 0.7));
    let tau = 3.5;
    for f in [Formulation::Original, Formulation::Bio, Formulation::Global] {
        let mut dmp = PositionDmp::new(config(f));
        dmp.fit(&t, &flat(&y), None, None, None).unwrap();
        for integrator in [Integrator::Euler, Integrator::Rk4] {
            for iv in [InitialVelocity::Zero, InitialVelocity::Demo] {
                let opts = ExecOptions {
                    tau: Some(tau),
                    dt: 0.002,
                    integrator,
                    initial_velocity: iv,
                    rotation: RotationSpec::Workbench {
                        normal: Vector3::z(),
                    },
                    ..ExecOptions::default()
                };
                let r = rows(
                    &dmp.rollout(y0d.as_slice(), gd.as_slice(), &opts)
                        .unwrap()
                        .pos,
                );
                let p = rows(
                    &dmp.rollout(start.as_slice(), goal.as_slice(), &opts)
                        .unwrap()
                        .pos,
                );
                let predicted: Vec<Vector3<f64>> = match f {
                    Formulation::Global => {
                        // s_g R_g of math.md §3 from the public R_g of math.md §5
                        let (nd, n) = (gd - y0d, goal - start);
                        let plane = dmp.fitted().unwrap().sys.plane_normal;
                        let rg = scaling_rotation(&nd, &n, &opts.rotation, plane.as_ref()).unwrap();
                        let m = rg * (n.norm() / nd.norm());
                        r.iter().map(|rk| start + m * (rk - y0d)).collect()
                    }
                    Formulation::Original => {
                        let s = Matrix3::from_diagonal(&(goal - start).component_div(&(gd - y0d)));
                        r.iter().map(|rk| start + s * (rk - y0d)).collect()
                    }
                    Formulation::Bio => {
                        let u = bio_u(integrator, 0.002, tau, r.len() - 1);
                        let d = (goal - start) - (gd - y0d);
                        r.iter()
                            .zip(&u)
                            .map(|(rk, uk)| rk + (goal - gd) - d * *uk)
                            .collect()
                    }
                };
                let dev = max_dev(&p, &predicted);
                assert!(dev < IDENTITY_TOL, "{f:?} {integrator:?} {iv:?}: {dev:e}");
            }
        }
    }
}

#[test]
fn orientation_identities_hold_for_every_formulation_and_integrator() {
    let t = demo_times(1201, 0.0025);
    let q = demo_quats(&t);
    let q0 = [0.74, 0.51, -0.42, 0.13];
    let qg = [0.72, -0.39, 0.48, -0.31];
    for f in [Formulation::Original, Formulation::Bio, Formulation::Global] {
        let mut dmp = OrientationDmp::new(config(f));
        dmp.fit(&t, &q, None).unwrap();
        let fit = dmp.fitted().unwrap();
        let e0d = fit.initial_error;
        for integrator in [Integrator::Euler, Integrator::Rk4] {
            let opts = ExecOptions {
                dt: 0.0025,
                integrator,
                ..ExecOptions::default()
            };
            let (qs, qe) = (fit.start.to_array(), fit.goal.to_array());
            let r = rows(&dmp.rollout(qs, qe, &opts).unwrap().error);
            let p = rows(&dmp.rollout(q0, qg, &opts).unwrap().error);
            let e0 = p[0];
            let predicted: Vec<Vector3<f64>> = match f {
                Formulation::Global => {
                    // s_g R_g of math.md §4 from the public R_g of math.md §5
                    let plane = fit.sys.plane_normal;
                    let rg = scaling_rotation(&e0d, &e0, &opts.rotation, plane.as_ref()).unwrap();
                    let m = rg * (e0.norm() / e0d.norm());
                    r.iter().map(|rk| m * rk).collect()
                }
                Formulation::Original => {
                    let s = Matrix3::from_diagonal(&e0.component_div(&e0d));
                    r.iter().map(|rk| s * rk).collect()
                }
                Formulation::Bio => {
                    let u = bio_u(integrator, 0.0025, fit.sys.tau_demo, r.len() - 1);
                    r.iter()
                        .zip(&u)
                        .map(|(rk, uk)| rk + (e0 - e0d) * *uk)
                        .collect()
                }
            };
            let dev = max_dev(&p, &predicted);
            assert!(dev < IDENTITY_TOL, "{f:?} {integrator:?}: {dev:e}");
        }
    }
}

#[test]
fn reproduction_follows_the_demo_and_starts_at_the_start() {
    let t = demo_times(1501, 0.002);
    let y = demo_positions(&t);
    let mut dmp = PositionDmp::new(config(Formulation::Global));
    dmp.fit(&t, &flat(&y), None, None, None).unwrap();
    let tr = dmp
        .rollout(
            y[0].as_slice(),
            y[y.len() - 1].as_slice(),
            &ExecOptions {
                dt: 0.002,
                ..ExecOptions::default()
            },
        )
        .unwrap();
    let p = rows(&tr.pos);
    assert_eq!(p.len(), y.len());
    // Training error of 40 LWR kernels on a 3 s, 0.5 m demo: a few millimetres.
    assert!(max_dev(&p, &y) < 5e-3, "{}", max_dev(&p, &y));
    assert_eq!(p[0], y[0]);
}

#[test]
fn rk4_converges_to_the_fine_solution_faster_than_euler() {
    let t = demo_times(1501, 0.002);
    let y = demo_positions(&t);
    let mut dmp = PositionDmp::new(config(Formulation::Global));
    dmp.fit(&t, &flat(&y), None, None, None).unwrap();
    let (s, g) = (Vector3::new(0.0, 0.0, 0.0), Vector3::new(0.3, -0.2, 0.4));
    let end = |dt: f64, integrator| {
        let opts = ExecOptions {
            dt,
            duration: Some(1.5),
            integrator,
            ..ExecOptions::default()
        };
        let tr = dmp.rollout(s.as_slice(), g.as_slice(), &opts).unwrap();
        let n = tr.pos.len();
        Vector3::new(tr.pos[n - 3], tr.pos[n - 2], tr.pos[n - 1])
    };
    let fine = end(1e-4, Integrator::Rk4);
    let e1 = (end(2e-3, Integrator::Euler) - fine).norm();
    let e2 = (end(1e-3, Integrator::Euler) - fine).norm();
    let r1 = (end(2e-3, Integrator::Rk4) - fine).norm();
    // Euler is first order: halving dt roughly halves the error.
    assert!(e2 < 0.6 * e1 && e2 > 0.4 * e1, "{e1:e} {e2:e}");
    assert!(r1 < 1e-3 * e1, "{r1:e} vs {e1:e}");
}

#[test]
fn bio_initial_acceleration_does_not_depend_on_start_and_goal() {
    let t = demo_times(1501, 0.002);
    let y = demo_positions(&t);
    let mut dmp = PositionDmp::new(config(Formulation::Bio));
    dmp.fit(&t, &flat(&y), None, None, None).unwrap();
    let opts = ExecOptions {
        dt: 0.002,
        ..ExecOptions::default()
    };
    let a = dmp
        .rollout(y[0].as_slice(), y[1500].as_slice(), &opts)
        .unwrap();
    let b = dmp
        .rollout(&[1.0, -2.0, 0.5], &[-3.0, 0.0, 2.0], &opts)
        .unwrap();
    for j in 0..3 {
        assert!((a.acc[j] - b.acc[j]).abs() < 1e-9 * a.acc[j].abs().max(1.0));
    }
}

#[test]
fn runner_reproduces_rollout_bit_for_bit() {
    let t = demo_times(1501, 0.002);
    let y = demo_positions(&t);
    let mut dmp = PositionDmp::new(config(Formulation::Global));
    dmp.fit(&t, &flat(&y), None, None, None).unwrap();
    let (s, g) = (Vector3::new(0.1, 0.2, 0.3), Vector3::new(-0.4, 0.5, 0.1));
    for integrator in [Integrator::Euler, Integrator::Rk4] {
        let opts = ExecOptions {
            dt: 0.002,
            integrator,
            ..ExecOptions::default()
        };
        let tr = dmp.rollout(s.as_slice(), g.as_slice(), &opts).unwrap();
        let mut run = dmp.start(s.as_slice(), g.as_slice(), &opts).unwrap();
        for k in 0..tr.t.len() {
            let p = run.pos();
            assert_eq!(p.as_slice(), &tr.pos[3 * k..3 * k + 3]);
            run.step(0.002).unwrap();
        }
    }
}

#[test]
fn cartesian_shares_kernels_without_changing_any_value() {
    // The Cartesian DMP evaluates the kernels once for both parts: every output must equal the
    // separately fitted position and orientation DMPs bit for bit.
    let t = demo_times(1201, 0.0025);
    let (y, q) = (demo_positions(&t), demo_quats(&t));
    let cfg = config(Formulation::Global);
    let mut cart = dmpkit_core::CartesianDmp::new(cfg);
    cart.fit(&t, &flat(&y), &q, None, None, None).unwrap();
    let mut pos = PositionDmp::new(cfg);
    pos.fit(&t, &flat(&y), None, None, None).unwrap();
    let mut ori = OrientationDmp::new(cfg);
    ori.fit(&t, &q, None).unwrap();
    let (s, g) = (Vector3::new(0.1, -0.2, 0.3), Vector3::new(0.5, 0.4, -0.1));
    let (q0, qg) = ([0.62, 0.61, 0.34, 0.36], [0.45, 0.45, -0.6, 0.49]);
    for integrator in [Integrator::Euler, Integrator::Rk4] {
        let opts = ExecOptions {
            dt: 0.0025,
            integrator,
            rotation: RotationSpec::Workbench {
                normal: Vector3::z(),
            },
            orientation_rotation: RotationSpec::Workbench {
                normal: Vector3::z(),
            },
            ..ExecOptions::default()
        };
        let (cp, co) = cart
            .rollout(s.as_slice(), g.as_slice(), q0, qg, &opts)
            .unwrap();
        assert_eq!(cp, pos.rollout(s.as_slice(), g.as_slice(), &opts).unwrap());
        assert_eq!(co, ori.rollout(q0, qg, &opts).unwrap());
        let mut run = cart
            .start(s.as_slice(), g.as_slice(), q0, qg, &opts)
            .unwrap();
        let mut out = [0.0; 20];
        for k in 0..cp.t.len() {
            run.write_state(&mut out);
            assert_eq!(&out[..3], &cp.pos[3 * k..3 * k + 3]);
            assert_eq!(&out[9..13], &co.quat[4 * k..4 * k + 4]);
            run.step(0.0025).unwrap();
        }
    }
}

#[test]
fn an_unstable_step_is_refused_with_the_largest_stable_one() {
    let t = demo_times(1501, 0.002);
    let y = demo_positions(&t);
    let mut dmp = PositionDmp::new(config(Formulation::Global));
    dmp.fit(&t, &flat(&y), None, None, None).unwrap();
    let (s, g) = (Vector3::new(0.0, 0.0, 0.0), Vector3::new(0.3, -0.2, 0.4));
    // critically damped (alpha_z = 4 beta_z): forward Euler is stable up to dt = 4 tau / alpha_z
    let tau = 0.05;
    let limit = 4.0 * tau / ALPHA_Z;
    let opts = ExecOptions {
        tau: Some(tau),
        duration: Some(0.5),
        ..ExecOptions::default()
    };
    let with_dt = |dt: f64, o: &ExecOptions| ExecOptions { dt, ..o.clone() };
    let err = dmp
        .rollout(s.as_slice(), g.as_slice(), &with_dt(1.5 * limit, &opts))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("would diverge") && err.contains("dt <="),
        "{err}"
    );
    let ok = dmp
        .rollout(s.as_slice(), g.as_slice(), &with_dt(0.99 * limit, &opts))
        .unwrap();
    assert!(ok.pos.iter().all(|v| v.is_finite()));
    let mut run = dmp.start(s.as_slice(), g.as_slice(), &opts).unwrap();
    assert!(run.step(1.5 * limit).is_err());
    run.step(0.5 * limit).unwrap();
    let rk4 = ExecOptions {
        integrator: Integrator::Rk4,
        ..opts.clone()
    };
    // RK4 is stable to |hμ| ≈ 2.79 on the negative real axis, Euler to 2
    assert!(
        dmp.rollout(s.as_slice(), g.as_slice(), &with_dt(1.3 * limit, &rk4))
            .is_ok(),
        "RK4 reaches further"
    );
    assert!(dmp
        .rollout(s.as_slice(), g.as_slice(), &with_dt(1.3 * limit, &opts))
        .is_err());
}
