//! The compiled CLIK loop of a DH arm (`dmpkit.clik.track`'s fast path): arrays in, arrays out.

use dmpkit_core::{ClikGains, DhArm, PoseReference};
use numpy::{PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;

use crate::convert::{out1, out2, slice1, slice2};
use crate::errors::{long_call, Res};

type Track<'py> = (
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray1<f64>>,
);

/// Tracks a sampled pose trajectory with a DH arm (math.md §9); returns `q`, `qdot` (K+1, n),
/// `pos` (K+1, 3), `quat` (K+1, 4) and the orientation error angles (K+1,).
#[pyfunction]
#[pyo3(signature = (dh, base, tool, q0, pos, vel, quat, omega, dt, kp, ko, damping, clip=None, clip_margin=0.0))]
#[allow(clippy::too_many_arguments)]
pub fn clik_track_dh<'py>(
    py: Python<'py>,
    dh: PyReadonlyArray2<'py, f64>,
    base: PyReadonlyArray2<'py, f64>,
    tool: PyReadonlyArray2<'py, f64>,
    q0: PyReadonlyArray1<'py, f64>,
    pos: PyReadonlyArray2<'py, f64>,
    vel: PyReadonlyArray2<'py, f64>,
    quat: PyReadonlyArray2<'py, f64>,
    omega: PyReadonlyArray2<'py, f64>,
    dt: f64,
    kp: f64,
    ko: f64,
    damping: f64,
    clip: Option<PyReadonlyArray1<'py, f64>>,
    clip_margin: f64,
) -> Res<Track<'py>> {
    // dh: one row per joint, (d, a, alpha, offset)
    let (table, n, _) = slice2(&dh, Some(4), "dh")?;
    let col = |j: usize| (0..n).map(|i| table[4 * i + j]).collect::<Vec<f64>>();
    let (b, _, _) = slice2(&base, Some(4), "base")?;
    let (t, _, _) = slice2(&tool, Some(4), "tool")?;
    let arm = DhArm::new(&col(0), &col(1), &col(2), &col(3), &b, &t)?;
    let q0 = slice1(&q0);
    let (p, _, _) = slice2(&pos, Some(3), "trajectory.pos")?;
    let (v, _, _) = slice2(&vel, Some(3), "trajectory.vel")?;
    let (q, _, _) = slice2(&quat, Some(4), "trajectory.quat")?;
    let (w, _, _) = slice2(&omega, Some(3), "trajectory.omega")?;
    let limits = clip.as_ref().map(slice1);
    let gains = ClikGains { kp, ko, damping };
    let out = long_call(py, || {
        let reference = PoseReference {
            pos: &p,
            vel: &v,
            quat: &q,
            omega: &w,
        };
        let clip = limits.as_deref().map(|l| (l, clip_margin));
        dmpkit_core::clik_track(&arm, &q0, &reference, dt, gains, clip)
    })?;
    Ok((
        out2(py, out.q, n)?,
        out2(py, out.qdot, n)?,
        out2(py, out.pos, 3)?,
        out2(py, out.quat, 4)?,
        out1(py, out.ori_error),
    ))
}
