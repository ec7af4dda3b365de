//! The options of one execution: one value, built once by the caller and passed whole to a
//! rollout, a batch or a runner's start (math.md §5, 7, 11).
//!
//! Adding an option: a field here (with its default and check), its use in the execution, and
//! the same option in the Python `dmpkit.options.ExecOptions` and the NumPy reference
//! (ARCHITECTURE.md, "Adding an execution option").

use std::sync::Arc;

use crate::checks::check_positive;
use crate::error::{DmpError, Result};
use crate::named::{Branch, InitialVelocity, Integrator};
use crate::obstacles::{check_phase_stop, Obstacles};
use crate::rotation::RotationSpec;

/// The step a rollout samples at when none is given (s), as in the Python API.
pub const DEFAULT_DT: f64 = 0.002;

/// Options of one execution (math.md §5, 7, 11). Rollouts read every field; a runner is stepped
/// with the caller's `dt` and ignores `dt` and `duration`.
///
/// ```
/// use dmpkit_core::{ExecOptions, Integrator};
/// let opts = ExecOptions {
///     dt: 0.001,
///     integrator: Integrator::Rk4,
///     ..ExecOptions::default()
/// };
/// assert_eq!(opts.tau, None); // the demonstration's τ_d
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct ExecOptions {
    /// Temporal scaling τ; `None` is the demo's τ_d.
    pub tau: Option<f64>,
    /// Integration step and sample spacing of a rollout (s), > 0.
    pub dt: f64,
    /// Length of a rollout (s); `None` is the demonstration's duration scaled by `τ/τ_d`.
    pub duration: Option<f64>,
    /// How `R_g` is chosen (used by `global` only); the position's for a Cartesian model.
    pub rotation: RotationSpec,
    /// A Cartesian model's orientation part: how its `R_g` is chosen (math.md §5, in
    /// rotation-vector space). Point and orientation models ignore it.
    pub orientation_rotation: RotationSpec,
    /// Euler or RK4.
    pub integrator: Integrator,
    /// The `z₀` rule.
    pub initial_velocity: InitialVelocity,
    /// Orientation only: which way to turn.
    pub branch: Branch,
    /// Phase stopping gain `α_px ≥ 0` of a runner (math.md §11; 0: off).
    pub phase_stop: f64,
    /// Goal filter gain `α_g > 0` of a runner (math.md §11; `None`: a goal change acts at once).
    pub goal_filter: Option<f64>,
    /// Point obstacles avoided by the position (3-D only; runners and rollouts).
    pub obstacles: Option<Arc<Obstacles>>,
}

impl Default for ExecOptions {
    fn default() -> Self {
        ExecOptions {
            tau: None,
            dt: DEFAULT_DT,
            duration: None,
            rotation: RotationSpec::Free,
            orientation_rotation: RotationSpec::Free,
            integrator: Integrator::Euler,
            initial_velocity: InitialVelocity::Zero,
            branch: Branch::Demo,
            phase_stop: 0.0,
            goal_filter: None,
            obstacles: None,
        }
    }
}

impl ExecOptions {
    /// `tau`, checked (> 0 and finite), or `tau_demo` when unset.
    pub(crate) fn tau_or(&self, tau_demo: f64) -> Result<f64> {
        let tau = self.tau.unwrap_or(tau_demo);
        check_positive("tau", tau)?;
        Ok(tau)
    }

    /// The closed-loop options checked (math.md §11): `phase_stop ≥ 0`, `goal_filter > 0`,
    /// obstacles only for a 3-D position (`dims`; `None`: a system without a position).
    pub(crate) fn check_loop(&self, dims: Option<usize>) -> Result<()> {
        check_phase_stop(self.phase_stop)?;
        if let Some(a) = self.goal_filter {
            check_positive("goal_filter", a)?;
        }
        if self.obstacles.is_none() {
            return Ok(());
        }
        match dims {
            Some(3) => Ok(()),
            Some(d) => Err(DmpError::InvalidInput {
                name: "obstacles",
                reason: format!(
                    "obstacle avoidance steers a 3-D position; this model has {d} dimension{}",
                    if d == 1 { "" } else { "s" }
                ),
            }),
            None => Err(DmpError::InvalidInput {
                name: "obstacles",
                reason: "obstacle avoidance steers a position; an orientation DMP has none".into(),
            }),
        }
    }

    /// The options of a Cartesian model's orientation part: its own `R_g` mode, no obstacles
    /// (they steer the position).
    pub(crate) fn orientation_part(&self) -> ExecOptions {
        ExecOptions {
            rotation: self.orientation_rotation.clone(),
            obstacles: None,
            ..self.clone()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn loop_options_are_checked() {
        let o = ExecOptions {
            phase_stop: -1.0,
            ..ExecOptions::default()
        };
        assert!(o.check_loop(Some(3)).is_err());
        let o = ExecOptions {
            goal_filter: Some(0.0),
            ..ExecOptions::default()
        };
        assert!(o.check_loop(Some(3)).is_err());
        let o = ExecOptions {
            obstacles: Some(Arc::new(Obstacles::new(&[0.0; 3], 1.0, 1.0).unwrap())),
            ..ExecOptions::default()
        };
        assert!(o.check_loop(Some(3)).is_ok());
        assert!(o
            .check_loop(Some(2))
            .unwrap_err()
            .to_string()
            .contains("2 dimensions"));
        assert!(o.check_loop(None).is_err());
        assert!(o.orientation_part().obstacles.is_none());
    }

    #[test]
    fn tau_defaults_to_the_demos() {
        let o = ExecOptions::default();
        assert_eq!(o.tau_or(1.5).unwrap(), 1.5);
        let o = ExecOptions {
            tau: Some(f64::NAN),
            ..o
        };
        assert!(o.tau_or(1.5).is_err());
    }
}
