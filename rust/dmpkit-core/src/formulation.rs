//! The three formulations: what each refuses to encode, its training targets, and its law in the
//! one form the integrator needs (math.md §3, 4, 6, 10). Every `match` on the formulation lives
//! here.

use nalgebra::{Dim, Vector3};

use crate::constants::{GLOBAL_REFUSE_REL, ORIGINAL_REFUSE_REL, ORIGINAL_WARN_REL};
use crate::error::{DmpError, Result};
use crate::gains::Gains;
use crate::linalg::{scaled_norm, Alloc, Columns, DefaultAllocator, Matrix, Vector};
pub use crate::named::Formulation;
use crate::rotation::RotationSpec;

/// What a system's values are: the words of its messages, and the sign of `bio`'s start offset.
///
/// Orientation is integrated in error coordinates `e_Q = 2 log(Q_g' ⊗ Q̄)` with goal 0, whose
/// coordinate is `−(y − g)`: the start offset `−(g − y₀)` of a position reads `+e_Q,0` there
/// (math.md §4, note on `bio`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Quantity {
    /// A point in 3-D space.
    Position,
    /// The values of a DMP of any dimension (joint angles, a pen stroke).
    Values,
    /// An orientation, in error coordinates.
    Orientation,
}

impl Quantity {
    /// The quantity in messages ("the position start-goal difference").
    pub fn name(self) -> &'static str {
        match self {
            Quantity::Position => "position",
            Quantity::Values => "demonstrated",
            Quantity::Orientation => "orientation",
        }
    }

    /// `σ` with `bio`'s start offset `σ·(start-to-goal vector)`: `−(g − y₀)` for a point,
    /// `+e_Q,0` for the orientation error.
    fn bio_offset_sign(self) -> f64 {
        match self {
            Quantity::Position | Quantity::Values => -1.0,
            Quantity::Orientation => 1.0,
        }
    }
}

/// The amplified coordinates `original` warns about one by one; more get one summary (a joint
/// space of thousands of values would otherwise print thousands of warnings).
const SHOWN_COORDINATE_WARNINGS: usize = 3;

/// A coordinate in messages: `x`, `y`, `z` for 3-D systems, the index otherwise.
fn coordinate(j: usize, dims: usize) -> String {
    match (dims, j) {
        (3, 0) => "x (index 0)".into(),
        (3, 1) => "y (index 1)".into(),
        (3, 2) => "z (index 2)".into(),
        _ => format!("{j}"),
    }
}

impl Formulation {
    /// Checks that the formulation can encode a demonstration whose start-to-goal vector is
    /// `delta` (position `g_d − y₀,d`, orientation `e_Q,0,d`) and returns warnings (math.md §6).
    /// `extent` is `max_k ‖y_k − y₀,d‖`.
    pub(crate) fn check_encodable(
        self,
        quantity: Quantity,
        delta: &[f64],
        extent: f64,
    ) -> Result<Vec<String>> {
        let what = quantity.name();
        let mut warnings = Vec::new();
        match self {
            Formulation::Original => {
                let norm = scaled_norm(delta);
                let dims = delta.len();
                let (mut amplified, mut worst) = (0usize, 0.0f64);
                for (j, &dj) in delta.iter().enumerate() {
                    let d = dj.abs();
                    let axis = coordinate(j, dims);
                    if d <= ORIGINAL_REFUSE_REL * norm {
                        return Err(DmpError::NotEncodable {
                            formulation: self,
                            coordinate: Some(j),
                            reason: format!(
                                "formulation 'original' cannot encode this demonstration: the \
                                 {what} start-goal difference has coordinate {axis} = {dj:.3e}, \
                                 {:.1e} of its norm {norm:.3e}; 'original' scales that \
                                 coordinate's forcing term by this difference (paper, section \
                                 III), so its shape cannot be learned; use formulation='global' \
                                 (or 'bio')",
                                if norm > 0.0 { d / norm } else { 0.0 },
                            ),
                        });
                    }
                    if d < ORIGINAL_WARN_REL * norm {
                        amplified += 1;
                        worst = worst.max(norm / d);
                        if warnings.len() >= SHOWN_COORDINATE_WARNINGS {
                            continue;
                        }
                        warnings.push(format!(
                            "formulation 'original': {what} coordinate {axis} differs by only \
                             {:.1e} of the start-goal distance; its forcing term is amplified \
                             {:.0}x and new goals will distort the shape; consider \
                             formulation='global'",
                            d / norm,
                            norm / d
                        ));
                    }
                }
                if amplified > SHOWN_COORDINATE_WARNINGS {
                    warnings.push(format!(
                        "formulation 'original': {} more {what} coordinates of {dims} are \
                         amplified more than {:.0}x (up to {worst:.0}x); consider \
                         formulation='global'",
                        amplified - SHOWN_COORDINATE_WARNINGS,
                        1.0 / ORIGINAL_WARN_REL
                    ));
                }
            }
            Formulation::Bio => {}
            Formulation::Global => {
                let norm = scaled_norm(delta);
                if norm <= GLOBAL_REFUSE_REL * extent {
                    return Err(DmpError::NotEncodable {
                        formulation: self,
                        coordinate: None,
                        reason: format!(
                            "formulation 'global' cannot encode this demonstration: its {what} \
                             ends where it starts (|goal - start| = {norm:e}, the motion spans \
                             {extent:e}), so the direction n_d that R_g rotates is undefined \
                             (eq. 13); record a demo whose start and goal differ, or use \
                             formulation='bio'"
                        ),
                    });
                }
            }
        }
        Ok(warnings)
    }

