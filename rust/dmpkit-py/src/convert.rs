//! NumPy ⇄ core conversions, and the two values the engine interface passes whole: a model's
//! parameters (a mapping) and the options of one execution (`dmpkit.options.ExecOptions`), each
//! converted here once into the core's value. No math lives here.

use std::borrow::Cow;
use std::sync::Arc;

use dmpkit_core::{
    constants::MAX_KERNELS, Branch, DmpConfig, ExecOptions, Formulation, InitialVelocity,
    Integrator, Obstacles, RotationSpec, TrainMethod,
};
use nalgebra::{DMatrix, Vector3};
use numpy::ndarray::{Array1, Array2, Array3};
use numpy::{
    AllowTypeChange, IntoPyArray, PyArray1, PyArray2, PyArray3, PyArrayLike1, PyReadonlyArray1,
    PyReadonlyArray2, PyReadonlyArray3, PyReadwriteArray1,
};
use pyo3::prelude::*;
use pyo3::types::PyMapping;

use crate::errors::{invalid_input, Res};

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

/// An item of a mapping or an attribute of an object, named in the error when missing.
fn field<'py>(obj: &Bound<'py, PyAny>, name: &str, mapping: bool) -> PyResult<Bound<'py, PyAny>> {
    let got = if mapping {
        obj.cast::<PyMapping>()
            .map_err(|_| {
                invalid_input(
                    "params",
                    "expected a mapping of the model's parameters".into(),
                )
            })?
            .get_item(name)
    } else {
        obj.getattr(name)
    };
    got.map_err(|_| {
        invalid_input(
            if mapping { "params" } else { "options" },
            format!("has no {name:?}"),
        )
    })
}

/// `obj[name]` (or `obj.name`) as `T`, a `DMPError` naming it when it does not convert.
fn read<'py, T>(obj: &Bound<'py, PyAny>, name: &str, mapping: bool, what: &str) -> PyResult<T>
where
    T: for<'a> FromPyObject<'a, 'py>,
{
    field(obj, name, mapping)?
        .extract::<T>()
        .map_err(|_| invalid_input(name, format!("expected {what}")))
}

/// A named choice (`"global"`, `"rk4"`, ...) of `obj[name]`.
fn choice<T>(
    obj: &Bound<'_, PyAny>,
    name: &str,
    mapping: bool,
    parse: fn(&str) -> Result<T, dmpkit_core::UnknownName>,
) -> Res<T> {
    let s: String = read(obj, name, mapping, "a string")?;
    Ok(parse(&s).map_err(dmpkit_core::DmpError::from)?)
}

/// The model's parameters `{n_kernels, alpha_z, beta_z, alpha_x, formulation, train, ridge,
/// kernel_width}` (a mapping, as `model.params` and the model file hold them) as the core's
/// checked configuration.
pub struct ParamsArg(pub DmpConfig);

impl<'a, 'py> FromPyObject<'a, 'py> for ParamsArg {
    type Error = PyErr;

    fn extract(obj: Borrowed<'a, 'py, PyAny>) -> PyResult<Self> {
        let obj = obj.to_owned();
        let n: i64 = read(&obj, "n_kernels", true, "an integer")?;
        let n = usize::try_from(n)
            .ok()
            .filter(|n| (2..=MAX_KERNELS).contains(n))
            .ok_or_else(|| {
                invalid_input(
                    "n_kernels",
                    format!("must be an integer in [2, {MAX_KERNELS}], got {n}"),
                )
            })?;
        let real = |name: &str| -> PyResult<f64> { read(&obj, name, true, "a real number") };
        let cfg = DmpConfig::builder()
            .n_kernels(n)
            .gains(real("alpha_z")?, real("beta_z")?)
            .alpha_x(real("alpha_x")?)
            .formulation(choice(&obj, "formulation", true, Formulation::parse)?)
            .train(choice(&obj, "train", true, TrainMethod::parse)?)
            .ridge(real("ridge")?)
            .kernel_width(real("kernel_width")?)
            .build()
            .map_err(crate::errors::to_py)?;
        Ok(ParamsArg(cfg))
    }
}

/// `dmpkit.options.ExecOptions` (validated already, read by attribute) as the core's options.
pub struct ExecArg(pub ExecOptions);

impl<'a, 'py> FromPyObject<'a, 'py> for ExecArg {
    type Error = PyErr;

