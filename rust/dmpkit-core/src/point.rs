//! DMPs of a point in `D` dimensions (math.md §3, 6, 7, 10): a position (`D = 3`, [`PositionDmp`])
//! or any vector, e.g. joint angles (`Dmp<Dyn>`). Fitting, whole-trajectory rollouts, batches
//! and a stepping runner for control loops.

use std::sync::Arc;

use nalgebra::{Dim, Dyn, U3};
use rayon::prelude::*;

use crate::closed_loop::{Feedback, Obstacles};
use crate::config::{check_curve, check_point, check_positive, check_times, DmpConfig};
use crate::error::{DmpError, Result};
use crate::execution::{
    batch_plan, check_finite_output, check_output_memory, grid, phase_grid, write_point, Execution,
};
use crate::formulation::{Law, LawWork, TargetMap};
use crate::interrupt::Ticker;
use crate::linalg::{vector_from, Alloc, Columns, DefaultAllocator, Matrix, Vector};
use crate::memory;
use crate::options::ExecOptions;
use crate::parallel;
use crate::rotation::RotationSpec;
use crate::system::{check_fit_memory, curve, fit_system, DemoFrame, State, Trained};

/// A position DMP: a point in 3-D space, with every rotation mode of math.md §5.
pub type PositionDmp = Dmp<U3>;
/// A runner of a [`PositionDmp`].
pub type PositionRunner = Runner<U3>;
/// A fitted [`PositionDmp`].
pub type PositionFit = PointFit<U3>;

/// What the points are, in messages: positions for a [`PositionDmp`], the DMP's values
/// otherwise (joint angles, a stroke...).
fn what<D: Dim>() -> &'static str {
    match D::try_to_usize() {
        Some(3) => "position",
        _ => "demonstrated",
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
    pub sys: Arc<Trained<D>>,
    /// y₀,d.
    pub start: Vector<D>,
    /// g_d.
    pub goal: Vector<D>,
}

