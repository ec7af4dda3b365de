//! Point obstacles and the steering-angle coupling term that avoids them (math.md §11), and the
//! check of the phase-stopping gain: closed-loop parameters a runner is started with.

use nalgebra::Vector3;

use crate::display::show;
use crate::error::{DmpError, Result};

/// Point obstacles avoided by the steering-angle coupling term of Hoffmann, Pastor, Park &
/// Schaal (ICRA 2009), one term per obstacle, summed (math.md §11):
/// `C = Σ_o γ R_o v φ_o exp(−β φ_o)`, with `v = z = τẏ`, `φ_o` the angle between `o − y` and `v`
/// and `R_o` the rotation by +90° about `(o − y) × v`, so `R_o v = r̂ × v`.
#[derive(Clone, Debug, PartialEq)]
pub struct Obstacles {
    centers: Vec<Vector3<f64>>,
    gamma: f64,
    beta: f64,
}

impl Obstacles {
    /// Obstacles at `centers` (`M` rows of 3 values, row-major), with gains `γ ≥ 0`, `β ≥ 0`.
    ///
    /// # Errors
    /// `InvalidInput` naming `centers`, `gamma` or `beta` for a non-finite or negative value or
    /// a length that is not a multiple of 3.
    pub fn new(centers: &[f64], gamma: f64, beta: f64) -> Result<Self> {
        if centers.len() % 3 != 0 {
            return Err(DmpError::InvalidInput {
                name: "centers",
                reason: format!(
                    "{} values: give the obstacle centres as an array of shape (M, 3), metres",
                    centers.len()
                ),
            });
        }
        if let Some(k) = centers.iter().position(|v| !v.is_finite()) {
            return Err(DmpError::InvalidInput {
                name: "centers",
                reason: format!(
                    "obstacle {} has a value that is not finite ({}); give finite positions",
                    k / 3,
                    show(centers[k])
                ),
            });
        }
        for (name, v) in [("gamma", gamma), ("beta", beta)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(DmpError::InvalidInput {
                    name,
                    reason: format!("must be a finite number >= 0, got {}", show(v)),
                });
            }
        }
        Ok(Obstacles {
            centers: centers
                .chunks_exact(3)
                .map(Vector3::from_column_slice)
                .collect(),
            gamma,
            beta,
        })
    }

    /// A bound `k` of the term's gain, linear in the velocity: `‖C‖ ≤ k ‖v‖` with
    /// `k = M γ max_φ φ e^{−βφ}` over `φ ∈ [0, π]`, i.e. `M γ/(βe)` (at `φ = 1/β`) or
    /// `M γ π e^{−βπ}` when `β < 1/π`. The step-size check counts it as a gyroscopic damping term
    /// `±ik` (math.md §7, §11): the `M` terms can all steer one way, so it sums them.
    pub fn gain(&self) -> f64 {
        let per_radian = if self.beta * std::f64::consts::PI >= 1.0 {
            1.0 / (self.beta * std::f64::consts::E)
        } else {
            std::f64::consts::PI * (-self.beta * std::f64::consts::PI).exp()
        };
        self.centers.len() as f64 * self.gamma * per_radian
    }

    /// Number of obstacles.
    pub fn len(&self) -> usize {
        self.centers.len()
    }

    /// Whether there is none.
    pub fn is_empty(&self) -> bool {
        self.centers.is_empty()
    }

    /// Adds the coupling of every obstacle at position `y` and scaled velocity `z = τẏ` to
    /// `out` (3 values each). An obstacle contributes nothing when `v = 0`, when `y` is at its
    /// centre, or when `v` points exactly at it or away from it (`(o − y) × v = 0`: no plane to
    /// steer in; the term's known blind spot, math.md §11).
    #[inline]
    pub fn add_coupling(&self, y: &[f64], z: &[f64], out: &mut [f64]) {
        let (y, v) = (Vector3::from_column_slice(y), Vector3::from_column_slice(z));
        let mut c = Vector3::zeros();
        for o in &self.centers {
            let d = o - y;
            let r = d.cross(&v);
            let rn = r.norm();
            if rn == 0.0 {
                continue;
            }
            let phi = rn.atan2(d.dot(&v));
            let rv = (r / rn).cross(&v);
            c += rv * (self.gamma * phi * (-self.beta * phi).exp());
        }
        for (o, ci) in out.iter_mut().zip(c.iter()) {
            *o += ci;
        }
    }
}

/// The phase stopping gain `α_px`: finite and ≥ 0.
pub fn check_phase_stop(alpha_px: f64) -> Result<()> {
    if alpha_px.is_finite() && alpha_px >= 0.0 {
        Ok(())
    } else {
        Err(DmpError::InvalidInput {
            name: "phase_stop",
            reason: format!(
                "must be a finite number >= 0 (0: off), got {}",
                show(alpha_px)
            ),
        })
    }
}
