//! One fitted transformation system of dimension `D` and its time integration (math.md §6–7,
//! any dimension). Position, orientation (in error coordinates) and the N-D DMP are all instances
//! of it.

use nalgebra::{Dim, Dyn, Vector3};

use crate::basis::{decay_phase, phase_decay, ActivationPlan, Basis};
use crate::checks::check_positive;
use crate::config::DmpConfig;
use crate::error::{DmpError, Result};
use crate::formulation::{Formulation, Law, LawInput, LawWork, Quantity};
use crate::gains::Gains;
use crate::linalg::{scaled_norm, Alloc, Columns, DefaultAllocator, Vector};
use crate::named::{InitialVelocity, Integrator};
use crate::rotation::RotationSpec;
use crate::train::{fit_weights, Stencil};

/// A fitted transformation system: its basis, its weights and what an execution needs of the
/// demonstration. Its fields describe the model; executing it is the models' business
/// ([`crate::Dmp`], [`crate::OrientationDmp`], [`crate::CartesianDmp`]).
#[derive(Clone, Debug, PartialEq)]
pub struct FittedSystem<D: Dim>
where
    DefaultAllocator: Alloc<D>,
{
    /// Which law the weights were trained for.
    pub formulation: Formulation,
    /// What the values are (position, any values, orientation error).
    pub quantity: Quantity,
    /// The demonstration's start-to-goal vector: `g_d − y₀,d` (orientation `e_Q,0,d`).
    pub demo_delta: Vector<D>,
    /// Kernels.
    pub basis: Basis,
    /// `w_i`, one column per kernel.
    pub weights: Columns<D>,
    /// α_z, β_z.
    pub gains: Gains,
    /// α_x.
    pub alpha_x: f64,
    /// τ_d.
    pub tau_demo: f64,
    /// T_d = t_last − t_0.
    pub duration_demo: f64,
    /// ẏ_d(t₀) (orientation: ė_d(t₀)), for `InitialVelocity::Demo`.
    pub initial_velocity: Vector<D>,
    /// Demo plane normal of math.md §5 (3-D systems only), when defined.
    pub plane_normal: Option<Vector3<f64>>,
}

/// What [`fit_system`] needs of the demonstration besides its samples: what the values are, the
/// attractor `g_d` (0 for the orientation error) and the start-to-goal vector `g_d − y₀,d`
/// (`e_Q,0,d`), from which each formulation builds its targets (math.md §6).
pub(crate) struct DemoGeometry<D: Dim>
where
    DefaultAllocator: Alloc<D>,
{
    pub(crate) quantity: Quantity,
    pub(crate) goal: Vector<D>,
    pub(crate) delta: Vector<D>,
}

/// Work values a fit holds per demonstration sample and dimension (derivatives, targets) and per
/// sample (phase, derivative stencil, and for orientation the quaternions and the error curve),
/// rounded up.
const FIT_VALUES_PER_SAMPLE_AND_DIM: u128 = 4;
const FIT_VALUES_PER_SAMPLE: u128 = 12;

/// Refuses a fit before it allocates when its work arrays would exceed the memory limit:
/// `parts` systems (2 for a Cartesian DMP, fitted at the same time) of `samples` samples in
/// `dims` dimensions. (Least squares checks its own system once its bandwidth is known.)
pub(crate) fn check_fit_memory(
    cfg: &DmpConfig,
    samples: usize,
    dims: usize,
    parts: usize,
) -> Result<()> {
    let (t, n) = (samples as u128, cfg.n_kernels as u128);
    let per_sample = FIT_VALUES_PER_SAMPLE_AND_DIM * dims as u128 + FIT_VALUES_PER_SAMPLE;
    let values = (t * per_sample + (dims as u128 + 2) * n) * parts as u128;
    crate::memory::check(
        crate::memory::f64_bytes(values),
        || {
            format!(
                "fitting {samples} samples of {dims} dimensions with {n} kernels (train='{}')",
                cfg.train.name()
            )
        },
        "subsample the demonstration",
    )
}