impl<D: Dim> PointFit<D>
where
    DefaultAllocator: Alloc<D>,
{
    /// The law of math.md §3 (any dimension) for a new start and goal, fixed at the start of an
    /// execution (math.md §7).
    pub fn law(
        &self,
        start: &Vector<D>,
        goal: &Vector<D>,
        rotation: &RotationSpec,
    ) -> Result<Law<D>> {
        let (new, demo) = (goal - start, &self.goal - &self.start);
        self.sys
            .law(goal.clone(), &new, &demo, -1.0, rotation, what::<D>())
    }

    /// [`PointFit::law`] from `start` to `w.goal`, into `w.law` without allocating.
    pub(crate) fn law_into(
        &self,
        start: &Vector<D>,
        rotation: &RotationSpec,
        w: &mut GoalWork<D>,
    ) -> Result<()> {
        w.new.copy_from(&w.goal);
        w.new -= start;
        w.demo.copy_from(&self.goal);
        w.demo -= &self.start;
        self.sys.formulation.law_into(
            self.sys.gains,
            &w.goal,
            &w.new,
            &w.demo,
            -1.0,
            rotation,
            self.sys.plane_normal.as_ref(),
            what::<D>(),
            &mut w.law,
            &mut w.work,
        )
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
/// let traj = dmp.rollout(&[0.0, 0.0], &[2.0, 1.0], 0.005, None, &ExecOptions::default())?;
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
        let y = curve(d, y);
        let (start, goal) = (y.column(0).into_owned(), y.column(n - 1).into_owned());
        let delta = &goal - &start;
        let frame = DemoFrame {
            goal: goal.clone(),
            map: TargetMap {
                scale: delta.clone(),
                offset: delta.clone(),
                delta,
            },
            what: what::<D>(),
        };
        let (sys, warnings) = fit_system(
            &self.config,
            t,
            &y,
            y_dot.map(|v| curve(d, v)),
            y_ddot.map(|v| curve(d, v)),
            tau_demo,
            &frame,
        )?;
        self.fit = Some(Arc::new(PointFit {
            sys: Arc::new(sys),
            start,
            goal,
        }));
        Ok(warnings)
    }

    /// The whole trajectory from `start` to `goal` (math.md §7), `K + 1` samples.
    ///
    /// # Errors
    /// Not fitted, points of the wrong length or not finite, a step size that diverges, a
    /// rotation that cannot give `R_g`, a degenerate execution for `global`, a result beyond the
    /// memory limit, an overflowing motion, an interruption.
    pub fn rollout(
        &self,
        start: &[f64],
        goal: &[f64],
        dt: f64,
        duration: Option<f64>,
        opts: &ExecOptions,
    ) -> Result<Trajectory> {
        let fit = self.require_fit()?;
        let (s, g) = (self.point(start, "start")?, self.point(goal, "goal")?);
        opts.check_loop(fit.dims())?;
        let (tau, steps) = grid(&fit.sys, dt, duration, opts)?;
        let law = fit.law(&s, &g, &opts.rotation)?;
        let (n, d) = (steps + 1, fit.dims());
        check_output_memory(1, n, VALUES_PER_DIM * d, 2)?;
        let mut out = Trajectory {
            dims: d,
            t: memory::time_grid(n, dt)?,
            pos: memory::zeros(d * n)?,
            vel: memory::zeros(d * n)?,
            acc: memory::zeros(d * n)?,
            phase: memory::zeros(n)?,
        };
        let mut exec = Execution::start(
            Arc::clone(&fit.sys),
            law,
            s,
            opts.initial_velocity,
            tau,
            opts.integrator,
        )?;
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
        dt: f64,
        duration: Option<f64>,
        opts: &ExecOptions,
    ) -> Result<Trajectory> {
        self.batch(starts, goals, None, dt, duration, opts)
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
        dt: f64,
        duration: Option<f64>,
        opts: &ExecOptions,
    ) -> Result<Trajectory> {
        self.batch(starts, goals, Some(weights), dt, duration, opts)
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
        dt: f64,
        duration: Option<f64>,
        opts: &ExecOptions,
    ) -> Result<Trajectory> {
        let fit = self.require_fit()?;
        let d = fit.dims();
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
        let (tau, steps) = grid(&fit.sys, dt, duration, opts)?;
        let n = steps + 1;
        check_output_memory(b, n, VALUES_PER_DIM * d, 2)?;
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
                let law = fit.law(&s, &g, &opts.rotation)?;
                Execution::start(sys, law, s, opts.initial_velocity, tau, opts.integrator)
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
            parallel::run(b.saturating_mul(n), |stop| {
                pos.par_chunks_mut(chunk)
                    .zip(vel.par_chunks_mut(chunk))
                    .zip(acc.par_chunks_mut(chunk))
                    .zip(items.par_iter_mut())
                    .enumerate()
                    .try_for_each(|(i, (((pos, vel), acc), exec))| {
                        let tick = |k| match k % crate::interrupt::TICK_EVERY {
                            0 => parallel::check(stop),
                            _ => Ok(()),
                        };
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
        opts.check_loop(fit.dims())?;
        let law = fit.law(&s, &g, &opts.rotation)?;
        let mut exec = Execution::start(
            Arc::clone(&fit.sys),
            law,
            s.clone(),
            opts.initial_velocity,
            tau,
            opts.integrator,
        )?;
        exec.phase_stop = opts.phase_stop;
        Ok(Runner {
            fit: Arc::clone(fit),
            exec,
            start: s,
            goal_now: g.clone(),
            goal: g,
            rotation: opts.rotation.clone(),
            goal_filter: opts.goal_filter,
            goal_work: opts
                .goal_filter
                .map(|_| Box::new(GoalWork::new(fit.sys.dim()))),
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
    /// The commanded goal (`set_goal`); equal to `goal_now` without a filter.
    pub(crate) goal: Vector<D>,
    pub(crate) rotation: RotationSpec,
    pub(crate) goal_filter: Option<f64>,
    /// The goal filter's work space (allocated at the start, so steps do not allocate).
    pub(crate) goal_work: Option<Box<GoalWork<D>>>,
    pub(crate) obstacles: Option<Arc<Obstacles>>,
}

/// A goal filter's next goal and law and the vectors that compute them.
#[derive(Clone, Debug)]
pub(crate) struct GoalWork<D: Dim>
where
    DefaultAllocator: Alloc<D>,
{
    pub(crate) goal: Vector<D>,
    new: Vector<D>,
    demo: Vector<D>,
    pub(crate) law: Law<D>,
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
            new: z.clone(),
            demo: z,
            law: Law::zeros(d),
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
        self.exec.step_fed(dt, &fb, self.obstacles.as_deref())?;
        if next {
            if let Err(e) = self.apply_next_goal() {
                self.exec.undo_step();
                return Err(e);
            }
        }
        Ok(())
    }

    /// With a goal filter, the goal of the next step and its law, computed into the filter's
    /// work space before anything changes (the law may be refused):
    /// `g_c + (g − g_c)e^{−α_g dt/τ}` (math.md §11). `true` when there is a new goal.
    pub(crate) fn next_goal(&mut self, dt: f64) -> Result<bool> {
        let (Some(alpha_g), Some(w)) = (self.goal_filter, self.goal_work.as_deref_mut()) else {
            return Ok(false);
        };
        if self.goal_now == self.goal {
            return Ok(false);
        }
        check_positive("dt", dt)?;
        let decay = (-alpha_g * dt / self.exec.tau).exp();
        w.goal.copy_from(&self.goal);
        w.goal.axpy(decay, &self.goal_now, 1.0);
        w.goal.axpy(-decay, &self.goal, 1.0);
        self.fit.law_into(&self.start, &self.rotation, w)?;
        Ok(true)
    }

    /// Makes the goal and law of [`Runner::next_goal`] the ones in use; on error (the state
    /// would overflow under the new law) nothing changes.
    pub(crate) fn apply_next_goal(&mut self) -> Result<()> {
        let w = self
            .goal_work
            .as_deref_mut()
            .expect("a goal filter has its work space");
        self.exec.swap_law(&mut w.law)?;
        self.goal_now.copy_from(&w.goal);
        Ok(())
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
    /// changes.
    pub fn set_goal(&mut self, goal: &[f64]) -> Result<()> {
        check_point(goal, self.fit.dims(), "goal")?;
        let g = vector_from(self.fit.sys.dim(), goal);
        let law = self.fit.law(&self.start, &g, &self.rotation)?;
        if self.goal_filter.is_none() {
            self.exec.set_law(law, None)?;
            self.goal_now = g.clone();
        }
        self.goal = g;
        Ok(())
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
    /// The goal the system uses now: the filtered goal with a goal filter, else [`Runner::goal`].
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
