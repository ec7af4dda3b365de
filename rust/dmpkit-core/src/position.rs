//! Position DMPs (SPEC 3, 6, 7): fitting, whole-trajectory rollout, batches and a stepping
//! runner for control loops.

use std::sync::Arc;

use nalgebra::Vector3;
use rayon::prelude::*;

use crate::error::{DmpError, Result};
use crate::formulation::{ExecOptions, Integrator, Law};
use crate::interrupt::Ticker;
use crate::memory;
use crate::parallel;
use crate::rotation::RotationSpec;
use crate::system::{
    check_curve, check_finite_output, check_fit_memory, check_output_memory, check_point,
    check_positive, check_stable, check_step, check_times, fit_system, step_count, DemoFrame,
    DmpConfig, State, Trained,
};
use crate::train::TargetMap;

/// A fitted position system and its demonstration's start and goal.
#[derive(Clone, Debug, PartialEq)]
pub struct PositionFit {
    /// The trained 3-D system.
    pub sys: Trained,
    /// y₀,d.
    pub start: Vector3<f64>,
    /// g_d.
    pub goal: Vector3<f64>,
}

impl PositionFit {
    /// The law of SPEC 3 for a new start and goal, fixed at the start of an execution (SPEC 7).
    pub fn law(
        &self,
        start: &Vector3<f64>,
        goal: &Vector3<f64>,
        rotation: &RotationSpec,
    ) -> Result<Law> {
        let (new, demo) = (goal - start, self.goal - self.start);
        self.sys.law(*goal, new, demo, -1.0, rotation, "position")
    }
}

/// Values per sample of a position rollout: `pos`, `vel`, `acc` (3 each); `t` and `phase`
/// are shared by a batch.
const POS_VALUES: usize = 9;

/// A position trajectory, samples `k = 0..=K` at `t_k = k·dt`; 3-vectors flattened row-major.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct PositionTrajectory {
    /// `t_k`, length `K + 1`.
    pub t: Vec<f64>,
    /// `y_k`, length `3(K + 1)`.
    pub pos: Vec<f64>,
    /// `z_k/τ`.
    pub vel: Vec<f64>,
    /// `r_k/τ²`.
    pub acc: Vec<f64>,
    /// `x_k`, length `K + 1`.
    pub phase: Vec<f64>,
}

/// Writes one position sample into row `k` of flat output slices.
#[inline]
pub(crate) fn write_sample(
    s: &State,
    tau: f64,
    k: usize,
    pos: &mut [f64],
    vel: &mut [f64],
    acc: &mut [f64],
) {
    let i = 3 * k;
    let inv_tau2 = 1.0 / (tau * tau);
    for j in 0..3 {
        pos[i + j] = s.y[j];
        vel[i + j] = s.z[j] / tau;
        acc[i + j] = s.r[j] * inv_tau2;
    }
}

/// A position DMP (SPEC 3): configure, fit a demonstration, execute to new starts and goals.
#[derive(Clone, Debug)]
pub struct PositionDmp {
    config: DmpConfig,
    fit: Option<Arc<PositionFit>>,
}

impl PositionDmp {
    /// An unfitted DMP.
    pub fn new(config: DmpConfig) -> Self {
        PositionDmp { config, fit: None }
    }

    /// Its parameters.
    pub fn config(&self) -> &DmpConfig {
        &self.config
    }

    /// The fitted system, if any.
    pub fn fitted(&self) -> Option<&PositionFit> {
        self.fit.as_deref()
    }

    /// A fitted DMP from saved parts (persistence).
    pub fn from_fit(config: DmpConfig, fit: PositionFit) -> Self {
        PositionDmp {
            config,
            fit: Some(Arc::new(fit)),
        }
    }

    pub(crate) fn require_fit(&self) -> Result<&Arc<PositionFit>> {
        self.fit.as_ref().ok_or(DmpError::NotFitted {
            what: "position DMP",
        })
    }

