//! The scaling rotation `R_g` of the `global` formulation (SPEC 5, paper section IV-A).

use nalgebra::{Matrix3, Vector3};

use crate::constants::{
    CUSTOM_DIRECTION_TOL, CUSTOM_ORTHONORMAL_TOL, FREE_PARALLEL_TOL, PLANAR_PROJECTION_TOL,
    PLANAR_TURN_TOL, WORKBENCH_FALLBACK_TOL, WORKBENCH_IDENTITY_TOL,
};
use crate::error::{show, DmpError, Result};
use crate::so3::rodrigues;

/// How `R_g` is chosen among the rotations with `R_g n_d = n`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RotationSpec {
    /// The minimal rotation about `n_d × n` (eq. 20): free-space tasks.
    Free,
    /// Keep the demonstration's plane: map the demo plane normal to the execution plane normal
    /// (eq. 21). `demo_normal = None` uses the normal estimated from the demonstration.
    Planar {
        exec_normal: Vector3<f64>,
        demo_normal: Option<Vector3<f64>>,
    },
    /// Rotate about the axis of the bisecting plane closest to the workbench normal
    /// (eqs. 22–23), so the motion stays above the workbench.
    Workbench { normal: Vector3<f64> },
    /// A caller-given rotation, checked.
    Custom(Matrix3<f64>),
}

/// `‖v‖` without overflow or underflow for finite `v`: scaled by the largest component first,
/// so directions and normals of any length (1e-300 or 1e300) are usable.
pub fn scaled_norm(v: &Vector3<f64>) -> f64 {
    let m = v.amax();
    if m > 0.0 && m.is_finite() {
        m * (v / m).norm()
    } else {
        v.norm()
    }
}

/// `v/‖v‖` computed scale-free (see [`scaled_norm`]); `None` for zero or non-finite `v`.
pub fn unit(v: &Vector3<f64>) -> Option<Vector3<f64>> {
    let m = v.amax();
    if !(m > 0.0 && v.iter().all(|c| c.is_finite())) {
        return None;
    }
    let w = v / m;
    Some(w / w.norm())
}

fn check_vector(v: &Vector3<f64>, name: &'static str) -> Result<()> {
    if unit(v).is_some() {
        Ok(())
    } else {
        Err(DmpError::InvalidRotation(format!(
            "{name} must be a finite, non-zero 3-vector, got [{}, {}, {}]",
            show(v.x),
            show(v.y),
            show(v.z)
        )))
    }
}

/// `v/‖v‖` for a finite, non-zero direction (callers inside the crate pass unit vectors already;
/// this guards direct callers, whose arguments are the start-to-goal directions).
fn unit_direction(v: &Vector3<f64>, name: &'static str) -> Result<Vector3<f64>> {
    if let Some(u) = unit(v) {
        Ok(u)
    } else {
        Err(DmpError::InvalidInput {
            name,
            reason: format!(
                "a direction must be finite and non-zero, got [{}, {}, {}]",
                show(v.x),
                show(v.y),
                show(v.z)
            ),
        })
    }
}

impl RotationSpec {
    /// Checks the spec's own vectors and matrix (finite, non-zero normals).
    pub fn validate(&self) -> Result<()> {
        match self {
            RotationSpec::Free => Ok(()),
            RotationSpec::Planar {
                exec_normal,
                demo_normal,
            } => {
                check_vector(exec_normal, "Planar exec_normal")?;
                if let Some(d) = demo_normal {
                    check_vector(d, "Planar demo_normal")?;
                }
                Ok(())
            }
            RotationSpec::Workbench { normal } => check_vector(normal, "Workbench normal"),
            RotationSpec::Custom(r) => {
                if r.iter().all(|c| c.is_finite()) {
                    Ok(())
                } else {
                    Err(DmpError::InvalidRotation(
                        "a custom R_g must be a finite (3, 3) rotation matrix".into(),
                    ))
                }
            }
        }
    }
}

