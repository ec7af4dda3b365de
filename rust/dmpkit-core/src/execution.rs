//! One execution of a fitted system (math.md §7): the state a runner steps and a rollout samples,
//! shared by every kind of DMP, with its time grid, phase grid, the checks of its results, and
//! the one rule by which a refused step or goal change is taken back.

use std::sync::Arc;

use nalgebra::Dim;

use crate::basis::{decay_phase, phase_decay};
use crate::checks::check_positive;
use crate::constants::MAX_ROLLOUT_SAMPLES;
use crate::display::show;
use crate::error::{DmpError, Result};
use crate::formulation::{Formulation, Law};
use crate::linalg::{Alloc, DefaultAllocator, Vector};
use crate::named::Integrator;
use crate::options::ExecOptions;
use crate::stability::{check_stable, check_step};
use crate::system::{overflow_in_step, FittedSystem, Scratch, State, StepPlan};

/// A system being executed: its law (fixed at the start, math.md §7), its state and the work space
/// of a step. Stepping does not allocate.
///
/// Every change a caller may refuse (a step, a goal change) runs between [`Execution::begin`]
/// and [`Execution::finish`] (or [`Execution::rollback`]): `begin` saves what the change may
/// touch, and a refused change restores it, so the execution is exactly as it was.
#[derive(Clone, Debug)]
pub(crate) struct Execution<D: Dim>
where
    DefaultAllocator: Alloc<D>,
{
    pub(crate) sys: Arc<FittedSystem<D>>,
    pub(crate) law: Law<D>,
    /// The next law of a goal change, computed here and then exchanged with `law` by
    /// [`Execution::install_spare`] (a runner's; rollouts have none). Allocated at the start so
    /// a goal change does not allocate.
    pub(crate) spare: Option<Box<Law<D>>>,
    pub(crate) state: State<D>,
    pub(crate) scratch: Scratch<D>,
    saved: Saved<D>,
    /// Phase stopping gain `α_px` (math.md §11; 0: off).
    pub(crate) phase_stop: f64,
    pub(crate) tau: f64,
    pub(crate) integrator: Integrator,
    pub(crate) time: f64,
    /// The last step size found stable (NaN before the first step).
    checked_dt: f64,
    /// The obstacles' steering gain bound ([`crate::Obstacles::gain`]; 0 without), part of the
    /// step-size check.
    steering_gain: f64,
}

/// What a change may touch, saved by [`Execution::begin`].
#[derive(Clone, Debug)]
struct Saved<D: Dim>
where
    DefaultAllocator: Alloc<D>,
{
    state: State<D>,
    coupling: Vector<D>,
    coupled: bool,
    time: f64,
    /// Whether the change exchanged the law with the spare one.
    swapped: bool,
}

