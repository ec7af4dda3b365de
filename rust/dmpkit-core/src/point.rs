//! DMPs of a point in `D` dimensions (math.md §3, 6, 7, 10): a position (`D = 3`, [`PositionDmp`])
//! or any vector, e.g. joint angles (`Dmp<Dyn>`). Fitting, whole-trajectory rollouts, batches
//! and a stepping runner for control loops.

use std::sync::Arc;

use nalgebra::{Dim, Dyn, U3};
use rayon::prelude::*;

use crate::checks::{check_curve, check_point, check_positive, check_times};
use crate::closed_loop::Feedback;
use crate::config::DmpConfig;
use crate::error::{DmpError, Result};
use crate::execution::{
    batch_plan, check_execution_memory, check_finite_output, check_output_memory, execution_values,
    grid, phase_grid, write_point, Execution,
};
use crate::formulation::{LawWork, Quantity};
use crate::interrupt::Ticker;
use crate::linalg::{columns_from, vector_from, Alloc, Columns, DefaultAllocator, Matrix, Vector};
use crate::memory;
use crate::obstacles::Obstacles;
use crate::options::ExecOptions;
use crate::parallel;
use crate::rotation::RotationSpec;
use crate::system::{
    check_fit_memory, fit_system, overflow_at_goal, overflow_in_step, DemoGeometry, FittedSystem,
    State,
};

/// A position DMP: a point in 3-D space, with every rotation mode of math.md §5.
pub type PositionDmp = Dmp<U3>;
/// A runner of a [`PositionDmp`].
pub type PositionRunner = Runner<U3>;
/// A fitted [`PositionDmp`].
pub type PositionFit = PointFit<U3>;

/// What the points are: positions for a [`PositionDmp`], the DMP's values otherwise (joint
/// angles, a stroke...).
pub(crate) fn quantity<D: Dim>() -> Quantity {
    match D::try_to_usize() {
        Some(3) => Quantity::Position,
        _ => Quantity::Values,
    }
}

/// Values per sample and dimension of a rollout: `pos`, `vel`, `acc`; `t` and `phase` are
/// shared by a batch.
const VALUES_PER_DIM: usize = 3;

/// A fitted point system and its demonstration's start and goal.
#[derive(Clone, Debug, PartialEq)]
pub struct PointFit<D: Dim>
where
    DefaultAllocator: Alloc<D>,
{
    /// The trained system.
    pub sys: Arc<FittedSystem<D>>,
    /// y₀,d.
    pub start: Vector<D>,
    /// g_d.
    pub goal: Vector<D>,
}

impl<D: Dim> PointFit<D>
where
    DefaultAllocator: Alloc<D>,
{
    /// The law of math.md §3 (any dimension) from `start` to `w.goal`, fixed at the start of
    /// an execution (math.md §7), into `law` without allocating.
    pub(crate) fn law_into(
        &self,
        start: &Vector<D>,
        rotation: &RotationSpec,
        w: &mut GoalWork<D>,
        law: &mut crate::formulation::Law<D>,
    ) -> Result<()> {
        w.new.copy_from(&w.goal);
        w.new -= start;
        self.sys
            .law_into(&w.goal, &w.new, rotation, law, &mut w.work)
    }

    /// The dimension `D`.
    pub fn dims(&self) -> usize {
        self.start.len()
    }
}

/// A point trajectory, samples `k = 0..=K` at `t_k = k·dt`; `D`-vectors flattened row-major
/// (a batch adds a leading item axis: `(B, K + 1, D)`).
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Trajectory {
    /// `D`, the values per sample.
    pub dims: usize,
    /// `t_k`, length `K + 1`.
    pub t: Vec<f64>,
    /// `y_k`, length `D(K + 1)` (per item).
    pub pos: Vec<f64>,
    /// `z_k/τ`.
    pub vel: Vec<f64>,
    /// `r_k/τ²`.
    pub acc: Vec<f64>,
    /// `x_k`, length `K + 1`.
    pub phase: Vec<f64>,
}

/// A position trajectory (a [`Trajectory`] with `dims = 3`).
pub type PositionTrajectory = Trajectory;

/// A DMP of a point in `D` dimensions: configure, fit a demonstration, execute to new starts
/// and goals.
///
/// ```
/// use dmpkit_core::{DmpConfig, Dmp, ExecOptions, Dyn};
/// let t: Vec<f64> = (0..=200).map(|k| k as f64 * 0.005).collect();
/// // a 2-D demonstration, (T, 2) row-major
/// let y: Vec<f64> = t.iter().flat_map(|&s| [s, (3.0 * s).sin()]).collect();
/// let mut dmp = Dmp::<Dyn>::new(DmpConfig::builder().n_kernels(20).build()?);
/// dmp.fit(&t, &y, None, None, None)?;
/// let opts = ExecOptions { dt: 0.005, ..ExecOptions::default() };
/// let traj = dmp.rollout(&[0.0, 0.0], &[2.0, 1.0], &opts)?;
/// assert_eq!((traj.dims, traj.t.len()), (2, 201));
/// # Ok::<(), dmpkit_core::DmpError>(())
/// ```
#[derive(Clone, Debug)]
pub struct Dmp<D: Dim>
where
    DefaultAllocator: Alloc<D>,
{
    config: DmpConfig,
    fit: Option<Arc<PointFit<D>>>,
}

