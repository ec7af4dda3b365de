//! The versioned model format: a JSON document that any language can read (FORMAT.md at the
//! repository root documents it field by field). Floats are written in their shortest
//! round-trip form, so a loaded model reproduces rollouts bit for bit. This build writes
//! version 2 and reads versions 1 and 2.

use std::sync::Arc;

use ::serde::{Deserialize, Serialize};
use nalgebra::{Dim, Dyn, Vector3, U3};

use crate::basis::Basis;
use crate::cartesian::CartesianDmp;
use crate::config::DmpConfig;
use crate::display::{show, show_text};
use crate::error::{DmpError, Result};
use crate::formulation::{Formulation, Quantity};
use crate::linalg::{columns_from, vector_from, Alloc, DefaultAllocator, Vector};
use crate::named::TrainMethod;
use crate::orientation::{OrientationDmp, OrientationFit};
use crate::point::{Dmp, DynDmp, PointFit, PositionDmp};
use crate::so3::Quat;
use crate::system::{overflowing_weight_column, FittedSystem};

/// The `format` field of every model file.
pub const FORMAT_NAME: &str = "dmpkit-model";
/// The version this build writes (it reads every version up to this one).
pub const FORMAT_VERSION: u32 = 2;

/// Stored kernel centres and widths must equal the ones the parameters give to this relative
/// tolerance (both backends compute them with `exp`, which may differ in the last bits).
const STORED_KERNEL_RTOL: f64 = 1e-9;

/// The constructor parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParamsDoc {
    /// N.
    pub n_kernels: usize,
    /// α_z.
    pub alpha_z: f64,
    /// β_z.
    pub beta_z: f64,
    /// α_x.
    pub alpha_x: f64,
    /// `"original"`, `"bio"` or `"global"`.
    pub formulation: String,
    /// `"lwr"` or `"ls"`.
    pub train: String,
    /// λ.
    pub ridge: f64,
    /// κ.
    pub kernel_width: f64,
}

/// One fitted part (a point system, or orientation in error coordinates).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PartDoc {
    /// `(N, D)` kernel weights.
    pub weights: Vec<Vec<f64>>,
    /// `(N,)` kernel centres.
    pub centers: Vec<f64>,
    /// `(N,)` kernel inverse widths.
    pub widths: Vec<f64>,
    /// τ_d.
    pub tau_demo: f64,
    /// T_d.
    pub duration_demo: f64,
    /// Point: `y₀,d` (D); orientation: `Q₀,d` (4, w x y z).
    pub start: Vec<f64>,
    /// Point: `g_d` (D); orientation: `Q_g,d` (4).
    pub goal: Vec<f64>,
    /// `ẏ_d(t₀)` (D) or `ė_d(t₀)` (3).
    pub initial_velocity: Vec<f64>,
    /// Demo plane normal (3) or null (always null unless D = 3).
    pub plane_normal: Option<[f64; 3]>,
    /// Orientation only: `e_Q,0,d` (3).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub initial_error: Option<[f64; 3]>,
}

/// A whole model file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelDoc {
    /// Always `"dmpkit-model"`.
    pub format: String,
    /// 1 or 2.
    pub version: u32,
    /// `"position"`, `"orientation"`, `"cartesian"` or (version 2) `"dmp"`.
    pub kind: String,
    /// Version 2: the dimension D of the point part (3 for position and Cartesian models,
    /// 3 for orientation, which lives in rotation-vector space).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub n_dims: Option<usize>,
    /// The constructor parameters.
    pub params: ParamsDoc,
    /// The position part; null when the model was saved unfitted.
    pub position: Option<PartDoc>,
    /// The orientation part; null when unfitted.
    pub orientation: Option<PartDoc>,
    /// Version 2, kind `"dmp"`: the part of a DMP of any dimension; null when unfitted.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dmp: Option<PartDoc>,
}

