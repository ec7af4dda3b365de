//! Cartesian DMPs: a position and an orientation system sharing one phase, one τ and one time
//! grid (the paper's setting).

use nalgebra::Vector3;

use crate::basis::decay_phase;
use crate::checks::check_point;
use crate::closed_loop::Feedback;
use crate::config::DmpConfig;
use crate::error::{DmpError, Result};
use crate::execution::{check_finite_output, check_output_memory, grid, write_point};
use crate::interrupt::Ticker;
use crate::memory;
use crate::named::Integrator;
use crate::options::ExecOptions;
use crate::orientation::{
    check_error_range, state_values, OrientationDmp, OrientationRunner, OrientationTrajectory,
};
use crate::point::{NextGoal, PositionDmp, PositionRunner, Trajectory};
use crate::so3::Quat;
use crate::system::{check_fit_memory, overflow_at_goal, overflow_in_step};

/// Above this many demonstration samples the two parts are fitted one after the other on the
/// calling thread, where the fit can be interrupted (each part's kernel loop still uses every
/// core); below it they run side by side (a few milliseconds at most).
const SIDE_BY_SIDE_MAX_SAMPLES: usize = 200_000;

/// Position and orientation DMPs trained on one demonstration with one set of parameters.
///
/// # Examples
///
/// One pose demonstration, one execution to a new pose: both parts share the time grid and
/// the phase, and arrive together.
///
/// ```
/// use dmpkit_core::{quat_exp, CartesianDmp, DmpConfig, ExecOptions, Quat};
/// use nalgebra::Vector3;
///
/// let t: Vec<f64> = (0..=250).map(|k| k as f64 * 0.004).collect();
/// let mut y = Vec::new(); // (T, 3), row-major
/// let mut q = Vec::new();
/// for &s in &t {
///     let m = s * s * s * (10.0 - 15.0 * s + 6.0 * s * s); // minimum jerk on [0, 1]
///     y.extend([0.5 * m, 0.2 * (std::f64::consts::PI * m).sin(), 0.3 * m]);
///     q.push(quat_exp(Vector3::new(0.4 * m, 0.0, 0.3 * m)).to_array());
/// }
/// let mut dmp = CartesianDmp::new(DmpConfig::builder().n_kernels(20).build()?);
/// dmp.fit(&t, &y, &q, None, None, None)?;
/// let (goal, qg) = ([0.2, 0.4, -0.1], [0.9, 0.0, 0.3, 0.3]);
/// let opts = ExecOptions { duration: Some(3.0), ..ExecOptions::default() };
/// let (pos, ori) = dmp.rollout(&[0.0; 3], &goal, [1.0, 0.0, 0.0, 0.0], qg, &opts)?;
/// assert_eq!((pos.t.len(), pos.phase.as_slice()), (ori.t.len(), ori.phase.as_slice()));
/// let n = pos.t.len();
/// let end = &pos.pos[3 * (n - 1)..];
/// assert!(end.iter().zip(goal).all(|(a, b)| (a - b).abs() < 1e-6));
/// let last = Quat::from_array(ori.quat[4 * (n - 1)..].try_into().unwrap());
/// let unit = Quat::checked_unit(qg, "qg")?;
/// assert!((last.dot(unit).abs() - 1.0).abs() < 1e-9);
/// # Ok::<(), dmpkit_core::DmpError>(())
/// ```
#[derive(Clone, Debug)]
pub struct CartesianDmp {
    /// The position part.
    pub position: PositionDmp,
    /// The orientation part.
    pub orientation: OrientationDmp,
}

impl CartesianDmp {
    /// An unfitted DMP.
    pub fn new(config: DmpConfig) -> Self {
        CartesianDmp {
            position: PositionDmp::new(config),
            orientation: OrientationDmp::new(config),
        }
    }

    /// Fits both parts to `t_k, y_k, Q_k` (math.md §6): `y` is `(T, 3)` row-major. Both fits
    /// succeed or nothing changes.
    ///
    /// # Errors
    /// Those of [`PositionDmp::fit`](crate::Dmp::fit) and [`OrientationDmp::fit`].
    pub fn fit(
        &mut self,
        t: &[f64],
        y: &[f64],
        q: &[[f64; 4]],
        y_dot: Option<&[f64]>,
        y_ddot: Option<&[f64]>,
        tau_demo: Option<f64>,
    ) -> Result<Vec<String>> {
        check_fit_memory(self.position.config(), t.len(), 3, 2)?;
        let mut pos = self.position.clone();
        let mut ori = self.orientation.clone();
        // The two fits are independent: run them on two cores.
        let (wp, wo) = if t.len() <= SIDE_BY_SIDE_MAX_SAMPLES {
            crate::parallel::join(
                || pos.fit(t, y, y_dot, y_ddot, tau_demo),
                || ori.fit(t, q, tau_demo),
            )?
        } else {
            let wp = pos.fit(t, y, y_dot, y_ddot, tau_demo)?;
            (Ok(wp), ori.fit(t, q, tau_demo))
        };
        let mut warnings = wp?;
        warnings.extend(wo?);
        self.position = pos;
        self.orientation = ori;
        Ok(warnings)
    }

