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

use crate::basis::Basis;
use crate::error::{DmpError, Result};
use crate::interrupt::Ticker;

/// Above this estimated condition number of `R` the dense SVD solve is used: it stays well
/// below `1/(ε·rows)` (≈ 1e12), where `lstsq`'s truncation starts to change the answer, even if
/// the estimate is low by a factor of 100.
pub const QR_MAX_COND: f64 = 1e10;

/// Power and inverse iterations of the condition estimate (each O(N·b)).
const COND_ITERATIONS: usize = 12;

/// Iteration bound of the dense SVD.
const SVD_MAX_ITERATIONS: usize = 100_000;

/// `−ln 1e-16`: kernels whose exponent exceeds the smallest by more than this are negligible.
fn negligible_exponent() -> f64 {
    -crate::constants::KERNEL_NEGLIGIBLE.ln()
}

/// Weights `w` (N rows of `m` values, row-major) minimising `‖Φw − F‖² + λ‖w‖²` for targets
/// `fd` (T rows of `m`).
pub fn solve(basis: &Basis, x: &[f64], fd: &[f64], m: usize, ridge: f64) -> Result<Vec<f64>> {
    if let Some(w) = crate::semi_normal::solve(basis, x, fd, m, ridge)? {
        return Ok(w);
    }
    let sys = triangularise(basis, x, fd, m, ridge)?;
    if let Some(w) = sys.back_substitute() {
        return Ok(w);
    }
    let rows = x.len() + if ridge > 0.0 { basis.len() } else { 0 };
    sys.truncated_svd(rows)
}

/// The non-negligible kernels `[lo, hi)` at phase `x` and the smallest exponent `m` among
/// them: kernel `i` in the window has the shifted activation `exp(m − h_i (x − c_i)²)`.
pub(crate) fn window(basis: &Basis, x: f64, hint: &mut usize) -> (usize, usize, f64) {
    let n = basis.len();
    let (i0, e0) = basis.nearest(x, *hint);
    *hint = i0;
    let exponent = |i: usize| basis.exponent(i, x);
    // the smallest exponent near i0 (descent may stop on a plateau; see Basis::walk)
    let m = (i0.saturating_sub(1)..(i0 + 2).min(n))
        .map(exponent)
        .fold(e0, f64::min);
    let cut = m + negligible_exponent();
    let mut lo = i0;
    while lo > 0 && exponent(lo - 1) <= cut {
        lo -= 1;
    }
    let mut hi = i0 + 1;
    while hi < n && exponent(hi) <= cut {
        hi += 1;
    }
    (lo, hi, m)
}

/// The non-negligible kernels `[lo, hi)` at phase `x` and their values `x Ψ̃_i/ΣΨ̃` in `row`.
pub(crate) fn row_window(
    basis: &Basis,
    x: f64,
    hint: &mut usize,
    row: &mut Vec<f64>,
) -> (usize, usize) {
    let (lo, hi, m) = window(basis, x, hint);
    row.clear();
    // the activations in blocks through the vectorised exp (a fit evaluates ~T·b of them)
    const BLOCK: usize = 64;
    let (mut args, mut out) = ([0.0; BLOCK], [0.0; BLOCK]);
    let mut i = lo;
    while i < hi {
        let len = (hi - i).min(BLOCK);
        for (a, j) in args[..len].iter_mut().zip(i..) {
            *a = m - basis.exponent(j, x);
        }
        crate::fastexp::exp_into(&args[..len], &mut out[..len]);
        row.extend_from_slice(&out[..len]);
        i += len;
    }
    normalise(row, x);
    (lo, hi)
}

/// `row *= x / Σ row`: shifted activations to the row of `Φ` (math.md §6).
pub(crate) fn normalise(row: &mut [f64], x: f64) {
    let sum: f64 = row.iter().sum();
    let s = x / sum;
    for v in row.iter_mut() {
        *v *= s;
    }
}

