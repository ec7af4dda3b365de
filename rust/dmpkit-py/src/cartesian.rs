//! `CartesianEngine` / `CartesianRunner`: position and orientation on one phase.

use dmpkit_core::{CartesianDmp, CartesianRunner as CoreRunner};
use numpy::{PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;

use crate::convert::{
    exec_options, long_call, out1, out2, quat4, quat4_any, real, rotation, rows, slice1, to_py,
    vec3, vec3_any, RotationArg, Shared,
};
use crate::orientation::OrientationEngine;
use crate::position::{config, PositionEngine};

type Traj<'py> = (
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray2<f64>>,
);

/// Cartesian (position + orientation) DMP engine with one shared phase.
#[pyclass(module = "dmpkit._core", name = "CartesianEngine", frozen)]
pub struct CartesianEngine {
    pub inner: Shared<CartesianDmp>,
}

#[pymethods]
impl CartesianEngine {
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
        Ok(CartesianEngine {
            inner: Shared::new(CartesianDmp::new(cfg)),
        })
    }

    #[pyo3(signature = (t, y, q, y_dot=None, y_ddot=None, tau_demo=None))]
    #[allow(clippy::too_many_arguments)]
    fn fit(
        &self,
        py: Python<'_>,
        t: PyReadonlyArray1<'_, f64>,
        y: PyReadonlyArray2<'_, f64>,
        q: PyReadonlyArray2<'_, f64>,
        y_dot: Option<PyReadonlyArray2<'_, f64>>,
        y_ddot: Option<PyReadonlyArray2<'_, f64>>,
        tau_demo: Option<f64>,
    ) -> PyResult<Vec<String>> {
        let t = slice1(&t);
        let y = rows::<nalgebra::Vector3<f64>>(&y, 3, "y")?;
        let q = rows::<[f64; 4]>(&q, 4, "q")?;
        let yd = y_dot.as_ref().map(|a| rows(a, 3, "y_dot")).transpose()?;
        let ydd = y_ddot.as_ref().map(|a| rows(a, 3, "y_ddot")).transpose()?;
        let mut model = self.inner.get();
        let warnings = long_call(py, || {
            model.fit(&t, &y, &q, yd.as_deref(), ydd.as_deref(), tau_demo)
        })?;
        self.inner.set(model);
        Ok(warnings)
    }

    /// The model in the versioned JSON format of FORMAT.md.
    fn to_json(&self) -> PyResult<String> {
        dmpkit_core::to_json(&dmpkit_core::Model::Cartesian(self.inner.get())).map_err(to_py)
    }

    #[getter]
    fn fitted(&self) -> bool {
        self.inner
            .with(|d| d.position.fitted().is_some() && d.orientation.fitted().is_some())
    }
    #[getter]
    fn position(&self) -> PositionEngine {
        PositionEngine {
            inner: Shared::new(self.inner.get().position),
        }
    }
    #[getter]
    fn orientation(&self) -> OrientationEngine {
        OrientationEngine {
            inner: Shared::new(self.inner.get().orientation),
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn rollout<'py>(
        &self,
        py: Python<'py>,
        start: PyReadonlyArray1<'py, f64>,
        goal: PyReadonlyArray1<'py, f64>,
        q_start: PyReadonlyArray1<'py, f64>,
        q_goal: PyReadonlyArray1<'py, f64>,
        dt: f64,
        tau: Option<f64>,
        duration: Option<f64>,
        pos_rotation: RotationArg<'py>,
        ori_rotation: RotationArg<'py>,
        integrator: &str,
        initial_velocity: &str,
        branch: &str,
    ) -> PyResult<Traj<'py>> {
        let (s, g) = (vec3(&start, "start")?, vec3(&goal, "goal")?);
        let (a, b) = (quat4(&q_start, "q_start")?, quat4(&q_goal, "q_goal")?);
        let opts = exec_options(tau, &pos_rotation, integrator, initial_velocity, branch)?;
        let orot = rotation(&ori_rotation)?;
        let inner = self.inner.get();
        let (p, o) = long_call(py, || {
            inner.rollout(&s, &g, a, b, dt, duration, &opts, &orot)
        })?;
        Ok((
            out1(py, p.t),
            out2(py, p.pos, 3)?,
            out2(py, p.vel, 3)?,
            out2(py, p.acc, 3)?,
            out2(py, o.quat, 4)?,
            out2(py, o.omega, 3)?,
            out2(py, o.omega_dot, 3)?,
            out1(py, p.phase),
            out2(py, o.error, 3)?,
        ))
    }

    #[allow(clippy::too_many_arguments)]
    fn start(
        &self,
        start: PyReadonlyArray1<'_, f64>,
        goal: PyReadonlyArray1<'_, f64>,
        q_start: PyReadonlyArray1<'_, f64>,
        q_goal: PyReadonlyArray1<'_, f64>,
        tau: Option<f64>,
        pos_rotation: RotationArg<'_>,
        ori_rotation: RotationArg<'_>,
        integrator: &str,
        initial_velocity: &str,
        branch: &str,
    ) -> PyResult<CartesianRunner> {
        let (s, g) = (vec3(&start, "start")?, vec3(&goal, "goal")?);
        let (a, b) = (quat4(&q_start, "q_start")?, quat4(&q_goal, "q_goal")?);
        let opts = exec_options(tau, &pos_rotation, integrator, initial_velocity, branch)?;
        let orot = rotation(&ori_rotation)?;
        Ok(CartesianRunner {
            inner: self
                .inner
                .with(|d| d.start(&s, &g, a, b, &opts, &orot))
                .map_err(to_py)?,
        })
    }
}

