//! Closed-loop inverse kinematics of a serial arm given by a standard Denavit-Hartenberg table
//! tracking a sampled pose trajectory (math.md §9; the paper's section VI runs the KUKA LWR 4+
//! this way): at every control step `k`
//!
//! `q̇_k = J⁺ [ṗ_d + K_p (p_d − p); ω_d + K_o e_o]`, `e_o = 2 log(σ Q_d ⊗ Q̄)`,
//! `J⁺ = Jᵀ (J Jᵀ + λ² I₆)⁻¹`, `q_{k+1} = q_k + q̇_k dt`,
//!
//! optionally with the command scaled down, all joints by one factor, to the speed limits. The
//! caller (the Python layer) checks the arguments and turns the joint trajectory into limit
//! violations; this loop is the part that has to be fast (the reproduction tracks thousands of
//! executions), and it allocates only its outputs.

use nalgebra::{Cholesky, Matrix3, Matrix4, Matrix6, Vector3, Vector6};

use crate::display::{show, show_all};
use crate::error::{DmpError, Result};
use crate::interrupt::Ticker;
use crate::memory;

/// A serial arm of revolute joints, standard DH convention: link `i` is
/// `Rot_z(q_i + offset_i) Trans_z(d_i) Trans_x(a_i) Rot_x(alpha_i)`.
#[derive(Clone, Debug)]
pub struct DhArm {
    d: Vec<f64>,
    a: Vec<f64>,
    cos_alpha: Vec<f64>,
    sin_alpha: Vec<f64>,
    offset: Vec<f64>,
    base: Matrix4<f64>,
    tool: Matrix4<f64>,
}

/// The arm's pose and Jacobian at one configuration.
struct Kinematics {
    p: Vector3<f64>,
    r: Matrix3<f64>,
}

fn finite(v: &[f64], name: &'static str) -> Result<()> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(DmpError::InvalidInput {
            name,
            reason: "values must be finite".into(),
        })
    }
}

fn matrix4(m: &[f64], name: &'static str) -> Result<Matrix4<f64>> {
    if m.len() != 16 {
        return Err(DmpError::InvalidInput {
            name,
            reason: format!("expected a (4, 4) transform, got {} values", m.len()),
        });
    }
    finite(m, name)?;
    Ok(Matrix4::from_row_slice(m))
}

impl DhArm {
    /// An arm from its DH table (one entry per joint; `alpha` in rad) and its base and tool
    /// transforms (row-major 4 x 4, the base in the world frame, the tool in the last link's).
    pub fn new(
        d: &[f64],
        a: &[f64],
        alpha: &[f64],
        offset: &[f64],
        base: &[f64],
        tool: &[f64],
    ) -> Result<Self> {
        let n = d.len();
        if n == 0 || a.len() != n || alpha.len() != n || offset.len() != n {
            return Err(DmpError::InvalidInput {
                name: "dh",
                reason: format!(
                    "d, a, alpha and offset need one value per joint (>= 1), got {}, {}, {}, {}",
                    n,
                    a.len(),
                    alpha.len(),
                    offset.len()
                ),
            });
        }
        for (v, name) in [(d, "d"), (a, "a"), (alpha, "alpha"), (offset, "offset")] {
            finite(v, name)?;
        }
        Ok(Self {
            d: d.to_vec(),
            a: a.to_vec(),
            cos_alpha: alpha.iter().map(|x| x.cos()).collect(),
            sin_alpha: alpha.iter().map(|x| x.sin()).collect(),
            offset: offset.to_vec(),
            base: matrix4(base, "base")?,
            tool: matrix4(tool, "tool")?,
        })
    }

    /// Number of joints.
    pub fn joints(&self) -> usize {
        self.d.len()
    }

