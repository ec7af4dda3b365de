//! Closed-loop runners (math.md §11): fit a small model (3-D position, N-D point, orientation or
//! Cartesian, picked by a byte), start a runner with arbitrary but bounded options (formulation,
//! integrator, τ, phase stopping, goal filter, up to three obstacles with arbitrary γ/β, `R_g`
//! modes, branch), then apply up to [`MAX_OPS`] operations decoded from the input: open-loop
//! steps and closed-loop steps with arbitrary `dt` (0, negative, NaN, inf, huge, subnormal, or
//! stable ones, repeated as a control loop repeats its period) and arbitrary feedback (measured
//! state, velocity, the robot's actual state, coupling; NaN, inf, huge, subnormal values and
//! wrong lengths), goal changes to arbitrary goals, and state reads.
//!
//! The contract asserted (a violation panics, which libFuzzer reports):
//! - nothing panics, whatever the input (an `Err` is a valid answer);
//! - after the start and after every `Ok` operation, everything the runner reports is finite
//!   (position, velocity, acceleration; quaternion, ω, ω̇, `e_Q`; phase; time) and its output
//!   quaternion has unit norm within 1e-9;
//! - the phase is in [0, 1] and never grows; an `Ok` step advances the time by exactly `dt`;
//!   a Cartesian runner's two parts share one phase and one time;
//! - an `Err` leaves everything the runner reports bit for bit as it was, and the runner
//!   behaves afterwards exactly as a copy taken before the failed call (one probe step on both);
//! - `write_state` agrees bit for bit with the accessors;
//! - a closed-loop step fed the runner's own state (and its own position as the robot's) is
//!   the open-loop step, bit for bit (math.md §11; documented in `closed_loop.rs`).
#![no_main]

use std::sync::Arc;

use arbitrary::Unstructured;
use dmpkit_core::{
    quat_exp, Alloc, Branch, CartesianDmp, CartesianFeedback, CartesianRunner, DefaultAllocator,
    Dim, DmpConfig, DmpError, Dmp, DynDmp, ExecOptions, Formulation, InitialVelocity, Integrator,
    Obstacles, OrientationDmp, OrientationRunner, PositionDmp, Quat, Runner, TrainMethod,
};
use dmpkit_fuzz::{rotation, stat, tr, Gen, FORMULATIONS};
use libfuzzer_sys::fuzz_target;
use nalgebra::Vector3;

/// Most operations one input applies (keeps exec/s high).
const MAX_OPS: usize = 200;

fuzz_target!(|data: &[u8]| {
    stat("input");
    let mut u = Unstructured::new(data);
    run(&mut Gen::new(&mut u));
});

type Res = dmpkit_core::Result<()>;

/// Bit patterns of `vals`, appended to `out`.
fn bits(out: &mut Vec<u64>, vals: &[f64]) {
    out.extend(vals.iter().map(|v| v.to_bits()));
}

#[track_caller]
fn assert_finite(what: &str, vals: &[f64], ctx: &str) {
    if let Some(k) = vals.iter().position(|v| !v.is_finite()) {
        panic!("{ctx}: {what}[{k}] = {} is not finite (all: {vals:?})", vals[k]);
    }
}

#[track_caller]
fn assert_phase(x: f64, ctx: &str) {
    assert!((0.0..=1.0).contains(&x), "{ctx}: phase {x} outside [0, 1]");
}

#[track_caller]
fn assert_unit(q: &[f64; 4], ctx: &str) {
    let n = q.iter().map(|c| c * c).sum::<f64>().sqrt();
    assert!((n - 1.0).abs() <= 1e-9, "{ctx}: output quaternion {q:?} has norm {n}");
}

/// Values that break things, for feedback components.
const NASTY: [f64; 14] = [
    f64::NAN,
    f64::INFINITY,
    f64::NEG_INFINITY,
    f64::MAX,
    f64::MIN,
    1e300,
    -1e300,
    1e154,
    5e-324,
    f64::MIN_POSITIVE,
    -0.0,
    1e-300,
    1e15,
    -1e8,
];

fn any_f64(g: &mut Gen) -> f64 {
    match g.int(0, 7) {
        0 => NASTY[g.usize(0, NASTY.len() - 1)],
        1 => f64::from_bits(g.u.arbitrary::<u64>().unwrap_or(0)),
        _ => g.num(),
    }
}

/// A log-uniform number on `[lo, hi]`.
fn log_uniform(g: &mut Gen, lo: f64, hi: f64) -> f64 {
    let s = g.u.arbitrary::<u16>().unwrap_or(0) as f64 / 65535.0;
    lo * (hi / lo).powf(s)
}