/// Upper-triangular banded `R` (row `i` holds columns `i..i+bw`) and the rotated right-hand
/// side `q`, filled row by row.
pub(crate) struct Banded {
    n: usize,
    bw: usize,
    m: usize,
    r: Vec<f64>,
    q: Vec<f64>,
    filled: Vec<bool>,
    /// Work row: values of columns `start..start+bw` and its right-hand side.
    a: Vec<f64>,
    f: Vec<f64>,
}

impl Banded {
    fn new(n: usize, bw: usize, m: usize) -> Result<Self> {
        Ok(Banded {
            n,
            bw,
            m,
            r: crate::memory::zeros(n * bw)?,
            q: crate::memory::zeros(n * m)?,
            filled: vec![false; n],
            a: vec![0.0; bw],
            f: vec![0.0; m],
        })
    }

    /// A complete factor `r` (a Cholesky factor of the normal equations) without a rotated
    /// right-hand side.
    pub(crate) fn from_factor(n: usize, bw: usize, m: usize, r: Vec<f64>) -> Self {
        Banded {
            n,
            bw,
            m,
            r,
            q: Vec::new(),
            filled: vec![true; n],
            a: Vec::new(),
            f: Vec::new(),
        }
    }

    /// Solves `RᵀR v = b` in place (`b`: N rows of `m` values).
    pub(crate) fn solve_normal(&self, b: &mut [f64]) {
        self.solve_t(b, self.m);
        self.solve(b, self.m);
    }

    /// Rotates one row (values `vals` on columns `lo..`, right-hand side `rhs`) into `R`.
    fn add_row(&mut self, lo: usize, vals: &[f64], rhs: &[f64]) {
        let (bw, m) = (self.bw, self.m);
        self.a.iter_mut().for_each(|v| *v = 0.0);
        self.a[..vals.len()].copy_from_slice(vals);
        self.f.copy_from_slice(rhs);
        let mut i = lo;
        while i < self.n {
            if !self.filled[i] {
                // the rest of the row becomes row i of R
                self.r[i * bw..(i + 1) * bw].copy_from_slice(&self.a);
                self.q[i * m..(i + 1) * m].copy_from_slice(&self.f);
                self.filled[i] = true;
                return;
            }
            let s = self.a[0];
            if s != 0.0 {
                let ri = &mut self.r[i * bw..(i + 1) * bw];
                let rho = ri[0].hypot(s);
                let (c, sn) = (ri[0] / rho, s / rho);
                for (rj, aj) in ri.iter_mut().zip(self.a.iter_mut()) {
                    let (u, v) = (*rj, *aj);
                    *rj = c * u + sn * v;
                    *aj = c * v - sn * u;
                }
                ri[0] = rho;
                let qi = &mut self.q[i * m..(i + 1) * m];
                for (qj, fj) in qi.iter_mut().zip(self.f.iter_mut()) {
                    let (u, v) = (*qj, *fj);
                    *qj = c * u + sn * v;
                    *fj = c * v - sn * u;
                }
            }
            // column i is now zero in the work row: shift its window to start at i + 1
            self.a.rotate_left(1);
            self.a[bw - 1] = 0.0;
            if self.a.iter().all(|&v| v == 0.0) {
                return; // nothing left: the row's residual stays in f
            }
            i += 1;
        }
    }

    /// `R v` (into `out`).
    fn mul(&self, v: &[f64], out: &mut [f64]) {
        for i in 0..self.n {
            let row = &self.r[i * self.bw..(i + 1) * self.bw];
            let end = (i + self.bw).min(self.n);
            out[i] = row[..end - i]
                .iter()
                .zip(&v[i..end])
                .map(|(a, b)| a * b)
                .sum();
        }
    }

    /// `Rᵀ v` (into `out`).
    fn mul_t(&self, v: &[f64], out: &mut [f64]) {
        out.iter_mut().for_each(|o| *o = 0.0);
        for (i, (row, vi)) in self.r.chunks_exact(self.bw).zip(v).enumerate() {
            let end = (i + self.bw).min(self.n);
            for (o, a) in out[i..end].iter_mut().zip(row) {
                *o += a * vi;
            }
        }
    }