/// The first coordinate whose absolute weights sum beyond the floating-point range. `F(x)` is a
/// convex combination of the weights times `x ≤ 1`, so finite sums keep every forcing value
/// finite; the model file reader applies the same rule.
pub(crate) fn overflowing_weight_column<D: Dim>(weights: &Columns<D>) -> Option<usize>
where
    DefaultAllocator: Alloc<D>,
{
    (0..weights.nrows()).find(|&j| {
        !weights
            .row(j)
            .iter()
            .map(|w| w.abs())
            .sum::<f64>()
            .is_finite()
    })
}

/// Fits one system to the samples `y` (one column per sample) (math.md §6): derivatives, `f_k`,
/// targets, weights. Optional `y_dot`, `y_ddot` replace the numerical derivatives.
pub(crate) fn fit_system<D: Dim>(
    cfg: &DmpConfig,
    t: &[f64],
    y: &Columns<D>,
    y_dot: Option<Columns<D>>,
    y_ddot: Option<Columns<D>>,
    tau_demo: Option<f64>,
    demo: DemoGeometry<D>,
) -> Result<(FittedSystem<D>, Vec<String>)>
where
    DefaultAllocator: Alloc<D>,
    Vector<D>: Send,
    Columns<D>: Sync,
{
    let n = t.len();
    let duration = t[n - 1] - t[0];
    let tau_d = tau_demo.unwrap_or(duration);
    check_positive("tau_demo", tau_d)?;
    // each phase below is one pass over the samples: check for an interruption between them
    let mut ticker = crate::interrupt::Ticker::new();
    let dv = y.nrows();
    let samples = || y.as_slice().chunks_exact(dv);
    let y0 = &y.as_slice()[..dv];
    // max_k |y_k − y_0|: the largest plain sum of squares, and the overflow-safe scaled norm
    // for the samples whose sum left the normal range
    let mut offset = vec![0.0; dv];
    let (mut largest_sq, mut scaled) = (0.0f64, 0.0f64);
    for (k, p) in samples().enumerate() {
        ticker.tick(k)?;
        for ((o, a), b) in offset.iter_mut().zip(p).zip(y0) {
            *o = a - b;
        }
        let sq: f64 = offset.iter().map(|c| c * c).sum();
        if sq.is_finite() && sq >= f64::MIN_POSITIVE {
            largest_sq = largest_sq.max(sq);
        } else {
            scaled = scaled.max(scaled_norm(&offset));
        }
    }
    let extent = largest_sq.sqrt().max(scaled);
    let mut warnings =
        cfg.formulation
            .check_encodable(demo.quantity, demo.delta.as_slice(), extent)?;

    ticker.checkpoint()?;
    let stencil = Stencil::new(t)?;
    ticker.checkpoint()?;
    let yd = match y_dot {
        Some(v) => v,
        None => stencil.apply(y)?,
    };
    ticker.checkpoint()?;
    let ydd = match y_ddot {
        Some(v) => v,
        None => stencil.apply(&yd)?,
    };
    ticker.checkpoint()?;
    let Gains { alpha_z, beta_z } = cfg.gains;
    let mut x = crate::memory::with_capacity(n)?;
    x.extend(
        t.iter()
            .map(|tk| (-cfg.alpha_x * (tk - t[0]) / tau_d).exp()),
    );
    // f_k = τ_d² ÿ_k + α_z τ_d ẏ_k + α_zβ_z (y_k − g_d), overwriting ÿ
    let mut f = ydd;
    let goal = demo.goal.as_slice();
    let rows = f.as_mut_slice().chunks_exact_mut(dv);
    for ((fk, yk), ydk) in rows.zip(samples()).zip(yd.as_slice().chunks_exact(dv)) {
        for (((fi, yi), ydi), gi) in fk.iter_mut().zip(yk).zip(ydk).zip(goal) {
            *fi = *fi * (tau_d * tau_d) + ydi * (alpha_z * tau_d) + (yi - gi) * (alpha_z * beta_z);
        }
    }
    ticker.checkpoint()?;
    cfg.formulation
        .targets(demo.quantity, &demo.delta, &mut f, &x, cfg.gains);
    ticker.checkpoint()?;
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
        return Err(DmpError::TrainingFailed(format!(
            "the kernels are too narrow to represent: kernel_width = {:e} with {} kernels and \
             alpha_x = {:e} makes a kernel width or centre underflow; use a larger kernel_width, \
             fewer kernels or a smaller alpha_x",
            cfg.kernel_width, cfg.n_kernels, cfg.alpha_x
        )));
    }
    let what = demo.quantity.name();
    let (weights, ill_conditioned) = fit_weights(&basis, &x, &f, cfg.train, cfg.ridge, what)?;
    warnings.extend(ill_conditioned);
    if let Some(i) = weights
        .column_iter()
        .position(|w| !w.iter().all(|c| c.is_finite()))
    {
        return Err(DmpError::TrainingFailed(format!(
            "training produced a non-finite weight for kernel {i}; the demonstration's \
             derivatives overflow (check its units and time stamps)"
        )));
    }
    if let Some(j) = overflowing_weight_column(&weights) {
        return Err(DmpError::TrainingFailed(format!(
            "training produced weights too large to use (the absolute values in coordinate {j} \
             sum beyond the floating-point range, so the forcing term could overflow); check the \
             demonstration's units and the gains"
        )));
    }
    ticker.checkpoint()?;
    let plane_normal = if y.nrows() == 3 {
        let points: Vec<Vector3<f64>> = y
            .column_iter()
            .map(|c| Vector3::new(c[0], c[1], c[2]))
            .collect();
        ticker.checkpoint()?;
        crate::rotation::demo_plane_normal(&points)
    } else {
        None
    };
    Ok((
        FittedSystem {
            formulation: cfg.formulation,
            quantity: demo.quantity,
            demo_delta: demo.delta,
            basis,
            weights,
            gains: cfg.gains,
            alpha_x: cfg.alpha_x,
            tau_demo: tau_d,
            duration_demo: duration,
            initial_velocity: yd.column(0).into_owned(),
            plane_normal,
        },
        warnings,
    ))
}

