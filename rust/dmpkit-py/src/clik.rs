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

/// A DH arm: its table `(n, 4)` (`d, a, alpha, offset` per joint) and the base and tool
/// transforms `(4, 4)`.
type ArmArg<'py> = (
    PyReadonlyArray2<'py, f64>,
    PyReadonlyArray2<'py, f64>,
    PyReadonlyArray2<'py, f64>,
);
/// A sampled pose trajectory: `pos`, `vel (K+1, 3)`, `quat (K+1, 4)`, `omega (K+1, 3)`.
type ReferenceArg<'py> = (
    PyReadonlyArray2<'py, f64>,
    PyReadonlyArray2<'py, f64>,
    PyReadonlyArray2<'py, f64>,
    PyReadonlyArray2<'py, f64>,
);

/// Tracks a sampled pose trajectory with a DH arm (math.md §9): `arm = (dh, base, tool)`,
/// `reference = (pos, vel, quat, omega)`, `gains = (kp, ko, damping)`, `clip = (speed limits
/// (n,), margin)` or None; returns `q`, `qdot` (K+1, n), `pos` (K+1, 3), `quat` (K+1, 4) and
/// the orientation error angles (K+1,).
#[pyfunction]
#[pyo3(signature = (arm, q0, reference, dt, gains, clip=None))]
pub fn clik_track_dh<'py>(
    arm: ArmArg<'py>,
    q0: PyReadonlyArray1<'py, f64>,
    reference: ReferenceArg<'py>,
    dt: f64,
    gains: (f64, f64, f64),
    clip: Option<(PyReadonlyArray1<'py, f64>, f64)>,
) -> Res<Track<'py>> {
    let py = q0.py();
    let (dh, base, tool) = arm;
    // dh: one row per joint, (d, a, alpha, offset)
    let (table, n, _) = slice2(&dh, Some(4), "dh", "n")?;
    let col = |j: usize| (0..n).map(|i| table[4 * i + j]).collect::<Vec<f64>>();
    let (b, _, _) = slice2(&base, Some(4), "base", "4")?;
    let (t, _, _) = slice2(&tool, Some(4), "tool", "4")?;
    let arm = DhArm::new(&col(0), &col(1), &col(2), &col(3), &b, &t)?;
    let q0 = slice1(&q0);
    let (pos, vel, quat, omega) = reference;
    let (p, _, _) = slice2(&pos, Some(3), "trajectory.pos", "K+1")?;
    let (v, _, _) = slice2(&vel, Some(3), "trajectory.vel", "K+1")?;
    let (q, _, _) = slice2(&quat, Some(4), "trajectory.quat", "K+1")?;
    let (w, _, _) = slice2(&omega, Some(3), "trajectory.omega", "K+1")?;
    let limits = clip.as_ref().map(|(l, m)| (slice1(l), *m));
    let (kp, ko, damping) = gains;
    let gains = ClikGains { kp, ko, damping };
    let out = long_call(py, || {
        let reference = PoseReference {
            pos: &p,
            vel: &v,
            quat: &q,
            omega: &w,
        };
        let clip = limits.as_ref().map(|(l, m)| (&l[..], *m));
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
