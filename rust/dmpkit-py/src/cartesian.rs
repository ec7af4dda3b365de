//! `CartesianEngine` / `CartesianRunner`: position and orientation on one phase, and the live
//! read-only views of a runner's two parts.

use dmpkit_core::{CartesianDmp, CartesianFeedback, CartesianRunner as CoreRunner};
use numpy::{PyArray1, PyArray2, PyArray3, PyReadonlyArray1, PyReadonlyArray2, PyReadonlyArray3};
use pyo3::prelude::*;

use crate::convert::{
    all_absent, fixed, opt_fixed, out1, out2, out3, quat4, quats, real, slice1, slice2, slice3,
    step_into, vec_out, weight_matrix, ExecArg, ParamsArg, Shared,
};
use crate::errors::{invalid_input, long_call, Res};
use crate::orientation::OrientationEngine;
use crate::point::PositionEngine;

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
type BatchTraj<'py> = (
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray3<f64>>,
    Bound<'py, PyArray3<f64>>,
    Bound<'py, PyArray3<f64>>,
    Bound<'py, PyArray3<f64>>,
    Bound<'py, PyArray3<f64>>,
    Bound<'py, PyArray3<f64>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray3<f64>>,
);
/// Optional weight sets `(B, N, 3)` of a batch, position's then orientation's.
type BatchWeights<'py> = (
    Option<PyReadonlyArray3<'py, f64>>,
    Option<PyReadonlyArray3<'py, f64>>,
);

/// Cartesian (position + orientation) DMP engine with one shared phase.
#[pyclass(module = "dmpkit._core", name = "CartesianEngine", frozen)]
pub struct CartesianEngine {
    /// The core model.
    pub inner: Shared<CartesianDmp>,
}

#[pymethods]
impl CartesianEngine {
    /// An unfitted engine of the model's parameters (a mapping, see `PositionEngine`).
    #[new]
    fn new(params: ParamsArg) -> Self {
        CartesianEngine {
            inner: Shared::new(CartesianDmp::new(params.0)),
        }
    }