/// A feedback vector for a value whose own value is `own` (length `d`): none, the own one, the
/// own one moved a little or a lot, arbitrary values, nasty values, or a wrong length.
fn fb_vec(g: &mut Gen, own: &[f64]) -> Option<Vec<f64>> {
    let d = own.len();
    match g.int(0, 9) {
        0..=3 => None,
        4 => Some(own.to_vec()),
        5 => {
            let s = [1e-9, 1e-3, 0.1, 1.0, 1e3][g.usize(0, 4)];
            Some(own.iter().map(|v| v + s * g.int(-100, 100) as f64 / 100.0).collect())
        }
        6 => Some((0..d).map(|_| g.num()).collect()),
        7 => Some((0..d).map(|_| any_f64(g)).collect()),
        8 => {
            // one nasty component among the own values
            let mut v = own.to_vec();
            if d > 0 {
                let k = g.usize(0, d - 1);
                v[k] = NASTY[g.usize(0, NASTY.len() - 1)];
            }
            Some(v)
        }
        _ => {
            let n = g.usize(0, 2 * d + 1);
            Some((0..n).map(|_| any_f64(g)).collect())
        }
    }
}

/// A coupling term of length `d`: none, zero, moderate, arbitrary, nasty, or a wrong length.
fn fb_coupling(g: &mut Gen, d: usize) -> Option<Vec<f64>> {
    match g.int(0, 7) {
        0..=2 => None,
        3 => Some(vec![0.0; d]),
        4 | 5 => Some((0..d).map(|_| g.num()).collect()),
        6 => Some((0..d).map(|_| any_f64(g)).collect()),
        _ => {
            let n = g.usize(0, 2 * d + 1);
            Some((0..n).map(|_| any_f64(g)).collect())
        }
    }
}

/// A measured or actual quaternion relative to the runner's own `q`: none, own, flipped, turned
/// a little, scaled off unit norm, a drawn rotation, or arbitrary components.
fn fb_quat(g: &mut Gen, own: [f64; 4]) -> Option<[f64; 4]> {
    match g.int(0, 9) {
        0..=3 => None,
        4 => Some(own),
        5 => Some(own.map(|c| -c)),
        6 => {
            let s = [1e-9, 1e-3, 0.1, 1.0, 3.0][g.usize(0, 4)];
            let r = Vector3::new(
                g.int(-100, 100) as f64,
                g.int(-100, 100) as f64,
                g.int(-100, 100) as f64,
            ) * (s / 100.0);
            Some((quat_exp(r) * Quat::from_array(own)).to_array())
        }
        7 => {
            let s = NASTY[g.usize(0, NASTY.len() - 1)];
            Some(own.map(|c| c * s))
        }
        8 => Some(g.quat()),
        _ => Some([any_f64(g), any_f64(g), any_f64(g), any_f64(g)]),
    }
}

fn fb_omega(g: &mut Gen, own: [f64; 3]) -> Option<[f64; 3]> {
    match g.int(0, 6) {
        0..=2 => None,
        3 => Some(own),
        4 => Some([g.num(), g.num(), g.num()]),
        5 => Some([any_f64(g), any_f64(g), any_f64(g)]),
        _ => {
            let s = [1e-9, 1e-3, 1.0][g.usize(0, 2)];
            Some(own.map(|w| w + s * g.int(-100, 100) as f64 / 100.0))
        }
    }
}

/// The step sizes of one input: a stable one (`h α_z ≤ 1`, also inside RK4's region), the last
/// one used (a control loop's fixed period), or a bad one.
struct Dts {
    /// `τ/α_z`: `dt = u·unit` with `u ≤ 1` is a stable Euler step for `β_z ≤ α_z/4`.
    unit: f64,
    last: f64,
}

impl Dts {
    fn pick(&mut self, g: &mut Gen) -> f64 {
        let dt = match g.int(0, 19) {
            0..=5 => self.last,
            6..=11 => self.unit * g.usize(1, 1000) as f64 / 1000.0,
            12 => self.unit * log_uniform(g, 1e-6, 1e-2),
            13 => [0.0, -0.0, f64::NAN, f64::INFINITY, f64::NEG_INFINITY][g.usize(0, 4)],
            14 => -self.unit * g.usize(1, 1000) as f64 / 1000.0,
            15 => [f64::MAX, 1e300, 1e30, 1e6][g.usize(0, 3)],
            16 => [5e-324, f64::MIN_POSITIVE, 1e-300, 1e-200][g.usize(0, 3)],
            17 => self.unit * log_uniform(g, 1.0, 1e3), // around and past the stability bound
            18 => g.num(),
            _ => any_f64(g),
        };
        self.last = dt;
        dt
    }
}

/// What the harness does with any runner kind.
trait Subject: Clone {
    /// The bit patterns of everything the runner reports.
    fn snapshot(&self) -> Vec<u64>;
    /// Asserts the outputs finite, the quaternion unit, the phase in [0, 1], and the accessors
    /// consistent with `write_state`.
    fn check(&self, ctx: &str);
    fn phase(&self) -> f64;
    fn time(&self) -> f64;
    fn tau(&self) -> f64;
    fn step(&mut self, dt: f64) -> Res;
    /// A closed-loop step with feedback drawn from `g`.
    fn step_fed(&mut self, g: &mut Gen, dt: f64) -> Res;
    /// A closed-loop step fed the runner's own state (the open-loop step, bit for bit).
    fn step_own(&mut self, dt: f64) -> Res;
    /// A goal change to a goal drawn from `g`.
    fn set_goal(&mut self, g: &mut Gen) -> Res;
}