    /// Pose of the tool and the geometric Jacobian (6 x n, linear rows first, world frame)
    /// written into `jac` column by column: `[z_{i-1} × (p − o_{i-1}); z_{i-1}]`.
    fn kinematics(
        &self,
        q: &[f64],
        axes: &mut [Vector3<f64>],
        origins: &mut [Vector3<f64>],
        jac: &mut [Vector6<f64>],
    ) -> Kinematics {
        let mut t = self.base;
        for i in 0..self.joints() {
            axes[i] = Vector3::new(t[(0, 2)], t[(1, 2)], t[(2, 2)]);
            origins[i] = Vector3::new(t[(0, 3)], t[(1, 3)], t[(2, 3)]);
            let (s, c) = (q[i] + self.offset[i]).sin_cos();
            let (ca, sa) = (self.cos_alpha[i], self.sin_alpha[i]);
            #[rustfmt::skip]
            let link = Matrix4::new(
                c, -s * ca, s * sa, self.a[i] * c,
                s, c * ca, -c * sa, self.a[i] * s,
                0.0, sa, ca, self.d[i],
                0.0, 0.0, 0.0, 1.0,
            );
            t *= link;
        }
        t *= self.tool;
        let p = Vector3::new(t[(0, 3)], t[(1, 3)], t[(2, 3)]);
        let r = t.fixed_view::<3, 3>(0, 0).into_owned();
        for i in 0..self.joints() {
            let lin = axes[i].cross(&(p - origins[i]));
            jac[i] = Vector6::new(lin.x, lin.y, lin.z, axes[i].x, axes[i].y, axes[i].z);
        }
        Kinematics { p, r }
    }

    /// Position (3) and orientation `w, x, y, z` (`w >= 0`) of the tool at `q`.
    pub fn pose(&self, q: &[f64]) -> Result<([f64; 3], [f64; 4])> {
        self.check_q(q, "q")?;
        let n = self.joints();
        let (mut ax, mut or, mut jac) = (
            vec![Vector3::zeros(); n],
            vec![Vector3::zeros(); n],
            vec![Vector6::zeros(); n],
        );
        let k = self.kinematics(q, &mut ax, &mut or, &mut jac);
        Ok(([k.p.x, k.p.y, k.p.z], rotation_to_quat(&k.r)))
    }

    fn check_q(&self, q: &[f64], name: &'static str) -> Result<()> {
        if q.len() != self.joints() {
            return Err(DmpError::InvalidInput {
                name,
                reason: format!("expected {} joint angles, got {}", self.joints(), q.len()),
            });
        }
        finite(q, name)
    }
}

/// Unit quaternion `w, x, y, z` with `w >= 0` of a rotation matrix (Shepperd's method: the
/// largest component from the trace-like sums, accurate for every rotation).
pub fn rotation_to_quat(m: &Matrix3<f64>) -> [f64; 4] {
    let (m00, m11, m22) = (m[(0, 0)], m[(1, 1)], m[(2, 2)]);
    let tr = m00 + m11 + m22;
    let (w, x, y, z);
    if tr >= m00.max(m11).max(m22) {
        let s = 2.0 * (1.0 + tr).max(0.0).sqrt();
        (w, x, y, z) = (
            0.25 * s,
            (m[(2, 1)] - m[(1, 2)]) / s,
            (m[(0, 2)] - m[(2, 0)]) / s,
            (m[(1, 0)] - m[(0, 1)]) / s,
        );
    } else if m00 >= m11 && m00 >= m22 {
        let s = 2.0 * (1.0 + m00 - m11 - m22).max(0.0).sqrt();
        (w, x, y, z) = (
            (m[(2, 1)] - m[(1, 2)]) / s,
            0.25 * s,
            (m[(0, 1)] + m[(1, 0)]) / s,
            (m[(0, 2)] + m[(2, 0)]) / s,
        );
    } else if m11 >= m22 {
        let s = 2.0 * (1.0 + m11 - m00 - m22).max(0.0).sqrt();
        (w, x, y, z) = (
            (m[(0, 2)] - m[(2, 0)]) / s,
            (m[(0, 1)] + m[(1, 0)]) / s,
            0.25 * s,
            (m[(1, 2)] + m[(2, 1)]) / s,
        );
    } else {
        let s = 2.0 * (1.0 + m22 - m00 - m11).max(0.0).sqrt();
        (w, x, y, z) = (
            (m[(1, 0)] - m[(0, 1)]) / s,
            (m[(0, 2)] + m[(2, 0)]) / s,
            (m[(1, 2)] + m[(2, 1)]) / s,
            0.25 * s,
        );
    }
    let mut n = (w * w + x * x + y * y + z * z).sqrt();
    if w < 0.0 {
        n = -n;
    }
    [w / n, x / n, y / n, z / n]
}

