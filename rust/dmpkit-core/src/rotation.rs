//! The scaling rotation `R_g` of the `global` formulation (math.md §5, paper section IV-A), and its
//! generalisation to any dimension (math.md §5): the rotation by the angle between `n_d` and `n` in
//! the plane they span, identity on its complement.

use nalgebra::{DMatrix, Dim, Matrix3, Vector3};

use crate::constants::{
    CUSTOM_DIRECTION_TOL, CUSTOM_ORTHONORMAL_TOL, FREE_PARALLEL_TOL, PLANAR_PROJECTION_TOL,
    PLANAR_TURN_TOL, WORKBENCH_FALLBACK_TOL, WORKBENCH_IDENTITY_TOL,
};
use crate::display::show;
use crate::error::{DmpError, Result};
use crate::linalg::{Alloc, DefaultAllocator, Matrix, Vector};
use crate::so3::rodrigues;

/// How `R_g` is chosen among the rotations with `R_g n_d = n`. `Planar` and `Workbench` are
/// 3-D modes; `Free` and `Custom` serve any dimension.
#[derive(Clone, Debug, PartialEq)]
pub enum RotationSpec {
    /// The minimal rotation about `n_d × n` (eq. 20): free-space tasks.
    Free,
    /// Keep the demonstration's plane: map the demo plane normal to the execution plane normal
    /// (eq. 21). `demo_normal = None` uses the normal estimated from the demonstration.
    Planar {
        /// Normal of the execution plane (oriented).
        exec_normal: Vector3<f64>,
        /// Normal of the demonstration plane; `None`: estimated from the demonstration.
        demo_normal: Option<Vector3<f64>>,
    },
    /// Rotate about the axis of the bisecting plane closest to the workbench normal
    /// (eqs. 22–23), so the motion stays above the workbench.
    Workbench {
        /// The workbench normal `p̂_W` (any length).
        normal: Vector3<f64>,
    },
    /// A caller-given `(D, D)` rotation, checked (orthogonal, det +1, maps `n_d` to `n`).
    Custom(DMatrix<f64>),
}

/// `v/‖v‖` computed scale-free (scaled by the largest component first, so directions and
/// normals of any length, 1e-300 or 1e300, are usable); `None` for zero or non-finite `v`.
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

/// `R_g` for unit directions `n_d` (demonstration) and `n` (execution) (math.md §5).
/// `demo_plane_normal` is the normal estimated from the demo, used by `Planar` without an
/// explicit `demo_normal`.
///
/// # Examples
///
/// Every mode gives a proper rotation taking `n_d` to `n`; `workbench` turns about an axis
/// of the bisecting plane as close as it can to the table's normal (eqs. 22–23).
///
/// ```
/// use dmpkit_core::{scaling_rotation, RotationSpec};
/// use nalgebra::{Matrix3, Vector3};
///
/// let n_d = Vector3::new(1.0, 0.0, 0.0);
/// let n = Vector3::new(0.0, 0.6, 0.8);
/// for spec in [
///     RotationSpec::Free,
///     RotationSpec::Workbench { normal: Vector3::z() },
///     RotationSpec::Planar { exec_normal: Vector3::x(), demo_normal: Some(Vector3::z()) },
/// ] {
///     let r = scaling_rotation(&n_d, &n, &spec, None)?;
///     assert!((r * n_d - n).norm() < 1e-12); // R_g n_d = n
///     assert!((r.transpose() * r - Matrix3::identity()).amax() < 1e-12); // RᵀR = I
///     assert!((r.determinant() - 1.0).abs() < 1e-12); // a rotation, not a reflection
/// }
/// // the minimal rotation turns about n_d × n and leaves that axis where it is
/// let free = scaling_rotation(&n_d, &n, &RotationSpec::Free, None)?;
/// let axis = n_d.cross(&n).normalize();
/// assert!((free * axis - axis).norm() < 1e-12);
/// // a planar mode needs the demonstration's plane: here none is known
/// let planar = RotationSpec::Planar { exec_normal: Vector3::x(), demo_normal: None };
/// assert!(scaling_rotation(&n_d, &n, &planar, None).is_err());
/// # Ok::<(), dmpkit_core::DmpError>(())
/// ```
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
            check_custom(r, n_d.as_slice(), n.as_slice(), false)?;
            Ok(Matrix3::from_fn(|i, j| r[(i, j)]))
        }
    }
}

