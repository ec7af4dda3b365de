//! Shared input generation and output checks for the dmpkit-core fuzz targets.
//!
//! Every target asserts two things:
//! 1. no public function panics (libFuzzer reports any panic as a crash);
//! 2. when every call returned `Ok` and every input was finite, every output is finite.
//!
//! Point 2 is checked in one of two modes:
//! - default: only for inputs inside a *well-conditioned* region (bounded magnitudes, a time
//!   step inside the explicit integrators' stability region, see [`Cond`]). Outside it an
//!   overflow can be plain arithmetic (e.g. Euler with `dt·α_z = 1e6` grows geometrically), so
//!   the fuzzer keeps exploring instead of stopping at the first such input;
//! - `DMPKIT_FUZZ_STRICT=1`: for every finite input the library accepted (the literal contract).

use std::sync::OnceLock;

use arbitrary::Unstructured;
use dmpkit_core::{
    Branch, DmpConfig, ExecOptions, Formulation, InitialVelocity, Integrator, RotationSpec,
    TrainMethod,
};
use nalgebra::{DMatrix, Matrix3, Vector3};

/// Largest number of samples a fuzzed rollout may have (keeps executions fast).
pub const MAX_STEPS: f64 = 20_000.0;

/// `DMPKIT_FUZZ_STRICT=1`: check finiteness for every accepted finite input.
pub fn strict() -> bool {
    static S: OnceLock<bool> = OnceLock::new();
    *S.get_or_init(|| std::env::var("DMPKIT_FUZZ_STRICT").is_ok_and(|v| v == "1"))
}

/// `DMPKIT_FUZZ_TRACE=1`: targets print the decoded inputs of each call to stderr (use it when
/// replaying an artifact, e.g. `DMPKIT_FUZZ_TRACE=1 cargo fuzz run fit_rollout ARTIFACT`).
pub fn trace() -> bool {
    static S: OnceLock<bool> = OnceLock::new();
    *S.get_or_init(|| std::env::var("DMPKIT_FUZZ_TRACE").is_ok_and(|v| v == "1"))
}

/// Prints `label: value` to stderr when tracing.
#[macro_export]
macro_rules! tr {
    ($($arg:tt)*) => {
        if $crate::trace() {
            eprintln!($($arg)*);
        }
    };
}

/// `DMPKIT_FUZZ_STATS=1`: count how often each checkpoint is reached (e.g. "rollout ok",
/// "rollout ok, well-conditioned") and print the counts to stderr every 512 inputs. Useful to
/// see whether a corpus reaches the interesting paths: replay it with `-runs=0`.
pub fn stat(name: &'static str) {
    use std::collections::BTreeMap;
    use std::sync::Mutex;
    static ON: OnceLock<bool> = OnceLock::new();
    static COUNTS: Mutex<BTreeMap<&'static str, u64>> = Mutex::new(BTreeMap::new());
    if !*ON.get_or_init(|| std::env::var("DMPKIT_FUZZ_STATS").is_ok_and(|v| v == "1")) {
        return;
    }
    let mut m = COUNTS.lock().unwrap();
    *m.entry(name).or_insert(0) += 1;
    if name == "input" && m["input"].is_multiple_of(512) {
        eprintln!("stats: {m:?}");
    }
}

/// Interesting floats, picked by index.
const SPECIAL: [f64; 22] = [
    0.0,
    -0.0,
    1.0,
    -1.0,
    0.5,
    2.0,
    f64::NAN,
    f64::INFINITY,
    f64::NEG_INFINITY,
    f64::MAX,
    f64::MIN,
    f64::MIN_POSITIVE,
    5e-324,
    1e-300,
    1e300,
    f64::EPSILON,
    1e-6,
    1e-12,
    1e6,
    std::f64::consts::PI,
    2.0 * std::f64::consts::PI,
    -std::f64::consts::PI,
];

/// A thin wrapper over `Unstructured` that never fails: exhausted input gives defaults.
pub struct Gen<'a, 'b> {
    pub u: &'b mut Unstructured<'a>,
    /// "Ordinary numbers" mode, drawn from the first byte: no raw bits or special values, and
    /// positive parameters log-uniform on [1e-2, 1e2], so that about half the inputs land in
    /// the well-conditioned region where finiteness is checked by default.
    pub sane: bool,
}