/// `2 log(σ Q_d ⊗ Q̄)` with `σ` making the scalar part non-negative (the short way).
fn orientation_error(d: &[f64], a: &[f64; 4]) -> Vector3<f64> {
    let (w1, x1, y1, z1) = (d[0], d[1], d[2], d[3]);
    let (w2, x2, y2, z2) = (a[0], a[1], a[2], a[3]);
    let mut pw = w1 * w2 + x1 * x2 + y1 * y2 + z1 * z2;
    let mut v = Vector3::new(
        -w1 * x2 + x1 * w2 - y1 * z2 + z1 * y2,
        -w1 * y2 + x1 * z2 + y1 * w2 - z1 * x2,
        -w1 * z2 - x1 * y2 + y1 * x2 + z1 * w2,
    );
    if pw < 0.0 {
        pw = -pw;
        v = -v;
    }
    let n = v.norm();
    if n == 0.0 {
        return Vector3::zeros();
    }
    v * (2.0 * n.atan2(pw) / n)
}

/// Gains of the tracking law.
#[derive(Clone, Copy, Debug)]
pub struct ClikGains {
    /// Position feedback `K_p` (1/s, >= 0).
    pub kp: f64,
    /// Orientation feedback `K_o` (1/s, >= 0).
    pub ko: f64,
    /// Damping `λ >= 0` of the inverse.
    pub damping: f64,
}

/// The tracked joint trajectory and the achieved poses, row-major, one row per sample.
#[derive(Clone, Debug, Default)]
pub struct ClikTrack {
    /// Joint angles, `(K+1) x n`.
    pub q: Vec<f64>,
    /// Commanded joint speeds, `(K+1) x n`.
    pub qdot: Vec<f64>,
    /// Tool positions, `(K+1) x 3`.
    pub pos: Vec<f64>,
    /// Tool orientations `w, x, y, z` (`w >= 0`), `(K+1) x 4`.
    pub quat: Vec<f64>,
    /// Orientation error angles `‖e_o‖` (rad), `K+1`.
    pub ori_error: Vec<f64>,
}

/// The desired samples: positions and velocities `(K+1) x 3`, unit quaternions `(K+1) x 4`,
/// angular velocities `(K+1) x 3`, row-major.
pub struct PoseReference<'a> {
    /// `p_d`.
    pub pos: &'a [f64],
    /// `ṗ_d`.
    pub vel: &'a [f64],
    /// `Q_d`, unit.
    pub quat: &'a [f64],
    /// `ω_d`.
    pub omega: &'a [f64],
}

