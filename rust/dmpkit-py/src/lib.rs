//! `dmpkit._core`: PyO3 bindings of `dmpkit-core`. This crate converts arrays and calls the core;
//! it holds no math. Every core error becomes `dmpkit.DMPError` through `convert::to_py`.

mod cartesian;
mod clik;
mod convert;
mod errors;
mod fitted;
mod orientation;
mod point;

use dmpkit_core::{constants as c, Branch, Formulation, InitialVelocity, Integrator, TrainMethod};
use numpy::{PyArray2, PyReadonlyArray1};
use pyo3::prelude::*;

use convert::{out2, rotation, vec3, RotationArg, Shared};
use errors::{invalid_input, to_py, Res};

/// `R_g` for unit directions `n_d` → `n` (math.md §5); `demo_plane_normal` serves `Planar` without
/// an explicit demo normal.
#[pyfunction]
#[pyo3(signature = (n_d, n, rotation_spec, demo_plane_normal=None))]
fn scaling_rotation<'py>(
    py: Python<'py>,
    n_d: PyReadonlyArray1<'py, f64>,
    n: PyReadonlyArray1<'py, f64>,
    rotation_spec: RotationArg<'py>,
    demo_plane_normal: Option<PyReadonlyArray1<'py, f64>>,
) -> Res<Bound<'py, PyArray2<f64>>> {
    let (a, b) = (vec3(&n_d, "demo_dir")?, vec3(&n, "new_dir")?);
    let p = demo_plane_normal
        .as_ref()
        .map(|v| vec3(v, "demo_plane_normal"))
        .transpose()?;
    let spec = rotation(&rotation_spec)?;
    let r = dmpkit_core::scaling_rotation(&a, &b, &spec, p.as_ref())?;
    Ok(out2(py, r.transpose().as_slice().to_vec(), 3)?)
}

/// The minimal rotation taking unit `n_d` to unit `n` in any dimension (the generalised
/// Rodrigues formula of `free`), `(D, D)`.
#[pyfunction]
fn free_rotation_nd<'py>(
    py: Python<'py>,
    n_d: PyReadonlyArray1<'py, f64>,
    n: PyReadonlyArray1<'py, f64>,
) -> Res<Bound<'py, PyArray2<f64>>> {
    let (a, b) = (convert::slice1(&n_d), convert::slice1(&n));
    if a.len() != b.len() || a.is_empty() {
        return Err(invalid_input(
            "new_dir",
            format!("expected {} values like demo_dir, got {}", a.len(), b.len()),
        )
        .into());
    }
    let (a, b) = (
        nalgebra::DVector::from_column_slice(&a),
        nalgebra::DVector::from_column_slice(&b),
    );
    let mut r = nalgebra::DMatrix::zeros(a.len(), a.len());
    dmpkit_core::free_rotation_nd(&a, &b, &mut r);
    Ok(out2(py, r.transpose().as_slice().to_vec(), a.len())?)
}

/// Reads a model file's text (FORMAT.md) into the engine of its kind.
#[pyfunction]
fn model_from_json(py: Python<'_>, text: &str) -> Res<Py<PyAny>> {
    use dmpkit_core::Model;
    Ok(match dmpkit_core::from_json(text)? {
        Model::Position(inner) => Py::new(
            py,
            point::PositionEngine {
                inner: Shared::new(inner),
            },
        )?
        .into_any(),
        Model::Dmp(inner) => Py::new(
            py,
            point::DmpEngine {
                inner: Shared::new(inner),
            },
        )?
        .into_any(),
        Model::Orientation(inner) => Py::new(
            py,
            orientation::OrientationEngine {
                inner: Shared::new(inner),
            },
        )?
        .into_any(),
        Model::Cartesian(inner) => Py::new(
            py,
            cartesian::CartesianEngine {
                inner: Shared::new(inner),
            },
        )?
        .into_any(),
    })
}

/// The bound on the bytes one call may allocate (see `dmpkit_core::memory`).
#[pyfunction]
fn get_memory_limit() -> u64 {
    dmpkit_core::memory::memory_limit()
}

