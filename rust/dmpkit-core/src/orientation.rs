//! Unit-quaternion orientation DMPs (math.md §4, 6, 7), integrated in error coordinates
//! `e_Q = 2 log(Q_g' ⊗ Q̄)`: the 3-D system of `system.rs` with goal 0.

use std::sync::Arc;

use nalgebra::{Vector3, U3};
use rayon::prelude::*;

use crate::checks::{check_point, check_positive, check_times};
use crate::closed_loop::Feedback;
use crate::config::DmpConfig;
use crate::constants::ORIENTATION_ERROR_MAX;
use crate::error::{DmpError, Result};
use crate::execution::{
    batch_plan, check_finite_output, check_output_memory, execution_values, grid, phase_grid,
    Execution,
};
use crate::formulation::{Law, LawWork, Quantity};
use crate::interrupt::Ticker;
use crate::memory;
use crate::named::Branch;
use crate::options::ExecOptions;
use crate::parallel;
use crate::rotation::RotationSpec;
use crate::so3::{demo_error_branch, error_outputs, jl_inv, make_sign_continuous, quat_log, Quat};
use crate::system::{
    check_fit_memory, fit_system, overflow_at_goal, overflow_at_start, overflow_in_step,
    DemoGeometry, FittedSystem, State,
};

/// Values per sample of an orientation rollout: `quat` (4), `omega`, `omega_dot`, `error` (3
/// each); `t` and `phase` are shared by a batch.
const ORI_VALUES: usize = 13;

/// A fitted orientation system and its demonstration's start, goal and initial error.
#[derive(Clone, Debug, PartialEq)]
pub struct OrientationFit {
    /// The trained 3-D system (in error coordinates).
    pub sys: Arc<FittedSystem<U3>>,
    /// Q₀,d (normalised, the first sample of the sign-continuous demo).
    pub start: Quat,
    /// Q_g,d (the last sample of the sign-continuous demo).
    pub goal: Quat,
    /// e_Q,0,d on the demo's continuous branch.
    pub initial_error: Vector3<f64>,
}

impl OrientationFit {
    /// math.md §7 "Orientation sign and branch": `Q_g' = σQ_g` and `e_Q,0 = 2 log(Q_g' ⊗ Q̄₀)`.
    pub fn exec_frame(&self, q0: Quat, qg: Quat, branch: Branch) -> (Quat, Vector3<f64>) {
        let long = match branch {
            Branch::Short => false,
            Branch::Long => true,
            Branch::Demo => self.initial_error.norm() > std::f64::consts::PI,
        };
        let p = qg * q0.conj();
        let d = p.w;
        // Q_g = ±Q₀ exactly: no axis for a long way; keep Q(0) = Q₀ in the caller's sign
        let long = long && p.v != Vector3::zeros();
        let flip = if long { d > 0.0 } else { d < 0.0 };
        let qg = if flip { -qg } else { qg };
        (qg, quat_log(qg * q0.conj()) * 2.0)
    }

    /// The law of math.md §4 for an initial error `e_Q,0`, fixed at the start (math.md §7).
    pub(crate) fn law(&self, e0: &Vector3<f64>, rotation: &RotationSpec) -> Result<Law<U3>> {
        self.sys.law(&Vector3::zeros(), e0, rotation)
    }

    /// [`OrientationFit::law`] into `law` without allocating.
    pub(crate) fn law_into(
        &self,
        e0: &Vector3<f64>,
        rotation: &RotationSpec,
        law: &mut Law<U3>,
    ) -> Result<()> {
        let work = &mut LawWork::new(U3);
        self.sys
            .law_into(&Vector3::zeros(), e0, rotation, law, work)
    }
}

/// Refuses a rollout whose orientation error leaves [`ORIENTATION_ERROR_MAX`] (the quaternions
/// it gives would be finite garbage), naming the first such sample. `error` holds 3 values per
/// sample.
pub(crate) fn check_error_range(error: &[f64], dt: f64) -> Result<()> {
    let far = |e: &[f64]| {
        let sq = e.iter().map(|c| c * c).sum::<f64>();
        sq.is_nan() || sq > ORIENTATION_ERROR_MAX.powi(2)
    };
    match error.chunks_exact(3).position(far) {
        None => Ok(()),
        Some(k) => Err(DmpError::NotFinite(format!(
            "the orientation error grows beyond {ORIENTATION_ERROR_MAX:e} rad at sample {k} \
             (t = {} s), where its quaternion is no longer resolved: the goal, tau or the \
             model's values are too large for this motion",
            crate::display::show(k as f64 * dt)
        ))),
    }
}

/// The values of one rollout's execution of `fit` (3-D: a few hundred bytes, which a batch of
/// millions multiplies).
pub(crate) fn state_values(fit: &OrientationFit) -> u128 {
    execution_values(3, fit.sys.formulation, false)
}

/// An orientation trajectory, samples `k = 0..=K`; quaternions `w, x, y, z`, flattened.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct OrientationTrajectory {
    /// `t_k`.
    pub t: Vec<f64>,
    /// `Q_k`, 4 per sample.
    pub quat: Vec<f64>,
    /// `ω_k` (world frame), 3 per sample.
    pub omega: Vec<f64>,
    /// `ω̇_k`, 3 per sample.
    pub omega_dot: Vec<f64>,
    /// `x_k`.
    pub phase: Vec<f64>,
    /// `e_Q,k`, 3 per sample.
    pub error: Vec<f64>,
}

impl OrientationTrajectory {
    /// Zeroed outputs for `n` samples (time and phase only when `shared`).
    pub(crate) fn zeros(n: usize, items: usize, dt: f64, shared: bool) -> Result<Self> {
        let m = n * items;
        Ok(OrientationTrajectory {
            t: if shared {
                memory::time_grid(n, dt)?
            } else {
                Vec::new()
            },
            quat: memory::zeros(4 * m)?,
            omega: memory::zeros(3 * m)?,
            omega_dot: memory::zeros(3 * m)?,
            phase: if shared {
                memory::zeros(n)?
            } else {
                Vec::new()
            },
            error: memory::zeros(3 * m)?,
        })
    }
}

/// The outputs of math.md §7 for one state: `Q = exp(−e/2) ⊗ Q_g'`, `ω`, `ω̇` with `φ = −e`.
#[inline]
pub fn orientation_sample(
    s: &State<U3>,
    goal: Quat,
    tau: f64,
) -> (Quat, Vector3<f64>, Vector3<f64>) {
    let (rel, w, wd) = error_outputs(s.y, s.z / tau, s.r / (tau * tau));
    (rel * goal, w, wd)
}

