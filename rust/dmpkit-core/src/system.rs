//! One fitted 3-D transformation system and its time integration (SPEC 6–7). Position and
//! orientation (in error coordinates) are both instances of it.

use nalgebra::{Matrix3, Vector3};

use crate::basis::{decay_phase, phase_decay, Basis};
use crate::constants::MIN_STEP_REL;
use crate::error::{show, DmpError, Result};
use crate::formulation::{
    diag_ratio, Formulation, Gains, InitialVelocity, Integrator, Law, TrainMethod,
};
use crate::train::{check_encodable, fit_weights, gradient, targets, TargetMap};

pub use crate::constants::MAX_ROLLOUT_SAMPLES;

/// Parameters of a DMP, checked once (SPEC 2, 3, 6).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DmpConfig {
    /// Number of kernels N ≥ 2.
    pub n_kernels: usize,
    /// α_z, β_z.
    pub gains: Gains,
    /// Phase decay α_x > 0.
    pub alpha_x: f64,
    /// Which transformation system.
    pub formulation: Formulation,
    /// How weights are fitted.
    pub train: TrainMethod,
    /// Ridge λ ≥ 0 for `train = Ls`.
    pub ridge: f64,
    /// κ > 0, scales every kernel's standard deviation.
    pub kernel_width: f64,
}

fn positive(name: &'static str, v: f64) -> Result<()> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(DmpError::InvalidParameter {
            name,
            requirement: "a finite number > 0",
            value: show(v),
        })
    }
}

/// Checks that `v` is a finite number > 0 (used for dt, τ, durations).
pub fn check_positive(name: &'static str, v: f64) -> Result<()> {
    positive(name, v)
}

impl DmpConfig {
    /// Validates every parameter.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        n_kernels: usize,
        alpha_z: f64,
        beta_z: f64,
        alpha_x: f64,
        formulation: Formulation,
        train: TrainMethod,
        ridge: f64,
        kernel_width: f64,
    ) -> Result<Self> {
        if !(2..=crate::constants::MAX_KERNELS).contains(&n_kernels) {
            return Err(DmpError::InvalidParameter {
                name: "n_kernels",
                requirement: "an integer in [2, 1000000]",
                value: n_kernels.to_string(),
            });
        }
        positive("alpha_z", alpha_z)?;
        positive("beta_z", beta_z)?;
        positive("alpha_x", alpha_x)?;
        positive("kernel_width", kernel_width)?;
        // the integration multiplies the gains (α_zβ_z, α_z² in the stability check): their
        // products must be numbers too
        if !(alpha_z * beta_z).is_finite() || !(alpha_z * alpha_z).is_finite() {
            return Err(DmpError::InvalidParameter {
                name: "alpha_z, beta_z",
                requirement: "small enough that alpha_z * beta_z and alpha_z**2 are finite",
                value: format!("{} and {}", show(alpha_z), show(beta_z)),
            });
        }
        if !(ridge.is_finite() && ridge >= 0.0) {
            return Err(DmpError::InvalidParameter {
                name: "ridge",
                requirement: "a finite number >= 0",
                value: show(ridge),
            });
        }
        Ok(DmpConfig {
            n_kernels,
            gains: Gains { alpha_z, beta_z },
            alpha_x,
            formulation,
            train,
            ridge,
            kernel_width,
        })
    }
}

/// A fitted 3-D system: basis, weights and what execution needs of the demonstration.
#[derive(Clone, Debug, PartialEq)]
pub struct Trained {
    /// Which law the weights were trained for.
    pub formulation: Formulation,
    /// Kernels.
    pub basis: Basis,
    /// `w_i ∈ R³`, one per kernel.
    pub weights: Vec<Vector3<f64>>,
    /// α_z, β_z.
    pub gains: Gains,
    /// α_x.
    pub alpha_x: f64,
    /// τ_d.
    pub tau_demo: f64,
    /// T_d = t_last − t_0.
    pub duration_demo: f64,
    /// ẏ_d(t₀) (orientation: ė_d(t₀)), for `InitialVelocity::Demo`.
    pub initial_velocity: Vector3<f64>,
    /// Demo plane normal of SPEC 5, when defined.
    pub plane_normal: Option<Vector3<f64>>,
}