impl<'a, 'b> Gen<'a, 'b> {
    pub fn new(u: &'b mut Unstructured<'a>) -> Self {
        let sane = u.arbitrary::<bool>().unwrap_or(false);
        Gen { u, sane }
    }

    pub fn int(&mut self, lo: i64, hi: i64) -> i64 {
        self.u.int_in_range(lo..=hi).unwrap_or(lo)
    }

    pub fn usize(&mut self, lo: usize, hi: usize) -> usize {
        self.u.int_in_range(lo..=hi).unwrap_or(lo)
    }

    pub fn bool(&mut self) -> bool {
        self.u.arbitrary::<bool>().unwrap_or(false)
    }

    fn i16(&mut self) -> i16 {
        self.u.arbitrary::<i16>().unwrap_or(0)
    }

    fn u16(&mut self) -> u16 {
        self.u.arbitrary::<u16>().unwrap_or(0)
    }

    /// Any float: raw bits (NaN, inf, subnormal, huge), special values, or "ordinary" numbers.
    pub fn num(&mut self) -> f64 {
        if self.sane {
            return match self.int(0, 3) {
                0 => self.i16() as f64 / 1000.0,
                1 => self.i16() as f64 / 10.0,
                _ => self.i16() as f64 / 100.0,
            };
        }
        match self.int(0, 15) {
            0 | 1 => f64::from_bits(self.u.arbitrary::<u64>().unwrap_or(0)),
            2 | 3 => SPECIAL[self.usize(0, SPECIAL.len() - 1)],
            4..=9 => self.i16() as f64 / 100.0,
            10..=11 => self.i16() as f64,
            _ => {
                let e = self.int(-12, 12) as i32;
                self.i16() as f64 * 10f64.powi(e)
            }
        }
    }

    /// A float biased towards the admissible range of a positive parameter.
    pub fn pos(&mut self) -> f64 {
        if self.sane {
            return 10f64.powf(-2.0 + 4.0 * self.u16() as f64 / 65535.0);
        }
        match self.int(0, 7) {
            0 | 1 => self.num(),
            2 | 3 => (self.u16() as f64 + 1.0) / 100.0,
            // log-uniform on [1e-2, 1e2]
            _ => 10f64.powf(-2.0 + 4.0 * self.u16() as f64 / 65535.0),
        }
    }

    pub fn opt_num(&mut self) -> Option<f64> {
        if self.int(0, 3) == 3 {
            Some(self.num())
        } else {
            None
        }
    }

    pub fn opt_pos(&mut self) -> Option<f64> {
        if self.int(0, 3) == 3 {
            Some(self.pos())
        } else {
            None
        }
    }

    pub fn vec3(&mut self) -> Vector3<f64> {
        Vector3::new(self.num(), self.num(), self.num())
    }

    /// A quaternion `w, x, y, z`: arbitrary components, or a rotation (possibly sign-flipped
    /// and scaled away from unit norm).
    pub fn quat(&mut self) -> [f64; 4] {
        match self.int(0, 3) {
            3 => [self.num(), self.num(), self.num(), self.num()],
            _ => {
                let r = self.vec3();
                self.rotation_quat(&r)
            }
        }
    }

    /// `exp(r/2)` with an optional sign flip and a non-unit scale.
    pub fn rotation_quat(&mut self, r: &Vector3<f64>) -> [f64; 4] {
        let q = dmpkit_core::quat_exp(r * 0.5).to_array();
        let sign = if self.bool() { -1.0 } else { 1.0 };
        let scale = match self.int(0, 7) {
            7 => 0.0,
            6 => 1e-7,
            5 => 2e-6,
            4 => 3.5,
            3 => self.num(),
            _ => 1.0,
        };
        q.map(|c| c * sign * scale)
    }

    /// Demonstration time stamps: a start plus arbitrary positive increments on one of several
    /// scales (the first mode, so that exhausted input still gives valid times), a uniform grid,
    /// arbitrary values, or increments that may be zero (duplicate stamps).
    pub fn times(&mut self, n: usize) -> Vec<f64> {
        match self.int(0, 5) {
            4 => (0..n).map(|_| self.num()).collect(),
            3 => {
                // uniform grid: exercises the uniform-spacing derivative path
                let t0 = self.num();
                let h = self.pos();
                (0..n).map(|k| t0 + k as f64 * h).collect()
            }
            mode => {
                let t0 = if self.bool() { self.num() } else { 0.0 };
                let scale = [1e-2, 1e-3, 0.1, 1.0, 1e-9, 1e9][self.usize(0, 5)];
                let first = if mode == 5 { 0.0 } else { 1.0 };
                let mut t = Vec::with_capacity(n);
                let mut s = t0;
                for _ in 0..n {
                    t.push(s);
                    s += (self.u.arbitrary::<u8>().unwrap_or(0) as f64 + first) * scale;
                }
                t
            }
        }
    }

