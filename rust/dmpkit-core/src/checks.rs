//! The checks of the arguments every model shares: positive scalars, demonstration time stamps,
//! sampled curves, points (math.md §6–7). Imports nothing of the crate above the error type.

use crate::constants::MIN_STEP_REL;
use crate::display::{show, show_all};
use crate::error::{DmpError, Result};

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
        return Err(DmpError::InvalidInput {
            name,
            reason: format!(
                "sample {k} is not finite: {}",
                show_all(&v[k * dim..(k + 1) * dim])
            ),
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
        Err(DmpError::InvalidInput {
            name,
            reason: format!("must be finite, got {}", show_all(v)),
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
    fn times_are_checked() {
        assert!(check_times(&[0.0, 1.0]).is_err());
        assert!(check_times(&[0.0, 1.0, 1.0]).is_err());
        assert!(check_times(&[0.0, f64::NAN, 2.0]).is_err());
        // a near-duplicate stamp in an otherwise regular log
        let mut t: Vec<f64> = (0..100).map(|k| k as f64 * 0.01).collect();
        t[50] = t[49] + 1e-9;
        let e = check_times(&t).unwrap_err().to_string();
        assert!(e.contains("t[50] - t[49]"), "{e}");
        assert!(check_times(&[0.0, 0.5, 2.0]).is_ok());
    }

    #[test]
    fn curves_and_points_name_what_is_wrong() {
        assert!(check_curve(&[0.0; 6], 3, 2, "y").is_ok());
        let e = check_curve(&[0.0, 1.0, f64::INFINITY, 0.0], 2, 2, "y").unwrap_err();
        assert_eq!(e.to_string(), "y: sample 1 is not finite: [inf, 0.0]");
        let e = check_point(&[1.0, 2.0], 3, "goal").unwrap_err().to_string();
        assert!(e.contains("expected shape (3,)"), "{e}");
        assert!(check_positive("dt", 0.0).is_err());
        assert!(check_positive("dt", f64::INFINITY).is_err());
    }
}