/// The phases and kernel activations of an execution's steps, shared by a batch (see
/// [`FittedSystem::step_plan`]).
#[derive(Clone, Debug, Default)]
pub(crate) struct StepPlan {
    /// Phase at the end of step `k`.
    x1: Vec<f64>,
    /// Phase at the middle of step `k`.
    xh: Vec<f64>,
    /// Activations at the start, then per step at the middle (RK4) and the end.
    act: ActivationPlan,
    rk4: bool,
}

impl StepPlan {
    /// Bytes a plan of `steps` steps holds at most for `kernels` kernels.
    pub(crate) fn bytes(steps: usize, kernels: usize, integrator: Integrator) -> u128 {
        let evals = 1 + steps as u128 * if integrator == Integrator::Rk4 { 2 } else { 1 };
        // offsets and scale (8 bytes each), entries (16 bytes) per active kernel, phases
        evals * (16 + 16 * kernels as u128) + 16 * steps as u128
    }
}

/// An iterator of known length (the chain of phases of [`FittedSystem::step_plan`]).
struct Counted<I>(I, usize);

impl<I: Iterator<Item = f64>> Iterator for Counted<I> {
    type Item = f64;
    fn next(&mut self) -> Option<f64> {
        self.0.next()
    }
    fn size_hint(&self) -> (usize, Option<usize>) {
        (self.1, Some(self.1))
    }
}

impl<I: Iterator<Item = f64>> ExactSizeIterator for Counted<I> {}

/// Integration state of one system: `(y, z, x)` plus the forcing value and right-hand side at
/// that state, cached so each Euler step evaluates the kernels once and each RK4 step twice.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct State<D: Dim>
where
    DefaultAllocator: Alloc<D>,
{
    /// y (or e_Q).
    pub y: Vector<D>,
    /// z = τ ẏ.
    pub z: Vector<D>,
    /// Phase x.
    pub x: f64,
    /// F(x).
    pub f: Vector<D>,
    /// τż at this state.
    pub r: Vector<D>,
    /// Nearest kernel at `x` (speeds up the next forcing evaluation; no effect on values).
    pub hint: usize,
}

