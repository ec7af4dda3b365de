//! NumPy ⇄ core conversions. No math lives here.

use std::borrow::Cow;

use dmpkit_core::{
    Branch, DmpConfig, ExecOptions, Formulation, InitialVelocity, Integrator, RotationSpec,
    TrainMethod,
};
use nalgebra::{DMatrix, Vector3};
use numpy::ndarray::{Array1, Array2, Array3};
use numpy::{
    AllowTypeChange, IntoPyArray, PyArray1, PyArray2, PyArray3, PyArrayLike1, PyReadonlyArray1,
    PyReadonlyArray2, PyReadonlyArray3, PyReadwriteArray1,
};
use pyo3::prelude::*;

use crate::errors::{bad, Res};

/// The model inside an engine. Read by cloning (cheap: the parameters and an `Arc` of the
/// fit) and replaced whole after a fit, so no lock is ever held while the GIL is released: a
/// rollout in one thread and a fit in another never conflict (a running rollout keeps the model
/// it started with; the fit's result replaces it for later calls).
pub struct Shared<T: Clone>(std::sync::RwLock<T>);

impl<T: Clone> Shared<T> {
    /// Wraps a model.
    pub fn new(v: T) -> Self {
        Shared(std::sync::RwLock::new(v))
    }
    /// Reads `f(&model)` under a short read lock.
    pub fn with<R>(&self, f: impl FnOnce(&T) -> R) -> R {
        // a poisoned lock cannot happen (nothing panics while holding it); recover anyway
        let guard = self.0.read().unwrap_or_else(|e| e.into_inner());
        f(&guard)
    }
    /// A copy of the model.
    pub fn get(&self) -> T {
        self.with(T::clone)
    }
    /// Replaces the model.
    pub fn set(&self, v: T) {
        *self.0.write().unwrap_or_else(|e| e.into_inner()) = v;
    }
}

/// Checked `DmpConfig` from the constructor's arguments (shared by every engine).
#[allow(clippy::too_many_arguments)]
pub fn config(
    n_kernels: i64,
    alpha_z: f64,
    beta_z: f64,
    alpha_x: f64,
    formulation: &str,
    train: &str,
    ridge: f64,
    kernel_width: f64,
) -> Res<DmpConfig> {
    if !(2..=1_000_000).contains(&n_kernels) {
        return Err(bad(
            "n_kernels",
            format!("must be an integer in [2, 1000000], got {n_kernels}"),
        )
        .into());
    }
    Ok(DmpConfig::builder()
        .n_kernels(n_kernels as usize)
        .gains(alpha_z, beta_z)
        .alpha_x(alpha_x)
        .formulation(Formulation::parse(formulation)?)
        .train(TrainMethod::parse(train)?)
        .ridge(ridge)
        .kernel_width(kernel_width)
        .build()?)
}

/// A quaternion `[w, x, y, z]` from a `(4,)` array.
pub fn quat4(a: &PyReadonlyArray1<'_, f64>, name: &str) -> PyResult<[f64; 4]> {
    let v = a.as_array();
    if v.len() != 4 {
        return Err(bad(
            name,
            format!(
                "expected shape (4,) in w, x, y, z order, got ({},)",
                v.len()
            ),
        ));
    }
    Ok([v[0], v[1], v[2], v[3]])
}

/// A real number for the runners (called directly by users): a `DMPError`, not a `TypeError`,
/// for anything else.
#[inline]
pub fn real(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<f64> {
    obj.extract::<f64>().map_err(|_| {
        bad(
            name,
            format!("expected a real number, got {}", type_name(obj)),
        )
    })
}

fn type_name(obj: &Bound<'_, PyAny>) -> String {
    obj.get_type()
        .name()
        .map(|n| n.to_string())
        .unwrap_or_else(|_| "an unknown type".into())
}

/// Every runner's `step_into`: parse `dt` and the caller's `(n,)` buffer, then advance and
/// write the state into it (no allocation).
#[inline]
pub fn step_into(
    dt: &Bound<'_, PyAny>,
    out: &Bound<'_, PyAny>,
    n: usize,
    run: impl FnOnce(f64, &mut [f64]) -> Result<(), dmpkit_core::DmpError>,
) -> Res<()> {
    let dt = real(dt, "dt")?;
    let mut buf = out.extract::<PyReadwriteArray1<'_, f64>>().map_err(|_| {
        bad(
            "out",
            format!(
                "must be a writeable, contiguous float64 numpy array of shape ({n},), got {}",
                type_name(out)
            ),
        )
    })?;
    let o = buf
        .as_slice_mut()
        .ok()
        .filter(|s| s.len() == n)
        .ok_or_else(|| {
            bad(
                "out",
                format!("must be a contiguous float64 array of shape ({n},)"),
            )
        })?;
    Ok(run(dt, o)?)
}

