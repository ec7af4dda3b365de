//! DMPs of any dimension: the generalisation identities in Rⁿ, a 3-D `Dmp<Dyn>` equal to a
//! `PositionDmp` bit for bit, and the refusals that are specific to the dimension.

use dmpkit_core::{
    free_rotation_nd, phase_decay, DmpConfig, DynDmp, ExecOptions, Formulation, InitialVelocity,
    Integrator, PositionDmp, RotationSpec,
};
use nalgebra::{DMatrix, DVector, Vector3};

/// Round-off of ~1500 integration steps on O(1) states, relative to the motion's size.
const IDENTITY_TOL: f64 = 1e-9;
const ALPHA_Z: f64 = 40.0;
const BETA_Z: f64 = 10.0;
const ALPHA_X: f64 = 4.61;
const DT: f64 = 0.002;

fn config(f: Formulation) -> DmpConfig {
    DmpConfig::builder()
        .n_kernels(30)
        .gains(ALPHA_Z, BETA_Z)
        .alpha_x(ALPHA_X)
        .formulation(f)
        .build()
        .unwrap()
}

/// `T` samples of a smooth `d`-dimensional motion whose start and goal differ in every
/// coordinate, `(T, d)` row-major.
fn demo(d: usize, n: usize) -> (Vec<f64>, Vec<f64>) {
    let t: Vec<f64> = (0..n).map(|k| k as f64 * DT).collect();
    let tf = t[n - 1];
    let y = t
        .iter()
        .flat_map(|&s| {
            let u = s / tf;
            let m = u * u * u * (10.0 - 15.0 * u + 6.0 * u * u);
            (0..d).map(move |j| {
                let j = j as f64;
                0.1 * j - 0.2 + (0.3 + 0.1 * j) * m + 0.08 * ((1.0 + j) * 2.0 * m).sin()
            })
        })
        .collect();
    (t, y)
}

/// `u` of the bio identity: `τ²ü + α_zτu̇ + α_zβ_z u = α_zβ_z x`, `u(0) = 1`, same scheme.
fn bio_u(integrator: Integrator, tau: f64, steps: usize) -> Vec<f64> {
    let ab = ALPHA_Z * BETA_Z;
    let rhs = |u: f64, v: f64, x: f64| ALPHA_Z * (BETA_Z * (0.0 - u) - v) + ab * x;
    let (mut u, mut v, mut x) = (1.0, 0.0, 1.0);
    let h = DT / tau;
    let mut out = Vec::with_capacity(steps + 1);
    for _ in 0..=steps {
        out.push(u);
        let x1 = x * phase_decay(ALPHA_X, DT, tau);
        match integrator {
            Integrator::Euler => {
                let r = rhs(u, v, x);
                u += v * h;
                v += r * h;
            }
            Integrator::Rk4 => {
                let xh = x * phase_decay(ALPHA_X, 0.5 * DT, tau);
                let r1 = rhs(u, v, x);
                let (u2, v2) = (u + v * 0.5 * h, v + r1 * 0.5 * h);
                let r2 = rhs(u2, v2, xh);
                let (u3, v3) = (u + v2 * 0.5 * h, v + r2 * 0.5 * h);
                let r3 = rhs(u3, v3, xh);
                let (u4, v4) = (u + v3 * h, v + r3 * h);
                let r4 = rhs(u4, v4, x1);
                u += (v + 2.0 * v2 + 2.0 * v3 + v4) * h / 6.0;
                v += (r1 + 2.0 * r2 + 2.0 * r3 + r4) * h / 6.0;
            }
        }
        x = x1;
    }
    out
}

#[test]
fn generalisation_identities_hold_in_any_dimension() {
    for d in [1, 2, 5, 7] {
        let (t, y) = demo(d, 1001);
        let (y0d, gd) = (&y[..d], &y[y.len() - d..]);
        let start: Vec<f64> = (0..d).map(|j| 0.05 * j as f64 - 0.1).collect();
        let goal: Vec<f64> = (0..d)
            .map(|j| 0.4 - 0.07 * j as f64 + if j % 2 == 0 { 0.3 } else { -0.5 })
            .collect();
        let tau = 2.5;
        for f in [Formulation::Original, Formulation::Bio, Formulation::Global] {
            let mut dmp = DynDmp::new(config(f));
            dmp.fit(&t, &y, None, None, None).unwrap();
            for integrator in [Integrator::Euler, Integrator::Rk4] {
                for iv in [InitialVelocity::Zero, InitialVelocity::Demo] {
                    let opts = ExecOptions {
                        tau: Some(tau),
                        dt: DT,
                        integrator,
                        initial_velocity: iv,
                        ..ExecOptions::default()
                    };
                    let r = dmp.rollout(y0d, gd, &opts).unwrap().pos;
                    let p = dmp.rollout(&start, &goal, &opts).unwrap().pos;
                    let (s, g) = (
                        DVector::from_row_slice(&start),
                        DVector::from_row_slice(&goal),
                    );
                    let (a, b) = (DVector::from_row_slice(y0d), DVector::from_row_slice(gd));
                    let u = bio_u(integrator, tau, r.len() / d - 1);
                    // s_g R_g of math.md §3 (free rotation, math.md §5), from the public R_g
                    let (dd, dn) = (&b - &a, &g - &s);
                    let mut rg = DMatrix::zeros(d, d);
                    free_rotation_nd(&dd.normalize(), &dn.normalize(), &mut rg);
                    let m = rg * (dn.norm() / dd.norm());
                    let mut dev = 0.0f64;
                    for (k, (rk, pk)) in r.chunks(d).zip(p.chunks(d)).enumerate() {
                        let rk = DVector::from_row_slice(rk);
                        let predicted = match f {
                            Formulation::Global => &s + &m * (&rk - &a),
                            Formulation::Original => {
                                let ratio = (&g - &s).component_div(&(&b - &a));
                                &s + ratio.component_mul(&(&rk - &a))
                            }
                            Formulation::Bio => &rk + (&g - &b) - ((&g - &s) - (&b - &a)) * u[k],
                        };
                        dev = dev.max((predicted - DVector::from_row_slice(pk)).norm());
                    }
                    assert!(
                        dev < IDENTITY_TOL,
                        "D={d} {f:?} {integrator:?} {iv:?}: {dev:e}"
                    );
                }
            }
        }
    }
}