/// `R_g` for unit directions `n_d` (demonstration) and `n` (execution) (SPEC 5).
/// `demo_plane_normal` is the normal estimated from the demo, used by `Planar` without an
/// explicit `demo_normal`.
pub fn scaling_rotation(
    n_d: &Vector3<f64>,
    n: &Vector3<f64>,
    spec: &RotationSpec,
    demo_plane_normal: Option<&Vector3<f64>>,
) -> Result<Matrix3<f64>> {
    spec.validate()?;
    let n_d = &unit_direction(n_d, "n_d")?;
    let n = &unit_direction(n, "n")?;
    let demo_plane_normal = match demo_plane_normal {
        Some(p) => {
            check_vector(p, "demo_plane_normal")?;
            Some(p)
        }
        None => None,
    };
    match spec {
        RotationSpec::Free => Ok(free_rotation(n_d, n)),
        RotationSpec::Planar {
            exec_normal,
            demo_normal,
        } => {
            let pd =
                match (demo_normal.as_ref(), demo_plane_normal) {
                    (Some(d), _) => *d,
                    (None, Some(d)) => *d,
                    (None, None) => return Err(DmpError::InvalidRotation(
                        "the demonstration has no well-defined plane (it is a straight line or \
                         its turning sense is at round-off level); pass \
                         Planar(exec_normal, demo_normal=...) explicitly"
                            .into(),
                    )),
                };
            let pe = project_normal(exec_normal, n, "exec_normal", "execution")?;
            let pd = project_normal(&pd, n_d, "demo_normal", "demonstration")?;
            // eq. 21: R_g = [n, p̂_e, n × p̂_e][n_d, p̂_d, n_d × p̂_d]ᵀ
            let a = Matrix3::from_columns(&[*n, pe, n.cross(&pe)]);
            let b = Matrix3::from_columns(&[*n_d, pd, n_d.cross(&pd)]);
            Ok(a * b.transpose())
        }
        RotationSpec::Workbench { normal } => {
            // validated above: finite and non-zero
            let pw = unit(normal).unwrap_or_else(Vector3::z);
            Ok(workbench_rotation(n_d, n, &pw))
        }
        RotationSpec::Custom(r) => {
            let ortho = (r.transpose() * r - Matrix3::identity()).amax();
            let det = r.determinant();
            let miss = (r * n_d - n).norm();
            if ortho > CUSTOM_ORTHONORMAL_TOL || (det - 1.0).abs() > CUSTOM_ORTHONORMAL_TOL {
                return Err(DmpError::InvalidRotation(format!(
                    "a custom R_g must be a proper rotation: max|RᵀR − I| = {ortho:.2e}, det R = \
                     {det:.12} (tolerance {CUSTOM_ORTHONORMAL_TOL:e})"
                )));
            }
            if miss > CUSTOM_DIRECTION_TOL {
                return Err(DmpError::InvalidRotation(format!(
                    "a custom R_g must map the demo direction n_d to the new direction n, but \
                     ‖R n_d − n‖ = {miss:.2e} > {CUSTOM_DIRECTION_TOL:e}; build it for these start \
                     and goal, or use 'free', Workbench or Planar"
                )));
            }
            Ok(*r)
        }
    }
}

/// `p̂ ← (I − nnᵀ)p̂/‖·‖`; an error when the normal is (nearly) parallel to the motion (SPEC 5).
fn project_normal(
    p: &Vector3<f64>,
    n: &Vector3<f64>,
    name: &str,
    which: &str,
) -> Result<Vector3<f64>> {
    // scale-free: the relative test below does not depend on the normal's length
    let u = unit(p).unwrap_or_else(Vector3::z);
    let proj = u - n * n.dot(&u);
    if proj.norm() <= PLANAR_PROJECTION_TOL {
        return Err(DmpError::InvalidRotation(format!(
            "the {which} plane normal {name} = [{}, {}, {}] is parallel to the {which}'s \
             start-goal direction, so the plane through that direction is undefined; give a \
             normal perpendicular to the line from start to goal",
            show(p.x),
            show(p.y),
            show(p.z)
        )));
    }
    Ok(proj / proj.norm())
}

/// eq. 20 with SPEC 5's degenerate cases.
fn free_rotation(n_d: &Vector3<f64>, n: &Vector3<f64>) -> Matrix3<f64> {
    let c = n_d.cross(n);
    let s = c.norm();
    if s <= FREE_PARALLEL_TOL {
        if n_d.dot(n) > 0.0 {
            return Matrix3::identity();
        }
        // Half turn about an axis perpendicular to n_d: n_d × e_j, j = argmin |n_d,j|.
        let mut j = 0;
        for i in 1..3 {
            if n_d[i].abs() < n_d[j].abs() {
                j = i;
            }
        }
        let k = n_d.cross(&Vector3::ith(j, 1.0));
        return rodrigues(k / k.norm(), std::f64::consts::PI);
    }
    // k ⊥ n_d in exact arithmetic; re-impose it, because near n = −n_d the cross product's
    // round-off (relative eps/s) would otherwise leave R n_d − n ~ eps/s (1e-5 at s = 1e-11).
    let k = c / s;
    let k = k - n_d * n_d.dot(&k);
    let theta = s.atan2(n_d.dot(n));
    rodrigues(k / k.norm(), theta)
}

/// eqs. 22–23 with SPEC 5's identity case and fallback; `pw` is a unit workbench normal.
fn workbench_rotation(n_d: &Vector3<f64>, n: &Vector3<f64>, pw: &Vector3<f64>) -> Matrix3<f64> {
    let diff = n - n_d;
    let dn = diff.norm();
    if dn <= WORKBENCH_IDENTITY_TOL {
        return Matrix3::identity();
    }
    let p = diff / dn;
    let kp = pw - p * p.dot(pw);
    let kn = kp.norm();
    if kn <= WORKBENCH_FALLBACK_TOL {
        return free_rotation(n_d, n);
    }
    let k = kp / kn;
    let theta = k
        .dot(&n_d.cross(n))
        .atan2(n_d.dot(n) - k.dot(n_d) * k.dot(n));
    rodrigues(k, theta)
}