/// The checks of a caller-given `R_g` (math.md §5): square of the dimension, finite, orthogonal,
/// determinant +1, and `R n_d = n`. `matrix_checked`: the matrix itself passed before (an
/// execution's goal change), so only `R n_d = n` is checked. Allocates nothing except for the
/// determinant of a matrix of more than 3 dimensions, so a goal filter's laws do not allocate.
fn check_custom(r: &DMatrix<f64>, n_d: &[f64], n: &[f64], matrix_checked: bool) -> Result<()> {
    let d = n_d.len();
    if r.shape() != (d, d) {
        return Err(DmpError::InvalidRotation(format!(
            "a custom R_g must have shape ({d}, {d}) (the model's dimension), got {:?}",
            r.shape()
        )));
    }
    if !matrix_checked {
        if !r.iter().all(|c| c.is_finite()) {
            return Err(DmpError::InvalidRotation(format!(
                "a custom R_g must be a finite ({d}, {d}) rotation matrix"
            )));
        }
        // max |RᵀR − I|, column by column
        let mut ortho = 0.0_f64;
        for i in 0..d {
            for j in 0..d {
                let dot = r.column(i).dot(&r.column(j));
                ortho = ortho.max((dot - if i == j { 1.0 } else { 0.0 }).abs());
            }
        }
        let det = match d {
            1 => r[(0, 0)],
            2 => r[(0, 0)] * r[(1, 1)] - r[(0, 1)] * r[(1, 0)],
            3 => Matrix3::from_fn(|i, j| r[(i, j)]).determinant(),
            _ => r.determinant(),
        };
        if ortho > CUSTOM_ORTHONORMAL_TOL || (det - 1.0).abs() > CUSTOM_ORTHONORMAL_TOL {
            return Err(DmpError::InvalidRotation(format!(
                "a custom R_g must be a proper rotation: max|RᵀR − I| = {ortho:.2e}, det R = \
                 {det:.12} (tolerance {CUSTOM_ORTHONORMAL_TOL:e})"
            )));
        }
    }
    // ‖R n_d − n‖, row by row
    let miss = (0..d)
        .map(|i| {
            let row: f64 = (0..d).map(|j| r[(i, j)] * n_d[j]).sum();
            (row - n[i]) * (row - n[i])
        })
        .sum::<f64>()
        .sqrt();
    if miss.is_nan() || miss > CUSTOM_DIRECTION_TOL {
        return Err(DmpError::InvalidRotation(format!(
            "a custom R_g must map the demonstration's start-to-goal direction to the new one, \
             but ‖R n_d − n‖ = {miss:.2e} > {CUSTOM_DIRECTION_TOL:e}; build it for these start \
             and goal, or use 'free' (or, in 3-D, Workbench or Planar)"
        )));
    }
    Ok(())
}

/// `R_g` in any dimension for unit directions `n_d → n` (math.md §5), written into `out`
/// (`D × D`, allocation-free for `free`). In 3-D every mode of [`scaling_rotation`] applies (and
/// gives its exact numbers); elsewhere `Planar` and `Workbench` are refused as 3-D modes.
/// `custom_checked`: a custom matrix passed its checks before (in this execution), so only
/// `R n_d = n` is checked.
pub(crate) fn scaling_rotation_into<D: Dim>(
    n_d: &Vector<D>,
    n: &Vector<D>,
    spec: &RotationSpec,
    demo_plane_normal: Option<&Vector3<f64>>,
    out: &mut Matrix<D>,
    plane: &mut Vector<D>,
    custom_checked: bool,
) -> Result<()>
where
    DefaultAllocator: Alloc<D>,
{
    let d = n_d.len();
    if let (3, RotationSpec::Custom(r)) = (d, spec) {
        // (in 3-D too, without the checks of scaling_rotation's other modes)
        check_custom(r, n_d.as_slice(), n.as_slice(), custom_checked)?;
        for i in 0..3 {
            for j in 0..3 {
                out[(i, j)] = r[(i, j)];
            }
        }
        return Ok(());
    }
    if d == 3 {
        let r = scaling_rotation(
            &Vector3::from_column_slice(n_d.as_slice()),
            &Vector3::from_column_slice(n.as_slice()),
            spec,
            demo_plane_normal,
        )?;
        for i in 0..3 {
            for j in 0..3 {
                out[(i, j)] = r[(i, j)];
            }
        }
        return Ok(());
    }
    match spec {
        RotationSpec::Free => {
            free_rotation_nd_with(n_d, n, out, plane);
            Ok(())
        }
        RotationSpec::Custom(r) => {
            check_custom(r, n_d.as_slice(), n.as_slice(), custom_checked)?;
            for i in 0..d {
                for j in 0..d {
                    out[(i, j)] = r[(i, j)];
                }
            }
            Ok(())
        }
        RotationSpec::Planar { .. } | RotationSpec::Workbench { .. } => {
            Err(DmpError::InvalidRotation(format!(
                "Planar and Workbench are 3-D modes (a plane or a table in space); this model \
                 has {d} dimension{}: use 'free' or a custom ({d}, {d}) rotation",
                if d == 1 { "" } else { "s" }
            )))
        }
    }
}

