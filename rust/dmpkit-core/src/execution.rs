//! One execution of a fitted system (math.md §7): the state a runner steps and a rollout samples,
//! shared by every kind of DMP, with its time grid, phase grid and the checks of its results.

use std::sync::Arc;

use nalgebra::Dim;

use crate::basis::{decay_phase, phase_decay};
use crate::config::check_positive;
use crate::constants::MAX_ROLLOUT_SAMPLES;
use crate::error::{show, DmpError, Result};
use crate::formulation::Law;
use crate::linalg::{Alloc, DefaultAllocator, Vector};
use crate::options::{ExecOptions, InitialVelocity, Integrator};
use crate::stability::{check_stable, check_step};
use crate::system::{overflow_at_goal, Scratch, State, StepPlan, Trained};

/// A system being executed: its law (fixed at the start, math.md §7), its state and the work space
/// of a step. `step` does not allocate.
#[derive(Clone, Debug)]
pub struct Execution<D: Dim>
where
    DefaultAllocator: Alloc<D>,
{
    pub(crate) sys: Arc<Trained<D>>,
    pub(crate) law: Law<D>,
    pub(crate) state: State<D>,
    pub(crate) scratch: Scratch<D>,
    pub(crate) saved: State<D>,
    /// The coupling before the current step (restored with `saved` when a step is refused).
    pub(crate) saved_coupling: Vector<D>,
    pub(crate) saved_coupled: bool,
    pub(crate) saved_time: f64,
    /// Phase stopping gain `α_px` (math.md §11; 0: off).
    pub(crate) phase_stop: f64,
    pub(crate) tau: f64,
    pub(crate) integrator: Integrator,
    pub(crate) time: f64,
    /// The last step size found stable (NaN before the first step).
    checked_dt: f64,
}

