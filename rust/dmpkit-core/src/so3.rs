//! Unit quaternions (scalar first, Hamilton product), their log/exp, the left Jacobian of SO(3)
//! and Rodrigues' formula (math.md §1).

use nalgebra::{Matrix3, Vector3};

use crate::constants::{QUAT_MIN_NORM, SERIES_ANGLE};
use crate::error::{DmpError, Result};

/// A quaternion `[η, ε] = [w, x, y, z]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Quat {
    /// Scalar part η.
    pub w: f64,
    /// Vector part ε.
    pub v: Vector3<f64>,
}

impl Quat {
    /// The identity rotation `[1, 0, 0, 0]`.
    pub const IDENTITY: Quat = Quat {
        w: 1.0,
        v: Vector3::new(0.0, 0.0, 0.0),
    };

    /// From components in `w, x, y, z` order.
    pub fn new(w: f64, x: f64, y: f64, z: f64) -> Self {
        Quat {
            w,
            v: Vector3::new(x, y, z),
        }
    }

    /// From a `[w, x, y, z]` array.
    pub fn from_array(a: [f64; 4]) -> Self {
        Quat::new(a[0], a[1], a[2], a[3])
    }

    /// As a `[w, x, y, z]` array.
    pub fn to_array(self) -> [f64; 4] {
        [self.w, self.v.x, self.v.y, self.v.z]
    }

    /// Conjugate `Q̄ = [η, −ε]`.
    #[inline]
    pub fn conj(self) -> Quat {
        Quat {
            w: self.w,
            v: -self.v,
        }
    }

    /// Euclidean norm.
    pub fn norm(self) -> f64 {
        (self.w * self.w + self.v.norm_squared()).sqrt()
    }

    /// Four-dimensional dot product.
    pub fn dot(self, o: Quat) -> f64 {
        self.w * o.w + self.v.dot(&o.v)
    }

    /// Scaled by a real number.
    pub fn scale(self, s: f64) -> Quat {
        Quat {
            w: self.w * s,
            v: self.v * s,
        }
    }

    /// Checks a user quaternion (finite, norm ≥ [`QUAT_MIN_NORM`]) and normalises it (math.md §1).
    ///
    /// # Examples
    ///
    /// ```
    /// use dmpkit_core::{DmpError, Quat};
    ///
    /// let q = Quat::checked_unit([2.0, 0.0, 0.0, 2.0], "q")?;
    /// let h = std::f64::consts::FRAC_1_SQRT_2;
    /// assert!((q.w - h).abs() < 1e-15 && (q.v.z - h).abs() < 1e-15);
    /// assert!((q.norm() - 1.0).abs() < 1e-15);
    /// // scaled by its largest component first: a huge quaternion neither overflows nor vanishes
    /// let big = Quat::checked_unit([1e300, 0.0, 1e300, 0.0], "q")?;
    /// assert!((big.w - h).abs() < 1e-15 && (big.v.y - h).abs() < 1e-15);
    /// // a zero (or too short) quaternion has no direction, a non-finite one no value
    /// for bad in [[0.0; 4], [1e-9, 0.0, 0.0, 0.0], [f64::NAN, 0.0, 0.0, 1.0]] {
    ///     let e = Quat::checked_unit(bad, "q_goal").unwrap_err();
    ///     assert!(matches!(e, DmpError::InvalidInput { name: "q_goal", .. }));
    /// }
    /// # Ok::<(), DmpError>(())
    /// ```
    pub fn checked_unit(a: [f64; 4], name: &'static str) -> Result<Quat> {
        if a.iter().any(|c| !c.is_finite()) {
            return Err(DmpError::InvalidInput {
                name,
                reason: format!(
                    "quaternion {} has a non-finite component",
                    crate::display::show_all(&a)
                ),
            });
        }
        // scaled by the largest component first, so huge inputs (1e200) neither overflow the
        // norm nor normalise to zero
        let s = a.iter().fold(0.0f64, |m, c| m.max(c.abs()));
        let q = if s > 0.0 && (1.0 / s).is_finite() {
            Quat::from_array(a).scale(1.0 / s)
        } else if s > 0.0 {
            // a subnormal largest component: 1/s overflows, dividing does not
            Quat::from_array(a.map(|c| c / s))
        } else {
            Quat::from_array(a)
        };
        let nq = q.norm();
        let n = s * nq;
        if n.is_nan() || n < QUAT_MIN_NORM {
            return Err(DmpError::InvalidInput {
                name,
                reason: format!(
                    "quaternion {} has norm {} < {QUAT_MIN_NORM:e}; give a unit quaternion in w, \
                     x, y, z order",
                    crate::display::show_all(&a),
                    crate::display::show(n)
                ),
            });
        }
        Ok(q.scale(1.0 / nq))
    }
}

