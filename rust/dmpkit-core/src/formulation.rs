//! The three formulations and the options of an execution, and the laws of SPEC 3–4 in the one
//! form the integrator needs.

use nalgebra::{Matrix3, Vector3};

use crate::error::{DmpError, Result};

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
            pub fn parse(s: &str) -> Result<Self> {
                match s {
                    $($s => Ok($name::$var),)+
                    _ => Err(DmpError::UnknownOption {
                        name: $what,
                        allowed: concat!($("'", $s, "' "),+),
                        value: crate::error::show_text(s),
                    }),
                }
            }
        }
    };
}

string_enum!(
    /// Which transformation system (SPEC 3–4).
    Formulation, "formulation", {
        /// Ijspeert et al. 2013: forcing scaled per axis by `diag(g − y₀)` (eqs. 1, 4).
        Original => "original",
        /// Hoffmann et al. 2009: forcing not scaled, start offset decays with `x` (eqs. 5, 6).
        Bio => "bio",
        /// Koutras & Doulgeri 2020: forcing scaled by `s_g R_g` (eqs. 12, 16).
        Global => "global",
    }
);

string_enum!(
    /// How weights are computed (SPEC 6).
    TrainMethod, "train", {
        /// Locally weighted regression, per kernel (the paper's).
        Lwr => "lwr",
        /// Least squares over the normalised basis, optional ridge.
        Ls => "ls",
    }
);

string_enum!(
    /// Time integration of `(y, z)` (SPEC 7).
    Integrator, "integrator", {
        /// Forward Euler.
        Euler => "euler",
        /// Classic fourth-order Runge–Kutta with the phase exact at the stage times.
        Rk4 => "rk4",
    }
);

string_enum!(
    /// Which way an orientation execution turns (SPEC 7).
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
    /// The initial scaled velocity `z₀` (SPEC 7).
    InitialVelocity, "initial_velocity", {
        /// `z₀ = 0`.
        Zero => "zero",
        /// The demo's initial velocity mapped by the formulation, `z₀ = M τ_d ẏ_d(t₀)`.
        Demo => "demo",
    }
);

/// DMP gains shared by every formulation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gains {
    /// α_z > 0.
    pub alpha_z: f64,
    /// β_z > 0.
    pub beta_z: f64,
}

/// One of the six laws of SPEC 3–4, fixed at the start of an execution, in the form
/// `τż = α_z(β_z(goal − y) − z) + m F(x) + x b`.
///
/// Orientation is written in error coordinates `y = e_Q` with `goal = 0`: then
/// `α_z(β_z(0 − e_Q) − z) = −α_z(β_z e_Q + z)` is the table's first term (see ARCHITECTURE.md).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Law {
    /// The attractor `g` (position) or `0` (orientation).
    pub goal: Vector3<f64>,
    /// `diag(g − y₀)`, `α_zβ_z I` or `s_g R_g` (orientation: `diag(e_Q,0)`, `α_zβ_z I`, `s_g R_g`).
    pub m: Matrix3<f64>,
    /// `bio`: `−α_zβ_z(g − y₀)` (orientation `α_zβ_z e_Q,0`); zero otherwise.
    pub b: Vector3<f64>,
    /// The `z₀` map of SPEC 7 (`s_gR_g`, `S_g`, `I`).
    pub z0_map: Matrix3<f64>,
}

impl Law {
    /// The right-hand side `τż` for state `(y, z)` and forcing value `f = F(x)`.
    #[inline]
    pub fn rhs(
        &self,
        gains: Gains,
        y: &Vector3<f64>,
        z: &Vector3<f64>,
        f: &Vector3<f64>,
        x: f64,
    ) -> Vector3<f64> {
        (((self.goal - y) * gains.beta_z) - z) * gains.alpha_z + self.m * f + self.b * x
    }
}

/// Per-axis ratio `diag(a) diag(d)⁻¹`; an axis with `d_j = 0` (never trained, so refused by
/// SPEC 6) maps to 0.
pub fn diag_ratio(a: &Vector3<f64>, d: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::from_diagonal(&Vector3::from_fn(|j, _| {
        if d[j] == 0.0 {
            0.0
        } else {
            a[j] / d[j]
        }
    }))
}

/// Options of one execution (SPEC 5, 7).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExecOptions {
    /// Temporal scaling τ; `None` is the demo's τ_d.
    pub tau: Option<f64>,
    /// How `R_g` is chosen (used by `global` only).
    pub rotation: crate::rotation::RotationSpec,
    /// Euler or RK4.
    pub integrator: Integrator,
    /// The `z₀` rule.
    pub initial_velocity: InitialVelocity,
    /// Orientation only: which way to turn.
    pub branch: Branch,
}

impl Default for ExecOptions {
    fn default() -> Self {
        ExecOptions {
            tau: None,
            rotation: crate::rotation::RotationSpec::Free,
            integrator: Integrator::Euler,
            initial_velocity: InitialVelocity::Zero,
            branch: Branch::Demo,
        }
    }
}
