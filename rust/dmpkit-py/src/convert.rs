//! NumPy ⇄ core conversions and the one error mapping. No math lives here.

use dmpkit_core::{Branch, DmpError, ExecOptions, InitialVelocity, Integrator, RotationSpec};
use nalgebra::{Matrix3, Vector3};
use numpy::ndarray::{Array1, Array2, Array3};
use numpy::{
    AllowTypeChange, IntoPyArray, PyArray1, PyArray2, PyArray3, PyArrayLike1, PyReadonlyArray1,
    PyReadonlyArray2, PyReadwriteArray1,
};
use pyo3::exceptions::{PyKeyboardInterrupt, PyMemoryError};
use pyo3::prelude::*;
use std::sync::{Arc, Mutex, OnceLock};

pyo3::import_exception!(dmpkit._errors, DMPError);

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

/// The one mapping of core errors to Python: every refusal becomes `dmpkit.DMPError` (a
/// `ValueError`) with the core's message; an allocation the machine could not satisfy becomes
/// `MemoryError`, and an interruption `KeyboardInterrupt` (normally the exception raised by the
/// signal handler itself, see [`long_call`]).
pub fn to_py(e: DmpError) -> PyErr {
    match e {
        DmpError::OutOfMemory { .. } => PyMemoryError::new_err(e.to_string()),
        DmpError::Interrupted => PyKeyboardInterrupt::new_err(()),
        e => DMPError::new_err(e.to_string()),
    }
}

/// The Python thread id of the interpreter's main thread (where signal handlers run), read at
/// module import.
static MAIN_THREAD: OnceLock<std::os::raw::c_ulong> = OnceLock::new();

/// Records the main thread's id (module initialisation).
pub fn init_main_thread(py: Python<'_>) -> PyResult<()> {
    let ident: std::os::raw::c_ulong = py
        .import("threading")?
        .call_method0("main_thread")?
        .getattr("ident")?
        .extract()?;
    let _ = MAIN_THREAD.set(ident);
    Ok(())
}

fn on_main_thread() -> bool {
    // SAFETY: PyThread_get_thread_ident only reads the calling thread's id.
    let me = unsafe { pyo3::ffi::PyThread_get_thread_ident() };
    MAIN_THREAD.get() == Some(&me)
}

/// Runs a long core call (fit, rollout, batch) with the GIL released. On the main thread it
/// stays interruptible: about every 50 ms the core briefly re-attaches and runs Python's
/// pending signal handlers, so Ctrl-C stops the call and its `KeyboardInterrupt` (or whatever
/// a custom handler raised) propagates; the model is left unchanged. Other threads never
/// receive signals and are not polled.
pub fn long_call<T: Send>(
    py: Python<'_>,
    f: impl FnOnce() -> Result<T, DmpError> + Send,
) -> PyResult<T> {
    if !on_main_thread() {
        return py.detach(f).map_err(to_py);
    }
    let pending: Arc<Mutex<Option<PyErr>>> = Arc::new(Mutex::new(None));
    let slot = Arc::clone(&pending);
    let result = py.detach(move || {
        let poll: dmpkit_core::interrupt::Poll = Box::new(move || {
            Python::attach(|py| match py.check_signals() {
                Ok(()) => false,
                Err(e) => {
                    *slot.lock().unwrap_or_else(|p| p.into_inner()) = Some(e);
                    true
                }
            })
        });
        dmpkit_core::interrupt::with_poll(poll, f)
    });
    result.map_err(|e| match e {
        DmpError::Interrupted => pending
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .take()
            .unwrap_or_else(|| PyKeyboardInterrupt::new_err(())),
        e => to_py(e),
    })
}

/// A `DMPError` for a malformed argument detected at the boundary.
pub fn bad(name: &str, reason: String) -> PyErr {
    DMPError::new_err(format!("{name}: {reason}"))
}

/// A 3-vector from a `(3,)` float64 array.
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

/// The caller's output buffer: a writeable float64 array of shape `(n,)`.
#[inline]
pub fn writable<'py>(obj: &Bound<'py, PyAny>, n: usize) -> PyResult<PyReadwriteArray1<'py, f64>> {
    obj.extract::<PyReadwriteArray1<'py, f64>>().map_err(|_| {
        bad(
            "out",
            format!(
                "must be a writeable, contiguous float64 numpy array of shape ({n},), got {}",
                type_name(obj)
            ),
        )
    })
}

/// Every runner's `step_into`: parse `dt` and the caller's `(N,)` buffer, then advance and
/// write the state into it (no allocation).
#[inline]
pub fn step_into<const N: usize>(
    dt: &Bound<'_, PyAny>,
    out: &Bound<'_, PyAny>,
    run: impl FnOnce(f64, &mut [f64; N]) -> Result<(), DmpError>,
) -> PyResult<()> {
    let dt = real(dt, "dt")?;
    let mut out = writable(out, N)?;
    let o = out
        .as_slice_mut()
        .ok()
        .and_then(|s| <&mut [f64; N]>::try_from(s).ok())
        .ok_or_else(|| {
            bad(
                "out",
                format!("must be a contiguous float64 array of shape ({N},)"),
            )
        })?;
    run(dt, o).map_err(to_py)
}