/// Sets the bound on the bytes one call may allocate; returns the previous one.
#[pyfunction]
fn set_memory_limit(nbytes: &Bound<'_, PyAny>) -> PyResult<u64> {
    let n: u64 = nbytes.extract().map_err(|_| {
        invalid_input(
            "nbytes",
            "must be an integer number of bytes in [1, 2**64 - 1]".into(),
        )
    })?;
    dmpkit_core::memory::set_memory_limit(n).map_err(to_py)
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    errors::init_main_thread(m)?;
    m.add_class::<point::PositionEngine>()?;
    m.add_class::<point::PositionRunner>()?;
    m.add_class::<point::DmpEngine>()?;
    m.add_class::<point::DmpRunner>()?;
    m.add_class::<orientation::OrientationEngine>()?;
    m.add_class::<orientation::OrientationRunner>()?;
    m.add_class::<cartesian::CartesianEngine>()?;
    m.add_class::<cartesian::CartesianRunner>()?;
    m.add_class::<cartesian::CartesianPositionView>()?;
    m.add_class::<cartesian::CartesianOrientationView>()?;
    m.add_function(wrap_pyfunction!(clik::clik_track_dh, m)?)?;
    m.add_function(wrap_pyfunction!(scaling_rotation, m)?)?;
    m.add_function(wrap_pyfunction!(free_rotation_nd, m)?)?;
    m.add_function(wrap_pyfunction!(model_from_json, m)?)?;
    m.add_function(wrap_pyfunction!(get_memory_limit, m)?)?;
    m.add_function(wrap_pyfunction!(set_memory_limit, m)?)?;
    m.add("FORMAT_VERSION", dmpkit_core::FORMAT_VERSION)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("FORMULATIONS", Formulation::NAMES.to_vec())?;
    m.add("TRAIN_METHODS", TrainMethod::NAMES.to_vec())?;
    m.add("INTEGRATORS", Integrator::NAMES.to_vec())?;
    m.add("BRANCHES", Branch::NAMES.to_vec())?;
    m.add("INITIAL_VELOCITIES", InitialVelocity::NAMES.to_vec())?;
    let consts = [
        ("QUAT_MIN_NORM", c::QUAT_MIN_NORM),
        ("SERIES_ANGLE", c::SERIES_ANGLE),
        ("ORIGINAL_REFUSE_REL", c::ORIGINAL_REFUSE_REL),
        ("ORIGINAL_WARN_REL", c::ORIGINAL_WARN_REL),
        ("GLOBAL_REFUSE_REL", c::GLOBAL_REFUSE_REL),
        ("FREE_PARALLEL_TOL", c::FREE_PARALLEL_TOL),
        ("WORKBENCH_IDENTITY_TOL", c::WORKBENCH_IDENTITY_TOL),
        ("WORKBENCH_FALLBACK_TOL", c::WORKBENCH_FALLBACK_TOL),
        ("PLANAR_PROJECTION_TOL", c::PLANAR_PROJECTION_TOL),
        ("PLANAR_TURN_TOL", c::PLANAR_TURN_TOL),
        ("CUSTOM_ORTHONORMAL_TOL", c::CUSTOM_ORTHONORMAL_TOL),
        ("CUSTOM_DIRECTION_TOL", c::CUSTOM_DIRECTION_TOL),
        ("ILL_CONDITIONED_COND", c::ILL_CONDITIONED_COND),
        ("KERNEL_NEGLIGIBLE", c::KERNEL_NEGLIGIBLE),
        ("ORIENTATION_ERROR_MAX", c::ORIENTATION_ERROR_MAX),
        ("MAX_ROLLOUT_SAMPLES", c::MAX_ROLLOUT_SAMPLES as f64),
        ("MAX_KERNELS", c::MAX_KERNELS as f64),
        ("MIN_STEP_REL", c::MIN_STEP_REL),
        ("DEFAULT_MEMORY_LIMIT", c::DEFAULT_MEMORY_LIMIT as f64),
        ("MAX_MODEL_FILE_BYTES", c::MAX_MODEL_FILE_BYTES as f64),
    ];
    let dict = pyo3::types::PyDict::new(m.py());
    for (k, v) in consts {
        dict.set_item(k, v)?;
    }
    m.add("CONSTANTS", dict)?;
    Ok(())
}
