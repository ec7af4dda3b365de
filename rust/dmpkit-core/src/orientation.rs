//! Unit-quaternion orientation DMPs (SPEC 4, 6, 7), integrated in error coordinates
//! `e_Q = 2 log(Q_g' ⊗ Q̄)`: the system of `system.rs` with goal 0.

use std::sync::Arc;

use nalgebra::Vector3;
use rayon::prelude::*;

use crate::error::{DmpError, Result};
use crate::formulation::{Branch, ExecOptions, Integrator, Law};
use crate::interrupt::Ticker;
use crate::memory;
use crate::parallel;
use crate::rotation::RotationSpec;
use crate::so3::{demo_error_branch, error_outputs, jl_inv, make_sign_continuous, quat_log, Quat};
use crate::system::{
    check_finite_output, check_fit_memory, check_output_memory, check_positive, check_stable,
    check_step, check_times, fit_system, step_count, DemoFrame, DmpConfig, State, Trained,
};

/// Values per sample of an orientation rollout: `quat` (4), `omega`, `omega_dot`, `error` (3
/// each); `t` and `phase` are shared by a batch.
const ORI_VALUES: usize = 13;
use crate::train::TargetMap;

/// A fitted orientation system and its demonstration's start, goal and initial error.
#[derive(Clone, Debug, PartialEq)]
pub struct OrientationFit {
    /// The trained 3-D system (in error coordinates).
    pub sys: Trained,
    /// Q₀,d (normalised, the first sample of the sign-continuous demo).
    pub start: Quat,
    /// Q_g,d (the last sample of the sign-continuous demo).
    pub goal: Quat,
    /// e_Q,0,d on the demo's continuous branch.
    pub initial_error: Vector3<f64>,
}

impl OrientationFit {
    /// SPEC 7 "Orientation sign and branch": `Q_g' = σQ_g` and `e_Q,0 = 2 log(Q_g' ⊗ Q̄₀)`.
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

