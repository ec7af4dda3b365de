//! Unit-quaternion orientation DMPs (math.md §4, 6, 7), integrated in error coordinates
//! `e_Q = 2 log(Q_g' ⊗ Q̄)`: the 3-D system of `system.rs` with goal 0.

use std::sync::Arc;

use nalgebra::{Vector3, U3};
use rayon::prelude::*;

use crate::closed_loop::Feedback;
use crate::config::{check_positive, check_times, DmpConfig};
use crate::error::{DmpError, Result};
use crate::execution::{
    batch_plan, check_finite_output, check_output_memory, grid, phase_grid, Execution,
};
use crate::formulation::{Law, TargetMap};
use crate::interrupt::Ticker;
use crate::memory;
use crate::options::{Branch, ExecOptions};
use crate::parallel;
use crate::rotation::RotationSpec;
use crate::so3::{demo_error_branch, error_outputs, jl_inv, make_sign_continuous, quat_log, Quat};
use crate::system::{check_fit_memory, fit_system, DemoFrame, State, Trained};

/// Values per sample of an orientation rollout: `quat` (4), `omega`, `omega_dot`, `error` (3
/// each); `t` and `phase` are shared by a batch.
const ORI_VALUES: usize = 13;

/// A fitted orientation system and its demonstration's start, goal and initial error.
#[derive(Clone, Debug, PartialEq)]
pub struct OrientationFit {
    /// The trained 3-D system (in error coordinates).
    pub sys: Arc<Trained<U3>>,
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
    pub fn law(&self, e0: &Vector3<f64>, rotation: &RotationSpec) -> Result<Law<U3>> {
        self.sys.law(
            Vector3::zeros(),
            e0,
            &self.initial_error,
            1.0,
            rotation,
            "orientation",
        )
    }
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
        make_sign_continuous(&mut qs);
        let e = demo_error_branch(&qs, |k| ticker.tick(k))?;
        let e0 = e[0];
        let frame = DemoFrame {
            goal: Vector3::zeros(),
            map: TargetMap {
                scale: e0,
                offset: -e0,
                delta: e0,
            },
            what: "orientation",
        };
        let curve = crate::linalg::Columns::<U3>::from_columns(&e);
        let (sys, warnings) = fit_system(&self.config, t, &curve, None, None, tau_demo, &frame)?;
        self.fit = Some(Arc::new(OrientationFit {
            sys: Arc::new(sys),
            start: qs[0],
            goal: qs[qs.len() - 1],
            initial_error: e0,
        }));
        Ok(warnings)
    }

    /// The output goal `Q_g'` and the execution at its start state from `q0` to `qg`.
    fn prepare(
        &self,
        q0: [f64; 4],
        qg: [f64; 4],
        tau: f64,
        opts: &ExecOptions,
    ) -> Result<(Quat, Quat, Execution<U3>)> {
        let fit = self.require_fit()?;
        let q0 = Quat::checked_unit(q0, "q_start")?;
        let qg = Quat::checked_unit(qg, "q_goal")?;
        let (goal, e0) = fit.exec_frame(q0, qg, opts.branch);
        let law = fit.law(&e0, &opts.rotation)?;
        let exec = Execution::start(
            Arc::clone(&fit.sys),
            law,
            e0,
            opts.initial_velocity,
            tau,
            opts.integrator,
        )?;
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
        dt: f64,
        duration: Option<f64>,
        opts: &ExecOptions,
    ) -> Result<OrientationTrajectory> {
        let fit = self.require_fit()?;
        let (tau, steps) = grid(&fit.sys, dt, duration, opts)?;
        let (_, goal, mut exec) = self.prepare(q0, qg, tau, opts)?;
        let n = steps + 1;
        check_output_memory(1, n, ORI_VALUES, 2)?;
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
        dt: f64,
        duration: Option<f64>,
        opts: &ExecOptions,
    ) -> Result<OrientationTrajectory> {
        self.batch(q0s, qgs, None, dt, duration, opts)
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
        dt: f64,
        duration: Option<f64>,
        opts: &ExecOptions,
    ) -> Result<OrientationTrajectory> {
        self.batch(q0s, qgs, Some(weights), dt, duration, opts)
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
        dt: f64,
        duration: Option<f64>,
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
        let (tau, steps) = grid(&fit.sys, dt, duration, opts)?;
        let n = steps + 1;
        check_output_memory(q0s.len(), n, ORI_VALUES, 2)?;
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
                dmp.prepare(*a, *b, tau, opts)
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
            parallel::run(b.saturating_mul(n), |stop| {
                quat.par_chunks_mut(4 * n)
                    .zip(omega.par_chunks_mut(3 * n))
                    .zip(omega_dot.par_chunks_mut(3 * n))
                    .zip(error.par_chunks_mut(3 * n))
                    .zip(items.par_iter_mut())
                    .enumerate()
                    .try_for_each(|(i, ((((quat, omega), omega_dot), error), (goal, exec)))| {
                        let tick = |k| match k % crate::interrupt::TICK_EVERY {
                            0 => parallel::check(stop),
                            _ => Ok(()),
                        };
                        let goal = *goal;
                        let sink =
                            |k, s: &_| write_sample(s, goal, tau, k, quat, omega, omega_dot, error);
                        match &plan {
                            Some(p) => exec.run_planned(steps, dt, p, tick, sink)?,
                            None => exec.run(steps, dt, tick, sink)?,
                        }
                        let arrays = [(&quat[..], 4), (omega, 3), (omega_dot, 3), (error, 3)];
                        check_finite_output(&arrays, dt)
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
        opts.check_loop(3)?;
        if opts.obstacles.is_some() {
            return Err(DmpError::InvalidInput {
                name: "obstacles",
                reason: "obstacle avoidance steers a position; an orientation DMP has none".into(),
            });
        }
        let (q0, goal, mut exec) = self.prepare(q0, qg, tau, opts)?;
        exec.phase_stop = opts.phase_stop;
        Ok(OrientationRunner {
            fit: Arc::clone(fit),
            exec,
            start: q0,
            goal_now: goal,
            goal,
            rotation: opts.rotation.clone(),
            branch: opts.branch,
            goal_filter: opts.goal_filter,
        })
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
            return self.exec.step(dt);
        }
        self.step_with(dt, None, None, None, None)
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
        let fb = Feedback {
            y: fed.e.as_ref().map(|v| v.as_slice()),
            yd: fed.e_dot.as_ref().map(|v| v.as_slice()),
            stop_error2: fed.angle2,
            coupling,
        };
        self.exec.step_fed(dt, &fb, None)?;
        if let Some(g) = next {
            if let Err(err) = self.change_goal(g) {
                self.exec.undo_step();
                return Err(err);
            }
        }
        Ok(())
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
            crate::config::check_point(&w, 3, "omega")?;
        }
        let actual = actual_q
            .map(|a| Quat::checked_unit(a, "actual_q"))
            .transpose()?;
        if let Some(c) = coupling {
            crate::config::check_point(c, 3, "coupling")?;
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
        if self.goal_now == self.goal || self.goal_now == -self.goal {
            return None;
        }
        let decay = (-alpha_g * dt / self.exec.tau).exp();
        let p = self.goal * self.goal_now.conj();
        let p = if p.w >= 0.0 { p } else { -p };
        Some(crate::so3::quat_exp(quat_log(p) * (1.0 - decay)) * self.goal_now)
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
    /// (math.md §11) only the commanded goal changes. On error nothing changes.
    pub fn set_goal(&mut self, qg: [f64; 4]) -> Result<()> {
        let qg = Quat::checked_unit(qg, "q_goal")?;
        if self.goal_filter.is_some() {
            // refused now if the law of this goal would be
            let (_, e0) = self.fit.exec_frame(self.start, qg, self.branch);
            self.fit.law(&e0, &self.rotation)?;
            self.goal = qg;
            return Ok(());
        }
        self.change_goal(qg)?;
        self.goal = self.goal_now;
        Ok(())
    }

    /// §7's goal change to the unit quaternion `qg`.
    pub(crate) fn change_goal(&mut self, qg: Quat) -> Result<()> {
        let (_, e0) = self.fit.exec_frame(self.start, qg, self.branch);
        let law = self.fit.law(&e0, &self.rotation)?;
        let (q, omega, _) = self.sample();
        let p = qg * q.conj();
        let (goal, p) = if p.w >= 0.0 { (qg, p) } else { (-qg, -p) };
        let e = quat_log(p) * 2.0;
        let z = jl_inv(-e) * omega * -self.exec.tau;
        self.exec.set_law(law, Some((e, z)))?;
        self.goal_now = goal;
        Ok(())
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
