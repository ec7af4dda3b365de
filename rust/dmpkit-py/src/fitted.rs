//! The getters every fitted part shares (weights, kernels, demo timing), written once: each
//! engine provides `with_sys`, the macro adds the getters as a `#[pymethods]` block of its own.

/// `part_getters!(Engine)`: the shared getters of an engine with a method
/// `fn with_sys<R>(&self, f: impl FnOnce(&Trained<D>) -> R) -> PyResult<R>`.
macro_rules! part_getters {
    ($engine:ty) => {
        #[pyo3::pymethods]
        impl $engine {
            /// Kernel weights, `(N, D)`: row `i` is `w_i`.
            #[getter]
            fn weights<'py>(
                &self,
                py: pyo3::Python<'py>,
            ) -> pyo3::PyResult<pyo3::Bound<'py, numpy::PyArray2<f64>>> {
                let (values, d) =
                    self.with_sys(|s| (s.weights.as_slice().to_vec(), s.weights.nrows()))?;
                crate::convert::out2(py, values, d)
            }
            /// Kernel centres `c_i`, `(N,)`.
            #[getter]
            fn centers<'py>(
                &self,
                py: pyo3::Python<'py>,
            ) -> pyo3::PyResult<pyo3::Bound<'py, numpy::PyArray1<f64>>> {
                self.with_sys(|s| crate::convert::vec_out(py, &s.basis.centers))
            }
            /// Kernel inverse widths `h_i`, `(N,)`.
            #[getter]
            fn widths<'py>(
                &self,
                py: pyo3::Python<'py>,
            ) -> pyo3::PyResult<pyo3::Bound<'py, numpy::PyArray1<f64>>> {
                self.with_sys(|s| crate::convert::vec_out(py, &s.basis.widths))
            }
            /// τ_d.
            #[getter]
            fn tau_demo(&self) -> pyo3::PyResult<f64> {
                self.with_sys(|s| s.tau_demo)
            }
            /// T_d.
            #[getter]
            fn duration_demo(&self) -> pyo3::PyResult<f64> {
                self.with_sys(|s| s.duration_demo)
            }
            /// `ẏ_d(t₀)` (orientation `ė_d(t₀)`).
            #[getter]
            fn demo_initial_velocity<'py>(
                &self,
                py: pyo3::Python<'py>,
            ) -> pyo3::PyResult<pyo3::Bound<'py, numpy::PyArray1<f64>>> {
                self.with_sys(|s| crate::convert::vec_out(py, s.initial_velocity.as_slice()))
            }
            /// The demo plane normal (3-D parts), or `None`.
            #[getter]
            fn demo_plane_normal<'py>(
                &self,
                py: pyo3::Python<'py>,
            ) -> pyo3::PyResult<Option<pyo3::Bound<'py, numpy::PyArray1<f64>>>> {
                self.with_sys(|s| {
                    s.plane_normal
                        .map(|n| crate::convert::vec_out(py, n.as_slice()))
                })
            }
        }
    };
}
pub(crate) use part_getters;
