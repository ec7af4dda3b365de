//! Work on several cores that survives `fork()` and can be interrupted.
//!
//! rayon's global thread pool is created lazily by the first parallel call. A process forked
//! after that (Python's `multiprocessing` on Linux, `os.fork()`) inherits the pool's bookkeeping
//! but none of its threads, so a parallel call in the child would wait forever for workers that
//! do not exist. Every parallel call of the core therefore goes through [`run`], which uses the
//! global pool only in the process that created it and a pool of the child's own elsewhere.

use std::cell::RefCell;
use std::sync::atomic::{AtomicBool, AtomicU32, Ordering};
use std::sync::{Arc, Mutex, OnceLock};

use crate::error::{DmpError, Result};
use crate::interrupt;

/// The process that first used rayon's global pool (0: none yet).
static GLOBAL_POOL_PID: AtomicU32 = AtomicU32::new(0);

/// Pools built in forked children, one per process id; leaked on purpose: a child's pool lives
/// as long as the child, and a grandchild must not touch (or drop) its parent's copy.
static CHILD_POOL: OnceLock<Mutex<Option<(u32, &'static rayon::ThreadPool)>>> = OnceLock::new();

thread_local! {
    /// The stop flag of the [`join`] this worker thread runs a part of, for the parallel work
    /// of that part ([`run`] on a worker).
    static INHERITED_STOP: RefCell<Option<Arc<AtomicBool>>> = const { RefCell::new(None) };
}

/// Below this much work (inner-loop iterations times the values each computes, [`work`]) a
/// parallel call is not polled for interruption: it ends within about 10 ms anyway (a 3-D
/// Euler step, 3 values, takes ~50 ns), and polling costs a task hand-off (~10 µs).
pub const POLL_MIN_WORK: usize = 500_000;

/// The work of `iterations` inner-loop iterations of `values` values each, for [`run`]
/// (saturating: an absurd size is simply a lot of work).
#[inline]
pub fn work(iterations: usize, values: usize) -> usize {
    iterations.saturating_mul(values.max(1))
}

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
/// [`DmpError::Interrupted`]. `amount` is the work `work` will do ([`work`]), deciding whether
/// it is worth polling.
pub fn run<R: Send>(amount: usize, work: impl FnOnce(&Arc<AtomicBool>) -> R + Send) -> Result<R> {
    if rayon::current_thread_index().is_some() {
        // Already on a worker (a part of [`join`]): run here. Waiting for a task of the pool
        // from one of its own threads could wait for good (every worker waiting), and the
        // caller that polls is the one that started the outer work: its stop flag, passed
        // down by `join`, is this work's.
        let stop = INHERITED_STOP
            .with(|s| s.borrow().clone())
            .unwrap_or_else(|| Arc::new(AtomicBool::new(false)));
        let out = work(&stop);
        return if stop.load(Ordering::Relaxed) {
            Err(DmpError::Interrupted)
        } else {
            Ok(out)
        };
    }
    let pool = pool()?;
    let stop = Arc::new(AtomicBool::new(false));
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
    work: impl FnOnce(&Arc<AtomicBool>) -> R + Send + 'scope,
    out: &'scope mut Option<R>,
    done: &'scope AtomicBool,
    stop: &'scope Arc<AtomicBool>,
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
/// When the caller is polled, each closure runs with a poll function of its own that reads the
/// stop flag, so the [`crate::interrupt::Ticker`]s of its loops stop it on a worker thread as
/// they would on the caller's.
pub fn join<A: Send, B: Send>(
    a: impl FnOnce() -> A + Send,
    b: impl FnOnce() -> B + Send,
) -> Result<(A, B)> {
    if !interrupt::active() {
        return run(0, |_| rayon::join(a, b));
    }
    fn polled<R>(stop: Arc<AtomicBool>, f: impl FnOnce() -> R) -> R {
        let previous = INHERITED_STOP.with(|s| s.replace(Some(Arc::clone(&stop))));
        // restored on every exit path, unwinding included
        struct Restore(Option<Arc<AtomicBool>>);
        impl Drop for Restore {
            fn drop(&mut self) {
                let previous = self.0.take();
                INHERITED_STOP.with(|s| *s.borrow_mut() = previous);
            }
        }
        let _restore = Restore(previous);
        interrupt::with_poll(Box::new(move || stop.load(Ordering::Relaxed)), f)
    }
    run(POLL_MIN_WORK, |stop| {
        let (sa, sb) = (Arc::clone(stop), Arc::clone(stop));
        rayon::join(move || polled(sa, a), move || polled(sb, b))
    })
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