/// Checks a demonstration time vector: ≥ 3 finite, strictly increasing samples (SPEC 6), and
/// no step below `MIN_STEP_REL` times the median step (a near-duplicate stamp: the numerical
/// derivatives over it would amplify the position noise by the inverse ratio).
pub fn check_times(t: &[f64]) -> Result<()> {
    if t.len() < 3 {
        return Err(DmpError::InvalidInput {
            name: "t",
            reason: format!(
                "a demonstration needs at least 3 samples (second-order derivatives), got {}",
                t.len()
            ),
        });
    }
    if let Some(k) = t.iter().position(|v| !v.is_finite()) {
        return Err(DmpError::InvalidInput {
            name: "t",
            reason: format!("t[{k}] = {} is not finite", show(t[k])),
        });
    }
    if let Some(k) = t.windows(2).position(|w| w[1] <= w[0]) {
        return Err(DmpError::InvalidInput {
            name: "t",
            reason: format!(
                "time stamps must be strictly increasing, but t[{}] = {} <= t[{k}] = {}",
                k + 1,
                show(t[k + 1]),
                show(t[k])
            ),
        });
    }
    let mut steps: Vec<f64> = crate::memory::with_capacity(t.len() - 1)?;
    steps.extend(t.windows(2).map(|w| w[1] - w[0]));
    let median = median(&mut steps);
    if let Some(k) = t
        .windows(2)
        .position(|w| w[1] - w[0] < MIN_STEP_REL * median)
    {
        return Err(DmpError::InvalidInput {
            name: "t",
            reason: format!(
                "t[{}] - t[{k}] = {} s is less than {} of the median step {} s: a duplicated \
                 or mistimed sample (its numerical derivatives would be meaningless); drop \
                 sample {} or resample the demonstration",
                k + 1,
                show(t[k + 1] - t[k]),
                show(MIN_STEP_REL),
                show(median),
                k + 1
            ),
        });
    }
    Ok(())
}

/// The median as `numpy.median` defines it (the mean of the two middle values for an even
/// count); reorders `v`. `v` is not empty.
fn median(v: &mut [f64]) -> f64 {
    let n = v.len();
    let cmp = |a: &f64, b: &f64| a.total_cmp(b);
    let (_, &mut hi, _) = v.select_nth_unstable_by(n / 2, cmp);
    if n % 2 == 1 {
        return hi;
    }
    let lo = v[..n / 2].iter().copied().fold(f64::NEG_INFINITY, f64::max);
    0.5 * (lo + hi)
}

/// Checks that a sampled 3-D curve has `n` finite samples.
pub fn check_curve(v: &[Vector3<f64>], n: usize, name: &'static str) -> Result<()> {
    if v.len() != n {
        return Err(DmpError::InvalidInput {
            name,
            reason: format!("expected {n} samples (one per time stamp), got {}", v.len()),
        });
    }
    if let Some(k) = v.iter().position(|p| !p.iter().all(|c| c.is_finite())) {
        return Err(DmpError::InvalidInput {
            name,
            reason: format!(
                "sample {k} is not finite: [{}, {}, {}]",
                show(v[k].x),
                show(v[k].y),
                show(v[k].z)
            ),
        });
    }
    Ok(())
}

/// What `fit_system` needs besides the curve: the attractor of the demo and the target map.
pub struct DemoFrame<'a> {
    /// `g_d` (position) or `0` (orientation error).
    pub goal: Vector3<f64>,
    /// How `f` becomes `F_d` for each formulation.
    pub map: TargetMap,
    /// Names the quantity in messages ("position", "orientation").
    pub what: &'a str,
}

