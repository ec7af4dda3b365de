//! `OrientationEngine` / `OrientationRunner`: thin newtypes over the core's orientation DMP.

use dmpkit_core::{OrientationDmp, OrientationFit, OrientationRunner as CoreRunner};
use numpy::{PyArray1, PyArray2, PyArray3, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;

use crate::convert::{
    exec_options, long_call, out1, out2, out3, quat4, quat4_any, real, rows, rows_out, slice1,
    to_py, vec_out, RotationArg, Shared,
};
use crate::position::config;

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

/// Unit-quaternion orientation DMP engine (SPEC 4, 6, 7).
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
}

#[pymethods]
impl OrientationEngine {
    #[new]
    #[allow(clippy::too_many_arguments)]
    fn new(
        n_kernels: i64,
        alpha_z: f64,
        beta_z: f64,
        alpha_x: f64,
        formulation: &str,
        train: &str,
        ridge: f64,
        kernel_width: f64,
    ) -> PyResult<Self> {
        let cfg = config(
            n_kernels,
            alpha_z,
            beta_z,
            alpha_x,
            formulation,
            train,
            ridge,
            kernel_width,
        )?;
        Ok(OrientationEngine {
            inner: Shared::new(OrientationDmp::new(cfg)),
        })
    }

    #[pyo3(signature = (t, q, tau_demo=None))]
    fn fit(
        &self,
        py: Python<'_>,
        t: PyReadonlyArray1<'_, f64>,
        q: PyReadonlyArray2<'_, f64>,
        tau_demo: Option<f64>,
    ) -> PyResult<Vec<String>> {
        let t = slice1(&t);
        let q = rows::<[f64; 4]>(&q, 4, "q")?;
        let mut model = self.inner.get();
        let warnings = long_call(py, || model.fit(&t, &q, tau_demo))?;
        self.inner.set(model);
        Ok(warnings)
    }

    /// The model in the versioned JSON format of FORMAT.md.
    fn to_json(&self) -> PyResult<String> {
        dmpkit_core::to_json(&dmpkit_core::Model::Orientation(self.inner.get())).map_err(to_py)
    }