/// Tracks `reference` from `q0` at step `dt` (math.md §9). `clip` gives the joint speed limits
/// when the command is to be scaled down to them (one factor for all joints; `margin` keeps
/// round-off from leaving a joint a hair above its limit).
pub fn track(
    arm: &DhArm,
    q0: &[f64],
    reference: &PoseReference<'_>,
    dt: f64,
    gains: ClikGains,
    clip: Option<(&[f64], f64)>,
) -> Result<ClikTrack> {
    let n = arm.joints();
    arm.check_q(q0, "q0")?;
    let k1 = reference.pos.len() / 3;
    if k1 == 0
        || reference.pos.len() != 3 * k1
        || reference.vel.len() != 3 * k1
        || reference.omega.len() != 3 * k1
        || reference.quat.len() != 4 * k1
    {
        return Err(DmpError::InvalidInput {
            name: "trajectory",
            reason: "pos, vel, omega need K+1 rows of 3 values and quat K+1 rows of 4".into(),
        });
    }
    for (v, name) in [
        (reference.pos, "trajectory.pos"),
        (reference.vel, "trajectory.vel"),
        (reference.quat, "trajectory.quat"),
        (reference.omega, "trajectory.omega"),
    ] {
        finite(v, name)?;
    }
    if !(dt > 0.0 && dt.is_finite()) {
        return Err(DmpError::InvalidParameter {
            name: "dt",
            requirement: "> 0 and finite",
            value: show(dt),
        });
    }
    for (v, name) in [
        (gains.kp, "kp"),
        (gains.ko, "ko"),
        (gains.damping, "damping"),
    ] {
        if !(v >= 0.0 && v.is_finite()) {
            return Err(DmpError::InvalidParameter {
                name,
                requirement: ">= 0 and finite",
                value: show(v),
            });
        }
    }
    if let Some((limits, _)) = clip {
        if limits.len() != n || !limits.iter().all(|v| *v > 0.0 && v.is_finite()) {
            return Err(DmpError::InvalidInput {
                name: "velocity_limits",
                reason: format!("expected {n} positive, finite joint speed limits"),
            });
        }
    }
    let rows = k1 as u128;
    memory::check(
        memory::f64_bytes(rows * (2 * n as u128 + 8)),
        || format!("tracking {k1} samples of {n} joints"),
        "track a shorter trajectory",
    )?;
    let mut out = ClikTrack {
        q: memory::zeros(k1 * n)?,
        qdot: memory::zeros(k1 * n)?,
        pos: memory::zeros(k1 * 3)?,
        quat: memory::zeros(k1 * 4)?,
        ori_error: memory::zeros(k1)?,
    };
    let mut q = q0.to_vec();
    let mut axes = vec![Vector3::zeros(); n];
    let mut origins = vec![Vector3::zeros(); n];
    let mut jac = vec![Vector6::zeros(); n];
    let lam2 = gains.damping * gains.damping;
    // a step costs a few microseconds: the ticker polls for Ctrl-C by elapsed time
    let mut ticker = Ticker::new();
    for k in 0..k1 {
        ticker.tick(k)?;
        let kin = arm.kinematics(&q, &mut axes, &mut origins, &mut jac);
        let qa = rotation_to_quat(&kin.r);
        out.q[k * n..(k + 1) * n].copy_from_slice(&q);
        out.pos[3 * k..3 * k + 3].copy_from_slice(kin.p.as_slice());
        out.quat[4 * k..4 * k + 4].copy_from_slice(&qa);
        let e = orientation_error(&reference.quat[4 * k..4 * k + 4], &qa);
        out.ori_error[k] = e.norm();
        let row3 = |v: &[f64]| Vector3::new(v[3 * k], v[3 * k + 1], v[3 * k + 2]);
        let ev = row3(reference.vel) + (row3(reference.pos) - kin.p) * gains.kp;
        let ew = row3(reference.omega) + e * gains.ko;
        let rhs = Vector6::new(ev.x, ev.y, ev.z, ew.x, ew.y, ew.z);
        // J Jᵀ + λ² I (6 x 6, symmetric positive definite for λ > 0)
        let mut a = Matrix6::from_diagonal_element(lam2);
        for col in &jac {
            a += col * col.transpose();
        }
        let y = match Cholesky::new(a) {
            Some(ch) => ch.solve(&rhs),
            None => return Err(singular(&a, &q, k as f64 * dt, gains.damping)),
        };
        let qdot = &mut out.qdot[k * n..(k + 1) * n];
        for (i, col) in jac.iter().enumerate() {
            qdot[i] = col.dot(&y);
        }
        if let Some((limits, margin)) = clip {
            let over = qdot
                .iter()
                .zip(limits)
                .map(|(v, l)| v.abs() / l)
                .fold(0.0_f64, f64::max);
            if over > 1.0 {
                let f = over * (1.0 + margin);
                qdot.iter_mut().for_each(|v| *v /= f);
            }
        }
        if !qdot.iter().all(|v| v.is_finite()) {
            return Err(diverged(k as f64 * dt, gains, dt));
        }
        if k + 1 < k1 {
            for (qi, vi) in q.iter_mut().zip(qdot.iter()) {
                *qi += vi * dt;
            }
            if !q.iter().all(|v| v.is_finite()) {
                return Err(diverged((k + 1) as f64 * dt, gains, dt));
            }
        }
    }
    Ok(out)
}

/// Why `J Jᵀ + λ² I` could not be factored at time `t`: values beyond the floating-point range
/// (the configuration or the arm's lengths, not the damping), no damping at a singular
/// configuration, or a damping too small for the size of `J Jᵀ`.
#[cold]
fn singular(a: &Matrix6<f64>, q: &[f64], t: f64, damping: f64) -> DmpError {
    if !a.iter().all(|v| v.is_finite()) {
        return DmpError::NotFinite(format!(
            "the arm's Jacobian overflows at t = {} s (joint angles {}): the configuration or \
             the arm's lengths are beyond the floating-point range; check their units",
            show(t),
            show_all(q)
        ));
    }
    let hint = if damping == 0.0 {
        "the configuration is singular and damping = 0: use damping > 0 (e.g. 0.01)".to_owned()
    } else {
        format!(
            "damping = {} is too small for J Jᵀ of size {}: use a larger damping",
            show(damping),
            show(a.amax())
        )
    };
    DmpError::InvalidInput {
        name: "damping",
        reason: format!(
            "J Jᵀ + λ² I cannot be factored at t = {} s: {hint}",
            show(t)
        ),
    }
}