    /// Turns `f` (one column per sample) into the forcing targets `F_d` in place (math.md §6),
    /// with the phase `x_k` of each sample and the demonstration's start-to-goal vector `delta`:
    /// `original` divides by `delta`, `bio` computes `f/(α_zβ_z) − σ·delta·x` (σ of
    /// [`Quantity`]), `global` takes `f`. Call after [`Formulation::check_encodable`].
    pub(crate) fn targets<D: Dim>(
        self,
        quantity: Quantity,
        delta: &Vector<D>,
        f: &mut Columns<D>,
        x: &[f64],
        gains: Gains,
    ) where
        DefaultAllocator: Alloc<D>,
    {
        match self {
            Formulation::Original => {
                for mut col in f.column_iter_mut() {
                    col.component_div_assign(delta);
                }
            }
            Formulation::Bio => {
                let ab = gains.stiffness();
                let sign = -quantity.bio_offset_sign();
                for (mut col, &xk) in f.column_iter_mut().zip(x) {
                    for (c, o) in col.iter_mut().zip(delta.iter()) {
                        *c = *c / ab + (sign * o) * xk;
                    }
                }
            }
            Formulation::Global => {}
        }
    }

    /// The law of math.md §3–4 (in any dimension) for an execution, fixed at its start
    /// (math.md §7), written into `law` with the work vectors `work`: no allocation in any
    /// dimension (except to check the determinant of a custom rotation of more than 3 dimensions,
    /// once per work space), so a goal filter
    /// can recompute the law at every step (math.md §11). `law` must have been made for this
    /// formulation ([`Law::zeros`]). On error `law` is unspecified.
    ///
    /// `original` scales by `diag(new)`, `bio` by `α_zβ_z I` with the start offset
    /// `σ α_zβ_z new`, `global` by `s_g R_g` with `R_g` taking `demo/‖demo‖` to `new/‖new‖`.
    pub(crate) fn law_into<D: Dim>(
        self,
        input: &LawInput<'_, D>,
        law: &mut Law<D>,
        work: &mut LawWork<D>,
    ) -> Result<()>
    where
        DefaultAllocator: Alloc<D>,
    {
        let LawInput {
            gains,
            quantity,
            goal,
            new,
            demo,
            rotation,
            plane_normal,
        } = *input;
        let ab = gains.stiffness();
        law.goal.copy_from(goal);
        law.b.fill(0.0);
        match (self, &mut law.m) {
            (Formulation::Original, Scaling::Diagonal(m)) => {
                m.copy_from(new);
                for i in 0..new.len() {
                    // diag(a) diag(d)⁻¹, an untrained axis (d = 0) mapping to 0
                    law.z0_diag[i] = if demo[i] == 0.0 {
                        0.0
                    } else {
                        new[i] / demo[i]
                    };
                }
            }
            (Formulation::Bio, Scaling::Diagonal(m)) => {
                m.fill(ab);
                law.b.copy_from(new);
                law.b *= quantity.bio_offset_sign() * ab;
                law.z0_diag.fill(1.0);
            }
            (Formulation::Global, Scaling::Dense(m)) => {
                let (nd, n) = (scaled_norm(demo.as_slice()), scaled_norm(new.as_slice()));
                check_global_execution(n, nd, quantity)?;
                work.demo_dir.copy_from(demo);
                work.demo_dir /= nd;
                work.new_dir.copy_from(new);
                work.new_dir /= n;
                m.fill_with_identity();
                crate::rotation::scaling_rotation_into(
                    &work.demo_dir,
                    &work.new_dir,
                    rotation,
                    plane_normal,
                    m,
                    &mut work.plane,
                    work.custom_checked,
                )?;
                work.custom_checked = matches!(rotation, RotationSpec::Custom(_));
                *m *= n / nd;
            }
            _ => unreachable!("Law::zeros makes the scaling of the formulation's kind"),
        }
        Ok(())
    }

