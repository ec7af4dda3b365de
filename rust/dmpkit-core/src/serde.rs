//! The versioned model format: a JSON document that any language can read (FORMAT.md at the
//! repository root documents it field by field). Floats are written in their shortest
//! round-trip form, so a loaded model reproduces rollouts bit for bit.

use ::serde::{Deserialize, Serialize};
use nalgebra::Vector3;

use crate::basis::Basis;
use crate::error::{show, show_text, DmpError, Result};
use crate::formulation::{Formulation, TrainMethod};
use crate::orientation::{OrientationDmp, OrientationFit};
use crate::position::{PositionDmp, PositionFit};
use crate::so3::Quat;
use crate::system::{DmpConfig, Trained};
use crate::CartesianDmp;

/// The `format` field of every model file.
pub const FORMAT_NAME: &str = "dmpkit-model";
/// The version this build writes and reads.
pub const FORMAT_VERSION: u32 = 1;

/// Stored kernel centres and widths must equal the ones the parameters give to this relative
/// tolerance (both backends compute them with `exp`, which may differ in the last bits).
const STORED_KERNEL_RTOL: f64 = 1e-9;

/// The constructor parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParamsDoc {
    pub n_kernels: usize,
    pub alpha_z: f64,
    pub beta_z: f64,
    pub alpha_x: f64,
    pub formulation: String,
    pub train: String,
    pub ridge: f64,
    pub kernel_width: f64,
}

/// One fitted part (position, or orientation in error coordinates).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PartDoc {
    /// `(N, 3)` kernel weights.
    pub weights: Vec<[f64; 3]>,
    /// `(N,)` kernel centres.
    pub centers: Vec<f64>,
    /// `(N,)` kernel inverse widths.
    pub widths: Vec<f64>,
    pub tau_demo: f64,
    pub duration_demo: f64,
    /// Position: `y₀,d` (3); orientation: `Q₀,d` (4, w x y z).
    pub start: Vec<f64>,
    /// Position: `g_d` (3); orientation: `Q_g,d` (4).
    pub goal: Vec<f64>,
    /// `ẏ_d(t₀)` or `ė_d(t₀)` (3).
    pub initial_velocity: [f64; 3],
    /// Demo plane normal (3) or null.
    pub plane_normal: Option<[f64; 3]>,
    /// Orientation only: `e_Q,0,d` (3).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub initial_error: Option<[f64; 3]>,
}

/// A whole model file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelDoc {
    pub format: String,
    pub version: u32,
    /// `"position"`, `"orientation"` or `"cartesian"`.
    pub kind: String,
    pub params: ParamsDoc,
    /// Null when the model was saved unfitted.
    pub position: Option<PartDoc>,
    pub orientation: Option<PartDoc>,
}

