//! A bound on the memory one call may take, and allocation that fails with an error instead of
//! aborting the process.
//!
//! Rust aborts the process when an allocation fails; inside Python that kills the interpreter.
//! Every call whose result or work arrays grow with its arguments (rollout length, batch size,
//! number of kernels) first compares the bytes it will need with a process-wide limit
//! ([`memory_limit`], [`DEFAULT_MEMORY_LIMIT`] by default) and refuses with
//! [`DmpError::TooLarge`], naming the sizes; within the limit its large buffers are allocated
//! fallibly, so a machine short of memory gives [`DmpError::OutOfMemory`].

use std::sync::atomic::{AtomicU64, Ordering};

pub use crate::constants::DEFAULT_MEMORY_LIMIT;
use crate::error::{DmpError, Result};

static LIMIT: AtomicU64 = AtomicU64::new(DEFAULT_MEMORY_LIMIT);

/// The current limit in bytes.
pub fn memory_limit() -> u64 {
    LIMIT.load(Ordering::Relaxed)
}

/// Sets the limit (bytes, > 0) and returns the previous one.
pub fn set_memory_limit(bytes: u64) -> Result<u64> {
    if bytes == 0 {
        return Err(DmpError::InvalidParameter {
            name: "memory limit",
            requirement: "a number of bytes > 0",
            value: "0".into(),
        });
    }
    Ok(LIMIT.swap(bytes, Ordering::Relaxed))
}

/// Bytes of `count` f64 values, saturating (a count that overflows is over any limit).
pub fn f64_bytes(count: u128) -> u128 {
    count.saturating_mul(8)
}

/// Refuses a call needing `bytes` when they exceed the limit. `what` names the call and its
/// sizes ("a rollout of 50000001 samples"), `hint` says what to do instead.
pub fn check(bytes: u128, what: impl FnOnce() -> String, hint: &str) -> Result<()> {
    let limit = memory_limit();
    if bytes > limit as u128 {
        return Err(DmpError::TooLarge {
            what: what(),
            bytes,
            limit,
            hint: hint.to_string(),
        });
    }
    Ok(())
}

/// `n` zeros, or [`DmpError::OutOfMemory`] when the allocator refuses.
///
/// Allocated zeroed by the allocator (`calloc`), as `vec![0.0; n]` is: large buffers then come
/// as fresh zero pages instead of being written twice (writing the zeros first made a 1.4 GB
/// batch 2 s slower).
pub fn zeros(n: usize) -> Result<Vec<f64>> {
    let oom = || DmpError::OutOfMemory {
        bytes: f64_bytes(n as u128),
    };
    if n == 0 {
        return Ok(Vec::new());
    }
    let layout = std::alloc::Layout::array::<f64>(n).map_err(|_| oom())?;
    // SAFETY: `layout` has a non-zero size (n > 0). A non-null pointer from `alloc_zeroed` of
    // the global allocator with the layout of `n` f64 is exactly what `Vec::from_raw_parts`
    // needs for length and capacity `n`, and all-zero bytes are valid f64 values (0.0).
    unsafe {
        let p = std::alloc::alloc_zeroed(layout) as *mut f64;
        if p.is_null() {
            return Err(oom());
        }
        Ok(Vec::from_raw_parts(p, n, n))
    }
}

/// A vector with room for `n` items, or [`DmpError::OutOfMemory`].
pub fn with_capacity<T>(n: usize) -> Result<Vec<T>> {
    let mut v = Vec::new();
    v.try_reserve_exact(n).map_err(|_| DmpError::OutOfMemory {
        bytes: (n as u128).saturating_mul(std::mem::size_of::<T>() as u128),
    })?;
    Ok(v)
}

/// `n` time stamps `k·dt`, allocated fallibly.
pub fn time_grid(n: usize, dt: f64) -> Result<Vec<f64>> {
    let mut t = with_capacity(n)?;
    t.extend((0..n).map(|k| k as f64 * dt));
    Ok(t)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn limit_refuses_with_sizes_and_can_be_changed() {
        let e = check(
            DEFAULT_MEMORY_LIMIT as u128 + 1,
            || "a test".into(),
            "use less",
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("a test") && e.contains("use less"), "{e}");
        assert!(check(1024, || "small".into(), "").is_ok());
        assert!(set_memory_limit(0).is_err());
        assert!(zeros(0).unwrap().is_empty());
        assert!(matches!(
            with_capacity::<f64>(usize::MAX / 4),
            Err(DmpError::OutOfMemory { .. })
        ));
    }
}