/// Fits one system to `y_k` (SPEC 6): derivatives, `f_k`, targets, weights.
pub fn fit_system(
    cfg: &DmpConfig,
    t: &[f64],
    y: &[Vector3<f64>],
    y_dot: Option<&[Vector3<f64>]>,
    y_ddot: Option<&[Vector3<f64>]>,
    tau_demo: Option<f64>,
    frame: &DemoFrame,
) -> Result<(Trained, Vec<String>)> {
    let n = t.len();
    let duration = t[n - 1] - t[0];
    let tau_d = tau_demo.unwrap_or(duration);
    positive("tau_demo", tau_d)?;
    // each phase below is one pass over the samples: check for an interruption between them
    let mut ticker = crate::interrupt::Ticker::new();
    let extent = y.iter().map(|p| (p - y[0]).norm()).fold(0.0, f64::max);
    let warnings = check_encodable(cfg.formulation, &frame.map, extent, frame.what)?;

    let yd = match y_dot {
        Some(v) => v.to_vec(),
        None => gradient(y, t),
    };
    ticker.tick(0)?;
    let ydd = match y_ddot {
        Some(v) => v.to_vec(),
        None => gradient(&yd, t),
    };
    ticker.tick(0)?;
    let Gains { alpha_z, beta_z } = cfg.gains;
    let x: Vec<f64> = t
        .iter()
        .map(|tk| (-cfg.alpha_x * (tk - t[0]) / tau_d).exp())
        .collect();
    let f: Vec<Vector3<f64>> = (0..n)
        .map(|k| {
            ydd[k] * (tau_d * tau_d)
                + yd[k] * (alpha_z * tau_d)
                + (y[k] - frame.goal) * (alpha_z * beta_z)
        })
        .collect();
    ticker.tick(0)?;
    let fd = targets(cfg.formulation, &f, &x, &frame.map, alpha_z * beta_z);
    ticker.tick(0)?;
    let basis = Basis::new(
        cfg.n_kernels,
        cfg.alpha_x,
        duration / tau_d,
        cfg.kernel_width,
    );
    if !basis
        .widths
        .iter()
        .chain(&basis.centers)
        .all(|v| v.is_finite() && *v > 0.0)
    {
        return Err(DmpError::NotEncodable(format!(
            "the kernels are too narrow to represent: kernel_width = {:e} with {} kernels and \
             alpha_x = {:e} makes a kernel width or centre underflow; use a larger kernel_width, \
             fewer kernels or a smaller alpha_x",
            cfg.kernel_width, cfg.n_kernels, cfg.alpha_x
        )));
    }
    let weights = fit_weights(&basis, &x, &fd, cfg.train, cfg.ridge)?;
    if let Some(i) = weights
        .iter()
        .position(|w| !w.iter().all(|c| c.is_finite()))
    {
        return Err(DmpError::NotEncodable(format!(
            "training produced a non-finite weight for kernel {i}; the demonstration's \
             derivatives overflow (check its units and time stamps)"
        )));
    }
    if let Some(j) = overflowing_weight_column(&weights) {
        return Err(DmpError::NotEncodable(format!(
            "training produced weights too large to use (the absolute values in coordinate {j} \
             sum beyond the floating-point range, so the forcing term could overflow); check the \
             demonstration's units and the gains"
        )));
    }
    ticker.tick(0)?;
    let plane_normal = crate::rotation::demo_plane_normal(y);
    Ok((
        Trained {
            formulation: cfg.formulation,
            basis,
            weights,
            gains: cfg.gains,
            alpha_x: cfg.alpha_x,
            tau_demo: tau_d,
            duration_demo: duration,
            initial_velocity: yd[0],
            plane_normal,
        },
        warnings,
    ))
}

/// The first coordinate whose absolute weights sum beyond the floating-point range. `F(x)` is a
/// convex combination of the weights times `x ≤ 1`, so finite sums keep every forcing value
/// finite; the model file reader applies the same rule.
pub fn overflowing_weight_column(weights: &[Vector3<f64>]) -> Option<usize> {
    (0..3).find(|&j| !weights.iter().map(|w| w[j].abs()).sum::<f64>().is_finite())
}

