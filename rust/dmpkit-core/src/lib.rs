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
//! let traj = dmp.rollout(&[0.0, 0.0, 0.0], &[0.0, 2.0, 1.0], 0.002, None,
//! &ExecOptions::default())?;
//! assert_eq!(traj.t.len(), 501);
//! # Ok::<(), dmpkit_core::DmpError>(())
//! ```
#![warn(missing_docs)]

mod basis;
mod cartesian;
mod clik;
mod closed_loop;
mod config;
pub mod constants;
mod error;
mod execution;
mod fastexp;
mod formulation;
pub mod interrupt;
mod least_squares;
mod linalg;
pub mod memory;
mod model_file;
mod options;
mod orientation;
mod parallel;
mod point;
mod rotation;
mod semi_normal;
mod so3;
mod stability;
mod system;
mod train;

pub use basis::{decay_phase, phase_decay, Basis};
pub use cartesian::{CartesianDmp, CartesianFeedback, CartesianRunner};
pub use clik::{track as clik_track, ClikGains, ClikTrack, DhArm, PoseReference};
pub use closed_loop::{Feedback, Obstacles};
pub use config::{DmpConfig, DmpConfigBuilder, Gains};
pub use error::{DmpError, Result};
pub use execution::step_count;
pub use formulation::Formulation;
pub use linalg::{Dim, Dyn, U3};
pub use model_file::{
    from_doc, from_json, to_doc, to_json, Model, ModelDoc, PartDoc, FORMAT_NAME, FORMAT_VERSION,
};
pub use options::{Branch, ExecOptions, InitialVelocity, Integrator, TrainMethod};
pub use orientation::{OrientationDmp, OrientationFit, OrientationRunner, OrientationTrajectory};
pub use point::{
    Dmp, DynDmp, PointFit, PositionDmp, PositionFit, PositionRunner, PositionTrajectory, Runner,
    Trajectory,
};
pub use rotation::{demo_plane_normal, free_rotation_nd, scaling_rotation, RotationSpec};
pub use so3::{angular_velocity, jl, jl_inv, quat_exp, quat_log, rodrigues, Quat};
pub use system::Trained;