    /// A copy with other weights for either part (`(N, 3)` row-major each; `None` keeps the
    /// part's own).
    ///
    /// # Errors
    /// Those of [`PositionDmp::with_weights`](crate::Dmp::with_weights) and
    /// [`OrientationDmp::with_weights`].
    pub fn with_weights(
        &self,
        position: Option<&[f64]>,
        orientation: Option<&[f64]>,
    ) -> Result<Self> {
        self.check_fitted()?;
        Ok(CartesianDmp {
            position: match position {
                Some(w) => self.position.with_weights(w)?,
                None => self.position.clone(),
            },
            orientation: match orientation {
                Some(w) => self.orientation.with_weights(w)?,
                None => self.orientation.clone(),
            },
        })
    }

    fn check_fitted(&self) -> Result<()> {
        if self.position.fitted().is_none() || self.orientation.fitted().is_none() {
            return Err(DmpError::NotFitted {
                what: "Cartesian DMP",
            });
        }
        Ok(())
    }

    /// Both trajectories on one time grid. `opts.rotation` is the position's R_g mode,
    /// `opts.orientation_rotation` the orientation's (math.md §5). The two parts share the phase
    /// and the kernel activations, computed once per step.
    ///
    /// # Errors
    /// Those of the two parts' rollouts.
    pub fn rollout(
        &self,
        start: &[f64],
        goal: &[f64],
        q0: [f64; 4],
        qg: [f64; 4],
        opts: &ExecOptions,
    ) -> Result<(Trajectory, OrientationTrajectory)> {
        self.check_fitted()?;
        let fit = self.position.require_fit()?;
        let (tau, steps) = grid(&fit.sys, opts)?;
        let mut run = self.start(start, goal, q0, qg, opts)?;
        let (n, dt) = (steps + 1, opts.dt);
        // position 9 and orientation 13 values per sample; time and phase of each part
        check_output_memory(
            1,
            n,
            22,
            4,
            2 * state_values(self.orientation.require_fit()?),
        )?;
        let mut p = Trajectory {
            dims: 3,
            t: memory::time_grid(n, dt)?,
            pos: memory::zeros(3 * n)?,
            vel: memory::zeros(3 * n)?,
            acc: memory::zeros(3 * n)?,
            phase: memory::zeros(n)?,
        };
        let mut o = OrientationTrajectory::zeros(n, 1, dt, true)?;
        let mut ticker = Ticker::new();
        let factors = fit.sys.decay_factors(dt, tau);
        let coupled = opts.obstacles.is_some();
        let fb = CartesianFeedback::default();
        for k in 0..n {
            let (ps, os) = (&run.position.exec.state, &run.orientation.exec.state);
            write_point(ps, tau, k, &mut p.pos, &mut p.vel, &mut p.acc);
            crate::orientation::write_sample(
                os,
                run.orientation.goal_now,
                tau,
                k,
                &mut o.quat,
                &mut o.omega,
                &mut o.omega_dot,
                &mut o.error,
            );
            p.phase[k] = ps.x;
            if k < steps {
                ticker.tick(k)?;
                if coupled {
                    // the obstacles' coupling, as a runner stepped with them (math.md §11)
                    run.step_with(dt, &fb)?;
                } else {
                    step_pair(&mut run, dt, factors);
                }
            }
        }
        o.phase.copy_from_slice(&p.phase);
        check_finite_output(&[(&p.pos, 3), (&p.vel, 3), (&p.acc, 3)], dt)?;
        let arrays = [
            (&o.quat[..], 4),
            (&o.omega, 3),
            (&o.omega_dot, 3),
            (&o.error, 3),
        ];
        check_finite_output(&arrays, dt)?;
        check_error_range(&o.error, dt)?;
        Ok((p, o))
    }