/// A model of any kind, as read from a file.
#[derive(Clone, Debug)]
pub enum Model {
    /// A [`PositionDmp`].
    Position(PositionDmp),
    /// An [`OrientationDmp`].
    Orientation(OrientationDmp),
    /// A [`CartesianDmp`].
    Cartesian(CartesianDmp),
    /// A DMP of any dimension; its dimension is fixed when it is fitted.
    Dmp(DynDmp),
}

fn corrupt(what: String) -> DmpError {
    DmpError::InvalidInput {
        name: "model file",
        reason: what,
    }
}

fn params_doc(c: &DmpConfig) -> ParamsDoc {
    ParamsDoc {
        n_kernels: c.n_kernels,
        alpha_z: c.gains.alpha_z,
        beta_z: c.gains.beta_z,
        alpha_x: c.alpha_x,
        formulation: c.formulation.name().into(),
        train: c.train.name().into(),
        ridge: c.ridge,
        kernel_width: c.kernel_width,
    }
}

fn part_doc<D: Dim>(
    s: &FittedSystem<D>,
    start: Vec<f64>,
    goal: Vec<f64>,
    e0: Option<Vector3<f64>>,
) -> PartDoc
where
    DefaultAllocator: Alloc<D>,
{
    PartDoc {
        weights: s
            .weights
            .column_iter()
            .map(|w| w.iter().copied().collect())
            .collect(),
        centers: s.basis.centers.clone(),
        widths: s.basis.widths.clone(),
        tau_demo: s.tau_demo,
        duration_demo: s.duration_demo,
        start,
        goal,
        initial_velocity: s.initial_velocity.iter().copied().collect(),
        plane_normal: s.plane_normal.map(Into::into),
        initial_error: e0.map(Into::into),
    }
}

fn point_part<D: Dim>(f: Option<&PointFit<D>>) -> Option<PartDoc>
where
    DefaultAllocator: Alloc<D>,
{
    f.map(|f| {
        part_doc(
            &f.sys,
            f.start.iter().copied().collect(),
            f.goal.iter().copied().collect(),
            None,
        )
    })
}

fn orientation_part(d: &OrientationDmp) -> Option<PartDoc> {
    d.fitted().map(|f| {
        part_doc(
            &f.sys,
            f.start.to_array().to_vec(),
            f.goal.to_array().to_vec(),
            Some(f.initial_error),
        )
    })
}

/// The document of a model (the current version).
pub fn to_doc(model: &Model) -> ModelDoc {
    let mut doc = ModelDoc {
        format: FORMAT_NAME.into(),
        version: FORMAT_VERSION,
        kind: String::new(),
        n_dims: Some(3),
        params: params_doc(&DmpConfig::default()),
        position: None,
        orientation: None,
        dmp: None,
    };
    match model {
        Model::Position(d) => {
            doc.kind = "position".into();
            doc.params = params_doc(d.config());
            doc.position = point_part(d.fitted());
        }
        Model::Orientation(d) => {
            doc.kind = "orientation".into();
            doc.params = params_doc(d.config());
            doc.orientation = orientation_part(d);
        }
        Model::Cartesian(d) => {
            doc.kind = "cartesian".into();
            doc.params = params_doc(d.position.config());
            doc.position = point_part(d.position.fitted());
            doc.orientation = orientation_part(&d.orientation);
        }
        Model::Dmp(d) => {
            doc.kind = "dmp".into();
            doc.params = params_doc(d.config());
            // an unfitted DMP has no dimension yet
            doc.n_dims = d.dims();
            doc.dmp = point_part(d.fitted());
        }
    }
    doc
}

/// The model as JSON text (shortest round-trip floats: bit-exact when read back).
///
/// # Errors
/// Never for a model of this crate (serialisation of finite numbers cannot fail).
pub fn to_json(model: &Model) -> Result<String> {
    serde_json::to_string_pretty(&to_doc(model))
        .map_err(|e| corrupt(format!("cannot serialise the model: {e}")))
}

fn finite(v: &[f64], what: &str) -> Result<()> {
    if v.iter().all(|c| c.is_finite()) {
        Ok(())
    } else {
        Err(corrupt(format!("{what} contains a non-finite number")))
    }
}