    /// Fits `t (T,)`, `y (T, 3)`, `q (T, 4)`; the arrays are read in place while the GIL is
    /// released.
    #[pyo3(signature = (t, y, q, y_dot=None, y_ddot=None, tau_demo=None))]
    fn fit(
        &self,
        t: PyReadonlyArray1<'_, f64>,
        y: PyReadonlyArray2<'_, f64>,
        q: PyReadonlyArray2<'_, f64>,
        y_dot: Option<PyReadonlyArray2<'_, f64>>,
        y_ddot: Option<PyReadonlyArray2<'_, f64>>,
        tau_demo: Option<f64>,
    ) -> PyResult<Vec<String>> {
        let py = t.py();
        let t = slice1(&t);
        let (y, rows, _) = slice2(&y, Some(3), "y", "T")?;
        if rows != t.len() {
            return Err(invalid_input(
                "y",
                format!("expected {} rows (one per time stamp), got {rows}", t.len()),
            ));
        }
        let q = quats(&q, "q", "T")?;
        let yd = y_dot
            .as_ref()
            .map(|a| slice2(a, Some(3), "y_dot", "T"))
            .transpose()?;
        let ydd = y_ddot
            .as_ref()
            .map(|a| slice2(a, Some(3), "y_ddot", "T"))
            .transpose()?;
        let mut model = self.inner.get();
        let warnings = long_call(py, || {
            model.fit(
                &t,
                &y,
                &q,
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
        Ok(dmpkit_core::to_json(&dmpkit_core::Model::Cartesian(
            self.inner.get(),
        ))?)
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

    /// A copy with other weights for either part (`(N, 3)` each; `None` keeps the part's own).
    #[pyo3(signature = (position=None, orientation=None))]
    fn with_weights(
        &self,
        position: Option<PyReadonlyArray2<'_, f64>>,
        orientation: Option<PyReadonlyArray2<'_, f64>>,
    ) -> Res<Self> {
        let model = self.inner.get();
        let n = model
            .position
            .fitted()
            .map(|f| f.sys.weights.ncols())
            .ok_or(dmpkit_core::DmpError::NotFitted {
                what: "Cartesian DMP",
            })?;
        let p = position
            .as_ref()
            .map(|a| weight_matrix(a, (n, 3), "position"))
            .transpose()?;
        let o = orientation
            .as_ref()
            .map(|a| weight_matrix(a, (n, 3), "orientation"))
            .transpose()?;
        Ok(CartesianEngine {
            inner: Shared::new(model.with_weights(p.as_deref(), o.as_deref())?),
        })
    }

    /// The pose rollout from `start`, `goal` (3,) and `q_start`, `q_goal` (4,) with
    /// `options`: `t`, `pos`, `vel`, `acc`, `quat`, `omega`, `omega_dot`, `phase`, `error`.
    fn rollout<'py>(
        &self,
        start: PyReadonlyArray1<'py, f64>,
        goal: PyReadonlyArray1<'py, f64>,
        q_start: PyReadonlyArray1<'py, f64>,
        q_goal: PyReadonlyArray1<'py, f64>,
        options: ExecArg,
    ) -> Res<Traj<'py>> {
        let py = start.py();
        let (s, g) = (slice1(&start), slice1(&goal));
        let (a, b) = (quat4(&q_start, "q_start")?, quat4(&q_goal, "q_goal")?);
        let inner = self.inner.get();
        let (p, o) = long_call(py, || inner.rollout(&s, &g, a, b, &options.0))?;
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

    /// Pose rollouts of B items (`starts`, `goals` (B, 3), `q_starts`, `q_goals` (B, 4)),
    /// item `b` with the weight sets `weights[0][b]`, `weights[1][b]` (B, N, 3) of either part
    /// when given (`weights` a pair, each None or an array; None: neither); the arrays of [`CartesianEngine::rollout`] with a leading axis B.
    #[pyo3(signature = (starts, goals, q_starts, q_goals, options, weights=None))]
    fn rollout_batch<'py>(
        &self,
        starts: PyReadonlyArray2<'py, f64>,
        goals: PyReadonlyArray2<'py, f64>,
        q_starts: PyReadonlyArray2<'py, f64>,
        q_goals: PyReadonlyArray2<'py, f64>,
        options: ExecArg,
        weights: Option<BatchWeights<'py>>,
    ) -> Res<BatchTraj<'py>> {
        let weights = weights.unwrap_or((None, None));
        let py = starts.py();
        let (s, b, _) = slice2(&starts, Some(3), "starts", "B")?;
        let (g, _, _) = slice2(&goals, Some(3), "goals", "B")?;
        let (qa, qb) = (
            quats(&q_starts, "q_starts", "B")?,
            quats(&q_goals, "q_goals", "B")?,
        );
        let model = self.inner.get();
        let n = model
            .position
            .fitted()
            .map(|f| f.sys.weights.ncols())
            .ok_or(dmpkit_core::DmpError::NotFitted {
                what: "Cartesian DMP",
            })?;
        let wp = weights
            .0
            .as_ref()
            .map(|a| slice3(a, (n, 3), "weights"))
            .transpose()?;
        let wo = weights
            .1
            .as_ref()
            .map(|a| slice3(a, (n, 3), "orientation_weights"))
            .transpose()?;
        let w = (wp.as_ref().map(|w| &w.0[..]), wo.as_ref().map(|w| &w.0[..]));
        let (p, o) = long_call(py, || model.rollout_batch(&s, &g, &qa, &qb, w, &options.0))?;
        let k = p.t.len();
        Ok((
            out1(py, p.t),
            out3(py, p.pos, b, k, 3)?,
            out3(py, p.vel, b, k, 3)?,
            out3(py, p.acc, b, k, 3)?,
            out3(py, o.quat, b, k, 4)?,
            out3(py, o.omega, b, k, 3)?,
            out3(py, o.omega_dot, b, k, 3)?,
            out1(py, p.phase),
            out3(py, o.error, b, k, 3)?,
        ))
    }

    /// A runner at the start state (the arguments of [`CartesianEngine::rollout`]).
    fn start(
        &self,
        start: PyReadonlyArray1<'_, f64>,
        goal: PyReadonlyArray1<'_, f64>,
        q_start: PyReadonlyArray1<'_, f64>,
        q_goal: PyReadonlyArray1<'_, f64>,
        options: ExecArg,
    ) -> Res<CartesianRunner> {
        let (s, g) = (slice1(&start), slice1(&goal));
        let (a, b) = (quat4(&q_start, "q_start")?, quat4(&q_goal, "q_goal")?);
        Ok(CartesianRunner {
            inner: self.inner.with(|d| d.start(&s, &g, a, b, &options.0))?,
        })
    }
}

/// Position and orientation stepped together; `step` does not allocate.
#[pyclass(module = "dmpkit._core", name = "CartesianRunner")]
#[derive(Clone)]
pub struct CartesianRunner {
    /// The core runner.
    pub inner: CoreRunner,
}

#[pymethods]
impl CartesianRunner {
    /// Advances both parts by `dt`, optionally in a closed loop (math.md §11).
    #[allow(clippy::too_many_arguments)]
    #[pyo3(signature = (dt, y=None, yd=None, q=None, omega=None, actual=None, actual_q=None,
                        coupling=None))]
    fn step(
        &mut self,
        dt: &Bound<'_, PyAny>,
        y: Option<&Bound<'_, PyAny>>,
        yd: Option<&Bound<'_, PyAny>>,
        q: Option<&Bound<'_, PyAny>>,
        omega: Option<&Bound<'_, PyAny>>,
        actual: Option<&Bound<'_, PyAny>>,
        actual_q: Option<&Bound<'_, PyAny>>,
        coupling: Option<&Bound<'_, PyAny>>,
    ) -> Res<()> {
        let dt = real(dt, "dt")?;
        if all_absent(&[y, yd, q, omega, actual, actual_q, coupling]) {
            return Ok(self.inner.step(dt)?);
        }
        let fed = Fed::read([y, yd, q, omega, actual, actual_q, coupling])?;
        Ok(fed.step(&mut self.inner, dt)?)
    }

    /// [`step`], then writes `pos, vel, acc, quat, omega, omega_dot, phase` into `out` (20,).
    #[allow(clippy::too_many_arguments)]
    #[pyo3(signature = (dt, out, y=None, yd=None, q=None, omega=None, actual=None,
                        actual_q=None, coupling=None))]
    fn step_into(
        &mut self,
        dt: &Bound<'_, PyAny>,
        out: &Bound<'_, PyAny>,
        y: Option<&Bound<'_, PyAny>>,
        yd: Option<&Bound<'_, PyAny>>,
        q: Option<&Bound<'_, PyAny>>,
        omega: Option<&Bound<'_, PyAny>>,
        actual: Option<&Bound<'_, PyAny>>,
        actual_q: Option<&Bound<'_, PyAny>>,
        coupling: Option<&Bound<'_, PyAny>>,
    ) -> Res<()> {
        let fed = if all_absent(&[y, yd, q, omega, actual, actual_q, coupling]) {
            None
        } else {
            Some(Fed::read([y, yd, q, omega, actual, actual_q, coupling])?)
        };
        step_into(dt, out, 20, |dt, o| {
            match &fed {
                Some(f) => f.step(&mut self.inner, dt)?,
                None => self.inner.step(dt)?,
            }
            let mut buf = [0.0; 20];
            self.inner.write_state(&mut buf);
            o.copy_from_slice(&buf);
            Ok(())
        })
    }

    /// Changes both goals, `(3,)` and `(4,)` (see the core's `CartesianRunner::set_goal`).
    fn set_goal(&mut self, goal: &Bound<'_, PyAny>, q_goal: &Bound<'_, PyAny>) -> Res<()> {
        let g: [f64; 3] = fixed(goal, "goal")?;
        Ok(self.inner.set_goal(&g, fixed(q_goal, "q_goal")?)?)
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
        vec_out(py, self.inner.position.goal().as_slice())
    }
    /// The position goal in use (the filtered one with a goal filter).
    #[getter]
    fn current_goal<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, self.inner.position.current_goal().as_slice())
    }
    /// The orientation goal in use (the filtered one with a goal filter), `w, x, y, z`.
    #[getter]
    fn current_q_goal<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, &self.inner.orientation.current_goal().to_array())
    }
    fn __repr__(&self) -> String {
        format!(
            "CartesianRunner(t={:?} s, phase={:.4}, goal={:?}, q_goal={:?})",
            self.inner.position.time(),
            self.inner.position.phase(),
            self.inner.position.goal().as_slice(),
            self.inner.orientation.goal().to_array()
        )
    }
    /// The orientation goal in the sign used for the output (`Q_g'`), `w, x, y, z`.
    #[getter]
    fn q_goal<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, &self.inner.orientation.goal().to_array())
    }
    /// Temporal scaling τ (shared by both parts).
    #[getter]
    fn tau(&self) -> f64 {
        self.inner.position.tau()
    }
    #[getter]
    fn pos<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, self.inner.position.pos().as_slice())
    }
    #[getter]
    fn vel<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, self.inner.position.vel().as_slice())
    }
    #[getter]
    fn acc<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, self.inner.position.acc().as_slice())
    }
    #[getter]
    fn quat<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, &self.inner.orientation.sample().0.to_array())
    }
    #[getter]
    fn omega<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, self.inner.orientation.sample().1.as_slice())
    }
    #[getter]
    fn omega_dot<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, self.inner.orientation.sample().2.as_slice())
    }
    #[getter]
    fn error<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, self.inner.orientation.error().as_slice())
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
    invalid_input(
        part,
        "this is a read-only view of a CartesianRunner's part; step(), step_into() and \
         set_goal() belong to the CartesianRunner itself (both parts share one phase)"
            .into(),
    )
}