    /// Many pose rollouts at once: item `b` is [`CartesianDmp::rollout`] from `starts[b]`,
    /// `goals[b]` (3 values each, row-major) and `q0s[b]`, `qgs[b]`, bit for bit; `weights`
    /// optionally gives each part one weight set per item (`(B, N, 3)` row-major, as
    /// [`crate::Dmp::rollout_batch_weights`]). Without obstacles the parts of a pose rollout
    /// only share the phase, so each part's batch runs on the same step plan.
    ///
    /// # Errors
    /// Those of the two parts' batches; obstacles (a batch does not take them: roll out each
    /// item); a result beyond the memory limit.
    pub fn rollout_batch(
        &self,
        starts: &[f64],
        goals: &[f64],
        q0s: &[[f64; 4]],
        qgs: &[[f64; 4]],
        weights: (Option<&[f64]>, Option<&[f64]>),
        opts: &ExecOptions,
    ) -> Result<(Trajectory, OrientationTrajectory)> {
        self.check_fitted()?;
        if opts.obstacles.is_some() {
            return Err(DmpError::InvalidInput {
                name: "obstacles",
                reason: "a batch does not avoid obstacles; roll out each item with \
                         rollout(..., obstacles=...)"
                    .into(),
            });
        }
        let items = q0s.len();
        if starts.len() != 3 * items || goals.len() != 3 * items || qgs.len() != items {
            return Err(DmpError::InvalidInput {
                name: "starts/goals",
                reason: format!(
                    "{} start and {} goal positions for {items} start and {} goal orientations; \
                     give one of each per item",
                    starts.len() / 3,
                    goals.len() / 3,
                    qgs.len()
                ),
            });
        }
        let fit = self.position.require_fit()?;
        let (_, steps) = grid(&fit.sys, opts)?;
        // both parts' outputs: position 9 and orientation 13 values per sample and item, and
        // both parts' execution state
        let state = 2 * state_values(self.orientation.require_fit()?);
        check_output_memory(items, steps + 1, 22, 4, state)?;
        let p = match weights.0 {
            Some(w) => self
                .position
                .rollout_batch_weights(starts, goals, w, opts)?,
            None => self.position.rollout_batch(starts, goals, opts)?,
        };
        let o_opts = opts.orientation_part();
        let o = match weights.1 {
            Some(w) => self
                .orientation
                .rollout_batch_weights(q0s, qgs, w, &o_opts)?,
            None => self.orientation.rollout_batch(q0s, qgs, &o_opts)?,
        };
        Ok((p, o))
    }

    /// A runner stepping both parts together.
    ///
    /// # Errors
    /// Those of the two parts' `start`.
    pub fn start(
        &self,
        start: &[f64],
        goal: &[f64],
        q0: [f64; 4],
        qg: [f64; 4],
        opts: &ExecOptions,
    ) -> Result<CartesianRunner> {
        self.check_fitted()?;
        Ok(CartesianRunner {
            position: self.position.start(start, goal, opts)?,
            orientation: self.orientation.start(q0, qg, &opts.orientation_part())?,
        })
    }
}

/// One step of both parts: one phase update and one kernel walk per forcing evaluation for the
/// two weight sets (the bases are identical: same parameters, same demo time stamps). Gives the
/// same values as stepping the two runners separately.
#[inline]
fn step_pair(run: &mut CartesianRunner, dt: f64, (full, half): (f64, f64)) {
    let (p, o) = (&mut run.position.exec, &mut run.orientation.exec);
    let (ps, os) = (&p.sys, &o.sys);
    let tau = p.tau;
    let (x1, xh) = (decay_phase(p.state.x, full), decay_phase(p.state.x, half));
    let mut hint = p.state.hint;
    if p.integrator == Integrator::Rk4 {
        ps.basis.forcing_pair_into(
            (&ps.weights, &os.weights),
            xh,
            &mut hint,
            (&mut p.scratch.fh, &mut o.scratch.fh),
        );
    }
    ps.basis.forcing_pair_into(
        (&ps.weights, &os.weights),
        x1,
        &mut hint,
        (&mut p.scratch.f1, &mut o.scratch.f1),
    );
    p.state.hint = hint;
    o.state.hint = hint;
    let h = dt / tau;
    ps.advance(
        &p.law,
        p.integrator,
        &mut p.state,
        &mut p.scratch,
        h,
        x1,
        xh,
    );
    os.advance(
        &o.law,
        o.integrator,
        &mut o.state,
        &mut o.scratch,
        h,
        x1,
        xh,
    );
    p.time += dt;
    o.time += dt;
}

/// Position and orientation runners advanced together on one phase.
#[derive(Clone, Debug)]
pub struct CartesianRunner {
    /// The position part.
    pub position: PositionRunner,
    /// The orientation part.
    pub orientation: OrientationRunner,
}