/// `v` checked to have `n` finite numbers.
fn sized<'a>(v: &'a [f64], n: usize, what: &str) -> Result<&'a [f64]> {
    if v.len() != n {
        return Err(corrupt(format!(
            "{what} must have {n} numbers, got {}",
            v.len()
        )));
    }
    finite(v, what)?;
    Ok(v)
}

/// The fitted system a part describes, checked; `quantity` and the demonstration's
/// start-to-goal vector `delta` come from the part's start and goal (orientation: its initial
/// error).
fn fitted_system<D: Dim>(
    cfg: &DmpConfig,
    p: &PartDoc,
    what: &str,
    quantity: Quantity,
    delta: Vector<D>,
) -> Result<FittedSystem<D>>
where
    DefaultAllocator: Alloc<D>,
{
    let n = cfg.n_kernels;
    let d = delta.shape_generic().0;
    if p.weights.len() != n || p.centers.len() != n || p.widths.len() != n {
        return Err(corrupt(format!(
            "{what}: params.n_kernels = {n} but weights/centers/widths have {}/{}/{} entries",
            p.weights.len(),
            p.centers.len(),
            p.widths.len()
        )));
    }
    finite(&p.centers, &format!("{what}.centers"))?;
    finite(&p.widths, &format!("{what}.widths"))?;
    let mut flat = crate::memory::with_capacity(n * d.value())?;
    for (i, w) in p.weights.iter().enumerate() {
        flat.extend_from_slice(sized(w, d.value(), &format!("{what}.weights[{i}]"))?);
    }
    for (name, v) in [("tau_demo", p.tau_demo), ("duration_demo", p.duration_demo)] {
        if !(v.is_finite() && v > 0.0) {
            return Err(corrupt(format!(
                "{what}.{name} must be a finite number > 0, got {}",
                show(v)
            )));
        }
    }
    if p.widths.iter().any(|&h| h <= 0.0) || p.centers.windows(2).any(|c| c[1] >= c[0]) {
        return Err(corrupt(format!(
            "{what}: kernel widths must be > 0 and centres strictly decreasing"
        )));
    }
    // The kernels are a function of the parameters and the demo's T_d/τ_d (math.md §2): a file
    // whose kernels are not those is not a model this library wrote, and its values need not
    // stay finite in use (centres outside (0, 1], widths unrelated to the spacing).
    let expected = Basis::new(
        n,
        cfg.alpha_x,
        p.duration_demo / p.tau_demo,
        cfg.kernel_width,
    );
    let off = |a: &[f64], b: &[f64]| {
        a.iter()
            .zip(b)
            .position(|(x, y)| (x - y).abs() > STORED_KERNEL_RTOL * y.abs())
    };
    if let Some(i) = off(&p.centers, &expected.centers) {
        return Err(corrupt(format!(
            "{what}.centers[{i}] = {} is not the centre {} that alpha_x, tau_demo and \
             duration_demo give",
            show(p.centers[i]),
            show(expected.centers[i])
        )));
    }
    if let Some(i) = off(&p.widths, &expected.widths) {
        return Err(corrupt(format!(
            "{what}.widths[{i}] = {} is not the width {} that the centres and kernel_width give",
            show(p.widths[i]),
            show(expected.widths[i])
        )));
    }
    let weights = columns_from(d, &flat);
    if let Some(j) = overflowing_weight_column(&weights) {
        return Err(corrupt(format!(
            "{what}.weights: column {j} sums to more than the floating-point range"
        )));
    }
    let plane_normal = match p.plane_normal {
        None => None,
        Some(_) if d.value() != 3 => {
            return Err(corrupt(format!(
                "{what}.plane_normal must be null: only 3-D models have a demonstration plane"
            )))
        }
        Some(a) => {
            finite(&a, &format!("{what}.plane_normal"))?;
            let v = Vector3::from(a);
            let len = v.norm();
            if (len - 1.0).abs() > 1e-9 {
                return Err(corrupt(format!(
                    "{what}.plane_normal must be a unit vector, its norm is {}",
                    show(len)
                )));
            }
            Some(v)
        }
    };
    let v0 = sized(
        &p.initial_velocity,
        d.value(),
        &format!("{what}.initial_velocity"),
    )?;
    Ok(FittedSystem {
        formulation: cfg.formulation,
        quantity,
        demo_delta: delta,
        basis: Basis {
            centers: p.centers.clone(),
            widths: p.widths.clone(),
        },
        weights,
        gains: cfg.gains,
        alpha_x: cfg.alpha_x,
        tau_demo: p.tau_demo,
        duration_demo: p.duration_demo,
        initial_velocity: vector_from(d, v0),
        plane_normal,
    })
}

