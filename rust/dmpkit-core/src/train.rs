//! The regression of training (math.md §6): numerical derivatives, and the weights by locally
//! weighted regression or (ridge) least squares. What a formulation does with the targets is in
//! `formulation.rs`.

use nalgebra::{Dim, Dyn};
use rayon::prelude::*;

use crate::basis::Basis;
use crate::constants::ILL_CONDITIONED_COND;
use crate::display::show_magnitude;
use crate::error::Result;
use crate::linalg::{Alloc, Columns, DefaultAllocator, Vector};
use crate::named::TrainMethod;

/// The derivative stencil of `numpy.gradient(v, t, axis=0, edge_order=2)` on the time stamps
/// `t` (math.md §6), formula for formula, including NumPy's uniform-spacing path (taken when
/// every `t_{k+1} − t_k` is bit-identical), so that the Rust and NumPy backends see the same
/// derivatives. Built once per fit and applied to the samples and to their first derivatives.
pub struct Stencil {
    /// The spacing when it is uniform.
    uniform: Option<f64>,
    /// Otherwise `(a, b, c)` per sample: `v'_k = a v_{k0} + b v_{k0+1} + c v_{k0+2}` with
    /// `k0 = 0` at the first sample, `n − 3` at the last and `k − 1` in between.
    weights: Vec<[f64; 3]>,
}

impl Stencil {
    /// The stencil of `t` (`t.len() ≥ 3`, increasing).
    ///
    /// # Errors
    /// `TooLarge` / `OutOfMemory` when its `3·t.len()` values do not fit the memory limit.
    pub fn new(t: &[f64]) -> Result<Self> {
        let n = t.len();
        debug_assert!(n >= 3);
        let h = t[1] - t[0];
        if t.windows(2).all(|w| w[1] - w[0] == h) {
            return Ok(Stencil {
                uniform: Some(h),
                weights: Vec::new(),
            });
        }
        let mut weights = crate::memory::with_capacity(n)?;
        let (d1, d2) = (t[1] - t[0], t[2] - t[1]);
        weights.push([
            -(2.0 * d1 + d2) / (d1 * (d1 + d2)),
            (d1 + d2) / (d1 * d2),
            -d1 / (d2 * (d1 + d2)),
        ]);
        weights.extend(t.windows(3).map(|w| {
            let (d1, d2) = (w[1] - w[0], w[2] - w[1]);
            [
                -d2 / (d1 * (d1 + d2)),
                (d2 - d1) / (d1 * d2),
                d1 / (d2 * (d1 + d2)),
            ]
        }));
        let (d1, d2) = (t[n - 2] - t[n - 3], t[n - 1] - t[n - 2]);
        weights.push([
            d2 / (d1 * (d1 + d2)),
            -(d2 + d1) / (d1 * d2),
            (2.0 * d2 + d1) / (d2 * (d1 + d2)),
        ]);
        Ok(Stencil {
            uniform: None,
            weights,
        })
    }

    /// The derivative of `v` (one column per sample, as many samples as the stencil's stamps).
    ///
    /// # Errors
    /// `TooLarge` / `OutOfMemory` when the result does not fit the memory limit.
    pub fn apply<D: Dim>(&self, v: &Columns<D>) -> Result<Columns<D>>
    where
        DefaultAllocator: Alloc<D>,
    {
        let (d, _) = v.shape_generic();
        let (dv, n) = (d.value(), v.ncols());
        // on the raw columns (sample k is values[k·D..(k+1)·D]): consecutive triples of
        // samples, without index checks
        let src = v.as_slice();
        let mut out = crate::memory::zeros(n * dv)?;
        let sample = |k: usize| &src[k * dv..(k + 1) * dv];
        let triples = || {
            let s = src.chunks_exact(dv);
            s.clone().zip(s.clone().skip(1)).zip(s.skip(2))
        };
        let put = |o: &mut [f64], ((p, q), r): ((&[f64], &[f64]), &[f64]), [a, b, c]: [f64; 3]| {
            for (((o, p), q), r) in o.iter_mut().zip(p).zip(q).zip(r) {
                *o = p * a + q * b + r * c;
            }
        };
        let (first, rest) = out.split_at_mut(dv);
        let (inner, last) = rest.split_at_mut((n - 2) * dv);
        let ends = (
            ((sample(0), sample(1)), sample(2)),
            ((sample(n - 3), sample(n - 2)), sample(n - 1)),
        );
        match self.uniform {
            Some(h) => {
                put(first, ends.0, [-1.5 / h, 2.0 / h, -0.5 / h]);
                for (o, ((p, _), r)) in inner.chunks_exact_mut(dv).zip(triples()) {
                    for ((o, p), r) in o.iter_mut().zip(p).zip(r) {
                        *o = (r - p) / (2.0 * h);
                    }
                }
                put(last, ends.1, [0.5 / h, -2.0 / h, 1.5 / h]);
            }
            None => {
                put(first, ends.0, self.weights[0]);
                let rows = inner.chunks_exact_mut(dv).zip(triples());
                for ((o, s), &w) in rows.zip(&self.weights[1..n - 1]) {
                    put(o, s, w);
                }
                put(last, ends.1, self.weights[n - 1]);
            }
        }
        debug_assert_eq!(out.len(), n * dv);
        Ok(Columns::<D>::from_vec_generic(d, Dyn(n), out))
    }
}

