//! Canonical phase, Gaussian kernels and the forcing term (math.md §2).

use nalgebra::Dim;

use crate::constants::KERNEL_NEGLIGIBLE;
use crate::linalg::{Alloc, Columns, DefaultAllocator, Vector};

/// Where the walk over the non-negligible kernels puts `Ψ̃_i`: the weighted sums it forms.
trait Accumulate {
    /// Starts over (the walk restarts from another kernel).
    fn reset(&mut self);
    /// Adds kernel `i` with activation `psi`.
    fn add(&mut self, i: usize, psi: f64);
}

/// `Σ_i w_i Ψ̃_i` into `out`.
struct Sum<'a, D: Dim>
where
    DefaultAllocator: Alloc<D>,
{
    weights: &'a Columns<D>,
    out: &'a mut Vector<D>,
}

impl<D: Dim> Accumulate for Sum<'_, D>
where
    DefaultAllocator: Alloc<D>,
{
    #[inline]
    fn reset(&mut self) {
        self.out.fill(0.0);
    }
    #[inline]
    fn add(&mut self, i: usize, psi: f64) {
        self.out.axpy(psi, &self.weights.column(i), 1.0);
    }
}

/// Two weighted sums over the same activations.
struct PairSum<'a, D: Dim>
where
    DefaultAllocator: Alloc<D>,
{
    wa: &'a Columns<D>,
    wb: &'a Columns<D>,
    a: &'a mut Vector<D>,
    b: &'a mut Vector<D>,
}

impl<D: Dim> Accumulate for PairSum<'_, D>
where
    DefaultAllocator: Alloc<D>,
{
    #[inline]
    fn reset(&mut self) {
        self.a.fill(0.0);
        self.b.fill(0.0);
    }
    #[inline]
    fn add(&mut self, i: usize, psi: f64) {
        self.a.axpy(psi, &self.wa.column(i), 1.0);
        self.b.axpy(psi, &self.wb.column(i), 1.0);
    }
}

/// The activations of one walk, recorded in walk order (a restart drops what was recorded).
struct Record<'a> {
    entries: &'a mut Vec<(u32, f64)>,
    start: usize,
}

impl Accumulate for Record<'_> {
    #[inline]
    fn reset(&mut self) {
        self.entries.truncate(self.start);
    }
    #[inline]
    fn add(&mut self, i: usize, psi: f64) {
        self.entries.push((i as u32, psi));
    }
}

/// The kernel activations at a sequence of phases, computed once and replayed for any weights:
/// the items of a batch share their phases (same τ and dt), so the exponentials of the kernel
/// walk are evaluated once per batch instead of once per item. Replaying gives the forcing
/// values of [`Basis::forcing_into`] bit for bit (the same activations, summed in the same
/// order).
#[derive(Clone, Debug, Default)]
pub(crate) struct ActivationPlan {
    /// Evaluation `e` owns `entries[offsets[e]..offsets[e + 1]]`.
    offsets: Vec<usize>,
    /// `(kernel, Ψ̃_i)` in walk order.
    entries: Vec<(u32, f64)>,
    /// `x / Σ_i Ψ̃_i` per evaluation.
    scale: Vec<f64>,
}

impl ActivationPlan {
    /// `F(x)` of evaluation `e` for `weights` into `out`.
    #[inline]
    pub(crate) fn forcing_into<D: Dim>(&self, e: usize, weights: &Columns<D>, out: &mut Vector<D>)
    where
        DefaultAllocator: Alloc<D>,
    {
        // `out += Ψ̃_i w_i` in walk order, on the raw columns: the values of the walk's `axpy`
        // (`Ψ̃_i w + 1·out`), without its per-call overhead on small vectors
        fn sum<const N: usize>(entries: &[(u32, f64)], w: &[f64], o: &mut [f64]) {
            let mut acc = [0.0; N];
            for &(i, psi) in entries {
                let col = &w[i as usize * N..(i as usize + 1) * N];
                for (a, c) in acc.iter_mut().zip(col) {
                    *a += psi * c;
                }
            }
            o.copy_from_slice(&acc);
        }
        let entries = &self.entries[self.offsets[e]..self.offsets[e + 1]];
        let (w, o) = (weights.as_slice(), out.as_mut_slice());
        match o.len() {
            1 => sum::<1>(entries, w, o),
            2 => sum::<2>(entries, w, o),
            3 => sum::<3>(entries, w, o),
            4 => sum::<4>(entries, w, o),
            6 => sum::<6>(entries, w, o),
            7 => sum::<7>(entries, w, o),
            d => {
                o.fill(0.0);
                for &(i, psi) in entries {
                    let col = &w[i as usize * d..(i as usize + 1) * d];
                    for (a, c) in o.iter_mut().zip(col) {
                        *a += psi * c;
                    }
                }
            }
        }
        *out *= self.scale[e];
    }
}