impl<D: Dim> State<D>
where
    DefaultAllocator: Alloc<D>,
{
    /// Copies `other` into `self` without allocating (`clone_from` of a `Dyn` vector would).
    #[inline]
    pub(crate) fn assign(&mut self, other: &State<D>) {
        self.y.copy_from(&other.y);
        self.z.copy_from(&other.z);
        self.f.copy_from(&other.f);
        self.r.copy_from(&other.r);
        self.x = other.x;
        self.hint = other.hint;
    }

    /// Whether every component is a finite number.
    #[inline]
    pub(crate) fn is_finite(&self) -> bool {
        self.y
            .iter()
            .chain(self.z.iter())
            .chain(self.r.iter())
            .all(|v| v.is_finite())
            && self.x.is_finite()
    }

    /// Whether the state and what a runner reports of it with temporal scaling `tau` (the
    /// velocity `z/τ` and acceleration `r/τ²`, computed as the outputs compute them) are finite:
    /// a finite `z` can overflow when divided by a `τ < 1`.
    #[inline]
    pub(crate) fn outputs_finite(&self, tau: f64) -> bool {
        let inv = 1.0 / (tau * tau);
        self.is_finite()
            && self.z.iter().all(|z| (z / tau).is_finite())
            && self.r.iter().all(|r| (r * inv).is_finite())
    }
}

/// The work vectors of one RK4 step (stages 2–4, and the forcing value at the half step), kept
/// by a runner so that stepping never allocates, also in `Dyn` dimensions.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Scratch<D: Dim>
where
    DefaultAllocator: Alloc<D>,
{
    y2: Vector<D>,
    z2: Vector<D>,
    r2: Vector<D>,
    y3: Vector<D>,
    z3: Vector<D>,
    r3: Vector<D>,
    y4: Vector<D>,
    z4: Vector<D>,
    r4: Vector<D>,
    /// F at the half step (RK4) and at the end of the step.
    pub fh: Vector<D>,
    /// F at the end of the step.
    pub f1: Vector<D>,
    /// The coupling term `C` added to `τż` (math.md §11), held over a step; used when
    /// `coupled`.
    pub coupling: Vector<D>,
    /// Whether `coupling` is part of the right-hand side (false: the open-loop system).
    pub coupled: bool,
}

impl<D: Dim> Scratch<D>
where
    DefaultAllocator: Alloc<D>,
{
    /// Work vectors for dimension `d`.
    pub(crate) fn new(d: D) -> Self {
        let z = crate::linalg::zeros(d);
        Scratch {
            y2: z.clone(),
            z2: z.clone(),
            r2: z.clone(),
            y3: z.clone(),
            z3: z.clone(),
            r3: z.clone(),
            y4: z.clone(),
            z4: z.clone(),
            r4: z.clone(),
            fh: z.clone(),
            f1: z.clone(),
            coupling: z,
            coupled: false,
        }
    }
}