    #[getter]
    fn fitted(&self) -> bool {
        self.inner.with(|d| d.fitted().is_some())
    }
    #[getter]
    fn weights<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        self.with_fit(|f| rows_out(py, &f.sys.weights))?
    }
    #[getter]
    fn centers<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        self.with_fit(|f| PyArray1::from_slice(py, &f.sys.basis.centers))
    }
    #[getter]
    fn widths<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        self.with_fit(|f| PyArray1::from_slice(py, &f.sys.basis.widths))
    }
    #[getter]
    fn tau_demo(&self) -> PyResult<f64> {
        self.with_fit(|f| f.sys.tau_demo)
    }
    #[getter]
    fn duration_demo(&self) -> PyResult<f64> {
        self.with_fit(|f| f.sys.duration_demo)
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
        self.with_fit(|f| vec_out(py, f.initial_error))
    }
    #[getter]
    fn demo_initial_velocity<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        self.with_fit(|f| vec_out(py, f.sys.initial_velocity))
    }
    #[getter]
    fn demo_plane_normal<'py>(
        &self,
        py: Python<'py>,
    ) -> PyResult<Option<Bound<'py, PyArray1<f64>>>> {
        self.with_fit(|f| f.sys.plane_normal.map(|n| vec_out(py, n)))
    }

    #[allow(clippy::too_many_arguments)]
    fn rollout<'py>(
        &self,
        py: Python<'py>,
        q_start: PyReadonlyArray1<'py, f64>,
        q_goal: PyReadonlyArray1<'py, f64>,
        dt: f64,
        tau: Option<f64>,
        duration: Option<f64>,
        rotation: RotationArg<'py>,
        integrator: &str,
        initial_velocity: &str,
        branch: &str,
    ) -> PyResult<Traj<'py>> {
        let (a, b) = (quat4(&q_start, "q_start")?, quat4(&q_goal, "q_goal")?);
        let opts = exec_options(tau, &rotation, integrator, initial_velocity, branch)?;
        let inner = self.inner.get();
        let tr = long_call(py, || inner.rollout(a, b, dt, duration, &opts))?;
        Ok((
            out1(py, tr.t),
            out2(py, tr.quat, 4)?,
            out2(py, tr.omega, 3)?,
            out2(py, tr.omega_dot, 3)?,
            out1(py, tr.phase),
            out2(py, tr.error, 3)?,
        ))
    }

    #[allow(clippy::too_many_arguments)]
    fn rollout_batch<'py>(
        &self,
        py: Python<'py>,
        q_starts: PyReadonlyArray2<'py, f64>,
        q_goals: PyReadonlyArray2<'py, f64>,
        dt: f64,
        tau: Option<f64>,
        duration: Option<f64>,
        rotation: RotationArg<'py>,
        integrator: &str,
        initial_velocity: &str,
        branch: &str,
    ) -> PyResult<BatchTraj<'py>> {
        let a = rows::<[f64; 4]>(&q_starts, 4, "q_starts")?;
        let b = rows::<[f64; 4]>(&q_goals, 4, "q_goals")?;
        let opts = exec_options(tau, &rotation, integrator, initial_velocity, branch)?;
        let inner = self.inner.get();
        let n = a.len();
        let tr = long_call(py, || inner.rollout_batch(&a, &b, dt, duration, &opts))?;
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

    #[allow(clippy::too_many_arguments)]
    fn start(
        &self,
        q_start: PyReadonlyArray1<'_, f64>,
        q_goal: PyReadonlyArray1<'_, f64>,
        tau: Option<f64>,
        rotation: RotationArg<'_>,
        integrator: &str,
        initial_velocity: &str,
        branch: &str,
    ) -> PyResult<OrientationRunner> {
        let (a, b) = (quat4(&q_start, "q_start")?, quat4(&q_goal, "q_goal")?);
        let opts = exec_options(tau, &rotation, integrator, initial_velocity, branch)?;
        Ok(OrientationRunner {
            inner: self.inner.with(|d| d.start(a, b, &opts)).map_err(to_py)?,
        })
    }
}

/// An orientation DMP stepped inside a control loop; `step` does not allocate.
#[pyclass(module = "dmpkit._core", name = "OrientationRunner")]
#[derive(Clone)]
pub struct OrientationRunner {
    pub inner: CoreRunner,
}

#[pymethods]
impl OrientationRunner {
    fn step(&mut self, dt: &Bound<'_, PyAny>) -> PyResult<()> {
        self.inner.step(real(dt, "dt")?).map_err(to_py)
    }

    /// Advances by `dt` and writes `quat (4), omega (3), omega_dot (3), phase` into `out` (11,).
    fn step_into(&mut self, dt: &Bound<'_, PyAny>, out: &Bound<'_, PyAny>) -> PyResult<()> {
        crate::convert::step_into::<11>(dt, out, |dt, o| {
            self.inner.step(dt)?;
            self.inner.write_state(o);
            Ok(())
        })
    }

    fn set_goal(&mut self, q_goal: &Bound<'_, PyAny>) -> PyResult<()> {
        self.inner
            .set_goal(quat4_any(q_goal, "q_goal")?)
            .map_err(to_py)
    }

    #[getter]
    fn quat<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.inner.sample().0.to_array())
    }
    #[getter]
    fn omega<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, self.inner.sample().1)
    }
    #[getter]
    fn omega_dot<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, self.inner.sample().2)
    }
    #[getter]
    fn error<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, self.inner.error())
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
        PyArray1::from_slice(py, &self.inner.goal().to_array())
    }
    #[getter]
    fn tau(&self) -> f64 {
        self.inner.tau()
    }
}
