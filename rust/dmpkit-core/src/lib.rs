//! # dmpkit-core
//!
//! Cartesian Dynamic Movement Primitives in pure Rust: the original (Ijspeert et al. 2013),
//! biologically inspired (Hoffmann et al. 2009) and globally scaled (Koutras & Doulgeri,
//! RO-MAN 2020) formulations, for position and unit-quaternion orientation.
//!
//! The contract is the project's `SPEC.md`; section numbers in doc comments refer to it.
//! Every public function returns [`DmpError`] instead of panicking on user input.
//!
//! ```
//! use dmpkit_core::{DmpConfig, ExecOptions, Formulation, PositionDmp, TrainMethod};
//! use nalgebra::Vector3;
//!
//! let t: Vec<f64> = (0..=500).map(|k| k as f64 * 0.002).collect();
//! let y: Vec<Vector3<f64>> = t
//!     .iter()
//!     .map(|&s| {
//!         let u = s * s * s * (10.0 - 15.0 * s + 6.0 * s * s); // minimum jerk on [0, 1]
//!         Vector3::new(u, 0.5 * u, (std::f64::consts::PI * u).sin() * 0.2)
//!     })
//!     .collect();
//! let cfg = DmpConfig::new(30, 40.0, 10.0, 4.61, Formulation::Global, TrainMethod::Lwr, 0.0, 1.0)?;
//! let mut dmp = PositionDmp::new(cfg);
//! dmp.fit(&t, &y, None, None, None)?;
//! let traj = dmp.rollout(&Vector3::zeros(), &Vector3::new(0.0, 2.0, 1.0), 0.002, None, &ExecOptions::default())?;
//! assert_eq!(traj.t.len(), 501);
//! # Ok::<(), dmpkit_core::DmpError>(())
//! ```

pub mod basis;
pub mod cartesian;
pub mod constants;
pub mod error;
pub mod formulation;
pub mod interrupt;
pub mod least_squares;
pub mod memory;
pub mod orientation;
pub mod parallel;
pub mod position;
pub mod rotation;
pub mod serde;
pub mod so3;
pub mod system;
pub mod train;

pub use cartesian::{CartesianDmp, CartesianRunner};
pub use error::{DmpError, Result};
pub use formulation::{
    Branch, ExecOptions, Formulation, Gains, InitialVelocity, Integrator, TrainMethod,
};
pub use orientation::{OrientationDmp, OrientationFit, OrientationRunner, OrientationTrajectory};
pub use position::{PositionDmp, PositionFit, PositionRunner, PositionTrajectory};
pub use rotation::{demo_plane_normal, scaling_rotation, RotationSpec};
pub use serde::{from_json, to_json, Model};
pub use so3::Quat;
pub use system::DmpConfig;