impl<D: Dim> FittedSystem<D>
where
    DefaultAllocator: Alloc<D>,
{
    /// The system's dimension.
    pub fn dim(&self) -> D {
        self.weights.shape_generic().0
    }

    /// A copy with other weights: `w` holds `N·D` values, kernel by kernel (`(N, D)` row-major,
    /// the layout of [`FittedSystem::weights`]). What the demonstration fixed (basis, gains, τ_d,
    /// initial velocity, plane normal) stays; this is how policy search varies a DMP.
    ///
    /// # Errors
    /// `InvalidInput` (named `name`) for the wrong number of values, a non-finite value or a
    /// coordinate whose absolute weights sum beyond the floating-point range (the rule of a fit
    /// and of the model file).
    pub fn with_weights(&self, w: &[f64], name: &'static str) -> Result<Self> {
        let (d, n) = (self.weights.nrows(), self.weights.ncols());
        if w.len() != n * d {
            return Err(DmpError::InvalidInput {
                name,
                reason: format!(
                    "expected {} values ({n} kernels x {d} dimensions, shape ({n}, {d})), got {}",
                    n * d,
                    w.len()
                ),
            });
        }
        if let Some(k) = w.iter().position(|v| !v.is_finite()) {
            return Err(DmpError::InvalidInput {
                name,
                reason: format!(
                    "kernel {}, coordinate {} is {}: weights must be finite",
                    k / d,
                    k % d,
                    crate::display::show(w[k])
                ),
            });
        }
        let weights = Columns::<D>::from_column_slice_generic(self.dim(), Dyn(n), w);
        if let Some(j) = overflowing_weight_column(&weights) {
            return Err(DmpError::InvalidInput {
                name,
                reason: format!(
                    "the absolute weights of coordinate {j} sum beyond the floating-point range, \
                     so the forcing term could overflow"
                ),
            });
        }
        Ok(FittedSystem {
            weights,
            basis: self.basis.clone(),
            initial_velocity: self.initial_velocity.clone(),
            demo_delta: self.demo_delta.clone(),
            ..*self
        })
    }

    /// The law of math.md §3–4 for an execution with attractor `goal` and start-to-goal
    /// vector `new` (`g − y₀`; orientation `e_Q,0`), fixed at its start (math.md §7), into
    /// `law` without allocating (see [`Formulation::law_into`]).
    pub(crate) fn law_into(
        &self,
        goal: &Vector<D>,
        new: &Vector<D>,
        rotation: &RotationSpec,
        law: &mut Law<D>,
        work: &mut LawWork<D>,
    ) -> Result<()> {
        let input = LawInput {
            gains: self.gains,
            quantity: self.quantity,
            goal,
            new,
            demo: &self.demo_delta,
            rotation,
            plane_normal: self.plane_normal.as_ref(),
        };
        self.formulation.law_into(&input, law, work)
    }

    /// Whether this system has no law for the start-to-goal vector `new`: `global` with the new
    /// goal at the new start (math.md §7). Allocates nothing (a goal filter asks at each step,
    /// math.md §11, where [`FittedSystem::law_into`] would build its refusal's message).
    pub(crate) fn no_law_for(&self, new: &Vector<D>) -> bool {
        self.formulation == Formulation::Global
            && crate::formulation::global_degenerate(
                scaled_norm(new.as_slice()),
                scaled_norm(self.demo_delta.as_slice()),
            )
    }

    /// [`FittedSystem::law_into`] into a new law.
    pub(crate) fn law(
        &self,
        goal: &Vector<D>,
        new: &Vector<D>,
        rotation: &RotationSpec,
    ) -> Result<Law<D>> {
        let mut law = self.new_law()?;
        self.law_into(goal, new, rotation, &mut law, &mut LawWork::new(self.dim()))?;
        Ok(law)
    }

    /// A law of this system's formulation and dimension, every value 0.
    ///
    /// # Errors
    /// `OutOfMemory` (see [`Law::zeros`]).
    pub(crate) fn new_law(&self) -> Result<Law<D>> {
        Law::zeros(self.dim(), self.formulation)
    }

    /// The start state of math.md §7: `y₀`, `x = 1`, `z₀` by `rule`.
    pub(crate) fn initial_state(
        &self,
        law: &Law<D>,
        y0: Vector<D>,
        rule: InitialVelocity,
    ) -> State<D> {
        let d = self.dim();
        let z = match rule {
            InitialVelocity::Zero => crate::linalg::zeros(d),
            InitialVelocity::Demo => law.initial_z(&(&self.initial_velocity * self.tau_demo)),
        };
        let mut hint = 0;
        let mut f = crate::linalg::zeros(d);
        self.basis
            .forcing_into(&self.weights, 1.0, &mut hint, &mut f);
        let mut r = crate::linalg::zeros(d);
        law.rhs_into(self.gains, &y0, &z, &f, 1.0, &mut r);
        State {
            y: y0,
            z,
            x: 1.0,
            f,
            r,
            hint,
        }
    }

    /// [`Trained::initial_state`] for a runner: refused when it is not finite (a start, goal
    /// or τ so large that the motion leaves the floating-point range at once).
    pub(crate) fn checked_initial_state(
        &self,
        law: &Law<D>,
        y0: Vector<D>,
        rule: InitialVelocity,
        tau: f64,
    ) -> Result<State<D>> {
        let s = self.initial_state(law, y0, rule);
        if s.outputs_finite(tau) {
            Ok(s)
        } else {
            Err(overflow_at_start())
        }
    }

    /// The phase's decay factors over a step of `dt` and over half of it (math.md §7).
    #[inline]
    pub(crate) fn decay_factors(&self, dt: f64, tau: f64) -> (f64, f64) {
        (
            phase_decay(self.alpha_x, dt, tau),
            phase_decay(self.alpha_x, 0.5 * dt, tau),
        )
    }

    /// The phases at the end and (for RK4) the middle of a step from `x` (math.md §7).
    #[inline]
    pub(crate) fn step_phases(&self, x: f64, dt: f64, tau: f64) -> (f64, f64) {
        let (full, half) = self.decay_factors(dt, tau);
        (decay_phase(x, full), decay_phase(x, half))
    }

    /// [`Trained::step`] with the decay factors of `dt` already computed (a rollout's steps
    /// share them).
    #[inline]
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn step_decaying(
        &self,
        law: &Law<D>,
        integrator: Integrator,
        s: &mut State<D>,
        w: &mut Scratch<D>,
        dt: f64,
        tau: f64,
        (full, half): (f64, f64),
    ) {
        let (x1, xh) = (decay_phase(s.x, full), decay_phase(s.x, half));
        if integrator == Integrator::Rk4 {
            self.basis
                .forcing_into(&self.weights, xh, &mut s.hint, &mut w.fh);
        }
        self.basis
            .forcing_into(&self.weights, x1, &mut s.hint, &mut w.f1);
        self.advance(law, integrator, s, w, dt / tau, x1, xh);
    }

    /// The phases and kernel activations of `steps` steps of `dt` from the start (`x = 1`),
    /// shared by every execution with this τ, dt and integrator (see [`ActivationPlan`]).
    ///
    /// # Errors
    /// `TooLarge` / `OutOfMemory` when the plan does not fit the memory limit.
    pub(crate) fn step_plan(
        &self,
        steps: usize,
        dt: f64,
        tau: f64,
        integrator: Integrator,
    ) -> Result<StepPlan> {
        let mut x1s = crate::memory::with_capacity(steps)?;
        let mut xhs = crate::memory::with_capacity(steps)?;
        let mut x = 1.0;
        for _ in 0..steps {
            let (x1, xh) = self.step_phases(x, dt, tau);
            x1s.push(x1);
            xhs.push(xh);
            x = x1;
        }
        let rk4 = integrator == Integrator::Rk4;
        // in the order of the forcing evaluations of `initial_state` and `step`: the start,
        // then per step the middle (RK4) and the end
        let phases = std::iter::once(1.0).chain(
            x1s.iter()
                .zip(&xhs)
                .flat_map(|(&x1, &xh)| {
                    if rk4 {
                        [Some(xh), Some(x1)]
                    } else {
                        [Some(x1), None]
                    }
                })
                .flatten(),
        );
        let count = 1 + steps * if rk4 { 2 } else { 1 };
        let act = self.basis.plan(Counted(phases, count), 0)?;
        Ok(StepPlan {
            x1: x1s,
            xh: xhs,
            act,
            rk4,
        })
    }

    /// Step `k` (from step `k`'s start state) with the phases and activations of `plan`: the
    /// values of [`Trained::step`] bit for bit, without evaluating a kernel.
    #[inline]
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn step_planned(
        &self,
        law: &Law<D>,
        integrator: Integrator,
        s: &mut State<D>,
        w: &mut Scratch<D>,
        plan: &StepPlan,
        k: usize,
        h: f64,
    ) {
        let (x1, xh) = (plan.x1[k], plan.xh[k]);
        if plan.rk4 {
            plan.act.forcing_into(1 + 2 * k, &self.weights, &mut w.fh);
            plan.act.forcing_into(2 + 2 * k, &self.weights, &mut w.f1);
        } else {
            plan.act.forcing_into(1 + k, &self.weights, &mut w.f1);
        }
        self.advance(law, integrator, s, w, h, x1, xh);
    }

    /// One step with the forcing values already in `w.f1` (at the end of the step, phase `x1`)
    /// and `w.fh` (at its middle, phase `xh`, RK4 only). `h = dt/τ`.
    #[inline]
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn advance(
        &self,
        law: &Law<D>,
        integrator: Integrator,
        s: &mut State<D>,
        w: &mut Scratch<D>,
        h: f64,
        x1: f64,
        xh: f64,
    ) {
        let g = self.gains;
        let d = s.y.len();
        // the coupling term, held over the step, in every stage's right-hand side
        match integrator {
            Integrator::Euler => {
                for i in 0..d {
                    s.y[i] += s.z[i] * h;
                    s.z[i] += s.r[i] * h;
                }
            }
            Integrator::Rk4 => {
                let hh = 0.5 * h;
                for i in 0..d {
                    w.y2[i] = s.y[i] + s.z[i] * hh;
                    w.z2[i] = s.z[i] + s.r[i] * hh;
                }
                law.rhs_into(g, &w.y2, &w.z2, &w.fh, xh, &mut w.r2);
                add_coupling(w.coupled, &w.coupling, &mut w.r2);
                for i in 0..d {
                    w.y3[i] = s.y[i] + w.z2[i] * hh;
                    w.z3[i] = s.z[i] + w.r2[i] * hh;
                }
                law.rhs_into(g, &w.y3, &w.z3, &w.fh, xh, &mut w.r3);
                add_coupling(w.coupled, &w.coupling, &mut w.r3);
                for i in 0..d {
                    w.y4[i] = s.y[i] + w.z3[i] * h;
                    w.z4[i] = s.z[i] + w.r3[i] * h;
                }
                law.rhs_into(g, &w.y4, &w.z4, &w.f1, x1, &mut w.r4);
                add_coupling(w.coupled, &w.coupling, &mut w.r4);
                let h6 = h / 6.0;
                for i in 0..d {
                    s.y[i] += (s.z[i] + w.z2[i] * 2.0 + w.z3[i] * 2.0 + w.z4[i]) * h6;
                    s.z[i] += (s.r[i] + w.r2[i] * 2.0 + w.r3[i] * 2.0 + w.r4[i]) * h6;
                }
            }
        }
        s.x = x1;
        s.f.copy_from(&w.f1);
        let State { y, z, f, r, .. } = s;
        law.rhs_into(g, y, z, f, x1, r);
        add_coupling(w.coupled, &w.coupling, r);
    }

    /// Recomputes the cached right-hand side of `s` with the coupling of `w` (after the state or
    /// the coupling changed at the start of a step).
    #[inline]
    pub(crate) fn refresh_coupled(&self, law: &Law<D>, s: &mut State<D>, w: &Scratch<D>) {
        let State { y, z, f, x, r, .. } = s;
        law.rhs_into(self.gains, y, z, f, *x, r);
        add_coupling(w.coupled, &w.coupling, r);
    }
}

