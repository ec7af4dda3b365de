//! Closed-loop execution (math.md §11): a step from a measured state, phase stopping, coupling
//! terms (a caller's and obstacle avoidance), shared by every runner kind. Allocation-free per
//! step.

use nalgebra::Dim;

use crate::basis::phase_decay;
use crate::checks::check_point;
use crate::error::Result;
use crate::execution::Execution;
use crate::linalg::{Alloc, DefaultAllocator};
use crate::obstacles::Obstacles;
use crate::system::{overflow_in_step, State};

/// What a control loop hands one step, in the system's coordinates (a point's position and
/// velocity; an orientation runner converts its quaternion and angular velocity first).
#[derive(Clone, Copy, Debug, Default)]
pub struct Feedback<'a> {
    /// The state `y` the step starts from instead of the runner's own.
    pub y: Option<&'a [f64]>,
    /// The velocity `ẏ` the step starts from (`z = τ ẏ`).
    pub yd: Option<&'a [f64]>,
    /// The squared tracking error `‖ỹ − y‖²` of phase stopping (0: none).
    pub stop_error2: f64,
    /// A coupling term `C` added to `τż` over this step.
    pub coupling: Option<&'a [f64]>,
}

impl<D: Dim> Execution<D>
where
    DefaultAllocator: Alloc<D>,
{
    /// One step of `dt` from the feedback `fb` (math.md §11), as part of a change begun by
    /// [`Execution::begin`]: the measured `y`, `ẏ` replace the state, the coupling (the
    /// caller's plus the obstacles' at the step's start state) is held over the step, and phase
    /// stopping slows the phase by `1 + α_px‖ỹ − y‖²`. Checks its inputs and `dt` before it
    /// changes anything; the caller finishes the change (a state that is not finite is then
    /// taken back).
    ///
    /// A measured velocity equal, bit for bit, to the runner's own `z/τ` leaves `z` as it is
    /// (`(z/τ)·τ` may differ from `z` in the last bit), so feeding back the runner's own state
    /// reproduces the open-loop run exactly.
    pub(crate) fn step_fed(
        &mut self,
        dt: f64,
        fb: &Feedback<'_>,
        obstacles: Option<&Obstacles>,
    ) -> Result<()> {
        self.check_feedback(fb)?;
        self.check_dt(dt)?;
        self.prepare_fed(fb, obstacles);
        let factors = self.stop_factors(dt, fb.stop_error2);
        self.advance(dt, factors);
        Ok(())
    }

    /// `fb`'s vectors have the system's dimension and are finite.
    pub(crate) fn check_feedback(&self, fb: &Feedback<'_>) -> Result<()> {
        let d = self.state.y.len();
        for (v, name) in [(fb.y, "y"), (fb.yd, "yd"), (fb.coupling, "coupling")] {
            if let Some(v) = v {
                check_point(v, d, name)?;
            }
        }
        Ok(())
    }

    /// Applies `fb` (checked) to the state: the measured state, the coupling held over the
    /// coming step, the cached right-hand side.
    pub(crate) fn prepare_fed(&mut self, fb: &Feedback<'_>, obstacles: Option<&Obstacles>) {
        let (state, scratch) = (&mut self.state, &mut self.scratch);
        let was_coupled = scratch.coupled;
        let mut dirty = false;
        if let Some(y) = fb.y {
            for (s, &v) in state.y.iter_mut().zip(y) {
                if s.to_bits() != v.to_bits() {
                    *s = v;
                    dirty = true;
                }
            }
        }
        if let Some(yd) = fb.yd {
            for (s, &v) in state.z.iter_mut().zip(yd) {
                if (*s / self.tau).to_bits() != v.to_bits() {
                    *s = v * self.tau;
                    dirty = true;
                }
            }
        }
        let coupled = fb.coupling.is_some() || obstacles.is_some_and(|o| !o.is_empty());
        if coupled || was_coupled {
            scratch.coupling.fill(0.0);
            if let Some(c) = fb.coupling {
                scratch.coupling.copy_from_slice(c);
            }
            if let Some(o) = obstacles {
                o.add_coupling(
                    state.y.as_slice(),
                    state.z.as_slice(),
                    scratch.coupling.as_mut_slice(),
                );
            }
            scratch.coupled = coupled;
            dirty = true;
        }
        if dirty {
            self.sys.refresh_coupled(&self.law, state, scratch);
        }
    }

    /// The phase's decay factors over `dt` and `dt/2` with phase stopping at the squared
    /// tracking error `error2` (math.md §11; the open-loop factors when off).
    pub(crate) fn stop_factors(&self, dt: f64, error2: f64) -> (f64, f64) {
        if self.phase_stop > 0.0 && error2 > 0.0 {
            let alpha = self.sys.alpha_x / (1.0 + self.phase_stop * error2);
            (
                phase_decay(alpha, dt, self.tau),
                phase_decay(alpha, 0.5 * dt, self.tau),
            )
        } else {
            self.sys.decay_factors(dt, self.tau)
        }
    }

    /// [`Execution::run`] with the obstacles' coupling in every step (math.md §11), sample `k`
    /// as a runner stepped with the same obstacles reports it.
    pub(crate) fn run_coupled(
        &mut self,
        steps: usize,
        dt: f64,
        obstacles: &Obstacles,
        mut check: impl FnMut(usize) -> Result<()>,
        mut sink: impl FnMut(usize, &State<D>),
    ) -> Result<()> {
        let fb = Feedback::default();
        for k in 0..=steps {
            sink(k, &self.state);
            if k < steps {
                check(k)?;
                self.begin();
                self.step_fed(dt, &fb, Some(obstacles))?;
                self.finish(overflow_in_step)?;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;

    use nalgebra::Vector3;

    use crate::config::DmpConfig;
    use crate::error::DmpError;
    use crate::named::{Formulation, Integrator};
    use crate::obstacles::Obstacles;
    use crate::options::ExecOptions;
    use crate::point::{PositionDmp, PositionRunner};

    const DT: f64 = 0.004;
    const TAU: f64 = 1.2;
    const ALPHA_X: f64 = 4.0;
    /// Round-off of one Euler step on O(1) states.
    const STEP_ROUNDOFF: f64 = 1e-14;
    /// Round-off of `(r/τ²)·τ²` for right-hand sides of order 1e2.
    const RHS_ROUNDOFF: f64 = 1e-11;
    /// `n` equal decay factors against one `exp` (math.md §11): a few ulps per step.
    const PHASE_TOL: f64 = 1e-12;
    const FORMULATIONS: [Formulation; 3] =
        [Formulation::Original, Formulation::Bio, Formulation::Global];

    /// A position DMP fitted to a curved 1.2 s motion whose start and goal differ in every
    /// coordinate.
    fn fitted(f: Formulation) -> PositionDmp {
        let t: Vec<f64> = (0..301).map(|k| k as f64 * DT).collect();
        let y: Vec<f64> = t
            .iter()
            .flat_map(|&s| {
                let u = s / TAU;
                let m = u * u * u * (10.0 - 15.0 * u + 6.0 * u * u);
                [0.4 * m, 0.3 * m + 0.1 * (3.0 * m).sin(), -0.2 * m]
            })
            .collect();
        let cfg = DmpConfig::builder()
            .n_kernels(20)
            .alpha_x(ALPHA_X)
            .formulation(f)
            .build()
            .unwrap();
        let mut dmp = PositionDmp::new(cfg);
        dmp.fit(&t, &y, None, None, None).unwrap();
        dmp
    }

    fn runner(f: Formulation, o: &ExecOptions) -> PositionRunner {
        fitted(f)
            .start(&[0.1, 0.0, 0.0], &[0.5, 0.2, -0.3], o)
            .unwrap()
    }

    fn state(r: &PositionRunner) -> [u64; 11] {
        let mut st = [0.0; 10];
        r.write_state(&mut st);
        let mut out = [0; 11];
        for (o, v) in out.iter_mut().zip(st.iter().chain(&[r.time()])) {
            *o = v.to_bits();
        }
        out
    }

    #[test]
    fn feeding_back_the_runners_own_state_is_the_open_loop_step() {
        // math.md §11: y ← ỹ_m, z ← τẏ_m reproduce the open-loop run exactly for the own state;
        // phase stopping with the own position as the robot's sees no error
        for f in FORMULATIONS {
            for integrator in [Integrator::Euler, Integrator::Rk4] {
                let o = ExecOptions {
                    integrator,
                    phase_stop: 1e3,
                    ..ExecOptions::default()
                };
                let mut open = runner(f, &o);
                let mut fed = open.clone();
                for k in 0..300 {
                    let (y, yd) = (*fed.pos(), fed.vel());
                    fed.step_with(
                        DT,
                        Some(y.as_slice()),
                        Some(yd.as_slice()),
                        Some(y.as_slice()),
                        None,
                    )
                    .unwrap();
                    open.step(DT).unwrap();
                    assert_eq!(state(&fed), state(&open), "{f:?} {integrator:?} step {k}");
                }
            }
        }
    }

    #[test]
    fn a_large_tracking_error_nearly_stops_the_phase() {
        // math.md §11: x ← x exp(−α_x dt / (τ(1 + α_px‖ỹ − y‖²))), the error held over the step
        let alpha_px = 1e4;
        for integrator in [Integrator::Euler, Integrator::Rk4] {
            let o = ExecOptions {
                tau: Some(TAU),
                integrator,
                phase_stop: alpha_px,
                ..ExecOptions::default()
            };
            let mut held = runner(Formulation::Global, &o);
            let mut open = held.clone();
            let mut want = 1.0f64;
            for _ in 0..200 {
                let actual = held.pos() + Vector3::new(0.0, 1.0, 0.0);
                let e2 = (actual - held.pos()).norm_squared();
                held.step_with(DT, None, None, Some(actual.as_slice()), None)
                    .unwrap();
                open.step(DT).unwrap();
                want *= (-ALPHA_X * DT / (TAU * (1.0 + alpha_px * e2))).exp();
            }
            assert!(
                (held.phase() - want).abs() <= PHASE_TOL * want,
                "{integrator:?}"
            );
            // the open-loop phase went a long way; the held one barely moved
            assert!(open.phase() < 0.6, "{}", open.phase());
            assert!(1.0 - held.phase() < 1e-3 * (1.0 - open.phase()));
        }
    }

    #[test]
    fn a_coupling_term_is_held_over_one_euler_step() {
        // math.md §11 with forward Euler: y₁ = y₀ + h z₀ whatever C, z₁ = z₀ + h(r₀ + C), and
        // the reported acceleration is (r(y₁, z₁) + C)/τ²
        let o = ExecOptions::default();
        for f in FORMULATIONS {
            let mut open = runner(f, &o);
            for _ in 0..50 {
                open.step(DT).unwrap();
            }
            let mut coupled = open.clone();
            let c = Vector3::new(5.0, -3.0, 2.0);
            coupled
                .step_with(DT, None, None, None, Some(c.as_slice()))
                .unwrap();
            open.step(DT).unwrap();
            let h = DT / coupled.tau();
            assert_eq!(coupled.pos(), open.pos(), "{f:?}");
            let dz = (coupled.exec.state.z - open.exec.state.z) - c * h;
            assert!(dz.amax() < STEP_ROUNDOFF, "{f:?}: {dz:?}");
            let s = &coupled.exec.state;
            let mut r = Vector3::zeros();
            coupled
                .exec
                .law
                .rhs_into(coupled.exec.sys.gains, &s.y, &s.z, &s.f, s.x, &mut r);
            let tau2 = coupled.tau() * coupled.tau();
            let miss = coupled.acc() * tau2 - (r + c);
            assert!(miss.amax() < RHS_ROUNDOFF, "{f:?}: {miss:?}");
        }
    }

    #[test]
    fn a_callers_coupling_acts_on_its_step_only() {
        for integrator in [Integrator::Euler, Integrator::Rk4] {
            let o = ExecOptions {
                integrator,
                ..ExecOptions::default()
            };
            let c = [5.0, -3.0, 2.0];
            let mut once = runner(Formulation::Bio, &o);
            once.step_with(DT, None, None, None, Some(&c)).unwrap();
            let mut zero = once.clone();
            let mut always = once.clone();
            for _ in 0..20 {
                // a plain step after a coupled one is the step with a zero coupling
                once.step(DT).unwrap();
                zero.step_with(DT, None, None, None, Some(&[0.0; 3]))
                    .unwrap();
                always.step_with(DT, None, None, None, Some(&c)).unwrap();
            }
            assert_eq!(state(&once), state(&zero), "{integrator:?}");
            assert_ne!(state(&once), state(&always), "{integrator:?}");
        }
    }

    #[test]
    fn feedback_is_checked_before_anything_changes() {
        let mut run = runner(Formulation::Global, &ExecOptions::default());
        run.step(DT).unwrap();
        let before = state(&run);
        // (the input named in the error, y, yd, coupling)
        type Bad<'a> = (
            &'a str,
            Option<&'a [f64]>,
            Option<&'a [f64]>,
            Option<&'a [f64]>,
        );
        let bad: [Bad; 5] = [
            ("y", Some(&[0.0, 0.0]), None, None),
            ("y", Some(&[0.0, f64::NAN, 0.0]), None, None),
            ("yd", None, Some(&[0.0; 4]), None),
            ("coupling", None, None, Some(&[f64::INFINITY, 0.0, 0.0])),
            ("coupling", None, None, Some(&[1.0])),
        ];
        for (name, y, yd, c) in bad {
            match run.step_with(DT, y, yd, None, c) {
                Err(DmpError::InvalidInput { name: n, .. }) => assert_eq!(n, name),
                other => panic!("{name}: {other:?}"),
            }
            assert_eq!(state(&run), before, "{name}");
        }
    }

    #[test]
    fn a_rollout_with_obstacles_is_a_runner_stepped_with_them() {
        // math.md §11: the rollout computes the obstacles' term inside its loop
        let dmp = fitted(Formulation::Global);
        let obstacles = Obstacles::new(&[0.3, 0.1, -0.15, 0.2, 0.15, -0.1], 1000.0, 6.0).unwrap();
        let o = ExecOptions {
            dt: DT,
            obstacles: Some(Arc::new(obstacles)),
            ..ExecOptions::default()
        };
        let (s, g) = ([0.1, 0.0, 0.0], [0.5, 0.2, -0.3]);
        let tr = dmp.rollout(&s, &g, &o).unwrap();
        let mut run = dmp.start(&s, &g, &o).unwrap();
        let mut st = [0.0; 10];
        for k in 0..tr.t.len() {
            run.write_state(&mut st);
            assert_eq!(st[..3], tr.pos[3 * k..3 * k + 3], "sample {k}");
            assert_eq!(st[3..6], tr.vel[3 * k..3 * k + 3], "sample {k}");
            assert_eq!(st[6..9], tr.acc[3 * k..3 * k + 3], "sample {k}");
            run.step(DT).unwrap();
        }
        let free = ExecOptions {
            obstacles: None,
            ..o
        };
        assert_ne!(
            dmp.rollout(&s, &g, &free).unwrap().pos,
            tr.pos,
            "the obstacles steer"
        );
    }
}