    /// A 3-D demonstration: arbitrary samples, or a noisy line between two arbitrary points.
    pub fn curve(&mut self, n: usize) -> Vec<Vector3<f64>> {
        match self.int(0, 2) {
            2 => (0..n).map(|_| self.vec3()).collect(),
            _ => {
                let (a, b) = (self.vec3(), self.vec3());
                let noise = [0.0, 1e-3, 0.1, 1.0][self.usize(0, 3)];
                (0..n)
                    .map(|k| {
                        let s = k as f64 / (n - 1).max(1) as f64;
                        let d = Vector3::new(
                            self.i16() as f64 / 32768.0,
                            self.i16() as f64 / 32768.0,
                            self.i16() as f64 / 32768.0,
                        );
                        a + (b - a) * s + d * noise
                    })
                    .collect()
            }
        }
    }
}

/// The constructor parameters, as drawn (possibly invalid).
#[derive(Clone, Copy, Debug)]
pub struct ConfigIn {
    pub n_kernels: usize,
    pub alpha_z: f64,
    pub beta_z: f64,
    pub alpha_x: f64,
    pub formulation: Formulation,
    pub train: TrainMethod,
    pub ridge: f64,
    pub kernel_width: f64,
}

pub const FORMULATIONS: [Formulation; 3] =
    [Formulation::Original, Formulation::Bio, Formulation::Global];

impl ConfigIn {
    pub fn gen(g: &mut Gen) -> Self {
        let n_kernels = if g.int(0, 15) == 15 {
            g.usize(0, 1)
        } else {
            g.usize(2, 64)
        };
        let alpha_z = g.pos();
        // often critically damped, as users configure it
        let beta_z = if g.bool() { alpha_z / 4.0 } else { g.pos() };
        let alpha_x = g.pos();
        let formulation = FORMULATIONS[g.usize(0, 2)];
        let train = if g.bool() {
            TrainMethod::Ls
        } else {
            TrainMethod::Lwr
        };
        let ridge = match g.int(0, 3) {
            3 => g.num(),
            2 => g.pos(),
            _ => 0.0,
        };
        let kernel_width = if g.bool() { g.pos() } else { 1.0 };
        ConfigIn {
            n_kernels,
            alpha_z,
            beta_z,
            alpha_x,
            formulation,
            train,
            ridge,
            kernel_width,
        }
    }

    pub fn build(&self) -> dmpkit_core::Result<DmpConfig> {
        DmpConfig::builder()
            .n_kernels(self.n_kernels)
            .gains(self.alpha_z, self.beta_z)
            .alpha_x(self.alpha_x)
            .formulation(self.formulation)
            .train(self.train)
            .ridge(self.ridge)
            .kernel_width(self.kernel_width)
            .build()
    }
}

/// Accumulates whether every input lies in the well-conditioned region in which finite output
/// is asserted by default (see the crate docs). Each method narrows it.
#[derive(Clone, Copy, Debug)]
pub struct Cond(pub bool);

impl Cond {
    pub fn new() -> Self {
        Cond(true)
    }
    /// `lo ≤ v ≤ hi`.
    pub fn within(&mut self, v: f64, lo: f64, hi: f64) -> &mut Self {
        self.0 &= v.is_finite() && lo <= v && v <= hi;
        self
    }
    /// `|v| ≤ hi` for every value.
    pub fn bounded(&mut self, vs: &[f64], hi: f64) -> &mut Self {
        self.0 &= vs.iter().all(|v| v.is_finite() && v.abs() <= hi);
        self
    }
    pub fn require(&mut self, b: bool) -> &mut Self {
        self.0 &= b;
        self
    }

    /// Well-conditioned parameters: moderate gains, phase decay and kernel width.
    pub fn config(&mut self, c: &ConfigIn) -> &mut Self {
        self.within(c.alpha_z, 1e-2, 1e3)
            .within(c.beta_z, 1e-2, 1e3)
            .within(c.alpha_x, 1e-2, 50.0)
            .within(c.kernel_width, 0.1, 10.0)
            .within(c.ridge, 0.0, 1e6)
    }

