//! The banded structure of the least-squares system (math.md §6, `train = "ls"`): each sample's
//! window of non-negligible kernels, its normalised row of `Φ`, and the upper-triangular banded
//! factor `R` built from the rows by Givens rotations, with its products, substitutions and
//! condition estimate. Used by both solvers of `least_squares.rs` and `semi_normal.rs`; calls
//! neither.

use crate::basis::{negligible_exponent, Basis};
use crate::error::{DmpError, Result};
use crate::interrupt::Ticker;

/// Power and inverse iterations of the condition estimate (each O(N·b)).
const COND_ITERATIONS: usize = 12;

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
    pub(crate) n: usize,
    pub(crate) bw: usize,
    pub(crate) m: usize,
    pub(crate) r: Vec<f64>,
    pub(crate) q: Vec<f64>,
    pub(crate) filled: Vec<bool>,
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
pub(crate) fn triangularise(
    basis: &Basis,
    x: &[f64],
    fd: &[f64],
    m: usize,
    ridge: f64,
) -> Result<Banded> {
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
        return Err(DmpError::TrainingFailed(
            "least squares: the basis or the targets are not finite; the demonstration's \
             derivatives overflow (check its units and time stamps) or the kernels are too narrow"
                .into(),
        ));
    }
    Ok(sys)
}