impl CartesianRunner {
    /// Advances both parts by `dt > 0`. On error (a bad `dt`, or a step that would overflow)
    /// the state is unchanged.
    #[inline]
    pub fn step(&mut self, dt: f64) -> Result<()> {
        let (p, o) = (&self.position, &self.orientation);
        if p.obstacles.is_some()
            || p.goal_filter.is_some()
            || o.goal_filter.is_some()
            || p.exec.scratch.coupled
            || o.exec.scratch.coupled
        {
            return self.step_with(dt, &CartesianFeedback::default());
        }
        self.position.exec.check_dt(dt)?;
        let saved = self.begin();
        let factors = self
            .position
            .exec
            .sys
            .decay_factors(dt, self.position.exec.tau);
        step_pair(self, dt, factors);
        self.finish(saved, overflow_in_step)
    }

    /// [`crate::execution::Execution::begin`] of both parts; the orientation part's goals,
    /// which a goal change of the change may move.
    fn begin(&mut self) -> (Quat, Quat) {
        self.position.exec.begin();
        self.orientation.exec.begin();
        (self.orientation.goal_now, self.orientation.filtered)
    }

    /// Both parts' changes kept when both states are finite and the orientation's outputs
    /// usable ([`OrientationRunner::outputs_ok`]), else both taken back (the orientation's
    /// goals to `saved`).
    fn finish(&mut self, saved: (Quat, Quat), refusal: fn() -> DmpError) -> Result<()> {
        if self.position.exec.is_finite()
            && self.orientation.exec.is_finite()
            && self.orientation.outputs_ok()
        {
            return Ok(());
        }
        self.rollback(saved);
        Err(refusal())
    }

    /// Takes back both parts' changes.
    fn rollback(&mut self, saved: (Quat, Quat)) {
        self.position.exec.rollback();
        self.orientation.exec.rollback();
        (self.orientation.goal_now, self.orientation.filtered) = saved;
    }

    /// One step of both parts in a closed loop (math.md §11): each part's measured state,
    /// coupling (`coupling`: 6 values, position then orientation) and goal filter as in
    /// [`crate::Runner::step_with`] and [`OrientationRunner::step_with`]; phase stopping on the
    /// one phase by `1 + α_px(‖ỹ − y‖² + θ²)`, `θ` the angle to the actual orientation. On error
    /// nothing changes.
    ///
    /// # Errors
    /// `InvalidInput` naming the refused input; those of [`CartesianRunner::step`].
    pub fn step_with(&mut self, dt: f64, fb: &CartesianFeedback<'_>) -> Result<()> {
        if let Some(a) = fb.actual {
            check_point(a, 3, "actual")?;
        }
        if let Some(c) = fb.coupling {
            check_point(c, 6, "coupling")?;
        }
        let (pc, oc) = match fb.coupling {
            Some(c) => (Some(&c[..3]), Some(&c[3..])),
            None => (None, None),
        };
        let fed = self.orientation.feedback(fb.q, fb.omega, fb.actual_q, oc)?;
        let pfb = Feedback {
            y: fb.y,
            yd: fb.yd,
            stop_error2: 0.0,
            coupling: pc,
        };
        self.position.exec.check_feedback(&pfb)?;
        self.position.exec.check_dt(dt)?;
        let p_next = self.position.next_goal(dt)?;
        let o_next = self.orientation.next_goal(dt);
        let error2 = self.position.stop_error2(fb.y, fb.actual) + fed.angle2;
        let ofb = Feedback {
            y: fed.e.as_ref().map(|v| v.as_slice()),
            yd: fed.e_dot.as_ref().map(|v| v.as_slice()),
            stop_error2: 0.0,
            coupling: oc,
        };
        let saved = self.begin();
        let obstacles = self.position.obstacles.clone();
        self.position.exec.prepare_fed(&pfb, obstacles.as_deref());
        self.orientation.exec.prepare_fed(&ofb, None);
        let factors = self.position.exec.stop_factors(dt, error2);
        step_pair(self, dt, factors);
        self.finish(saved, overflow_in_step)?;
        if p_next == NextGoal::Law {
            self.position.exec.install_spare();
        }
        let o_switched = match o_next {
            // refused: the orientation part takes back its own change
            Some(g) => match self.orientation.change_goal(g) {
                Ok(switched) => Some((g, switched)),
                Err(e) => {
                    self.rollback(saved);
                    return Err(e);
                }
            },
            None => None,
        };
        self.finish(saved, overflow_at_goal)?;
        self.position.commit_next(p_next);
        if let Some((g, switched)) = o_switched {
            self.orientation.commit_filtered(g, switched);
        }
        Ok(())
    }