/// A point runner (3-D or N-D) with the points it was started with.
#[derive(Clone)]
struct Point<D: Dim>
where
    DefaultAllocator: Alloc<D>,
{
    r: Runner<D>,
    start: Vec<f64>,
    demo_goal: Vec<f64>,
}

/// A goal for a point runner: the own one moved, the start (degenerate under `global`), the
/// demo's, arbitrary or nasty values, a wrong length.
fn point_goal(g: &mut Gen, goal: &[f64], start: &[f64], demo_goal: &[f64]) -> Vec<f64> {
    let d = goal.len();
    match g.int(0, 9) {
        0..=2 => {
            let s = [1e-6, 1e-2, 0.3, 3.0][g.usize(0, 3)];
            goal.iter()
                .map(|v| v + s * g.int(-100, 100) as f64 / 100.0)
                .collect()
        }
        3 => start.to_vec(),
        4 => demo_goal.to_vec(),
        5 => {
            // the start in all but one coordinate (degenerate for `original`)
            let mut v = start.to_vec();
            if d > 0 {
                let k = g.usize(0, d - 1);
                v[k] = goal[k];
            }
            v
        }
        6 => (0..d).map(|_| g.num()).collect(),
        7 => (0..d).map(|_| any_f64(g)).collect(),
        8 => goal.iter().map(|v| v * 1e150).collect(),
        _ => {
            let n = g.usize(0, 2 * d + 1);
            (0..n).map(|_| g.num()).collect()
        }
    }
}

impl<D: Dim> Point<D>
where
    DefaultAllocator: Alloc<D>,
{
    fn outputs(&self) -> Vec<f64> {
        let mut v = self.r.pos().as_slice().to_vec();
        v.extend_from_slice(self.r.vel().as_slice());
        v.extend_from_slice(self.r.acc().as_slice());
        v
    }
}

impl<D: Dim> Subject for Point<D>
where
    DefaultAllocator: Alloc<D>,
{
    fn snapshot(&self) -> Vec<u64> {
        let r = &self.r;
        let mut s = Vec::new();
        bits(&mut s, &self.outputs());
        bits(&mut s, &[r.phase(), r.time(), r.tau()]);
        bits(&mut s, r.goal().as_slice());
        bits(&mut s, r.current_goal().as_slice());
        s
    }

    fn check(&self, ctx: &str) {
        let r = &self.r;
        let d = r.dims();
        let out = self.outputs();
        assert_finite("pos/vel/acc", &out, ctx);
        assert_finite("phase/time", &[r.phase(), r.time()], ctx);
        assert_phase(r.phase(), ctx);
        assert_finite("goal", r.goal().as_slice(), ctx);
        assert_finite("current_goal", r.current_goal().as_slice(), ctx);
        let mut st = vec![0.0; 3 * d + 1];
        r.write_state(&mut st);
        let mut want = Vec::new();
        bits(&mut want, &out);
        bits(&mut want, &[r.phase()]);
        let mut got = Vec::new();
        bits(&mut got, &st);
        assert_eq!(got, want, "{ctx}: write_state {st:?} differs from the accessors");
    }

    fn phase(&self) -> f64 {
        self.r.phase()
    }
    fn time(&self) -> f64 {
        self.r.time()
    }
    fn tau(&self) -> f64 {
        self.r.tau()
    }

    fn step(&mut self, dt: f64) -> Res {
        self.r.step(dt)
    }

    fn step_fed(&mut self, g: &mut Gen, dt: f64) -> Res {
        let (pos, vel) = (self.r.pos().as_slice().to_vec(), self.r.vel());
        let y = fb_vec(g, &pos);
        let yd = fb_vec(g, vel.as_slice());
        let actual = fb_vec(g, &pos);
        let coupling = fb_coupling(g, self.r.dims());
        tr!("  step_with dt={dt:e} y={y:?} yd={yd:?} actual={actual:?} coupling={coupling:?}");
        self.r.step_with(
            dt,
            y.as_deref(),
            yd.as_deref(),
            actual.as_deref(),
            coupling.as_deref(),
        )
    }

    fn step_own(&mut self, dt: f64) -> Res {
        let (pos, vel) = (*self.r.pos(), self.r.vel());
        self.r.step_with(
            dt,
            Some(pos.as_slice()),
            Some(vel.as_slice()),
            Some(pos.as_slice()),
            None,
        )
    }

    fn set_goal(&mut self, g: &mut Gen) -> Res {
        let goal = point_goal(g, self.r.goal().as_slice(), &self.start, &self.demo_goal);
        tr!("  set_goal {goal:?}");
        self.r.set_goal(&goal)
    }
}

/// An orientation runner with the quaternions it was started with.
#[derive(Clone)]
struct Orient {
    r: OrientationRunner,
    q0: [f64; 4],
    demo_goal: [f64; 4],
}