/// A model of any kind, as read from a file.
#[derive(Clone, Debug)]
pub enum Model {
    Position(PositionDmp),
    Orientation(OrientationDmp),
    Cartesian(CartesianDmp),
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

fn part_doc(s: &Trained, start: Vec<f64>, goal: Vec<f64>, e0: Option<Vector3<f64>>) -> PartDoc {
    PartDoc {
        weights: s.weights.iter().map(|w| [w.x, w.y, w.z]).collect(),
        centers: s.basis.centers.clone(),
        widths: s.basis.widths.clone(),
        tau_demo: s.tau_demo,
        duration_demo: s.duration_demo,
        start,
        goal,
        initial_velocity: s.initial_velocity.into(),
        plane_normal: s.plane_normal.map(Into::into),
        initial_error: e0.map(Into::into),
    }
}

fn position_part(d: &PositionDmp) -> Option<PartDoc> {
    d.fitted().map(|f| {
        part_doc(
            &f.sys,
            f.start.as_slice().to_vec(),
            f.goal.as_slice().to_vec(),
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

/// The document of a model.
pub fn to_doc(model: &Model) -> ModelDoc {
    let (kind, cfg, position, orientation) = match model {
        Model::Position(d) => ("position", d.config(), position_part(d), None),
        Model::Orientation(d) => ("orientation", d.config(), None, orientation_part(d)),
        Model::Cartesian(d) => (
            "cartesian",
            d.position.config(),
            position_part(&d.position),
            orientation_part(&d.orientation),
        ),
    };
    ModelDoc {
        format: FORMAT_NAME.into(),
        version: FORMAT_VERSION,
        kind: kind.into(),
        params: params_doc(cfg),
        position,
        orientation,
    }
}

/// The model as a JSON string (shortest round-trip floats: bit-exact when read back).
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

fn vec3(v: [f64; 3], what: &str) -> Result<Vector3<f64>> {
    finite(&v, what)?;
    Ok(Vector3::from(v))
}

fn trained(cfg: &DmpConfig, p: &PartDoc, what: &str) -> Result<Trained> {
    let n = cfg.n_kernels;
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
    for w in &p.weights {
        finite(w, &format!("{what}.weights"))?;
    }
    for (name, v) in [("tau_demo", p.tau_demo), ("duration_demo", p.duration_demo)] {
        if !(v.is_finite() && v > 0.0) {
            return Err(corrupt(format!(
                "{what}.{name} must be a finite number > 0, got {v}"
            )));
        }
    }
    if p.widths.iter().any(|&h| h <= 0.0) || p.centers.windows(2).any(|c| c[1] >= c[0]) {
        return Err(corrupt(format!(
            "{what}: kernel widths must be > 0 and centres strictly decreasing"
        )));
    }
    // The kernels are a function of the parameters and the demo's T_d/τ_d (SPEC 2): a file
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
    let weights: Vec<Vector3<f64>> = p.weights.iter().map(|w| Vector3::from(*w)).collect();
    if let Some(j) = crate::system::overflowing_weight_column(&weights) {
        return Err(corrupt(format!(
            "{what}.weights: column {j} sums to more than the floating-point range"
        )));
    }
    if let Some(n) = p.plane_normal {
        let len = Vector3::from(n).norm();
        if (len - 1.0).abs() > 1e-9 {
            return Err(corrupt(format!(
                "{what}.plane_normal must be a unit vector, its norm is {}",
                show(len)
            )));
        }
    }
    Ok(Trained {
        formulation: cfg.formulation,
        basis: Basis {
            centers: p.centers.clone(),
            widths: p.widths.clone(),
        },
        weights: p.weights.iter().map(|w| Vector3::from(*w)).collect(),
        gains: cfg.gains,
        alpha_x: cfg.alpha_x,
        tau_demo: p.tau_demo,
        duration_demo: p.duration_demo,
        initial_velocity: vec3(p.initial_velocity, &format!("{what}.initial_velocity"))?,
        plane_normal: p
            .plane_normal
            .map(|n| vec3(n, &format!("{what}.plane_normal")))
            .transpose()?,
    })
}

fn fixed<const N: usize>(v: &[f64], what: &str) -> Result<[f64; N]> {
    let a: [f64; N] = v
        .try_into()
        .map_err(|_| corrupt(format!("{what} must have {N} numbers, got {}", v.len())))?;
    finite(&a, what)?;
    Ok(a)
}

/// A stored quaternion: kept bit for bit when it is unit to round-off (as saved), so loading
/// and saving again gives the same file; normalised (and checked) otherwise.
fn stored_unit(a: [f64; 4], what: &'static str) -> Result<Quat> {
    let q = Quat::from_array(a);
    if (q.norm() - 1.0).abs() <= 1e-12 {
        Ok(q)
    } else {
        Quat::checked_unit(a, what)
    }
}

fn position_fit(cfg: &DmpConfig, p: &PartDoc) -> Result<PositionFit> {
    Ok(PositionFit {
        sys: trained(cfg, p, "position")?,
        start: Vector3::from(fixed::<3>(&p.start, "position.start")?),
        goal: Vector3::from(fixed::<3>(&p.goal, "position.goal")?),
    })
}

fn orientation_fit(cfg: &DmpConfig, p: &PartDoc) -> Result<OrientationFit> {
    let e0 = p
        .initial_error
        .ok_or_else(|| corrupt("orientation.initial_error is missing".into()))?;
    Ok(OrientationFit {
        sys: trained(cfg, p, "orientation")?,
        start: stored_unit(
            fixed::<4>(&p.start, "orientation.start")?,
            "orientation.start",
        )?,
        goal: stored_unit(fixed::<4>(&p.goal, "orientation.goal")?, "orientation.goal")?,
        initial_error: vec3(e0, "orientation.initial_error")?,
    })
}

/// Rebuilds a model from its document, checking everything.
pub fn from_doc(doc: &ModelDoc) -> Result<Model> {
    if doc.format != FORMAT_NAME {
        return Err(corrupt(format!(
            "format is {}, expected {FORMAT_NAME:?}: not a dmpkit model file",
            show_text(&doc.format)
        )));
    }
    if doc.version != FORMAT_VERSION {
        return Err(corrupt(format!(
            "version {} is not supported by this dmpkit (it reads version {FORMAT_VERSION}); \
             upgrade dmpkit or re-save the model with the version that wrote it",
            doc.version
        )));
    }
    let p = &doc.params;
    let cfg = DmpConfig::new(
        p.n_kernels,
        p.alpha_z,
        p.beta_z,
        p.alpha_x,
        Formulation::parse(&p.formulation)?,
        TrainMethod::parse(&p.train)?,
        p.ridge,
        p.kernel_width,
    )?;
    let pos = doc
        .position
        .as_ref()
        .map(|d| position_fit(&cfg, d))
        .transpose()?;
    let ori = doc
        .orientation
        .as_ref()
        .map(|d| orientation_fit(&cfg, d))
        .transpose()?;
    let pdmp = |f: Option<PositionFit>| match f {
        Some(f) => PositionDmp::from_fit(cfg, f),
        None => PositionDmp::new(cfg),
    };
    let odmp = |f: Option<OrientationFit>| match f {
        Some(f) => OrientationDmp::from_fit(cfg, f),
        None => OrientationDmp::new(cfg),
    };
    if let (Some(a), Some(b)) = (&doc.position, &doc.orientation) {
        check_parts_agree(a, b)?;
    }
    match doc.kind.as_str() {
        "position" if doc.orientation.is_none() => Ok(Model::Position(pdmp(pos))),
        "orientation" if doc.position.is_none() => Ok(Model::Orientation(odmp(ori))),
        "cartesian" if pos.is_some() == ori.is_some() => Ok(Model::Cartesian(CartesianDmp {
            position: pdmp(pos),
            orientation: odmp(ori),
        })),
        k => Err(corrupt(format!(
            "kind {} with these parts is not a model: expected \"position\" (position part \
             only), \"orientation\" (orientation part only) or \"cartesian\" (both or neither)",
            show_text(k)
        ))),
    }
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

/// Reads a model from JSON text (a leading UTF-8 byte-order mark is skipped).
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

    fn demo() -> (Vec<f64>, Vec<Vector3<f64>>, Vec<[f64; 4]>) {
        let t: Vec<f64> = (0..301).map(|k| k as f64 * 0.004).collect();
        let y = t
            .iter()
            .map(|&s| Vector3::new(s, (3.0 * s).sin() * 0.2 + 0.3 * s, 0.5 * s * s))
            .collect();
        let q = t
            .iter()
            .map(|&s| crate::so3::quat_exp(Vector3::new(0.4 * s, -0.3 * s, 0.2 * s)).to_array())
            .collect();
        (t, y, q)
    }

    #[test]
    fn round_trip_is_bit_exact() {
        let (t, y, q) = demo();
        let cfg = DmpConfig::new(
            20,
            40.0,
            10.0,
            4.61,
            Formulation::Global,
            TrainMethod::Lwr,
            0.0,
            1.0,
        )
        .unwrap();
        let mut c = CartesianDmp::new(cfg);
        c.fit(&t, &y, &q, None, None, None).unwrap();
        let text = to_json(&Model::Cartesian(c.clone())).unwrap();
        let Model::Cartesian(back) = from_json(&text).unwrap() else {
            panic!("kind changed")
        };
        let (s, g) = (Vector3::new(0.1, 0.2, 0.3), Vector3::new(1.0, -0.5, 0.2));
        let (a, b) = ([1.0, 0.0, 0.0, 0.0], [0.8, 0.0, 0.6, 0.0]);
        let o = ExecOptions::default();
        assert_eq!(
            c.rollout(&s, &g, a, b, 0.004, None, &o, &o.rotation)
                .unwrap(),
            back.rollout(&s, &g, a, b, 0.004, None, &o, &o.rotation)
                .unwrap()
        );
    }

    #[test]
    fn unknown_version_and_corruption_are_clear_errors() {
        let cfg = DmpConfig::new(
            5,
            40.0,
            10.0,
            4.61,
            Formulation::Bio,
            TrainMethod::Lwr,
            0.0,
            1.0,
        )
        .unwrap();
        let text = to_json(&Model::Position(PositionDmp::new(cfg))).unwrap();
        let v2 = text.replace("\"version\": 1", "\"version\": 2");
        assert!(from_json(&v2)
            .unwrap_err()
            .to_string()
            .contains("version 2"));
        assert!(from_json(&text[..text.len() / 2]).is_err());
        assert!(from_json("{}").is_err());
        let wrong = text.replace("\"bio\"", "\"nope\"");
        assert!(from_json(&wrong).is_err());
    }
}