/// Integration state of one system: `(y, z, x)` plus the forcing value and right-hand side at
/// that state, cached so each Euler step evaluates the kernels once and each RK4 step twice.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct State {
    /// y (or e_Q).
    pub y: Vector3<f64>,
    /// z = τ ẏ.
    pub z: Vector3<f64>,
    /// Phase x.
    pub x: f64,
    /// F(x).
    pub f: Vector3<f64>,
    /// τż at this state.
    pub r: Vector3<f64>,
    /// Nearest kernel at `x` (speeds up the next forcing evaluation; no effect on values).
    pub hint: usize,
}

impl Trained {
    /// The law of SPEC 3–4 in the shared form (ARCHITECTURE.md), fixed at the start of an
    /// execution (SPEC 7). `new` and `demo` are the start-to-goal vectors of the execution and
    /// of the demonstration (position `g − y₀`, `g_d − y₀,d`; orientation `e_Q,0`, `e_Q,0,d`):
    /// `original` scales by `diag(new)`, `global` by `s_g R_g` with `R_g` taking `demo/‖demo‖` to
    /// `new/‖new‖`. `bio_sign·new` is bio's start offset: `−(g − y₀)` for position and `+e_Q,0`
    /// for orientation, whose coordinate is the error `e_Q = −(y − g)` in position terms.
    pub fn law(
        &self,
        goal: Vector3<f64>,
        new: Vector3<f64>,
        demo: Vector3<f64>,
        bio_sign: f64,
        rotation: &crate::rotation::RotationSpec,
        what: &str,
    ) -> Result<Law> {
        let ab = self.gains.alpha_z * self.gains.beta_z;
        let zero = Vector3::zeros();
        Ok(match self.formulation {
            Formulation::Original => Law {
                goal,
                m: Matrix3::from_diagonal(&new),
                b: zero,
                z0_map: diag_ratio(&new, &demo),
            },
            Formulation::Bio => Law {
                goal,
                m: Matrix3::identity() * ab,
                b: new * (bio_sign * ab),
                z0_map: Matrix3::identity(),
            },
            Formulation::Global => {
                let scaled = crate::rotation::scaled_norm;
                let (nd, n) = (scaled(&demo), scaled(&new));
                check_global_execution(n, nd, what)?;
                let r = crate::rotation::scaling_rotation(
                    &(demo / nd),
                    &(new / n),
                    rotation,
                    self.plane_normal.as_ref(),
                )?;
                let m = r * (n / nd);
                Law {
                    goal,
                    m,
                    b: zero,
                    z0_map: m,
                }
            }
        })
    }

    /// `F(x)`.
    #[inline]
    pub fn forcing(&self, x: f64) -> Vector3<f64> {
        self.basis.forcing(&self.weights, x)
    }

    /// The start state of SPEC 7: `y₀`, `x = 1`, `z₀` by `rule`.
    pub fn initial_state(&self, law: &Law, y0: Vector3<f64>, rule: InitialVelocity) -> State {
        let z = match rule {
            InitialVelocity::Zero => Vector3::zeros(),
            InitialVelocity::Demo => law.z0_map * (self.initial_velocity * self.tau_demo),
        };
        let mut hint = 0;
        let f = self.basis.forcing_hinted(&self.weights, 1.0, &mut hint);
        State {
            y: y0,
            z,
            x: 1.0,
            f,
            r: law.rhs(self.gains, &y0, &z, &f, 1.0),
            hint,
        }
    }

    /// [`Trained::initial_state`] for a runner: refused when it is not finite (a start, goal
    /// or τ so large that the motion leaves the floating-point range at once).
    pub fn checked_initial_state(
        &self,
        law: &Law,
        y0: Vector3<f64>,
        rule: InitialVelocity,
    ) -> Result<State> {
        let s = self.initial_state(law, y0, rule);
        if s.is_finite() {
            Ok(s)
        } else {
            Err(DmpError::NotFinite(
                "the motion overflows the range of floating-point numbers at its start: the \
                 start, goal or tau are too large for this model; check their units"
                    .into(),
            ))
        }
    }