impl<D: Dim> Execution<D>
where
    DefaultAllocator: Alloc<D>,
{
    /// The start state (math.md §7) for law `law` from `y0`; refused when it is not finite.
    pub(crate) fn start(
        sys: Arc<Trained<D>>,
        law: Law<D>,
        y0: Vector<D>,
        rule: InitialVelocity,
        tau: f64,
        integrator: Integrator,
    ) -> Result<Self> {
        let state = sys.checked_initial_state(&law, y0, rule)?;
        Ok(Execution {
            scratch: Scratch::new(sys.dim()),
            saved_coupling: crate::linalg::zeros(sys.dim()),
            saved_coupled: false,
            saved_time: 0.0,
            phase_stop: 0.0,
            saved: state.clone(),
            sys,
            law,
            state,
            tau,
            integrator,
            time: 0.0,
            checked_dt: f64::NAN,
        })
    }

    /// Checks `dt` (> 0 and a stable step, see [`check_stable`]) unless it is the step size
    /// already checked: a control loop with a fixed period pays one comparison per step.
    #[inline]
    pub(crate) fn check_dt(&mut self, dt: f64) -> Result<()> {
        check_step(
            &mut self.checked_dt,
            self.sys.gains,
            self.integrator,
            dt,
            self.tau,
        )
    }

    /// Advances by `dt > 0` seconds. On error (a bad `dt`, or a step that would overflow) the
    /// state is unchanged.
    #[inline]
    pub(crate) fn step(&mut self, dt: f64) -> Result<()> {
        self.check_dt(dt)?;
        let Execution {
            sys,
            law,
            state,
            scratch,
            saved,
            ..
        } = self;
        sys.step_checked(law, self.integrator, state, scratch, saved, dt, self.tau)?;
        self.time += dt;
        Ok(())
    }

    /// Replaces the law (a goal change) and, optionally, the state's `(y, z)`; the cached
    /// right-hand side is recomputed. Refused, with nothing changed, when the new state would not
    /// be finite.
    pub(crate) fn set_law(
        &mut self,
        law: Law<D>,
        yz: Option<(Vector<D>, Vector<D>)>,
    ) -> Result<()> {
        let mut state = self.state.clone();
        if let Some((y, z)) = yz {
            state.y = y;
            state.z = z;
        }
        self.sys.refresh_coupled(&law, &mut state, &self.scratch);
        if !state.is_finite() {
            return Err(overflow_at_goal());
        }
        self.law = law;
        self.state = state;
        Ok(())
    }

    /// Exchanges the law in use with `law` (a goal filter's next law) and recomputes the cached
    /// right-hand side, without allocating. Refused, with the law and state as they were, when
    /// the state would not be finite under the new law.
    pub(crate) fn swap_law(&mut self, law: &mut Law<D>) -> Result<()> {
        std::mem::swap(&mut self.law, law);
        self.sys
            .refresh_coupled(&self.law, &mut self.state, &self.scratch);
        if self.state.is_finite() {
            return Ok(());
        }
        std::mem::swap(&mut self.law, law);
        self.sys
            .refresh_coupled(&self.law, &mut self.state, &self.scratch);
        Err(overflow_at_goal())
    }

    /// Samples `k = 0..=steps` of the execution from its current state, calling `sink(k, state)`
    /// for each and `check(k)` before each step (an interruption).
    pub(crate) fn run(
        &mut self,
        steps: usize,
        dt: f64,
        mut check: impl FnMut(usize) -> Result<()>,
        mut sink: impl FnMut(usize, &State<D>),
    ) -> Result<()> {
        let factors = self.sys.decay_factors(dt, self.tau);
        for k in 0..=steps {
            sink(k, &self.state);
            if k < steps {
                check(k)?;
                let Execution {
                    sys,
                    law,
                    state,
                    scratch,
                    ..
                } = self;
                sys.step_decaying(law, self.integrator, state, scratch, dt, self.tau, factors);
                self.time += dt;
            }
        }
        Ok(())
    }

    /// [`Execution::run`] with the obstacles' coupling in every step (math.md §11), sample `k`
    /// as a runner stepped with the same obstacles reports it.
    pub(crate) fn run_coupled(
        &mut self,
        steps: usize,
        dt: f64,
        obstacles: &crate::closed_loop::Obstacles,
        mut check: impl FnMut(usize) -> Result<()>,
        mut sink: impl FnMut(usize, &State<D>),
    ) -> Result<()> {
        let fb = crate::closed_loop::Feedback::default();
        for k in 0..=steps {
            sink(k, &self.state);
            if k < steps {
                check(k)?;
                self.step_fed(dt, &fb, Some(obstacles))?;
            }
        }
        Ok(())
    }

    /// [`Execution::run`] with the phases and kernel activations of `plan` (built by
    /// [`Trained::step_plan`](crate::system::Trained::step_plan) for this τ, `dt` and
    /// integrator from the start state): the same samples bit for bit.
    pub(crate) fn run_planned(
        &mut self,
        steps: usize,
        dt: f64,
        plan: &StepPlan,
        mut check: impl FnMut(usize) -> Result<()>,
        mut sink: impl FnMut(usize, &State<D>),
    ) -> Result<()> {
        let h = dt / self.tau;
        for k in 0..=steps {
            sink(k, &self.state);
            if k < steps {
                check(k)?;
                let Execution {
                    sys,
                    law,
                    state,
                    scratch,
                    ..
                } = self;
                sys.step_planned(law, self.integrator, state, scratch, plan, k, h);
                self.time += dt;
            }
        }
        Ok(())
    }

    /// Current velocity `z/τ` into `out`.
    pub(crate) fn vel_into(&self, out: &mut [f64]) {
        for (o, z) in out.iter_mut().zip(self.state.z.iter()) {
            *o = z / self.tau;
        }
    }

    /// Current acceleration `τż/τ²` into `out` (the expression of the rollout's samples, so the
    /// two agree bit for bit).
    pub(crate) fn acc_into(&self, out: &mut [f64]) {
        let inv = 1.0 / (self.tau * self.tau);
        for (o, r) in out.iter_mut().zip(self.state.r.iter()) {
            *o = r * inv;
        }
    }
}