    /// The law of SPEC 4 for an initial error `e_Q,0`, fixed at the start (SPEC 7).
    pub fn law(&self, e0: &Vector3<f64>, rotation: &RotationSpec) -> Result<Law> {
        let zero = Vector3::zeros();
        self.sys
            .law(zero, *e0, self.initial_error, 1.0, rotation, "orientation")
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

/// The outputs of SPEC 7 for one state: `Q = exp(−e/2) ⊗ Q_g'`, `ω`, `ω̇` with `φ = −e`.
#[inline]
pub fn orientation_sample(s: &State, goal: Quat, tau: f64) -> (Quat, Vector3<f64>, Vector3<f64>) {
    let (rel, w, wd) = error_outputs(s.y, s.z / tau, s.r / (tau * tau));
    (rel * goal, w, wd)
}

#[inline]
#[allow(clippy::too_many_arguments)]
pub(crate) fn write_sample(
    s: &State,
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

/// An orientation DMP (SPEC 4).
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

    fn require_fit(&self) -> Result<&Arc<OrientationFit>> {
        self.fit.as_ref().ok_or(DmpError::NotFitted {
            what: "orientation DMP",
        })
    }

    /// Fits `t_k, Q_k` (SPEC 6): normalises, makes the demo sign-continuous, builds `e_k` on its
    /// continuous branch and trains on it. Sign flips in the input are handled, not refused.
    pub fn fit(&mut self, t: &[f64], q: &[[f64; 4]], tau_demo: Option<f64>) -> Result<Vec<String>> {
        check_fit_memory(&self.config, t.len(), 1)?;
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
        let mut qs = Vec::with_capacity(q.len());
        for (k, a) in q.iter().enumerate() {
            qs.push(
                Quat::checked_unit(*a, "q").map_err(|e| DmpError::InvalidInput {
                    name: "q",
                    reason: format!("sample {k}: {e}"),
                })?,
            );
        }
        make_sign_continuous(&mut qs);
        let e = demo_error_branch(&qs);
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
        let (sys, warnings) = fit_system(&self.config, t, &e, None, None, tau_demo, &frame)?;
        self.fit = Some(Arc::new(OrientationFit {
            sys,
            start: qs[0],
            goal: qs[qs.len() - 1],
            initial_error: e0,
        }));
        Ok(warnings)
    }

    fn grid(
        fit: &OrientationFit,
        dt: f64,
        duration: Option<f64>,
        opts: &ExecOptions,
    ) -> Result<(f64, usize)> {
        let tau = opts.tau.unwrap_or(fit.sys.tau_demo);
        check_positive("tau", tau)?;
        let duration = duration.unwrap_or(fit.sys.duration_demo * tau / fit.sys.tau_demo);
        let steps = step_count(duration, dt)?;
        check_stable(fit.sys.gains, opts.integrator, dt, tau)?;
        Ok((tau, steps))
    }

    fn prepare(
        &self,
        q0: [f64; 4],
        qg: [f64; 4],
        opts: &ExecOptions,
    ) -> Result<(Quat, Quat, Law, State)> {
        let fit = self.require_fit()?;
        let q0 = Quat::checked_unit(q0, "q_start")?;
        let qg = Quat::checked_unit(qg, "q_goal")?;
        let (goal, e0) = fit.exec_frame(q0, qg, opts.branch);
        let law = fit.law(&e0, &opts.rotation)?;
        let s0 = fit
            .sys
            .checked_initial_state(&law, e0, opts.initial_velocity)?;
        Ok((q0, goal, law, s0))
    }

    /// The whole trajectory from `q0` to `qg` (SPEC 7).
    pub fn rollout(
        &self,
        q0: [f64; 4],
        qg: [f64; 4],
        dt: f64,
        duration: Option<f64>,
        opts: &ExecOptions,
    ) -> Result<OrientationTrajectory> {
        let fit = self.require_fit()?;
        let (tau, steps) = Self::grid(fit, dt, duration, opts)?;
        let (_, goal, law, s0) = self.prepare(q0, qg, opts)?;
        let n = steps + 1;
        check_output_memory(1, n, ORI_VALUES, 2)?;
        let mut out = OrientationTrajectory {
            t: memory::time_grid(n, dt)?,
            quat: memory::zeros(4 * n)?,
            omega: memory::zeros(3 * n)?,
            omega_dot: memory::zeros(3 * n)?,
            phase: memory::zeros(n)?,
            error: memory::zeros(3 * n)?,
        };
        let OrientationTrajectory {
            quat,
            omega,
            omega_dot,
            phase,
            error,
            ..
        } = &mut out;
        let mut ticker = Ticker::new();
        fit.sys.integrate(
            &law,
            opts.integrator,
            s0,
            dt,
            tau,
            steps,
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
    pub fn rollout_batch(
        &self,
        q0s: &[[f64; 4]],
        qgs: &[[f64; 4]],
        dt: f64,
        duration: Option<f64>,
        opts: &ExecOptions,
    ) -> Result<OrientationTrajectory> {
        let fit = self.require_fit()?;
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
        let (tau, steps) = Self::grid(fit, dt, duration, opts)?;
        let n = steps + 1;
        check_output_memory(q0s.len(), n, ORI_VALUES, 2)?;
        let mut items: Vec<(Quat, Law, State)> = memory::with_capacity(q0s.len())?;
        let prepared = q0s.iter().zip(qgs).enumerate().map(|(i, (a, b))| {
            self.prepare(*a, *b, opts)
                .map(|(_, g, l, s)| (g, l, s))
                .map_err(|e| DmpError::InvalidInput {
                    name: "q_starts/q_goals",
                    reason: format!("item {i}: {e}"),
                })
        });
        for item in prepared {
            items.push(item?);
        }
        let b = items.len();
        let mut out = OrientationTrajectory {
            t: memory::time_grid(n, dt)?,
            quat: memory::zeros(4 * n * b)?,
            omega: memory::zeros(3 * n * b)?,
            omega_dot: memory::zeros(3 * n * b)?,
            phase: memory::zeros(n)?,
            error: memory::zeros(3 * n * b)?,
        };
        let decay = crate::basis::phase_decay(fit.sys.alpha_x, dt, tau);
        let mut x = 1.0;
        for p in out.phase.iter_mut() {
            *p = x;
            x = crate::basis::decay_phase(x, decay);
        }
        let OrientationTrajectory {
            quat,
            omega,
            omega_dot,
            error,
            ..
        } = &mut out;
        parallel::run(b.saturating_mul(n), |stop| {
            quat.par_chunks_mut(4 * n)
                .zip(omega.par_chunks_mut(3 * n))
                .zip(omega_dot.par_chunks_mut(3 * n))
                .zip(error.par_chunks_mut(3 * n))
                .zip(items.par_iter())
                .enumerate()
                .try_for_each(
                    |(i, ((((quat, omega), omega_dot), error), (goal, law, s0)))| {
                        fit.sys.integrate(
                            law,
                            opts.integrator,
                            *s0,
                            dt,
                            tau,
                            steps,
                            |k| match k % crate::interrupt::TICK_EVERY {
                                0 => parallel::check(stop),
                                _ => Ok(()),
                            },
                            |k, s| write_sample(s, *goal, tau, k, quat, omega, omega_dot, error),
                        )?;
                        let arrays = [(&quat[..], 4), (omega, 3), (omega_dot, 3), (error, 3)];
                        check_finite_output(&arrays, dt)
                            .map_err(|e| DmpError::NotFinite(format!("item {i}: {e}")))
                    },
                )
        })??;
        Ok(out)
    }

    /// A runner at the start state (SPEC 7).
    pub fn start(
        &self,
        q0: [f64; 4],
        qg: [f64; 4],
        opts: &ExecOptions,
    ) -> Result<OrientationRunner> {
        let fit = self.require_fit()?;
        let tau = opts.tau.unwrap_or(fit.sys.tau_demo);
        check_positive("tau", tau)?;
        let (q0, goal, law, state) = self.prepare(q0, qg, opts)?;
        Ok(OrientationRunner {
            fit: Arc::clone(fit),
            law,
            state,
            start: q0,
            goal,
            tau,
            integrator: opts.integrator,
            rotation: opts.rotation,
            branch: opts.branch,
            time: 0.0,
            checked_dt: f64::NAN,
        })
    }
}

/// An orientation DMP being executed step by step. `step` does not allocate.
#[derive(Clone, Debug)]
pub struct OrientationRunner {
    pub(crate) fit: Arc<OrientationFit>,
    pub(crate) law: Law,
    pub(crate) state: State,
    pub(crate) start: Quat,
    pub(crate) goal: Quat,
    pub(crate) tau: f64,
    pub(crate) integrator: Integrator,
    pub(crate) rotation: RotationSpec,
    pub(crate) branch: Branch,
    pub(crate) time: f64,
    /// The last step size found stable (NaN before the first step).
    pub(crate) checked_dt: f64,
}

impl OrientationRunner {
    /// Checks `dt` (> 0 and a stable step, see [`check_stable`]) unless it is the step size
    /// already checked: a control loop with a fixed period pays one comparison per step.
    #[inline]
    pub(crate) fn check_dt(&mut self, dt: f64) -> Result<()> {
        let sys = &self.fit.sys;
        check_step(
            &mut self.checked_dt,
            sys.gains,
            self.integrator,
            dt,
            self.tau,
        )
    }

    /// Advances by `dt > 0` seconds. On error (a bad `dt`, or a step that would overflow)
    /// the state is unchanged.
    #[inline]
    pub fn step(&mut self, dt: f64) -> Result<()> {
        self.check_dt(dt)?;
        self.fit
            .sys
            .step_checked(&self.law, self.integrator, &mut self.state, dt, self.tau)?;
        self.time += dt;
        Ok(())
    }

    /// Changes the goal with `Q` and `ω` continuous (SPEC 7 "Goal change"); the law is
    /// recomputed as a fresh start from the original `Q₀` to the new goal. On error nothing
    /// changes.
    pub fn set_goal(&mut self, qg: [f64; 4]) -> Result<()> {
        let qg = Quat::checked_unit(qg, "q_goal")?;
        let (_, e0) = self.fit.exec_frame(self.start, qg, self.branch);
        let law = self.fit.law(&e0, &self.rotation)?;
        let (q, omega, _) = self.sample();
        let p = qg * q.conj();
        let (goal, p) = if p.w >= 0.0 { (qg, p) } else { (-qg, -p) };
        let e = quat_log(p) * 2.0;
        let mut state = self.state;
        state.y = e;
        state.z = jl_inv(-e) * omega * -self.tau;
        self.fit.sys.refresh(&law, &mut state);
        if !state.is_finite() {
            return Err(crate::system::overflow_at_goal());
        }
        self.law = law;
        self.goal = goal;
        self.state = state;
        Ok(())
    }

    /// Current `(Q, ω, ω̇)`.
    pub fn sample(&self) -> (Quat, Vector3<f64>, Vector3<f64>) {
        orientation_sample(&self.state, self.goal, self.tau)
    }
    /// Current orientation error `e_Q`.
    pub fn error(&self) -> Vector3<f64> {
        self.state.y
    }
    /// Current phase.
    pub fn phase(&self) -> f64 {
        self.state.x
    }
    /// Time since the start.
    pub fn time(&self) -> f64 {
        self.time
    }
    /// The goal in the sign used for the output (`Q_g'`).
    pub fn goal(&self) -> Quat {
        self.goal
    }
    /// Temporal scaling τ.
    pub fn tau(&self) -> f64 {
        self.tau
    }

    /// Writes `quat, omega, omega_dot, phase` into `out[0..11]`.
    #[inline]
    pub fn write_state(&self, out: &mut [f64; 11]) {
        let (q, w, wd) = self.sample();
        out[..4].copy_from_slice(&q.to_array());
        out[4..7].copy_from_slice(w.as_slice());
        out[7..10].copy_from_slice(wd.as_slice());
        out[10] = self.state.x;
    }
}
