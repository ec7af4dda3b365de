//! The regression of training (math.md §6): numerical derivatives, and the weights by locally
//! weighted regression or (ridge) least squares. What a formulation does with the targets is in
//! `formulation.rs`.

use nalgebra::{Dim, Dyn};
use rayon::prelude::*;

use crate::basis::Basis;
use crate::error::Result;
use crate::linalg::{Alloc, Columns, DefaultAllocator, Vector};
use crate::options::TrainMethod;

/// `numpy.gradient(v, t, axis=0, edge_order=2)`, formula for formula (math.md §6), including
/// NumPy's
/// uniform-spacing path (taken when every `t_{k+1} − t_k` is bit-identical), so that the Rust and
/// NumPy backends see the same derivatives. `v` has one column per sample, `t.len() ≥ 3`.
pub fn gradient<D: Dim>(v: &Columns<D>, t: &[f64]) -> Result<Columns<D>>
where
    DefaultAllocator: Alloc<D>,
{
    let n = v.ncols();
    debug_assert!(n >= 3 && t.len() == n);
    let (d, _) = v.shape_generic();
    let mut dx = crate::memory::with_capacity(n - 1)?;
    dx.extend(t.windows(2).map(|w| w[1] - w[0]));
    let mut out = Columns::<D>::zeros_generic(d, Dyn(n));
    // one stencil (a, b, c) on samples (k0, k0 + 1, k0 + 2) into column k
    let put = |out: &mut Columns<D>, k: usize, k0: usize, (a, b, c): (f64, f64, f64)| {
        for j in 0..d.value() {
            out[(j, k)] = v[(j, k0)] * a + v[(j, k0 + 1)] * b + v[(j, k0 + 2)] * c;
        }
    };
    if dx.iter().all(|&s| s == dx[0]) {
        let h = dx[0];
        for k in 1..n - 1 {
            for j in 0..d.value() {
                out[(j, k)] = (v[(j, k + 1)] - v[(j, k - 1)]) / (2.0 * h);
            }
        }
        put(&mut out, 0, 0, (-1.5 / h, 2.0 / h, -0.5 / h));
        put(&mut out, n - 1, n - 3, (0.5 / h, -2.0 / h, 1.5 / h));
        return Ok(out);
    }
    for k in 1..n - 1 {
        let (d1, d2) = (dx[k - 1], dx[k]);
        let a = -d2 / (d1 * (d1 + d2));
        let b = (d2 - d1) / (d1 * d2);
        let c = d1 / (d2 * (d1 + d2));
        put(&mut out, k, k - 1, (a, b, c));
    }
    let (d1, d2) = (dx[0], dx[1]);
    let a = -(2.0 * d1 + d2) / (d1 * (d1 + d2));
    let b = (d1 + d2) / (d1 * d2);
    let c = -d1 / (d2 * (d1 + d2));
    put(&mut out, 0, 0, (a, b, c));
    let (d1, d2) = (dx[n - 3], dx[n - 2]);
    let a = d2 / (d1 * (d1 + d2));
    let b = -(d2 + d1) / (d1 * d2);
    let c = (2.0 * d2 + d1) / (d2 * (d1 + d2));
    put(&mut out, n - 1, n - 3, (a, b, c));
    Ok(out)
}

/// Weights per kernel and dimension (math.md §6): one column per kernel.
pub fn fit_weights<D: Dim>(
    basis: &Basis,
    x: &[f64],
    fd: &Columns<D>,
    method: TrainMethod,
    ridge: f64,
) -> Result<Columns<D>>
where
    DefaultAllocator: Alloc<D>,
    Vector<D>: Send,
    Columns<D>: Sync,
{
    match method {
        TrainMethod::Lwr => lwr(basis, x, fd),
        TrainMethod::Ls => {
            let (d, _) = fd.shape_generic();
            // one column per sample is the row-major (T, D) the solver takes
            let w = crate::least_squares::solve(basis, x, fd.as_slice(), d.value(), ridge)?;
            Ok(Columns::<D>::from_vec_generic(d, Dyn(basis.len()), w))
        }
    }
}

/// `w_i = Σ_k Ψ_i(x_k) x_k F_d,k / Σ_k Ψ_i(x_k) x_k²`, 0 when the denominator is 0. Each kernel
/// sums over the samples where it is not negligible (within 1e-16 of its largest activation;
/// see [`Basis::sample_windows`]).
fn lwr<D: Dim>(basis: &Basis, x: &[f64], fd: &Columns<D>) -> Result<Columns<D>>
where
    DefaultAllocator: Alloc<D>,
    Vector<D>: Send,
    Columns<D>: Sync,
{
    let (d, _) = fd.shape_generic();
    // Kernels are independent: split them over the cores (deterministic, same sums as serial).
    let windows = basis.sample_windows(x);
    let work = windows.iter().map(|(lo, hi)| hi - lo).sum();
    let cols: Vec<Vector<D>> = crate::parallel::run(work, |stop| {
        windows
            .par_iter()
            .enumerate()
            .map(|(i, &(lo, hi))| {
                crate::parallel::check(stop)?;
                let (c, h) = (basis.centers[i], basis.widths[i]);
                let mut num = crate::linalg::zeros(d);
                let mut den = 0.0;
                for (k, &xk) in x.iter().enumerate().take(hi).skip(lo) {
                    let dk = xk - c;
                    let psi = (-h * dk * dk).exp();
                    num.axpy(psi * xk, &fd.column(k), 1.0);
                    den += psi * xk * xk;
                }
                if den == 0.0 {
                    num.fill(0.0);
                } else {
                    num /= den;
                }
                Ok(num)
            })
            .collect::<Result<Vec<_>>>()
    })??;
    let mut w = Columns::<D>::zeros_generic(d, Dyn(basis.len()));
    for (i, c) in cols.iter().enumerate() {
        w.set_column(i, c);
    }
    Ok(w)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::U3;

    #[test]
    fn gradient_is_exact_on_quadratics() {
        // Second-order formulas differentiate a parabola exactly, on uniform and uneven grids.
        let grids: [Vec<f64>; 2] = [
            (0..7).map(|k| k as f64 * 0.1).collect(),
            vec![0.0, 0.1, 0.25, 0.3, 0.6, 0.61, 0.9],
        ];
        for t in grids {
            let v = Columns::<U3>::from_fn(t.len(), |j, k| {
                let s = t[k];
                [s * s, 3.0 * s - 1.0, -2.0 * s * s + s][j]
            });
            let g = gradient(&v, &t).unwrap();
            for (k, &s) in t.iter().enumerate() {
                let exact = [2.0 * s, 3.0, -4.0 * s + 1.0];
                for j in 0..3 {
                    assert!((g[(j, k)] - exact[j]).abs() < 1e-11, "k={k}");
                }
            }
        }
    }
}