/// A live, read-only view of one part of a Cartesian runner: `$read` gives the part, every
/// getter shows the runner's current state, and the state-changing methods are refused.
macro_rules! part_view {
    ($view:ident, $name:literal, $part:literal, $field:ident, $core:ty, { $($getters:tt)* }) => {
        #[doc = concat!("A live, read-only view of a Cartesian runner's ", $part, " part.")]
        #[pyclass(module = "dmpkit._core", name = $name, frozen)]
        pub struct $view {
            runner: Py<CartesianRunner>,
        }

        impl $view {
            /// `f` of the part; a `RuntimeError` (not a panic) when the runner is being
            /// stepped meanwhile (a getter called from inside a step's argument conversion).
            fn read<R>(&self, py: Python<'_>, f: impl FnOnce(&$core) -> R) -> PyResult<R> {
                let runner = self.runner.try_borrow(py).map_err(|_| {
                    pyo3::exceptions::PyRuntimeError::new_err(concat!(
                        "the CartesianRunner is being stepped: read its ",
                        $part,
                        " part after the step"
                    ))
                })?;
                Ok(f(&runner.inner.$field))
            }
        }

        #[pymethods]
        impl $view {
            #[pyo3(signature = (*_args, **_kwargs))]
            fn step(
                &self,
                _args: &Bound<'_, pyo3::types::PyTuple>,
                _kwargs: Option<&Bound<'_, pyo3::types::PyDict>>,
            ) -> PyResult<()> {
                Err(read_only($part))
            }
            #[pyo3(signature = (*_args, **_kwargs))]
            fn step_into(
                &self,
                _args: &Bound<'_, pyo3::types::PyTuple>,
                _kwargs: Option<&Bound<'_, pyo3::types::PyDict>>,
            ) -> PyResult<()> {
                Err(read_only($part))
            }
            #[pyo3(signature = (*_args, **_kwargs))]
            fn set_goal(
                &self,
                _args: &Bound<'_, pyo3::types::PyTuple>,
                _kwargs: Option<&Bound<'_, pyo3::types::PyDict>>,
            ) -> PyResult<()> {
                Err(read_only($part))
            }
            #[getter]
            fn phase(&self, py: Python<'_>) -> PyResult<f64> {
                self.read(py, |r| r.phase())
            }
            #[getter]
            fn t(&self, py: Python<'_>) -> PyResult<f64> {
                self.read(py, |r| r.time())
            }
            #[getter]
            fn tau(&self, py: Python<'_>) -> PyResult<f64> {
                self.read(py, |r| r.tau())
            }
            $($getters)*
        }
    };
}