/// `−ln(KERNEL_NEGLIGIBLE)`: a kernel whose exponent exceeds the smallest one by more than this
/// has `Ψ̃_i < 1e-16` and may be skipped (math.md §2).
pub(crate) fn negligible_exponent() -> f64 {
    -KERNEL_NEGLIGIBLE.ln()
}

/// Kernel centres and widths of one DMP (shared by every dimension and, in a Cartesian DMP, by
/// position and orientation).
#[derive(Clone, Debug, PartialEq)]
pub struct Basis {
    /// Centres `c_i`, decreasing from 1.
    pub centers: Vec<f64>,
    /// Inverse widths `h_i`.
    pub widths: Vec<f64>,
}

impl Basis {
    /// `c_i = exp(−α_x (T_d/τ_d)(i−1)/(N−1))`, `h_i = 1/(κ(c_{i+1} − c_i))²`, `h_N = h_{N−1}`
    /// (math.md §2). `n ≥ 2`, `alpha_x`, `kernel_width`, `duration_ratio = T_d/τ_d` positive:
    /// the callers check.
    pub fn new(n: usize, alpha_x: f64, duration_ratio: f64, kernel_width: f64) -> Basis {
        let centers: Vec<f64> = (0..n)
            .map(|i| (-alpha_x * duration_ratio * i as f64 / (n - 1) as f64).exp())
            .collect();
        let mut widths: Vec<f64> = centers
            .windows(2)
            .map(|c| {
                let d = kernel_width * (c[1] - c[0]);
                1.0 / (d * d)
            })
            .collect();
        widths.push(widths[n - 2]);
        Basis { centers, widths }
    }

    /// Number of kernels N.
    pub fn len(&self) -> usize {
        self.centers.len()
    }

    /// Always false: a basis has at least two kernels.
    pub fn is_empty(&self) -> bool {
        self.centers.is_empty()
    }

    /// The shift `m = min_i h_i (x − c_i)²` of math.md §2.
    #[inline]
    fn shift(&self, x: f64) -> f64 {
        self.centers
            .iter()
            .zip(&self.widths)
            .map(|(c, h)| h * (x - c) * (x - c))
            .fold(f64::INFINITY, f64::min)
    }

    /// Normalised basis `x Ψ̃_i(x)/Σ_j Ψ̃_j(x)` (the shift cancels; math.md §6 least squares).
    pub fn normalized_row(&self, x: f64, out: &mut [f64]) {
        let m = self.shift(x);
        let mut sum = 0.0;
        for ((o, c), h) in out.iter_mut().zip(&self.centers).zip(&self.widths) {
            *o = (-h * (x - c) * (x - c) + m).exp();
            sum += *o;
        }
        for o in out.iter_mut() {
            *o *= x / sum;
        }
    }

    /// Forcing term `F(x) = x Σ_i w_i Ψ̃_i / Σ_i Ψ̃_i` (eq. 2, math.md §2) into `out`, every kernel
    /// evaluated: the plain statement, kept as the reference for [`Basis::forcing_into`].
    pub fn forcing_full<D: Dim>(&self, weights: &Columns<D>, x: f64, out: &mut Vector<D>)
    where
        DefaultAllocator: Alloc<D>,
    {
        let m = self.shift(x);
        out.fill(0.0);
        let mut den = 0.0;
        for (i, (c, h)) in self.centers.iter().zip(&self.widths).enumerate() {
            let psi = (-h * (x - c) * (x - c) + m).exp();
            out.axpy(psi, &weights.column(i), 1.0);
            den += psi;
        }
        *out *= x / den;
    }