    /// Changes both goals; on error nothing changes.
    ///
    /// # Errors
    /// Those of the two parts' `set_goal`.
    pub fn set_goal(&mut self, goal: &[f64], qg: [f64; 4]) -> Result<()> {
        self.position.prepare_goal(goal)?;
        let qg = self.orientation.prepare_goal(qg)?;
        let (p_now, o_now) = (
            self.position.goal_filter.is_none(),
            self.orientation.goal_filter.is_none(),
        );
        let saved = self.begin();
        if p_now {
            self.position.exec.install_spare();
        }
        let o_goal = if o_now {
            let g = self.orientation.switch_goal(qg);
            // in use before the outputs are checked; taken back with the rest if refused
            (self.orientation.goal_now, self.orientation.filtered) = (g, g);
            g
        } else {
            qg
        };
        self.finish(saved, overflow_at_goal)?;
        self.position.commit_goal();
        self.orientation.goal = o_goal;
        Ok(())
    }

    /// Writes `pos, vel, acc, quat, omega, omega_dot, phase` into `out[0..20]`.
    #[inline]
    pub fn write_state(&self, out: &mut [f64; 20]) {
        let mut p = [0.0; 10];
        let mut o = [0.0; 11];
        self.position.write_state(&mut p);
        self.orientation.write_state(&mut o);
        out[..9].copy_from_slice(&p[..9]);
        out[9..20].copy_from_slice(&o);
    }

    /// The position part's current position (a convenience for `position.pos()`).
    pub fn pos(&self) -> Vector3<f64> {
        *self.position.pos()
    }
}