impl<D: Dim> Dmp<D>
where
    DefaultAllocator: Alloc<D>,
{
    /// An unfitted DMP.
    pub fn new(config: DmpConfig) -> Self {
        Dmp { config, fit: None }
    }

    /// Its parameters.
    pub fn config(&self) -> &DmpConfig {
        &self.config
    }

    /// The fitted system, if any.
    pub fn fitted(&self) -> Option<&PointFit<D>> {
        self.fit.as_deref()
    }

    /// A fitted DMP from saved parts (persistence).
    pub fn from_fit(config: DmpConfig, fit: PointFit<D>) -> Self {
        Dmp {
            config,
            fit: Some(Arc::new(fit)),
        }
    }

    pub(crate) fn require_fit(&self) -> Result<&Arc<PointFit<D>>> {
        self.fit.as_ref().ok_or(DmpError::NotFitted { what: "DMP" })
    }

    /// The model's dimension: the fitted one, or the fixed one of a 3-D model.
    pub fn dims(&self) -> Option<usize> {
        match &self.fit {
            Some(f) => Some(f.dims()),
            None => D::try_to_usize(),
        }
    }

    fn point(&self, v: &[f64], name: &'static str) -> Result<Vector<D>> {
        let fit = self.require_fit()?;
        check_point(v, fit.dims(), name)?;
        Ok(vector_from(fit.sys.dim(), v))
    }
}