    /// A well-conditioned demonstration time grid: duration in [1e-3, 1e3], no step shorter
    /// than 1e-4 of it, τ_d in [1e-3, 1e3] with α_x T_d/τ_d in [1e-2, 50].
    pub fn times(&mut self, t: &[f64], tau_demo: Option<f64>, alpha_x: f64) -> &mut Self {
        let n = t.len();
        let dur = t[n - 1] - t[0];
        let hmin = t
            .windows(2)
            .map(|w| w[1] - w[0])
            .fold(f64::INFINITY, f64::min);
        let tau_d = tau_demo.unwrap_or(dur);
        self.bounded(t, 1e6)
            .within(dur, 1e-3, 1e3)
            .require(hmin >= 1e-4 * dur)
            .within(tau_d, 1e-3, 1e3)
            .within(alpha_x * dur / tau_d, 1e-2, 50.0)
    }

    /// An execution time step inside the stability region of both integrators for the
    /// linear part `τż = α_z(β_z(g − y) − z)`: with `h = dt/τ`, `hα_z ≤ 1` and `hβ_z ≤ 1/2`
    /// give `|1 + hλ| ≤ 1` for both eigenvalues (forward Euler; RK4's region contains it).
    pub fn step(&mut self, c: &ConfigIn, dt: f64, tau: f64) -> &mut Self {
        let h = dt / tau;
        self.within(tau, 1e-3, 1e3)
            .require(h.is_finite() && h * c.alpha_z <= 1.0 && h * c.beta_z <= 0.5)
    }
}

impl Default for Cond {
    fn default() -> Self {
        Cond::new()
    }
}

/// Asserts that `vals` are finite when the inputs were finite and accepted, and either strict
/// mode is on or the inputs were well-conditioned.
#[track_caller]
pub fn expect_finite<D: std::fmt::Debug>(cond: Cond, what: &str, vals: &[f64], ctx: D) {
    if cond.0 || strict() {
        if let Some(k) = vals.iter().position(|v| !v.is_finite()) {
            panic!(
                "non-finite output from finite accepted input: {what}[{k}] = {} \
                 (well-conditioned: {}); context: {ctx:?}",
                vals[k], cond.0
            );
        }
    }
}

/// Execution options besides the rotation, drawn.
#[derive(Clone, Copy, Debug)]
pub struct OptsIn {
    pub tau: Option<f64>,
    pub duration: Option<f64>,
    pub integrator: Integrator,
    pub initial_velocity: InitialVelocity,
    pub branch: Branch,
}

impl OptsIn {
    pub fn gen(g: &mut Gen) -> Self {
        OptsIn {
            tau: g.opt_pos(),
            duration: g.opt_pos(),
            integrator: if g.bool() {
                Integrator::Rk4
            } else {
                Integrator::Euler
            },
            initial_velocity: if g.bool() {
                InitialVelocity::Demo
            } else {
                InitialVelocity::Zero
            },
            branch: [Branch::Demo, Branch::Short, Branch::Long][g.usize(0, 2)],
        }
    }

    /// The options of a rollout at step `dt` (and of a runner, which ignores `dt` and
    /// `duration`), open loop: no phase stopping, goal filter or obstacles.
    pub fn exec(&self, rotation: RotationSpec, dt: f64) -> ExecOptions {
        ExecOptions {
            tau: self.tau,
            dt,
            duration: self.duration,
            rotation,
            integrator: self.integrator,
            initial_velocity: self.initial_velocity,
            branch: self.branch,
            ..ExecOptions::default()
        }
    }

    /// τ and the duration the library will use, given the fitted `τ_d` and `T_d`.
    pub fn grid(&self, tau_demo: f64, duration_demo: f64) -> (f64, f64) {
        let tau = self.tau.unwrap_or(tau_demo);
        let dur = self.duration.unwrap_or(duration_demo * tau / tau_demo);
        (tau, dur)
    }
}

/// A time step for a rollout of `duration` seconds: mostly `duration/K` for a drawn `K`,
/// sometimes an arbitrary number. `None` when the rollout would be longer than [`MAX_STEPS`]
/// samples (the call is skipped; the library's own limit is far larger).
pub fn pick_dt(g: &mut Gen, duration: f64) -> Option<f64> {
    let dt = match g.int(0, 7) {
        7 => g.num(),
        6 => duration / g.usize(1, MAX_STEPS as usize) as f64,
        _ => duration / g.usize(1, 1000) as f64,
    };
    fits(duration, dt).then_some(dt)
}