    /// Fits the demonstration `t_k, y_k` (SPEC 6); optional `ẏ`, `ÿ` replace the numerical
    /// derivatives. Returns warnings (e.g. `original` amplifying a small coordinate).
    pub fn fit(
        &mut self,
        t: &[f64],
        y: &[Vector3<f64>],
        y_dot: Option<&[Vector3<f64>]>,
        y_ddot: Option<&[Vector3<f64>]>,
        tau_demo: Option<f64>,
    ) -> Result<Vec<String>> {
        check_fit_memory(&self.config, t.len(), 1)?;
        check_times(t)?;
        check_curve(y, t.len(), "y")?;
        if let Some(v) = y_dot {
            check_curve(v, t.len(), "y_dot")?;
        }
        if let Some(v) = y_ddot {
            check_curve(v, t.len(), "y_ddot")?;
        }
        let (start, goal) = (y[0], y[y.len() - 1]);
        let delta = goal - start;
        let frame = DemoFrame {
            goal,
            map: TargetMap {
                scale: delta,
                offset: delta,
                delta,
            },
            what: "position",
        };
        let (sys, warnings) = fit_system(&self.config, t, y, y_dot, y_ddot, tau_demo, &frame)?;
        self.fit = Some(Arc::new(PositionFit { sys, start, goal }));
        Ok(warnings)
    }

    /// τ and the number of steps of an execution (SPEC 7 time grid).
    pub(crate) fn grid(
        &self,
        fit: &PositionFit,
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

    /// The whole trajectory from `start` to `goal` (SPEC 7), `K + 1` samples.
    pub fn rollout(
        &self,
        start: &Vector3<f64>,
        goal: &Vector3<f64>,
        dt: f64,
        duration: Option<f64>,
        opts: &ExecOptions,
    ) -> Result<PositionTrajectory> {
        let fit = self.require_fit()?;
        check_point(start, "start")?;
        check_point(goal, "goal")?;
        let (tau, steps) = self.grid(fit, dt, duration, opts)?;
        let law = fit.law(start, goal, &opts.rotation)?;
        let n = steps + 1;
        check_output_memory(1, n, POS_VALUES, 2)?;
        let mut out = PositionTrajectory {
            t: memory::time_grid(n, dt)?,
            pos: memory::zeros(3 * n)?,
            vel: memory::zeros(3 * n)?,
            acc: memory::zeros(3 * n)?,
            phase: memory::zeros(n)?,
        };
        let s0 = fit.sys.initial_state(&law, *start, opts.initial_velocity);
        let PositionTrajectory {
            pos,
            vel,
            acc,
            phase,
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
                write_sample(s, tau, k, pos, vel, acc);
                phase[k] = s.x;
            },
        )?;
        check_finite_output(&[(pos, 3), (vel, 3), (acc, 3)], dt)?;
        Ok(out)
    }

    /// Many rollouts at once, in parallel on all cores (rayon). Returns `t`, `phase` (shared)
    /// and `pos`, `vel`, `acc` flattened as `(B, K + 1, 3)`.
    pub fn rollout_batch(
        &self,
        starts: &[Vector3<f64>],
        goals: &[Vector3<f64>],
        dt: f64,
        duration: Option<f64>,
        opts: &ExecOptions,
    ) -> Result<PositionTrajectory> {
        let fit = self.require_fit()?;
        if starts.len() != goals.len() {
            return Err(DmpError::InvalidInput {
                name: "goals",
                reason: format!(
                    "{} starts but {} goals; give one goal per start",
                    starts.len(),
                    goals.len()
                ),
            });
        }
        let (tau, steps) = self.grid(fit, dt, duration, opts)?;
        let n = steps + 1;
        check_output_memory(starts.len(), n, POS_VALUES, 2)?;
        // Laws first, serially: a bad item is reported by index before any work starts.
        let mut laws: Vec<Law> = memory::with_capacity(starts.len())?;
        let items = starts.iter().zip(goals).enumerate().map(|(i, (s, g))| {
            check_point(s, "starts")
                .and_then(|_| check_point(g, "goals"))
                .and_then(|_| fit.law(s, g, &opts.rotation))
                .map_err(|e| DmpError::InvalidInput {
                    name: "starts/goals",
                    reason: format!("item {i}: {e}"),
                })
        });
        for law in items {
            laws.push(law?);
        }
        let b = starts.len();
        let mut out = PositionTrajectory {
            t: memory::time_grid(n, dt)?,
            pos: memory::zeros(3 * n * b)?,
            vel: memory::zeros(3 * n * b)?,
            acc: memory::zeros(3 * n * b)?,
            phase: memory::zeros(n)?,
        };
        // The phase does not depend on the item: the same recurrence as `Trained::step`.
        let decay = crate::basis::phase_decay(fit.sys.alpha_x, dt, tau);
        let mut x = 1.0;
        for p in out.phase.iter_mut() {
            *p = x;
            x = crate::basis::decay_phase(x, decay);
        }
        let chunk = 3 * n;
        let PositionTrajectory { pos, vel, acc, .. } = &mut out;
        parallel::run(b.saturating_mul(n), |stop| {
            pos.par_chunks_mut(chunk)
                .zip(vel.par_chunks_mut(chunk))
                .zip(acc.par_chunks_mut(chunk))
                .zip(laws.par_iter().zip(starts.par_iter()))
                .enumerate()
                .try_for_each(|(i, (((pos, vel), acc), (law, start)))| {
                    let s0 = fit.sys.initial_state(law, *start, opts.initial_velocity);
                    fit.sys.integrate(
                        law,
                        opts.integrator,
                        s0,
                        dt,
                        tau,
                        steps,
                        |k| match k % crate::interrupt::TICK_EVERY {
                            0 => parallel::check(stop),
                            _ => Ok(()),
                        },
                        |k, s| write_sample(s, tau, k, pos, vel, acc),
                    )?;
                    check_finite_output(&[(pos, 3), (vel, 3), (acc, 3)], dt)
                        .map_err(|e| DmpError::NotFinite(format!("item {i}: {e}")))
                })
        })??;
        Ok(out)
    }