/// `r += C` when the coupling `C` is on (math.md §11).
#[inline(always)]
fn add_coupling<D: Dim>(on: bool, coupling: &Vector<D>, r: &mut Vector<D>)
where
    DefaultAllocator: Alloc<D>,
{
    if on {
        *r += coupling;
    }
}

/// A start whose state or outputs would leave the floating-point range.
#[cold]
pub(crate) fn overflow_at_start() -> DmpError {
    DmpError::NotFinite(
        "the motion overflows the range of floating-point numbers at its start: the start, \
         goal or tau are too large for this model; check their units"
            .into(),
    )
}

/// A goal change whose new law would make the state leave the floating-point range.
#[cold]
pub(crate) fn overflow_at_goal() -> DmpError {
    DmpError::NotFinite(
        "this goal makes the motion overflow the range of floating-point numbers; the goal is \
         unchanged: check its units"
            .into(),
    )
}

/// A step whose new state would leave the floating-point range.
#[cold]
pub(crate) fn overflow_in_step() -> DmpError {
    DmpError::NotFinite(
        "the step would leave the range of floating-point numbers (the state overflows); the \
         runner's state is unchanged: check the units of the start, goal and model, and tau"
            .into(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg::columns_from;
    use nalgebra::U3;

    /// A fitted 3-D system of a smooth curve and its demonstration's start and goal.
    fn fitted(f: Formulation) -> (FittedSystem<U3>, Vector<U3>, Vector<U3>) {
        let cfg = DmpConfig::builder()
            .n_kernels(8)
            .gains(40.0, 10.0)
            .formulation(f)
            .build()
            .unwrap();
        let t: Vec<f64> = (0..60).map(|k| k as f64 * 0.02).collect();
        let flat: Vec<f64> = t.iter().flat_map(|&s| [s, s * s, -0.5 * s]).collect();
        let y = columns_from(U3, &flat);
        let (y0, g) = (y.column(0).into_owned(), y.column(59).into_owned());
        let demo = DemoGeometry {
            quantity: Quantity::Position,
            goal: g,
            delta: g - y0,
        };
        let (sys, _) = fit_system(&cfg, &t, &y, None, None, None, demo).unwrap();
        (sys, y0, g)
    }

    #[test]
    fn a_planned_step_is_a_step_bit_for_bit() {
        for f in [Formulation::Original, Formulation::Bio, Formulation::Global] {
            for integ in [Integrator::Euler, Integrator::Rk4] {
                let (sys, y0, g) = fitted(f);
                let law = sys.law(&g, &(g - y0), &RotationSpec::Free).unwrap();
                let (dt, tau) = (0.01, 1.3);
                let plan = sys.step_plan(20, dt, tau, integ).unwrap();
                let mut a = sys.initial_state(&law, y0, InitialVelocity::Demo);
                let mut b = a.clone();
                let (mut wa, mut wb) = (Scratch::new(U3), Scratch::new(U3));
                let factors = sys.decay_factors(dt, tau);
                for k in 0..20 {
                    sys.step_decaying(&law, integ, &mut a, &mut wa, dt, tau, factors);
                    sys.step_planned(&law, integ, &mut b, &mut wb, &plan, k, dt / tau);
                    // every value bit for bit; `hint` only speeds up the kernel walk of an
                    // unplanned step (a plan walks no kernels, so it keeps the start's)
                    let values = |s: &State<U3>| (s.y, s.z, s.x.to_bits(), s.f, s.r);
                    assert_eq!(values(&a), values(&b), "{f:?} {integ:?} step {k}");
                }
            }
        }
    }

    #[test]
    fn the_start_state_is_at_rest_or_the_mapped_demo_velocity() {
        let (sys, y0, g) = fitted(Formulation::Global);
        // from the demo's own start to its own goal, s_g R_g = I: z₀ = τ_d ẏ_d(t₀)
        let law = sys.law(&g, &(g - y0), &RotationSpec::Free).unwrap();
        let s = sys.initial_state(&law, y0, InitialVelocity::Demo);
        let want = sys.initial_velocity * sys.tau_demo;
        assert!((s.z - want).norm() <= 1e-12 * want.norm());
        assert_eq!(s.x, 1.0);
        let rest = sys.initial_state(&law, y0, InitialVelocity::Zero);
        assert_eq!(rest.z, Vector::<U3>::zeros());
    }

    #[test]
    fn with_weights_refuses_what_a_fit_refuses() {
        let (sys, _, _) = fitted(Formulation::Bio);
        let n = sys.weights.len();
        assert!(sys.with_weights(&vec![0.0; n - 1], "w").is_err());
        let mut w = vec![0.0; n];
        w[4] = f64::NAN;
        assert!(sys.with_weights(&w, "w").is_err());
        w[4] = f64::MAX;
        w[7] = f64::MAX;
        assert!(sys.with_weights(&w, "w").is_err());
        let same = sys.with_weights(sys.weights.as_slice(), "w").unwrap();
        assert_eq!(same, sys);
    }
}