/// Whether a rollout of `duration/dt` samples is short enough to run (invalid values pass:
/// the library refuses them before any work).
pub fn fits(duration: f64, dt: f64) -> bool {
    let valid = duration.is_finite() && duration > 0.0 && dt.is_finite() && dt > 0.0;
    !valid || (duration / dt + 0.5).floor() <= MAX_STEPS
}

/// A configuration from positional parameters (the order of the Python constructor).
#[allow(clippy::too_many_arguments)]
pub fn config(
    n_kernels: usize,
    alpha_z: f64,
    beta_z: f64,
    alpha_x: f64,
    formulation: Formulation,
    train: TrainMethod,
    ridge: f64,
    kernel_width: f64,
) -> dmpkit_core::Result<DmpConfig> {
    DmpConfig::builder()
        .n_kernels(n_kernels)
        .gains(alpha_z, beta_z)
        .alpha_x(alpha_x)
        .formulation(formulation)
        .train(train)
        .ridge(ridge)
        .kernel_width(kernel_width)
        .build()
}

/// A 3×3 matrix as the `(D, D)` matrix of a custom rotation spec.
pub fn custom(m: Matrix3<f64>) -> DMatrix<f64> {
    DMatrix::from_fn(3, 3, |i, j| m[(i, j)])
}

/// A rotation spec for `global`'s R_g. `dirs = (n_d, n)`, when known, lets a `Custom` spec be a
/// valid rotation (the minimal one composed with a drawn turn about `n`).
pub fn rotation(g: &mut Gen, dirs: Option<(Vector3<f64>, Vector3<f64>)>) -> RotationSpec {
    match g.int(0, 7) {
        0..=2 => RotationSpec::Free,
        3 => RotationSpec::Workbench { normal: g.vec3() },
        4 => RotationSpec::Planar {
            exec_normal: g.vec3(),
            demo_normal: if g.bool() { Some(g.vec3()) } else { None },
        },
        5 => RotationSpec::Custom(custom(Matrix3::from_fn(|_, _| g.num()))),
        _ => {
            let spin = g.num();
            match dirs {
                Some((nd, n)) if nd.iter().chain(n.iter()).all(|c| c.is_finite()) => {
                    match dmpkit_core::scaling_rotation(&nd, &n, &RotationSpec::Free, None) {
                        Ok(r) => {
                            let nn = n.normalize();
                            RotationSpec::Custom(custom(dmpkit_core::rodrigues(nn, spin) * r))
                        }
                        Err(_) => RotationSpec::Custom(DMatrix::identity(3, 3)),
                    }
                }
                _ => RotationSpec::Custom(DMatrix::identity(3, 3)),
            }
        }
    }
}

/// Rotation specs whose own numbers are bounded (part of the well-conditioned region).
pub fn rotation_cond(c: &mut Cond, r: &RotationSpec) {
    match r {
        RotationSpec::Free => {}
        RotationSpec::Workbench { normal } => {
            c.bounded(normal.as_slice(), 1e6);
        }
        RotationSpec::Planar {
            exec_normal,
            demo_normal,
        } => {
            c.bounded(exec_normal.as_slice(), 1e6);
            if let Some(d) = demo_normal {
                c.bounded(d.as_slice(), 1e6);
            }
        }
        RotationSpec::Custom(m) => {
            c.bounded(m.as_slice(), 10.0);
        }
    }
}

/// `q/‖q‖` computed without overflow or underflow (scaled by the largest component first); the
/// reference for the library's normalisation. `None` for a zero or non-finite `q`.
pub fn unit(q: &[f64; 4]) -> Option<[f64; 4]> {
    let m = q.iter().fold(0.0f64, |m, c| m.max(c.abs()));
    if !(m.is_finite() && m > 0.0) {
        return None;
    }
    let s = q.map(|c| c / m);
    let n = s.iter().map(|c| c * c).sum::<f64>().sqrt();
    Some(s.map(|c| c / n))
}

/// Flattens 3-vectors.
pub fn flat(v: &[Vector3<f64>]) -> Vec<f64> {
    v.iter().flat_map(|p| [p.x, p.y, p.z]).collect()
}

/// Whether all of `v` are finite.
pub fn finite(v: &[f64]) -> bool {
    v.iter().all(|c| c.is_finite())
}
