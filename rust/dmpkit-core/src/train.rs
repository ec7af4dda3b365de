//! Training (SPEC 6): numerical derivatives, forcing targets per formulation, LWR and
//! (ridge) least-squares weights.

use nalgebra::Vector3;
use rayon::prelude::*;

use crate::basis::Basis;
use crate::constants::{GLOBAL_REFUSE_REL, ORIGINAL_REFUSE_REL, ORIGINAL_WARN_REL};
use crate::error::{DmpError, Result};
use crate::formulation::{Formulation, TrainMethod};

/// `numpy.gradient(v, t, axis=0, edge_order=2)`, formula for formula (SPEC 6), including NumPy's
/// uniform-spacing path (taken when every `t_{k+1} − t_k` is bit-identical), so that the Rust and
/// NumPy backends see the same derivatives. Needs `v.len() == t.len() ≥ 3`.
pub fn gradient(v: &[Vector3<f64>], t: &[f64]) -> Vec<Vector3<f64>> {
    let n = v.len();
    debug_assert!(n >= 3 && t.len() == n);
    let dx: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    let mut out = vec![Vector3::zeros(); n];
    if dx.iter().all(|&d| d == dx[0]) {
        let h = dx[0];
        for k in 1..n - 1 {
            out[k] = (v[k + 1] - v[k - 1]) / (2.0 * h);
        }
        out[0] = v[0] * (-1.5 / h) + v[1] * (2.0 / h) + v[2] * (-0.5 / h);
        out[n - 1] = v[n - 3] * (0.5 / h) + v[n - 2] * (-2.0 / h) + v[n - 1] * (1.5 / h);
    } else {
        for k in 1..n - 1 {
            let (d1, d2) = (dx[k - 1], dx[k]);
            let a = -d2 / (d1 * (d1 + d2));
            let b = (d2 - d1) / (d1 * d2);
            let c = d1 / (d2 * (d1 + d2));
            out[k] = v[k - 1] * a + v[k] * b + v[k + 1] * c;
        }
        let (d1, d2) = (dx[0], dx[1]);
        let a = -(2.0 * d1 + d2) / (d1 * (d1 + d2));
        let b = (d1 + d2) / (d1 * d2);
        let c = -d1 / (d2 * (d1 + d2));
        out[0] = v[0] * a + v[1] * b + v[2] * c;
        let (d1, d2) = (dx[n - 3], dx[n - 2]);
        let a = d2 / (d1 * (d1 + d2));
        let b = -(d2 + d1) / (d1 * d2);
        let c = (2.0 * d2 + d1) / (d2 * (d1 + d2));
        out[n - 1] = v[n - 3] * a + v[n - 2] * b + v[n - 1] * c;
    }
    out
}

/// What a formulation needs to turn `f_k` into targets `F_d,k` (SPEC 6), in the shared
/// goal-centred form: `original` divides by `scale` coordinate-wise, `bio` computes
/// `f/(α_zβ_z) + offset·x`, `global` takes `f`.
pub struct TargetMap {
    /// `g_d − y₀,d` (position) or `e_Q,0,d` (orientation): the divisor of `original`.
    pub scale: Vector3<f64>,
    /// `g_d − y₀,d` (position) or `−e_Q,0,d` (orientation): the `x` term of `bio`.
    pub offset: Vector3<f64>,
    /// `Δ` whose norm `global` compares with the demo's extent.
    pub delta: Vector3<f64>,
}

const AXES: [&str; 3] = ["x", "y", "z"];

/// Checks that `formulation` can encode the demonstration (SPEC 6) and returns warnings.
/// `extent` is `max_k ‖y_k − y₀,d‖`; `what` names the quantity in messages.
pub fn check_encodable(
    formulation: Formulation,
    map: &TargetMap,
    extent: f64,
    what: &str,
) -> Result<Vec<String>> {
    let mut warnings = Vec::new();
    match formulation {
        Formulation::Original => {
            let norm = map.scale.norm();
            for (j, axis) in AXES.iter().enumerate() {
                let d = map.scale[j].abs();
                if d <= ORIGINAL_REFUSE_REL * norm {
                    return Err(DmpError::NotEncodable(format!(
                        "formulation 'original' cannot encode this demonstration: the {what} \
                         start-goal difference has coordinate {axis} (index {j}) = {:.3e}, \
                         {:.1e} of its norm {norm:.3e}; 'original' scales that coordinate's \
                         forcing term by this difference (paper, section III), so its shape \
                         cannot be learned; use formulation='global' (or 'bio')",
                        map.scale[j],
                        if norm > 0.0 { d / norm } else { 0.0 },
                    )));
                }
                if d < ORIGINAL_WARN_REL * norm {
                    warnings.push(format!(
                        "formulation 'original': {what} coordinate {} (index {j}) differs by only \
                         {:.1e} of the start-goal distance; its forcing term is amplified {:.0}x \
                         and new goals will distort the shape; consider formulation='global'",
                        axis,
                        d / norm,
                        norm / d
                    ));
                }
            }
        }
        Formulation::Bio => {}
        Formulation::Global => {
            let norm = map.delta.norm();
            if norm <= GLOBAL_REFUSE_REL * extent {
                return Err(DmpError::NotEncodable(format!(
                    "formulation 'global' cannot encode this demonstration: its {what} ends \
                     where it starts (|goal - start| = {norm:e}, the motion spans {extent:e}), so \
                     the direction n_d that R_g rotates is undefined (eq. 13); record a demo \
                     whose start and goal differ, or use formulation='bio'"
                )));
            }
        }
    }
    Ok(warnings)
}

