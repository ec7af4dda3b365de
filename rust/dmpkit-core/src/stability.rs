//! Step sizes for which Euler and RK4 stay stable on the transformation system (math.md §7 leaves
//! the step size to the caller; an exploding or NaN trajectory is never a useful answer).

use crate::checks::check_positive;
use crate::display::show;
use crate::error::{DmpError, Result};
use crate::gains::Gains;
use crate::named::Integrator;
use nalgebra::{Complex, Matrix2};

/// The eigenvalues of `M = [[0, 1], [−α_zβ_z, −(α_z − ik)]]`, the linear part of the system
/// per unit `h = dt/τ` with the obstacles' term counted at its gain bound `k` (see
/// [`amplification`]); their size bounds the stable steps.
fn eigenvalues(gains: Gains, k: f64) -> [Complex<f64>; 2] {
    let (a, b) = (gains.alpha_z, gains.beta_z);
    let c = Complex::new(a, -k);
    let r = (c * c - Complex::new(4.0 * a * b, 0.0)).sqrt();
    [(-c + r) * 0.5, (-c - r) * 0.5]
}

/// The growth per step (spectral radius of the step map) of `integrator` on the linear part of
/// the system, `d/dt (y, z) = (1/τ) (M (y, z) + (0, u))`, `M = [[0, 1], [−α_zβ_z, −α_z]]`, with
/// step `h = dt/τ`. The forcing term and a caller's coupling are inputs and do not change it.
/// The obstacles' term `u = C(y, z)` turns `z` by 90° in a plane with a gain up to `k`
/// ([`crate::Obstacles::gain`]): in that plane's complex coordinate it is `u = ±ik z`, and a step
/// holds it at its value at the step's start (math.md §11). A step of RK4 with an input `u` held
/// maps `w = (y, z)` to `P(hM) w + h Q(hM) (0, u)`, `P` the degree-4 Taylor polynomial of the
/// exponential and `Q(X) = I + X/2 + X²/6 + X³/24` (Euler: `I + hM` and `I`); with `u = ik z` this
/// is a 2 × 2 complex matrix, and `−ik` gives its conjugate (the same growth).
fn amplification(gains: Gains, k: f64, integrator: Integrator, h: f64) -> f64 {
    // Euler's map is I + h(M + ik e₂e₂ᵀ), and without obstacles RK4's is P(hM): their
    // eigenvalues are R(hμ) of the eigenvalues μ, exact also at a double eigenvalue (critical
    // damping, where those of the 2 × 2 map would carry an error of √ε)
    if k == 0.0 || integrator == Integrator::Euler {
        return scalar_growth(gains, k, integrator, h);
    }
    map_growth(gains, k, integrator, h)
}

/// The spectral radius of the 2 × 2 complex step map of [`amplification`].
fn map_growth(gains: Gains, k: f64, integrator: Integrator, h: f64) -> f64 {
    let one = Matrix2::<f64>::identity();
    let x = Matrix2::new(
        0.0,
        h,
        -h * gains.alpha_z * gains.beta_z,
        -h * gains.alpha_z,
    );
    let (p, q) = match integrator {
        Integrator::Euler => (one + x, one),
        Integrator::Rk4 => {
            let x2 = x * x;
            let x3 = x2 * x;
            (
                one + x + x2 * 0.5 + x3 / 6.0 + x3 * x / 24.0,
                one + x * 0.5 + x2 / 6.0 + x3 / 24.0,
            )
        }
    };
    // the held input (0, ik z) adds h ik Q e₂ to the map's second column
    let mut a = p.map(|v| Complex::new(v, 0.0));
    for i in 0..2 {
        a[(i, 1)] += Complex::new(0.0, h * k * q[(i, 1)]);
    }
    let tr = a[(0, 0)] + a[(1, 1)];
    let det = a[(0, 0)] * a[(1, 1)] - a[(0, 1)] * a[(1, 0)];
    let r = (tr * tr - det * 4.0).sqrt();
    let growth = ((tr + r) * 0.5).norm().max(((tr - r) * 0.5).norm());
    // a NaN or infinite growth (absurd gains or step) is not stable: never let the comparison
    // below read it as small
    if growth.is_finite() {
        growth
    } else {
        f64::INFINITY
    }
}