/// The minimal rotation taking unit `n_d` to unit `n` in any dimension (math.md §5): with
/// `c = n_dᵀn`, `v = n − c n_d`, `v̂ = v/‖v‖`, `θ = atan2(‖v‖, c)`,
/// `R = I + sin θ (v̂ n_dᵀ − n_d v̂ᵀ) + (cos θ − 1)(n_d n_dᵀ + v̂ v̂ᵀ)`. Degenerate cases: `R = I`
/// when `n = n_d`; the half turn in the plane of `n_d` and the axis `e_j` least aligned with it
/// when `n = −n_d` (as in 3-D); `R = sign(n n_d)` in one dimension.
pub fn free_rotation_nd<D: Dim>(n_d: &Vector<D>, n: &Vector<D>, out: &mut Matrix<D>)
where
    DefaultAllocator: Alloc<D>,
{
    let mut v = n.clone();
    free_rotation_nd_with(n_d, n, out, &mut v);
}

/// [`free_rotation_nd`] with the work vector `v` (of the dimension) given: no allocation.
pub(crate) fn free_rotation_nd_with<D: Dim>(
    n_d: &Vector<D>,
    n: &Vector<D>,
    out: &mut Matrix<D>,
    v: &mut Vector<D>,
) where
    DefaultAllocator: Alloc<D>,
{
    let d = n_d.len();
    out.fill_with_identity();
    if d == 1 {
        // the only scalar maps are ±1: a reflection when the direction reverses
        out[(0, 0)] = if n[0] * n_d[0] < 0.0 { -1.0 } else { 1.0 };
        return;
    }
    let c = n_d.dot(n);
    v.copy_from(n);
    v.axpy(-c, n_d, 1.0);
    let vn = v.norm();
    let (sin, cos_m1) = if vn > FREE_PARALLEL_TOL {
        *v /= vn;
        // v̂ ⊥ n_d in exact arithmetic; re-impose it, because near n = −n_d the cancellation in
        // n − c n_d leaves v̂·n_d ~ ε/‖v‖, which would spoil R's orthogonality and R n_d = n
        let drift = v.dot(n_d);
        v.axpy(-drift, n_d, 1.0);
        let norm = v.norm();
        *v /= norm;
        let theta = vn.atan2(c);
        (theta.sin(), theta.cos() - 1.0)
    } else if c > 0.0 {
        return;
    } else {
        // n = −n_d: the half turn in the plane of n_d and e_j, j = argmin |n_d,j| (first on ties)
        let j = (0..d).fold(0, |b, i| if n_d[i].abs() < n_d[b].abs() { i } else { b });
        v.fill(0.0);
        v[j] = 1.0;
        v.axpy(-n_d[j], n_d, 1.0);
        let norm = v.norm();
        *v /= norm;
        (0.0, -2.0)
    };
    for i in 0..d {
        for j in 0..d {
            out[(i, j)] +=
                sin * (v[i] * n_d[j] - n_d[i] * v[j]) + cos_m1 * (n_d[i] * n_d[j] + v[i] * v[j]);
        }
    }
}

/// `p̂ ← (I − nnᵀ)p̂/‖·‖`; an error when the normal is (nearly) parallel to the motion (math.md
/// §5).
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

/// eq. 20 with math.md §5's degenerate cases.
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

/// eqs. 22–23 with math.md §5's identity case and fallback; `pw` is a unit workbench normal.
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