    /// Whether this formulation scales the forcing term by a dense matrix (`global`'s
    /// `s_g R_g`) rather than a diagonal one.
    fn dense(self) -> bool {
        self == Formulation::Global
    }
}

/// What a law is computed from (math.md §3–4, 7): the system's gains and quantity, the
/// execution's attractor `goal` (`g`, or 0 for the orientation error), the start-to-goal vectors
/// of the execution (`new`: `g − y₀` or `e_Q,0`) and of the demonstration (`demo`: `g_d − y₀,d`
/// or `e_Q,0,d`), the rotation mode and the demonstration plane's normal (`planar`).
#[derive(Clone, Copy)]
pub(crate) struct LawInput<'a, D: Dim>
where
    DefaultAllocator: Alloc<D>,
{
    pub(crate) gains: Gains,
    pub(crate) quantity: Quantity,
    pub(crate) goal: &'a Vector<D>,
    pub(crate) new: &'a Vector<D>,
    pub(crate) demo: &'a Vector<D>,
    pub(crate) rotation: &'a RotationSpec,
    pub(crate) plane_normal: Option<&'a Vector3<f64>>,
}

/// Work vectors of [`Formulation::law_into`] (the two unit directions and the rotation's
/// plane vector).
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct LawWork<D: Dim>
where
    DefaultAllocator: Alloc<D>,
{
    demo_dir: Vector<D>,
    new_dir: Vector<D>,
    plane: Vector<D>,
    /// A custom `R_g` passed its matrix checks in a law made with this work space (an
    /// execution's spec does not change): later laws check only `R n_d = n`.
    custom_checked: bool,
}

impl<D: Dim> LawWork<D>
where
    DefaultAllocator: Alloc<D>,
{
    /// Work vectors for dimension `d`.
    pub(crate) fn new(d: D) -> Self {
        let z = crate::linalg::zeros(d);
        LawWork {
            demo_dir: z.clone(),
            new_dir: z.clone(),
            plane: z,
            custom_checked: false,
        }
    }
}

/// How a law scales the forcing term: by a diagonal (`original`'s `diag(g − y₀)`, `bio`'s
/// `α_zβ_z I`; O(D) in any dimension) or by a dense matrix (`global`'s `s_g R_g`).
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Scaling<D: Dim>
where
    DefaultAllocator: Alloc<D>,
{
    /// `diag(v)`.
    Diagonal(Vector<D>),
    /// A `D × D` matrix.
    Dense(Matrix<D>),
}