/// A goal quaternion: the own one turned, the start (degenerate under `global`), the demo's,
/// flipped, a drawn one, arbitrary components.
fn quat_goal(g: &mut Gen, goal: [f64; 4], q0: [f64; 4], demo_goal: [f64; 4]) -> [f64; 4] {
    match g.int(0, 7) {
        0..=2 => {
            let s = [1e-9, 1e-3, 0.3, 3.0][g.usize(0, 3)];
            let r = Vector3::new(
                g.int(-100, 100) as f64,
                g.int(-100, 100) as f64,
                g.int(-100, 100) as f64,
            ) * (s / 100.0);
            (quat_exp(r) * Quat::from_array(goal)).to_array()
        }
        3 => q0,
        4 => demo_goal,
        5 => goal.map(|c| -c),
        6 => g.quat(),
        _ => [any_f64(g), any_f64(g), any_f64(g), any_f64(g)],
    }
}

fn orientation_outputs(r: &OrientationRunner) -> ([f64; 4], Vec<f64>) {
    let (q, w, wd) = r.sample();
    let mut v = w.as_slice().to_vec();
    v.extend_from_slice(wd.as_slice());
    v.extend_from_slice(r.error().as_slice());
    (q.to_array(), v)
}

fn orientation_snapshot(r: &OrientationRunner, s: &mut Vec<u64>) {
    let (q, v) = orientation_outputs(r);
    bits(s, &q);
    bits(s, &v);
    bits(s, &[r.phase(), r.time(), r.tau()]);
    bits(s, &r.goal().to_array());
    bits(s, &r.current_goal().to_array());
}

fn orientation_check(r: &OrientationRunner, ctx: &str) {
    let (q, v) = orientation_outputs(r);
    assert_finite("quat", &q, ctx);
    assert_unit(&q, ctx);
    assert_finite("omega/omega_dot/error", &v, ctx);
    assert_finite("phase/time", &[r.phase(), r.time()], ctx);
    assert_phase(r.phase(), ctx);
    assert_finite("goal", &r.goal().to_array(), ctx);
    assert_finite("current_goal", &r.current_goal().to_array(), ctx);
    let mut st = [0.0; 11];
    r.write_state(&mut st);
    let mut want = Vec::new();
    bits(&mut want, &q);
    bits(&mut want, &v[..6]);
    bits(&mut want, &[r.phase()]);
    let mut got = Vec::new();
    bits(&mut got, &st);
    assert_eq!(got, want, "{ctx}: write_state {st:?} differs from the accessors");
}

impl Subject for Orient {
    fn snapshot(&self) -> Vec<u64> {
        let mut s = Vec::new();
        orientation_snapshot(&self.r, &mut s);
        s
    }
    fn check(&self, ctx: &str) {
        orientation_check(&self.r, ctx);
    }
    fn phase(&self) -> f64 {
        self.r.phase()
    }
    fn time(&self) -> f64 {
        self.r.time()
    }
    fn tau(&self) -> f64 {
        self.r.tau()
    }
    fn step(&mut self, dt: f64) -> Res {
        self.r.step(dt)
    }

    fn step_fed(&mut self, g: &mut Gen, dt: f64) -> Res {
        let (q, w, _) = self.r.sample();
        let q = q.to_array();
        let qm = fb_quat(g, q);
        let omega = fb_omega(g, [w.x, w.y, w.z]);
        let actual_q = fb_quat(g, q);
        let coupling = fb_coupling(g, 3);
        tr!("  step_with dt={dt:e} q={qm:?} omega={omega:?} actual_q={actual_q:?} coupling={coupling:?}");
        self.r
            .step_with(dt, qm, omega, actual_q, coupling.as_deref())
    }

    fn step_own(&mut self, dt: f64) -> Res {
        let (q, w, _) = self.r.sample();
        let q = q.to_array();
        self.r.step_with(dt, Some(q), Some([w.x, w.y, w.z]), Some(q), None)
    }

    fn set_goal(&mut self, g: &mut Gen) -> Res {
        let qg = quat_goal(g, self.r.goal().to_array(), self.q0, self.demo_goal);
        tr!("  set_goal {qg:?}");
        self.r.set_goal(qg)
    }
}

/// A Cartesian runner with the poses it was started with.
#[derive(Clone)]
struct Cart {
    r: CartesianRunner,
    start: Vec<f64>,
    demo_goal: Vec<f64>,
    q0: [f64; 4],
    demo_qg: [f64; 4],
}

impl Cart {
    fn point(&self) -> Point<dmpkit_core::U3> {
        Point {
            r: self.r.position.clone(),
            start: self.start.clone(),
            demo_goal: self.demo_goal.clone(),
        }
    }
}

impl Subject for Cart {
    fn snapshot(&self) -> Vec<u64> {
        let mut s = self.point().snapshot();
        orientation_snapshot(&self.r.orientation, &mut s);
        s
    }

