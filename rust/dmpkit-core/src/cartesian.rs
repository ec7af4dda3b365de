//! Cartesian DMPs: a position and an orientation system sharing one phase, one τ and one time
//! grid (the paper's setting).

use nalgebra::Vector3;

use crate::basis::decay_phase;
use crate::closed_loop::Feedback;
use crate::config::check_point;
use crate::config::DmpConfig;
use crate::error::{DmpError, Result};
use crate::execution::{check_finite_output, check_output_memory, grid, write_point};
use crate::interrupt::Ticker;
use crate::memory;
use crate::options::{ExecOptions, Integrator};
use crate::orientation::{OrientationDmp, OrientationRunner, OrientationTrajectory};
use crate::point::{PositionDmp, PositionRunner, Trajectory};
use crate::rotation::RotationSpec;
use crate::so3::Quat;
use crate::system::{check_fit_memory, overflow_in_step};

/// Above this many demonstration samples the two parts are fitted one after the other on the
/// calling thread, where the fit can be interrupted (each part's kernel loop still uses every
/// core); below it they run side by side (a few milliseconds at most).
const SIDE_BY_SIDE_MAX_SAMPLES: usize = 200_000;

/// Position and orientation DMPs trained on one demonstration with one set of parameters.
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
    /// `ori_rotation` the orientation's (math.md §5). The two parts share the phase and the kernel
    /// activations, computed once per step.
    ///
    /// # Errors
    /// Those of the two parts' rollouts.
    #[allow(clippy::too_many_arguments)]
    pub fn rollout(
        &self,
        start: &[f64],
        goal: &[f64],
        q0: [f64; 4],
        qg: [f64; 4],
        dt: f64,
        duration: Option<f64>,
        opts: &ExecOptions,
        ori_rotation: &RotationSpec,
    ) -> Result<(Trajectory, OrientationTrajectory)> {
        self.check_fitted()?;
        let fit = self.position.require_fit()?;
        let (tau, steps) = grid(&fit.sys, dt, duration, opts)?;
        let mut run = self.start(start, goal, q0, qg, opts, ori_rotation)?;
        let n = steps + 1;
        // position 9 and orientation 13 values per sample; time and phase of each part
        check_output_memory(1, n, 22, 4)?;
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
        ori_rotation: &RotationSpec,
    ) -> Result<CartesianRunner> {
        self.check_fitted()?;
        let o_opts = ExecOptions {
            rotation: ori_rotation.clone(),
            obstacles: None,
            ..opts.clone()
        };
        Ok(CartesianRunner {
            position: self.position.start(start, goal, opts)?,
            orientation: self.orientation.start(q0, qg, &o_opts)?,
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
        // 3-D states are plain values: copying them does not allocate
        let (p, o) = (
            self.position.exec.state.clone(),
            self.orientation.exec.state.clone(),
        );
        let time = self.position.exec.time;
        let factors = self
            .position
            .exec
            .sys
            .decay_factors(dt, self.position.exec.tau);
        step_pair(self, dt, factors);
        if self.position.exec.state.is_finite() && self.orientation.exec.state.is_finite() {
            return Ok(());
        }
        self.position.exec.state = p;
        self.orientation.exec.state = o;
        self.position.exec.time = time;
        self.orientation.exec.time = time;
        Err(overflow_in_step())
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
        let obstacles = self.position.obstacles.clone();
        self.position.exec.prepare_fed(&pfb, obstacles.as_deref());
        self.orientation.exec.prepare_fed(&ofb, None);
        let factors = self.position.exec.stop_factors(dt, error2);
        step_pair(self, dt, factors);
        let finite =
            self.position.exec.state.is_finite() && self.orientation.exec.state.is_finite();
        let goals = if finite {
            self.apply_goals(p_next, o_next)
        } else {
            Err(overflow_in_step())
        };
        if let Err(e) = goals {
            self.position.exec.undo_step();
            self.orientation.exec.undo_step();
            return Err(e);
        }
        Ok(())
    }

    /// The filtered goals of the next step, both or neither.
    fn apply_goals(&mut self, p_next: bool, o_next: Option<Quat>) -> Result<()> {
        let saved_goal = self.position.goal_now;
        if p_next {
            self.position.apply_next_goal()?;
        }
        if let Some(g) = o_next {
            if let Err(e) = self.orientation.change_goal(g) {
                if p_next {
                    // the work space holds the previous law after the exchange
                    let p = &mut self.position;
                    let w = p
                        .goal_work
                        .as_deref_mut()
                        .expect("a goal filter's work space");
                    p.exec.swap_law(&mut w.law)?;
                    p.goal_now = saved_goal;
                }
                return Err(e);
            }
        }
        Ok(())
    }

    /// Changes both goals; on error nothing changes.
    ///
    /// # Errors
    /// Those of the two parts' `set_goal`.
    pub fn set_goal(&mut self, goal: &[f64], qg: [f64; 4]) -> Result<()> {
        let mut p = self.position.clone();
        p.set_goal(goal)?;
        self.orientation.set_goal(qg)?;
        self.position = p;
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