impl<D: Dim> Dmp<D>
where
    DefaultAllocator: Alloc<D>,
    Vector<D>: Send + Sync,
    Matrix<D>: Send + Sync,
    Columns<D>: Send + Sync,
{
    /// Fits the demonstration `t_k, y_k` (math.md §6): `y` holds `T` samples of `D` values,
    /// row-major, so `D = y.len() / t.len()` (3 for a [`PositionDmp`]); optional `ẏ`, `ÿ` (same
    /// shape) replace the numerical derivatives. Returns warnings (e.g. `original` amplifying a
    /// small coordinate). On error the model is unchanged.
    ///
    /// # Errors
    /// Bad time stamps or samples ([`DmpError::InvalidInput`]), a demonstration the formulation
    /// cannot encode ([`DmpError::NotEncodable`]), a fit beyond the memory limit
    /// ([`DmpError::TooLarge`]), an interruption.
    pub fn fit(
        &mut self,
        t: &[f64],
        y: &[f64],
        y_dot: Option<&[f64]>,
        y_ddot: Option<&[f64]>,
        tau_demo: Option<f64>,
    ) -> Result<Vec<String>> {
        let n = t.len();
        let dims = if n > 0 && y.len() % n == 0 {
            y.len() / n
        } else {
            0
        };
        if dims == 0 {
            return Err(DmpError::InvalidInput {
                name: "y",
                reason: format!(
                    "expected (T, D) samples with T = {n} (one per time stamp) and D >= 1, got {} \
                     values",
                    y.len()
                ),
            });
        }
        if let Some(fixed) = D::try_to_usize() {
            if fixed != dims {
                return Err(DmpError::InvalidInput {
                    name: "y",
                    reason: format!("expected shape (T, {fixed}), got (T, {dims}) with T = {n}"),
                });
            }
        }
        check_fit_memory(&self.config, n, dims, 1)?;
        check_times(t)?;
        check_curve(y, n, dims, "y")?;
        if let Some(v) = y_dot {
            check_curve(v, n, dims, "y_dot")?;
        }
        if let Some(v) = y_ddot {
            check_curve(v, n, dims, "y_ddot")?;
        }
        let d = D::from_usize(dims);
        let y = columns_from(d, y);
        let (start, goal) = (y.column(0).into_owned(), y.column(n - 1).into_owned());
        let demo = DemoGeometry {
            quantity: quantity::<D>(),
            delta: &goal - &start,
            goal: goal.clone(),
        };
        let (sys, warnings) = fit_system(
            &self.config,
            t,
            &y,
            y_dot.map(|v| columns_from(d, v)),
            y_ddot.map(|v| columns_from(d, v)),
            tau_demo,
            demo,
        )?;
        self.fit = Some(Arc::new(PointFit {
            sys: Arc::new(sys),
            start,
            goal,
        }));
        Ok(warnings)
    }

    /// The whole trajectory from `start` to `goal` (math.md §7), `K + 1` samples at the step
    /// `opts.dt` over `opts.duration` (default: the demonstration's, time-scaled).
    ///
    /// # Errors
    /// Not fitted, points of the wrong length or not finite, a step size that diverges, a
    /// rotation that cannot give `R_g`, a degenerate execution for `global`, a result beyond the
    /// memory limit, an overflowing motion, an interruption.
    pub fn rollout(&self, start: &[f64], goal: &[f64], opts: &ExecOptions) -> Result<Trajectory> {
        let fit = self.require_fit()?;
        let (s, g) = (self.point(start, "start")?, self.point(goal, "goal")?);
        opts.check_loop(Some(fit.dims()))?;
        let (tau, steps) = grid(&fit.sys, opts)?;
        let dt = opts.dt;
        let (n, d, f) = (steps + 1, fit.dims(), fit.sys.formulation);
        check_execution_memory(1, d, f, false)?;
        check_output_memory(1, n, VALUES_PER_DIM * d, 2, execution_values(d, f, false))?;
        let law = fit.sys.law(&g, &(&g - &s), &opts.rotation)?;
        let mut out = Trajectory {
            dims: d,
            t: memory::time_grid(n, dt)?,
            pos: memory::zeros(d * n)?,
            vel: memory::zeros(d * n)?,
            acc: memory::zeros(d * n)?,
            phase: memory::zeros(n)?,
        };
        let mut exec = Execution::start(Arc::clone(&fit.sys), law, s, opts, tau, false)?;
        let Trajectory {
            pos,
            vel,
            acc,
            phase,
            ..
        } = &mut out;
        let mut ticker = Ticker::new();
        let sink = |k: usize, st: &State<D>| {
            write_point(st, tau, k, pos, vel, acc);
            phase[k] = st.x;
        };
        match &opts.obstacles {
            Some(o) => exec.run_coupled(steps, dt, o, |k| ticker.tick(k), sink)?,
            None => exec.run(steps, dt, |k| ticker.tick(k), sink)?,
        }
        check_finite_output(&[(pos, d), (vel, d), (acc, d)], dt)?;
        Ok(out)
    }

    /// Many rollouts at once, in parallel on all cores: `starts` and `goals` hold `B` points
    /// each, row-major. Returns `t`, `phase` (shared) and `pos`, `vel`, `acc` flattened as
    /// `(B, K + 1, D)`.
    ///
    /// # Errors
    /// As [`Dmp::rollout`], naming the item of a refused start or goal.
    pub fn rollout_batch(
        &self,
        starts: &[f64],
        goals: &[f64],
        opts: &ExecOptions,
    ) -> Result<Trajectory> {
        self.batch(starts, goals, None, opts)
    }

    /// [`Dmp::rollout_batch`] with one set of weights per item (policy search): `weights` holds
    /// `B·N·D` values, `(B, N, D)` row-major. Item `i` is the rollout of
    /// `self.with_weights(weights[i])` from `starts[i]` to `goals[i]`, bit for bit.
    ///
    /// # Errors
    /// As [`Dmp::rollout_batch`], and those of [`Dmp::with_weights`] naming the item.
    pub fn rollout_batch_weights(
        &self,
        starts: &[f64],
        goals: &[f64],
        weights: &[f64],
        opts: &ExecOptions,
    ) -> Result<Trajectory> {
        self.batch(starts, goals, Some(weights), opts)
    }

    /// A copy with other weights (`N·D` values, `(N, D)` row-major, as
    /// [`PointFit::sys`]`.weights` holds them): the same demonstration, basis and gains.
    ///
    /// # Errors
    /// `NotFitted`; `InvalidInput` for the wrong number of values, a non-finite one or a
    /// coordinate whose weights sum beyond the floating-point range.
    pub fn with_weights(&self, weights: &[f64]) -> Result<Self> {
        let fit = self.require_fit()?;
        Ok(Dmp {
            config: self.config,
            fit: Some(Arc::new(PointFit {
                sys: Arc::new(fit.sys.with_weights(weights, "weights")?),
                start: fit.start.clone(),
                goal: fit.goal.clone(),
            })),
        })
    }

    fn batch(
        &self,
        starts: &[f64],
        goals: &[f64],
        weights: Option<&[f64]>,
        opts: &ExecOptions,
    ) -> Result<Trajectory> {
        let fit = self.require_fit()?;
        let d = fit.dims();
        opts.check_loop(Some(d))?;
        if opts.obstacles.is_some() {
            return Err(DmpError::InvalidInput {
                name: "obstacles",
                reason: "a batch does not avoid obstacles; roll out each item with \
                         rollout(..., obstacles=...)"
                    .into(),
            });
        }
        if starts.len() % d != 0 || starts.len() != goals.len() {
            return Err(DmpError::InvalidInput {
                name: "goals",
                reason: format!(
                    "{} start values and {} goal values; give one start and one goal of {d} \
                     values per item",
                    starts.len(),
                    goals.len()
                ),
            });
        }
        let b = starts.len() / d;
        let per_item = fit.sys.weights.len();
        if let Some(w) = weights {
            if w.len() != b * per_item {
                return Err(DmpError::InvalidInput {
                    name: "weights",
                    reason: format!(
                        "{} values for {b} items; give one ({}, {d}) set of weights per item, \
                         shape ({b}, {}, {d})",
                        w.len(),
                        per_item / d.max(1),
                        per_item / d.max(1)
                    ),
                });
            }
        }
        let (tau, steps) = grid(&fit.sys, opts)?;
        let (n, dt, f) = (steps + 1, opts.dt, fit.sys.formulation);
        check_execution_memory(b, d, f, false)?;
        check_output_memory(b, n, VALUES_PER_DIM * d, 2, execution_values(d, f, false))?;
        if weights.is_some() {
            // each item's system: its weights, and a copy of the basis and initial velocity
            let per_system = (per_item + 2 * fit.sys.basis.len() + d) as u128;
            memory::check(
                memory::f64_bytes(per_system * b as u128),
                || format!("the systems of a batch of {b} weight sets"),
                "run the batch in chunks",
            )?;
        }
        // Starts first, serially: a bad item is reported by index before any work starts.
        let mut items: Vec<Execution<D>> = memory::with_capacity(b)?;
        for i in 0..b {
            let sys = match weights {
                Some(w) => {
                    let wi = &w[i * per_item..(i + 1) * per_item];
                    let sys = fit.sys.with_weights(wi, "weights").map_err(|e| match e {
                        DmpError::InvalidInput { reason, .. } => DmpError::InvalidInput {
                            name: "weights",
                            reason: format!("item {i}: {reason}"),
                        },
                        e => e,
                    })?;
                    Arc::new(sys)
                }
                None => Arc::clone(&fit.sys),
            };
            let item = (|| {
                let s = self.point(&starts[i * d..(i + 1) * d], "starts")?;
                let g = self.point(&goals[i * d..(i + 1) * d], "goals")?;
                let law = fit.sys.law(&g, &(&g - &s), &opts.rotation)?;
                Execution::start(sys, law, s, opts, tau, false)
            })()
            .map_err(|e| DmpError::InvalidInput {
                name: "starts/goals",
                reason: format!("item {i}: {e}"),
            })?;
            items.push(item);
        }
        let mut out = Trajectory {
            dims: d,
            t: memory::time_grid(n, dt)?,
            pos: memory::zeros(d * n * b)?,
            vel: memory::zeros(d * n * b)?,
            acc: memory::zeros(d * n * b)?,
            // the phase does not depend on the item: the same recurrence as a step
            phase: phase_grid(fit.sys.alpha_x, dt, tau, n)?,
        };
        let chunk = d * n;
        // the items share their phases: the kernel activations are computed once for all
        let plan = batch_plan(&fit.sys, b, steps, dt, tau, opts.integrator)?;
        let Trajectory { pos, vel, acc, .. } = &mut out;
        if b > 0 {
            parallel::run(parallel::work(b.saturating_mul(n), d), |stop| {
                pos.par_chunks_mut(chunk)
                    .zip(vel.par_chunks_mut(chunk))
                    .zip(acc.par_chunks_mut(chunk))
                    .zip(items.par_iter_mut())
                    .enumerate()
                    .try_for_each(|(i, (((pos, vel), acc), exec))| {
                        // one atomic load per step: a step of a wide DMP can take long
                        let tick = |_| parallel::check(stop);
                        let sink = |k, s: &_| write_point(s, tau, k, pos, vel, acc);
                        match &plan {
                            Some(p) => exec.run_planned(steps, dt, p, tick, sink)?,
                            None => exec.run(steps, dt, tick, sink)?,
                        }
                        check_finite_output(&[(pos, d), (vel, d), (acc, d)], dt)
                            .map_err(|e| DmpError::NotFinite(format!("item {i}: {e}")))
                    })
            })??;
        }
        Ok(out)
    }

    /// A runner at the start state, for stepping inside a control loop (math.md §7).
    ///
    /// # Errors
    /// As [`Dmp::rollout`] (no step size yet: it is checked by each step).
    pub fn start(&self, start: &[f64], goal: &[f64], opts: &ExecOptions) -> Result<Runner<D>> {
        let fit = self.require_fit()?;
        let (s, g) = (self.point(start, "start")?, self.point(goal, "goal")?);
        let tau = opts.tau_or(fit.sys.tau_demo)?;
        opts.check_loop(Some(fit.dims()))?;
        check_execution_memory(1, fit.dims(), fit.sys.formulation, true)?;
        let law = fit.sys.law(&g, &(&g - &s), &opts.rotation)?;
        let exec = Execution::start(Arc::clone(&fit.sys), law, s.clone(), opts, tau, true)?;
        Ok(Runner {
            fit: Arc::clone(fit),
            exec,
            start: s,
            goal_now: g.clone(),
            filtered: g.clone(),
            goal: g,
            rotation: opts.rotation.clone(),
            goal_filter: opts.goal_filter,
            goal_work: GoalWork::new(fit.sys.dim()),
            obstacles: opts.obstacles.clone(),
        })
    }
}