    fn check(&self, ctx: &str) {
        let (p, o) = (&self.r.position, &self.r.orientation);
        self.point().check(ctx);
        orientation_check(o, ctx);
        assert_eq!(
            p.phase().to_bits(),
            o.phase().to_bits(),
            "{ctx}: the parts' phases differ: {} vs {}",
            p.phase(),
            o.phase()
        );
        assert_eq!(
            p.time().to_bits(),
            o.time().to_bits(),
            "{ctx}: the parts' times differ: {} vs {}",
            p.time(),
            o.time()
        );
        let mut st = [0.0; 20];
        self.r.write_state(&mut st);
        let (mut ps, mut os) = ([0.0; 10], [0.0; 11]);
        p.write_state(&mut ps);
        o.write_state(&mut os);
        let mut want = Vec::new();
        bits(&mut want, &ps[..9]);
        bits(&mut want, &os);
        let mut got = Vec::new();
        bits(&mut got, &st);
        assert_eq!(got, want, "{ctx}: Cartesian write_state {st:?} differs from its parts'");
        assert_eq!(
            self.r.pos().as_slice().iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            p.pos().as_slice().iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
        );
    }

    fn phase(&self) -> f64 {
        self.r.position.phase()
    }
    fn time(&self) -> f64 {
        self.r.position.time()
    }
    fn tau(&self) -> f64 {
        self.r.position.tau()
    }
    fn step(&mut self, dt: f64) -> Res {
        self.r.step(dt)
    }

    fn step_fed(&mut self, g: &mut Gen, dt: f64) -> Res {
        let (p, o) = (&self.r.position, &self.r.orientation);
        let (pos, vel) = (p.pos().as_slice().to_vec(), p.vel());
        let (q, w, _) = o.sample();
        let q = q.to_array();
        let y = fb_vec(g, &pos);
        let yd = fb_vec(g, vel.as_slice());
        let qm = fb_quat(g, q);
        let omega = fb_omega(g, [w.x, w.y, w.z]);
        let actual = fb_vec(g, &pos);
        let actual_q = fb_quat(g, q);
        let coupling = fb_coupling(g, 6);
        let fb = CartesianFeedback {
            y: y.as_deref(),
            yd: yd.as_deref(),
            q: qm,
            omega,
            actual: actual.as_deref(),
            actual_q,
            coupling: coupling.as_deref(),
        };
        tr!("  step_with dt={dt:e} {fb:?}");
        self.r.step_with(dt, &fb)
    }

    fn step_own(&mut self, dt: f64) -> Res {
        let (p, o) = (&self.r.position, &self.r.orientation);
        let (pos, vel) = (*p.pos(), p.vel());
        let (q, w, _) = o.sample();
        let q = q.to_array();
        let fb = CartesianFeedback {
            y: Some(pos.as_slice()),
            yd: Some(vel.as_slice()),
            q: Some(q),
            omega: Some([w.x, w.y, w.z]),
            actual: Some(pos.as_slice()),
            actual_q: Some(q),
            coupling: None,
        };
        self.r.step_with(dt, &fb)
    }

    fn set_goal(&mut self, g: &mut Gen) -> Res {
        let goal = point_goal(
            g,
            self.r.position.goal().as_slice(),
            &self.start,
            &self.demo_goal,
        );
        let qg = quat_goal(
            g,
            self.r.orientation.goal().to_array(),
            self.q0,
            self.demo_qg,
        );
        tr!("  set_goal {goal:?} {qg:?}");
        self.r.set_goal(&goal, qg)
    }
}

/// Asserts that a failed call changed nothing: what the runner reports is as it was, and one
/// probe step on it and on the copy `before` gives the same answer and the same state.
fn check_unchanged<S: Subject>(before: &S, after: &S, e: &DmpError, probe_dt: f64, ctx: &str) {
    let (a, b) = (before.snapshot(), after.snapshot());
    assert!(
        a == b,
        "{ctx}: a refused call ({e}) changed the runner's outputs:\nbefore {a:x?}\nafter  {b:x?}"
    );
    let (mut x, mut y) = (before.clone(), after.clone());
    let (rx, ry) = (x.step(probe_dt), y.step(probe_dt));
    assert_eq!(
        format!("{rx:?}"),
        format!("{ry:?}"),
        "{ctx}: after a refused call ({e}), a probe step of {probe_dt:e} answers otherwise than \
         on a copy taken before it"
    );
    assert!(
        x.snapshot() == y.snapshot(),
        "{ctx}: after a refused call ({e}), a probe step of {probe_dt:e} gives another state \
         than on a copy taken before it"
    );
}

/// Asserts what an `Ok` step of `dt` must give.
fn check_step_ok<S: Subject>(before: &S, after: &S, dt: f64, ctx: &str) {
    after.check(ctx);
    let (x0, x1) = (before.phase(), after.phase());
    assert!(x1 <= x0, "{ctx}: the phase grew from {x0} to {x1}");
    let t = before.time() + dt;
    assert_eq!(
        after.time().to_bits(),
        t.to_bits(),
        "{ctx}: time {} after a step of {dt:e} from {}",
        after.time(),
        before.time()
    );
}