#[test]
fn a_three_dimensional_dmp_equals_a_position_dmp_bit_for_bit() {
    let (t, y) = demo(3, 1201);
    let (s, g) = ([0.1, -0.2, 0.3], [0.5, 0.4, -0.1]);
    let starts = [0.1, -0.2, 0.3, 0.0, 0.0, 0.0];
    let goals = [0.5, 0.4, -0.1, -0.3, 0.2, 0.6];
    for f in [Formulation::Original, Formulation::Bio, Formulation::Global] {
        let mut pos = PositionDmp::new(config(f));
        let mut any = DynDmp::new(config(f));
        pos.fit(&t, &y, None, None, None).unwrap();
        any.fit(&t, &y, None, None, None).unwrap();
        assert_eq!(
            pos.fitted().unwrap().sys.weights.as_slice(),
            any.fitted().unwrap().sys.weights.as_slice()
        );
        for rotation in [
            RotationSpec::Free,
            RotationSpec::Workbench {
                normal: Vector3::z(),
            },
        ] {
            for integrator in [Integrator::Euler, Integrator::Rk4] {
                let opts = ExecOptions {
                    dt: DT,
                    integrator,
                    rotation: rotation.clone(),
                    ..ExecOptions::default()
                };
                let a = pos.rollout(&s, &g, &opts).unwrap();
                let b = any.rollout(&s, &g, &opts).unwrap();
                assert_eq!(a, b, "{f:?} {rotation:?} {integrator:?}");
                let ba = pos.rollout_batch(&starts, &goals, &opts).unwrap();
                let bb = any.rollout_batch(&starts, &goals, &opts).unwrap();
                assert_eq!(ba, bb);
                assert_eq!(&ba.pos[..a.pos.len()], &a.pos[..]);
                let (mut ra, mut rb) = (
                    pos.start(&s, &g, &opts).unwrap(),
                    any.start(&s, &g, &opts).unwrap(),
                );
                let (mut oa, mut ob) = ([0.0; 10], [0.0; 10]);
                for k in 0..200 {
                    if k == 100 {
                        ra.set_goal(&[0.2, 0.2, 0.2]).unwrap();
                        rb.set_goal(&[0.2, 0.2, 0.2]).unwrap();
                    }
                    ra.step(DT).unwrap();
                    rb.step(DT).unwrap();
                    ra.write_state(&mut oa);
                    rb.write_state(&mut ob);
                    assert_eq!(oa, ob);
                }
            }
        }
    }
}

#[test]
fn dimension_specific_refusals() {
    let (t, y) = demo(2, 301);
    let mut dmp = DynDmp::new(config(Formulation::Global));
    // (T, D) with T·D values: 2 values per sample here; 601 values fit no whole sample count
    assert!(dmp.fit(&t, &y[..601], None, None, None).is_err());
    dmp.fit(&t, &y, None, None, None).unwrap();
    assert_eq!(dmp.dims(), Some(2));
    let o = ExecOptions {
        dt: DT,
        ..ExecOptions::default()
    };
    let e = dmp.rollout(&[0.0; 3], &[1.0, 1.0], &o).unwrap_err();
    assert!(e.to_string().contains("expected shape (2,)"), "{e}");
    let e = dmp.rollout_batch(&[0.0; 4], &[1.0; 6], &o).unwrap_err();
    assert!(e.to_string().contains("goal"), "{e}");
    let wb = ExecOptions {
        rotation: RotationSpec::Workbench {
            normal: Vector3::z(),
        },
        ..o.clone()
    };
    let e = dmp.rollout(&[0.0, 0.0], &[1.0, 1.0], &wb).unwrap_err();
    assert!(e.to_string().contains("3-D modes"), "{e}");
    let custom = ExecOptions {
        rotation: RotationSpec::Custom(DMatrix::identity(3, 3)),
        ..o.clone()
    };
    assert!(dmp.rollout(&[0.0, 0.0], &[1.0, 1.0], &custom).is_err());
    // a position DMP is 3-D
    let mut pos = PositionDmp::new(config(Formulation::Global));
    let e = pos.fit(&t, &y, None, None, None).unwrap_err();
    assert!(e.to_string().contains("(T, 3)"), "{e}");
}

#[test]
fn global_in_one_dimension_equals_original() {
    let (t, y) = demo(1, 801);
    let mut g = DynDmp::new(config(Formulation::Global));
    let mut o = DynDmp::new(config(Formulation::Original));
    g.fit(&t, &y, None, None, None).unwrap();
    o.fit(&t, &y, None, None, None).unwrap();
    let opts = ExecOptions {
        dt: DT,
        ..ExecOptions::default()
    };
    // same direction and reversed direction (R_g = -1, the only scalar map)
    for (s, e) in [([0.0], [2.0]), ([1.0], [-1.5])] {
        let a = g.rollout(&s, &e, &opts).unwrap().pos;
        let b = o.rollout(&s, &e, &opts).unwrap().pos;
        let dev = a
            .iter()
            .zip(&b)
            .fold(0.0f64, |m, (p, q)| m.max((p - q).abs()));
        assert!(dev < IDENTITY_TOL, "{dev:e}");
    }
}