/// Weights per kernel and dimension (math.md §6): one column per kernel, and the warning of an
/// ill-conditioned least-squares fit without ridge ([`ill_conditioned`]). `what` names the
/// samples in it ("position").
pub fn fit_weights<D: Dim>(
    basis: &Basis,
    x: &[f64],
    fd: &Columns<D>,
    method: TrainMethod,
    ridge: f64,
    what: &str,
) -> Result<(Columns<D>, Option<String>)>
where
    DefaultAllocator: Alloc<D>,
    Vector<D>: Send,
    Columns<D>: Sync,
{
    match method {
        TrainMethod::Lwr => Ok((lwr(basis, x, fd)?, None)),
        TrainMethod::Ls => {
            let (d, _) = fd.shape_generic();
            // one column per sample is the row-major (T, D) the solver takes
            let sol = crate::least_squares::solve(basis, x, fd.as_slice(), d.value(), ridge)?;
            let warning = sol
                .condition
                .and_then(|c| ill_conditioned(what, x.len(), basis.len(), c));
            let w = Columns::<D>::from_vec_generic(d, Dyn(basis.len()), sol.weights);
            Ok((w, warning))
        }
    }
}

/// The warning of a least-squares fit without ridge on `samples` samples and `kernels` kernels
/// whose `cond(Φ)` exceeds [`ILL_CONDITIONED_COND`] (math.md §6), else `None`. A condition
/// number at `lstsq`'s cut-off `1/(ε·max(T, N))` or beyond is said to be singular to round-off
/// (its value is round-off itself); below, one significant digit is shown (the NumPy reference
/// computes it from the same singular values, and they agree to round-off times it).
pub(crate) fn ill_conditioned(
    what: &str,
    samples: usize,
    kernels: usize,
    cond: f64,
) -> Option<String> {
    if cond.is_nan() || cond <= ILL_CONDITIONED_COND {
        return None;
    }
    let singular = cond * f64::EPSILON * samples.max(kernels) as f64 >= 1.0;
    let shown = if singular {
        "singular to round-off".to_string()
    } else {
        format!("condition number {}", show_magnitude(cond))
    };
    Some(format!(
        "least squares (train='ls') on {samples} {what} samples with {kernels} kernels is \
         ill-conditioned ({shown}): the weights are not determined by the demonstration, so \
         they can be huge and a reproduction can leave the demonstration by far between its \
         samples; pass ridge=1e-6 (or larger), use fewer kernels, or record samples spread over \
         the whole motion"
    ))
}

/// Samples per block of kernel activations in [`lwr`] (two stack arrays of this many values).
const EXP_BLOCK: usize = 256;