/// Runs the operations on `r`.
fn drive<S: Subject>(g: &mut Gen, mut r: S, alpha_z: f64) {
    r.check("start");
    let unit = r.tau() / alpha_z;
    let mut dts = Dts {
        unit,
        last: unit * 0.1,
    };
    let probe = unit * 0.01;
    let ops = g.usize(1, MAX_OPS);
    for k in 0..ops {
        if g.u.is_empty() {
            break;
        }
        let op = g.int(0, 15);
        let before = r.clone();
        let ctx = format!("op {k} ({op})");
        match op {
            0..=4 => {
                let dt = dts.pick(g);
                tr!("{ctx}: step dt={dt:e}");
                let res = r.step(dt);
                tr!("  -> {res:?}");
                match res {
                    Ok(()) => {
                        stat("step ok");
                        check_step_ok(&before, &r, dt, &ctx);
                    }
                    Err(e) => check_unchanged(&before, &r, &e, probe, &ctx),
                }
            }
            5..=10 => {
                let dt = dts.pick(g);
                tr!("{ctx}: step_fed");
                let res = r.step_fed(g, dt);
                tr!("  -> {res:?}");
                match res {
                    Ok(()) => {
                        stat("step_with ok");
                        check_step_ok(&before, &r, dt, &ctx);
                    }
                    Err(e) => {
                        stat("step_with err");
                        check_unchanged(&before, &r, &e, probe, &ctx);
                    }
                }
            }
            11 => {
                // the own state fed back is the open-loop step
                let dt = dts.pick(g);
                tr!("{ctx}: step_own dt={dt:e}");
                let mut open = r.clone();
                let res = r.step_own(dt);
                let res_open = open.step(dt);
                tr!("  -> {res:?} (open loop: {res_open:?})");
                assert_eq!(
                    format!("{res:?}"),
                    format!("{res_open:?}"),
                    "{ctx}: fed its own state, a step of {dt:e} answers otherwise than open loop"
                );
                assert!(
                    r.snapshot() == open.snapshot(),
                    "{ctx}: fed its own state, a step of {dt:e} differs from the open-loop step"
                );
                match res {
                    Ok(()) => {
                        stat("step_own ok");
                        check_step_ok(&before, &r, dt, &ctx);
                    }
                    Err(e) => check_unchanged(&before, &r, &e, probe, &ctx),
                }
            }
            12..=14 => {
                tr!("{ctx}: set_goal");
                let res = r.set_goal(g);
                tr!("  -> {res:?}");
                match res {
                    Ok(()) => {
                        stat("set_goal ok");
                        r.check(&ctx);
                        assert_eq!(
                            before.phase().to_bits(),
                            r.phase().to_bits(),
                            "{ctx}: set_goal moved the phase"
                        );
                        assert_eq!(
                            before.time().to_bits(),
                            r.time().to_bits(),
                            "{ctx}: set_goal moved the time"
                        );
                    }
                    Err(e) => check_unchanged(&before, &r, &e, probe, &ctx),
                }
            }
            _ => {
                // reading the state changes nothing
                r.check(&ctx);
                assert!(before.snapshot() == r.snapshot(), "{ctx}: reading changed the state");
            }
        }
    }
    stat("ops done");
}

/// A small configuration: mostly moderate numbers, sometimes arbitrary ones.
fn config(g: &mut Gen) -> Option<(DmpConfig, f64)> {
    let wild = g.int(0, 7) == 7;
    let n_kernels = if wild { g.usize(0, 20) } else { g.usize(2, 16) };
    let alpha_z = if wild { g.pos() } else { log_uniform(g, 1.0, 100.0) };
    let beta_z = match g.int(0, 3) {
        0 if wild => g.pos(),
        1 => alpha_z / 4.0 * log_uniform(g, 0.1, 1.0),
        _ => alpha_z / 4.0,
    };
    let alpha_x = if wild { g.pos() } else { log_uniform(g, 0.5, 10.0) };
    let formulation = FORMULATIONS[g.usize(0, 2)];
    let train = if g.bool() { TrainMethod::Ls } else { TrainMethod::Lwr };
    let ridge = if g.int(0, 3) == 3 { log_uniform(g, 1e-9, 1.0) } else { 0.0 };
    let kernel_width = if g.int(0, 3) == 3 { log_uniform(g, 0.2, 5.0) } else { 1.0 };
    tr!("config: n={n_kernels} gains=({alpha_z}, {beta_z}) alpha_x={alpha_x} {formulation:?} {train:?} ridge={ridge} width={kernel_width}");
    let cfg = DmpConfig::builder()
        .n_kernels(n_kernels)
        .gains(alpha_z, beta_z)
        .alpha_x(alpha_x)
        .formulation(formulation)
        .train(train)
        .ridge(ridge)
        .kernel_width(kernel_width)
        .build()
        .ok()?;
    // τ/α_z sets the stable step scale; β_z ≤ α_z/4 keeps `dt ≤ τ/α_z` stable, else use β_z
    Some((cfg, alpha_z.max(4.0 * beta_z)))
}

