//! The one error type of the core. Every variant carries what was wrong and what to do; the
//! binding crate maps all of them to `dmpkit.DMPError` (a `ValueError`), except
//! [`DmpError::OutOfMemory`] (`MemoryError`) and [`DmpError::Interrupted`] (`KeyboardInterrupt`).

use thiserror::Error;

use crate::display::show_bytes;
use crate::named::{Formulation, UnknownName};

/// Everything that can go wrong on user input. No public function of the core panics instead.
///
/// New variants may be added: match with a wildcard arm.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum DmpError {
    /// A scalar parameter outside its admissible range.
    #[error("{name} must be {requirement}, got {value}")]
    InvalidParameter {
        /// The parameter.
        name: &'static str,
        /// What it must be.
        requirement: &'static str,
        /// What it was.
        value: String,
    },
    /// An array argument with wrong length, non-finite values, unsorted times, etc.
    #[error("{name}: {reason}")]
    InvalidInput {
        /// The argument.
        name: &'static str,
        /// What is wrong with it and what to do.
        reason: String,
    },
    /// An unknown option string.
    #[error("{name} must be one of {allowed}, got {value}")]
    UnknownOption {
        /// The option.
        name: &'static str,
        /// The accepted spellings.
        allowed: &'static str,
        /// What was given (cut to a readable length).
        value: String,
    },
    /// A model used before `fit`.
    #[error("the {what} is not fitted: call fit(...) with a demonstration first")]
    NotFitted {
        /// The kind of model.
        what: &'static str,
    },
    /// A demonstration the chosen formulation cannot encode (math.md §6, paper section III):
    /// `original` with a start and goal sharing a coordinate, `global` with a demonstration
    /// that ends where it starts.
    #[error("{reason}")]
    NotEncodable {
        /// The formulation that refuses it.
        formulation: Formulation,
        /// The coordinate at fault (`original`), if one is.
        coordinate: Option<usize>,
        /// What was wrong and what to do.
        reason: String,
    },
    /// A fit that cannot produce usable weights whatever the formulation: derivatives or
    /// weights that overflow, kernels too narrow to represent, a least-squares solve that fails.
    #[error("{0}")]
    TrainingFailed(String),
    /// An execution the chosen formulation cannot perform (math.md §7): `global` with a goal
    /// equal to its start.
    #[error("{reason}")]
    DegenerateExecution {
        /// The formulation that refuses it.
        formulation: Formulation,
        /// What was wrong and what to do.
        reason: String,
    },
    /// A rotation specification that cannot give R_g (math.md §5).
    #[error("rotation: {0}")]
    InvalidRotation(String),
    /// A call that would need more memory than the limit allows (see `memory`).
    #[error(
        "{what} needs {} of memory, more than the limit of {}; {hint} (or raise the limit \
         with dmpkit.set_memory_limit)",
        show_bytes(*bytes),
        show_bytes(*limit as u128)
    )]
    TooLarge {
        /// The call and its sizes.
        what: String,
        /// The bytes it needs.
        bytes: u128,
        /// The limit in force.
        limit: u64,
        /// What to do instead.
        hint: String,
    },
    /// The allocator refused memory within the limit (the machine is short of memory).
    #[error("out of memory: could not allocate {}", show_bytes(*bytes))]
    OutOfMemory {
        /// The bytes that could not be allocated.
        bytes: u128,
    },
    /// The caller asked a long call to stop (Ctrl-C from Python).
    #[error("interrupted")]
    Interrupted,
    /// A computation whose values overflowed the range of floating-point numbers.
    #[error("{0}")]
    NotFinite(String),
}

impl From<UnknownName> for DmpError {
    fn from(e: UnknownName) -> Self {
        DmpError::UnknownOption {
            name: e.option,
            allowed: e.allowed,
            value: e.value,
        }
    }
}

/// Result alias of the core.
pub type Result<T> = std::result::Result<T, DmpError>;
