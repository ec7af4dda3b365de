//! Step sizes for which Euler and RK4 stay stable on the transformation system (math.md §7 leaves
//! the step size to the caller; an exploding or NaN trajectory is never a useful answer).

use crate::checks::check_positive;
use crate::display::show;
use crate::error::{DmpError, Result};
use crate::gains::Gains;
use crate::named::Integrator;

/// Amplification `|R(hμ)|` per step of `integrator` on the linear part of the system,
/// `d/dt (y, z) = (1/τ) M (y, z)`, `M = [[0, 1], [−α_zβ_z, −α_z]]`, for its eigenvalue of largest
/// amplification (`h = dt/τ`). The forcing term is an input and does not change it.
fn amplification(gains: Gains, integrator: Integrator, h: f64) -> f64 {
    use nalgebra::Complex;
    let (a, b) = (gains.alpha_z, gains.beta_z);
    let disc = a * a - 4.0 * a * b;
    let (re, im) = if disc >= 0.0 {
        (0.0, 0.0)
    } else {
        (-0.5 * a, 0.5 * (-disc).sqrt())
    };
    let mus: [Complex<f64>; 2] = if disc >= 0.0 {
        let r = disc.sqrt();
        [
            Complex::new(0.5 * (-a + r), 0.0),
            Complex::new(0.5 * (-a - r), 0.0),
        ]
    } else {
        [Complex::new(re, im), Complex::new(re, -im)]
    };
    let [ra, rb] = mus.map(|mu| {
        let z = mu * h;
        let r = match integrator {
            Integrator::Euler => Complex::new(1.0, 0.0) + z,
            Integrator::Rk4 => {
                Complex::new(1.0, 0.0) + z + z * z / 2.0 + z * z * z / 6.0 + z * z * z * z / 24.0
            }
        };
        r.norm()
    });
    // a NaN or infinite amplification (absurd gains or step) is not stable: never let the
    // comparison below read it as small
    if ra.is_finite() && rb.is_finite() {
        ra.max(rb)
    } else {
        f64::INFINITY
    }
}

/// Refuses a step `dt` for which the integration of math.md §7 would diverge (math.md §7 leaves the
/// step size to the caller; an exploding or NaN trajectory is never a useful answer).
pub(crate) fn check_stable(gains: Gains, integrator: Integrator, dt: f64, tau: f64) -> Result<()> {
    // 1 + 1e-12: the marginal case |R| = 1 (e.g. Euler at dt = 4τ/α_z, critically damped)
    // does not grow; round-off must not turn it into a refusal.
    if amplification(gains, integrator, dt / tau) <= 1.0 + 1e-12 {
        return Ok(());
    }
    // the largest stable step, by bisection on h (only on this error path). No step with
    // |hμ| > 3 is stable for Euler or RK4 (RK4's region reaches |z| ≈ 2.83), so the search starts
    // below 4/ρ, ρ the largest |μ|: a huge dt (1e308) still finds the boundary in 60 halvings.
    let (a, b) = (gains.alpha_z, gains.beta_z);
    let disc = a * a - 4.0 * a * b;
    let rho = if disc >= 0.0 {
        0.5 * (a + disc.sqrt())
    } else {
        (a * b).sqrt()
    };
    let bound = 4.0 / rho;
    let mut hi = dt / tau;
    if bound.is_finite() && bound > 0.0 && bound < hi {
        hi = bound;
    }
    let mut lo = 0.0;
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if amplification(gains, integrator, mid) <= 1.0 + 1e-12 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let largest = lo * tau;
    let setting = format!(
        "tau = {} s with alpha_z = {}, beta_z = {}",
        show(tau),
        show(gains.alpha_z),
        show(gains.beta_z)
    );
    if !(largest > 0.0 && largest.is_normal()) {
        return Err(DmpError::InvalidInput {
            name: "dt",
            reason: format!(
                "no step size integrates {setting} stably: the gains are too large for \
                 floating-point arithmetic; use gains of a usable size (alpha_z = 4 beta_z, e.g. \
                 80 and 20) or a larger tau"
            ),
        });
    }
    let other = match integrator {
        Integrator::Euler => "integrator='rk4' or a larger tau",
        Integrator::Rk4 => "a larger tau",
    };
    Err(DmpError::InvalidInput {
        name: "dt",
        reason: format!(
            "dt = {} s is too large for {setting}: the {} integration would diverge; use dt <= \
             {largest:.4e} s (or {other})",
            show(dt),
            integrator.name(),
        ),
    })
}

/// A runner's step check: `dt > 0` and stable, skipped when `dt` equals the last step size
/// checked (`checked`, updated), so a fixed-period control loop pays one comparison per step.
#[inline]
pub(crate) fn check_step(
    checked: &mut f64,
    gains: Gains,
    integrator: Integrator,
    dt: f64,
    tau: f64,
) -> Result<()> {
    if dt != *checked {
        check_positive("dt", dt)?;
        check_stable(gains, integrator, dt, tau)?;
        *checked = dt;
    }
    Ok(())
}