/// A stored quaternion: kept bit for bit when it is unit to round-off (as saved), so loading
/// and saving again gives the same file; normalised (and checked) otherwise.
fn stored_unit(v: &[f64], what: &'static str) -> Result<Quat> {
    let a: [f64; 4] = sized(v, 4, what)?
        .try_into()
        .map_err(|_| corrupt(format!("{what} must have 4 numbers")))?;
    let q = Quat::from_array(a);
    if (q.norm() - 1.0).abs() <= 1e-12 {
        Ok(q)
    } else {
        Quat::checked_unit(a, what)
    }
}

fn point_fit<D: Dim>(cfg: &DmpConfig, p: &PartDoc, d: D, what: &str) -> Result<PointFit<D>>
where
    DefaultAllocator: Alloc<D>,
{
    let start = vector_from(d, sized(&p.start, d.value(), &format!("{what}.start"))?);
    let goal = vector_from(d, sized(&p.goal, d.value(), &format!("{what}.goal"))?);
    let delta = &goal - &start;
    let quantity = crate::point::quantity::<D>();
    Ok(PointFit {
        sys: Arc::new(fitted_system(cfg, p, what, quantity, delta)?),
        start,
        goal,
    })
}

fn orientation_fit(cfg: &DmpConfig, p: &PartDoc) -> Result<OrientationFit> {
    let e0 = p
        .initial_error
        .ok_or_else(|| corrupt("orientation.initial_error is missing".into()))?;
    finite(&e0, "orientation.initial_error")?;
    let delta = Vector3::from(e0);
    Ok(OrientationFit {
        sys: Arc::new(fitted_system(
            cfg,
            p,
            "orientation",
            Quantity::Orientation,
            delta,
        )?),
        start: stored_unit(&p.start, "orientation.start")?,
        goal: stored_unit(&p.goal, "orientation.goal")?,
        initial_error: Vector3::from(e0),
    })
}

/// The two parts of a Cartesian model share one phase, one τ and one time grid: the same
/// kernels and demo timing, bit for bit (both are computed from the same demonstration).
fn check_parts_agree(a: &PartDoc, b: &PartDoc) -> Result<()> {
    let same = |x: &[f64], y: &[f64]| x.len() == y.len() && x.iter().zip(y).all(|(p, q)| p == q);
    let checks = [
        ("tau_demo", a.tau_demo == b.tau_demo),
        ("duration_demo", a.duration_demo == b.duration_demo),
        ("centers", same(&a.centers, &b.centers)),
        ("widths", same(&a.widths, &b.widths)),
    ];
    match checks.iter().find(|(_, ok)| !ok) {
        None => Ok(()),
        Some((field, _)) => Err(corrupt(format!(
            "position.{field} and orientation.{field} differ: the two parts of a Cartesian model \
             share one phase and time grid, so this file was not written by dmpkit or was edited"
        ))),
    }
}