    /// Solves `R v = b` in place (back substitution).
    pub(crate) fn solve(&self, b: &mut [f64], stride: usize) {
        for i in (0..self.n).rev() {
            let row = &self.r[i * self.bw..(i + 1) * self.bw];
            let end = (i + self.bw).min(self.n);
            for c in 0..stride {
                let mut s = b[i * stride + c];
                for (j, a) in (i + 1..end).zip(&row[1..]) {
                    s -= a * b[j * stride + c];
                }
                b[i * stride + c] = s / row[0];
            }
        }
    }

    /// Solves `Rᵀ v = b` in place (forward substitution; `stride` values per row of `b`).
    fn solve_t(&self, b: &mut [f64], stride: usize) {
        for i in 0..self.n {
            let row = &self.r[i * self.bw..(i + 1) * self.bw];
            let end = (i + self.bw).min(self.n);
            for c in 0..stride {
                b[i * stride + c] /= row[0];
                let bi = b[i * stride + c];
                for (j, a) in (i + 1..end).zip(&row[1..]) {
                    b[j * stride + c] -= a * bi;
                }
            }
        }
    }

    /// An estimate of `cond(R) = σ_max/σ_min` by power and inverse iteration on `RᵀR`.
    pub(crate) fn condition(&self) -> f64 {
        let n = self.n;
        let norm = |v: &[f64]| v.iter().map(|a| a * a).sum::<f64>().sqrt();
        // a start vector with no special structure relative to the basis
        let start: Vec<f64> = (0..n)
            .map(|i| 1.0 + 0.5 * ((i as f64) * 0.7).sin())
            .collect();
        let (mut v, mut t) = (start.clone(), vec![0.0; n]);
        let mut big = 0.0;
        for _ in 0..COND_ITERATIONS {
            let s = norm(&v);
            v.iter_mut().for_each(|a| *a /= s);
            self.mul(&v, &mut t);
            self.mul_t(&t, &mut v);
            big = norm(&v);
        }
        let mut u = start;
        let mut small_inv = 0.0;
        for _ in 0..COND_ITERATIONS {
            let s = norm(&u);
            u.iter_mut().for_each(|a| *a /= s);
            self.solve_t(&mut u, 1);
            self.solve(&mut u, 1);
            small_inv = norm(&u);
        }
        (big * small_inv).sqrt()
    }
}

/// Triangularises `[Φ; √λ I] | [F_d; 0]` into `R | q` by Givens rotations, sample by sample.
fn triangularise(basis: &Basis, x: &[f64], fd: &[f64], m: usize, ridge: f64) -> Result<Banded> {
    let n = basis.len();
    // first pass: each sample's window, and the bandwidth R needs
    let mut hint = basis.guess(x.first().copied().unwrap_or(1.0));
    let mut row = Vec::new();
    let mut spans = crate::memory::with_capacity::<usize>(x.len())?;
    let (mut bw, mut reach) = (1, 0);
    for &xk in x {
        let (lo, hi) = row_window(basis, xk, &mut hint, &mut row);
        reach = reach.max(hi);
        bw = bw.max(reach - lo);
        spans.push(lo);
    }
    let bw = bw.min(n);
    crate::memory::check(
        crate::memory::f64_bytes((n * (bw + m)) as u128),
        || format!("least squares with {n} kernels (bandwidth {bw})"),
        "use fewer kernels or train='lwr'",
    )?;
    let mut sys = Banded::new(n, bw, m)?;
    let sqrt_ridge = ridge.sqrt();
    let zeros = vec![0.0; m];
    let mut next_ridge = 0; // ridge rows √λ e_i go in before the samples whose window is past i
    let mut ticker = Ticker::new();
    hint = basis.guess(x.first().copied().unwrap_or(1.0));
    for (k, (&xk, &lo)) in x.iter().zip(&spans).enumerate() {
        ticker.tick(k)?;
        if ridge > 0.0 {
            while next_ridge < lo {
                sys.add_row(next_ridge, &[sqrt_ridge], &zeros);
                next_ridge += 1;
            }
        }
        row_window(basis, xk, &mut hint, &mut row);
        if row.iter().any(|&v| v != 0.0) {
            sys.add_row(lo, &row, &fd[k * m..(k + 1) * m]);
        }
    }
    if ridge > 0.0 {
        while next_ridge < n {
            sys.add_row(next_ridge, &[sqrt_ridge], &zeros);
            next_ridge += 1;
        }
    }
    if !(sys.r.iter().all(|v| v.is_finite()) && sys.q.iter().all(|v| v.is_finite())) {
        return Err(DmpError::NotEncodable(
            "least squares: the basis or the targets are not finite; the demonstration's \
             derivatives overflow (check its units and time stamps) or the kernels are too narrow"
                .into(),
        ));
    }
    Ok(sys)
}