impl<D: Dim> Execution<D>
where
    DefaultAllocator: Alloc<D>,
{
    /// The start state (math.md §7) for law `law` from `y0`; refused when it is not finite.
    /// `runner`: keep a spare law for goal changes.
    pub(crate) fn start(
        sys: Arc<FittedSystem<D>>,
        law: Law<D>,
        y0: Vector<D>,
        opts: &ExecOptions,
        tau: f64,
        runner: bool,
    ) -> Result<Self> {
        let state = sys.checked_initial_state(&law, y0, opts.initial_velocity, tau)?;
        let spare = if runner {
            Some(Box::new(sys.new_law()?))
        } else {
            None
        };
        Ok(Execution {
            scratch: Scratch::new(sys.dim()),
            saved: Saved {
                state: state.clone(),
                coupling: crate::linalg::zeros(sys.dim()),
                coupled: false,
                time: 0.0,
                swapped: false,
            },
            phase_stop: if runner { opts.phase_stop } else { 0.0 },
            spare,
            sys,
            law,
            state,
            tau,
            integrator: opts.integrator,
            time: 0.0,
            checked_dt: f64::NAN,
            steering_gain: steering_gain(opts),
        })
    }

    /// Checks `dt` (> 0 and a stable step, see [`check_stable`]) unless it is the step size
    /// already checked: a control loop with a fixed period pays one comparison per step.
    #[inline]
    pub(crate) fn check_dt(&mut self, dt: f64) -> Result<()> {
        check_step(
            &mut self.checked_dt,
            self.sys.gains,
            self.steering_gain,
            self.integrator,
            dt,
            self.tau,
        )
    }

    /// Saves what a refusable change may touch: the state, the coupling held over the step and
    /// the time; the law is saved by exchanging it ([`Execution::install_spare`]).
    #[inline]
    pub(crate) fn begin(&mut self) {
        let s = &mut self.saved;
        s.state.assign(&self.state);
        s.coupling.copy_from(&self.scratch.coupling);
        s.coupled = self.scratch.coupled;
        s.time = self.time;
        s.swapped = false;
    }

    /// Takes back everything since [`Execution::begin`].
    #[inline]
    pub(crate) fn rollback(&mut self) {
        let s = &self.saved;
        self.state.assign(&s.state);
        self.scratch.coupling.copy_from(&s.coupling);
        self.scratch.coupled = s.coupled;
        self.time = s.time;
        if s.swapped {
            if let Some(spare) = self.spare.as_deref_mut() {
                std::mem::swap(&mut self.law, spare);
            }
            self.saved.swapped = false;
        }
    }

    /// Whether the state and the velocity and acceleration it reports are finite numbers in
    /// every component (a step that would make them not finite is refused).
    #[inline]
    pub(crate) fn is_finite(&self) -> bool {
        self.state.outputs_finite(self.tau)
    }

    /// Ends a change begun by [`Execution::begin`]: kept when the state is finite, else taken
    /// back and refused with `refusal()`.
    #[inline]
    pub(crate) fn finish(&mut self, refusal: fn() -> DmpError) -> Result<()> {
        if self.is_finite() {
            Ok(())
        } else {
            self.rollback();
            Err(refusal())
        }
    }

    /// Makes the spare law (computed into [`Execution::spare`]) the one in use and recomputes
    /// the cached right-hand side; part of a change begun by [`Execution::begin`].
    pub(crate) fn install_spare(&mut self) {
        let Some(spare) = self.spare.as_deref_mut() else {
            return;
        };
        std::mem::swap(&mut self.law, spare);
        self.saved.swapped = !self.saved.swapped;
        self.sys
            .refresh_coupled(&self.law, &mut self.state, &self.scratch);
    }

    /// Advances by `dt > 0` seconds (the open-loop step). On error (a bad `dt`, or a step that
    /// would overflow) nothing changes.
    #[inline]
    pub(crate) fn step(&mut self, dt: f64) -> Result<()> {
        self.check_dt(dt)?;
        self.begin();
        let factors = self.sys.decay_factors(dt, self.tau);
        self.advance(dt, factors);
        self.finish(overflow_in_step)
    }

    /// One step of `dt` with the phase decay factors `factors` over the step and its half (no
    /// check: the callers check `dt` and finish the change).
    #[inline]
    pub(crate) fn advance(&mut self, dt: f64, factors: (f64, f64)) {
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
                self.advance(dt, factors);
            }
        }
        Ok(())
    }

    /// [`Execution::run`] with the phases and kernel activations of `plan` (built by
    /// [`FittedSystem::step_plan`] for this τ, `dt` and integrator from the start state): the
    /// same samples bit for bit.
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

/// Vectors of the system's dimension an execution holds besides its law: the state (`y`, `z`,
/// `F`, `r`), the saved state and coupling of a refusable change, the RK4 scratch (12) and the
/// law's work vectors; a runner also a goal's work space and the binding's input buffers.
const EXECUTION_VECTORS: u128 = 4 + 5 + 12 + 3;
const RUNNER_VECTORS: u128 = 5 + 5;

