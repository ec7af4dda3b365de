//! `exp` over a slice, written so that the compiler vectorises it: training evaluates tens of
//! thousands of kernel activations per fit, and the scalar library `exp` was a quarter of the
//! fit's instructions. On x86-64 processors with AVX2 and FMA the loop is compiled a second time
//! for them and chosen at run time; elsewhere it runs at the baseline instruction set.
//!
//! The usual reduction `x = n ln 2 + r`, `|r| ≤ ln 2 / 2` (Cody–Waite, `ln 2` split in two parts
//! so that `r` is exact to a few ulp), the Taylor series of `e^r` to degree 13 (truncation
//! below `2e-18` relative), and `2^n` assembled from its exponent bits. Results are within two
//! ulp of the library `exp` (tested on both paths); arguments below −700, where `2^n` would
//! leave the normal range, take the library `exp`.

/// `1/ln 2`.
const LOG2E: f64 = std::f64::consts::LOG2_E;
/// `ln 2` in two parts: the high part has trailing zeros, so `n·LN2_HI` is exact for `|n| < 2^11`.
const LN2_HI: f64 = 6.931_471_803_691_238e-1;
const LN2_LO: f64 = 1.908_214_929_270_587_7e-10;
/// `1.5·2^52`: adding it rounds to an integer kept in the low mantissa bits.
const SHIFTER: f64 = 6_755_399_441_055_744.0;
/// Below this the result would need a subnormal `2^n`: the library `exp` handles it.
const SMALLEST_FAST: f64 = -700.0;

/// `1/k!` for `k = 2..=13` (the series' coefficients after `1 + r`).
const C: [f64; 12] = [
    1.0 / 2.0,
    1.0 / 6.0,
    1.0 / 24.0,
    1.0 / 120.0,
    1.0 / 720.0,
    1.0 / 5_040.0,
    1.0 / 40_320.0,
    1.0 / 362_880.0,
    1.0 / 3_628_800.0,
    1.0 / 39_916_800.0,
    1.0 / 479_001_600.0,
    1.0 / 6_227_020_800.0,
];

/// `e^x` for `x ≤ 0` without branches (the caller guarantees `SMALLEST_FAST ≤ x ≤ 0`). With
/// `FMA`, the series is evaluated with fused multiply-adds (only where the processor has them:
/// elsewhere `mul_add` would be a slow library call).
#[inline(always)]
fn exp_reduced<const FMA: bool>(x: f64) -> f64 {
    let madd = |a: f64, b: f64, c: f64| if FMA { a.mul_add(b, c) } else { a * b + c };
    let t = madd(x, LOG2E, SHIFTER);
    let n = t - SHIFTER;
    let r = madd(-n, LN2_LO, madd(-n, LN2_HI, x));
    let mut p = C[11];
    for &c in C[..11].iter().rev() {
        p = madd(p, r, c);
    }
    let er = madd(r * r, p, 1.0 + r);
    // 2^n from the integer n in t's low bits: ((n + 1023) << 52)
    let bits = t
        .to_bits()
        .wrapping_sub(SHIFTER.to_bits())
        .wrapping_add(1023)
        << 52;
    er * f64::from_bits(bits)
}

/// The loop of [`exp_into`], compiled once per instruction set.
#[inline(always)]
fn exp_loop<const FMA: bool>(args: &[f64], out: &mut [f64]) {
    let mut slow = false;
    for (o, &a) in out.iter_mut().zip(args) {
        slow |= a < SMALLEST_FAST || a.is_nan() || a > 0.0;
        *o = exp_reduced::<FMA>(a.clamp(SMALLEST_FAST, 0.0));
    }
    if slow {
        for (o, &a) in out.iter_mut().zip(args) {
            if a < SMALLEST_FAST || a.is_nan() || a > 0.0 {
                *o = a.exp();
            }
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn exp_loop_avx2(args: &[f64], out: &mut [f64]) {
    exp_loop::<true>(args, out)
}

/// `out[i] = e^{args[i]}`, within two ulp of the library `exp`: the vectorised path for
/// `−700 ≤ args[i] ≤ 0`, the library for anything else (rare: kernels far too narrow for the
/// samples). On x86-64 processors with AVX2 and FMA (detected once, at run time) the loop runs
/// four values wide with fused multiply-adds; the portable build stays at the x86-64 baseline.
pub fn exp_into(args: &[f64], out: &mut [f64]) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
        // SAFETY: the processor has the features `exp_loop_avx2` is compiled for (checked above).
        unsafe { exp_loop_avx2(args, out) };
        return;
    }
    exp_loop::<false>(args, out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two ulp of the result.
    const EXP_ULPS: f64 = 2.0;

    #[test]
    fn agrees_with_the_library_exp_to_two_ulp() {
        let args: Vec<f64> = (0..200_001)
            .map(|k| -745.0 * (k as f64 / 200_000.0).powf(3.0))
            .chain([
                0.0,
                -0.0,
                -1e-300,
                -5e-324,
                -0.34657359,
                -0.34657360,
                -700.0,
                -700.1,
            ])
            .chain([-745.2, -800.0, f64::NEG_INFINITY])
            .collect();
        let mut out = vec![0.0; args.len()];
        exp_into(&args, &mut out);
        // the portable loop too, where `exp_into` took the AVX2 one
        let mut portable = vec![0.0; args.len()];
        exp_loop::<false>(&args, &mut portable);
        for (&a, &e) in args.iter().zip(&out).chain(args.iter().zip(&portable)) {
            let want = a.exp();
            let ulp = f64::EPSILON * want.abs().max(f64::MIN_POSITIVE);
            assert!(
                (e - want).abs() <= EXP_ULPS * ulp,
                "exp({a:e}) = {e:e}, library {want:e}"
            );
        }
    }
}