    /// The exponent `h_i (x − c_i)²` of kernel `i` at phase `x`.
    #[inline]
    pub(crate) fn exponent(&self, i: usize, x: f64) -> f64 {
        let d = x - self.centers[i];
        self.widths[i] * d * d
    }

    /// The kernel with the smallest exponent `h_i (x − c_i)²`, by descent from `hint`. Along the
    /// kernel index the exponent has a single minimum (centres are monotonic and the widths
    /// follow their spacing), so descent finds the global one; from the previous step's index it
    /// takes O(1) moves because `x` changes little per step.
    #[inline]
    pub fn nearest(&self, x: f64, hint: usize) -> (usize, f64) {
        let n = self.centers.len();
        let mut i = hint.min(n - 1);
        let mut e = self.exponent(i, x);
        while i + 1 < n {
            let e1 = self.exponent(i + 1, x);
            if e1 >= e {
                break;
            }
            i += 1;
            e = e1;
        }
        while i > 0 {
            let e0 = self.exponent(i - 1, x);
            if e0 >= e {
                break;
            }
            i -= 1;
            e = e0;
        }
        (i, e)
    }

    /// A starting index for [`Basis::nearest`] without history: centres are equally spaced in
    /// `ln c`, so `i ≈ ln x / ln c_2`.
    #[inline]
    pub fn guess(&self, x: f64) -> usize {
        let step = self.centers[1].ln();
        if x > 0.0 && step < 0.0 {
            let g = (x.ln() / step).round();
            if g > 0.0 {
                return (g as usize).min(self.centers.len() - 1);
            }
        }
        0
    }

    /// Walks the kernels that are not negligible at `x` (`Ψ̃_i ≥ 1e-16`; math.md §2 allows dropping
    /// the rest): out from the nearest kernel while the exponent stays within `−ln 1e-16` of
    /// the smallest, calling `acc.add(i, Ψ̃_i)`. Returns `Σ Ψ̃_i`. `hint` is the nearest kernel
    /// of the previous call and is updated.
    #[inline]
    fn walk(&self, x: f64, hint: &mut usize, acc: &mut impl Accumulate) -> f64 {
        let (i0, m) = self.nearest(x, *hint);
        if let Some(den) = self.walk_from(x, i0, m, acc) {
            *hint = i0;
            return den;
        }
        // The descent stopped on a plateau of equal exponents that is not the minimum (only at
        // extreme widths, where the exponents round to equal values): take the exact minimum,
        // from which no smaller exponent can show up.
        let (i0, m) = self.exact_nearest(x);
        *hint = i0;
        acc.reset();
        match self.walk_from(x, i0, m, acc) {
            Some(den) => den,
            None => {
                acc.reset();
                1.0
            }
        }
    }

    /// The walk from kernel `i0` with exponent `m`; `None` if a smaller exponent than `m` shows
    /// up (then `m` was not the minimum and `Ψ̃` would exceed 1, possibly overflow).
    #[inline]
    fn walk_from(&self, x: f64, i0: usize, m: f64, acc: &mut impl Accumulate) -> Option<f64> {
        let cut = m + negligible_exponent();
        acc.reset();
        acc.add(i0, 1.0);
        let mut den = 1.0;
        for i in (0..i0).rev() {
            let e = self.exponent(i, x);
            if e > cut {
                break;
            }
            if e < m {
                return None;
            }
            let psi = (m - e).exp();
            acc.add(i, psi);
            den += psi;
        }
        for i in i0 + 1..self.centers.len() {
            let e = self.exponent(i, x);
            if e > cut {
                break;
            }
            if e < m {
                return None;
            }
            let psi = (m - e).exp();
            acc.add(i, psi);
            den += psi;
        }
        Some(den)
    }