/// Demo time stamps: `n` uniform samples over a drawn duration.
fn demo_times(g: &mut Gen, n: usize) -> Vec<f64> {
    let dur = log_uniform(g, 0.1, 5.0);
    let t0 = if g.bool() { g.int(-10, 10) as f64 } else { 0.0 };
    (0..n).map(|k| t0 + dur * k as f64 / (n - 1) as f64).collect()
}

/// Minimum jerk on [0, 1].
fn mj(s: f64) -> f64 {
    s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)
}

/// A moderate number (|v| ≤ 3.3, three decimals).
fn small(g: &mut Gen) -> f64 {
    g.int(-3300, 3300) as f64 / 1000.0
}

/// A `d`-dimensional demonstration: minimum jerk between two drawn points, plus a bump and noise.
fn point_demo(g: &mut Gen, n: usize, d: usize) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let a: Vec<f64> = (0..d).map(|_| small(g)).collect();
    let b: Vec<f64> = (0..d).map(|_| small(g)).collect();
    let bump: Vec<f64> = (0..d).map(|_| small(g)).collect();
    let noise = [0.0, 0.0, 1e-3, 0.05][g.usize(0, 3)];
    let mut y = Vec::with_capacity(n * d);
    for k in 0..n {
        let s = k as f64 / (n - 1) as f64;
        let m = mj(s);
        for j in 0..d {
            let e = noise * g.int(-100, 100) as f64 / 100.0;
            y.push(a[j] + (b[j] - a[j]) * m + bump[j] * (std::f64::consts::PI * s).sin() * 0.3 + e);
        }
    }
    let (start, goal) = (y[..d].to_vec(), y[(n - 1) * d..].to_vec());
    (y, start, goal)
}

/// A rotation-path demonstration with random sign flips.
fn quat_demo(g: &mut Gen, n: usize) -> Vec<[f64; 4]> {
    let r0 = Vector3::new(small(g), small(g), small(g));
    let r1 = Vector3::new(small(g), small(g), small(g));
    let flips = g.bool();
    (0..n)
        .map(|k| {
            let m = mj(k as f64 / (n - 1) as f64);
            let q = quat_exp((r0 + (r1 - r0) * m) * 0.5).to_array();
            if flips && g.int(0, 3) == 0 {
                q.map(|c| -c)
            } else {
                q
            }
        })
        .collect()
}

/// Start and goal of an execution relative to the demo's: the demo's, shifted, or arbitrary.
fn exec_points(g: &mut Gen, start: &[f64], goal: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let pick = |g: &mut Gen, v: &[f64]| -> Vec<f64> {
        match g.int(0, 7) {
            0..=2 => v.to_vec(),
            3..=5 => v.iter().map(|c| c + small(g) * 0.3).collect(),
            6 => v.iter().map(|_| small(g)).collect(),
            _ => v.iter().map(|_| g.num()).collect(),
        }
    };
    (pick(g, start), pick(g, goal))
}

fn exec_quats(g: &mut Gen, q0: [f64; 4], qg: [f64; 4]) -> ([f64; 4], [f64; 4]) {
    let pick = |g: &mut Gen, q: [f64; 4]| -> [f64; 4] {
        match g.int(0, 7) {
            0..=3 => q,
            4 => q.map(|c| -c),
            5 | 6 => {
                let r = Vector3::new(small(g), small(g), small(g)) * 0.2;
                (quat_exp(r) * Quat::from_array(q)).to_array()
            }
            _ => g.quat(),
        }
    };
    (pick(g, q0), pick(g, qg))
}

/// Arbitrary but bounded execution options; obstacles only when `obstacles` (a 3-D position).
fn options(g: &mut Gen, obstacles: bool, near: &[f64]) -> ExecOptions {
    let tau = match g.int(0, 7) {
        0..=3 => None,
        4..=6 => Some(log_uniform(g, 0.05, 20.0)),
        _ => Some(g.pos()),
    };
    let phase_stop = match g.int(0, 7) {
        0..=3 => 0.0,
        4 | 5 => log_uniform(g, 1e-2, 1e4),
        6 => g.pos(),
        _ => g.num(),
    };
    let goal_filter = match g.int(0, 7) {
        0..=3 => None,
        4..=6 => Some(log_uniform(g, 0.1, 100.0)),
        _ => Some(g.num()),
    };
    let obstacles = if obstacles && g.int(0, 2) == 2 {
        let m = g.usize(0, 3);
        let mut centers = Vec::with_capacity(3 * m);
        for _ in 0..m {
            for c in near.iter().take(3) {
                centers.push(if g.int(0, 7) == 7 { g.num() } else { c + small(g) * 0.2 });
            }
        }
        let gamma = match g.int(0, 3) {
            0 | 1 => log_uniform(g, 1.0, 1e4),
            2 => g.pos(),
            _ => any_f64(g),
        };
        let beta = match g.int(0, 3) {
            0 | 1 => log_uniform(g, 0.1, 20.0),
            2 => g.pos(),
            _ => any_f64(g),
        };
        tr!("obstacles: {centers:?} gamma={gamma} beta={beta}");
        Obstacles::new(&centers, gamma, beta).ok().map(Arc::new)
    } else {
        None
    };
    let rot = rotation(g, None);
    let orientation_rotation = rotation(g, None);
    ExecOptions {
        tau,
        rotation: rot,
        orientation_rotation,
        integrator: if g.bool() { Integrator::Rk4 } else { Integrator::Euler },
        initial_velocity: if g.bool() {
            InitialVelocity::Demo
        } else {
            InitialVelocity::Zero
        },
        branch: [Branch::Demo, Branch::Short, Branch::Long][g.usize(0, 2)],
        phase_stop,
        goal_filter,
        obstacles,
        ..ExecOptions::default()
    }
}

