//! `PositionEngine` / `PositionRunner` (3-D) and `DmpEngine` / `DmpRunner` (any dimension):
//! thin newtypes over the core's point DMPs, written once for both.

use dmpkit_core::{Dmp, Dyn, Model, PointFit, Runner, Trained, U3};
use numpy::{PyArray1, PyArray2, PyArray3, PyReadonlyArray1, PyReadonlyArray2, PyReadonlyArray3};
use pyo3::prelude::*;

use crate::convert::{
    config, exec_options, loop_options, opt_vector, out1, out2, out3, real, real_vector_any,
    slice1, slice2, slice3, step_into, vec_out, ObstacleArg, RotationArg, Shared,
};
use crate::errors::{long_call, to_py, Res};
use crate::fitted::part_getters;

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

/// An engine and its runner for points of dimension `$dim`.
macro_rules! point_classes {
    ($engine:ident, $ename:literal, $runner:ident, $rname:literal, $dim:ty, $model:path) => {
        /// A point DMP engine (see ARCHITECTURE.md "The engine interface").
        #[pyclass(module = "dmpkit._core", name = $ename, frozen)]
        pub struct $engine {
            /// The core model.
            pub inner: Shared<Dmp<$dim>>,
        }

        impl $engine {
            fn with_fit<R>(&self, g: impl FnOnce(&PointFit<$dim>) -> R) -> PyResult<R> {
                self.inner
                    .with(|d| d.fitted().map(g))
                    .ok_or_else(|| to_py(dmpkit_core::DmpError::NotFitted { what: "DMP" }))
            }
            fn with_sys<R>(&self, g: impl FnOnce(&Trained<$dim>) -> R) -> PyResult<R> {
                self.with_fit(|f| g(&f.sys))
            }
        }

        part_getters!($engine);

        #[pymethods]
        impl $engine {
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
            ) -> Res<Self> {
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
                Ok($engine {
                    inner: Shared::new(Dmp::new(cfg)),
                })
            }

            /// Fits `t (T,)`, `y (T, D)`; the arrays are read in place while the GIL is
            /// released.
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
                let fixed = <$dim as dmpkit_core::Dim>::try_to_usize();
                let (y, rows, d) = slice2(&y, fixed, "y")?;
                if rows != t.len() {
                    return Err(crate::errors::bad(
                        "y",
                        format!("expected {} rows (one per time stamp), got {rows}", t.len()),
                    ));
                }
                let yd = y_dot
                    .as_ref()
                    .map(|a| slice2(a, Some(d), "y_dot"))
                    .transpose()?;
                let ydd = y_ddot
                    .as_ref()
                    .map(|a| slice2(a, Some(d), "y_ddot"))
                    .transpose()?;
                let mut model = self.inner.get();
                let warnings = long_call(py, || {
                    model.fit(
                        &t,
                        &y,
                        yd.as_ref().map(|v| &v.0[..]),
                        ydd.as_ref().map(|v| &v.0[..]),
                        tau_demo,
                    )
                })?;
                self.inner.set(model);
                Ok(warnings)
            }

            /// The model in the versioned JSON format of FORMAT.md.
            fn to_json(&self) -> Res<String> {
                Ok(dmpkit_core::to_json(&$model(self.inner.get()))?)
            }

            #[getter]
            fn fitted(&self) -> bool {
                self.inner.with(|d| d.fitted().is_some())
            }
            /// D: the fitted dimension, or None before a fit of a model of any dimension.
            #[getter]
            fn n_dims(&self) -> Option<usize> {
                self.inner.with(|d| d.dims())
            }
            #[getter]
            fn demo_start<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
                self.with_fit(|f| vec_out(py, f.start.as_slice()))
            }
            #[getter]
            fn demo_goal<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
                self.with_fit(|f| vec_out(py, f.goal.as_slice()))
            }

            #[allow(clippy::too_many_arguments)]
            #[pyo3(signature = (start, goal, dt, tau, duration, rotation, integrator,
                                initial_velocity, obstacles=None))]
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
                obstacles: ObstacleArg<'py>,
            ) -> Res<Traj<'py>> {
                let (s, g) = (slice1(&start), slice1(&goal));
                let opts = loop_options(
                    tau, &rotation, integrator, initial_velocity, "demo", 0.0, None, &obstacles,
                )?;
                let inner = self.inner.get();
                let tr = long_call(py, || inner.rollout(&s, &g, dt, duration, &opts))?;
                let d = tr.dims;
                Ok((
                    out1(py, tr.t),
                    out2(py, tr.pos, d)?,
                    out2(py, tr.vel, d)?,
                    out2(py, tr.acc, d)?,
                    out1(py, tr.phase),
                ))
            }

            #[allow(clippy::too_many_arguments)]
            #[pyo3(signature = (starts, goals, dt, tau, duration, rotation, integrator,
                                                                initial_velocity, weights=None))]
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
                weights: Option<PyReadonlyArray3<'py, f64>>,
            ) -> Res<BatchTraj<'py>> {
                let d = self.inner.with(|m| m.dims());
                let (s, b, _) = slice2(&starts, d, "starts")?;
                let (g, _, _) = slice2(&goals, d, "goals")?;
                let opts = exec_options(tau, &rotation, integrator, initial_velocity, "demo")?;
                let w = match &weights {
                    Some(a) => {
                        let shape = self.with_sys(|s| (s.weights.ncols(), s.weights.nrows()))?;
                        Some(slice3(a, shape, "weights")?.0)
                    }
                    None => None,
                };
                let inner = self.inner.get();
                let tr = long_call(py, || match &w {
                    Some(w) => inner.rollout_batch_weights(&s, &g, w, dt, duration, &opts),
                    None => inner.rollout_batch(&s, &g, dt, duration, &opts),
                })?;
                let (k, d) = (tr.t.len(), tr.dims);
                Ok((
                    out1(py, tr.t),
                    out3(py, tr.pos, b, k, d)?,
                    out3(py, tr.vel, b, k, d)?,
                    out3(py, tr.acc, b, k, d)?,
                    out1(py, tr.phase),
                ))
            }

            /// A copy with other weights `(N, D)`: the same demonstration, basis and gains.
            fn with_weights(&self, weights: PyReadonlyArray2<'_, f64>) -> Res<Self> {
                let (n, d) = self.with_sys(|s| (s.weights.ncols(), s.weights.nrows()))?;
                let w = crate::convert::weight_matrix(&weights, (n, d), "weights")?;
                Ok($engine {
                    inner: Shared::new(self.inner.with(|d| d.with_weights(&w))?),
                })
            }

            #[allow(clippy::too_many_arguments)]
            #[pyo3(signature = (start, goal, tau, rotation, integrator, initial_velocity,
                                phase_stop=0.0, goal_filter=None, obstacles=None))]
            fn start(
                &self,
                start: PyReadonlyArray1<'_, f64>,
                goal: PyReadonlyArray1<'_, f64>,
                tau: Option<f64>,
                rotation: RotationArg<'_>,
                integrator: &str,
                initial_velocity: &str,
                phase_stop: f64,
                goal_filter: Option<f64>,
                obstacles: ObstacleArg<'_>,
            ) -> Res<$runner> {
                let (s, g) = (slice1(&start), slice1(&goal));
                let opts = loop_options(
                    tau,
                    &rotation,
                    integrator,
                    initial_velocity,
                    "demo",
                    phase_stop,
                    goal_filter,
                    &obstacles,
                )?;
                Ok($runner {
                    inner: self.inner.with(|d| d.start(&s, &g, &opts))?,
                })
            }
        }

        /// A point DMP stepped inside a control loop; `step` does not allocate.
        #[pyclass(module = "dmpkit._core", name = $rname)]
        #[derive(Clone)]
        pub struct $runner {
            /// The core runner.
            pub inner: Runner<$dim>,
        }

        #[pymethods]
        impl $runner {
            /// Advances by `dt` seconds, optionally from a measured state and with phase
            /// stopping and a coupling term (math.md §11).
            #[pyo3(signature = (dt, y=None, yd=None, actual=None, coupling=None))]
            fn step(
                &mut self,
                dt: &Bound<'_, PyAny>,
                y: Option<&Bound<'_, PyAny>>,
                yd: Option<&Bound<'_, PyAny>>,
                actual: Option<&Bound<'_, PyAny>>,
                coupling: Option<&Bound<'_, PyAny>>,
            ) -> Res<()> {
                let dt = real(dt, "dt")?;
                let fed = PointFed::read(y, yd, actual, coupling, self.inner.dims())?;
                Ok(self.run_fed(&fed, dt)?)
            }

            /// [`step`], then writes `pos (D), vel (D), acc (D), phase` into `out` (3D + 1,).
            #[pyo3(signature = (dt, out, y=None, yd=None, actual=None, coupling=None))]
            fn step_into(
                &mut self,
                dt: &Bound<'_, PyAny>,
                out: &Bound<'_, PyAny>,
                y: Option<&Bound<'_, PyAny>>,
                yd: Option<&Bound<'_, PyAny>>,
                actual: Option<&Bound<'_, PyAny>>,
                coupling: Option<&Bound<'_, PyAny>>,
            ) -> Res<()> {
                let n = 3 * self.inner.dims() + 1;
                let fed = PointFed::read(y, yd, actual, coupling, self.inner.dims())?;
                step_into(dt, out, n, |dt, o| {
                    self.run_fed(&fed, dt)?;
                    self.inner.write_state(o);
                    Ok(())
                })
            }

            fn set_goal(&mut self, goal: &Bound<'_, PyAny>) -> Res<()> {
                let d = self.inner.dims();
                let g = real_vector_any(goal, "goal", d, &format!("{d} real numbers"))?;
                Ok(self.inner.set_goal(&g)?)
            }

            #[getter]
            fn pos<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
                vec_out(py, self.inner.pos().as_slice())
            }
            #[getter]
            fn vel<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
                vec_out(py, self.inner.vel().as_slice())
            }
            #[getter]
            fn acc<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
                vec_out(py, self.inner.acc().as_slice())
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
                vec_out(py, self.inner.goal().as_slice())
            }
            #[getter]
            fn current_goal<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
                vec_out(py, self.inner.current_goal().as_slice())
            }
            fn __repr__(&self) -> String {
                format!(
                    "{}(D={}, t={:?} s, phase={:.4}, goal={:?})",
                    $rname,
                    self.inner.dims(),
                    self.inner.time(),
                    self.inner.phase(),
                    self.inner.goal().as_slice()
                )
            }
            #[getter]
            fn tau(&self) -> f64 {
                self.inner.tau()
            }
            #[getter]
            fn n_dims(&self) -> usize {
                self.inner.dims()
            }
        }

        impl $runner {
            /// One step with the inputs of `fed`: the open-loop step when none is given.
            fn run_fed(&mut self, fed: &PointFed, dt: f64) -> Result<(), dmpkit_core::DmpError> {
                let PointFed {
                    y,
                    yd,
                    actual,
                    coupling,
                } = fed;
                if y.is_none() && yd.is_none() && actual.is_none() && coupling.is_none() {
                    return self.inner.step(dt);
                }
                self.inner.step_with(
                    dt,
                    y.as_deref(),
                    yd.as_deref(),
                    actual.as_deref(),
                    coupling.as_deref(),
                )
            }
        }
    };
}

point_classes!(
    PositionEngine,
    "PositionEngine",
    PositionRunner,
    "PositionRunner",
    U3,
    Model::Position
);
point_classes!(
    DmpEngine,
    "DMPEngine",
    DmpRunner,
    "DMPRunner",
    Dyn,
    Model::Dmp
);

/// The optional inputs of a point runner's step (math.md §11), converted; `None` for each one
/// not given (all `None`: the open-loop step).
struct PointFed {
    y: Option<Vec<f64>>,
    yd: Option<Vec<f64>>,
    actual: Option<Vec<f64>>,
    coupling: Option<Vec<f64>>,
}

impl PointFed {
    fn read(
        y: Option<&Bound<'_, PyAny>>,
        yd: Option<&Bound<'_, PyAny>>,
        actual: Option<&Bound<'_, PyAny>>,
        coupling: Option<&Bound<'_, PyAny>>,
        d: usize,
    ) -> Res<PointFed> {
        Ok(PointFed {
            y: opt_vector(y, "y", d)?,
            yd: opt_vector(yd, "yd", d)?,
            actual: opt_vector(actual, "actual", d)?,
            coupling: opt_vector(coupling, "coupling", d)?,
        })
    }
}
