//! The named options of the API (spelled as the Python API spells them) and the options of one
//! execution.

use crate::error::Result;
use crate::rotation::RotationSpec;

/// An enum whose variants have one spelling each, parsed from and printed to the Python API.
macro_rules! string_enum {
    ($(#[$m:meta])* $name:ident, $what:literal, { $($(#[$vm:meta])* $var:ident => $s:literal),+ $(,)? }) => {
        $(#[$m])*
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
        pub enum $name { $($(#[$vm])* $var),+ }

        impl $name {
            /// Every accepted spelling, in order.
            pub const NAMES: &'static [&'static str] = &[$($s),+];

            /// The option's spelling.
            pub fn name(self) -> &'static str {
                match self { $($name::$var => $s),+ }
            }

            /// Parses the spelling used by the Python API.
            ///
            /// # Errors
            /// [`DmpError::UnknownOption`](crate::DmpError::UnknownOption) naming the accepted
            /// spellings.
            pub fn parse(s: &str) -> crate::Result<Self> {
                match s {
                    $($s => Ok($name::$var),)+
                    _ => Err(crate::DmpError::UnknownOption {
                        name: $what,
                        allowed: concat!($("'", $s, "' "),+),
                        value: crate::error::show_text(s),
                    }),
                }
            }
        }
    };
}
pub(crate) use string_enum;

string_enum!(
    /// How weights are computed (math.md §6).
    TrainMethod, "train", {
        /// Locally weighted regression, per kernel (the paper's).
        Lwr => "lwr",
        /// Least squares over the normalised basis, optional ridge.
        Ls => "ls",
    }
);

string_enum!(
    /// Time integration of `(y, z)` (math.md §7).
    Integrator, "integrator", {
        /// Forward Euler.
        Euler => "euler",
        /// Classic fourth-order Runge–Kutta with the phase exact at the stage times.
        Rk4 => "rk4",
    }
);

string_enum!(
    /// Which way an orientation execution turns (math.md §7).
    Branch, "branch", {
        /// Short way when the demo turned at most half a turn, long way otherwise.
        Demo => "demo",
        /// Always the shortest rotation.
        Short => "short",
        /// Always the long way round.
        Long => "long",
    }
);

string_enum!(
    /// The initial scaled velocity `z₀` (math.md §7).
    InitialVelocity, "initial_velocity", {
        /// `z₀ = 0`.
        Zero => "zero",
        /// The demo's initial velocity mapped by the formulation, `z₀ = M τ_d ẏ_d(t₀)`.
        Demo => "demo",
    }
);

/// Options of one execution (math.md §5, 7).
#[derive(Clone, Debug, PartialEq)]
pub struct ExecOptions {
    /// Temporal scaling τ; `None` is the demo's τ_d.
    pub tau: Option<f64>,
    /// How `R_g` is chosen (used by `global` only).
    pub rotation: RotationSpec,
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
    pub obstacles: Option<std::sync::Arc<crate::closed_loop::Obstacles>>,
}

impl Default for ExecOptions {
    fn default() -> Self {
        ExecOptions {
            tau: None,
            rotation: RotationSpec::Free,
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
        crate::config::check_positive("tau", tau)?;
        Ok(tau)
    }

    /// The closed-loop options checked (math.md §11): `phase_stop ≥ 0`, `goal_filter > 0`,
    /// obstacles only for a 3-D position (`dims`).
    pub(crate) fn check_loop(&self, dims: usize) -> Result<()> {
        crate::closed_loop::check_phase_stop(self.phase_stop)?;
        if let Some(a) = self.goal_filter {
            crate::config::check_positive("goal_filter", a)?;
        }
        if self.obstacles.is_some() && dims != 3 {
            return Err(crate::error::DmpError::InvalidInput {
                name: "obstacles",
                reason: format!(
                    "obstacle avoidance steers a 3-D position; this model has {dims} \
                     dimension{}",
                    if dims == 1 { "" } else { "s" }
                ),
            });
        }
        Ok(())
    }
}