/// The demonstration's plane normal (SPEC 5): the right singular vector of the smallest singular
/// value of the centred curve, signed so the demo turns counter-clockwise seen from it. `None`
/// when the turning sense is at round-off level (e.g. a straight line).
pub fn demo_plane_normal(points: &[Vector3<f64>]) -> Option<Vector3<f64>> {
    let t = points.len();
    if t < 3 {
        return None;
    }
    // The right singular vectors of the centred curve C are the eigenvectors of the 3×3
    // scatter matrix CᵀC: O(T) work instead of an SVD of a (T, 3) matrix.
    let mean = points.iter().sum::<Vector3<f64>>() / t as f64;
    let scatter = points
        .iter()
        .map(|p| (p - mean) * (p - mean).transpose())
        .sum::<Matrix3<f64>>();
    if !scatter.iter().all(|v| v.is_finite()) {
        return None;
    }
    let eig = scatter.try_symmetric_eigen(f64::EPSILON, 10_000)?;
    let imin = eig.eigenvalues.imin();
    let p: Vector3<f64> = eig.eigenvectors.column(imin).into_owned();
    let y0 = points[0];
    let mut area = Vector3::zeros();
    let mut scale = 0.0;
    for w in points.windows(2) {
        let a = w[0] - y0;
        let d = w[1] - w[0];
        area += a.cross(&d);
        scale += a.norm() * d.norm();
    }
    let turn = p.dot(&area);
    if scale <= 0.0 || !turn.is_finite() || turn.abs() <= PLANAR_TURN_TOL * scale {
        return None;
    }
    Some(p * turn.signum())
}

#[cfg(test)]
mod tests {
    use super::*;

    const ROT_TOL: f64 = 1e-12; // round-off of building a rotation from O(1) unit vectors

    fn is_rotation_mapping(r: &Matrix3<f64>, a: &Vector3<f64>, b: &Vector3<f64>) -> bool {
        (r.transpose() * r - Matrix3::identity()).amax() < ROT_TOL
            && (r.determinant() - 1.0).abs() < ROT_TOL
            && (r * a - b).norm() < ROT_TOL
    }

    #[test]
    fn every_mode_maps_n_d_to_n() {
        let n_d = Vector3::new(0.6, 0.3, 0.2).normalize();
        let n = Vector3::new(-0.1, 0.9, 0.4).normalize();
        let specs = [
            RotationSpec::Free,
            RotationSpec::Workbench {
                normal: Vector3::z(),
            },
            RotationSpec::Planar {
                exec_normal: Vector3::new(0.0, 1.0, 1.0),
                demo_normal: Some(Vector3::z()),
            },
        ];
        for s in specs {
            let r = scaling_rotation(&n_d, &n, &s, None).unwrap();
            assert!(is_rotation_mapping(&r, &n_d, &n), "{s:?}");
        }
    }

    #[test]
    fn free_is_accurate_just_off_the_half_turn() {
        let n_d = Vector3::new(0.6, 0.3, 0.2).normalize();
        let p = n_d.cross(&Vector3::z()).normalize();
        for eps in [3e-12, 1e-9, 1e-6] {
            let n = (-n_d + p * eps).normalize();
            let r = scaling_rotation(&n_d, &n, &RotationSpec::Free, None).unwrap();
            assert!(is_rotation_mapping(&r, &n_d, &n), "eps = {eps}");
        }
    }

    #[test]
    fn degenerate_free_cases() {
        let n_d = Vector3::new(0.0, 0.6, 0.8);
        let r = scaling_rotation(&n_d, &n_d, &RotationSpec::Free, None).unwrap();
        assert_eq!(r, Matrix3::identity());
        let r = scaling_rotation(&n_d, &-n_d, &RotationSpec::Free, None).unwrap();
        assert!(is_rotation_mapping(&r, &n_d, &-n_d));
        let w = scaling_rotation(
            &n_d,
            &-n_d,
            &RotationSpec::Workbench {
                normal: Vector3::z(),
            },
            None,
        )
        .unwrap();
        assert!(is_rotation_mapping(&w, &n_d, &-n_d));
    }

    #[test]
    fn planar_without_any_normal_is_an_error() {
        let spec = RotationSpec::Planar {
            exec_normal: Vector3::z(),
            demo_normal: None,
        };
        assert!(scaling_rotation(&Vector3::x(), &Vector3::y(), &spec, None).is_err());
    }

    #[test]
    fn custom_must_be_a_rotation() {
        let bad = Matrix3::identity() * 1.1;
        let e = scaling_rotation(
            &Vector3::x(),
            &Vector3::x(),
            &RotationSpec::Custom(bad),
            None,
        );
        assert!(matches!(e, Err(DmpError::InvalidRotation(_))));
    }
}
