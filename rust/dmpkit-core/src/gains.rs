//! The gains of the transformation system, shared by every formulation (math.md §3).

/// DMP gains shared by every formulation: `τż = α_z(β_z(g − y) − z) + …` (math.md §3).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gains {
    /// α_z > 0.
    pub alpha_z: f64,
    /// β_z > 0 (`α_z = 4β_z` is critically damped).
    pub beta_z: f64,
}

impl Gains {
    /// `α_z β_z`, the stiffness of the attractor and the scale of `bio`'s forcing.
    #[inline]
    pub fn stiffness(self) -> f64 {
        self.alpha_z * self.beta_z
    }
}
