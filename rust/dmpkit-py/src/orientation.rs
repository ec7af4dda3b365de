//! `OrientationEngine` / `OrientationRunner`: thin newtypes over the core's orientation DMP.

use dmpkit_core::{
    FittedSystem, OrientationDmp, OrientationFit, OrientationRunner as CoreRunner, U3,
};
use numpy::{PyArray1, PyArray2, PyArray3, PyReadonlyArray1, PyReadonlyArray2, PyReadonlyArray3};
use pyo3::prelude::*;

use crate::convert::{
    all_absent, fixed, opt_fixed, out1, out2, out3, quat4, quats, real, slice1, slice3, step_into,
    vec_out, weight_matrix, ExecArg, ParamsArg, Shared,
};
use crate::errors::{long_call, to_py, Res};
use crate::fitted::part_getters;

type Traj<'py> = (
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray2<f64>>,
);
type BatchTraj<'py> = (
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray3<f64>>,
    Bound<'py, PyArray3<f64>>,
    Bound<'py, PyArray3<f64>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray3<f64>>,
);

/// Unit-quaternion orientation DMP engine (math.md §4, 6, 7).
#[pyclass(module = "dmpkit._core", name = "OrientationEngine", frozen)]
pub struct OrientationEngine {
    pub inner: Shared<OrientationDmp>,
}

impl OrientationEngine {
    fn with_fit<R>(&self, g: impl FnOnce(&OrientationFit) -> R) -> PyResult<R> {
        self.inner.with(|d| d.fitted().map(g)).ok_or_else(|| {
            to_py(dmpkit_core::DmpError::NotFitted {
                what: "orientation DMP",
            })
        })
    }
    fn with_sys<R>(&self, g: impl FnOnce(&FittedSystem<U3>) -> R) -> PyResult<R> {
        self.with_fit(|f| g(&f.sys))
    }
}

part_getters!(OrientationEngine);

#[pymethods]
impl OrientationEngine {
    /// An unfitted engine of the model's parameters (a mapping, see `PositionEngine`).
    #[new]
    fn new(params: ParamsArg) -> Self {
        OrientationEngine {
            inner: Shared::new(OrientationDmp::new(params.0)),
        }
    }

    #[pyo3(signature = (t, q, tau_demo=None))]
    fn fit(
        &self,
        t: PyReadonlyArray1<'_, f64>,
        q: PyReadonlyArray2<'_, f64>,
        tau_demo: Option<f64>,
    ) -> PyResult<Vec<String>> {
        let py = t.py();
        let t = slice1(&t);
        let q = quats(&q, "q", "T")?;
        let mut model = self.inner.get();
        let warnings = long_call(py, || model.fit(&t, &q, tau_demo))?;
        self.inner.set(model);
        Ok(warnings)
    }

    /// The model in the versioned JSON format of FORMAT.md.
    fn to_json(&self) -> Res<String> {
        Ok(dmpkit_core::to_json(&dmpkit_core::Model::Orientation(
            self.inner.get(),
        ))?)
    }