/// What a control loop hands one step of a Cartesian runner (math.md §11); every field optional.
#[derive(Clone, Copy, Debug, Default)]
pub struct CartesianFeedback<'a> {
    /// Measured position (3).
    pub y: Option<&'a [f64]>,
    /// Measured velocity (3).
    pub yd: Option<&'a [f64]>,
    /// Measured orientation `w, x, y, z`.
    pub q: Option<[f64; 4]>,
    /// Measured angular velocity (world frame).
    pub omega: Option<[f64; 3]>,
    /// The robot's actual position (phase stopping).
    pub actual: Option<&'a [f64]>,
    /// The robot's actual orientation (phase stopping).
    pub actual_q: Option<[f64; 4]>,
    /// Coupling terms (6): position's `τż`, then the orientation error system's.
    pub coupling: Option<&'a [f64]>,
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;

    use super::*;
    use crate::named::{Branch, Formulation};
    use crate::obstacles::Obstacles;
    use crate::rotation::RotationSpec;
    use crate::so3::{quat_exp, Quat};

    const DT: f64 = 0.004;
    const SAMPLES: usize = 301;

    /// A curved 1.2 s pose demonstration: position and a turn of about 1 rad, at rest at both
    /// ends.
    fn demo() -> (Vec<f64>, Vec<f64>, Vec<[f64; 4]>) {
        let t: Vec<f64> = (0..SAMPLES).map(|k| k as f64 * DT).collect();
        let tf = t[SAMPLES - 1];
        let base = Quat::new(0.62, 0.61, 0.34, 0.36);
        let base = base.scale(1.0 / base.norm());
        let (mut y, mut q) = (Vec::new(), Vec::new());
        for &s in &t {
            let u = s / tf;
            let m = u * u * u * (10.0 - 15.0 * u + 6.0 * u * u);
            let bump = (std::f64::consts::PI * m).sin();
            y.extend([0.4 * m - 0.1, 0.3 * m + 0.1 * bump, 0.2 - 0.3 * m]);
            let r = Vector3::new(0.6 * m, -0.5 * m + 0.2 * bump, 0.4 * m);
            q.push((quat_exp(r * 0.5) * base).to_array());
        }
        (t, y, q)
    }

    fn fitted(f: Formulation) -> CartesianDmp {
        let cfg = DmpConfig::builder()
            .n_kernels(20)
            .formulation(f)
            .build()
            .unwrap();
        let (t, y, q) = demo();
        let mut dmp = CartesianDmp::new(cfg);
        dmp.fit(&t, &y, &q, None, None, None).unwrap();
        dmp
    }

    /// Options whose two `R_g` modes differ, so a part run with the other's would show.
    fn opts(integrator: Integrator) -> ExecOptions {
        ExecOptions {
            dt: DT,
            integrator,
            rotation: RotationSpec::Workbench {
                normal: Vector3::new(0.0, 0.3, 1.0),
            },
            orientation_rotation: RotationSpec::Free,
            branch: Branch::Long,
            ..ExecOptions::default()
        }
    }

    /// The orientation part's options: its own `R_g` mode, no obstacles.
    fn orientation_opts(o: &ExecOptions) -> ExecOptions {
        ExecOptions {
            rotation: o.orientation_rotation.clone(),
            obstacles: None,
            ..o.clone()
        }
    }

    const START: [f64; 3] = [0.0, 0.1, 0.0];
    const GOAL: [f64; 3] = [0.5, -0.2, 0.3];
    const Q0: [f64; 4] = [0.74, 0.51, -0.42, 0.13];
    const QG: [f64; 4] = [0.72, -0.39, 0.48, -0.31];

    fn bits(v: &[f64]) -> Vec<u64> {
        v.iter().map(|x| x.to_bits()).collect()
    }

    /// The Cartesian runner's state and the two parts' times, as bits.
    fn snapshot(r: &CartesianRunner) -> Vec<u64> {
        let mut st = [0.0; 20];
        r.write_state(&mut st);
        let times = [r.position.time(), r.orientation.time()];
        bits(&[&st[..], &times, r.orientation.error().as_slice()].concat())
    }

    #[test]
    fn a_cartesian_runner_steps_as_its_two_parts() {
        for f in [Formulation::Original, Formulation::Bio, Formulation::Global] {
            let dmp = fitted(f);
            for integrator in [Integrator::Euler, Integrator::Rk4] {
                let o = opts(integrator);
                let mut cart = dmp.start(&START, &GOAL, Q0, QG, &o).unwrap();
                let mut pos = dmp.position.start(&START, &GOAL, &o).unwrap();
                let mut ori = dmp
                    .orientation
                    .start(Q0, QG, &orientation_opts(&o))
                    .unwrap();
                let c = [0.4, -0.3, 0.2, 0.1, 0.0, -0.2];
                for k in 0..250 {
                    match k {
                        100 => {
                            cart.set_goal(&[0.2, 0.2, 0.2], [0.3, 0.8, -0.1, 0.5])
                                .unwrap();
                            pos.set_goal(&[0.2, 0.2, 0.2]).unwrap();
                            ori.set_goal([0.3, 0.8, -0.1, 0.5]).unwrap();
                        }
                        // a coupled step (math.md §11), 3 + 3 values
                        150 => {
                            let fb = CartesianFeedback {
                                coupling: Some(&c),
                                ..CartesianFeedback::default()
                            };
                            cart.step_with(DT, &fb).unwrap();
                            pos.step_with(DT, None, None, None, Some(&c[..3])).unwrap();
                            ori.step_with(DT, None, None, None, Some(&c[3..])).unwrap();
                            continue;
                        }
                        _ => {}
                    }
                    cart.step(DT).unwrap();
                    pos.step(DT).unwrap();
                    ori.step(DT).unwrap();
                    let (mut p, mut q, mut both) = ([0.0; 10], [0.0; 11], [0.0; 20]);
                    pos.write_state(&mut p);
                    ori.write_state(&mut q);
                    cart.write_state(&mut both);
                    assert_eq!(bits(&both[..9]), bits(&p[..9]), "{f:?} {integrator:?} {k}");
                    assert_eq!(bits(&both[9..]), bits(&q), "{f:?} {integrator:?} {k}");
                    assert_eq!(p[9].to_bits(), q[10].to_bits(), "one phase");
                }
            }
        }
    }

    #[test]
    fn a_cartesian_rollout_is_its_runner_and_its_parts() {
        let dmp = fitted(Formulation::Global);
        let obstacles = Obstacles::new(&[0.25, -0.05, 0.15], 1000.0, 6.0).unwrap();
        for o in [
            opts(Integrator::Rk4),
            ExecOptions {
                obstacles: Some(Arc::new(obstacles)),
                ..opts(Integrator::Euler)
            },
        ] {
            let (p, q) = dmp.rollout(&START, &GOAL, Q0, QG, &o).unwrap();
            assert_eq!(p, dmp.position.rollout(&START, &GOAL, &o).unwrap());
            let free = ExecOptions {
                obstacles: None,
                ..o.clone()
            };
            let plain = dmp.position.rollout(&START, &GOAL, &free).unwrap();
            assert_eq!(o.obstacles.is_some(), plain != p, "the obstacles steer");
            assert_eq!(
                q,
                dmp.orientation
                    .rollout(Q0, QG, &orientation_opts(&o))
                    .unwrap()
            );
            let mut run = dmp.start(&START, &GOAL, Q0, QG, &o).unwrap();
            let mut st = [0.0; 20];
            for k in 0..p.t.len() {
                run.write_state(&mut st);
                assert_eq!(bits(&st[..3]), bits(&p.pos[3 * k..3 * k + 3]), "sample {k}");
                assert_eq!(
                    bits(&st[9..13]),
                    bits(&q.quat[4 * k..4 * k + 4]),
                    "sample {k}"
                );
                run.step(DT).unwrap();
            }
        }
    }

    #[test]
    fn a_cartesian_batch_equals_its_single_rollouts_bit_for_bit() {
        let starts = [0.0, 0.1, 0.0, 0.2, -0.1, 0.1, -0.3, 0.0, 0.4];
        let goals = [0.5, -0.2, 0.3, 0.1, 0.4, -0.2, 0.0, 0.3, 0.1];
        let q0s = [Q0, [1.0, 0.0, 0.0, 0.0], [0.2, 0.9, -0.3, 0.1]];
        let qgs = [QG, [0.6, 0.0, 0.8, 0.0], [-0.5, 0.5, 0.5, 0.5]];
        for f in [Formulation::Original, Formulation::Bio, Formulation::Global] {
            let dmp = fitted(f);
            let pw = dmp
                .position
                .fitted()
                .unwrap()
                .sys
                .weights
                .as_slice()
                .to_vec();
            let ow = dmp
                .orientation
                .fitted()
                .unwrap()
                .sys
                .weights
                .as_slice()
                .to_vec();
            let perturb = |w: &[f64], i: usize| -> Vec<f64> {
                w.iter()
                    .enumerate()
                    .map(|(k, v)| v + 3.0 * i as f64 * (k as f64).sin())
                    .collect()
            };
            let (pws, ows): (Vec<f64>, Vec<f64>) = (
                (0..3).flat_map(|i| perturb(&pw, i)).collect(),
                (0..3).flat_map(|i| perturb(&ow, i + 1)).collect(),
            );
            for integrator in [Integrator::Euler, Integrator::Rk4] {
                let o = opts(integrator);
                for weights in [
                    (None, None),
                    (Some(&pws[..]), None),
                    (Some(&pws[..]), Some(&ows[..])),
                ] {
                    let (bp, bo) = dmp
                        .rollout_batch(&starts, &goals, &q0s, &qgs, weights, &o)
                        .unwrap();
                    let n = bp.t.len();
                    for i in 0..3 {
                        let item = dmp
                            .with_weights(
                                weights.0.map(|w| &w[i * pw.len()..(i + 1) * pw.len()]),
                                weights.1.map(|w| &w[i * ow.len()..(i + 1) * ow.len()]),
                            )
                            .unwrap();
                        let (sp, so) = item
                            .rollout(
                                &starts[3 * i..3 * i + 3],
                                &goals[3 * i..3 * i + 3],
                                q0s[i],
                                qgs[i],
                                &o,
                            )
                            .unwrap();
                        let what = format!("{f:?} {integrator:?} {weights:?} item {i}");
                        assert_eq!((&sp.t, &sp.phase), (&bp.t, &bp.phase), "{what}");
                        assert_eq!(
                            bits(&sp.pos),
                            bits(&bp.pos[3 * n * i..3 * n * (i + 1)]),
                            "{what}"
                        );
                        assert_eq!(
                            bits(&sp.acc),
                            bits(&bp.acc[3 * n * i..3 * n * (i + 1)]),
                            "{what}"
                        );
                        assert_eq!(
                            bits(&so.quat),
                            bits(&bo.quat[4 * n * i..4 * n * (i + 1)]),
                            "{what}"
                        );
                        let three = 3 * n * i..3 * n * (i + 1);
                        assert_eq!(bits(&so.omega), bits(&bo.omega[three.clone()]), "{what}");
                        assert_eq!(
                            bits(&so.omega_dot),
                            bits(&bo.omega_dot[three.clone()]),
                            "{what}"
                        );
                        assert_eq!(bits(&so.error), bits(&bo.error[three]), "{what}");
                    }
                }
            }
        }
    }

    #[test]
    fn a_cartesian_batch_refuses_obstacles_and_mismatched_items() {
        let dmp = fitted(Formulation::Global);
        let o = ExecOptions {
            obstacles: Some(Arc::new(Obstacles::new(&[0.0; 3], 1.0, 1.0).unwrap())),
            ..opts(Integrator::Euler)
        };
        let e = dmp
            .rollout_batch(&START, &GOAL, &[Q0], &[QG], (None, None), &o)
            .unwrap_err();
        assert!(
            matches!(
                e,
                DmpError::InvalidInput {
                    name: "obstacles",
                    ..
                }
            ),
            "{e}"
        );
        let o = opts(Integrator::Euler);
        assert!(dmp
            .rollout_batch(&START, &GOAL, &[Q0, Q0], &[QG, QG], (None, None), &o)
            .is_err());
        assert!(dmp
            .rollout_batch(&START, &GOAL, &[Q0], &[], (None, None), &o)
            .is_err());
        let unfitted = CartesianDmp::new(*dmp.position.config());
        let e = unfitted
            .rollout_batch(&START, &GOAL, &[Q0], &[QG], (None, None), &o)
            .unwrap_err();
        assert!(matches!(e, DmpError::NotFitted { .. }), "{e}");
    }

    #[test]
    fn a_refused_cartesian_step_or_goal_change_takes_back_both_parts() {
        for f in [Formulation::Original, Formulation::Bio, Formulation::Global] {
            let dmp = fitted(f);
            let o = ExecOptions {
                goal_filter: Some(5.0),
                ..opts(Integrator::Rk4)
            };
            let mut run = dmp.start(&START, &GOAL, Q0, QG, &o).unwrap();
            for _ in 0..30 {
                run.step(DT).unwrap();
            }
            // both goals moving under the filter
            run.set_goal(&[0.1, 0.3, -0.1], [0.3, 0.8, -0.1, 0.5])
                .unwrap();
            run.step(DT).unwrap();
            let untouched = run.clone();
            let before = snapshot(&run);
            let bad_coupling = [0.0, 0.0, 0.0, 0.0, f64::NAN, 0.0];
            let huge = [1e306; 3];
            let refused: [(&str, CartesianFeedback); 5] = [
                (
                    "NaN orientation coupling",
                    CartesianFeedback {
                        coupling: Some(&bad_coupling),
                        ..Default::default()
                    },
                ),
                (
                    "short coupling",
                    CartesianFeedback {
                        coupling: Some(&huge),
                        ..Default::default()
                    },
                ),
                (
                    "zero q",
                    CartesianFeedback {
                        q: Some([0.0; 4]),
                        ..Default::default()
                    },
                ),
                // the position part overflows after both parts stepped: both are taken back
                (
                    "an overflowing y",
                    CartesianFeedback {
                        y: Some(&huge),
                        ..Default::default()
                    },
                ),
                (
                    "an overflowing omega",
                    CartesianFeedback {
                        omega: Some([f64::MAX; 3]),
                        ..Default::default()
                    },
                ),
            ];
            for (what, fb) in refused {
                assert!(
                    run.step_with(DT, &fb).is_err(),
                    "{f:?}: {what} was accepted"
                );
                assert_eq!(snapshot(&run), before, "{f:?}: {what}");
            }
            assert!(run.step(f64::NAN).is_err() && run.step(1e3).is_err());
            // a bad orientation goal refuses the position's too
            assert!(run.set_goal(&[0.3, 0.3, 0.3], [0.0; 4]).is_err());
            assert!(run.set_goal(&[0.3, f64::NAN, 0.3], QG).is_err());
            assert_eq!(snapshot(&run), before, "{f:?}");
            assert_eq!(run.position.goal(), untouched.position.goal());
            assert_eq!(run.orientation.goal(), untouched.orientation.goal());
            let mut twin = untouched;
            for _ in 0..40 {
                run.step(DT).unwrap();
                twin.step(DT).unwrap();
                assert_eq!(snapshot(&run), snapshot(&twin), "{f:?}");
            }
        }
    }

    #[test]
    fn an_overflowing_goal_change_takes_back_both_parts() {
        let dmp = fitted(Formulation::Global);
        let mut run = dmp
            .start(&START, &GOAL, Q0, QG, &opts(Integrator::Euler))
            .unwrap();
        for _ in 0..30 {
            run.step(DT).unwrap();
        }
        let untouched = run.clone();
        let before = snapshot(&run);
        let e = run
            .set_goal(&[1e308, -1e308, 1e308], [0.3, 0.8, -0.1, 0.5])
            .unwrap_err();
        assert!(matches!(e, DmpError::NotFinite(_)), "{e}");
        assert_eq!(snapshot(&run), before);
        assert_eq!(run.orientation.exec.law, untouched.orientation.exec.law);
        assert_eq!(run.position.exec.law, untouched.position.exec.law);
        assert_eq!(run.orientation.goal(), untouched.orientation.goal());
    }
}
