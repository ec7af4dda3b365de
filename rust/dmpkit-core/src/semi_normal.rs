//! Least squares (math.md §6, `train = "ls"`) by the corrected semi-normal equations: the fast
//! path of the least-squares solve for well-conditioned systems.
//!
//! The banded Gram matrix `G = ΦᵀΦ + λI` is accumulated sample by sample (each sample adds the
//! outer product of its few non-negligible kernel values: O(T·b²/2) multiply-adds that
//! vectorise, against the Givens QR's O(3·T·b²) dependent rotations) and factored `G = RᵀR` by a
//! banded Cholesky. `R` is the triangular factor of the QR of `[Φ; √λ I]` (up to signs), so its
//! condition number is `Φ`'s. Solving `RᵀR w = Φᵀ F` alone would lose accuracy as `cond(Φ)²`;
//! each refinement step `w += (RᵀR)⁻¹ (Φᵀ(F − Φw) − λw)` multiplies the error by about
//! `ε·cond(Φ)²` (Björck's corrected semi-normal equations), so below [`SEMI_NORMAL_MAX_COND`]
//! one or two steps give the accuracy of the QR solve. Above it, or when the Cholesky breaks down,
//! `None` sends the caller to the Givens QR.

use crate::banded::{normalise, window, Banded};
use crate::basis::Basis;
use crate::error::Result;
use crate::interrupt::Ticker;

/// Widest row whose Gram loop is compiled for its width (the default kernel width gives windows
/// of about 13 kernels at any number of kernels); wider rows take the general loop.
const MAX_FIXED_WIDTH: usize = 16;

/// Largest estimated `cond(Φ)` of this path: there `ε·cond² ≈ 2e-6`, and one refinement step
/// brings the error bound to `5e-12`, below the QR solve's round-off `ε·cond ≈ 2e-11`.
pub const SEMI_NORMAL_MAX_COND: f64 = 1e5;

/// Refinement steps after the first solve: enough that the error bound `(ε·cond²)^(1+s)` falls
/// below the QR solve's `ε·cond`; one step up to `cond ≈ 1e5`, at most two.
fn refinements(cond: f64) -> usize {
    let (eps, mut s) = (f64::EPSILON, 0);
    while s < 2 && (eps * cond * cond).powi(1 + s as i32) > eps * cond {
        s += 1;
    }
    s
}

/// The rows of `Φ`, each as `width` values of the columns `lo[k]..lo[k] + width`: the
/// non-negligible window, padded with exact zeros to the widest window (and shifted left at the
/// last kernels), so that the loops over a row have a length fixed for the whole fit. The zeros
/// add exact zeros to every sum: the system is the one of the unpadded windows.
struct Rows {
    lo: Vec<usize>,
    width: usize,
    values: Vec<f64>,
}

impl Rows {
    fn row(&self, k: usize) -> (usize, &[f64]) {
        (
            self.lo[k],
            &self.values[k * self.width..(k + 1) * self.width],
        )
    }

    /// The rows at the phases `x`: the windows first, then every activation through one call of
    /// the vectorised exp (row by row the calls were too short to vectorise), then the padded,
    /// normalised rows.
    fn new(basis: &Basis, x: &[f64], ticker: &mut Ticker) -> Result<Rows> {
        let (n, t) = (basis.len(), x.len());
        let mut hint = basis.guess(x.first().copied().unwrap_or(1.0));
        let mut windows = crate::memory::with_capacity(t)?;
        let mut args = Vec::new();
        let mut width = 1;
        for (k, &xk) in x.iter().enumerate() {
            ticker.tick(k)?;
            let (lo, hi, m) = window(basis, xk, &mut hint);
            if args.is_empty() {
                // sized from the first window (they are all about as wide)
                args = crate::memory::with_capacity(t.saturating_mul(hi - lo + 2))?;
            }
            args.extend((lo..hi).map(|j| m - basis.exponent(j, xk)));
            windows.push((lo, hi));
            width = width.max(hi - lo);
        }
        let mut act = crate::memory::zeros(args.len())?;
        crate::fastexp::exp_into(&args, &mut act);
        drop(args);
        let width = width.min(n);
        let mut rows = Rows {
            lo: crate::memory::with_capacity(t)?,
            width,
            values: crate::memory::zeros(t.saturating_mul(width))?,
        };
        let mut at = 0;
        for (k, ((lo, hi), &xk)) in windows.into_iter().zip(x).enumerate() {
            let row = &mut act[at..at + (hi - lo)];
            at += hi - lo;
            normalise(row, xk);
            let start = lo.min(n - width);
            rows.values[k * width + (lo - start)..][..hi - lo].copy_from_slice(row);
            rows.lo.push(start);
        }
        Ok(rows)
    }
}

