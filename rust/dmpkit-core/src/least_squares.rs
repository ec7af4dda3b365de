//! Least-squares weights (math.md §6, `train = "ls"`) that use the structure of the basis.
//!
//! The normalised basis `Φ_ki = x_k Ψ̃_i(x_k)/Σ_j Ψ̃_j(x_k)` is banded: at a sample only the
//! kernels near its phase are not negligible (`Ψ̃ ≥ 1e-16`, the truncation the forcing term
//! uses, math.md §2), a dozen for the default widths, and the window moves monotonically with the
//! sample. The augmented system `[Φ; √λ I] w = [F_d; 0]` is therefore triangularised row by row
//! with Givens rotations into a banded `R` (O(T·b²) for bandwidth b, instead of the SVD's
//! O(T·N²)), then solved by back substitution. The rotations are orthogonal, so the result has
//! the accuracy of a QR solve, not that of the normal equations.
//!
//! `numpy.linalg.lstsq` (the reference) truncates singular values below `ε·max(rows, N)·σ_max`:
//! for a well-conditioned system that is the exact least-squares solution, which the QR solve
//! computes too. When `R` is singular (a kernel without samples, fewer samples than kernels) or
//! its estimated condition number exceeds [`QR_MAX_COND`] (wide kernels), the answer depends on
//! that truncation, and the dense SVD solve of [`dense`] is used instead.
//!
//! Without a ridge the solve also reports `cond(Φ)` when it may exceed
//! [`ILL_CONDITIONED_COND`] (math.md §6): the banded estimate screens, and the singular values
//! of `R` give the value.

use nalgebra::DMatrix;

use crate::banded::{triangularise, Banded};
use crate::basis::Basis;
use crate::constants::ILL_CONDITIONED_COND;
use crate::error::{DmpError, Result};
#[cfg(test)]
use crate::interrupt::Ticker;

/// Above this estimated condition number of `R` the dense SVD solve is used: it stays well
/// below `1/(ε·rows)` (≈ 1e12), where `lstsq`'s truncation starts to change the answer, even if
/// the estimate is low by a factor of 100.
pub const QR_MAX_COND: f64 = 1e10;

/// Iteration bound of the dense SVD.
const SVD_MAX_ITERATIONS: usize = 100_000;

/// The banded condition estimate (power and inverse iteration, [`Banded::condition`]) is a
/// lower bound that may be low by up to this factor (see [`QR_MAX_COND`]): a system without
/// ridge whose estimate exceeds `ILL_CONDITIONED_COND / COND_ESTIMATE_SLACK` has its condition
/// number computed from the singular values.
const COND_ESTIMATE_SLACK: f64 = 100.0;

/// Largest number of kernels whose condition number the screen computes from the singular
/// values (a dense SVD of `R`: about 1 s at 1000 kernels, growing as N³); a larger system
/// keeps the banded estimate, which the warning then shows. A fit that needs the truncated SVD
/// anyway has the singular values at any size.
const DENSE_CONDITION_MAX_KERNELS: usize = 1000;

/// The weights of [`solve`] and, for a system without ridge that may be ill-conditioned, its
/// condition number.
pub struct Solution {
    /// N rows of `m` values, row-major.
    pub weights: Vec<f64>,
    /// `cond(Φ) = σ_1/σ_r` over the `r = min(T, N)` largest singular values of `Φ` (those of
    /// `numpy.linalg.cond` and of `lstsq`), computed from the singular values of `R` (see
    /// [`DENSE_CONDITION_MAX_KERNELS`]), when the ridge is 0 and the banded estimate does not
    /// rule out [`ILL_CONDITIONED_COND`] (math.md §6); `None` otherwise. Infinite when `Φ` is
    /// rank deficient.
    pub condition: Option<f64>,
}