/// Rebuilds a model from its document (version 1 or 2), checking everything.
///
/// # Errors
/// [`DmpError::InvalidInput`] naming the field that is missing, malformed or inconsistent.
pub fn from_doc(doc: &ModelDoc) -> Result<Model> {
    if doc.format != FORMAT_NAME {
        return Err(corrupt(format!(
            "format is {}, expected {FORMAT_NAME:?}: not a dmpkit model file",
            show_text(&doc.format)
        )));
    }
    if !(1..=FORMAT_VERSION).contains(&doc.version) {
        return Err(corrupt(format!(
            "version {} is not supported by this dmpkit (it reads versions 1 to \
             {FORMAT_VERSION}); upgrade dmpkit or re-save the model with the version that wrote \
             it",
            doc.version
        )));
    }
    if doc.version == 1 && (doc.n_dims.is_some() || doc.dmp.is_some() || doc.kind == "dmp") {
        return Err(corrupt(
            "a version 1 file has no n_dims, dmp part or kind \"dmp\" (they came with version \
             2)"
            .into(),
        ));
    }
    let p = &doc.params;
    let cfg = DmpConfig::builder()
        .n_kernels(p.n_kernels)
        .gains(p.alpha_z, p.beta_z)
        .alpha_x(p.alpha_x)
        .formulation(Formulation::parse(&p.formulation)?)
        .train(TrainMethod::parse(&p.train)?)
        .ridge(p.ridge)
        .kernel_width(p.kernel_width)
        .build()?;
    if doc.kind == "dmp" {
        if doc.position.is_some() || doc.orientation.is_some() {
            return Err(corrupt(
                "kind \"dmp\" keeps its part in \"dmp\"; \"position\" and \"orientation\" must \
                 be null"
                    .into(),
            ));
        }
        return Ok(Model::Dmp(match (&doc.dmp, doc.n_dims) {
            (None, None) => Dmp::new(cfg),
            (Some(part), Some(d)) if d >= 1 => {
                Dmp::from_fit(cfg, point_fit(&cfg, part, Dyn(d), "dmp")?)
            }
            (Some(_), _) => {
                return Err(corrupt(
                    "a fitted \"dmp\" model needs n_dims >= 1 (its dimension)".into(),
                ))
            }
            (None, Some(_)) => {
                return Err(corrupt(
                    "an unfitted \"dmp\" model has no dimension yet: n_dims must be absent".into(),
                ))
            }
        }));
    }
    if doc.dmp.is_some() {
        return Err(corrupt(format!(
            "kind {} has no \"dmp\" part",
            show_text(&doc.kind)
        )));
    }
    if let Some(d) = doc.n_dims.filter(|&d| d != 3) {
        return Err(corrupt(format!(
            "kind {} is 3-D, but n_dims = {d}",
            show_text(&doc.kind)
        )));
    }
    let pos = doc
        .position
        .as_ref()
        .map(|d| point_fit(&cfg, d, U3, "position"))
        .transpose()?;
    let ori = doc
        .orientation
        .as_ref()
        .map(|d| orientation_fit(&cfg, d))
        .transpose()?;
    if let (Some(a), Some(b)) = (&doc.position, &doc.orientation) {
        check_parts_agree(a, b)?;
    }
    let pdmp = |f: Option<PointFit<U3>>| match f {
        Some(f) => PositionDmp::from_fit(cfg, f),
        None => PositionDmp::new(cfg),
    };
    let odmp = |f: Option<OrientationFit>| match f {
        Some(f) => OrientationDmp::from_fit(cfg, f),
        None => OrientationDmp::new(cfg),
    };
    match doc.kind.as_str() {
        "position" if doc.orientation.is_none() => Ok(Model::Position(pdmp(pos))),
        "orientation" if doc.position.is_none() => Ok(Model::Orientation(odmp(ori))),
        "cartesian" if pos.is_some() == ori.is_some() => Ok(Model::Cartesian(CartesianDmp {
            position: pdmp(pos),
            orientation: odmp(ori),
        })),
        k => Err(corrupt(format!(
            "kind {} with these parts is not a model: expected \"position\" (position part \
             only), \"orientation\" (orientation part only), \"cartesian\" (both or neither) or \
             \"dmp\"",
            show_text(k)
        ))),
    }
}

/// Reads a model from JSON text (a leading UTF-8 byte-order mark is skipped).
///
/// # Errors
/// Text that is not a model file of a version this build reads (see [`from_doc`]).
pub fn from_json(text: &str) -> Result<Model> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let doc: ModelDoc = serde_json::from_str(text).map_err(|e| {
        corrupt(format!(
            "not a valid dmpkit model file: {}",
            cut(&e.to_string())
        ))
    })?;
    from_doc(&doc)
}

