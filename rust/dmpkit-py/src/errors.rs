//! The one error mapping of the binding, and long calls without the GIL that Ctrl-C can stop.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};

use dmpkit_core::DmpError;
use pyo3::exceptions::{PyKeyboardInterrupt, PyMemoryError};
use pyo3::prelude::*;

pyo3::import_exception!(dmpkit._errors, DMPError);

/// An error of a binding method: from the core (mapped by [`to_py`]) or from Python itself
/// (an argument that does not convert). `?` works on both in a method returning [`Res`].
pub enum BindError {
    /// A refusal of the core.
    Core(DmpError),
    /// A Python exception, passed through.
    Py(PyErr),
}

impl From<DmpError> for BindError {
    fn from(e: DmpError) -> Self {
        BindError::Core(e)
    }
}

impl From<PyErr> for BindError {
    fn from(e: PyErr) -> Self {
        BindError::Py(e)
    }
}

impl From<BindError> for PyErr {
    fn from(e: BindError) -> Self {
        match e {
            BindError::Core(e) => to_py(e),
            BindError::Py(e) => e,
        }
    }
}

/// The result of a binding method.
pub type Res<T> = Result<T, BindError>;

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

/// A `DMPError` for a malformed argument detected at the boundary.
pub fn invalid_input(name: &str, reason: String) -> PyErr {
    DMPError::new_err(format!("{name}: {reason}"))
}

/// The Python thread id of the interpreter's main thread (where signal handlers run), read at
/// module import and again in a forked child (whose main thread is the thread that forked,
/// possibly not the parent's main thread).
static MAIN_THREAD: AtomicU64 = AtomicU64::new(0);

/// Records the main thread's id now.
fn record_main_thread(py: Python<'_>) -> PyResult<()> {
    let ident: u64 = py
        .import("threading")?
        .call_method0("main_thread")?
        .getattr("ident")?
        .extract()?;
    MAIN_THREAD.store(ident, Ordering::Relaxed);
    Ok(())
}

/// `os.register_at_fork(after_in_child=...)`'s callback: the child's main thread.
#[pyfunction]
fn refresh_main_thread(py: Python<'_>) -> PyResult<()> {
    record_main_thread(py)
}

/// Records the main thread's id (module initialisation) and keeps it right across `fork`.
pub fn init_main_thread(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    record_main_thread(py)?;
    let hook = wrap_pyfunction!(refresh_main_thread, m)?;
    let os = py.import("os")?;
    if os.hasattr("register_at_fork")? {
        let kwargs = pyo3::types::PyDict::new(py);
        kwargs.set_item("after_in_child", hook)?;
        os.call_method("register_at_fork", (), Some(&kwargs))?;
    }
    Ok(())
}

fn on_main_thread() -> bool {
    // SAFETY: PyThread_get_thread_ident only reads the calling thread's id.
    let me = unsafe { pyo3::ffi::PyThread_get_thread_ident() };
    MAIN_THREAD.load(Ordering::Relaxed) == me as u64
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
