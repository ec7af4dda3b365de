//! The vector and matrix types of a transformation system of dimension `D`: `U3` (position,
//! orientation in error coordinates) is sized at compile time, `Dyn` (any dimension) at run
//! time; the same generic code serves both, so a 3-D model gives the same numbers either way.

use nalgebra::allocator::Allocator;
pub use nalgebra::{DefaultAllocator, Dim, Dyn, U1, U3};
use nalgebra::{OMatrix, OVector};

/// The allocations a system of dimension `D` needs: vectors, `D × D` matrices and the `D × N`
/// weights. A bound `DefaultAllocator: Alloc<D>` implies all three.
pub trait Alloc<D: Dim>: Allocator<D> + Allocator<D, D> + Allocator<D, Dyn> {}
impl<D: Dim, A> Alloc<D> for A where A: Allocator<D> + Allocator<D, D> + Allocator<D, Dyn> {}

/// A vector of the system's dimension.
pub type Vector<D> = OVector<f64, D>;
/// A `D × D` matrix (`s_g R_g`, `diag(g − y₀)`, ...).
pub type Matrix<D> = OMatrix<f64, D, D>;
/// `D × N` kernel weights (column `i` is `w_i`), or a `D × T` sampled curve (column `k` is
/// sample `k`): column-major storage is the row-major `(N, D)` / `(T, D)` array of the Python API.
pub type Columns<D> = OMatrix<f64, D, Dyn>;

/// `n` zeros of dimension `d`.
#[inline]
pub fn zeros<D: Dim>(d: D) -> Vector<D>
where
    DefaultAllocator: Alloc<D>,
{
    Vector::<D>::zeros_generic(d, U1)
}

/// A `d`-vector from a slice of length `d`.
#[inline]
pub fn vector_from<D: Dim>(d: D, v: &[f64]) -> Vector<D>
where
    DefaultAllocator: Alloc<D>,
{
    Vector::<D>::from_column_slice_generic(d, U1, v)
}

/// `n` columns of dimension `d` from row-major `(n, d)` values.
pub fn columns_from<D: Dim>(d: D, values: &[f64]) -> Columns<D>
where
    DefaultAllocator: Alloc<D>,
{
    let n = values.len() / d.value().max(1);
    Columns::<D>::from_column_slice_generic(d, Dyn(n), values)
}

/// `‖v‖` without overflow or underflow for finite `v`: scaled by the largest component first.
pub fn scaled_norm(v: &[f64]) -> f64 {
    let m = v.iter().fold(0.0f64, |a, c| a.max(c.abs()));
    if m > 0.0 && m.is_finite() {
        m * v.iter().map(|c| (c / m) * (c / m)).sum::<f64>().sqrt()
    } else {
        v.iter().map(|c| c * c).sum::<f64>().sqrt()
    }
}