#[inline]
#[allow(clippy::too_many_arguments)]
pub(crate) fn write_sample(
    s: &State<U3>,
    goal: Quat,
    tau: f64,
    k: usize,
    quat: &mut [f64],
    omega: &mut [f64],
    omega_dot: &mut [f64],
    error: &mut [f64],
) {
    let (q, w, wd) = orientation_sample(s, goal, tau);
    quat[4 * k..4 * k + 4].copy_from_slice(&q.to_array());
    omega[3 * k..3 * k + 3].copy_from_slice(w.as_slice());
    omega_dot[3 * k..3 * k + 3].copy_from_slice(wd.as_slice());
    error[3 * k..3 * k + 3].copy_from_slice(s.y.as_slice());
}

/// An orientation DMP (math.md §4).
///
/// # Examples
///
/// Fit a turn of 1 rad about z, then turn from another start to another goal: the rollout
/// starts at the start and, given time to settle, ends at the goal.
///
/// ```
/// use dmpkit_core::{quat_exp, DmpConfig, ExecOptions, OrientationDmp, Quat};
/// use nalgebra::Vector3;
///
/// let t: Vec<f64> = (0..=250).map(|k| k as f64 * 0.004).collect();
/// let q: Vec<[f64; 4]> = t
///     .iter()
///     .map(|&s| {
///         let m = s * s * s * (10.0 - 15.0 * s + 6.0 * s * s); // minimum jerk on [0, 1]
///         quat_exp(Vector3::new(0.0, 0.0, 0.5 * m)).to_array() // Q = exp(θu/2), θ = m rad
///     })
///     .collect();
/// let mut dmp = OrientationDmp::new(DmpConfig::builder().n_kernels(20).build()?);
/// dmp.fit(&t, &q, None)?;
/// let (q0, qg) = ([1.0, 0.0, 0.0, 0.0], [0.8, 0.6, 0.0, 0.0]); // qg: 1.29 rad about x
/// let opts = ExecOptions { duration: Some(3.0), ..ExecOptions::default() };
/// let tr = dmp.rollout(q0, qg, &opts)?;
/// // Q(0) = exp(−e_Q,0/2) ⊗ Q_g' is the start up to round-off (math.md §7)
/// assert!(tr.quat[..4].iter().zip(q0).all(|(a, b)| (a - b).abs() < 1e-15));
/// let n = tr.phase.len();
/// let last = Quat::from_array(tr.quat[4 * (n - 1)..].try_into().unwrap());
/// let goal = Quat::from_array(qg);
/// assert!((last.dot(goal).abs() - 1.0).abs() < 1e-9, "ends at the goal");
/// assert!(tr.error[3 * (n - 1)..].iter().all(|e| e.abs() < 1e-4)); // e_Q → 0
/// # Ok::<(), dmpkit_core::DmpError>(())
/// ```
#[derive(Clone, Debug)]
pub struct OrientationDmp {
    config: DmpConfig,
    fit: Option<Arc<OrientationFit>>,
}

impl OrientationDmp {
    /// An unfitted DMP.
    pub fn new(config: DmpConfig) -> Self {
        OrientationDmp { config, fit: None }
    }

    /// Its parameters.
    pub fn config(&self) -> &DmpConfig {
        &self.config
    }

    /// The fitted system, if any.
    pub fn fitted(&self) -> Option<&OrientationFit> {
        self.fit.as_deref()
    }

    /// A fitted DMP from saved parts (persistence).
    pub fn from_fit(config: DmpConfig, fit: OrientationFit) -> Self {
        OrientationDmp {
            config,
            fit: Some(Arc::new(fit)),
        }
    }

    pub(crate) fn require_fit(&self) -> Result<&Arc<OrientationFit>> {
        self.fit.as_ref().ok_or(DmpError::NotFitted {
            what: "orientation DMP",
        })
    }

    /// Fits `t_k, Q_k` (math.md §6): normalises, makes the demo sign-continuous, builds `e_k` on
    /// its
    /// continuous branch and trains on it. Sign flips in the input are handled, not refused.
    /// On error the model is unchanged.
    ///
    /// # Errors
    /// Bad time stamps, quaternions of the wrong count or too small a norm, a demonstration the
    /// formulation cannot encode, a fit beyond the memory limit, an interruption.
    pub fn fit(&mut self, t: &[f64], q: &[[f64; 4]], tau_demo: Option<f64>) -> Result<Vec<String>> {
        check_fit_memory(&self.config, t.len(), 3, 1)?;
        check_times(t)?;
        if q.len() != t.len() {
            return Err(DmpError::InvalidInput {
                name: "q",
                reason: format!(
                    "expected {} quaternions (one per time stamp), got {}",
                    t.len(),
                    q.len()
                ),
            });
        }
        // the preparation is three passes over the samples: check for an interruption in each
        let mut ticker = Ticker::new();
        ticker.checkpoint()?; // after check_times' pass
        let mut qs = memory::with_capacity(q.len())?;
        for (k, a) in q.iter().enumerate() {
            ticker.tick(k)?;
            qs.push(
                Quat::checked_unit(*a, "q").map_err(|e| DmpError::InvalidInput {
                    name: "q",
                    reason: format!("sample {k}: {e}"),
                })?,
            );
        }
        ticker.checkpoint()?;
        make_sign_continuous(&mut qs);
        ticker.checkpoint()?;
        let e = demo_error_branch(&qs, |k| ticker.tick(k))?;
        let e0 = e[0];
        let demo = DemoGeometry {
            quantity: Quantity::Orientation,
            goal: Vector3::zeros(),
            delta: e0,
        };
        let curve = crate::linalg::Columns::<U3>::from_columns(&e);
        let (sys, warnings) = fit_system(&self.config, t, &curve, None, None, tau_demo, demo)?;
        self.fit = Some(Arc::new(OrientationFit {
            sys: Arc::new(sys),
            start: qs[0],
            goal: qs[qs.len() - 1],
            initial_error: e0,
        }));
        Ok(warnings)
    }

    /// The output goal `Q_g'` and the execution at its start state from `q0` to `qg` (a
    /// runner's when `runner`).
    fn prepare(
        &self,
        q0: [f64; 4],
        qg: [f64; 4],
        tau: f64,
        opts: &ExecOptions,
        runner: bool,
    ) -> Result<(Quat, Quat, Execution<U3>)> {
        let fit = self.require_fit()?;
        let q0 = Quat::checked_unit(q0, "q_start")?;
        let qg = Quat::checked_unit(qg, "q_goal")?;
        let (goal, e0) = fit.exec_frame(q0, qg, opts.branch);
        let law = fit.law(&e0, &opts.rotation)?;
        let exec = Execution::start(Arc::clone(&fit.sys), law, e0, opts, tau, runner)?;
        Ok((q0, goal, exec))
    }