/// Position and orientation stepped together; `step` does not allocate.
#[pyclass(module = "dmpkit._core", name = "CartesianRunner")]
#[derive(Clone)]
pub struct CartesianRunner {
    pub inner: CoreRunner,
}

#[pymethods]
impl CartesianRunner {
    fn step(&mut self, dt: &Bound<'_, PyAny>) -> PyResult<()> {
        self.inner.step(real(dt, "dt")?).map_err(to_py)
    }

    /// Advances by `dt` and writes `pos, vel, acc, quat, omega, omega_dot, phase` into `out` (20,).
    fn step_into(&mut self, dt: &Bound<'_, PyAny>, out: &Bound<'_, PyAny>) -> PyResult<()> {
        crate::convert::step_into::<20>(dt, out, |dt, o| {
            self.inner.step(dt)?;
            self.inner.write_state(o);
            Ok(())
        })
    }

    fn set_goal(&mut self, goal: &Bound<'_, PyAny>, q_goal: &Bound<'_, PyAny>) -> PyResult<()> {
        self.inner
            .set_goal(&vec3_any(goal, "goal")?, quat4_any(q_goal, "q_goal")?)
            .map_err(to_py)
    }

    /// The position part: a live, read-only view of this runner's state.
    #[getter]
    fn position(slf: &Bound<'_, Self>) -> CartesianPositionView {
        CartesianPositionView {
            runner: slf.clone().unbind(),
        }
    }
    /// The orientation part: a live, read-only view of this runner's state.
    #[getter]
    fn orientation(slf: &Bound<'_, Self>) -> CartesianOrientationView {
        CartesianOrientationView {
            runner: slf.clone().unbind(),
        }
    }
    /// The position goal.
    #[getter]
    fn goal<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        crate::convert::vec_out(py, self.inner.position.goal())
    }
    /// The orientation goal in the sign used for the output (`Q_g'`), `w, x, y, z`.
    #[getter]
    fn q_goal<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.inner.orientation.goal().to_array())
    }
    /// Temporal scaling τ (shared by both parts).
    #[getter]
    fn tau(&self) -> f64 {
        self.inner.position.tau()
    }
    #[getter]
    fn pos<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        crate::convert::vec_out(py, self.inner.position.pos())
    }
    #[getter]
    fn vel<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        crate::convert::vec_out(py, self.inner.position.vel())
    }
    #[getter]
    fn acc<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        crate::convert::vec_out(py, self.inner.position.acc())
    }
    #[getter]
    fn quat<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.inner.orientation.sample().0.to_array())
    }
    #[getter]
    fn omega<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        crate::convert::vec_out(py, self.inner.orientation.sample().1)
    }
    #[getter]
    fn omega_dot<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        crate::convert::vec_out(py, self.inner.orientation.sample().2)
    }
    #[getter]
    fn error<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        crate::convert::vec_out(py, self.inner.orientation.error())
    }
    #[getter]
    fn phase(&self) -> f64 {
        self.inner.position.phase()
    }
    #[getter]
    fn t(&self) -> f64 {
        self.inner.position.time()
    }
}

/// Refuses a state change through a part's view: the parts of a Cartesian runner share one
/// phase and are stepped together.
fn read_only(part: &str) -> PyErr {
    crate::convert::bad(
        part,
        "this is a read-only view of a CartesianRunner's part; step(), step_into() and \
         set_goal() belong to the CartesianRunner itself (both parts share one phase)"
            .into(),
    )
}

/// A live, read-only view of a Cartesian runner's position part: its properties always show the
/// runner's current state.
#[pyclass(module = "dmpkit._core", name = "CartesianPositionView", frozen)]
pub struct CartesianPositionView {
    runner: Py<CartesianRunner>,
}