/// A point DMP being executed step by step. `step` does not allocate.
#[derive(Clone, Debug)]
pub struct Runner<D: Dim>
where
    DefaultAllocator: Alloc<D>,
{
    pub(crate) fit: Arc<PointFit<D>>,
    pub(crate) exec: Execution<D>,
    pub(crate) start: Vector<D>,
    /// The goal the system uses (the filtered goal when a goal filter is on).
    pub(crate) goal_now: Vector<D>,
    /// A goal filter's state, the filtered goal (math.md §11): `goal_now` but while it passes
    /// through the start under `global`, where no law exists and the last one stays in use.
    pub(crate) filtered: Vector<D>,
    /// The commanded goal (`set_goal`); equal to `goal_now` without a filter.
    pub(crate) goal: Vector<D>,
    pub(crate) rotation: RotationSpec,
    pub(crate) goal_filter: Option<f64>,
    /// The work space of a goal change (allocated at the start, so steps and goal changes do
    /// not allocate).
    pub(crate) goal_work: GoalWork<D>,
    pub(crate) obstacles: Option<Arc<Obstacles>>,
}

/// What a goal filter's step does to the law (see [`Runner::next_goal`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum NextGoal {
    /// No filter, or the filtered goal is the commanded one.
    None,
    /// A new goal and its law (in the execution's spare).
    Law,
    /// A new filtered goal without a law (passing through the start under `global`): the law
    /// in use stays.
    KeepLaw,
}

/// The next goal of a goal change or a goal filter (its law goes into the execution's spare)
/// and the vectors that compute its law.
#[derive(Clone, Debug)]
pub(crate) struct GoalWork<D: Dim>
where
    DefaultAllocator: Alloc<D>,
{
    pub(crate) goal: Vector<D>,
    new: Vector<D>,
    work: LawWork<D>,
}

impl<D: Dim> GoalWork<D>
where
    DefaultAllocator: Alloc<D>,
{
    fn new(d: D) -> Self {
        let z = crate::linalg::zeros(d);
        GoalWork {
            goal: z.clone(),
            new: z,
            work: LawWork::new(d),
        }
    }
}