    fn extract(obj: Borrowed<'a, 'py, PyAny>) -> PyResult<Self> {
        let o = obj.to_owned();
        let number = |name: &str| -> PyResult<f64> { read(&o, name, false, "a real number") };
        let optional = |name: &str| -> PyResult<Option<f64>> {
            read(&o, name, false, "a real number or None")
        };
        let rot = |name: &str| -> PyResult<RotationSpec> {
            let spec: RotationArg<'_> = read(&o, name, false, "a rotation spec")?;
            rotation(&spec)
        };
        Ok(ExecArg(ExecOptions {
            tau: optional("tau")?,
            dt: number("dt")?,
            duration: optional("duration")?,
            rotation: rot("rotation")?,
            orientation_rotation: rot("orientation_rotation")?,
            integrator: choice(&o, "integrator", false, Integrator::parse)?,
            initial_velocity: choice(&o, "initial_velocity", false, InitialVelocity::parse)?,
            branch: choice(&o, "branch", false, Branch::parse)?,
            phase_stop: number("phase_stop")?,
            goal_filter: optional("goal_filter")?,
            obstacles: obstacles(&field(&o, "obstacles", false)?)?,
        }))
    }
}

/// The core's obstacles from a `dmpkit.Obstacles` (`centers (M, 3)`, `gamma`, `beta`), or None.
fn obstacles(obj: &Bound<'_, PyAny>) -> PyResult<Option<Arc<Obstacles>>> {
    if obj.is_none() {
        return Ok(None);
    }
    let centers: PyReadonlyArray2<'_, f64> = read(obj, "centers", false, "an (M, 3) array")?;
    let (v, _, _) = slice2(&centers, Some(3), "obstacles.centers", "M")?;
    let gamma: f64 = read(obj, "gamma", false, "a real number")?;
    let beta: f64 = read(obj, "beta", false, "a real number")?;
    Ok(Some(Arc::new(
        Obstacles::new(&v, gamma, beta).map_err(crate::errors::to_py)?,
    )))
}