    /// Recomputes the cached right-hand side after a law change (goal change).
    pub fn refresh(&self, law: &Law, s: &mut State) {
        s.r = law.rhs(self.gains, &s.y, &s.z, &s.f, s.x);
    }

    /// The phases at the end and (for RK4) the middle of a step from `x` (SPEC 7).
    #[inline]
    pub fn step_phases(&self, x: f64, dt: f64, tau: f64) -> (f64, f64) {
        (
            decay_phase(x, phase_decay(self.alpha_x, dt, tau)),
            decay_phase(x, phase_decay(self.alpha_x, 0.5 * dt, tau)),
        )
    }

    /// Advances `s` by `dt` (SPEC 7: forward Euler or RK4, phase exact). Allocation-free.
    #[inline]
    pub fn step(&self, law: &Law, integrator: Integrator, s: &mut State, dt: f64, tau: f64) {
        let (x1, xh) = self.step_phases(s.x, dt, tau);
        let fh = match integrator {
            Integrator::Euler => Vector3::zeros(),
            Integrator::Rk4 => self.basis.forcing_hinted(&self.weights, xh, &mut s.hint),
        };
        let f1 = self.basis.forcing_hinted(&self.weights, x1, &mut s.hint);
        self.advance(law, integrator, s, dt / tau, (x1, f1), (xh, fh));
    }

    /// One step with the forcing values already known: `(x1, F(x1))` at the end of the step and
    /// `(xh, F(xh))` at its middle (RK4 only). `h = dt/τ`.
    #[inline]
    pub fn advance(
        &self,
        law: &Law,
        integrator: Integrator,
        s: &mut State,
        h: f64,
        end: (f64, Vector3<f64>),
        mid: (f64, Vector3<f64>),
    ) {
        let g = self.gains;
        let (x1, f1) = end;
        match integrator {
            Integrator::Euler => {
                s.y += s.z * h;
                s.z += s.r * h;
            }
            Integrator::Rk4 => {
                let (xh, fh) = mid;
                let (y1, z1, r1) = (s.y, s.z, s.r);
                let y2 = y1 + z1 * (0.5 * h);
                let z2 = z1 + r1 * (0.5 * h);
                let r2 = law.rhs(g, &y2, &z2, &fh, xh);
                let y3 = y1 + z2 * (0.5 * h);
                let z3 = z1 + r2 * (0.5 * h);
                let r3 = law.rhs(g, &y3, &z3, &fh, xh);
                let y4 = y1 + z3 * h;
                let z4 = z1 + r3 * h;
                let r4 = law.rhs(g, &y4, &z4, &f1, x1);
                s.y = y1 + (z1 + z2 * 2.0 + z3 * 2.0 + z4) * (h / 6.0);
                s.z = z1 + (r1 + r2 * 2.0 + r3 * 2.0 + r4) * (h / 6.0);
            }
        }
        s.x = x1;
        s.f = f1;
        s.r = law.rhs(g, &s.y, &s.z, &s.f, s.x);
    }

    /// Integrates `steps` steps from `s`, calling `sink(k, &state)` for `k = 0..=steps`
    /// (sample `k` is the state at step `k`, SPEC 7) and `check(k)` before each step, which
    /// may stop the integration with an error (an interruption).
    #[allow(clippy::too_many_arguments)]
    pub fn integrate<S: FnMut(usize, &State)>(
        &self,
        law: &Law,
        integrator: Integrator,
        mut s: State,
        dt: f64,
        tau: f64,
        steps: usize,
        mut check: impl FnMut(usize) -> Result<()>,
        mut sink: S,
    ) -> Result<()> {
        for k in 0..=steps {
            sink(k, &s);
            if k < steps {
                check(k)?;
                self.step(law, integrator, &mut s, dt, tau);
            }
        }
        Ok(())
    }

    /// One runner step (SPEC 7) that keeps the state when the result would not be finite.
    #[inline]
    pub fn step_checked(
        &self,
        law: &Law,
        integrator: Integrator,
        s: &mut State,
        dt: f64,
        tau: f64,
    ) -> Result<()> {
        let before = *s;
        self.step(law, integrator, s, dt, tau);
        if s.is_finite() {
            Ok(())
        } else {
            *s = before;
            Err(overflow_in_step())
        }
    }
}