impl<D: Dim> Runner<D>
where
    DefaultAllocator: Alloc<D>,
{
    /// Advances by `dt > 0` seconds. On error (a bad `dt`, or a step that would overflow)
    /// the state is unchanged.
    #[inline]
    pub fn step(&mut self, dt: f64) -> Result<()> {
        if self.obstacles.is_none() && self.goal_filter.is_none() && !self.exec.scratch.coupled {
            return self.exec.step(dt);
        }
        self.step_with(dt, None, None, None, None)
    }

    /// One step in a closed loop (math.md §11): from the measured position `y` and velocity
    /// `yd` instead of the runner's own (each optional), with the robot's `actual` position
    /// driving phase stopping, and the caller's `coupling` added to `τż` over the step (plus
    /// the obstacles' term of `start`). With a goal filter the goal then moves toward the
    /// commanded one. On error (bad input, a bad `dt`, an overflowing step) nothing changes.
    ///
    /// # Errors
    /// `InvalidInput` naming `y`, `yd`, `actual` or `coupling` (wrong length, not finite); the
    /// errors of [`Runner::step`].
    pub fn step_with(
        &mut self,
        dt: f64,
        y: Option<&[f64]>,
        yd: Option<&[f64]>,
        actual: Option<&[f64]>,
        coupling: Option<&[f64]>,
    ) -> Result<()> {
        let d = self.dims();
        if let Some(a) = actual {
            check_point(a, d, "actual")?;
        }
        let next = self.next_goal(dt)?;
        let stop_error2 = self.stop_error2(y, actual);
        let fb = Feedback {
            y,
            yd,
            stop_error2,
            coupling,
        };
        self.exec.begin();
        if let Err(e) = self.exec.step_fed(dt, &fb, self.obstacles.as_deref()) {
            self.exec.rollback();
            return Err(e);
        }
        self.exec.finish(overflow_in_step)?;
        if next == NextGoal::Law {
            self.exec.install_spare();
            self.exec.finish(overflow_at_goal)?;
        }
        self.commit_next(next);
        Ok(())
    }

    /// With a goal filter, the goal of the next step (into the goal work space) and its law
    /// (into the execution's spare), computed before anything changes (the law may be refused):
    /// `g_c + (g − g_c)e^{−α_g dt/τ}` (math.md §11) from the filter's state. Under `global` a
    /// filtered goal that passes through the start has no law ([`NextGoal::KeepLaw`]): the law
    /// of the last goal stays in use until the filter has moved past it, so the runner does not
    /// get stuck refusing every step.
    pub(crate) fn next_goal(&mut self, dt: f64) -> Result<NextGoal> {
        let Some(alpha_g) = self.goal_filter else {
            return Ok(NextGoal::None);
        };
        if self.filtered == self.goal {
            return Ok(NextGoal::None);
        }
        check_positive("dt", dt)?;
        let decay = (-alpha_g * dt / self.exec.tau).exp();
        let w = &mut self.goal_work;
        w.goal.copy_from(&self.goal);
        w.goal.axpy(decay, &self.filtered, 1.0);
        w.goal.axpy(-decay, &self.goal, 1.0);
        w.new.copy_from(&w.goal);
        w.new -= &self.start;
        if self.fit.sys.no_law_for(&w.new) {
            return Ok(NextGoal::KeepLaw);
        }
        match self.law_into_spare() {
            Ok(()) => Ok(NextGoal::Law),
            Err(DmpError::DegenerateExecution { .. }) => Ok(NextGoal::KeepLaw),
            Err(e) => Err(e),
        }
    }

    /// The filter's next goal of [`Runner::next_goal`] kept, once the step (and the law, for
    /// [`NextGoal::Law`]) succeeded.
    pub(crate) fn commit_next(&mut self, next: NextGoal) {
        if next != NextGoal::None {
            self.filtered.copy_from(&self.goal_work.goal);
        }
        if next == NextGoal::Law {
            self.goal_now.copy_from(&self.goal_work.goal);
        }
    }

    /// The law from the start to the goal work space's goal, into the execution's spare.
    fn law_into_spare(&mut self) -> Result<()> {
        let spare = self
            .exec
            .spare
            .as_deref_mut()
            .expect("a runner's execution has a spare law");
        self.fit
            .law_into(&self.start, &self.rotation, &mut self.goal_work, spare)
    }

    /// `‖ỹ − y‖²` of phase stopping (0 when off), `y` the measured or the runner's own.
    pub(crate) fn stop_error2(&self, y: Option<&[f64]>, actual: Option<&[f64]>) -> f64 {
        match actual {
            Some(a) if self.exec.phase_stop > 0.0 => {
                let own = y.unwrap_or(self.exec.state.y.as_slice());
                a.iter().zip(own).map(|(a, b)| (a - b) * (a - b)).sum()
            }
            _ => 0.0,
        }
    }

    /// Changes the goal (math.md §7): the law is recomputed from the original start and the new
    /// goal; position and velocity stay continuous. With a goal filter (math.md §11) only the
    /// commanded goal changes, and the goal in use follows it step by step. On error nothing
    /// changes. Does not allocate.
    pub fn set_goal(&mut self, goal: &[f64]) -> Result<()> {
        self.prepare_goal(goal)?;
        if self.goal_filter.is_none() {
            self.exec.begin();
            self.exec.install_spare();
            self.exec.finish(overflow_at_goal)?;
        }
        self.commit_goal();
        Ok(())
    }

    /// The first half of [`Runner::set_goal`]: `goal` checked, and its law computed into the
    /// execution's spare (refused here if it would be), nothing in use changed.
    pub(crate) fn prepare_goal(&mut self, goal: &[f64]) -> Result<()> {
        check_point(goal, self.fit.dims(), "goal")?;
        self.goal_work.goal.copy_from_slice(goal);
        self.law_into_spare()
    }

    /// The second half of [`Runner::set_goal`], once its law is installed (without a goal
    /// filter): the prepared goal becomes the commanded one (and the one in use).
    pub(crate) fn commit_goal(&mut self) {
        if self.goal_filter.is_none() {
            self.goal_now.copy_from(&self.goal_work.goal);
            self.filtered.copy_from(&self.goal_work.goal);
        }
        self.goal.copy_from(&self.goal_work.goal);
    }

    /// The dimension `D`.
    pub fn dims(&self) -> usize {
        self.goal_now.len()
    }
    /// Current position.
    pub fn pos(&self) -> &Vector<D> {
        &self.exec.state.y
    }
    /// Current velocity `z/τ`.
    pub fn vel(&self) -> Vector<D> {
        &self.exec.state.z / self.exec.tau
    }
    /// Current acceleration `τż/τ²`.
    pub fn acc(&self) -> Vector<D> {
        // the same expression as the rollout's samples, so both agree bit for bit
        &self.exec.state.r * (1.0 / (self.exec.tau * self.exec.tau))
    }
    /// Current phase.
    pub fn phase(&self) -> f64 {
        self.exec.state.x
    }
    /// Time since the start.
    pub fn time(&self) -> f64 {
        self.exec.time
    }
    /// The commanded goal (the last `set_goal`, or the start's).
    pub fn goal(&self) -> &Vector<D> {
        &self.goal
    }
    /// The goal the system uses now: the filtered goal with a goal filter (while the filtered
    /// goal passes through the start under `global`, the last goal that has a law), else
    /// [`Runner::goal`].
    pub fn current_goal(&self) -> &Vector<D> {
        &self.goal_now
    }
    /// Temporal scaling τ.
    pub fn tau(&self) -> f64 {
        self.exec.tau
    }

    /// Writes `pos, vel, acc, phase` into `out[0..3D+1]` (`out` has exactly `3D + 1` values).
    #[inline]
    pub fn write_state(&self, out: &mut [f64]) {
        let d = self.dims();
        out[..d].copy_from_slice(self.exec.state.y.as_slice());
        self.exec.vel_into(&mut out[d..2 * d]);
        self.exec.acc_into(&mut out[2 * d..3 * d]);
        out[3 * d] = self.exec.state.x;
    }
}

