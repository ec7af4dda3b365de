//! The parameters of a DMP (math.md §2, 3, 6), built and checked once, and the checks of the
//! arguments every model shares (time stamps, curves, points).

use crate::constants::{MAX_KERNELS, MIN_STEP_REL};
use crate::error::{show, DmpError, Result};
use crate::formulation::Formulation;
use crate::options::TrainMethod;

/// DMP gains shared by every formulation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gains {
    /// α_z > 0.
    pub alpha_z: f64,
    /// β_z > 0.
    pub beta_z: f64,
}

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
                requirement: "an integer in [2, 1000000]",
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

/// Checks that `v` is a finite number > 0 (dt, τ, durations, gains).
pub fn check_positive(name: &'static str, v: f64) -> Result<()> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(DmpError::InvalidParameter {
            name,
            requirement: "a finite number > 0",
            value: show(v),
        })
    }
}

/// Checks a demonstration time vector: ≥ 3 finite, strictly increasing samples (math.md §6), and
/// no step below `MIN_STEP_REL` times the median step (a near-duplicate stamp: the numerical
/// derivatives over it would amplify the position noise by the inverse ratio).
pub fn check_times(t: &[f64]) -> Result<()> {
    if t.len() < 3 {
        return Err(DmpError::InvalidInput {
            name: "t",
            reason: format!(
                "a demonstration needs at least 3 samples (second-order derivatives), got {}",
                t.len()
            ),
        });
    }
    if let Some(k) = t.iter().position(|v| !v.is_finite()) {
        return Err(DmpError::InvalidInput {
            name: "t",
            reason: format!("t[{k}] = {} is not finite", show(t[k])),
        });
    }
    if let Some(k) = t.windows(2).position(|w| w[1] <= w[0]) {
        return Err(DmpError::InvalidInput {
            name: "t",
            reason: format!(
                "time stamps must be strictly increasing, but t[{}] = {} <= t[{k}] = {}",
                k + 1,
                show(t[k + 1]),
                show(t[k])
            ),
        });
    }
    // the median is at most the longest step: when no step is below MIN_STEP_REL times the
    // longest, none is below that fraction of the median, and the median (a sort) is not needed
    let (shortest, longest) = t.windows(2).fold((f64::INFINITY, 0.0f64), |(lo, hi), w| {
        let d = w[1] - w[0];
        (lo.min(d), hi.max(d))
    });
    if shortest >= MIN_STEP_REL * longest {
        return Ok(());
    }
    let mut steps: Vec<f64> = crate::memory::with_capacity(t.len() - 1)?;
    steps.extend(t.windows(2).map(|w| w[1] - w[0]));
    let median = median(&mut steps);
    if let Some(k) = t
        .windows(2)
        .position(|w| w[1] - w[0] < MIN_STEP_REL * median)
    {
        return Err(DmpError::InvalidInput {
            name: "t",
            reason: format!(
                "t[{}] - t[{k}] = {} s is less than {} of the median step {} s: a duplicated \
                 or mistimed sample (its numerical derivatives would be meaningless); drop \
                 sample {} or resample the demonstration",
                k + 1,
                show(t[k + 1] - t[k]),
                show(MIN_STEP_REL),
                show(median),
                k + 1
            ),
        });
    }
    Ok(())
}

/// The median as `numpy.median` defines it (the mean of the two middle values for an even
/// count); reorders `v`. `v` is not empty.
fn median(v: &mut [f64]) -> f64 {
    let n = v.len();
    let cmp = |a: &f64, b: &f64| a.total_cmp(b);
    let (_, &mut hi, _) = v.select_nth_unstable_by(n / 2, cmp);
    if n % 2 == 1 {
        return hi;
    }
    let lo = v[..n / 2].iter().copied().fold(f64::NEG_INFINITY, f64::max);
    0.5 * (lo + hi)
}

/// Checks a sampled curve: `n` finite samples of `dim` values, row-major (`n × dim`).
pub fn check_curve(v: &[f64], n: usize, dim: usize, name: &'static str) -> Result<()> {
    if v.len() != n * dim {
        return Err(DmpError::InvalidInput {
            name,
            reason: format!(
                "expected {n} samples of {dim} values (one per time stamp), got {} values",
                v.len()
            ),
        });
    }
    if let Some(i) = v.iter().position(|c| !c.is_finite()) {
        let k = i / dim.max(1);
        let sample: Vec<String> = v[k * dim..(k + 1) * dim].iter().map(|c| show(*c)).collect();
        return Err(DmpError::InvalidInput {
            name,
            reason: format!("sample {k} is not finite: [{}]", sample.join(", ")),
        });
    }
    Ok(())
}

/// Checks that a start, goal or normal has `dim` finite values.
pub fn check_point(v: &[f64], dim: usize, name: &'static str) -> Result<()> {
    if v.len() != dim {
        return Err(DmpError::InvalidInput {
            name,
            reason: format!(
                "expected shape ({dim},) (the model's dimension), got ({},)",
                v.len()
            ),
        });
    }
    if v.iter().all(|c| c.is_finite()) {
        Ok(())
    } else {
        let shown: Vec<String> = v.iter().map(|c| show(*c)).collect();
        Err(DmpError::InvalidInput {
            name,
            reason: format!("must be finite, got [{}]", shown.join(", ")),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_is_numpys() {
        assert_eq!(median(&mut [3.0, 1.0, 2.0, 10.0]), 2.5);
        assert_eq!(median(&mut [3.0, 1.0, 2.0]), 2.0);
    }

    #[test]
    fn builder_checks_every_parameter() {
        assert!(DmpConfig::builder().n_kernels(1).build().is_err());
        assert!(DmpConfig::builder().gains(-1.0, 1.0).build().is_err());
        assert!(DmpConfig::builder().gains(1e200, 1e200).build().is_err());
        assert!(DmpConfig::builder().ridge(f64::NAN).build().is_err());
        assert!(DmpConfig::builder().kernel_width(0.0).build().is_err());
        assert_eq!(DmpConfig::builder().build().unwrap(), DmpConfig::default());
    }
}