    /// The kernel with the smallest exponent, by a full scan.
    fn exact_nearest(&self, x: f64) -> (usize, f64) {
        (0..self.centers.len())
            .map(|i| (i, self.exponent(i, x)))
            .fold((0, f64::INFINITY), |a, b| if b.1 < a.1 { b } else { a })
    }

    /// Forcing term `F(x)` (eq. 2, math.md §2) into `out`, over the non-negligible kernels (see
    /// `walk`). Allocation-free; agrees with [`Basis::forcing_full`] to ~1e-16 relative (tested).
    #[inline]
    pub fn forcing_into<D: Dim>(
        &self,
        weights: &Columns<D>,
        x: f64,
        hint: &mut usize,
        out: &mut Vector<D>,
    ) where
        DefaultAllocator: Alloc<D>,
    {
        let den = self.walk(x, hint, &mut Sum { weights, out });
        *out *= x / den;
    }

    /// Two forcing terms on the same kernels and phase (a Cartesian DMP's position and
    /// orientation share both): the activations are computed once.
    #[inline]
    pub fn forcing_pair_into<D: Dim>(
        &self,
        weights: (&Columns<D>, &Columns<D>),
        x: f64,
        hint: &mut usize,
        out: (&mut Vector<D>, &mut Vector<D>),
    ) where
        DefaultAllocator: Alloc<D>,
    {
        let (a, b) = out;
        let mut acc = PairSum {
            wa: weights.0,
            wb: weights.1,
            a,
            b,
        };
        let s = x / self.walk(x, hint, &mut acc);
        *acc.a *= s;
        *acc.b *= s;
    }

    /// Records the activations at `phases`, evaluated in order with one walking hint as a
    /// sequence of [`Basis::forcing_into`] calls starting from `hint` would (see
    /// [`ActivationPlan`]). `kernels_per_phase` sizes the buffers (a guess; they grow).
    ///
    /// # Errors
    /// `TooLarge` / `OutOfMemory` when the buffers do not fit the memory limit.
    pub(crate) fn plan(
        &self,
        phases: impl ExactSizeIterator<Item = f64>,
        mut hint: usize,
    ) -> crate::error::Result<ActivationPlan> {
        let n = phases.len();
        let per_phase = self.len().min(64);
        let mut plan = ActivationPlan {
            offsets: crate::memory::with_capacity(n + 1)?,
            entries: crate::memory::with_capacity(n.saturating_mul(per_phase))?,
            scale: crate::memory::with_capacity(n)?,
        };
        plan.offsets.push(0);
        for x in phases {
            let start = plan.entries.len();
            let mut rec = Record {
                entries: &mut plan.entries,
                start,
            };
            let den = self.walk(x, &mut hint, &mut rec);
            plan.scale.push(x / den);
            plan.offsets.push(plan.entries.len());
        }
        Ok(plan)
    }

    /// [`Basis::forcing_into`] without history.
    #[inline]
    pub fn forcing<D: Dim>(&self, weights: &Columns<D>, x: f64, out: &mut Vector<D>)
    where
        DefaultAllocator: Alloc<D>,
    {
        let mut hint = self.guess(x);
        self.forcing_into(weights, x, &mut hint, out)
    }

    /// For each kernel, the range of samples `k` (phases `x_k`, strictly decreasing) where
    /// `Ψ_i(x_k)` is within a factor 1e-16 of the kernel's largest value over the samples: the
    /// others cannot change that kernel's LWR weight beyond round-off (math.md §6).
    pub fn sample_windows(&self, x: &[f64]) -> Vec<(usize, usize)> {
        let t = x.len();
        (0..self.len())
            .map(|i| {
                // closest sample to c_i: x is decreasing, so search on the reversed order
                let c = self.centers[i];
                let p = x.partition_point(|&v| v > c); // first k with x_k <= c
                let mut best = p.min(t - 1);
                if p > 0 && (x[p - 1] - c).abs() < (x[best] - c).abs() {
                    best = p - 1;
                }
                let cut = self.exponent(i, x[best]) + negligible_exponent();
                // The exponent grows monotonically away from `best` on either side (x is
                // monotonic), so each end of the window is a binary search: O(log T) per kernel
                // instead of a walk over a wide kernel's samples.
                let lo = x[..best].partition_point(|&v| self.exponent(i, v) > cut);
                let hi = best + 1 + x[best + 1..].partition_point(|&v| self.exponent(i, v) <= cut);
                (lo, hi)
            })
            .collect()
    }
}

