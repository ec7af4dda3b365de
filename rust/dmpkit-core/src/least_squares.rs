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

use nalgebra::DMatrix;

use crate::banded::{triangularise, Banded};
use crate::basis::Basis;
use crate::error::{DmpError, Result};
#[cfg(test)]
use crate::interrupt::Ticker;

/// Above this estimated condition number of `R` the dense SVD solve is used: it stays well
/// below `1/(ε·rows)` (≈ 1e12), where `lstsq`'s truncation starts to change the answer, even if
/// the estimate is low by a factor of 100.
pub const QR_MAX_COND: f64 = 1e10;

/// Iteration bound of the dense SVD.
const SVD_MAX_ITERATIONS: usize = 100_000;

/// Weights `w` (N rows of `m` values, row-major) minimising `‖Φw − F‖² + λ‖w‖²` for targets
/// `fd` (T rows of `m`).
pub fn solve(basis: &Basis, x: &[f64], fd: &[f64], m: usize, ridge: f64) -> Result<Vec<f64>> {
    if let Some(w) = crate::semi_normal::solve(basis, x, fd, m, ridge)? {
        return Ok(w);
    }
    let sys = triangularise(basis, x, fd, m, ridge)?;
    if let Some(w) = back_substitute(&sys) {
        return Ok(w);
    }
    let rows = x.len() + if ridge > 0.0 { basis.len() } else { 0 };
    truncated_svd(&sys, rows)
}

/// `R⁻¹ q` when `R` is regular and well-conditioned (see [`QR_MAX_COND`]), else `None`.
fn back_substitute(sys: &Banded) -> Option<Vec<f64>> {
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
    w.iter().all(|v| v.is_finite()).then_some(w)
}

/// The truncated SVD solve of `R w = q` with NumPy's `lstsq` cut-off `ε·max(rows, N)·σ_max`
/// (`rows` of the original system). `Φ = Q[R; 0]` with `Q` orthogonal, so `R` has the
/// singular values and right singular vectors of `Φ`: this is `lstsq` of the whole system,
/// on an N×N matrix.
fn truncated_svd(sys: &Banded, rows: usize) -> Result<Vec<f64>> {
    let (n, m, bw) = (sys.n, sys.m, sys.bw);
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
    let r = DMatrix::<f64>::from_fn(n, n, |i, j| {
        if j >= i && j < i + bw {
            sys.r[i * bw + (j - i)]
        } else {
            0.0
        }
    });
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
    Ok((0..n)
        .flat_map(|i| (0..m).map(move |j| (i, j)))
        .map(|(i, j)| w[(i, j)])
        .collect())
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
            let fast = back_substitute(&triangularise(&b, &x, &fd, 3, ridge).unwrap())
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
            let qr = back_substitute(&triangularise(&b, &x, &fd, 3, ridge).unwrap())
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
            let got = solve(&b, &x, &fd, 3, 0.0).unwrap();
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