    #[getter]
    fn fitted(&self) -> bool {
        self.inner.with(|d| d.fitted().is_some())
    }
    #[getter]
    fn demo_start<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        self.with_fit(|f| PyArray1::from_slice(py, &f.start.to_array()))
    }
    #[getter]
    fn demo_goal<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        self.with_fit(|f| PyArray1::from_slice(py, &f.goal.to_array()))
    }
    #[getter]
    fn demo_initial_error<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        self.with_fit(|f| vec_out(py, f.initial_error.as_slice()))
    }

    /// The rollout from `q_start` to `q_goal` (4,) with `options`: `t`, `quat (K+1, 4)`,
    /// `omega`, `omega_dot (K+1, 3)`, `phase`, `error (K+1, 3)`.
    fn rollout<'py>(
        &self,
        q_start: PyReadonlyArray1<'py, f64>,
        q_goal: PyReadonlyArray1<'py, f64>,
        options: ExecArg,
    ) -> Res<Traj<'py>> {
        let py = q_start.py();
        let (a, b) = (quat4(&q_start, "q_start")?, quat4(&q_goal, "q_goal")?);
        let inner = self.inner.get();
        let tr = long_call(py, || inner.rollout(a, b, &options.0))?;
        Ok((
            out1(py, tr.t),
            out2(py, tr.quat, 4)?,
            out2(py, tr.omega, 3)?,
            out2(py, tr.omega_dot, 3)?,
            out1(py, tr.phase),
            out2(py, tr.error, 3)?,
        ))
    }

    /// Rollouts from `q_starts` to `q_goals` (B, 4), item `b` with `weights[b]` (B, N, 3)
    /// when given; the arrays of [`OrientationEngine::rollout`] with a leading axis B.
    #[pyo3(signature = (q_starts, q_goals, options, weights=None))]
    fn rollout_batch<'py>(
        &self,
        q_starts: PyReadonlyArray2<'py, f64>,
        q_goals: PyReadonlyArray2<'py, f64>,
        options: ExecArg,
        weights: Option<PyReadonlyArray3<'py, f64>>,
    ) -> Res<BatchTraj<'py>> {
        let py = q_starts.py();
        let a = quats(&q_starts, "q_starts", "B")?;
        let b = quats(&q_goals, "q_goals", "B")?;
        let w = match &weights {
            Some(arr) => {
                let shape = self.with_sys(|s| (s.weights.ncols(), 3))?;
                Some(slice3(arr, shape, "weights")?.0)
            }
            None => None,
        };
        let inner = self.inner.get();
        let n = a.len();
        let opts = &options.0;
        let tr = long_call(py, || match &w {
            Some(w) => inner.rollout_batch_weights(&a, &b, w, opts),
            None => inner.rollout_batch(&a, &b, opts),
        })?;
        let k = tr.t.len();
        Ok((
            out1(py, tr.t),
            out3(py, tr.quat, n, k, 4)?,
            out3(py, tr.omega, n, k, 3)?,
            out3(py, tr.omega_dot, n, k, 3)?,
            out1(py, tr.phase),
            out3(py, tr.error, n, k, 3)?,
        ))
    }

    /// A copy with other weights `(N, 3)`: the same demonstration, basis and gains.
    fn with_weights(&self, weights: PyReadonlyArray2<'_, f64>) -> Res<Self> {
        let n = self.with_sys(|s| s.weights.ncols())?;
        let w = weight_matrix(&weights, (n, 3), "weights")?;
        Ok(OrientationEngine {
            inner: Shared::new(self.inner.with(|d| d.with_weights(&w))?),
        })
    }

    /// A runner at the start state from `q_start` to `q_goal` (4,) with `options`.
    fn start(
        &self,
        q_start: PyReadonlyArray1<'_, f64>,
        q_goal: PyReadonlyArray1<'_, f64>,
        options: ExecArg,
    ) -> Res<OrientationRunner> {
        let (a, b) = (quat4(&q_start, "q_start")?, quat4(&q_goal, "q_goal")?);
        Ok(OrientationRunner {
            inner: self.inner.with(|d| d.start(a, b, &options.0))?,
        })
    }
}

/// An orientation DMP stepped inside a control loop; `step` does not allocate.
#[pyclass(module = "dmpkit._core", name = "OrientationRunner")]
#[derive(Clone)]
pub struct OrientationRunner {
    /// The core runner.
    pub inner: CoreRunner,
}

#[pymethods]
impl OrientationRunner {
    /// Advances by `dt`, optionally from a measured orientation and angular velocity, with
    /// phase stopping and a coupling term (math.md §11).
    #[pyo3(signature = (dt, q=None, omega=None, actual_q=None, coupling=None))]
    fn step(
        &mut self,
        dt: &Bound<'_, PyAny>,
        q: Option<&Bound<'_, PyAny>>,
        omega: Option<&Bound<'_, PyAny>>,
        actual_q: Option<&Bound<'_, PyAny>>,
        coupling: Option<&Bound<'_, PyAny>>,
    ) -> Res<()> {
        let dt = real(dt, "dt")?;
        if all_absent(&[q, omega, actual_q, coupling]) {
            return Ok(self.inner.step(dt)?);
        }
        let fed = Fed::read(q, omega, actual_q, coupling)?;
        Ok(fed.step(&mut self.inner, dt)?)
    }