impl State {
    /// Whether every component is a finite number.
    #[inline]
    pub fn is_finite(&self) -> bool {
        self.y
            .iter()
            .chain(&self.z)
            .chain(&self.r)
            .all(|v| v.is_finite())
            && self.x.is_finite()
    }
}

/// A goal change whose new law would make the state leave the floating-point range.
#[cold]
pub fn overflow_at_goal() -> DmpError {
    DmpError::NotFinite(
        "this goal makes the motion overflow the range of floating-point numbers; the goal is \
         unchanged: check its units"
            .into(),
    )
}

#[cold]
fn overflow_in_step() -> DmpError {
    DmpError::NotFinite(
        "the step would leave the range of floating-point numbers (the state overflows); \
         the runner's state is unchanged: check the units of the start, goal and model, and tau"
            .into(),
    )
}

/// Refuses a rollout whose outputs are not all finite, naming the first sample that is not:
/// the motion overflowed the floating-point range (absurd units, gains or model values).
/// `width` is the number of values per sample in each array.
pub fn check_finite_output(arrays: &[(&[f64], usize)], dt: f64) -> Result<()> {
    // fast path without early exits (an OR reduction vectorises); the index only on failure
    let bad = arrays
        .iter()
        .any(|(a, _)| a.iter().fold(false, |b, v| b | !v.is_finite()));
    if !bad {
        return Ok(());
    }
    let first = arrays
        .iter()
        .filter_map(|(a, w)| a.iter().position(|v| !v.is_finite()).map(|i| i / w))
        .min();
    match first {
        None => Ok(()),
        Some(k) => Err(DmpError::NotFinite(format!(
            "the rollout overflows the range of floating-point numbers at sample {k} (t = {} \
             s): the start, goal, tau or the model's values are too large for this motion; \
             check their units",
            show(k as f64 * dt)
        ))),
    }
}

/// Checks that a start, goal or normal is a finite 3-vector.
pub fn check_point(v: &Vector3<f64>, name: &'static str) -> Result<()> {
    if v.iter().all(|c| c.is_finite()) {
        Ok(())
    } else {
        Err(DmpError::InvalidInput {
            name,
            reason: format!("must be finite, got {:?}", v.as_slice()),
        })
    }
}

/// Amplification `|R(hμ)|` per step of `integrator` on the linear part of the system,
/// `d/dt (y, z) = (1/τ) M (y, z)`, `M = [[0, 1], [−α_zβ_z, −α_z]]`, for its eigenvalue of largest
/// amplification (`h = dt/τ`). The forcing term is an input and does not change it.
fn amplification(gains: Gains, integrator: Integrator, h: f64) -> f64 {
    use nalgebra::Complex;
    let (a, b) = (gains.alpha_z, gains.beta_z);
    let disc = a * a - 4.0 * a * b;
    let (re, im) = if disc >= 0.0 {
        (0.0, 0.0)
    } else {
        (-0.5 * a, 0.5 * (-disc).sqrt())
    };
    let mus: [Complex<f64>; 2] = if disc >= 0.0 {
        let r = disc.sqrt();
        [
            Complex::new(0.5 * (-a + r), 0.0),
            Complex::new(0.5 * (-a - r), 0.0),
        ]
    } else {
        [Complex::new(re, im), Complex::new(re, -im)]
    };
    let [ra, rb] = mus.map(|mu| {
        let z = mu * h;
        let r = match integrator {
            Integrator::Euler => Complex::new(1.0, 0.0) + z,
            Integrator::Rk4 => {
                Complex::new(1.0, 0.0) + z + z * z / 2.0 + z * z * z / 6.0 + z * z * z * z / 24.0
            }
        };
        r.norm()
    });
    // a NaN or infinite amplification (absurd gains or step) is not stable: never let the
    // comparison below read it as small
    if ra.is_finite() && rb.is_finite() {
        ra.max(rb)
    } else {
        f64::INFINITY
    }
}