/// Weights as [`crate::least_squares::solve`] computes them (N rows of `m` values), or `None`
/// when this path does not apply (singular, or estimated `cond(Φ) > SEMI_NORMAL_MAX_COND`).
///
/// # Errors
/// `TooLarge` / `OutOfMemory` for the work arrays; `Interrupted`.
pub fn solve(
    basis: &Basis,
    x: &[f64],
    fd: &[f64],
    m: usize,
    ridge: f64,
) -> Result<Option<Vec<f64>>> {
    let (n, t) = (basis.len(), x.len());
    let mut ticker = Ticker::new();
    let rows = Rows::new(basis, x, &mut ticker)?;
    // the bandwidth of G: how far a row's last column reaches past the first column of a row
    // at or after it (the phase is monotonic, so this is about the window width)
    let (mut bw, mut reach) = (1, 0);
    for &lo in &rows.lo {
        reach = reach.max(lo + rows.width);
        bw = bw.max(reach - lo);
    }
    let bw = bw.min(n);
    crate::memory::check(
        crate::memory::f64_bytes((n * (bw + 3 * m)) as u128),
        || format!("least squares with {n} kernels (bandwidth {bw})"),
        "use fewer kernels or train='lwr'",
    )?;

    // G (upper band: row i holds columns i..i+bw) and Φᵀ F
    let mut g = crate::memory::zeros(n * bw)?;
    let mut rhs = crate::memory::zeros(n * m)?;
    // in blocks of samples, so that an interruption is seen between them
    let block = crate::interrupt::TICK_EVERY;
    for k0 in (0..t).step_by(block) {
        ticker.checkpoint()?;
        let ks = k0..(k0 + block).min(t);
        accumulate_gram(&rows, ks, fd, m, bw, &mut g, &mut rhs);
    }
    for i in 0..n {
        g[i * bw] += ridge;
    }
    if !(g.iter().all(|v| v.is_finite()) && rhs.iter().all(|v| v.is_finite())) {
        return Ok(None); // the QR path reports it
    }
    if !cholesky_in_place(&mut g, n, bw) {
        return Ok(None);
    }
    let r = Banded::from_factor(n, bw, m, g);
    let cond = r.condition();
    if !(cond.is_finite() && cond <= SEMI_NORMAL_MAX_COND) {
        return Ok(None);
    }

    let mut w = rhs.clone();
    r.solve_normal(&mut w);
    for _ in 0..refinements(cond) {
        // Φᵀ(F − Φw) − λw
        let mut d = crate::memory::zeros(n * m)?;
        residual_normal(&rows, fd, m, &w, &mut d);
        for (dc, wc) in d.iter_mut().zip(&w) {
            *dc -= ridge * wc;
        }
        r.solve_normal(&mut d);
        for (wc, dc) in w.iter_mut().zip(&d) {
            *wc += dc;
        }
    }
    Ok(w.iter().all(|v| v.is_finite()).then_some(w))
}

/// `G += Σ_k φ_kᵀ φ_k` and `Φᵀ F += Σ_k φ_kᵀ f_k` over the samples `ks` (the loop of a fit's
/// least squares: about `T·b²/2` multiply-adds). On x86-64 with AVX2 it runs four wide, chosen
/// at run time; the products and sums are the same in either build (no fused multiply-add), so
/// the weights do not depend on the processor.
fn accumulate_gram(
    rows: &Rows,
    ks: std::ops::Range<usize>,
    fd: &[f64],
    m: usize,
    bw: usize,
    g: &mut [f64],
    rhs: &mut [f64],
) {
    /// The samples' outer products with the row width `W` known at compile time. Each row `i`
    /// of the band takes `W` products `v_a · v_{a+c}` (`c < W`) from the row padded with zeros:
    /// the triangle's runs of falling length become runs of one fixed length that vectorise,
    /// and the products past the window are exact zeros added to entries of the band.
    #[inline(always)]
    fn fixed<const W: usize>(
        rows: &Rows,
        ks: std::ops::Range<usize>,
        fd: &[f64],
        m: usize,
        bw: usize,
        g: &mut [f64],
        rhs: &mut [f64],
    ) {
        let mut padded = [0.0; 2 * MAX_FIXED_WIDTH];
        for k in ks {
            let (lo, vals) = rows.row(k);
            padded[..W].copy_from_slice(vals);
            for a in 0..W {
                let i = lo + a;
                let va = padded[a];
                let gi: &mut [f64; W] = (&mut g[i * bw..i * bw + W]).try_into().unwrap();
                let vb: &[f64; W] = padded[a..a + W].try_into().unwrap();
                for c in 0..W {
                    gi[c] += va * vb[c];
                }
            }
            add_rhs(lo, vals, &fd[k * m..(k + 1) * m], m, rhs);
        }
    }
    #[inline(always)]
    fn add_rhs(lo: usize, vals: &[f64], f: &[f64], m: usize, rhs: &mut [f64]) {
        for (a, &va) in vals.iter().enumerate() {
            let i = lo + a;
            for (r, fc) in rhs[i * m..(i + 1) * m].iter_mut().zip(f) {
                *r += va * fc;
            }
        }
    }
    #[inline(always)]
    fn body(
        rows: &Rows,
        ks: std::ops::Range<usize>,
        fd: &[f64],
        m: usize,
        bw: usize,
        g: &mut [f64],
        rhs: &mut [f64],
    ) {
        macro_rules! widths {
            ($($w:literal)*) => {
                match rows.width {
                    $($w => return fixed::<$w>(rows, ks, fd, m, bw, g, rhs),)*
                    _ => {}
                }
            };
        }
        widths!(6 7 8 9 10 11 12 13 14 15 16);
        for k in ks {
            let (lo, vals) = rows.row(k);
            for (a, &va) in vals.iter().enumerate() {
                let i = lo + a;
                let gi = &mut g[i * bw..i * bw + vals.len() - a];
                for (gij, vb) in gi.iter_mut().zip(&vals[a..]) {
                    *gij += va * vb;
                }
            }
            add_rhs(lo, vals, &fd[k * m..(k + 1) * m], m, rhs);
        }
    }
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn body_avx2(
        rows: &Rows,
        ks: std::ops::Range<usize>,
        fd: &[f64],
        m: usize,
        bw: usize,
        g: &mut [f64],
        rhs: &mut [f64],
    ) {
        body(rows, ks, fd, m, bw, g, rhs)
    }
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the processor has AVX2 (checked above), the feature `body_avx2` is built for.
        unsafe { body_avx2(rows, ks, fd, m, bw, g, rhs) };
        return;
    }
    body(rows, ks, fd, m, bw, g, rhs)
}