    /// The whole trajectory from `q0` to `qg` (math.md §7).
    ///
    /// # Errors
    /// As [`crate::Dmp::rollout`], and quaternions of too small a norm.
    pub fn rollout(
        &self,
        q0: [f64; 4],
        qg: [f64; 4],
        opts: &ExecOptions,
    ) -> Result<OrientationTrajectory> {
        let fit = self.require_fit()?;
        opts.check_loop(None)?;
        let (tau, steps) = grid(&fit.sys, opts)?;
        let (_, goal, mut exec) = self.prepare(q0, qg, tau, opts, false)?;
        let (n, dt) = (steps + 1, opts.dt);
        check_output_memory(1, n, ORI_VALUES, 2, state_values(fit))?;
        let mut out = OrientationTrajectory::zeros(n, 1, dt, true)?;
        let OrientationTrajectory {
            quat,
            omega,
            omega_dot,
            phase,
            error,
            ..
        } = &mut out;
        let mut ticker = Ticker::new();
        exec.run(
            steps,
            dt,
            |k| ticker.tick(k),
            |k, s| {
                write_sample(s, goal, tau, k, quat, omega, omega_dot, error);
                phase[k] = s.x;
            },
        )?;
        check_finite_output(&[(quat, 4), (omega, 3), (omega_dot, 3), (error, 3)], dt)?;
        check_error_range(error, dt)?;
        Ok(out)
    }

    /// Many rollouts in parallel; arrays flattened as `(B, K + 1, ·)`, `t` and `phase` shared.
    ///
    /// # Errors
    /// As [`OrientationDmp::rollout`], naming the item of a refused start or goal.
    pub fn rollout_batch(
        &self,
        q0s: &[[f64; 4]],
        qgs: &[[f64; 4]],
        opts: &ExecOptions,
    ) -> Result<OrientationTrajectory> {
        self.batch(q0s, qgs, None, opts)
    }

    /// [`OrientationDmp::rollout_batch`] with one set of weights per item: `weights` holds
    /// `B·N·3` values, `(B, N, 3)` row-major; item `i` is the rollout of
    /// `self.with_weights(weights[i])`, bit for bit.
    ///
    /// # Errors
    /// As [`OrientationDmp::rollout_batch`], and those of [`OrientationDmp::with_weights`]
    /// naming the item.
    pub fn rollout_batch_weights(
        &self,
        q0s: &[[f64; 4]],
        qgs: &[[f64; 4]],
        weights: &[f64],
        opts: &ExecOptions,
    ) -> Result<OrientationTrajectory> {
        self.batch(q0s, qgs, Some(weights), opts)
    }

    /// A copy with other weights (`N·3` values, `(N, 3)` row-major): the same demonstration,
    /// basis and gains.
    ///
    /// # Errors
    /// `NotFitted`; `InvalidInput` for the wrong number of values, a non-finite one or a
    /// coordinate whose weights sum beyond the floating-point range.
    pub fn with_weights(&self, weights: &[f64]) -> Result<Self> {
        let fit = self.require_fit()?;
        Ok(OrientationDmp {
            config: self.config,
            fit: Some(Arc::new(OrientationFit {
                sys: Arc::new(fit.sys.with_weights(weights, "weights")?),
                ..**fit
            })),
        })
    }

    fn batch(
        &self,
        q0s: &[[f64; 4]],
        qgs: &[[f64; 4]],
        weights: Option<&[f64]>,
        opts: &ExecOptions,
    ) -> Result<OrientationTrajectory> {
        let fit = self.require_fit()?;
        let per_item = fit.sys.weights.len();
        if let Some(w) = weights {
            if w.len() != q0s.len() * per_item {
                return Err(DmpError::InvalidInput {
                    name: "weights",
                    reason: format!(
                        "{} values for {} items; give one ({}, 3) set of weights per item, \
                         shape ({}, {}, 3)",
                        w.len(),
                        q0s.len(),
                        per_item / 3,
                        q0s.len(),
                        per_item / 3
                    ),
                });
            }
        }
        if q0s.len() != qgs.len() {
            return Err(DmpError::InvalidInput {
                name: "q_goals",
                reason: format!(
                    "{} starts but {} goals; give one goal per start",
                    q0s.len(),
                    qgs.len()
                ),
            });
        }
        opts.check_loop(None)?;
        let (tau, steps) = grid(&fit.sys, opts)?;
        let (n, dt) = (steps + 1, opts.dt);
        check_output_memory(q0s.len(), n, ORI_VALUES, 2, state_values(fit))?;
        if weights.is_some() {
            // each item's system: its weights, and a copy of the basis and initial velocity
            let per_system = (per_item + 2 * fit.sys.basis.len() + 3) as u128;
            memory::check(
                memory::f64_bytes(per_system * q0s.len() as u128),
                || format!("the systems of a batch of {} weight sets", q0s.len()),
                "run the batch in chunks",
            )?;
        }
        let mut items: Vec<(Quat, Execution<U3>)> = memory::with_capacity(q0s.len())?;
        for (i, (a, b)) in q0s.iter().zip(qgs).enumerate() {
            let own;
            let dmp = match weights {
                Some(w) => {
                    let wi = &w[i * per_item..(i + 1) * per_item];
                    own = self.with_weights(wi).map_err(|e| match e {
                        DmpError::InvalidInput { reason, .. } => DmpError::InvalidInput {
                            name: "weights",
                            reason: format!("item {i}: {reason}"),
                        },
                        e => e,
                    })?;
                    &own
                }
                None => self,
            };
            let (_, goal, exec) =
                dmp.prepare(*a, *b, tau, opts, false)
                    .map_err(|e| DmpError::InvalidInput {
                        name: "q_starts/q_goals",
                        reason: format!("item {i}: {e}"),
                    })?;
            items.push((goal, exec));
        }
        let b = items.len();
        let mut out = OrientationTrajectory::zeros(n, b, dt, true)?;
        out.phase = phase_grid(fit.sys.alpha_x, dt, tau, n)?;
        let OrientationTrajectory {
            quat,
            omega,
            omega_dot,
            error,
            ..
        } = &mut out;
        // the items share their phases: the kernel activations are computed once for all
        let plan = batch_plan(&fit.sys, b, steps, dt, tau, opts.integrator)?;
        if b > 0 {
            // an orientation step computes about 4 times the values of a 3-D position step
            parallel::run(parallel::work(b.saturating_mul(n), 12), |stop| {
                quat.par_chunks_mut(4 * n)
                    .zip(omega.par_chunks_mut(3 * n))
                    .zip(omega_dot.par_chunks_mut(3 * n))
                    .zip(error.par_chunks_mut(3 * n))
                    .zip(items.par_iter_mut())
                    .enumerate()
                    .try_for_each(|(i, ((((quat, omega), omega_dot), error), (goal, exec)))| {
                        let tick = |_| parallel::check(stop);
                        let goal = *goal;
                        let sink =
                            |k, s: &_| write_sample(s, goal, tau, k, quat, omega, omega_dot, error);
                        match &plan {
                            Some(p) => exec.run_planned(steps, dt, p, tick, sink)?,
                            None => exec.run(steps, dt, tick, sink)?,
                        }
                        let arrays = [(&quat[..], 4), (omega, 3), (omega_dot, 3), (error, 3)];
                        check_finite_output(&arrays, dt)
                            .and_then(|()| check_error_range(error, dt))
                            .map_err(|e| DmpError::NotFinite(format!("item {i}: {e}")))
                    })
            })??;
        }
        Ok(out)
    }

