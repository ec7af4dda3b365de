//! The parameters of a DMP (math.md §2, 3, 6), built and checked once.

use crate::checks::check_positive;
use crate::constants::MAX_KERNELS;
use crate::display::show;
use crate::error::{DmpError, Result};
use crate::gains::Gains;
use crate::named::{Formulation, TrainMethod};

/// Parameters of a DMP, checked when built (math.md §2, 3, 6). Build one with
/// [`DmpConfig::builder`]; [`DmpConfig::default`] holds the defaults of the Python API.
///
/// ```
/// use dmpkit_core::{DmpConfig, Formulation};
/// let cfg = DmpConfig::builder()
///     .n_kernels(50)
///     .gains(40.0, 10.0)
///     .formulation(Formulation::Bio)
///     .build()?;
/// assert_eq!(cfg.n_kernels(), 50);
/// assert_eq!(cfg.alpha_x(), 4.61); // a default
/// # Ok::<(), dmpkit_core::DmpError>(())
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DmpConfig {
    pub(crate) n_kernels: usize,
    pub(crate) gains: Gains,
    pub(crate) alpha_x: f64,
    pub(crate) formulation: Formulation,
    pub(crate) train: TrainMethod,
    pub(crate) ridge: f64,
    pub(crate) kernel_width: f64,
}

impl Default for DmpConfig {
    /// 100 kernels, `α_z = 80`, `β_z = 20` (critically damped), `α_x = 4.61` (the phase falls
    /// to 1 % over the demonstration), `global`, LWR, no ridge, `κ = 1`.
    fn default() -> Self {
        DmpConfig {
            n_kernels: 100,
            gains: Gains {
                alpha_z: 80.0,
                beta_z: 20.0,
            },
            alpha_x: 4.61,
            formulation: Formulation::Global,
            train: TrainMethod::Lwr,
            ridge: 0.0,
            kernel_width: 1.0,
        }
    }
}

impl DmpConfig {
    /// A builder starting from the defaults.
    pub fn builder() -> DmpConfigBuilder {
        DmpConfigBuilder(DmpConfig::default())
    }
    /// Number of kernels N ≥ 2.
    pub fn n_kernels(&self) -> usize {
        self.n_kernels
    }
    /// α_z, β_z.
    pub fn gains(&self) -> Gains {
        self.gains
    }
    /// Phase decay α_x > 0.
    pub fn alpha_x(&self) -> f64 {
        self.alpha_x
    }
    /// Which transformation system.
    pub fn formulation(&self) -> Formulation {
        self.formulation
    }
    /// How weights are fitted.
    pub fn train(&self) -> TrainMethod {
        self.train
    }
    /// Ridge λ ≥ 0 for least squares.
    pub fn ridge(&self) -> f64 {
        self.ridge
    }
    /// κ > 0, scales every kernel's standard deviation.
    pub fn kernel_width(&self) -> f64 {
        self.kernel_width
    }

    /// Checks every parameter.
    fn check(self) -> Result<Self> {
        if !(2..=MAX_KERNELS).contains(&self.n_kernels) {
            return Err(DmpError::InvalidParameter {
                name: "n_kernels",
                requirement: MAX_KERNELS_TEXT,
                value: self.n_kernels.to_string(),
            });
        }
        let Gains { alpha_z, beta_z } = self.gains;
        check_positive("alpha_z", alpha_z)?;
        check_positive("beta_z", beta_z)?;
        check_positive("alpha_x", self.alpha_x)?;
        check_positive("kernel_width", self.kernel_width)?;
        // the integration multiplies the gains (α_zβ_z, α_z² in the stability check): their
        // products must be numbers too
        if !(alpha_z * beta_z).is_finite() || !(alpha_z * alpha_z).is_finite() {
            return Err(DmpError::InvalidParameter {
                name: "alpha_z, beta_z",
                requirement: "small enough that alpha_z * beta_z and alpha_z**2 are finite",
                value: format!("{} and {}", show(alpha_z), show(beta_z)),
            });
        }
        if !(self.ridge.is_finite() && self.ridge >= 0.0) {
            return Err(DmpError::InvalidParameter {
                name: "ridge",
                requirement: "a finite number >= 0",
                value: show(self.ridge),
            });
        }
        Ok(self)
    }
}

/// Builds a checked [`DmpConfig`]; every setter is optional (defaults of [`DmpConfig::default`]).
#[derive(Clone, Copy, Debug)]
pub struct DmpConfigBuilder(DmpConfig);

impl DmpConfigBuilder {
    /// Number of kernels N ≥ 2.
    pub fn n_kernels(mut self, n: usize) -> Self {
        self.0.n_kernels = n;
        self
    }
    /// α_z, β_z > 0 (`α_z = 4β_z` is critically damped).
    pub fn gains(mut self, alpha_z: f64, beta_z: f64) -> Self {
        self.0.gains = Gains { alpha_z, beta_z };
        self
    }
    /// Phase decay α_x > 0.
    pub fn alpha_x(mut self, alpha_x: f64) -> Self {
        self.0.alpha_x = alpha_x;
        self
    }
    /// Which transformation system (math.md §3).
    pub fn formulation(mut self, f: Formulation) -> Self {
        self.0.formulation = f;
        self
    }
    /// How weights are fitted (math.md §6).
    pub fn train(mut self, t: TrainMethod) -> Self {
        self.0.train = t;
        self
    }
    /// Ridge λ ≥ 0 for least squares.
    pub fn ridge(mut self, ridge: f64) -> Self {
        self.0.ridge = ridge;
        self
    }
    /// κ > 0, scales every kernel's standard deviation (math.md §2).
    pub fn kernel_width(mut self, kappa: f64) -> Self {
        self.0.kernel_width = kappa;
        self
    }
    /// The checked configuration.
    ///
    /// # Errors
    /// [`DmpError::InvalidParameter`] naming the first parameter out of range.
    pub fn build(self) -> Result<DmpConfig> {
        self.0.check()
    }
}

/// The admissible kernel counts, as messages write them (`MAX_KERNELS` in words).
const MAX_KERNELS_TEXT: &str = "an integer in [2, 1000000]";

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builder_checks_every_parameter() {
        assert!(DmpConfig::builder().n_kernels(1).build().is_err());
        assert!(DmpConfig::builder()
            .n_kernels(MAX_KERNELS + 1)
            .build()
            .is_err());
        assert!(DmpConfig::builder().gains(-1.0, 1.0).build().is_err());
        assert!(DmpConfig::builder().gains(1e200, 1e200).build().is_err());
        assert!(DmpConfig::builder().ridge(f64::NAN).build().is_err());
        assert!(DmpConfig::builder().kernel_width(0.0).build().is_err());
        assert_eq!(DmpConfig::builder().build().unwrap(), DmpConfig::default());
    }

    #[test]
    fn the_kernel_limit_is_spelled_from_the_constant() {
        assert_eq!(
            MAX_KERNELS_TEXT,
            format!("an integer in [2, {MAX_KERNELS}]")
        );
    }
}