/// A real vector from any array-like the runners get from users (list, tuple, array of any
/// real dtype), copied into `out`. An exact float64 ndarray is read directly (the control-loop
/// path); anything else is converted by NumPy, but complex values (NumPy would drop the
/// imaginary part with only a warning) and masked values (NumPy would drop the mask) are
/// refused.
fn real_vector_any(
    obj: &Bound<'_, PyAny>,
    name: &str,
    what: &str,
    out: &mut [f64],
) -> PyResult<()> {
    let py = obj.py();
    // SAFETY: PyArray_CheckExact only compares the object's type pointer.
    let exact = unsafe { numpy::npyffi::PyArray_CheckExact(py, obj.as_ptr()) } != 0;
    let plain = exact && obj.cast::<numpy::PyArray1<f64>>().is_ok();
    if !plain {
        let np = py.import("numpy")?;
        if np.call_method1("iscomplexobj", (obj,))?.is_truthy()? {
            return Err(bad(
                name,
                format!("complex values are not accepted; give {what}"),
            ));
        }
        if np
            .getattr("ma")?
            .call_method1("is_masked", (obj,))?
            .is_truthy()?
        {
            return Err(bad(
                name,
                "has masked values; fill or drop them before passing the array".into(),
            ));
        }
    }
    let a = obj
        .extract::<PyArrayLike1<'_, f64, AllowTypeChange>>()
        .map_err(|_| bad(name, format!("expected an array-like of {what}")))?;
    let v = a.as_array();
    if v.len() != out.len() {
        return Err(bad(
            name,
            format!(
                "expected shape ({},) ({what}), got ({},)",
                out.len(),
                v.len()
            ),
        ));
    }
    for (o, x) in out.iter_mut().zip(v.iter()) {
        *o = *x;
    }
    Ok(())
}

/// A 3-vector from any array-like (see [`real_vector_any`]): for the runners, which users call
/// directly.
pub fn vec3_any(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vector3<f64>> {
    let mut v = [0.0; 3];
    real_vector_any(obj, name, "3 real numbers", &mut v)?;
    Ok(Vector3::from(v))
}

/// A quaternion `[w, x, y, z]` from any array-like.
pub fn quat4_any(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<[f64; 4]> {
    let mut v = [0.0; 4];
    real_vector_any(obj, name, "4 real numbers (w, x, y, z)", &mut v)?;
    Ok(v)
}

/// A `(T, D)` float64 array as rows; no copy when it is C-contiguous.
pub fn rows<'a, T: bytemuck::Pod>(
    a: &'a PyReadonlyArray2<'_, f64>,
    width: usize,
    name: &str,
) -> PyResult<std::borrow::Cow<'a, [T]>> {
    let shape = a.as_array().dim();
    let shape = [shape.0, shape.1];
    if shape[1] != width {
        return Err(bad(
            name,
            format!(
                "expected shape (T, {width}), got ({}, {})",
                shape[0], shape[1]
            ),
        ));
    }
    let err = |e: bytemuck::PodCastError| bad(name, format!("cannot view as rows: {e}"));
    match a.as_slice() {
        Ok(s) => Ok(std::borrow::Cow::Borrowed(
            bytemuck::try_cast_slice::<f64, T>(s).map_err(err)?,
        )),
        Err(_) => {
            let flat: Vec<f64> = a.as_array().iter().copied().collect();
            Ok(std::borrow::Cow::Owned(
                bytemuck::try_cast_slice::<f64, T>(&flat)
                    .map_err(err)?
                    .to_vec(),
            ))
        }
    }
}

/// A 1-D float64 array as a slice (copied only when strided).
pub fn slice1<'a>(a: &'a PyReadonlyArray1<'_, f64>) -> std::borrow::Cow<'a, [f64]> {
    match a.as_slice() {
        Ok(s) => std::borrow::Cow::Borrowed(s),
        Err(_) => std::borrow::Cow::Owned(a.as_array().to_vec()),
    }
}

/// The rotation tuple `(kind, v1, v2, m)` of ARCHITECTURE.md.
pub type RotationArg<'py> = (
    String,
    Option<PyReadonlyArray1<'py, f64>>,
    Option<PyReadonlyArray1<'py, f64>>,
    Option<PyReadonlyArray2<'py, f64>>,
);

/// Parses a rotation tuple.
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
                .ok_or_else(|| bad("rotation", "custom needs a (3, 3) matrix".into()))?
                .as_array();
            if a.shape() != [3, 3] {
                return Err(bad(
                    "rotation",
                    format!("a custom R_g must have shape (3, 3), got {:?}", a.shape()),
                ));
            }
            RotationSpec::Custom(Matrix3::from_fn(|i, j| a[[i, j]]))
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
) -> PyResult<ExecOptions> {
    Ok(ExecOptions {
        tau,
        rotation: rotation(rot)?,
        integrator: Integrator::parse(integrator).map_err(to_py)?,
        initial_velocity: InitialVelocity::parse(initial_velocity).map_err(to_py)?,
        branch: Branch::parse(branch).map_err(to_py)?,
    })
}

/// Moves a flat row-major buffer out as a `(rows, width)` array (no copy).
pub fn out2(py: Python<'_>, v: Vec<f64>, width: usize) -> PyResult<Bound<'_, PyArray2<f64>>> {
    let n = v.len() / width;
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

/// A 3-vector as a new `(3,)` array.
pub fn vec_out(py: Python<'_>, v: Vector3<f64>) -> Bound<'_, PyArray1<f64>> {
    PyArray1::from_slice(py, v.as_slice())
}

/// `(N, 3)` rows of 3-vectors as a new array.
pub fn rows_out<'py>(py: Python<'py>, v: &[Vector3<f64>]) -> PyResult<Bound<'py, PyArray2<f64>>> {
    out2(py, bytemuck::cast_slice::<Vector3<f64>, f64>(v).to_vec(), 3)
}

/// A `(3, 3)` matrix as a new array (C order).
pub fn mat_out(py: Python<'_>, m: Matrix3<f64>) -> PyResult<Bound<'_, PyArray2<f64>>> {
    out2(py, (0..9).map(|k| m[(k / 3, k % 3)]).collect(), 3)
}