/// A real vector of `n` values from any array-like the runners get from users (list, tuple,
/// array of any real dtype). An exact float64 ndarray is read directly (the control-loop path);
/// anything else is converted by NumPy, but complex values (NumPy would drop the imaginary part
/// with only a warning) and masked values (NumPy would drop the mask) are refused.
pub fn real_vector_any(obj: &Bound<'_, PyAny>, name: &str, n: usize, what: &str) -> Res<Vec<f64>> {
    let py = obj.py();
    // SAFETY: PyArray_CheckExact only compares the object's type pointer.
    let exact = unsafe { numpy::npyffi::PyArray_CheckExact(py, obj.as_ptr()) } != 0;
    let plain = exact && obj.cast::<PyArray1<f64>>().is_ok();
    if !plain {
        let np = py.import("numpy")?;
        if np.call_method1("iscomplexobj", (obj,))?.is_truthy()? {
            return Err(bad(
                name,
                format!("complex values are not accepted; give {what}"),
            )
            .into());
        }
        if np
            .getattr("ma")?
            .call_method1("is_masked", (obj,))?
            .is_truthy()?
        {
            return Err(bad(
                name,
                "has masked values; fill or drop them before passing the array".into(),
            )
            .into());
        }
    }
    let a = obj
        .extract::<PyArrayLike1<'_, f64, AllowTypeChange>>()
        .map_err(|_| bad(name, format!("expected an array-like of {what}")))?;
    let v = a.as_array();
    if v.len() != n {
        return Err(bad(
            name,
            format!("expected shape ({n},) ({what}), got ({},)", v.len()),
        )
        .into());
    }
    Ok(v.iter().copied().collect())
}

/// A quaternion `[w, x, y, z]` from any array-like.
pub fn quat4_any(obj: &Bound<'_, PyAny>, name: &str) -> Res<[f64; 4]> {
    let v = real_vector_any(obj, name, 4, "4 real numbers (w, x, y, z)")?;
    Ok([v[0], v[1], v[2], v[3]])
}

/// A 1-D float64 array as a slice (copied only when strided).
pub fn slice1<'a>(a: &'a PyReadonlyArray1<'_, f64>) -> Cow<'a, [f64]> {
    match a.as_slice() {
        Ok(s) => Cow::Borrowed(s),
        Err(_) => Cow::Owned(a.as_array().to_vec()),
    }
}

/// A 2-D float64 array as its row-major values and `(rows, cols)` (copied only when it is not
/// C-contiguous); `cols`, when given, is checked.
pub fn slice2<'a>(
    a: &'a PyReadonlyArray2<'_, f64>,
    cols: Option<usize>,
    name: &str,
) -> PyResult<(Cow<'a, [f64]>, usize, usize)> {
    let (r, c) = a.as_array().dim();
    if let Some(want) = cols {
        if c != want {
            return Err(bad(
                name,
                format!("expected shape (T, {want}), got ({r}, {c})"),
            ));
        }
    }
    let values = match a.as_slice() {
        Ok(s) => Cow::Borrowed(s),
        Err(_) => Cow::Owned(a.as_array().iter().copied().collect()),
    };
    Ok((values, r, c))
}

/// A 3-D float64 array (one set of weights per batch item, `(B, N, D)`) as its row-major values
/// and `B` (copied only when it is not C-contiguous); `(N, D)` is checked against `inner`.
pub fn slice3<'a>(
    a: &'a PyReadonlyArray3<'_, f64>,
    inner: (usize, usize),
    name: &str,
) -> PyResult<(Cow<'a, [f64]>, usize)> {
    let (b, n, d) = a.as_array().dim();
    if (n, d) != inner {
        return Err(bad(
            name,
            format!(
                "expected shape (B, {}, {}) (one weight set of n_kernels x dimensions per item), \
                 got ({b}, {n}, {d})",
                inner.0, inner.1
            ),
        ));
    }
    let values = match a.as_slice() {
        Ok(s) => Cow::Borrowed(s),
        Err(_) => Cow::Owned(a.as_array().iter().copied().collect()),
    };
    Ok((values, b))
}