/// The values one execution of a system of `dims` dimensions holds (a runner's when
/// `runner`): its law (twice for a runner, which keeps a spare one for goal changes) and the
/// vectors of [`EXECUTION_VECTORS`].
pub(crate) fn execution_values(dims: usize, formulation: Formulation, runner: bool) -> u128 {
    let d = dims as u128;
    let laws = if runner { 2 } else { 1 };
    laws * Law::<nalgebra::Dyn>::values(dims, formulation)
        + EXECUTION_VECTORS * d
        + if runner { RUNNER_VECTORS * d } else { 0 }
}

/// Refuses `items` executions (1: a rollout or a runner, a runner's when `runner`) of a system
/// of `dims` dimensions before they allocate, when their state would exceed the memory limit
/// (a `global` law is `D × D`: a runner of 20 000 dimensions needs 6.4 GB).
pub(crate) fn check_execution_memory(
    items: usize,
    dims: usize,
    formulation: Formulation,
    runner: bool,
) -> Result<()> {
    let values = execution_values(dims, formulation, runner).saturating_mul(items.max(1) as u128);
    crate::memory::check(
        crate::memory::f64_bytes(values),
        || match (items, runner) {
            (0 | 1, true) => format!("a runner of a {dims}-dimensional DMP ({formulation})"),
            (0 | 1, false) => format!("a rollout of a {dims}-dimensional DMP ({formulation})"),
            _ => format!("{items} executions of a {dims}-dimensional DMP ({formulation})"),
        },
        DENSE_HINT,
    )
}

/// What to do when an execution's own state is too large.
const DENSE_HINT: &str = "use fewer dimensions, or formulation='original' or 'bio' (whose laws \
                          grow with D, where global's s_g R_g grows with D²)";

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
    sys: &FittedSystem<D>,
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

/// τ and the number of steps of a rollout (math.md §7 time grid), with its step checked stable.
pub(crate) fn grid<D: Dim>(sys: &FittedSystem<D>, opts: &ExecOptions) -> Result<(f64, usize)>
where
    DefaultAllocator: Alloc<D>,
{
    let tau = opts.tau_or(sys.tau_demo)?;
    let duration = opts
        .duration
        .unwrap_or(sys.duration_demo * tau / sys.tau_demo);
    let steps = step_count(duration, opts.dt)?;
    check_stable(
        sys.gains,
        steering_gain(opts),
        opts.integrator,
        opts.dt,
        tau,
    )?;
    Ok((tau, steps))
}