impl std::ops::Mul for Quat {
    type Output = Quat;
    /// Hamilton product `self ⊗ o`.
    #[inline]
    fn mul(self, o: Quat) -> Quat {
        Quat {
            w: self.w * o.w - self.v.dot(&o.v),
            v: o.v * self.w + self.v * o.w + self.v.cross(&o.v),
        }
    }
}

impl std::ops::Neg for Quat {
    type Output = Quat;
    /// `−Q` (the same rotation).
    #[inline]
    fn neg(self) -> Quat {
        Quat {
            w: -self.w,
            v: -self.v,
        }
    }
}

/// `log(Q) = atan2(‖ε‖, η) ε/‖ε‖`, `0` at `ε = 0` (math.md §1). Accurate for any non-zero `ε`.
#[inline]
pub fn quat_log(q: Quat) -> Vector3<f64> {
    let n = q.v.norm();
    if n == 0.0 {
        Vector3::zeros()
    } else {
        q.v * (n.atan2(q.w) / n)
    }
}

/// `exp(r) = [cos‖r‖, sin‖r‖ r/‖r‖]`, the identity at `r = 0` (math.md §1).
#[inline]
pub fn quat_exp(r: Vector3<f64>) -> Quat {
    let t = r.norm();
    if t == 0.0 {
        Quat::IDENTITY
    } else {
        Quat {
            w: t.cos(),
            v: r * (t.sin() / t),
        }
    }
}