/// Refuses a step `dt` for which the integration of SPEC 7 would diverge (SPEC 7 leaves the
/// step size to the caller; an exploding or NaN trajectory is never a useful answer).
pub fn check_stable(gains: Gains, integrator: Integrator, dt: f64, tau: f64) -> Result<()> {
    // 1 + 1e-12: the marginal case |R| = 1 (e.g. Euler at dt = 4τ/α_z, critically damped)
    // does not grow; round-off must not turn it into a refusal.
    if amplification(gains, integrator, dt / tau) <= 1.0 + 1e-12 {
        return Ok(());
    }
    // the largest stable step, by bisection on h (only on this error path). No step with
    // |hμ| > 3 is stable for Euler or RK4 (RK4's region reaches |z| ≈ 2.83), so the search starts
    // below 4/ρ, ρ the largest |μ|: a huge dt (1e308) still finds the boundary in 60 halvings.
    let (a, b) = (gains.alpha_z, gains.beta_z);
    let disc = a * a - 4.0 * a * b;
    let rho = if disc >= 0.0 {
        0.5 * (a + disc.sqrt())
    } else {
        (a * b).sqrt()
    };
    let bound = 4.0 / rho;
    let mut hi = dt / tau;
    if bound.is_finite() && bound > 0.0 && bound < hi {
        hi = bound;
    }
    let mut lo = 0.0;
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if amplification(gains, integrator, mid) <= 1.0 + 1e-12 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let largest = lo * tau;
    let setting = format!(
        "tau = {} s with alpha_z = {}, beta_z = {}",
        show(tau),
        show(gains.alpha_z),
        show(gains.beta_z)
    );
    if !(largest > 0.0 && largest.is_normal()) {
        return Err(DmpError::InvalidInput {
            name: "dt",
            reason: format!(
                "no step size integrates {setting} stably: the gains are too large for \
                 floating-point arithmetic; use gains of a usable size (alpha_z = 4 beta_z, e.g. \
                 80 and 20) or a larger tau"
            ),
        });
    }
    let other = match integrator {
        Integrator::Euler => "integrator='rk4' or a larger tau",
        Integrator::Rk4 => "a larger tau",
    };
    Err(DmpError::InvalidInput {
        name: "dt",
        reason: format!(
            "dt = {} s is too large for {setting}: the {} integration would diverge; use dt <= \
             {largest:.4e} s (or {other})",
            show(dt),
            integrator.name(),
        ),
    })
}

/// A runner's step check: `dt > 0` and stable, skipped when `dt` equals the last step size
/// checked (`checked`, updated), so a fixed-period control loop pays one comparison per step.
#[inline]
pub fn check_step(
    checked: &mut f64,
    gains: Gains,
    integrator: Integrator,
    dt: f64,
    tau: f64,
) -> Result<()> {
    if dt != *checked {
        check_positive("dt", dt)?;
        check_stable(gains, integrator, dt, tau)?;
        *checked = dt;
    }
    Ok(())
}

/// `K = floor(duration/dt + 0.5)` (SPEC 7 "Time grid"; half rounds up), bounded.
pub fn step_count(duration: f64, dt: f64) -> Result<usize> {
    positive("dt", dt)?;
    positive("duration", duration)?;
    let k = (duration / dt + 0.5).floor();
    if k.is_nan() || k >= MAX_ROLLOUT_SAMPLES as f64 {
        return Err(DmpError::InvalidInput {
            name: "dt",
            reason: format!(
                "a rollout of {k:e} samples (duration {} s, dt {} s) is too long to return at \
                 once (limit {MAX_ROLLOUT_SAMPLES}); use a larger dt, or step a runner from \
                 start(...)",
                show(duration),
                show(dt)
            ),
        });
    }
    Ok(k as usize)
}