impl Banded {
    /// `R⁻¹ q` when `R` is regular and well-conditioned (see [`QR_MAX_COND`]), else `None`.
    fn back_substitute(&self) -> Option<Vec<f64>> {
        let regular = (0..self.n).all(|i| self.filled[i] && self.r[i * self.bw] != 0.0);
        if !regular {
            return None;
        }
        let cond = self.condition();
        if !(cond.is_finite() && cond <= QR_MAX_COND) {
            return None;
        }
        let mut w = self.q.clone();
        self.solve(&mut w, self.m);
        w.iter().all(|v| v.is_finite()).then_some(w)
    }

    /// The truncated SVD solve of `R w = q` with NumPy's `lstsq` cut-off `ε·max(rows, N)·σ_max`
    /// (`rows` of the original system). `Φ = Q[R; 0]` with `Q` orthogonal, so `R` has the
    /// singular values and right singular vectors of `Φ`: this is `lstsq` of the whole system,
    /// on an N×N matrix.
    fn truncated_svd(&self, rows: usize) -> Result<Vec<f64>> {
        let (n, m, bw) = (self.n, self.m, self.bw);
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
                self.r[i * bw + (j - i)]
            } else {
                0.0
            }
        });
        let q = DMatrix::<f64>::from_fn(n, m, |i, j| self.q[i * m + j]);
        // Bounded iterations: the implicit-shift SVD never stalls a fit (it converges in a few
        // dozen sweeps on any finite matrix of this size).
        let svd = r
            .try_svd(true, true, f64::EPSILON, SVD_MAX_ITERATIONS)
            .ok_or_else(|| {
                DmpError::NotEncodable("least squares: the SVD did not converge".into())
            })?;
        let smax = svd.singular_values.max();
        let cutoff = f64::EPSILON * rows.max(n) as f64 * smax;
        let w = svd
            .solve(&q, cutoff)
            .map_err(|e| DmpError::NotEncodable(format!("least-squares fit failed: {e}")))?;
        Ok((0..n)
            .flat_map(|i| (0..m).map(move |j| (i, j)))
            .map(|(i, j)| w[(i, j)])
            .collect())
    }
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
        return Err(DmpError::NotEncodable(
            "least squares: the basis or the targets are not finite; the demonstration's \
             derivatives overflow (check its units and time stamps) or the kernels are too narrow"
                .into(),
        ));
    }
    // Bounded iterations: the implicit-shift SVD never stalls a fit (it converges in a few
    // dozen sweeps on any finite matrix of this size).
    let svd = a
        .try_svd(true, true, f64::EPSILON, SVD_MAX_ITERATIONS)
        .ok_or_else(|| DmpError::NotEncodable("least squares: the SVD did not converge".into()))?;
    let smax = svd.singular_values.max();
    let cutoff = f64::EPSILON * rows.max(n) as f64 * smax;
    let w = svd
        .solve(&b, cutoff)
        .map_err(|e| DmpError::NotEncodable(format!("least-squares fit failed: {e}")))?;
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
            let fast = triangularise(&b, &x, &fd, 3, ridge)
                .unwrap()
                .back_substitute()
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
            let qr = triangularise(&b, &x, &fd, 3, ridge)
                .unwrap()
                .back_substitute()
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
            triangularise(b, x, fd, 3, ridge).unwrap().back_substitute()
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