/// Weights `w` (N rows of `m` values, row-major) minimising `‖Φw − F‖² + λ‖w‖²` for targets
/// `fd` (T rows of `m`).
pub fn solve(basis: &Basis, x: &[f64], fd: &[f64], m: usize, ridge: f64) -> Result<Solution> {
    // the semi-normal path takes estimated conditions up to 1e5, far below the screen
    const _: () = assert!(
        crate::semi_normal::SEMI_NORMAL_MAX_COND < ILL_CONDITIONED_COND / COND_ESTIMATE_SLACK
    );
    if let Some(weights) = crate::semi_normal::solve(basis, x, fd, m, ridge)? {
        return Ok(Solution {
            weights,
            condition: None,
        });
    }
    let sys = triangularise(basis, x, fd, m, ridge)?;
    if let Some((weights, estimate)) = back_substitute(&sys) {
        let screened = ridge == 0.0 && estimate > ILL_CONDITIONED_COND / COND_ESTIMATE_SLACK;
        let condition = screened.then(|| singular_condition(&sys, x.len()).unwrap_or(estimate));
        return Ok(Solution { weights, condition });
    }
    let rows = x.len() + if ridge > 0.0 { basis.len() } else { 0 };
    let (weights, singular_values) = truncated_svd(&sys, rows)?;
    let condition = (ridge == 0.0).then(|| condition_of(&singular_values, x.len()));
    Ok(Solution { weights, condition })
}

/// `R⁻¹ q` and the estimated `cond(R)` when `R` is regular and well-conditioned (see
/// [`QR_MAX_COND`]), else `None`.
fn back_substitute(sys: &Banded) -> Option<(Vec<f64>, f64)> {
    let regular = (0..sys.n).all(|i| sys.filled[i] && sys.r[i * sys.bw] != 0.0);
    if !regular {
        return None;
    }
    let cond = sys.condition();
    if !(cond.is_finite() && cond <= QR_MAX_COND) {
        return None;
    }
    let mut w = sys.q.clone();
    sys.solve(&mut w, sys.m);
    w.iter().all(|v| v.is_finite()).then_some((w, cond))
}

/// `R` as a dense N×N matrix.
fn dense_r(sys: &Banded) -> DMatrix<f64> {
    let (n, bw) = (sys.n, sys.bw);
    DMatrix::<f64>::from_fn(n, n, |i, j| {
        if j >= i && j < i + bw {
            sys.r[i * bw + (j - i)]
        } else {
            0.0
        }
    })
}

/// `σ_1/σ_r` over the `r = min(samples, N)` largest of the singular values `sv` of `R`: `R`
/// has those of `Φ` (T×N), and `N − r` zeros more when there are fewer samples than kernels.
/// Infinite when `σ_r` is 0.
fn condition_of(sv: &[f64], samples: usize) -> f64 {
    let mut s = sv.to_vec();
    s.sort_by(|a, b| b.total_cmp(a));
    let r = samples.min(s.len());
    if r == 0 || s[r - 1] <= 0.0 || s[r - 1].is_nan() {
        return f64::INFINITY;
    }
    s[0] / s[r - 1]
}

/// `cond(Φ)` from the singular values of `R` (a dense SVD without singular vectors), or `None`
/// above [`DENSE_CONDITION_MAX_KERNELS`], when the SVD would exceed the memory limit or when it
/// does not converge: the caller keeps the estimate, since a warning never fails a fit.
fn singular_condition(sys: &Banded, samples: usize) -> Option<f64> {
    if sys.n > DENSE_CONDITION_MAX_KERNELS {
        return None;
    }
    let n = sys.n as u128;
    crate::memory::check(crate::memory::f64_bytes(3 * n * n), String::new, "").ok()?;
    let svd = dense_r(sys).try_svd(false, false, f64::EPSILON, SVD_MAX_ITERATIONS)?;
    Some(condition_of(svd.singular_values.as_slice(), samples))
}