/// Writes `y`, `z/τ`, `r/τ²` of one state into row `k` of flat `(K + 1, D)` outputs.
#[inline]
pub(crate) fn write_point<D: Dim>(
    s: &State<D>,
    tau: f64,
    k: usize,
    pos: &mut [f64],
    vel: &mut [f64],
    acc: &mut [f64],
) where
    DefaultAllocator: Alloc<D>,
{
    let d = s.y.len();
    let i = d * k;
    let inv_tau2 = 1.0 / (tau * tau);
    for j in 0..d {
        pos[i + j] = s.y[j];
        vel[i + j] = s.z[j] / tau;
        acc[i + j] = s.r[j] * inv_tau2;
    }
}

/// The largest shared activation plan a batch builds (bytes; [`StepPlan::bytes`]): beyond it
/// (very long rollouts) each item walks the kernels itself.
const PLAN_MAX_BYTES: u128 = 64 << 20;

/// The activation plan a batch of `items` executions from the start shares, when it pays:
/// two items or more, and a plan of at most [`PLAN_MAX_BYTES`].
///
/// # Errors
/// `TooLarge` / `OutOfMemory` from the plan's buffers.
pub(crate) fn batch_plan<D: Dim>(
    sys: &Trained<D>,
    items: usize,
    steps: usize,
    dt: f64,
    tau: f64,
    integrator: Integrator,
) -> Result<Option<StepPlan>>
where
    DefaultAllocator: Alloc<D>,
{
    if items < 2 || StepPlan::bytes(steps, sys.basis.len(), integrator) > PLAN_MAX_BYTES {
        return Ok(None);
    }
    sys.step_plan(steps, dt, tau, integrator).map(Some)
}

/// τ and the number of steps of an execution (math.md §7 time grid), with its step checked stable.
pub(crate) fn grid<D: Dim>(
    sys: &Trained<D>,
    dt: f64,
    duration: Option<f64>,
    opts: &ExecOptions,
) -> Result<(f64, usize)>
where
    DefaultAllocator: Alloc<D>,
{
    let tau = opts.tau_or(sys.tau_demo)?;
    let duration = duration.unwrap_or(sys.duration_demo * tau / sys.tau_demo);
    let steps = step_count(duration, dt)?;
    check_stable(sys.gains, opts.integrator, dt, tau)?;
    Ok((tau, steps))
}

/// `K = floor(duration/dt + 0.5)` (math.md §7 "Time grid"; half rounds up), bounded.
pub fn step_count(duration: f64, dt: f64) -> Result<usize> {
    check_positive("dt", dt)?;
    check_positive("duration", duration)?;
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

/// The phases `x_k` of a rollout's `n` samples: the recurrence of a step (so that a batch's
/// shared phase equals each item's).
pub(crate) fn phase_grid(alpha_x: f64, dt: f64, tau: f64, n: usize) -> Result<Vec<f64>> {
    let decay = phase_decay(alpha_x, dt, tau);
    let mut out = crate::memory::with_capacity(n)?;
    let mut x = 1.0;
    for _ in 0..n {
        out.push(x);
        x = decay_phase(x, decay);
    }
    Ok(out)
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
        let fit = (crate::memory::memory_limit() as u128
            / crate::memory::f64_bytes(per_rollout.max(1)))
        .max(1);
        crate::memory::check(
            bytes,
            || format!("a batch of {items} rollouts of {samples} samples"),
            &format!("split the batch into chunks of at most {fit} items, or use a larger dt"),
        )
    }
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
        .filter_map(|(a, w)| {
            a.iter()
                .position(|v| !v.is_finite())
                .map(|i| i / (*w).max(1))
        })
        .min()
        .unwrap_or(0);
    Err(DmpError::NotFinite(format!(
        "the rollout overflows the range of floating-point numbers at sample {first} (t = {} \
         s): the start, goal, tau or the model's values are too large for this motion; check \
         their units",
        show(first as f64 * dt)
    )))
}