/// One weight set `(N, D)` as its row-major values, its shape checked against `shape`
/// (a transposed array of the same size would otherwise be read silently).
pub fn weight_matrix<'a>(
    a: &'a PyReadonlyArray2<'_, f64>,
    shape: (usize, usize),
    name: &str,
) -> PyResult<Cow<'a, [f64]>> {
    let (values, r, c) = slice2(a, None, name)?;
    if (r, c) != shape {
        return Err(bad(
            name,
            format!(
                "expected shape ({}, {}) (n_kernels x dimensions, as the model's weights), got \
                 ({r}, {c})",
                shape.0, shape.1
            ),
        ));
    }
    Ok(values)
}

/// Rows of 4 values (quaternions) from a `(T, 4)` array.
pub fn quats(a: &PyReadonlyArray2<'_, f64>, name: &str) -> PyResult<Vec<[f64; 4]>> {
    let (v, _, _) = slice2(a, Some(4), name)?;
    Ok(v.chunks_exact(4)
        .map(|c| [c[0], c[1], c[2], c[3]])
        .collect())
}

/// A 3-vector from a `(3,)` array.
pub fn vec3(a: &PyReadonlyArray1<'_, f64>, name: &str) -> PyResult<Vector3<f64>> {
    let v = a.as_array();
    if v.len() != 3 {
        return Err(bad(
            name,
            format!("expected shape (3,), got ({},)", v.len()),
        ));
    }
    Ok(Vector3::new(v[0], v[1], v[2]))
}

/// The rotation tuple `(kind, v1, v2, m)` of ARCHITECTURE.md.
pub type RotationArg<'py> = (
    String,
    Option<PyReadonlyArray1<'py, f64>>,
    Option<PyReadonlyArray1<'py, f64>>,
    Option<PyReadonlyArray2<'py, f64>>,
);

/// Parses a rotation tuple (a custom matrix of any square shape; the core checks it against the
/// model's dimension).
pub fn rotation(arg: &RotationArg<'_>) -> PyResult<RotationSpec> {
    let (kind, v1, v2, m) = arg;
    let need = |v: &Option<PyReadonlyArray1<'_, f64>>, what: &str| -> PyResult<Vector3<f64>> {
        match v {
            Some(a) => vec3(a, what),
            None => Err(bad("rotation", format!("{kind} needs {what}"))),
        }
    };
    Ok(match kind.as_str() {
        "free" => RotationSpec::Free,
        "workbench" => RotationSpec::Workbench {
            normal: need(v1, "a workbench normal")?,
        },
        "planar" => RotationSpec::Planar {
            exec_normal: need(v1, "an execution plane normal")?,
            demo_normal: v2.as_ref().map(|a| vec3(a, "demo_normal")).transpose()?,
        },
        "custom" => {
            let a = m
                .as_ref()
                .ok_or_else(|| bad("rotation", "custom needs a square matrix".into()))?
                .as_array();
            let (r, c) = a.dim();
            if r != c {
                return Err(bad(
                    "rotation",
                    format!("a custom R_g must be square, got shape ({r}, {c})"),
                ));
            }
            RotationSpec::Custom(DMatrix::from_fn(r, c, |i, j| a[[i, j]]))
        }
        other => {
            return Err(bad(
                "rotation",
                format!("unknown kind {other:?}; use 'free', 'workbench', 'planar' or 'custom'"),
            ))
        }
    })
}

/// Execution options from their Python spellings.
pub fn exec_options(
    tau: Option<f64>,
    rot: &RotationArg<'_>,
    integrator: &str,
    initial_velocity: &str,
    branch: &str,
) -> Res<ExecOptions> {
    Ok(ExecOptions {
        tau,
        rotation: rotation(rot)?,
        integrator: Integrator::parse(integrator)?,
        initial_velocity: InitialVelocity::parse(initial_velocity)?,
        branch: Branch::parse(branch)?,
        ..ExecOptions::default()
    })
}