    /// A runner at the start state (math.md §7).
    ///
    /// # Errors
    /// As [`OrientationDmp::rollout`] (no step size yet: it is checked by each step).
    pub fn start(
        &self,
        q0: [f64; 4],
        qg: [f64; 4],
        opts: &ExecOptions,
    ) -> Result<OrientationRunner> {
        let fit = self.require_fit()?;
        let tau = opts.tau_or(fit.sys.tau_demo)?;
        opts.check_loop(None)?;
        let (q0, goal, exec) = self.prepare(q0, qg, tau, opts, true)?;
        let run = OrientationRunner {
            fit: Arc::clone(fit),
            exec,
            start: q0,
            goal_now: goal,
            filtered: goal,
            goal,
            rotation: opts.rotation.clone(),
            branch: opts.branch,
            goal_filter: opts.goal_filter,
        };
        if !run.outputs_ok() {
            return Err(overflow_at_start());
        }
        Ok(run)
    }
}

/// An orientation DMP being executed step by step. `step` does not allocate.
#[derive(Clone, Debug)]
pub struct OrientationRunner {
    pub(crate) fit: Arc<OrientationFit>,
    pub(crate) exec: Execution<U3>,
    pub(crate) start: Quat,
    /// The goal in use, in the sign of the output (`Q_g'`; the filtered one with a filter).
    pub(crate) goal_now: Quat,
    /// A goal filter's state, the filtered goal: `goal_now` but while it passes through the
    /// start under `global`, where no law exists and the last one stays in use.
    pub(crate) filtered: Quat,
    /// The commanded goal (`set_goal`); `goal_now` without a filter.
    pub(crate) goal: Quat,
    pub(crate) rotation: RotationSpec,
    pub(crate) branch: Branch,
    pub(crate) goal_filter: Option<f64>,
}

impl OrientationRunner {
    /// Advances by `dt > 0` seconds. On error (a bad `dt`, or a step that would overflow)
    /// the state is unchanged.
    #[inline]
    pub fn step(&mut self, dt: f64) -> Result<()> {
        if self.goal_filter.is_none() && !self.exec.scratch.coupled {
            self.exec.step(dt)?;
            return self.keep_if_outputs_ok(self.goal_now, self.filtered, overflow_in_step);
        }
        self.step_with(dt, None, None, None, None)
    }

    /// Whether what the runner reports is usable: `Q`, `ω`, `ω̇` finite and the error within
    /// [`ORIENTATION_ERROR_MAX`] (beyond it `Q = exp(−e_Q/2) ⊗ Q_g'` is finite garbage).
    pub(crate) fn outputs_ok(&self) -> bool {
        let n = self.exec.state.y.norm();
        if n.is_nan() || n > ORIENTATION_ERROR_MAX {
            return false;
        }
        let (q, w, wd) = self.sample();
        q.to_array().iter().all(|v| v.is_finite())
            && w.iter().chain(wd.iter()).all(|v| v.is_finite())
    }

    /// Ends a change whose execution part was kept: refused (with `refusal()`) and taken back,
    /// the goals `goal_now` and `filtered` as they were before it included, when the outputs
    /// are not usable ([`OrientationRunner::outputs_ok`]).
    pub(crate) fn keep_if_outputs_ok(
        &mut self,
        goal_now: Quat,
        filtered: Quat,
        refusal: fn() -> DmpError,
    ) -> Result<()> {
        if self.outputs_ok() {
            return Ok(());
        }
        self.exec.rollback();
        self.goal_now = goal_now;
        self.filtered = filtered;
        Err(refusal())
    }

    /// One step in a closed loop (math.md §11): from the measured orientation `q` and angular
    /// velocity `omega` instead of the runner's own (each optional; `q` is taken on the branch
    /// of `e_Q` nearest the runner's), with the robot's `actual_q` driving phase stopping by
    /// the angle between it and the DMP's orientation, and `coupling` added to the error
    /// system's `τż` over the step. With a goal filter the goal then turns toward the commanded
    /// one along the geodesic. On error nothing changes.
    ///
    /// # Errors
    /// `InvalidInput` naming `q`, `omega`, `actual_q` or `coupling`; those of [`Self::step`].
    pub fn step_with(
        &mut self,
        dt: f64,
        q: Option<[f64; 4]>,
        omega: Option<[f64; 3]>,
        actual_q: Option<[f64; 4]>,
        coupling: Option<&[f64]>,
    ) -> Result<()> {
        let fed = self.feedback(q, omega, actual_q, coupling)?;
        check_positive("dt", dt)?;
        let next = self.next_goal(dt);
        let (goal_now, filtered) = (self.goal_now, self.filtered);
        let fb = Feedback {
            y: fed.e.as_ref().map(|v| v.as_slice()),
            yd: fed.e_dot.as_ref().map(|v| v.as_slice()),
            stop_error2: fed.angle2,
            coupling,
        };
        self.exec.begin();
        if let Err(e) = self.exec.step_fed(dt, &fb, None) {
            self.exec.rollback();
            return Err(e);
        }
        self.exec.finish(overflow_in_step)?;
        if let Some(g) = next {
            let switched = self.change_goal(g)?;
            self.commit_filtered(g, switched);
        }
        self.keep_if_outputs_ok(goal_now, filtered, overflow_in_step)
    }

    /// The goal filter's state after a step to the filtered goal `g`: the goal in use when
    /// its law was installed (`switched`), else `g` itself (no law: the last one stays).
    pub(crate) fn commit_filtered(&mut self, g: Quat, switched: bool) {
        self.filtered = if switched { self.goal_now } else { g };
    }

    /// A closed-loop step's inputs checked and converted to the error system's coordinates.
    pub(crate) fn feedback(
        &self,
        q: Option<[f64; 4]>,
        omega: Option<[f64; 3]>,
        actual_q: Option<[f64; 4]>,
        coupling: Option<&[f64]>,
    ) -> Result<Fed> {
        let (own_q, own_w, _) = self.sample();
        let qm = match q {
            Some(a) if a != own_q.to_array() => Some(Quat::checked_unit(a, "q")?),
            _ => None,
        };
        if let Some(w) = omega {
            check_point(&w, 3, "omega")?;
        }
        let actual = actual_q
            .map(|a| Quat::checked_unit(a, "actual_q"))
            .transpose()?;
        if let Some(c) = coupling {
            check_point(c, 3, "coupling")?;
        }
        let e = qm.map(|q| self.measured_error(q));
        let e_now = e.unwrap_or(self.exec.state.y);
        // ė = −J_l⁻¹(−e_Q) ω (math.md §1, φ = −e_Q); the own ω at the own e_Q keeps z
        let e_dot = match omega {
            Some(w) if w != [own_w.x, own_w.y, own_w.z] || e.is_some() => {
                Some(jl_inv(-e_now) * Vector3::from(w) * -1.0)
            }
            _ => None,
        };
        let angle2 = match actual {
            Some(a) if self.exec.phase_stop > 0.0 => {
                let angle = angle_between(a, qm.unwrap_or(own_q));
                angle * angle
            }
            _ => 0.0,
        };
        Ok(Fed { e, e_dot, angle2 })
    }