/// A DMP of any dimension, fixed when it is fitted.
pub type DynDmp = Dmp<Dyn>;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::basis::phase_decay;
    use crate::formulation::Scaling;
    use crate::named::{Formulation, InitialVelocity, Integrator};
    use crate::rotation::scaling_rotation;
    use nalgebra::{Matrix3, Vector3};

    /// Demonstration step (s) and length: 1.2 s at 250 Hz.
    const DT: f64 = 0.004;
    const SAMPLES: usize = 301;
    /// Training error of 25 LWR kernels on this 1.2 s, 0.6 m demo (observed 7.9e-3 m).
    const REPRODUCTION_TOL: f64 = 1.2e-2;
    /// math.md §8 holds to round-off: ~300 steps on O(1) states (observed below 1e-15).
    const IDENTITY_TOL: f64 = 1e-12;
    /// `K` equal decay factors against one `exp` (math.md §11 goal filter): a few ulps per step.
    const FILTER_TOL: f64 = 1e-12;
    /// After 10 time constants of the attractor the motion rests at its goal.
    const SETTLED_TOL: f64 = 1e-6;
    const ALPHA_Z: f64 = 40.0;
    const BETA_Z: f64 = 10.0;
    const ALPHA_X: f64 = 4.0;
    const FORMULATIONS: [Formulation; 3] =
        [Formulation::Original, Formulation::Bio, Formulation::Global];

    /// A curved 3-D minimum-jerk motion at rest at both ends, start and goal differing in every
    /// coordinate: `(t, y)` with `y` row-major `(T, 3)`.
    fn demo() -> (Vec<f64>, Vec<f64>) {
        let t: Vec<f64> = (0..SAMPLES).map(|k| k as f64 * DT).collect();
        let tf = t[SAMPLES - 1];
        let y = t
            .iter()
            .flat_map(|&s| {
                let u = s / tf;
                let m = u * u * u * (10.0 - 15.0 * u + 6.0 * u * u);
                let bump = (std::f64::consts::PI * m).sin();
                [
                    -0.2 + 0.4 * m,
                    0.1 + 0.3 * m + 0.1 * bump,
                    0.3 - 0.2 * m + 0.05 * bump,
                ]
            })
            .collect();
        (t, y)
    }

    fn fitted(f: Formulation) -> PositionDmp {
        let cfg = DmpConfig::builder()
            .n_kernels(25)
            .gains(ALPHA_Z, BETA_Z)
            .alpha_x(ALPHA_X)
            .formulation(f)
            .build()
            .unwrap();
        let (t, y) = demo();
        let mut dmp = PositionDmp::new(cfg);
        dmp.fit(&t, &y, None, None, None).unwrap();
        dmp
    }

    fn opts(integrator: Integrator) -> ExecOptions {
        ExecOptions {
            dt: DT,
            integrator,
            ..ExecOptions::default()
        }
    }

    fn rows(v: &[f64]) -> Vec<Vector3<f64>> {
        v.chunks(3).map(Vector3::from_column_slice).collect()
    }

    /// `u` of math.md §8 (bio): `τ²ü + α_zτu̇ + α_zβ_z u = α_zβ_z x`, `u(0) = 1`, `u̇(0) = 0`,
    /// integrated with the scheme of the rollout.
    fn bio_u(integrator: Integrator, tau: f64, steps: usize) -> Vec<f64> {
        let (az, bz, ax) = (ALPHA_Z, BETA_Z, ALPHA_X);
        let rhs = |u: f64, v: f64, x: f64| az * (bz * (0.0 - u) - v) + az * bz * x;
        let (mut u, mut v, mut x) = (1.0f64, 0.0f64, 1.0f64);
        let h = DT / tau;
        let mut out = Vec::with_capacity(steps + 1);
        for _ in 0..=steps {
            out.push(u);
            let x1 = x * phase_decay(ax, DT, tau);
            let xh = x * phase_decay(ax, 0.5 * DT, tau);
            match integrator {
                Integrator::Euler => {
                    let r = rhs(u, v, x);
                    u += v * h;
                    v += r * h;
                }
                Integrator::Rk4 => {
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

    /// Everything a caller can read of a runner, as bits.
    fn snapshot(r: &PositionRunner) -> Vec<u64> {
        let mut st = [0.0; 10];
        r.write_state(&mut st);
        st.iter()
            .chain(&[r.time()])
            .chain(r.goal().iter())
            .chain(r.current_goal().iter())
            .map(|v| v.to_bits())
            .collect()
    }

    #[test]
    fn a_reproduction_from_the_demos_own_start_and_goal_tracks_the_demo() {
        let (_, y) = demo();
        let demo_rows = rows(&y);
        for f in FORMULATIONS {
            let dmp = fitted(f);
            let fit = dmp.fitted().unwrap();
            let tr = dmp
                .rollout(
                    fit.start.as_slice(),
                    fit.goal.as_slice(),
                    &opts(Integrator::Rk4),
                )
                .unwrap();
            // the demo's own time grid: T_d/dt samples past the first (math.md §7)
            assert_eq!(tr.t.len(), SAMPLES, "{f:?}");
            let p = rows(&tr.pos);
            assert_eq!(p[0], demo_rows[0], "{f:?}: the rollout starts at the start");
            let dev = p
                .iter()
                .zip(&demo_rows)
                .map(|(a, b)| (a - b).norm())
                .fold(0.0, f64::max);
            assert!(dev < REPRODUCTION_TOL, "{f:?}: {dev:e}");
        }
    }

    #[test]
    fn generalised_rollouts_are_transforms_of_the_reproduction() {
        // math.md §8, with the planar R_g (estimated demo plane) for `global`
        let (start, goal) = (Vector3::new(0.5, -0.3, 0.2), Vector3::new(-0.1, 0.4, 0.9));
        let tau = 1.7;
        for f in FORMULATIONS {
            let dmp = fitted(f);
            let fit = dmp.fitted().unwrap();
            let (y0d, gd) = (fit.start, fit.goal);
            for integrator in [Integrator::Euler, Integrator::Rk4] {
                for iv in [InitialVelocity::Zero, InitialVelocity::Demo] {
                    let o = ExecOptions {
                        tau: Some(tau),
                        initial_velocity: iv,
                        rotation: RotationSpec::Planar {
                            exec_normal: Vector3::new(0.2, 0.1, 1.0),
                            demo_normal: None,
                        },
                        ..opts(integrator)
                    };
                    // the reproduction: R_g = I (math.md §8), whatever the mode of `o`
                    let own = ExecOptions {
                        rotation: RotationSpec::Free,
                        ..o.clone()
                    };
                    let r = rows(
                        &dmp.rollout(y0d.as_slice(), gd.as_slice(), &own)
                            .unwrap()
                            .pos,
                    );
                    let p = rows(
                        &dmp.rollout(start.as_slice(), goal.as_slice(), &o)
                            .unwrap()
                            .pos,
                    );
                    let predicted: Vec<Vector3<f64>> = match f {
                        Formulation::Global => {
                            let Scaling::Dense(m) =
                                fit.sys.law(&goal, &(goal - start), &o.rotation).unwrap().m
                            else {
                                panic!("global scales by a dense s_g R_g")
                            };
                            // the law's s_g R_g is the public R_g of math.md §5 times s_g
                            let (nd, n) = (gd - y0d, goal - start);
                            let rg = scaling_rotation(
                                &nd,
                                &n,
                                &o.rotation,
                                fit.sys.plane_normal.as_ref(),
                            )
                            .unwrap();
                            assert!((m - rg * (n.norm() / nd.norm())).amax() < IDENTITY_TOL);
                            r.iter().map(|rk| start + m * (rk - y0d)).collect()
                        }
                        Formulation::Original => {
                            let s =
                                Matrix3::from_diagonal(&(goal - start).component_div(&(gd - y0d)));
                            r.iter().map(|rk| start + s * (rk - y0d)).collect()
                        }
                        Formulation::Bio => {
                            let u = bio_u(integrator, tau, r.len() - 1);
                            let d = (goal - start) - (gd - y0d);
                            r.iter()
                                .zip(&u)
                                .map(|(rk, uk)| rk + (goal - gd) - d * *uk)
                                .collect()
                        }
                    };
                    let dev = p
                        .iter()
                        .zip(&predicted)
                        .map(|(a, b)| (a - b).norm())
                        .fold(0.0, f64::max);
                    assert!(dev < IDENTITY_TOL, "{f:?} {integrator:?} {iv:?}: {dev:e}");
                }
            }
        }
    }

    #[test]
    fn a_goal_change_keeps_position_and_velocity_continuous() {
        let (start, goal, new_goal) = ([0.0, 0.0, 0.0], [0.4, 0.3, -0.2], [-0.3, 0.5, 0.4]);
        for f in FORMULATIONS {
            let dmp = fitted(f);
            let fit = dmp.fitted().unwrap();
            for integrator in [Integrator::Euler, Integrator::Rk4] {
                let mut run = dmp.start(&start, &goal, &opts(integrator)).unwrap();
                for _ in 0..100 {
                    run.step(DT).unwrap();
                }
                let (mut before, mut after) = ([0.0; 10], [0.0; 10]);
                run.write_state(&mut before);
                let t = run.time();
                run.set_goal(&new_goal).unwrap();
                run.write_state(&mut after);
                // math.md §7: y and z are kept; the acceleration follows the new law
                assert_eq!(before[..6], after[..6], "{f:?} {integrator:?}");
                assert_ne!(before[6..9], after[6..9], "{f:?} {integrator:?}");
                assert_eq!((run.time(), run.phase()), (t, before[9]));
                assert_eq!(run.goal().as_slice(), &new_goal);
                // the law of a fresh start from the original start to the new goal
                let (s, g) = (Vector3::from(start), Vector3::from(new_goal));
                assert_eq!(
                    run.exec.law,
                    fit.sys.law(&g, &(g - s), &RotationSpec::Free).unwrap()
                );
                // and the motion settles at the new goal
                for _ in 0..3000 {
                    run.step(DT).unwrap();
                }
                let miss = (run.pos() - g).norm();
                assert!(miss < SETTLED_TOL, "{f:?} {integrator:?}: {miss:e}");
            }
        }
    }

    #[test]
    fn a_refused_step_changes_nothing() {
        for f in FORMULATIONS {
            let dmp = fitted(f);
            let o = ExecOptions {
                goal_filter: Some(8.0),
                ..opts(Integrator::Rk4)
            };
            let mut run = dmp.start(&[0.0; 3], &[0.4, 0.3, -0.2], &o).unwrap();
            for k in 0..40 {
                let c = [0.5, -1.0, 2.0];
                run.step_with(DT, None, None, None, (k % 3 == 0).then_some(&c[..]))
                    .unwrap();
            }
            // a goal the filter is moving toward: each refused step must also keep its law
            run.set_goal(&[0.1, 0.6, 0.2]).unwrap();
            run.step(DT).unwrap();
            let untouched = run.clone();
            let before = snapshot(&run);
            let huge = [1e306; 3];
            let refused: [(&str, Result<()>); 9] = [
                ("dt = NaN", run.step(f64::NAN)),
                ("dt = 0", run.step(0.0)),
                ("an unstable dt", run.step(1e3)),
                (
                    "NaN coupling",
                    run.step_with(DT, None, None, None, Some(&[f64::NAN, 0.0, 0.0])),
                ),
                (
                    "short y",
                    run.step_with(DT, Some(&[0.0, 0.0]), None, None, None),
                ),
                (
                    "infinite yd",
                    run.step_with(DT, None, Some(&[0.0, f64::INFINITY, 0.0]), None, None),
                ),
                (
                    "NaN actual",
                    run.step_with(DT, None, None, Some(&[f64::NAN; 3]), None),
                ),
                // finite, but α_zβ_z(g − y) leaves the floating-point range
                (
                    "an overflowing y",
                    run.step_with(DT, Some(&huge), None, None, None),
                ),
                (
                    "an overflowing coupling",
                    run.step_with(DT, None, None, None, Some(&[f64::MAX; 3])),
                ),
            ];
            for (what, r) in refused {
                assert!(r.is_err(), "{f:?}: {what} was accepted");
            }
            assert_eq!(snapshot(&run), before, "{f:?}");
            assert_eq!(run.exec.law, untouched.exec.law, "{f:?}");
            // and it goes on exactly as a runner that was never refused anything
            let mut twin = untouched;
            for _ in 0..50 {
                run.step(DT).unwrap();
                twin.step(DT).unwrap();
                assert_eq!(snapshot(&run), snapshot(&twin), "{f:?}");
            }
        }
    }

    #[test]
    fn a_refused_goal_change_changes_nothing() {
        for f in FORMULATIONS {
            let dmp = fitted(f);
            let mut run = dmp
                .start(&[0.0; 3], &[0.4, 0.3, -0.2], &opts(Integrator::Euler))
                .unwrap();
            for _ in 0..30 {
                run.step(DT).unwrap();
            }
            let untouched = run.clone();
            let before = snapshot(&run);
            assert!(run.set_goal(&[0.0, f64::NAN, 0.0]).is_err());
            assert!(run.set_goal(&[0.0, 0.0]).is_err());
            // a law whose right-hand side overflows at once: taken back (math.md §7 "Never NaN")
            let e = run.set_goal(&[1e308, -1e308, 1e308]).unwrap_err();
            assert!(matches!(e, DmpError::NotFinite(_)), "{f:?}: {e}");
            assert_eq!(snapshot(&run), before, "{f:?}");
            assert_eq!(run.exec.law, untouched.exec.law, "{f:?}");
            let mut twin = untouched;
            for _ in 0..20 {
                run.step(DT).unwrap();
                twin.step(DT).unwrap();
            }
            assert_eq!(snapshot(&run), snapshot(&twin), "{f:?}");
        }
    }

    #[test]
    fn a_goal_filter_moves_the_goal_exponentially() {
        // math.md §11: τġ = α_g(g_c − g), exact over each step
        let (alpha_g, tau) = (6.0, 1.5);
        let (start, g0, gc) = (
            Vector3::new(0.0, 0.0, 0.0),
            Vector3::new(0.4, 0.3, -0.2),
            Vector3::new(-0.2, 0.5, 0.3),
        );
        for f in FORMULATIONS {
            let dmp = fitted(f);
            let fit = dmp.fitted().unwrap();
            let o = ExecOptions {
                tau: Some(tau),
                goal_filter: Some(alpha_g),
                ..opts(Integrator::Rk4)
            };
            let mut run = dmp.start(start.as_slice(), g0.as_slice(), &o).unwrap();
            for _ in 0..20 {
                run.step(DT).unwrap();
            }
            let (mut before, mut after) = ([0.0; 10], [0.0; 10]);
            run.write_state(&mut before);
            run.set_goal(gc.as_slice()).unwrap();
            run.write_state(&mut after);
            // only the commanded goal changed: position, velocity and acceleration are kept
            assert_eq!(before, after, "{f:?}");
            assert_eq!((*run.goal(), *run.current_goal()), (gc, g0));
            for k in 1..=400 {
                run.step(DT).unwrap();
                let want = gc + (g0 - gc) * (-alpha_g * k as f64 * DT / tau).exp();
                let miss = (run.current_goal() - want).norm();
                assert!(
                    miss <= FILTER_TOL * (g0 - gc).norm(),
                    "{f:?} step {k}: {miss:e}"
                );
                // the law in use is a fresh start's from the original start to the filtered goal
                let g = *run.current_goal();
                assert_eq!(
                    run.exec.law,
                    fit.sys.law(&g, &(g - start), &RotationSpec::Free).unwrap()
                );
            }
        }
    }

    #[test]
    fn a_batch_equals_its_single_rollouts_bit_for_bit() {
        let starts = [0.0, 0.0, 0.0, 0.1, -0.2, 0.3, -0.4, 0.2, 0.0];
        let goals = [0.4, 0.3, -0.2, 0.5, 0.5, 0.5, 0.0, -0.3, 0.6];
        for f in FORMULATIONS {
            let dmp = fitted(f);
            for integrator in [Integrator::Euler, Integrator::Rk4] {
                let o = ExecOptions {
                    tau: Some(0.9),
                    initial_velocity: InitialVelocity::Demo,
                    ..opts(integrator)
                };
                let b = dmp.rollout_batch(&starts, &goals, &o).unwrap();
                let n = b.t.len();
                for i in 0..3 {
                    let one = dmp
                        .rollout(&starts[3 * i..3 * i + 3], &goals[3 * i..3 * i + 3], &o)
                        .unwrap();
                    let item = 3 * n * i..3 * n * (i + 1);
                    assert_eq!((&one.t, &one.phase), (&b.t, &b.phase));
                    assert_eq!(one.pos, b.pos[item.clone()], "{f:?} {integrator:?} {i}");
                    assert_eq!(one.vel, b.vel[item.clone()]);
                    assert_eq!(one.acc, b.acc[item]);
                }
            }
        }
    }

    #[test]
    fn a_position_is_a_position_and_other_dimensions_are_values() {
        assert_eq!(quantity::<U3>(), Quantity::Position);
        assert_eq!(quantity::<Dyn>(), Quantity::Values);
        let dmp = fitted(Formulation::Global);
        assert_eq!(dmp.fitted().unwrap().sys.quantity, Quantity::Position);
    }
}