/// The demonstration's plane normal (math.md §5): the right singular vector of the smallest
/// singular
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
    use nalgebra::DVector;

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
        let bad = DMatrix::identity(3, 3) * 1.1;
        let e = scaling_rotation(
            &Vector3::x(),
            &Vector3::x(),
            &RotationSpec::Custom(bad),
            None,
        );
        assert!(matches!(e, Err(DmpError::InvalidRotation(_))));
        let wrong_size = RotationSpec::Custom(DMatrix::identity(2, 2));
        assert!(scaling_rotation(&Vector3::x(), &Vector3::x(), &wrong_size, None).is_err());
    }

    fn nd(v: &[f64]) -> DVector<f64> {
        let n = DVector::from_column_slice(v);
        let len = n.norm();
        n / len
    }

    fn rotation_nd(a: &DVector<f64>, b: &DVector<f64>) -> DMatrix<f64> {
        let mut r = DMatrix::zeros(a.len(), a.len());
        free_rotation_nd(a, b, &mut r);
        r
    }

    fn is_rotation_nd(r: &DMatrix<f64>, a: &DVector<f64>, b: &DVector<f64>) -> bool {
        let d = a.len();
        (r.transpose() * r - DMatrix::identity(d, d)).amax() < ROT_TOL
            && (r.determinant() - 1.0).abs() < ROT_TOL
            && (r * a - b).norm() < ROT_TOL
    }

    #[test]
    fn generalised_rodrigues_equals_eq_20_in_3d() {
        for (a, b) in [
            ([0.6, 0.3, 0.2], [-0.1, 0.9, 0.4]),
            ([1.0, 0.0, 0.0], [0.0, 0.0, 1.0]),
            ([0.2, -0.7, 0.1], [0.25, -0.6, 0.2]),
        ] {
            let (na, nb) = (nd(&a), nd(&b));
            let r = rotation_nd(&na, &nb);
            let f = free_rotation(
                &Vector3::from_column_slice(na.as_slice()),
                &Vector3::from_column_slice(nb.as_slice()),
            );
            for i in 0..3 {
                for j in 0..3 {
                    assert!((r[(i, j)] - f[(i, j)]).abs() < ROT_TOL, "{a:?} -> {b:?}");
                }
            }
        }
    }

    #[test]
    fn generalised_rodrigues_in_2d_is_the_signed_planar_rotation() {
        for angle in [0.3f64, 2.0, -1.2, -3.0] {
            let a = nd(&[1.0, 0.5]);
            let phi0 = a[1].atan2(a[0]);
            let b = nd(&[(phi0 + angle).cos(), (phi0 + angle).sin()]);
            let r = rotation_nd(&a, &b);
            let (c, s) = (angle.cos(), angle.sin());
            let want = DMatrix::from_row_slice(2, 2, &[c, -s, s, c]);
            assert!((r - want).amax() < ROT_TOL, "angle {angle}");
        }
    }

    #[test]
    fn generalised_rodrigues_in_any_dimension_and_degenerate_cases() {
        let a = nd(&[0.3, -0.1, 0.5, 0.2, -0.7, 0.1, 0.4]);
        let b = nd(&[-0.2, 0.6, 0.1, 0.5, 0.3, -0.4, 0.2]);
        let r = rotation_nd(&a, &b);
        assert!(is_rotation_nd(&r, &a, &b));
        // identity on the complement of span(a, b)
        let mut w = DVector::from_column_slice(&[0.1, 0.2, -0.3, 0.4, 0.0, 0.5, -0.1]);
        let wa = w.dot(&a);
        w.axpy(-wa, &a, 1.0);
        let v = {
            let mut v = b.clone();
            v.axpy(-a.dot(&b), &a, 1.0);
            let vn = v.norm();
            v / vn
        };
        let wv = w.dot(&v);
        w.axpy(-wv, &v, 1.0);
        assert!((&r * &w - &w).norm() < ROT_TOL);
        // n = n_d: identity; n = -n_d: a half turn (a rotation, maps n_d to -n_d)
        assert!((rotation_nd(&a, &a) - DMatrix::identity(7, 7)).amax() < ROT_TOL);
        let half = rotation_nd(&a, &(-&a));
        assert!(is_rotation_nd(&half, &a, &(-&a)));
        // D = 1: the sign
        let (p, m) = (nd(&[2.0]), nd(&[-3.0]));
        assert_eq!(rotation_nd(&p, &m)[(0, 0)], -1.0);
        assert_eq!(rotation_nd(&m, &m)[(0, 0)], 1.0);
    }

    #[test]
    fn three_d_modes_are_refused_in_other_dimensions() {
        let (a, b) = (nd(&[1.0, 0.0]), nd(&[0.0, 1.0]));
        let mut r = DMatrix::zeros(2, 2);
        let spec = RotationSpec::Workbench {
            normal: Vector3::z(),
        };
        let e = scaling_rotation_into(&a, &b, &spec, None, &mut r, &mut nd(&[0.0, 0.0]), false)
            .unwrap_err();
        assert!(e.to_string().contains("3-D modes"), "{e}");
        let custom = RotationSpec::Custom(DMatrix::from_row_slice(2, 2, &[0.0, -1.0, 1.0, 0.0]));
        scaling_rotation_into(&a, &b, &custom, None, &mut r, &mut nd(&[0.0, 0.0]), false).unwrap();
        let wrong = RotationSpec::Custom(DMatrix::identity(3, 3));
        assert!(
            scaling_rotation_into(&a, &b, &wrong, None, &mut r, &mut nd(&[0.0, 0.0]), false)
                .is_err()
        );
    }
}