/// A parser message cut to a readable length (it may quote a huge field name or value).
fn cut(msg: &str) -> String {
    const MAX: usize = 240;
    if msg.chars().count() <= MAX {
        msg.to_string()
    } else {
        let head: String = msg.chars().take(MAX).collect();
        format!("{head}...")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ExecOptions;

    fn demo() -> (Vec<f64>, Vec<f64>, Vec<[f64; 4]>) {
        let t: Vec<f64> = (0..301).map(|k| k as f64 * 0.004).collect();
        let y = t
            .iter()
            .flat_map(|&s| [s, (3.0 * s).sin() * 0.2 + 0.3 * s, 0.5 * s * s])
            .collect();
        let q = t
            .iter()
            .map(|&s| crate::so3::quat_exp(Vector3::new(0.4 * s, -0.3 * s, 0.2 * s)).to_array())
            .collect();
        (t, y, q)
    }

    fn cfg(f: Formulation) -> DmpConfig {
        DmpConfig::builder()
            .n_kernels(20)
            .gains(40.0, 10.0)
            .formulation(f)
            .build()
            .unwrap()
    }

    #[test]
    fn round_trip_is_bit_exact() {
        let (t, y, q) = demo();
        let mut c = CartesianDmp::new(cfg(Formulation::Global));
        c.fit(&t, &y, &q, None, None, None).unwrap();
        let text = to_json(&Model::Cartesian(c.clone())).unwrap();
        let Model::Cartesian(back) = from_json(&text).unwrap() else {
            panic!("kind changed")
        };
        let (s, g) = ([0.1, 0.2, 0.3], [1.0, -0.5, 0.2]);
        let (a, b) = ([1.0, 0.0, 0.0, 0.0], [0.8, 0.0, 0.6, 0.0]);
        let o = ExecOptions {
            dt: 0.004,
            ..ExecOptions::default()
        };
        assert_eq!(
            c.rollout(&s, &g, a, b, &o).unwrap(),
            back.rollout(&s, &g, a, b, &o).unwrap()
        );
    }

    #[test]
    fn any_dimension_round_trips_and_unfitted_has_no_dimension() {
        let (t, _, _) = demo();
        let y: Vec<f64> = t
            .iter()
            .flat_map(|&s| [s, -s, s * s, (2.0 * s).sin(), 0.5 * s])
            .collect();
        let mut d = DynDmp::new(cfg(Formulation::Bio));
        let text = to_json(&Model::Dmp(d.clone())).unwrap();
        assert!(!text.contains("n_dims"));
        assert!(matches!(from_json(&text).unwrap(), Model::Dmp(m) if m.dims().is_none()));
        d.fit(&t, &y, None, None, None).unwrap();
        let text = to_json(&Model::Dmp(d.clone())).unwrap();
        assert!(text.contains("\"n_dims\": 5"));
        let Model::Dmp(back) = from_json(&text).unwrap() else {
            panic!("kind changed")
        };
        assert_eq!(to_json(&Model::Dmp(back)).unwrap(), text);
    }

    #[test]
    fn unknown_version_and_corruption_are_clear_errors() {
        let text = to_json(&Model::Position(PositionDmp::new(cfg(Formulation::Bio)))).unwrap();
        let v9 = text.replace("\"version\": 2", "\"version\": 9");
        assert!(from_json(&v9)
            .unwrap_err()
            .to_string()
            .contains("version 9"));
        assert!(from_json(&text[..text.len() / 2]).is_err());
        assert!(from_json("{}").is_err());
        let wrong = text.replace("\"bio\"", "\"nope\"");
        assert!(from_json(&wrong).is_err());
        let v1_with_dims = text.replace("\"version\": 2", "\"version\": 1");
        assert!(from_json(&v1_with_dims)
            .unwrap_err()
            .to_string()
            .contains("version 1"));
    }
}