part_view!(
    CartesianPositionView,
    "CartesianPositionView",
    "position",
    position,
    dmpkit_core::PositionRunner,
    {
        #[getter]
        fn pos<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
            let v = self.read(py, |r| *r.pos())?;
            Ok(vec_out(py, v.as_slice()))
        }
        #[getter]
        fn vel<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
            let v = self.read(py, |r| r.vel())?;
            Ok(vec_out(py, v.as_slice()))
        }
        #[getter]
        fn acc<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
            let v = self.read(py, |r| r.acc())?;
            Ok(vec_out(py, v.as_slice()))
        }
        #[getter]
        fn goal<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
            let v = self.read(py, |r| *r.goal())?;
            Ok(vec_out(py, v.as_slice()))
        }
    }
);

part_view!(
    CartesianOrientationView,
    "CartesianOrientationView",
    "orientation",
    orientation,
    dmpkit_core::OrientationRunner,
    {
        #[getter]
        fn quat<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
            let v = self.read(py, |r| r.sample().0.to_array())?;
            Ok(vec_out(py, &v))
        }
        #[getter]
        fn omega<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
            let v = self.read(py, |r| r.sample().1)?;
            Ok(vec_out(py, v.as_slice()))
        }
        #[getter]
        fn omega_dot<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
            let v = self.read(py, |r| r.sample().2)?;
            Ok(vec_out(py, v.as_slice()))
        }
        #[getter]
        fn error<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
            let v = self.read(py, |r| r.error())?;
            Ok(vec_out(py, v.as_slice()))
        }
        #[getter]
        fn goal<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
            let v = self.read(py, |r| r.goal().to_array())?;
            Ok(vec_out(py, &v))
        }
    }
);