/// A joint trajectory that left the floating-point range at time `t`.
#[cold]
fn diverged(t: f64, gains: ClikGains, dt: f64) -> DmpError {
    DmpError::NotFinite(format!(
        "the joint trajectory diverges at t = {} s (NaN or inf): with kp = {}, ko = {} and dt \
         = {} s the loop is unstable where kp·dt or ko·dt exceeds about 1; use smaller gains or \
         a smaller dt, and damping > 0 near singular configurations",
        show(t),
        show(gains.kp),
        show(gains.ko),
        show(dt)
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lwr() -> DhArm {
        let d = [0.3105, 0.0, 0.40, 0.0, 0.39, 0.0, 0.078];
        let h = std::f64::consts::FRAC_PI_2;
        let alpha = [h, -h, -h, h, h, -h, 0.0];
        let eye: Vec<f64> = Matrix4::<f64>::identity().transpose().as_slice().to_vec();
        DhArm::new(&d, &[0.0; 7], &alpha, &[0.0; 7], &eye, &eye).unwrap()
    }

    #[test]
    fn zero_configuration_points_straight_up() {
        let (p, q) = lwr().pose(&[0.0; 7]).unwrap();
        assert!((p[2] - 1.1785).abs() < 1e-12 && p[0].abs() < 1e-12 && p[1].abs() < 1e-12);
        assert!((q[0] - 1.0).abs() < 1e-12);
    }

    #[test]
    fn jacobian_matches_finite_differences() {
        let arm = lwr();
        let q = [0.3, -0.5, 0.2, 1.1, -0.4, 0.7, 0.1];
        let n = 7;
        let (mut ax, mut or, mut jac) = (
            vec![Vector3::zeros(); n],
            vec![Vector3::zeros(); n],
            vec![Vector6::zeros(); n],
        );
        let k = arm.kinematics(&q, &mut ax, &mut or, &mut jac);
        let h = 1e-6;
        for i in 0..n {
            let mut qp = q;
            qp[i] += h;
            let (mut a2, mut o2, mut j2) = (
                vec![Vector3::zeros(); n],
                vec![Vector3::zeros(); n],
                vec![Vector6::zeros(); n],
            );
            let kp = arm.kinematics(&qp, &mut a2, &mut o2, &mut j2);
            let dp = (kp.p - k.p) / h;
            for r in 0..3 {
                assert!((dp[r] - jac[i][r]).abs() < 1e-5, "joint {i} row {r}");
            }
        }
    }

    #[test]
    fn a_static_reference_at_the_start_pose_keeps_still() {
        let arm = lwr();
        let q0 = [0.1, 0.4, -0.2, -1.2, 0.3, 0.5, 0.0];
        let (p, qa) = arm.pose(&q0).unwrap();
        let k1 = 50;
        let pos: Vec<f64> = (0..k1).flat_map(|_| p).collect();
        let quat: Vec<f64> = (0..k1).flat_map(|_| qa).collect();
        let zeros = vec![0.0; 3 * k1];
        let r = PoseReference {
            pos: &pos,
            vel: &zeros,
            quat: &quat,
            omega: &zeros,
        };
        let g = ClikGains {
            kp: 10.0,
            ko: 10.0,
            damping: 0.01,
        };
        let out = track(&arm, &q0, &r, 0.002, g, None).unwrap();
        assert!(out.qdot.iter().all(|v| v.abs() < 1e-9));
        assert!(out.ori_error.iter().all(|v| *v < 1e-9));
    }

    #[test]
    fn bad_input_is_refused() {
        let arm = lwr();
        let g = ClikGains {
            kp: 10.0,
            ko: 10.0,
            damping: 0.01,
        };
        let z3 = [0.0; 3];
        let r = PoseReference {
            pos: &z3,
            vel: &z3,
            quat: &[1.0, 0.0, 0.0, 0.0],
            omega: &z3,
        };
        assert!(track(&arm, &[0.0; 6], &r, 0.002, g, None).is_err());
        assert!(track(&arm, &[0.0; 7], &r, 0.0, g, None).is_err());
        let bad = ClikGains { kp: -1.0, ..g };
        assert!(track(&arm, &[0.0; 7], &r, 0.002, bad, None).is_err());
        assert!(DhArm::new(&[], &[], &[], &[], &[0.0; 16], &[0.0; 16]).is_err());
    }
}
