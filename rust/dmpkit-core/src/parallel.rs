//! Work on several cores that survives `fork()` and can be interrupted.
//!
//! rayon's global thread pool is created lazily by the first parallel call. A process forked
//! after that (Python's `multiprocessing` on Linux, `os.fork()`) inherits the pool's bookkeeping
//! but none of its threads, so a parallel call in the child would wait forever for workers that
//! do not exist. Every parallel call of the core therefore goes through [`run`], which uses the
//! global pool only in the process that created it and a pool of the child's own elsewhere.

use std::sync::atomic::{AtomicBool, AtomicU32, Ordering};
use std::sync::{Mutex, OnceLock};

use crate::error::{DmpError, Result};
use crate::interrupt;

/// The process that first used rayon's global pool (0: none yet).
static GLOBAL_POOL_PID: AtomicU32 = AtomicU32::new(0);

/// Pools built in forked children, one per process id; leaked on purpose: a child's pool lives
/// as long as the child, and a grandchild must not touch (or drop) its parent's copy.
static CHILD_POOL: OnceLock<Mutex<Option<(u32, &'static rayon::ThreadPool)>>> = OnceLock::new();

/// Below this many inner-loop iterations a parallel call is not polled for interruption: it
/// ends within a few milliseconds anyway, and polling costs a task hand-off (~10 µs).
pub const POLL_MIN_WORK: usize = 2_000_000;

/// The pool this process may use: `None` for rayon's global pool (this process created it, or
/// nobody has yet), or a pool built for a forked child.
fn pool() -> Result<Option<&'static rayon::ThreadPool>> {
    let me = std::process::id();
    match GLOBAL_POOL_PID.compare_exchange(0, me, Ordering::SeqCst, Ordering::SeqCst) {
        Ok(_) => return Ok(None),
        Err(owner) if owner == me => return Ok(None),
        Err(_) => {}
    }
    let cell = CHILD_POOL.get_or_init(|| Mutex::new(None));
    // a lock poisoned by a panicking thread still holds a valid Option
    let mut slot = cell.lock().unwrap_or_else(|e| e.into_inner());
    if let Some((pid, p)) = *slot {
        if pid == me {
            return Ok(Some(p));
        }
    }
    let p = rayon::ThreadPoolBuilder::new()
        .build()
        .map_err(|e| DmpError::InvalidInput {
            name: "threads",
            reason: format!(
                "cannot start worker threads in this (forked) process: {e}; use the 'spawn' \
                 start method of multiprocessing"
            ),
        })?;
    let p: &'static rayon::ThreadPool = Box::leak(Box::new(p));
    *slot = Some((me, p));
    Ok(Some(p))
}

/// Runs `work` where rayon's parallel iterators are safe to use (see the module comment).
/// `work` receives a stop flag that it checks between items (and inside long items); the flag is
/// raised when the caller asks to stop (see [`crate::interrupt`]), and the call then returns
/// [`DmpError::Interrupted`]. `amount` is the number of inner-loop iterations `work` will do,
/// deciding whether it is worth polling.
pub fn run<R: Send>(amount: usize, work: impl FnOnce(&AtomicBool) -> R + Send) -> Result<R> {
    let pool = pool()?;
    let stop = AtomicBool::new(false);
    if amount < POLL_MIN_WORK || !interrupt::active() {
        return Ok(match pool {
            Some(p) => p.install(|| work(&stop)),
            None => work(&stop),
        });
    }
    // The calling thread stays free to poll: the work runs as a task of the pool, which wakes
    // the caller when it is done.
    let caller = std::thread::current();
    let done = AtomicBool::new(false);
    let mut out = None;
    let (o, d, st, c) = (&mut out, &done, &stop, &caller);
    match pool {
        Some(p) => p.in_place_scope(|s| spawn_and_poll(s, work, o, d, st, c)),
        None => rayon::in_place_scope(|s| spawn_and_poll(s, work, o, d, st, c)),
    }
    if stop.load(Ordering::Relaxed) {
        return Err(DmpError::Interrupted);
    }
    // the task ran to completion (the scope waits for it)
    out.ok_or(DmpError::Interrupted)
}

/// Spawns `work` into scope `s` and polls for an interruption until it is done.
fn spawn_and_poll<'scope, R: Send + 'scope>(
    s: &rayon::Scope<'scope>,
    work: impl FnOnce(&AtomicBool) -> R + Send + 'scope,
    out: &'scope mut Option<R>,
    done: &'scope AtomicBool,
    stop: &'scope AtomicBool,
    caller: &'scope std::thread::Thread,
) {
    s.spawn(move |_| {
        *out = Some(work(stop));
        done.store(true, Ordering::Release);
        caller.unpark();
    });
    while !done.load(Ordering::Acquire) {
        std::thread::park_timeout(interrupt::POLL_INTERVAL);
        if !stop.load(Ordering::Relaxed) && interrupt::poll() {
            stop.store(true, Ordering::Relaxed);
        }
    }
}

/// `rayon::join` through [`run`]: two independent closures, on two cores where possible.
pub fn join<A: Send, B: Send>(
    a: impl FnOnce() -> A + Send,
    b: impl FnOnce() -> B + Send,
) -> Result<(A, B)> {
    run(0, |_| rayon::join(a, b))
}

/// A stop flag's check inside a worker's loop.
#[inline]
pub fn check(stop: &AtomicBool) -> Result<()> {
    if stop.load(Ordering::Relaxed) {
        Err(DmpError::Interrupted)
    } else {
        Ok(())
    }
}