    /// With a goal filter, the goal of the next step: turned from the goal in use toward the
    /// commanded one along the geodesic by `1 − e^{−α_g dt/τ}` of the way (math.md §11).
    pub(crate) fn next_goal(&self, dt: f64) -> Option<Quat> {
        let alpha_g = self.goal_filter?;
        if self.filtered == self.goal || self.filtered == -self.goal {
            return None;
        }
        let decay = (-alpha_g * dt / self.exec.tau).exp();
        let p = self.goal * self.filtered.conj();
        let p = if p.w >= 0.0 { p } else { -p };
        Some(crate::so3::quat_exp(quat_log(p) * (1.0 - decay)) * self.filtered)
    }

    /// The error `e_Q = 2 log(Q_g' ⊗ q̄)` of a measured `q`, on the branch nearest the runner's
    /// current `e_Q` (the lift `(θ + 2πm)u` of math.md §6's demonstration branch).
    fn measured_error(&self, q: Quat) -> Vector3<f64> {
        let r = quat_log(self.goal_now * q.conj()) * 2.0;
        let theta = r.norm();
        if theta == 0.0 {
            return r;
        }
        let u = r / theta;
        let two_pi = 2.0 * std::f64::consts::PI;
        let m = ((u.dot(&self.exec.state.y) - theta) / two_pi + 0.5).floor();
        u * (theta + two_pi * m)
    }

    /// Changes the goal with `Q` and `ω` continuous (math.md §7 "Goal change"); the law is
    /// recomputed as a fresh start from the original `Q₀` to the new goal. With a goal filter
    /// (math.md §11) only the commanded goal changes. On error nothing changes. Does not
    /// allocate.
    pub fn set_goal(&mut self, qg: [f64; 4]) -> Result<()> {
        let qg = self.prepare_goal(qg)?;
        if self.goal_filter.is_some() {
            self.goal = qg;
            return Ok(());
        }
        self.exec.begin();
        let (goal_now, filtered) = (self.goal_now, self.filtered);
        let goal = self.switch_goal(qg);
        self.exec.finish(overflow_at_goal)?;
        self.goal_now = goal;
        self.filtered = goal;
        self.keep_if_outputs_ok(goal_now, filtered, overflow_at_goal)?;
        self.goal = goal;
        Ok(())
    }

    /// The first half of a goal change: `qg` checked and normalised, and the law of a fresh
    /// start from the original `Q₀` to it computed into the execution's spare (refused here if
    /// it would be), nothing in use changed.
    pub(crate) fn prepare_goal(&mut self, qg: [f64; 4]) -> Result<Quat> {
        let qg = Quat::checked_unit(qg, "q_goal")?;
        let (_, e0) = self.fit.exec_frame(self.start, qg, self.branch);
        let spare = self
            .exec
            .spare
            .as_deref_mut()
            .expect("a runner's spare law");
        self.fit.law_into(&e0, &self.rotation, spare)?;
        Ok(qg)
    }

    /// The second half, inside a change begun by [`Execution::begin`]: the state re-expressed
    /// relative to `qg` with `Q` and `ω` continuous (math.md §7 "Goal change") and the prepared
    /// law installed. Returns the goal in the sign the output now uses (`Q_g'`); the caller
    /// finishes the change and then makes it the goal in use.
    pub(crate) fn switch_goal(&mut self, qg: Quat) -> Quat {
        let (q, omega, _) = self.sample();
        let p = qg * q.conj();
        let (goal, p) = if p.w >= 0.0 { (qg, p) } else { (-qg, -p) };
        let e = quat_log(p) * 2.0;
        let z = jl_inv(-e) * omega * -self.exec.tau;
        self.exec.state.y = e;
        self.exec.state.z = z;
        self.exec.install_spare();
        goal
    }

    /// A goal filter's goal change to the unit quaternion `qg` inside a change begun by
    /// [`Execution::begin`]: `true` when the goal and its law are installed, `false` when `qg`
    /// has no law (under `global`, the filtered goal passing through the start orientation:
    /// the last law stays in use); refused (an overflow), everything since `begin` is taken
    /// back.
    pub(crate) fn change_goal(&mut self, qg: Quat) -> Result<bool> {
        let (_, e0) = self.fit.exec_frame(self.start, qg, self.branch);
        if self.fit.sys.no_law_for(&e0) {
            return Ok(false); // checked first: the refusal's message would allocate
        }
        let spare = self
            .exec
            .spare
            .as_deref_mut()
            .expect("a runner's spare law");
        match self.fit.law_into(&e0, &self.rotation, spare) {
            Ok(()) => {}
            Err(DmpError::DegenerateExecution { .. }) => return Ok(false),
            Err(e) => {
                self.exec.rollback();
                return Err(e);
            }
        }
        let goal = self.switch_goal(qg);
        self.exec.finish(overflow_at_goal)?;
        self.goal_now = goal;
        Ok(true)
    }

    /// Current `(Q, ω, ω̇)`.
    pub fn sample(&self) -> (Quat, Vector3<f64>, Vector3<f64>) {
        orientation_sample(&self.exec.state, self.goal_now, self.exec.tau)
    }
    /// Current orientation error `e_Q`.
    pub fn error(&self) -> Vector3<f64> {
        self.exec.state.y
    }
    /// Current phase.
    pub fn phase(&self) -> f64 {
        self.exec.state.x
    }
    /// Time since the start.
    pub fn time(&self) -> f64 {
        self.exec.time
    }
    /// The commanded goal, in the sign used for the output (`Q_g'`) without a goal filter.
    pub fn goal(&self) -> Quat {
        self.goal
    }
    /// The goal in use now (the filtered one with a goal filter), in the output's sign.
    pub fn current_goal(&self) -> Quat {
        self.goal_now
    }
    /// Temporal scaling τ.
    pub fn tau(&self) -> f64 {
        self.exec.tau
    }

    /// Writes `quat, omega, omega_dot, phase` into `out[0..11]`.
    #[inline]
    pub fn write_state(&self, out: &mut [f64; 11]) {
        let (q, w, wd) = self.sample();
        out[..4].copy_from_slice(&q.to_array());
        out[4..7].copy_from_slice(w.as_slice());
        out[7..10].copy_from_slice(wd.as_slice());
        out[10] = self.exec.state.x;
    }
}

