//! `PositionEngine` / `PositionRunner` (3-D) and `DmpEngine` / `DmpRunner` (any dimension):
//! thin newtypes over the core's point DMPs, written once for both.

use dmpkit_core::{Dmp, Dyn, FittedSystem, Model, PointFit, Runner, U3};
use numpy::{PyArray1, PyArray2, PyArray3, PyReadonlyArray1, PyReadonlyArray2, PyReadonlyArray3};
use pyo3::prelude::*;

use crate::convert::{
    all_absent, out1, out2, out3, read_step_input, real, slice1, slice2, slice3, step_into,
    vec_out, ExecArg, ParamsArg, Shared,
};
use crate::errors::{invalid_input, long_call, to_py, Res};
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
            fn with_sys<R>(&self, g: impl FnOnce(&FittedSystem<$dim>) -> R) -> PyResult<R> {
                self.with_fit(|f| g(&f.sys))
            }
        }

        part_getters!($engine);

        #[pymethods]
        impl $engine {
            /// An unfitted engine of the model's parameters (a mapping: `n_kernels`,
            /// `alpha_z`, `beta_z`, `alpha_x`, `formulation`, `train`, `ridge`, `kernel_width`).
            #[new]
            fn new(params: ParamsArg) -> Self {
                $engine {
                    inner: Shared::new(Dmp::new(params.0)),
                }
            }

            /// Fits `t (T,)`, `y (T, D)`; the arrays are read in place while the GIL is
            /// released.
            #[pyo3(signature = (t, y, y_dot=None, y_ddot=None, tau_demo=None))]
            fn fit(
                &self,
                t: PyReadonlyArray1<'_, f64>,
                y: PyReadonlyArray2<'_, f64>,
                y_dot: Option<PyReadonlyArray2<'_, f64>>,
                y_ddot: Option<PyReadonlyArray2<'_, f64>>,
                tau_demo: Option<f64>,
            ) -> PyResult<Vec<String>> {
                let py = t.py();
                let t = slice1(&t);
                let fixed = <$dim as dmpkit_core::Dim>::try_to_usize();
                let (y, rows, d) = slice2(&y, fixed, "y", "T")?;
                if rows != t.len() {
                    return Err(invalid_input(
                        "y",
                        format!("expected {} rows (one per time stamp), got {rows}", t.len()),
                    ));
                }
                let yd = y_dot
                    .as_ref()
                    .map(|a| slice2(a, Some(d), "y_dot", "T"))
                    .transpose()?;
                let ydd = y_ddot
                    .as_ref()
                    .map(|a| slice2(a, Some(d), "y_ddot", "T"))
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

            /// The rollout from `start` to `goal` (D,) with `options` (an `ExecOptions`):
            /// `t (K+1,)`, `pos`, `vel`, `acc (K+1, D)`, `phase (K+1,)`.
            fn rollout<'py>(
                &self,
                start: PyReadonlyArray1<'py, f64>,
                goal: PyReadonlyArray1<'py, f64>,
                options: ExecArg,
            ) -> Res<Traj<'py>> {
                let py = start.py();
                let (s, g) = (slice1(&start), slice1(&goal));
                let inner = self.inner.get();
                let tr = long_call(py, || inner.rollout(&s, &g, &options.0))?;
                let d = tr.dims;
                Ok((
                    out1(py, tr.t),
                    out2(py, tr.pos, d)?,
                    out2(py, tr.vel, d)?,
                    out2(py, tr.acc, d)?,
                    out1(py, tr.phase),
                ))
            }

            /// Rollouts from `starts` to `goals` (B, D), item `b` with `weights[b]`
            /// `(B, N, D)` when given: `t`, `pos`, `vel`, `acc (B, K+1, D)`, `phase`.
            #[pyo3(signature = (starts, goals, options, weights=None))]
            fn rollout_batch<'py>(
                &self,
                starts: PyReadonlyArray2<'py, f64>,
                goals: PyReadonlyArray2<'py, f64>,
                options: ExecArg,
                weights: Option<PyReadonlyArray3<'py, f64>>,
            ) -> Res<BatchTraj<'py>> {
                let py = starts.py();
                let d = self.inner.with(|m| m.dims());
                let (s, b, _) = slice2(&starts, d, "starts", "B")?;
                let (g, _, _) = slice2(&goals, d, "goals", "B")?;
                let w = match &weights {
                    Some(a) => {
                        let shape = self.with_sys(|s| (s.weights.ncols(), s.weights.nrows()))?;
                        Some(slice3(a, shape, "weights")?.0)
                    }
                    None => None,
                };
                let inner = self.inner.get();
                let opts = &options.0;
                let tr = long_call(py, || match &w {
                    Some(w) => inner.rollout_batch_weights(&s, &g, w, opts),
                    None => inner.rollout_batch(&s, &g, opts),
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

            /// A runner at the start state from `start` to `goal` (D,) with `options`.
            fn start(
                &self,
                start: PyReadonlyArray1<'_, f64>,
                goal: PyReadonlyArray1<'_, f64>,
                options: ExecArg,
            ) -> Res<$runner> {
                let (s, g) = (slice1(&start), slice1(&goal));
                let inner = self.inner.with(|d| d.start(&s, &g, &options.0))?;
                let inputs = PointInputs::new(inner.dims());
                Ok($runner { inner, inputs })
            }
        }

        /// A point DMP stepped inside a control loop; `step` does not allocate.
        #[pyclass(module = "dmpkit._core", name = $rname)]
        #[derive(Clone)]
        pub struct $runner {
            /// The core runner.
            pub inner: Runner<$dim>,
            /// The optional inputs of a step, read into buffers made at the start.
            inputs: PointInputs,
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
                if all_absent(&[y, yd, actual, coupling]) {
                    return Ok(self.inner.step(dt)?);
                }
                let given = self.inputs.read(y, yd, actual, coupling)?;
                Ok(self.run_given(dt, given)?)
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
                let given = if all_absent(&[y, yd, actual, coupling]) {
                    None
                } else {
                    Some(self.inputs.read(y, yd, actual, coupling)?)
                };
                step_into(dt, out, n, |dt, o| {
                    match given {
                        Some(g) => self.run_given(dt, g)?,
                        None => self.inner.step(dt)?,
                    }
                    self.inner.write_state(o);
                    Ok(())
                })
            }

            /// Changes the goal `(D,)` (see the core's `Runner::set_goal`).
            fn set_goal(&mut self, goal: &Bound<'_, PyAny>) -> Res<()> {
                let g = &mut self.inputs.goal;
                if !read_step_input(Some(goal), "goal", g)? {
                    return Err(invalid_input("goal", "must be given, not None".into()).into());
                }
                Ok(self.inner.set_goal(g)?)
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
            /// One closed-loop step with the inputs `given` (read by [`PointInputs::read`]).
            fn run_given(
                &mut self,
                dt: f64,
                given: [bool; 4],
            ) -> Result<(), dmpkit_core::DmpError> {
                let f = &self.inputs;
                self.inner.step_with(
                    dt,
                    given[0].then_some(&f.y[..]),
                    given[1].then_some(&f.yd[..]),
                    given[2].then_some(&f.actual[..]),
                    given[3].then_some(&f.coupling[..]),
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

/// The optional inputs of a point runner's step (math.md §11), read into buffers of the
/// runner's dimension made at its start, so a closed-loop step does not allocate.
#[derive(Clone)]
struct PointInputs {
    y: Vec<f64>,
    yd: Vec<f64>,
    actual: Vec<f64>,
    coupling: Vec<f64>,
    goal: Vec<f64>,
}

impl PointInputs {
    fn new(d: usize) -> Self {
        PointInputs {
            y: vec![0.0; d],
            yd: vec![0.0; d],
            actual: vec![0.0; d],
            coupling: vec![0.0; d],
            goal: vec![0.0; d],
        }
    }

    /// Reads each given input into its buffer; which of `y, yd, actual, coupling` are given.
    fn read(
        &mut self,
        y: Option<&Bound<'_, PyAny>>,
        yd: Option<&Bound<'_, PyAny>>,
        actual: Option<&Bound<'_, PyAny>>,
        coupling: Option<&Bound<'_, PyAny>>,
    ) -> Res<[bool; 4]> {
        Ok([
            read_step_input(y, "y", &mut self.y)?,
            read_step_input(yd, "yd", &mut self.yd)?,
            read_step_input(actual, "actual", &mut self.actual)?,
            read_step_input(coupling, "coupling", &mut self.coupling)?,
        ])
    }
}