/// `acc += Σ_k ψ_k x_k f_k` over one block (`f` holds the block's samples, `acc.len()` values
/// each), returning `Σ_k ψ_k x_k²`. Dimensions up to 8 take a copy of the loop specialised to
/// their length, which the compiler unrolls into registers.
fn accumulate(acc: &mut [f64], xs: &[f64], psi: &[f64], f: &[f64]) -> f64 {
    fn fixed<const N: usize>(acc: &mut [f64], xs: &[f64], psi: &[f64], f: &[f64]) -> f64 {
        // even and odd samples in two sets of sums: two chains of additions in flight instead
        // of one, whose latency bounded the loop
        let (mut even, mut odd) = ([0.0; N], [0.0; N]);
        let (mut den_even, mut den_odd) = (0.0, 0.0);
        let pairs = xs.chunks_exact(2).zip(psi.chunks_exact(2));
        for ((x2, p2), f2) in pairs.zip(f.chunks_exact(2 * N)) {
            let (a0, a1) = (p2[0] * x2[0], p2[1] * x2[1]);
            let (f0, f1) = f2.split_at(N);
            for ((s, v), a) in even.iter_mut().zip(f0).zip([a0; N]) {
                *s += v * a;
            }
            for ((s, v), a) in odd.iter_mut().zip(f1).zip([a1; N]) {
                *s += v * a;
            }
            den_even += a0 * x2[0];
            den_odd += a1 * x2[1];
        }
        if xs.len() % 2 == 1 {
            let k = xs.len() - 1;
            let a = psi[k] * xs[k];
            for (s, v) in even.iter_mut().zip(&f[k * N..]) {
                *s += v * a;
            }
            den_even += a * xs[k];
        }
        for ((o, e), d) in acc.iter_mut().zip(even).zip(odd) {
            *o += e + d;
        }
        den_even + den_odd
    }
    match acc.len() {
        1 => fixed::<1>(acc, xs, psi, f),
        2 => fixed::<2>(acc, xs, psi, f),
        3 => fixed::<3>(acc, xs, psi, f),
        4 => fixed::<4>(acc, xs, psi, f),
        5 => fixed::<5>(acc, xs, psi, f),
        6 => fixed::<6>(acc, xs, psi, f),
        7 => fixed::<7>(acc, xs, psi, f),
        8 => fixed::<8>(acc, xs, psi, f),
        dv => {
            let mut den = 0.0;
            for ((&xk, &p), fk) in xs.iter().zip(psi).zip(f.chunks_exact(dv)) {
                let a = p * xk;
                for (s, v) in acc.iter_mut().zip(fk) {
                    *s += v * a;
                }
                den += a * xk;
            }
            den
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
    let samples = windows.iter().map(|(lo, hi)| hi - lo).sum();
    let work = crate::parallel::work(samples, d.value());
    let cols: Vec<Vector<D>> = crate::parallel::run(work, |stop| {
        windows
            .par_iter()
            .enumerate()
            .map(|(i, &(lo, hi))| {
                crate::parallel::check(stop)?;
                let (c, h) = (basis.centers[i], basis.widths[i]);
                let mut num = crate::linalg::zeros(d);
                let mut den = 0.0;
                // the window in blocks: the block's activations at once (a vectorised exp, on
                // the stack), then the sums on the raw columns (sample k is values[k·D..(k+1)·D])
                let (values, dv) = (fd.as_slice(), d.value());
                let acc = num.as_mut_slice();
                let mut args = [0.0; EXP_BLOCK];
                let mut psi = [0.0; EXP_BLOCK];
                let blocks = x[lo..hi]
                    .chunks(EXP_BLOCK)
                    .zip(values[lo * dv..hi * dv].chunks(EXP_BLOCK * dv));
                for (xs, fs) in blocks {
                    let (args, psi) = (&mut args[..xs.len()], &mut psi[..xs.len()]);
                    for (a, &xk) in args.iter_mut().zip(xs) {
                        let dk = xk - c;
                        *a = -h * dk * dk;
                    }
                    crate::fastexp::exp_into(args, psi);
                    den += accumulate(acc, xs, psi, fs);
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
            let g = Stencil::new(&t).unwrap().apply(&v).unwrap();
            for (k, &s) in t.iter().enumerate() {
                let exact = [2.0 * s, 3.0, -4.0 * s + 1.0];
                for j in 0..3 {
                    assert!((g[(j, k)] - exact[j]).abs() < 1e-11, "k={k}");
                }
            }
        }
    }

    #[test]
    fn ill_conditioned_least_squares_warns_above_the_bound() {
        assert_eq!(
            ill_conditioned("position", 300, 50, ILL_CONDITIONED_COND),
            None
        );
        assert_eq!(ill_conditioned("position", 300, 50, 500.0), None);
        let msg = ill_conditioned("position", 300, 50, 3.2e12).unwrap();
        assert!(msg.starts_with(
            "least squares (train='ls') on 300 position samples with 50 kernels is \
             ill-conditioned (condition number 3e12): "
        ));
        assert!(msg.contains("pass ridge=1e-6"), "{msg}");
        // at lstsq's cut-off 1/(ε·max(T, N)) ≈ 1.5e13 the value is round-off: not shown
        for cond in [1.6e13, f64::INFINITY] {
            let msg = ill_conditioned("orientation", 300, 50, cond).unwrap();
            assert!(msg.contains("(singular to round-off)"), "{msg}");
        }
    }
}