/// The rotation angle in `[0, π]` between two unit quaternions (either sign).
pub(crate) fn angle_between(a: Quat, b: Quat) -> f64 {
    let p = a * b.conj();
    2.0 * p.v.norm().atan2(p.w.abs())
}

/// A closed-loop orientation step's inputs in the error system's coordinates.
pub(crate) struct Fed {
    /// The measured `e_Q` (None: the runner's own).
    pub(crate) e: Option<Vector3<f64>>,
    /// The measured `ė_Q` (None: the runner's own).
    pub(crate) e_dot: Option<Vector3<f64>>,
    /// The squared angle to the robot's actual orientation (0: none).
    pub(crate) angle2: f64,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::basis::phase_decay;
    use crate::formulation::Scaling;
    use crate::named::{Formulation, Integrator};
    use crate::rotation::scaling_rotation;
    use crate::so3::quat_exp;
    use nalgebra::Matrix3;
    use std::f64::consts::PI;

    /// Demonstration step (s) and length: 1.2 s at 250 Hz.
    const DT: f64 = 0.004;
    const SAMPLES: usize = 301;
    const ALPHA_Z: f64 = 40.0;
    const BETA_Z: f64 = 10.0;
    const ALPHA_X: f64 = 4.0;
    /// Training error of 25 LWR kernels on this 1.2 s turn of 1.1 rad (observed 1.6e-2 rad).
    const REPRODUCTION_ANGLE: f64 = 2.5e-2;
    /// `Q(0) = exp(−e_Q,0/2) ⊗ Q_g'` equals the normalised start to round-off (ARCHITECTURE.md).
    const START_TOL: f64 = 1e-15;
    /// math.md §8 holds to round-off: ~300 steps on O(1) states.
    const IDENTITY_TOL: f64 = 1e-12;
    /// Continuity across a goal change: one log/exp and J_l⁻¹ round trip (math.md §7).
    const CONTINUITY_TOL: f64 = 1e-12;
    /// 300 steps of the goal filter, each a log/exp round trip (observed 2e-15 rad).
    const FILTER_TOL: f64 = 1e-13;
    /// After many time constants of the attractor the motion rests at its goal (rad).
    const SETTLED_ANGLE: f64 = 1e-6;
    const FORMULATIONS: [Formulation; 3] =
        [Formulation::Original, Formulation::Bio, Formulation::Global];

    /// A turn of about 1.1 rad about a moving axis, at rest at both ends (sign flips included:
    /// every other sample negated).
    fn demo() -> (Vec<f64>, Vec<[f64; 4]>) {
        let t: Vec<f64> = (0..SAMPLES).map(|k| k as f64 * DT).collect();
        let tf = t[SAMPLES - 1];
        let base = Quat::new(0.37, 0.6263, -0.67, -0.14);
        let base = base.scale(1.0 / base.norm());
        let q = t
            .iter()
            .enumerate()
            .map(|(k, &s)| {
                let u = s / tf;
                let m = u * u * u * (10.0 - 15.0 * u + 6.0 * u * u);
                let r = Vector3::new(0.7 * m, -0.4 * m + 0.3 * (PI * m).sin(), 0.6 * m);
                let q = quat_exp(r * 0.5) * base;
                if k % 2 == 1 {
                    (-q).to_array()
                } else {
                    q.to_array()
                }
            })
            .collect();
        (t, q)
    }

    fn fitted(f: Formulation) -> OrientationDmp {
        let cfg = DmpConfig::builder()
            .n_kernels(25)
            .gains(ALPHA_Z, BETA_Z)
            .alpha_x(ALPHA_X)
            .formulation(f)
            .build()
            .unwrap();
        let (t, q) = demo();
        let mut dmp = OrientationDmp::new(cfg);
        dmp.fit(&t, &q, None).unwrap();
        dmp
    }

    fn opts(integrator: Integrator) -> ExecOptions {
        ExecOptions {
            dt: DT,
            integrator,
            ..ExecOptions::default()
        }
    }

    fn quat_at(v: &[f64], k: usize) -> Quat {
        Quat::new(v[4 * k], v[4 * k + 1], v[4 * k + 2], v[4 * k + 3])
    }

    fn rows(v: &[f64]) -> Vec<Vector3<f64>> {
        v.chunks(3).map(Vector3::from_column_slice).collect()
    }

    /// Everything a caller can read of a runner, as bits.
    fn snapshot(r: &OrientationRunner) -> Vec<u64> {
        let mut st = [0.0; 11];
        r.write_state(&mut st);
        st.iter()
            .chain(r.error().iter())
            .chain(&[r.time()])
            .chain(&r.goal().to_array())
            .chain(&r.current_goal().to_array())
            .map(|v| v.to_bits())
            .collect()
    }