/// One of the laws of math.md §3–4, fixed at the start of an execution, in the form
/// `τż = α_z(β_z(goal − y) − z) + m F(x) + x b`.
///
/// Orientation is written in error coordinates `y = e_Q` with `goal = 0`: then
/// `α_z(β_z(0 − e_Q) − z) = −α_z(β_z e_Q + z)` is the table's first term (see ARCHITECTURE.md).
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Law<D: Dim>
where
    DefaultAllocator: Alloc<D>,
{
    /// The attractor `g` (position) or `0` (orientation).
    pub(crate) goal: Vector<D>,
    /// `diag(g − y₀)`, `α_zβ_z I` or `s_g R_g` (orientation: `diag(e_Q,0)`, `α_zβ_z I`, `s_g R_g`).
    pub(crate) m: Scaling<D>,
    /// `bio`: `−α_zβ_z(g − y₀)` (orientation `α_zβ_z e_Q,0`); zero otherwise.
    pub(crate) b: Vector<D>,
    /// The diagonal `z₀` map of math.md §7 for `original` (`S_g`) and `bio` (`I`); `global`
    /// maps `z₀` by `m = s_gR_g` itself.
    pub(crate) z0_diag: Vector<D>,
}

impl<D: Dim> Law<D>
where
    DefaultAllocator: Alloc<D>,
{
    /// A law of formulation `f` in dimension `d` with every value 0 (filled by
    /// [`Formulation::law_into`]). The dense `D × D` scaling of `global` is allocated fallibly
    /// (the callers have checked its size against the memory limit, [`Law::values`]).
    ///
    /// # Errors
    /// `OutOfMemory` when the machine cannot give the dense scaling.
    pub(crate) fn zeros(d: D, f: Formulation) -> crate::error::Result<Self> {
        let m = if f.dense() {
            let n = d.value();
            let values = crate::memory::zeros(n.saturating_mul(n))?;
            Scaling::Dense(Matrix::<D>::from_vec_generic(d, d, values))
        } else {
            Scaling::Diagonal(crate::linalg::zeros(d))
        };
        Ok(Law {
            goal: crate::linalg::zeros(d),
            m,
            b: crate::linalg::zeros(d),
            z0_diag: crate::linalg::zeros(d),
        })
    }

    /// The values a law of formulation `f` in `dims` dimensions holds: `D²` more for the dense
    /// scaling of `global` (for the memory bound of an execution).
    pub(crate) fn values(dims: usize, f: Formulation) -> u128 {
        let d = dims as u128;
        3 * d + if f.dense() { d * d } else { d }
    }

    /// The `z₀` of math.md §7 for the demonstration's scaled initial velocity `v = τ_d ẏ_d(t₀)`.
    pub(crate) fn initial_z(&self, v: &Vector<D>) -> Vector<D> {
        match &self.m {
            Scaling::Dense(m) => m * v,
            Scaling::Diagonal(_) => self.z0_diag.component_mul(v),
        }
    }

    /// The right-hand side `τż` into `out` for state `(y, z)` and forcing value `f = F(x)`.
    /// Allocation-free.
    #[inline]
    pub(crate) fn rhs_into(
        &self,
        gains: Gains,
        y: &Vector<D>,
        z: &Vector<D>,
        f: &Vector<D>,
        x: f64,
        out: &mut Vector<D>,
    ) {
        let (az, bz) = (gains.alpha_z, gains.beta_z);
        match &self.m {
            Scaling::Dense(m) => {
                out.gemv(1.0, m, f, 0.0);
                for i in 0..out.len() {
                    out[i] = ((self.goal[i] - y[i]) * bz - z[i]) * az + out[i] + self.b[i] * x;
                }
            }
            Scaling::Diagonal(m) => {
                for i in 0..out.len() {
                    out[i] = ((self.goal[i] - y[i]) * bz - z[i]) * az + m[i] * f[i] + self.b[i] * x;
                }
            }
        }
    }
}

/// Whether `global` cannot execute a motion whose start-to-goal vector has norm `new_norm`
/// (`demo_norm` the demonstration's): the new goal equals the new start (math.md §7).
#[inline]
pub(crate) fn global_degenerate(new_norm: f64, demo_norm: f64) -> bool {
    new_norm <= GLOBAL_REFUSE_REL * demo_norm
}

