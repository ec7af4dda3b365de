//! Thresholds fixed by docs/math.md, one name each. Mirrored by `python/dmpkit/_constants.py`; a
//! pytest compares the two through the bindings.

/// Smallest admissible quaternion norm before normalisation (math.md §1).
pub const QUAT_MIN_NORM: f64 = 1e-6;
/// Below this angle the J_l / J_l⁻¹ / ω̇ coefficients use their series (math.md §1).
pub const SERIES_ANGLE: f64 = 0.1;
/// `original`: a demo coordinate with `|Δ_j| ≤ this·‖Δ‖` cannot be encoded (math.md §6).
pub const ORIGINAL_REFUSE_REL: f64 = 1e-6;
/// `original`: warn when `|Δ_j| < this·‖Δ‖` (amplified more than 100×) (math.md §6).
pub const ORIGINAL_WARN_REL: f64 = 1e-2;
/// `global`: refuse a demo with `‖Δ‖ ≤ this·max_k‖y_k − y₀‖` (math.md §6) and an execution with
/// `‖g − y₀‖ ≤ this·‖Δ‖` (math.md §7).
pub const GLOBAL_REFUSE_REL: f64 = 1e-6;
/// `free` R_g: directions count as parallel when `‖n_d × n‖ ≤ this` (math.md §5).
pub const FREE_PARALLEL_TOL: f64 = 1e-12;
/// `workbench` R_g: identity when `‖n − n_d‖ ≤ this` (math.md §5).
pub const WORKBENCH_IDENTITY_TOL: f64 = 1e-12;
/// `workbench` R_g: fall back to `free` when `‖(I − p̂p̂ᵀ)p̂_W‖ ≤ this` (math.md §5).
pub const WORKBENCH_FALLBACK_TOL: f64 = 1e-9;
/// `planar` R_g: a normal whose projection is `≤ this·‖p̂‖` is an error (math.md §5).
pub const PLANAR_PROJECTION_TOL: f64 = 1e-6;
/// `planar` R_g: `|p̂_dᵀA| ≤ this·Σ_k‖y_k − y₀‖‖y_{k+1} − y_k‖` is round-off: the demo has no
/// turning sense (math.md §5 leaves "round-off level" open; ARCHITECTURE.md fixes this choice).
pub const PLANAR_TURN_TOL: f64 = 1e-12;
/// `custom` R_g: `max|RᵀR − I|` and `|det R − 1|` must be `≤ this` (math.md §5).
pub const CUSTOM_ORTHONORMAL_TOL: f64 = 1e-9;
/// `custom` R_g: `‖R n_d − n‖` must be `≤ this` (math.md §5).
pub const CUSTOM_DIRECTION_TOL: f64 = 1e-6;
/// Largest orientation error `‖e_Q‖` (rad) an execution may reach: beyond it the rotation the
/// error describes, `exp(−e_Q/2)`, is no longer resolved to 1e-10 rad (the spacing of doubles
/// near `5e5`), so the quaternion output would be finite garbage. No motion turns 80 000 times.
pub const ORIENTATION_ERROR_MAX: f64 = 1e6;
/// `train = "ls"` without ridge: warn when `cond(Φ)` exceeds this (math.md §6). Evenly spread
/// samples give 200–700 with the default kernel width and at most 1e6 up to `kernel_width = 2`
/// (400 kernels; wider kernels pass 1e8 at a few hundred, their weights large and alternating).
/// Beyond it the samples fix some combinations of the weights 1e8 times more weakly than
/// others, so a relative error of 1e-8 in the targets (their numerical derivatives err far more)
/// moves the weights by their own size: they are no longer determined by the demonstration (a
/// gap in the samples: weights of 1e8 and a reproduction a kilometre off).
pub const ILL_CONDITIONED_COND: f64 = 1e8;
/// Kernels whose shifted activation is below this may be skipped in the forcing sum (math.md §2).
pub const KERNEL_NEGLIGIBLE: f64 = 1e-16;
/// Largest number of samples a whole-trajectory call returns; longer runs step a runner.
pub const MAX_ROLLOUT_SAMPLES: usize = 50_000_000;
/// Largest number of kernels accepted.
pub const MAX_KERNELS: usize = 1_000_000;
/// A demonstration time step below this fraction of the median step is refused: numerical
/// derivatives over it amplify the position noise by the inverse ratio (a 1 ns step in a 500 Hz
/// log turns millimetres into kilometres), and no logger produces such a step on purpose.
pub const MIN_STEP_REL: f64 = 1e-3;
/// Default bound on the bytes one call may allocate for its result or its work arrays
/// (2 GiB); adjustable at run time (`set_memory_limit`).
pub const DEFAULT_MEMORY_LIMIT: u64 = 2 << 30;
/// Largest model file a reader accepts: a model at the kernel limit (10⁶ kernels, position and
/// orientation) is about 0.4 GB of pretty-printed JSON; anything larger is not a model.
pub const MAX_MODEL_FILE_BYTES: u64 = 512 << 20;