/// Forcing targets `F_d,k` (SPEC 6) from `f_k` and the phase `x_k`. Call after
/// [`check_encodable`].
pub fn targets(
    formulation: Formulation,
    f: &[Vector3<f64>],
    x: &[f64],
    map: &TargetMap,
    alpha_beta: f64,
) -> Vec<Vector3<f64>> {
    match formulation {
        Formulation::Original => f.iter().map(|fk| fk.component_div(&map.scale)).collect(),
        Formulation::Bio => f
            .iter()
            .zip(x)
            .map(|(fk, &xk)| fk / alpha_beta + map.offset * xk)
            .collect(),
        Formulation::Global => f.to_vec(),
    }
}

/// Weights per kernel and dimension (SPEC 6).
pub fn fit_weights(
    basis: &Basis,
    x: &[f64],
    fd: &[Vector3<f64>],
    method: TrainMethod,
    ridge: f64,
) -> Result<Vec<Vector3<f64>>> {
    match method {
        TrainMethod::Lwr => lwr(basis, x, fd),
        TrainMethod::Ls => least_squares(basis, x, fd, ridge),
    }
}

/// `w_i = Σ_k Ψ_i(x_k) x_k F_d,k / Σ_k Ψ_i(x_k) x_k²`, 0 when the denominator is 0. Each kernel
/// sums over the samples where it is not negligible (within 1e-16 of its largest activation;
/// see [`Basis::sample_windows`]).
fn lwr(basis: &Basis, x: &[f64], fd: &[Vector3<f64>]) -> Result<Vec<Vector3<f64>>> {
    // Kernels are independent: split them over the cores (deterministic, same sums as serial).
    let windows = basis.sample_windows(x);
    let work = windows.iter().map(|(lo, hi)| hi - lo).sum();
    crate::parallel::run(work, |stop| {
        windows
            .par_iter()
            .enumerate()
            .map(|(i, &(lo, hi))| {
                crate::parallel::check(stop)?;
                let (c, h) = (basis.centers[i], basis.widths[i]);
                let mut num = Vector3::zeros();
                let mut den = 0.0;
                for (xk, fk) in x[lo..hi].iter().zip(&fd[lo..hi]) {
                    let d = xk - c;
                    let psi = (-h * d * d).exp();
                    num += fk * (psi * xk);
                    den += psi * xk * xk;
                }
                Ok(if den == 0.0 {
                    Vector3::zeros()
                } else {
                    num / den
                })
            })
            .collect()
    })?
}

/// Least squares over `Φ_ki = x_k Ψ_i/Σ_jΨ_j` with ridge λ (see `least_squares.rs`: a banded QR
/// solve, or NumPy's SVD `lstsq` for singular and ill-conditioned systems).
fn least_squares(
    basis: &Basis,
    x: &[f64],
    fd: &[Vector3<f64>],
    ridge: f64,
) -> Result<Vec<Vector3<f64>>> {
    let mut flat = crate::memory::with_capacity(3 * fd.len())?;
    flat.extend(fd.iter().flat_map(|v| v.iter().copied()));
    let w = crate::least_squares::solve(basis, x, &flat, 3, ridge)?;
    Ok(w.chunks_exact(3)
        .map(|c| Vector3::new(c[0], c[1], c[2]))
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gradient_is_exact_on_quadratics() {
        // Second-order formulas differentiate a parabola exactly, on uniform and uneven grids.
        let grids: [Vec<f64>; 2] = [
            (0..7).map(|k| k as f64 * 0.1).collect(),
            vec![0.0, 0.1, 0.25, 0.3, 0.6, 0.61, 0.9],
        ];
        for t in grids {
            let v: Vec<_> = t
                .iter()
                .map(|&s| Vector3::new(s * s, 3.0 * s - 1.0, -2.0 * s * s + s))
                .collect();
            let d = gradient(&v, &t);
            for (k, &s) in t.iter().enumerate() {
                let exact = Vector3::new(2.0 * s, 3.0, -4.0 * s + 1.0);
                assert!((d[k] - exact).norm() < 1e-11, "k={k}");
            }
        }
    }
}