    /// `u` of math.md §8 (bio), integrated with the scheme of the rollout.
    fn bio_u(integrator: Integrator, tau: f64, steps: usize) -> Vec<f64> {
        let rhs =
            |u: f64, v: f64, x: f64| ALPHA_Z * (BETA_Z * (0.0 - u) - v) + ALPHA_Z * BETA_Z * x;
        let (mut u, mut v, mut x) = (1.0f64, 0.0f64, 1.0f64);
        let h = DT / tau;
        let mut out = Vec::with_capacity(steps + 1);
        for _ in 0..=steps {
            out.push(u);
            let x1 = x * phase_decay(ALPHA_X, DT, tau);
            let xh = x * phase_decay(ALPHA_X, 0.5 * DT, tau);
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

    #[test]
    fn a_reproduction_tracks_the_demo_and_starts_at_its_start() {
        let (_, q) = demo();
        for f in FORMULATIONS {
            let dmp = fitted(f);
            let fit = dmp.fitted().unwrap();
            let tr = dmp
                .rollout(
                    fit.start.to_array(),
                    fit.goal.to_array(),
                    &opts(Integrator::Rk4),
                )
                .unwrap();
            assert_eq!(tr.phase.len(), SAMPLES);
            let miss0 = (quat_at(&tr.quat, 0).to_array().iter())
                .zip(fit.start.to_array())
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            assert!(miss0 <= START_TOL, "{f:?}: {miss0:e}");
            let worst = (0..SAMPLES)
                .map(|k| angle_between(quat_at(&tr.quat, k), Quat::from_array(q[k])))
                .fold(0.0, f64::max);
            assert!(worst < REPRODUCTION_ANGLE, "{f:?}: {worst:e}");
        }
    }

    #[test]
    fn a_rollout_ends_at_its_goal_the_short_or_the_long_way() {
        let (q0, qg) = (
            Quat::new(0.74, 0.51, -0.42, 0.13),
            Quat::new(0.72, -0.39, 0.48, -0.31),
        );
        for f in FORMULATIONS {
            let dmp = fitted(f);
            for (branch, long) in [
                (Branch::Short, false),
                (Branch::Long, true),
                (Branch::Demo, false),
            ] {
                // the start in the caller's sign (either), and 5 demo durations to settle
                for sign in [1.0, -1.0] {
                    let o = ExecOptions {
                        branch,
                        duration: Some(6.0),
                        ..opts(Integrator::Rk4)
                    };
                    let start = q0.scale(sign).to_array();
                    let tr = dmp.rollout(start, qg.to_array(), &o).unwrap();
                    let first = quat_at(&tr.quat, 0).to_array();
                    let unit = Quat::checked_unit(start, "q0").unwrap().to_array();
                    let miss0 = first
                        .iter()
                        .zip(unit)
                        .map(|(a, b)| (a - b).abs())
                        .fold(0.0, f64::max);
                    assert!(miss0 <= START_TOL, "{f:?} {branch:?}: {miss0:e}");
                    let n = tr.phase.len();
                    let end = angle_between(quat_at(&tr.quat, n - 1), qg);
                    assert!(end < SETTLED_ANGLE, "{f:?} {branch:?}: {end:e}");
                    // the long way turns through more than half a turn (math.md §7)
                    let e0 = Vector3::from_column_slice(&tr.error[..3]).norm();
                    assert_eq!(e0 > PI, long, "{f:?} {branch:?}: |e_Q,0| = {e0}");
                    // the output is sign-continuous
                    for k in 1..n {
                        assert!(quat_at(&tr.quat, k).dot(quat_at(&tr.quat, k - 1)) > 0.0);
                    }
                }
            }
        }
    }

    #[test]
    fn generalised_rollouts_the_long_way_are_transforms_of_the_reproduction() {
        // math.md §8 in error coordinates, with an e_Q,0 beyond half a turn
        let (q0, qg) = ([0.74, 0.51, -0.42, 0.13], [0.72, -0.39, 0.48, -0.31]);
        for f in FORMULATIONS {
            let dmp = fitted(f);
            let fit = dmp.fitted().unwrap();
            let e0d = fit.initial_error;
            for integrator in [Integrator::Euler, Integrator::Rk4] {
                let o = ExecOptions {
                    tau: Some(1.6),
                    ..opts(integrator)
                };
                let long = ExecOptions {
                    branch: Branch::Long,
                    ..o.clone()
                };
                let r = rows(
                    &dmp.rollout(fit.start.to_array(), fit.goal.to_array(), &o)
                        .unwrap()
                        .error,
                );
                let p = rows(&dmp.rollout(q0, qg, &long).unwrap().error);
                let e0 = p[0];
                assert!(e0.norm() > PI);
                let predicted: Vec<Vector3<f64>> = match f {
                    Formulation::Global => {
                        let Scaling::Dense(m) = fit.law(&e0, &RotationSpec::Free).unwrap().m else {
                            panic!("global scales by a dense s_g R_g")
                        };
                        let rg = scaling_rotation(&e0d, &e0, &RotationSpec::Free, None).unwrap();
                        assert!((m - rg * (e0.norm() / e0d.norm())).amax() < IDENTITY_TOL);
                        r.iter().map(|rk| m * rk).collect()
                    }
                    Formulation::Original => {
                        let s = Matrix3::from_diagonal(&e0.component_div(&e0d));
                        r.iter().map(|rk| s * rk).collect()
                    }
                    Formulation::Bio => {
                        let u = bio_u(integrator, 1.6, r.len() - 1);
                        r.iter()
                            .zip(&u)
                            .map(|(rk, uk)| rk + (e0 - e0d) * *uk)
                            .collect()
                    }
                };
                let dev = p
                    .iter()
                    .zip(&predicted)
                    .map(|(a, b)| (a - b).norm())
                    .fold(0.0, f64::max);
                assert!(dev < IDENTITY_TOL, "{f:?} {integrator:?}: {dev:e}");
            }
        }
    }

    #[test]
    fn a_goal_change_keeps_orientation_and_angular_velocity_continuous() {
        let (q0, qg, qg2) = (
            [0.74, 0.51, -0.42, 0.13],
            [0.72, -0.39, 0.48, -0.31],
            Quat::new(-0.2, 0.6, 0.7, 0.3),
        );
        for f in FORMULATIONS {
            let dmp = fitted(f);
            let fit = dmp.fitted().unwrap();
            for integrator in [Integrator::Euler, Integrator::Rk4] {
                let mut run = dmp.start(q0, qg, &opts(integrator)).unwrap();
                for _ in 0..80 {
                    run.step(DT).unwrap();
                }
                let (q, w, _) = run.sample();
                run.set_goal(qg2.to_array()).unwrap();
                let (q2, w2, _) = run.sample();
                let dq = q2
                    .to_array()
                    .iter()
                    .zip(q.to_array())
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max);
                assert!(dq <= CONTINUITY_TOL, "{f:?} {integrator:?}: {dq:e}");
                assert!(
                    (w2 - w).norm() <= CONTINUITY_TOL * w.norm(),
                    "{f:?} {integrator:?}"
                );
                // the goal in the sign of the shorter turn from here (math.md §7)
                let unit = Quat::checked_unit(qg2.to_array(), "qg2").unwrap();
                assert!(run.goal() == unit || run.goal() == -unit);
                assert!((run.goal() * q.conj()).w >= 0.0);
                // the law of a fresh start from the original Q₀ to the new goal
                let (_, e0) = fit.exec_frame(run.start, unit, Branch::Demo);
                assert_eq!(run.exec.law, fit.law(&e0, &RotationSpec::Free).unwrap());
                for _ in 0..1500 {
                    run.step(DT).unwrap();
                }
                let end = angle_between(run.sample().0, unit);
                assert!(end < SETTLED_ANGLE, "{f:?} {integrator:?}: {end:e}");
            }
        }
    }

    #[test]
    fn a_refused_orientation_step_or_goal_change_changes_nothing() {
        for f in FORMULATIONS {
            let dmp = fitted(f);
            let o = ExecOptions {
                phase_stop: 10.0,
                ..opts(Integrator::Rk4)
            };
            let mut run = dmp
                .start([0.74, 0.51, -0.42, 0.13], [0.72, -0.39, 0.48, -0.31], &o)
                .unwrap();
            for _ in 0..40 {
                run.step_with(DT, None, None, None, Some(&[0.3, -0.2, 0.1]))
                    .unwrap();
            }
            let untouched = run.clone();
            let before = snapshot(&run);
            let zero = [0.0; 4];
            let refused: [(&str, Result<()>); 10] = [
                ("dt = NaN", run.step(f64::NAN)),
                ("an unstable dt", run.step(1e3)),
                (
                    "NaN coupling",
                    run.step_with(DT, None, None, None, Some(&[0.0, f64::NAN, 0.0])),
                ),
                (
                    "short coupling",
                    run.step_with(DT, None, None, None, Some(&[0.0; 2])),
                ),
                ("a zero q", run.step_with(DT, Some(zero), None, None, None)),
                (
                    "NaN omega",
                    run.step_with(DT, None, Some([f64::NAN, 0.0, 0.0]), None, None),
                ),
                (
                    "a zero actual_q",
                    run.step_with(DT, None, None, Some(zero), None),
                ),
                // finite, but J_l⁻¹ω leaves the floating-point range
                (
                    "an overflowing omega",
                    run.step_with(DT, None, Some([f64::MAX; 3]), None, None),
                ),
                ("a zero goal", run.set_goal(zero)),
                ("a NaN goal", run.set_goal([f64::NAN, 0.0, 0.0, 1.0])),
            ];
            for (what, r) in refused {
                assert!(r.is_err(), "{f:?}: {what} was accepted");
            }
            assert_eq!(snapshot(&run), before, "{f:?}");
            assert_eq!(run.exec.law, untouched.exec.law, "{f:?}");
            let mut twin = untouched;
            for _ in 0..30 {
                run.step(DT).unwrap();
                twin.step(DT).unwrap();
                assert_eq!(snapshot(&run), snapshot(&twin), "{f:?}");
            }
        }
    }

    #[test]
    fn feeding_back_the_runners_own_orientation_is_the_open_loop_step() {
        // math.md §11: the own Q, ω and, for phase stopping, the own Q as the robot's
        for f in FORMULATIONS {
            for integrator in [Integrator::Euler, Integrator::Rk4] {
                let o = ExecOptions {
                    phase_stop: 1e3,
                    ..opts(integrator)
                };
                let mut open = dmp_runner(f, &o, Branch::Demo);
                let mut fed = open.clone();
                for k in 0..200 {
                    let (q, w, _) = fed.sample();
                    let q = q.to_array();
                    fed.step_with(DT, Some(q), Some([w.x, w.y, w.z]), Some(q), None)
                        .unwrap();
                    open.step(DT).unwrap();
                    assert_eq!(
                        snapshot(&fed),
                        snapshot(&open),
                        "{f:?} {integrator:?} step {k}"
                    );
                }
            }
        }
    }

    fn dmp_runner(f: Formulation, o: &ExecOptions, branch: Branch) -> OrientationRunner {
        let o = ExecOptions {
            branch,
            ..o.clone()
        };
        fitted(f)
            .start([0.74, 0.51, -0.42, 0.13], [0.72, -0.39, 0.48, -0.31], &o)
            .unwrap()
    }

    #[test]
    fn a_measured_orientation_is_read_on_the_runners_branch() {
        // −Q is Q: fed back, it must give the runner's own e_Q, also beyond half a turn
        for branch in [Branch::Short, Branch::Long] {
            let mut open = dmp_runner(Formulation::Global, &opts(Integrator::Rk4), branch);
            for _ in 0..30 {
                open.step(DT).unwrap();
            }
            let mut fed = open.clone();
            let flipped = (-fed.sample().0).to_array();
            fed.step_with(DT, Some(flipped), None, None, None).unwrap();
            open.step(DT).unwrap();
            let de = (fed.error() - open.error()).norm();
            assert!(de <= CONTINUITY_TOL, "{branch:?}: {de:e}");
            assert_eq!(open.error().norm() > PI, branch == Branch::Long);
        }
    }

    #[test]
    fn a_goal_filter_turns_the_goal_along_the_geodesic() {
        // math.md §11: the goal in use turns toward the commanded one by 1 − e^{−α_g dt/τ}
        // of the remaining angle per step, about a fixed axis
        let (alpha_g, tau) = (5.0, 1.4);
        for f in FORMULATIONS {
            let o = ExecOptions {
                tau: Some(tau),
                goal_filter: Some(alpha_g),
                ..opts(Integrator::Rk4)
            };
            let mut run = dmp_runner(f, &o, Branch::Demo);
            run.step(DT).unwrap();
            let (g0, gc) = (run.current_goal(), Quat::new(0.3, 0.8, -0.1, 0.5));
            let gc = gc.scale(1.0 / gc.norm());
            let mut before = [0.0; 11];
            run.write_state(&mut before);
            run.set_goal(gc.to_array()).unwrap();
            let mut after = [0.0; 11];
            run.write_state(&mut after);
            assert_eq!(before, after, "{f:?}: only the commanded goal changed");
            let rel = gc * g0.conj();
            let axis = quat_log(if rel.w >= 0.0 { rel } else { -rel }).normalize();
            let theta0 = angle_between(gc, g0);
            for k in 1..=300 {
                run.step(DT).unwrap();
                let left = angle_between(gc, run.current_goal());
                let want = theta0 * (-alpha_g * k as f64 * DT / tau).exp();
                assert!(
                    (left - want).abs() <= FILTER_TOL,
                    "{f:?} step {k}: {left} vs {want}"
                );
                let p = gc * run.current_goal().conj();
                let r = quat_log(if p.w >= 0.0 { p } else { -p });
                assert!(
                    (r - axis * r.norm()).norm() <= FILTER_TOL,
                    "{f:?} step {k}: off the geodesic"
                );
            }
        }
    }

    #[test]
    fn the_branch_fixes_the_sign_of_the_goal() {
        // math.md §7: σ makes the scalar part of σQ_g ⊗ Q̄₀ ≥ 0 (short) or ≤ 0 (long)
        let fit = fitted(Formulation::Global).fitted().unwrap().clone();
        assert!(
            fit.initial_error.norm() < PI,
            "the demo turns the short way"
        );
        let q0 = Quat::new(0.74, 0.51, -0.42, 0.13);
        let q0 = q0.scale(1.0 / q0.norm());
        let qg = Quat::new(-0.72, 0.39, -0.48, 0.31);
        let qg = qg.scale(1.0 / qg.norm());
        for (branch, long) in [
            (Branch::Short, false),
            (Branch::Long, true),
            (Branch::Demo, false),
        ] {
            let (goal, e0) = fit.exec_frame(q0, qg, branch);
            assert!(goal == qg || goal == -qg);
            let w = (goal * q0.conj()).w;
            assert!(if long { w <= 0.0 } else { w >= 0.0 }, "{branch:?}");
            assert_eq!(e0.norm() > PI, long, "{branch:?}");
            // Q(0) = exp(−e_Q,0/2) ⊗ Q_g' is the start in the caller's sign
            let back = quat_exp(e0 * -0.5) * goal;
            assert!((back.to_array().iter().zip(q0.to_array()))
                .all(|(a, b)| (a - b).abs() <= START_TOL));
        }
        // Q_g = −Q₀ exactly: no axis for a long way; nothing turns, Q(0) = Q₀
        let (goal, e0) = fit.exec_frame(q0, -q0, Branch::Long);
        assert_eq!((goal, e0), (q0, Vector3::zeros()));
    }
}