/// A quaternion `[w, x, y, z]` from a `(4,)` array.
pub fn quat4(a: &PyReadonlyArray1<'_, f64>, name: &str) -> PyResult<[f64; 4]> {
    let v = a.as_array();
    if v.len() != 4 {
        return Err(invalid_input(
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
        invalid_input(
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
        invalid_input(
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
            invalid_input(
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
        if obj.is_instance_of::<pyo3::types::PyBytes>()
            || obj.is_instance_of::<pyo3::types::PyByteArray>()
            || obj.is_instance_of::<pyo3::types::PyString>()
            || obj.is_instance_of::<pyo3::types::PyMemoryView>()
        {
            // NumPy would read the bytes as small integers (b"abc" -> [97, 98, 99])
            return Err(invalid_input(
                name,
                format!(
                    "expected {what}, got {} (text or bytes, not numbers)",
                    type_name(obj)
                ),
            )
            .into());
        }
        let np = py.import("numpy")?;
        if np.call_method1("iscomplexobj", (obj,))?.is_truthy()? {
            return Err(invalid_input(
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
            return Err(invalid_input(
                name,
                "has masked values; fill or drop them before passing the array".into(),
            )
            .into());
        }
    }
    let a = obj
        .extract::<PyArrayLike1<'_, f64, AllowTypeChange>>()
        .map_err(|_| invalid_input(name, format!("expected an array-like of {what}")))?;
    let v = a.as_array();
    if v.len() != n {
        return Err(invalid_input(
            name,
            format!("expected shape ({n},) ({what}), got ({},)", v.len()),
        )
        .into());
    }
    Ok(v.iter().copied().collect())
}

/// A 1-D float64 array as a slice (copied only when strided).
pub fn slice1<'a>(a: &'a PyReadonlyArray1<'_, f64>) -> Cow<'a, [f64]> {
    match a.as_slice() {
        Ok(s) => Cow::Borrowed(s),
        Err(_) => Cow::Owned(a.as_array().to_vec()),
    }
}

/// A 2-D float64 array as its row-major values and `(rows, cols)` (copied only when it is not
/// C-contiguous); `cols`, when given, is checked (`rows` names the row count in the message:
/// "T" for samples, "M" for obstacles, "B" for batch items).
pub fn slice2<'a>(
    a: &'a PyReadonlyArray2<'_, f64>,
    cols: Option<usize>,
    name: &str,
    rows: &str,
) -> PyResult<(Cow<'a, [f64]>, usize, usize)> {
    let (r, c) = a.as_array().dim();
    if let Some(want) = cols {
        if c != want {
            return Err(invalid_input(
                name,
                format!("expected shape ({rows}, {want}), got ({r}, {c})"),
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
        return Err(invalid_input(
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
    let (values, r, c) = slice2(a, None, name, "N")?;
    if (r, c) != shape {
        return Err(invalid_input(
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

/// Rows of 4 values (quaternions) from a `(T, 4)` array (`rows` names the row count).
pub fn quats(a: &PyReadonlyArray2<'_, f64>, name: &str, rows: &str) -> PyResult<Vec<[f64; 4]>> {
    let (v, _, _) = slice2(a, Some(4), name, rows)?;
    Ok(v.chunks_exact(4)
        .map(|c| [c[0], c[1], c[2], c[3]])
        .collect())
}

/// A 3-vector from a `(3,)` array.
pub fn vec3(a: &PyReadonlyArray1<'_, f64>, name: &str) -> PyResult<Vector3<f64>> {
    let v = a.as_array();
    if v.len() != 3 {
        return Err(invalid_input(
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
            None => Err(invalid_input("rotation", format!("{kind} needs {what}"))),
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
                .ok_or_else(|| invalid_input("rotation", "custom needs a square matrix".into()))?
                .as_array();
            let (r, c) = a.dim();
            if r != c {
                return Err(invalid_input(
                    "rotation",
                    format!("a custom R_g must be square, got shape ({r}, {c})"),
                ));
            }
            RotationSpec::Custom(DMatrix::from_fn(r, c, |i, j| a[[i, j]]))
        }
        other => {
            return Err(invalid_input(
                "rotation",
                format!("unknown kind {other:?}; use 'free', 'workbench', 'planar' or 'custom'"),
            ))
        }
    })
}

/// Moves a flat row-major buffer out as a `(rows, width)` array (no copy).
pub fn out2(py: Python<'_>, v: Vec<f64>, width: usize) -> PyResult<Bound<'_, PyArray2<f64>>> {
    let n = v.len().checked_div(width).unwrap_or(0);
    Array2::from_shape_vec((n, width), v)
        .map(|a| a.into_pyarray(py))
        .map_err(|e| invalid_input("output", e.to_string()))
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
        .map_err(|e| invalid_input("output", e.to_string()))
}

/// Moves a vector out as a 1-D array (no copy).
pub fn out1(py: Python<'_>, v: Vec<f64>) -> Bound<'_, PyArray1<f64>> {
    Array1::from_vec(v).into_pyarray(py)
}

/// Values as a new 1-D array.
pub fn vec_out<'py>(py: Python<'py>, v: &[f64]) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_slice(py, v)
}

/// A per-step input of a runner read into `buf` (its length is the input's): `false` when it
/// is absent (`None` or Python `None`). A contiguous float64 ndarray of that length (a control
/// loop's buffer or a slice of it) is copied straight from its memory without allocating:
/// this runs at every control step; anything else is read as [`real_vector_any`].
pub fn read_step_input(obj: Option<&Bound<'_, PyAny>>, name: &str, buf: &mut [f64]) -> Res<bool> {
    let Some(o) = obj.filter(|o| !o.is_none()) else {
        return Ok(false);
    };
    let n = buf.len();
    // an exact ndarray only: a subclass (a masked array above all) is read through NumPy's
    // checks, which refuse masked values instead of reading the data under the mask
    // SAFETY: PyArray_CheckExact only compares the object's type pointer.
    let exact = unsafe { numpy::npyffi::PyArray_CheckExact(o.py(), o.as_ptr()) } != 0;
    if let Some(arr) = exact.then(|| o.cast::<PyArray1<f64>>().ok()).flatten() {
        // SAFETY: the values are copied at once while the GIL is held, so no other Python code
        // can write them meanwhile; nothing here keeps a reference to them.
        if let Ok(values) = unsafe { numpy::PyArrayMethods::as_slice(arr) } {
            if values.len() == n {
                buf.copy_from_slice(values);
                return Ok(true);
            }
        }
    }
    let v = real_vector_any(o, name, n, &format!("{n} real numbers"))?;
    buf.copy_from_slice(&v);
    Ok(true)
}

/// An optional per-step input of `N` values (a quaternion, a 3-vector) on the stack, read as
/// [`read_step_input`] (no allocation for a float64 ndarray).
pub fn opt_fixed<const N: usize>(
    obj: Option<&Bound<'_, PyAny>>,
    name: &str,
) -> Res<Option<[f64; N]>> {
    let mut v = [0.0; N];
    Ok(read_step_input(obj, name, &mut v)?.then_some(v))
}

/// A required per-step input of `N` values (a goal), read as [`opt_fixed`].
pub fn fixed<const N: usize>(obj: &Bound<'_, PyAny>, name: &str) -> Res<[f64; N]> {
    opt_fixed(Some(obj), name)?
        .ok_or_else(|| invalid_input(name, "must be given, not None".into()).into())
}

/// Whether none of a step's optional inputs is given.
pub fn all_absent(args: &[Option<&Bound<'_, PyAny>>]) -> bool {
    args.iter().all(|a| a.is_none_or(|o| o.is_none()))
}