/// Skew-symmetric matrix `[v]×` with `[v]× u = v × u`.
#[inline]
pub fn skew(v: Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// Rodrigues' formula `R = I + S(k) sin θ + S(k)² (1 − cos θ)` for a unit axis `k` (math.md §5).
pub fn rodrigues(k: Vector3<f64>, theta: f64) -> Matrix3<f64> {
    let s = skew(k);
    Matrix3::identity() + s * theta.sin() + s * s * (1.0 - theta.cos())
}

/// The coefficients of math.md §1 for one angle θ = ‖φ‖.
#[derive(Clone, Copy, Debug)]
struct JlCoefficients {
    a: f64,
    b: f64,
    c1: f64,
    c2: f64,
}

fn jl_coefficients(theta: f64) -> JlCoefficients {
    let (sh, ch) = (0.5 * theta).sin_cos();
    jl_coefficients_from(theta, sh, ch)
}

/// The coefficients from `sin(θ/2)`, `cos(θ/2)` (one `sin_cos` serves the quaternion too):
/// `sin θ = 2 sh ch`, `1 − cos θ = 2 sh²`.
#[inline]
fn jl_coefficients_from(theta: f64, sh: f64, ch: f64) -> JlCoefficients {
    // a = ½ (sin(θ/2)/(θ/2))² has no cancellation; only θ = 0 needs its limit.
    let half = 0.5 * theta;
    let sinc = if half == 0.0 { 1.0 } else { sh / half };
    let a = 0.5 * sinc * sinc;
    if theta < SERIES_ANGLE {
        let t2 = theta * theta;
        let t4 = t2 * t2;
        JlCoefficients {
            a,
            b: 1.0 / 6.0 - t2 / 120.0 + t4 / 5040.0,
            c1: -1.0 / 12.0 + t2 / 180.0 - t4 / 6720.0,
            c2: -1.0 / 60.0 + t2 / 1260.0 - t4 / 60480.0,
        }
    } else {
        let s = 2.0 * sh * ch;
        let one_minus_c = 2.0 * sh * sh;
        let c = 1.0 - one_minus_c;
        let t3 = theta * theta * theta;
        let t4 = t3 * theta;
        JlCoefficients {
            a,
            b: (theta - s) / t3,
            c1: (theta * s - 2.0 * one_minus_c) / t4,
            c2: (3.0 * s - 2.0 * theta - theta * c) / (t4 * theta),
        }
    }
}

/// The orientation outputs of math.md §7 for the error state `e`, `ė`, `ë`: the quaternion
/// `exp(−e/2)` (to be multiplied by the goal) and, with `φ = −e`, `ω = J_l(φ)φ̇` and `ω̇` of
/// math.md §1. One `sin_cos` serves all three.
#[inline]
pub fn error_outputs(
    e: Vector3<f64>,
    e_dot: Vector3<f64>,
    e_ddot: Vector3<f64>,
) -> (Quat, Vector3<f64>, Vector3<f64>) {
    let theta = e.norm();
    let (sh, ch) = (0.5 * theta).sin_cos();
    let q = if theta == 0.0 {
        Quat::IDENTITY
    } else {
        Quat {
            w: ch,
            v: e * (-sh / theta),
        }
    };
    let k = jl_coefficients_from(theta, sh, ch);
    let (phi, phi_dot, phi_ddot) = (-e, -e_dot, -e_ddot);
    let pxd = phi.cross(&phi_dot);
    let omega = apply_jl(&k, &phi, &phi_dot);
    let jl_phi_ddot = apply_jl(&k, &phi, &phi_ddot);
    let c = phi.dot(&phi_dot);
    let omega_dot =
        jl_phi_ddot + pxd * (k.c1 * c) + phi.cross(&pxd) * (k.c2 * c) + phi_dot.cross(&pxd) * k.b;
    (q, omega, omega_dot)
}

/// Left Jacobian `J_l(φ) = I + a S + b S²` of SO(3) (math.md §1).
pub fn jl(phi: Vector3<f64>) -> Matrix3<f64> {
    let k = jl_coefficients(phi.norm());
    let s = skew(phi);
    Matrix3::identity() + s * k.a + s * s * k.b
}

/// Inverse left Jacobian `J_l⁻¹(φ) = I − ½ S + γ S²` (math.md §1); singular at θ = 2π, where the
/// closed form returns non-finite values (callers check).
pub fn jl_inv(phi: Vector3<f64>) -> Matrix3<f64> {
    let theta = phi.norm();
    let gamma = if theta < SERIES_ANGLE {
        let t2 = theta * theta;
        1.0 / 12.0 + t2 / 720.0 + t2 * t2 / 30240.0
    } else {
        1.0 / (theta * theta) - (1.0 + theta.cos()) / (2.0 * theta * theta.sin())
    };
    let s = skew(phi);
    Matrix3::identity() - s * 0.5 + s * s * gamma
}

/// World-frame angular velocity `ω = J_l(φ) φ̇` (math.md §1).
#[inline]
pub fn angular_velocity(phi: Vector3<f64>, phi_dot: Vector3<f64>) -> Vector3<f64> {
    apply_jl(&jl_coefficients(phi.norm()), &phi, &phi_dot)
}

/// `J_l(φ) v = v + a φ × v + b φ × (φ × v)` without forming the matrix.
#[inline]
fn apply_jl(k: &JlCoefficients, phi: &Vector3<f64>, v: &Vector3<f64>) -> Vector3<f64> {
    let pxv = phi.cross(v);
    v + pxv * k.a + phi.cross(&pxv) * k.b
}

/// Makes a quaternion sequence sign-continuous in place: `Q_k ← −Q_k` when `Q_kᵀQ_{k−1} < 0`
/// (math.md §6).
pub fn make_sign_continuous(q: &mut [Quat]) {
    for k in 1..q.len() {
        if q[k].dot(q[k - 1]) < 0.0 {
            q[k] = -q[k];
        }
    }
}

/// The demonstration's error curve `e_k = 2 log(Q_g,d ⊗ Q̄_k)` on the continuous branch that is
/// zero at the end (math.md §6). Built backwards: with the principal `r = θu`, `e_k = (θ + 2πm)u`,
/// the lift nearest `e_{k+1}` (ARCHITECTURE.md). Expects sign-continuous unit quaternions.
/// `tick(k)` is called at every sample (an interruption check: its error ends the walk).
pub fn demo_error_branch(
    q: &[Quat],
    mut tick: impl FnMut(usize) -> Result<()>,
) -> Result<Vec<Vector3<f64>>> {
    let n = q.len();
    let mut e = vec![Vector3::zeros(); n];
    if n == 0 {
        return Ok(e);
    }
    let qg = q[n - 1];
    e[n - 1] = quat_log(qg * q[n - 1].conj()) * 2.0;
    let two_pi = 2.0 * std::f64::consts::PI;
    for k in (0..n - 1).rev() {
        tick(k)?;
        let r = quat_log(qg * q[k].conj()) * 2.0;
        let theta = r.norm();
        e[k] = if theta > 0.0 {
            let u = r / theta;
            let m = ((u.dot(&e[k + 1]) - theta) / two_pi + 0.5).floor();
            u * (theta + two_pi * m)
        } else {
            r
        };
    }
    Ok(e)
}

#[cfg(test)]
mod tests {
    use super::*;

    const TIGHT: f64 = 1e-13; // round-off of a handful of flops on O(1) values

    #[test]
    fn log_exp_round_trip_small_and_large() {
        for &t in &[1e-12, 1e-6, 0.05, 1.0, 3.0, std::f64::consts::PI - 1e-4] {
            let r = Vector3::new(0.3, -0.5, 0.8).normalize() * t;
            let back = quat_log(quat_exp(r));
            assert!((back - r).norm() <= TIGHT * t.max(1.0), "θ={t}");
        }
        assert_eq!(quat_log(Quat::IDENTITY), Vector3::zeros());
        assert_eq!(quat_exp(Vector3::zeros()), Quat::IDENTITY);
    }

    #[test]
    fn product_with_conjugate_is_identity() {
        let q = Quat::new(0.37, 0.6263, -0.67, -0.14);
        let q = q.scale(1.0 / q.norm());
        let p = q * q.conj();
        assert!((p.w - 1.0).abs() < TIGHT && p.v.norm() < TIGHT);
    }

    #[test]
    fn jl_times_inverse_is_identity() {
        for &t in &[0.0, 1e-8, 0.05, 0.0999, 0.1, 1.0, 3.0, 5.0] {
            let phi = Vector3::new(0.2, 0.9, -0.4).normalize() * t;
            let p = jl(phi) * jl_inv(phi);
            assert!((p - Matrix3::identity()).amax() < 1e-12, "θ={t}");
        }
    }

    #[test]
    fn omega_matches_quaternion_derivative() {
        // ω = 2 vec(Q̇ ⊗ Q̄) with Q = exp(φ/2), checked by central differences.
        let phi = |t: f64| Vector3::new(0.3 + t, -0.2 * t * t, 1.1 - 0.5 * t);
        let t0 = 0.4;
        let h = 1e-6;
        let q = quat_exp(phi(t0) * 0.5);
        let qd = quat_exp(phi(t0 + h) * 0.5);
        let qm = quat_exp(phi(t0 - h) * 0.5);
        let qdot = Quat {
            w: (qd.w - qm.w) / (2.0 * h),
            v: (qd.v - qm.v) / (2.0 * h),
        };
        let omega_fd = (qdot * q.conj()).v * 2.0;
        let phi_dot = (phi(t0 + h) - phi(t0 - h)) / (2.0 * h);
        let omega = angular_velocity(phi(t0), phi_dot);
        assert!((omega - omega_fd).norm() < 1e-8);
    }

    #[test]
    fn demo_branch_unwraps_past_half_turn() {
        // A rotation of 1.5π about z, sampled finely: e_0 must have norm 1.5π.
        let n = 200;
        let mut q: Vec<Quat> = (0..n)
            .map(|k| {
                let a = 1.5 * std::f64::consts::PI * k as f64 / (n - 1) as f64;
                quat_exp(Vector3::new(0.0, 0.0, a * 0.5))
            })
            .collect();
        make_sign_continuous(&mut q);
        let e = demo_error_branch(&q, |_| Ok(())).unwrap();
        assert!((e[0].norm() - 1.5 * std::f64::consts::PI).abs() < 1e-12);
        assert_eq!(e[n - 1], Vector3::zeros());
    }
}