impl CartesianPositionView {
    fn read<R>(&self, py: Python<'_>, f: impl FnOnce(&dmpkit_core::PositionRunner) -> R) -> R {
        f(&self.runner.borrow(py).inner.position)
    }
}

#[pymethods]
impl CartesianPositionView {
    #[pyo3(signature = (*_args, **_kwargs))]
    fn step(
        &self,
        _args: &Bound<'_, pyo3::types::PyTuple>,
        _kwargs: Option<&Bound<'_, pyo3::types::PyDict>>,
    ) -> PyResult<()> {
        Err(read_only("position"))
    }
    #[pyo3(signature = (*_args, **_kwargs))]
    fn step_into(
        &self,
        _args: &Bound<'_, pyo3::types::PyTuple>,
        _kwargs: Option<&Bound<'_, pyo3::types::PyDict>>,
    ) -> PyResult<()> {
        Err(read_only("position"))
    }
    #[pyo3(signature = (*_args, **_kwargs))]
    fn set_goal(
        &self,
        _args: &Bound<'_, pyo3::types::PyTuple>,
        _kwargs: Option<&Bound<'_, pyo3::types::PyDict>>,
    ) -> PyResult<()> {
        Err(read_only("position"))
    }
    #[getter]
    fn pos<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        crate::convert::vec_out(py, self.read(py, |r| r.pos()))
    }
    #[getter]
    fn vel<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        crate::convert::vec_out(py, self.read(py, |r| r.vel()))
    }
    #[getter]
    fn acc<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        crate::convert::vec_out(py, self.read(py, |r| r.acc()))
    }
    #[getter]
    fn phase(&self, py: Python<'_>) -> f64 {
        self.read(py, |r| r.phase())
    }
    #[getter]
    fn t(&self, py: Python<'_>) -> f64 {
        self.read(py, |r| r.time())
    }
    #[getter]
    fn goal<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        crate::convert::vec_out(py, self.read(py, |r| r.goal()))
    }
    #[getter]
    fn tau(&self, py: Python<'_>) -> f64 {
        self.read(py, |r| r.tau())
    }
}

/// A live, read-only view of a Cartesian runner's orientation part.
#[pyclass(module = "dmpkit._core", name = "CartesianOrientationView", frozen)]
pub struct CartesianOrientationView {
    runner: Py<CartesianRunner>,
}

impl CartesianOrientationView {
    fn read<R>(&self, py: Python<'_>, f: impl FnOnce(&dmpkit_core::OrientationRunner) -> R) -> R {
        f(&self.runner.borrow(py).inner.orientation)
    }
}

#[pymethods]
impl CartesianOrientationView {
    #[pyo3(signature = (*_args, **_kwargs))]
    fn step(
        &self,
        _args: &Bound<'_, pyo3::types::PyTuple>,
        _kwargs: Option<&Bound<'_, pyo3::types::PyDict>>,
    ) -> PyResult<()> {
        Err(read_only("orientation"))
    }
    #[pyo3(signature = (*_args, **_kwargs))]
    fn step_into(
        &self,
        _args: &Bound<'_, pyo3::types::PyTuple>,
        _kwargs: Option<&Bound<'_, pyo3::types::PyDict>>,
    ) -> PyResult<()> {
        Err(read_only("orientation"))
    }
    #[pyo3(signature = (*_args, **_kwargs))]
    fn set_goal(
        &self,
        _args: &Bound<'_, pyo3::types::PyTuple>,
        _kwargs: Option<&Bound<'_, pyo3::types::PyDict>>,
    ) -> PyResult<()> {
        Err(read_only("orientation"))
    }
    #[getter]
    fn quat<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.read(py, |r| r.sample().0.to_array()))
    }
    #[getter]
    fn omega<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        crate::convert::vec_out(py, self.read(py, |r| r.sample().1))
    }
    #[getter]
    fn omega_dot<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        crate::convert::vec_out(py, self.read(py, |r| r.sample().2))
    }
    #[getter]
    fn error<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        crate::convert::vec_out(py, self.read(py, |r| r.error()))
    }
    #[getter]
    fn phase(&self, py: Python<'_>) -> f64 {
        self.read(py, |r| r.phase())
    }
    #[getter]
    fn t(&self, py: Python<'_>) -> f64 {
        self.read(py, |r| r.time())
    }
    #[getter]
    fn goal<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.read(py, |r| r.goal().to_array()))
    }
    #[getter]
    fn tau(&self, py: Python<'_>) -> f64 {
        self.read(py, |r| r.tau())
    }
}
