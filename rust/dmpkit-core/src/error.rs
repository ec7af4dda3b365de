//! The one error type of the core. Every variant carries what was wrong and what to do; the
//! binding crate maps all of them to `dmpkit.DMPError` (a `ValueError`).

use thiserror::Error;

/// Everything that can go wrong on user input. No public function of the core panics instead.
#[derive(Debug, Clone, PartialEq, Error)]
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
    /// A demonstration the chosen formulation cannot encode (math.md §6).
    #[error("{0}")]
    NotEncodable(String),
    /// An execution the chosen formulation cannot perform (math.md §7).
    #[error("{0}")]
    DegenerateExecution(String),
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

/// `1234567890` bytes as "1.23 GB (1234567890 bytes)".
pub fn show_bytes(b: u128) -> String {
    let f = b as f64;
    let (v, unit) = if f >= 1e12 {
        (f / 1e12, "TB")
    } else if f >= 1e9 {
        (f / 1e9, "GB")
    } else if f >= 1e6 {
        (f / 1e6, "MB")
    } else if f >= 1e3 {
        (f / 1e3, "kB")
    } else {
        return format!("{b} bytes");
    };
    format!("{v:.2} {unit} ({b} bytes)")
}

/// A float in a message: shortest round-trip digits, with an exponent for very large or small
/// magnitudes (`1e308`, not 309 digits), like Python's `repr`.
pub fn show(v: f64) -> String {
    format!("{v:?}")
}

/// User text echoed in a message, cut to `SHOWN_CHARS` characters.
pub fn show_text(s: &str) -> String {
    const SHOWN_CHARS: usize = 80;
    let n = s.chars().count();
    if n <= SHOWN_CHARS {
        format!("{s:?}")
    } else {
        let head: String = s.chars().take(SHOWN_CHARS).collect();
        format!("{head:?}... ({n} characters)")
    }
}

/// Result alias of the core.
pub type Result<T> = std::result::Result<T, DmpError>;