fn run_point<D: Dim>(g: &mut Gen, mut dmp: Dmp<D>, d: usize, alpha_z: f64)
where
    DefaultAllocator: Alloc<D>,
    Dmp<D>: PointFitter,
{
    let n = g.usize(4, 24);
    let t = demo_times(g, n);
    let (y, s, gl) = point_demo(g, n, d);
    if let Err(e) = dmp.fit_demo(&t, &y) {
        tr!("fit: {e}");
        return;
    }
    stat("fit ok");
    let (start, goal) = exec_points(g, &s, &gl);
    let opts = options(g, d == 3, &start);
    tr!("start {start:?} goal {goal:?} {opts:?}");
    let r = match dmp.start(&start, &goal, &opts) {
        Ok(r) => r,
        Err(e) => {
            tr!("start: {e}");
            return;
        }
    };
    stat("start ok");
    drive(
        g,
        Point {
            r,
            start,
            demo_goal: gl,
        },
        alpha_z,
    );
}

/// `fit` of the two point kinds (the same generic method; a trait to name its bounds once).
trait PointFitter {
    fn fit_demo(&mut self, t: &[f64], y: &[f64]) -> dmpkit_core::Result<Vec<String>>;
}
impl PointFitter for PositionDmp {
    fn fit_demo(&mut self, t: &[f64], y: &[f64]) -> dmpkit_core::Result<Vec<String>> {
        self.fit(t, y, None, None, None)
    }
}
impl PointFitter for DynDmp {
    fn fit_demo(&mut self, t: &[f64], y: &[f64]) -> dmpkit_core::Result<Vec<String>> {
        self.fit(t, y, None, None, None)
    }
}

fn run(g: &mut Gen) {
    let kind = g.int(0, 3);
    let Some((cfg, alpha_z)) = config(g) else {
        return;
    };
    tr!("kind {kind}");
    match kind {
        0 => run_point(g, PositionDmp::new(cfg), 3, alpha_z),
        1 => {
            let d = g.usize(1, 5);
            run_point(g, DynDmp::new(cfg), d, alpha_z)
        }
        2 => {
            let n = g.usize(4, 24);
            let t = demo_times(g, n);
            let q = quat_demo(g, n);
            let mut dmp = OrientationDmp::new(cfg);
            if let Err(e) = dmp.fit(&t, &q, None) {
                tr!("fit: {e}");
                return;
            }
            stat("fit ok");
            let (q0, qg) = exec_quats(g, q[0], q[n - 1]);
            let opts = options(g, false, &[]);
            tr!("start {q0:?} goal {qg:?} {opts:?}");
            let r = match dmp.start(q0, qg, &opts) {
                Ok(r) => r,
                Err(e) => {
                    tr!("start: {e}");
                    return;
                }
            };
            stat("start ok");
            drive(
                g,
                Orient {
                    r,
                    q0,
                    demo_goal: q[n - 1],
                },
                alpha_z,
            );
        }
        _ => {
            let n = g.usize(4, 24);
            let t = demo_times(g, n);
            let (y, s, gl) = point_demo(g, n, 3);
            let q = quat_demo(g, n);
            let mut dmp = CartesianDmp::new(cfg);
            if let Err(e) = dmp.fit(&t, &y, &q, None, None, None) {
                tr!("fit: {e}");
                return;
            }
            stat("fit ok");
            let (start, goal) = exec_points(g, &s, &gl);
            let (q0, qg) = exec_quats(g, q[0], q[n - 1]);
            let opts = options(g, true, &start);
            tr!("start {start:?} {q0:?} goal {goal:?} {qg:?} {opts:?}");
            let r = match dmp.start(&start, &goal, q0, qg, &opts) {
                Ok(r) => r,
                Err(e) => {
                    tr!("start: {e}");
                    return;
                }
            };
            stat("start ok");
            drive(
                g,
                Cart {
                    r,
                    start,
                    demo_goal: gl,
                    q0,
                    demo_qg: q[n - 1],
                },
                alpha_z,
            );
        }
    }
}

#[allow(dead_code)]
fn _formulation_is_used(_: Formulation) {}