/// The phase after one decay step, `x·exp(−α_x dt/τ)` (math.md §2), flushed to 0 once it drops
/// below
/// the smallest normal float: subnormal arithmetic is ~100x slower, and at `x < 2.2e-308` the
/// forcing term `x·(...)` is zero to every printed digit, so very long runs keep their speed.
#[inline]
pub fn decay_phase(x: f64, factor: f64) -> f64 {
    let x1 = x * factor;
    if x1 < f64::MIN_POSITIVE {
        0.0
    } else {
        x1
    }
}

/// Phase decay factor over one step: `exp(−α_x dt/τ)` (math.md §2, exact integration).
#[inline]
pub fn phase_decay(alpha_x: f64, dt: f64, tau: f64) -> f64 {
    (-alpha_x * dt / tau).exp()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn centres_and_widths_follow_spec() {
        let b = Basis::new(5, 4.0, 1.0, 1.0);
        assert_eq!(b.centers[0], 1.0);
        assert!((b.centers[4] - (-4.0f64).exp()).abs() < 1e-15);
        let d = b.centers[1] - b.centers[0];
        assert!((b.widths[0] - 1.0 / (d * d)).abs() <= 1e-12 * b.widths[0]);
        assert_eq!(b.widths[4], b.widths[3]);
    }

    /// math.md §2 allows dropping kernels below 1e-16; the effect is bounded by 1e-12 relative
    /// to the full sum (scaled by x·max‖w‖, the size F can reach), the README's tolerance.
    const TRUNCATION_RTOL: f64 = 1e-12;

    #[test]
    fn truncated_sum_matches_full_sum() {
        use nalgebra::{Vector3, U3};
        for &(n, alpha_x, ratio, kappa) in &[
            (100, 4.61, 1.0, 1.0),
            (10, 4.61, 1.0, 0.3),
            (50, 8.0, 0.5, 2.5),
            (2, 1.0, 1.0, 1.0),
            (300, 4.61, 1.3, 0.7),
        ] {
            let b = Basis::new(n, alpha_x, ratio, kappa);
            let w = Columns::<U3>::from_fn(n, |j, i| {
                let s = i as f64;
                [(0.7 * s).sin() * 1e3, (0.3 * s).cos() - 5.0, s][j]
            });
            let wmax = w.column_iter().map(|v| v.norm()).fold(0.0, f64::max);
            let mut hint = 0;
            let (mut full, mut fast, mut cold) =
                (Vector3::zeros(), Vector3::zeros(), Vector3::zeros());
            for k in 0..=5000 {
                let x = (-(alpha_x * 1.6) * k as f64 / 5000.0).exp();
                b.forcing_full(&w, x, &mut full);
                b.forcing_into(&w, x, &mut hint, &mut fast);
                b.forcing(&w, x, &mut cold);
                let tol = TRUNCATION_RTOL * x * wmax;
                assert!((full - fast).norm() <= tol, "n={n} x={x}");
                assert!((full - cold).norm() <= tol, "n={n} x={x}");
            }
        }
    }

    #[test]
    fn forcing_is_finite_far_from_every_kernel() {
        use nalgebra::{Vector3, U3};
        // Without the shift every Ψ_i underflows at x = 0 for narrow kernels and F would be 0/0.
        let b = Basis::new(100, 4.61, 1.0, 0.2);
        let w = Columns::<U3>::from_fn(100, |j, _| [1.0, 2.0, 3.0][j]);
        let mut f = Vector3::zeros();
        b.forcing(&w, 1e-300, &mut f);
        assert!(f.iter().all(|v| v.is_finite()));
        b.forcing(&w, 0.5, &mut f);
        assert!((f - Vector3::new(0.5, 1.0, 1.5)).norm() < 1e-12);
    }
}