/// The truncated SVD solve of `R w = q` with NumPy's `lstsq` cut-off `ε·max(rows, N)·σ_max`
/// (`rows` of the original system), and the singular values. `Φ = Q[R; 0]` with `Q`
/// orthogonal, so `R` has the singular values and right singular vectors of `Φ`: this is
/// `lstsq` of the whole system, on an N×N matrix.
fn truncated_svd(sys: &Banded, rows: usize) -> Result<(Vec<f64>, Vec<f64>)> {
    let (n, m) = (sys.n, sys.m);
    crate::memory::check(
        crate::memory::f64_bytes(4 * (n as u128).pow(2) + (m as u128) * n as u128),
        || {
            format!(
                "least squares with {n} kernels (a dense SVD: the system is singular or \
                 ill-conditioned)"
            )
        },
        "use fewer kernels, a smaller kernel_width, a ridge > 0, or train='lwr'",
    )?;
    let r = dense_r(sys);
    let q = DMatrix::<f64>::from_fn(n, m, |i, j| sys.q[i * m + j]);
    // Bounded iterations: the implicit-shift SVD never stalls a fit (it converges in a few
    // dozen sweeps on any finite matrix of this size).
    let svd = r
        .try_svd(true, true, f64::EPSILON, SVD_MAX_ITERATIONS)
        .ok_or_else(|| {
            DmpError::TrainingFailed("least squares: the SVD did not converge".into())
        })?;
    let smax = svd.singular_values.max();
    let cutoff = f64::EPSILON * rows.max(n) as f64 * smax;
    let w = svd
        .solve(&q, cutoff)
        .map_err(|e| DmpError::TrainingFailed(format!("least-squares fit failed: {e}")))?;
    let weights = (0..n)
        .flat_map(|i| (0..m).map(move |j| (i, j)))
        .map(|(i, j)| w[(i, j)])
        .collect();
    Ok((weights, svd.singular_values.as_slice().to_vec()))
}

