//! `PositionEngine` / `PositionRunner`: thin newtypes over the core's position DMP.

use dmpkit_core::{DmpConfig, Formulation, PositionDmp, PositionRunner as CoreRunner, TrainMethod};
use nalgebra::Vector3;
use numpy::{PyArray1, PyArray2, PyArray3, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;

use crate::convert::{
    bad, exec_options, long_call, out1, out2, out3, real, rows, rows_out, slice1, to_py, vec3,
    vec3_any, vec_out, RotationArg, Shared,
};

/// Checked `DmpConfig` from the constructor's arguments (shared by the three engines).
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
) -> PyResult<DmpConfig> {
    if !(2..=1_000_000).contains(&n_kernels) {
        return Err(bad(
            "n_kernels",
            format!("must be an integer in [2, 1000000], got {n_kernels}"),
        ));
    }
    DmpConfig::new(
        n_kernels as usize,
        alpha_z,
        beta_z,
        alpha_x,
        Formulation::parse(formulation).map_err(to_py)?,
        TrainMethod::parse(train).map_err(to_py)?,
        ridge,
        kernel_width,
    )
    .map_err(to_py)
}

type Traj<'py> = (
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray1<f64>>,
);
type BatchTraj<'py> = (
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray3<f64>>,
    Bound<'py, PyArray3<f64>>,
    Bound<'py, PyArray3<f64>>,
    Bound<'py, PyArray1<f64>>,
);

/// Position DMP engine (SPEC 3, 6, 7). See ARCHITECTURE.md "The engine interface".
#[pyclass(module = "dmpkit._core", name = "PositionEngine", frozen)]
pub struct PositionEngine {
    pub inner: Shared<PositionDmp>,
}

impl PositionEngine {
    fn with_fit<R>(&self, g: impl FnOnce(&dmpkit_core::PositionFit) -> R) -> PyResult<R> {
        self.inner.with(|d| d.fitted().map(g)).ok_or_else(|| {
            to_py(dmpkit_core::DmpError::NotFitted {
                what: "position DMP",
            })
        })
    }
}

