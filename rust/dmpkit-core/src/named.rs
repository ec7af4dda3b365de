//! The named choices of the API, each spelled once as the Python API spells it: formulation,
//! training method, integrator, orientation branch and initial-velocity rule. Imports nothing of
//! the crate but the message helpers, so every module can use them.

use crate::display::show_text;

/// A spelling that names none of an option's choices (converted to
/// [`DmpError::UnknownOption`](crate::DmpError::UnknownOption) by `?`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct UnknownName {
    /// The option.
    pub option: &'static str,
    /// The accepted spellings, quoted.
    pub allowed: &'static str,
    /// What was given, as shown in messages.
    pub value: String,
}

/// An enum whose variants have one spelling each, parsed from and printed to the Python API.
macro_rules! named_enum {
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
            /// [`UnknownName`] naming the accepted spellings (a
            /// [`DmpError::UnknownOption`](crate::DmpError::UnknownOption) through `?`).
            pub fn parse(s: &str) -> Result<Self, UnknownName> {
                match s {
                    $($s => Ok($name::$var),)+
                    _ => Err(UnknownName {
                        option: $what,
                        allowed: concat!($("'", $s, "' "),+),
                        value: show_text(s),
                    }),
                }
            }
        }

        impl std::fmt::Display for $name {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str(self.name())
            }
        }
    };
}

named_enum!(
    /// Which transformation system (math.md §3–4).
    Formulation, "formulation", {
        /// Ijspeert et al. 2013: forcing scaled per axis by `diag(g − y₀)` (eqs. 1, 4).
        Original => "original",
        /// Hoffmann et al. 2009: forcing not scaled, start offset decays with `x` (eqs. 5, 6).
        Bio => "bio",
        /// Koutras & Doulgeri 2020: forcing scaled by `s_g R_g` (eqs. 12, 16).
        Global => "global",
    }
);

named_enum!(
    /// How weights are computed (math.md §6).
    TrainMethod, "train", {
        /// Locally weighted regression, per kernel (the paper's).
        Lwr => "lwr",
        /// Least squares over the normalised basis, optional ridge.
        Ls => "ls",
    }
);

named_enum!(
    /// Time integration of `(y, z)` (math.md §7).
    Integrator, "integrator", {
        /// Forward Euler.
        Euler => "euler",
        /// Classic fourth-order Runge–Kutta with the phase exact at the stage times.
        Rk4 => "rk4",
    }
);

named_enum!(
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

named_enum!(
    /// The initial scaled velocity `z₀` (math.md §7).
    InitialVelocity, "initial_velocity", {
        /// `z₀ = 0`.
        Zero => "zero",
        /// The demo's initial velocity mapped by the formulation, `z₀ = M τ_d ẏ_d(t₀)`.
        Demo => "demo",
    }
);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_name_parses_back() {
        for &n in Formulation::NAMES {
            assert_eq!(Formulation::parse(n).unwrap().name(), n);
        }
        for &n in Integrator::NAMES {
            assert_eq!(Integrator::parse(n).unwrap().to_string(), n);
        }
    }

    #[test]
    fn an_unknown_name_lists_the_choices() {
        let e = Branch::parse("shortest").unwrap_err();
        assert_eq!(e.option, "branch");
        assert_eq!(e.allowed, "'demo' 'short' 'long' ");
        assert_eq!(e.value, "\"shortest\"");
    }
}