/// Checks an execution's `‖new‖` against the demo's for `global` (SPEC 7).
pub fn check_global_execution(new_norm: f64, demo_norm: f64, what: &str) -> Result<()> {
    if new_norm <= crate::constants::GLOBAL_REFUSE_REL * demo_norm {
        return Err(DmpError::DegenerateExecution(format!(
            "formulation 'global' cannot execute this {what} motion: the new goal equals the new \
             start (distance {new_norm:e}), so s_g = 0 and the direction n that R_g targets is \
             undefined (eq. 13); choose a goal different from the start"
        )));
    }
    Ok(())
}

/// Refuses a whole-trajectory call before it allocates when its result would exceed the
/// memory limit (see `memory`): `items` rollouts (1 for a single rollout) of `samples` samples,
/// each with `per_item` values per sample, plus `shared` values per sample (time, phase).
pub fn check_output_memory(
    items: usize,
    samples: usize,
    per_item: usize,
    shared: usize,
) -> Result<()> {
    let per_rollout = samples as u128 * per_item as u128;
    let values = per_rollout * items as u128 + samples as u128 * shared as u128;
    let bytes = crate::memory::f64_bytes(values);
    if items <= 1 {
        crate::memory::check(
            bytes,
            || format!("a rollout of {samples} samples"),
            "use a larger dt or a shorter duration, or step a runner from start(...)",
        )
    } else {
        let fit =
            (crate::memory::memory_limit() as u128 / crate::memory::f64_bytes(per_rollout)).max(1);
        crate::memory::check(
            bytes,
            || format!("a batch of {items} rollouts of {samples} samples"),
            &format!("split the batch into chunks of at most {fit} items, or use a larger dt"),
        )
    }
}

/// Work values a fit holds per demonstration sample and part (derivatives, phase, targets, and
/// for orientation the normalised quaternions and the error curve), rounded up.
const FIT_VALUES_PER_SAMPLE: u128 = 24;

/// Refuses a fit before it allocates when its work arrays would exceed the memory limit:
/// `parts` systems (2 for a Cartesian DMP, fitted at the same time) of `samples` samples.
pub fn check_fit_memory(cfg: &DmpConfig, samples: usize, parts: usize) -> Result<()> {
    let (t, n) = (samples as u128, cfg.n_kernels as u128);
    // (least squares checks its own system once its bandwidth is known: least_squares.rs)
    let values = t * FIT_VALUES_PER_SAMPLE + 2 * n;
    let hint = "subsample the demonstration";
    crate::memory::check(
        crate::memory::f64_bytes(values * parts as u128),
        || {
            format!(
                "fitting {samples} samples with {n} kernels (train='{}')",
                cfg.train.name()
            )
        },
        hint,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_step_that_overflows_keeps_the_state() {
        let cfg = DmpConfig::new(
            5,
            40.0,
            10.0,
            4.61,
            Formulation::Global,
            TrainMethod::Lwr,
            0.0,
            1.0,
        )
        .unwrap();
        let t: Vec<f64> = (0..50).map(|k| k as f64 * 0.02).collect();
        let y: Vec<Vector3<f64>> = t.iter().map(|&s| Vector3::new(s, s * s, -s)).collect();
        let frame = DemoFrame {
            goal: y[49],
            map: TargetMap {
                scale: y[49] - y[0],
                offset: y[49] - y[0],
                delta: y[49] - y[0],
            },
            what: "position",
        };
        let (sys, _) = fit_system(&cfg, &t, &y, None, None, None, &frame).unwrap();
        let law = sys
            .law(
                y[49],
                y[49] - y[0],
                y[49] - y[0],
                -1.0,
                &crate::rotation::RotationSpec::Free,
                "position",
            )
            .unwrap();
        let mut s = sys.initial_state(&law, y[0], InitialVelocity::Zero);
        s.y.x = f64::MAX;
        s.z.x = f64::MAX;
        let before = s;
        let e = sys.step_checked(&law, Integrator::Euler, &mut s, 0.01, 1.0);
        assert!(matches!(e, Err(DmpError::NotFinite(_))));
        assert_eq!(s, before);
        assert_eq!(check_median_of(&[3.0, 1.0, 2.0, 10.0]), 2.5);
    }

    fn check_median_of(v: &[f64]) -> f64 {
        median(&mut v.to_vec())
    }
}