    /// [`step`], then writes `quat (4), omega (3), omega_dot (3), phase` into `out` (11,).
    #[pyo3(signature = (dt, out, q=None, omega=None, actual_q=None, coupling=None))]
    fn step_into(
        &mut self,
        dt: &Bound<'_, PyAny>,
        out: &Bound<'_, PyAny>,
        q: Option<&Bound<'_, PyAny>>,
        omega: Option<&Bound<'_, PyAny>>,
        actual_q: Option<&Bound<'_, PyAny>>,
        coupling: Option<&Bound<'_, PyAny>>,
    ) -> Res<()> {
        let fed = if all_absent(&[q, omega, actual_q, coupling]) {
            None
        } else {
            Some(Fed::read(q, omega, actual_q, coupling)?)
        };
        step_into(dt, out, 11, |dt, o| {
            match &fed {
                Some(f) => f.step(&mut self.inner, dt)?,
                None => self.inner.step(dt)?,
            }
            let mut buf = [0.0; 11];
            self.inner.write_state(&mut buf);
            o.copy_from_slice(&buf);
            Ok(())
        })
    }

    /// Changes the goal `(4,)`, `w, x, y, z` (see the core's `OrientationRunner::set_goal`).
    fn set_goal(&mut self, q_goal: &Bound<'_, PyAny>) -> Res<()> {
        Ok(self.inner.set_goal(fixed(q_goal, "q_goal")?)?)
    }

    #[getter]
    fn quat<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, &self.inner.sample().0.to_array())
    }
    #[getter]
    fn omega<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, self.inner.sample().1.as_slice())
    }
    #[getter]
    fn omega_dot<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, self.inner.sample().2.as_slice())
    }
    #[getter]
    fn error<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, self.inner.error().as_slice())
    }
    #[getter]
    fn phase(&self) -> f64 {
        self.inner.phase()
    }
    #[getter]
    fn t(&self) -> f64 {
        self.inner.time()
    }
    #[getter]
    fn goal<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, &self.inner.goal().to_array())
    }
    #[getter]
    fn current_goal<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, &self.inner.current_goal().to_array())
    }
    fn __repr__(&self) -> String {
        format!(
            "OrientationRunner(t={:?} s, phase={:.4}, goal={:?})",
            self.inner.time(),
            self.inner.phase(),
            self.inner.goal().to_array()
        )
    }
    #[getter]
    fn tau(&self) -> f64 {
        self.inner.tau()
    }
}

/// The optional inputs of an orientation step, read onto the stack (no allocation).
struct Fed {
    q: Option<[f64; 4]>,
    omega: Option<[f64; 3]>,
    actual_q: Option<[f64; 4]>,
    coupling: Option<[f64; 3]>,
}

impl Fed {
    fn read(
        q: Option<&Bound<'_, PyAny>>,
        omega: Option<&Bound<'_, PyAny>>,
        actual_q: Option<&Bound<'_, PyAny>>,
        coupling: Option<&Bound<'_, PyAny>>,
    ) -> Res<Fed> {
        Ok(Fed {
            q: opt_fixed(q, "q")?,
            omega: opt_fixed(omega, "omega")?,
            actual_q: opt_fixed(actual_q, "actual_q")?,
            coupling: opt_fixed(coupling, "coupling")?,
        })
    }

    fn step(&self, run: &mut CoreRunner, dt: f64) -> Result<(), dmpkit_core::DmpError> {
        run.step_with(
            dt,
            self.q,
            self.omega,
            self.actual_q,
            self.coupling.as_ref().map(|c| &c[..]),
        )
    }
}