/// Checks an execution's `‖new‖` against the demo's for `global` (math.md §7).
pub(crate) fn check_global_execution(
    new_norm: f64,
    demo_norm: f64,
    quantity: Quantity,
) -> Result<()> {
    if global_degenerate(new_norm, demo_norm) {
        return Err(DmpError::DegenerateExecution {
            formulation: Formulation::Global,
            reason: format!(
                "formulation 'global' cannot execute this {} motion: the new goal equals the new \
                 start (distance {new_norm:e}), so s_g = 0 and the direction n that R_g targets \
                 is undefined (eq. 13); choose a goal different from the start",
                quantity.name()
            ),
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg::Columns;
    use nalgebra::{DVector, Dyn, Matrix3, U3};

    const GAINS: Gains = Gains {
        alpha_z: 25.0,
        beta_z: 6.25,
    };
    /// Right-hand sides of order 1e2 computed in two orders of summation.
    const RHS_TOL: f64 = 1e-12;
    /// Targets of order 1e2 divided (math.md §6) and multiplied back by the law: round-off.
    const INVERSE_TOL: f64 = 1e-10;
    /// `s_g R_g` built from normalised directions: round-off of a few products.
    const ROTATION_TOL: f64 = 1e-12;

    fn v3(x: f64, y: f64, z: f64) -> Vector<U3> {
        Vector3::new(x, y, z)
    }

    /// `law_into` from scratch for `f`.
    fn law(
        f: Formulation,
        q: Quantity,
        goal: &Vector<U3>,
        new: &Vector<U3>,
        demo: &Vector<U3>,
    ) -> Result<Law<U3>> {
        let mut law = Law::zeros(U3, f).unwrap();
        let input = LawInput {
            gains: GAINS,
            quantity: q,
            goal,
            new,
            demo,
            rotation: &RotationSpec::Free,
            plane_normal: None,
        };
        f.law_into(&input, &mut law, &mut LawWork::new(U3))?;
        Ok(law)
    }

    fn rhs(law: &Law<U3>, y: &Vector<U3>, z: &Vector<U3>, f: &Vector<U3>, x: f64) -> Vector<U3> {
        let mut out = Vector3::zeros();
        law.rhs_into(GAINS, y, z, f, x, &mut out);
        out
    }

    #[test]
    fn the_diagonal_laws_are_the_dense_laws_of_their_diagonal() {
        let (y0, g, demo) = (v3(0.1, -0.2, 0.3), v3(0.7, 0.4, -0.5), v3(0.5, 0.5, -0.4));
        let (y, z, f, x) = (
            v3(0.3, 0.1, 0.0),
            v3(-0.4, 0.9, 0.2),
            v3(12.0, -7.0, 3.5),
            0.37,
        );
        for form in [Formulation::Original, Formulation::Bio] {
            let diag = law(form, Quantity::Position, &g, &(g - y0), &demo).unwrap();
            let Scaling::Diagonal(m) = &diag.m else {
                panic!("{form:?} scales by a diagonal")
            };
            let dense = Law {
                m: Scaling::Dense(Matrix3::from_diagonal(m)),
                ..diag.clone()
            };
            let (a, b) = (rhs(&diag, &y, &z, &f, x), rhs(&dense, &y, &z, &f, x));
            assert!((a - b).amax() <= RHS_TOL * a.amax(), "{form:?}: {a} vs {b}");
            // and the table of math.md §3 written out
            let spring = (g - y) * GAINS.beta_z - z;
            let want = match form {
                Formulation::Original => spring * GAINS.alpha_z + (g - y0).component_mul(&f),
                _ => spring * GAINS.alpha_z + (f - (g - y0) * x) * GAINS.stiffness(),
            };
            assert!(
                (a - want).amax() <= RHS_TOL * a.amax(),
                "{form:?}: {a} vs {want}"
            );
        }
    }

    #[test]
    fn bios_start_offset_is_minus_the_start_to_goal_vector_of_a_point_and_plus_e0() {
        // math.md §4 note on bio: −(g − y₀) for a position, +e_Q,0 in error coordinates
        assert_eq!(Quantity::Position.bio_offset_sign(), -1.0);
        assert_eq!(Quantity::Values.bio_offset_sign(), -1.0);
        assert_eq!(Quantity::Orientation.bio_offset_sign(), 1.0);
        let ab = GAINS.stiffness();
        let (y0, g, demo) = (v3(0.1, -0.2, 0.3), v3(0.7, 0.4, -0.5), v3(0.5, 0.5, -0.4));
        let point = law(Formulation::Bio, Quantity::Position, &g, &(g - y0), &demo).unwrap();
        assert_eq!(point.b, -(g - y0) * ab);
        let e0 = v3(0.4, -1.1, 0.6);
        let ori = law(
            Formulation::Bio,
            Quantity::Orientation,
            &Vector3::zeros(),
            &e0,
            &demo,
        )
        .unwrap();
        assert_eq!(ori.b, e0 * ab);
        // either way the first acceleration is α_zβ_z F(1), whatever the start and goal
        let f1 = v3(3.0, -2.0, 0.5);
        let zero = Vector3::zeros();
        for (l, y) in [(&point, y0), (&ori, e0)] {
            let r = rhs(l, &y, &zero, &f1, 1.0);
            assert!(
                (r - f1 * ab).amax() <= RHS_TOL * r.amax(),
                "{r} vs {}",
                f1 * ab
            );
        }
    }

    #[test]
    fn the_training_targets_invert_the_law_at_every_sample() {
        // math.md §6 and §3–4: with F = F_d, the law of the demonstration's own execution gives
        // back τ_d²ÿ_k at each sample (y_k, z_k = τ_dẏ_k, x_k), for every formulation and both
        // kinds of coordinates
        let tau_d = 1.3;
        let samples = [
            (
                v3(0.1, -0.2, 0.3),
                v3(0.5, 0.2, -0.1),
                v3(3.0, -1.0, 2.0),
                1.0,
            ),
            (
                v3(0.4, 0.1, 0.0),
                v3(0.9, -0.3, 0.4),
                v3(-2.0, 4.0, 0.5),
                0.61,
            ),
            (
                v3(0.6, 0.2, -0.2),
                v3(0.1, 0.1, -0.6),
                v3(0.7, -0.2, -3.0),
                0.2,
            ),
        ];
        let (y0d, gd) = (v3(0.1, -0.2, 0.3), v3(0.7, 0.3, -0.4));
        for q in [Quantity::Position, Quantity::Orientation] {
            // orientation: y = e with goal 0, the start-to-goal vector e_Q,0,d = e_0
            let (goal, delta) = match q {
                Quantity::Orientation => (Vector3::zeros(), y0d),
                _ => (gd, gd - y0d),
            };
            for form in [Formulation::Original, Formulation::Bio, Formulation::Global] {
                let mut f = Columns::<U3>::zeros_generic(U3, Dyn(samples.len()));
                let mut x = Vec::new();
                for (k, (y, yd, ydd, xk)) in samples.iter().enumerate() {
                    let fk = ydd * (tau_d * tau_d)
                        + yd * (GAINS.alpha_z * tau_d)
                        + (y - goal) * GAINS.stiffness();
                    f.set_column(k, &fk);
                    x.push(*xk);
                }
                form.targets(q, &delta, &mut f, &x, GAINS);
                let l = law(form, q, &goal, &delta, &delta).unwrap();
                for (k, (y, yd, ydd, xk)) in samples.iter().enumerate() {
                    let fd = f.column(k).into_owned();
                    let r = rhs(&l, y, &(yd * tau_d), &fd, *xk);
                    let want = ydd * (tau_d * tau_d);
                    assert!(
                        (r - want).amax() <= INVERSE_TOL,
                        "{q:?} {form:?} sample {k}: {r} vs {want}"
                    );
                }
            }
        }
    }

    #[test]
    fn the_global_law_maps_the_demo_vector_onto_the_new_one_in_any_dimension() {
        let demo = DVector::from_vec(vec![0.5, -0.2, 0.1, 0.7]);
        let new = DVector::from_vec(vec![-0.3, 0.9, 0.4, 0.2]);
        let zero = DVector::zeros(4);
        let mut l = Law::zeros(Dyn(4), Formulation::Global).unwrap();
        let input = LawInput {
            gains: GAINS,
            quantity: Quantity::Values,
            goal: &zero,
            new: &new,
            demo: &demo,
            rotation: &RotationSpec::Free,
            plane_normal: None,
        };
        Formulation::Global
            .law_into(&input, &mut l, &mut LawWork::new(Dyn(4)))
            .unwrap();
        let Scaling::Dense(m) = &l.m else {
            panic!("global scales by a dense s_g R_g")
        };
        // s_g R_g Δ = ‖new‖/‖Δ‖ · ‖Δ‖ n = new, and (s_g R_g)ᵀ(s_g R_g) = s_g² I, det R_g = +1
        let sg = new.norm() / demo.norm();
        assert!((m * &demo - &new).amax() <= ROTATION_TOL);
        let gram = m.transpose() * m / (sg * sg);
        assert!((gram - nalgebra::DMatrix::identity(4, 4)).amax() <= ROTATION_TOL);
        assert!(((m / sg).determinant() - 1.0).abs() <= ROTATION_TOL);
        assert_eq!(l.b, zero);
        // z₀ of math.md §7 is mapped by s_g R_g itself
        assert_eq!(l.initial_z(&demo), m * &demo);
        // a new goal at the start has no direction: refused, naming the formulation
        let at_start = DVector::from_vec(vec![1e-9, 0.0, 0.0, 0.0]);
        let input = LawInput {
            new: &at_start,
            ..input
        };
        match Formulation::Global.law_into(&input, &mut l, &mut LawWork::new(Dyn(4))) {
            Err(DmpError::DegenerateExecution { formulation, .. }) => {
                assert_eq!(formulation, Formulation::Global)
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn originals_initial_velocity_map_is_s_g_with_zero_on_an_untrained_axis() {
        // math.md §7: z₀ = diag(g − y₀)diag(Δ)⁻¹ τ_dẏ_d(t₀); bio maps it by I
        let (demo, new) = (v3(0.5, 0.0, -0.4), v3(1.0, 0.3, 0.2));
        let l = law(Formulation::Original, Quantity::Position, &new, &new, &demo).unwrap();
        assert_eq!(l.z0_diag, v3(2.0, 0.0, -0.5));
        let v = v3(0.2, 0.7, -1.0);
        assert_eq!(l.initial_z(&v), v3(0.4, 0.0, 0.5));
        let b = law(Formulation::Bio, Quantity::Position, &new, &new, &demo).unwrap();
        assert_eq!(b.initial_z(&v), v);
    }

    #[test]
    fn what_each_formulation_cannot_encode() {
        // math.md §6: original refuses |Δ_j| ≤ 1e-6‖Δ‖ and warns below 1e-2
        let q = Quantity::Position;
        match Formulation::Original.check_encodable(q, &[1.0, 1e-7, 1.0], 1.0) {
            Err(DmpError::NotEncodable {
                formulation,
                coordinate,
                reason,
            }) => {
                assert_eq!((formulation, coordinate), (Formulation::Original, Some(1)));
                assert!(reason.contains("y (index 1)"), "{reason}");
            }
            other => panic!("{other:?}"),
        }
        let w = Formulation::Original
            .check_encodable(q, &[1.0, 5e-3, 1.0], 1.0)
            .unwrap();
        assert_eq!(w.len(), 1);
        assert!(
            w[0].contains("y (index 1)") && w[0].contains("amplified"),
            "{w:?}"
        );
        let w = Formulation::Original
            .check_encodable(Quantity::Values, &[1.0, 1.0, 1.0, 5e-3], 1.0)
            .unwrap();
        assert!(w[0].contains("coordinate 3 "), "{w:?}");
        // global refuses a demo that ends where it starts, relative to its extent
        match Formulation::Global.check_encodable(q, &[1e-7, 0.0, 0.0], 1.0) {
            Err(DmpError::NotEncodable {
                formulation: Formulation::Global,
                coordinate: None,
                ..
            }) => {}
            other => panic!("{other:?}"),
        }
        assert!(Formulation::Global
            .check_encodable(q, &[1e-7, 0.0, 0.0], 1e-3)
            .is_ok());
        // bio encodes anything
        for d in [[0.0, 0.0, 0.0], [1.0, 1e-9, 0.0]] {
            assert_eq!(
                Formulation::Bio.check_encodable(q, &d, 1.0).unwrap(),
                Vec::<String>::new()
            );
        }
    }
}