/// `d += Φᵀ(F − Φw)` (`w`, `d`: N rows of `m` values), the refinement's residual; targets of up
/// to 8 coordinates take a copy of the loop specialised to their number.
fn residual_normal(rows: &Rows, fd: &[f64], m: usize, w: &[f64], d: &mut [f64]) {
    fn fixed<const M: usize>(rows: &Rows, fd: &[f64], w: &[f64], d: &mut [f64]) {
        for (k, f) in fd.chunks_exact(M).enumerate() {
            let (lo, vals) = rows.row(k);
            let mut res = [0.0; M];
            res.copy_from_slice(f);
            for (va, wi) in vals.iter().zip(w[lo * M..].chunks_exact(M)) {
                for (rc, wc) in res.iter_mut().zip(wi) {
                    *rc -= va * wc;
                }
            }
            for (va, di) in vals.iter().zip(d[lo * M..].chunks_exact_mut(M)) {
                for (dc, rc) in di.iter_mut().zip(&res) {
                    *dc += va * rc;
                }
            }
        }
    }
    match m {
        1 => fixed::<1>(rows, fd, w, d),
        2 => fixed::<2>(rows, fd, w, d),
        3 => fixed::<3>(rows, fd, w, d),
        4 => fixed::<4>(rows, fd, w, d),
        5 => fixed::<5>(rows, fd, w, d),
        6 => fixed::<6>(rows, fd, w, d),
        7 => fixed::<7>(rows, fd, w, d),
        8 => fixed::<8>(rows, fd, w, d),
        _ => {
            let mut res = vec![0.0; m];
            for (k, f) in fd.chunks_exact(m).enumerate() {
                let (lo, vals) = rows.row(k);
                res.copy_from_slice(f);
                for (va, wi) in vals.iter().zip(w[lo * m..].chunks_exact(m)) {
                    for (rc, wc) in res.iter_mut().zip(wi) {
                        *rc -= va * wc;
                    }
                }
                for (va, di) in vals.iter().zip(d[lo * m..].chunks_exact_mut(m)) {
                    for (dc, rc) in di.iter_mut().zip(&res) {
                        *dc += va * rc;
                    }
                }
            }
        }
    }
}

/// `G = RᵀR` for a symmetric positive definite banded `G` (upper band, row `i` holding columns
/// `i..i+bw`), `R` written over `G`. `false` when a pivot is not positive (numerically singular).
fn cholesky_in_place(g: &mut [f64], n: usize, bw: usize) -> bool {
    for i in 0..n {
        let end = (i + bw).min(n);
        for j in i..end {
            // G_ij − Σ_k R_ki R_kj over the rows k < i whose band reaches column j
            let mut s = g[i * bw + (j - i)];
            for k in (j + 1).saturating_sub(bw)..i {
                s -= g[k * bw + (i - k)] * g[k * bw + (j - k)];
            }
            if j == i {
                if !(s > 0.0 && s.is_finite()) {
                    return false;
                }
                g[i * bw] = s.sqrt();
            } else {
                g[i * bw + (j - i)] = s / g[i * bw];
            }
        }
    }
    true
}