    /// A runner at the start state, for stepping inside a control loop (SPEC 7).
    pub fn start(
        &self,
        start: &Vector3<f64>,
        goal: &Vector3<f64>,
        opts: &ExecOptions,
    ) -> Result<PositionRunner> {
        let fit = self.require_fit()?;
        check_point(start, "start")?;
        check_point(goal, "goal")?;
        let tau = opts.tau.unwrap_or(fit.sys.tau_demo);
        check_positive("tau", tau)?;
        let law = fit.law(start, goal, &opts.rotation)?;
        let state = fit
            .sys
            .checked_initial_state(&law, *start, opts.initial_velocity)?;
        Ok(PositionRunner {
            fit: Arc::clone(fit),
            law,
            state,
            start: *start,
            goal: *goal,
            tau,
            integrator: opts.integrator,
            rotation: opts.rotation,
            time: 0.0,
            checked_dt: f64::NAN,
        })
    }
}

/// A position DMP being executed step by step. `step` does not allocate.
#[derive(Clone, Debug)]
pub struct PositionRunner {
    pub(crate) fit: Arc<PositionFit>,
    pub(crate) law: Law,
    pub(crate) state: State,
    pub(crate) start: Vector3<f64>,
    pub(crate) goal: Vector3<f64>,
    pub(crate) tau: f64,
    pub(crate) integrator: Integrator,
    pub(crate) rotation: RotationSpec,
    pub(crate) time: f64,
    /// The last step size found stable (NaN before the first step).
    pub(crate) checked_dt: f64,
}

impl PositionRunner {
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

    /// Changes the goal (SPEC 7): the law is recomputed from the original start and the new
    /// goal; position and velocity stay continuous. On error nothing changes.
    pub fn set_goal(&mut self, goal: &Vector3<f64>) -> Result<()> {
        check_point(goal, "goal")?;
        let law = self.fit.law(&self.start, goal, &self.rotation)?;
        let mut state = self.state;
        self.fit.sys.refresh(&law, &mut state);
        if !state.is_finite() {
            return Err(crate::system::overflow_at_goal());
        }
        self.law = law;
        self.goal = *goal;
        self.state = state;
        Ok(())
    }

    /// Current position.
    pub fn pos(&self) -> Vector3<f64> {
        self.state.y
    }
    /// Current velocity `z/τ`.
    pub fn vel(&self) -> Vector3<f64> {
        self.state.z / self.tau
    }
    /// Current acceleration `τż/τ²`.
    pub fn acc(&self) -> Vector3<f64> {
        // the same expression as the rollout's `write_sample`, so both agree bit for bit
        self.state.r * (1.0 / (self.tau * self.tau))
    }
    /// Current phase.
    pub fn phase(&self) -> f64 {
        self.state.x
    }
    /// Time since the start.
    pub fn time(&self) -> f64 {
        self.time
    }
    /// Current goal.
    pub fn goal(&self) -> Vector3<f64> {
        self.goal
    }
    /// Temporal scaling τ.
    pub fn tau(&self) -> f64 {
        self.tau
    }

    /// Writes `pos, vel, acc, phase` into `out[0..10]`.
    #[inline]
    pub fn write_state(&self, out: &mut [f64; 10]) {
        let (v, a) = (self.vel(), self.acc());
        out[..3].copy_from_slice(self.state.y.as_slice());
        out[3..6].copy_from_slice(v.as_slice());
        out[6..9].copy_from_slice(a.as_slice());
        out[9] = self.state.x;
    }
}
