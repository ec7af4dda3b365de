//! # dmpkit-core
//!
//! Dynamic Movement Primitives in pure Rust: the original (Ijspeert et al. 2013), biologically
//! inspired (Hoffmann et al. 2009) and globally scaled (Koutras & Doulgeri, RO-MAN 2020)
//! formulations, for points in any dimension (positions, joint angles), unit-quaternion
//! orientation, and both together on one phase (Cartesian).
//!
//! The math is stated in the project's documentation (docs/); doc comments cite its sections
//! and the paper's equations. Every public function returns [`DmpError`] instead of panicking on
//! user input.
//!
//! ```
//! use dmpkit_core::{DmpConfig, ExecOptions, Formulation, PositionDmp};
//!
//! let t: Vec<f64> = (0..=500).map(|k| k as f64 * 0.002).collect();
//! let y: Vec<f64> = t
//!     .iter()
//!     .flat_map(|&s| {
//!         let u = s * s * s * (10.0 - 15.0 * s + 6.0 * s * s); // minimum jerk on [0, 1]
//!         [u, 0.5 * u, (std::f64::consts::PI * u).sin() * 0.2]
//!     })
//!     .collect(); // (T, 3), row-major
//! let cfg = DmpConfig::builder()
//!     .n_kernels(30)
//!     .gains(40.0, 10.0)
//!     .formulation(Formulation::Global)
//!     .build()?;
//! let mut dmp = PositionDmp::new(cfg);
//! dmp.fit(&t, &y, None, None, None)?;
//! let traj = dmp.rollout(&[0.0, 0.0, 0.0], &[0.0, 2.0, 1.0], &ExecOptions::default())?;
//! assert_eq!(traj.t.len(), 501);
//! # Ok::<(), dmpkit_core::DmpError>(())
//! ```
#![warn(missing_docs, unnameable_types)]

// Modules from the leaves up: each imports only modules listed before it (a test walks the
// imports and fails on a cycle).
mod display;
mod named;
mod error;
pub mod constants;
mod linalg;
mod fastexp;
pub mod memory;
pub mod interrupt;
mod parallel;
mod checks;
mod gains;
mod obstacles;
mod so3;
mod rotation;
mod basis;
mod banded;
mod semi_normal;
mod least_squares;
mod train;
mod options;
mod config;
mod formulation;
mod stability;
mod system;
mod execution;
mod closed_loop;
mod point;
mod orientation;
mod cartesian;
mod model_file;
mod clik;

pub use basis::{decay_phase, phase_decay, Basis};
pub use cartesian::{CartesianDmp, CartesianFeedback, CartesianRunner};
pub use checks::{check_curve, check_point, check_positive, check_times};
pub use clik::{track as clik_track, ClikGains, ClikTrack, DhArm, PoseReference};
pub use closed_loop::Feedback;
pub use config::{DmpConfig, DmpConfigBuilder};
pub use display::{show, show_all, show_bytes, show_text};
pub use error::{DmpError, Result};
pub use execution::step_count;
pub use formulation::Quantity;
pub use gains::Gains;
pub use linalg::{Alloc, DefaultAllocator, Dim, Dyn, U3};
pub use model_file::{
    from_doc, from_json, to_doc, to_json, Model, ModelDoc, ParamsDoc, PartDoc, FORMAT_NAME,
    FORMAT_VERSION,
};
pub use named::{Branch, Formulation, InitialVelocity, Integrator, TrainMethod, UnknownName};
pub use obstacles::{check_phase_stop, Obstacles};
pub use options::{ExecOptions, DEFAULT_DT};
pub use orientation::{OrientationDmp, OrientationFit, OrientationRunner, OrientationTrajectory};
pub use point::{
    Dmp, DynDmp, PointFit, PositionDmp, PositionFit, PositionRunner, PositionTrajectory, Runner,
    Trajectory,
};
pub use rotation::{demo_plane_normal, free_rotation_nd, scaling_rotation, RotationSpec};
pub use so3::{angular_velocity, jl, jl_inv, quat_exp, quat_log, rodrigues, Quat};
pub use system::FittedSystem;