/// `max |R(hμ)|` over the eigenvalues `μ` of `M` ([`eigenvalues`]), `R` the stability
/// polynomial of `integrator` (`1 + z`; RK4: the degree-4 Taylor polynomial of `e^z`).
fn scalar_growth(gains: Gains, k: f64, integrator: Integrator, h: f64) -> f64 {
    let [ra, rb] = eigenvalues(gains, k).map(|mu| {
        let z = mu * h;
        let one = Complex::new(1.0, 0.0);
        match integrator {
            Integrator::Euler => one + z,
            Integrator::Rk4 => one + z + z * z / 2.0 + z * z * z / 6.0 + z * z * z * z / 24.0,
        }
        .norm()
    });
    let growth = ra.max(rb);
    if ra.is_finite() && rb.is_finite() {
        growth
    } else {
        f64::INFINITY
    }
}

/// Refuses a step `dt` for which the integration of math.md §7 would diverge (math.md §7 leaves the
/// step size to the caller; an exploding or NaN trajectory is never a useful answer). `k`: the
/// obstacles' steering gain ([`crate::Obstacles::gain`]; 0 without obstacles).
pub(crate) fn check_stable(
    gains: Gains,
    k: f64,
    integrator: Integrator,
    dt: f64,
    tau: f64,
) -> Result<()> {
    // 1 + 1e-12: the marginal case |R| = 1 (e.g. Euler at dt = 4τ/α_z, critically damped)
    // does not grow; round-off must not turn it into a refusal.
    if amplification(gains, k, integrator, dt / tau) <= 1.0 + 1e-12 {
        return Ok(());
    }
    // the largest stable step, by bisection on h (only on this error path). No step with
    // |hμ| > 3 is stable for Euler or RK4 (RK4's region reaches |z| ≈ 2.83), so the search starts
    // below 4/ρ, ρ the largest |μ|: a huge dt (1e308) still finds the boundary in 60 halvings.
    // (RK4 holding the obstacles' term is stable beyond 4/ρ of `eigenvalues(k)`; its bound is
    // that of the plain system.)
    let [m1, m2] = eigenvalues(
        gains,
        if integrator == Integrator::Euler {
            k
        } else {
            0.0
        },
    );
    let bound = 4.0 / m1.norm().max(m2.norm());
    let mut hi = dt / tau;
    if bound.is_finite() && bound > 0.0 && bound < hi {
        hi = bound;
    }
    let mut lo = 0.0;
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if amplification(gains, k, integrator, mid) <= 1.0 + 1e-12 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let largest = lo * tau;
    // shown rounded down to 5 digits, so that the advised step is itself accepted
    let scale = 10f64.powf(largest.log10().floor() - 4.0);
    let shown = (largest / scale).floor() * scale;
    let obstacles = if k > 0.0 {
        format!(" and obstacles of steering gain up to {}", show(k))
    } else {
        String::new()
    };
    let setting = format!(
        "tau = {} s with alpha_z = {}, beta_z = {}{obstacles}",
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
                 80 and 20{}) or a larger tau",
                if k > 0.0 {
                    ", and a smaller obstacle gamma"
                } else {
                    ""
                }
            ),
        });
    }
    let other = match (integrator, k > 0.0) {
        (Integrator::Euler, false) => "integrator='rk4' or a larger tau",
        (Integrator::Rk4, false) => "a larger tau",
        (Integrator::Euler, true) => "integrator='rk4', a larger tau or a smaller obstacle gamma",
        (Integrator::Rk4, true) => "a larger tau or a smaller obstacle gamma",
    };
    Err(DmpError::InvalidInput {
        name: "dt",
        reason: format!(
            "dt = {} s is too large for {setting}: the {} integration would diverge; use dt <= \
             {shown:.4e} s (or {other})",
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
    k: f64,
    integrator: Integrator,
    dt: f64,
    tau: f64,
) -> Result<()> {
    if dt != *checked {
        check_positive("dt", dt)?;
        check_stable(gains, k, integrator, dt, tau)?;
        *checked = dt;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    const GAINS: Gains = Gains {
        alpha_z: 80.0,
        beta_z: 20.0,
    };

    #[test]
    fn without_obstacles_the_step_map_grows_as_the_stability_polynomial() {
        // the step map P(hM) has the eigenvalues R(hμ): the check is the one of math.md §7 (the
        // 2 × 2 map's eigenvalues carry √ε near the double eigenvalue of critical damping)
        for integrator in [Integrator::Euler, Integrator::Rk4] {
            for i in 1..200 {
                let h = 0.0002 * i as f64;
                let (m, s) = (
                    map_growth(GAINS, 0.0, integrator, h),
                    scalar_growth(GAINS, 0.0, integrator, h),
                );
                assert!(
                    (m - s).abs() <= 1e-7 * s.max(1.0),
                    "{integrator:?} h={h}: {m} vs {s}"
                );
            }
        }
    }

    #[test]
    fn for_euler_a_held_steering_term_is_a_complex_damping() {
        // Euler holds nothing it does not also evaluate: its map is I + h(M + ik e₂e₂ᵀ) exactly
        for k in [1.0, 57.8, 462.0, 1e4] {
            for i in 1..100 {
                let h = 1e-5 * i as f64;
                let (m, s) = (
                    map_growth(GAINS, k, Integrator::Euler, h),
                    scalar_growth(GAINS, k, Integrator::Euler, h),
                );
                assert!(
                    (m - s).abs() <= 1e-12 * s.max(1.0),
                    "k={k} h={h}: {m} vs {s}"
                );
            }
        }
    }

    #[test]
    fn the_advised_step_is_accepted_and_a_slightly_larger_one_is_not() {
        for integrator in [Integrator::Euler, Integrator::Rk4] {
            for k in [0.0, 57.8, 462.0] {
                let err = check_stable(GAINS, k, integrator, 1.0, 1.2)
                    .unwrap_err()
                    .to_string();
                let advised: f64 = err
                    .split("dt <= ")
                    .nth(1)
                    .and_then(|r| r.split(' ').next())
                    .and_then(|v| v.parse().ok())
                    .unwrap_or_else(|| panic!("no advised step in {err}"));
                assert!(
                    check_stable(GAINS, k, integrator, advised, 1.2).is_ok(),
                    "{err}"
                );
                assert!(
                    check_stable(GAINS, k, integrator, advised * 1.001, 1.2).is_err(),
                    "{integrator:?} k={k}: {err}"
                );
                assert_eq!(err.contains("obstacle"), k > 0.0, "{err}");
            }
        }
    }

    #[test]
    fn obstacles_narrow_the_stable_steps() {
        // one default obstacle (γ = 1000, β = 20/π: gain 57.8) at τ = 1.2: dt 0.02 of forward
        // Euler integrates the plain system stably but not with the obstacle's term
        let k = crate::Obstacles::new(&[0.0; 3], 1000.0, 20.0 / std::f64::consts::PI)
            .unwrap()
            .gain();
        assert!((k - 1000.0 * std::f64::consts::PI / (20.0 * std::f64::consts::E)).abs() < 1e-9);
        assert!(check_stable(GAINS, 0.0, Integrator::Euler, 0.02, 1.2).is_ok());
        assert!(check_stable(GAINS, k, Integrator::Euler, 0.02, 1.2).is_err());
        assert!(check_stable(GAINS, k, Integrator::Euler, 0.002, 1.2).is_ok());
    }
}