#[pymethods]
impl PositionEngine {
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
        Ok(PositionEngine {
            inner: Shared::new(PositionDmp::new(cfg)),
        })
    }

    #[pyo3(signature = (t, y, y_dot=None, y_ddot=None, tau_demo=None))]
    fn fit(
        &self,
        py: Python<'_>,
        t: PyReadonlyArray1<'_, f64>,
        y: PyReadonlyArray2<'_, f64>,
        y_dot: Option<PyReadonlyArray2<'_, f64>>,
        y_ddot: Option<PyReadonlyArray2<'_, f64>>,
        tau_demo: Option<f64>,
    ) -> PyResult<Vec<String>> {
        let t = slice1(&t);
        let y = rows::<Vector3<f64>>(&y, 3, "y")?;
        let yd = y_dot
            .as_ref()
            .map(|a| rows::<Vector3<f64>>(a, 3, "y_dot"))
            .transpose()?;
        let ydd = y_ddot
            .as_ref()
            .map(|a| rows::<Vector3<f64>>(a, 3, "y_ddot"))
            .transpose()?;
        let mut model = self.inner.get();
        let warnings = long_call(py, || {
            model.fit(&t, &y, yd.as_deref(), ydd.as_deref(), tau_demo)
        })?;
        self.inner.set(model);
        Ok(warnings)
    }

    /// The model in the versioned JSON format of FORMAT.md.
    fn to_json(&self) -> PyResult<String> {
        dmpkit_core::to_json(&dmpkit_core::Model::Position(self.inner.get())).map_err(to_py)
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
        self.with_fit(|f| vec_out(py, f.start))
    }
    #[getter]
    fn demo_goal<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        self.with_fit(|f| vec_out(py, f.goal))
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
        start: PyReadonlyArray1<'py, f64>,
        goal: PyReadonlyArray1<'py, f64>,
        dt: f64,
        tau: Option<f64>,
        duration: Option<f64>,
        rotation: RotationArg<'py>,
        integrator: &str,
        initial_velocity: &str,
    ) -> PyResult<Traj<'py>> {
        let (s, g) = (vec3(&start, "start")?, vec3(&goal, "goal")?);
        let opts = exec_options(tau, &rotation, integrator, initial_velocity, "demo")?;
        let inner = self.inner.get();
        let tr = long_call(py, || inner.rollout(&s, &g, dt, duration, &opts))?;
        Ok((
            out1(py, tr.t),
            out2(py, tr.pos, 3)?,
            out2(py, tr.vel, 3)?,
            out2(py, tr.acc, 3)?,
            out1(py, tr.phase),
        ))
    }

    #[allow(clippy::too_many_arguments)]
    fn rollout_batch<'py>(
        &self,
        py: Python<'py>,
        starts: PyReadonlyArray2<'py, f64>,
        goals: PyReadonlyArray2<'py, f64>,
        dt: f64,
        tau: Option<f64>,
        duration: Option<f64>,
        rotation: RotationArg<'py>,
        integrator: &str,
        initial_velocity: &str,
    ) -> PyResult<BatchTraj<'py>> {
        let s = rows::<Vector3<f64>>(&starts, 3, "starts")?;
        let g = rows::<Vector3<f64>>(&goals, 3, "goals")?;
        let opts = exec_options(tau, &rotation, integrator, initial_velocity, "demo")?;
        let inner = self.inner.get();
        let b = s.len();
        let tr = long_call(py, || inner.rollout_batch(&s, &g, dt, duration, &opts))?;
        let k = tr.t.len();
        Ok((
            out1(py, tr.t),
            out3(py, tr.pos, b, k, 3)?,
            out3(py, tr.vel, b, k, 3)?,
            out3(py, tr.acc, b, k, 3)?,
            out1(py, tr.phase),
        ))
    }

    fn start(
        &self,
        start: PyReadonlyArray1<'_, f64>,
        goal: PyReadonlyArray1<'_, f64>,
        tau: Option<f64>,
        rotation: RotationArg<'_>,
        integrator: &str,
        initial_velocity: &str,
    ) -> PyResult<PositionRunner> {
        let (s, g) = (vec3(&start, "start")?, vec3(&goal, "goal")?);
        let opts = exec_options(tau, &rotation, integrator, initial_velocity, "demo")?;
        Ok(PositionRunner {
            inner: self.inner.with(|d| d.start(&s, &g, &opts)).map_err(to_py)?,
        })
    }
}

/// A position DMP stepped inside a control loop; `step` does not allocate.
#[pyclass(module = "dmpkit._core", name = "PositionRunner")]
#[derive(Clone)]
pub struct PositionRunner {
    pub inner: CoreRunner,
}

#[pymethods]
impl PositionRunner {
    /// Advances by `dt` seconds.
    fn step(&mut self, dt: &Bound<'_, PyAny>) -> PyResult<()> {
        self.inner.step(real(dt, "dt")?).map_err(to_py)
    }

    /// Advances by `dt` and writes `pos (3), vel (3), acc (3), phase` into `out` (10,).
    fn step_into(&mut self, dt: &Bound<'_, PyAny>, out: &Bound<'_, PyAny>) -> PyResult<()> {
        crate::convert::step_into::<10>(dt, out, |dt, o| {
            self.inner.step(dt)?;
            self.inner.write_state(o);
            Ok(())
        })
    }

    fn set_goal(&mut self, goal: &Bound<'_, PyAny>) -> PyResult<()> {
        self.inner.set_goal(&vec3_any(goal, "goal")?).map_err(to_py)
    }

    #[getter]
    fn pos<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, self.inner.pos())
    }
    #[getter]
    fn vel<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, self.inner.vel())
    }
    #[getter]
    fn acc<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, self.inner.acc())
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
        vec_out(py, self.inner.goal())
    }
    #[getter]
    fn tau(&self) -> f64 {
        self.inner.tau()
    }
}