/// Moves a flat row-major buffer out as a `(rows, width)` array (no copy).
pub fn out2(py: Python<'_>, v: Vec<f64>, width: usize) -> PyResult<Bound<'_, PyArray2<f64>>> {
    let n = v.len().checked_div(width).unwrap_or(0);
    Array2::from_shape_vec((n, width), v)
        .map(|a| a.into_pyarray(py))
        .map_err(|e| bad("output", e.to_string()))
}

/// Moves a flat buffer out as a `(batch, rows, width)` array (no copy); `rows` is given so an
/// empty batch keeps its sample axis, `(0, K + 1, width)`.
pub fn out3(
    py: Python<'_>,
    v: Vec<f64>,
    batch: usize,
    rows: usize,
    width: usize,
) -> PyResult<Bound<'_, PyArray3<f64>>> {
    Array3::from_shape_vec((batch, rows, width), v)
        .map(|a| a.into_pyarray(py))
        .map_err(|e| bad("output", e.to_string()))
}

/// Moves a vector out as a 1-D array (no copy).
pub fn out1(py: Python<'_>, v: Vec<f64>) -> Bound<'_, PyArray1<f64>> {
    Array1::from_vec(v).into_pyarray(py)
}

/// Values as a new 1-D array.
pub fn vec_out<'py>(py: Python<'py>, v: &[f64]) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_slice(py, v)
}

/// An optional per-step vector (`None` or Python `None`: absent), read as [`real_vector_any`].
/// A contiguous float64 ndarray of the right length (a control loop's buffer or a slice of
/// it) is copied straight from its memory: this runs at every control step.
pub fn opt_vector(obj: Option<&Bound<'_, PyAny>>, name: &str, n: usize) -> Res<Option<Vec<f64>>> {
    let Some(o) = obj.filter(|o| !o.is_none()) else {
        return Ok(None);
    };
    if let Ok(arr) = o.cast::<PyArray1<f64>>() {
        // SAFETY: the values are copied at once while the GIL is held, so no other Python code
        // can write them meanwhile; nothing here keeps a reference to them.
        if let Ok(values) = unsafe { numpy::PyArrayMethods::as_slice(arr) } {
            if values.len() == n {
                return Ok(Some(values.to_vec()));
            }
        }
    }
    Ok(Some(real_vector_any(
        o,
        name,
        n,
        &format!("{n} real numbers"),
    )?))
}

/// The engine interface's obstacles `(centers (M, 3), gamma, beta)`, checked by the core.
pub type ObstacleArg<'py> = Option<(PyReadonlyArray2<'py, f64>, f64, f64)>;

/// The core's obstacles from the engine interface's tuple.
pub fn obstacles(arg: &ObstacleArg<'_>) -> Res<Option<std::sync::Arc<dmpkit_core::Obstacles>>> {
    match arg {
        None => Ok(None),
        Some((c, gamma, beta)) => {
            let (v, _, _) = slice2(c, Some(3), "centers")?;
            Ok(Some(std::sync::Arc::new(dmpkit_core::Obstacles::new(
                &v, *gamma, *beta,
            )?)))
        }
    }
}

/// [`exec_options`] with the closed-loop options of a runner (math.md §11).
#[allow(clippy::too_many_arguments)]
pub fn loop_options(
    tau: Option<f64>,
    rot: &RotationArg<'_>,
    integrator: &str,
    initial_velocity: &str,
    branch: &str,
    phase_stop: f64,
    goal_filter: Option<f64>,
    obstacle_arg: &ObstacleArg<'_>,
) -> Res<ExecOptions> {
    Ok(ExecOptions {
        phase_stop,
        goal_filter,
        obstacles: obstacles(obstacle_arg)?,
        ..exec_options(tau, rot, integrator, initial_velocity, branch)?
    })
}

/// An optional per-step quaternion `w, x, y, z` (`None` or Python `None`: absent).
pub fn opt_quat(obj: Option<&Bound<'_, PyAny>>, name: &str) -> Res<Option<[f64; 4]>> {
    Ok(opt_vector(obj, name, 4)?.map(|v| [v[0], v[1], v[2], v[3]]))
}

/// An optional per-step 3-vector (`None` or Python `None`: absent).
pub fn opt_vec3(obj: Option<&Bound<'_, PyAny>>, name: &str) -> Res<Option<[f64; 3]>> {
    Ok(opt_vector(obj, name, 3)?.map(|v| [v[0], v[1], v[2]]))
}

/// Whether none of a step's optional inputs is given.
pub fn all_absent(args: &[Option<&Bound<'_, PyAny>>]) -> bool {
    args.iter().all(|a| a.is_none_or(|o| o.is_none()))
}