/// The steering gain bound of the obstacles of `opts` (0 without obstacles).
fn steering_gain(opts: &ExecOptions) -> f64 {
    opts.obstacles
        .as_deref()
        .map_or(0.0, crate::Obstacles::gain)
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

/// Refuses a whole-trajectory call before it allocates when its result and its executions'
/// state would exceed the memory limit (see `memory`): `items` rollouts (1 for a single
/// rollout) of `samples` samples, each with `per_item` values per sample and `state` values of
/// its own execution ([`execution_values`]), plus `shared` values per sample (time, phase).
pub(crate) fn check_output_memory(
    items: usize,
    samples: usize,
    per_item: usize,
    shared: usize,
    state: u128,
) -> Result<()> {
    let per_rollout = samples as u128 * per_item as u128 + state;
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
pub(crate) fn check_finite_output(arrays: &[(&[f64], usize)], dt: f64) -> Result<()> {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::DmpConfig;
    use crate::formulation::LawWork;
    use crate::named::Formulation;
    use crate::point::PositionDmp;
    use crate::rotation::RotationSpec;
    use nalgebra::{Vector3, U3};

    const DT: f64 = 0.004;

    fn system(f: Formulation) -> Arc<FittedSystem<U3>> {
        let t: Vec<f64> = (0..201).map(|k| k as f64 * DT).collect();
        let y: Vec<f64> = t
            .iter()
            .flat_map(|&s| [s, 0.5 * s + 0.1 * (4.0 * s).sin(), -0.3 * s * s])
            .collect();
        let cfg = DmpConfig::builder()
            .n_kernels(15)
            .formulation(f)
            .build()
            .unwrap();
        let mut dmp = PositionDmp::new(cfg);
        dmp.fit(&t, &y, None, None, None).unwrap();
        Arc::clone(&dmp.fitted().unwrap().sys)
    }

    /// A runner's execution from `y0` to `g` (a spare law for goal changes).
    fn execution(sys: &Arc<FittedSystem<U3>>, y0: Vector3<f64>, g: Vector3<f64>) -> Execution<U3> {
        let law = sys.law(&g, &(g - y0), &RotationSpec::Free).unwrap();
        let o = ExecOptions::default();
        Execution::start(Arc::clone(sys), law, y0, &o, sys.tau_demo, true).unwrap()
    }

    /// What a change may touch and a caller can tell apart.
    fn touched(e: &Execution<U3>) -> (State<U3>, Law<U3>, Vector<U3>, bool, u64) {
        let s = &e.scratch;
        (
            e.state.clone(),
            e.law.clone(),
            s.coupling,
            s.coupled,
            e.time.to_bits(),
        )
    }

    #[test]
    fn a_rollback_takes_back_a_step_a_coupling_and_a_law() {
        let sys = system(Formulation::Global);
        let (y0, g) = (Vector3::new(0.1, 0.0, 0.0), Vector3::new(0.6, 0.3, -0.2));
        let mut e = execution(&sys, y0, g);
        for _ in 0..25 {
            e.step(DT).unwrap();
        }
        let before = touched(&e);
        let other = Vector3::new(-0.2, 0.4, 0.1);
        let spare = e.spare.as_deref_mut().unwrap();
        sys.law_into(
            &other,
            &(other - y0),
            &RotationSpec::Free,
            spare,
            &mut LawWork::new(U3),
        )
        .unwrap();
        let new_law = spare.clone();
        e.begin();
        e.scratch.coupling = Vector3::new(1.0, 2.0, 3.0);
        e.scratch.coupled = true;
        e.advance(DT, sys.decay_factors(DT, e.tau));
        e.install_spare();
        assert_eq!(e.law, new_law);
        assert_ne!(touched(&e), before);
        e.rollback();
        assert_eq!(touched(&e), before);
        // the spare holds the next law again, ready for another attempt
        assert_eq!(e.spare.as_deref(), Some(&new_law));
    }

    #[test]
    fn exchanging_the_law_twice_is_no_change_to_take_back() {
        let sys = system(Formulation::Original);
        let (y0, g) = (Vector3::new(0.0, 0.0, 0.0), Vector3::new(0.8, 0.4, -0.3));
        let mut e = execution(&sys, y0, g);
        let other = Vector3::new(0.3, -0.4, 0.5);
        let spare = e.spare.as_deref_mut().unwrap();
        sys.law_into(
            &other,
            &(other - y0),
            &RotationSpec::Free,
            spare,
            &mut LawWork::new(U3),
        )
        .unwrap();
        let (own, next) = (e.law.clone(), e.spare.as_deref().unwrap().clone());
        e.begin();
        e.install_spare();
        e.install_spare();
        e.rollback();
        assert_eq!((&e.law, e.spare.as_deref().unwrap()), (&own, &next));
        e.begin();
        e.install_spare();
        e.install_spare();
        e.install_spare();
        e.rollback();
        assert_eq!((&e.law, e.spare.as_deref().unwrap()), (&own, &next));
    }

    #[test]
    fn finish_keeps_a_finite_change_and_takes_back_an_overflow() {
        let sys = system(Formulation::Bio);
        let mut e = execution(&sys, Vector3::zeros(), Vector3::new(0.8, 0.4, -0.3));
        e.begin();
        e.advance(DT, sys.decay_factors(DT, e.tau));
        let moved = touched(&e);
        e.finish(overflow_in_step).unwrap();
        assert_eq!(touched(&e), moved);
        e.begin();
        e.state.y[1] = f64::INFINITY;
        e.time += DT;
        let err = e.finish(overflow_in_step).unwrap_err();
        assert!(matches!(err, DmpError::NotFinite(_)), "{err}");
        assert_eq!(touched(&e), moved);
    }

    #[test]
    fn a_refused_step_size_is_checked_once_and_changes_nothing() {
        let sys = system(Formulation::Global);
        let mut e = execution(&sys, Vector3::zeros(), Vector3::new(0.8, 0.4, -0.3));
        let before = touched(&e);
        // critically damped forward Euler is stable up to dt = 4τ/α_z (math.md §7)
        let limit = 4.0 * e.tau / sys.gains.alpha_z;
        let msg = e.step(1.01 * limit).unwrap_err().to_string();
        assert!(
            msg.contains("would diverge") && msg.contains("dt <="),
            "{msg}"
        );
        assert!(e.step(-DT).is_err() && e.step(f64::NAN).is_err());
        assert_eq!(touched(&e), before);
        e.step(0.99 * limit).unwrap();
        assert_eq!(e.checked_dt, 0.99 * limit);
    }

    #[test]
    fn the_time_grid_rounds_half_up_and_is_bounded() {
        // math.md §7: K = floor(duration/dt + 0.5)
        assert_eq!(step_count(1.0, 0.4).unwrap(), 3); // 2.5 rounds up
        assert_eq!(step_count(1.0, 0.3).unwrap(), 3);
        assert_eq!(step_count(0.5, 0.002).unwrap(), 250);
        assert_eq!(step_count(1e-4, 1.0).unwrap(), 0);
        assert!(step_count(1.0, 0.0).is_err());
        assert!(step_count(f64::NAN, 0.1).is_err());
        let e = step_count(1e10, 1e-3).unwrap_err().to_string();
        assert!(e.contains("too long"), "{e}");
        // the default duration is the demonstration's, time-scaled by τ/τ_d
        let sys = system(Formulation::Global);
        let o = ExecOptions {
            tau: Some(2.0 * sys.tau_demo),
            dt: DT,
            ..ExecOptions::default()
        };
        assert_eq!(grid(&sys, &o).unwrap(), (2.0 * sys.tau_demo, 400));
        let o = ExecOptions {
            duration: Some(0.1),
            ..o
        };
        assert_eq!(grid(&sys, &o).unwrap().1, 25);
    }

    #[test]
    fn the_phase_grid_is_the_phase_of_the_steps() {
        let sys = system(Formulation::Global);
        let mut e = execution(&sys, Vector3::zeros(), Vector3::new(0.8, 0.4, -0.3));
        let grid = phase_grid(sys.alpha_x, DT, e.tau, 150).unwrap();
        for (k, x) in grid.iter().enumerate() {
            assert_eq!(e.state.x.to_bits(), x.to_bits(), "sample {k}");
            e.step(DT).unwrap();
        }
        // below the smallest normal double the phase is 0 (math.md §2)
        let long = phase_grid(1.0, 1.0, 1.0, 800).unwrap();
        assert_eq!(long[799], 0.0);
        assert!(long.iter().all(|&x| x == 0.0 || x >= f64::MIN_POSITIVE));
    }

    #[test]
    fn a_non_finite_output_is_refused_at_its_first_sample() {
        let mut pos = vec![0.0; 3 * 10];
        let mut phase = vec![0.5; 10];
        assert!(check_finite_output(&[(&pos, 3), (&phase, 1)], 0.01).is_ok());
        pos[3 * 7 + 2] = f64::NAN;
        phase[4] = f64::INFINITY;
        let e = check_finite_output(&[(&pos, 3), (&phase, 1)], 0.01).unwrap_err();
        let DmpError::NotFinite(msg) = e else {
            panic!("{e:?}")
        };
        assert!(msg.contains("at sample 4 (t = 0.04 s)"), "{msg}");
    }
}