/// `lstsq` of the whole `[Φ; √λ I] w = [F_d; 0]` by SVD with NumPy's default cut-off
/// `ε·max(rows, N)·σ_max`, the statement [`solve`] is tested against.
#[cfg(test)]
fn dense(basis: &Basis, x: &[f64], fd: &[f64], m: usize, ridge: f64) -> Result<Vec<f64>> {
    let n = basis.len();
    let t = x.len();
    let rows = if ridge > 0.0 { t + n } else { t };
    // the matrix, its right-hand side and the SVD's factors and work copy
    let values = 3 * rows as u128 * n as u128 + (n as u128).pow(2) + (m as u128 + 2) * rows as u128;
    crate::memory::check(
        crate::memory::f64_bytes(values),
        || {
            format!(
                "least squares with {n} kernels on {t} samples (a dense SVD: the system is \
                 singular or ill-conditioned)"
            )
        },
        "use fewer kernels, a smaller kernel_width, a ridge > 0, or train='lwr'",
    )?;
    let mut a = DMatrix::<f64>::zeros(rows, n);
    let mut b = DMatrix::<f64>::zeros(rows, m);
    let mut row = vec![0.0; n];
    let mut ticker = Ticker::new();
    for k in 0..t {
        ticker.tick(k)?;
        basis.normalized_row(x[k], &mut row);
        for i in 0..n {
            a[(k, i)] = row[i];
        }
        for j in 0..m {
            b[(k, j)] = fd[k * m + j];
        }
    }
    if ridge > 0.0 {
        let s = ridge.sqrt();
        for i in 0..n {
            a[(t + i, i)] = s;
        }
    }
    if !(a.iter().all(|v| v.is_finite()) && b.iter().all(|v| v.is_finite())) {
        return Err(DmpError::TrainingFailed(
            "least squares: the basis or the targets are not finite; the demonstration's \
             derivatives overflow (check its units and time stamps) or the kernels are too narrow"
                .into(),
        ));
    }
    // Bounded iterations: the implicit-shift SVD never stalls a fit (it converges in a few
    // dozen sweeps on any finite matrix of this size).
    let svd = a
        .try_svd(true, true, f64::EPSILON, SVD_MAX_ITERATIONS)
        .ok_or_else(|| {
            DmpError::TrainingFailed("least squares: the SVD did not converge".into())
        })?;
    let smax = svd.singular_values.max();
    let cutoff = f64::EPSILON * rows.max(n) as f64 * smax;
    let w = svd
        .solve(&b, cutoff)
        .map_err(|e| DmpError::TrainingFailed(format!("least-squares fit failed: {e}")))?;
    Ok((0..n)
        .flat_map(|i| (0..m).map(move |j| (i, j)))
        .map(|(i, j)| w[(i, j)])
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn problem(n: usize, kappa: f64, t: usize) -> (Basis, Vec<f64>, Vec<f64>) {
        let basis = Basis::new(n, 4.61, 1.0, kappa);
        let x: Vec<f64> = (0..t)
            .map(|k| (-4.61 * k as f64 / (t - 1) as f64).exp())
            .collect();
        let fd: Vec<f64> = x
            .iter()
            .flat_map(|&v| [(7.0 * v).sin() * 30.0, v * v - 0.3, (3.0 * v).cos()])
            .collect();
        (basis, x, fd)
    }

    /// The banded QR and the dense SVD solve give the same weights on well-conditioned systems.
    const QR_VS_SVD_RTOL: f64 = 1e-9;

    #[test]
    fn banded_qr_matches_the_dense_svd() {
        for &(n, kappa, t, ridge) in &[
            (20, 1.0, 301, 0.0),
            (100, 1.0, 1500, 0.0),
            (100, 2.0, 1500, 0.0),
            (40, 0.5, 500, 1e-3),
            (60, 1.0, 800, 1.0),
        ] {
            let (b, x, fd) = problem(n, kappa, t);
            let (fast, _) = back_substitute(&triangularise(&b, &x, &fd, 3, ridge).unwrap())
                .expect("well-conditioned");
            let slow = dense(&b, &x, &fd, 3, ridge).unwrap();
            let scale = slow.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            for (a, s) in fast.iter().zip(&slow) {
                assert!(
                    (a - s).abs() <= QR_VS_SVD_RTOL * scale,
                    "n={n} κ={kappa}: {a} vs {s}"
                );
            }
        }
    }

    #[test]
    fn semi_normal_equations_match_the_qr_and_defer_when_ill_conditioned() {
        for &(n, kappa, t, ridge) in &[
            (20, 1.0, 301, 0.0),
            (100, 1.0, 3851, 0.0),
            (100, 1.5, 1500, 0.0),
            (40, 0.5, 500, 1e-3),
            (60, 1.0, 800, 1.0),
            (1500, 1.0, 6000, 0.0),
            // rows wider than the widths with a loop of their own (17+), and narrower (< 6)
            (60, 4.0, 800, 1.0),
            (40, 0.1, 500, 0.0),
        ] {
            let (b, x, fd) = problem(n, kappa, t);
            let fast = crate::semi_normal::solve(&b, &x, &fd, 3, ridge)
                .unwrap()
                .expect("well-conditioned: the semi-normal path applies");
            let (qr, _) = back_substitute(&triangularise(&b, &x, &fd, 3, ridge).unwrap())
                .expect("well-conditioned");
            let scale = qr.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            for (a, q) in fast.iter().zip(&qr) {
                assert!(
                    (a - q).abs() <= QR_VS_SVD_RTOL * scale,
                    "n={n} κ={kappa}: {a} vs {q}"
                );
            }
        }
        // wider kernels (cond above the path's bound: 1.3e5 at κ = 2) and rank deficiency go
        // to the QR
        for (n, kappa, t) in [(100, 3.0, 1500), (100, 10.0, 1500), (50, 1.0, 20)] {
            let (b, x, fd) = problem(n, kappa, t);
            assert!(crate::semi_normal::solve(&b, &x, &fd, 3, 0.0)
                .unwrap()
                .is_none());
        }
    }

    #[test]
    fn singular_or_ill_conditioned_systems_use_the_truncated_svd() {
        let qr = |b: &Basis, x: &[f64], fd: &[f64], ridge: f64| {
            back_substitute(&triangularise(b, x, fd, 3, ridge).unwrap())
        };
        // a ridge makes a rank-deficient system regular
        let (b, x, fd) = problem(50, 1.0, 20);
        assert!(qr(&b, &x, &fd, 1e-2).is_some());
        for (n, kappa, t) in [
            (50, 1.0, 20),
            (40, 1.0, 30),
            (100, 10.0, 1500),
            (30, 6.0, 400),
        ] {
            // fewer samples than kernels (rank deficient), or very wide kernels (nearly
            // collinear columns): the truncated SVD of R, i.e. lstsq's answer; κ = 6 is near
            // the switch (cond ~ 1e10) and may take either path
            let (b, x, fd) = problem(n, kappa, t);
            if kappa != 6.0 {
                assert!(qr(&b, &x, &fd, 0.0).is_none(), "n={n} κ={kappa}");
            }
            let got = solve(&b, &x, &fd, 3, 0.0).unwrap().weights;
            let want = dense(&b, &x, &fd, 3, 0.0).unwrap();
            // the least-squares objective is well determined: equal to round-off (relative to
            // the targets: an underdetermined system fits them exactly)
            let (rg, rw) = (residual(&b, &x, &fd, &got), residual(&b, &x, &fd, &want));
            let size = fd.iter().map(|v| v * v).sum::<f64>().sqrt();
            assert!(
                (rg - rw).abs() <= QR_VS_SVD_RTOL * size,
                "n={n} κ={kappa}: {rg} vs {rw}"
            );
            if kappa == 1.0 {
                // rank deficient but well conditioned on its range: the minimum-norm weights
                // are well determined too (with nearly collinear columns they are not)
                let scale = want.iter().fold(0.0f64, |a, v| a.max(v.abs()));
                for (a, w) in got.iter().zip(&want) {
                    assert!((a - w).abs() <= QR_VS_SVD_RTOL * scale, "n={n}: {a} vs {w}");
                }
            }
        }
    }

    /// `cond(Φ)` over its `min(T, N)` largest singular values, from a dense SVD of `Φ`.
    fn phi_condition(b: &Basis, x: &[f64]) -> f64 {
        let mut row = vec![0.0; b.len()];
        let mut phi = DMatrix::<f64>::zeros(x.len(), b.len());
        for (k, &xk) in x.iter().enumerate() {
            b.normalized_row(xk, &mut row);
            for (i, v) in row.iter().enumerate() {
                phi[(k, i)] = *v;
            }
        }
        let svd = phi.try_svd(false, false, f64::EPSILON, SVD_MAX_ITERATIONS);
        condition_of(svd.unwrap().singular_values.as_slice(), x.len())
    }

    /// The reported condition number is that of `Φ` to this relative accuracy (both from
    /// singular values, of `R` and of `Φ`, equal up to round-off times the condition number).
    const CONDITION_RTOL: f64 = 1e-6;

    #[test]
    fn the_condition_number_is_reported_without_ridge_when_it_may_be_large() {
        // well-conditioned (the semi-normal path, cond ~ 500), or with a ridge: not reported
        for (n, kappa, t, ridge) in [(100, 1.0, 1500, 0.0), (100, 3.0, 1500, 1e-6)] {
            let (b, x, fd) = problem(n, kappa, t);
            assert!(solve(&b, &x, &fd, 3, ridge).unwrap().condition.is_none());
        }
        // wide kernels: cond ~ 1e8, screened in by the estimate, then from the singular values
        // (the QR path); rank deficient (fewer samples than kernels: over the 20 singular
        // values there are) and nearly collinear kernels (the truncated SVD)
        for (n, kappa, t) in [(100, 3.0, 1500), (50, 1.0, 20), (40, 10.0, 400)] {
            let (b, x, fd) = problem(n, kappa, t);
            let got = solve(&b, &x, &fd, 3, 0.0).unwrap().condition.unwrap();
            let want = phi_condition(&b, &x);
            if want * f64::EPSILON * t.max(n) as f64 >= 1.0 {
                // at lstsq's cut-off both are round-off
                assert!(
                    got * f64::EPSILON * t.max(n) as f64 >= 0.01,
                    "{got:e} vs {want:e}"
                );
            } else {
                assert!(
                    (got - want).abs() <= CONDITION_RTOL * want,
                    "{got:e} vs {want:e}"
                );
            }
        }
    }

    /// `‖Φw − F‖` over every kernel.
    fn residual(b: &Basis, x: &[f64], fd: &[f64], w: &[f64]) -> f64 {
        let mut row = vec![0.0; b.len()];
        let mut sum = 0.0;
        for (k, &xk) in x.iter().enumerate() {
            b.normalized_row(xk, &mut row);
            for j in 0..3 {
                let p: f64 = row.iter().enumerate().map(|(i, r)| r * w[i * 3 + j]).sum();
                sum += (p - fd[k * 3 + j]).powi(2);
            }
        }
        sum.sqrt()
    }
}
