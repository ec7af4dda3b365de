//! The three formulations: what each refuses to encode, its training targets, and its law in the
//! one form the integrator needs (math.md §3, 4, 6, 10). Every `match` on the formulation lives
//! here.

use nalgebra::Dim;

use crate::config::Gains;
use crate::constants::{GLOBAL_REFUSE_REL, ORIGINAL_REFUSE_REL, ORIGINAL_WARN_REL};
use crate::error::{DmpError, Result};
use crate::linalg::{scaled_norm, Alloc, Columns, DefaultAllocator, Matrix, Vector};
use crate::options::string_enum;
use crate::rotation::RotationSpec;

string_enum!(
    /// Which transformation system (math.md §3–4).
    Formulation, "formulation", {
        /// Ijspeert et al. 2013: forcing scaled per axis by `diag(g − y₀)` (eqs. 1, 4).
        Original => "original",
        /// Hoffmann et al. 2009: forcing not scaled, start offset decays with `x` (eqs. 5, 6).
        Bio => "bio",
        /// Koutras & Doulgeri 2020: forcing scaled by `s_g R_g` (eqs. 12, 16).
        Global => "global",
    }
);

/// What a formulation needs to turn `f_k` into targets `F_d,k` (math.md §6), in the shared
/// goal-centred form: `original` divides by `scale` coordinate-wise, `bio` computes
/// `f/(α_zβ_z) + offset·x`, `global` takes `f`.
pub struct TargetMap<D: Dim>
where
    DefaultAllocator: Alloc<D>,
{
    /// `g_d − y₀,d` (position) or `e_Q,0,d` (orientation): the divisor of `original`.
    pub scale: Vector<D>,
    /// `g_d − y₀,d` (position) or `−e_Q,0,d` (orientation): the `x` term of `bio`.
    pub offset: Vector<D>,
    /// `Δ` whose norm `global` compares with the demo's extent.
    pub delta: Vector<D>,
}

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
    /// Checks that the formulation can encode the demonstration (math.md §6) and returns warnings.
    /// `extent` is `max_k ‖y_k − y₀,d‖`; `what` names the quantity in messages.
    pub fn check_encodable<D: Dim>(
        self,
        map: &TargetMap<D>,
        extent: f64,
        what: &str,
    ) -> Result<Vec<String>>
    where
        DefaultAllocator: Alloc<D>,
    {
        let mut warnings = Vec::new();
        match self {
            Formulation::Original => {
                let norm = scaled_norm(map.scale.as_slice());
                let dims = map.scale.len();
                for j in 0..dims {
                    let d = map.scale[j].abs();
                    let axis = coordinate(j, dims);
                    if d <= ORIGINAL_REFUSE_REL * norm {
                        return Err(DmpError::NotEncodable(format!(
                            "formulation 'original' cannot encode this demonstration: the {what} \
                             start-goal difference has coordinate {axis} = {:.3e}, {:.1e} of its \
                             norm {norm:.3e}; 'original' scales that coordinate's forcing term \
                             by this difference (paper, section III), so its shape cannot be \
                             learned; use formulation='global' (or 'bio')",
                            map.scale[j],
                            if norm > 0.0 { d / norm } else { 0.0 },
                        )));
                    }
                    if d < ORIGINAL_WARN_REL * norm {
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
            }
            Formulation::Bio => {}
            Formulation::Global => {
                let norm = scaled_norm(map.delta.as_slice());
                if norm <= GLOBAL_REFUSE_REL * extent {
                    return Err(DmpError::NotEncodable(format!(
                        "formulation 'global' cannot encode this demonstration: its {what} ends \
                         where it starts (|goal - start| = {norm:e}, the motion spans \
                         {extent:e}), so the direction n_d that R_g rotates is undefined (eq. \
                         13); record a demo whose start and goal differ, or use \
                         formulation='bio'"
                    )));
                }
            }
        }
        Ok(warnings)
    }

    /// Turns `f` (one column per sample) into the forcing targets `F_d` in place (math.md §6), with
    /// the phase `x_k` of each sample. Call after [`Formulation::check_encodable`].
    pub fn targets<D: Dim>(self, f: &mut Columns<D>, x: &[f64], map: &TargetMap<D>, ab: f64)
    where
        DefaultAllocator: Alloc<D>,
    {
        match self {
            Formulation::Original => {
                for mut col in f.column_iter_mut() {
                    col.component_div_assign(&map.scale);
                }
            }
            Formulation::Bio => {
                for (mut col, &xk) in f.column_iter_mut().zip(x) {
                    for (c, o) in col.iter_mut().zip(map.offset.iter()) {
                        *c = *c / ab + o * xk;
                    }
                }
            }
            Formulation::Global => {}
        }
    }

    /// The law of math.md §3–4 (in any dimension) for an execution, fixed at its start
    /// (math.md §7). `new` and `demo` are the start-to-goal vectors of the execution and of the
    /// demonstration (position `g − y₀`, `g_d − y₀,d`; orientation `e_Q,0`, `e_Q,0,d`):
    /// `original` scales by `diag(new)`, `global` by `s_g R_g` with `R_g` taking `demo/‖demo‖`
    /// to `new/‖new‖`. `bio_sign·new` is bio's start offset: `−(g − y₀)` for position and
    /// `+e_Q,0` for orientation, whose coordinate is the error `e_Q = −(y − g)`.
    #[allow(clippy::too_many_arguments)]
    pub fn law<D: Dim>(
        self,
        gains: Gains,
        goal: Vector<D>,
        new: &Vector<D>,
        demo: &Vector<D>,
        bio_sign: f64,
        rotation: &RotationSpec,
        plane_normal: Option<&nalgebra::Vector3<f64>>,
        what: &str,
    ) -> Result<Law<D>>
    where
        DefaultAllocator: Alloc<D>,
    {
        let (d, _) = goal.shape_generic();
        let mut law = Law::zeros(d);
        let mut work = LawWork::new(d);
        self.law_into(
            gains,
            &goal,
            new,
            demo,
            bio_sign,
            rotation,
            plane_normal,
            what,
            &mut law,
            &mut work,
        )?;
        Ok(law)
    }

    /// [`Formulation::law`] written into `law` with the work vectors `work`: no allocation in
    /// any dimension (except to check a custom rotation of a dynamic dimension), so a goal
    /// filter can recompute the law at every step (math.md §11). On error `law` is unspecified.
    #[allow(clippy::too_many_arguments)]
    pub fn law_into<D: Dim>(
        self,
        gains: Gains,
        goal: &Vector<D>,
        new: &Vector<D>,
        demo: &Vector<D>,
        bio_sign: f64,
        rotation: &RotationSpec,
        plane_normal: Option<&nalgebra::Vector3<f64>>,
        what: &str,
        law: &mut Law<D>,
        work: &mut LawWork<D>,
    ) -> Result<()>
    where
        DefaultAllocator: Alloc<D>,
    {
        let ab = gains.alpha_z * gains.beta_z;
        law.goal.copy_from(goal);
        law.b.fill(0.0);
        match self {
            Formulation::Original => {
                law.m.fill(0.0);
                law.z0_map.fill(0.0);
                for i in 0..new.len() {
                    law.m[(i, i)] = new[i];
                    // diag(a) diag(d)⁻¹, an untrained axis (d = 0) mapping to 0
                    law.z0_map[(i, i)] = if demo[i] == 0.0 {
                        0.0
                    } else {
                        new[i] / demo[i]
                    };
                }
            }
            Formulation::Bio => {
                law.m.fill_with_identity();
                law.m *= ab;
                law.b.copy_from(new);
                law.b *= bio_sign * ab;
                law.z0_map.fill_with_identity();
            }
            Formulation::Global => {
                let (nd, n) = (scaled_norm(demo.as_slice()), scaled_norm(new.as_slice()));
                check_global_execution(n, nd, what)?;
                work.demo_dir.copy_from(demo);
                work.demo_dir /= nd;
                work.new_dir.copy_from(new);
                work.new_dir /= n;
                law.m.fill_with_identity();
                crate::rotation::scaling_rotation_into(
                    &work.demo_dir,
                    &work.new_dir,
                    rotation,
                    plane_normal,
                    &mut law.m,
                    &mut work.plane,
                )?;
                law.m *= n / nd;
                law.z0_map.copy_from(&law.m);
            }
        }
        Ok(())
    }
}

/// Work vectors of [`Formulation::law_into`] (the two unit directions and the rotation's
/// plane vector).
#[derive(Clone, Debug, PartialEq)]
pub struct LawWork<D: Dim>
where
    DefaultAllocator: Alloc<D>,
{
    demo_dir: Vector<D>,
    new_dir: Vector<D>,
    plane: Vector<D>,
}

impl<D: Dim> LawWork<D>
where
    DefaultAllocator: Alloc<D>,
{
    /// Work vectors for dimension `d`.
    pub fn new(d: D) -> Self {
        let z = crate::linalg::zeros(d);
        LawWork {
            demo_dir: z.clone(),
            new_dir: z.clone(),
            plane: z,
        }
    }
}

/// One of the laws of math.md §3–4, fixed at the start of an execution, in the form
/// `τż = α_z(β_z(goal − y) − z) + m F(x) + x b`.
///
/// Orientation is written in error coordinates `y = e_Q` with `goal = 0`: then
/// `α_z(β_z(0 − e_Q) − z) = −α_z(β_z e_Q + z)` is the table's first term (see ARCHITECTURE.md).
#[derive(Clone, Debug, PartialEq)]
pub struct Law<D: Dim>
where
    DefaultAllocator: Alloc<D>,
{
    /// The attractor `g` (position) or `0` (orientation).
    pub goal: Vector<D>,
    /// `diag(g − y₀)`, `α_zβ_z I` or `s_g R_g` (orientation: `diag(e_Q,0)`, `α_zβ_z I`, `s_g R_g`).
    pub m: Matrix<D>,
    /// `bio`: `−α_zβ_z(g − y₀)` (orientation `α_zβ_z e_Q,0`); zero otherwise.
    pub b: Vector<D>,
    /// The `z₀` map of math.md §7 (`s_gR_g`, `S_g`, `I`).
    pub z0_map: Matrix<D>,
}

impl<D: Dim> Law<D>
where
    DefaultAllocator: Alloc<D>,
{
    /// A law of dimension `d` with every value 0 (filled by [`Formulation::law_into`]).
    pub fn zeros(d: D) -> Self {
        let z = Matrix::<D>::zeros_generic(d, d);
        Law {
            goal: crate::linalg::zeros(d),
            m: z.clone(),
            b: crate::linalg::zeros(d),
            z0_map: z,
        }
    }

    /// The right-hand side `τż` into `out` for state `(y, z)` and forcing value `f = F(x)`.
    /// Allocation-free.
    #[inline]
    pub fn rhs_into(
        &self,
        gains: Gains,
        y: &Vector<D>,
        z: &Vector<D>,
        f: &Vector<D>,
        x: f64,
        out: &mut Vector<D>,
    ) {
        out.gemv(1.0, &self.m, f, 0.0);
        let (az, bz) = (gains.alpha_z, gains.beta_z);
        for i in 0..out.len() {
            out[i] = ((self.goal[i] - y[i]) * bz - z[i]) * az + out[i] + self.b[i] * x;
        }
    }
}

/// Checks an execution's `‖new‖` against the demo's for `global` (math.md §7).
pub fn check_global_execution(new_norm: f64, demo_norm: f64, what: &str) -> Result<()> {
    if new_norm <= GLOBAL_REFUSE_REL * demo_norm {
        return Err(DmpError::DegenerateExecution(format!(
            "formulation 'global' cannot execute this {what} motion: the new goal equals the new \
             start (distance {new_norm:e}), so s_g = 0 and the direction n that R_g targets is \
             undefined (eq. 13); choose a goal different from the start"
        )));
    }
    Ok(())
}
