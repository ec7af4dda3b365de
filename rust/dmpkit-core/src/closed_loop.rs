//! Closed-loop execution (math.md §11): a step from a measured state, phase stopping, coupling
//! terms (a caller's and obstacle avoidance), shared by every runner kind. Allocation-free per
//! step.

use nalgebra::{Dim, Vector3};

use crate::basis::phase_decay;
use crate::error::{DmpError, Result};
use crate::execution::Execution;
use crate::linalg::{Alloc, DefaultAllocator};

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

/// Point obstacles avoided by the steering-angle coupling term of Hoffmann, Pastor, Park &
/// Schaal (ICRA 2009), one term per obstacle, summed (math.md §11):
/// `C = Σ_o γ R_o v φ_o exp(−β φ_o)`, with `v = z = τẏ`, `φ_o` the angle between `o − y` and `v`
/// and `R_o` the rotation by +90° about `(o − y) × v`, so `R_o v = r̂ × v`.
#[derive(Clone, Debug, PartialEq)]
pub struct Obstacles {
    centers: Vec<Vector3<f64>>,
    gamma: f64,
    beta: f64,
}

impl Obstacles {
    /// Obstacles at `centers` (`M` rows of 3 values, row-major), with gains `γ ≥ 0`, `β ≥ 0`.
    ///
    /// # Errors
    /// `InvalidInput` naming `centers`, `gamma` or `beta` for a non-finite or negative value or
    /// a length that is not a multiple of 3.
    pub fn new(centers: &[f64], gamma: f64, beta: f64) -> Result<Self> {
        if centers.len() % 3 != 0 {
            return Err(DmpError::InvalidInput {
                name: "centers",
                reason: format!(
                    "{} values: give the obstacle centres as an array of shape (M, 3), metres",
                    centers.len()
                ),
            });
        }
        if let Some(k) = centers.iter().position(|v| !v.is_finite()) {
            return Err(DmpError::InvalidInput {
                name: "centers",
                reason: format!(
                    "obstacle {} has a value that is not finite ({}); give finite positions",
                    k / 3,
                    centers[k]
                ),
            });
        }
        for (name, v) in [("gamma", gamma), ("beta", beta)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(DmpError::InvalidInput {
                    name,
                    reason: format!("must be a finite number >= 0, got {v}"),
                });
            }
        }
        Ok(Obstacles {
            centers: centers
                .chunks_exact(3)
                .map(Vector3::from_column_slice)
                .collect(),
            gamma,
            beta,
        })
    }

    /// Number of obstacles.
    pub fn len(&self) -> usize {
        self.centers.len()
    }

    /// Whether there is none.
    pub fn is_empty(&self) -> bool {
        self.centers.is_empty()
    }

    /// Adds the coupling of every obstacle at position `y` and scaled velocity `z = τẏ` to
    /// `out` (3 values each). An obstacle contributes nothing when `v = 0`, when `y` is at its
    /// centre, or when `v` points exactly at it or away from it (`(o − y) × v = 0`: no plane to
    /// steer in; the term's known blind spot, math.md §11).
    #[inline]
    pub fn add_coupling(&self, y: &[f64], z: &[f64], out: &mut [f64]) {
        let (y, v) = (Vector3::from_column_slice(y), Vector3::from_column_slice(z));
        let mut c = Vector3::zeros();
        for o in &self.centers {
            let d = o - y;
            let r = d.cross(&v);
            let rn = r.norm();
            if rn == 0.0 {
                continue;
            }
            let phi = rn.atan2(d.dot(&v));
            let rv = (r / rn).cross(&v);
            c += rv * (self.gamma * phi * (-self.beta * phi).exp());
        }
        for (o, ci) in out.iter_mut().zip(c.iter()) {
            *o += ci;
        }
    }
}

/// The phase stopping gain `α_px`: finite and ≥ 0.
pub(crate) fn check_phase_stop(alpha_px: f64) -> Result<()> {
    if alpha_px.is_finite() && alpha_px >= 0.0 {
        Ok(())
    } else {
        Err(DmpError::InvalidInput {
            name: "phase_stop",
            reason: format!("must be a finite number >= 0 (0: off), got {alpha_px}"),
        })
    }
}

impl<D: Dim> Execution<D>
where
    DefaultAllocator: Alloc<D>,
{
    /// One step of `dt` from the feedback `fb` (math.md §11): the measured `y`, `ẏ` replace the
    /// state, the coupling (the caller's plus the obstacles' at the step's start state) is held
    /// over the step, and phase stopping slows the phase by `1 + α_px‖ỹ − y‖²`. On error (bad
    /// input, a bad `dt`, an overflowing step) nothing changes.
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
        self.sys.step_decaying(
            &self.law,
            self.integrator,
            &mut self.state,
            &mut self.scratch,
            dt,
            self.tau,
            factors,
        );
        if !self.state.is_finite() {
            self.undo_step();
            return Err(crate::system::overflow_in_step());
        }
        self.time += dt;
        Ok(())
    }

    /// `fb`'s vectors have the system's dimension and are finite.
    pub(crate) fn check_feedback(&self, fb: &Feedback<'_>) -> Result<()> {
        let d = self.state.y.len();
        for (v, name) in [(fb.y, "y"), (fb.yd, "yd"), (fb.coupling, "coupling")] {
            if let Some(v) = v {
                crate::config::check_point(v, d, name)?;
            }
        }
        Ok(())
    }

    /// Saves the state (for [`Execution::undo_step`]) and applies `fb` (checked) to it: the
    /// measured state, the coupling held over the coming step, the cached right-hand side.
    pub(crate) fn prepare_fed(&mut self, fb: &Feedback<'_>, obstacles: Option<&Obstacles>) {
        let (state, scratch) = (&mut self.state, &mut self.scratch);
        self.saved.assign(state);
        let was_coupled = scratch.coupled;
        self.saved_coupling.copy_from(&scratch.coupling);
        self.saved_coupled = was_coupled;
        self.saved_time = self.time;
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

    /// Takes back the last [`Execution::step_fed`] (its state, coupling and time), when what
    /// follows it in the same call is refused.
    pub(crate) fn undo_step(&mut self) {
        self.state.assign(&self.saved);
        self.scratch.coupling.copy_from(&self.saved_coupling);
        self.scratch.coupled = self.saved_coupled;
        self.time = self.saved_time;
    }
}