/// The optional inputs of a Cartesian step, read onto the stack (no allocation).
struct Fed {
    y: Option<[f64; 3]>,
    yd: Option<[f64; 3]>,
    q: Option<[f64; 4]>,
    omega: Option<[f64; 3]>,
    actual: Option<[f64; 3]>,
    actual_q: Option<[f64; 4]>,
    coupling: Option<[f64; 6]>,
}

impl Fed {
    /// Reads `[y, yd, q, omega, actual, actual_q, coupling]`, each optional.
    fn read(args: [Option<&Bound<'_, PyAny>>; 7]) -> Res<Fed> {
        let [y, yd, q, omega, actual, actual_q, coupling] = args;
        Ok(Fed {
            y: opt_fixed(y, "y")?,
            yd: opt_fixed(yd, "yd")?,
            q: opt_fixed(q, "q")?,
            omega: opt_fixed(omega, "omega")?,
            actual: opt_fixed(actual, "actual")?,
            actual_q: opt_fixed(actual_q, "actual_q")?,
            coupling: opt_fixed(coupling, "coupling")?,
        })
    }

    fn step(&self, run: &mut CoreRunner, dt: f64) -> Result<(), dmpkit_core::DmpError> {
        run.step_with(
            dt,
            &CartesianFeedback {
                y: self.y.as_ref().map(|v| &v[..]),
                yd: self.yd.as_ref().map(|v| &v[..]),
                q: self.q,
                omega: self.omega,
                actual: self.actual.as_ref().map(|v| &v[..]),
                actual_q: self.actual_q,
                coupling: self.coupling.as_ref().map(|v| &v[..]),
            },
        )
    }
}
